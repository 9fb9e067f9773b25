"""The normal matrix ``Gᵀ D G`` of one sample and boundary condition, analysed once.

Shared by the interior point (D = f/(s + ρ f), every iteration) and the viscous dynamics (D = ξ(h), every
step): the pattern, the map from contact weights to the factor's values, and the analysis are built once
per (sample, bc) and serve every load, since G does not depend on the load.
"""
from __future__ import annotations

import copy

import numpy as np
import scipy.sparse as sp

from ...errors import InputError
from ..settings import PardisoSettings
from .factor import resolve_backend, symmetric_factor
from .krylov import pcg

__all__ = ["NormalEquations"]


class NormalEquations:
    """The normal matrix ``Gᵀ D G`` of one sample and boundary condition, analysed once.

    Holds the sparsity pattern of the whole matrix (upper triangle, CSR): the
    disc block ``K = G_dᵀ D G_d``, sparse like a 2-D stiffness, and, for the
    boundary conditions with a strain (periodic, walls), its three dense
    columns ``B = G_dᵀ D G_ε`` and the 3 × 3 block ``G_εᵀ D G_ε``, so that one
    factorisation and one solve serve each step. A sparse map ``P`` gives
    ``K.data = P @ D`` (no Python loop); B and the 3 × 3 block are two dense
    products. The analysis (PARDISO's METIS ordering, or SuperLU) is done once:
    the same object serves every load on the same (sample, bc), since G does
    not depend on the load.

    The strain columns are kept inside the matrix rather than eliminated by a 3 × 3 Schur complement of the
    disc block, whose ``K⁻¹ B`` costs a three-column solve every iteration (0.59 s against 0.74 s per
    factorisation at 316 × 316).

    Memory: O(N) — P has at most 10 entries per contact, B is m_d × 3, the
    factor is that of a 2-D stiffness matrix.

    Parameters
    ----------
    problem : the Problem (its G).
    backend : "auto" (PARDISO, else SuperLU), "pardiso", "superlu", or "cholmod" (on request: the viscous
        solver's optional back end).
    threads : PARDISO's threads (None: its thread policy).
    single : analyse and factorise the whole matrix in single precision (PARDISO only): a preconditioner,
        each :meth:`solve` refined by conjugate gradients.
    pardiso : :class:`~forcechain.solvers.settings.PardisoSettings` of its factors.
    """

    def __init__(self, problem, backend: str = "auto", threads: int | None = None, single: bool = False,
                 pardiso: PardisoSettings | None = None):
        G = problem.G.tocsr()
        N, m = G.shape
        ns = problem.n_strain
        md = m - ns
        self.N, self.m, self.md, self.ns = N, m, md, ns
        self.backend = resolve_backend(backend, ("cholmod",)) if backend == "cholmod" else resolve_backend(backend)
        self.pardiso = pardiso
        Gd = G[:, :md].tocsr()
        Gd.sum_duplicates()
        Gd.eliminate_zeros()
        Gd.sort_indices()
        self.Gd = Gd
        self.GdT = Gd.T.tocsr()
        self.Ge = G[:, md:].toarray() if ns else np.zeros((N, 0))
        # the disc of each disc unknown (the parts a dropped contact's row is split into, :meth:`reduced`)
        free = problem.disc_dof >= 0
        self._dof_disc = np.empty(md, dtype=np.int64)
        self._dof_disc[problem.disc_dof[free]] = np.nonzero(free)[0]
        self.kept = None  # the contacts whose rows the matrix holds exactly (None: all, see :meth:`reduced`)
        #: the whole matrix's elimination order of the disc unknowns (perm[new] = old; PARDISO's METIS, else
        #: None), which the exact finish's bordered LDLᵀ of every active set reuses (exact.bordered.bordered_keys)
        self.disc_order = None
        # a single-precision factor (PARDISO only): a preconditioner, each solve refined by CG
        self.single = bool(single) and self.backend == "pardiso"
        # pattern of K and the map D -> K.data, from the pairs of entries of each row of G_d
        cnt = np.diff(Gd.indptr)
        row_e = np.repeat(np.arange(N), cnt)
        rep = cnt[row_e]
        e1 = np.repeat(np.arange(Gd.nnz), rep)
        start = np.repeat(np.cumsum(rep) - rep, rep)
        e2 = Gd.indptr[row_e[e1]] + (np.arange(e1.size) - start)
        c1, c2 = Gd.indices[e1], Gd.indices[e2]
        up = c1 <= c2
        e1, e2, c1, c2 = e1[up], e2[up], c1[up], c2[up]
        key = c1.astype(np.int64) * md + c2
        del c1, c2, start, rep
        ukey, pos = np.unique(key, return_inverse=True)
        P = sp.csr_matrix((Gd.data[e1] * Gd.data[e2], (pos, row_e[e1])), shape=(ukey.size, N))
        del e1, e2, key, pos, row_e
        self._layout(ukey // md, ukey % md, P, threads)

    def reduced(self, keep, threads: int | None = None) -> "NormalEquations":
        """The same operators (``G``, ``Gᵀ``), a sparser matrix: the rows of the contacts outside ``keep`` (N,
        bool) lose their couplings between two discs (``IPMSettings.reduce_min_unknowns``). A contact l touching c
        discs adds, instead of ``D_l gᵀ g``, the same term without its blocks between two different discs and
        with each disc's own block ``D_l g_pᵀ g_p`` counted c times: that is ⪰ the exact term (Cauchy–Schwarz),
        so the matrix M ⪰ Gᵀ D G, equal to it but for those contacts, and M is a sound preconditioner for the
        conjugate gradients of :meth:`solve`. Its strain couplings stay exact: the strain columns are dense in
        the pattern anyway. (Measured at 316 × 316, isotropic, the systems of four iterations: with the strain
        counted as one more part, 10 conjugate-gradient steps left strain residuals of 3e-12–8e-8 of |F_ε|,
        against 4e-15–5e-13, and disc residuals 3–4× as large.) The pattern is that of this matrix less the
        entries between two discs that only dropped contacts couple (no new pairing of G's entries), analysed
        again; call :meth:`free` on the result."""
        if self.kept is not None:
            raise InputError(f"reduced() is taken of the whole normal matrix, and this one is reduced already "
                             f"({100 * self.kept.mean():.0f} % of the contacts kept): call it on the matrix it came from")
        keep = np.asarray(keep, dtype=bool)
        out = copy.copy(self)  # the operators shared; the matrix's own attributes are set below and by _layout
        Gd, md = self.Gd, self.md
        # c: the parts of each contact, its distinct discs (a row's columns are sorted, a disc's dofs adjacent)
        disc = self._dof_disc[Gd.indices]
        new_part = np.ones(Gd.nnz, dtype=bool)
        new_part[1:] = disc[1:] != disc[:-1]
        new_part[Gd.indptr[:-1][np.diff(Gd.indptr) > 0]] = True
        c = np.bincount(np.repeat(np.arange(self.N), np.diff(Gd.indptr)), weights=new_part, minlength=self.N)
        # the disc pattern's entries (row, col), in the order of P's rows
        counts = np.diff(self.upper.indptr)[:md] - self.ns
        rows = np.repeat(np.arange(md), counts)
        cols = self.upper.indices[self._disc_pos]
        within = self._dof_disc[rows] == self._dof_disc[cols]  # an entry inside one disc's block
        P = self.P
        p_row = np.repeat(np.arange(P.shape[0]), np.diff(P.indptr))
        held = keep[P.indices]
        live = held | within[p_row]  # a dropped contact keeps only its terms inside its discs' blocks
        entry = within | (np.bincount(p_row[held], minlength=P.shape[0]) > 0)
        n_red = int(entry.sum())
        index = np.cumsum(entry) - 1
        scale = np.where(held, 1.0, c[P.indices])
        indptr = np.concatenate([[0], np.cumsum(np.bincount(index[p_row[live]], minlength=n_red))])
        P_red = sp.csr_matrix((P.data[live] * scale[live], P.indices[live], indptr), shape=(n_red, self.N))
        del p_row, held, live, scale, index, within
        out.kept = keep
        out.single = False
        out._layout(rows[entry], cols[entry], P_red, threads)
        return out

    def _layout(self, rows, cols, P, threads):
        """The whole upper triangle (disc pattern ``(rows, cols)``, sorted, its values ``P @ D``; each disc row
        followed by the ns strain columns, then the strain block's rows), its maps and analysed factor."""
        md, ns, m = self.md, self.ns, self.m
        self.P = P
        counts = np.bincount(rows, minlength=md)
        indptr = np.zeros(md + 1, dtype=np.int64)
        np.cumsum(counts, out=indptr[1:])
        diag_pos = np.nonzero(rows == cols)[0]
        if diag_pos.size != md:
            raise InputError(f"{md - diag_pos.size} disc degree(s) of freedom touch no contact: the problem is singular")
        full_counts = np.concatenate([counts + ns, np.arange(ns, 0, -1)])
        full_indptr = np.zeros(m + 1, dtype=np.int64)
        np.cumsum(full_counts, out=full_indptr[1:])
        k = np.arange(cols.size)
        self._disc_pos = full_indptr[rows] + (k - indptr[rows])
        self._b_pos = (full_indptr[:md, None] + counts[:, None] + np.arange(ns)).ravel()
        iu, ju = np.triu_indices(ns)
        self._c_index = (iu, ju)
        self._c_pos = full_indptr[md + iu] + (ju - iu)
        full_cols = np.empty(full_indptr[-1], dtype=np.int64)
        full_cols[self._disc_pos] = cols
        full_cols[self._b_pos] = np.tile(np.arange(md, m), md)
        full_cols[self._c_pos] = md + ju
        self._diag_pos = np.concatenate([self._disc_pos[diag_pos], self._c_pos[iu == ju]])
        self.upper = sp.csr_matrix((np.zeros(full_cols.size), full_cols, full_indptr), shape=(m, m))
        del k, full_cols, diag_pos
        self._analyse(threads)

    def _analyse(self, threads):
        """A new factor of ``self.upper``'s pattern, in the precision ``self.single`` says, analysed; for the whole
        matrix (PARDISO), its METIS order of the disc unknowns kept as :attr:`disc_order`."""
        whole = self.kept is None and self.backend == "pardiso"
        self.factor = symmetric_factor(self.upper, mtype=2, backend=self.backend, threads=threads, single=self.single,
                                       return_ordering=whole, pardiso=self.pardiso)
        if whole:
            perm = self.factor.perm.astype(np.int64)
            self.disc_order = perm[perm < self.md]
        self.n_factorizations = 0

    def double(self, threads: int | None = None) -> "NormalEquations":
        """The same matrix with a double-precision factor (a new analysis of the same pattern); call :meth:`free`
        on the result. For a whole matrix analysed in single precision once the iteration needs more."""
        out = copy.copy(self)
        out.single = False
        out._analyse(threads)
        return out

    @property
    def diagonal_positions(self) -> np.ndarray:
        """Positions of the diagonal entries in the upper triangle's values (the order of ``self.upper``)."""
        return self._diag_pos

    @property
    def cg_refined(self) -> bool:
        """Whether :meth:`solve` refines by conjugate gradients (a reduced matrix, or a single-precision factor),
        which stop at the caller's tolerance, rather than to rounding."""
        return self.kept is not None or self.single

    def assemble(self, D) -> np.ndarray:
        """The upper triangle's values (in the order of ``self.upper``) of ``Gᵀ D G`` for contact weights D (N,),
        or of the reduced matrix (:meth:`reduced`)."""
        data = np.empty(self.upper.nnz)
        data[self._disc_pos] = self.P @ D
        if self.ns:  # the strain couplings, exact in a reduced matrix too
            DGe = D[:, None] * self.Ge
            data[self._b_pos] = (self.GdT @ DGe).ravel()
            data[self._c_pos] = (self.Ge.T @ DGe)[self._c_index]
        return data

    def assemble_factor(self, D, regularization: float) -> None:
        """Factorise ``Gᵀ D G + R`` for contact weights D (N,), ``R = regularization · diag``."""
        data = self.assemble(D)
        data[self._diag_pos] *= 1.0 + regularization
        self.factor.factor(data)
        self.n_factorizations += 1

    def solve_regularised(self, rhs):
        """Solve ``(Gᵀ D G + R) dU = rhs`` (m,) with the current factorisation (R the regularisation)."""
        return self.factor.solve(rhs)

    def factor_values(self, data) -> None:
        """Factorise the matrix whose upper-triangle values (in the order of ``self.upper``) are ``data``."""
        self.factor.factor(data)
        self.n_factorizations += 1

    def solve(self, D, rhs, refine: int = 1, atol: float = 0.0, scale=1.0, cg_iterations: int = 10):
        """Solve ``(Gᵀ D G) dU = rhs``: the regularised solve, then up to ``refine`` steps of iterative
        refinement against the unregularised matrix (so that the regularisation does not leave a
        primal residual ``R dU`` behind; along the nearly free motions it has no effect).

        The residual ``rhs − Gᵀ D G dU`` of this equation is exactly the primal residual that the
        step leaves behind (Gᵀ df − r_p), so refinement stops once it is below ``atol`` or below 1e-15 of
        ``rhs``, whichever is larger. The conjugate gradients measure each entry relative to ``scale`` (a
        number or (m,)): the interior point passes the primal residual's, 1 on the discs and |F_ε| on the
        strain rows (unscaled, the strain rows, 10⁵ times larger, held the conjugate gradients to their cap
        where the disc rows had met the tolerance).

        On a reduced matrix (:meth:`reduced`), or with a single-precision factor, the refinement is by
        conjugate gradients preconditioned by the factor, at most ``cg_iterations`` of them when ``refine`` is
        nonzero, none otherwise: the stationary iteration stalls there (docs/benchmarks.md,
        "ipm.reduced_cg_iterations")."""
        dU = self.solve_regularised(rhs)
        if not refine:
            return dU
        if not self.cg_refined:
            scale = 1.0  # the stationary refinement of the whole double matrix measures unscaled, to rounding
        stop = max(1e-15 * max(float(np.abs(rhs / scale).max()), 1e-300), atol)
        if self.cg_refined:
            return pcg(lambda x: self.GT(D * self.G(x)), self.solve_regularised, rhs, dU, maxiter=cg_iterations,
                       tol=stop, scale=scale)[0]
        last = np.inf
        for _ in range(refine):
            res = rhs - self.GT(D * self.G(dU))
            err = float(np.abs(res).max())
            if err <= stop or err > 0.5 * last:  # converged, or refinement no longer pays
                break
            last = err
            dU = dU + self.solve_regularised(res)
        return dU

    def G(self, U):
        """G U (N,)."""
        out = self.Gd @ U[:self.md]
        if self.ns:
            out += self.Ge @ U[self.md:]
        return out

    def GT(self, f):
        """Gᵀ f (m,)."""
        if not self.ns:
            return self.GdT @ f
        return np.concatenate([self.GdT @ f, self.Ge.T @ f])

    def free(self):
        self.factor.free()

