"""Section 6 under isotropic compaction: N*/N (fig. 2), λ/α, and Φ* with its k, each as n → ∞.

Pure functions of per-sample tables (one row per sample, columns ``bc``,
``size`` and the quantity), returning the frozen results of
:mod:`forcechain.reproduce.results`.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import published
from ..analysis import finite_size as fs
from ..analysis import strain as st
from ..analysis.fits import weighted_polynomial_intercept
from .results import ActiveFraction, IsotropicStrain, Packing
from .scales import square_cell

#: How the periodic cells are extrapolated: a plateau unless a 1/p trend is significant.
PERIODIC_METHODS = {"periodic": "auto"}


def isotropic_frames(hexagons: pd.DataFrame, periodic: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(iso, hexagons, periodic): the campaign tables with a ``size`` column (p, or the p of a hexagon with as
    many discs for a periodic cell), and ``iso`` both together with ``lam`` = λ/α = (ε11 + ε22)/2α."""
    hexdf = hexagons.copy()
    hexdf["size"] = hexdf["p"].astype(float)
    perdf = periodic.copy()
    perdf["size"] = fs.equivalent_p(perdf["n_discs"].to_numpy(float))
    iso = pd.concat([hexdf, perdf], ignore_index=True)
    iso["lam"] = 0.5 * (iso["eps11"] + iso["eps22"]) / iso["alpha"]
    return iso, hexdf, perdf


def periodic_min_size(periodic_min_nx: int) -> float:
    """The equivalent p of the smallest periodic cell used in a limit (smaller ones are shown, not used)."""
    return float(fs.equivalent_p(np.prod(square_cell(periodic_min_nx))))


def _limits(df, quantity, p_min):
    return fs.finite_size_limits(df, quantity, methods=PERIODIC_METHODS, min_size={"periodic": p_min - 1e-9})


def active_fraction_limits(iso: pd.DataFrame, p_min: float) -> ActiveFraction:
    """Fig. 2: N*/N (column ``active_fraction``) per BC and size, each BC's limit and their combination.

    Walls and pressure are extrapolated linearly in 1/p, the periodic cells as a
    plateau unless their slope is significant, using only cells of size ≥
    ``p_min``. For walls and pressure with ≥ 4 sizes a quadratic fit in 1/p is
    added (a boundary layer not thin against the sample makes the law curved).
    """
    afr = _limits(iso, "active_fraction", p_min)
    quadratic = {}
    for bc in ("walls", "pressure"):
        tb = afr.table[afr.table["bc"] == bc]
        if len(tb) >= 4:
            e = tb["sem"].to_numpy(float)
            quadratic[bc] = weighted_polynomial_intercept(tb["x"], tb["mean"],
                                                          e if np.all(np.isfinite(e) & (e > 0)) else None, 2)
    n_by_bc = {bc: int((iso["bc"] == bc).sum()) for bc in ("walls", "pressure", "periodic")}
    return ActiveFraction(afr, quadratic, int(len(iso)), n_by_bc)


def isotropic_strain_limits(iso: pd.DataFrame, p_min: float) -> IsotropicStrain:
    """Section 6: λ/α (column ``lam``) per BC and its n → ∞ limits, as for N*/N."""
    return IsotropicStrain(_limits(iso, "lam", p_min))


def packing(periodic: pd.DataFrame, diameters, reference_areas, strain: IsotropicStrain, p_min: float,
            alpha: float) -> Packing:
    """Section 6: Φ* and k of Φ* = π/(2√3)(1 − kα) in the periodic cells, from the exact areas.

    ``periodic``: one row per cell (``eps11``, ``eps22``, ``eps12``, ``alpha``, ``bc``,
    ``size``); ``diameters`` and ``reference_areas``: each cell's disc diameters and
    unstrained area, in the same order. Also k = 1 − 2λ/α from our λ/α limit and
    from the paper's (the paper's k is its λ/α restated).
    """
    phis, ks = [], []
    for (_, row), dia, area in zip(periodic.iterrows(), diameters, reference_areas):
        strain_ = np.array([row["eps11"], row["eps22"], row["eps12"]])
        phi = st.packing_fraction(dia, float(area), strain_)
        phis.append(phi)
        ks.append(float(st.packing_k(phi, row["alpha"])))
    perdf = periodic.copy()
    perdf["phi"] = phis
    perdf["k"] = ks
    kres = _limits(perdf, "k", p_min)
    lam = strain.limits.combined
    kl, kle = st.k_from_lambda(lam.value, lam.err)
    kp, kpe = st.k_from_lambda(*published.LAMBDA_OVER_ALPHA.pair)
    return Packing(kres, np.array(phis), float(alpha), (float(kl), float(kle)), (float(kp), float(kpe)))
