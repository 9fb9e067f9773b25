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
    "plateau" (weighted mean over the sizes used), or "quadratic" when the order
    was tested (:func:`choose_order`; ``order`` holds the test). ``fit`` holds the
    LinearFit, Mean or PolynomialFit; ``slope``/``slope_err`` are those of a linear
    fit of the same data (for a plateau too, as the evidence that no 1/L term is visible).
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
    order: object = field(repr=False, default=None)

    @property
    def degree(self) -> int:
        """The order in 1/size of the law used (0 for a plateau)."""
        return {v: k for k, v in ORDER_NAMES.items()}[self.method]

    def as_dict(self) -> dict:
        return {"value": self.value, "err": self.err, "method": self.method, "n_sizes": self.n_sizes,
                "n_samples": self.n_samples, "sizes": list(self.sizes), "slope": self.slope,
                "slope_err": self.slope_err,
                "fit": None if self.fit is None else self.fit.as_dict(),
                "order": None if self.order is None else self.order.as_dict()}


def _yerr(t):
    e = t["sem"].to_numpy(dtype=float)
    return e if np.all(np.isfinite(e) & (e > 0)) else None


def limit_of_table(t: pd.DataFrame, method: str = "linear", *, size: str = "size", max_degree: int = 2) -> Limit:
    """Extrapolate one BC's :func:`size_table` rows to 1/size → 0.

    ``linear``: weighted fit ``mean = y∞ + b/size`` with weights 1/sem², y∞ ± its
    standard error (inflated by the Birge ratio). ``plateau``: weighted mean of
    the per-size means (needs no trend; the slope of a linear fit is reported
    alongside so that a trend would show). ``auto``: plateau, unless the slope
    of the linear fit differs from 0 by more than :data:`AUTO_SLOPE_SIGMAS`
    standard errors, then linear (the Limit's ``method`` says which was used).
    ``tested``: the polynomial in 1/size of the order the data choose, up to
    ``max_degree`` (:func:`choose_order`, nested tests; the Limit's ``method``
    names the order, its ``order`` holds the tests).
    """
    if method not in ("linear", "plateau", "auto", "tested"):
        raise InputError(f"method {method!r} is unknown: use 'linear', 'plateau', 'auto' or 'tested'")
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
    if method == "tested":
        oc = choose_order(x, y, e, max_degree=max_degree)
        fit = oc.fit
        return Limit(fit.intercept, fit.intercept_err, ORDER_NAMES[oc.degree], len(t), n_samples, sizes, slope,
                     slope_err, fit, oc)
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
                       methods: dict | None = None, min_size: dict | None = None,
                       max_degree: int = 2) -> FiniteSizeResult:
    """Size table, per-BC limit and combined n → ∞ limit of ``quantity`` (fig. 2 procedure).

    Parameters
    ----------
    df : one row per sample; columns ``by`` (BC name), ``size`` (p or an
        equivalent linear size) and ``quantity``.
    methods : BC → "linear", "plateau", "auto" or "tested" (default :data:`DEFAULT_METHODS`;
        unknown BCs get "linear"); ``max_degree`` bounds a tested order.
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
        limits[bc] = limit_of_table(used, methods.get(bc, "linear"), size=size, max_degree=max_degree)
    vals = np.array([lim.value for lim in limits.values()])
    errs = np.array([lim.err for lim in limits.values()])
    ok = np.isfinite(errs) & (errs > 0)
    if ok.any():
        combined = weighted_mean(vals[ok], errs[ok])
    else:
        combined = Mean(float(np.mean(vals)), float("nan"), float("nan"), len(vals) - 1, 1.0, len(vals))
    return FiniteSizeResult(quantity, t, limits, combined)


# --------------------------------------------------------------------------- the order of the 1/size law

#: The polynomial orders by name (``Limit.method`` of a tested limit says which the data chose).
ORDER_NAMES = {0: "plateau", 1: "linear", 2: "quadratic", 3: "cubic"}
#: Level of the nested test that adds an order in 1/size (:func:`choose_order`).
ORDER_TEST_LEVEL = 0.05


@dataclass(frozen=True)
class PolynomialFit:
    """``y = Σ_k coef[k]·x^k`` (k = 0 … degree) weighted by 1/yerr², covariance inflated by χ²/dof when > 1.

    ``chi2`` is the fit's own (weighted, or the residual sum of squares without yerr); ``aic`` =
    χ² + 2·(degree + 1), Akaike's criterion for errors known up to none.
    """

    degree: int
    coef: np.ndarray
    cov: np.ndarray
    chi2: float
    dof: int
    birge: float
    n_points: int
    weighted: bool = True

    @property
    def intercept(self) -> float:
        return float(self.coef[0])

    @property
    def intercept_err(self) -> float:
        return float(np.sqrt(self.cov[0, 0]))

    @property
    def slope(self) -> float:
        return float(self.coef[1]) if self.degree >= 1 else 0.0

    @property
    def slope_err(self) -> float:
        return float(np.sqrt(self.cov[1, 1])) if self.degree >= 1 else 0.0

    @property
    def aic(self) -> float:
        return float(self.chi2 + 2 * (self.degree + 1))

    def __call__(self, x):
        return np.polynomial.polynomial.polyval(np.asarray(x, dtype=np.float64), self.coef)

    def as_dict(self) -> dict:
        return {"degree": self.degree, "coef": [float(c) for c in self.coef],
                "coef_err": [float(np.sqrt(v)) for v in np.diag(self.cov)], "intercept": self.intercept,
                "intercept_err": self.intercept_err, "chi2": self.chi2, "dof": self.dof, "birge": self.birge,
                "aic": self.aic, "n_points": self.n_points}


def polynomial_fit(x, y, yerr=None, degree: int = 1) -> PolynomialFit:
    """Weighted least-squares polynomial of ``degree`` in x (degree 0: the weighted mean).

    With yerr the covariance is the propagated one times the Birge ratio max(1, χ²/dof); without, it
    comes from the residuals (then at least degree + 2 points are needed).
    """
    from .fits import _check_xy
    if int(degree) != degree or degree < 0:
        raise InputError(f"degree = {degree!r} must be an integer ≥ 0 (0: a plateau, 1: linear in x, …)")
    degree = int(degree)
    x, y, yerr = _check_xy(x, y, yerr, degree + 1 + (0 if yerr is not None else 1))
    A = np.vander(x, degree + 1, increasing=True)
    w = np.ones_like(y) if yerr is None else 1.0 / yerr
    Aw = A * w[:, None]
    coef, *_ = np.linalg.lstsq(Aw, y * w, rcond=None)
    cov = np.linalg.inv(Aw.T @ Aw)
    dof = x.size - degree - 1
    chi2 = float(np.sum(((y - A @ coef) * w) ** 2))
    if yerr is None:
        cov, birge = cov * chi2 / dof, 1.0
    else:
        birge = max(1.0, chi2 / dof) if dof > 0 else 1.0
        cov = cov * birge
    return PolynomialFit(degree, coef, cov, chi2, int(dof), float(birge), int(x.size), yerr is not None)


@dataclass(frozen=True)
class NestedTest:
    """The polynomial of degree ``upper`` tested against ``lower`` = upper − 1 on the same points.

    ``delta_chi2`` = χ²_lower − χ²_upper, and ``F`` = Δχ² / (χ²_upper / ``dof``), dof that of the larger
    model. With error bars (``kind`` "chi2", the errors taken as known: each mean's sem from its many
    samples) Δχ² is χ²(1)-distributed when the added term is zero, the likelihood-ratio test; without
    (``kind`` "F") the errors' scale comes from the residuals and F is F(1, dof)-distributed. ``p_value``
    is the upper tail of the test of that kind.
    """

    lower: int
    upper: int
    delta_chi2: float
    F: float
    dof: int
    p_value: float
    kind: str

    def as_dict(self) -> dict:
        return {"lower": self.lower, "upper": self.upper, "delta_chi2": self.delta_chi2, "F": self.F, "dof": self.dof,
                "p_value": self.p_value, "kind": self.kind}


@dataclass(frozen=True)
class OrderChoice:
    """The order of a finite-size law chosen by the data (:func:`choose_order`).

    ``fits``: the polynomial fit of each degree tried (lowest first); ``tests``: the nested test of each
    degree against the one below; ``degree``: the chosen one; ``aic_degree``: the one Akaike's criterion
    would choose (reported beside it); ``level``: the test's level; ``max_degree``: the highest allowed.
    """

    fits: tuple
    tests: tuple
    degree: int
    aic_degree: int
    level: float
    max_degree: int

    @property
    def fit(self) -> PolynomialFit:
        return next(f for f in self.fits if f.degree == self.degree)

    def as_dict(self) -> dict:
        return {"degree": self.degree, "aic_degree": self.aic_degree, "level": self.level,
                "max_degree": self.max_degree, "fits": [f.as_dict() for f in self.fits],
                "tests": [t.as_dict() for t in self.tests]}


def choose_order(x, y, yerr=None, *, max_degree: int = 2, min_degree: int = 0,
                 level: float = ORDER_TEST_LEVEL) -> OrderChoice:
    """The lowest polynomial order in x that the data do not reject, by nested tests.

    Starting at ``min_degree``, the order goes up by one while the test of the next order against
    the current one (:class:`NestedTest`: the Δχ² likelihood-ratio test with error bars, the F-test
    without) is significant at ``level`` and there are points to spare (a test needs dof ≥ 1 in the
    larger model); it never exceeds ``max_degree``. Akaike's choice (smallest χ² + 2k) is reported
    beside it.
    """
    from scipy import stats
    if not (0 < level < 1):
        raise InputError(f"level = {level!r} must lie in (0, 1), e.g. 0.05")
    if int(min_degree) != min_degree or not 0 <= min_degree <= max_degree:
        raise InputError(f"min_degree = {min_degree!r} and max_degree = {max_degree!r}: need 0 ≤ min_degree ≤ max_degree")
    n = int(np.sum(np.isfinite(np.asarray(x, dtype=np.float64)) & np.isfinite(np.asarray(y, dtype=np.float64))))
    spare = 1 if yerr is not None else 2
    fits = [polynomial_fit(x, y, yerr, d) for d in range(int(min_degree), int(max_degree) + 1) if n >= d + spare]
    if not fits:
        raise InputError(f"{n} point(s) cannot fix a polynomial of degree {min_degree}: add sizes")
    tests, degree, rising = [], fits[0].degree, True
    for lo, hi in zip(fits, fits[1:]):
        if hi.dof < 1:
            break
        dchi = max(lo.chi2 - hi.chi2, 0.0)
        F = dchi / (hi.chi2 / hi.dof) if hi.chi2 > 0 else float("inf")
        kind = "chi2" if hi.weighted else "F"
        pv = stats.chi2.sf(dchi, 1) if kind == "chi2" else stats.f.sf(F, 1, hi.dof)
        t = NestedTest(lo.degree, hi.degree, float(dchi), float(F), int(hi.dof), float(pv), kind)
        tests.append(t)
        if rising and t.p_value < level:
            degree = hi.degree
        else:
            rising = False
    aic_degree = min(fits, key=lambda f: f.aic).degree
    return OrderChoice(tuple(fits), tuple(tests), degree, aic_degree, float(level), int(max_degree))


# --------------------------------------------------------------------------- one limit for several BCs

#: Fewest samples two BCs must share at a size for the covariance of their means to be used.
MIN_SHARED_SAMPLES = 10


def mean_covariance(df: pd.DataFrame, quantity: str, table: pd.DataFrame, *, size: str = "size", by: str = "bc",
                    sample: str = "sample", min_shared: int = MIN_SHARED_SAMPLES) -> np.ndarray:
    """Covariance of the per-(BC, size) means in the rows of ``table`` (a :func:`size_table`).

    Diagonal: sem². Off the diagonal: two BCs' means at the same size are correlated when they share
    samples (the campaign seed rule makes sample sNNNN of a geometry the same packing under walls and
    pressure): ``cov(ȳ_a, ȳ_b) = n_ab·c_ab/(n_a·n_b)``, c_ab the covariance over the n_ab shared samples
    (at least ``min_shared``: a covariance of a few samples is noise, and a generalised fit weighted by
    it can move a limit far from its own data). A sample is the pair (``geometry``, ``sample``) when the table has a ``geometry`` column, so
    that a periodic cell never pairs with a hexagon. Without a ``sample`` column the means are independent.
    """
    t = table.reset_index(drop=True)
    V = np.diag(t["sem"].to_numpy(float) ** 2)
    if sample not in df.columns:
        return V
    keys = [sample] + (["geometry"] if "geometry" in df.columns else [])
    for s_val, rows in t.groupby(size).groups.items():
        rows = list(rows)
        for a in range(len(rows)):
            for b in range(a + 1, len(rows)):
                ra, rb = t.loc[rows[a]], t.loc[rows[b]]
                da = df[(df[by] == ra[by]) & (df[size] == s_val)].set_index(keys)[quantity]
                db = df[(df[by] == rb[by]) & (df[size] == s_val)].set_index(keys)[quantity]
                shared = da.index.intersection(db.index)
                if len(shared) < max(int(min_shared), 3):
                    continue
                c = float(np.cov(da.loc[shared].to_numpy(float), db.loc[shared].to_numpy(float))[0, 1])
                V[rows[a], rows[b]] = V[rows[b], rows[a]] = len(shared) * c / (len(da) * len(db))
    return V


@dataclass(frozen=True)
class JointFit:
    """One n → ∞ limit shared by several BCs, each with its own corrections in 1/size (:func:`joint_limit_fit`).

    ``value ± err``: the common limit (generalised least squares; ``err_inflated`` = err·√(χ²/dof) when
    that exceeds 1). ``chi2``/``dof``/``p_value``: the goodness of fit of one limit. ``separate``: BC →
    (limit, error) of the same model with one limit per BC, ``separate_chi2``/``separate_dof`` its fit;
    ``common_chi2`` = χ² − separate χ², χ²(``common_dof`` = BCs − 1)-distributed if the limits agree, with
    ``common_p``. ``differences``: "a − b" → (value, error) of the separate limits (their covariance
    included). ``degrees``: BC → order of its corrections; ``corrections``: BC → their coefficients;
    ``correlated``: whether the means' covariance had off-diagonal terms.
    """

    value: float
    err: float
    err_inflated: float
    chi2: float
    dof: int
    p_value: float
    degrees: dict
    corrections: dict
    separate: dict
    separate_chi2: float
    separate_dof: int
    common_chi2: float
    common_dof: int
    common_p: float
    differences: dict
    n_points: int
    correlated: bool

    def one_limit(self, level: float = 0.01) -> bool:
        """Whether one limit fits every BC: the fit's and the common-limit test's p-values both ≥ ``level``."""
        return bool(self.p_value >= level and self.common_p >= level)

    def as_dict(self) -> dict:
        return {"value": self.value, "err": self.err, "err_inflated": self.err_inflated, "chi2": self.chi2,
                "dof": self.dof, "p_value": self.p_value, "degrees": dict(self.degrees),
                "corrections": {k: list(v) for k, v in self.corrections.items()},
                "separate": {k: list(v) for k, v in self.separate.items()}, "separate_chi2": self.separate_chi2,
                "separate_dof": self.separate_dof, "common_chi2": self.common_chi2, "common_dof": self.common_dof,
                "common_p": self.common_p, "differences": {k: list(v) for k, v in self.differences.items()},
                "n_points": self.n_points, "correlated": self.correlated}


def _gls(X, y, V):
    """Generalised least squares: coefficients, their covariance, χ² of the residuals."""
    L = np.linalg.cholesky(V)
    Xw, yw = np.linalg.solve(L, X), np.linalg.solve(L, y)
    coef, *_ = np.linalg.lstsq(Xw, yw, rcond=None)
    cov = np.linalg.inv(Xw.T @ Xw)
    return coef, cov, float(np.sum((yw - Xw @ coef) ** 2))


def joint_limit_fit(table: pd.DataFrame, degrees: dict, cov: np.ndarray | None = None, *, by: str = "bc") -> JointFit:
    """Fit ``y_bc(x) = y∞ + Σ_{k=1..d_bc} b_{bc,k}·x^k`` to the means of several BCs at once.

    Parameters
    ----------
    table : rows (BC ``by``, ``x`` = 1/size, ``mean``, ``sem``) of the sizes each BC's limit uses.
    degrees : BC → order of its corrections (0: a plateau); BCs of the table not named are left out.
    cov : covariance of the rows' means (:func:`mean_covariance`); None: independent, sem².

    The same model with one limit per BC is fitted too: the χ² it saves, for BCs − 1 dof, tests the
    common limit, and its limits' differences (with their covariance) say by how much the BCs differ.
    """
    t = table.reset_index(drop=True)
    keep = t[by].isin(list(degrees)).to_numpy()
    t = t[keep].reset_index(drop=True)
    V = np.diag(t["sem"].to_numpy(float) ** 2) if cov is None else np.asarray(cov, dtype=np.float64)[np.ix_(keep, keep)]
    if not (np.all(np.isfinite(np.diag(V))) and np.all(np.diag(V) > 0)):
        raise InputError("joint_limit_fit needs a positive finite error on every mean (sizes with ≥ 2 samples)")
    bcs = [bc for bc in degrees if (t[by] == bc).any()]
    if len(bcs) < 2:
        raise InputError(f"joint_limit_fit needs at least two BCs with data, got {bcs}")
    x, y = t["x"].to_numpy(float), t["mean"].to_numpy(float)
    n_corr = sum(int(degrees[bc]) for bc in bcs)
    if len(t) < n_corr + len(bcs):
        raise InputError(f"{len(t)} means cannot fix {len(bcs)} limits and {n_corr} corrections: add sizes or "
                         "lower the orders")
    corr_cols, labels = [], []
    for bc in bcs:
        on = (t[by] == bc).to_numpy(float)
        for k in range(1, int(degrees[bc]) + 1):
            corr_cols.append(on * x ** k)
            labels.append(bc)
    C = np.column_stack(corr_cols) if corr_cols else np.zeros((len(t), 0))
    ind = np.column_stack([(t[by] == bc).to_numpy(float) for bc in bcs])
    coef, cv, chi2 = _gls(np.column_stack([np.ones(len(t)), C]), y, V)
    coef_s, cv_s, chi2_s = _gls(np.column_stack([ind, C]), y, V)
    dof, dof_s = len(t) - 1 - C.shape[1], len(t) - len(bcs) - C.shape[1]
    from scipy import stats
    corrections = {bc: tuple(float(c) for c, lab in zip(coef[1:], labels) if lab == bc) for bc in bcs}
    separate = {bc: (float(coef_s[i]), float(np.sqrt(cv_s[i, i]))) for i, bc in enumerate(bcs)}
    diffs = {}
    for i in range(len(bcs)):
        for j in range(i + 1, len(bcs)):
            d = coef_s[i] - coef_s[j]
            diffs[f"{bcs[i]} − {bcs[j]}"] = (float(d), float(np.sqrt(cv_s[i, i] + cv_s[j, j] - 2 * cv_s[i, j])))
    err = float(np.sqrt(cv[0, 0]))
    common = max(chi2 - chi2_s, 0.0)
    return JointFit(float(coef[0]), err, err * float(np.sqrt(max(1.0, chi2 / dof))) if dof > 0 else err, chi2, int(dof),
                    float(stats.chi2.sf(chi2, dof)) if dof > 0 else float("nan"), {bc: int(degrees[bc]) for bc in bcs},
                    corrections, separate, chi2_s, int(dof_s), float(common), len(bcs) - 1,
                    float(stats.chi2.sf(common, len(bcs) - 1)), diffs, int(len(t)), bool(np.any(V - np.diag(np.diag(V)))))


def hexagon_inradius(p, spacing: float = 1.0) -> np.ndarray:
    """Distance from the centre of a hexagon of p discs per edge to the line through its perimeter centres."""
    return (np.asarray(p, dtype=np.float64) - 1.0) * spacing * np.sqrt(3.0) / 2.0
