"""``mr_gym.teaching.widgets.explore``: still panels at each snapshot, live sliders of the named kinds, bad
specifications named."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest

from mr_gym.teaching.widgets import explore


def test_still_panels_then_live_sliders(monkeypatch):
    calls, shown = [], []
    monkeypatch.setattr(plt, "show", lambda: shown.append(plt.gcf()))

    def draw(ax, angle, flag):
        calls.append((ax, angle, flag))
        ax.plot([0, angle], [0, 1 if flag else -1])

    ui = explore(draw, {"angle": (-1.0, 2.0, 0.5), "flag": True}, [{}, {"angle": 1.5}, {"flag": False}], title="t")
    assert [(a, f) for _, a, f in calls[:3]] == [(0.5, True), (1.5, True), (0.5, False)]  # the snapshots, in order
    assert len(shown[0].axes) == 3 and shown[0].get_suptitle() == "t"
    import ipywidgets

    slider, box = ui.children[0], ui.children[1]
    assert isinstance(slider, ipywidgets.FloatSlider) and (slider.min, slider.max, slider.value) == (-1.0, 2.0, 0.5)
    assert isinstance(box, ipywidgets.Checkbox) and box.value is True
    n = len(calls)
    slider.value = 1.25  # moving the slider redraws with the new value
    assert calls[-1][1:] == (1.25, True) and len(calls) > n


def test_without_live_sliders_only_the_still_figure(monkeypatch):
    monkeypatch.setattr(plt, "show", lambda: None)
    assert explore(lambda ax, x: ax.plot([x]), {"x": (0.0, 1.0, 0.2)}, [{}], live=False) is None


@pytest.mark.parametrize(
    ("sliders", "snapshots", "match"),
    [
        ({}, [{}], "sliders must be a non-empty dict"),
        ({"x": (1.0, 0.0, 0.5)}, [{}], "slider 'x' must be"),
        ({"x": (0.0, 1.0, 2.0)}, [{}], "slider 'x' must be"),
        ({"x": (0.0, 1.0)}, [{}], "slider 'x' must be"),
        ({"x": (0.0, 1.0, 0.5)}, [], "snapshots must be a non-empty list"),
        ({"x": (0.0, 1.0, 0.5)}, [{"y": 1}], r"sets \['y'\], which are not sliders"),
    ],
)
def test_bad_specifications_are_named(sliders, snapshots, match):
    with pytest.raises(ValueError, match=match):
        explore(lambda ax, **kw: None, sliders, snapshots)
