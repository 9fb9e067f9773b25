"""Sizes and sample counts of ``forcechain reproduce --scale quick|default|paper``, and the campaigns they make."""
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
    periodic_nx : square periodic cells (:func:`square_cell`) of ``iso-periodic``.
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
    """

    name: str
    hex_p: tuple
    hex_samples: int
    periodic_nx: tuple
    periodic_samples: int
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

    @property
    def fig4_nx(self) -> int:
        return int(self.biaxial_nx[0])

    def as_dict(self) -> dict:
        d = asdict(self)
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


def campaign_specs(scale) -> dict:
    """The four campaign specs (dicts for :func:`forcechain.campaign.load_spec`) of a scale."""
    sc = get_scale(scale)
    common = {"seed": sc.seed, "alpha": sc.alpha, "method": sc.method}

    def cells(nxs):
        return [f"{a}x{b}" for a, b in map(square_cell, nxs)]

    return {
        "iso-hexagon": {"name": f"reproduce-{sc.name}-iso-hexagon", "samples": sc.hex_samples,
                        "bc": ["walls", "pressure"], "hexagon": list(sc.hex_p), "stress": [[1.0, 1.0, 0.0]], **common},
        "iso-periodic": {"name": f"reproduce-{sc.name}-iso-periodic", "samples": sc.periodic_samples,
                         "bc": ["periodic"], "periodic": cells(sc.periodic_nx), "stress": [[1.0, 1.0, 0.0]], **common},
        "biaxial": {"name": f"reproduce-{sc.name}-biaxial", "samples": sc.biaxial_samples, "bc": ["periodic"],
                    "periodic": cells(sc.biaxial_nx), "stress": [list(s) for s in biaxial_loads()], **common},
        # the same loads on square blocks with a free boundary under the imposed stress: no closed lattice
        # lines (no row cap), at the price of a boundary layer (strains from eq. 7, extrapolated in 1/L)
        "biaxial-pressure": {"name": f"reproduce-{sc.name}-biaxial-pressure", "samples": sc.biaxial_samples,
                             "bc": ["pressure"], "rectangle": cells(sc.biaxial_pressure_nx or sc.biaxial_nx),
                             "stress": [list(s) for s in biaxial_loads()], **common},
    }
