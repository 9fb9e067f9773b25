"""The certificate of a solution and the isostaticity report (docs/theory.md, "The certificate").

All residuals are relative to the problem's own scales: forces to
``f_scale = max_k |F_k|`` (eq. 5, the mean contact force of the most loaded
direction), gaps to ``h_scale = mean(h0)``, the work to ``h0·f``. A solution is
certified when every residual is at most ``tol`` (default 1e-8).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse as sp

from .mechanics import DIRECTIONS

#: Default tolerance of every relative residual.
CERTIFICATE_TOL = 1e-8
#: Dense rank test of the active set is done up to this many active contacts.
RANK_TEST_MAX = 600


@dataclass(frozen=True)
class Isostaticity:
    """Counts of the force-carrying structure.

    ``dof_balance = n_active − (n_dof_loaded − n_chain − n_single)``: zero when
    the only mechanisms of the active network are rattlers and the sideways slides of discs
    held on one line (docs/theory.md, "Identities that hold sample by sample"), negative by the number of further
    mechanisms (on a free boundary, pairs of perimeter discs balanced by the lattice-aligned load with
    fewer contacts, say), positive by the number of self-stresses when there is no further mechanism.
    The gauge pins are counted as the rigid motions they remove, not as fixed discs: a pinned disc (periodic
    cells: disc 0; pressure: discs A and B) is a loaded, chain, single or rattler disc like any other, and
    ``n_dof_loaded`` is the degrees of freedom of the loaded discs (two each, plus the strain) less the
    ``n_gauge`` rigid motions. ``self_stress_free`` is the rank test (rank G_C = N*): dense
    when ``n_active ≤ RANK_TEST_MAX``, proved by the nonsingular bordered
    factorisation of the exact solve, or ``n_self_stresses == 0`` of the rank-revealing factorisation of the
    optimal face (:mod:`forcechain.solvers.exact.face`); None when none was done.
    """

    n_active: int
    n_loaded_discs: int
    n_chain_discs: int
    n_single_discs: int
    n_rattlers: int
    n_dof_loaded: int
    dof_balance: int
    self_stress_free: bool | None


@dataclass(frozen=True)
class Certificate:
    """Relative residuals of optimality; ``ok`` when all are ≤ ``tol``."""

    duality_gap: float
    equilibrium: float
    complementarity: float
    most_negative_gap: float
    most_negative_force: float
    stress_eq3: float
    tol: float
    ok: bool
    isostaticity: Isostaticity

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def worst(self) -> float:
        return max(self.duality_gap, self.equilibrium, self.complementarity,
                   self.most_negative_gap, self.most_negative_force, self.stress_eq3)


def active_structure(problem, active: np.ndarray) -> dict:
    """Per-disc structure of the active network: counts per direction and line discs.

    ``movable``: the discs with degrees of freedom of their own, the gauge-pinned ones included (every disc
    but the wall discs): a pinned disc held on one line slides sideways like any other, and the pins only
    remove the rigid motions (counted in :func:`isostaticity` by ``problem.n_gauge``)."""
    n = problem.sample.n_discs
    k = problem.contact_dir[active] - 1
    per_dir = np.zeros((n, 3), dtype=np.int64)
    np.add.at(per_dir, (problem.contact_i[active], k), 1)
    np.add.at(per_dir, (problem.contact_j[active], k), 1)
    total = per_dir.sum(axis=1)
    ndirs = (per_dir > 0).sum(axis=1)
    # a disc without any free component is a wall disc, unless the problem pins its gauge on it
    movable = (problem.disc_dof >= 0).any(axis=1) | (problem.n_gauge > 0)
    line = movable & (ndirs == 1)
    return {"per_dir": per_dir, "total": total, "line": line,
            "line_dir": np.argmax(per_dir, axis=1), "movable": movable}


def isostaticity(problem, active: np.ndarray, self_stress_free: bool | None = None) -> Isostaticity:
    """Counts of the active network; the dense rank test when it is small and no answer is given."""
    st = active_structure(problem, active)
    movable, total, line = st["movable"], st["total"], st["line"]
    loaded = movable & (total > 0)
    chain = line & (total == 2)
    single = line & (total == 1)
    rattlers = movable & (total == 0)
    # two components per loaded disc, the strain, less the rigid motions the gauge pins remove
    ndof = 2 * int(loaded.sum()) + problem.n_strain - problem.n_gauge
    n_active = int(active.sum())
    balance = n_active - (ndof - int(chain.sum()) - int(single.sum()))
    free_ss = self_stress_free
    if free_ss is None and 0 < n_active <= RANK_TEST_MAX:
        Gc = problem.G[np.nonzero(active)[0]].toarray()
        free_ss = bool(np.linalg.matrix_rank(Gc) == n_active)
    return Isostaticity(n_active, int(loaded.sum()), int(chain.sum()), int(single.sum()),
                        int(rattlers.sum()), ndof, int(balance), free_ss)


def certify(problem, force, U, active, tol: float = CERTIFICATE_TOL,
            self_stress_free: bool | None = None) -> Certificate:
    """Compute the certificate of (force, U) for ``problem``.

    ``self_stress_free`` may be passed by a caller that has already proved it
    (a nonsingular bordered factorisation, see :mod:`forcechain.solvers.exact`);
    otherwise it is tested densely for small active sets and left None above.
    """
    f = np.asarray(force, dtype=np.float64)
    U = np.asarray(U, dtype=np.float64)
    G, h0, F = problem.G, problem.h0, problem.F
    gap = h0 - G @ U
    fs, hs = problem.force_scale, problem.gap_scale
    work_f = float(h0 @ f)
    work_u = float(F @ U)
    dual_gap = abs(work_u - work_f) / max(abs(work_f), fs * hs * 1e-300, np.finfo(float).tiny)
    # each equation relative to its own scale: f_s on the discs, max |F_ε| on the strain rows
    eq = float(np.max(np.abs(G.T @ f - F) / problem.equilibrium_scale, initial=0.0))
    comp = float(np.max(np.abs(f * gap), initial=0.0)) / (fs * hs)
    neg_gap = max(0.0, -float(gap.min(initial=0.0))) / hs
    neg_f = max(0.0, -float(f.min(initial=0.0))) / fs
    s = stress_from_forces(problem, f)
    ref = float(np.max(np.abs(problem.stress)))
    s_err = float(np.max(np.abs(s - problem.stress))) / ref
    vals = (dual_gap, eq, comp, neg_gap, neg_f, s_err)
    ok = bool(all(np.isfinite(v) and v <= tol for v in vals))
    return Certificate(*map(float, vals), tol, ok,
                       isostaticity(problem, np.asarray(active, bool), self_stress_free))


def stress_from_forces(problem, force) -> np.ndarray:
    """Eq. 3: ``σ = (a/A) Σ f_l n_l⊗n_l`` as (σ11, σ22, σ12)."""
    n = problem.normal
    f = np.asarray(force, dtype=np.float64)
    c = problem.sample.spacing / problem.area
    return c * np.array([f @ (n[:, 0] ** 2), f @ (n[:, 1] ** 2), f @ (n[:, 0] * n[:, 1])])
