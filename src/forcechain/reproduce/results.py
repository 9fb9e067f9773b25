"""Frozen results of each analysis of ``forcechain reproduce``, one type per result of the paper.

:func:`forcechain.reproduce.analyse` returns a :class:`Results` holding one of
each; :mod:`forcechain.plotting.paper` draws the figures from these types (by
attribute, without importing this package), and
:mod:`forcechain.reproduce.quantities` turns them into summary.json's
quantities. Arrays are NumPy, tables pandas DataFrames; nothing here is
computed, except small derived numbers as properties.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the types held, for readers and checkers only (nothing is imported at run time)
    import pandas as pd

    from ..analysis.finite_size import FiniteSizeResult, JointFit
    from ..analysis.fits import ExponentialFit
    from ..analysis.forces import ForceDensity, TailFit
    from ..analysis.rve import Profile
    from .scales import Scale


# --------------------------------------------------------------------------- section 6: isotropic compaction

@dataclass(frozen=True)
class FiniteSizeTests:
    """What the data say about a finite-size law, beyond the paper's procedure (one quantity, the three BCs).

    ``orders``: BC → :class:`~forcechain.analysis.finite_size.OrderChoice`, the order in 1/p the nested
    tests choose (up to ``max_degree``) on the sizes that BC's limit uses; ``order_used``: whether the
    limits are those tested orders (else the paper's rule, and the tests are reported beside it).
    ``joint``: one limit for the BCs with separate corrections of the orders used
    (:class:`~forcechain.analysis.finite_size.JointFit`, None and ``joint_error`` when it could not be
    fitted). ``min_size``: BC → smallest size used; ``depths``: BC → the boundary-layer depth (a) the
    bounded BCs' sizes were cut by (``layer_sizes`` depths per inradius; {} when not cut). ``combine``:
    "joint" when the n → ∞ value is the joint fit's common limit, "mean" when the paper's mean of the limits.
    """

    orders: dict
    max_degree: int
    order_used: bool
    joint: JointFit | None
    joint_error: str | None
    min_size: dict
    depths: dict
    layer_sizes: float
    combine: str = "mean"

    @property
    def combined_is_joint(self) -> bool:
        return self.combine == "joint" and self.joint is not None


@dataclass(frozen=True)
class BulkInterior:
    """N*/N of the hexagons' interiors, the contacts deeper than ``cut`` (BC → a) from the perimeter.

    ``cut`` = ``depths`` × the BC's measured boundary-layer depth (RVE (c)); ``limits``: the
    FiniteSizeResult of the interior fractions against 1/p with the periodic cells' whole fractions
    (the order of each BC's law tested), ``tests`` its :class:`FiniteSizeTests`; ``n_contacts``: BC →
    interior contacts counted; ``dropped``: BC → sizes left out (no interior at that cut).
    """

    limits: FiniteSizeResult
    tests: FiniteSizeTests
    cut: dict
    depths: float
    n_contacts: dict
    dropped: dict


@dataclass(frozen=True)
class ActiveFraction:
    """Fig. 2: N*/N against 1/p for the three BCs, the per-BC limits and their combined n → ∞ value.

    ``limits`` is the :class:`~forcechain.analysis.finite_size.FiniteSizeResult`
    (table, per-BC :class:`~forcechain.analysis.finite_size.Limit`, combined
    :class:`~forcechain.analysis.fits.Mean`); ``quadratic`` maps walls and
    pressure (when they have ≥ 4 sizes) to the intercept of a quadratic fit in
    1/p, the curvature check; ``n_samples`` counts every isotropic sample;
    ``tests``: the order tests and the joint fit (:class:`FiniteSizeTests`);
    ``interior``: the hexagons' bulk interiors (:class:`BulkInterior`, None when not measured).
    """

    limits: FiniteSizeResult
    quadratic: dict = field(default_factory=dict)
    n_samples: int = 0
    n_by_bc: dict = field(default_factory=dict)
    tests: FiniteSizeTests | None = None
    interior: BulkInterior | None = None


@dataclass(frozen=True)
class IsotropicStrain:
    """Section 6: λ/α = (ε11 + ε22)/2α against 1/p, per BC and combined (``limits``: a FiniteSizeResult;
    ``tests``: its :class:`FiniteSizeTests`)."""

    limits: FiniteSizeResult
    tests: FiniteSizeTests | None = None


@dataclass(frozen=True)
class Packing:
    """Section 6: the packing fraction Φ* of the periodic cells and k of Φ* = π/(2√3)(1 − kα).

    ``k``: FiniteSizeResult of k per periodic sample (from the disc areas and
    the strained cell area); ``phi``: Φ* of each periodic sample; ``alpha``;
    ``k_from_lambda``: (k, err) = 1 − 2λ/α from our λ/α limit;
    ``k_from_paper_lambda``: the same from the paper's λ/α.
    """

    k: FiniteSizeResult
    phi: np.ndarray
    alpha: float
    k_from_lambda: tuple
    k_from_paper_lambda: tuple

    @property
    def phi_over_phi0(self) -> tuple[float, float | None]:
        """(mean Φ*/Φ0, its standard error) over the periodic samples (error None for one sample)."""
        from ..analysis.strain import PHI0
        r = np.asarray(self.phi) / PHI0
        err = float(np.std(r, ddof=1) / np.sqrt(len(r))) if len(r) > 1 else None
        return float(np.mean(r)), err


# --------------------------------------------------------------------------- fig. 3: p(f)

@dataclass(frozen=True)
class LayerAgreement:
    """p(f) of a bounded BC against the periodic cells' after a boundary layer of ``width`` a is cut."""

    width: float
    n_forces: int
    chi2_per_bin: float
    n_bins: int
    mean_force: float

    def as_dict(self) -> dict:
        return {"width": self.width, "n_forces": self.n_forces, "chi2_per_bin": self.chi2_per_bin,
                "n_bins": self.n_bins, "mean_force": self.mean_force}


@dataclass(frozen=True)
class ForceDistribution:
    """Fig. 3: p(f) of the active forces in units of aP, a boundary layer of ``boundary_layer`` a cut.

    ``all``: the density of every BC's forces together; ``by_bc``: per BC;
    ``agreement``: per bounded BC, :class:`LayerAgreement` rows by layer width;
    ``pooled``/``pooled_bcs``: the density the tail is fitted to (the periodic
    cells and the BCs that agree with them) and ``pooled_forces`` its forces;
    ``samples``: per BC, the forces of each sample (for the bootstrap);
    ``sizes``: the size each BC's forces come from (its largest); ``bins``,
    ``range``: the histogram. Binned sample by sample (fixed bins, the ``large``
    scale), ``pooled_forces`` is None and ``samples`` empty: ``sample_counts`` holds,
    per BC, the (S, K) histograms and (S,) force counts of its samples, and
    ``pooled_moments`` (n, Σf, Σf²) of the pooled forces.
    """

    all: ForceDensity
    by_bc: dict
    agreement: dict
    pooled: ForceDensity
    pooled_bcs: tuple
    pooled_forces: np.ndarray | None
    samples: dict
    boundary_layer: float
    sizes: dict
    bins: int
    range: tuple
    sample_counts: dict | None = None
    pooled_moments: tuple | None = None

    @property
    def n_pooled(self) -> int:
        """The number of pooled forces (those the tail is fitted to)."""
        return int(self.pooled_forces.size if self.pooled_forces is not None else self.pooled_moments[0])

    def n_samples_of(self, bc: str) -> int:
        """How many samples of ``bc`` the densities hold."""
        if self.sample_counts is not None:
            return int(self.sample_counts[bc][0].shape[0]) if bc in self.sample_counts else 0
        return len(self.samples.get(bc, ()))

    @property
    def mean_force(self) -> tuple[float, float]:
        """(mean pooled active force / aP, its standard error)."""
        if self.pooled_forces is None:
            n, s1, s2 = self.pooled_moments
            m = s1 / n
            return float(m), float(np.sqrt(max(s2 / n - m * m, 0.0)) / np.sqrt(max(n, 1)))
        f = self.pooled_forces
        return float(f.mean()), float(f.std() / np.sqrt(max(f.size, 1)))


@dataclass(frozen=True)
class Tail:
    """Fig. 3's tail p(f) = C f^β e^{−γf}, f ≥ 2aP, fitted to the pooled density.

    ``fit``: the free fit with the errors used (a bootstrap's when there is one),
    ``errors`` the phrase saying which; ``fixed``/``errors_fixed``: the same with β
    held at ``fixed_exponent``; ``periodic``/``errors_periodic``: the periodic
    cells alone. ``fits``: every free fit by name ("pooled" and each BC, None where
    it failed), ``bootstraps``: the bootstraps run, ``failures``: name → message.
    """

    fit: TailFit | None
    errors: str | None
    fixed: TailFit | None
    errors_fixed: str | None
    periodic: TailFit | None
    errors_periodic: str | None
    fits: dict
    bootstraps: dict
    failures: dict
    fixed_exponent: float

    def paper_distance(self, paper_theta) -> tuple[float, float]:
        """χ² of the paper's (ln C, β, γ) from ours with our covariance: (3 dof, (β, γ) alone 2 dof)."""
        if self.fit is None:
            return float("nan"), float("nan")
        dth = np.asarray(paper_theta, dtype=np.float64) - self.fit.theta
        try:
            return (float(dth @ np.linalg.solve(self.fit.cov, dth)),
                    float(dth[1:] @ np.linalg.solve(self.fit.cov[1:, 1:], dth[1:])))
        except np.linalg.LinAlgError:
            return float("nan"), float("nan")


# --------------------------------------------------------------------------- section 6: the RVE

@dataclass(frozen=True)
class StressCorrelation:
    """RVE (a): fluctuation of the coarse-grained pressure, and force correlation along lattice lines.

    Window: ``window_sides`` w, ``window_var`` the variance of the window-mean
    pressure (``window_sem`` its error or None), ``P`` the pressure, ``window_length``
    the side at 10 % of P (± ``window_length_err``; ``S_v`` the fitted Var·w²; None
    and ``window_error`` if the fit failed). Local pressure: ``r``, ``C``, ``sem``
    and its ``integral_length``. Chains: ``chain_s``, ``chain_C``, ``chain_sem``
    over ``n_chain`` samples, ``chain_fit`` (an ExponentialFit or None, ``chain_error``).
    """

    r: np.ndarray
    C: np.ndarray
    sem: np.ndarray
    integral_length: float
    window_sides: np.ndarray
    window_var: np.ndarray
    window_sem: np.ndarray | None
    P: float
    window_length: float | None
    window_length_err: float | None
    S_v: float | None
    S_v_err: float | None
    window_error: str | None
    chain_s: np.ndarray
    chain_C: np.ndarray
    chain_sem: np.ndarray
    n_chain: int
    chain_fit: ExponentialFit | None
    chain_error: str | None
    n_samples: int
    cell: str


@dataclass(frozen=True)
class DisturbanceAttenuation:
    """RVE (b): mean |Δf|/aP against the distance to a disc whose δ was changed.

    ``profile`` and ``changed`` (fraction of contacts switched) are radial
    :class:`~forcechain.analysis.rve.Profile` s; ``fit`` c + A e^{−r/l} (None and
    ``error`` when it failed); ``switched``: mean number of contacts opened or
    closed per disturbance; ``seconds`` of each re-solve; ``cell``.
    """

    profile: Profile
    changed: Profile
    fit: ExponentialFit | None
    error: str | None
    n_disturbances: int
    switched: float
    seconds: tuple
    cell: str

    @property
    def near(self) -> float | None:
        """The fit at r = a."""
        return None if self.fit is None else float(self.fit(1.0))


@dataclass(frozen=True)
class WallProfile:
    """RVE (c), one BC: N*/N and the mean force against the distance from the boundary, largest hexagon ``p``.

    ``fit_active``/``fit_force``: y∞ + B e^{−d/l} (None when it failed, ``error``).
    """

    bc: str
    p: int
    active: Profile
    force: Profile
    fit_active: ExponentialFit | None
    fit_force: ExponentialFit | None
    error: str | None = None


@dataclass(frozen=True)
class WallDepth:
    """RVE (c): the :class:`WallProfile` of each bounded BC (``profiles``: bc → WallProfile)."""

    profiles: dict


# --------------------------------------------------------------------------- section 7: the biaxial test

@dataclass(frozen=True)
class Biaxial:
    """Figs. 4–6: strains and active fractions of the seven loads in periodic cells (and square blocks).

    ``table``: one row per load r with the L → ∞ values (``e11a``, ``e22a`` = ε/α,
    ``af1``, ``af23``, ``active_fraction``, each with ``_err``, ``_method``,
    ``_largest``, ``_largest_sem``) and the share of samples on the closed-row cap
    (``row_capped1``, ``row_capped23``, ``cap1_over_alpha_largest``); ``samples``:
    one row per sample (fig. 4 draws from its paths); ``pressure``: the same strains
    of the free-boundary blocks (or None); ``envelope`` (ε11/α, ε22/α) of φ = 0
    through ``envelope_loads``; ``tangent_polygon``; ``convexity_violations``;
    ``margin_eps11``/``margin_eps22``: (smallest margin to the asymptote in α, at r).
    """

    table: pd.DataFrame
    samples: pd.DataFrame | None
    pressure: pd.DataFrame | None
    envelope: tuple
    envelope_loads: tuple
    tangent_polygon: tuple
    convexity_violations: int
    margin_eps11: tuple
    margin_eps22: tuple

    @property
    def r1_lambda_over_alpha(self) -> tuple[float, float]:
        """λ/α = (ε11 + ε22)/2α at the load closest to r = 1, and its error."""
        t = self.table
        row = t.iloc[int(np.argmin(np.abs(t["r"] - 1.0)))]
        return 0.5 * (row["e11a"] + row["e22a"]), 0.5 * math.hypot(row["e11a_err"], row["e22a_err"])


@dataclass(frozen=True)
class DirectionalForces:
    """Fig. 7: p1(f) (direction 1) and p2(f) (directions 2, 3) at r = 1/2, unit a(σ11 + σ22)/2.

    Densities of the active forces of each direction; ``n_contacts`` and
    ``n_active``: (direction 1, directions 2 and 3); ``cell``; ``n_samples``.
    """

    p1: ForceDensity
    p2: ForceDensity
    n_contacts: tuple
    n_active: tuple
    cell: str
    n_samples: int

    def ratio(self, select, per_contact: bool = False) -> tuple[float, float | None]:
        """∫_select p1 / ∫_select p2 (bins where ``select`` is true) and its Poisson error.

        Per active force of the direction, or ``per_contact`` per contact of it (active or not).
        """
        n1, n2 = self.n_contacts if per_contact else (max(self.n_active[0], 1), max(self.n_active[1], 1))
        ca, cb = np.sum(self.p1.counts[select]), np.sum(self.p2.counts[select])
        a, b = ca / n1, cb / n2
        err = (a / b) * math.sqrt(1 / max(ca, 1) + 1 / max(cb, 1)) if b > 0 else None
        return (a / b if b > 0 else float("nan")), err


# --------------------------------------------------------------------------- all of them

@dataclass(frozen=True)
class Results:
    """Every result of one ``reproduce`` analysis (:func:`forcechain.reproduce.analyse`).

    ``disturbance`` is None when no disturbance finished. ``counts``,
    ``solve_seconds`` and ``methods`` are the bookkeeping of summary.json;
    ``iso_frame``/``periodic_frame`` the per-sample tables of the isotropic campaigns.
    """

    scale: Scale
    active_fraction: ActiveFraction
    isotropic_strain: IsotropicStrain
    packing: Packing
    forces: ForceDistribution
    tail: Tail
    stress_correlation: StressCorrelation
    disturbance: DisturbanceAttenuation | None
    wall_depth: WallDepth
    biaxial: Biaxial
    fig7: DirectionalForces
    counts: dict
    solve_seconds: dict
    methods: tuple
    iso_frame: pd.DataFrame | None = None
    periodic_frame: pd.DataFrame | None = None
