"""Sliders for the teaching notebooks: one drawing, shown still at a few settings and live under sliders.

``explore(draw, sliders, snapshots)`` first draws a row of still panels, ``draw(ax, **values)`` at each
snapshot (what the executed notebook, a printout and the course site keep), then, in a live Jupyter kernel,
the same drawing under ipywidgets sliders (floats) and checkboxes (bools). Without ipywidgets (a plain
Python session) the still figure is all there is, and a line says how to get the sliders.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["explore"]


def _widget(name: str, spec):
    import ipywidgets

    if isinstance(spec, bool):
        return ipywidgets.Checkbox(value=spec, description=name)
    lo, hi, value = (float(x) for x in spec)
    return ipywidgets.FloatSlider(value=value, min=lo, max=hi, step=(hi - lo) / 200, description=name,
                                  continuous_update=True, readout_format=".2f")  # fmt: skip


def _check(sliders: dict, snapshots: list[dict]) -> dict:
    """The start value of each control; a ``ValueError`` naming a bad slider or snapshot."""
    if not isinstance(sliders, dict) or not sliders:
        raise ValueError(f"sliders must be a non-empty dict of name -> (low, high, start) or bool; got {sliders!r}")
    start = {}
    for name, spec in sliders.items():
        if isinstance(spec, bool):
            start[name] = spec
            continue
        if (
            not (isinstance(spec, tuple | list) and len(spec) == 3)
            or not spec[0] <= spec[2] <= spec[1]
            or spec[0] == spec[1]
        ):
            raise ValueError(f"slider {name!r} must be (low, high, start) with low <= start <= high; got {spec!r}")
        start[name] = float(spec[2])
    if not isinstance(snapshots, list | tuple) or not snapshots:
        raise ValueError("snapshots must be a non-empty list of dicts (one still panel each)")
    for snap in snapshots:
        unknown = set(snap) - set(sliders)
        if unknown:
            raise ValueError(f"snapshot {snap!r} sets {sorted(unknown)}, which are not sliders ({sorted(sliders)})")
    return start


def explore(
    draw: Callable,
    sliders: dict,
    snapshots: list[dict],
    *,
    projection: str | None = None,
    size: float = 3.4,
    title: str = "",
    live: bool = True,
):
    """Draw ``draw(ax, **values)`` still at each snapshot (a row of panels), then live under the sliders.

    ``sliders``: name -> ``(low, high, start)`` for a float slider, or a bool for a checkbox; each snapshot
    is a dict of values that differ from the start. ``projection="3d"`` gives 3-D axes. Returns the
    ipywidgets ``interactive`` (``None`` without ipywidgets, or with ``live=False``).
    """
    import matplotlib.pyplot as plt

    start = _check(sliders, snapshots)
    fig = plt.figure(figsize=(size * len(snapshots), size))
    for i, snap in enumerate(snapshots):
        ax = fig.add_subplot(1, len(snapshots), i + 1, projection=projection)
        draw(ax, **{**start, **snap})
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    plt.show()
    if not live:
        return None
    try:
        import ipywidgets
        from IPython.display import display
    except ImportError:
        print("(the sliders need ipywidgets: pip install 'mr-gym[notebooks]')")
        return None

    def redraw(**values):
        fig = plt.figure(figsize=(1.5 * size, 1.5 * size))
        draw(fig.add_subplot(projection=projection), **values)
        plt.show()

    ui = ipywidgets.interactive(redraw, **{name: _widget(name, spec) for name, spec in sliders.items()})
    display(ui)
    return ui
