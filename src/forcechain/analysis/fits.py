"""Small, explicit statistics used by every analysis: weighted fits, plateaus, comparisons.

Conventions
-----------
* Every uncertainty is one standard error (1σ).
* Weighted fits use weights ``1/yerr²``. When the reduced χ² of a fit exceeds 1
  the parameter covariance is multiplied by it (the Birge ratio, as in the
  Particle Data Group's averages): scatter beyond the error bars widens the
  result instead of being ignored. Without ``yerr`` the covariance comes from
  the residuals.
* ``z`` (distance in standard errors) is ``(ours − paper)/√(σ_ours² + σ_paper²)``;
  a paper value given without uncertainty counts as exact.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.optimize as so

from ..errors import InputError


def _arr(name, v):
    try:
        a = np.asarray(v, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise InputError(f"{name} is not numeric") from None
    return a


def _check_xy(x, y, yerr, minimum):
    x, y = _arr("x", x), _arr("y", y)
    if x.shape != y.shape:
        raise InputError(f"x and y have different lengths ({x.size} and {y.size}): give one y per x")
    if yerr is not None:
        yerr = _arr("yerr", yerr)
        if yerr.shape != y.shape:
            raise InputError(f"yerr has {yerr.size} values for {y.size} points: give one error per point")
        if not np.all(np.isfinite(yerr)) or np.any(yerr <= 0):
            yerr = None  # an unusable error bar (0, NaN): fall back to the scatter
    ok = np.isfinite(x) & np.isfinite(y)
    if yerr is not None:
        x, y, yerr = x[ok], y[ok], yerr[ok]
    else:
        x, y = x[ok], y[ok]
    if x.size < minimum:
        raise InputError(f"a fit needs at least {minimum} finite points, got {x.size}: add sizes or samples")
    return x, y, yerr


@dataclass(frozen=True)
class LinearFit:
    """``y = intercept + slope·x`` with its covariance.

    ``chi2``/``dof`` are those of the weighted fit (NaN without yerr);
    ``birge`` is the factor applied to the covariance (≥ 1).
    """

    intercept: float
    slope: float
    cov: np.ndarray
    chi2: float
    dof: int
    birge: float
    n_points: int

    @property
    def intercept_err(self) -> float:
        return float(np.sqrt(self.cov[0, 0]))

    @property
    def slope_err(self) -> float:
        return float(np.sqrt(self.cov[1, 1]))

    def __call__(self, x):
        return self.intercept + self.slope * np.asarray(x, dtype=np.float64)

    def as_dict(self) -> dict:
        return {"intercept": self.intercept, "intercept_err": self.intercept_err, "slope": self.slope,
                "slope_err": self.slope_err, "chi2": self.chi2, "dof": self.dof, "birge": self.birge,
                "n_points": self.n_points}


def weighted_linear_fit(x, y, yerr=None) -> LinearFit:
    """Weighted least-squares line through (x, y ± yerr), covariance inflated by χ²/dof when > 1.

    With two points and error bars the fit is exact (dof = 0) and the
    covariance is the propagated one.
    """
    x, y, yerr = _check_xy(x, y, yerr, 2)
    A = np.column_stack([np.ones_like(x), x])
    if yerr is not None:
        w = 1.0 / yerr
        Aw = A * w[:, None]
        coef, *_ = np.linalg.lstsq(Aw, y * w, rcond=None)
        cov = np.linalg.inv(Aw.T @ Aw)
        dof = x.size - 2
        chi2 = float(np.sum(((y - A @ coef) * w) ** 2))
        birge = max(1.0, chi2 / dof) if dof > 0 else 1.0
        cov = cov * birge
    else:
        if x.size < 3:
            raise InputError("a line through 2 points without error bars has no uncertainty: give yerr or a third point")
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        dof = x.size - 2
        s2 = float(np.sum((y - A @ coef) ** 2)) / dof
        cov = s2 * np.linalg.inv(A.T @ A)
        chi2, birge = float("nan"), 1.0
    return LinearFit(float(coef[0]), float(coef[1]), cov, chi2, int(dof), float(birge), int(x.size))


def weighted_polynomial_intercept(x, y, yerr, degree: int = 2) -> Mean:
    """Intercept (value at x = 0) of a weighted polynomial fit of ``degree``, as a :class:`Mean`.

    A check on a linear extrapolation in 1/L: a significant curvature (the
    quadratic term of a boundary layer that is not thin compared with the
    sample) shows as a different intercept. Covariance inflated by χ²/dof > 1.
    """
    from .finite_size import polynomial_fit  # the one weighted polynomial fit (without errors: ≥ degree + 2 points)
    p = polynomial_fit(x, y, yerr, degree)
    return Mean(float(p.coef[0]), float(np.sqrt(p.cov[0, 0])), p.chi2, p.dof, p.birge, p.n_points)


@dataclass(frozen=True)
class Mean:
    """A (weighted) mean with its standard error, χ² of consistency and the Birge factor applied."""

    value: float
    err: float
    chi2: float
    dof: int
    birge: float
    n_points: int

    def as_dict(self) -> dict:
        return {"value": self.value, "err": self.err, "chi2": self.chi2, "dof": self.dof,
                "birge": self.birge, "n_points": self.n_points}


def weighted_mean(y, yerr) -> Mean:
    """Inverse-variance weighted mean of ``y ± yerr``; error inflated by √(χ²/dof) when > 1.

    Used for the periodic plateau of a finite-size law (no 1/L term expected)
    and to combine the limits of several boundary conditions.
    """
    y = _arr("y", y)
    e = _arr("yerr", yerr)
    if y.shape != e.shape or y.size == 0:
        raise InputError(f"weighted_mean needs one error per value and at least one value (got {y.size}, {e.size})")
    ok = np.isfinite(y) & np.isfinite(e) & (e > 0)
    if not ok.any():
        raise InputError("weighted_mean: no value has a positive finite error")
    y, e = y[ok], e[ok]
    w = 1.0 / e ** 2
    m = float(np.sum(w * y) / np.sum(w))
    err = float(np.sqrt(1.0 / np.sum(w)))
    dof = y.size - 1
    chi2 = float(np.sum(w * (y - m) ** 2))
    birge = max(1.0, chi2 / dof) if dof > 0 else 1.0
    return Mean(m, err * np.sqrt(birge), chi2, int(dof), float(birge), int(y.size))


def sample_stats(values) -> dict:
    """Mean, sample-to-sample standard deviation (ddof=1), standard error and count of ``values``."""
    v = _arr("values", values)
    v = v[np.isfinite(v)]
    n = v.size
    if n == 0:
        return {"mean": float("nan"), "std": float("nan"), "sem": float("nan"), "count": 0}
    std = float(np.std(v, ddof=1)) if n > 1 else float("nan")
    return {"mean": float(v.mean()), "std": std, "sem": std / np.sqrt(n) if n > 1 else float("nan"), "count": int(n)}


def z_score(ours: float, ours_err: float, paper: float, paper_err: float | None = None) -> float:
    """Distance in combined standard errors, ``(ours − paper)/√(σ_ours² + σ_paper²)``."""
    s2 = (ours_err or 0.0) ** 2 + (paper_err or 0.0) ** 2
    if not np.isfinite(s2) or s2 <= 0:
        return float("nan")
    return float((ours - paper) / np.sqrt(s2))


@dataclass(frozen=True)
class ExponentialFit:
    """``y = offset + amplitude·exp(−x/length)`` (offset 0 when not fitted), with covariance.

    Parameter order of ``params``/``cov``: (amplitude, length[, offset]).
    """

    amplitude: float
    length: float
    offset: float
    params: np.ndarray
    cov: np.ndarray
    chi2: float
    dof: int
    birge: float
    n_points: int

    @property
    def length_err(self) -> float:
        return float(np.sqrt(self.cov[1, 1]))

    @property
    def offset_err(self) -> float:
        return float(np.sqrt(self.cov[2, 2])) if self.cov.shape[0] > 2 else 0.0

    def __call__(self, x):
        return self.offset + self.amplitude * np.exp(-np.asarray(x, dtype=np.float64) / self.length)

    def as_dict(self) -> dict:
        return {"amplitude": self.amplitude, "length": self.length, "length_err": self.length_err,
                "offset": self.offset, "offset_err": self.offset_err, "chi2": self.chi2, "dof": self.dof,
                "birge": self.birge, "n_points": self.n_points}


def _offset_start(x, y, yerr, length_guess):
    """Start of ``c + A e^{−x/l}``: for each l of a log grid from the smallest step of x to 10× its span (or the
    given guess alone), (A, c) by weighted linear least squares; the l of least χ². A profile much wider than its
    decay length, with few, noisy points at its far end (a large hexagon's wall profile: a depth of ~5 a over
    260 a), leads a start from span/3 and the last point to a negative length."""
    w = 1.0 / np.asarray(yerr, dtype=float) if yerr is not None else np.ones_like(y)
    span = float(np.ptp(x)) or 1.0
    steps = np.diff(np.unique(x))
    lo = float(steps.min()) if steps.size else span / 10
    grid = np.array([length_guess]) if length_guess else np.geomspace(lo, 10 * span, 64)
    best = None
    for length in grid:
        basis = np.column_stack([np.exp(-x / length), np.ones_like(x)])
        coef, *_ = np.linalg.lstsq(basis * w[:, None], y * w, rcond=None)
        chi2 = float(np.sum(((basis @ coef - y) * w) ** 2))
        if best is None or chi2 < best[0]:
            best = (chi2, float(coef[0]) or 1.0, float(length), float(coef[1]))
    return best[1], best[2], best[3]


def exponential_fit(x, y, yerr=None, *, offset: bool = False, length_guess: float | None = None) -> ExponentialFit:
    """Weighted nonlinear least squares of ``y = [c +] A·exp(−x/l)`` (scipy ``curve_fit``).

    Covariance inflated by χ²/dof when > 1 (as :func:`weighted_linear_fit`).
    Raises :class:`~forcechain.errors.InputError` when the fit does not converge
    or the data do not decay (no positive length).
    """
    x, y, yerr = _check_xy(x, y, yerr, 3 + int(offset))
    if offset:
        a0, l0, c0 = _offset_start(x, y, yerr, length_guess)
        f = lambda t, A, L, C: C + A * np.exp(-t / L)  # noqa: E731
        p0 = (a0, l0, c0)
    else:
        l0 = length_guess if length_guess else (float(np.ptp(x)) or 1.0) / 3
        pos = y > 0
        if pos.sum() >= 2:
            lf = np.polyfit(x[pos], np.log(y[pos]), 1)
            l0 = -1.0 / lf[0] if lf[0] < 0 else l0
            a0 = float(np.exp(lf[1]))
        else:
            a0 = float(y.max()) or 1.0
        f = lambda t, A, L: A * np.exp(-t / L)  # noqa: E731
        p0 = (a0, l0)
    try:
        with np.errstate(over="ignore", invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", so.OptimizeWarning)
            popt, pcov = so.curve_fit(f, x, y, p0=p0, sigma=yerr, absolute_sigma=yerr is not None, maxfev=20000)
    except (RuntimeError, ValueError) as exc:
        raise InputError(f"exponential fit did not converge ({exc}): the profile may not decay") from None
    if not np.all(np.isfinite(pcov)) or popt[1] <= 0:
        raise InputError(f"exponential fit gave no positive decay length (length = {popt[1]:g}): the profile does not decay")
    res = y - f(x, *popt)
    dof = x.size - len(popt)
    if yerr is not None:
        chi2 = float(np.sum((res / yerr) ** 2))
        birge = max(1.0, chi2 / dof) if dof > 0 else 1.0
        pcov = pcov * birge
    else:
        chi2, birge = float("nan"), 1.0
    return ExponentialFit(float(popt[0]), float(popt[1]), float(popt[2]) if offset else 0.0, popt, pcov,
                          chi2, int(dof), float(birge), int(x.size))
