"""Learning curves drawn: success rate and mean return against environment steps and wall-clock seconds."""

from __future__ import annotations

__all__ = ["plot_curves"]


def plot_curves(curves: dict, path, success: float = 0.9, title: str | None = None):
    """Success rate and mean return against environment steps and against wall-clock seconds, one line per
    run (``{label: curve points}``), the ``success`` level dashed. Seconds are on a log scale when the runs'
    times differ by more than 30x (an off-policy run beside a batched one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(2, 2, figsize=(10, 6.4), sharey="row")
    for label, points in curves.items():
        t = [p["timesteps"] for p in points]
        s = [p.get("seconds", float("nan")) for p in points]
        for col, x in enumerate((t, s)):
            axes[0, col].plot(x, [100 * p["success_rate"] for p in points], marker=".", label=label)
            axes[1, col].plot(x, [p["mean_return"] for p in points], marker=".", label=label)
    for col, xlabel in enumerate(("environment steps", "wall-clock seconds of training")):
        axes[0, col].axhline(100 * success, ls="--", color="grey", lw=0.8)
        axes[0, col].set(ylabel="success rate (%)" if col == 0 else None, ylim=(-5, 105))
        axes[1, col].set(xlabel=xlabel, ylabel="mean return" if col == 0 else None)
    for ax in axes[:, 0]:
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
    ends = [p[-1].get("seconds") or 0 for p in curves.values() if p]
    if len(ends) > 1 and min(ends) > 0 and max(ends) / min(ends) > 30:
        for ax in axes[:, 1]:
            ax.set_xscale("log")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title or (next(iter(curves)) if len(curves) == 1 else "learning curves"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
