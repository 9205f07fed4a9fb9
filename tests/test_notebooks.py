"""Every teaching notebook runs top to bottom as shipped (full length, as a student runs it) and is stored
without outputs. ``MR_GYM_FAST=1`` shortens the loops for a quick look by hand (``MR_GYM_FAST=1 jupyter
nbconvert --execute ...``); these tests always run the notebooks as shipped, without it."""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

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
    client = NotebookClient(nb, timeout=900, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}})
    client.execute(env=dict(os.environ))  # raises CellExecutionError, naming the cell, if any cell fails
