"""The house rules: install names that cannot clash, ids that work in any process and whichever import comes first,
one direction of imports and no circle, a light ``mr_gym.symbolic``, no module reading another's private names,
README figures that are the benchmark's own."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _python(code, cwd, **env):
    """A fresh interpreter of the project's venv, in ``cwd`` (outside the repository), that never imported us."""
    environ = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    environ.update(env)
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, env=environ, timeout=600
    )


def test_a_users_own_envs_package_does_not_shadow_ours(tmp_path):
    """An RL project's common layout: its own ``envs/`` folder. Ours installs as ``mr_gym.envs`` beside it."""
    (tmp_path / "envs").mkdir()
    (tmp_path / "envs" / "__init__.py").write_text("WHOSE = 'the user'\n")
    (tmp_path / "symbolic.py").write_text("WHOSE = 'the user too'\n")
    code = (
        "import envs, symbolic, gymnasium as gym\n"
        "env = gym.make('mr_gym:mr/Reach2R-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "import mr_gym.symbolic as S\n"
        "print(envs.WHOSE, '|', symbolic.WHOSE, '|', obs.shape, '|', S.robots.ur5().n)\n"
    )
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "the user | the user too | (12,) | 6"


@pytest.mark.parametrize("name", ["envs", "symbolic"])
def test_no_generic_top_level_module_is_installed(tmp_path, name):
    out = _python(f"import {name}", tmp_path)
    assert out.returncode != 0 and f"No module named '{name}'" in out.stderr


def test_module_id_form_works_in_a_process_that_never_imported_us(tmp_path):
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'mr_gym' not in sys.modules\n"
        "e = gym.make('mr_gym:mr/ReachUR5-v0')\n"
        "v = gym.make_vec('mr_gym:mr/Reach2R-v0', num_envs=3, vectorization_mode='vector_entry_point')\n"
        "print(e.reset(seed=0)[0].shape, v.reset(seed=0)[0].shape, type(v).__name__)\n"
    )
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["(27,)", "(3,", "12)", "ReachVectorEnv"]
    plain = _python("import gymnasium as gym; gym.make('mr/Reach2R-v0')", tmp_path)
    assert plain.returncode != 0 and "mr" in plain.stderr  # the plain id needs the import (or the module: form)


#: module name prefix -> the folder its files are in (the repository keeps symbolic/ and envs/ at its top level)
FOLDERS = {
    "mr_gym": ROOT / "mr_gym",
    "mr_gym.symbolic": ROOT / "symbolic",
    "mr_gym.envs": ROOT / "envs",
    "benchmarks": ROOT / "benchmarks",
}


def _modules() -> dict[str, Path]:
    """Every module of ours by its dotted name (a package by its own name, for its ``__init__``)."""
    out = {}
    for prefix, folder in FOLDERS.items():
        for path in sorted(folder.rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([prefix, *parts])] = path
    return out


def _imports(name: str, path: Path) -> list[tuple[str, list[str]]]:
    """Every import statement of module ``name`` anywhere in its text (inside functions too), as ``(module,
    [imported names])`` with relative imports resolved (``import a.b`` is ``("a.b", [])``)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = package.split(".")
                base = ".".join(pkg[: len(pkg) - (node.level - 1)] + ([node.module] if node.module else []))
            out.append((base, [a.name for a in node.names]))
    return out


def _edges(name: str, path: Path, modules: dict) -> set[str]:
    """The modules of ours that ``name`` imports: ``from a import b`` is an edge to ``a.b`` if that is a module of
    ours, else to ``a``; ``import a.b.c`` to its deepest module of ours."""
    out = set()
    for base, names in _imports(name, path):
        for target in [f"{base}.{n}" if f"{base}.{n}" in modules else base for n in names] or [base]:
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm): each a circle of imports."""
    index, low, stack, on, comps = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while not comp or comp[-1] != v:
                comp.append(stack.pop())
                on.discard(comp[-1])
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return comps


def test_the_import_graph_has_no_circle():
    """Every module of ours (the installed ones and the benchmarks), every import statement in it, at the top or
    late inside a function: no circle, inside a package or across packages."""
    modules = _modules()
    graph = {name: _edges(name, path, modules) for name, path in modules.items()}
    assert len(graph) > 40, sorted(graph)  # the walk found the tree
    assert "mr_gym.symbolic.dynamics" in graph["mr_gym.symbolic.compiler.generate"]  # and reads its imports
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_circle():
    """The finder on made-up graphs (a circle of two beside a module that imports into it; a chain; a triangle)."""
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c"]]


def test_imports_run_one_way():
    """``envs`` imports ``symbolic``, never the reverse; inside ``symbolic`` only the compiler (and the package's
    ``__init__``) import the compiler, so the derivation never depends on it; nothing imports the old top-level names."""
    problems = []
    for name, path in _modules().items():
        names = {f"{base}.{n}" for base, ns in _imports(name, path) for n in ns} | {b for b, _ in _imports(name, path)}
        symbolic = name.startswith("mr_gym.symbolic")
        if symbolic and any(n.startswith("mr_gym.envs") for n in names):
            problems.append(f"{name} (symbolic) imports envs")
        if symbolic and not name.startswith(("mr_gym.symbolic.compiler", "mr_gym.symbolic.__init__")):
            if name != "mr_gym.symbolic" and any(n.startswith("mr_gym.symbolic.compiler") for n in names):
                problems.append(f"{name} imports the compiler")
        problems += [f"{name} imports the top-level name {n}" for n in names if n.split(".")[0] in ("envs", "symbolic")]
    assert not problems, problems


def test_no_module_reads_another_modules_private_names():
    problems = []
    for path in _modules().values():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                problems += [f"{path.name}: imports {a.name}" for a in node.names if re.match(r"_[^_]", a.name)]
            elif isinstance(node, ast.Attribute) and re.match(r"_[^_]", node.attr):
                base = node.value
                own = isinstance(base, ast.Name) and (base.id in ("self", "cls") or base.id[0].isupper())
                if not own and not (isinstance(base, ast.Call) and ast.unparse(base.func) == "super"):
                    problems.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}")
    assert not problems, problems


def test_import_mr_gym_symbolic_loads_no_rl_stack_and_no_numba(tmp_path):
    """A student who wants the formulas pays for neither Gymnasium, torch nor numba; numba comes with the first
    compiled solve."""
    code = (
        "import sys, numpy as np\n"
        "import mr_gym.symbolic as S\n"
        "r = S.robots.ur5()\n"
        "T = S.fkin_space(r.M, r.Slist, np.zeros(6))\n"
        "d = S.derive(S.robots.planar_2r())\n"
        "print(sorted(m for m in ('gymnasium', 'torch', 'numba', 'stable_baselines3') if m in sys.modules))\n"
        "S.ikin(r.Slist, r.M, T, seed=0)\n"
        "print('numba' in sys.modules, 'gymnasium' in sys.modules)\n"
    )
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == ["[]", "True False"]


def test_ids_register_whichever_is_imported_first(tmp_path):
    """``import mr_gym`` before Gymnasium (the ids appear when Gymnasium loads) and after it."""
    code = (
        "import sys\n"
        "import mr_gym\n"
        "assert 'gymnasium' not in sys.modules\n"
        "import gymnasium as gym\n"
        "print(gym.make('mr/Reach2R-v0').reset(seed=0)[0].shape)\n"
    )
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(12,)"
    out = _python("import gymnasium as gym, mr_gym\nprint('mr/ReachUR5-v0' in gym.registry)", tmp_path)
    assert out.returncode == 0 and out.stdout.strip() == "True", out.stderr


def _blocks(text):
    return dict(re.findall(r"<!-- results:(\w+) -->\n(.*?)<!-- /results -->", text, flags=re.S))


#: the pages a reader sees: the README and one docs page per subject
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_readme_figures_are_the_benchmarks_own():
    """Every measured table in the README and in ``docs/`` is a block that ``make bench`` writes, equal to
    ``benchmarks/RESULTS.md``'s block of the same name: the README's ``headline``, and ``docs/results.md``
    holding the rest."""
    theirs = _blocks((ROOT / "benchmarks" / "RESULTS.md").read_text())
    ours = {path: _blocks(path.read_text()) for path in PAGES}
    assert "headline" in ours[ROOT / "README.md"], sorted(ours[ROOT / "README.md"])
    results = ours[ROOT / "docs" / "results.md"]
    assert set(results) >= {"dynamics", "envs", "baselines", "ik", "build"}, sorted(results)
    for path, blocks in ours.items():
        for name, block in blocks.items():
            assert block == theirs.get(name), (
                f"{path.relative_to(ROOT)} block {name!r} differs from benchmarks/RESULTS.md"
            )


def test_the_readme_is_read_in_five_minutes():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines: move a section to docs/"


def _anchors(text):
    """GitHub's heading anchors of a markdown text: lower case, punctuation dropped, spaces as hyphens, a
    repeated heading numbered."""
    seen, anchors = {}, set()
    for heading in re.findall(r"^#{1,6} +(.+?) *$", re.sub(r"^```.*?^```", "", text, flags=re.M | re.S), flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")
        anchors.add(f"{slug}-{seen[slug]}" if slug in seen else slug)
        seen[slug] = seen.get(slug, 0) + 1
    return anchors


def test_every_relative_link_lands():
    """Every relative link (and image) in the README and ``docs/`` points at a file that exists, and a
    ``#anchor`` on a markdown page at one of its headings: every moved section one click away."""
    problems = []
    for page in PAGES:
        text = page.read_text()
        prose = re.sub(r"`[^`\n]*`", "", re.sub(r"^```.*?^```", "", text, flags=re.M | re.S))
        for target in re.findall(r"\]\(([^)\s]+)\)", prose):
            if re.match(r"[a-z][a-z0-9+.-]*:", target):
                continue  # https:, mailto:
            file, _, anchor = target.partition("#")
            path = (page.parent / file).resolve() if file else page
            where = f"{page.relative_to(ROOT)}: {target}"
            if not path.exists():
                problems.append(f"{where} (no such file)")
            elif anchor and path.suffix == ".md" and anchor not in _anchors(path.read_text()):
                problems.append(f"{where} (no such heading)")
    assert not problems, problems
