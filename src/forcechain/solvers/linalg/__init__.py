"""Linear algebra of the solvers: the PARDISO binding, the factor back ends and their choice, the normal matrix
``Gᵀ D G`` (shared by the interior point and the viscous dynamics), and the Krylov iterations.

Imports nothing from the rest of :mod:`forcechain.solvers` but its settings.
"""
from .factor import (BACKENDS, CholmodFactor, SuperLUFactor, check_backend, cholmod_available, resolve_backend,
                     symmetric_factor, upper_with_diagonal)
from .krylov import cgls, pcg
from .normal import NormalEquations
from .pardiso import PardisoError, PardisoFactor, default_threads, pardiso_available

__all__ = ["BACKENDS", "CholmodFactor", "SuperLUFactor", "PardisoFactor", "PardisoError", "NormalEquations",
           "check_backend", "cholmod_available", "resolve_backend", "symmetric_factor", "upper_with_diagonal",
           "pardiso_available", "default_threads", "pcg", "cgls"]
