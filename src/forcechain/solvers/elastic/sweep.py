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
    ``start``), the interior point only where that fails; order the levels monotonically for the best starts."""
    out, start = [], None
    for kappa in stiffnesses:
        kappa = check_stiffness(kappa, problem.stress, problem.dimension)
        if not math.isfinite(kappa):
            raise InputError("stiffness = inf in a stiffness sweep: the rigid problem is solve(problem); give finite "
                             "levels κ > 0")
        p = dataclasses.replace(problem, stiffness=kappa)
        sol = solve_elastic_ipm(p, tol=tol, settings=settings, start=start, progress=progress, **options)
        out.append(sol)
        start = (sol.force, sol.U) if sol.success else None
    return out
