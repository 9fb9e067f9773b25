"""The interior point of elastic contacts: the rigid one's Newton step with the diagonal 1/k term.

Q2 (docs/theory.md, "Elastic contacts"), scaled by f_s and h_s, with ρ_k = f_s/(k h_s):

    minimise h0·f + (ρ_k/2) f·f   subject to  Gᵀ f = F,  f ≥ 0;   s = h0 + ρ_k f − G U ≥ 0,  f s = 0.

Its Newton equations are those of the rigid interior point with its proximal ρ raised by ρ_k (the normal
matrix ``Gᵀ D G``, ``D = f/(s + ρ f)``, keeps its pattern and its analysis), with the dual residual
``r_d = h0 + ρ_k f − G U − s``: :func:`forcechain.solvers.ipm.step.newton_step` serves unchanged. Unlike the LP,
the QP's forces are unique and its optimum is reached without an active-set guess: once μ < ``polish_mu`` the
iterate's U goes to the Newton polish (:mod:`.newton`), whose answer is certified; if it fails, the iteration
goes on and tries again each time μ has fallen tenfold.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from ...certificate import CERTIFICATE_TOL
from ...elastic import certify_elastic
from ...solution import ACTIVE_RTOL, Solution
from ...version import __version__
from ..ipm.driver import _openblas, _progress_bar, normal_equations_for
from ..ipm.matrices import NormalMatrices
from ..ipm.state import ScaledProblem, starting_point
from ..ipm.step import newton_step
from ..linalg import PardisoError
from ..settings import ElasticSettings, with_options
from .newton import factorise, newton_polish

__all__ = ["solve_elastic_ipm", "solution_of"]


def solution_of(problem, f, U, *, method: str, version: str, message: str, t0: float, iterations: int, tol: float,
                trajectory=None, active=None) -> Solution:
    """The certified (or failed) Solution of unscaled (f, U): active where f > ACTIVE_RTOL · f_s (and in
    ``active`` when given), the forces of the other contacts set to zero."""
    keep = f > ACTIVE_RTOL * problem.force_scale
    f = np.where(keep if active is None else keep & active, f, 0.0)
    active = f > 0.0
    cert = certify_elastic(problem, f, U, active, tol)
    status = "optimal" if cert.ok else "failed"
    if not cert.ok:
        message = f"{message}; certificate failed (worst relative residual {cert.worst:.1e})"
    return Solution(problem, f, U, active, method, status, message, cert, time.perf_counter() - t0, iterations,
                    version, trajectory)


def solve_elastic_ipm(problem, *, tol: float = CERTIFICATE_TOL, settings: ElasticSettings | None = None,
                      start=None, progress=None, normal_equations=None, **options) -> Solution:
    """Solve the QP pair of an elastic ``problem`` by the interior point and the Newton polish.

    ``start``: a (force, U) pair of a nearby solution (another κ of the same sample): the Newton polish is tried
    from its U first (a sweep over κ), the interior point only if that fails. ``options``: fields of
    :class:`ElasticSettings` (``ipm=`` a dict of IPMSettings fields). ``normal_equations``: the analysed
    :class:`NormalEquations` of the same sample and bc (a sweep over κ shares one)."""
    t0 = time.perf_counter()
    st = with_options(settings or ElasticSettings(), options, "ipm")
    own = normal_equations is None
    ne = normal_equations_for(problem, st.ipm) if own else normal_equations
    try:
        with _openblas().limit(limits=1):
            return _run(problem, ne, st, tol, start, progress, t0)
    finally:
        if own:
            ne.free()


def _run(problem, ne, st: ElasticSettings, tol, start, progress, t0) -> Solution:
    scaled = ScaledProblem.of(problem)
    fs, hs = scaled.force_scale, scaled.gap_scale
    k = problem.contact_stiffness * hs / fs
    rho = 1.0 / k
    version = f"forcechain-ipm {__version__} ({ne.backend}, elastic)"
    done = dict(method="ipm", version=version, t0=t0, tol=tol)
    last = None
    if start is not None:
        res = newton_polish(ne, scaled, k, np.asarray(start[1], dtype=np.float64) / hs, st, tol,
                            max_steps=st.early_newton_iterations)
        sol = solution_of(problem, res.f * fs, res.U * hs, message=f"Newton polish from the given start: "
                          f"{res.iterations} step(s)", iterations=res.iterations, **done)
        if sol.success:
            return sol
        last = sol
    ipm_st = dataclasses.replace(st.ipm, proximal=st.ipm.proximal + rho)
    point = starting_point(problem, scaled, ne.G, None)
    matrices = NormalMatrices(ne, st.ipm, problem.dimension)
    bar = _progress_bar(progress, st.max_iter, f"ipm {problem.sample.label} (κ = {problem.stiffness:g})")
    traj = {"mu": [], "primal": [], "dual": []}
    next_polish = st.polish_mu
    it = 0
    try:
        while it < st.max_iter:
            it += 1
            f, U, s = point.f, point.U, point.s
            mu = float(f @ s) / f.size
            mat = matrices.for_iteration(it, f, s, mu)
            r_p = scaled.F - ne.GT(f)
            r_d = scaled.h0 + rho * f - ne.G(U) - s
            s_prox = s + ipm_st.proximal * f
            D = f / s_prox
            failure = None
            for boost in (1.0, 1e2, 1e4):  # a pivot lost to rounding: the regularisation raised, as the rigid one
                try:
                    factorise(mat, D, max(ipm_st.regularization, 1e-16) * boost)
                    failure = None
                    break
                except (PardisoError, np.linalg.LinAlgError, RuntimeError) as exc:
                    failure = exc
            if failure is not None:
                break
            atol = ipm_st.reduced_cg_tol * mu if mat.cg_refined else 0.0
            point = newton_step(point, mat, ne, scaled, D=D, s_prox=s_prox, r_p=r_p, r_d=r_d, settings=ipm_st,
                                atol=atol).iterate
            f, U, s = point.f, point.U, point.s
            mu = float(f @ s) / f.size
            traj["mu"].append(mu)
            traj["primal"].append(float(np.max(np.abs(scaled.F - ne.GT(f)) / scaled.primal_scale)))
            traj["dual"].append(float(np.abs(scaled.h0 + rho * f - ne.G(U) - s).max()))
            if bar is not None:
                bar.set_postfix_str(f"mu={mu:.1e}", refresh=False)
                bar.update(1)
            if mu < next_polish and traj["primal"][-1] < 1e-3:
                next_polish = mu * 0.1
                ratio = f / s
                if not np.any((ratio < st.ipm.decide_ratio) & (ratio > 1.0 / st.ipm.decide_ratio)):
                    # every contact decided: near the rigid limit the iterate certifies before the polish does
                    sol = solution_of(problem, f * fs, U * hs, message=f"interior point: μ = {mu:.1e} after {it} "
                                      "iterations, every contact decided", iterations=it, active=ratio > 1.0,
                                      trajectory={key: np.asarray(v) for key, v in traj.items()}, **done)
                    if sol.success:
                        return sol
                matrices.free()  # the polish factorises the whole matrix
                matrices.current = ne
                res = newton_polish(ne, scaled, k, U, st, tol, active=f > s,
                                    max_steps=st.newton_iterations if mu < 1e-12 else st.early_newton_iterations)
                sol = solution_of(problem, res.f * fs, res.U * hs,
                                  message=f"interior point: μ = {mu:.1e} after {it} iterations, Newton polish in "
                                          f"{res.iterations} step(s)", iterations=it,
                                  trajectory={key: np.asarray(v) for key, v in traj.items()}, **done)
                if sol.success:
                    return sol
                last = sol
                if mu < 1e-14:
                    break
    finally:
        if bar is not None:
            bar.close()
        matrices.free()
    # the interior point's own iterate, certified as it is
    sol = solution_of(problem, point.f * fs, point.U * hs, message=f"interior point: {it} iterations, μ = "
                      f"{float(point.f @ point.s) / point.f.size:.1e}, no certified Newton polish", iterations=it,
                      active=point.f > point.s,
                      trajectory={key: np.asarray(v) for key, v in traj.items()}, **done)
    if sol.success or last is None:
        return sol
    return last if last.certificate.worst < sol.certificate.worst else sol
