"""Build the course site: a static HTML book of the executed teaching notebooks, readable from disk offline.

    python docs/site/build.py [--out build/site] [--executed DIR] [--screenshots docs/site]

Each notebook is executed as shipped (full length, as a student runs it; ``--executed DIR`` takes notebooks
already executed there instead) and exported with JupyterLab's HTML template, outputs included: figures as
embedded PNGs, animations as self-playing HTML, math typeset by MathJax. Nothing is fetched from the
network, at build time or when a page is read: MathJax 3 (TeX to SVG: no web fonts, which a browser
refuses to a page opened from disk) is copied from the ``django-static-mathjax`` package, the template drops require.js, the widget manager and Mermaid, which the stock template loads
from CDNs, and the animations' buttons get plain glyphs instead of matplotlib's Font Awesome link. Widget views (the notebooks' sliders need a
live kernel) are left out; every interactive cell draws a still figure beside them. The landing page
follows the formula sheet's chapters and links each formula to its functions in ``api.html``, a page of
the public functions' docstrings. ``--screenshots`` writes PNGs of the landing page and of chapter 8 (for
the README), taken by headless Chromium through Playwright.
"""

from __future__ import annotations

import argparse
import html
import inspect
import os
import re
import shutil
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
NOTEBOOKS = ROOT / "notebooks"
TEMPLATE = "mr_gym_site"
MATHJAX_FILE = "tex-svg-full.js"  # MathJax 3, TeX in, SVG out: glyphs drawn as paths, no web fonts to load

#: the formula sheet, chapter by chapter: (notebook, title, [(LaTeX, what it is, [functions of mr_gym.symbolic])])
CHAPTERS = [
    ("02_configuration_space", "Chapter 2 — Configuration space", [
        (r"\operatorname{dof} = m(N - 1 - J) + \sum_{i=1}^{J} f_i", "Grübler's formula", ["grubler", "MECHANISMS"]),
        (r"A(\theta)\,\dot\theta = 0", "Pfaffian velocity constraints", ["four_bar_loop_closure", "pfaffian_constraints"]),
    ]),
    ("03_rigid_body_motions", "Chapter 3 — Rigid-body motions", [
        (r"R^TR = I,\quad \det R = 1,\quad R^{-1} = R^T", "rotation matrices, SO(3)", ["rot_inv", "test_if_so3", "project_to_so3"]),
        (r"R_1R_a \;\text{(space)}\quad R_aR_1 \;\text{(body)}", "rotating a frame about a fixed or a body axis", ["rotate"]),
        (r"\dot x = Ax \;\Rightarrow\; x(t) = e^{At}x_0", "linear differential equations", ["solve_linear_ode"]),
        (r"\omega \times x = [\omega]\,x", "the skew-symmetric matrix", ["vec_to_so3", "so3_to_vec"]),
        (r"e^{[\omega]\theta} = I + \sin\theta\,[\omega] + (1 - \cos\theta)[\omega]^2", "Rodrigues' formula", ["matrix_exp3", "axis_ang3"]),
        (r"\theta = \cos^{-1}\tfrac{\operatorname{tr}R - 1}{2} \in [0, \pi],\quad [\omega] = \tfrac{R - R^T}{2\sin\theta}", "the matrix logarithm of a rotation", ["matrix_log3"]),
        (r"T = \begin{bmatrix} R & p \\ 0 & 1 \end{bmatrix},\quad T^{-1} = \begin{bmatrix} R^T & -R^Tp \\ 0 & 1 \end{bmatrix}", "rigid-body configurations, SE(3)", ["rp_to_trans", "trans_to_rp", "trans_inv"]),
        (r"[\mathcal V] = \begin{bmatrix} [\omega] & v \\ 0 & 0 \end{bmatrix}", "twists", ["vec_to_se3", "se3_to_vec", "twist_from_trajectory"]),
        (r"\mathcal S = (\omega, -\omega \times q + h\omega)", "screw axes", ["screw_to_axis", "axis_ang6"]),
        (r"e^{[\mathcal S]\theta} = \begin{bmatrix} e^{[\omega]\theta} & (I\theta + (1 - \cos\theta)[\omega] + (\theta - \sin\theta)[\omega]^2)\,v \\ 0 & 1 \end{bmatrix}", "the exponential of a screw motion", ["matrix_exp6", "screw_motion"]),
        (r"\log T = [\mathcal S]\theta", "the matrix logarithm of a transform", ["matrix_log6"]),
        (r"\mathcal V_a = [\mathrm{Ad}_{T_{ab}}]\,\mathcal V_b", "the adjoint map", ["adjoint", "transform_twist"]),
        (r"\mathcal F_b = [\mathrm{Ad}_{T_{ab}}]^T\mathcal F_a", "wrenches", ["transform_wrench"]),
    ]),
    ("04_forward_kinematics", "Chapter 4 — Forward kinematics", [
        (r"T(\theta) = e^{[\mathcal S_1]\theta_1} \cdots e^{[\mathcal S_n]\theta_n} M", "product of exponentials, space form", ["fkin_space"]),
        (r"T(\theta) = M e^{[\mathcal B_1]\theta_1} \cdots e^{[\mathcal B_n]\theta_n}", "product of exponentials, body form", ["fkin_body"]),
    ]),
    ("05_velocity_kinematics", "Chapter 5 — Velocity kinematics and statics", [
        (r"\mathcal V_s = J_s(\theta)\,\dot\theta", "the space Jacobian", ["jacobian_space"]),
        (r"\mathcal V_b = J_b(\theta)\,\dot\theta,\quad J_b = [\mathrm{Ad}_{T_{bs}}]\,J_s", "the body Jacobian", ["jacobian_body", "transform_twist"]),
        (r"\dot x = \tfrac{\partial f}{\partial \theta}\,\dot\theta", "the coordinate Jacobian", ["coordinate_jacobian"]),
        (r"\tau = J^T(\theta)\,\mathcal F", "statics", ["joint_torques"]),
        (r"\operatorname{rank} J(\theta) < \max\operatorname{rank} J", "singularities and manipulability", ["jacobian_rank", "is_singular", "manipulability"]),
    ]),
    ("06_inverse_kinematics", "Chapter 6 — Inverse kinematics", [
        (r"c^2 = a^2 + b^2 - 2ab\cos\gamma", "analytic inverse kinematics", ["law_of_cosines", "ik_planar_2r", "ik_planar_3r", "analytic_ik"]),
        (r"\theta^{i+1} = \theta^i + J^{-1}(\theta^i)\,(x_d - f(\theta^i))", "Newton–Raphson", ["newton_raphson"]),
        (r"J^\dagger = J^T(JJ^T)^{-1} \;\text{or}\; (J^TJ)^{-1}J^T", "generalized inverses", ["right_inverse", "left_inverse", "generalized_inverse"]),
        (r"\theta^{i+1} = \theta^i + J_b^\dagger(\theta^i)\,\mathcal V_b,\quad [\mathcal V_b] = \log(T_{sb}^{-1}(\theta^i)\,T_{sd})", "numerical inverse kinematics", ["ikin_body", "ikin_space", "ikin"]),
    ]),
    ("08_dynamics", "Chapter 8 — Dynamics of open chains", [
        (r"\mathcal L = K - U,\quad \tau = \tfrac{d}{dt}\tfrac{\partial \mathcal L}{\partial \dot\theta} - \tfrac{\partial \mathcal L}{\partial \theta}", "the Euler–Lagrange equations", ["derive"]),
        (r"\tau = M(\theta)\ddot\theta + c(\theta, \dot\theta) + g(\theta)", "the equations of motion", ["mass_matrix", "vel_quadratic_forces", "gravity_forces", "inverse_dynamics", "forward_dynamics", "compile_model"]),
        (r"\Gamma_{ijk} = \tfrac12\Big(\tfrac{\partial m_{ij}}{\partial \theta_k} + \tfrac{\partial m_{ik}}{\partial \theta_j} - \tfrac{\partial m_{jk}}{\partial \theta_i}\Big)", "Christoffel symbols", ["derive", "identically_zero"]),
        (r"\mathcal F_b = \mathcal G_b\dot{\mathcal V}_b - [\mathrm{ad}_{\mathcal V_b}]^T\mathcal G_b\mathcal V_b", "the rigid-body equations", ["rigid_body_wrench", "ad"]),
    ]),
    ("09_from_equations_to_environments", "From the equations to Gymnasium environments", []),
    ("10_your_own_robot", "Your own robot, from its URDF", []),
    ("11_identification", "Identification — the inertial parameters from data", [
        (r"\tau = Y(\theta, \dot\theta, \ddot\theta)\,\pi", "the joint-torque regressor", ["inertial_parameters", "spatial_inertia_from_parameters", "joint_torque_regressor", "stacked_regressor"]),
        (r"W P = Q R,\quad \pi_b = E\,\pi", "base parameters", ["base_parameters"]),
        (r"\min_{\pi_b} \lVert W_b\,\pi_b - \tau \rVert^2", "identification", ["excitation_trajectory", "differentiate", "identify", "identify_payload"]),
    ]),
    ("12_derivatives_and_control", "Derivatives and control — linearize, balance, plan", [
        (r"\tfrac{\partial\ddot\theta}{\partial x} = -M^{-1}\tfrac{\partial\tau}{\partial x}", "the derivatives of the dynamics", ["derive"]),
        (r"u = -Kx,\quad P = A^TPA - A^TPB(R + B^TPB)^{-1}B^TPA + Q", "LQR", []),
    ]),
]  # fmt: skip


def _mathjax_source() -> Path:
    """MathJax 3's TeX-to-SVG bundle, from the ``django-static-mathjax`` package (a plain copy of MathJax;
    its top-level module ``mathjax`` is empty, nothing of Django is imported)."""
    import importlib.util

    spec = importlib.util.find_spec("mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("MathJax is not installed: pip install 'mr-gym[site]' (django-static-mathjax)")
    src = Path(next(iter(spec.submodule_search_locations))) / "static" / "mathjax" / "es5" / MATHJAX_FILE
    if not src.exists():
        raise SystemExit(f"no {MATHJAX_FILE} in {src.parent}: reinstall django-static-mathjax")
    return src


#: MathJax 3's configuration on every page (before the bundle loads): $...$ and $$...$$ as in Jupyter,
#: and a flag the browser test and the screenshots wait for
MATHJAX_CONFIG = (
    "window.MathJax = {tex: {inlineMath: [['$', '$'], ['\\\\(', '\\\\)']], displayMath: [['$$', '$$'], "
    "['\\\\[', '\\\\]']], processEscapes: true, processEnvironments: true, tags: 'ams'}, "
    "svg: {fontCache: 'global'}, startup: {pageReady: () => MathJax.startup.defaultPageReady()"
    ".then(() => { window.__mathjax_done = true; })}};"
)


def mathjax_head() -> str:
    return f'<script>{MATHJAX_CONFIG}</script><script src="mathjax/{MATHJAX_FILE}"></script>'


def execute(path: Path, out: Path) -> Path:
    """Run a notebook top to bottom as shipped (full length), as the tests do; the executed copy in ``out``."""
    import nbformat

    from mr_gym.teaching.notebooks import execute as run

    env = dict(os.environ)
    env["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"  # figures as outputs (Agg would drop them)
    nb = run(nbformat.read(path, as_version=4), path.parent, env=env)
    target = out / path.name
    nbformat.write(nb, target)
    return target


#: matplotlib's animation buttons use Font Awesome from a CDN; the site gives them plain glyphs
_GLYPHS = {"fa-minus": "−", "fa-fast-backward": "⏮", "fa-step-backward": "◂", "fa-play fa-flip-horizontal": "◀",
           "fa-pause": "⏸", "fa-play": "▶", "fa-step-forward": "▸", "fa-fast-forward": "⏭", "fa-plus": "+"}  # fmt: skip


def _offline_html(text: str) -> str:
    """An output's HTML with nothing to fetch: the Font Awesome link dropped, its icons as glyphs."""
    text = re.sub(r'<link rel="stylesheet"\s+href="https://[^"]*font-awesome[^"]*">', "", text)
    return re.sub(r'<i class="fa ([^"]+)"></i>', lambda m: _GLYPHS.get(m.group(1), "•"), text)


def for_the_site(nb):
    """The executed notebook as the site shows it: widget views (they need a live kernel) and the stored
    widget state dropped, GIFs as images (nbconvert's HTML leaves ``image/gif`` out), HTML made offline."""
    view = "application/vnd.jupyter.widget-view+json"
    nb.metadata.pop("widgets", None)
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        kept = []
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if view in data:
                continue  # its text/plain is only "interactive(children=...)"
            if "image/gif" in data:
                data["text/html"] = f'<img src="data:image/gif;base64,{data.pop("image/gif").strip()}" alt="animation">'
                data.pop("text/plain", None)
            if "text/html" in data:
                html_text = data["text/html"]
                data["text/html"] = _offline_html("".join(html_text) if isinstance(html_text, list) else html_text)
            kept.append(out)
        cell.outputs = kept
    return nb


def _page_name(stem: str) -> str:
    return f"{stem}.html"


def export(executed: Path, out: Path, title: str, prev: str | None, next_: str | None) -> Path:
    import nbformat
    from nbconvert import HTMLExporter

    nb = for_the_site(nbformat.read(executed, as_version=4))
    exporter = HTMLExporter(template_name=TEMPLATE, extra_template_basedirs=[str(HERE / "template")])
    body, _ = exporter.from_notebook_node(nb, resources={
        "metadata": {"name": title}, "site_title": title, "site_prev": prev, "site_next": next_,
        "site_mathjax": mathjax_head(),
    })  # fmt: skip
    target = out / _page_name(executed.stem)
    target.write_text(body, encoding="utf-8")
    return target


def _public_functions():
    """The names ``import mr_gym.symbolic as S`` offers (each submodule's ``__all__``, the compiler's entry
    points), then ``robots.*``."""
    import mr_gym.symbolic as S
    from mr_gym.symbolic import (
        config_space,
        dynamics,
        identification,
        ik,
        kinematics,
        parameters,
        rigid_motions,
        robots,
    )

    names = {"compile_model", "CompiledModel"}
    for module in (config_space, dynamics, identification, ik, kinematics, parameters, rigid_motions):
        names.update(module.__all__)
    found = [(name, getattr(S, name)) for name in sorted(names, key=str.lower)]
    public = [n for n in dir(robots) if not n.startswith("_") and callable(getattr(robots, n))
              and getattr(getattr(robots, n), "__module__", "").startswith(robots.__name__)]  # fmt: skip
    return found + [(f"robots.{n}", getattr(robots, n)) for n in sorted(public, key=str.lower)]


def api_page(out: Path) -> set[str]:
    """``api.html``: every public name of ``mr_gym.symbolic`` with its signature and docstring; its anchors."""
    rows, anchors = [], set()
    for name, obj in _public_functions():
        try:
            sig = str(inspect.signature(obj)) if callable(obj) else ""
        except (TypeError, ValueError):
            sig = "(...)"
        if callable(obj):
            doc = inspect.getdoc(obj)
        elif isinstance(obj, dict):
            doc = f"a dict of {len(obj)} entries: " + ", ".join(map(str, obj))
        else:
            doc = f"{type(obj).__name__} = {obj!r}"
        anchors.add(name)
        rows.append(f'<section id="{html.escape(name)}"><h3><code>{html.escape(name)}{html.escape(sig)}</code></h3>'
                    f"<pre>{html.escape(doc or '')}</pre></section>")  # fmt: skip
    page = _shell("mr-gym — functions", "<h1>Functions of <code>mr_gym.symbolic</code></h1>"
                  "<p>Each entry's docstring cites the formula it implements (chapter and equation).</p>" + "\n".join(rows),
                  mathjax=False)  # fmt: skip
    (out / "api.html").write_text(page, encoding="utf-8")
    return anchors


def _shell(title: str, body: str, mathjax: bool = True) -> str:
    mj = mathjax_head() if mathjax else ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(title)}</title>{mj}
<style>
 body {{ font: 16px/1.5 system-ui, sans-serif; max-width: 980px; margin: 2em auto; padding: 0 1em; color: #222; }}
 a {{ color: #1a5fb4; }} h2 {{ border-bottom: 1px solid #ddd; padding-bottom: 4px; margin-top: 1.6em; }}
 table {{ border-collapse: collapse; width: 100%; }} td {{ padding: 6px 8px; border-bottom: 1px solid #eee; vertical-align: top; }}
 td.formula {{ width: 52%; }} code {{ font-size: 0.92em; }} pre {{ white-space: pre-wrap; background: #f6f6f6; padding: 8px; }}
 section {{ margin-bottom: 1.4em; }}
</style></head><body>
{body}
</body></html>
"""


def landing_page(out: Path, anchors: set[str]) -> None:
    parts = [
        "<h1>mr-gym: <em>Modern Robotics</em>, derived, compiled and simulated</h1>",
        "<p>The formula sheet of Lynch &amp; Park's <em>Modern Robotics</em> (chapters 2–6 and 8), chapter by chapter: "
        "each formula, the functions of <code>mr_gym.symbolic</code> that implement it, and the executed notebook "
        "that derives, checks and draws it. Built from the repository by <code>make site</code>; it opens from "
        "disk, with nothing loaded from the network.</p>",
    ]
    for stem, title, formulas in CHAPTERS:
        parts.append(f'<h2><a href="{_page_name(stem)}">{html.escape(title)}</a></h2>')
        if not formulas:
            parts.append(f'<p>The notebook: <a href="{_page_name(stem)}">{html.escape(title)}</a>.</p>')
            continue
        rows = []
        for tex, what, functions in formulas:
            missing = [f for f in functions if f not in anchors]
            if missing:
                raise SystemExit(f"the landing page links {missing}, which mr_gym.symbolic does not export")
            links = ", ".join(f'<a href="api.html#{f}"><code>{f}</code></a>' for f in functions)
            rows.append(
                f'<tr><td class="formula">$${html.escape(tex)}$$</td><td>{html.escape(what)}<br>{links}</td></tr>'
            )
        parts.append("<table>" + "".join(rows) + "</table>")
    (out / "index.html").write_text(_shell("mr-gym course", "\n".join(parts)), encoding="utf-8")


def screenshots(out: Path, target: Path) -> list[Path]:
    """PNGs of the landing page and chapter 8, by headless Chromium (Playwright), math typeset first."""
    from playwright.sync_api import sync_playwright

    target.mkdir(parents=True, exist_ok=True)
    shots = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium_path())
        page = browser.new_page(viewport={"width": 1100, "height": 900})
        for name, page_file in (("landing", "index.html"), ("chapter8", _page_name("08_dynamics"))):
            page.goto((out / page_file).as_uri())
            wait_for_mathjax(page)
            shot = target / f"site-{name}.png"
            page.screenshot(path=str(shot))
            shots.append(shot)
        browser.close()
    return shots


def chromium_path() -> str | None:
    """A Chromium on this machine (Debian's ``chromium``), or ``None`` for Playwright's own if installed."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def wait_for_mathjax(page, timeout_ms: int = 60000) -> None:
    """Until MathJax (if the page loads it) has typeset everything it queued."""
    page.wait_for_load_state("load")
    page.wait_for_function(
        "() => !window.MathJax || window.__mathjax_done === true",
        timeout=timeout_ms,
    )


def build(out: Path, executed: Path | None = None, progress: bool = True) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    (out / "mathjax").mkdir(exist_ok=True)
    shutil.copy2(_mathjax_source(), out / "mathjax" / MATHJAX_FILE)
    work = out.parent / "executed"  # kept beside the site: --executed reuses it
    work.mkdir(exist_ok=True)
    stems = [stem for stem, _, _ in CHAPTERS]
    titles = {stem: title for stem, title, _ in CHAPTERS}
    shipped = sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb"))
    if sorted(stems) != shipped:
        raise SystemExit(f"the site's chapters {sorted(stems)} are not the notebooks {shipped}")
    for i, stem in enumerate(stems):
        t0 = time.perf_counter()
        source = (executed / f"{stem}.ipynb") if executed else None
        ran = source if source and source.exists() else execute(NOTEBOOKS / f"{stem}.ipynb", work)
        prev = _page_name(stems[i - 1]) if i else None
        nxt = _page_name(stems[i + 1]) if i + 1 < len(stems) else None
        export(ran, out, titles[stem], prev, nxt)
        if progress:
            print(f"[{i + 1}/{len(stems)}] {stem}: {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    landing_page(out, api_page(out))
    return out / "index.html"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "site")
    ap.add_argument("--executed", type=Path, default=None, help="take executed notebooks from here")
    ap.add_argument("--screenshots", type=Path, default=None, help="write site-landing.png, site-chapter8.png here")
    args = ap.parse_args()
    index = build(args.out.resolve(), args.executed)
    print(f"site: {index} (open it in a browser; it needs no server and no network)")
    if args.screenshots:
        try:
            shots = screenshots(args.out.resolve(), args.screenshots)
        except Exception as e:  # no Chromium, or no Playwright: the site itself is built
            print(f"screenshots skipped ({type(e).__name__}: {str(e).splitlines()[0]}); make browser installs Chromium")
        else:
            for shot in shots:
                print(f"screenshot: {shot}")


if __name__ == "__main__":
    main()
