"""Each analysis of forcechain.analysis on synthetic input with a known answer (fast)."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from forcechain.analysis import biaxial as bx
from forcechain.analysis import finite_size as fs
from forcechain.analysis import fits
from forcechain.analysis import forces as fo
from forcechain.analysis import rve
from forcechain.analysis import strain as st
from forcechain.errors import InputError
from forcechain.mechanics import SQRT3


def rng(seed=0):
    return np.random.default_rng(seed)


# --------------------------------------------------------------------------- fits

def test_weighted_linear_fit_recovers_a_known_line_and_its_error():
    g = rng(1)
    x = np.linspace(0.01, 0.1, 8)
    sig = np.full(x.size, 0.002)
    hits = []
    for _ in range(200):
        y = 0.393 - 1.7 * x + g.normal(0, sig)
        f = fits.weighted_linear_fit(x, y, sig)
        hits.append(abs(f.intercept - 0.393) < f.intercept_err)
    # the 1σ error must cover the truth about 68 % of the time (not 100 %: errors not inflated for nothing)
    assert 0.55 < np.mean(hits) < 0.85
    f = fits.weighted_linear_fit(x, 0.393 - 1.7 * x, sig)
    assert f.intercept == pytest.approx(0.393, abs=1e-12) and f.slope == pytest.approx(-1.7, abs=1e-10)


def test_weighted_mean_inflates_error_when_points_disagree():
    m_ok = fits.weighted_mean([1.0, 1.0, 1.0], [0.1, 0.1, 0.1])
    assert m_ok.err == pytest.approx(0.1 / math.sqrt(3))
    m_bad = fits.weighted_mean([0.0, 1.0, 2.0], [0.1, 0.1, 0.1])
    assert m_bad.value == pytest.approx(1.0) and m_bad.birge > 1 and m_bad.err > m_ok.err * 5


def test_z_score_combines_both_errors():
    assert fits.z_score(0.40, 0.003, 0.393, 0.004) == pytest.approx(0.007 / 0.005)
    assert fits.z_score(1.0, 0.0, 1.0, None) != fits.z_score(1.0, 0.0, 1.0, None)  # NaN without any error


def test_fit_needs_points():
    with pytest.raises(InputError, match="at least 2 finite points"):
        fits.weighted_linear_fit([1.0], [2.0], [0.1])


# --------------------------------------------------------------------------- finite size

def _synthetic_fig2(seed=3, samples=16, limit=0.393):
    g = rng(seed)
    rows = []
    for p in (10, 20, 30, 40, 60):
        for s in range(samples):
            rows.append({"bc": "walls", "size": p, "q": limit - 1.5 / p + g.normal(0, 0.01)})
            rows.append({"bc": "pressure", "size": p, "q": limit + 0.8 / p + g.normal(0, 0.01)})
            rows.append({"bc": "periodic", "size": p, "q": limit + g.normal(0, 0.01)})
    return pd.DataFrame(rows)


def test_finite_size_limits_extrapolate_a_linear_law_per_bc():
    r = fs.finite_size_limits(_synthetic_fig2(), "q", methods={"periodic": "auto"})
    for bc in ("walls", "pressure", "periodic"):
        lim = r.limits[bc]
        assert abs(lim.value - 0.393) < 4 * lim.err, (bc, lim)
        assert lim.err < 0.01
    assert r.limits["walls"].method == "linear" and r.limits["walls"].slope == pytest.approx(-1.5, abs=0.3)
    assert r.limits["periodic"].method == "plateau"  # no trend: auto keeps the plateau
    assert abs(r.combined.value - 0.393) < 4 * r.combined.err
    t = r.table
    assert set(t.columns) >= {"bc", "size", "x", "mean", "std", "sem", "count"}
    assert (t["count"] == 16).all()


def test_plateau_would_be_wrong_for_a_wall_law_and_auto_switches_to_linear():
    df = _synthetic_fig2()
    plateau = fs.finite_size_limits(df, "q", methods={"walls": "plateau"}).limits["walls"]
    # the 1/p trend biases a plateau, and the scatter about it shows in χ² (the error is inflated)
    assert plateau.fit.birge > 10 and abs(plateau.value - 0.393) > 3 * plateau.err
    auto = fs.finite_size_limits(df, "q", methods={"walls": "auto"}).limits["walls"]
    assert auto.method == "linear"


def test_equivalent_p_inverts_the_hexagon_count():
    p = np.array([2, 10, 60])
    assert np.allclose(fs.equivalent_p(3 * p * (p - 1) + 1), p)


def test_size_table_names_a_missing_column():
    with pytest.raises(InputError, match="column 'nope'"):
        fs.size_table(pd.DataFrame({"bc": ["x"], "size": [1]}), "nope")


# --------------------------------------------------------------------------- force density and tail

def _gamma_tail(k=2.5, gam=1.28):
    """A gamma density γ^k/Γ(k) f^(k−1) e^(−γf): its tail is exactly C f^β e^(−γf), C = γ^k/Γ(k), β = k − 1."""
    return gam ** k / math.gamma(k), k - 1.0, gam


def test_tail_fit_recovers_a_gamma_density():
    # k − 1 = 1.5 and γ = 1.28: the paper's tail form, normalised
    C, beta, gam = _gamma_tail()
    f = rng(4).gamma(beta + 1, 1.0 / gam, size=400_000)
    d = fo.force_density(f, bins=80, range=(0, 12))
    assert np.sum(d.density * np.diff(d.edges)) == pytest.approx(1.0, abs=1e-3)
    t = fo.fit_tail(d, fmin=2.0)
    assert abs(t.exponent - beta) < 4 * t.exponent_err and t.exponent_err < 0.1
    assert abs(t.rate - gam) < 4 * t.rate_err
    assert abs(t.amplitude - C) < 4 * t.amplitude_err
    # independent draws: Poisson counts, χ²/dof ≈ 1 (dof ≈ 50, so within ±0.6)
    assert 0.4 < t.dispersion < 1.6 and not t.exponent_fixed
    # β and γ are nearly degenerate along the tail
    assert t.beta_gamma_correlation > 0.9
    # the paper's (unnormalised) curve is not this density: its χ² is far worse than the fit's
    assert t.paper_chi2 > 10 * max(t.chi2, 1.0)


def test_tail_fit_is_unbiased_and_its_errors_cover_the_truth():
    # 100 draws of 1.2·10⁴ tail forces (about the number of distinct tail values of the paper's 96×110 cells, since
    # forces repeat along chains): a least-squares fit of ln(counts) is off by −0.10 in β here (6 standard errors
    # of the mean below), the likelihood by < 0.02
    C, beta, gam = _gamma_tail()
    g = rng(11)
    est, err = [], []
    for _ in range(100):
        t = fo.fit_tail(fo.force_density(g.gamma(beta + 1, 1.0 / gam, size=30_000), bins=60, range=(0, 10)))
        est.append([t.amplitude, t.exponent, t.rate])
        err.append([t.amplitude_err, t.exponent_err, t.rate_err])
    est, err = np.array(est), np.array(err)
    truth = np.array([C, beta, gam])
    sem = est.std(axis=0, ddof=1) / np.sqrt(len(est))
    assert np.all(np.abs(est.mean(axis=0) - truth) < 3 * sem), (est.mean(axis=0), truth, sem)
    pulls = (est - truth) / err
    assert np.all((0.6 < pulls.std(axis=0)) & (pulls.std(axis=0) < 1.5)), pulls.std(axis=0)


def test_tail_fit_with_the_exponent_fixed():
    C, beta, gam = _gamma_tail()
    d = fo.force_density(rng(5).gamma(beta + 1, 1.0 / gam, size=400_000), bins=80, range=(0, 12))
    free = fo.fit_tail(d)
    t = fo.fit_tail(d, exponent=beta)
    assert t.exponent == beta and t.exponent_err == 0.0 and t.exponent_fixed
    assert np.all(t.cov[1] == 0) and np.all(t.cov[:, 1] == 0) and np.isnan(t.beta_gamma_correlation)
    assert abs(t.rate - gam) < 4 * t.rate_err and abs(t.amplitude - C) < 4 * t.amplitude_err
    # the degeneracy lifted: γ is pinned several times better than with β free
    assert t.rate_err < free.rate_err / 3
    # a wrong exponent is compensated by γ along the ridge, and fits worse
    wrong = fo.fit_tail(d, exponent=1.0)
    assert wrong.rate < gam - 10 * t.rate_err
    assert wrong.dispersion > 3 * t.dispersion


def _tail_samples(n_samples, n_values, repeat, seed):
    C, beta, gam = _gamma_tail()
    g = rng(seed)
    return [np.repeat(g.gamma(beta + 1, 1.0 / gam, size=n_values), repeat) for _ in range(n_samples)]


@pytest.mark.parametrize("repeat", [1, 4])
def test_bootstrap_errors_grow_as_the_root_of_the_repetition(repeat):
    # every force repeated 4 times (a straight chain carries one force through several contacts): the counts
    # have 4 × the Poisson variance, so the sample-to-sample errors are √4 = 2 × the likelihood's
    samples = _tail_samples(40, 20_000 // repeat, repeat, seed=7 + repeat)
    b = fo.bootstrap_tail(samples, bins=60, range=(0, 10), n_boot=200, seed=3)
    ratio = b.poisson_ratio[[1, 2]]  # β, γ
    assert np.all((0.7 * np.sqrt(repeat) < ratio) & (ratio < 1.4 * np.sqrt(repeat))), ratio
    # the quasi-Poisson dispersion of the pooled fit sees the repetition too
    assert 0.5 * repeat < b.fit.dispersion < 1.6 * repeat
    assert b.n_failed == 0 and b.replicates.shape == (200, 3)
    # the pooled fit is fit_tail on the pooled histogram, and the truth is within the bootstrap errors
    ref = fo.fit_tail(fo.force_density(np.concatenate(samples), bins=60, range=(0, 10)))
    assert b.fit.rate == pytest.approx(ref.rate, rel=1e-9) and b.fit.exponent == pytest.approx(ref.exponent, rel=1e-9)
    _, beta, gam = _gamma_tail()
    assert abs(b.fit.exponent - beta) < 4 * b.exponent_err and abs(b.fit.rate - gam) < 4 * b.rate_err
    t = b.fit_with_errors()
    assert t.rate_err == pytest.approx(b.rate_err) and t.error_source.startswith("bootstrap over 40 samples")


def test_bootstrap_with_the_exponent_fixed_and_strata():
    samples = _tail_samples(12, 10_000, 1, seed=21)
    b = fo.bootstrap_tail(samples, bins=60, range=(0, 10), exponent=1.5, n_boot=100, seed=1,
                          strata=["a"] * 6 + ["b"] * 6)
    assert b.fit.exponent == 1.5 and b.exponent_err == 0.0 and np.isnan(b.beta_gamma_correlation)
    assert b.rate_err > 0 and b.strata == {"a": 6, "b": 6}
    again = fo.bootstrap_tail(samples, bins=60, range=(0, 10), exponent=1.5, n_boot=100, seed=1,
                              strata=["a"] * 6 + ["b"] * 6)
    assert np.array_equal(again.replicates, b.replicates)  # seeded


def test_tail_fit_refuses_too_few_forces():
    with pytest.raises(InputError, match="tail f ≥ 2"):
        fo.fit_tail(fo.force_density(np.array([0.1, 0.2, 3.0]), bins=10, range=(0, 5)))


@pytest.mark.parametrize("kwargs, match", [
    ({"exponent": float("nan")}, r"exponent = nan must be a finite number"),
    ({"fmin": 0.0}, r"fmin = 0.0 must be a positive force"),
])
def test_tail_fit_names_a_bad_argument(kwargs, match):
    d = fo.force_density(rng(1).gamma(2.5, 1 / 1.28, size=10_000), bins=40, range=(0, 10))
    with pytest.raises(InputError, match=match):
        fo.fit_tail(d, **kwargs)


@pytest.mark.parametrize("n_samples, kwargs, match", [
    (1, {}, r"holds 1 sample\(s\): the bootstrap resamples whole samples"),
    (4, {"n_boot": 1}, r"n_boot = 1 must be an integer ≥ 2"),
    (4, {"strata": ["a", "b"]}, r"strata has 2 labels for 4 samples"),
    (4, {"strata": ["a", "a", "a", "b"]}, r"stratum 'b' has 1 sample: the bootstrap cannot resample it"),
    (4, {"unit": -1.0}, r"unit = -1.0 must be a positive force"),
])
def test_bootstrap_tail_names_a_bad_argument(n_samples, kwargs, match):
    samples = _tail_samples(n_samples, 2000, 1, seed=2)
    with pytest.raises(InputError, match=match):
        fo.bootstrap_tail(samples, bins=40, range=(0, 10), **kwargs)


def test_force_density_norm_and_units():
    f = np.array([0.5, 1.5, 1.5, 2.5])
    d = fo.force_density(f, unit=0.5, bins=[0, 2, 4, 6], norm=8)
    assert d.counts.tolist() == [1, 2, 1]
    assert np.allclose(d.density, np.array([1, 2, 1]) / (8 * 2))


def test_distance_from_boundary_of_a_hexagon_counts_rows():
    import forcechain as fc
    s = fc.hexagon(6, seed=1)
    d = fo.distance_from_boundary(s.x, s.x[s.perimeter])
    assert np.allclose(d[s.perimeter], 0.0)
    rows = d / (SQRT3 / 2)
    assert np.allclose(rows, np.round(rows))
    assert rows.max() == pytest.approx(5.0)  # the centre is p − 1 rows in
    assert np.all(np.isinf(fo.distance_from_boundary(s.x, np.zeros((0, 2)))))


# --------------------------------------------------------------------------- RVE lengths

def _exp_field(xi, realisations=30, side=22, seed=5):
    """Gaussian field with covariance e^{−r/ξ} on triangular-lattice points (Cholesky)."""
    g = rng(seed)
    r_, c_ = np.divmod(np.arange(side * side), side)
    x = np.column_stack([c_ + 0.5 * (r_ % 2), r_ * SQRT3 / 2])
    D = np.hypot(*(x[:, None, :] - x[None, :, :]).transpose(2, 0, 1))
    L = np.linalg.cholesky(np.exp(-D / xi) + 1e-10 * np.eye(len(x)))
    return x, [L @ g.standard_normal(len(x)) for _ in range(realisations)]


def test_correlation_length_of_an_exponential_field():
    x, fields = _exp_field(2.0)
    res = [rve.correlation_function(x, v, rmax=6.0, bin_width=0.5, mean=0.0) for v in fields]
    r, C, sem, m = rve.merge_correlations(res)
    fit = rve.correlation_length(r, C, sem, rmin=0.9, rmax=5.0)
    assert abs(fit.length - 2.0) < 4 * fit.length_err and fit.length_err < 0.3
    # with the sample mean removed instead, C is biased low by the mean correlation over the patch
    biased = rve.merge_correlations([rve.correlation_function(x, v, rmax=6.0, bin_width=0.5) for v in fields])
    assert np.nanmean(biased[1][4:] - C[4:]) < -0.02


def test_window_rve_size_of_an_uncorrelated_field():
    g = rng(6)
    nx, ny = 60, 70
    r_, c_ = np.divmod(np.arange(nx * ny), nx)
    x = np.column_stack([c_ + 0.5 * (r_ % 2), r_ * SQRT3 / 2])
    box = np.array([nx, ny * SQRT3 / 2])
    vs = []
    for _ in range(20):
        v = 1.0 + 0.8 * g.standard_normal(nx * ny)
        sides, var, _ = rve.window_variance(x, v, box, range(2, 16))
        vs.append(var)
    vs = np.array(vs)
    lw, lwe, S, Se = rve.window_rve_size(sides, vs.mean(0), 1.0, tolerance=0.1,
                                        variances_err=vs.std(0, ddof=1) / np.sqrt(len(vs)))
    S_true = 0.8 ** 2 * SQRT3 / 2  # variance per point × area per point
    assert abs(S - S_true) < 4 * Se
    assert lw == pytest.approx(math.sqrt(S_true) / 0.1, rel=0.1)


def test_chain_correlation_of_an_ar1_line_process():
    g = rng(7)
    rho, n = 0.7, 400
    vals, mids = [], []
    for line in range(60):
        f = np.empty(n)
        f[0] = g.standard_normal()
        for k in range(1, n):
            f[k] = rho * f[k - 1] + math.sqrt(1 - rho ** 2) * g.standard_normal()
        vals.append(f)
        mids.append(np.column_stack([np.arange(n) + 0.5, np.full(n, line * SQRT3 / 2)]))
    s, C, cnt = rve.chain_correlation(np.vstack(mids), np.concatenate(vals), np.ones(60 * n, dtype=int), smax=8)
    assert np.allclose(C, rho ** s, atol=0.03)
    fit = rve.correlation_length(s, C, None, rmin=1.0)
    assert fit.length == pytest.approx(-1 / math.log(rho), rel=0.1)


def test_attenuation_and_boundary_depth_fits():
    g = rng(8)
    r = g.uniform(0, 20, 40_000)
    grp = g.integers(0, 10, r.size)
    v = 2.0 * np.exp(-r / 4.0) * (1 + 0.3 * g.standard_normal(r.size))
    prof = rve.radial_profile(r, v, bin_width=1.0, groups=grp)
    fit = rve.attenuation_length(prof, rmin=1.0, offset=False)
    assert abs(fit.length - 4.0) < 4 * fit.length_err and fit.length_err < 0.5
    # a response that does not decay within the cell (a floor c) is separated from the local part
    v2 = (0.05 + 2.0 * np.exp(-r / 4.0)) * (1 + 0.3 * g.standard_normal(r.size))
    fit2 = rve.attenuation_length(rve.radial_profile(r, v2, bin_width=1.0, groups=grp), rmin=1.0)
    assert abs(fit2.length - 4.0) < 4 * fit2.length_err and abs(fit2.offset - 0.05) < 4 * fit2.offset_err
    d = g.uniform(0, 15, 40_000)
    y = (g.uniform(size=d.size) < 0.39 - 0.25 * np.exp(-d / 3.0)).astype(float)
    bp = rve.radial_profile(d, y, bin_width=0.5, groups=g.integers(0, 8, d.size))
    bfit = rve.boundary_depth(bp)
    assert abs(bfit.length - 3.0) < 4 * bfit.length_err
    assert abs(bfit.offset - 0.39) < 4 * bfit.offset_err


def test_boundary_depth_of_a_short_layer_in_a_wide_noisy_profile():
    """A depth of 5 over a profile 260 wide whose last bins (a hexagon's centre) are few and noisy, with errors
    alternating 10× row by row: the fit starts from the best length of a grid, not from span/3 and the last bin
    (which ran off to a negative length on the 300-per-edge hexagons' wall profile)."""
    rng = np.random.default_rng(3)
    x = np.arange(600) * SQRT3 / 4
    sem = np.where(np.arange(600) % 2 == 0, 0.002, 0.02)
    sem[-40:] = 0.08
    y = 0.39 - 0.15 * np.exp(-x / 5.0) + sem * rng.standard_normal(600)
    y[-1] = 0.1
    fit = fits.exponential_fit(x, y, sem, offset=True)
    assert abs(fit.length - 5.0) < 4 * math.sqrt(fit.cov[1, 1]) and math.sqrt(fit.cov[1, 1]) < 0.5
    assert abs(fit.offset - 0.39) < 4 * math.sqrt(fit.cov[2, 2])
    assert abs(fit.amplitude + 0.15) < 4 * math.sqrt(fit.cov[0, 0])


def test_disc_stress_sums_to_the_imposed_stress():
    import forcechain as fc
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = fc.periodic_cell(12, 14, alpha=0.01, seed=2)
        sol = fc.solve(fc.assemble(s, "periodic", (1.2, 0.8, 0.1)))
    p = sol.problem
    sig = rve.disc_stress(s.n_discs, p.contact_i, p.contact_j, p.contact_dir, sol.force)
    mean = sig.mean(axis=0)  # Σ V0 σ_i / (n V0) = A σ / A
    assert np.allclose(mean, [1.2, 0.8, 0.1], atol=1e-9)


def test_periodic_distance_uses_the_minimum_image():
    d = rve.periodic_distance([[9.5, 0.0], [0.5, 0.0]], [0.0, 0.0], box=[10.0, 10.0])
    assert np.allclose(d, [0.5, 0.5])


# --------------------------------------------------------------------------- strain and packing

def test_packing_fraction_of_a_uniform_shrink():
    n, A0 = 100, 100 * SQRT3 / 2
    d = np.full(n, 0.99)
    assert st.packing_fraction(d, A0, [0, 0, 0]) == pytest.approx(st.PHI0 * 0.99 ** 2)
    # a strain ε shrinks the cell by det(I − ε)
    assert st.packing_fraction(d, A0, [0.01, 0.02, 0.005]) == pytest.approx(
        st.PHI0 * 0.99 ** 2 / ((0.99 * 0.98) - 0.005 ** 2))


def test_k_from_areas_equals_one_minus_two_lambda_to_first_order():
    g = rng(9)
    for alpha in (1e-2, 1e-3):
        delta = g.uniform(0, alpha, 200_000)
        lam = 0.344 * alpha
        phi = st.packing_fraction(1 - delta, delta.size * SQRT3 / 2, [lam, lam, 0.0])
        k = st.packing_k(phi, alpha)
        kl = 1 - 2 * (lam / alpha) - (2 * delta.mean() / alpha - 1)  # the sample's own mean δ
        assert k == pytest.approx(kl, abs=3 * alpha)
    assert st.k_from_lambda(0.344, 0.003) == pytest.approx((0.312, 0.006))


def test_isotropic_strain_ratio():
    assert st.isotropic_strain_ratio([[0.0030, 0.0040, 0.0]], 0.01) == pytest.approx([0.35])


# --------------------------------------------------------------------------- biaxial

def test_biaxial_stress_ratio_and_cone():
    s11, s22, s12 = bx.biaxial_stress(3.0)
    assert s11 / s22 == pytest.approx(3.0) and s11 + s22 == pytest.approx(2.0) and s12 == 0
    with pytest.raises(InputError, match="r = σ11/σ22 > 1/3"):
        bx.biaxial_stress(0.3)


def test_envelope_of_a_known_convex_set():
    # admissible strains: a disc of radius R about c; the maximiser for direction θ is c + R(cos θ, sin θ)
    R, c = 0.3, np.array([0.1, 0.2])
    th = np.linspace(0.1, 1.4, 7)
    pts = c + R * np.column_stack([np.cos(th), np.sin(th)])
    s11, s22 = np.cos(th) * 2, np.sin(th) * 2
    e11, e22 = bx.envelope_curve(s11, s22, pts[:, 0], pts[:, 1], n=300)
    rad = np.hypot(e11 - c[0], e22 - c[1])
    assert np.allclose(rad, R, rtol=1e-2)  # the spline of the support function follows the circle
    v11, v22 = bx.tangent_polygon(s11, s22, pts[:, 0], pts[:, 1])
    assert np.all(np.hypot(v11 - c[0], v22 - c[1]) >= R - 1e-12)  # tangent intersections lie outside
    assert bx.convexity_violations(s11, s22, pts[:, 0], pts[:, 1]) == 0
    bad = pts.copy()
    bad[3] -= 0.05 * np.array([np.cos(th[3]), np.sin(th[3])])  # pull one point inside: others' lines cut it? no; it violates none
    bad[2] += 0.1 * np.array([np.cos(th[2]), np.sin(th[2])])   # push one point outside: it violates its neighbours' lines
    assert bx.convexity_violations(s11, s22, bad[:, 0], bad[:, 1]) > 0
    a = bx.asymptotes(0.01)
    assert a["r_inf"]["eps11"] == pytest.approx(0.005) and a["r_third"]["intercept"] == pytest.approx(2 * 0.01 / 3)


def test_polynomial_intercept_sees_curvature_a_line_misses():
    x = np.linspace(0.02, 0.1, 6)
    y = 0.393 - 2.0 * x + 8.0 * x ** 2
    e = np.full(x.size, 1e-4)
    quad = fits.weighted_polynomial_intercept(x, y, e, 2)
    lin = fits.weighted_linear_fit(x, y, e)
    assert quad.value == pytest.approx(0.393, abs=1e-9)
    assert abs(lin.intercept - 0.393) > 3 * lin.intercept_err  # the line is biased by the curvature


def test_density_distance_tells_same_from_different_densities():
    g = rng(10)
    a = fo.force_density(g.exponential(1.0, 50_000), bins=30, range=(0, 8))
    b = fo.force_density(g.exponential(1.0, 50_000), bins=30, range=(0, 8))
    c = fo.force_density(g.exponential(1.2, 50_000), bins=30, range=(0, 8))
    same, n = fo.density_distance(a, b)
    assert n > 20 and 0.3 < same < 2.0
    assert fo.density_distance(a, c)[0] > 10
    with pytest.raises(InputError, match="share their bins"):
        fo.density_distance(a, fo.force_density(np.ones(10), bins=5, range=(0, 8)))


# --------------------------------------------------------------------------- reproduce's analyses, on hand-made frames

def _iso_frame():
    """Walls on N*/N = 0.393 − 1/p, pressure on 0.393 + 2/p (p = 10, 20, 40), periodic 0.393 at one size; each
    size two samples at ±0.01 (sem 0.01)."""
    import pandas as pd
    rows = []
    for bc, slope in (("walls", -1.0), ("pressure", 2.0)):
        for p in (10, 20, 40):
            rows += [{"bc": bc, "size": float(p), "active_fraction": 0.393 + slope / p + s} for s in (-0.01, 0.01)]
    rows += [{"bc": "periodic", "size": 40.0, "active_fraction": v} for v in (0.383, 0.403)]
    return pd.DataFrame(rows)


def test_active_fraction_limits_by_hand():
    from forcechain.reproduce.isotropic import active_fraction_limits
    af = active_fraction_limits(_iso_frame(), p_min=0.0)
    lim = af.limits.limits
    # exact lines: intercept 0.393, error σ·√(inv(AᵀA))₀₀ = 0.01·√1.5 for x = 1/10, 1/20, 1/40 and equal weights
    for bc, slope in (("walls", -1.0), ("pressure", 2.0)):
        assert lim[bc].method == "linear"
        assert lim[bc].value == pytest.approx(0.393, abs=1e-12)
        assert lim[bc].slope == pytest.approx(slope, abs=1e-9)
        assert lim[bc].err == pytest.approx(0.01 * np.sqrt(1.5), rel=1e-9)
    assert lim["periodic"].method == "plateau" and lim["periodic"].err == pytest.approx(0.01)
    c = af.limits.combined
    assert c.value == pytest.approx(0.393, abs=1e-12)
    assert c.err == pytest.approx(1 / np.sqrt(2 / 1.5e-4 + 1 / 1e-4), rel=1e-9)
    assert af.quadratic == {}  # three sizes: no quadratic check
    assert af.n_samples == 14 and af.n_by_bc == {"walls": 6, "pressure": 6, "periodic": 2}


def test_active_fraction_limits_skip_small_periodic_cells():
    from forcechain.reproduce.isotropic import active_fraction_limits
    df = _iso_frame()
    df.loc[len(df)] = {"bc": "periodic", "size": 20.0, "active_fraction": 0.5}
    df.loc[len(df)] = {"bc": "periodic", "size": 20.0, "active_fraction": 0.52}
    af = active_fraction_limits(df, p_min=30.0)
    assert af.limits.limits["periodic"].value == pytest.approx(0.393)  # the 20-size cells are shown, not used
    assert 20.0 in set(af.limits.table["size"])


def test_directional_forces_ratios_by_hand():
    from forcechain.reproduce.distribution import directional_forces
    f = np.array([0.1, 0.2, 2.5, 0.3, 2.2, 2.4, 3.0, 0.0])
    k = np.array([1, 1, 1, 2, 3, 2, 3, 1])
    d = directional_forces([f], [k], [f > 0], [1.0])
    assert d.n_contacts == (4, 4) and d.n_active == (3, 4)
    small, large = d.p1.centers < 0.5, d.p1.centers > 2.0
    assert d.ratio(small)[0] == pytest.approx((2 / 3) / (1 / 4))
    assert d.ratio(large)[0] == pytest.approx((1 / 3) / (3 / 4))
    assert d.ratio(small, per_contact=True)[0] == pytest.approx((2 / 4) / (1 / 4))
    v, e = d.ratio(small)
    assert e == pytest.approx(v * np.sqrt(1 / 2 + 1 / 1))


def test_biaxial_strains_margins_by_hand():
    import pandas as pd

    from forcechain.reproduce.biaxial import biaxial_strains
    r = np.array([0.5, 1.0, 2.0])
    t = pd.DataFrame({"r": r, "s11": 2 * r / (1 + r), "s22": 2 / (1 + r), "e11a": [0.1, 0.3, 0.45],
                      "e22a": [0.55, 0.35, 0.2], "e11a_err": 0.03, "e22a_err": 0.04,
                      "row_capped1": [0.0, 0.0, 1.0], "row_capped23": 0.0})
    b = biaxial_strains(None, t)
    assert b.margin_eps11 == pytest.approx((0.05, 2.0))
    assert b.margin_eps22[0] == pytest.approx(min(2 / 3 - 0.55 - 0.1 / 3, 2 / 3 - 0.35 - 0.1, 2 / 3 - 0.2 - 0.15))
    assert b.margin_eps22[1] == 0.5
    assert b.envelope_loads == (0.5, 1.0)  # r = 2 sits on the closed-row cap: left out of the envelope
    assert b.r1_lambda_over_alpha == pytest.approx((0.325, 0.025))


def test_force_distribution_cuts_the_boundary_layer_and_pools_agreeing_bcs():
    from forcechain.reproduce.distribution import force_distribution
    g = np.random.default_rng(0)
    bulk = lambda n: g.exponential(1.0, n)  # noqa: E731
    samples = {
        "walls": [(np.concatenate([bulk(4000), np.full(500, 7.0)]), np.concatenate([np.full(4000, 6.0), np.full(500, 0.5)]))],
        "pressure": [(g.uniform(0, 1, 4000), np.full(4000, 6.0))],
        "periodic": [(bulk(4000), np.full(4000, np.inf)) for _ in range(2)],
    }
    d = force_distribution(samples, boundary_layer=2.0)
    assert d.by_bc["walls"].norm == 4000  # the 500 forces within 2a of the wall are cut
    assert d.by_bc["periodic"].norm == 8000
    assert d.pooled_bcs == ("periodic", "walls")  # pressure's density is another one: left out of the tail fit
    assert d.pooled_forces.size == 12000
    w = {row.width: row for row in d.agreement["walls"]}
    assert w[0.0].n_forces == 4500 and w[2.0].n_forces == 4000 and w[2.0].chi2_per_bin < w[0.0].chi2_per_bin
