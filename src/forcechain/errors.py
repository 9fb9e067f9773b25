"""Typed errors of forcechain.

Every class subclasses a builtin so that ``except ValueError`` keeps working.
Messages are one line and name the argument, the value and the fix.
"""


class ForceChainError(Exception):
    """Base class of every error raised on purpose by forcechain."""


class InputError(ForceChainError, ValueError):
    """An argument (sample size, δ, stress, option) is malformed."""


class UnsustainableLoadError(InputError):
    """The imposed stress lies outside the cone of eq. 11: P1 unbounded, P2 infeasible."""


class SolverError(ForceChainError, RuntimeError):
    """A solver failed to produce a certified solution."""


class CertificateError(SolverError):
    """A solution was produced but its certificate (docs/theory.md, "The certificate") does not hold."""


class MarginalLoadWarning(UserWarning):
    """The load is on the edge of the sustainable cone: forces carried by straight lines."""


class SmallCellWarning(UserWarning):
    """Periodic cell too small: wrapping lattice lines dominate the optimum (docs/theory.md, "Pitfalls")."""


class CornerStrutWarning(UserWarning):
    """Rigid walls on a rectangle: lattice lines cut the corners into short wall-to-wall struts."""


def quiet_ensemble_warnings() -> None:
    """Inside ``warnings.catch_warnings()``: silence the small-cell and marginal-load warnings, which an ensemble
    (a reproduction, a study) would otherwise print once per sample."""
    import warnings
    warnings.simplefilter("ignore", SmallCellWarning)
    warnings.simplefilter("ignore", MarginalLoadWarning)
