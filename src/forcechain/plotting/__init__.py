"""Plots of samples, force networks and statistics (needs ``pip install forcechain[plot]``).

A leaf of the package: nothing in :mod:`forcechain` imports it except the
CLI's ``forcechain plot``, and matplotlib is imported only when a function
runs. Every function takes ``ax=None`` and returns the Axes it drew on.

* :func:`plot_sample` — discs with widened gaps (the paper's fig. 1);
* :func:`plot_force_network` — active contacts, width ∝ force (fig. 4);
* :func:`plot_force_pdf` — log10 p(f) (figs. 3 and 7);
* :func:`plot_finite_size` — e.g. N*/N against 1/p with a linear fit (fig. 2);
* :func:`plot_file` — a quick look at a solution file;
* :func:`plot_load_path` — a load path's staircase, strain jumps, changes per event (and events against size).
"""
from .core import (GID_DISCS, GID_NETWORK, linear_fit, network_segments, plot_file, plot_finite_size,
                   plot_force_network, plot_force_pdf, plot_sample)
from .path import plot_changes, plot_events_vs_size, plot_jumps, plot_load_path, plot_staircase

__all__ = [
    "plot_sample", "plot_force_network", "plot_force_pdf", "plot_finite_size", "plot_file",
    "plot_load_path", "plot_staircase", "plot_jumps", "plot_changes", "plot_events_vs_size",
    "network_segments", "linear_fit", "GID_DISCS", "GID_NETWORK",
]
