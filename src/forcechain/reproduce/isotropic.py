"""Section 6 under isotropic compaction: N*/N (fig. 2), λ/α, and Φ* with its k, each as n → ∞.

Pure functions of per-sample tables (one row per sample, columns ``bc``,
``size`` and the quantity), returning the frozen results of
:mod:`forcechain.reproduce.results`.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from .. import published
from ..analysis import finite_size as fs
from ..analysis import strain as st
from ..analysis.fits import Mean, weighted_polynomial_intercept
from ..errors import InputError
from ..mechanics import SQRT3
from .results import ActiveFraction, BulkInterior, FiniteSizeTests, IsotropicStrain, Packing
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


#: The BCs in the order of the joint fit.
BCS = ("walls", "pressure", "periodic")


@dataclass(frozen=True)
class FiniteSizeRule:
    """How the limits are taken (from the Scale): ``p_min`` the smallest periodic size used; ``bounded_min``
    BC → smallest hexagon p used (from the layer cut); ``max_order`` None for the paper's laws, else the
    highest order the tests may choose; ``combine`` "mean" or "joint"; ``depths`` BC → the boundary-layer
    depth that set ``bounded_min``, with ``layer_sizes`` depths per inradius."""

    p_min: float
    bounded_min: dict = field(default_factory=dict)
    max_order: int | None = None
    combine: str = "mean"
    depths: dict = field(default_factory=dict)
    layer_sizes: float = 0.0

    @property
    def max_degree(self) -> int:
        return 2 if self.max_order is None else int(self.max_order)


def bounded_min_sizes(sizes, depths: dict, layer_sizes: float, spacing: float = 1.0) -> dict:
    """BC → the smallest hexagon p of ``sizes`` whose inradius is ≥ ``layer_sizes`` × that BC's depth
    (``depths``: BC → depth in a, None when it could not be measured: no cut). {} when ``layer_sizes`` is 0."""
    if not layer_sizes:
        return {}
    sizes = np.sort(np.asarray(list(sizes), dtype=np.float64))
    out = {}
    for bc, depth in depths.items():
        if depth is None or not np.isfinite(depth):
            continue
        ok = sizes[fs.hexagon_inradius(sizes, spacing) >= layer_sizes * depth]
        out[bc] = float(ok[0]) if ok.size else float(sizes[-1])
    return out


def _limits(df, quantity, rule: FiniteSizeRule, bcs=BCS):
    methods = PERIODIC_METHODS if rule.max_order is None else {bc: "tested" for bc in bcs}
    min_size = {"periodic": rule.p_min - 1e-9, **{bc: v - 1e-9 for bc, v in rule.bounded_min.items()}}
    return fs.finite_size_limits(df, quantity, methods=methods, min_size=min_size, max_degree=rule.max_degree)


def _used_rows(res: fs.FiniteSizeResult) -> pd.DataFrame:
    t = res.table
    keep = np.zeros(len(t), dtype=bool)
    for bc, lim in res.limits.items():
        keep |= ((t["bc"] == bc) & t["size"].isin(list(lim.sizes))).to_numpy()
    return t[keep].reset_index(drop=True)


def finite_size_tests(df: pd.DataFrame, quantity: str, res: fs.FiniteSizeResult, rule: FiniteSizeRule,
                      order_used: bool | None = None) -> FiniteSizeTests:
    """The nested order tests of each BC's law on the sizes its limit uses, and the joint fit of one limit
    with each BC's corrections of the order its limit uses (the covariance of the BCs' means on shared
    packings included: :func:`~forcechain.analysis.finite_size.mean_covariance`)."""
    used = _used_rows(res)
    orders = {}
    for bc, lim in res.limits.items():
        if lim.order is not None:
            orders[bc] = lim.order
            continue
        tb = used[used["bc"] == bc]
        e = tb["sem"].to_numpy(float)
        try:
            orders[bc] = fs.choose_order(tb["x"], tb["mean"], e if np.all(np.isfinite(e) & (e > 0)) else None,
                                         max_degree=rule.max_degree)
        except InputError:
            pass
    joint = err = None
    try:
        joint = fs.joint_limit_fit(used, {bc: res.limits[bc].degree for bc in BCS if bc in res.limits},
                                   fs.mean_covariance(df, quantity, used))
    except (InputError, np.linalg.LinAlgError) as exc:
        err = str(exc)
    return FiniteSizeTests(orders, rule.max_degree, rule.max_order is not None if order_used is None else order_used,
                           joint, err, {bc: float(min(lim.sizes)) for bc, lim in res.limits.items()},
                           dict(rule.depths), float(rule.layer_sizes), rule.combine)


def _combined(res: fs.FiniteSizeResult, tests: FiniteSizeTests, rule: FiniteSizeRule) -> fs.FiniteSizeResult:
    """``res`` with the joint fit's common limit as its combined value when the rule says so."""
    j = tests.joint
    if rule.combine != "joint" or j is None:
        return res
    birge = max(1.0, j.chi2 / j.dof) if j.dof > 0 else 1.0
    return replace(res, combined=Mean(j.value, j.err_inflated, j.chi2, j.dof, birge, j.n_points))


def active_fraction_limits(iso: pd.DataFrame, p_min: float = 0.0, rule: FiniteSizeRule | None = None) -> ActiveFraction:
    """Fig. 2: N*/N (column ``active_fraction``) per BC and size, each BC's limit and their combination.

    By the paper's rule (no ``rule``, or its ``max_order`` None): walls and pressure extrapolated
    linearly in 1/p, the periodic cells as a plateau unless their slope is significant, using only
    cells of size ≥ ``p_min`` (the rule's, when given); with an order, each BC's law has the order
    the data choose. For walls and pressure with ≥ 4 sizes a quadratic fit in 1/p over every size is added
    (a boundary layer not thin against the sample makes the law curved). The order tests and the joint
    fit are in ``tests``.
    """
    rule = FiniteSizeRule(float(p_min)) if rule is None else rule
    afr = _limits(iso, "active_fraction", rule)
    quadratic = {}
    for bc in ("walls", "pressure"):
        tb = afr.table[afr.table["bc"] == bc]
        if len(tb) >= 4:
            e = tb["sem"].to_numpy(float)
            quadratic[bc] = weighted_polynomial_intercept(tb["x"], tb["mean"],
                                                          e if np.all(np.isfinite(e) & (e > 0)) else None, 2)
    n_by_bc = {bc: int((iso["bc"] == bc).sum()) for bc in ("walls", "pressure", "periodic")}
    tests = finite_size_tests(iso, "active_fraction", afr, rule)
    return ActiveFraction(_combined(afr, tests, rule), quadratic, int(len(iso)), n_by_bc, tests)


def isotropic_strain_limits(iso: pd.DataFrame, p_min: float = 0.0, rule: FiniteSizeRule | None = None) -> IsotropicStrain:
    """Section 6: λ/α (column ``lam``) per BC and its n → ∞ limits, as for N*/N."""
    rule = FiniteSizeRule(float(p_min)) if rule is None else rule
    lam = _limits(iso, "lam", rule)
    tests = finite_size_tests(iso, "lam", lam, rule)
    return IsotropicStrain(_combined(lam, tests, rule), tests)


#: Distance between neighbouring rows of contact midpoints parallel to a hexagon's edge (a).
ROW = SQRT3 / 4


def row_counts(dist, active) -> tuple[np.ndarray, np.ndarray]:
    """(contacts, active contacts) per row of contact midpoints from the perimeter (row k at distance k·√3/4 a)."""
    k = np.rint(np.asarray(dist, dtype=np.float64) / ROW).astype(np.int64)
    a = np.asarray(active, dtype=np.float64)
    return np.bincount(k), np.bincount(k, weights=a, minlength=int(k.max()) + 1 if k.size else 0)


def bulk_interior(hexdf: pd.DataFrame, perdf: pd.DataFrame, counts: dict, depths: dict, n_depths: float,
                  rule: FiniteSizeRule) -> BulkInterior | None:
    """N*/N of each hexagon's contacts deeper than ``n_depths`` × its BC's depth, extrapolated in 1/p
    (every BC's order tested) beside the periodic cells' N*/N, and their joint fit.

    ``counts``: path → :func:`row_counts` of that hexagon sample; ``depths``: BC → boundary-layer depth
    (a; None: not measured, that BC is left out). None when no BC has a depth.
    """
    cut = {bc: float(n_depths * d) for bc, d in depths.items() if d is not None and np.isfinite(d)}
    if not cut:
        return None
    rows, n_contacts, dropped = [], {}, {}
    for _, r in hexdf[hexdf["bc"].isin(list(cut))].iterrows():
        n, a = counts[r["path"]]
        k0 = int(np.ceil(cut[r["bc"]] / ROW - 1e-9))
        tot = float(n[k0:].sum())
        if tot > 0:
            rows.append({"bc": r["bc"], "size": r["size"], "sample": r["sample"], "bulk": float(a[k0:].sum()) / tot,
                         **({"geometry": r["geometry"]} if "geometry" in r else {})})
            n_contacts[r["bc"]] = n_contacts.get(r["bc"], 0) + int(tot)
        else:
            dropped.setdefault(r["bc"], set()).add(float(r["size"]))
    per = perdf[[c for c in ("bc", "size", "sample", "geometry") if c in perdf]].assign(
        bulk=perdf["active_fraction"].to_numpy(float))
    df = pd.concat([pd.DataFrame(rows), per], ignore_index=True)
    tested = replace(rule, max_order=rule.max_degree, bounded_min={})
    res = _limits(df, "bulk", tested)
    tested = replace(tested, combine="joint")
    tests = finite_size_tests(df, "bulk", res, tested, order_used=True)
    return BulkInterior(_combined(res, tests, tested), tests, cut, float(n_depths),
                        n_contacts, {bc: tuple(sorted(v)) for bc, v in dropped.items()})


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
    kres = _limits(perdf, "k", FiniteSizeRule(p_min))
    lam = strain.limits.combined
    kl, kle = st.k_from_lambda(lam.value, lam.err)
    kp, kpe = st.k_from_lambda(*published.LAMBDA_OVER_ALPHA.pair)
    return Packing(kres, np.array(phis), float(alpha), (float(kl), float(kle)), (float(kp), float(kpe)))
