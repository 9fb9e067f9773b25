"""The driver of a load path: :func:`load_path` (docs/theory.md, "Load paths").

One cold solve at t = 0 (``solve(..., method=)``); then, interval after interval, the forces of the set are
linear in t (two right-hand sides of its bordered system, :class:`~.system.SetSystem`), the interval ends where
the first of them reaches zero (a ratio test on f(t) = f(t_k) + (t − t_k) df), and at that breakpoint
:func:`~.pivot.settle` pivots to the next interval's set. Each interval's state is certified at its midpoint.
"""
from __future__ import annotations

import time
import warnings

import numpy as np

from ...certificate import CERTIFICATE_TOL, certify
from ...errors import CertificateError, InputError, SolverError
from ...mechanics import as_stress
from ..linalg import resolve_backend
from ..settings import ExactSettings, PardisoSettings, PathSettings
from .pivot import settle
from .result import LoadPath, PathEvent, PathInterval, lambdas_of, problem_at, state_solution, strain_operator
from .system import SetSystem, disc_order_of

__all__ = ["load_path"]


def _bar(progress, desc):
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    if progress is False:
        return None
    return tqdm(total=1.0, desc=desc, leave=False, delay=0 if progress else 3.0,
                bar_format="{desc}: t = {n:.4f} [{elapsed}]{postfix}")


def _ends(sample, bc, stress_start, stress_end):
    from ...problem import assemble
    d = int(getattr(sample, "dimension", 2))
    a = as_stress(stress_start, d)
    b = as_stress(stress_end, d)
    if np.array_equal(a, b):
        raise InputError(f"stress_start and stress_end are equal ({tuple(a.tolist())}): a path needs two different "
                         "loads; for one load use forcechain.solve")
    problems = []
    for name, st in (("stress_start", a), ("stress_end", b)):
        try:
            with warnings.catch_warnings():
                if problems:
                    warnings.simplefilter("ignore")  # the sample's warnings once, from the first end
                problems.append(assemble(sample, bc, st))
        except InputError as exc:
            # the cone of eq. 11 is convex: both ends carried means every load between them is
            raise type(exc)(f"{name}: {exc}") from None
    return problems


def load_path(sample, bc, stress_start, stress_end, *, method: str = "auto", at=(), tol: float = CERTIFICATE_TOL,
              settings: PathSettings | None = None, exact: ExactSettings | None = None,
              pardiso: PardisoSettings | None = None, progress=None, cold_settings=None, **options) -> LoadPath:
    """Every rearrangement of ``sample`` along σ(t) = (1 − t) stress_start + t stress_end, t ∈ [0, 1], exactly.

    Parameters
    ----------
    sample, bc : as for :func:`forcechain.assemble` (every sample kind and boundary condition).
    stress_start, stress_end : (σ11, σ22, σ12) at t = 0 and t = 1; both must satisfy eq. 11, and then every load
        between them does (the cone is convex).
    method : the method of the one cold solve at t = 0 (any of :func:`forcechain.available_methods`).
    at : values of t in [0, 1] whose states are returned in ``LoadPath.states`` (certified Solutions).
    tol : the certificate's tolerance.
    settings : :class:`~forcechain.solvers.settings.PathSettings`; ``exact``, ``pardiso``: the settings of the
        factorisations of the path's sets.
    cold_settings, options : the cold solve's settings object and keywords.
    progress : True, False or None (a bar once the path takes a few seconds).
    """
    t_begin = time.perf_counter()
    st = settings or PathSettings()
    if not isinstance(st, PathSettings):
        raise InputError(f"settings of type {type(st).__name__} are not for a load path: give a PathSettings "
                         "(the cold solve's go in cold_settings=)")
    ts = _requested(at)
    pa, pb = _ends(sample, bc, stress_start, stress_end)
    from .. import solve
    cold = solve(pa, method=method, tol=tol, settings=cold_settings, progress=progress, **options)
    if not cold.success:
        raise CertificateError(f"the cold solve at t = 0 ({cold.method}) is not certified: {cold.message}")
    if resolve_backend("auto") != "pardiso":
        raise SolverError("a load path needs MKL PARDISO (the bordered LDLᵀ of its sets and their Schur updates): "
                          "install the 'fast' extra")
    F0, dF = pa.F, pb.F - pa.F
    scale = np.maximum(pa.equilibrium_scale, pb.equilibrium_scale)
    L = strain_operator(pa)
    system = SetSystem(pa, np.column_stack([F0, dF, L.T]), st, exact=exact, pardiso=pardiso,
                       disc_order=disc_order_of(pa, pardiso), scale=scale)
    tracer = _Tracer(pa, pb, system, st, scale, L, tol, cold.solver_version, ts)
    bar = _bar(progress, f"path {sample.label}")
    try:
        tracer.run(cold, bar)
    finally:
        system.free()
        if bar is not None:
            bar.close()
    stats = {"pivots": tracer.pivots, **system.stats, "closures": tracer.closures, "centrings": tracer.centrings}
    return LoadPath(pa, pb, tuple(tracer.events), tuple(tracer.intervals), tracer.initial, cold, tracer.states,
                    time.perf_counter() - t_begin, stats, tol)


def _requested(at) -> np.ndarray:
    try:
        ts = np.atleast_1d(np.asarray(at, dtype=np.float64))
    except (TypeError, ValueError):
        raise InputError(f"at = {at!r} is not a list of numbers: give values of t in [0, 1]") from None
    bad = ts[~((ts >= 0.0) & (ts <= 1.0))]
    if bad.size:
        raise InputError(f"at holds t = {float(bad[0])!r} outside [0, 1]: the path runs from t = 0 (stress_start) to "
                         "t = 1 (stress_end)")
    return np.unique(ts)


class _Tracer:
    """The loop over intervals and breakpoints (the working state of :func:`load_path`)."""

    def __init__(self, pa, pb, system, st, scale, L, tol, version, ts):
        self.pa, self.pb, self.system, self.st, self.scale, self.L = pa, pb, system, st, scale, L
        self.tol, self.version, self.ts = tol, version, ts
        self.F0, self.dF = pa.F, pb.F - pa.F
        self.fs = max(pa.force_scale, pb.force_scale)
        self.events, self.intervals, self.states = [], [], {}
        self.initial = None
        self.basis_sizes = []
        self.pivots = self.closures = self.centrings = 0

    def strain(self, U) -> np.ndarray:
        return self.L @ U

    def run(self, cold, bar):
        pa = self.pa
        active = cold.active.copy()
        U = cold.U.copy()
        t = 0.0
        before, strain_before = active.copy(), self.strain(U)
        carrying = before
        first = True
        while True:
            s = settle(self.system, pa, active, U, t, self.F0, self.dF, self.scale, self.st)
            self.pivots += s.pivots
            self._close(active, U)
            if self.st.center:
                self._centre(active, U)
            carrying = active & (s.force > self.st.tie_rtol * self.fs)
            carrying |= active & (s.rate > self.st.tie_rtol * self.fs)
            event = PathEvent(t, np.nonzero(before & ~carrying)[0], np.nonzero(carrying & ~before)[0], s.pivots,
                              s.degenerate, s.tie, self.strain(U) - strain_before)
            if first:
                self.initial = event if (event.n_changed or s.pivots) else None
                first = False
            else:
                self.events.append(event)
            t_end = self._end(t, s.force, s.rate, active)
            self._interval(t, t_end, active, carrying, U, s.force, s.rate)
            self.basis_sizes.append((int(active.sum()), int(carrying.sum())))
            if bar is not None:
                bar.update(t_end - bar.n)
                bar.set_postfix_str(f"{len(self.events)} events, {self.pivots} pivots, {int(active.sum())} active",
                                    refresh=False)
            if t_end >= 1.0:
                return
            t = t_end
            before, strain_before = carrying, self.strain(U)

    def _end(self, t, force, rate, active) -> float:
        dec = np.nonzero(active & (rate < -self.st.tie_rtol * self.fs))[0]
        if dec.size == 0:
            return 1.0
        dt = float(np.min(force[dec] / -rate[dec]))
        if t + dt >= 1.0 - self.st.end_rtol:
            return 1.0  # forces that reach zero at t = 1 itself (a load on the boundary of eq. 11): no event
        return t + max(dt, 0.0)

    def _close(self, active, U):
        """Close the set again (one solve) when U has drifted from G_C U = h0_C by rounding."""
        pa = self.pa
        r = np.where(active, pa.h0 - pa.G @ U, 0.0)
        if np.max(np.abs(r)) > self.st.closure_rtol * pa.gap_scale:
            x, _ = self.system.solve(active, U, np.zeros(pa.n_dof), r)
            U += x[:, 0]
            self.closures += 1

    def _centre(self, active, U):
        """Push the closed contacts without force open along the set's mechanisms (one solve), by at most half the
        distance to any other contact and a mean gap, so that they do not block the next event's mechanism."""
        pa = self.pa
        gap = pa.h0 - pa.G @ U
        hs = pa.gap_scale
        Z = ~active & (gap <= self.st.gap_rtol * hs)
        if not Z.any():
            return
        push = -(pa.G[Z].T @ np.ones(int(Z.sum())))
        x, _ = self.system.solve(active, U, push, np.zeros(pa.n_contacts))
        self.centrings += 1
        V = x[:, 0]
        GV = pa.G @ V
        gmax = float(np.max(np.abs(GV)))
        if gmax == 0.0 or np.any(GV[Z] > -1e-9 * gmax):
            return  # some of them would close further, or stay: leave U where it is
        others = ~active & ~Z & (GV > self.st.pivot_rtol * gmax)
        tau = 0.5 * float(np.min(gap[others] / GV[others], initial=np.inf))
        tau = min(tau, hs / float(np.min(-GV[Z])))
        U += tau * V

    def _unique(self, basis, carrying, U) -> bool:
        """Whether no mechanism of the carrying set C moves the strain: every strain functional L_i is a combination
        of C's rows of G. Read on the working set B ⊇ C (no solve: the functionals are fixed right-hand sides):
        B has no self-stress, so L_i is one of C's combinations iff B's least-squares combination is exact and
        vanishes on B \\ C."""
        x, f = self.system.loads_on(basis, U, slice(2, 2 + self.L.shape[0]))
        w = self.system.w
        exact = np.abs(x / w[:, None]).max(axis=0) <= 1e-9 * np.abs(self.L.T * w[:, None]).max(axis=0)
        extra = basis & ~carrying
        off = np.abs(f[extra]).max(axis=0, initial=0.0) <= 1e-9 * np.abs(f).max(axis=0)
        return bool(np.all(exact & off))

    def _interval(self, t0, t1, basis, active, U, force, rate):
        pa = self.pa
        tm = 0.5 * (t0 + t1)
        pm = problem_at(pa, self.pb, tm)
        fm = force + (tm - t0) * rate
        cert = certify(pm, fm, U, active, self.tol, self_stress_free=True)
        idx = np.nonzero(active)[0]
        keep = self.st.keep_states or any(t0 <= t <= t1 for t in self.ts)
        iv = PathInterval(t0, t1, int(idx.size), self.strain(U), lambdas_of(pa, U), self._unique(basis, active, U), cert,
                          idx if keep else None, force[idx].copy() if keep else None,
                          rate[idx].copy() if keep else None, U.copy() if keep else None)
        for t in self.ts:
            if t0 <= t <= t1 and t not in self.states:
                self.states[float(t)] = state_solution(problem_at(pa, self.pb, t), iv, float(t), self.tol,
                                                       self.version)
        if not self.st.keep_states and iv.U is not None:
            iv = PathInterval(t0, t1, iv.n_active, iv.strain, iv.lambdas, iv.strain_unique, cert)
        self.intervals.append(iv)
