"""The interior point's loop: the iterate (:mod:`.state`), its step (:mod:`.step`), the normal matrix of each
iteration (:mod:`.matrices`) and the candidate-set policy (:mod:`.policy`), ending in the shared finish."""
from __future__ import annotations

import dataclasses
import functools
import time

import numpy as np
from threadpoolctl import ThreadpoolController

from ...certificate import CERTIFICATE_TOL
from ...errors import InputError
from ...version import __version__
from ..linalg import NormalEquations
from ..settings import IPMSettings, with_options
from .matrices import NormalMatrices
from .policy import GO_ON, STOP, CandidateSets
from .state import ScaledProblem, Trajectory, WarmStart, starting_point
from .step import factorise, newton_step

__all__ = ["solve_ipm", "normal_equations_for"]


@functools.cache
def _openblas():
    """numpy's and scipy's OpenBLAS pools (found once: the scan of the loaded libraries costs ~1 ms a solve)."""
    return ThreadpoolController().select(internal_api="openblas")


def _version(backend: str) -> str:
    return f"forcechain-ipm {__version__} ({backend})"


def _progress_bar(progress, total, desc):
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    if progress is False:
        return None
    return tqdm(total=total, desc=desc, unit="it", leave=False, delay=0 if progress else 3.0,
                bar_format="{desc}: {n_fmt} it [{elapsed}] {postfix}")


def _postfix(bar, text: str) -> None:
    """Show ``text`` on the bar, now if the bar is already on screen (a refresh would draw it before its delay)."""
    bar.set_postfix_str(text, refresh=False)
    if bar.format_dict["elapsed"] >= bar.delay:
        bar.refresh()


def normal_equations_for(problem, settings: IPMSettings) -> NormalEquations:
    """The whole normal matrix of ``problem`` as ``settings`` ask for it: in single precision from
    ``single_min_unknowns`` unknowns on, where reduced matrices are used (``reduce_min_unknowns``)."""
    d = problem.dimension
    single = problem.n_dof >= max(settings.single_from(d), settings.reduce_from(d))
    return NormalEquations(problem, settings.backend, settings.threads, single=single, pardiso=settings.pardiso)


def solve_ipm(problem, *, tol: float = CERTIFICATE_TOL, settings: IPMSettings | None = None, start=None,
              normal_equations: NormalEquations | None = None, progress=None, _snapshot: dict | None = None,
              **options):
    """Solve P1/P2 of ``problem`` by the structure-aware interior-point method; a certified :class:`Solution`.

    Parameters
    ----------
    problem : Problem.
    tol : certificate tolerance (relative residuals).
    settings : :class:`~forcechain.solvers.settings.IPMSettings` (default: today's tuned values).
    options : fields of IPMSettings given as keywords (``max_iter=``, ``backend=``, ``threads=``,
        ``proximal=``, …); they replace those of ``settings``.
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
    settings = with_options(settings or IPMSettings(), options, "ipm")
    own = normal_equations is None
    ne = normal_equations_for(problem, settings) if own else normal_equations
    if ne.N != problem.n_contacts or ne.m != problem.n_dof:
        raise InputError("normal_equations belong to another sample or boundary condition: build them from this problem")
    try:
        # numpy's OpenBLAS only sees N × 3 products and 3 × 3 solves here: its threads would only spin
        # against PARDISO's (4.5 s with them, 2.8 s without at n = 10⁴). MKL's count is left alone
        with _openblas().limit(limits=1):
            return _run(problem, ne, settings, tol, start, progress, t0, _snapshot)
    finally:
        if own:
            ne.free()


def _run(problem, ne, st: IPMSettings, tol, start, progress, t0, snapshot):
    """The iteration (see the package docstring); the certified Solution, or the last attempt marked failed."""
    scaled = ScaledProblem.of(problem)
    N = ne.N
    point = starting_point(problem, scaled, ne.G, start)
    traj = Trajectory()
    bar = _progress_bar(progress, st.max_iter, f"ipm {problem.sample.label}")
    it = 0

    def report(status):
        """The finishing steps on the bar: an exact solve or a mending round can take minutes at 10⁶ discs."""
        if bar is not None:
            _postfix(bar, f"it {it}: {status}")
    version = _version(ne.backend)
    policy = CandidateSets(problem, ne, scaled, traj, settings=st, tol=tol, t0=t0, version=version,
                           warm=start is not None, report=report)
    matrices = NormalMatrices(ne, st, problem.dimension)
    try:
        while it < st.max_iter:
            if policy.first_fail is not None and it - policy.first_fail >= st.after_fail_iterations:
                break  # iterating on past a failed set rarely helps (the primal residual has stalled)
            it += 1
            t_it = time.perf_counter()
            f, U, s = point.f, point.U, point.s
            mat = matrices.for_iteration(it, f, s, float(f @ s) / N)
            r_p = scaled.F - ne.GT(f)
            r_d = scaled.h0 - ne.G(U) - s
            s_prox = s + st.proximal * f
            D = f / s_prox
            failure = factorise(mat, D, st.regularization, it)
            if failure is not None and matrices.recover() is not None:
                mat = matrices.current  # a single-precision factor lost a pivot: the same matrix in double
                failure = factorise(mat, D, st.regularization, it)
            if failure is not None:
                policy.last_msg = failure
                break
            # the primal error a direction may leave behind: none on the whole double matrix (refinement to
            # rounding); where conjugate gradients refine (a reduced matrix, a single factor), a fraction of μ
            atol = st.reduced_cg_tol * (float(f @ s) / N) if mat.cg_refined else 0.0
            step = newton_step(point, mat, ne, scaled, D=D, s_prox=s_prox, r_p=r_p, r_d=r_d, settings=st, atol=atol)
            point = step.iterate
            f, U, s = point.f, point.U, point.s
            ratio = f / s
            if snapshot is not None and "point" not in snapshot and float(f @ s) / N < snapshot["mu"]:
                snapshot["point"] = WarmStart(f.copy(), U.copy(), scaled.force_scale, scaled.gap_scale)
            undecided = int(np.count_nonzero((ratio < st.decide_ratio) & (ratio > 1.0 / st.decide_ratio)))
            traj.append(time.perf_counter() - t_it, mu=float(f @ s) / N,
                        primal=float(np.max(np.abs(scaled.F - ne.GT(f)) / scaled.primal_scale)),
                        dual=float(np.abs(scaled.h0 - ne.G(U) - s).max()), undecided=undecided,
                        step=min(step.primal, step.dual),
                        kept=1.0 if mat.kept is None else float(mat.kept.mean()))
            if bar is not None:
                bar.set_postfix_str(f"mu={traj.last('mu'):.1e} undecided={undecided}", refresh=False)
                bar.update(1)
            policy.record(it, traj.last("mu"), ratio, f, U)
            outcome = policy.consider(it, point, ratio, undecided)
            if outcome is STOP:
                break
            if outcome is not GO_ON:
                return outcome
        if not policy.history_tried:  # stopped before it settled: the earlier sets are tried all the same
            sol_a = policy.try_sets(policy.history_sets(), it)
            if sol_a is not None:
                return sol_a
    finally:
        if bar is not None:
            bar.close()
        matrices.free()
    cand = point.f / point.s > 1.0
    with policy.exact_solver() as exact:
        out = policy.finish(it, np.where(cand, point.f, 0.0), point.U,
                            f"interior point stopped after {it} iterations ({policy.last_msg})", exact=exact)
    if policy.held and not policy.exact_or_hold(out):
        held = policy.held[0]
        return dataclasses.replace(held, solve_seconds=time.perf_counter() - t0, message=(
            f"{held.message}; no exact set followed in the {it} iterations"))
    return out
