"""From an active set to the exact equilibrium (the paper's isostatic solve, section 4).

Given the set C of force-carrying contacts (k of them), the forces solve
``G_Cᵀ f_C = F`` and the displacements close every contact of C,
``G_C U = h0_C``. The active network has mechanisms (discs held on one lattice
line slide sideways, rattlers, floppy groups, and on a free boundary discs
balanced by a lattice-aligned load with fewer contacts), so no square system
in U is solved. U0 (the approximate displacements of whichever method found
C) keeps the undetermined motions where that method left them.

Three exact routes, one answer (:class:`ExactSolver`):

1. *Bordered LDLᵀ* (first choice with MKL, :func:`~.bordered.exact_bordered_ldl`): a factorisation of
   ``[[I, G_Cᵀ W], [W G_C, 0]]`` without perturbed pivots and of inertia (m, k) proves rank G_C = k; nothing
   is squared. Its factor is kept, and nearby sets are solved through it (:mod:`.update`).
2. *Contact space* (first choice without MKL, :func:`~.gram.exact_gram`): the Gram matrix ``G_C W G_Cᵀ``,
   positive definite exactly when C carries no self-stress; O(n) memory.
3. *Bordered LU* (last resort, :func:`~.bordered.exact_superlu`): SuperLU on the bordered matrix, in the
   LDLᵀ's order where PARDISO is available.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..linalg import resolve_backend
from ..settings import ExactSettings, PardisoSettings
from .bordered import bordered_factor, bordered_matrix, exact_bordered_ldl, exact_superlu, strain_weights
from .gram import exact_gram
from .lines import complete_lines
from .update import BorderedBase

__all__ = ["ExactSolver", "exact_on_active_set"]


def exact_on_active_set(problem, active, U0, *, permc_spec: str | None = None, backend: str = "auto",
                        settings: ExactSettings | None = None):
    """Exact (f, U) on the active set C; returns (force, U, message), force None on failure.

    The equations are ``G_Cᵀ f_C = F`` (m equations, k = |C| unknowns) and
    ``G_C U = h0_C`` (k equations, m unknowns). Both are solved through the
    contact-space Gram matrix ``M = G_C G_Cᵀ`` (k × k), positive definite
    exactly when rank G_C = k, i.e. C carries no self-stress:

    * ``f_C = M⁻¹ G_C F`` — the least-squares solution of ``G_Cᵀ f = F``,
      exact when the load is carried by C;
    * ``U = U0 + G_Cᵀ M⁻¹ r`` with ``r = h0_C − G_C U0`` — the minimum-norm
      correction closing every contact of C, so that the undetermined motions
      (rattlers, sideways slides of line discs, other mechanisms) stay where
      U0 put them.

    M is applied through one sparse Cholesky factorisation (see
    :class:`~.gram.GramSolver`: the dense strain columns are handled by a rank-3
    Woodbury update and a 3 × 3 Schur complement), used as the preconditioner
    of CGLS (forces) and CG (displacements) on the true residuals, which brings
    both answers to rounding even when cond(M) = cond(G_C)² is near 1/ε. This is
    the same solution as the bordered system ``[[I, G_Cᵀ], [G_C, 0]]`` (whose
    Schur complement is −M) in O(n) memory. When k > m the set carries a
    self-stress (by counting) and None is returned. If the factorisation
    fails, SuperLU on the bordered matrix decides, as before.

    ``backend``: ``"auto"`` (PARDISO when MKL loads, else SuperLU),
    ``"pardiso"`` or ``"superlu"``; ``permc_spec`` is SuperLU's ordering of the
    bordered matrix (None: ``BORDERED_METIS`` with PARDISO, else ``settings.superlu_ordering``, by whether there
    are strain columns).
    """
    with ExactSolver(problem, backend=backend, permc_spec=permc_spec, reuse=False, settings=settings) as exact:
        return exact(active, U0)


class ExactSolver:
    """Exact solves (:func:`exact_on_active_set`) on a sequence of nearby active sets of one problem.

    With ``reuse`` (and PARDISO), the bordered LDLᵀ of the first set solved by it
    is kept, and a later set of more than ``settings.update_min_contacts`` contacts that differs from it by
    at most ``update_max_border`` contacts (at most ``update_max_columns`` of them not seen in earlier
    calls) is solved through that factor and the Schur complement of its changes
    (:class:`~.update.BorderedBase`): what the mending rounds need, one
    factorisation for all its rounds instead of one per round. A set that is too
    far, or whose update fails its checks, is solved afresh and, if it is that
    large, becomes the base; smaller sets leave the first factor in place, which
    :meth:`independent_extension` uses at every size. Use as a context manager
    (or call :meth:`close`) to free the kept factor.

    ``quick`` (PARDISO only): a set whose bordered LDLᵀ loses a pivot in the first choice of J is given up at
    once, without the other two choices, the contact-space route or SuperLU: for a set an interior point
    offers before it has settled (``IPMSettings.early_mu``), which its next iterations replace if it is wrong
    (at 10⁶ discs such a set took three factorisations of 50 s and 26 s in the contact-space route).

    ``disc_order``: an elimination order of the disc unknowns for every bordered LDLᵀ (perm[new] = old; the
    whole normal matrix's METIS order, :attr:`forcechain.solvers.linalg.NormalEquations.disc_order`), instead of
    METIS on each set (see :func:`~.bordered.bordered_keys`).

    ``settings``: :class:`~forcechain.solvers.settings.ExactSettings`; ``pardiso``: the settings of its factors.
    """

    def __init__(self, problem, *, backend: str = "auto", permc_spec: str | None = None, reuse: bool = True,
                 quick: bool = False, disc_order: np.ndarray | None = None, settings: ExactSettings | None = None,
                 pardiso: PardisoSettings | None = None):
        self.problem = problem
        self.settings = settings or ExactSettings()
        self.pardiso = pardiso
        self.quick = quick
        self.disc_order = disc_order
        self.backend = resolve_backend(backend)
        self.permc_spec = permc_spec
        self.reuse = reuse and self.backend == "pardiso"
        self._base = None
        self.updates = 0  # solves done through the kept factor
        #: whether the last solve's route proved its set free of self-stress (the bordered LDLᵀ's inertia, its
        #: updates', the contact-space Cholesky); SuperLU's LU of a singular bordered matrix can still return an
        #: answer that closes the set and balances the load (a periodic 16×18 cell of two-valued δ: a set of 359
        #: contacts with a self-stress, its forces 0.094 f_s from another point of the same optimal face)
        self.proved = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def independent_extension(self, active, candidates) -> np.ndarray:
        """Contacts of ``candidates`` (in order of priority) that can join ``active`` without a self-stress, when
        the kept factor is that of ``active`` (:meth:`~.update.BorderedBase.independent`); else an empty array."""
        idx = np.nonzero(np.asarray(active, dtype=bool))[0]
        if self._base is None or not np.array_equal(self._base.idx, idx):
            return np.zeros(0, dtype=np.int64)
        return self._base.independent(candidates)

    def bordered_solve(self, idx, *, fresh: bool = True):
        """``(solve, w, free, how)`` for the bordered matrix ``[[I, G_Cᵀ W], [W G_C, 0]]`` of the set ``idx``
        (sorted): ``solve(rhs)`` for rhs (m + k, r), its column weights w, ``free()`` to call when done.

        Through the kept factor when it is that of ``idx`` or of a nearby set (the Schur complement of the
        changes, :meth:`~.update.BorderedBase.solver`); else, with ``fresh``, a factorisation of its own (the
        bordered LDLᵀ with PARDISO; SuperLU's LU without, up to ``settings.bordered_max_contacts`` contacts).
        None when there is no such solve (the bordered matrix is singular: a self-stress)."""
        idx = np.asarray(idx, dtype=np.int64)
        base = self._base
        if base is not None:
            if np.array_equal(base.idx, idx):
                return base.fac.solve, base.w, (lambda: None), "the kept bordered LDLᵀ"
            got = base.solver(idx)
            if got is not None:
                return got[0], base.w, (lambda: None), "the kept bordered LDLᵀ and the Schur complement of the changes"
        if not fresh or idx.size == 0 or idx.size > self.problem.n_dof:
            return None
        if self.backend == "pardiso":
            got = bordered_factor(self.problem, idx, disc_order=self.disc_order, settings=self.settings,
                                  pardiso=self.pardiso)
            if got is None:
                return None
            fac, _, _, w = got
            return fac.solve, w, fac.free, "a bordered LDLᵀ of its own"
        if idx.size > self.settings.bordered_max_contacts:
            return None
        Gc = self.problem.G[idx].tocsr()
        w = strain_weights(Gc, self.problem.n_strain)
        try:
            lu = spla.splu(bordered_matrix((Gc @ sp.diags(w)).tocsr()).tocsc(),
                           permc_spec=self.settings.superlu_ordering(bool(self.problem.n_strain)))
        except RuntimeError:
            return None
        return lu.solve, w, (lambda: None), "a bordered LU of its own (SuperLU)"

    def close(self):
        if self._base is not None:
            self._base.free()
            self._base = None

    def __call__(self, active, U0):
        """Exact (force, U, message) on the set ``active`` (N,) bool from ``U0``; force None when no route
        solves it (the message says why)."""
        problem = self.problem
        st = self.settings
        active = np.asarray(active, dtype=bool)
        idx = np.nonzero(active)[0]
        U0 = np.asarray(U0, dtype=np.float64)
        self.proved = False
        if idx.size == 0:
            return None, U0, "empty active set"
        name = self.backend
        if idx.size > problem.n_dof:
            return None, U0, (f"active set carries a self-stress ({idx.size} active contacts > "
                              f"{problem.n_dof} degrees of freedom)")
        if self._base is not None and idx.size > st.update_min_contacts:
            out = self._base.solve(idx, U0)
            if out is not None:
                self.updates += 1
                self.proved = True
                return out
        out = None
        # the complete lattice lines of the set, once for every route that picks J (lines.pick_rows)
        lines = complete_lines(problem, idx) if problem.n_strain else None
        if name == "pardiso":
            # a set too small for updates leaves the first set's factor in place (for independent_extension)
            keep = self.reuse and (self._base is None or idx.size > st.update_min_contacts)
            out = exact_bordered_ldl(problem, idx, U0, keep=keep, lines=lines, orders=1 if self.quick else 3,
                                     disc_order=self.disc_order, settings=st, pardiso=self.pardiso)
            if out is not None and keep:
                self.close()
                self._base = BorderedBase(problem, idx, out[3], out[4], st)
                out = out[:3]
            if out is None and self.quick:
                return None, U0, ("no exact solve on this set in a quick try: the bordered LDLᵀ in the first choice "
                                  "of J gave no proof of rank (a self-stress, or a J that a thorough try would change)")
        if out is None:
            out = exact_gram(problem, idx, U0, name, lines=lines, settings=st, pardiso=self.pardiso)
        if out is not None:
            self.proved = out[0] is not None
            return out
        if name == "pardiso" and idx.size > st.bordered_metis_max_contacts:
            # SuperLU's LU of the bordered matrix in the METIS order takes minutes at 10⁶ discs, and the mending
            # rounds or an interior point's later sets would call it again and again: give up on this set
            return None, U0, (f"no exact solve on this set: the bordered LDLᵀ lost a pivot and the contact-space "
                              f"route did not converge ({idx.size} contacts; SuperLU is not tried above "
                              f"{st.bordered_metis_max_contacts})")
        return exact_superlu(problem, idx, problem.G[idx], U0, self.permc_spec, backend=name, lines=lines, settings=st,
                             pardiso=self.pardiso)
