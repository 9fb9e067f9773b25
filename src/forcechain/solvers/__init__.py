"""One front door for every equilibrium solver: :func:`solve` with ``method=``.

Each method receives the same :class:`~forcechain.problem.Problem` and returns
the same :class:`~forcechain.solution.Solution`, certified by
:func:`forcechain.certificate.certify`; an uncertified result has
``status == "failed"`` and ``success == False``.
"""
from __future__ import annotations

import inspect
from functools import partial

from ..certificate import CERTIFICATE_TOL
from ..errors import InputError
from .highs import solve_highs


_highs_ds = partial(solve_highs, algorithm="simplex", method_name="highs-ds")
_highs_ipm = partial(solve_highs, algorithm="ipm", method_name="highs-ipm")


def _viscous(problem, **kw):
    from .viscous import solve_viscous  # the paper's lubricated dynamics (issue 3)
    return solve_viscous(problem, **kw)


def _ipm(problem, **kw):
    from .ipm import solve_ipm  # the structure-aware interior-point solver (issue 4)
    return solve_ipm(problem, **kw)


#: name → callable(problem, tol=..., **options) -> Solution
METHODS = {
    "highs": _highs_ds,
    "highs-ds": _highs_ds,
    "highs-ipm": _highs_ipm,
    "viscous": _viscous,
    "ipm": _ipm,
}

#: What ``method="auto"`` resolves to (the structure-aware interior point, issue 4); if its
#: certificate fails, "auto" falls back to AUTO_FALLBACK and says so in the message.
DEFAULT_METHOD = "ipm"
AUTO_FALLBACK = "highs-ds"
#: Below this many contacts "auto" goes straight to AUTO_FALLBACK, which is faster there
#: (measured: the two cross near 600–1000 contacts; benchmarks/bench_solvers.py).
AUTO_IPM_MIN_CONTACTS = 1000


def register(name: str, func) -> None:
    """Add a method to the front door (used by the solver modules)."""
    METHODS[name] = func


def available_methods() -> list[str]:
    return ["auto", *METHODS]


def solve(problem, method: str = "auto", *, tol: float = CERTIFICATE_TOL, progress=None, **options):
    """Solve ``problem`` with ``method`` and return a certified :class:`Solution`.

    Parameters
    ----------
    problem : Problem (from :func:`forcechain.assemble`).
    method : one of :func:`available_methods`; ``"auto"`` is the fastest exact method: "ipm"
        (HiGHS below AUTO_IPM_MIN_CONTACTS contacts), falling back to HiGHS dual simplex when
        the ipm certificate fails (the message says so).
    tol : tolerance of every relative certificate residual.
    progress : True, False or None (a bar once a solve takes a few seconds), passed to the methods
        that report progress (ipm, viscous) and ignored by the others (HiGHS prints nothing).
    options : method-specific keywords (an unknown keyword is an error).
    """
    name = DEFAULT_METHOD if method == "auto" else method
    if method == "auto" and not options and problem.n_contacts < AUTO_IPM_MIN_CONTACTS:
        name = AUTO_FALLBACK
    try:
        func = METHODS[name]
    except KeyError:
        raise InputError(f"method {method!r} is unknown: use one of {', '.join(available_methods())}") from None
    target = {"viscous": "solve_viscous", "ipm": "solve_ipm"}.get(name)
    sig_func = func
    if target is not None:
        import importlib
        try:
            sig_func = getattr(importlib.import_module(f".{name}", __name__), target)
        except ImportError as exc:
            raise InputError(f"method {name!r} is not available in this installation ({exc})") from None
    try:
        inspect.signature(sig_func).bind(problem, tol=tol, **options)
    except TypeError as exc:
        raise InputError(f"method {name!r} does not take these options {sorted(options)}: {exc}") from None
    if progress is not None and "progress" in inspect.signature(sig_func).parameters:
        options = {**options, "progress": progress}
    sol = func(problem, tol=tol, **options)
    if method == "auto" and name != AUTO_FALLBACK and not sol.success:
        import dataclasses
        fb = METHODS[AUTO_FALLBACK](problem, tol=tol)
        return dataclasses.replace(
            fb, message=f"auto: {name} not certified ({sol.message}); fell back to {AUTO_FALLBACK}: {fb.message}",
            solve_seconds=sol.solve_seconds + fb.solve_seconds)
    return sol
