"""Contact-force densities p(f), boundary layers and the tail fit (the paper's figs. 3 and 7).

Normalisation: p(f) is the density of the forces handed in (normally the
*active* contacts, f > 0, so that p(f → 0) is finite as in fig. 3; the δ-peak
of the ~60 % closed-but-unloaded and open contacts is left out), in units of
``unit`` (``a·P`` for fig. 3, ``a(σ11+σ22)/2`` for fig. 7):
``∫ p(f) df = 1`` over the forces counted, unless ``norm`` says otherwise
(``norm = number of contacts of a direction`` gives fig. 7's per-direction
densities whose integral is that direction's active fraction).

Errors of a histogram bin are Poisson: ``σ_p = √count / (norm · width)``.

The tail ``C f^β e^{−γf}`` (f ≥ 2 aP, fig. 3) is a binned Poisson
maximum-likelihood fit (:func:`fit_tail`, β free or held fixed). Forces repeat
along straight chains, so the counts are over-dispersed and the likelihood
errors too small: :func:`bootstrap_tail` resamples whole samples instead.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError, SolverError
from ..mechanics import DIRECTIONS
from ..published import paper_tail  # noqa: F401 - the paper's fig. 3 curve, re-exported

# --------------------------------------------------------------------------- geometry

def contact_midpoints(x, contact_i, contact_dir, spacing: float = 1.0) -> np.ndarray:
    """(N, 2) midpoints ``x_i + (a/2) n_l`` of the contacts (correct for wrapping bonds too)."""
    x = np.asarray(x, dtype=np.float64)
    d = np.asarray(contact_dir).astype(np.int64)
    if np.any((d < 1) | (d > 3)):
        raise InputError("contact_dir must hold directions 1, 2 or 3")
    return x[np.asarray(contact_i)] + 0.5 * spacing * DIRECTIONS[d - 1]


def distance_from_boundary(points, boundary_points, *, method: str = "hull") -> np.ndarray:
    """Distance of each point from the boundary of a sample (units of the coordinates, a).

    ``method="hull"`` (default): distance to the boundary of the convex hull of
    ``boundary_points`` (the perimeter disc centres) — for the hexagons and
    rectangles of this model that is the distance to the polygon through the
    outer ring, so the contacts of one lattice row parallel to an edge share one
    distance (k·√3/4 for the k-th row of bond midpoints). ``"nearest"``: distance
    to the nearest boundary point. Points outside the hull get 0. An empty
    ``boundary_points`` (a periodic cell) gives +inf everywhere.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(boundary_points, dtype=np.float64).reshape(-1, 2)
    if b.shape[0] == 0:
        return np.full(p.shape[0], np.inf)
    if method == "nearest":
        d, _ = cKDTree(b).query(p)
        return d
    if method != "hull":
        raise InputError(f"method {method!r} is unknown: use 'hull' or 'nearest'")
    from scipy.spatial import ConvexHull
    eq = ConvexHull(b).equations  # rows (nx, ny, c): nx·x + ny·y + c ≤ 0 inside, (nx, ny) unit
    d = -(p @ eq[:, :2].T + eq[:, 2][None, :]).max(axis=1)
    return np.maximum(d, 0.0)


# --------------------------------------------------------------------------- density

@dataclass(frozen=True)
class ForceDensity:
    """Histogram estimate of p(f): bin centres, edges, density, Poisson error, counts.

    ``norm`` is the count the density is normalised by (``∫ p = counted/norm``).
    """

    centers: np.ndarray
    edges: np.ndarray
    density: np.ndarray
    err: np.ndarray
    counts: np.ndarray
    norm: float
    unit: float

    @property
    def log10(self) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return np.log10(self.density)

    @property
    def log10_err(self) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.err / (self.density * np.log(10.0))

    @property
    def mean(self) -> float:
        """Mean of f/unit estimated from the histogram (diagnostic)."""
        return float(np.sum(self.centers * self.counts) / max(self.counts.sum(), 1))


def force_density(forces, *, unit: float = 1.0, bins=60, range=None, norm: float | None = None) -> ForceDensity:
    """p(f/unit) from a set of forces (histogram, Poisson errors).

    Parameters
    ----------
    forces : (M,) forces (units of σ·a); pass the active ones for fig. 3.
    unit : the force unit (``a·P``; ``a(σ11+σ22)/2``).
    bins, range : as :func:`numpy.histogram`, on f/unit.
    norm : normalising count (default: the number of forces given).
    """
    f = np.asarray(forces, dtype=np.float64).ravel()
    if not (np.isfinite(unit) and unit > 0):
        raise InputError(f"unit = {unit!r} must be a positive force (e.g. a·P)")
    if f.size == 0:
        raise InputError("no forces to histogram: the selection (active contacts outside the boundary layer) is empty")
    f = f / unit
    counts, edges = np.histogram(f, bins=bins, range=range)
    n = float(f.size if norm is None else norm)
    if n <= 0:
        raise InputError(f"norm = {norm!r} must be positive")
    return _density_from_counts(counts, edges, n, unit)


def density_from_counts(counts, edges, n: float, unit: float = 1.0) -> ForceDensity:
    """The :class:`ForceDensity` of histogram ``counts`` on ``edges`` (in units of ``unit``) normalised by ``n``
    forces (those outside the bins included), as :func:`force_density` gives for the forces binned."""
    if not n > 0:
        raise InputError(f"n = {n!r} forces: a density needs at least one")
    return _density_from_counts(np.asarray(counts), np.asarray(edges, dtype=np.float64), float(n), float(unit))


def _density_from_counts(counts, edges, n: float, unit: float) -> ForceDensity:
    """The :class:`ForceDensity` of histogram ``counts`` on ``edges`` normalised by ``n`` forces."""
    width = np.diff(edges)
    return ForceDensity(0.5 * (edges[1:] + edges[:-1]), edges, counts / (n * width), np.sqrt(counts) / (n * width),
                        counts, float(n), float(unit))


# --------------------------------------------------------------------------- tail

#: Gauss–Legendre nodes and weights on [−1, 1]: the model is integrated over each bin with them.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


def _correlation(cov: np.ndarray) -> np.ndarray:
    """Correlation matrix of ``cov``; NaN in the row and column of a fixed (zero-variance) parameter."""
    s = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        r = cov / np.outer(s, s)
    r[~np.isfinite(r)] = np.nan
    return r


def _none_if_nan(a):
    """A JSON-friendly copy: NaN → None (floats and nested lists)."""
    if isinstance(a, (list, tuple)):
        return [_none_if_nan(v) for v in a]
    return None if a is None or not np.isfinite(a) else float(a)


@dataclass(frozen=True)
class TailFit:
    """``p(f) = amplitude · f^exponent · exp(−rate·f)`` for f ≥ fmin, with covariance (:func:`fit_tail`).

    The parameters are θ = (ln C, β, γ) and ``cov`` is their covariance, the one
    every ``*_err`` and :meth:`log10_err_at` use. From :func:`fit_tail` it is
    ``cov_poisson`` (the inverse Fisher information of the Poisson likelihood,
    right for independent forces) times the dispersion χ²/dof when that exceeds
    1 (quasi-Poisson); :meth:`TailBootstrap.fit_with_errors` puts a bootstrap's in
    its place (``error_source`` says which). With the exponent fixed
    (``exponent_fixed``) its row and column are 0.

    ``chi2`` is Pearson's ``Σ (n − μ)²/μ`` of the fit over the ``n_bins`` bins
    expected to hold at least ``min_count`` forces, ``dof = n_bins − free
    parameters``; ``paper_chi2`` is the same sum for the paper's curve
    ``0.92 f^1.5 e^{−1.28 f}`` on the same bins. ``n_fit_bins`` bins (centre ≥
    fmin) enter the likelihood, holding ``n_tail`` of the ``n_forces`` forces.
    """

    amplitude: float
    exponent: float
    rate: float
    cov: np.ndarray
    fmin: float
    chi2: float
    dof: int
    n_bins: int
    paper_chi2: float
    cov_poisson: np.ndarray | None = None
    exponent_fixed: bool = False
    n_fit_bins: int = 0
    n_tail: int = 0
    n_forces: float = 0.0
    error_source: str = "Poisson likelihood"

    @property
    def amplitude_err(self) -> float:
        return float(self.amplitude * np.sqrt(self.cov[0, 0]))

    @property
    def exponent_err(self) -> float:
        return float(np.sqrt(self.cov[1, 1]))

    @property
    def rate_err(self) -> float:
        return float(np.sqrt(self.cov[2, 2]))

    @property
    def theta(self) -> np.ndarray:
        """(ln C, β, γ)."""
        return np.array([np.log(self.amplitude), self.exponent, self.rate])

    @property
    def dispersion(self) -> float:
        """χ²/dof: ≈ 1 for independent forces, ≈ m for forces repeated m times (chains); NaN if dof ≤ 0."""
        return float(self.chi2 / self.dof) if self.dof > 0 else float("nan")

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix of (ln C, β, γ) from ``cov`` (NaN for a fixed exponent)."""
        return _correlation(self.cov)

    @property
    def beta_gamma_correlation(self) -> float:
        """corr(β, γ): close to 1 — a steeper power law is traded for a slower exponential."""
        return float(self.correlation[1, 2])

    def __call__(self, f):
        f = np.asarray(f, dtype=np.float64)
        return self.amplitude * f ** self.exponent * np.exp(-self.rate * f)

    def log10_err_at(self, f) -> np.ndarray:
        """1σ band of log10 p(f) of the fit (from the parameter covariance)."""
        f = np.atleast_1d(np.asarray(f, dtype=np.float64))
        J = np.column_stack([np.ones_like(f), np.log(f), -f])
        return np.sqrt(np.einsum("ij,jk,ik->i", J, self.cov, J)) / np.log(10.0)

    def as_dict(self) -> dict:
        return {"amplitude": self.amplitude, "amplitude_err": self.amplitude_err, "exponent": self.exponent,
                "exponent_err": self.exponent_err, "rate": self.rate, "rate_err": self.rate_err,
                "exponent_fixed": self.exponent_fixed, "fmin": self.fmin, "chi2": self.chi2, "dof": self.dof,
                "dispersion": _none_if_nan(self.dispersion), "n_bins": self.n_bins, "n_fit_bins": self.n_fit_bins,
                "n_tail": self.n_tail, "n_forces": self.n_forces, "paper_chi2": self.paper_chi2,
                "beta_gamma_correlation": _none_if_nan(self.beta_gamma_correlation),
                "method": "binned Poisson maximum likelihood", "error_source": self.error_source,
                "cov_lnC_beta_gamma": self.cov.tolist(),
                "cov_poisson_lnC_beta_gamma": None if self.cov_poisson is None else self.cov_poisson.tolist()}


def _bin_nodes(lo, hi):
    """Quadrature nodes F, weights W (both (K, Q)) and ln F of the bins [lo, hi]."""
    half = 0.5 * (hi - lo)
    F = 0.5 * (hi + lo)[:, None] + half[:, None] * _GL_X[None, :]
    return F, half[:, None] * _GL_W[None, :], np.log(F)


def _expected_counts(theta, norm, F, W, LF):
    """Expected counts μ (B, K) = norm·∫_bin C f^β e^{−γf} df and Jacobian (B, K, 3) in (ln C, β, γ)."""
    lnC, b, g = (theta[:, i, None, None] for i in range(3))
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        gq = W * np.exp(lnC + b * LF - g * F)
    n = norm[:, None]
    mu = n * gq.sum(-1)
    J = np.stack([mu, n * (gq * LF).sum(-1), -n * (gq * F).sum(-1)], axis=-1)
    return mu, J


def _poisson_loglike(counts, mu):
    with np.errstate(divide="ignore", invalid="ignore"):
        ll = np.sum(counts * np.log(np.maximum(mu, 1e-300)) - mu, axis=-1)
    return np.where(np.isfinite(ll), ll, -np.inf)


def _tail_ml(counts, norm, lo, hi, theta0, free, *, max_iter=200, tol=1e-10):
    """Binned Poisson ML of (ln C, β, γ) for B count vectors at once (Fisher scoring, step halving).

    counts (B, K), norm (B,), bins [lo, hi] (K,), start theta0 (B, 3), free (3,) bool.
    Returns θ (B, 3), the Fisher information of the free parameters (B, f, f), converged (B,), μ (B, K).
    """
    F, W, LF = _bin_nodes(lo, hi)
    theta = np.array(theta0, dtype=np.float64, copy=True)
    mu, J = _expected_counts(theta, norm, F, W, LF)
    ll = _poisson_loglike(counts, mu)
    done = np.zeros(theta.shape[0], dtype=bool)
    for _ in range(max_iter):
        act = ~done
        with np.errstate(divide="ignore", invalid="ignore"):
            Jf = J[act][..., free]
            inv_mu = 1.0 / np.maximum(mu[act], 1e-300)
            score = np.einsum("bk,bki->bi", counts[act] * inv_mu - 1.0, Jf)
            fisher = np.einsum("bki,bkj,bk->bij", Jf, Jf, inv_mu)
        step = np.zeros((int(act.sum()), 3))
        good = np.all(np.isfinite(fisher), axis=(1, 2)) & np.all(np.isfinite(score), axis=1)
        step[np.ix_(good, free)] = np.einsum("bij,bj->bi", np.linalg.pinv(fisher[good]), score[good])
        t = np.ones(step.shape[0])
        th_a, ll_a = theta[act], ll[act]
        for _ in range(40):  # halve the step of the replicates whose likelihood would drop
            trial = th_a + t[:, None] * step
            mu_t, J_t = _expected_counts(trial, norm[act], F, W, LF)
            ll_t = _poisson_loglike(counts[act], mu_t)
            worse = ll_t < ll_a - 1e-12 * np.abs(ll_a)
            if not worse.any():
                break
            t[worse] *= 0.5
        moved = np.max(np.abs(t[:, None] * step), axis=1)
        ia = np.flatnonzero(act)
        theta[ia], mu[ia], J[ia], ll[ia] = trial, mu_t, J_t, ll_t
        done[ia] = (moved < tol * (1.0 + np.max(np.abs(trial), axis=1))) & good
        if done.all():
            break
    with np.errstate(divide="ignore", invalid="ignore"):
        Jf = J[..., free]
        fisher = np.einsum("bki,bkj,bk->bij", Jf, Jf, 1.0 / np.maximum(mu, 1e-300))
    ok = done & np.all(np.isfinite(theta), axis=1) & np.all(np.isfinite(fisher), axis=(1, 2))
    return theta, fisher, ok, mu


def _tail_start(density: ForceDensity, keep, exponent):
    """Start of the likelihood fit: weighted least squares on ln p = ln C + β ln f − γ f."""
    f = density.centers[keep]
    y = np.log(density.density[keep])
    w = np.sqrt(density.counts[keep].astype(float))
    if exponent is None:
        A = np.column_stack([np.ones_like(f), np.log(f), -f])
        coef, *_ = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)
        return coef
    A = np.column_stack([np.ones_like(f), -f])
    coef, *_ = np.linalg.lstsq(A * w[:, None], (y - exponent * np.log(f)) * w, rcond=None)
    return np.array([coef[0], exponent, coef[1]])


def _check_tail_args(fmin, exponent):
    if not (np.isfinite(fmin) and fmin > 0):
        raise InputError(f"fmin = {fmin!r} must be a positive force in the density's unit "
                         "(the paper's tail is f ≥ 2 aP)")
    if exponent is not None and not np.isfinite(exponent):
        raise InputError(f"exponent = {exponent!r} must be a finite number (β held fixed) or None (β fitted)")


def fit_tail(density: ForceDensity, *, fmin: float = 2.0, min_count: int = 5,
             exponent: float | None = None) -> TailFit:
    """Fit ``C f^β e^{−γf}`` to the tail of ``density`` by binned Poisson maximum likelihood.

    Every bin with centre ≥ ``fmin`` enters (empty ones too): its count n is
    Poisson with mean ``μ = norm · ∫_bin C f^β e^{−γf} df`` (the model
    integrated over the bin, 10-point Gauss–Legendre), and ``Σ n ln μ − μ`` is
    maximised over θ = (ln C, β, γ) by Fisher scoring. Unlike a least-squares
    fit of ln(counts), which weights low bins by their own fluctuation and is
    biased (β by ≈ −0.1 at the paper's 10⁵ tail forces), the estimate is
    unbiased to O(1/n).

    The covariance is the inverse Fisher information, scaled by χ²/dof when
    that exceeds 1. Forces repeated along straight chains make the counts
    over-dispersed, which this scaling only partly captures: use
    :func:`bootstrap_tail` for errors from the sample-to-sample scatter.

    Parameters
    ----------
    density : a :class:`ForceDensity`; f and fmin in its unit (aP for fig. 3).
    fmin : start of the tail.
    min_count : at least 4 bins of the tail must hold this many forces; χ² and
        the dispersion are summed over the bins expected to hold as many.
    exponent : None to fit β; a number to hold β there and fit C and γ only
        (C, β and γ are nearly degenerate, corr(β, γ) ≈ 0.98, so fixing β
        pins γ far better).
    """
    _check_tail_args(fmin, exponent)
    c = density.centers
    sel = c >= fmin
    keep = sel & (density.counts >= min_count)
    if keep.sum() < 4:
        raise InputError(f"the tail f ≥ {fmin:g} has only {int(keep.sum())} bins with ≥ {min_count} counts: "
                         "need more forces (larger samples or more of them) or wider bins")
    lo, hi = density.edges[:-1][sel], density.edges[1:][sel]
    if lo[0] <= 0:
        raise InputError(f"the first tail bin [{lo[0]:g}, {hi[0]:g}] reaches f ≤ 0: "
                         f"raise fmin = {fmin:g} or narrow the bins")
    free = np.array([True, exponent is None, True])
    counts = density.counts[sel].astype(np.float64)
    theta, fisher, ok, mu = _tail_ml(counts[None], np.array([float(density.norm)]), lo, hi,
                                     _tail_start(density, keep, exponent)[None], free)
    if not ok[0]:
        raise SolverError(f"the likelihood fit of the tail f ≥ {fmin:g} did not converge (θ = {theta[0]}): "
                          "check the histogram (forces in the density's unit, enough tail bins)")
    theta, mu = theta[0], mu[0]
    cov_p = np.zeros((3, 3))
    cov_p[np.ix_(free, free)] = np.linalg.inv(fisher[0])
    chi_bins = mu >= min_count
    n_bins = int(chi_bins.sum())
    dof = n_bins - int(free.sum())
    n, m = counts[chi_bins], mu[chi_bins]
    chi2 = float(np.sum((n - m) ** 2 / m))
    F, W, _ = _bin_nodes(lo[chi_bins], hi[chi_bins])
    mp = density.norm * np.sum(W * paper_tail(F), axis=1)
    paper_chi2 = float(np.sum((n - mp) ** 2 / mp))
    scale = chi2 / dof if dof > 0 and chi2 > dof else 1.0
    source = "Poisson likelihood" if scale == 1.0 else f"Poisson likelihood scaled by χ²/dof = {scale:.2f}"
    return TailFit(float(np.exp(theta[0])), float(theta[1]), float(theta[2]), cov_p * scale, float(fmin), chi2, dof,
                   n_bins, paper_chi2, cov_poisson=cov_p, exponent_fixed=exponent is not None,
                   n_fit_bins=int(sel.sum()), n_tail=int(counts.sum()), n_forces=float(density.norm),
                   error_source=source)


@dataclass(frozen=True)
class TailBootstrap:
    """Errors of a tail fit from a bootstrap over samples (:func:`bootstrap_tail`).

    ``fit`` is the fit of all samples pooled (its own ``cov``); ``replicates``
    (n_boot − n_failed, 3) holds (C, β, γ) refitted to each resampled set and
    ``cov`` their covariance in (ln C, β, γ), the one the ``*_err`` use.
    ``strata`` gives the number of samples of each stratum (resampled apart).
    """

    fit: TailFit
    replicates: np.ndarray
    cov: np.ndarray
    n_samples: int
    n_boot: int
    n_failed: int
    seed: int | None
    strata: dict

    @property
    def amplitude_err(self) -> float:
        return self.fit_with_errors().amplitude_err

    @property
    def exponent_err(self) -> float:
        return self.fit_with_errors().exponent_err

    @property
    def rate_err(self) -> float:
        return self.fit_with_errors().rate_err

    @property
    def correlation(self) -> np.ndarray:
        """Correlation of (ln C, β, γ) over the replicates (NaN for a fixed exponent)."""
        return self.fit_with_errors().correlation

    @property
    def beta_gamma_correlation(self) -> float:
        return self.fit_with_errors().beta_gamma_correlation

    @property
    def poisson_ratio(self) -> np.ndarray:
        """Bootstrap / Poisson error of (ln C, β, γ): ≈ 1 for independent forces, ≈ √m for m repeats."""
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.sqrt(np.diag(self.cov) / np.diag(self.fit.cov_poisson))
        return np.where(np.isfinite(r), r, np.nan)

    def fit_with_errors(self) -> TailFit:
        """The pooled fit with the bootstrap covariance in place of its own."""
        n_ok = self.n_boot - self.n_failed
        source = f"bootstrap over {self.n_samples} samples ({n_ok} replicates)"
        return replace(self.fit, cov=self.cov, error_source=source)

    def as_dict(self) -> dict:
        return {"amplitude_err": self.amplitude_err, "exponent_err": _none_if_nan(self.exponent_err),
                "rate_err": self.rate_err, "beta_gamma_correlation": _none_if_nan(self.beta_gamma_correlation),
                "poisson_ratio_lnC_beta_gamma": _none_if_nan(self.poisson_ratio.tolist()),
                "cov_lnC_beta_gamma": self.cov.tolist(), "n_samples": self.n_samples, "n_boot": self.n_boot,
                "n_failed": self.n_failed, "seed": self.seed, "strata": dict(self.strata)}


def bootstrap_tail(forces_per_sample, *, unit: float = 1.0, bins=60, range=None, fmin: float = 2.0,
                   min_count: int = 5, exponent: float | None = None, n_boot: int = 200, seed=None,
                   strata=None) -> TailBootstrap:
    """Tail fit of the pooled samples with errors from a bootstrap over samples.

    Forces along a straight chain repeat one value, so histogram counts are
    over-dispersed (variance ≈ 4× Poisson in the paper-scale cells) and the
    likelihood errors are too small. Samples are independent: each is
    histogrammed once, then ``n_boot`` times as many samples are drawn with
    replacement (within each stratum when ``strata`` is given), their
    histograms summed and the tail refitted (:func:`fit_tail`'s likelihood,
    all replicates at once). The spread of the refits is the error.

    Parameters
    ----------
    forces_per_sample : sequence of (M_s,) force arrays, one per sample.
    unit, bins, range : as :func:`force_density` (on the pooled forces).
    fmin, min_count, exponent : as :func:`fit_tail`.
    n_boot : number of bootstrap replicates (≥ 2; 200 gives errors to ≈ 5 %).
    seed : seed of :func:`numpy.random.default_rng`.
    strata : optional label per sample (e.g. its boundary condition): samples are
        resampled within their stratum, so each keeps its weight; ≥ 2 samples each.
    """
    _check_tail_args(fmin, exponent)
    if not (np.isfinite(unit) and unit > 0):
        raise InputError(f"unit = {unit!r} must be a positive force (e.g. a·P)")
    samples = [np.asarray(f, dtype=np.float64).ravel() / unit for f in forces_per_sample]
    S = len(samples)
    if S < 2:
        raise InputError(f"forces_per_sample holds {S} sample(s): the bootstrap resamples whole samples "
                         "and needs at least 2 (better ≥ 4); use fit_tail's own errors instead")
    allf = np.concatenate(samples)
    if allf.size == 0:
        raise InputError("no forces to histogram: every sample is empty")
    edges = np.histogram_bin_edges(allf, bins=bins, range=range)
    H = np.stack([np.histogram(f, bins=edges)[0] for f in samples]).astype(np.float64)  # (S, K)
    N = np.array([f.size for f in samples], dtype=np.float64)
    return bootstrap_tail_counts(H, N, edges, unit=unit, fmin=fmin, min_count=min_count, exponent=exponent,
                                 n_boot=n_boot, seed=seed, strata=strata)


def bootstrap_tail_counts(counts, n_forces, edges, *, unit: float = 1.0, fmin: float = 2.0, min_count: int = 5,
                          exponent: float | None = None, n_boot: int = 200, seed=None, strata=None) -> TailBootstrap:
    """:func:`bootstrap_tail` from per-sample histograms: ``counts`` (S, K) on ``edges`` (K + 1, in the
    density's unit), ``n_forces`` (S,) the forces of each sample (the normalisation, those outside the bins
    included). Lets an ensemble be binned once, sample by sample, without holding its forces."""
    _check_tail_args(fmin, exponent)
    H = np.asarray(counts, dtype=np.float64)
    N = np.asarray(n_forces, dtype=np.float64).ravel()
    edges = np.asarray(edges, dtype=np.float64)
    if H.ndim != 2 or H.shape[0] != N.size or H.shape[1] != edges.size - 1:
        raise InputError(f"counts {H.shape}, n_forces ({N.size},) and edges ({edges.size},) do not match: "
                         "give one histogram row and one force count per sample, and K + 1 edges for K bins")
    S = H.shape[0]
    if S < 2:
        raise InputError(f"counts hold {S} sample(s): the bootstrap resamples whole samples "
                         "and needs at least 2 (better ≥ 4); use fit_tail's own errors instead")
    if int(n_boot) != n_boot or n_boot < 2:
        raise InputError(f"n_boot = {n_boot!r} must be an integer ≥ 2 (200 gives errors to about 5 %)")
    strata = ["all"] * S if strata is None else [str(v) for v in strata]
    if len(strata) != S:
        raise InputError(f"strata has {len(strata)} labels for {S} samples: give one label per sample")
    names, labels = np.unique(np.asarray(strata), return_inverse=True)
    names = [str(v) for v in names]
    sizes = np.bincount(labels, minlength=len(names))
    if sizes.min() < 2:
        raise InputError(f"stratum {names[int(np.argmin(sizes))]!r} has {int(sizes.min())} sample: the bootstrap "
                         "cannot resample it; give it more samples or merge it with another stratum")
    pooled = _density_from_counts(H.sum(axis=0).astype(np.int64), edges, float(N.sum()), unit)
    fit = fit_tail(pooled, fmin=fmin, min_count=min_count, exponent=exponent)
    # resampling multiplicities (n_boot, S), drawn stratum by stratum
    rng = np.random.default_rng(seed)
    mult = np.zeros((int(n_boot), S))
    rows = np.arange(int(n_boot))[:, None]
    for k in np.arange(len(names)):
        idx = np.flatnonzero(labels == k)
        np.add.at(mult, (rows, idx[rng.integers(0, idx.size, size=(int(n_boot), idx.size))]), 1.0)
    sel = pooled.centers >= fmin
    free = np.array([True, exponent is None, True])
    theta, _, ok, _ = _tail_ml(mult @ H[:, sel], mult @ N, edges[:-1][sel], edges[1:][sel],
                               np.tile(fit.theta, (int(n_boot), 1)), free)
    theta = theta[ok]
    if theta.shape[0] < 2:
        raise SolverError(f"only {theta.shape[0]} of {n_boot} bootstrap refits of the tail converged")
    cov = np.cov(theta.T, ddof=1)
    cov[~free, :] = 0.0
    cov[:, ~free] = 0.0
    reps = np.column_stack([np.exp(theta[:, 0]), theta[:, 1], theta[:, 2]])
    return TailBootstrap(fit, reps, cov, S, int(n_boot), int(n_boot - theta.shape[0]),
                         seed if seed is None or isinstance(seed, int) else None,
                         {nm: int(sz) for nm, sz in zip(names, sizes)})


def density_distance(d1: ForceDensity, d2: ForceDensity, *, min_count: int = 5) -> tuple[float, int]:
    """χ² per bin between two densities on the same bins: ``Σ (p1 − p2)²/(σ1² + σ2²) / n_bins``.

    Only bins with at least ``min_count`` counts in both enter. About 1 when the
    two come from the same density; used to show that the BCs agree once a
    boundary layer is discarded (fig. 3).
    """
    if d1.edges.shape != d2.edges.shape or not np.allclose(d1.edges, d2.edges):
        raise InputError("the two densities must share their bins (give the same bins and range)")
    ok = (d1.counts >= min_count) & (d2.counts >= min_count)
    n = int(ok.sum())
    if n == 0:
        return float("nan"), 0
    chi2 = float(np.sum((d1.density[ok] - d2.density[ok]) ** 2 / (d1.err[ok] ** 2 + d2.err[ok] ** 2)))
    return chi2 / n, n
