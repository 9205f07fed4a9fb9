"""Student copies of the teaching notebooks: every cell tagged ``solution`` removed, outputs cleared.

    python -m mr_gym.teaching.handout [NOTEBOOK_OR_FOLDER ...] [--out handouts]     (make handout)

The worked solutions are the cells tagged ``solution`` (cell metadata ``tags``: JupyterLab's property
inspector shows and edits them). What is left of each exercise is its statement and a cell that calls its
``check_exercise_C_K`` (:mod:`mr_gym.teaching.exercises`) on the student's answer, ``None`` until they write one: the
handout runs top to bottom as it is and says "no answer yet" for each exercise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["SOLUTION_TAG", "handout", "main"]

SOLUTION_TAG = "solution"


def handout(source: Path, target: Path) -> tuple[int, int]:
    """Write ``source``'s handout to ``target``; (cells kept, solution cells removed). A notebook with no
    solution cell is an error (nothing would be withheld: the tag is missing)."""
    import nbformat

    nb = nbformat.read(source, as_version=4)
    kept = [c for c in nb.cells if SOLUTION_TAG not in c.get("metadata", {}).get("tags", [])]
    removed = len(nb.cells) - len(kept)
    if not removed:
        raise ValueError(f"{source} has no cell tagged {SOLUTION_TAG!r}: its solutions would be handed out")
    for c in kept:
        if c.cell_type == "code":
            c.outputs, c.execution_count = [], None
    nb.cells = kept
    nb.metadata.pop("widgets", None)
    target.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, target)
    return len(kept), removed


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mr_gym.teaching.handout", description=__doc__.splitlines()[0])
    ap.add_argument("sources", nargs="*", type=Path, default=[Path("notebooks")], help="notebooks or folders")
    ap.add_argument("--out", type=Path, default=Path("handouts"))
    args = ap.parse_args(argv)
    paths = []
    for src in args.sources:
        if src.is_dir():
            paths += sorted(src.glob("*.ipynb"))
        elif src.suffix == ".ipynb" and src.exists():
            paths.append(src)
        else:
            print(f"mr_gym.teaching.handout: {src} is neither a notebook nor a folder of them", file=sys.stderr)
            return 2
    if not paths:
        print("mr_gym.teaching.handout: no notebooks found", file=sys.stderr)
        return 2
    for path in paths:
        try:
            kept, removed = handout(path, args.out / path.name)
        except ValueError as e:
            print(f"mr_gym.teaching.handout: {e}", file=sys.stderr)
            return 1
        print(f"{args.out / path.name}: {kept} cells, {removed} solution cells removed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
