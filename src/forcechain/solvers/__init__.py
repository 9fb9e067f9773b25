"""One front door for every equilibrium solver: :func:`solve` with ``method=``.

Each method receives the same :class:`~forcechain.problem.Problem` and returns
the same :class:`~forcechain.solution.Solution`, certified by
:func:`forcechain.certificate.certify`; an uncertified result has
``status == "failed"`` and ``success == False``.

Layout (data flow one way, top to bottom)::

    solve (this module), sweep.solve_load_sweep
      ├ highs.solve_highs        HiGHS simplex / IPM
      ├ ipm.solve_ipm            the structure-aware interior point (state, step, matrices, policy, driver)
      └ viscous.solve_viscous    the paper's lubricated dynamics (init / step + driver)
            │ every method ends in
            ▼
      finish.finish              active set by force, exact solve, mending, certificate
            ▼
      exact/                     ExactSolver (bordered LDLᵀ, Gram, SuperLU; Schur updates), repair_rounds
            ▼
      linalg/                    PARDISO binding, factor back ends, NormalEquations, pcg / cgls
      settings                   the frozen settings objects of all of the above
"""
from __future__ import annotations

import dataclasses
from functools import partial

from ..certificate import CERTIFICATE_TOL
from ..errors import InputError
from .highs import solve_highs
from .settings import (ExactSettings, FaceSettings, HighsSettings, IPMSettings, PardisoSettings, PathSettings,
                       RepairSettings, SweepSettings, ViscousSettings)

__all__ = ["solve", "available_methods", "elastic_methods", "METHODS", "IPMSettings", "HighsSettings",
           "ViscousSettings", "ExactSettings", "RepairSettings", "FaceSettings", "PardisoSettings", "SweepSettings",
           "PathSettings"]


def _ipm(problem, **kw):
    from .ipm import solve_ipm
    return solve_ipm(problem, **kw)


def _viscous(problem, **kw):
    from .viscous import solve_viscous
    return solve_viscous(problem, **kw)


#: name → (callable(problem, tol=..., settings=..., **options) -> Solution, its settings class, takes progress)
METHODS = {
    "highs": (partial(solve_highs, algorithm="simplex", method_name="highs-ds"), HighsSettings, False),
    "highs-ds": (partial(solve_highs, algorithm="simplex", method_name="highs-ds"), HighsSettings, False),
    "highs-ipm": (partial(solve_highs, algorithm="ipm", method_name="highs-ipm"), HighsSettings, False),
    "viscous": (_viscous, ViscousSettings, True),
    "ipm": (_ipm, IPMSettings, True),
}

#: What ``method="auto"`` resolves to; if its certificate fails, "auto" falls back to AUTO_FALLBACK and says so.
DEFAULT_METHOD = "ipm"
AUTO_FALLBACK = "highs-ds"
#: Below this many contacts "auto" goes straight to AUTO_FALLBACK, which is faster there (the two cross near
#: 600–1000 contacts; docs/benchmarks.md, "solve.auto_ipm_min_contacts").
AUTO_IPM_MIN_CONTACTS = 1000
#: "auto" falls back to HiGHS when ipm's answer is not certified, or certified but not exact (``Solution.exact``
#: False: its own iterate, or least-squares forces of a set that carries the load only to the tolerance), up to
#: this many contacts: HiGHS takes minutes above and hours at 10⁶ discs (docs/benchmarks.md). Beyond, "auto"
#: retries ipm with :meth:`IPMSettings.conservative` (a cost of the same order as the first solve) and returns
#: the better of the two answers, marked.
AUTO_EXACT_FALLBACK_MAX_CONTACTS = 100_000


def available_methods() -> list[str]:
    """The methods of rigid contacts (:func:`elastic_methods`: those of a problem assembled with ``stiffness=``)."""
    return ["auto", *METHODS]


def elastic_methods() -> list[str]:
    """The methods of elastic contacts: "auto", "ipm" and the reference "clarabel" (an optional extra)."""
    return ["auto", "ipm", *ELASTIC_ONLY]


#: The methods of elastic contacts (a problem assembled with ``stiffness=``; docs/theory.md, "Elastic contacts"):
#: "auto" and "ipm" are the interior point with the diagonal 1/k term, "clarabel" the reference (optional extra).
ELASTIC_ONLY = ("clarabel",)


def _solve_elastic(problem, method, *, tol, settings, progress, **options):
    """An elastic problem's method: "auto"/"ipm", or "clarabel"; "auto" falls back to clarabel (when installed)
    if the interior point's answer is not certified."""
    from .elastic import ELASTIC_METHODS, clarabel_available
    from .settings import ElasticSettings
    name = "ipm" if method == "auto" else method
    if name not in ELASTIC_METHODS:
        raise InputError(f"method {method!r} solves rigid contacts only, and this problem has stiffness = "
                         f"{problem.stiffness:g}: use method 'auto', 'ipm' or 'clarabel'")
    if settings is not None and not isinstance(settings, ElasticSettings):
        raise InputError(f"settings of type {type(settings).__name__} are not for an elastic problem: give an "
                         "ElasticSettings")
    # the interior point's own fields (backend=, threads=, …) go to ElasticSettings.ipm
    own = {f.name for f in dataclasses.fields(ElasticSettings)}
    ipm_fields = {f.name for f in dataclasses.fields(IPMSettings)}
    nested = {k: options.pop(k) for k in list(options) if k not in own and k in ipm_fields}
    if nested:
        options["ipm"] = {**nested, **options.get("ipm", {})}
    sol = ELASTIC_METHODS[name](problem, tol=tol, settings=settings, progress=progress, **options)
    if method == "auto" and not sol.success and clarabel_available():
        fb = ELASTIC_METHODS["clarabel"](problem, tol=tol)
        return dataclasses.replace(
            fb, message=f"auto: ipm not certified ({sol.message}); fell back to clarabel: {fb.message}",
            solve_seconds=sol.solve_seconds + fb.solve_seconds)
    return sol


def solve(problem, method: str = "auto", *, tol: float = CERTIFICATE_TOL, settings=None, progress=None, **options):
    """Solve ``problem`` with ``method`` and return a certified :class:`Solution`.

    Parameters
    ----------
    problem : Problem (from :func:`forcechain.assemble`).
    method : one of :func:`available_methods`; ``"auto"`` is the fastest exact method: "ipm"
        (HiGHS below AUTO_IPM_MIN_CONTACTS contacts); when ipm's answer is not certified exact, :func:`rescue`
        tries HiGHS dual simplex (up to AUTO_EXACT_FALLBACK_MAX_CONTACTS contacts) or, above, ipm with
        conservative settings, and keeps the better answer (the message says so).
    tol : tolerance of every relative certificate residual.
    settings : the method's frozen settings (:class:`IPMSettings`, :class:`HighsSettings`,
        :class:`ViscousSettings`); None: the defaults.
    progress : True, False or None (a bar once a solve takes a few seconds), passed to the methods
        that report progress (ipm, viscous) and ignored by the others (HiGHS prints nothing).
    options : fields of the method's settings as keywords (an unknown keyword is an error).
    """
    if getattr(problem, "elastic", False):
        return _solve_elastic(problem, method, tol=tol, settings=settings, progress=progress, **options)
    name = DEFAULT_METHOD if method == "auto" else method
    # face settings alone (every method has them) do not make "auto" leave HiGHS on a small problem
    if (method == "auto" and set(options) <= {"face"} and settings is None
            and problem.n_contacts < AUTO_IPM_MIN_CONTACTS):
        name = AUTO_FALLBACK
    if name in ELASTIC_ONLY:
        raise InputError(f"method {name!r} solves elastic contacts only: assemble the problem with stiffness=κ, "
                         "or use one of " + ", ".join(["auto", *METHODS]))
    try:
        func, kind, reports = METHODS[name]
    except KeyError:
        raise InputError(f"method {method!r} is unknown: use one of {', '.join(available_methods())}") from None
    if settings is not None and not isinstance(settings, kind):
        raise InputError(f"settings of type {type(settings).__name__} are not for method {name!r}: "
                         f"give a {kind.__name__}")
    if reports and progress is not None:
        options = {**options, "progress": progress}
    sol = func(problem, tol=tol, settings=settings, **options)
    if method == "auto" and name != AUTO_FALLBACK and not (sol.success and sol.exact):
        sol = rescue(problem, sol, tol=tol, settings=settings, options=options)
    if sol.strain_pending is not None:
        sol = _strain_by_resolves(problem, sol, name, tol=tol, settings=settings, options=options, progress=progress)
    return sol


def _strain_by_resolves(problem, sol, name, *, tol, settings, options, progress):
    """``sol`` with the range of the strain components its face left pending computed by re-solves of the
    problem with the load moved along each gradient (:mod:`.sensitivity`), by the method that solved it (ipm
    for the viscous dynamics, or HiGHS below AUTO_IPM_MIN_CONTACTS contacts), its settings but for
    ``face.examine`` off."""
    from .sensitivity import strain_by_resolves
    from .settings import with_options
    kind = METHODS[name][1]
    own = with_options(settings or kind(), {k: v for k, v in options.items() if k != "progress"}, name)
    inner = sol.method if sol.method in METHODS and sol.method != "viscous" else (
        DEFAULT_METHOD if problem.n_contacts >= AUTO_IPM_MIN_CONTACTS else AUTO_FALLBACK)
    func, inner_kind, reports = METHODS[inner]
    base = own if isinstance(own, inner_kind) else inner_kind()
    quiet = dataclasses.replace(base, face=dataclasses.replace(own.face, examine=False))
    kw = {"progress": progress} if reports and progress is not None else {}

    def resolve(moved, start):
        # the interior point starts from the optimum (f̃, U*) of the unmoved face load (the same G and h0): 8–11
        # iterations instead of 12–14 on a periodic 50×58 cell
        warm = {"start": start} if inner == "ipm" else {}
        return func(moved, tol=tol, settings=quiet, **kw, **warm)

    return strain_by_resolves(problem, sol, resolve, own.face)


def _rank(sol) -> tuple[bool, bool]:
    return bool(sol.success), bool(sol.success and sol.exact)


def rescue(problem, first, *, tol: float = CERTIFICATE_TOL, settings=None, options=None,
           highs_max_contacts: int = AUTO_EXACT_FALLBACK_MAX_CONTACTS):
    """What "auto" does after ipm's answer ``first`` is not certified exact: HiGHS dual simplex up to
    ``highs_max_contacts`` contacts (with the first solve's ``face`` option), above them ipm again with
    ``settings.conservative()`` (``options`` are the IPMSettings fields the first solve was given). Returns the
    better answer (certified over not, exact over not; ``first`` on a tie), its message saying what was tried, its
    ``solve_seconds`` the sum of both."""
    options = dict(options or {})
    if problem.n_contacts <= highs_max_contacts:
        what = AUTO_FALLBACK
        # the face settings the first solve was given hold for the fall-back too (every method has them)
        face = {"face": options["face"]} if "face" in options else {}
        second = METHODS[AUTO_FALLBACK][0](problem, tol=tol, **face)
    else:
        from .settings import with_options
        what = "ipm with conservative settings"
        progress = options.pop("progress", None)
        safe = with_options(settings or IPMSettings(), options, "ipm").conservative()
        second = METHODS["ipm"][0](problem, tol=tol, settings=safe, progress=progress)
    seconds = first.solve_seconds + second.solve_seconds
    done = "certified but not exact" if first.success else "not certified"
    if _rank(second) > _rank(first):
        return dataclasses.replace(second, solve_seconds=seconds,
                                   message=f"auto: {first.method} {done} ({first.message}); fell back to {what}: "
                                           f"{second.message}")
    return dataclasses.replace(first, solve_seconds=seconds,
                               message=f"auto: {first.method} {done} ({first.message}); {what} did no better "
                                       f"({second.message})")
