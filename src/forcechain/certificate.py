"""The certificate of a solution and the isostaticity report (docs/theory.md, "The certificate").

All residuals are relative to the problem's own scales: forces to
``f_scale = max_k |F_k|`` (eq. 5, the mean contact force of the most loaded
direction), gaps to ``h_scale = mean(h0)``, the work to ``h0·f``. A solution is
certified when every residual is at most ``tol`` (default 1e-8).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .mechanics import dyads

#: Default tolerance of every relative residual.
CERTIFICATE_TOL = 1e-8
#: Dense rank test of the active set is done up to this many active contacts.
RANK_TEST_MAX = 600


@dataclass(frozen=True)
class Isostaticity:
    """Counts of the force-carrying structure.

    ``dof_balance = n_active − (n_dof_loaded − n_mechanisms)``, ``n_mechanisms`` the local mechanisms of the
    loaded particles (:func:`active_structure`: in 2-D the sideways slide of each disc held on one line, the
    chain and single-contact discs; in 3-D two for a sphere on a straight chain, one for coplanar contacts): zero
    when those and the rigid motions are the only mechanisms of the active network (docs/theory.md, "Identities
    that hold sample by sample"), negative by the number of further mechanisms (on a free boundary, pairs of
    perimeter discs balanced by the lattice-aligned load with fewer contacts, say), positive by the number of
    self-stresses when there is no further mechanism. The gauge pins are counted as the rigid motions they
    remove, not as fixed particles: a pinned particle (periodic cells: particle 0; pressure: discs A and B) is a
    loaded, chain, single or rattler particle like any other, and ``n_dof_loaded`` is the d components of each
    loaded particle, plus the strain, less the ``n_gauge`` rigid motions. ``self_stress_free`` is the rank test
    (rank G_C = N*): dense when ``n_active ≤ RANK_TEST_MAX``, proved by the nonsingular bordered factorisation
    of the exact solve, or ``n_self_stresses == 0`` of the rank-revealing factorisation of the optimal face
    (:mod:`forcechain.solvers.exact.face`); None when none was done.
    """

    n_active: int
    n_loaded_discs: int
    n_chain_discs: int
    n_single_discs: int
    n_rattlers: int
    n_dof_loaded: int
    dof_balance: int
    self_stress_free: bool | None
    n_mechanisms: int = 0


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
    """Per-particle structure of the active network: contacts per direction (lattice labels), the rank of the
    active contacts' normals on the particle's free components, and its local mechanisms.

    A loaded particle with f free components whose active normals span r of them (on those components) has
    f − r local mechanisms: a disc held on one lattice line slides sideways (2-D: one), a sphere on a straight
    chain in two directions, one held by coplanar contacts out of their plane. The gauge
    pins remove rigid motions, not local ones: a pinned particle counts with all its d components, like any
    other, and :func:`isostaticity` takes the ``n_gauge`` rigid motions off the count of degrees of freedom.
    ``movable``: every particle but the wall particles. ``line``: the particles whose normals span one direction
    (chains and single contacts)."""
    n = problem.disc_dof.shape[0]
    ci, cj = problem.contact_i[active], problem.contact_j[active]
    K = 0 if problem.direction_force_target is None else problem.direction_force_target.shape[0]
    per_dir = np.zeros((n, max(K, 1)), dtype=np.int64)
    if K:
        k = problem.contact_dir[active] - 1
        np.add.at(per_dir, (ci, k), 1)
        np.add.at(per_dir, (cj, k), 1)
    total = np.bincount(np.concatenate([ci, cj]), minlength=n)
    # a particle without any free component is a wall particle, unless the problem pins its gauge on it (then
    # every particle has its d components: the pins only fix the rigid motions)
    movable = (problem.disc_dof >= 0).any(axis=1) | (problem.n_gauge > 0)
    free = np.repeat(movable[:, None], problem.disc_dof.shape[1], axis=1)
    nrm = problem.normal[active]
    d = nrm.shape[1]
    M = np.zeros((n, d, d))
    outer = nrm[:, :, None] * nrm[:, None, :]
    np.add.at(M, ci, outer)
    np.add.at(M, cj, outer)
    mask = free[:, :, None] & free[:, None, :]  # the normals on the free components only
    M = np.where(mask, M, 0.0)
    ev = np.linalg.eigvalsh(M)
    rank = np.count_nonzero(ev > 1e-9 * np.maximum(ev[:, -1:], 1e-300), axis=1)
    mechanisms = np.where(movable & (total > 0), free.sum(axis=1) - rank, 0)
    line = movable & (total > 0) & (rank == 1)
    return {"per_dir": per_dir, "total": total, "line": line, "rank": rank, "mechanisms": mechanisms,
            "line_dir": np.argmax(per_dir, axis=1), "movable": movable}


def isostaticity(problem, active: np.ndarray, self_stress_free: bool | None = None) -> Isostaticity:
    """Counts of the active network; the dense rank test when it is small and no answer is given."""
    st = active_structure(problem, active)
    movable, total, line = st["movable"], st["total"], st["line"]
    loaded = movable & (total > 0)
    chain = line & (total == 2)
    single = line & (total == 1)
    rattlers = movable & (total == 0)
    # d components per loaded particle, the strain, less the rigid motions the gauge pins remove
    ndof = problem.disc_dof.shape[1] * int(loaded.sum()) + problem.n_strain - problem.n_gauge
    n_active = int(active.sum())
    mechanisms = int(st["mechanisms"].sum())
    balance = n_active - (ndof - mechanisms)
    free_ss = self_stress_free
    if free_ss is None and 0 < n_active <= RANK_TEST_MAX:
        Gc = problem.G[np.nonzero(active)[0]].toarray()
        free_ss = bool(np.linalg.matrix_rank(Gc) == n_active)
    return Isostaticity(n_active, int(loaded.sum()), int(chain.sum()), int(single.sum()),
                        int(rattlers.sum()), ndof, int(balance), free_ss, mechanisms)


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
    target, held = problem.eq3_reference  # the components eq. 3 is an identity for (all but on a floor)
    s_err = float(np.max(np.abs(s - target)[held], initial=0.0)) / ref
    vals = (dual_gap, eq, comp, neg_gap, neg_f, s_err)
    ok = bool(all(np.isfinite(v) and v <= tol for v in vals))
    return Certificate(*map(float, vals), tol, ok,
                       isostaticity(problem, np.asarray(active, bool), self_stress_free))


def stress_from_forces(problem, force) -> np.ndarray:
    """Eq. 3: ``σ = (1/V) Σ f_l |r_l| n_l⊗n_l`` in Voigt order (2-D (σ11, σ22, σ12): on the lattice
    ``(a/A) Σ f_l n_l⊗n_l``)."""
    n = problem.normal
    f = np.asarray(force, dtype=np.float64)
    if problem.length is None and n.shape[1] == 2:
        c = problem.sample.spacing / problem.area
        return c * np.array([f @ (n[:, 0] ** 2), f @ (n[:, 1] ** 2), f @ (n[:, 0] * n[:, 1])])
    w = f * (problem.sample.spacing if problem.length is None else problem.length)
    return (w @ dyads(n)) / problem.area
