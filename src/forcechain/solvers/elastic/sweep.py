"""One sample at several stiffness levels, each solve started from the previous one's solution."""
from __future__ import annotations

import dataclasses
import math

from ...certificate import CERTIFICATE_TOL
from ...errors import InputError
from ...problem import check_stiffness
from .ipm import solve_elastic_ipm

__all__ = ["solve_stiffness_sweep"]


def solve_stiffness_sweep(problem, stiffnesses, *, tol: float = CERTIFICATE_TOL, settings=None, progress=None,
                          **options) -> list:
    """Certified Solutions of ``problem`` (rigid or elastic: its G, h0, F) at each κ of ``stiffnesses``, in that
    order. Each solve starts with the Newton polish from the previous κ's U (:func:`solve_elastic_ipm`'s
    ``start``), the interior point only where that fails; order the levels monotonically for the best starts.
    One analysis of the normal matrix serves every level."""
    from ..ipm.driver import normal_equations_for
    from ..settings import ElasticSettings, with_options
    st = with_options(settings or ElasticSettings(), options, "ipm")
    ne = normal_equations_for(problem, st.ipm)  # one analysis for every level: G does not depend on κ
    try:
        return _sweep(problem, stiffnesses, tol, st, progress, ne)
    finally:
        ne.free()


def _sweep(problem, stiffnesses, tol, st, progress, ne):
    out, start = [], None
    for kappa in stiffnesses:
        kappa = check_stiffness(kappa, problem.stress, problem.dimension)
        if not math.isfinite(kappa):
            raise InputError("stiffness = inf in a stiffness sweep: the rigid problem is solve(problem); give finite "
                             "levels κ > 0")
        p = dataclasses.replace(problem, stiffness=kappa)
        sol = solve_elastic_ipm(p, tol=tol, settings=st, start=start, progress=progress, normal_equations=ne)
        out.append(sol)
        start = (sol.force, sol.U) if sol.success else None
    return out
