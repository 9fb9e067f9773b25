"""Analyses of load paths (docs/theory.md, "Load paths"): the staircase of strain against the stress ratio, the
distribution of the strain jumps and of the contacts changed per event, and the number of events against size.

Pure functions of a :class:`~forcechain.solvers.path.LoadPath` (read by attribute) or of plain arrays; no
solving, no plotting (:func:`forcechain.plotting.plot_load_path` draws them).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .fits import LinearFit, weighted_linear_fit

__all__ = ["Staircase", "staircase", "jump_sizes", "changes_per_event", "log_histogram", "events_scaling"]


@dataclass(frozen=True)
class Staircase:
    """The strain along a 2-D path as a function of the stress ratio r = σ11/σ22 (piecewise constant).

    ``r_start``, ``r_end`` (K + 1,): r at the ends of each interval; ``strain`` (K + 1, 3) (ε11, ε22, ε12) on it;
    ``deviator`` (K + 1,): ε11 − ε22; ``r_events`` (K,) r at each breakpoint."""

    r_start: np.ndarray
    r_end: np.ndarray
    strain: np.ndarray
    deviator: np.ndarray
    r_events: np.ndarray

    def steps(self):
        """(x, y) of the staircase for ``plt.plot``: each interval's constant deviator between its two ratios."""
        x = np.column_stack([self.r_start, self.r_end]).ravel()
        y = np.repeat(self.deviator, 2)
        return x, y


def _ratio(stress) -> np.ndarray:
    s = np.atleast_2d(stress)
    return s[:, 0] / s[:, 1]


def staircase(path) -> Staircase:
    """The staircase of a 2-D load path (strain against r = σ11/σ22 at each t)."""
    if path.start.stress.size != 3:
        raise InputError("staircase: a 2-D path (three stress components) is needed; read path.strains for 3-D")
    t0 = np.array([iv.t_start for iv in path.intervals])
    t1 = np.array([iv.t_end for iv in path.intervals])
    sa, sb = path.start.stress, path.end.stress

    def r(t):
        return _ratio((1.0 - t)[:, None] * sa[None, :] + t[:, None] * sb[None, :])

    strain = path.strains
    return Staircase(r(t0), r(t1), strain, strain[:, 0] - strain[:, 1], r(path.breakpoints))


def jump_sizes(path, *, norm: str = "deviator") -> np.ndarray:
    """(K,) the size of the strain jump at each breakpoint: |Δ(ε11 − ε22)| (``norm="deviator"``, 2-D) or the
    Euclidean norm of the Voigt jump (``norm="l2"``)."""
    J = path.strain_jumps
    if norm == "deviator":
        if J.shape[1] != 3:
            raise InputError("jump_sizes(norm='deviator') is for 2-D paths: use norm='l2'")
        return np.abs(J[:, 0] - J[:, 1])
    if norm == "l2":
        return np.linalg.norm(J, axis=1)
    raise InputError(f"norm = {norm!r} is not one of 'deviator', 'l2'")


def changes_per_event(path) -> np.ndarray:
    """(K,) the number of contacts that opened or closed at each breakpoint."""
    return np.array([e.n_changed for e in path.events], dtype=np.int64)


def log_histogram(values, bins: int = 20):
    """(centres, density, counts) of the positive ``values`` in logarithmic bins (density per unit of value)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[v > 0]
    if v.size == 0:
        raise InputError("log_histogram: no positive values")
    lo, hi = np.log10(v.min()), np.log10(v.max())
    if hi - lo < 1e-12:
        hi = lo + 1.0
    edges = np.logspace(lo, hi, bins + 1)
    edges[0], edges[-1] = v.min(), max(v.max(), edges[-1])  # 10**log10(x) may round below x
    counts, _ = np.histogram(v, edges)
    density = counts / (v.size * np.diff(edges))
    return np.sqrt(edges[:-1] * edges[1:]), density, counts


def events_scaling(n_discs, n_events) -> LinearFit:
    """Fit log10 K = a + b log10 n (K the events of a path, n the discs) with Poisson errors on K: K ∝ n^b."""
    n = np.asarray(n_discs, dtype=np.float64)
    k = np.asarray(n_events, dtype=np.float64)
    if np.any(k <= 0) or np.any(n <= 0):
        raise InputError("events_scaling: every size and event count must be positive")
    err = 1.0 / (np.log(10.0) * np.sqrt(k))
    return weighted_linear_fit(np.log10(n), np.log10(k), err)
