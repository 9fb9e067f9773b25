"""Elastic contacts (docs/theory.md, "Elastic contacts"): the QP pair of a problem assembled with ``stiffness=``.

:func:`forcechain.solvers.solve` sends an elastic problem here: ``"ipm"`` (and ``"auto"``) is the interior point
with the diagonal 1/k term and the Newton polish (:mod:`.ipm`, :mod:`.newton`), ``"clarabel"`` the reference
(:mod:`.reference`, optional extra). :func:`solve_stiffness_sweep` solves one sample at several κ, each from the
previous one's solution.
"""
from .ipm import solve_elastic_ipm
from .newton import newton_polish
from .reference import clarabel_available, solve_elastic_reference
from .sweep import solve_stiffness_sweep

__all__ = ["solve_elastic_ipm", "solve_elastic_reference", "clarabel_available", "newton_polish",
           "solve_stiffness_sweep", "ELASTIC_METHODS"]

#: name → the solver of an elastic problem
ELASTIC_METHODS = {"ipm": solve_elastic_ipm, "clarabel": solve_elastic_reference}
