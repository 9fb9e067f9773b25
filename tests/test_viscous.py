"""The paper's viscous dynamics (issue 3): same equilibrium as the LP, and the invariants of init/step.

The agreement tests are the paper's claim (section 5) that "any granular
dynamics might be used, provided convergence to the unique equilibrium state
is ensured": on every boundary condition the viscous method and the dual
simplex (highs-ds) must give the same active set, exactly, the same forces,
the same work and, where it is unique (periodic cell, rigid walls), the same
strain. Default suite: 10 samples per boundary condition at the low end of
500–2 500 discs; ``pytest -m validation`` runs 10 more per condition up to
2 500 discs.
"""
import dataclasses

import numpy as np
import pytest

import forcechain as fc
from forcechain.errors import InputError, SolverError
from forcechain.solvers import viscous as V
from forcechain.solvers.linalg import cholmod_available, pardiso_available

STRESSES = [(1.0, 1.0, 0.0), (1.2, 0.9, 0.1), (1.5, 0.8, -0.2)]


def _samples(bc, small):
    """10 (label, sample, stress) cases for ``bc``; periodic cells ≥ 30×30 (smaller are degenerate)."""
    out = []
    for k in range(10):
        seed = 1000 + k
        if bc == "periodic":
            s = fc.periodic_cell(30, 30, seed=seed) if small else fc.periodic_cell(*((40, 40), (50, 50))[k % 2], seed=seed)
        elif bc == "walls":  # hexagons: on rectangles rigid walls cut corner struts (CornerStrutWarning)
            s = fc.hexagon((14, 15)[k % 2], seed=seed) if small else fc.hexagon((24, 29)[k % 2], seed=seed)
        elif k % 2 == 0:
            s = fc.rectangle(24, 22, seed=seed) if small else fc.rectangle(50, 50, seed=seed)
        else:
            s = fc.hexagon(14, seed=seed) if small else fc.hexagon(29, seed=seed)
        out.append((f"{bc}-{s.label.replace(' ', '')}-seed{seed}", s, STRESSES[k % 3]))
    return out


def _same_strain_up_to_a_mechanism(p, lp, vis):
    """Cell or walls: the same ε, or ε differing by a zero-work mechanism of the (common) active network.

    Found on periodic 30×30 seed 1000 under σ = (1, 1, 0): the active network has a shear
    mechanism (G_C dU = 0 with dε12 ≠ 0), which does no work (F·dU = 2Aσ12 dε12 = 0), so two
    optimal solutions differ in ε12 by 1.9e-5 (18 %): ε is not unique there
    (docs/theory.md, "When the answer is not unique").
    """
    scale = np.max(np.abs(lp.strain))
    if np.allclose(vis.strain, lp.strain, rtol=0, atol=1e-8 * scale):
        return
    dU = vis.U - lp.U
    assert np.max(np.abs(p.G[lp.active] @ dU)) <= 1e-10 * p.gap_scale   # a mechanism of C* ...
    assert abs(p.F @ dU) <= 1e-10 * abs(p.F @ lp.U)                     # ... doing no work
    np.testing.assert_allclose(p.F[-3:] @ vis.strain, p.F[-3:] @ lp.strain, rtol=1e-10)


def _agreement(bc, sample, stress):
    p = fc.assemble(sample, bc, stress)
    lp = fc.solve(p, method="highs-ds")
    vis = fc.solve(p, method="viscous", progress=False)
    assert lp.success, lp.message
    assert vis.success, vis.message
    assert vis.status == "optimal" and vis.certificate.ok
    assert 500 <= sample.n_discs <= 2500
    fs = p.force_scale
    np.testing.assert_array_equal(vis.active, lp.active)
    assert np.max(np.abs(vis.force - lp.force)) <= 1e-8 * fs
    np.testing.assert_allclose(vis.work, lp.work, rtol=1e-10)
    np.testing.assert_allclose(vis.stress, stress, atol=1e-10)
    if bc != "pressure":  # on a free boundary ε is not unique (docs/theory.md, "Pitfalls")
        _same_strain_up_to_a_mechanism(p, lp, vis)
    assert vis.certificate.isostaticity.self_stress_free is True
    assert vis.iterations > 0 and vis.method == "viscous"


CASES = [c for bc in ("periodic", "walls", "pressure") for c in _samples(bc, small=True)]
BIG_CASES = [c for bc in ("periodic", "walls", "pressure") for c in _samples(bc, small=False)]


@pytest.mark.parametrize("bc_sample_stress", CASES, ids=[c[0] for c in CASES])
def test_viscous_reaches_the_lp_equilibrium(bc_sample_stress):
    label, sample, stress = bc_sample_stress
    _agreement(label.split("-")[0], sample, stress)


@pytest.mark.validation
@pytest.mark.parametrize("bc_sample_stress", BIG_CASES, ids=[c[0] for c in BIG_CASES])
def test_viscous_reaches_the_lp_equilibrium_large(bc_sample_stress):
    label, sample, stress = bc_sample_stress
    _agreement(label.split("-")[0], sample, stress)


# --------------------------------------------------------------------------- init / step invariants

@pytest.fixture(scope="module")
def problem():
    return fc.assemble(fc.periodic_cell(30, 30, seed=7), "periodic", (1.2, 0.9, 0.1))


@pytest.fixture(scope="module")
def lp(problem):
    return fc.solve(problem, method="highs-ds")


@pytest.fixture(scope="module")
def run(problem):
    """init and 40 steps of the default dynamics (about the steps it needs to converge)."""
    states = [V.init(problem)]
    for _ in range(40):
        states.append(V.step(problem, states[-1]))
    return states


def test_init_is_the_undeformed_state(problem, run):
    s = run[0]
    assert s.step == 0 and s.time == 0.0 and s.dt == 0.0 and s.work == 0.0
    np.testing.assert_array_equal(s.U, 0.0)
    np.testing.assert_array_equal(s.gap, problem.h0)
    assert s.xi == "1/h^2" and s.exponent == 2.0


@pytest.mark.parametrize("k", [0, 5, 40])
def test_viscous_forces_balance_the_load_and_dissipate_the_power(problem, run, k):
    s = run[k]
    fs = problem.force_scale
    # Gᵀ f = F with f = ξ(h) G U̇ (no inertia)
    np.testing.assert_allclose(problem.G.T @ s.force, problem.F, rtol=0, atol=1e-8 * np.abs(problem.F).max())
    assert s.force_balance <= 1e-8
    np.testing.assert_allclose(problem.G @ s.velocity, s.closing_rate, rtol=1e-12, atol=1e-14 * np.abs(s.closing_rate).max())
    # f = ξ δu̇ with ξ = η a (a/h)^p in units T = η a²/f_s
    a = problem.sample.spacing
    xi = (a / np.maximum(s.gap, s.gap_cutoff)) ** s.exponent / a * fs
    np.testing.assert_allclose(s.force, xi * s.closing_rate, rtol=1e-9, atol=1e-12 * fs)
    # power F·U̇ = Σ f δu̇ = Σ ξ δu̇² > 0 (plus the drag μ U̇ᵀ diag(K) U̇ of the regularisation)
    assert s.power > 0
    np.testing.assert_allclose(s.power, s.force @ s.closing_rate, rtol=1e-6)


def test_gaps_stay_positive_and_the_step_fraction_is_respected(problem, run):
    theta = 2 / 3
    for old, new in zip(run[:-1], run[1:]):
        assert new.step == old.step + 1
        assert new.dt > 0 and np.isclose(new.time, old.time + new.dt, rtol=1e-14)
        assert np.all(new.gap > 0)
        shrink = (old.gap - new.gap) / old.gap
        assert shrink.max() <= theta * (1 + 1e-12)
        # Δt is set by the fastest closing contact unless the growth cap bites
        if new.dt < 10.0 * old.dt * (1 - 1e-12) or old.dt == 0:
            assert shrink.max() >= theta * (1 - 1e-9)
        else:
            assert new.dt == pytest.approx(10.0 * old.dt, rel=1e-12)


def test_gaps_are_updated_incrementally_and_consistently(problem, run):
    hs = problem.gap_scale
    for s in run:
        # the incremental gaps are those of the displacements, h = h0 − G U, to the rounding of h0
        np.testing.assert_allclose(s.gap, problem.h0 - problem.G @ s.U, rtol=0, atol=1e-12 * hs)
    # the closing gaps go far below that rounding level and stay positive
    last = run[-1]
    assert last.gap.min() < 1e-8 * hs
    assert np.all(last.gap > 0)


def test_work_grows_towards_the_lp_optimum(problem, run, lp):
    works = np.array([s.work for s in run])
    assert np.all(np.diff(works) > 0)
    # weak duality: any feasible U has F·U ≤ h0·f* (gaps are all positive)
    assert works[-1] <= lp.work * (1 + 1e-12)
    assert works[-1] >= lp.work * (1 - 1e-4)
    for s in run[1:]:
        assert s.work == pytest.approx(problem.F @ s.U, rel=1e-12)


def test_state_is_frozen(run):
    s = run[3]
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.time = 0.0  # type: ignore[misc]
    for arr in (s.U, s.gap, s.velocity, s.force, s.closing_rate):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0


def test_closing_set_converges_to_the_active_set(run, lp, problem):
    fs = problem.force_scale
    s = run[-1]
    # by force: the closing set of the late dynamics is the LP's active set ...
    assert np.sum(s.closing_set(fs, 1e-6) != lp.active) <= max(5, lp.n_active // 200)
    # ... whereas "by small gap" is wrong: more contacts are nearly closed than carry force
    assert np.sum(s.gap < 1e-3 * problem.gap_scale) > lp.n_active


def test_time_scales_as_alpha_to_the_one_minus_p():
    """ASD: doubling α doubles gaps and displacements, keeps forces, multiplies times by 2^(1−p)."""
    a = fc.assemble(fc.periodic_cell(30, 30, alpha=0.01, seed=3), "periodic")
    b = fc.assemble(fc.periodic_cell(30, 30, alpha=0.02, seed=3), "periodic")
    for xi, p in (("1/h^2", 2.0), ("1/h^1.5", 1.5)):
        sa, sb = V.init(a, xi=xi), V.init(b, xi=xi)
        for _ in range(8):
            sa, sb = V.step(a, sa), V.step(b, sb)
        np.testing.assert_allclose(sb.time, sa.time * 2 ** (1 - p), rtol=1e-9)
        np.testing.assert_allclose(sb.force, sa.force, rtol=1e-7, atol=1e-12 * a.force_scale)
        np.testing.assert_allclose(sb.U, 2 * sa.U, rtol=1e-7, atol=1e-14)


# --------------------------------------------------------------------------- the driver

def test_trajectory_record(problem, lp):
    sol = fc.solve(problem, method="viscous", record=True, progress=False)
    assert sol.success
    tr = sol.trajectory
    assert set(tr) == {"step", "time", "dt", "work", "power", "relative_power", "n_closing",
                       "n_nearly_closed", "min_gap", "force_balance"}
    n = sol.iterations + 1
    for name, arr in tr.items():
        assert isinstance(arr, np.ndarray) and arr.ndim == 1 and arr.shape == (n,), name
    np.testing.assert_array_equal(tr["step"], np.arange(n))
    assert tr["step"].dtype == np.int64 and tr["time"].dtype == np.float64
    assert np.all(np.diff(tr["time"]) > 0) and np.all(np.diff(tr["work"]) > 0)
    assert tr["work"][-1] <= lp.work and tr["work"][-1] == pytest.approx(lp.work, rel=1e-6)
    assert np.all(tr["min_gap"] > 0)
    assert tr["n_closing"][-1] == lp.n_active
    assert tr["relative_power"][-1] < 1e-8
    assert fc.solve(problem, method="viscous", progress=False).trajectory is None


def test_progress_goes_to_stderr_and_can_be_switched_off(problem, capsys):
    fc.solve(problem, method="viscous", progress=True)
    err = capsys.readouterr().err
    assert "viscous" in err and "closing=" in err
    fc.solve(problem, method="viscous", progress=False)
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""


def test_too_few_steps_is_a_failure_not_an_answer(problem):
    sol = fc.solve(problem, method="viscous", max_steps=5, progress=False)
    assert sol.status == "failed" and not sol.success
    assert "max_steps = 5" in sol.message
    with pytest.raises(fc.CertificateError, match="not certified"):
        sol.raise_for_status()


@pytest.mark.parametrize("xi", ["1/h^1.5"])
def test_other_laws_reach_the_same_equilibrium(problem, lp, xi):
    sol = fc.solve(problem, method="viscous", xi=xi, progress=False)
    assert sol.success, sol.message
    np.testing.assert_array_equal(sol.active, lp.active)
    assert np.max(np.abs(sol.force - lp.force)) <= 1e-8 * problem.force_scale


def test_lubrication_law_one_over_h_converges_on_a_small_cell():
    """ξ = 1/h (squeeze film between spheres) converges, in hundreds of steps (it can stall on others)."""
    p = fc.assemble(fc.periodic_cell(12, 12, seed=3), "periodic")
    lp = fc.solve(p, method="highs-ds")
    sol = fc.solve(p, method="viscous", xi="1/h", max_steps=2000, progress=False)
    assert sol.success, sol.message
    np.testing.assert_array_equal(sol.active, lp.active)
    assert np.max(np.abs(sol.force - lp.force)) <= 1e-8 * p.force_scale
    assert sol.iterations > 100  # much slower than 1/h² (about 35 steps here)


def _backends():
    out = ["superlu"]
    if cholmod_available():
        out.append("cholmod")
    if pardiso_available():
        out.append("pardiso")
    return out


@pytest.mark.parametrize("backend", _backends())
def test_every_linear_algebra_backend_gives_the_same_answer(backend):
    p = fc.assemble(fc.hexagon(14, seed=5), "pressure", (1.2, 0.9, 0.1))
    lp = fc.solve(p, method="highs-ds")
    sol = fc.solve(p, method="viscous", backend=backend, progress=False)
    assert sol.success, sol.message
    assert backend in sol.solver_version
    np.testing.assert_array_equal(sol.active, lp.active)


@pytest.mark.parametrize("kw,match", [
    ({"xi": "1/h^3"}, "xi '1/h\\^3' is unknown"),
    ({"theta": 1.5}, "theta = 1.5 must be in \\(0, 1\\)"),
    ({"theta": 0.0}, "theta = 0.0 must be in \\(0, 1\\)"),
    ({"max_steps": 0}, "max_steps = 0 must be a positive integer"),
    ({"power_rtol": -1.0}, "power_rtol = -1.0 must be in \\(0, 1\\)"),
    ({"gap_cutoff": 2.0}, "gap_cutoff = 2.0 must be in \\(0, 1\\)"),
    ({"backend": "magic"}, "backend 'magic' is unknown for viscous"),
])
def test_bad_options_are_one_line_errors(problem, kw, match):
    with pytest.raises(InputError, match=match):
        fc.solve(problem, method="viscous", progress=False, **kw)


def test_unknown_option_is_refused_by_the_front_door(problem):
    with pytest.raises(InputError, match="does not take these options"):
        fc.solve(problem, method="viscous", viscosity_of_honey=3)


def test_step_refuses_a_load_that_opens_every_contact(problem):
    s = V.init(problem)
    # a velocity field that opens every gap is a ray of P1: no contact can ever close
    bad = dataclasses.replace(s, closing_rate=-np.abs(s.closing_rate), dt=0.0)
    with pytest.raises(SolverError, match="no contact closes"):
        V.step(problem, bad)
