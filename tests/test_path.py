"""Load paths (docs/theory.md, "Load paths"): the path's state at any t against an independent cold solve at that
load, no breakpoint missed (cold solves just before and after each differ, none inside an interval does), the strain
constant and the forces linear on each interval by independent solves, the events' bookkeeping, the CLI and the
HDF5 file, and the one-line errors."""
import json
import warnings

import h5py
import numpy as np
import pytest

import forcechain as fc
from forcechain.cli import main
from forcechain.solvers.linalg import pardiso_available
from forcechain.solvers.path import problem_at

pytestmark = pytest.mark.skipif(not pardiso_available(), reason="a load path needs MKL PARDISO")

FROM, TO = (1.0, 1.0, 0.0), (1.5, 0.5, 0.0)
#: forces of the path against a cold solve, per f_s (the issue asks 1e-9)
FORCE_TOL = 1e-9


def _sample(kind):
    if kind == "periodic":
        return fc.periodic_cell(16, 18, alpha=0.01, seed=1)
    return fc.hexagon(6, alpha=0.01, seed=1)


@pytest.fixture(scope="module", params=["periodic", "walls", "pressure"])
def traced(request):
    kind = request.param
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = fc.load_path(_sample(kind), kind, FROM, TO, progress=False, at=[0.3])
    return kind, path


def _cold(path, t):
    return fc.solve(path.problem_at(t), method="highs")


def _agrees(path, t, cold=None):
    """The path's state at t and a cold HiGHS solve at σ(t): same active set, forces to FORCE_TOL f_s, the same
    strain inside an interval where it says its strain is unique."""
    st = path.state_at(t)
    cold = cold or _cold(path, t)
    assert st.success and cold.success
    np.testing.assert_array_equal(st.active, cold.active, err_msg=f"active sets differ at t = {t}")
    fs = path.start.force_scale
    assert np.max(np.abs(st.force - cold.force)) <= FORCE_TOL * fs, t
    iv = path.intervals[path.interval_at(t)]
    # at t_start the optimal face is larger (the contacts of the event are closed without force): only inside
    if iv.strain_unique and iv.t_start < t < iv.t_end:
        np.testing.assert_allclose(st.strain, cold.strain, rtol=0, atol=1e-9 * np.max(np.abs(iv.strain)))
    return cold


def test_the_path_is_certified_and_its_events_are_ordered(traced):
    kind, path = traced
    assert path.certified
    t = path.breakpoints
    assert path.n_events >= 1
    assert np.all(np.diff(t) > 0) and np.all((t > 0) & (t < 1))
    assert len(path.intervals) == path.n_events + 1
    assert path.intervals[0].t_start == 0.0 and path.intervals[-1].t_end == 1.0
    for k, e in enumerate(path.events):
        before, after = path.intervals[k], path.intervals[k + 1]
        assert before.t_end == e.t == after.t_start
        assert e.n_changed > 0 and not set(e.opened) & set(e.closed)
        # the set after is the set before less the contacts that opened, plus those that closed
        expect = (set(before.active.tolist()) - set(e.opened.tolist())) | set(e.closed.tolist())
        assert set(after.active.tolist()) == expect, k
        np.testing.assert_allclose(e.strain_jump, after.strain - before.strain, atol=1e-15)
        # the forces are continuous at t_k, zero there on the contacts that change
        f_end = np.zeros(path.start.n_contacts)
        f_end[before.active] = before.force_end
        f0 = np.zeros(path.start.n_contacts)
        f0[after.active] = after.force_start
        np.testing.assert_allclose(f_end, f0, rtol=0, atol=1e-9 * path.start.force_scale)
        assert np.all(np.abs(f0[np.concatenate([e.opened, e.closed])]) <= 1e-9 * path.start.force_scale)


def test_the_state_at_random_t_is_a_cold_solve_at_that_load(traced):
    kind, path = traced
    rng = np.random.default_rng(7)
    for t in [*rng.uniform(0, 1, 3), 0.0, 1.0]:
        _agrees(path, float(t))
    # the state asked for with at= is the same one, certified at its own load
    assert path.states[0.3].success
    np.testing.assert_array_equal(path.states[0.3].force, path.state_at(0.3).force)


def test_no_breakpoint_is_missed(traced):
    """A cold solve just before and just after each t_k differs; two inside each interval agree with the path."""
    kind, path = traced
    ends = [iv.t_end - iv.t_start for iv in path.intervals]
    for k, e in enumerate(path.events[:6]):
        eps = min(1e-7, 0.25 * ends[k], 0.25 * ends[k + 1])
        lo = _agrees(path, e.t - eps)
        hi = _agrees(path, e.t + eps)
        assert not np.array_equal(lo.active, hi.active), f"nothing changes across t_{k} = {e.t}"
    for iv in path.intervals[:6]:
        a, b = (iv.t_start + (iv.t_end - iv.t_start) * q for q in (0.3, 0.7))
        ca, cb = _agrees(path, a), _agrees(path, b)
        np.testing.assert_array_equal(ca.active, cb.active)


def test_strain_constant_and_forces_linear_on_an_interval_by_independent_solves(traced):
    kind, path = traced
    iv = max(path.intervals, key=lambda i: i.t_end - i.t_start)
    ts = [iv.t_start + (iv.t_end - iv.t_start) * q for q in (0.2, 0.5, 0.8)]
    cold = [_cold(path, t) for t in ts]
    # forces linear: the middle one is the mean of the outer ones (equal steps)
    fs = path.start.force_scale
    assert np.max(np.abs(cold[1].force - 0.5 * (cold[0].force + cold[2].force))) <= FORCE_TOL * fs
    if iv.strain_unique:
        for c in cold:
            np.testing.assert_allclose(c.strain, iv.strain, rtol=0, atol=1e-9 * np.max(np.abs(iv.strain)))


def test_problem_at_is_the_assembled_problem_at_that_load():
    s = _sample("pressure")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a, b = fc.assemble(s, "pressure", FROM), fc.assemble(s, "pressure", TO)
        direct = fc.assemble(s, "pressure", (1.2, 0.8, 0.0))
    p = problem_at(a, b, 0.4)
    np.testing.assert_allclose(p.F, direct.F, rtol=0, atol=1e-14)
    np.testing.assert_allclose(p.stress, direct.stress, atol=1e-15)
    np.testing.assert_allclose(p.direction_force_target, direct.direction_force_target, atol=1e-14)


def test_the_biaxial_sweep_read_off_one_path():
    """solve_load_sweep's loads at fixed pressure lie on one straight path: method="path" reads them off it, and
    they are the sweep's own solutions."""
    s = fc.hexagon(6, alpha=0.01, seed=2)
    stresses = fc.biaxial_stresses([1.0, 1.5, 2.0, 3.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sweep = fc.solve_load_sweep(s, "pressure", stresses, method="highs")
        on_path = fc.solve_load_sweep(s, "pressure", stresses, method="path")
    for a, b in zip(on_path, sweep):
        assert a.success and a.method == "path"
        np.testing.assert_allclose(a.problem.stress, b.problem.stress, atol=1e-14)
        np.testing.assert_array_equal(a.active, b.active)
        assert np.max(np.abs(a.force - b.force)) <= FORCE_TOL * b.problem.force_scale
    with pytest.raises(fc.InputError, match="on one straight path"):
        fc.solve_load_sweep(s, "pressure", [(1, 1, 0), (1.5, 0.5, 0), (1, 0.5, 0)], method="path")


def test_cli_path_json_and_hdf5(tmp_path, capsys):
    out = tmp_path / "path.h5"
    code = main(["path", "--bc", "pressure", "--hexagon", "5", "--seed", "1", "--alpha", "0.01", "--from", "1,1,0",
                 "--to", "1.5,0.5,0", "--out", str(out), "--json", "--no-progress"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert {"n_events", "events", "intervals", "certificate", "solve_seconds"} <= set(d)
    assert d["certificate"]["ok"] is True and d["n_events"] == len(d["events"]) == len(d["intervals"]) - 1
    assert set(d["events"][0]) == {"t", "opened", "closed"}
    assert set(d["intervals"][0]) == {"t_start", "t_end", "n_active", "strain"}
    with h5py.File(out) as h:
        assert h.attrs["content"] == "forcechain-path"
        g = h["path"]
        np.testing.assert_array_equal(g["t"][()], [e["t"] for e in d["events"]])
        assert g["force"].shape == (d["n_events"], h["contacts/i"].shape[0])
        k = 0
        opened = g["opened"][g["opened_offsets"][k]:g["opened_offsets"][k + 1]]
        assert opened.tolist() == d["events"][k]["opened"]
        # at a breakpoint the contacts that open carry no force
        assert np.all(np.abs(g["force"][k][opened]) < 1e-9)
    # the file's state at t = 0 is a solution file the rest of the package reads
    sol = fc.io.load_solution(out)
    assert sol.success


def test_one_line_errors():
    s = _sample("pressure")
    with pytest.raises(fc.InputError, match="stress_start and stress_end are equal"):
        fc.load_path(s, "pressure", FROM, FROM)
    with pytest.raises(fc.InputError, match="stress_end"):
        fc.load_path(s, "pressure", FROM, (1.0, -1.0, 0.0))
    with pytest.raises(fc.InputError, match="at holds t = 1.5 outside"):
        fc.load_path(s, "pressure", FROM, TO, at=[1.5])
    with pytest.raises(fc.InputError, match="not for a load path"):
        fc.load_path(s, "pressure", FROM, TO, settings=fc.IPMSettings())
    assert main(["path", "--hexagon", "5", "--bc", "pressure", "--from", "1,1", "--to", "1,1,0"]) == 2


def test_analyses_of_a_path(traced):
    from forcechain.analysis import changes_per_event, events_scaling, jump_sizes, log_histogram, staircase
    kind, path = traced
    st = staircase(path)
    # the ratio rises monotonically along this path (r = 1 → 3) and each step is its interval's strain
    assert np.all(np.diff(st.r_start) > 0) and st.r_start[0] == pytest.approx(1.0) and st.r_end[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(st.r_events, st.r_start[1:])
    np.testing.assert_allclose(np.diff(st.deviator), path.strain_jumps[:, 0] - path.strain_jumps[:, 1], atol=1e-15)
    j = jump_sizes(path)
    assert j.shape == (path.n_events,) and np.all(j >= 0)
    assert changes_per_event(path).sum() == sum(e.opened.size + e.closed.size for e in path.events)
    c, d, n = log_histogram(j[j > 0] if np.any(j > 0) else [1.0], bins=5)
    assert n.sum() == max(int(np.count_nonzero(j > 0)), 1)
    # a power law is recovered exactly
    fit = events_scaling([1e3, 1e4, 1e5], [10.0, 100.0, 1000.0])
    assert fit.slope == pytest.approx(1.0) and fit.intercept == pytest.approx(-2.0)


def test_the_figure_draws(traced, tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib
    matplotlib.use("Agg")
    from forcechain.plotting import plot_load_path
    kind, path = traced
    fig = plot_load_path(path, alpha=0.01, sizes=([100, 400, 1600], [3, 9, 40]))
    assert len(fig.axes) == 4
    fig.savefig(tmp_path / "path.png")
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_a_3d_path_agrees_with_cold_solves():
    """The same on an FCC block under the pressure BC (six stress components, eq. 7's FCC strain)."""
    s = fc.fcc_block(2, 2, 2, alpha=0.01, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = fc.load_path(s, "pressure", (1, 1, 1, 0, 0, 0), (1.3, 0.9, 0.8, 0, 0, 0), progress=False)
    assert path.certified and path.n_events >= 1 and path.strains.shape[1] == 6
    for t in (0.13, 0.61, *(e.t + 1e-7 for e in path.events[:2])):
        _agrees(path, float(t))
