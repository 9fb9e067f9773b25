"""The paper's method (section 5): lubricated viscous dynamics relaxed to equilibrium.

Equations
---------
Contact l carries the lubrication force of a squeeze film whose viscosity
coefficient diverges non-integrably as the gap closes,

    f_l = ξ(h_l) dδu_l/dt,        ξ(h) = η a (a/h)^p,        p ∈ {1, 1.5, 2},

(``xi="1/h"``: the law between two close spheres; ``"1/h^1.5"``: two parallel
cylinders; ``"1/h^2"``, the default: the affine-scaling flow, see below).
Inertia is neglected, so at every instant the viscous forces balance the
load, ``Gᵀ f = F``, and the generalized velocities solve the sparse
symmetric positive-definite system

    (Gᵀ Ξ(h) G) U̇ = F,        Ξ = diag ξ(h_l),        ḣ = −G U̇.

As t → ∞ the velocities vanish, ``h_l → 0`` and ``f_l → f*_l`` on the active
set C*, and the other gaps stay open (docs/theory.md, "The paper's method: viscous dynamics"). With p = 2 this is the
continuous affine-scaling method for P1 (``Gᵀ H⁻² G`` is the affine-scaling
metric and ``f = H⁻² G U̇`` its dual estimate): the paper's algorithm is an
interior-point method in disguise.

Units and time scale
--------------------
η is a viscosity (force·time/length²) and a the lattice spacing. Time is
reported in units of ``T = η a²/f_s`` with ``f_s = max_k |F_k|`` (eq. 5, the
problem's force scale): the time for a contact loaded by f_s with gap a to
close by a. Gaps are length, velocities length/T, the power ``P = F·U̇`` is
force·length/T, the work ``W = F·U`` force·length. Times depend on η only
through T, and under the ASD they scale as α^(1−p) (gaps scale with α); the
trajectory in steps does not depend on η, α or |σ| at all.

Time stepping
-------------
Explicit Euler with an adaptive step: no gap may shrink by more than a
fraction θ in one step,

    Δt = θ / max_l (δu̇_l / max(h_l, h_c)),      capped at ``max_growth``·Δt_prev,

so the step grows (geometrically for p = 2) as the closing contacts slow
down, and shrinks when a contact closes fast. The gaps are updated
incrementally, ``h ← h − Δt G U̇``, never recomputed as ``h0 − G U`` (that
difference cancels catastrophically once gaps are 10⁻⁸ of h0). θ ≤ 2/3 is the
step of the long-step affine-scaling method proved convergent even on
degenerate problems (Tsuchiya & Muramatsu, SIAM J. Optim. 5, 1995), hence the
default.

``h_c = gap_cutoff · mean(h0)`` is the lubrication cut-off familiar from
Stokesian dynamics: below it ξ stays at ξ(h_c) and the step rule uses h_c, so
an almost closed contact may close by at most θ h_c per step (an overlap of
that size is allowed; the final exact solve removes it). It keeps the ratio of
viscosities bounded, which the linear algebra needs when only a few contacts
are nearly closed (p = 1: a single nearly closed contact otherwise freezes
the run); with p = 2 the closing set shrinks together and the cut-off is
reached only well after convergence.

Linear algebra
--------------
``K = Gᵀ Ξ G`` has the pattern of the lattice (each disc coupled to its six
neighbours) plus the three strain columns, which are dense (every contact
touches ε). With three dense columns a fill-reducing ordering simply puts
them last and the sparse Cholesky of the full matrix costs the same as that of
the disc block alone (measured: 0.27 s vs 0.26 s at n = 6 400 with CHOLMOD),
so no Schur complement is needed. The pattern of K is fixed: its values are
one sparse product ``K.data = P ξ`` per step (the interior point's
:class:`~forcechain.solvers.linalg.NormalEquations`, built once), and with MKL
PARDISO the ordering and symbolic analysis are done once. Back ends: PARDISO
(through :mod:`forcechain.solvers.linalg`), CHOLMOD (``cholespy``, the
``fast`` extra), SuperLU (scipy, always there).

Regularisation. With every h > 0 and the rigid motions pinned, G has full
column rank and K is positive definite. Numerically it is not: as contacts of
C* close, ξ on them diverges while rattlers, the sideways slide of discs held
on one lattice line, and other mechanisms of the active network are held only
by open contacts, so K mixes entries 10²⁰ apart and the pivots of those soft
motions drown in rounding (the factorisation then reports "not positive
definite"). The solve uses ``K + μ diag(K)``, μ = ``regularization``
(1e-15 by default, a few rounding units; multiplied by 100 on each failed
factorisation, up to 1e-7):
a drag on each disc proportional to its own lubrication, which removes the
numerical singularity and leaves the forces balanced to a relative μ. The
balance ``|Gᵀ f − F|/f_s`` of the viscous forces is computed every step
(``ViscousState.force_balance``) so that an inaccurate solve shows.

Convergence and the final step
------------------------------
The closing set is read by force, never by gap (some contacts end nearly
closed with no force): ``S = {l : f_l > force_rtol · f_s}``. When the relative
power ``P Δt / W`` (the fraction by which the last step increased the work)
is below ``power_rtol`` and S has not changed over ``window`` steps, the
driver hands S to :func:`forcechain.solvers.finish.finish`: the exact
equilibrium on S and its certificate (docs/theory.md, "The certificate"). A certified answer is
returned; otherwise the dynamics goes on (the force threshold is lowered
tenfold, in case the answer has forces below it) and the exact solve is tried
again ``window`` steps later. After ``max_steps`` steps the last attempt is
returned as it is, ``status == "failed"`` unless it certifies: an uncertified
answer is never reported as converged.
"""
from __future__ import annotations

import atexit
import sys
import time
import weakref
from dataclasses import dataclass, replace

import numpy as np

from ..certificate import CERTIFICATE_TOL
from ..errors import InputError, SolverError
from ..solution import ACTIVE_RTOL, Solution
from .exact import ExactSolver
from .finish import finish
from .linalg import NormalEquations, resolve_backend
from .settings import XI_LAWS, ViscousSettings, with_options


#: A gap below this fraction of mean(h0) counts as "nearly closed" in the trajectory record.
NEARLY_CLOSED_RTOL = 1e-4

#: Linear-algebra back ends accepted by ``backend=``.
VISCOUS_BACKENDS = ("auto", "pardiso", "cholmod", "superlu")


# --------------------------------------------------------------------------- state

@dataclass(frozen=True, eq=False)
class ViscousState:
    """One configuration of the viscous dynamics and the velocities there (frozen).

    Attributes
    ----------
    step : steps taken since :func:`init`.
    time : physical time, units of T = η a²/f_s.
    dt : the last step Δt (T); 0 at init.
    U : (m,) generalized displacements (length; ε dimensionless).
    gap : (N,) gaps h (length), updated incrementally.
    velocity : (m,) U̇ at this configuration (length/T).
    closing_rate : (N,) δu̇ = G U̇ (length/T), positive when the gap closes.
    force : (N,) viscous forces ``f = ξ(h) δu̇`` (force); ``Gᵀ f = F`` up to ``force_balance``.
    work : F·U (force·length).
    power : F·U̇ = Σ ξ δu̇² ≥ 0 (force·length/T).
    relative_power : P Δt / W of the last step (fraction of work gained; inf at init).
    force_balance : |Gᵀ f − F|_∞ / f_s of this solve.
    regularization : μ used by this solve.
    xi : the ξ law; exponent : its p; gap_cutoff : h_c (length).
    """

    step: int
    time: float
    dt: float
    U: np.ndarray
    gap: np.ndarray
    velocity: np.ndarray
    closing_rate: np.ndarray
    force: np.ndarray
    work: float
    power: float
    relative_power: float
    force_balance: float
    regularization: float
    xi: str
    exponent: float
    gap_cutoff: float

    def closing_set(self, force_scale: float, force_rtol: float) -> np.ndarray:
        """(N,) bool: contacts whose viscous force exceeds ``force_rtol · force_scale``."""
        return self.force > force_rtol * force_scale


# --------------------------------------------------------------------------- the velocity solve

class _Operator:
    """The viscous velocity system ``(K + μ diag K) U̇ = F``, K = Gᵀ Ξ G, on the shared normal matrix
    (:class:`~forcechain.solvers.linalg.NormalEquations`: the pattern, the map Ξ → K and the analysis once)."""

    def __init__(self, problem, backend: str, settings: ViscousSettings):
        self.ne = NormalEquations(problem, backend, pardiso=settings.pardiso)
        self.G, self.GT = problem.G, problem.G.T.tocsr()
        self.backend = self.ne.backend
        self.max_regularization = settings.max_regularization

    @property
    def n_factorizations(self) -> int:
        return self.ne.n_factorizations

    def free(self) -> None:
        self.ne.free()

    def solve(self, xi, rhs, mu):
        """Solve (K + μ diag K) x = rhs with K = Gᵀ diag(xi) G; returns (x, μ used)."""
        ne, top = self.ne, self.max_regularization
        data = ne.assemble(xi)
        diag = ne.diagonal_positions
        d = data[diag].copy()
        while True:
            vals = data.copy()
            vals[diag] += mu * d
            try:
                ne.factor_values(vals)
                x = ne.solve_regularised(rhs)
            except (ValueError, RuntimeError) as exc:  # not positive definite: raise μ
                if mu >= top:
                    raise SolverError(f"velocity system not positive definite even with regularization {mu:g} ({exc})") from None
                mu = mu * 100.0 if mu > 0 else 1e-15
                continue
            # K is positive definite, so F·K⁻¹F > 0: anything else is a broken factorisation
            if np.all(np.isfinite(x)) and float(rhs @ x) > 0:
                return x, mu
            if mu >= top:
                raise SolverError(f"velocity system gave a non-descent or non-finite velocity even with regularization {mu:g}")
            mu = mu * 100.0 if mu > 0 else 1e-15


_OPERATORS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
# release the factorisations (MKL memory) while the interpreter is still whole
atexit.register(_OPERATORS.clear)


def release(problem) -> None:
    """Drop the cached operator and factorisation of ``problem`` (done by :func:`solve_viscous` at the end)."""
    ops = _OPERATORS.pop(problem, None) or {}
    for op in ops.values():
        op.free()


def _operator(problem, settings: ViscousSettings) -> _Operator:
    """The cached fixed-pattern operator of ``problem`` (built on first use)."""
    name = resolve_backend(settings.backend, VISCOUS_BACKENDS, " for viscous")
    ops = _OPERATORS.setdefault(problem, {})
    if name not in ops:
        ops[name] = _Operator(problem, name, settings)
    return ops[name]


def _velocities(problem, op, gap, exponent, cutoff, mu):
    """U̇, δu̇, f, P and the force balance at gaps ``gap`` (see the module docstring for units).

    ξ is evaluated relative to its largest value, ``ξ̃ = (h_ref/max(h, h_c))^p`` with h_ref the
    smallest effective gap, so the system is solved in O(1) numbers whatever the gaps; the
    scale ``c = ξ(h_ref)`` comes back in the velocities only.
    """
    a = problem.length_scale
    fs = problem.force_scale
    heff = np.maximum(gap, cutoff)
    href = float(heff.min())
    xt = (href / heff) ** exponent
    Fn = problem.F / fs
    vt, mu = op.solve(xt, Fn, mu)
    du_t = op.G @ vt
    f = xt * du_t                       # units of f_s, exactly the forces (scale-free)
    c = (a / href) ** exponent / a      # ξ(h_ref) in units of η (T = η a²/f_s): f/f_s = c ξ̃ δu̇ T
    v = vt / c
    du = du_t / c
    balance = float(np.max(np.abs(op.GT @ f - Fn)))
    power = float(problem.F @ v)
    return v, du, f * fs, power, balance, mu


# --------------------------------------------------------------------------- init / step

def init(problem, settings: ViscousSettings | None = None, **options) -> ViscousState:
    """The undeformed state (U = 0, h = h0) and its velocities.

    ``settings``: :class:`~forcechain.solvers.settings.ViscousSettings` (or its fields as keywords): here
    ``xi`` (the ξ law, one of :data:`XI_LAWS`), ``gap_cutoff`` (h_c as a fraction of mean(h0)),
    ``regularization`` (the initial μ of ``(K + μ diag K) U̇ = F``) and ``backend``.
    """
    st = with_options(settings or ViscousSettings(), options, "viscous")
    p = XI_LAWS[st.xi]
    op = _operator(problem, st)
    cutoff = st.gap_cutoff * problem.gap_scale
    gap = np.array(problem.h0, dtype=np.float64)
    U = np.zeros(problem.n_dof)
    v, du, f, P, bal, mu = _velocities(problem, op, gap, p, cutoff, st.regularization)
    return _freeze(ViscousState(0, 0.0, 0.0, U, gap, v, du, f, 0.0, P, np.inf, bal, mu, st.xi, p, cutoff))


def step(problem, state: ViscousState, settings: ViscousSettings | None = None, **options) -> ViscousState:
    """Advance ``state`` by one explicit step and return the new state with its velocities.

    Δt is the largest step that closes no gap by more than the fraction ``theta``
    (gaps below the cut-off count as h_c), at most ``max_growth`` times the last
    one (both fields of ``settings``, or keywords); then ``U ← U + Δt U̇``, ``h ← h − Δt G U̇``, and the
    velocity system is solved at the new gaps. Raises :class:`~forcechain.errors.SolverError` when no
    contact closes on the first step (the load cannot be carried: P1 unbounded).
    """
    st = with_options(settings or ViscousSettings(), options, "viscous")
    op = _operator(problem, st)
    du = state.closing_rate
    rate = du / np.maximum(state.gap, state.gap_cutoff)
    rmax = float(rate.max(initial=0.0))
    if rmax > 0:
        dt = st.theta / rmax
        if state.dt > 0:
            dt = min(dt, st.max_growth * state.dt)
    elif state.dt > 0:
        dt = st.max_growth * state.dt
    else:
        raise SolverError("no contact closes under the load: the viscous flow opens every gap (P1 unbounded); check "
                          "the stress against eq. 11")
    dU = dt * state.velocity
    gap = state.gap - dt * du
    U = state.U + dU
    gained = float(problem.F @ dU)
    work = float(problem.F @ U)
    rel = gained / work if work > 0 else np.inf
    v, du_new, f, P, bal, mu = _velocities(problem, op, gap, state.exponent, state.gap_cutoff, state.regularization)
    return _freeze(replace(state, step=state.step + 1, time=state.time + dt, dt=dt, U=U, gap=gap, velocity=v,
                           closing_rate=du_new, force=f, work=work, power=P, relative_power=rel,
                           force_balance=bal, regularization=mu))


def _freeze(state: ViscousState) -> ViscousState:
    for arr in (state.U, state.gap, state.velocity, state.closing_rate, state.force):
        arr.setflags(write=False)
    return state


# --------------------------------------------------------------------------- driver

def _closing(force, prev_force, force_scale, force_rtol, decay):
    """The closing set, by force: ``f > force_rtol·f_s`` and not collapsing (``f ≥ decay·f_prev``).

    Forces on C* converge to f* > 0, forces on the other contacts die away (by
    about (1 − θ)^p per step once the closing set is clear), so a contact whose
    force still drops fast is on its way out, even while above the threshold.
    """
    return (force > force_rtol * force_scale) & (force >= decay * prev_force)


_TRAJECTORY_FIELDS = ("step", "time", "dt", "work", "power", "relative_power", "n_closing",
                      "n_nearly_closed", "min_gap", "force_balance")


class _Record:
    """The trajectory of a run (``ViscousSettings.record``): one row per state from init on."""

    def __init__(self, on: bool, gap_scale: float):
        self.rows = [] if on else None
        self.gap_scale = gap_scale

    def note(self, s: ViscousState, closing) -> None:
        if self.rows is not None:
            self.rows.append((s.step, s.time, s.dt, s.work, s.power, s.relative_power, int(closing.sum()),
                              int(np.count_nonzero(s.gap < NEARLY_CLOSED_RTOL * self.gap_scale)), float(s.gap.min()),
                              s.force_balance))

    def arrays(self):
        if self.rows is None:
            return None
        cols = list(zip(*self.rows)) if self.rows else [[] for _ in _TRAJECTORY_FIELDS]
        out = {}
        for name, col in zip(_TRAJECTORY_FIELDS, cols):
            dtype = np.int64 if name in ("step", "n_closing", "n_nearly_closed") else np.float64
            out[name] = np.asarray(col, dtype=dtype)
        return out


def solve_viscous(problem, *, tol: float = CERTIFICATE_TOL, settings: ViscousSettings | None = None,
                  progress: bool | None = None, **options) -> Solution:
    """Relax ``problem`` by the lubricated viscous dynamics and return a certified :class:`Solution`.

    Parameters
    ----------
    problem : Problem from :func:`forcechain.assemble` (any boundary condition).
    tol : tolerance of every relative certificate residual.
    settings : :class:`~forcechain.solvers.settings.ViscousSettings`, or its fields as keywords: ``xi``
        (``"1/h^2"``, the affine-scaling flow, fast; ``"1/h^1.5"`` or ``"1/h"``, lubrication between
        spheres: physically the paper's, but slow, see docs/benchmarks.md), ``theta``, ``max_steps``,
        ``power_rtol``, ``force_rtol``, ``window``, ``max_growth``, ``gap_cutoff``, ``regularization``,
        ``backend``, and ``record``: keep the trajectory in ``Solution.trajectory`` (dict of 1-D arrays, one
        entry per state from init on: step, time [T], dt [T], work [force·length], power [force·length/T],
        relative_power, n_closing (by force), n_nearly_closed (gap < 1e-4 mean(h0)), min_gap [length],
        force_balance).
    progress : tqdm bar on stderr (step, time, power, closing contacts); None shows it
        only on a terminal, False never.

    The exact solve is tried once the last step raised the work by less than ``power_rtol`` and the
    closing set has not changed over ``window`` steps; ``Solution.iterations`` is the number of steps and
    ``Solution.message`` says how many exact solves were tried.
    """
    t0 = time.perf_counter()
    st = with_options(settings or ViscousSettings(), options, "viscous")
    if not (np.isfinite(tol) and tol > 0):
        raise InputError(f"tol = {tol!r} must be a positive number, e.g. 1e-8")
    fs = problem.force_scale
    state = init(problem, st)
    backend_name = _operator(problem, st).backend
    version = f"forcechain viscous ξ={st.xi} θ={st.theta:.4g} ({backend_name})"
    record = _Record(st.record, problem.gap_scale)

    def attempt(s, closing):
        """finish() on the closing set; success only if the *exact* solve on it certified."""
        f0 = np.where(closing, s.force, 0.0)
        what = f"viscous ξ={st.xi}, {s.step} steps"

        def ending(force):
            with ExactSolver(problem, settings=st.exact, pardiso=st.pardiso) as exact:
                return finish(problem, force=force, U=s.U, method="viscous", version=version, what=what, t0=t0,
                              iterations=s.step, tol=tol, trajectory=record.arrays(), exact=exact, repair=st.repair)
        sol = ending(f0)
        # finish() falls back to certifying (f0, U0) themselves when the exact solve fails; the
        # viscous forces can pass the 1e-8 certificate while still carrying ~1e-6 f_s on
        # contacts that are about to open, so only the exact answer ends the run.
        exact = sol.force is not f0
        if sol.success and exact:
            # the closing set may hold a contact whose exact force is zero: drop it and solve again
            weak = sol.active & (sol.force <= ACTIVE_RTOL * fs)
            if weak.any():
                f1 = np.where(sol.active & ~weak, sol.force, 0.0)
                sol = ending(f1)
                exact = sol.force is not f1
        return sol, bool(sol.success and exact)

    bar = None
    if progress is not False:
        from tqdm import tqdm
        bar = tqdm(total=st.max_steps, desc=f"viscous {problem.sample.label}", unit="step", file=sys.stderr,
                   disable=None if progress is None else False, leave=False)
    rtol = st.force_rtol
    prev_force = state.force
    closing = _closing(state.force, prev_force, fs, rtol, st.force_decay)
    record.note(state, closing)
    stable, attempts, wait, backoff = 0, 0, 0, st.window
    sol, done = None, False
    try:
        while state.step < st.max_steps:
            prev_force = state.force
            state = step(problem, state, st)
            new = _closing(state.force, prev_force, fs, rtol, st.force_decay)
            stable = stable + 1 if np.array_equal(new, closing) else 0
            closing = new
            record.note(state, closing)
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"t={state.time:.3g}T P·Δt/W={state.relative_power:.1e} closing={int(closing.sum())}",
                                    refresh=False)
            wait = max(wait - 1, 0)
            if state.relative_power < st.power_rtol and stable >= st.window and wait == 0:
                attempts += 1
                sol, done = attempt(state, closing)
                if done:
                    break
                # not yet: go on, retry later (exponential back-off), look for smaller forces too
                backoff *= 2
                wait = backoff
                rtol = max(rtol / 10.0, ACTIVE_RTOL)
                stable = 0
    finally:
        if bar is not None:
            bar.refresh()  # the last state is shown once even when every step came within tqdm's mininterval
            bar.close()
        release(problem)
    if not done:
        attempts += 1
        sol, done = attempt(state, closing)
        if not sol.success:
            return replace(sol, message=f"{sol.message}; not converged after max_steps = {st.max_steps} steps "
                                        f"(relative power {state.relative_power:.2g}, {attempts} exact solve(s) tried): "
                                        "raise max_steps, or use xi='1/h^2'", solve_seconds=time.perf_counter() - t0)
    return replace(sol, message=f"{sol.message}; {attempts} exact solve(s)", solve_seconds=time.perf_counter() - t0)
