"""P2 solved by HiGHS (highspy), then made exact on its active set and certified.

The LP is scaled before it is handed over (gaps by mean h0, forces by
max_k |F_k|) so that HiGHS's absolute tolerances mean the same thing at any α
and any load. ``algorithm="simplex"`` (dual simplex, a vertex) and
``algorithm="ipm"`` (interior point with crossover) are two independent
routes to the same unique optimum.
"""
from __future__ import annotations

import contextlib
import os
import sys
import time
from importlib.metadata import version as _pkg_version

import highspy
import numpy as np

from ..certificate import CERTIFICATE_TOL, certify
from ..errors import InputError
from ..solution import ACTIVE_RTOL, Solution
from .finalize import ExactSolver, repair_rounds

HIGHS_VERSION = f"highspy {_pkg_version('highspy')}"


def quiet_highs() -> "highspy.Highs":
    """A ``highspy.Highs`` with its banner (printed on construction to fd 1) silenced."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
            h.setOptionValue("output_flag", False)
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return h


def solve_highs(problem, *, algorithm: str = "simplex", tol: float = CERTIFICATE_TOL,
                time_limit: float | None = None, threads: int | None = None, verbose: bool = False,
                method_name: str | None = None) -> Solution:
    """Solve P2 with HiGHS; ``algorithm`` is "simplex", "ipm" or "pdlp"."""
    if algorithm not in ("simplex", "ipm", "pdlp"):
        raise InputError(f"algorithm {algorithm!r} is unknown for HiGHS: use simplex, ipm or pdlp")
    t0 = time.perf_counter()
    G = problem.G
    N, m = G.shape
    hs, fs = problem.gap_scale, problem.force_scale
    h = quiet_highs()
    h.setOptionValue("output_flag", bool(verbose))
    h.setOptionValue("solver", algorithm)
    h.setOptionValue("primal_feasibility_tolerance", 1e-10)
    h.setOptionValue("dual_feasibility_tolerance", 1e-10)
    if algorithm == "ipm":
        h.setOptionValue("run_crossover", "on")
    if time_limit is not None:
        h.setOptionValue("time_limit", float(time_limit))
    if threads is not None:
        h.setOptionValue("threads", int(threads))
    lp = highspy.HighsLp()
    lp.num_col_ = N
    lp.num_row_ = m
    lp.col_cost_ = problem.h0 / hs
    lp.col_lower_ = np.zeros(N)
    lp.col_upper_ = np.full(N, highspy.kHighsInf)
    rhs = problem.F / fs
    lp.row_lower_ = rhs
    lp.row_upper_ = rhs
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = G.indptr.astype(np.int32)
    lp.a_matrix_.index_ = G.indices.astype(np.int32)
    lp.a_matrix_.value_ = G.data
    lp.a_matrix_.num_col_ = N
    lp.a_matrix_.num_row_ = m
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    name = method_name or ("highs-ds" if algorithm == "simplex" else f"highs-{algorithm}")
    info = h.getInfo()
    iters = int(info.simplex_iteration_count + info.ipm_iteration_count)
    sol = h.getSolution()
    f_lp = np.asarray(sol.col_value, dtype=np.float64) * fs
    U_lp = np.asarray(sol.row_dual, dtype=np.float64) * hs
    if status != highspy.HighsModelStatus.kOptimal or f_lp.shape[0] != N:
        f_lp = np.zeros(N) if f_lp.shape[0] != N else f_lp
        U_lp = np.zeros(m) if U_lp.shape[0] != m else U_lp
        active = f_lp > ACTIVE_RTOL * fs
        cert = certify(problem, f_lp, U_lp, active, tol)
        return Solution(problem, f_lp, U_lp, active, name, "failed",
                        f"HiGHS status: {h.modelStatusToString(status)}", cert,
                        time.perf_counter() - t0, iters, HIGHS_VERSION)
    if float(problem.F @ U_lp) * float(problem.h0 @ f_lp) < 0:  # dual sign convention guard
        U_lp = -U_lp
    return finish(problem, f_lp, U_lp, name, t0, iters, HIGHS_VERSION, tol, "HiGHS optimal")


def _without_forceless(problem, active, force):
    """``(active, force, k)`` with the k closed contacts that carry no force (≤ ACTIVE_RTOL·f_s) left out.

    A closed contact without force (a contact to a rattler, say, that the method's U closed) is not active: it
    leaves the set, its force 0. No residual changes, and the set stays free of self-stress. Measured in the
    default campaign: a periodic 72×84 cell (seed 14) counted one contact of 4e-19 f_s active, a 40×46 cell one of
    −1.5e-18 f_s and a walls hexagon two of 2.6e-18 f_s."""
    forceless = active & (force <= ACTIVE_RTOL * problem.force_scale)
    if not forceless.any():
        return active, force, 0
    return active & ~forceless, np.where(forceless, 0.0, force), int(forceless.sum())


def finish(problem, f0, U0, name, t0, iterations, version, tol, what, trajectory=None, *, active=None,
           exact: ExactSolver | None = None, report=None, budget: float | None = None) -> Solution:
    """Shared ending of every method: active set by force, exact isostatic solve, certificate.

    The exact solution is kept when it certifies; otherwise the set is mended by
    :func:`repair_rounds`; otherwise the method's own (f0, U0) is certified and,
    if that fails too, the result is marked failed. ``active`` gives the set
    directly instead of ``f0 > ACTIVE_RTOL·f_s``. ``exact``: the caller's
    :class:`ExactSolver` (kept open, with the factor it holds), else one of its own.
    Closed contacts without force leave every set before it is certified
    (:func:`_without_forceless`). ``report``: called with a short status string
    before the exact solve and before each mending round (a progress bar's postfix). ``budget``: seconds
    the mending rounds may take (no round is started after; None: no limit).
    """
    fs = problem.force_scale
    active = f0 > ACTIVE_RTOL * fs if active is None else np.asarray(active, dtype=bool)
    report = report or (lambda status: None)

    def exact_solution(a, f, U, how):
        """(Solution or None, certificate) of an exact solve's answer, its closed contacts without force left out."""
        a, f, k = _without_forceless(problem, a, f)
        cert = certify(problem, f, U, a, tol, self_stress_free=True)
        if not cert.ok:
            return None, cert
        left = f" ({k} closed contact(s) without force left out)" if k else ""
        return Solution(problem, f, U, a, name, "optimal", f"{what}; {how}{left}; certified", cert,
                        time.perf_counter() - t0, iterations, version, trajectory), cert
    with contextlib.nullcontext(exact) if exact is not None else ExactSolver(problem) as exact:
        # the factor of this set serves the mending rounds
        report(f"exact solve on {int(active.sum())} contacts")
        f1, U1, msg = exact(active, U0)
        deadline = None if budget is None else time.perf_counter() + budget
        if f1 is not None:
            sol, cert = exact_solution(active, f1, U1, msg)
            if sol is not None:
                return sol
            stopped = budget is not None and budget <= 0
            rounds = () if stopped else repair_rounds(problem, active, f1, U1, exact=exact)
            if not stopped:
                report(f"mending the set (worst residual {cert.worst:.1e})")
            r = 0
            for r, (a2, f2, U2, msg2) in enumerate(rounds, 1):
                sol, cert2 = exact_solution(a2, f2, U2, msg2)
                if sol is not None:
                    return sol
                stopped = deadline is not None and time.perf_counter() > deadline
                if stopped:
                    break
                report(f"mending round {r + 1} (worst residual {cert2.worst:.1e})")
            if stopped:
                msg += f"; mending stopped after {r} round(s), its budget of {budget:.3g} s spent"
    cert0 = certify(problem, f0, U0, active, tol)
    if cert0.ok:
        return Solution(problem, f0, U0, active, name, "optimal", f"{what}; certified ({msg} not used)",
                        cert0, time.perf_counter() - t0, iterations, version, trajectory)
    if f1 is not None:
        cert0 = certify(problem, f1, U1, active, tol)
        f0, U0 = f1, U1
    return Solution(problem, f0, U0, active, name, "failed",
                    f"{what} but certificate fails (worst residual {cert0.worst:.3g} > {tol:g}; {msg})",
                    cert0, time.perf_counter() - t0, iterations, version, trajectory)
