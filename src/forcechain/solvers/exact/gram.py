"""The contact-space route of the exact solve: the Gram matrix ``M = G_C W G_Cᵀ`` (k × k).

M is positive definite exactly when C carries no self-stress. It is factorised once by a sparse
Cholesky (:class:`GramSolver`: the dense strain columns by a rank-3 Woodbury update and a 3 × 3 Schur
complement), and that factor preconditions CGLS for the forces and CG for the displacements on the true
residuals. O(n) memory; the first choice without MKL. Its attainable residual is ε·cond(G_C) (≈ 5e-8
at 10⁵ discs), so a least-squares residual below ``ExactSettings.near_carried`` is left to a bordered
(unsquared) solve to decide.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..linalg import PardisoError, cgls, pcg, symmetric_factor
from ..settings import ExactSettings, PardisoSettings
from .bordered import strain_weights
from .lines import complete_lines, pick_rows

__all__ = ["GramSolver", "exact_gram"]


class GramSolver:
    """Solves ``M x = b`` with the contact-space Gram matrix ``M = G_C G_Cᵀ`` (k × k), never formed densely.

    ``G_C = [A_d, A_ε]``: disc columns (sparse) and, for periodic cells and
    walls, three dense strain columns. M = A_dA_dᵀ + A_εA_εᵀ is dense through
    the rank-3 strain term, and A_dA_dᵀ alone is singular (the disc-balanced
    force fields, one per stress the network can carry, are its null space).
    So the rows are split into a set J of three contacts (one per direction)
    and the rest r:

    * ``K_c = A_{d,r} A_{d,r}ᵀ`` (sparse, (k−3) × (k−3)) is factorised by a
      sparse Cholesky (PARDISO or SuperLU);
    * ``M_rr = K_c + A_{ε,r} A_{ε,r}ᵀ`` is applied by the Woodbury formula
      (a 3 × 3 capacitance matrix);
    * the J rows are eliminated by their 3 × 3 Schur complement S_J.

    M is positive definite iff rank G_C = k (no self-stress); the proof is
    that K_c factorises, S_J has a Cholesky factor and is well conditioned.
    A free boundary has no strain columns: J is empty and M = K_c.
    """

    def __init__(self, Gc: sp.csr_matrix, n_strain: int, backend: str, J, pardiso: PardisoSettings | None = None):
        k, m = Gc.shape
        md = m - n_strain
        self.k = k
        self.J = np.asarray(J, dtype=np.int64)
        rest = np.ones(k, dtype=bool)
        rest[self.J] = False
        self.rest = np.nonzero(rest)[0]
        Ad = Gc[:, :md].tocsr()
        Ar = Ad[self.rest]
        Kc = (Ar @ Ar.T).tocsr()
        upper = sp.triu(Kc, format="csr")
        upper.sort_indices()
        self.fac = symmetric_factor(upper, mtype=2, backend=backend, pardiso=pardiso).factor()
        self.ns = n_strain
        self.cond_schur = 1.0
        if n_strain:
            Ae = Gc[:, md:].toarray()
            Ae_r, Ae_J = Ae[self.rest], Ae[self.J]
            AJ = Ad[self.J]
            Y = self.fac.solve(Ae_r)                                   # K_c⁻¹ A_εr
            Cap = np.eye(n_strain) + Ae_r.T @ Y
            self._Y, self._Ae_r, self._Cap = Y, Ae_r, np.linalg.cholesky(0.5 * (Cap + Cap.T))
            MrJ = (Ar @ AJ.T).toarray() + Ae_r @ Ae_J.T                # (k−3, 3)
            MJJ = (AJ @ AJ.T).toarray() + Ae_J @ Ae_J.T
            X = self._Mrr_solve(MrJ)
            SJ = MJJ - MrJ.T @ X
            SJ = 0.5 * (SJ + SJ.T)
            self.SJ_chol = np.linalg.cholesky(SJ)                      # LinAlgError unless SPD
            ev = np.linalg.eigvalsh(SJ)
            self.cond_schur = float(ev[-1] / ev[0]) if ev[0] > 0 else np.inf
            self._MrJ, self._X = MrJ, X

    def _chol_solve(self, L, b):
        return np.linalg.solve(L.T, np.linalg.solve(L, b))

    def _Mrr_solve(self, b):
        z = self.fac.solve(b)
        return z - self._Y @ self._chol_solve(self._Cap, self._Ae_r.T @ z)

    def solve(self, b) -> np.ndarray:
        if not self.ns:
            return self.fac.solve(b)
        x = np.empty_like(b)
        xr0 = self._Mrr_solve(b[self.rest])
        xJ = self._chol_solve(self.SJ_chol, b[self.J] - self._MrJ.T @ xr0)
        x[self.rest] = xr0 - self._X @ xJ
        x[self.J] = xJ
        return x

    def free(self):
        self.fac.free()


def exact_gram(problem, idx, U0, backend, lines=None, *, settings: ExactSettings | None = None,
               pardiso: PardisoSettings | None = None):
    """Contact-space solve of a set with k ≤ m contacts; (f, U, message) or None (caller uses SuperLU).

    ``lines``: :func:`complete_lines` of ``idx`` if at hand."""
    settings = settings or ExactSettings()
    Gc = problem.G[idx].tocsr()
    k, m = Gc.shape
    # Column scaling W: the dense strain columns (entries O(a), norm O(√k)) are scaled to unit
    # norm so that M = G_C W G_Cᵀ is balanced. The exact solutions do not depend on W:
    # f solves G_Cᵀ f = F (consistent) and any dU with G_C dU = r will do.
    ns = problem.n_strain
    w = strain_weights(Gc, ns)
    Gw = (Gc @ sp.diags(np.sqrt(w))).tocsr()
    gram = None
    if ns and lines is None:
        lines = complete_lines(problem, idx)
    for attempt in range(3):
        try:
            gram = GramSolver(Gw, problem.n_strain, backend, pick_rows(problem, idx, attempt, lines), pardiso)
        except (PardisoError, np.linalg.LinAlgError, RuntimeError):
            gram = None
            continue
        if gram.cond_schur <= settings.schur_cond_max:
            break
        gram.free()
        gram = None
    if gram is None:
        return None
    GcT = Gc.T.tocsr()
    try:
        # forces: weighted least squares of G_Cᵀ f = F, f = M⁻¹ G_C W F (exact when C carries F)
        F = problem.F
        fscale = problem.equilibrium_scale
        sw = np.sqrt(w)
        f = gram.solve(Gc @ (w * F))
        f, f_err = cgls(lambda x: sw * (GcT @ x), lambda v: Gc @ (sw * v), gram.solve, sw * F, f, sw * fscale)
        # displacements: W-minimum-norm dU with G_C dU = r, dU = W G_Cᵀ y, M y = r
        r = problem.h0[idx] - Gc @ U0

        def M(y):
            return Gc @ (w * (GcT @ y))
        y, u_err = pcg(M, gram.solve, r, gram.solve(r), maxiter=40, tol=1e-15, scale=problem.gap_scale,
                       true_residual=True)
        dU = w * (GcT @ y)
    finally:
        gram.free()
    if u_err > settings.exact_residual_max:
        return None  # the Gram matrix was too ill-conditioned for its factor to converge: SuperLU decides
    # The closure G_C U = h0_C is consistent whenever M is positive definite, so its convergence shows
    # that the factor is good enough; forces that still leave a residual are then the least-squares
    # answer of an inconsistent G_Cᵀ f = F (C does not carry the load: a wrong set, which the
    # certificate rejects and repair_rounds mends), and SuperLU would only find the same answer slowly.
    carried = f_err <= settings.exact_residual_max
    if not carried and f_err < settings.near_carried and (k <= settings.bordered_max_contacts or backend == "pardiso"):
        return None  # within reach of rounding of cond(G_C): a direct bordered solve (not squared) decides
    if not carried:
        # least squares reached when the normal residual G_C W (F − G_Cᵀ f) vanishes; if it does not,
        # the factor was too poor for CGLS (corner struts, huge force ratios): SuperLU decides
        nres = Gc @ (w * (F - GcT @ f))
        if float(np.abs(nres).max()) > 1e-9 * max(float(np.abs(Gc @ (w * F)).max()), 1e-300):
            return None
    force = np.zeros(problem.n_contacts)
    force[idx] = f
    U = U0 + dU
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(U))):
        return None
    what = "" if carried else f"; the load is not carried by this set (least-squares residual {f_err:.2g})"
    return force, U, (f"exact solve on the active set (Cholesky of G_C G_Cᵀ, {gram.fac.name}; "
                      f"positive definite, so no self-stress{what})")
