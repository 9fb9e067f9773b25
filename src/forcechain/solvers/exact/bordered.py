"""The bordered system of an active set C: its LDLᵀ (PARDISO) and its LU (SuperLU).

``K = [[I, G_Cᵀ W], [W G_C, 0]]`` (size m + k; W the unit-norm strain-column weights) is nonsingular
iff rank G_C = k, i.e. C carries no self-stress. Its two right-hand sides give the weighted
least-squares forces of ``G_Cᵀ f = F`` (exact when C carries the load; otherwise the U part is the
residual mechanism, which the mending rounds follow) and the minimum-norm dU closing C,
``G_C (U0 + dU) = h0_C``. Nothing is squared, so the attainable residual is that of a backward-stable
solve, not ε·cond(G_C): what decides a set at 10⁵ discs and more.

Order (:func:`bordered_keys`): discs by METIS (the whole normal matrix's order when an interior point has
it), each contact after the block of disc positions holding its later disc, the strain dofs and the three
contacts J last, so that no pivot is a structural zero and the factor has the fill of the disc stiffness.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ...errors import InputError
from ..linalg import PardisoError, PardisoFactor, resolve_backend, upper_with_diagonal
from ..settings import ExactSettings, PardisoSettings
from .lines import complete_lines, pick_rows

__all__ = ["BORDERED_METIS", "bordered_matrix", "strain_weights", "bordered_keys", "bordered_order",
           "bordered_answer", "bordered_factor", "exact_bordered_ldl", "exact_superlu"]

#: SuperLU's ``permc_spec`` for the bordered LDLᵀ's own order (METIS on the discs, each contact after its discs),
#: kept without pivoting: the pivots are the LDLᵀ's, a tiny one taken as it is where PARDISO perturbs it; an
#: exactly singular matrix, a self-stress, stops at a zero pivot (docs/benchmarks.md, "exact.superlu_ordering").
BORDERED_METIS = "METIS_BORDERED"


def _finish_solution(problem, idx, sol, U0):
    N = problem.G.shape[0]
    m = problem.G.shape[1]
    f = np.zeros(N)
    f[idx] = sol[m:, 0]
    U = U0 + sol[:m, 1]
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(U))):
        return None, U0, "bordered matrix numerically singular"
    return f, U, None


def bordered_matrix(Gw: sp.csr_matrix) -> sp.csr_matrix:
    """``[[I, G_wᵀ], [G_w, 0]]`` in CSR."""
    m = Gw.shape[1]
    return sp.bmat([[sp.identity(m, format="csr"), Gw.T], [Gw, None]], format="csr")


def strain_weights(Gc: sp.csr_matrix, n_strain: int) -> np.ndarray:
    """Column weights W of G_C: 1 on the disc columns, 1/norm on the dense strain columns."""
    m = Gc.shape[1]
    w = np.ones(m)
    if n_strain:
        w[m - n_strain:] = 1.0 / np.maximum(np.sqrt(np.asarray(Gc[:, m - n_strain:].power(2).sum(axis=0)).ravel()),
                                            1e-300)
    return w


def bordered_keys(Gw: sp.csr_matrix, n_strain: int, disc_order: np.ndarray | None = None, *, block: int = 16,
                  pardiso: PardisoSettings | None = None) -> np.ndarray:
    """Sort keys of the unknowns of ``[[I, Gᵀ], [G, 0]]`` (U, then f): discs by METIS, each contact after its discs.

    The disc dofs are ordered by ``disc_order`` (perm[new] = old, every disc dof once) when given, else by
    METIS nested dissection of the disc graph of this set (the
    pattern of ``G_dᵀ G_d``); each contact comes after the later of its
    discs' dofs (at the end of its block of ``block`` disc
    positions), the dense strain dofs come last. A contact's pivot is then
    ``−|G_c|²`` less the couplings already eliminated, never a structural zero,
    and the factor has the fill of the disc stiffness. With strain columns the
    disc part G_d alone carries the self-stresses of the stresses the network
    holds (three of them, a rank deficit of 3), so three contacts J (one per
    direction, :func:`~.lines.pick_rows`) go last, with the strain dofs, as in the
    contact-space route.

    An order of the whole contact network's disc graph (the METIS order of the whole normal matrix, which
    an interior point has analysed anyway: :attr:`forcechain.solvers.linalg.NormalEquations.disc_order`)
    serves every set of its contacts: a separator of the whole graph separates each of its subgraphs.
    It also gives less fill than each set's own METIS
    (docs/benchmarks.md, "Exact solve: decisions that are no setting").

    ``block``: ``ExactSettings.bordered_contact_block``; ``pardiso``: the settings of the METIS ordering's factor.
    """
    k, m = Gw.shape
    md = m - n_strain
    Gd = Gw[:, :md].tocsr()
    if disc_order is not None:
        order_d = np.asarray(disc_order, dtype=np.int64)
        if order_d.shape != (md,):
            raise InputError(f"disc_order has {order_d.size} entries for {md} disc unknowns: pass the order of "
                             f"this problem's disc unknowns (NormalEquations.disc_order), or None")
    else:
        pattern = upper_with_diagonal((abs(Gd).T @ abs(Gd)).tocsr())
        pattern.data[:] = 1.0
        pattern.setdiag(float(pattern.shape[0]))
        ordering = PardisoFactor(pattern, mtype=2, return_ordering=True, settings=pardiso)
        order_d = ordering.perm.astype(np.int64)
        ordering.free()
    pos = np.empty(md, dtype=np.int64)
    pos[order_d] = np.arange(md)
    last = np.maximum.reduceat(pos[Gd.indices], Gd.indptr[:-1]) if Gd.nnz else np.zeros(k, dtype=np.int64)
    B = block
    after = (last // B + 1) * B - 0.5  # after the block of B disc positions that holds its later disc
    return np.concatenate([pos.astype(np.float64), np.full(n_strain, np.inf), after])


def bordered_order(key: np.ndarray, m: int, J=()) -> np.ndarray:
    """Elimination order (perm[new] = old) from :func:`bordered_keys`, the contacts J moved last."""
    key = key.copy()
    key[m + np.asarray(J, dtype=np.int64)] = np.inf
    return np.argsort(key, kind="stable")


def bordered_answer(problem, idx, Gc, w, U0, solve, K, settings: ExactSettings | None = None):
    """The two answers of the bordered system of C (rows ``idx``, ``Gc = G[idx]``, column weights w).

    ``solve`` applies the inverse of ``K = [[I, G_Cᵀ W], [W G_C, 0]]`` (approximately: a factor, or a
    factor of a nearby set with its Schur complement), ``K`` applies the matrix itself, so that
    iterative refinement on the true residual brings both answers to what a backward-stable solve
    gives; the refinement stops after a step gaining less than ``settings.bordered_refine_gain`` once the answer
    is closed. Returns (force (N,), U, message tail) or None when C is not closed to
    ``settings.exact_residual_max`` (a set with a self-stress, or a solve too poor to refine).
    """
    k, m = Gc.shape
    r = problem.h0[idx] - Gc @ U0
    rhs = np.zeros((m + k, 2))
    rhs[:m, 0] = w * problem.F
    rhs[m:, 1] = r
    F = problem.F
    settings = settings or ExactSettings()
    fscale = problem.equilibrium_scale
    closed = settings.exact_residual_max
    GcT = Gc.T.tocsr()

    def errors(sol):
        f, dU = sol[m:, 0], w * sol[:m, 1]
        return (float(np.max(np.abs(GcT @ f - F) / fscale, initial=0.0)),
                float(np.max(np.abs(Gc @ dU - r), initial=0.0)) / problem.gap_scale)
    sol = solve(rhs)
    best, best_err = sol, errors(sol)
    for _ in range(3):  # iterative refinement on the bordered system's true residual
        sol = sol + solve(rhs - K @ sol)
        err = errors(sol)
        if not max(err) < max(best_err):
            break
        gain = max(best_err) / max(max(err), np.finfo(float).tiny)
        best, best_err = sol, err
        if gain < settings.bordered_refine_gain and max(err) <= closed:
            break  # closed, and at rounding: a further step would not pay
    f_err, u_err = best_err
    if not u_err <= closed:
        return None
    force = np.zeros(problem.n_contacts)
    force[idx] = best[m:, 0]
    U = U0 + w * best[:m, 1]
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(U))):
        return None
    what = "" if f_err <= closed else f"; the load is not carried by this set (least-squares residual {f_err:.2g})"
    return force, U, what


def bordered_factor(problem, idx, lines=None, orders: int = 3, disc_order: np.ndarray | None = None, *,
                    settings: ExactSettings | None = None, pardiso: PardisoSettings | None = None):
    """The bordered LDLᵀ (PARDISO, disc-first order) of the set ``idx``: ``(factor, K, Gc, w)`` when a
    factorisation has no perturbed pivot and inertia (m, k), which proves rank G_C = k, else None.

    ``lines``: :func:`complete_lines` of ``idx`` if at hand. ``orders``: how many choices of J to try (at most
    three) before giving up. ``disc_order``: the order of the disc unknowns (:func:`bordered_keys`), None for
    METIS on this set. The caller frees the factor."""
    settings = settings or ExactSettings()
    Gc = problem.G[idx].tocsr()
    k, m = Gc.shape
    ns = problem.n_strain
    w = strain_weights(Gc, ns)
    Gw = (Gc @ sp.diags(w)).tocsr()
    K = bordered_matrix(Gw)
    upper = upper_with_diagonal(K)
    # the order of the discs, once for every choice of J
    key = bordered_keys(Gw, ns, disc_order, block=settings.bordered_contact_block, pardiso=pardiso)
    if ns and lines is None:
        lines = complete_lines(problem, idx)
    # J must leave G_d's other rows independent: another J if a pivot is lost
    for attempt in range(min(orders, 3) if ns else 1):
        try:
            J = pick_rows(problem, idx, attempt, lines)
            fac = PardisoFactor(upper, mtype=-2, perm=bordered_order(key, m, J), settings=pardiso).factor()
        except PardisoError:
            continue
        if not fac.perturbed_pivots and fac.inertia == (m, k):
            return fac, K, Gc, w
        lost = fac.perturbed_pivots
        fac.free()
        if lost > ns:
            # more pivots lost than the three of J: a (near) self-stress that no choice of J removes (at 10⁶
            # discs a mending round's set lost 13, 13 and 14 pivots in the three orders, 45 s each)
            break
    return None


def exact_bordered_ldl(problem, idx, U0, keep: bool = False, lines=None, orders: int = 3,
                       disc_order: np.ndarray | None = None, *, settings: ExactSettings | None = None,
                       pardiso: PardisoSettings | None = None):
    """Bordered LDLᵀ (PARDISO, disc-first order) of a set with k ≤ m contacts; (f, U, message) or None.

    ``K = [[I, G_Cᵀ W], [W G_C, 0]]`` (W: unit-norm strain columns) is
    nonsingular iff rank G_C = k; a factorisation with no perturbed pivot and
    inertia (m, k) proves it (:func:`bordered_factor`). Its two right-hand sides give, as the bordered
    SuperLU solve does, the weighted least-squares forces of ``G_Cᵀ f = F``
    (exact when C carries the load; otherwise the U part is the residual
    mechanism, exact too, which the mending rounds follow) and the
    minimum-norm dU closing C. Unlike the contact-space route, nothing is
    squared: the attainable residual is that of a backward-stable solve, not
    ε·cond(G_C), which is what decides a set at 10⁵ discs and more.

    ``keep``: return (f, U, message, factor, w), the factor kept for nearby sets (the caller frees it, e.g. as
    a :class:`~.update.BorderedBase`), instead of freeing it. ``lines``, ``orders``, ``disc_order``: as for
    :func:`bordered_factor`.
    """
    settings = settings or ExactSettings()
    got = bordered_factor(problem, idx, lines, orders, disc_order, settings=settings, pardiso=pardiso)
    if got is None:
        return None  # no clean proof of rank k: the contact-space route and SuperLU decide
    fac, K, Gc, w = got
    k, m = Gc.shape
    ok = False
    try:
        out = bordered_answer(problem, idx, Gc, w, U0, fac.solve, K, settings)
        ok = out is not None
    finally:
        if not (keep and ok):
            fac.free()
    if out is None:
        return None
    force, U, what = out
    msg = f"exact solve on the active set (LDLᵀ of the bordered matrix, pardiso; inertia ({m}, {k}), so no self-stress{what})"
    if keep:
        return force, U, msg, fac, w
    return force, U, msg


def exact_superlu(problem, idx, Gc, U0, permc_spec=None, backend: str = "auto", lines=None, *,
                  settings: ExactSettings | None = None, pardiso: PardisoSettings | None = None):
    """Bordered LU (SuperLU) of ``[[I, G_Cᵀ], [G_C, 0]]``; (f, U, message), f None when C cannot be closed.

    ``permc_spec``: the ordering; None: ``BORDERED_METIS`` when ``backend`` resolves to PARDISO, else
    ``settings.superlu_ordering(has strain columns)``. ``lines``: :func:`complete_lines` of ``idx`` if at hand.

    A set with a self-stress (rank G_C < k) makes the matrix singular; SuperLU may still return numbers
    (rounding keeps its pivots nonzero), but then the closure ``G_C U = h0_C`` fails: measured on a
    pressure hexagon p = 50, a set with one self-stress (smallest eigenvalue of G_C G_Cᵀ 1e-16 of the
    largest) was closed only to 5e-5 h_s, its forces were off by O(1) and 1 905 of them ≤ 0. Such an
    answer is not an exact solve and is not returned.
    """
    settings = settings or ExactSettings()
    m = problem.G.shape[1]
    if permc_spec is None:
        with_mkl = resolve_backend(backend) == "pardiso"
        permc_spec = BORDERED_METIS if with_mkl else settings.superlu_ordering(bool(problem.n_strain))
    K = bordered_matrix(Gc).tocsc()
    perm = None
    try:
        if permc_spec == BORDERED_METIS:
            # the bordered LDLᵀ's disc-first METIS order, kept by SuperLU (no pivoting: see BORDERED_METIS)
            key = bordered_keys(Gc, problem.n_strain, block=settings.bordered_contact_block, pardiso=pardiso)
            perm = bordered_order(key, m, pick_rows(problem, idx, 0, lines))
            lu = spla.splu(K[perm][:, perm].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0)
        else:
            lu = spla.splu(K, permc_spec=permc_spec)
    except RuntimeError as exc:
        return None, U0, f"active set carries a self-stress (singular bordered matrix: {exc})"

    def solve(b):
        if perm is None:
            return lu.solve(b)
        x = np.empty_like(b)
        x[perm] = lu.solve(np.ascontiguousarray(b[perm]))
        return x
    r = problem.h0[idx] - Gc @ U0
    rhs = np.zeros((m + idx.size, 2))
    rhs[:m, 0] = problem.F
    rhs[m:, 1] = r
    sol = solve(rhs)
    sol += solve(rhs - K @ sol)  # one step of iterative refinement
    f, U, err = _finish_solution(problem, idx, sol, U0)
    if err:
        return None, U0, err
    closure = float(np.max(np.abs(Gc @ sol[:m, 1] - r), initial=0.0)) / problem.gap_scale
    if closure > settings.exact_residual_max:
        return None, U0, (f"active set carries a self-stress (the bordered LU closes C only to {closure:.2g} h_s: "
                          f"rank G_C < {idx.size})")
    return f, U, "exact solve on the active set (SuperLU)"
