"""Finite-size tables and n → ∞ limits per boundary condition (the paper's fig. 2 procedure).

Section 6 of the paper: a boundary layer of fixed depth has a relative weight
∝ 1/L, so a quantity measured with walls or a free boundary under pressure
varies linearly with 1/p; a periodic cell has no boundary and reaches its
limit "much sooner" (a plateau). Each BC gives its own limit; they must agree,
and their inverse-variance mean is the n → ∞ value.

Input is one row per sample (the campaign summary or any DataFrame with a
boundary-condition column, a size column and the quantity); output are tables
and frozen results, no plotting.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..errors import InputError
from .fits import LinearFit, Mean, weighted_linear_fit, weighted_mean

#: ``method="auto"`` switches from a plateau to a linear fit when |slope| exceeds this many σ.
AUTO_SLOPE_SIGMAS = 3.0

#: How each boundary condition is extrapolated (section 6 of the paper).
DEFAULT_METHODS = {"walls": "linear", "pressure": "linear", "periodic": "plateau"}


def equivalent_p(n_discs) -> np.ndarray:
    """The p of a hexagon with the same number of discs, ``n = 3p(p−1)+1`` solved for p (float).

    Lets periodic cells (rectangular here; the paper's were hexagonal) sit on the
    1/p axis of fig. 2 beside the hexagons.
    """
    n = np.asarray(n_discs, dtype=np.float64)
    if np.any(n < 1):
        raise InputError("n_discs must be ≥ 1")
    return (3.0 + np.sqrt(9.0 + 12.0 * (n - 1.0))) / 6.0


def size_table(df: pd.DataFrame, quantity: str, *, size: str = "size", by: str = "bc") -> pd.DataFrame:
    """Per (``by``, ``size``) group: mean, sample-to-sample std (ddof=1), standard error, count, x = 1/size.

    Parameters
    ----------
    df : one row per sample with columns ``by``, ``size`` and ``quantity``.

    Returns
    -------
    DataFrame with columns ``[by, size, "x", "mean", "std", "sem", "count"]``,
    sorted by ``by`` then size. ``std``/``sem`` are NaN for a single sample.
    """
    for c in (quantity, size, by):
        if c not in df.columns:
            raise InputError(f"column {c!r} is missing from the table (columns: {', '.join(map(str, df.columns))})")
    g = df.groupby([by, size])[quantity]
    t = g.agg(["mean", "std", "count"]).reset_index()
    t["sem"] = t["std"] / np.sqrt(t["count"])
    t["x"] = 1.0 / t[size].astype(float)
    return t[[by, size, "x", "mean", "std", "sem", "count"]].sort_values([by, size]).reset_index(drop=True)


@dataclass(frozen=True)
class Limit:
    """The n → ∞ limit of one quantity under one boundary condition.

    method : "linear" (intercept of a weighted fit against x = 1/size) or
    "plateau" (weighted mean over the sizes used). ``fit`` holds the LinearFit or
    Mean; ``slope``/``slope_err`` are those of a linear fit of the same data
    (for a plateau too, as the evidence that no 1/L term is visible).
    """

    value: float
    err: float
    method: str
    n_sizes: int
    n_samples: int
    sizes: tuple
    slope: float
    slope_err: float
    fit: object = field(repr=False, default=None)

    def as_dict(self) -> dict:
        return {"value": self.value, "err": self.err, "method": self.method, "n_sizes": self.n_sizes,
                "n_samples": self.n_samples, "sizes": list(self.sizes), "slope": self.slope,
                "slope_err": self.slope_err,
                "fit": None if self.fit is None else self.fit.as_dict()}


def _yerr(t):
    e = t["sem"].to_numpy(dtype=float)
    return e if np.all(np.isfinite(e) & (e > 0)) else None


def limit_of_table(t: pd.DataFrame, method: str = "linear", *, size: str = "size") -> Limit:
    """Extrapolate one BC's :func:`size_table` rows to 1/size → 0.

    ``linear``: weighted fit ``mean = y∞ + b/size`` with weights 1/sem², y∞ ± its
    standard error (inflated by the Birge ratio). ``plateau``: weighted mean of
    the per-size means (needs no trend; the slope of a linear fit is reported
    alongside so that a trend would show). ``auto``: plateau, unless the slope
    of the linear fit differs from 0 by more than :data:`AUTO_SLOPE_SIGMAS`
    standard errors, then linear (the Limit's ``method`` says which was used).
    """
    if method not in ("linear", "plateau", "auto"):
        raise InputError(f"method {method!r} is unknown: use 'linear', 'plateau' or 'auto'")
    if len(t) == 0:
        raise InputError("no sizes to extrapolate")
    x, y, e = t["x"].to_numpy(float), t["mean"].to_numpy(float), _yerr(t)
    slope = slope_err = float("nan")
    lin: LinearFit | None = None
    if len(t) >= 3 or (len(t) == 2 and e is not None):
        lin = weighted_linear_fit(x, y, e)
        slope, slope_err = lin.slope, lin.slope_err
    n_samples = int(t["count"].sum())
    sizes = tuple(t[size].tolist())
    if method == "auto":
        significant = lin is not None and np.isfinite(slope_err) and slope_err > 0 and abs(slope) > AUTO_SLOPE_SIGMAS * slope_err
        method = "linear" if significant else "plateau"
    if method == "linear":
        if lin is None:
            raise InputError(f"a linear extrapolation needs ≥ 2 sizes with error bars (or 3 without); got sizes {sizes}")
        return Limit(lin.intercept, lin.intercept_err, "linear", len(t), n_samples, sizes, slope, slope_err, lin)
    if e is None:
        if len(t) == 1:
            sd = t["std"].to_numpy(float)
            err = float(sd[0] / np.sqrt(t["count"].iloc[0])) if np.isfinite(sd[0]) else float("nan")
            m = Mean(float(y[0]), err, float("nan"), 0, 1.0, 1)
        else:
            m = Mean(float(np.mean(y)), float(np.std(y, ddof=1) / np.sqrt(len(y))), float("nan"), len(y) - 1, 1.0, len(y))
    else:
        m = weighted_mean(y, e)
    return Limit(m.value, m.err, "plateau", len(t), n_samples, sizes, slope, slope_err, m)


@dataclass(frozen=True)
class FiniteSizeResult:
    """Per-BC limits, the combined limit (inverse-variance mean over BCs) and the size table."""

    quantity: str
    table: pd.DataFrame = field(repr=False)
    limits: dict
    combined: Mean

    def as_dict(self) -> dict:
        return {"quantity": self.quantity, "combined": self.combined.as_dict(),
                "limits": {k: v.as_dict() for k, v in self.limits.items()},
                "table": self.table.to_dict(orient="records")}


def finite_size_limits(df: pd.DataFrame, quantity: str, *, size: str = "size", by: str = "bc",
                       methods: dict | None = None, min_size: dict | None = None) -> FiniteSizeResult:
    """Size table, per-BC limit and combined n → ∞ limit of ``quantity`` (fig. 2 procedure).

    Parameters
    ----------
    df : one row per sample; columns ``by`` (BC name), ``size`` (p or an
        equivalent linear size) and ``quantity``.
    methods : BC → "linear", "plateau" or "auto" (default :data:`DEFAULT_METHODS`;
        unknown BCs get "linear").
    min_size : BC → smallest size used in the extrapolation (all sizes stay in
        the table), e.g. to drop periodic cells below the wrapping-line regime
        of docs/theory.md, "Pitfalls". If no size reaches it, the largest size alone is used.

    Returns
    -------
    :class:`FiniteSizeResult`; ``combined`` is the inverse-variance mean of the
    per-BC limits, its error inflated by √(χ²/dof) when the BCs disagree.
    """
    methods = {**DEFAULT_METHODS, **(methods or {})}
    min_size = min_size or {}
    t = size_table(df, quantity, size=size, by=by)
    limits = {}
    for bc, tb in t.groupby(by, sort=True):
        used = tb[tb[size] >= min_size.get(bc, -np.inf)]
        if len(used) == 0:  # every size below the threshold: fall back to the largest one
            used = tb[tb[size] == tb[size].max()]
        limits[bc] = limit_of_table(used, methods.get(bc, "linear"), size=size)
    vals = np.array([lim.value for lim in limits.values()])
    errs = np.array([lim.err for lim in limits.values()])
    ok = np.isfinite(errs) & (errs > 0)
    if ok.any():
        combined = weighted_mean(vals[ok], errs[ok])
    else:
        combined = Mean(float(np.mean(vals)), float("nan"), float("nan"), len(vals) - 1, 1.0, len(vals))
    return FiniteSizeResult(quantity, t, limits, combined)
