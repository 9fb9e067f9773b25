"""Section 7's biaxial test (figs. 4–6): strains and active fractions of the seven loads, L → ∞.

The periodic cells give the strains without a boundary layer; in them a load
can drive λ_k onto the cap set by the weakest closed lattice row
(:func:`forcechain.analysis.biaxial.wrapping_line_bounds`), a finite-size
artefact: such loads are flagged and left out of the envelope. The
free-boundary blocks under the same loads have no closed rows, at the price of
a boundary layer.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import published
from ..analysis import biaxial as bx
from ..analysis import finite_size as fs
from .results import Biaxial


def _loads(frame: pd.DataFrame) -> pd.DataFrame:
    df = frame.copy()
    df["r"] = (df["s11"] / df["s22"]).round(6)
    df["size"] = df["nx"].astype(float)
    df["e11a"] = df["eps11"] / df["alpha"]
    df["e22a"] = df["eps22"] / df["alpha"]
    return df


def biaxial_samples(frame: pd.DataFrame, caps: dict) -> pd.DataFrame:
    """One row per biaxial sample with r = σ11/σ22, ``size``, ε/α (``e11a``, ``e22a``), ``af23`` (mean of
    directions 2 and 3) and whether λ1 (``row_capped1``) or λ2, λ3 (``row_capped23``) sit on the closed-row cap.

    ``caps``: (geometry, sample) → the (3,) caps of that packing (the seven loads share it).
    """
    bi = _loads(frame)
    bi["af23"] = 0.5 * (bi["af2"] + bi["af3"])
    cap_arr = np.array([caps[(g, s)] for g, s in zip(bi["geometry"], bi["sample"])])
    lam_arr = bi[["lambda1", "lambda2", "lambda3"]].to_numpy(float)
    on_cap = np.abs(lam_arr - cap_arr) <= 1e-6 * bi["alpha"].to_numpy(float)[:, None]
    bi["row_capped1"] = on_cap[:, 0].astype(float)
    bi["row_capped23"] = (on_cap[:, 1] | on_cap[:, 2]).astype(float)
    bi["cap1_over_alpha"] = cap_arr[:, 0] / bi["alpha"]
    return bi


def biaxial_table(bi: pd.DataFrame, min_size: float) -> pd.DataFrame:
    """Per load r: the L → ∞ value of ε11/α, ε22/α, N1*/N1, N2,3*/N2,3 and N*/N (plateau or linear in 1/L, cells
    of side ≥ ``min_size``), the largest cells' means, and the share of samples on the closed-row cap."""
    rows = []
    for r, g in bi.groupby("r", sort=True):
        row = {"r": float(r), "s11": float(g["s11"].iloc[0]), "s22": float(g["s22"].iloc[0])}
        for qn in ("e11a", "e22a", "af1", "af23", "active_fraction"):
            fr = fs.finite_size_limits(g, qn, methods={"periodic": "auto"}, min_size={"periodic": min_size - 1e-9})
            lim = fr.limits["periodic"]
            row[qn], row[qn + "_err"], row[qn + "_method"] = lim.value, lim.err, lim.method
            big = fr.table[fr.table["size"] == fr.table["size"].max()]
            row[qn + "_largest"], row[qn + "_largest_sem"] = float(big["mean"].iloc[0]), float(big["sem"].iloc[0])
        row["row_capped1"] = float(g["row_capped1"].mean())
        row["row_capped23"] = float(g["row_capped23"].mean())
        row["cap1_over_alpha_largest"] = float(g[g["size"] == g["size"].max()]["cap1_over_alpha"].mean())
        rows.append(row)
    return pd.DataFrame(rows).sort_values("r").reset_index(drop=True)


def biaxial_pressure_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Per load r: ε11/α and ε22/α of the free-boundary square blocks, linear in 1/L (a plateau for one size)."""
    bp = _loads(frame)
    rows = []
    for r, g in bp.groupby("r", sort=True):
        row = {"r": float(r), "s11": float(g["s11"].iloc[0]), "s22": float(g["s22"].iloc[0])}
        method = "linear" if g["size"].nunique() > 1 else "plateau"
        for qn in ("e11a", "e22a"):
            lim = fs.finite_size_limits(g, qn, methods={"pressure": method}).limits["pressure"]
            row[qn], row[qn + "_err"], row[qn + "_method"] = lim.value, lim.err, lim.method
        rows.append(row)
    return pd.DataFrame(rows).sort_values("r").reset_index(drop=True)


def biaxial_strains(samples: pd.DataFrame, table: pd.DataFrame, pressure: pd.DataFrame | None = None) -> Biaxial:
    """Fig. 5: the envelope φ = 0 through the loads whose strain is a bulk property (λ on the closed-row cap in
    fewer than half the samples; all loads if fewer than two are), the tangent polygon, the points outside another
    load's supporting line, and the margins to the asymptotes ε11 = α/2 and ε22 = 2α/3 − ε11/3."""
    free = ((table["row_capped1"] < 0.5) & (table["row_capped23"] < 0.5)).to_numpy()
    bt = table[free] if free.sum() >= 2 else table
    env = bx.envelope_curve(bt["s11"], bt["s22"], bt["e11a"], bt["e22a"], asymptote_alpha=1.0)
    poly = bx.tangent_polygon(bt["s11"], bt["s22"], bt["e11a"], bt["e22a"])
    viol = bx.convexity_violations(table["s11"], table["s22"], table["e11a"], table["e22a"])
    e11, e22, r = table["e11a"].to_numpy(), table["e22a"].to_numpy(), table["r"]
    m1 = published.ASYMPTOTE_EPS11_OVER_ALPHA - e11
    m2 = published.ASYMPTOTE_EPS22_INTERCEPT - e22 - e11 / 3.0
    return Biaxial(table, samples, pressure, env, tuple(bt["r"].tolist()), poly, int(viol),
                   (float(m1.min()), float(r.iloc[int(np.argmin(m1))])),
                   (float(m2.min()), float(r.iloc[int(np.argmin(m2))])))
