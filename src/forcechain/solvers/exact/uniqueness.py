"""Whether the answer is unique, and the defined answer where it is not (docs/theory.md, "When the answer is
not unique").

:func:`examine` runs after every exact solve (:func:`forcechain.solvers.finish.finish`). With U dual-optimal and
C its closed contacts, every optimal force field lies on the face ``{f ≥ 0 : G_Cᵀ f_C = F, f = 0 off C}``:

* **Forces.** When the exact solve proved the active set S free of self-stress and C = S, or the closed
  contacts without force join S without a self-stress (through the kept factor, one solve each, or a fresh
  bordered LDLᵀ of C), the face is a point: ``forces_unique`` True, ``n_self_stresses`` 0, at no cost
  beyond those solves. Otherwise the answer becomes the forces of least norm on the face
  (:func:`~.face.least_norm_forces`), whose support's self-stresses are counted by a rank-revealing
  factorisation (:class:`~.face.Stiffness`): more than zero, and the forces are not unique.
* **Strain.** Component j is unique when its gradient (:func:`forcechain.solution.strain_gradient`) lies in
  the row space of G_B, B the support of the forces (then every U of the dual face gives it), which three
  solves with the same factor answer; otherwise its range over the face is computed by
  :func:`~.strain_range.strain_ranges` (LPs on a region of discs), or, where that region is larger than
  ``FaceSettings.range_max_discs`` (or ``range_method`` is "resolve"), left to the front door's re-solves
  (:mod:`forcechain.solvers.sensitivity`): ``strain_pending`` names the components, the note ends in
  :data:`PENDING`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...solution import ACTIVE_RTOL, strain_gradient, strain_names
from ..settings import FaceSettings, PardisoSettings
from .face import Stiffness, least_norm_forces
from .strain_range import strain_ranges

__all__ = ["Uniqueness", "Examined", "examine", "not_examined", "PENDING"]

#: How the last part of a note begins when the strain's range is left to the front door's re-solves.
PENDING = "strain range pending"

@dataclass(frozen=True)
class Uniqueness:
    """What :func:`examine` decided: ``forces_unique`` and ``strain_unique`` (True, False, or None: not decided,
    ``note`` says why), ``n_self_stresses`` (None: not counted), ``strain_range`` ((n_v, 2) [min, max] per
    component of ``Solution.strain``, or None: not computed), ``note`` (how each was decided),
    ``strain_pending`` ((n_v,) bool: the components whose range the front door's re-solves compute, or None)."""

    forces_unique: bool | None
    n_self_stresses: int | None
    strain_unique: bool | None
    strain_range: np.ndarray | None
    note: str
    strain_pending: np.ndarray | None = None


def not_examined(reason: str) -> Uniqueness:
    return Uniqueness(None, None, None, None, reason)


@dataclass(frozen=True)
class Examined:
    """The answer after :func:`examine`: ``force``, ``U``, ``active`` (the least-norm point of the face when the
    forces are not unique, else the exact solve's, unchanged), ``uniqueness``, ``moved`` (True when the forces
    were replaced) and ``how`` (the message part of a replaced answer)."""

    force: np.ndarray
    U: np.ndarray
    active: np.ndarray
    uniqueness: Uniqueness
    moved: bool
    how: str


class _RowSpace:
    """``in_range(V) -> (residual norms, input norms)`` for the columns of V (what of ``W v`` the rows
    of ``W G_B`` do not span) through a bordered solve of B: the U part of ``K⁻¹ [W v; 0]``."""

    def __init__(self, solve, w, m, k):
        self.solve, self.w, self.m, self.k = solve, w, m, k

    def __call__(self, V):
        V = np.asarray(V, dtype=np.float64).reshape(self.m, -1)
        WV = self.w[:, None] * V
        rhs = np.zeros((self.m + self.k, V.shape[1]))
        rhs[:self.m] = WV
        u = self.solve(rhs)[:self.m]  # the U part: what of W v the rows of W G_C do not span
        return np.linalg.norm(u, axis=0), np.linalg.norm(WV, axis=0)


def examine(problem, force, U, active, *, exact, proved: bool, settings: FaceSettings | None = None,
            pardiso: PardisoSettings | None = None) -> Examined | None:
    """Uniqueness of (force, U) on ``active`` and, where the forces are not unique, the least-norm point.

    ``exact``: the :class:`~.solver.ExactSolver` that solved the set (its kept factor serves the tests);
    ``proved``: the set is proved free of self-stress (an exact solve). Returns None when the forces had to be
    moved to the least-norm point and that failed (the caller keeps what it had, undecided)."""
    st = settings or FaceSettings()
    fs, hs = problem.force_scale, problem.gap_scale
    gap = problem.h0 - problem.G @ U
    active = np.asarray(active, dtype=bool)
    closed = active | (gap <= st.closed_rtol * hs)
    extra = np.nonzero(closed & ~active)[0]
    idx = np.nonzero(active)[0]
    if proved:
        unique, how = _closed_join(problem, idx, extra, exact, st)
        if unique:
            row = exact.bordered_solve(idx, fresh=problem.n_dof <= st.fresh_max_unknowns)
            strain = _strain(problem, U, active, row, None, st, maximal=True)
            return Examined(force, U, active, Uniqueness(True, 0, *strain[:2], f"forces unique ({how}); {strain[2]}",
                                                         strain[3]), False, "")
        if unique is None:
            return Examined(force, U, active, Uniqueness(None, 0, None, None, f"forces not decided: {how}"), False, "")
    # the face is not a point, or the set was not proved: the least-norm forces on the face of C
    f_ln, stiff, _, msg = least_norm_forces(problem, closed, force, settings=st, pardiso=pardiso)
    try:
        if f_ln is None:
            return None
        support = f_ln > ACTIVE_RTOL * fs
        S = np.nonzero(support)[0]
        if not np.array_equal(stiff.idx, S):
            stiff.free()
            stiff = Stiffness(problem, S, settings=st, pardiso=pardiso)
        U_ln, closure = stiff.closure(U)
        if closure > st.equilibrium_rtol or stiff.n_self_stresses is None:
            return None
        n_ss = stiff.n_self_stresses
        rest = int(closed.sum()) - S.size
        if n_ss > 0:
            unique, fnote = False, (f"forces not unique: their support carries {n_ss} self-stress(es) "
                                    f"({stiff.how}), the forces of least norm on the optimal face are returned")
        elif rest == 0:
            unique, fnote = True, f"forces unique (no self-stress on the closed contacts, {stiff.how})"
        else:
            unique, fnote = _face_is_a_point(problem, closed, support, st, pardiso)
        if proved and unique is True:
            # the face is the exact solve's point: keep it as it is (its own factor serves the strain test)
            row = exact.bordered_solve(idx, fresh=problem.n_dof <= st.fresh_max_unknowns)
            strain = _strain(problem, U, active, row, None, st, maximal=True)
            return Examined(force, U, active, Uniqueness(True, 0, strain[0], strain[1], f"{fnote}; {strain[2]}",
                                                         strain[3]), False, "")
        strain = _strain(problem, U_ln, support, None, stiff, st, maximal=unique is True)
        how = f"the forces of least norm on the optimal face of the {int(closed.sum())} closed contacts ({msg})"
        return Examined(np.where(support, f_ln, 0.0), U_ln, support,
                        Uniqueness(unique, n_ss, strain[0], strain[1], f"{fnote}; {strain[2]}", strain[3]), True, how)
    finally:
        if stiff is not None:
            stiff.free()


def _closed_join(problem, idx, extra, exact, st: FaceSettings):
    """(unique?, how): whether the closed contacts without force ``extra`` join the proved set ``idx`` without a
    self-stress (True), close one with it (False), or could not be tested at a small cost (None)."""
    if extra.size == 0:
        return True, "no self-stress on the active set, proved by its exact solve; no other contact closed"
    union = np.union1d(idx, extra)
    if extra.size <= st.extension_max_columns:
        # through the kept factor: the Schur complement of the added columns has the inertia of no self-stress
        got = exact.bordered_solve(union, fresh=False)
        if got is not None:
            got[2]()
            return True, (f"the {extra.size} closed contact(s) without force join the active set without a "
                          f"self-stress ({got[3]})")
    if exact.backend != "pardiso":
        if _dense_ok(union.size, problem, st):
            return _dense_join(problem, idx, extra, st)
        return None, (f"{extra.size} closed contact(s) without force; testing them without MKL PARDISO needs a "
                      f"dense SVD of more than FaceSettings.dense_max_entries = {st.dense_max_entries} entries")
    if problem.n_dof > st.fresh_max_unknowns:
        return None, (f"{extra.size} closed contact(s) without force; testing them needs a factorisation of "
                      f"{problem.n_dof} unknowns (above FaceSettings.fresh_max_unknowns = {st.fresh_max_unknowns})")
    got = exact.bordered_solve(union, fresh=True)
    if got is None:
        return False, ""
    got[2]()
    return True, (f"the {extra.size} closed contact(s) without force join the active set without a self-stress "
                  f"({got[3]})")


def _dense_ok(k, problem, st):
    return k * problem.n_dof <= st.dense_max_entries


def _dense_join(problem, idx, extra, st):
    stiff = Stiffness(problem, np.union1d(idx, extra), settings=st)
    try:
        if stiff.n_self_stresses == 0:
            return True, f"the {extra.size} closed contact(s) without force join the active set ({stiff.how})"
        return False, ""
    finally:
        stiff.free()


def _face_is_a_point(problem, closed, support, st: FaceSettings, pardiso=None):
    """(unique?, note) for a face whose least-norm forces have no self-stress although other contacts are
    closed: a point when the closed contacts carry no self-stress either; else an LP, max Σ f over the closed
    contacts outside the support on the face, decides (0: a point)."""
    C = np.nonzero(closed)[0]
    stiff = Stiffness(problem, C, settings=st, pardiso=pardiso)
    try:
        if stiff.n_self_stresses == 0:
            return True, f"forces unique (no self-stress on the {C.size} closed contacts, {stiff.how})"
    finally:
        stiff.free()
    if C.size > st.face_lp_max_contacts:
        return None, (f"forces not decided: the least-norm forces carry no self-stress but the {C.size} closed contacts "
                      f"do; the LP that decides has more than FaceSettings.face_lp_max_contacts = "
                      f"{st.face_lp_max_contacts} contacts")
    from .lp import highs_lp
    fs = problem.force_scale
    out = ~support[C]
    A = (problem.G[C].T.tocsr() / fs).tocsc()
    rhs = problem.F / fs
    x, status = highs_lp(-out.astype(np.float64), A, rhs, rhs, np.zeros(C.size), np.full(C.size, np.inf))
    if x is None:
        return None, f"forces not decided: the LP over the face failed (HiGHS: {status})"
    most = float(x[out].sum())
    if most > 1e-7:
        return False, (f"forces not unique: the optimal face holds forces on {int((x[out] > 1e-9).sum())} closed "
                       f"contact(s) that the least-norm forces leave at zero (an LP over the face)")
    return True, "forces unique (the LP over the face puts no force outside the least-norm support)"


def _strain(problem, U, support, row, stiff, st: FaceSettings, *, maximal: bool = False):
    """(strain_unique, strain_range, note, pending) on the face of the support ``support``, through the bordered
    solve ``row`` or the stiffness ``stiff`` (else a stiffness of its own). ``maximal``: the support is the
    optimal face's largest (the forces are unique), so a gradient outside its row space is a strain that is not
    unique even where its range is not computed. ``pending``: the components left to the re-solves, or None."""
    grad = strain_gradient(problem)
    names = strain_names(problem.dimension)
    S = np.nonzero(support)[0]
    if grad is None:
        if row is not None:
            row[2]()
        return None, None, "strain not decided (a network without direction labels has no strain of eq. 7)", None
    own = None
    if row is None and stiff is None:
        # no bordered factor of the support at hand (the contact-space route solved it): its stiffness, below
        # the size where a factorisation costs a large part of the solve
        if problem.n_dof > st.fresh_max_unknowns:
            return None, None, (f"strain not decided: no factor of the active set at hand, and a factorisation of "
                                f"{problem.n_dof} unknowns is above FaceSettings.fresh_max_unknowns = "
                                f"{st.fresh_max_unknowns}"), None
        own = stiff = Stiffness(problem, S, settings=st)
        if not stiff.available:
            own.free()
            return None, None, f"strain not decided (no factorisation of the active set: {stiff.how})", None
    if stiff is not None:
        in_range = stiff.row_space_residuals
    else:
        solve, w, free, how = row
        in_range = _RowSpace(solve, w, problem.n_dof, S.size)
    try:
        res, ref = in_range(grad)
        unique = res <= st.rowspace_rtol * ref
        strain = grad.T @ U
        if unique.all():
            rng = np.column_stack([strain, strain])
            return True, rng, "strain unique (its gradient is in the row space of the active set)", None
        # the dual face is {U : G U ≤ h0, G_B U = h0_B} for the support B of any optimal forces, so the LPs are
        # exact on it; a component whose gradient is not in the row space of a support that is not the face's
        # largest may still be unique: its range then has no width
        free = ", ".join(c for c, u in zip(names, unique) if not u)
        if st.range_method == "resolve":
            rng, note, oversize = None, "FaceSettings.range_method = 'resolve'", True
        else:
            rng, note, oversize = strain_ranges(problem, U, support, in_range, ~unique, settings=st)
        if rng is None and oversize and st.range_method != "region":
            # left to the front door, which re-solves the problem with the load moved along each gradient
            return (False if maximal else None), None, (f"{PENDING} ({free} outside the row space of the active "
                                                        f"set, the region LPs not used: {note})"), ~unique
        if rng is None:
            if maximal:
                return False, None, f"strain not unique ({free} free on the face; its range not computed: {note})", None
            return None, None, f"strain not decided ({note})", None
        width = rng[:, 1] - rng[:, 0]
        scale = problem.gap_scale / problem.length_scale  # a typical strain (ᾱ/2 on the lattice)
        wide = width > st.range_unique_rtol * scale
        if not wide.any():
            return True, np.column_stack([strain, strain]), (
                "strain unique (the range over the optimal face of the components outside the row space of the "
                f"active set is below FaceSettings.range_unique_rtol: {note})"), None
        free = ", ".join(c for c, u in zip(names, wide) if u)
        return False, rng, f"strain not unique ({free} free on the face: {note})", None
    finally:
        if row is not None:
            row[2]()
        if own is not None:
            own.free()
