"""The interior point's iterate, its starting point, and the record of its iterations.

Everything here is in scaled units: forces by f_s = max_k |F_k|, lengths by h_s = mean h0, so that every
quantity is O(1) (the module docstring of :mod:`forcechain.solvers.ipm`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Iterate", "WarmStart", "ScaledProblem", "starting_point", "uniform_forces", "Trajectory"]


@dataclass(frozen=True)
class WarmStart:
    """An interior iterate (scaled f and U, with the scales they were made with) to start a nearby problem from."""

    f: np.ndarray
    U: np.ndarray
    force_scale: float
    gap_scale: float


@dataclass(frozen=True, eq=False)
class Iterate:
    """One interior point of P2/P1: forces f > 0 (N,), displacements U (m,), gaps s > 0 (N,), scaled."""

    f: np.ndarray
    U: np.ndarray
    s: np.ndarray

    @property
    def mu(self) -> float:
        """The duality measure f·s / N."""
        return float(self.f @ self.s) / self.f.size

    @property
    def ratio(self) -> np.ndarray:
        """f/s: far above 1 on the contacts that close, far below on those that open."""
        return self.f / self.s


@dataclass(frozen=True, eq=False)
class ScaledProblem:
    """The LP data in scaled units: h0/h_s, F/f_s, and the scale of each equilibrium equation (1 on the discs,
    |F_ε|/f_s on the strain rows: the primal residual's, ``Problem.equilibrium_scale / f_s``)."""

    h0: np.ndarray
    F: np.ndarray
    primal_scale: np.ndarray
    force_scale: float
    gap_scale: float

    @classmethod
    def of(cls, problem) -> "ScaledProblem":
        fs, hs = problem.force_scale, problem.gap_scale
        return cls(problem.h0 / hs, problem.F / fs, problem.equilibrium_scale / fs, fs, hs)


def uniform_forces(problem) -> np.ndarray:
    """The uniform field f_l = b_k, b_k = (N/K) F_k/|C_k| over the K lattice directions: exactly ``Gᵀ f = F`` on a
    lattice, for every BC (docs/theory.md, "Boundary conditions"). A network without direction labels starts
    from the force scale on every contact (an infeasible start, which the primal–dual iteration corrects)."""
    if problem.direction_force_target is None:
        return np.full(problem.n_contacts, problem.force_scale)
    K = problem.direction_force_target.shape[0]
    b = (problem.n_contacts / float(K)) * problem.direction_force_target / np.maximum(problem.direction_counts, 1)
    return b[problem.contact_dir - 1]


def starting_point(problem, scaled: ScaledProblem, G, start=None) -> Iterate:
    """The first iterate: the uniform field with U = 0 (``start`` None), a :class:`WarmStart`, or a (force, U)
    pair of a solution pulled into the interior; then pushed into the interior and its products balanced
    (Mehrotra's shift). ``G`` applies G to U."""
    fs, hs = scaled.force_scale, scaled.gap_scale
    f_unif = uniform_forces(problem) / fs
    if start is None:
        f = f_unif.copy()
        U = np.zeros(problem.n_dof)
    elif isinstance(start, WarmStart):
        f = start.f * (start.force_scale / fs)
        U = start.U * (start.gap_scale / hs)
    else:
        f_prev = np.asarray(start[0], dtype=np.float64) / fs
        U = 0.9 * np.asarray(start[1], dtype=np.float64) / hs
        f = 0.5 * f_prev + 0.5 * f_unif
    s = scaled.h0 - G(U)
    f = np.maximum(f, 1e-3 * max(float(f.mean()), 1.0))
    s = np.maximum(s, 1e-3)
    shift = 0.5 * float(f @ s)
    f += shift / s.sum()
    s += shift / f.sum()
    return Iterate(f, U, s)


class Trajectory:
    """Per iteration: μ, the primal and dual residuals, the undecided contacts, the step length, the fraction of
    contacts whose rows the normal matrix held exactly ("kept"), and the iteration's wall time."""

    KEYS = ("mu", "primal", "dual", "undecided", "step", "kept")

    def __init__(self):
        self.rows = {k: [] for k in self.KEYS}
        self.seconds: list[float] = []

    def append(self, seconds: float, **values) -> None:
        for k in self.KEYS:
            self.rows[k].append(values[k])
        self.seconds.append(seconds)

    def __len__(self) -> int:
        return len(self.seconds)

    def last(self, key: str, back: int = 1) -> float:
        return self.rows[key][-back]

    def arrays(self) -> dict:
        return {k: np.asarray(v) for k, v in self.rows.items()}
