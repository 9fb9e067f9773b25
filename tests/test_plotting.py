"""Plot functions: the artists they draw carry the solution's data (widths ∝ forces, one segment per active contact)."""
import subprocess
import sys
import warnings

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import forcechain as fc  # noqa: E402
from forcechain.cli import main  # noqa: E402
from forcechain.io import read_h5, write_solution  # noqa: E402
from forcechain.plotting import (GID_DISCS, GID_NETWORK, linear_fit, network_segments, plot_file,  # noqa: E402
                                 plot_finite_size, plot_force_network, plot_force_pdf, plot_sample)


def _solve(sample, bc):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.SmallCellWarning)
        sol = fc.solve(fc.assemble(sample, bc, (1.0, 1.0, 0.0)), method="highs-ds")
    assert sol.success, sol.message
    return sol


@pytest.fixture(scope="module")
def hexsol():
    return _solve(fc.hexagon(6, alpha=0.02, seed=4, spacing=2.0), "pressure")


@pytest.fixture(scope="module")
def persol():
    return _solve(fc.periodic_cell(10, 10, seed=5), "periodic")


@pytest.fixture(scope="module")
def hexfile(hexsol, tmp_path_factory):
    return write_solution(hexsol, tmp_path_factory.mktemp("plot") / "hex.h5")


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _by_gid(ax, gid):
    found = [c for c in ax.collections if c.get_gid() == gid]
    assert len(found) == 1
    return found[0]


# --------------------------------------------------------------------------- sample

def test_plot_sample_draws_one_disc_per_site_with_widened_diameters(hexsol):
    s = hexsol.problem.sample
    ax = plot_sample(s, widen=10.0)
    discs = _by_gid(ax, GID_DISCS)
    np.testing.assert_allclose(discs.get_offsets(), s.x)
    np.testing.assert_allclose(discs.get_widths(), s.spacing * (1 - 10.0 * s.delta))
    np.testing.assert_allclose(discs.get_heights(), discs.get_widths())


def test_plot_sample_default_widening_shrinks_the_alpha_disc_to_0_7a(hexsol):
    s = hexsol.problem.sample
    w = _by_gid(plot_sample(s), GID_DISCS).get_widths()
    np.testing.assert_allclose(w, s.spacing * (1 - 0.3 * s.delta / s.alpha))
    assert w.min() >= 0.7 * s.spacing - 1e-12


def test_plot_sample_accepts_solution_and_file_dict_alike(hexsol, hexfile):
    a = _by_gid(plot_sample(hexsol), GID_DISCS).get_widths()
    b = _by_gid(plot_sample(read_h5(hexfile)), GID_DISCS).get_widths()
    np.testing.assert_allclose(a, b)


def test_plot_sample_reuses_the_given_axes_and_rejects_bad_widening(hexsol):
    fig, ax = plt.subplots()
    assert plot_sample(hexsol, ax=ax) is ax
    with pytest.raises(fc.InputError, match="widen = 1000 makes some diameters"):
        plot_sample(hexsol, widen=1000)


# --------------------------------------------------------------------------- network

def test_network_has_one_segment_per_active_contact_joining_centres(hexsol):
    ax = plot_force_network(hexsol, width_scale=2.0)
    lc = _by_gid(ax, GID_NETWORK)
    segs = np.array(lc.get_segments())
    p = hexsol.problem
    act = np.nonzero(hexsol.active)[0]
    assert segs.shape == (hexsol.n_active, 2, 2)
    np.testing.assert_allclose(segs[:, 0], p.sample.x[p.contact_i[act]])
    np.testing.assert_allclose(segs[:, 1], p.sample.x[p.contact_j[act]])
    np.testing.assert_allclose(lc.get_linewidths(), 2.0 * hexsol.force[act])


def test_network_default_widths_are_proportional_to_force(hexsol):
    lc = _by_gid(plot_force_network(hexsol), GID_NETWORK)
    ratio = np.asarray(lc.get_linewidths()) / hexsol.force[hexsol.active]
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)
    assert ratio[0] > 0


def test_network_from_file_dict_matches_solution(hexsol, hexfile):
    a = _by_gid(plot_force_network(hexsol, width_scale=1.0), GID_NETWORK)
    b = _by_gid(plot_force_network(read_h5(hexfile), width_scale=1.0), GID_NETWORK)
    np.testing.assert_allclose(np.array(a.get_segments()), np.array(b.get_segments()))
    np.testing.assert_allclose(a.get_linewidths(), b.get_linewidths())


def test_periodic_wrapping_contacts_are_skipped_or_split_in_two_halves(persol):
    p = persol.problem
    x = p.sample.x
    act = persol.active
    wrap = np.hypot(*(x[p.contact_j] - x[p.contact_i]).T) > 1.5
    n_wrap = int((act & wrap).sum())
    assert n_wrap > 0, "test sample should have active wrapping contacts"
    skip = np.array(_by_gid(plot_force_network(persol, periodic_wrap="skip"), GID_NETWORK).get_segments())
    assert skip.shape[0] == int((act & ~wrap).sum())
    seg, f, rows = network_segments(persol, periodic_wrap="split")
    assert seg.shape[0] == int((act & ~wrap).sum()) + 2 * n_wrap
    halves = np.isin(rows, np.nonzero(wrap)[0])
    np.testing.assert_allclose(np.hypot(*(seg[halves, 1] - seg[halves, 0]).T), 0.5 * p.sample.spacing)
    np.testing.assert_allclose(np.hypot(*(seg[~halves, 1] - seg[~halves, 0]).T), p.sample.spacing)
    np.testing.assert_array_equal(f, persol.force[rows])
    # every active contact drawn: plain ones once, wrapping ones twice
    counts = np.bincount(rows, minlength=p.n_contacts)
    np.testing.assert_array_equal(counts, np.where(act, np.where(wrap, 2, 1), 0))


def test_network_errors_name_the_argument(hexsol):
    with pytest.raises(fc.InputError, match="periodic_wrap = 'wrap' is unknown"):
        plot_force_network(hexsol, periodic_wrap="wrap")
    with pytest.raises(fc.InputError, match="needs a Solution"):
        plot_force_network(hexsol.problem.sample)
    with pytest.raises(fc.InputError, match="cannot plot an object of type list"):
        plot_force_network([1, 2])


# --------------------------------------------------------------------------- p(f), finite size

def test_force_pdf_is_a_normalised_density_of_f_over_unit(hexsol):
    f = hexsol.force[hexsol.active]
    unit = 0.5
    ax = plot_force_pdf(f, unit=unit, bins=30, fit=lambda t: np.exp(-t))
    data, fit = ax.get_lines()
    x, y = data.get_data()
    width = (f.max() - f.min()) / unit / 30
    np.testing.assert_allclose(np.sum(10.0 ** y) * width, 1.0, rtol=1e-12)  # empty bins carry no mass
    assert x.min() >= f.min() / unit and x.max() <= f.max() / unit
    fx, fy = fit.get_data()
    np.testing.assert_allclose(fy, -fx / np.log(10.0))


def test_force_pdf_linear_scale_and_solution_input(hexsol):
    ax = plot_force_pdf(hexsol, log10=False, bins=10)
    _, y = ax.get_lines()[0].get_data()
    assert len(y) == 10 and np.all(y >= 0)
    with pytest.raises(fc.InputError, match="unit = -1.0 must be a positive force"):
        plot_force_pdf([1.0], unit=-1)


def test_finite_size_linear_fit_extrapolates_to_the_intercept():
    x = np.array([0.05, 0.1, 0.2, 0.25])
    y = 0.393 + 0.8 * x
    c0, c1, _, _ = linear_fit(x, y, yerr=np.full(4, 0.01))
    assert c0 == pytest.approx(0.393, abs=1e-12) and c1 == pytest.approx(0.8, abs=1e-12)
    ax = plot_finite_size(x, y, yerr=np.full(4, 0.01), fit="linear", label="walls")
    assert len(ax.containers) == 1  # the error bars
    fx, fy = ax.get_lines()[-1].get_data()
    assert fx[0] == 0.0 and fy[0] == pytest.approx(0.393)
    ax = plot_finite_size(x, y, fit=(0.4, 1.0))
    assert ax.get_lines()[-1].get_data()[1][0] == pytest.approx(0.4)
    with pytest.raises(fc.InputError, match="fit = 'cubic' is unknown"):
        plot_finite_size(x, y, fit="cubic")


# --------------------------------------------------------------------------- files and CLI

@pytest.mark.parametrize("kind", ["network", "sample", "pdf"])
def test_cli_plot_writes_a_png(hexfile, tmp_path, kind, capsys):
    out = tmp_path / f"{kind}.png"
    assert main(["plot", str(hexfile), "-o", str(out), "--kind", kind]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(out) in capsys.readouterr().out


def test_plot_file_errors(hexfile, tmp_path, capsys):
    with pytest.raises(fc.InputError, match="kind = 'pie' is unknown"):
        plot_file(hexfile, tmp_path / "x.png", kind="pie")
    assert main(["plot", str(tmp_path / "missing.h5"), "-o", str(tmp_path / "x.png")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_importing_the_package_does_not_import_matplotlib():
    code = ("import sys, forcechain, forcechain.export, forcechain.cli, forcechain.plotting; "
            "sys.exit('matplotlib' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# --------------------------------------------------------------------------- the paper's figures, from hand-made results

def _finite_size(quantity, walls, pressure, periodic):
    """A FiniteSizeResult of three BCs: per BC {size: [values of each sample]}."""
    import pandas as pd

    from forcechain.analysis.finite_size import finite_size_limits
    rows = [{"bc": bc, "size": float(p), quantity: v} for bc, d in (("walls", walls), ("pressure", pressure),
                                                                    ("periodic", periodic))
            for p, vals in d.items() for v in vals]
    return finite_size_limits(pd.DataFrame(rows), quantity)


def _line(c0, c1, sizes=(10, 20, 40), spread=0.01):
    return {p: [c0 + c1 / p - spread, c0 + c1 / p + spread] for p in sizes}


def _biaxial_result(samples=None):
    import pandas as pd

    from forcechain.published import BIAXIAL_RATIOS
    from forcechain.reproduce.biaxial import biaxial_strains
    r = np.array(BIAXIAL_RATIOS)
    e11 = 0.5 - 0.4 / (1 + r)           # a made-up convex curve inside both asymptotes
    e22 = 0.66 - e11 / 3 - 0.2 * r / (1 + r)
    t = pd.DataFrame({"r": r, "s11": 2 * r / (1 + r), "s22": 2 / (1 + r), "e11a": e11, "e22a": e22,
                      "e11a_err": 0.01, "e22a_err": 0.01, "af1": 0.1 + 0.3 * r / (1 + r), "af1_err": 0.01,
                      "af23": 0.4 - 0.1 * r / (1 + r), "af23_err": 0.01, "row_capped1": 0.0, "row_capped23": 0.0})
    return biaxial_strains(samples, t, None)


def _axes_with_data(fig):
    axes = [ax for ax in fig.axes if ax.lines or ax.collections or ax.images]
    assert axes, "the figure drew nothing"
    return axes


def test_fig1_draws_the_scale_hexagon():
    from types import SimpleNamespace

    from forcechain.plotting import paper
    fig = paper.fig1(SimpleNamespace(fig1_p=4, alpha=0.01, seed=0))
    (ax,) = _axes_with_data(fig)
    assert len(_by_gid(ax, GID_DISCS).get_offsets()) == 3 * 4 * 3 + 1


def test_fig2_and_figS2_draw_each_boundary_condition_and_the_limit():
    from forcechain.plotting import paper
    from forcechain.reproduce.results import ActiveFraction, IsotropicStrain
    fs_ = _finite_size("active_fraction", _line(0.393, -1.0), _line(0.393, 2.0), {40.0: [0.383, 0.403]})
    fig = paper.fig2(ActiveFraction(fs_))
    (ax,) = _axes_with_data(fig)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("rigid rough walls: 0.3930") for t in labels)
    assert any(t.startswith("combined n → ∞: 0.3930") for t in labels) and any("paper 0.393" in t for t in labels)
    fig = paper.figS2(IsotropicStrain(_finite_size("lam", _line(0.344, 0.1), _line(0.344, -0.1), {40.0: [0.34, 0.348]})))
    assert "λ/α" in _axes_with_data(fig)[0].get_ylabel()


def test_fig3_draws_every_boundary_condition_with_both_tails():
    from forcechain.plotting import paper
    from forcechain.reproduce.distribution import force_distribution, tail_fit
    g = np.random.default_rng(3)
    samples = {bc: [(g.gamma(2.5, 1 / 1.6, 6000), np.full(6000, np.inf if bc == "periodic" else 9.0))
                    for _ in range(2)] for bc in ("walls", "pressure", "periodic")}
    dist = force_distribution(samples, 2.0)
    tail = tail_fit(dist)
    assert tail.fit is not None and set(dist.pooled_bcs) == {"periodic", "walls", "pressure"}
    (ax,) = _axes_with_data(paper.fig3(dist, tail))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("paper (f ≥ 2): 0.92 f^1.5") for t in labels)
    assert any(t.startswith("ours (f ≥ 2, periodic+walls+pressure)") for t in labels)
    assert sum("forces)" in t for t in labels) == 3


def test_fig4_draws_one_network_per_load(persol, tmp_path):
    import pandas as pd

    from forcechain.plotting import paper
    path = str(write_solution(persol, tmp_path / "p.h5"))
    samples = pd.DataFrame({"r": [0.5, 1.0, 3.0], "size": 10.0, "sample": 0, "nx": 10, "ny": 10, "path": path})
    fig = paper.fig4(_biaxial_result(samples), 10)
    drawn = [ax for ax in fig.axes if any(c.get_gid() == GID_NETWORK for c in ax.collections)]
    assert len(drawn) == 3 and drawn[0].get_title() == "r = σ11/σ22 = 0.5"


def test_fig5_and_fig6_draw_the_seven_loads():
    from forcechain.plotting import paper
    b = _biaxial_result()
    (ax,) = _axes_with_data(paper.fig5(b))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "ε11 = α/2" in labels and "ε22 = 2α/3 − ε11/3" in labels
    assert len([t for t in ax.texts]) == 7  # one label per load
    (ax,) = _axes_with_data(paper.fig6(b))
    np.testing.assert_allclose(np.sort(ax.containers[0].lines[0].get_xdata()), np.sort(1 / b.table["r"].to_numpy()))


def test_fig7_draws_both_directions():
    from forcechain.plotting import paper
    from forcechain.reproduce.distribution import directional_forces
    g = np.random.default_rng(1)
    f = g.exponential(1.0, 3000)
    k = g.integers(1, 4, 3000)
    d = directional_forces([f], [k], [f > 0.05], [1.0], cell="10x12")
    (ax,) = _axes_with_data(paper.fig7(d))
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["p1 (direction 1)", "p2 (directions 2, 3)"]
    assert "10x12, 1 samples" in ax.get_title()


def test_figS1_draws_three_panels_without_disturbances():
    from forcechain.analysis.rve import radial_profile
    from forcechain.plotting import paper
    from forcechain.reproduce.lengths import wall_profile
    from forcechain.reproduce.results import StressCorrelation, WallDepth
    w = np.arange(2.0, 9.0)
    sc = StressCorrelation(np.arange(0.5, 5, 0.5), np.exp(-np.arange(0.5, 5, 0.5)), np.full(9, 0.01), 0.6,
                           w, 0.04 / w ** 2, None, 1.0, 2.0, 0.1, 0.04, 0.001, None,
                           np.arange(1.0, 8.0), np.exp(-np.arange(1.0, 8.0) / 2), np.full(7, 0.01), 1, None, "no fit",
                           1, "10x12")
    g = np.random.default_rng(0)
    dd = [g.uniform(0, 8, 4000) for _ in range(3)]
    act = [g.uniform(size=d.size) < 0.39 - 0.2 * np.exp(-d / 2) for d in dd]
    wall = WallDepth({"walls": wall_profile("walls", 12, dd, act, [a * 1.5 for a in act])})
    assert isinstance(radial_profile(dd[0], act[0].astype(float)), type(wall.profiles["walls"].active))
    fig = paper.figS1(sc, None, wall)
    assert len(fig.axes) == 3
    assert fig.axes[0].lines and fig.axes[2].lines
    assert fig.axes[1].get_title() == "(b) attenuation of a one-disc disturbance"
