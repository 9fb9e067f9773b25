"""Structure-aware primal–dual interior-point solver of P1/P2 (issue 4).

The LP pair (THEORY.md §2), in scaled units (forces by f_s = max_k |F_k|,
lengths by h_s = mean h0, so that every quantity below is O(1)):

    P2:  min h0·f  s.t.  Gᵀ f = F,  f ≥ 0          (N contacts, m unknowns U)
    P1:  max F·U   s.t.  G U + s = h0,  s ≥ 0       (s: the gaps)

Mehrotra's predictor–corrector method follows the central path
``f_l s_l = μ``. Each Newton step solves the normal equations

    (Gᵀ D G) dU = r_p − Gᵀ(r_c/s − D r_d),   D = diag(f/s),

whose matrix is sparse like a 2-D elastic stiffness (Gᵀ D G is the stiffness
of springs of stiffness f_l/s_l on every contact), except for the three
strain columns (periodic cells, walls), which couple every contact. Those
three columns are dense; they are kept inside the sparse matrix (its last
three rows and columns, which the fill-reducing ordering puts last), so that
the whole ``Gᵀ D G`` is factorised once per iteration (sparse Cholesky,
symbolic analysis once per sample and boundary condition) and each Newton
solve is one triangular solve. An earlier version eliminated them by a 3 × 3
Schur complement of the disc block; its ``K⁻¹ B`` cost a three-column solve
every iteration (measured: 0.74 s against 0.59 s per factorisation at
316 × 316).

Gauge and regularisation. With every D_l > 0 the whole lattice is a rigid
spring network, so K is positive definite once the rigid motions are pinned
(periodic: disc 0; pressure: three components; walls: none needed). Near the
optimum D spans ~1/μ (closing contacts) to ~μ (opening ones): rattlers are
held only by opening contacts and a disc on a straight chain only sideways
by them, so K is numerically semidefinite there and the Cholesky of an
unregularised K can break down (a pivot lost to rounding). K is therefore
factorised as ``K + R``, ``R = regularization · diag K`` (relative, so that
weak force chains are not swamped; 1e-14 is well above rounding, 1e-16), and
each corrector solve is followed by one step of iterative refinement against
the unregularised matrix, so that R leaves no primal residual behind (only the
nearly free motions, which are not unique anyway, keep its imprint). If a
factorisation still fails, R is raised a hundredfold and it is retried.
Measured: R = 1e-11·max diag K (an absolute shift) lost weak chains (f ≈ 0.007
f_s) and gave wrong active sets on 40×40 cells; the relative form did not.

Proximal term. Each iteration solves the step of min h0·f + ρ/2 |f − f_k|² (f_k the
current iterate, ``proximal`` ρ = 1e-8 scaled): the Newton equations become

    (Gᵀ D G) dU = r_p − Gᵀ((r_c − f r_d)/(s + ρ f)),   D = diag(f/(s + ρ f)),
    df = (r_c − f r_d)/(s + ρ f) + D G dU,   ds = r_d − G dU + ρ df,

so that no weight exceeds 1/ρ. The term vanishes at f = f_k, and the iteration
moves f_k with f (a proximal-point method), so the optimum is unchanged; the
residual it leaves in s is the next iteration's dual residual. Without it the
weights of closing contacts grow like 1/μ, and a motion held only by weak
contacts next to much stiffer ones (the slide of a whole closed lattice row)
is lost to rounding in the factor (``PROXIMAL``).

Iteration. Mehrotra's predictor–corrector, then up to ``correctors`` Gondzio
centrality correctors (one extra solve each, kept only when they lengthen the
step; −20 % iterations measured), separate primal and dual step lengths.
Start: the uniform field f_l = b_k, which satisfies ``Gᵀ f = F`` exactly, with
U = 0 (s = h0 > 0), shifted to balance the products (Mehrotra's shift).

Reduced normal matrices (large samples). Near the optimum about 60 % of the
contacts are open (f/s → 0): their terms of Gᵀ D G are negligible, yet they set
the cost of its factor, whose fill depends on the pattern, not on the values
(measured at 10⁶ discs: 28–32 s for the whole matrix, 7.5 s with the open
contacts' rows left out). From ``REDUCE_MIN_UNKNOWNS`` unknowns on, once enough
contacts are open, a reduced matrix M is factorised instead: each open contact
loses its coupling between its two discs (its disc blocks, weighted, and its
strain couplings stay), so that M ⪰ Gᵀ D G and its pattern is that of the other
contacts (:meth:`NormalEquations.reduced`, analysed anew each time
the open set has grown or a dropped contact closes). G and Gᵀ stay exact, so
every step satisfies the dual and complementarity equations exactly; the primal
one is solved by conjugate gradients on Gᵀ D G preconditioned by M, and what
they leave is the next iteration's primal residual. The exact solve and the
certificate do not depend on any of this.

Single precision (large samples). From ``SINGLE_MIN_UNKNOWNS`` unknowns on, the
whole matrix, which serves until the first reduced one, is analysed and
factorised in single precision (PARDISO ``iparm[27] = 1``: 11.5–13.1 s against
19.5–24.9 s at 10⁶ discs), and its solves are refined by the same conjugate
gradients. A float32 factor of a matrix this ill-conditioned is a poor solver
(stationary refinement gains a factor of about 8 a step at 10⁶) but a good
preconditioner. If the whole matrix is still in use below ``SINGLE_MU``, it is
analysed again in double precision.

Termination. The iteration stops as soon as the active set is clear: every
contact is decided by ``f_l/s_l`` being far above or below 1 (strict
complementarity), or μ < ``EARLY_MU`` with few contacts undecided (below
``EARLY_MAX_UNKNOWNS`` unknowns only); then the exact solve on that set and the
certificate are done by :func:`forcechain.solvers.highs.finish`. A set offered before every contact is
decided gets a quick try (one choice of J, mending rounds on a budget of a few
iterations' time, ``EARLY_MENDING_ITERATIONS``), and a thorough one if the
iteration settles on it. If the certificate fails, the set widened by its
undecided contacts and the sets of the last iterations are tried, and the
iteration resumes from where it stopped. Only a set proved free of self-stress
ends the iteration; one certified from the iterate alone is held until the
iteration ends.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from threadpoolctl import ThreadpoolController

from ..certificate import CERTIFICATE_TOL
from ..errors import InputError
from .finalize import ExactSolver, PardisoError, resolve_backend, symmetric_factor
from .highs import finish

__all__ = ["solve_ipm", "solve_load_sweep", "NormalEquations", "WarmStart", "BIAXIAL_RATIOS", "biaxial_stresses"]

#: A sweep restarts each load from the previous load's iterate where μ (scaled) first fell below this.
WARM_MU = 1e-1
#: ... but only when the direction forces F_k change by at most this fraction from one load to the next
#: (measured: −25 % iterations for 5 % steps, +10 % to +100 % for the paper's seven biaxial loads).
WARM_MAX_CHANGE = 0.1

#: ρ of the primal proximal term (scaled units): each iteration minimises h0·f + ρ/2 |f − f_k|², f_k its own
#: iterate, so that the weights become D = f/(s + ρ f) ≤ 1/ρ (module docstring). Without it, a lattice line
#: all of whose contacts close (a whole row under σ11/σ22 = 10) gets weights ~1/μ on its contacts, while its
#: rigid slide along itself is held only by the weak contacts at its discs: the factor of Gᵀ D G loses that
#: motion, and the primal residual, on the row's discs and uniform along it, rose from 1e-9 to 7e-7 (periodic
#: 112 × 112, seed 2, from μ = 4e-6 on) while μ fell to 1e-22. The set it converged to missed two chains of
#: 8.3e-5 and 3.5e-5 f_s; it failed, and so did its mending, and method="auto" fell back to HiGHS (138 s).
#: Measured there (ρ: seconds, iterations, result): 0: 11.2 s, 36, failed; 1e-10: 3.7 s, 25, certified after
#: 4 rounds; 1e-9: 2.4 s, 25, HiGHS's set at once; 1e-8: 3.0 s, 28, HiGHS's set at once; 1e-7: 4.0 s, 28,
#: certified after 1 round. At 316 × 316 (seed 2) under the same load 0 failed in 154 s, 1e-8 certified in
#: 46 s (worst residual 7.7e-14). 1e-8 left the iteration counts of the seven-load sweep, of the walls and
#: pressure hexagons (60 rings) and of a pressure block 120 × 140 as they were, and took the isotropic
#: 316 × 316 cell from a near-optimal set (6.0e-9) to an exact one (2.5e-14) in the same time. At 10⁶ discs
#: (same machine, same day) it cost time: ρ = 0 certified a near-optimal set (4.8e-9) in 1 368 s, 9.6 GB, after
#: one finish; 1e-8 the exact set (1.5e-13) in 2 012 s, 12.0 GB, after three (the interior points alike)
PROXIMAL = 1e-8

#: After the first active set found at μ < 1e-12 that fails its certificate (even once mended), at
#: most this many more iterations: measured on the free-boundary blocks that fail, the primal residual has stalled by then
#: (the rest of an 80-iteration budget only cost time before the HiGHS fallback).
AFTER_FAIL_ITERATIONS = 10

#: When the set of the last iterations fails its certificate (even once mended), the distinct sets
#: f/s > 1 of the last HISTORY_SETS iterations with μ below HISTORY_MU are tried too, newest first,
#: each from its own iterate. Measured on a walls hexagon p = 40 (seed 1): the sets at μ = 7e-8 and
#: 2e-9 were exactly HiGHS's; then a weak structure of 12 contacts (2e-4 f_s each) opened while the
#: primal residual stalled near 2e-7, and no later set carried the load.
HISTORY_MU = 1e-6
HISTORY_SETS = 4

#: The exact solve is first tried as soon as μ (scaled) is below EARLY_MU with at most a fraction
#: EARLY_UNDECIDED of the contacts, and at most EARLY_UNDECIDED_MAX contacts, undecided, not only
#: once every contact is decided. Measured on a periodic 316×316 cell (seed 1): the set of iteration
#: 29 (μ = 1.3e-10, 191 of 299 568 undecided) certified; the iterations after it dropped a straight
#: chain of 18 contacts carrying 4.8e-4 f_s (μ = 4e-14: the normal equations no longer resolve it),
#: so that waiting for "all decided" cost two iterations and a failed set (39 s of 90 s). The cap
#: in number: on the 1000×1000 cell the set of iteration 36 (μ = 1.5e-10, 2 466 undecided) was
#: wrong in about 680 contacts (178 forces ≤ 0, 503 overlaps after its exact solve, 103 s), that
#: of iteration 37 in about a dozen; each exact solve there costs six interior-point iterations.
EARLY_MU = 1e-9
EARLY_UNDECIDED = 2e-3
EARLY_UNDECIDED_MAX = 500
#: Such an early try is a quick one (:class:`ExactSolver` ``quick``: one choice of J), and its mending rounds stop
#: once they have taken as long as this many interior-point iterations (the median so far): a wrong early set is
#: replaced by the next iterations' for less. Measured at 10⁶ discs (about 20 s an iteration): the early sets of
#: iterations 38 (372 undecided) and 39 (64 undecided) failed after 211 s (three choices of J, then the
#: contact-space route) and 756 s (five mending rounds); that of iteration 40 (11 undecided) certified in 70 s.
#: After one early try has failed, the next sets wait for the iteration to settle: measured there (25 s an
#: iteration that day), the quick tries of iterations 38 and 39 failed after about 100 s each (one factorisation
#: each, a lost pivot), and the set of iteration 40, settled, certified.
EARLY_MENDING_ITERATIONS = 4
#: No early tries from this many unknowns on: the iteration waits until it has settled. The proximal term
#: (PROXIMAL) keeps the weak chains that early tries were first made for, and at these sizes a failed try costs
#: several iterations. Measured with the reduced normal matrices (same code, same day; early tries on / off):
#: 1000 × 1000, isotropic: 849.5 s (bench_solvers.py) and 851.9 s against 793.5 s, 41 iterations each, the same
#: exact set (bench_solvers.py an hour later: 748.0 s); the early set of iteration 39 (368 undecided) failed after
#: 58–61 s in both runs with them. 316 × 316: isotropic 41.9 s, 28 iterations, against 36.0 s, 30 iterations, the
#: same exact set; σ11/σ22 = 10 (seed 2) 70.1 s, 53 iterations, a near-optimal set (5.7e-10) against 66.3 s,
#: 55 iterations, the exact one (7.8e-14).
#: Every sample of the default campaign is below it.
EARLY_MAX_UNKNOWNS = 100_000
#: The iteration has settled once every contact is decided, or μ is below SETTLE_MU (LARGE_SETTLE_MU from
#: EARLY_MAX_UNKNOWNS unknowns on), or it has stalled below μ = 1e-8. The contacts still undecided at μ are
#: those with f and s both below about √μ; at 10⁶ discs a set that misplaces one costs an exact solve that
#: fails (60–180 s), against about 8 s for one more iteration. Measured at 1000 × 1000 (isotropic): the set of
#: iteration 40 (μ < 1e-13, 13 undecided) lost a pivot in its LDLᵀ (a self-stress), and it, its widened set and
#: the set of iteration 39 failed after 171, 129 and 177 s. With this rule the next run (its iteration 40 alike:
#: μ = 4.6e-14, 20 undecided) went on to iteration 41 (μ = 6.4e-16, 5 undecided), whose set was exact.
SETTLE_MU = 1e-13
LARGE_SETTLE_MU = 1e-15

#: Without a kept factor of the failed set (whose Schur complement picks the undecided contacts that close no
#: self-stress), it is retried widened by all its undecided contacts only when there are at most this many: each
#: one beyond those the set misses adds a self-stress. Measured: 2 undecided at n = 12 544 (σ11/σ22 = 3) were the
#: missing chain; 70 at 160×160 (1.3 s) and 293 at 1000×1000 (176 s) gave sets with a self-stress.
WIDEN_MAX_UNDECIDED = 32

#: From this many unknowns on, the interior point factorises reduced normal matrices (module docstring, "Reduced
#: normal matrices"): once a fraction REDUCE_MIN_DROP of the contacts is open (f/s < REDUCE_OPEN), their rows are
#: replaced by their disc blocks (:meth:`NormalEquations.reduced`, a new analysis), and again each time REDUCE_MIN_DROP
#: more have opened or a dropped one has closed up to f/s > REDUCE_READMIT. Measured (periodic cells, isotropic load,
#: same runs, a noisy machine): 112 × 112 (2.5e4 unknowns, REDUCE_OPEN 1e-3) 3.4–3.5 s against 3.2–3.5 s, one more
#: iteration; 316 × 316 60–62 s against 76 s, the same set; 1000 × 1000: factorisations of 21–25, 11–13 and 7–9 s
#: with 85, 67 and 52 % of the contacts kept, against 28–32 s for the whole matrix; each new analysis 28–36 s
#: (13–17 s on a faster machine since the pattern is taken from the whole one's).
REDUCE_MIN_UNKNOWNS = 100_000
REDUCE_MIN_DROP = 0.15
#: ... open: f/s below this (scaled). Measured at 316 × 316: at 1e-2 the first reduction comes four iterations earlier
#: than at 1e-3 (iteration 10 against 14), and the iteration count is the same (28 against 29, 29 unreduced); at 10⁶
#: 1 252 s, 41 iterations (with conjugate gradients) against 1 312 s, 49 iterations (1e-3, refinement only).
#: Session 18 (a quiet machine, the whole-order finish): under anisotropic loads the 1e-2 reductions cost
#: iterations. At 1000 × 1000, σ11/σ22 = 10, 1e-2 **failed uncertified** (80 iterations, μ falling 2–5 % a step from
#: iteration 40, 60 000 contacts undecided, worst residual 2.8e-4 after 1 156 s), and 3e-3 certified exactly
#: (1.1e-13) in 486 s, 57 iterations, 9.3 GB. Isotropic: 329 s against 306 s, 42 iterations both. At 316 × 316
#: (seconds, 1e-2 → 3e-3): σ11/σ22 = 10, 32.0 → 19.4 (47 → 41 iterations; unreduced 40, 20.2 s); 3, 19.1 → 16.6;
#: 0.361, 25.7 → 19.9; isotropic 15.7 → 15.5.
REDUCE_OPEN = 3e-3
REDUCE_READMIT = 3e-2
#: On a reduced matrix each corrector's solve is refined by at most this many conjugate-gradient steps (on Gᵀ D G,
#: preconditioned by the reduced factor; :meth:`NormalEquations.solve`), stopped once the residual is below
#: REDUCED_CG_TOL · μ. Without them, at REDUCE_OPEN = 1e-2 on 316 × 316, the primal residual stalled near 1e-4 and the
#: iteration had not converged after 45 iterations (28 with them).
REDUCED_CG_ITERATIONS = 10
REDUCED_CG_TOL = 1e-1

#: From this many unknowns on (with PARDISO, and where reduced matrices are used), the whole normal matrix is
#: analysed and factorised in single precision: its factor is a preconditioner, and each corrector's solve is
#: refined by the conjugate gradients of the reduced matrices (REDUCED_CG_ITERATIONS, REDUCED_CG_TOL). Once μ is
#: below SINGLE_MU with the whole matrix still in use, it is analysed again in double precision. Measured at
#: 1000 × 1000 (isotropic, two instrumented runs one after the other, same code otherwise; docs/benchmarks.md,
#: session 15): the ten whole-matrix iterations took 13.8–17.9 s each against 22.8–27.9 s (factorisations 12.2
#: against 21.5 s on average), with 5–11 solves each against 5–6; 41 and 42 iterations, the same exact set; the
#: primal residuals of iterations 1–10 within 3× of the double ones. At 316 × 316, 25.1 s against 27.1 s, 30
#: iterations each, the same set.
SINGLE_MIN_UNKNOWNS = 100_000
SINGLE_MU = 1e-4

#: σ11/σ22 of the paper's seven biaxial loads (σ12 = 0, σ11 + σ22 = 2).
BIAXIAL_RATIOS = (0.361, 0.5, 2.0 / 3.0, 1.0, float(np.sqrt(3.0)), 3.0, 10.0)


def biaxial_stresses(ratios=BIAXIAL_RATIOS, trace: float = 2.0) -> list[tuple[float, float, float]]:
    """Stresses (σ11, σ22, 0) with σ11/σ22 = r and σ11 + σ22 = ``trace``."""
    return [(trace * r / (1 + r), trace / (1 + r), 0.0) for r in ratios]


@functools.cache
def _openblas():
    """numpy's and scipy's OpenBLAS pools (found once: the scan of the loaded libraries costs ~1 ms a solve)."""
    return ThreadpoolController().select(internal_api="openblas")


def _version(backend: str) -> str:
    from .. import __version__
    return f"forcechain-ipm {__version__} ({backend})"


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

    Measured (periodic cells, two threads): with the strain columns inside the
    matrix, one factorisation costs 0.59 s at 316 × 316 against 0.74 s for the
    disc block and its 3 × 3 Schur complement (whose ``K⁻¹ B`` is a three-column
    solve, 0.12 s there, five one-column solves), and each solve is one solve.

    Memory: O(N) — P has at most 10 entries per contact, B is m_d × 3, the
    factor is that of a 2-D stiffness matrix.
    """

    def __init__(self, problem, backend: str = "auto", threads: int | None = None, single: bool = False):
        G = problem.G.tocsr()
        N, m = G.shape
        ns = problem.n_strain
        md = m - ns
        self.N, self.m, self.md, self.ns = N, m, md, ns
        self.backend = resolve_backend(backend)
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
        #: None), which the exact finish's bordered LDLᵀ of every active set reuses (finalize._bordered_keys)
        self.disc_order = None
        # a single-precision factor (PARDISO; SINGLE_MIN_UNKNOWNS): a preconditioner, each solve refined by CG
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
        bool) lose their couplings between two discs (see :data:`REDUCE_MIN_UNKNOWNS`). A contact l touching c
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
            raise ValueError(f"reduced() is taken of the whole normal matrix, and this one is reduced already "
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
                                       return_ordering=whole)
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

    def solve(self, D, rhs, refine: int = 1, atol: float = 0.0, scale=1.0):
        """Solve ``(Gᵀ D G) dU = rhs``: the regularised solve, then up to ``refine`` steps of iterative
        refinement against the unregularised matrix (so that the regularisation does not leave a
        primal residual ``R dU`` behind; along the nearly free motions it has no effect).

        The residual ``rhs − Gᵀ D G dU`` of this equation is exactly the primal residual that the
        step leaves behind (Gᵀ df − r_p), so refinement stops once it is below ``atol`` or below 1e-15 of
        ``rhs``, whichever is larger. The conjugate gradients measure each entry relative to ``scale`` (a
        number or (m,)): the interior point passes the primal residual's, 1 on the discs and |F_ε| on the
        strain rows. (Measured at 316 × 316: unscaled, the strain rows, 10⁵ times larger, held the conjugate
        gradients to their cap where the disc rows had met the tolerance. With the scale and exact strain
        couplings (:meth:`reduced`): 313 solves against 350 for the same 30 iterations; under σ11/σ22 = 10,
        44–48 iterations against 56–60; at 10⁶ discs the single-precision whole-matrix phase 111 s against
        139 s.)

        On a reduced matrix (:meth:`reduced`), or with a single-precision factor (SINGLE_MIN_UNKNOWNS), the
        refinement is by conjugate gradients preconditioned by the factor, at most ``REDUCED_CG_ITERATIONS`` of
        them when ``refine`` is nonzero, none otherwise: the stationary
        iteration stalls there (measured: the primal residual of a 10⁶-disc cell rose from 5e-8 to 1e-5 with
        the first reduced matrix, and the iteration took 49 iterations instead of 40)."""
        dU = self.solve_regularised(rhs)
        if not refine:
            return dU
        if not self.cg_refined:
            scale = 1.0  # the stationary refinement of the whole double matrix measures unscaled, to rounding
        stop = max(1e-15 * max(float(np.abs(rhs / scale).max()), 1e-300), atol)
        if self.cg_refined:
            return self._pcg(D, rhs, dU, REDUCED_CG_ITERATIONS, stop, scale)
        last = np.inf
        for _ in range(refine):
            res = rhs - self.GT(D * self.G(dU))
            err = float(np.abs(res).max())
            if err <= stop or err > 0.5 * last:  # converged, or refinement no longer pays
                break
            last = err
            dU = dU + self.solve_regularised(res)
        return dU

    def _pcg(self, D, rhs, x, iterations, stop, scale=1.0):
        """Conjugate gradients on ``(Gᵀ D G) x = rhs`` from x, preconditioned by this matrix's factor (reduced, or
        single-precision), until ``max |r / scale| <= stop``."""
        r = rhs - self.GT(D * self.G(x))
        if float(np.abs(r / scale).max()) <= stop:
            return x
        z = self.solve_regularised(r)
        d = z
        rz = float(r @ z)
        for _ in range(iterations):
            Kd = self.GT(D * self.G(d))
            dKd = float(d @ Kd)
            if not dKd > 0.0:
                break
            a = rz / dKd
            x = x + a * d
            r = r - a * Kd
            if float(np.abs(r / scale).max()) <= stop:
                break
            z = self.solve_regularised(r)
            rz, rz_old = float(r @ z), rz
            d = z + (rz / rz_old) * d
        return x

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


def _max_step(x, dx):
    """The largest α with x + α dx ≥ 0, for x > 0 (an interior iterate): 1 / max(−dx/x), inf if dx ≥ 0.

    One division and one reduction, no masks: 10 ms against 87 ms for ``min(−x[dx<0] / dx[dx<0])`` at
    3 × 10⁶ contacts, where each iteration takes it 4–8 times. A zero entry of x (not an interior point)
    falls back to the masked form."""
    with np.errstate(divide="ignore", invalid="ignore"):
        low = float(np.min(dx / x))
    if low != low:  # nan: 0/0 somewhere
        neg = dx < 0
        return float(np.min(-x[neg] / dx[neg])) if neg.any() else np.inf
    return np.inf if low >= 0.0 else -1.0 / low


def _progress_bar(progress, total, desc):
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    if progress is False:
        return None
    return tqdm(total=total, desc=desc, unit="it", leave=False, delay=0 if progress else 3.0,
                bar_format="{desc}: {n_fmt} it [{elapsed}] {postfix}")


@dataclass(frozen=True)
class WarmStart:
    """An interior iterate (scaled f and U, with the scales they were made with) to start a nearby problem from."""

    f: np.ndarray
    U: np.ndarray
    force_scale: float
    gap_scale: float


def _uniform_forces(problem) -> np.ndarray:
    """The uniform field f_l = b_k, b_k = (N/3) F_k/|C_k|: exactly ``Gᵀ f = F`` for every BC (THEORY.md §3)."""
    b = (problem.n_contacts / 3.0) * problem.direction_force_target / problem.direction_counts
    return b[problem.contact_dir - 1]


def solve_ipm(problem, *, tol: float = CERTIFICATE_TOL, max_iter: int = 80, backend: str = "auto",
              regularization: float = 1e-14, step_factor: float = 0.99, decide_ratio: float = 1e3,
              correctors: int = 2, proximal: float = PROXIMAL,
              threads: int | None = None, start=None, normal_equations: NormalEquations | None = None,
              progress=None, _snapshot: dict | None = None):
    """Solve P1/P2 of ``problem`` by the structure-aware interior-point method; a certified :class:`Solution`.

    Parameters
    ----------
    problem : Problem.
    tol : certificate tolerance (relative residuals).
    max_iter : cap on interior-point iterations (each: one sparse factorisation and 3–8 solves).
    backend : sparse Cholesky: "auto" (PARDISO when MKL loads, else SuperLU), "pardiso", "superlu".
    threads : PARDISO's OpenMP threads (None: ``finalize.default_threads``: all cores from a million
        unknowns on, below that the cores that other processes leave idle).
    regularization : r of the regularised normal matrix ``K + r·diag K`` (see the module docstring).
    step_factor : fraction of the step to the boundary of f ≥ 0, s ≥ 0 taken each iteration.
    decide_ratio : a contact is decided once ``f/s`` (scaled) is above this or below its inverse;
        the exact solve is attempted when every contact is decided.
    correctors : at most this many Gondzio centrality correctors per iteration (one solve each,
        kept only when they lengthen the step).
    proximal : ρ of the primal proximal term ``ρ/2 |f − f_k|²`` (scaled units; f_k the iterate), which
        bounds every weight ``D = f/(s + ρ f)`` by 1/ρ (see the module docstring); 0 turns it off.
    start : optional starting point from a nearby problem with the same G and h0: a
        :class:`WarmStart` (an interior iterate, as :func:`solve_load_sweep` passes) or a
        (force, U) pair of a solution, pulled into the interior. None: the uniform field.
    normal_equations : a :class:`NormalEquations` of the same sample and bc to reuse its analysis.
    progress : True, False, or None (a tqdm bar on stderr once the solve takes more than 3 s).

    Returns
    -------
    Solution with method "ipm"; ``iterations`` counts interior-point iterations, ``trajectory``
    holds per iteration μ, the primal and dual residuals, the number of undecided contacts, the step
    length and ("kept") the fraction of contacts whose rows the normal matrix held exactly.
    """
    t0 = time.perf_counter()
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise InputError(f"max_iter = {max_iter!r} must be an integer ≥ 1, e.g. 80")
    if not (0.0 < step_factor < 1.0):
        raise InputError(f"step_factor = {step_factor!r} must lie in (0, 1), e.g. 0.99")
    if not (regularization >= 0.0 and np.isfinite(regularization)):
        raise InputError(f"regularization = {regularization!r} must be a finite number ≥ 0, e.g. 1e-14")
    if not (isinstance(correctors, (int, np.integer)) and correctors >= 0):
        raise InputError(f"correctors = {correctors!r} must be an integer ≥ 0, e.g. 2")
    if not (decide_ratio > 1.0):
        raise InputError(f"decide_ratio = {decide_ratio!r} must be > 1, e.g. 1000")
    if not (proximal >= 0.0 and np.isfinite(proximal)):
        raise InputError(f"proximal = {proximal!r} must be a finite number ≥ 0, e.g. {PROXIMAL:g}")
    own = normal_equations is None
    ne = NormalEquations(problem, backend, threads, single=_single(problem)) if own else normal_equations
    if ne.N != problem.n_contacts or ne.m != problem.n_dof:
        raise InputError("normal_equations belong to another sample or boundary condition: build them from this problem")
    try:
        # numpy's OpenBLAS only sees N × 3 products and 3 × 3 solves here: its threads would only spin
        # against PARDISO's (measured at n = 10⁴: 4.5 s with them, 2.8 s without). MKL's count is left alone
        with _openblas().limit(limits=1):
            return _run(problem, ne, tol, max_iter, regularization, step_factor, decide_ratio, correctors,
                        start, progress, t0, _snapshot, proximal)
    finally:
        if own:
            ne.free()


def _single(problem) -> bool:
    """Whether the whole normal matrix of ``problem`` is factorised in single precision (SINGLE_MIN_UNKNOWNS)."""
    return problem.n_dof >= max(SINGLE_MIN_UNKNOWNS, REDUCE_MIN_UNKNOWNS)


def _run(problem, ne, tol, max_iter, reg, eta, decide_ratio, correctors, start, progress, t0, snapshot=None,
         prox=PROXIMAL):
    fs, hs = problem.force_scale, problem.gap_scale
    h0 = problem.h0 / hs
    F = problem.F / fs
    N = ne.N
    f_unif = _uniform_forces(problem) / fs
    if start is None:
        f = f_unif.copy()
        U = np.zeros(ne.m)
    elif isinstance(start, WarmStart):
        f = start.f * (start.force_scale / fs)
        U = start.U * (start.gap_scale / hs)
    else:
        f_prev = np.asarray(start[0], dtype=np.float64) / fs
        U = 0.9 * np.asarray(start[1], dtype=np.float64) / hs
        f = 0.5 * f_prev + 0.5 * f_unif
    s = h0 - ne.G(U)
    # push into the interior and balance the products (Mehrotra's shift)
    f = np.maximum(f, 1e-3 * max(float(f.mean()), 1.0))
    s = np.maximum(s, 1e-3)
    shift = 0.5 * float(f @ s)
    f += shift / s.sum()
    s += shift / f.sum()
    traj = {"mu": [], "primal": [], "dual": [], "undecided": [], "step": [], "kept": []}
    bar = _progress_bar(progress, max_iter, f"ipm {problem.sample.label}")
    it = 0

    def report(status):
        """The finishing steps on the bar: an exact solve or a mending round can take minutes at 10⁶ discs."""
        if bar is not None:
            bar.set_postfix_str(f"it {it}: {status}")
    sol = None
    attempts = 0
    first_fail = None
    last_cand = None
    last_quick = False  # last_cand had only an early, quick try (no choice of J but the first, mending on a budget)
    early_failed = False  # an early try has failed: the next sets wait for the iteration to settle
    last_msg = "iteration cap reached before the active set was clear"
    history = []   # (iteration, μ, set f/s > 1, f, U) of the last iterations with μ < HISTORY_MU, distinct sets
    tried = set()  # sets already certified in vain
    history_tried = False
    it_seconds = []  # wall time of each iteration (the budget of an early try's mending rounds)
    held = []  # a Solution certified from the iterate alone, its set not proved free of self-stress (exact_or_hold)

    def exact_or_hold(sol):
        """True for a Solution certified through an exact solve (its set proved free of self-stress). One that
        only the iterate's own (f, U) certified is held, the iteration goes on, and it is returned only if no
        exact one follows. Measured in the default campaign: a pressure hexagon p = 40 (seed 13) was certified
        that way at iteration 17 (worst residual 1.9e-9, 5 contacts of 2e-6 f_s closing a self-stress, N* = 6 161),
        where iteration 18 gives the exact set (N* = 6 156, 1e-13)."""
        if not sol.success:
            return False
        if sol.certificate.isostaticity.self_stress_free is True:
            return True
        if not held:
            held.append(sol)
        return False

    def history_sets():
        return [(mask, f_h, U_h, f"that of iteration {it_h} (μ = {mu_h:.1e}) is used")
                for it_h, mu_h, mask, f_h, U_h in reversed(history)]

    def try_sets(alternatives, it, exact=None, budget=None):
        """Certify each set not tried yet, from its own iterate; the first Solution that passes, or None."""
        for mask, f_a, U_a, how in alternatives:
            if mask.tobytes() in tried:
                continue
            tried.add(mask.tobytes())
            sol_a = finish(problem, np.where(mask, f_a, 0.0) * fs, U_a * hs, "ipm", t0, it, _version(ne.backend),
                           tol, f"interior point: the set of iteration {it} failed, {how}",
                           trajectory=_traj_arrays(traj), active=mask, exact=exact, report=report, budget=budget)
            if exact_or_hold(sol_a):
                return sol_a
        return None
    mat = ne  # the normal matrix factorised: ne's, or a reduced one (REDUCE_MIN_UNKNOWNS)
    reduce_on = ne.m >= REDUCE_MIN_UNKNOWNS
    early_on = ne.m < EARLY_MAX_UNKNOWNS  # sets offered before the iteration has settled (EARLY_MU)
    settle_mu = SETTLE_MU if early_on else LARGE_SETTLE_MU  # settled below this μ even with contacts undecided
    # primal residual per entry relative to its own scale: 1 (= f_s) on the discs, |F| on the strains
    p_scale = np.ones(ne.m)
    if ne.ns:
        p_scale[ne.md:] = max(float(np.abs(F[ne.md:]).max()), 1e-300)
    try:
        while it < max_iter:
            if first_fail is not None and it - first_fail >= AFTER_FAIL_ITERATIONS:
                break  # iterating on past a failed set rarely helps (the primal residual has stalled)
            it += 1
            t_it = time.perf_counter()
            if reduce_on:
                open_ = f < REDUCE_OPEN * s
                if mat.kept is None:
                    rebuild = open_.mean() >= REDUCE_MIN_DROP
                else:
                    rebuild = (open_.mean() - 1.0 + mat.kept.mean() >= REDUCE_MIN_DROP
                               or bool(np.any(~mat.kept & (f > REDUCE_READMIT * s))))
                if rebuild:
                    if mat is not ne:
                        mat.free()  # before the new analysis: at 10⁶ discs each factor holds gigabytes
                    mat = ne
                    try:
                        mat = ne.reduced(~open_, getattr(ne.factor, "threads", None))
                    except (PardisoError, RuntimeError) as exc:  # the whole matrix still serves
                        reduce_on = False
                        warnings.warn(f"interior point: no reduced normal matrix at iteration {it} ({exc}); "
                                      "the whole one is used", RuntimeWarning, stacklevel=2)
            mu = float(f @ s) / N
            if mat is ne and ne.single and (mu < SINGLE_MU or not reduce_on):
                mat = ne.double(getattr(ne.factor, "threads", None))  # late iterations need a double factor
            r_p = F - ne.GT(f)
            r_d = h0 - ne.G(U) - s
            s_prox = s + prox * f
            D = f / s_prox
            factored = False
            for boost in (1.0, 1e2, 1e4):  # a pivot lost to rounding: retry with a larger regularisation
                try:
                    mat.assemble_factor(D, max(reg, 1e-16) * boost)
                    factored = True
                    break
                except (PardisoError, np.linalg.LinAlgError, RuntimeError) as exc:
                    last_msg = f"normal equations could not be factorised at iteration {it} ({exc})"
            if not factored:
                break

            # the primal error a direction may leave behind: none on the whole double matrix (refinement to rounding);
            # where conjugate gradients refine (a reduced matrix, a single factor), which would otherwise run to their
            # cap, a fraction of μ
            atol = REDUCED_CG_TOL * mu if mat.cg_refined else 0.0

            def direction(r_c, refine, residuals=True):
                rp, rd = (r_p, r_d) if residuals else (0.0, 0.0)
                w = (r_c - f * rd) / s_prox
                rhs = rp - ne.GT(w)
                dU = mat.solve(D, rhs, refine, atol, p_scale)
                GdU = ne.G(dU)
                df = w + D * GdU
                ds = rd - GdU + prox * df
                return df, dU, ds

            df_a, dU_a, ds_a = direction(-f * s, 0)
            ap = min(1.0, _max_step(f, df_a))
            ad = min(1.0, _max_step(s, ds_a))
            mu_aff = float((f + ap * df_a) @ (s + ad * ds_a)) / N
            sigma = (mu_aff / mu) ** 3
            df, dU, ds = direction(sigma * mu - f * s - df_a * ds_a, 3)
            ap = min(1.0, _max_step(f, df))
            ad = min(1.0, _max_step(s, ds))
            # Gondzio's centrality correctors: aim at a longer step by pulling the complementarity
            # products of the trial point back into [β_lo σμ, β_hi σμ]; keep a corrector only if it pays
            for _ in range(correctors):
                tp, td = min(1.0, 1.5 * ap + 0.1), min(1.0, 1.5 * ad + 0.1)
                v = (f + tp * df) * (s + td * ds)
                target = np.clip(v, 0.1 * sigma * mu, 10.0 * sigma * mu)
                r_c = np.maximum(target - v, -10.0 * sigma * mu)
                cf, cU, cs = direction(r_c, 0, residuals=False)
                nf, nU, ns_ = df + cf, dU + cU, ds + cs
                nap, nad = min(1.0, _max_step(f, nf)), min(1.0, _max_step(s, ns_))
                if min(nap, nad) < 1.01 * min(ap, ad) + 0.01:
                    break
                df, dU, ds, ap, ad = nf, nU, ns_, nap, nad
            ap = min(1.0, eta * ap)
            ad = min(1.0, eta * ad)
            f = f + ap * df
            U = U + ad * dU
            s = s + ad * ds
            ratio = f / s
            if snapshot is not None and "point" not in snapshot and float(f @ s) / N < snapshot["mu"]:
                snapshot["point"] = WarmStart(f.copy(), U.copy(), fs, hs)
            undecided = int(np.count_nonzero((ratio < decide_ratio) & (ratio > 1.0 / decide_ratio)))
            prim = float(np.max(np.abs(F - ne.GT(f)) / p_scale))
            dual = float(np.abs(h0 - ne.G(U) - s).max())
            for key, val in (("mu", float(f @ s) / N), ("primal", prim), ("dual", dual),
                             ("undecided", undecided), ("step", min(ap, ad)),
                             ("kept", 1.0 if mat.kept is None else float(mat.kept.mean()))):
                traj[key].append(val)
            it_seconds.append(time.perf_counter() - t_it)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"mu={traj['mu'][-1]:.1e} undecided={undecided}")
            mu_now = traj["mu"][-1]
            if mu_now < HISTORY_MU:
                now = ratio > 1.0
                if not history or not np.array_equal(history[-1][2], now):
                    history.append((it, mu_now, now, f.copy(), U.copy()))
                    del history[:-HISTORY_SETS - 1]
            stalled = len(traj["mu"]) > 3 and mu_now > 0.5 * traj["mu"][-4]
            early = (early_on and mu_now < EARLY_MU and undecided <= min(EARLY_UNDECIDED * N, EARLY_UNDECIDED_MAX)
                     and not early_failed)
            settled = undecided == 0 or mu_now < settle_mu or (stalled and mu_now < 1e-8)
            if settled or early:
                cand = ratio > 1.0
                # an early set tried quickly gets its thorough try once the iteration has settled on it. Measured in
                # the default campaign: three walls hexagons (p = 15–30) whose early set needed mending otherwise
                # iterated on to AFTER_FAIL_ITERATIONS (13 → 24 iterations) before the final finish mended it
                again = settled and last_quick
                if last_cand is not None and np.array_equal(cand, last_cand) and not again:
                    if first_fail is None and mu_now < 1e-12:
                        # converged onto a set that already failed (found at a larger μ): the count of
                        # AFTER_FAIL_ITERATIONS starts here too. Measured at n = 12 544, σ11/σ22 = 3: the set
                        # of iteration 21 (μ = 2e-11) failed, μ then fell to 1e-21 with the same set while the
                        # primal residual grew from 1e-7 to 1e-2, up to the cap of 80 iterations
                        first_fail = it
                    if settled and not history_tried:  # the same set, now settled: the earlier sets' turn
                        history_tried = True
                        sol_a = try_sets(history_sets(), it)
                        if sol_a is not None:
                            return sol_a
                    continue  # the same set already failed its certificate: iterate on
                attempts += 1
                last_cand, last_quick = cand, not settled
                f0 = np.where(cand, f, 0.0) * fs
                # before the iteration has settled: a quick try, its mending rounds on a budget
                # (EARLY_MENDING_ITERATIONS); cand's factor also serves its widened set
                budget = None if settled else EARLY_MENDING_ITERATIONS * float(np.median(it_seconds))
                with ExactSolver(problem, backend=ne.backend, quick=not settled, disc_order=ne.disc_order) as exact:
                    sol = finish(problem, f0, U * hs, "ipm", t0, it, _version(ne.backend), tol,
                                 f"interior point{' (warm start)' if start is not None else ''}: "
                                 f"active set clear after {it} iterations", trajectory=_traj_arrays(traj), exact=exact,
                                 report=report, budget=budget)
                    if exact_or_hold(sol):
                        return sol
                    last_msg = sol.message
                    tried.add(cand.tobytes())
                    early_failed = early_failed or not settled
                    # then the set widened by the undecided contacts: a weak structure the set misses is often among
                    # them; its exact solve gives the extra contacts' forces, and repair_rounds drops those ≤ 0.
                    # Measured at n = 12 544 under σ11/σ22 = 3 (seed 1): the set of iteration 21 missed a chain of 2
                    # contacts of 4.6e-5 f_s (equilibrium residual 1.2e-8, just above the certificate's 1e-8) that the
                    # mending rounds did not find (HiGHS then took 138 s); its 2 undecided contacts were that chain
                    # (4.8 s in all). Only those undecided contacts join that close no self-stress with the set and
                    # those of larger f/s (ExactSolver.independent_extension, through cand's kept factor); without
                    # that factor, all of them, if at most WIDEN_MAX_UNDECIDED
                    pool = np.nonzero((ratio > 1.0 / decide_ratio) & ~cand)[0]
                    pool = pool[np.argsort(-ratio[pool], kind="stable")]
                    join = exact.independent_extension(cand, pool) if pool.size else pool
                    wide = cand.copy()
                    if join.size:
                        wide[join] = True
                        sol_a = try_sets([(wide, f, U, f"widened by {join.size} of its {pool.size} undecided contact(s) "
                                                       f"(those independent of it)")], it, exact, budget)
                        if sol_a is not None:
                            return sol_a
                alternatives = []
                if not join.size and 0 < pool.size <= WIDEN_MAX_UNDECIDED:
                    wide[pool] = True
                    alternatives = [(wide, f, U, f"widened by its {pool.size} undecided contact(s)")]
                if settled:
                    # then the sets of the iterations before, newest first, each from its own iterate, but only once
                    # the iteration has settled: after an early try the next iterations usually decide the undecided
                    # contacts. Measured on a periodic 160×160 cell (seed 1): the early set of iteration 23 (101
                    # undecided) carried a self-stress, and it, its widened set and three earlier sets cost 1.75 s
                    # each (8.8 s of a 14 s solve) before the set of iteration 24 certified in 0.6 s
                    history_tried = True
                    alternatives += history_sets()
                sol_a = try_sets(alternatives, it)
                if sol_a is not None:
                    return sol_a
                if first_fail is None and mu_now < 1e-12:  # a set found early may just be premature
                    first_fail = it
                if attempts >= 4:
                    break
        if not history_tried:  # stopped before it settled: the earlier sets are tried all the same
            sol_a = try_sets(history_sets(), it)
            if sol_a is not None:
                return sol_a
    finally:
        if bar is not None:
            bar.close()
        if mat is not ne:
            mat.free()
    cand = f / s > 1.0
    with ExactSolver(problem, backend=ne.backend, disc_order=ne.disc_order) as exact:
        out = finish(problem, np.where(cand, f, 0.0) * fs, U * hs, "ipm", t0, it, _version(ne.backend), tol,
                     f"interior point stopped after {it} iterations ({last_msg})", trajectory=_traj_arrays(traj),
                     exact=exact)
    if held and not exact_or_hold(out):
        return dataclasses.replace(held[0], solve_seconds=time.perf_counter() - t0, message=(
            f"{held[0].message}; no exact set followed in the {it} iterations"))
    return out


def _traj_arrays(traj):
    return {k: np.asarray(v) for k, v in traj.items()}


def solve_load_sweep(sample, bc, stresses, method: str = "ipm", *, tol: float = CERTIFICATE_TOL,
                     progress=None, **options):
    """Solve one sample under several loads, reusing work between them; list of :class:`Solution`.

    With ``method="ipm"`` the normal equations are analysed once (G and h0 do
    not depend on the load: ordering, symbolic factorisation and the map
    D → K are shared). A load whose direction forces F_k differ from the
    previous load's by at most ``WARM_MAX_CHANGE`` restarts from the previous
    solve's iterate at μ = ``WARM_MU`` (−25 % iterations for 5 % steps); larger
    steps, such as the paper's seven biaxial loads, start cold, because a warm
    interior point then needs more iterations than a cold one (measured). A
    load that ipm does not certify is solved by HiGHS dual simplex (the
    message says so). Any other ``method`` is run cold on each load.

    Parameters
    ----------
    sample : Sample; bc : boundary condition (name or instance).
    stresses : sequence of (σ11, σ22, σ12); e.g. :func:`biaxial_stresses` for the paper's seven.
    method : "ipm" (warm) or any method name of :func:`forcechain.solve` (cold).
    options : passed to the solver (for "ipm": those of :func:`solve_ipm` except start).
    """
    from ..problem import assemble
    from . import solve
    stresses = [tuple(np.asarray(st, dtype=np.float64)) for st in stresses]
    if not stresses:
        raise InputError("stresses is empty: give at least one (σ11, σ22, σ12), e.g. biaxial_stresses()")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a small-cell warning is given once below, not per load
        problems = [assemble(sample, bc, st) for st in stresses]
    if method != "ipm":
        return [solve(p, method=method, tol=tol, **options) for p in problems]
    if "start" in options or "normal_equations" in options:
        raise InputError("solve_load_sweep chooses start and normal_equations itself: do not pass them")
    ne = NormalEquations(problems[0], options.pop("backend", "auto"), options.pop("threads", None),
                         single=_single(problems[0]))
    out = []
    try:
        prev = None
        prev_Fk = None
        for p in problems:
            Fk = p.direction_force_target
            if prev is not None and np.max(np.abs(Fk - prev_Fk)) > WARM_MAX_CHANGE * np.max(np.abs(prev_Fk)):
                prev = None  # a large load change: a warm start costs more iterations than it saves
            prev_Fk = Fk
            snap = {"mu": WARM_MU}
            sol = solve_ipm(p, tol=tol, normal_equations=ne, start=prev, progress=progress, _snapshot=snap, **options)
            if not sol.success and prev is not None:  # a warm start that went wrong: one cold retry
                snap = {"mu": WARM_MU}
                sol = solve_ipm(p, tol=tol, normal_equations=ne, progress=progress, _snapshot=snap, **options)
            if not sol.success:  # as method="auto" does: HiGHS decides, and the message says so
                fb = solve(p, method="highs-ds", tol=tol)
                sol = dataclasses.replace(
                    fb, message=f"sweep: ipm not certified ({sol.message}); fell back to highs-ds: {fb.message}",
                    solve_seconds=sol.solve_seconds + fb.solve_seconds)
            out.append(sol)
            prev = snap.get("point") if sol.success else None
    finally:
        ne.free()
    return out
