"""The result of a load path: :class:`LoadPath`, its :class:`PathEvent` and :class:`PathInterval` records (frozen)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ...certificate import Certificate, certify
from ...errors import InputError
from ...mechanics import strain_coefficients, strain_from_lambdas
from ...solution import ACTIVE_RTOL, Solution

__all__ = ["LoadPath", "PathEvent", "PathInterval", "problem_at", "strain_operator", "lambdas_of"]


def problem_at(start, end, t: float):
    """The Problem of the load σ(t) = (1 − t)σ_start + tσ_end: G and h0 do not depend on the load, and F is linear in
    σ for every boundary condition (the strain entries' V σ, the perimeter loads' b_k ∝ F_k of eq. 5), as are the
    direction forces F_k, so both are interpolated rather than assembled again (equal to
    ``assemble(sample, bc, σ(t))`` to rounding)."""
    t = float(t)
    stress = (1.0 - t) * start.stress + t * end.stress
    F = (1.0 - t) * start.F + t * end.F
    arrays = [stress, F]
    Fk = None
    if start.direction_force_target is not None:
        Fk = (1.0 - t) * start.direction_force_target + t * end.direction_force_target
        arrays.append(Fk)
    for arr in arrays:
        arr.setflags(write=False)
    return dataclasses.replace(start, stress=stress, F=F, direction_force_target=Fk)


def _lambda_operator(problem):
    """(K, m) the linear map U → λ_k (the mean of δu_l/a over the contacts of direction k), or None unlabelled."""
    if problem.direction_force_target is None:
        return None
    K = problem.direction_force_target.shape[0]
    k = problem.contact_dir.astype(np.int64) - 1
    counts = np.bincount(k, minlength=K).astype(np.float64)
    rows = sp.csr_matrix((1.0 / (counts[k] * problem.sample.spacing), (k, np.arange(k.size))),
                         shape=(K, problem.n_contacts))
    return (rows @ problem.G).toarray()


def lambdas_of(problem, U) -> np.ndarray:
    """(λ_1 … λ_K) as :attr:`Solution.lambdas` (an empty array for a network without direction labels)."""
    Lam = _lambda_operator(problem)
    return np.zeros(0) if Lam is None else Lam @ U


def strain_operator(problem) -> np.ndarray:
    """(n_voigt, m) the linear map U → strain of :attr:`Solution.strain`: the last n_strain entries of U where the
    strain is a degree of freedom, else eq. 7 (its FCC form in 3-D) of the mean approaches λ_k."""
    m = problem.n_dof
    if problem.n_strain:
        L = np.zeros((problem.n_strain, m))
        L[:, m - problem.n_strain:] = np.eye(problem.n_strain)
        return L
    Lam = _lambda_operator(problem)
    if Lam is None:
        raise InputError("a load path of a packing without lattice directions needs a boundary condition with the "
                         "strain as a degree of freedom: use bc='periodic' or bc='pressure'")
    if problem.dimension == 2:
        E = np.array([strain_from_lambdas(e) for e in np.eye(3)]).T  # strain = E λ
    else:
        dirs = problem.sample.directions
        E = np.linalg.inv(strain_coefficients(dirs, np.ones(dirs.shape[0])))
    return E @ Lam


@dataclass(frozen=True, eq=False)
class PathEvent:
    """One breakpoint t_k: the contacts that left the set (``opened``) and joined it (``closed``), in the numbering
    of the Problem's contacts (``contacts/*`` of ``forcechain solve --out``); ``pivots`` done at t_k, of which
    ``degenerate`` of zero length; ``tie`` when several forces reached zero or several gaps closed together;
    ``strain_jump`` the strain after less the strain before."""

    t: float
    opened: np.ndarray
    closed: np.ndarray
    pivots: int
    degenerate: int
    tie: bool
    strain_jump: np.ndarray

    @property
    def n_changed(self) -> int:
        return int(self.opened.size + self.closed.size)

    def as_dict(self) -> dict:
        return {"t": self.t, "opened": self.opened.tolist(), "closed": self.closed.tolist(), "pivots": self.pivots,
                "degenerate": self.degenerate, "tie": self.tie, "strain_jump": self.strain_jump.tolist()}


@dataclass(frozen=True, eq=False)
class PathInterval:
    """One interval [t_start, t_end] of constant active set: its size, strain and λ_k (constant on it), whether the
    strain is unique there (no mechanism of the set moves it; None when not tested), the certificate of its state
    at the midpoint, and, when kept, the set (``active``, contact indices), the forces on it at t_start and their
    rate of change df/dt (linear in between), and the displacements U."""

    t_start: float
    t_end: float
    n_active: int
    strain: np.ndarray
    lambdas: np.ndarray
    strain_unique: bool | None
    certificate: Certificate
    active: np.ndarray | None = None
    force_start: np.ndarray | None = None
    force_rate: np.ndarray | None = None
    U: np.ndarray | None = None

    @property
    def force_end(self) -> np.ndarray | None:
        if self.force_start is None:
            return None
        return self.force_start + (self.t_end - self.t_start) * self.force_rate

    def as_dict(self) -> dict:
        return {"t_start": self.t_start, "t_end": self.t_end, "n_active": self.n_active,
                "strain": self.strain.tolist(), "lambda": self.lambdas.tolist(), "strain_unique": self.strain_unique,
                "certified": self.certificate.ok, "worst_residual": self.certificate.worst}


@dataclass(frozen=True, eq=False)
class LoadPath:
    """The exact equilibrium along σ(t) = (1 − t)σ_start + tσ_end, t ∈ [0, 1] (docs/theory.md, "Load paths").

    Attributes
    ----------
    start, end : the Problems of the two end loads (the same G and h0).
    events : the breakpoints t_1 < … < t_K in (0, 1), each a :class:`PathEvent`.
    intervals : the K + 1 intervals between them, each a :class:`PathInterval`.
    initial : the pivots at t = 0 from the cold solve's set to the set of the first interval (a PathEvent at t = 0,
        None when the cold solve's set was already that one).
    cold : the cold solve at t = 0 (a certified :class:`~forcechain.solution.Solution`).
    states : {t: Solution} at the t asked for (``load_path(..., at=...)``), each certified at its own load.
    solve_seconds : wall time of the whole path, the cold solve included.
    stats : counts of the work (pivots, factorisations, border columns solved, general solves, closure repairs,
        centring solves).
    """

    start: object
    end: object
    events: tuple
    intervals: tuple
    initial: PathEvent | None
    cold: Solution
    states: dict
    solve_seconds: float
    stats: dict = field(default_factory=dict)
    tol: float = 1e-8

    @property
    def sample(self):
        return self.start.sample

    @property
    def n_events(self) -> int:
        return len(self.events)

    @property
    def breakpoints(self) -> np.ndarray:
        return np.array([e.t for e in self.events])

    @property
    def certified(self) -> bool:
        """Every interval's state certified at its midpoint (and the cold solve)."""
        return bool(self.cold.success and all(iv.certificate.ok for iv in self.intervals))

    @property
    def strains(self) -> np.ndarray:
        """(K + 1, n_voigt) the strain of each interval."""
        return np.array([iv.strain for iv in self.intervals])

    @property
    def strain_jumps(self) -> np.ndarray:
        """(K, 3) the strain jump at each breakpoint."""
        return np.array([e.strain_jump for e in self.events]).reshape(len(self.events), self.start.stress.size)

    def problem_at(self, t: float):
        """The Problem of the load σ(t) (:func:`problem_at`)."""
        _check_t(t)
        return problem_at(self.start, self.end, t)

    def stress_at(self, t: float) -> np.ndarray:
        _check_t(t)
        return (1.0 - t) * self.start.stress + t * self.end.stress

    def interval_at(self, t: float) -> int:
        """Index of the interval holding t (at a breakpoint, the interval after it)."""
        _check_t(t)
        ends = np.array([iv.t_end for iv in self.intervals])
        return int(min(np.searchsorted(ends, t, side="right"), len(self.intervals) - 1))

    def state_at(self, t: float) -> Solution:
        """The certified equilibrium at σ(t) read off the path (the forces of its interval at t, its U)."""
        _check_t(t)
        if t in self.states:
            return self.states[t]
        iv = self.intervals[self.interval_at(t)]
        if iv.U is None:
            raise InputError(f"state_at({t!r}): this path kept no states (PathSettings.keep_states=False): trace it "
                             f"again with load_path(..., at=[{t!r}]) or keep_states=True")
        return state_solution(self.problem_at(t), iv, t, self.tol, self.cold.solver_version)

    def force_at(self, t: float) -> np.ndarray:
        """(N,) the forces at σ(t) (linear on each interval; at a breakpoint both sides agree)."""
        _check_t(t)
        iv = self.intervals[self.interval_at(t)]
        if iv.force_start is None:
            raise InputError(f"force_at({t!r}): this path kept no states (PathSettings.keep_states=False): trace it "
                             "again with keep_states=True")
        f = np.zeros(self.start.n_contacts)
        f[iv.active] = iv.force_start + (float(t) - iv.t_start) * iv.force_rate
        return f

    def breakpoint_forces(self) -> np.ndarray:
        """(K, N) the forces at each breakpoint t_k (those of the interval that starts there)."""
        out = np.zeros((self.n_events, self.start.n_contacts))
        for k, e in enumerate(self.events):
            out[k] = self.force_at(e.t)
        return out

    def summary(self) -> dict:
        """JSON-ready record: the keys of ``forcechain path --json``."""
        p = self.start
        s = p.sample
        worst = max((iv.certificate.worst for iv in self.intervals), default=0.0)
        return {
            "sample": s.kind, "dims": list(s.dims), "bc": p.bc.name, "alpha": s.alpha, "seed": s.seed,
            "n_discs": s.n_discs, "n_contacts": p.n_contacts,
            "stress_start": p.stress.tolist(), "stress_end": self.end.stress.tolist(),
            "n_events": self.n_events,
            "events": [{"t": e.t, "opened": e.opened.tolist(), "closed": e.closed.tolist()} for e in self.events],
            "intervals": [{"t_start": iv.t_start, "t_end": iv.t_end, "n_active": iv.n_active,
                           "strain": iv.strain.tolist()} for iv in self.intervals],
            "certificate": {"ok": self.certified, "intervals": len(self.intervals),
                            "failed": int(sum(not iv.certificate.ok for iv in self.intervals)),
                            "worst_residual": worst, "tol": self.tol, "cold_start": self.cold.success},
            "strain_unique": [iv.strain_unique for iv in self.intervals],
            "pivots": int(sum(e.pivots for e in self.events)),
            "degenerate_pivots": int(sum(e.degenerate for e in self.events)),
            "ties": int(sum(e.tie for e in self.events)),
            "initial": None if self.initial is None else self.initial.as_dict(),
            "cold_method": self.cold.method, "stats": dict(self.stats),
            "solve_seconds": self.solve_seconds,
        }


def _check_t(t):
    try:
        v = float(t)
    except (TypeError, ValueError):
        raise InputError(f"t = {t!r} is not a number: give t in [0, 1]") from None
    if not (0.0 <= v <= 1.0):
        raise InputError(f"t = {t!r} is outside [0, 1]: the path runs from t = 0 (stress_start) to t = 1 (stress_end)")


def state_solution(problem, iv: PathInterval, t: float, tol: float, version: str) -> Solution:
    """The Solution of the interval ``iv``'s state at t, certified at its load."""
    force = np.zeros(problem.n_contacts)
    force[iv.active] = iv.force_start + (t - iv.t_start) * iv.force_rate
    # active as in every Solution: force above ACTIVE_RTOL · f_s (a contact about to open, closer to zero, is not)
    active = force > ACTIVE_RTOL * problem.force_scale
    cert = certify(problem, force, iv.U, active, tol, self_stress_free=True)
    status = "optimal" if cert.ok else "failed"
    msg = (f"load path: interval [{iv.t_start:.6g}, {iv.t_end:.6g}] at t = {t:.6g}; "
           + ("certified" if cert.ok else f"certificate fails (worst residual {cert.worst:.3g})"))
    return Solution(problem, force, iv.U, active, "path", status, msg, cert, 0.0, 0, version)
