"""The paper's published values, each with the section or figure it comes from (NumPy only).

Ouaguenouni & Roux, *Contact disorder and force distribution in granular
materials* (Powders & Grains 97). Every number the package compares with, or
builds its loads from, is read from here: :mod:`forcechain.reproduce`,
:mod:`forcechain.analysis` and :mod:`forcechain.plotting.paper` hold no
literal of their own.

Each value is a frozen :class:`Published`: the number, its error (None when
the paper gives none), where it is stated (``"section 6"``, ``"fig. 3"``), the
quantity in words, the paper's own sentence, and ``approximate`` for a value
given only as an order of magnitude (``l ~ 10a``: compared as a ratio, never
by a z-score).

Exact statements that follow from the model (the asymptotes of fig. 5, the
load ratio of eq. 11) are here too, as constants: they are the paper's
derivations, not measurements, so they carry no error.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Published:
    """One number of the paper.

    name : short identifier (the ``paper_key`` of summary.json quantities).
    value : the published number.
    error : its stated uncertainty, or None (given without one).
    where : the section or figure that states it (``"section 6"``, ``"fig. 2"``).
    quantity : what it is, in the words a physicist uses.
    claim : the paper's statement of it (close to its wording).
    approximate : True for an order of magnitude (``~``): compare as a ratio.
    """

    name: str
    value: float
    error: float | None
    where: str
    quantity: str
    claim: str
    approximate: bool = False

    def __str__(self) -> str:
        if self.approximate:
            return f"~{self.value:g}"
        return f"{self.value:g}" if self.error is None else f"{self.value:g} ± {self.error:g}"

    @property
    def pair(self) -> tuple[float, float | None]:
        """(value, error), the form :func:`forcechain.analysis.fits.z_score` takes."""
        return self.value, self.error


# --------------------------------------------------------------------------- section 6: the large-system limit

ACTIVE_FRACTION = Published(
    "active_fraction", 0.393, 0.003, "fig. 2",
    "fraction of active contacts N*/N as n → ∞",
    "N*/N against 1/p for rigid rough walls, periodic cells and uniform pressure: "
    "all data extrapolate to the limit 0.393 ± 0.003")
LAMBDA_OVER_ALPHA = Published(
    "lambda_over_alpha", 0.344, 0.003, "section 6",
    "isotropic strain λ/α under σ = P·1 as L → ∞",
    "for the isotropic strain ε = λ1 we find λ/α → 0.344 ± 0.003 as L → ∞")
K_PACKING = Published(
    "k_packing", 0.312, 0.006, "section 6",
    "packing coefficient k of Φ* = π/(2√3)(1 − kα)",
    "the maximum packing fraction of slightly polydisperse discs is Φ* = π/(2√3)(1 − kα) "
    "to first order in α, with k = 0.312 ± 0.006")
RVE_LENGTH = Published(
    "rve_length", 10.0, None, "section 6",
    "size l of the representative volume element (units of a)",
    "correlation length of the stress, attenuation length of a local disturbance and depth of "
    "a wall effect: all these procedures give l ~ 10a", approximate=True)

#: Largest hexagons of fig. 2: 32 samples with p = 60 discs per edge (n > 10 000).
FIG2_LARGEST_P = 60
FIG2_SAMPLES = 32

# --------------------------------------------------------------------------- fig. 3: p(f) in units of aP

TAIL_FMIN = 2.0  #: fig. 3's fit holds for f ≥ 2 (units of aP)
TAIL_AMPLITUDE = Published(
    "tail_amplitude", 0.92, None, "fig. 3",
    "amplitude C of the tail p(f) = C f^β e^{−γf}, f ≥ 2aP",
    "for f ≥ 2 p(f) might be fitted as 0.92 f^1.5 exp(−1.28 f)")
TAIL_EXPONENT = Published(
    "tail_exponent", 1.5, None, "fig. 3",
    "power β of the tail p(f) = C f^β e^{−γf}, f ≥ 2aP",
    "for f ≥ 2 p(f) might be fitted as 0.92 f^1.5 exp(−1.28 f)")
TAIL_RATE = Published(
    "tail_rate", 1.28, None, "fig. 3",
    "decay rate γ of the tail p(f) = C f^β e^{−γf}, f ≥ 2aP",
    "for f ≥ 2 p(f) might be fitted as 0.92 f^1.5 exp(−1.28 f)")
#: fig. 3's other statement, qualitative: p(f) decreases from a finite value as f → 0.
P_F0_CLAIM = "p(f) decreases from a finite value for f → 0"

# --------------------------------------------------------------------------- section 7: the biaxial test

#: The seven load ratios r = σ11/σ22 of section 7 (1 is the isotropic case), at σ12 = 0, σ11 + σ22 fixed.
BIAXIAL_RATIOS = (0.361, 0.5, 2.0 / 3.0, 1.0, float(np.sqrt(3.0)), 3.0, 10.0)
#: Eq. 11: a load with σ12 = 0 is carried iff σ22 ≤ 3σ11, i.e. r = σ11/σ22 > 1/3 (r = 1/3 and ∞ are marginal).
SUSTAINABLE_RATIO_MIN = 1.0 / 3.0
#: Section 7 / fig. 5: the asymptote for r → ∞ is ε11 = α/2 (every contact of direction 1 closes).
ASYMPTOTE_EPS11_OVER_ALPHA = 0.5
#: Section 7 / fig. 5: the asymptote for r → 1/3 is ε22 = 2α/3 − ε11/3 (every contact of directions 2, 3 closes).
ASYMPTOTE_EPS22_INTERCEPT = 2.0 / 3.0
ASYMPTOTE_EPS22_SLOPE = -1.0 / 3.0
#: Largest biaxial samples of section 7: square systems up to 12 600 grains, 4 samples.
BIAXIAL_LARGEST_N = 12600
BIAXIAL_SAMPLES = 4
#: Fig. 7's load: r = 1/2, where F3 = F2, p3 = p2 and F1 = F2/4 (section 7).
FIG7_RATIO = 0.5
FIG1_CLAIM = "a hexagonal sample; intergranular gaps are widened on the figure"
FIG4_CLAIM = ("the anisotropy of the force chains reflects that of the load: as r grows, the contribution of the set "
              "C1 to the transmission of stress increases from negligible to dominant")
FIG7_CLAIM = ("the anisotropy influence on the force distribution decreases with the force intensity: "
              "p1(f) ≪ p2(f) at large f, p1(f) ≃ p2(f) for small f")
FIG5_CLAIM = ("the strains of the seven loads lie on a smooth curve φ(ε11, ε22) = 0, the envelope of the lines "
              "orthogonal to each load, with asymptotes ε11 = α/2 (r → ∞) and ε22 = 2α/3 − ε11/3 (r → 1/3)")
FIG6_CLAIM = "proportion of contacts in direction 1 and in directions 2 and 3 that are active, versus 1/r"

#: Every published value with an error or an order of magnitude, by name.
VALUES = {p.name: p for p in (ACTIVE_FRACTION, LAMBDA_OVER_ALPHA, K_PACKING, RVE_LENGTH,
                              TAIL_AMPLITUDE, TAIL_EXPONENT, TAIL_RATE)}


def paper_tail(f):
    """Fig. 3's fit ``0.92 f^1.5 exp(−1.28 f)`` (f in units of aP; meant for f ≥ 2)."""
    f = np.asarray(f, dtype=np.float64)
    return TAIL_AMPLITUDE.value * f ** TAIL_EXPONENT.value * np.exp(-TAIL_RATE.value * f)


__all__ = ["Published", "ACTIVE_FRACTION", "LAMBDA_OVER_ALPHA", "K_PACKING", "RVE_LENGTH", "FIG2_LARGEST_P",
           "FIG2_SAMPLES", "TAIL_FMIN", "TAIL_AMPLITUDE", "TAIL_EXPONENT", "TAIL_RATE", "P_F0_CLAIM",
           "BIAXIAL_RATIOS", "SUSTAINABLE_RATIO_MIN", "ASYMPTOTE_EPS11_OVER_ALPHA", "ASYMPTOTE_EPS22_INTERCEPT",
           "ASYMPTOTE_EPS22_SLOPE", "BIAXIAL_LARGEST_N", "BIAXIAL_SAMPLES", "FIG7_RATIO", "FIG1_CLAIM", "FIG4_CLAIM", "FIG7_CLAIM",
           "FIG5_CLAIM", "FIG6_CLAIM", "VALUES", "paper_tail"]
