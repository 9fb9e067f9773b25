"""The analyses behind ``reproduce --scale large`` on hand-made data with known answers (fast).

The order of a finite-size law chosen by nested F-tests, one limit fitted to several BCs with the
covariance of shared packings, the bulk interior of a hexagon and the layer cut of the sizes, the tail
fit from per-sample histograms, and the campaigns of a scale with per-size sample counts.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import special

from forcechain.analysis import finite_size as fs
from forcechain.analysis import forces as fo
from forcechain.errors import InputError

SIZES = np.array([50.0, 75.0, 100.0, 150.0, 200.0, 300.0])


def _law(x, coef):
    return sum(c * x ** k for k, c in enumerate(coef))


# --------------------------------------------------------------------------- the order of the law

@pytest.mark.parametrize("coef, degree", [((0.393,), 0), ((0.393, -2.2), 1), ((0.393, -2.2, 40.0), 2)])
def test_choose_order_finds_the_order_of_a_known_law(coef, degree):
    """Synthetic means on a law of known order with errors 1e-4: the F-tests choose that order in at least
    90 of 100 draws (the level is 5 %, so a higher order is taken now and then), and the chosen fit's
    intercept covers the truth like a 1σ error should."""
    g = np.random.default_rng(7)
    x, e = 1.0 / SIZES, np.full(SIZES.size, 1e-4)
    chosen, covered = [], []
    for _ in range(100):
        y = _law(x, coef) + g.normal(0.0, e)
        oc = fs.choose_order(x, y, e, max_degree=2)
        chosen.append(oc.degree)
        covered.append(abs(oc.fit.intercept - 0.393) < oc.fit.intercept_err)
    assert np.mean(np.array(chosen) == degree) >= 0.9
    assert np.mean(np.array(chosen) < degree) <= 0.02  # a real term is not missed at this precision
    assert 0.55 < np.mean(covered) < 0.9


def test_choose_order_on_exact_data_and_its_fits():
    x = 1.0 / SIZES
    y = _law(x, (0.393, -2.2, 40.0))
    e = np.full(x.size, 1e-4)
    oc = fs.choose_order(x, y, e, max_degree=2)
    assert oc.degree == 2 and oc.aic_degree == 2
    np.testing.assert_allclose(oc.fit.coef, [0.393, -2.2, 40.0], rtol=1e-9, atol=1e-12)
    assert [f.degree for f in oc.fits] == [0, 1, 2] and [(t.lower, t.upper) for t in oc.tests] == [(0, 1), (1, 2)]
    assert oc.tests[1].p_value < 1e-6
    lin = fs.polynomial_fit(x, y, e, 1)  # the linear fit misses the curvature: χ² large, error inflated by it
    assert lin.chi2 > 100 and lin.birge == pytest.approx(lin.chi2 / lin.dof)
    # a plateau is the weighted mean
    m = fs.polynomial_fit(x, y, e, 0)
    assert m.intercept == pytest.approx(np.mean(y)) and m(0.123) == pytest.approx(np.mean(y))


def test_choose_order_stops_where_no_points_are_left():
    x = 1.0 / SIZES[:3]
    y = _law(x, (0.393, -2.2, 40.0))
    oc = fs.choose_order(x, y, np.full(3, 1e-4), max_degree=2)
    assert [f.degree for f in oc.fits] == [0, 1, 2]
    assert [t.upper for t in oc.tests] == [1]  # the quadratic through 3 points has no dof to test it by
    assert oc.degree == 1


def test_choose_order_refuses_bad_arguments():
    with pytest.raises(InputError, match="level = 2 must lie in"):
        fs.choose_order([1, 2, 3], [1, 2, 3], level=2)
    with pytest.raises(InputError, match="min_degree = 3 and max_degree = 2"):
        fs.choose_order([1, 2, 3], [1, 2, 3], min_degree=3, max_degree=2)
    with pytest.raises(InputError, match="degree = -1 must be an integer"):
        fs.polynomial_fit([1, 2, 3], [1, 2, 3], None, -1)


def test_a_tested_limit_names_the_order_it_used():
    x = 1.0 / SIZES
    t = pd.DataFrame({"size": SIZES, "x": x, "mean": _law(x, (0.393, -2.2, 40.0)), "std": 1e-3, "sem": 1e-4,
                      "count": 100})
    lim = fs.limit_of_table(t, "tested")
    assert lim.method == "quadratic" and lim.degree == 2 and lim.order.degree == 2
    assert lim.value == pytest.approx(0.393, abs=1e-10)
    assert fs.limit_of_table(t, "tested", max_degree=1).method == "linear"
    with pytest.raises(InputError, match="method 'cubic' is unknown"):
        fs.limit_of_table(t, "cubic")


# --------------------------------------------------------------------------- one limit for several BCs

def _three_bcs(g, limits, err=2e-4):
    rows = []
    for bc, (y0, coef) in limits.items():
        for p in SIZES:
            x = 1.0 / p
            rows.append({"bc": bc, "size": p, "x": x, "mean": _law(x, (y0, *coef)) + g.normal(0, err), "sem": err})
    return pd.DataFrame(rows)


def test_joint_fit_recovers_a_known_common_limit():
    g = np.random.default_rng(3)
    truth = {"walls": (0.393, (-2.2, 30.0)), "pressure": (0.393, (1.5, -10.0)), "periodic": (0.393, ())}
    pulls, ps = [], []
    for _ in range(200):
        j = fs.joint_limit_fit(_three_bcs(g, truth), {"walls": 2, "pressure": 2, "periodic": 0})
        pulls.append((j.value - 0.393) / j.err)
        ps.append(j.p_value)
    assert abs(np.mean(pulls)) < 0.2 and 0.85 < np.std(pulls) < 1.15  # unbiased, with the right error
    assert 0.4 < np.mean(ps) < 0.6  # p-values uniform when the model is right
    assert j.dof == 18 - 1 - 4 and j.common_dof == 2 and set(j.differences) == {
        "walls − pressure", "walls − periodic", "pressure − periodic"}


def test_joint_fit_says_by_how_much_the_limits_differ():
    g = np.random.default_rng(4)
    truth = {"walls": (0.398, (-2.2,)), "pressure": (0.393, (1.5,)), "periodic": (0.393, ())}
    j = fs.joint_limit_fit(_three_bcs(g, truth, err=1e-4), {"walls": 1, "pressure": 1, "periodic": 0})
    assert not j.one_limit() and j.common_p < 1e-6
    d, e = j.differences["walls − periodic"]
    assert abs(d - 0.005) < 4 * e and e < 3e-4
    d, e = j.differences["pressure − periodic"]
    assert abs(d) < 4 * e
    assert j.separate["walls"][0] == pytest.approx(0.398, abs=5e-4)
    # exact data: the separate fit is exact and one limit costs exactly the χ² of the 0.005 step
    ex = _three_bcs(np.random.default_rng(0), truth, err=0.0).assign(sem=1e-4)
    j = fs.joint_limit_fit(ex, {"walls": 1, "pressure": 1, "periodic": 0})
    assert j.separate_chi2 == pytest.approx(0.0, abs=1e-12)
    assert j.chi2 == pytest.approx(j.common_chi2)
    assert j.differences["walls − periodic"][0] == pytest.approx(0.005, abs=1e-12)


def test_mean_covariance_of_shared_packings():
    """Walls and pressure on the same 400 packings with correlation 0.8: the covariance of their means is
    ρ·σ_w·σ_p/n, the periodic cells (other packings) independent; the joint fit then weighs the
    difference walls − pressure by its own, smaller, error."""
    g = np.random.default_rng(5)
    n, rho = 400, 0.8
    z = g.normal(size=(2, n))
    w = 0.39 + 0.01 * z[0]
    p = 0.39 + 0.02 * (rho * z[0] + math.sqrt(1 - rho ** 2) * z[1])
    df = pd.DataFrame({"bc": ["walls"] * n + ["pressure"] * n + ["periodic"] * n, "size": 100.0,
                       "geometry": ["hexagon-p100"] * (2 * n) + ["periodic-100x116"] * n,
                       "sample": list(range(n)) * 3, "q": np.concatenate([w, p, 0.39 + 0.01 * g.normal(size=n)])})
    t = fs.size_table(df, "q")
    V = fs.mean_covariance(df, "q", t)
    i = {bc: int(np.flatnonzero(t["bc"] == bc)[0]) for bc in ("walls", "pressure", "periodic")}
    assert V[i["walls"], i["pressure"]] == pytest.approx(np.cov(w, p)[0, 1] / n, rel=1e-12)
    assert V[i["walls"], i["pressure"]] == pytest.approx(rho * 0.01 * 0.02 / n, rel=0.2)
    assert V[i["walls"], i["periodic"]] == 0.0 and V[i["walls"], i["walls"]] == pytest.approx(np.var(w, ddof=1) / n)
    assert np.all(np.linalg.eigvalsh(V) > 0)
    assert fs.mean_covariance(df.drop(columns="sample"), "q", t)[i["walls"], i["pressure"]] == 0.0


def test_joint_fit_uses_the_covariance_it_is_given():
    t = pd.DataFrame({"bc": ["walls", "pressure"] * 2, "x": [0.01, 0.01, 0.02, 0.02],
                      "mean": [0.400, 0.401, 0.390, 0.392], "sem": 1e-3})
    indep = fs.joint_limit_fit(t, {"walls": 1, "pressure": 1})
    V = np.diag(np.full(4, 1e-6))
    V[0, 1] = V[1, 0] = V[2, 3] = V[3, 2] = 0.9e-6
    corr = fs.joint_limit_fit(t, {"walls": 1, "pressure": 1}, V)
    assert corr.correlated and not indep.correlated
    # the difference of two strongly correlated limits is known far better than either
    assert corr.differences["walls − pressure"][1] < 0.5 * indep.differences["walls − pressure"][1]
    with pytest.raises(InputError, match="at least two BCs"):
        fs.joint_limit_fit(t, {"walls": 1})
    with pytest.raises(InputError, match="cannot fix 2 limits and 2 corrections"):
        fs.joint_limit_fit(t.iloc[:3], {"walls": 1, "pressure": 1})


# --------------------------------------------------------------------------- the boundary layer, measured and used

def test_bounded_min_sizes_cut_by_the_inradius():
    from forcechain.reproduce.isotropic import bounded_min_sizes
    r = fs.hexagon_inradius(SIZES)
    assert r[0] == pytest.approx(49 * math.sqrt(3) / 2)
    got = bounded_min_sizes(SIZES, {"walls": 6.0, "pressure": 2.3, "periodic": None}, 10.0)
    assert got == {"walls": 75.0, "pressure": 50.0}  # inradius of p = 50 is 42.4 < 60, of p = 75 64.1
    assert bounded_min_sizes(SIZES, {"walls": 6.0}, 0.0) == {}
    assert bounded_min_sizes(SIZES, {"walls": 100.0}, 10.0) == {"walls": 300.0}  # none qualifies: the largest


def test_bulk_interior_counts_the_rows_beyond_the_cut():
    from forcechain.reproduce.isotropic import ROW, FiniteSizeRule, bulk_interior, row_counts
    # one sample per (BC, size, sample): rows 0…39; the first 8 rows (within 2a) half active, the rest 40 % active
    rows_k = np.repeat(np.arange(40), 25)
    dist = rows_k * ROW
    hexrows, counts = [], {}
    g = np.random.default_rng(1)
    for bc in ("walls", "pressure"):
        for p in (20.0, 40.0, 60.0):
            for s in range(4):
                act = np.where(rows_k < 8, g.random(rows_k.size) < 0.5, g.random(rows_k.size) < 0.4)
                path = f"{bc}-{p}-{s}"
                counts[path] = row_counts(dist, act)
                hexrows.append({"bc": bc, "size": p, "sample": s, "path": path, "active": act})
    n, a = counts["walls-20.0-0"]
    assert n.sum() == rows_k.size and a.sum() == hexrows[0]["active"].sum() and n[7] == 25
    hexdf = pd.DataFrame(hexrows)
    perdf = pd.DataFrame({"bc": "periodic", "size": [30.0] * 4 + [50.0] * 4, "sample": list(range(8)),
                          "active_fraction": 0.4 + g.normal(0, 0.005, 8)})
    b = bulk_interior(hexdf, perdf, counts, {"walls": 1.0, "pressure": None}, 2.0, FiniteSizeRule(0.0))
    assert b.cut == {"walls": 2.0} and "pressure" not in b.limits.limits
    k0 = int(np.ceil(2.0 / ROW - 1e-9))
    want = np.mean([r["active"][rows_k >= k0].mean() for r in hexrows if r["bc"] == "walls" and r["size"] == 20.0])
    t = b.limits.table
    assert t[(t["bc"] == "walls") & (t["size"] == 20.0)]["mean"].iloc[0] == pytest.approx(want)
    assert b.n_contacts["walls"] == 12 * int((rows_k >= k0).sum())
    assert b.tests.joint is not None and abs(b.tests.joint.value - 0.4) < 0.01
    assert bulk_interior(hexdf, perdf, counts, {"walls": None}, 2.0, FiniteSizeRule(0.0)) is None


# --------------------------------------------------------------------------- the tail from per-sample histograms

def _gamma_samples(g, beta, gamma, n_samples, n_forces):
    """Forces drawn from p(f) = γ^{β+1} f^β e^{−γf}/Γ(β+1): the tail's C is γ^{β+1}/Γ(β+1)."""
    return [g.gamma(beta + 1.0, 1.0 / gamma, n_forces) for _ in range(n_samples)]


def test_bootstrap_from_histograms_is_the_bootstrap_from_forces():
    g = np.random.default_rng(11)
    samples = _gamma_samples(g, 1.5, 1.28, 6, 20000)
    a = fo.bootstrap_tail(samples, bins=40, range=(0.0, 12.0), n_boot=50, seed=3)
    edges = np.linspace(0.0, 12.0, 41)
    H = np.stack([np.histogram(f, bins=edges)[0] for f in samples])
    b = fo.bootstrap_tail_counts(H, [f.size for f in samples], edges, n_boot=50, seed=3)
    np.testing.assert_array_equal(a.replicates, b.replicates)
    np.testing.assert_array_equal(a.cov, b.cov)
    assert a.fit.theta.tolist() == b.fit.theta.tolist()
    with pytest.raises(InputError, match="do not match"):
        fo.bootstrap_tail_counts(H, [1.0] * 5, edges)


def test_binned_tail_fit_recovers_known_parameters():
    """p(f) ∝ f^1.5 e^{−1.28 f} drawn in 24 samples of 50 000 forces, each binned once on fixed edges: the
    free fit recovers C, β and γ within 3 bootstrap σ, the fixed-β fit γ and C more tightly, and the
    pooling, counts and mean force are those of the forces."""
    from forcechain.reproduce.distribution import bin_sample, binned_force_distribution, tail_fit
    beta, gamma = 1.5, 1.28
    C = gamma ** (beta + 1) / special.gamma(beta + 1)
    g = np.random.default_rng(12)
    edges = np.linspace(0.0, 16.0, 161)
    forces = _gamma_samples(g, beta, gamma, 24, 50000)
    binned = {"periodic": [bin_sample(f, np.full(f.size, np.inf), edges, 10.0) for f in forces]}
    d = binned_force_distribution(binned, 10.0, edges, {"periodic": "316x364"})
    assert d.pooled_forces is None and d.n_pooled == 24 * 50000 and d.n_samples_of("periodic") == 24
    allf = np.concatenate(forces)
    assert d.mean_force[0] == pytest.approx(allf.mean(), rel=1e-12)
    assert d.mean_force[1] == pytest.approx(allf.std() / math.sqrt(allf.size), rel=1e-9)
    np.testing.assert_array_equal(d.pooled.counts, np.histogram(allf, bins=edges)[0])
    t = tail_fit(d)
    f = t.fit
    assert "bootstrap over the 24 samples" in t.errors
    assert abs(f.exponent - beta) < 3 * f.exponent_err and abs(f.rate - gamma) < 3 * f.rate_err
    assert abs(f.amplitude - C) < 3 * f.amplitude_err
    assert f.exponent_err < 0.1
    fx = t.fixed
    assert fx.exponent == beta and abs(fx.rate - gamma) < 3 * fx.rate_err and fx.rate_err < f.rate_err


def test_binned_distribution_cuts_layers_and_pools_as_the_force_path():
    """The same hand-made forces through both paths give the same cut, pooling and layer counts."""
    from forcechain.reproduce.distribution import bin_sample, binned_force_distribution, force_distribution
    g = np.random.default_rng(0)
    walls = (np.concatenate([g.exponential(1.0, 4000), np.full(500, 7.0)]),
             np.concatenate([np.full(4000, 6.0), np.full(500, 0.5)]))
    pressure = (g.uniform(0, 1, 4000), np.full(4000, 6.0))
    periodic = [(g.exponential(1.0, 4000), np.full(4000, np.inf)) for _ in range(2)]
    raw = {"walls": [walls], "pressure": [pressure], "periodic": periodic}
    a = force_distribution(raw, boundary_layer=2.0)
    edges = a.all.edges
    b = binned_force_distribution({bc: [bin_sample(f, dd, edges, 2.0) for f, dd in v] for bc, v in raw.items()},
                                  2.0, edges)
    assert b.pooled_bcs == a.pooled_bcs == ("periodic", "walls")
    assert b.n_pooled == a.pooled_forces.size == 12000
    np.testing.assert_array_equal(b.pooled.counts, a.pooled.counts)
    for bc in ("walls", "pressure"):
        assert [(r.width, r.n_forces) for r in b.agreement[bc]] == [(r.width, r.n_forces) for r in a.agreement[bc]]
        for r, s in zip(b.agreement[bc], a.agreement[bc]):
            assert r.chi2_per_bin == pytest.approx(s.chi2_per_bin, rel=1e-12)
            assert r.mean_force == pytest.approx(s.mean_force, rel=1e-12)


# --------------------------------------------------------------------------- the scale

def test_large_scale_campaigns_split_by_sample_count():
    from forcechain.reproduce import SCALES, campaign_specs
    from forcechain.reproduce.scales import family
    sc = SCALES["large"]
    specs = campaign_specs("large")
    hexes = {k: v for k, v in specs.items() if family(k) == "iso-hexagon"}
    assert sum(v["samples"] * len(v["hexagon"]) for v in hexes.values()) == sum(sc.hex_samples)
    got = {p: v["samples"] for v in hexes.values() for p in v["hexagon"]}
    assert got == sc.samples_of("iso-hexagon") == dict(zip(sc.hex_p, sc.hex_samples))
    per = {k: v for k, v in specs.items() if family(k) == "iso-periodic"}
    assert {c: v["samples"] for v in per.values() for c in v["periodic"]}["316x364"] == 32
    # the same seed everywhere: sample sNNNN of a size is one packing whichever campaign runs it
    assert {v["seed"] for v in specs.values()} == {sc.seed}
    assert specs["biaxial-pressure"]["method"] == "auto" and specs["iso-hexagon-n4"]["method"] == "ipm"
    assert family("iso-hexagon-n4") == "iso-hexagon" and family("biaxial") == "biaxial"
    assert list(campaign_specs("quick")) == ["iso-hexagon", "iso-periodic", "biaxial", "biaxial-pressure"]


def test_scale_refuses_mismatched_counts():
    from forcechain.reproduce import Scale
    with pytest.raises(InputError, match=r"hex_samples = \(3, 4\) gives 2 counts for 3 sizes"):
        Scale("x", hex_p=(6, 9, 12), hex_samples=(3, 4), periodic_nx=(32,), periodic_samples=3, biaxial_nx=(32,),
              biaxial_samples=2, perturb_bases=1, perturb_per_base=1)
    with pytest.raises(InputError, match="combine = 'median' is unknown"):
        Scale("x", hex_p=(6,), hex_samples=3, periodic_nx=(32,), periodic_samples=3, biaxial_nx=(32,),
              biaxial_samples=2, perturb_bases=1, perturb_per_base=1, combine="median")
