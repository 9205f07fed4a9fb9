"""``make site`` as a reader meets it: the course site built from the notebooks as shipped (executed full
length), opened from disk in a real headless Chromium (Playwright): every page loads with no console error,
no failed load and nothing asked of the network; math is typeset (no raw ``$...$`` left in the text); figures
and animations are there; the landing page's links to functions land on entries of ``api.html``.

Needs Chromium (Debian's ``chromium``: ``make test`` installs it where it can). Without one the test is
skipped, except on CI (``CI=true``), where it fails: the site is never left untested there."""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "site"))
import build  # noqa: E402

pytestmark = [pytest.mark.notebook, pytest.mark.xdist_group("site")]  # one worker builds the site once


def _browser_or_skip():
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        reason = "playwright is not installed (pip install 'mr-gym[site]')"
    else:
        if build.chromium_path():
            return
        reason = "no Chromium on this machine (make browser, or apt-get install chromium)"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"the site's browser test cannot run on CI: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    _browser_or_skip()
    out = tmp_path_factory.mktemp("site") / "site"
    index = build.build(out, progress=False)  # executes every notebook as shipped
    assert index.exists()
    return out


@pytest.fixture(scope="module")
def browser():
    _browser_or_skip()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=build.chromium_path())
        yield b
        b.close()


def _visit(browser, path: Path):
    page = browser.new_page()
    problems, requests = [], []
    page.on(
        "console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type in ("error", "warning") else None
    )
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"failed load: {r.url[:120]} ({r.failure})"))
    page.on("request", lambda r: requests.append(r.url))
    response = page.goto(path.as_uri())
    assert response is None or response.ok
    build.wait_for_mathjax(page)
    return page, problems, requests


STATE = """() => {
  const text = [...document.querySelectorAll('.jp-RenderedMarkdown, .jp-RenderedLatex, td.formula')]
      .map(e => e.innerText);
  const images = [...document.images];
  return {math: document.querySelectorAll('mjx-container').length,
          raw: text.filter(t => /\\$[^$\\n]+\\$/.test(t)).map(t => t.slice(0, 100)),
          images: images.length, broken: images.filter(i => !i.complete || i.naturalWidth === 0).length,
          gifs: images.filter(i => i.src.startsWith('data:image/gif')).length,
          animations: document.querySelectorAll('.animation').length,
          links: [...document.querySelectorAll('a[href^="api.html#"]')].map(a => a.getAttribute('href').slice(9))};
}"""

PAGES = [f"{stem}.html" for stem, _, _ in build.CHAPTERS] + ["index.html", "api.html"]


@pytest.mark.parametrize("name", PAGES)
def test_every_page_loads_offline_with_math_typeset_and_its_figures(site, browser, name):
    page, problems, requests = _visit(browser, site / name)
    state = page.evaluate(STATE)
    page.close()
    assert not problems, problems
    remote = [u for u in requests if not u.startswith(("file://", "data:", "about:"))]
    assert not remote, remote  # nothing from the network
    assert not state["raw"], state["raw"]  # every $...$ typeset
    if name != "api.html":
        assert state["math"] > 0
    if name.startswith("0") or name.startswith("1"):
        assert state["images"] > 0 and state["broken"] == 0, state
    if name in ("08_dynamics.html", "09_from_equations_to_environments.html"):
        assert state["animations"] >= 1  # the UR5 falling; the controller's episode
    if name == "10_your_own_robot.html":
        assert state["gifs"] >= 1  # the Panda's episode, a GIF


def test_the_landing_page_follows_the_sheet_and_links_every_function(site, browser):
    page, problems, _ = _visit(browser, site / "index.html")
    state = page.evaluate(STATE)
    headings = page.eval_on_selector_all("h2 a", "els => els.map(e => e.getAttribute('href'))")
    page.close()
    assert not problems
    assert headings == [f"{stem}.html" for stem, _, _ in build.CHAPTERS]
    api = (site / "api.html").read_text()
    anchors = set(re.findall(r'<section id="([^"]+)"', api))
    assert state["links"] and set(state["links"]) <= anchors, set(state["links"]) - anchors
    import mr_gym.symbolic as S

    assert all(hasattr(S, name) for name in state["links"])  # each formula's function is the library's


def test_the_teaching_page_shows_the_screenshots():
    """The teaching page (one click from the README) shows both screenshots and says how to build the site."""
    page = (ROOT / "docs" / "teaching.md").read_text()
    for shot in ("site/site-landing.png", "site/site-chapter8.png"):
        assert f"]({shot})" in page and (ROOT / "docs" / shot).stat().st_size > 20_000
    assert "make site" in page
    assert "docs/teaching.md" in (ROOT / "README.md").read_text()
