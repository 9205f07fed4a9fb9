"""Every teaching notebook runs top to bottom as shipped (full length, as a student runs it) and is stored
without outputs. ``MR_GYM_FAST=1`` shortens the loops for a quick look by hand (``MR_GYM_FAST=1 jupyter
nbconvert --execute ...``); these tests always run the notebooks as shipped, without it."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

from mr_gym.notebooks import execute

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_there_is_a_notebook_per_chapter():
    names = [p.name[:2] for p in NOTEBOOKS]
    assert names[:6] == ["02", "03", "04", "05", "06", "08"] and "09" in names, names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, (
                f"{path.name}: clear the outputs before committing"
            )


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path, monkeypatch):
    monkeypatch.delenv("MR_GYM_FAST", raising=False)  # what students run: never the shortened path
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    execute(nb, path.parent)  # raises CellExecutionError, naming the cell, if any cell fails


def _run_tiny(tag: str) -> str:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(f"print('{tag}')")])
    execute(nb, Path.cwd(), timeout=120)
    return nb.cells[0].outputs[0]["text"].strip()


def test_kernels_started_at_once_answer_their_own_clients():
    """Four processes start a kernel at the same moment (as parallel test workers and the site build do): each
    gets its own cell's output back (the kernels talk over private IPC sockets, so they cannot take each
    other's TCP ports)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    tags = [f"kernel-{i}" for i in range(4)]
    with ProcessPoolExecutor(4, mp_context=multiprocessing.get_context("spawn")) as pool:  # no fork of a worker
        assert list(pool.map(_run_tiny, tags, timeout=300)) == tags
