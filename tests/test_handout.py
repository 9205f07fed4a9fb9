"""``make handout`` (``python -m mr_gym.teaching.handout``) as an instructor runs it, in a fresh process: every
worked solution gone, every exercise's check kept, and a handout runs top to bottom saying "no answer yet"."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from mr_gym.teaching.notebooks import execute

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.fixture(scope="module")
def handouts(tmp_path_factory):
    out = tmp_path_factory.mktemp("handouts")
    run = subprocess.run([sys.executable, "-m", "mr_gym.teaching.handout", str(ROOT / "notebooks"), "--out", str(out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout.count("solution cells removed") == len(NOTEBOOKS)
    return out


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_the_solutions_are_gone_and_the_checks_stay(handouts, path):
    shipped = json.loads(path.read_text())["cells"]
    cells = json.loads((handouts / path.name).read_text())["cells"]
    assert not any("solution" in c["metadata"].get("tags", []) for c in cells)
    assert not any("Worked solution" in "".join(c["source"]) for c in cells)
    assert len(cells) == sum("solution" not in c["metadata"].get("tags", []) for c in shipped) < len(shipped)
    assert any("check_exercise_" in "".join(c["source"]) for c in cells if c["cell_type"] == "code")
    assert all(not c.get("outputs") for c in cells if c["cell_type"] == "code")


@pytest.mark.notebook
def test_a_handout_runs_and_says_no_answer_yet(handouts):
    path = handouts / "04_forward_kinematics.ipynb"
    nb = nbformat.read(path, as_version=4)
    execute(nb, ROOT / "notebooks", timeout=600, env={**os.environ, "MPLBACKEND": "Agg"})
    outputs = json.dumps([c.get("outputs", []) for c in nb.cells])
    assert "no answer yet" in outputs


def test_a_notebook_without_solution_tags_is_refused(tmp_path):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("## Exercise")])
    src = tmp_path / "x.ipynb"
    nbformat.write(nb, src)
    run = subprocess.run([sys.executable, "-m", "mr_gym.teaching.handout", str(src), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert run.returncode == 1 and "no cell tagged 'solution'" in run.stderr
    run = subprocess.run([sys.executable, "-m", "mr_gym.teaching.handout", str(tmp_path / "missing.txt")],
                         capture_output=True, text=True, timeout=60)  # fmt: skip
    assert run.returncode == 2 and "neither a notebook nor a folder" in run.stderr
