"""Structure-aware primal–dual interior-point solver of P1/P2.

The LP pair (docs/theory.md, "Equilibrium as a pair of dual linear programs"), in scaled units (forces by f_s = max_k |F_k|,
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
is lost to rounding in the factor (``IPMSettings.proximal``).

Iteration. Mehrotra's predictor–corrector, then up to ``correctors`` Gondzio
centrality correctors (one extra solve each, kept only when they lengthen the
step; −20 % iterations measured), separate primal and dual step lengths.
Start: the uniform field f_l = b_k, which satisfies ``Gᵀ f = F`` exactly, with
U = 0 (s = h0 > 0), shifted to balance the products (Mehrotra's shift).

Reduced normal matrices (large samples). Near the optimum about 60 % of the
contacts are open (f/s → 0): their terms of Gᵀ D G are negligible, yet they set
the cost of its factor, whose fill depends on the pattern, not on the values
(measured at 10⁶ discs: 28–32 s for the whole matrix, 7.5 s with the open
contacts' rows left out). From ``reduce_min_unknowns`` unknowns on, once enough
contacts are open, a reduced matrix M is factorised instead: each open contact
loses its coupling between its two discs (its disc blocks, weighted, and its
strain couplings stay), so that M ⪰ Gᵀ D G and its pattern is that of the other
contacts (:meth:`NormalEquations.reduced`, analysed anew each time
the open set has grown or a dropped contact closes). G and Gᵀ stay exact, so
every step satisfies the dual and complementarity equations exactly; the primal
one is solved by conjugate gradients on Gᵀ D G preconditioned by M, and what
they leave is the next iteration's primal residual. The exact solve and the
certificate do not depend on any of this.

Single precision (large samples). From ``single_min_unknowns`` unknowns on, the
whole matrix, which serves until the first reduced one, is analysed and
factorised in single precision (PARDISO ``iparm[27] = 1``: 11.5–13.1 s against
19.5–24.9 s at 10⁶ discs), and its solves are refined by the same conjugate
gradients. A float32 factor of a matrix this ill-conditioned is a poor solver
(stationary refinement gains a factor of about 8 a step at 10⁶) but a good
preconditioner. If the whole matrix is still in use below ``single_mu``, it is
analysed again in double precision.

Termination. The iteration stops as soon as the active set is clear: every
contact is decided by ``f_l/s_l`` being far above or below 1 (strict
complementarity), or μ < ``early_mu`` with few contacts undecided (below
``early_max_unknowns`` unknowns only); then the exact solve on that set and the
certificate are done by :func:`forcechain.solvers.finish.finish`. A set offered before every contact is
decided gets a quick try (one choice of J, mending rounds on a budget of a few
iterations' time, ``early_mending_iterations``), and a thorough one if the
iteration settles on it. If the certificate fails, the set widened by its
undecided contacts and the sets of the last iterations are tried, and the
iteration resumes from where it stopped. Only a set proved free of self-stress
ends the iteration; one certified from the iterate alone is held until the
iteration ends.

Parts: :mod:`.state` (the iterate, its start, the trajectory), :mod:`.step` (the Newton step),
:mod:`.matrices` (the normal matrix of each iteration), :mod:`.policy` (which sets are offered to the
finish), :mod:`.driver` (the loop). Every tuning knob is a field of
:class:`~forcechain.solvers.settings.IPMSettings`.
"""

from ..linalg import NormalEquations
from .driver import normal_equations_for, solve_ipm
from .state import WarmStart
from .step import max_step

__all__ = ["solve_ipm", "NormalEquations", "WarmStart", "normal_equations_for", "max_step"]
