"""P2 solved by HiGHS (highspy), then made exact on its active set and certified.

The LP is scaled before it is handed over (gaps by mean h0, forces by
max_k |F_k|) so that HiGHS's absolute tolerances mean the same thing at any α
and any load. ``algorithm="simplex"`` (dual simplex, a vertex) and
``algorithm="ipm"`` (interior point with crossover) are two independent
routes to the same unique optimum.
"""
from __future__ import annotations

import time
from importlib.metadata import version as _pkg_version

import highspy
import numpy as np

from ..certificate import CERTIFICATE_TOL, certify
from ..errors import InputError, UnsustainableLoadError
from ..solution import ACTIVE_RTOL, Solution
from .exact import ExactSolver
from .exact.lp import silent_highs as quiet_highs
from .finish import finish
from .settings import HighsSettings, with_options

HIGHS_VERSION = f"highspy {_pkg_version('highspy')}"


def solve_highs(problem, *, algorithm: str = "simplex", tol: float = CERTIFICATE_TOL,
                settings: HighsSettings | None = None, method_name: str | None = None, **options) -> Solution:
    """Solve P2 with HiGHS, then make it exact on its active set; a certified :class:`Solution`.

    ``algorithm``: "simplex" (dual simplex, a vertex), "ipm" (interior point with crossover) or "pdlp";
    ``settings``: :class:`~forcechain.solvers.settings.HighsSettings` (time limit, threads, log, tolerances,
    and the exact finish's settings); ``options``: its fields as keywords (``time_limit=``, ``threads=``, …).
    """
    name = method_name or ("highs-ds" if algorithm == "simplex" else f"highs-{algorithm}")
    st = with_options(settings or HighsSettings(), options, name)
    if algorithm not in ("simplex", "ipm", "pdlp"):
        raise InputError(f"algorithm {algorithm!r} is unknown for HiGHS: use simplex, ipm or pdlp")
    t0 = time.perf_counter()
    G = problem.G
    N, m = G.shape
    hs, fs = problem.gap_scale, problem.force_scale
    h = quiet_highs()
    h.setOptionValue("output_flag", bool(st.verbose))
    h.setOptionValue("solver", algorithm)
    h.setOptionValue("primal_feasibility_tolerance", float(st.feasibility_tolerance))
    h.setOptionValue("dual_feasibility_tolerance", float(st.feasibility_tolerance))
    if algorithm == "ipm":
        h.setOptionValue("run_crossover", "on")
    if st.time_limit is not None:
        h.setOptionValue("time_limit", float(st.time_limit))
    if st.threads is not None:
        h.setOptionValue("threads", int(st.threads))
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
    info = h.getInfo()
    iters = int(info.simplex_iteration_count + info.ipm_iteration_count)
    sol = h.getSolution()
    f_lp = np.asarray(sol.col_value, dtype=np.float64) * fs
    U_lp = np.asarray(sol.row_dual, dtype=np.float64) * hs
    if status == highspy.HighsModelStatus.kInfeasible:
        raise UnsustainableLoadError(
            f"the network of {problem.sample.label} cannot carry the stress {tuple(float(v) for v in problem.stress)}: "
            "P2 is infeasible (no contact forces balance it; its contacts do not span the load's directions): raise "
            "the cutoff, or check that the packing is jammed and percolates")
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
    with ExactSolver(problem, settings=st.exact, pardiso=st.pardiso) as exact:
        return finish(problem, force=f_lp, U=U_lp, method=name, version=HIGHS_VERSION, what="HiGHS optimal", t0=t0,
                      iterations=iters, tol=tol, exact=exact, repair=st.repair, face=st.face)
