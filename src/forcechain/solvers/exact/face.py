"""The optimal face of a set of closed contacts: its self-stresses counted, and its forces of least norm.

For a dual-optimal U with closed contacts C (gap ≤ ``FaceSettings.closed_rtol`` · h_s), every optimal
force field is a point of the face ``{f ≥ 0 : G_Cᵀ f_C = F, f = 0 off C}`` (docs/theory.md, "When the answer
is not unique"). Two tools on it:

* :class:`Stiffness`: the stiffness ``K = (G_C W)ᵀ (G_C W)`` of unit springs on the contacts of C (W the
  unit-norm strain-column weights), factorised by PARDISO's LDLᵀ with pivot perturbation. K is positive
  semidefinite, so an elimination in any order meets a zero pivot for each mechanism of C and for nothing
  else (its pivots are at least its smallest nonzero eigenvalue): the count of perturbed pivots is the
  nullity of G_C, and ``n_self_stresses = |C| − (m − nullity)``. Its solves give the least-norm solution of
  ``G_Cᵀ f = F`` (``f = G_C W x``, ``K x = W F``), the least-squares closure of C, and the row-space test
  ``v ∈ range(G_Cᵀ)`` (``W v ∈ range K``), all refined on the true residual. Without MKL a dense SVD does
  the same up to ``FaceSettings.dense_max_entries`` entries of G_C.
* :func:`least_norm_forces`: the forces of least Euclidean norm on the face, the answer forcechain returns
  wherever the forces are not unique, by a Lawson–Hanson active-set iteration on that face (one
  factorisation of K a round; an isotropic load on equal δ needs one).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...solution import ACTIVE_RTOL
from ..linalg import PardisoError, PardisoFactor, pardiso_available, upper_with_diagonal
from ..settings import FaceSettings, PardisoSettings
from .bordered import strain_weights

__all__ = ["Stiffness", "least_norm_forces"]


class Stiffness:
    """The unit-spring stiffness of a set of contacts ``idx`` (sorted): rank-revealing, and its solves.

    Attributes: ``nullity`` (mechanisms of G_C, None when not counted), ``n_self_stresses``
    (``k − rank G_C``, None when not counted), ``how`` (the factorisation, for messages).
    """

    def __init__(self, problem, idx, *, settings: FaceSettings | None = None,
                 pardiso: PardisoSettings | None = None, w: np.ndarray | None = None, regularize: float | None = None):
        self.problem = problem
        self.idx = np.asarray(idx, dtype=np.int64)
        self.settings = settings or FaceSettings()
        Gc = problem.G[self.idx].tocsr()
        self.k, self.m = Gc.shape
        self.w = strain_weights(Gc, problem.n_strain) if w is None else w
        self.Gw = (Gc @ sp.diags(self.w)).tocsr()
        self.GwT = self.Gw.T.tocsr()
        self._fac = self._dense = None
        self.nullity = None
        if pardiso_available():
            K = (self.GwT @ self.Gw).tocsr()
            if regularize is not None:
                # K + ρ D, D = diag K (its mean where a component has no contact): positive definite, a
                # direction-finding solve (the mechanisms' components long), not a rank test
                dg = K.diagonal()
                K = (K + sp.diags(regularize * np.where(dg > 0, dg, dg.mean() if dg.size else 1.0))).tocsr()
            try:
                self._fac = PardisoFactor(upper_with_diagonal(K), mtype=2 if regularize is not None else -2,
                                          settings=pardiso).factor()
            except PardisoError:
                self._fac = None
        if self._fac is not None:
            if regularize is None:
                self.nullity = self._fac.perturbed_pivots
            self.how = "LDLᵀ of the unit-spring stiffness, pardiso"
        elif self.k * self.m <= self.settings.dense_max_entries:
            # the plain-scipy path: an SVD of the (small) weighted G_C
            u, sv, vt = np.linalg.svd(self.Gw.toarray(), full_matrices=False)
            tol = sv.max(initial=0.0) * max(self.k, self.m) * np.finfo(float).eps
            r = int(np.count_nonzero(sv > tol))
            self._dense = (vt[:r].T, sv[:r], regularize)
            self.nullity = self.m - r
            self.how = "SVD of G_C, dense"
        else:
            self.how = "none (no MKL PARDISO, and G_C too large for a dense SVD)"
        self.n_self_stresses = None if self.nullity is None else int(self.k - (self.m - self.nullity))

    @property
    def available(self) -> bool:
        return self._fac is not None or self._dense is not None

    def _solve(self, b):
        if self._fac is not None:
            return self._fac.solve(b)
        V, sv, rho = self._dense  # K⁺ b on the range of K (regularised: and b's null part over ρ·mean diag)
        lam = sv ** 2
        coef = (V.T @ b) / (lam[:, None] if b.ndim == 2 else lam)
        out = V @ coef
        if rho is not None:
            null = b - V @ (V.T @ b)
            out = out + null / (rho * max(float(lam.mean()) if lam.size else 1.0, 1e-300))
        return out

    def _apply(self, x):
        return self.GwT @ (self.Gw @ x)

    def solve_refined(self, b, rounds: int = 4):
        """``x`` with ``K x ≈ b`` refined on the true residual, and that residual (what of b is not in
        range K: the component along the mechanisms when b is not in the row space)."""
        x = self._solve(b)
        r = b - self._apply(x)
        for _ in range(rounds):
            dx = self._solve(r)
            r_new = b - self._apply(x + dx)
            if not np.linalg.norm(r_new) < np.linalg.norm(r):
                break
            x, r = x + dx, r_new
        return x, r

    def least_norm_forces(self):
        """(f_C (k,), x, relative equilibrium residual): the least-norm solution ``f_C = G_C W x`` of
        ``G_Cᵀ f = F``."""
        F = self.problem.F
        x, _ = self.solve_refined(self.w * F)
        f = self.Gw @ x
        err = float(np.max(np.abs(self.Gw.T @ f / self.w - F) / self.problem.equilibrium_scale, initial=0.0))
        return f, x, err

    def closure(self, U0):
        """``(U, closure residual / h_s)``: U0 plus the least-squares correction closing every contact of C."""
        p = self.problem
        r = p.h0[self.idx] - p.G[self.idx] @ U0
        x, _ = self.solve_refined(self.GwT @ r)
        U = U0 + self.w * x
        res = float(np.max(np.abs(p.h0[self.idx] - p.G[self.idx] @ U), initial=0.0)) / p.gap_scale
        return U, res

    def row_space_residuals(self, V):
        """For the columns v of V (m, r): ``(|W v − K x|, |W v|)``: what of W v is not in range K after
        refinement (zero when v ∈ range G_Cᵀ), and the norm of W v."""
        WV = self.w[:, None] * np.asarray(V, dtype=np.float64).reshape(self.m, -1)
        _, r = self.solve_refined(WV)
        return np.linalg.norm(r, axis=0), np.linalg.norm(WV, axis=0)

    def free(self):
        if self._fac is not None:
            self._fac.free()
            self._fac = None
        self._dense = None


def least_norm_forces(problem, closed, f_start=None, *, settings: FaceSettings | None = None,
                      pardiso: PardisoSettings | None = None):
    """The forces of least norm on the face ``{f ≥ 0 : G_Cᵀ f_C = F, f = 0 off C}``, C = ``closed`` (N,) bool.

    First the least-norm solution of ``G_Cᵀ f_C = F`` on all of C, ``f_C = G_C W x`` (one factorisation of
    the stiffness of C): when it is ≥ 0 it is the answer, its multipliers all zero (an isotropic load on equal
    δ: every contact closed, the forces uniform per direction). Otherwise HiGHS's QP solver (an active-set
    method) finds the support of the least-norm point, up to ``FaceSettings.least_norm_max_contacts``
    contacts, and the least-norm solution on that support, by the stiffness again, makes it exact.
    Measured (periodic 40×46, two-valued δ): from the interior point's 2 185 closed contacts the QP took 0.4 s,
    from HiGHS's vertex with 3 597 closed contacts 2.5 s; both gave the same forces to 2e-13 f_s. (A primal
    active-set method on the stiffness alone does not work here: the multipliers of the contacts it holds at
    zero are not determined where the working set has mechanisms.) ``f_start`` is unused (the face defines
    the point).

    Returns ``(force (N,) or None, stiffness of the answer's working set (the caller frees it), steps, message)``.
    """
    st = settings or FaceSettings()
    fs = problem.force_scale
    tol = ACTIVE_RTOL * fs
    C = np.nonzero(closed)[0]
    stiff = Stiffness(problem, C, settings=st, pardiso=pardiso)
    if not stiff.available:
        return None, stiff, 1, f"no factorisation of the face's stiffness ({stiff.how})"
    fC, _, err = stiff.least_norm_forces()
    if err <= st.equilibrium_rtol and fC.min(initial=0.0) >= -tol:
        force = np.zeros(problem.n_contacts)
        force[C] = np.maximum(fC, 0.0)
        return force, stiff, 1, "the least-norm solution on the closed contacts, all of its forces ≥ 0"
    if C.size > st.least_norm_max_contacts:
        return None, stiff, 1, (f"the least-norm forces need a QP over the {C.size} closed contacts, more than "
                                f"FaceSettings.least_norm_max_contacts = {st.least_norm_max_contacts}")
    from .lp import highs_qp
    rhs = problem.F / fs
    x, status = highs_qp((problem.G[C].T.tocsr() / fs).tocsc(), rhs, rhs, np.zeros(C.size), np.full(C.size, np.inf))
    if x is None:
        return None, stiff, 2, f"HiGHS's QP of the least-norm forces failed ({status})"
    S = C[x * fs > tol]
    stiff.free()
    stiff = Stiffness(problem, S, settings=st, pardiso=pardiso)
    fS, _, err = stiff.least_norm_forces()
    if err > st.equilibrium_rtol or fS.min(initial=0.0) < -tol:
        return None, stiff, 2, (f"the least-norm solution on the QP's support is not a point of the face "
                                f"(residual {err:.2g}, least force {fS.min(initial=0.0) / fs:.2g} f_s)")
    force = np.zeros(problem.n_contacts)
    force[S] = np.maximum(fS, 0.0)
    return force, stiff, 2, f"HiGHS's QP over the {C.size} closed contacts, made exact on its support of {S.size}"
