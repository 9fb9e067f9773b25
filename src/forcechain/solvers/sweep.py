"""One sample under several loads, reusing work between them: :func:`solve_load_sweep`.

G and h0 do not depend on the load, so with ``method="ipm"`` the normal equations are analysed once
(ordering, symbolic factorisation, the map D → K) for every load. A load whose direction forces F_k differ
from the previous load's by at most ``SweepSettings.warm_max_change`` restarts from the previous solve's
iterate at μ = ``warm_mu``; larger steps, such as the paper's seven biaxial loads, start cold, because a
warm interior point then needs more iterations than a cold one. Any other method is run cold on each load.
"""
from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from ..certificate import CERTIFICATE_TOL
from ..errors import InputError
from ..published import BIAXIAL_RATIOS
from .highs import solve_highs
from .ipm import normal_equations_for, solve_ipm
from .settings import IPMSettings, SweepSettings, with_options

__all__ = ["solve_load_sweep", "biaxial_stresses"]


def biaxial_stresses(ratios=BIAXIAL_RATIOS, trace: float = 2.0) -> list[tuple[float, float, float]]:
    """Stresses (σ11, σ22, 0) with σ11/σ22 = r and σ11 + σ22 = ``trace`` (default: the paper's seven r of
    section 7, :data:`forcechain.published.BIAXIAL_RATIOS`)."""
    return [(trace * r / (1 + r), trace / (1 + r), 0.0) for r in ratios]


def solve_load_sweep(sample, bc, stresses, method: str = "ipm", *, tol: float = CERTIFICATE_TOL,
                     progress=None, settings: IPMSettings | None = None, sweep: SweepSettings | None = None,
                     **options):
    """Solve one sample under several loads, reusing work between them; list of :class:`Solution`.

    A load that ipm does not certify (after one cold retry of a warm start) is solved by HiGHS dual simplex
    (the message says so).

    Parameters
    ----------
    sample : Sample; bc : boundary condition (name or instance).
    stresses : sequence of (σ11, σ22, σ12); e.g. :func:`biaxial_stresses` for the paper's seven.
    method : "ipm" (warm), "path" (the loads must lie on one straight path, in order: one load path from the first
        to the last, :func:`forcechain.load_path`, its states read off at each; ``options`` go to the path's cold
        start) or any method name of :func:`forcechain.solve` (cold).
    settings, options : the solver's settings and keywords (for "ipm": :class:`IPMSettings` and its fields).
    sweep : :class:`~forcechain.solvers.settings.SweepSettings` (when a load starts warm).
    """
    from ..problem import assemble
    stresses = [tuple(np.asarray(st, dtype=np.float64)) for st in stresses]
    if not stresses:
        raise InputError("stresses is empty: give at least one (σ11, σ22, σ12), e.g. biaxial_stresses()")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a small-cell warning is given once below, not per load
        problems = [assemble(sample, bc, st) for st in stresses]
    if method == "path":
        return _sweep_on_path(sample, bc, stresses, tol, progress, options)
    if method != "ipm":
        from . import solve  # the front door, for any other method
        if settings is not None:
            options = {**options, "settings": settings}
        return [solve(p, method=method, tol=tol, **options) for p in problems]
    if "start" in options or "normal_equations" in options:
        raise InputError("solve_load_sweep chooses start and normal_equations itself: do not pass them")
    settings = with_options(settings or IPMSettings(), options, "ipm")
    sweep = sweep or SweepSettings()
    ne = normal_equations_for(problems[0], settings)
    out = []
    try:
        prev = None
        prev_Fk = None
        for p in problems:
            Fk = p.direction_force_target if p.direction_force_target is not None else p.F
            if prev is not None and np.max(np.abs(Fk - prev_Fk)) > sweep.warm_max_change * np.max(np.abs(prev_Fk)):
                prev = None  # a large load change: a warm start costs more iterations than it saves
            prev_Fk = Fk
            snap = {"mu": sweep.warm_mu}
            sol = solve_ipm(p, tol=tol, settings=settings, normal_equations=ne, start=prev, progress=progress,
                            _snapshot=snap)
            if not sol.success and prev is not None:  # a warm start that went wrong: one cold retry
                snap = {"mu": sweep.warm_mu}
                sol = solve_ipm(p, tol=tol, settings=settings, normal_equations=ne, progress=progress, _snapshot=snap)
            if not sol.success:  # as method="auto" does: HiGHS decides, and the message says so
                fb = solve_highs(p, algorithm="simplex", tol=tol, method_name="highs-ds")
                sol = dataclasses.replace(
                    fb, message=f"sweep: ipm not certified ({sol.message}); fell back to highs-ds: {fb.message}",
                    solve_seconds=sol.solve_seconds + fb.solve_seconds)
            out.append(sol)
            prev = snap.get("point") if sol.success else None
    finally:
        ne.free()
    return out


def _sweep_on_path(sample, bc, stresses, tol, progress, options):
    """The loads of a sweep read off one load path from the first to the last (each certified at its load)."""
    from .path import load_path
    S = np.array(stresses)
    if len(S) == 1 or np.array_equal(S[0], S[-1]):
        raise InputError("method='path' needs at least two different loads, the first and last the ends of the path")
    d = S[-1] - S[0]
    ts = (S - S[0]) @ d / (d @ d)
    off = np.max(np.abs(S - (S[0] + ts[:, None] * d[None, :])))
    if off > 1e-12 * np.max(np.abs(S)) or np.any(np.diff(ts) < 0):
        raise InputError("method='path' needs loads on one straight path in order (e.g. biaxial_stresses at a fixed "
                         f"trace; these are {off:.3g} off the line or out of order): use method='ipm'")
    ts = np.clip(ts, 0.0, 1.0)
    path = load_path(sample, bc, S[0], S[-1], tol=tol, progress=progress, at=ts, **options)
    return [path.states[float(t)] for t in ts]
