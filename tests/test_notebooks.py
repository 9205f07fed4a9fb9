"""Every teaching notebook runs top to bottom as shipped (full length, as a student runs it) and is stored
without outputs. Its length is ``FAST`` in a collapsed cell tagged ``parameters`` (``False`` as shipped);
``execute(nb, cwd, fast=True)`` shortens a run for a quick look by hand. These tests run the notebooks as
shipped."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

from mr_gym.teaching.notebooks import PARAMETERS_TAG, execute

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


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_the_length_is_a_hidden_parameters_cell_not_the_environment(path):
    """A student's first cell is imports: the ``FAST`` flag sits in its own collapsed ``parameters`` cell,
    ``False`` as shipped, before any cell that reads it, and no cell reads an environment variable for it."""
    cells = nbformat.read(path, as_version=4).cells
    code = [c for c in cells if c.cell_type == "code"]
    assert "FAST" not in code[0].source and not any("MR_GYM_FAST" in c.source for c in cells)
    tagged = [i for i, c in enumerate(cells) if PARAMETERS_TAG in c.metadata.get("tags", [])]
    assert len(tagged) == 1, tagged
    settings = cells[tagged[0]]
    assert settings.source.splitlines()[-1] == "FAST = False" and settings.metadata["jupyter"]["source_hidden"]
    assert all("FAST" not in c.source for c in cells[: tagged[0]])


def _printed(nb) -> str:
    return nb.cells[-1].outputs[0]["text"].strip()


def test_the_executor_passes_fast_to_the_parameters_cell():
    """``fast=True`` runs the notebook with ``FAST = True`` (a cell added after its ``parameters`` cell); the
    default runs it as shipped; a notebook without a ``parameters`` cell cannot be shortened."""

    def notebook():
        return nbformat.v4.new_notebook(cells=[
            nbformat.v4.new_code_cell("FAST = False", metadata={"tags": [PARAMETERS_TAG]}),
            nbformat.v4.new_code_cell("print(FAST)"),
        ])  # fmt: skip

    assert _printed(execute(notebook(), Path.cwd(), timeout=120, fast=True)) == "True"
    assert _printed(execute(notebook(), Path.cwd(), timeout=120)) == "False"
    with pytest.raises(ValueError, match="parameters"):
        execute(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("print(1)")]), Path.cwd(), fast=True)


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_executes(path, monkeypatch):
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
