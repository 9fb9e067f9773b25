"""Figures of load paths (docs/theory.md, "Load paths"): the staircase, the distributions of the strain jumps
and of the contacts changed per event, and the events against size. matplotlib is imported when a function runs."""
from __future__ import annotations

import numpy as np

from ..analysis.path import changes_per_event, events_scaling, jump_sizes, log_histogram, staircase

__all__ = ["plot_staircase", "plot_jumps", "plot_changes", "plot_events_vs_size", "plot_load_path"]


def _new_axes(ax):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt
    return plt.subplots()[1]


def plot_staircase(path, ax=None, *, alpha: float | None = None, label=None, **style):
    """ε11 − ε22 (in units of α when given) against r = σ11/σ22: a step per interval, the rises at the events."""
    ax = _new_axes(ax)
    st = staircase(path)
    x, y = st.steps()
    unit = alpha or 1.0
    ax.plot(x, y / unit, drawstyle="default", label=label, **style)
    ax.set_xlabel("r = σ11/σ22")
    ax.set_ylabel("(ε11 − ε22)/α" if alpha else "ε11 − ε22")
    return ax


def plot_jumps(path, ax=None, *, alpha: float | None = None, bins: int = 15, label=None, **style):
    """The density of the strain jumps |Δ(ε11 − ε22)| on log–log axes."""
    ax = _new_axes(ax)
    j = jump_sizes(path) / (alpha or 1.0)
    c, d, n = log_histogram(j, bins)
    keep = n > 0
    style.setdefault("marker", "o")
    ax.loglog(c[keep], d[keep], linestyle="none", label=label, **style)
    ax.set_xlabel("|Δ(ε11 − ε22)|/α" if alpha else "|Δ(ε11 − ε22)|")
    ax.set_ylabel("density")
    return ax


def plot_changes(path, ax=None, *, label=None, **style):
    """The distribution of the number of contacts that open or close at one event (log–log)."""
    ax = _new_axes(ax)
    k = changes_per_event(path)
    values, counts = np.unique(k, return_counts=True)
    style.setdefault("marker", "s")
    ax.loglog(values, counts / k.size, linestyle="none", label=label, **style)
    ax.set_xlabel("contacts changed per event")
    ax.set_ylabel("fraction of events")
    return ax


def plot_events_vs_size(n_discs, n_events, ax=None, *, label=None, **style):
    """Events of a path against the number of discs, with the fit K ∝ n^b (:func:`events_scaling`)."""
    ax = _new_axes(ax)
    n = np.asarray(n_discs, dtype=np.float64)
    k = np.asarray(n_events, dtype=np.float64)
    style.setdefault("marker", "o")
    cont = ax.errorbar(n, k, yerr=np.sqrt(k), linestyle="none", label=label, capsize=2, **style)
    if n.size >= 2:
        fit = events_scaling(n, k)
        xf = np.logspace(np.log10(n.min()) - 0.1, np.log10(n.max()) + 0.1, 50)
        ax.plot(xf, 10 ** fit(np.log10(xf)), "--", color=cont.lines[0].get_color(),
                label=f"K ∝ n^{fit.slope:.2f} ± {fit.slope_err:.2f}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("discs n")
    ax.set_ylabel("events K")
    return ax


def plot_load_path(path, *, alpha: float | None = None, sizes=None, fig=None):
    """One figure of a path: the staircase, the jumps' distribution, the changes per event, and (``sizes`` =
    (n_discs, n_events) of several paths) the events against size. Returns the Figure."""
    import matplotlib.pyplot as plt
    panels = 4 if sizes is not None else 3
    fig = fig or plt.figure(figsize=(4.2 * panels, 3.6))
    axes = fig.subplots(1, panels)
    plot_staircase(path, axes[0], alpha=alpha)
    if path.n_events:
        plot_jumps(path, axes[1], alpha=alpha)
        plot_changes(path, axes[2])
    if sizes is not None:
        plot_events_vs_size(*sizes, ax=axes[3])
        axes[3].legend(fontsize=8)
    fig.tight_layout()
    return fig
