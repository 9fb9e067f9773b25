"""Sizes and sample counts of ``forcechain reproduce --scale quick|default|paper|large``, and the campaigns they make."""
from __future__ import annotations

from dataclasses import asdict, dataclass

from .. import published
from ..errors import InputError
from ..mechanics import SQRT3


def square_cell(nx: int) -> tuple[int, int]:
    """The periodic cell ``NX×NY`` closest to a square: NY even, ``NY·√3/2 ≈ NX``."""
    return int(nx), int(2 * round(nx / SQRT3))


@dataclass(frozen=True)
class Scale:
    """Sizes and sample counts of one ``--scale`` (frozen, recorded in summary.json).

    hex_p : hexagon sizes (discs per edge) of ``iso-hexagon`` (walls and pressure).
    hex_samples : samples per hexagon size and BC: one count for every size, or one per size
        (then ``iso-hexagon`` runs as one campaign per distinct count, :func:`campaign_specs`).
    periodic_nx : square periodic cells (:func:`square_cell`) of ``iso-periodic``.
    periodic_samples : samples per periodic cell: one count, or one per cell (as ``hex_samples``).
    biaxial_nx : square periodic cells of ``biaxial`` (seven loads each).
    perturb_bases, perturb_per_base : packings of the largest ``iso-periodic``
        size that are disturbed, and disturbances per packing.
    biaxial_pressure_nx : square blocks of ``biaxial-pressure`` (None: as biaxial_nx). The
        free-boundary blocks are the costly part of a run (their LP is nearly degenerate on the
        perimeter, so the interior-point method often hands over to HiGHS, ~n² in time).
    boundary_layer : width (a) of the layer discarded from fig. 3's p(f)
        (distance of a contact midpoint from the perimeter).
    periodic_min_nx : smallest periodic side used in a limit (smaller cells
        are shown but not used: docs/theory.md, "Pitfalls").
    max_order : None: the paper's laws (walls and pressure linear in 1/p, periodic cells a plateau unless
        their slope is significant); an order: every BC's law is the polynomial in 1/p of the order the data
        choose up to it (nested Δχ² tests; the tests are reported either way).
    layer_sizes : the bounded BCs' limits use only hexagons whose inradius is at least this many of the
        BC's measured boundary-layer depths (RVE (c)); 0: every size.
    interior_depths : the bulk-interior N*/N of each hexagon counts the contacts deeper than this many depths.
    combine : "mean" (the inverse-variance mean of the BC limits, as the paper's procedure) or "joint"
        (the common limit of the joint fit, which includes the covariance of walls and pressure on the
        same packings), for the n → ∞ value.
    force_bins : None: fig. 3's histogram spans the 0.99995 quantile of the forces (all held at once);
        (f_max, bins): fixed bins on [0, f_max] aP, each sample histogrammed as it is read (the bootstrap
        resamples the per-sample histograms; no force array of the whole ensemble is held).
    correlation_samples : RVE (a) uses the first this many of the largest periodic cells (None: all).
    method : the solver of every campaign and of the disturbances, unless ``campaign_methods`` names
        another for a campaign: pairs (campaign, method), e.g. ``(("biaxial-pressure", "auto"),)``. At the
        ``large`` sizes a HiGHS fall-back (~n² in time) would take hours per sample, so ``large`` solves
        with ``ipm`` alone and an uncertified sample is recorded as the campaign's failure.
    """

    name: str
    hex_p: tuple
    hex_samples: int | tuple
    periodic_nx: tuple
    periodic_samples: int | tuple
    biaxial_nx: tuple
    biaxial_samples: int
    perturb_bases: int
    perturb_per_base: int
    biaxial_pressure_nx: tuple | None = None
    boundary_layer: float = 5.0
    periodic_min_nx: int = 40
    alpha: float = 0.01
    seed: int = 1997
    method: str = "auto"
    fig1_p: int = 8
    campaign_methods: tuple = ()
    max_order: int | None = None
    layer_sizes: float = 0.0
    interior_depths: float = 5.0
    combine: str = "mean"
    force_bins: tuple | None = None
    correlation_samples: int | None = None

    def __post_init__(self):
        for name, sizes, counts in (("hex_samples", self.hex_p, self.hex_samples),
                                    ("periodic_samples", self.periodic_nx, self.periodic_samples)):
            if not isinstance(counts, int) and len(counts) != len(sizes):
                raise InputError(f"{name} = {counts!r} gives {len(counts)} counts for {len(sizes)} sizes: "
                                 "give one count, or one per size")
        if self.combine not in ("mean", "joint"):
            raise InputError(f"combine = {self.combine!r} is unknown: use 'mean' or 'joint'")

    def method_of(self, campaign: str) -> str:
        """The solver of ``campaign`` (its entry of ``campaign_methods``, else ``method``)."""
        return dict(self.campaign_methods).get(campaign, self.method)

    def samples_of(self, family: str) -> dict:
        """Size → samples of ``iso-hexagon`` (p) or ``iso-periodic`` (NX)."""
        sizes, counts = ((self.hex_p, self.hex_samples) if family == "iso-hexagon"
                         else (self.periodic_nx, self.periodic_samples))
        counts = (counts,) * len(sizes) if isinstance(counts, int) else counts
        return {int(a): int(n) for a, n in zip(sizes, counts)}

    @property
    def fig4_nx(self) -> int:
        return int(self.biaxial_nx[0])

    def as_dict(self) -> dict:
        d = asdict(self)
        d["campaign_methods"] = dict(self.campaign_methods)
        d["periodic_cells"] = [f"{a}x{b}" for a, b in map(square_cell, self.periodic_nx)]
        d["biaxial_cells"] = [f"{a}x{b}" for a, b in map(square_cell, self.biaxial_nx)]
        d["biaxial_pressure_blocks"] = [f"{a}x{b}" for a, b in map(square_cell, self.biaxial_pressure_nx or self.biaxial_nx)]
        return d


SCALES = {
    # smoke test of the whole chain (≤ 3 min on 2 cores); its 32-per-side periodic cells are just above the
    # wrapping-line regime of docs/theory.md, "Pitfalls", so its periodic numbers check the pipeline more than the physics
    "quick": Scale("quick", hex_p=(6, 9, 12, 16), hex_samples=3, periodic_nx=(32, 40), periodic_samples=3,
                   biaxial_nx=(32, 40), biaxial_samples=2, perturb_bases=2, perturb_per_base=2,
                   boundary_layer=2.0, periodic_min_nx=32),
    "default": Scale("default", hex_p=(10, 15, 20, 30, 40, 50), hex_samples=16, periodic_nx=(40, 56, 72),
                     periodic_samples=16, biaxial_nx=(40, 56, 72), biaxial_samples=4, perturb_bases=6,
                     perturb_per_base=4, boundary_layer=5.0),
    "paper": Scale("paper", hex_p=(10, 20, 30, 40, 50, 60), hex_samples=32, periodic_nx=(40, 56, 72, 88, 96),
                   periodic_samples=32, biaxial_nx=(40, 56, 80, 104), biaxial_samples=4, perturb_bases=8,
                   perturb_per_base=4, biaxial_pressure_nx=(40, 56, 72), boundary_layer=5.0),
    # the constants to ±3e-4 in about 6 h of this shared machine (docs/reproduction.md, "`large` scale": the counts
    # from measured per-sample times and spreads): hexagons to p = 300 (269 101 discs), periodic cells to 316×364
    # (115 024 discs); the periodic plateau carries the ±3e-4, the bounded BCs' own limits get what the hours leave
    # (±8e-4 if linear); ipm alone on the big campaigns (see ``method`` above)
    "large": Scale("large", hex_p=(75, 100, 150, 200, 300), hex_samples=(48, 24, 12, 8, 4),
                   periodic_nx=(100, 160, 224, 316), periodic_samples=(8, 8, 8, 32),
                   biaxial_nx=(104, 160, 224), biaxial_samples=2, perturb_bases=4, perturb_per_base=2,
                   biaxial_pressure_nx=(40, 56, 72), boundary_layer=10.0, periodic_min_nx=100, method="ipm",
                   campaign_methods=(("biaxial-pressure", "auto"),), max_order=2, layer_sizes=10.0,
                   combine="joint", force_bins=(16.0, 160), correlation_samples=16),
}


def get_scale(scale) -> Scale:
    """The :class:`Scale` named ``scale`` (a Scale is returned as it is)."""
    if isinstance(scale, Scale):
        return scale
    try:
        return SCALES[str(scale)]
    except KeyError:
        raise InputError(f"scale {scale!r} is unknown: use one of {', '.join(SCALES)}") from None


def biaxial_loads() -> list[tuple[float, float, float]]:
    """The seven loads (σ11, σ22, 0) of section 7, σ11 + σ22 = 2, r = σ11/σ22 from :data:`published.BIAXIAL_RATIOS`."""
    from ..analysis.biaxial import biaxial_stress
    return [biaxial_stress(r) for r in published.BIAXIAL_RATIOS]


def family(campaign: str) -> str:
    """The campaign a store name belongs to: ``iso-hexagon-n48`` → ``iso-hexagon`` (names without a count as they are)."""
    head, _, tail = campaign.rpartition("-n")
    return head if head in ("iso-hexagon", "iso-periodic") and tail.isdigit() else campaign


def _by_count(name: str, counts: dict) -> list[tuple[str, list, int]]:
    """(store name, sizes, samples) of a family: itself when every size has one count, else one campaign per
    distinct count (``name-nCOUNT``, the largest count first). The seed rule does not see the campaign's name,
    so sample sNNNN of a size is the same packing whichever campaign runs it."""
    groups = {}
    for size, n in counts.items():
        groups.setdefault(n, []).append(size)
    if len(groups) == 1:
        (n, sizes), = groups.items()
        return [(name, sizes, n)]
    return [(f"{name}-n{n}", groups[n], n) for n in sorted(groups, reverse=True)]


def campaign_specs(scale) -> dict:
    """The campaign specs (dicts for :func:`forcechain.campaign.load_spec`) of a scale, by store name.

    Four campaigns — ``iso-hexagon``, ``iso-periodic``, ``biaxial``, ``biaxial-pressure`` — except that a
    family whose sizes have different sample counts runs as one campaign per count (:func:`family` maps
    their names back).
    """
    sc = get_scale(scale)

    def common(name):
        return {"seed": sc.seed, "alpha": sc.alpha, "method": sc.method_of(name)}

    def cells(nxs):
        return [f"{a}x{b}" for a, b in map(square_cell, nxs)]

    specs = {}
    for name, sizes, n in _by_count("iso-hexagon", sc.samples_of("iso-hexagon")):
        specs[name] = {"name": f"reproduce-{sc.name}-{name}", "samples": n, "bc": ["walls", "pressure"],
                       "hexagon": list(sizes), "stress": [[1.0, 1.0, 0.0]], **common("iso-hexagon")}
    for name, sizes, n in _by_count("iso-periodic", sc.samples_of("iso-periodic")):
        specs[name] = {"name": f"reproduce-{sc.name}-{name}", "samples": n, "bc": ["periodic"],
                       "periodic": cells(sizes), "stress": [[1.0, 1.0, 0.0]], **common("iso-periodic")}
    specs["biaxial"] = {"name": f"reproduce-{sc.name}-biaxial", "samples": sc.biaxial_samples, "bc": ["periodic"],
                        "periodic": cells(sc.biaxial_nx), "stress": [list(s) for s in biaxial_loads()],
                        **common("biaxial")}
    # the same loads on square blocks with a free boundary under the imposed stress: no closed lattice
    # lines (no row cap), at the price of a boundary layer (strains from eq. 7, extrapolated in 1/L)
    specs["biaxial-pressure"] = {"name": f"reproduce-{sc.name}-biaxial-pressure", "samples": sc.biaxial_samples,
                                 "bc": ["pressure"], "rectangle": cells(sc.biaxial_pressure_nx or sc.biaxial_nx),
                                 "stress": [list(s) for s in biaxial_loads()], **common("biaxial-pressure")}
    return specs
