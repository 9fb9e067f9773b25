"""Tuning knobs of the solvers, as frozen settings objects passed to :func:`forcechain.solve`.

Each field carries today's default and a short reason; the measurements behind the defaults are
in ``docs/benchmarks.md``, "Design decisions", under the field's name (``ipm.proximal``, …). A
caller tunes one solve with ``solve(problem, method="ipm", settings=IPMSettings(proximal=0.0))``,
or with keywords (``solve(problem, method="ipm", proximal=0.0)``), which are the same fields.

Nesting: the methods that end in the shared exact finish (:mod:`forcechain.solvers.finish`)
carry an :class:`ExactSettings` (the exact solve on an active set), a :class:`RepairSettings`
(the mending rounds of an almost-right set) and a :class:`FaceSettings` (the optimal face: uniqueness,
least-norm forces, the strain's range); the PARDISO binding reads a
:class:`PardisoSettings`. A keyword ``exact={"update_min_contacts": 0}`` replaces fields of the
nested object.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..certificate import CERTIFICATE_TOL
from ..errors import InputError

#: How FaceSettings.range_method computes a strain component's range over the optimal face.
RANGE_METHODS = ("auto", "region", "resolve")

#: Accepted ξ laws of the viscous dynamics → exponent p of ξ(h) = η a (a/h)^p.
XI_LAWS = {"1/h": 1.0, "1/h^1.5": 1.5, "1/h^2": 2.0}

__all__ = ["XI_LAWS", "check_backend", "PardisoSettings", "ExactSettings", "FaceSettings", "RepairSettings",
           "IPMSettings", "SweepSettings", "HighsSettings", "ViscousSettings", "PathSettings", "with_options"]


def check_backend(backend, allowed=("auto", "pardiso", "superlu"), what: str = "") -> None:
    """A one-line error unless ``backend`` is one of ``allowed`` (the name only; whether it is installed is
    :func:`forcechain.solvers.linalg.resolve_backend`'s to say)."""
    if backend not in allowed:
        raise InputError(f"backend {backend!r} is unknown{what}: use one of {', '.join(allowed)}")


def _integer(name, value, minimum, example):
    if isinstance(value, bool) or not isinstance(value, int) and not hasattr(value, "__index__") or value < minimum:
        raise InputError(f"{name} = {value!r} must be an integer ≥ {minimum}, e.g. {example}")


def _boolean(name, value):
    if not isinstance(value, bool):
        raise InputError(f"{name} = {value!r} must be True or False")


def _number(name, value, low, example, *, open_low=False, high=None, open_high=False, finite=True):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r} is not a number: give e.g. {example}") from None
    bad = v != v or (finite and not math.isfinite(v)) or v < low or (open_low and v == low)
    if high is not None:
        bad = bad or v > high or (open_high and v == high)
    if bad:
        if high is not None:
            where = f"{'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
            raise InputError(f"{name} = {value!r} must lie in {where}, e.g. {example}")
        raise InputError(f"{name} = {value!r} must be a{' finite' if finite else ''} number "
                         f"{'>' if open_low else '≥'} {low:g}, e.g. {example}")


@dataclass(frozen=True)
class PardisoSettings:
    """The MKL PARDISO binding (:mod:`forcechain.solvers.linalg.pardiso`)."""

    #: With ``threads=None``, all of MKL's threads from this many unknowns on; below it, the cores other processes
    #: leave idle (a barrier-synchronised factorisation loses more to a busy core than it gains from it).
    parallel_min_unknowns: int = 1_000_000
    #: The improved two-level factorisation (iparm[23] = 10) on SPD matrices from this many unknowns on: faster
    #: above, 3–5× slower below (PARDISO takes another path there). Never on indefinite or caller-ordered matrices.
    two_level_min_unknowns: int = 10_000
    #: An indefinite solve of 2 or 3 right-hand sides is padded to this many columns (PARDISO's blocked path).
    pad_rhs: int = 4

    def __post_init__(self):
        _integer("parallel_min_unknowns", self.parallel_min_unknowns, 0, 1_000_000)
        _integer("two_level_min_unknowns", self.two_level_min_unknowns, 0, 10_000)
        _integer("pad_rhs", self.pad_rhs, 1, 4)


@dataclass(frozen=True)
class ExactSettings:
    """The exact solve on an active set (:mod:`forcechain.solvers.exact`)."""

    #: Largest condition number of the contact-space route's 3 × 3 Schur complement accepted as a rank proof.
    schur_cond_max: float = 1e8
    #: A route's answer is kept only if both relative residuals (equilibrium per f_s or |F_ε|, closure per mean h0)
    #: are below this; the certificate asks 1e-8.
    exact_residual_max: float = 1e-9
    #: A least-squares force residual below this may be the rounding of an ill-conditioned G_C rather than a set
    #: that does not carry the load: a bordered (unsquared) solve decides.
    near_carried: float = 1e-7
    #: Without MKL, SuperLU decides such a near-carried set only up to this many contacts (~10 s at 10⁴).
    bordered_max_contacts: int = 30_000
    #: With MKL, a set whose bordered LDLᵀ lost a pivot goes to SuperLU in the LDLᵀ's order up to this many contacts
    #: (4.9 s at 10⁵ discs, 188 s at 10⁶).
    bordered_metis_max_contacts: int = 200_000
    #: Each contact is placed after the block of this many disc positions that holds its later disc (fewer, larger
    #: supernodes: 1.74 → 1.15 s at 316 × 316).
    bordered_contact_block: int = 16
    #: The bordered answer's refinement stops after a step gaining less than this, once the answer is closed.
    bordered_refine_gain: float = 4.0
    #: A nearby set is solved by the Schur complement of its changes while at most this many border columns are new
    #: (an update of 1–127 columns: 7–28 s at 10⁶ discs against 62 s for a fresh factorisation) ...
    update_max_columns: int = 128
    #: ... and at most this many in all ...
    update_max_border: int = 512
    #: ... and only for sets of more contacts than this (below, a fresh LDLᵀ is as cheap as the update's solves).
    update_min_contacts: int = 50_000
    #: The border columns are solved in blocks of at most this many floats (400 MB a block).
    update_block_floats: int = 50_000_000
    #: SuperLU's column ordering of the bordered matrix without PARDISO: without strain columns (free boundary) ...
    superlu_ordering_free: str = "COLAMD"
    #: ... and with the three dense strain columns.
    superlu_ordering_strain: str = "MMD_AT_PLUS_A"

    def __post_init__(self):
        for name, ex in (("schur_cond_max", 1e8), ("exact_residual_max", 1e-9), ("near_carried", 1e-7),
                         ("bordered_refine_gain", 4.0)):
            _number(name, getattr(self, name), 0.0, ex, open_low=True)
        for name, ex in (("bordered_max_contacts", 30_000), ("bordered_metis_max_contacts", 200_000),
                         ("update_max_columns", 128), ("update_max_border", 512), ("update_min_contacts", 50_000)):
            _integer(name, getattr(self, name), 0, ex)
        _integer("bordered_contact_block", self.bordered_contact_block, 1, 16)
        _integer("update_block_floats", self.update_block_floats, 1, 50_000_000)
        for name in ("superlu_ordering_free", "superlu_ordering_strain"):
            value = getattr(self, name)
            if value not in ("COLAMD", "MMD_AT_PLUS_A", "MMD_ATA", "NATURAL"):
                raise InputError(f"{name} = {value!r} is not a SuperLU ordering: use COLAMD, MMD_AT_PLUS_A, MMD_ATA "
                                 "or NATURAL")

    def superlu_ordering(self, has_strain: bool) -> str:
        return self.superlu_ordering_strain if has_strain else self.superlu_ordering_free


@dataclass(frozen=True)
class FaceSettings:
    """The optimal face after the exact solve: uniqueness of the forces and the strain, the least-norm forces
    of a face that is not a point, the strain's range (:mod:`forcechain.solvers.exact.uniqueness`;
    docs/theory.md, "When the answer is not unique")."""

    #: A contact without force is closed, and so on the optimal face, when its gap is at most this times mean h0
    #: (an exact answer closes its contacts to 1e-15–1e-13; the certificate allows 1e-8).
    closed_rtol: float = 1e-9
    #: A strain component is unique when its gradient is in the row space of G_C to this relative residual
    #: (measured: 1e-15–3e-12 where unique, 2e-2–0.5 where not).
    rowspace_rtol: float = 1e-8
    #: Closed contacts without force are tested for independence of the active set through the kept factor up
    #: to this many (one solve each) ...
    extension_max_columns: int = 128
    #: ... and by a fresh LDLᵀ of the active and closed contacts together below this many unknowns (above, a
    #: factorisation costs a large part of the solve: forces_unique is then None, with the reason).
    fresh_max_unknowns: int = 300_000
    #: The least-norm forces of a face whose least-norm solution on all its closed contacts has a negative force:
    #: HiGHS's QP over at most this many closed contacts (0.4–2.5 s at 2 000–3 600; above: forces_unique None) ...
    least_norm_max_contacts: int = 20_000
    #: ... and the answer accepted at this relative equilibrium residual (and so the least-norm point's closure).
    equilibrium_rtol: float = 1e-9
    #: Whether a face whose least-norm forces have no self-stress is a point is decided by an LP over the
    #: closed contacts up to this many of them (above: None, with the reason).
    face_lp_max_contacts: int = 20_000
    #: The strain's range over the face: an LP on a region of discs around the strain's support, solved at most
    #: this many times for each end of each component (the region grows in between) ...
    range_rounds: int = 40
    #: ... up to this many discs in the region (above: strain_range None, with the reason; the LPs cost about half
    #: a solve from 2 000 discs on) ...
    range_max_discs: int = 2_000
    #: ... each round's optimum accepted for the whole face when what its dual leaves of the strain gradient is
    #: in the row space of G_C to this relative residual.
    range_rtol: float = 1e-6
    #: A strain component whose range over the face is at most this times h_s/a (a typical strain) is unique
    #: (the LPs' rounding: 1e-12–1e-10 of it where a support that is not the face's largest left a component
    #: outside its row space).
    range_unique_rtol: float = 1e-7
    #: Without MKL PARDISO the self-stresses of a face are counted by a dense SVD up to this many entries of G_C.
    dense_max_entries: int = 4_000_000
    #: How the range of a strain component that is not unique is computed: "auto" (the region LPs up to
    #: range_max_discs, where they are cheaper; above, re-solves of the problem with its load moved along the
    #: component's gradient), "region" (the LPs only), "resolve" (the re-solves only; docs/theory.md, "When the
    #: answer is not unique").
    range_method: str = "auto"
    #: The re-solves run up to this many discs, two solves per free component (a periodic cell's ε12: +2 solves, a
    #: pressure hexagon's three components: +6), each 0.3–1.2 times the solve (measured from 10³ to 10⁵ discs): at
    #: most ~25 s more at 10⁴ discs; above, strain_range None with this field named (raise it to pay for the range).
    resolve_max_discs: int = 10_000
    #: The face's load F̃ (uniform forces on the support) moves by δ c with |δ c|∞ = resolve_step |F̃|∞ (c the
    #: component's gradient); where the answer leaves the optimal face, δ is divided by 10, at most resolve_rounds
    #: solves for each end (1e-3 left the face of a pressure hexagon p = 58, 1e-4 to 1e-6 did not).
    resolve_step: float = 1e-4
    resolve_rounds: int = 4
    #: False: the optimal face is not examined (forces_unique, strain_unique … None): the re-solves' inner
    #: solves, which need only their U.
    examine: bool = True

    def __post_init__(self):
        if self.range_method not in RANGE_METHODS:
            raise InputError(f"range_method = {self.range_method!r} is unknown: use one of "
                             f"{', '.join(repr(m) for m in RANGE_METHODS)}")
        _boolean("examine", self.examine)
        _number("resolve_step", self.resolve_step, 0.0, 1e-4, open_low=True, high=1e-2)
        for name, ex in (("closed_rtol", 1e-9), ("rowspace_rtol", 1e-8), ("equilibrium_rtol", 1e-9),
                         ("range_rtol", 1e-6), ("range_unique_rtol", 1e-7)):
            _number(name, getattr(self, name), 0.0, ex, open_low=True)
        for name, ex in (("extension_max_columns", 128), ("fresh_max_unknowns", 300_000), ("least_norm_max_contacts", 20_000),
                         ("face_lp_max_contacts", 20_000), ("range_rounds", 40), ("range_max_discs", 2_000),
                         ("dense_max_entries", 4_000_000), ("resolve_max_discs", 10_000)):
            _integer(name, getattr(self, name), 0, ex)
        _integer("resolve_rounds", self.resolve_rounds, 1, 4)


@dataclass(frozen=True)
class RepairSettings:
    """The mending rounds of an almost-right active set (:mod:`forcechain.solvers.exact.repair`)."""

    #: Rounds that change the set ...
    rounds: int = 8
    #: ... and rounds that close overlaps as constraints on U alone (a pressure block 56 × 64 needed 4 and 5).
    close_rounds: int = 8
    #: A set does not carry the load above this equilibrium residual (relative, as the certificate's).
    carried_rtol: float = CERTIFICATE_TOL
    #: A residual above this is not rounding (exact sets leave 1e-15–1e-13): a set within carried_rtol with
    #: nothing else to mend gets the add-contacts round instead of being given up.
    exact_rtol: float = 1e-11
    #: The rounds give up on a set once ``stalls`` rounds in a row have not brought its residual below
    #: ``progress`` times the round's before ...
    progress: float = 0.999
    stalls: int = 2
    #: ... but only on sets of more contacts than this (below, a round costs a fraction of a second).
    stall_min_contacts: int = 10_000
    #: The add rounds bring in 1, 2, 4, … groups starting from this fraction of the set's contacts (at least 1).
    first_take: float = 5e-5
    #: A straight chain of free discs is followed at most this far along its lattice line.
    chain_max_length: int = 1024

    def __post_init__(self):
        _integer("rounds", self.rounds, 0, 8)
        _integer("close_rounds", self.close_rounds, 0, 8)
        _integer("stalls", self.stalls, 1, 2)
        _integer("stall_min_contacts", self.stall_min_contacts, 0, 10_000)
        _integer("chain_max_length", self.chain_max_length, 1, 1024)
        _number("carried_rtol", self.carried_rtol, 0.0, CERTIFICATE_TOL, open_low=True)
        _number("exact_rtol", self.exact_rtol, 0.0, 1e-11)
        _number("progress", self.progress, 0.0, 0.999, open_low=True, high=1.0)
        _number("first_take", self.first_take, 0.0, 5e-5, high=1.0)


@dataclass(frozen=True)
class IPMSettings:
    """The structure-aware interior point (:mod:`forcechain.solvers.ipm`); every field is also a keyword of
    ``solve(problem, method="ipm", ...)``."""

    #: Cap on interior-point iterations (each: one sparse factorisation and 3–8 solves).
    max_iter: int = 80
    #: Sparse Cholesky back end: "auto" (PARDISO when MKL loads, else SuperLU), "pardiso", "superlu".
    backend: str = "auto"
    #: PARDISO's OpenMP threads (None: all cores from ``pardiso.parallel_min_unknowns`` on, below it the idle ones).
    threads: int | None = None
    #: r of the factorised ``K + r·diag K``: well above rounding, relative so that weak chains are not swamped.
    regularization: float = 1e-14
    #: Fraction of the step to the boundary of f ≥ 0, s ≥ 0 taken each iteration.
    step_factor: float = 0.99
    #: A contact is decided once f/s (scaled) is above this or below its inverse.
    decide_ratio: float = 1e3
    #: At most this many Gondzio centrality correctors per iteration (kept only when they lengthen the step).
    correctors: int = 2
    #: ρ of the primal proximal term ρ/2 |f − f_k|²: bounds every weight by 1/ρ, so that a closed lattice row's slide
    #: is not lost to rounding in the factor; 0 turns it off.
    proximal: float = 1e-8
    #: After the first set found at μ < 1e-12 that fails (even mended), at most this many more iterations.
    after_fail_iterations: int = 10
    #: When the iteration's set fails, the distinct sets of the last ``history_sets`` iterations with μ below
    #: ``history_mu`` are tried too, newest first, each from its own iterate.
    history_mu: float = 1e-6
    history_sets: int = 4
    #: A set is offered early, before every contact is decided, once μ < ``early_mu`` with at most a fraction
    #: ``early_undecided`` and at most ``early_undecided_max`` contacts undecided ...
    early_mu: float = 1e-9
    early_undecided: float = 2e-3
    early_undecided_max: int = 500
    #: ... as a quick try, its mending rounds on a budget of this many iterations' time ...
    early_mending_iterations: float = 4.0
    #: ... and only below this many unknowns (above, a failed try costs several iterations).
    early_max_unknowns: int = 100_000
    #: The iteration has settled once every contact is decided, or μ is below settle_mu (large_settle_mu from
    #: early_max_unknowns unknowns on), or it has stalled below μ = 1e-8.
    settle_mu: float = 1e-13
    large_settle_mu: float = 1e-15
    #: Without a kept factor of a failed set, it is retried widened by all its undecided contacts only when there
    #: are at most this many (each one beyond those the set misses adds a self-stress).
    widen_max_undecided: int = 32
    #: Reduced normal matrices from this many unknowns on: once a fraction ``reduce_min_drop`` of the contacts is
    #: open (f/s < ``reduce_open``), their rows are replaced by their disc blocks, and again each time as many more
    #: have opened or a dropped one has closed up to f/s > ``reduce_readmit``.
    reduce_min_unknowns: int = 100_000
    #: ... and in 3-D from this many: a 3-D stiffness fills its factor far more (at 4·10³ FCC spheres, 12 000
    #: unknowns, the whole matrix's factorisation already dominates the solve), so the reduction pays at any size.
    reduce_min_unknowns_3d: int = 0
    reduce_min_drop: float = 0.15
    reduce_open: float = 3e-3
    reduce_readmit: float = 3e-2
    #: On a reduced (or single-precision) matrix each corrector's solve is refined by at most this many conjugate
    #: gradients on Gᵀ D G, stopped below ``reduced_cg_tol`` · μ.
    reduced_cg_iterations: int = 10
    reduced_cg_tol: float = 1e-1
    #: From this many unknowns on (PARDISO, reduced matrices on), the whole matrix is factorised in single
    #: precision (a preconditioner), and analysed again in double once μ < ``single_mu`` with it still in use, or
    #: at once when its factor loses a pivot (ipm.matrices.NormalMatrices.recover).
    single_min_unknowns: int = 100_000
    #: ... and in 3-D from this many.
    single_min_unknowns_3d: int = 0
    single_mu: float = 1e-4
    #: The exact finish (exact solve and mending rounds) every set goes through.
    exact: ExactSettings = field(default_factory=ExactSettings)
    repair: RepairSettings = field(default_factory=RepairSettings)
    face: FaceSettings = field(default_factory=FaceSettings)
    pardiso: PardisoSettings = field(default_factory=PardisoSettings)

    def conservative(self) -> "IPMSettings":
        """These settings without the shortcuts that trade robustness for speed: the retry of ``method="auto"``
        where a failed solve is too large for HiGHS. The whole normal matrix in double precision at every
        iteration (no single-precision preconditioner, no reduced matrices), at least 120 iterations, 20 more after
        the first failed set, and the last 8 sets kept to retry (docs/benchmarks.md, "Robustness across loads")."""
        never = 2 ** 62
        return dataclasses.replace(
            self, single_min_unknowns=never, single_min_unknowns_3d=never, reduce_min_unknowns=never,
            reduce_min_unknowns_3d=never, max_iter=max(self.max_iter, 120),
            after_fail_iterations=max(self.after_fail_iterations, 20), history_sets=max(self.history_sets, 8))

    def reduce_from(self, dimension: int) -> int:
        """The unknowns from which reduced normal matrices are used in ``dimension``."""
        return self.reduce_min_unknowns_3d if dimension == 3 else self.reduce_min_unknowns

    def single_from(self, dimension: int) -> int:
        """The unknowns from which the whole matrix is factorised in single precision in ``dimension``."""
        return self.single_min_unknowns_3d if dimension == 3 else self.single_min_unknowns

    def __post_init__(self):
        _integer("max_iter", self.max_iter, 1, 80)
        _number("step_factor", self.step_factor, 0.0, 0.99, open_low=True, high=1.0, open_high=True)
        _number("regularization", self.regularization, 0.0, 1e-14)
        _integer("correctors", self.correctors, 0, 2)
        if not (self.decide_ratio > 1.0):
            raise InputError(f"decide_ratio = {self.decide_ratio!r} must be > 1, e.g. 1000")
        _number("proximal", self.proximal, 0.0, f"{1e-8:g}")
        if self.threads is not None:
            _integer("threads", self.threads, 1, 2)
        _integer("after_fail_iterations", self.after_fail_iterations, 0, 10)
        _integer("history_sets", self.history_sets, 0, 4)
        _integer("early_undecided_max", self.early_undecided_max, 0, 500)
        _integer("early_max_unknowns", self.early_max_unknowns, 0, 100_000)
        _integer("widen_max_undecided", self.widen_max_undecided, 0, 32)
        _integer("reduce_min_unknowns", self.reduce_min_unknowns, 0, 100_000)
        _integer("reduced_cg_iterations", self.reduced_cg_iterations, 0, 10)
        _integer("single_min_unknowns", self.single_min_unknowns, 0, 100_000)
        _integer("reduce_min_unknowns_3d", self.reduce_min_unknowns_3d, 0, 0)
        _integer("single_min_unknowns_3d", self.single_min_unknowns_3d, 0, 0)
        for name, ex in (("history_mu", 1e-6), ("early_mu", 1e-9), ("settle_mu", 1e-13), ("large_settle_mu", 1e-15),
                         ("early_undecided", 2e-3), ("early_mending_iterations", 4), ("reduce_min_drop", 0.15),
                         ("reduce_open", 3e-3), ("reduce_readmit", 3e-2), ("reduced_cg_tol", 0.1)):
            _number(name, getattr(self, name), 0.0, ex)
        _number("single_mu", self.single_mu, 0.0, 1e-4, finite=False)
        check_backend(self.backend, ("auto", "pardiso", "superlu"))


@dataclass(frozen=True)
class SweepSettings:
    """A load sweep (:func:`forcechain.solvers.sweep.solve_load_sweep`)."""

    #: A load restarts from the previous load's iterate where μ (scaled) first fell below this ...
    warm_mu: float = 1e-1
    #: ... but only when the direction forces change by at most this fraction from one load to the next
    #: (−25 % iterations for 5 % steps; more iterations than a cold start for the paper's seven loads).
    warm_max_change: float = 0.1

    def __post_init__(self):
        _number("warm_mu", self.warm_mu, 0.0, 0.1, open_low=True)
        _number("warm_max_change", self.warm_max_change, 0.0, 0.1)


@dataclass(frozen=True)
class PathSettings:
    """A quasi-static load path (:func:`forcechain.load_path`, :mod:`forcechain.solvers.path`)."""

    #: A force within this fraction of f_s of zero is zero: contacts that reach zero together (a straight chain's
    #: equal forces, 1e-15 f_s apart) leave in one event, and a closed contact without force leaves the set.
    tie_rtol: float = 1e-11
    #: The set carries the load change when its least-squares residual is below this (relative, as the
    #: certificate's; the solves leave 1e-16–1e-13); above, the residual is a mechanism the displacements follow ...
    carried_rtol: float = 1e-11
    #: ... if it is a motion: closed on the set, |G_C v| below this fraction of max |G v| (the residuals the Schur
    #: complement of a border of 200 contacts leaves at 1e-11 are not: their |G_C v| / max |G v| is 1e-2) ...
    mechanism_rtol: float = 1e-6
    #: ... and the forces of a set are accepted up to this residual (the certificate asks 1e-8).
    residual_max: float = 1e-9
    #: A contact blocks a mechanism v when its approach G_j v exceeds this fraction of max |G v|: the closure of v
    #: on the set is good to ``refine_rtol``, so a contact dependent on the set (the second complete wrapping line
    #: of a direction, a self-stress) can show G_j v ≈ line length × 1e-10 and must not be taken.
    pivot_rtol: float = 1e-8
    #: A gap below this fraction of the mean gap is closed: a contact it blocks is a degenerate (zero-length) pivot.
    gap_rtol: float = 1e-12
    #: The displacements are closed again on the set (one solve) when a contact of it is open or overlaps by more
    #: than this fraction of the mean gap.
    closure_rtol: float = 1e-12
    #: The answers through the Schur complement are refined on the set's own bordered system above this relative
    #: residual (its equilibrium per the load's largest entry, its closure per the largest approach); the Schur
    #: answers leave 1e-13–2e-12.
    refine_rtol: float = 1e-10
    #: A breakpoint within this of t = 1 is t = 1 (no event): at an end on the boundary of eq. 11, e.g. r = 3, the
    #: forces of two directions reach zero there together, and their ratio tests land 1e-13 short of it.
    end_rtol: float = 1e-11
    #: The set is factorised afresh once its border would hold more than this many contacts ...
    max_border: int = 256
    #: ... or the kept solved columns more than this (each n + N* floats).
    max_columns: int = 384
    #: After this many pivots at one t the choices follow Bland's rule (lowest index), which cannot cycle ...
    bland_after: int = 200
    #: ... and after this many the path gives up (a one-line SolverError naming t).
    max_event_pivots: int = 20_000
    #: Closed contacts without force leave the working set at the end of each event (True), or stay in it as
    #: degenerate members of zero force that leave by an opening pivot once their force would turn negative (False).
    drop_forceless: bool = False
    #: Closed contacts without force are pushed open along the set's mechanisms after each event (one solve), so
    #: that they do not block the next event's mechanism as zero-length pivots.
    center: bool = True
    #: Keep every interval's forces and displacements (memory: intervals × (2 N* + m) floats); False keeps the
    #: events, counts and strains only (the states at the requested t still come back).
    keep_states: bool = True

    def __post_init__(self):
        for name, ex in (("tie_rtol", 1e-11), ("carried_rtol", 1e-11), ("residual_max", 1e-9), ("gap_rtol", 1e-12), ("closure_rtol", 1e-12),
                         ("refine_rtol", 1e-10), ("pivot_rtol", 1e-8), ("mechanism_rtol", 1e-6), ("end_rtol", 1e-11)):
            _number(name, getattr(self, name), 0.0, ex, open_low=True, high=1.0)
        for name, ex in (("max_border", 256), ("max_columns", 384), ("bland_after", 200), ("max_event_pivots", 20_000)):
            _integer(name, getattr(self, name), 1, ex)
        if self.max_columns < self.max_border:
            raise InputError(f"max_columns = {self.max_columns} must be ≥ max_border = {self.max_border}, e.g. "
                             f"{2 * self.max_border}")
        for name in ("center", "keep_states", "drop_forceless"):
            _boolean(name, getattr(self, name))


@dataclass(frozen=True)
class HighsSettings:
    """P2 solved by HiGHS (:mod:`forcechain.solvers.highs`), then made exact."""

    #: HiGHS's wall-time limit in seconds (None: none).
    time_limit: float | None = None
    #: HiGHS's threads (None: its own choice).
    threads: int | None = None
    #: Print HiGHS's log.
    verbose: bool = False
    #: HiGHS's primal and dual feasibility tolerances on the scaled LP (gaps by mean h0, forces by f_s).
    feasibility_tolerance: float = 1e-10
    exact: ExactSettings = field(default_factory=ExactSettings)
    repair: RepairSettings = field(default_factory=RepairSettings)
    face: FaceSettings = field(default_factory=FaceSettings)
    pardiso: PardisoSettings = field(default_factory=PardisoSettings)

    def __post_init__(self):
        if self.time_limit is not None:
            _number("time_limit", self.time_limit, 0.0, 600, open_low=True)
        if self.threads is not None:
            _integer("threads", self.threads, 1, 2)
        _number("feasibility_tolerance", self.feasibility_tolerance, 0.0, 1e-10, open_low=True)


@dataclass(frozen=True)
class ViscousSettings:
    """The paper's lubricated viscous dynamics (:mod:`forcechain.solvers.viscous`); every field is also a
    keyword of ``solve(problem, method="viscous", ...)``."""

    #: ξ law: "1/h^2" (the affine-scaling flow, fast), "1/h^1.5" or "1/h" (slow).
    xi: str = "1/h^2"
    #: Largest fraction by which a gap may shrink in one step (≤ 2/3: the long-step affine-scaling method).
    theta: float = 2 / 3
    #: Steps before giving up (the result is then "failed" unless it certifies).
    max_steps: int = 1000
    #: The exact solve is tried once the last step raised the work by less than this fraction ...
    power_rtol: float = 1e-8
    #: ... and the closing set {f > force_rtol · f_s} has not changed over ``window`` steps.
    force_rtol: float = 1e-6
    window: int = 3
    #: Largest ratio of two successive steps.
    max_growth: float = 10.0
    #: Lubrication cut-off h_c as a fraction of mean(h0).
    gap_cutoff: float = 1e-12
    #: Initial μ of the solve ``(K + μ diag K) U̇ = F`` (raised 100× on each failed factorisation) ...
    regularization: float = 1e-15
    #: ... up to this.
    max_regularization: float = 1e-7
    #: A contact leaves the closing set when its force fell by more than this factor in one step.
    force_decay: float = 0.5
    #: Linear algebra: "auto", "pardiso", "cholmod" or "superlu".
    backend: str = "auto"
    #: Keep the trajectory in ``Solution.trajectory``.
    record: bool = False
    exact: ExactSettings = field(default_factory=ExactSettings)
    repair: RepairSettings = field(default_factory=RepairSettings)
    face: FaceSettings = field(default_factory=FaceSettings)
    pardiso: PardisoSettings = field(default_factory=PardisoSettings)

    def __post_init__(self):
        if self.xi not in XI_LAWS:
            raise InputError(f"xi {self.xi!r} is unknown: use one of {', '.join(repr(k) for k in XI_LAWS)}")
        if not (np.isfinite(self.theta) and 0.0 < self.theta < 1.0):
            raise InputError(f"theta = {self.theta!r} must be in (0, 1): the largest fraction by which a gap may "
                             "shrink in one step, e.g. 2/3")
        for name in ("power_rtol", "force_rtol"):
            val = getattr(self, name)
            if not (np.isfinite(val) and 0.0 < val < 1.0):
                raise InputError(f"{name} = {val!r} must be in (0, 1), e.g. 1e-8")
        for name, ex in (("max_steps", 1000), ("window", 3)):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
                raise InputError(f"{name} = {val!r} must be a positive integer, e.g. {ex}")
        if not (np.isfinite(self.max_growth) and self.max_growth > 1.0):
            raise InputError(f"max_growth = {self.max_growth!r} must be > 1, e.g. 10")
        if not (np.isfinite(self.gap_cutoff) and 0.0 < self.gap_cutoff < 1.0):
            raise InputError(f"gap_cutoff = {self.gap_cutoff!r} must be in (0, 1) (a fraction of the mean gap), "
                             "e.g. 1e-12")
        _number("max_regularization", self.max_regularization, 0.0, 1e-7, open_low=True)
        if not (np.isfinite(self.regularization) and 0.0 <= self.regularization <= self.max_regularization):
            raise InputError(f"regularization = {self.regularization!r} must be in [0, {self.max_regularization:g}], "
                             "e.g. 1e-15")
        _number("force_decay", self.force_decay, 0.0, 0.5, open_low=True, high=1.0)
        check_backend(self.backend, ("auto", "pardiso", "cholmod", "superlu"), what=" for viscous")


@dataclass(frozen=True)
class ElasticSettings:
    """The interior point and the reference of elastic contacts (:mod:`forcechain.solvers.elastic`); every field is
    also a keyword of ``solve(problem, ...)`` on a problem assembled with ``stiffness=``."""

    #: The interior point's own settings (back end, threads, regularisation, correctors, step factor, proximal ρ,
    #: reduced and single-precision normal matrices); its active-set policy is not used (the QP's f is unique).
    ipm: IPMSettings = field(default_factory=IPMSettings)
    #: Cap on interior-point iterations.
    max_iter: int = 100
    #: The Newton polish is tried once μ (scaled) is below this, and again each time μ has fallen tenfold.
    polish_mu: float = 1e-6
    #: Cap on the Newton polish's steps (each: one factorisation of Gᵀ D G and conjugate gradients, about one
    #: interior-point iteration's cost) once μ < 1e-12, or when no interior point follows.
    newton_iterations: int = 20
    #: ... and on the polish tried at a larger μ or from a given start: a polish that has not converged by then
    #: costs more than the interior-point iterations that give it a better set (a ten-κ sweep at n = 12 544:
    #: 5.6× the rigid solve with 20 steps, docs/benchmarks.md, "Elastic contacts").
    early_newton_iterations: int = 4
    #: The springs of the open contacts in the Newton step's preconditioner, relative to k: they hold rattlers and
    #: chain discs' sideways motion, which the contact law leaves free.
    newton_floor: float = 1e-10
    #: Cap on the conjugate gradients of each Newton step.
    newton_cg_iterations: int = 60
    #: The reference (clarabel) stops at these relative gap and feasibility tolerances.
    reference_tol: float = 1e-11

    def __post_init__(self):
        if not isinstance(self.ipm, IPMSettings):
            raise InputError(f"ipm = {self.ipm!r} must be an IPMSettings: give IPMSettings(...) or a dict of its fields")
        for name in ("max_iter", "newton_iterations", "early_newton_iterations", "newton_cg_iterations"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise InputError(f"{name} = {v!r} must be a positive integer, e.g. 20")
        _number("polish_mu", self.polish_mu, 0.0, 1e-6, open_low=True)
        _number("newton_floor", self.newton_floor, 0.0, 1e-10, open_low=True, high=1e-3)
        _number("reference_tol", self.reference_tol, 0.0, 1e-11, open_low=True, high=1e-6)


def with_options(settings, options: dict, name: str):
    """``settings`` with the fields named in ``options`` replaced (nested settings by a dict); one-line errors."""
    if not options:
        return settings
    names = {f.name for f in dataclasses.fields(settings)}
    unknown = sorted(set(options) - names)
    if unknown:
        what = f"option {name!r} has no fields" if "." in name else f"method {name!r} does not take these options"
        raise InputError(f"{what} {unknown}: use fields of {type(settings).__name__} ({', '.join(sorted(names))})")
    changes = {}
    for key, value in options.items():
        current = getattr(settings, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            value = with_options(current, value, f"{name}.{key}")
        changes[key] = value
    try:
        return dataclasses.replace(settings, **changes)
    except TypeError as exc:  # pragma: no cover - replace only sees known names here
        raise InputError(f"method {name!r}: {exc}") from None
