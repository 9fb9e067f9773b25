"""The structure-aware interior-point solver against HiGHS: on the solver grid, with every normal-matrix
variant (reduced, single precision), the candidate-set policy (held sets, early tries), its options and
progress, the fallback of method="auto", and load sweeps.

Every comparison is between independent solvers (HiGHS dual simplex versus the interior point) or against an
identity; nothing is a stored number. Settings are passed as settings objects or keywords; the only patched
functions are spies and injected faults of the finish.
"""
import dataclasses
import warnings

import numpy as np
import pytest

import forcechain as fc
from forcechain.errors import InputError
from forcechain.solvers.exact import complete_lines
from forcechain.solvers.ipm import NormalEquations, max_step, policy, solve_ipm
from forcechain.solvers.linalg import PardisoFactor, pardiso_available
from forcechain.solvers.settings import IPMSettings
from forcechain.solvers.sweep import biaxial_stresses
from solver_cases import BACKENDS, CASE_IDS, CASES, STRESSES, agree


@pytest.mark.parametrize("cid", CASE_IDS)
@pytest.mark.parametrize("k", range(len(STRESSES)))
def test_ipm_agrees_with_highs(highs_solutions, cid, k):
    ref = highs_solutions[cid, k]
    sol = fc.solve(ref.problem, method="ipm", progress=False)
    assert sol.success, sol.message
    assert sol.method == "ipm" and sol.status == "optimal"
    assert sol.certificate.worst <= 1e-8
    assert sol.certificate.isostaticity.self_stress_free is True
    agree(ref, sol)


@pytest.mark.parametrize("backend", BACKENDS)
def test_ipm_backendsagree(highs_solutions, backend):
    ref = highs_solutions["periodic-30x30", 2]
    sol = solve_ipm(ref.problem, backend=backend, progress=False)
    assert sol.success, sol.message
    assert backend in sol.solver_version
    agree(ref, sol)


# --------------------------------------------------------------------------- linear algebra


def test_max_step_is_the_distance_to_the_boundary():
    """_max_step(x, dx) is min over dx < 0 of −x/dx (inf if dx ≥ 0), for interior x and, through its fallback,
    for an x with zeros; x + α dx then has a zero and no negative entry."""
    rng = np.random.default_rng(3)
    x = rng.uniform(1e-6, 2.0, 1000)
    dx = rng.standard_normal(1000)
    neg = dx < 0
    alpha = max_step(x, dx)
    assert alpha == pytest.approx(float(np.min(-x[neg] / dx[neg])), rel=1e-15)
    after = x + alpha * dx
    assert after.min() >= -1e-15 and np.abs(after).min() <= 1e-15 * np.abs(x).max()
    assert max_step(x, np.abs(dx)) == np.inf
    assert max_step(x, np.zeros_like(x)) == np.inf
    x0, dx0 = x.copy(), dx.copy()
    x0[:3], dx0[:3] = 0.0, (0.0, 1.0, 0.0)  # 0/0 entries: the masked form
    assert max_step(x0, dx0) == pytest.approx(float(np.min(-x0[dx0 < 0] / dx0[dx0 < 0])), rel=1e-15)
    dx0[1] = -1.0  # a zero entry that decreases: no step at all
    assert max_step(x0, dx0) == 0.0


@pytest.mark.parametrize("readmit", ["default", "every-iteration"])
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_an_interior_point_on_reduced_normal_matrices_agrees_with_highs(highs_solutions, cid, readmit):
    """With the reduction on at every size, the interior point still finds HiGHS's active set and forces; also when
    any dropped contact with a force readmits (a new reduced matrix at nearly every iteration)."""
    settings = IPMSettings(reduce_min_unknowns=0, reduce_readmit=0.0 if readmit == "every-iteration" else 3e-2)
    ref = highs_solutions[cid, 2]
    sol = solve_ipm(ref.problem, settings=settings, progress=False)
    assert sol.success, sol.message
    assert sol.certificate.isostaticity.self_stress_free is True
    kept = sol.trajectory["kept"]
    assert kept[0] == 1.0 and kept.min() < 0.7  # the matrix was reduced
    if readmit == "every-iteration":
        assert np.count_nonzero(np.diff(kept)) >= 0.5 * np.count_nonzero(kept < 1.0)
    agree(ref, sol)


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("switch", ["after-reduction", "at-once"])
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_an_interior_point_on_a_single_precision_whole_matrix_agrees_with_highs(highs_solutions, cid, switch,
                                                                                monkeypatch):
    """With the whole normal matrix factorised in single precision (its solves refined by conjugate gradients) up to
    the first reduced matrix, the interior point finds HiGHS's active set and forces; with single_mu above every μ,
    the whole matrix is analysed again in double precision at the first iteration, and no single factor is used."""
    settings = IPMSettings(reduce_min_unknowns=0, single_min_unknowns=0,
                           single_mu=np.inf if switch == "at-once" else 1e-4)
    precisions, doubles = [], []
    real_factor, real_double = PardisoFactor.factor, NormalEquations.double

    def factor(self, data=None):
        if self.mtype == 2:
            precisions.append(self.single)
        return real_factor(self, data)

    def double(self, threads=None):
        doubles.append(self.single)
        return real_double(self, threads)
    monkeypatch.setattr(PardisoFactor, "factor", factor)  # spies
    monkeypatch.setattr(NormalEquations, "double", double)
    ref = highs_solutions[cid, 2]
    sol = solve_ipm(ref.problem, settings=settings, progress=False)
    assert sol.success, sol.message
    assert sol.certificate.isostaticity.self_stress_free is True
    agree(ref, sol)
    kept = sol.trajectory["kept"]
    if switch == "at-once":
        assert doubles == [True] and not any(precisions)
    else:
        singles = int(np.sum(precisions[:np.argmax(kept < 1.0)]))
        assert precisions[0] and singles == np.argmax(kept < 1.0) >= 1  # single until the first reduction
        assert not any(precisions[singles:]) and doubles == []


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_a_single_precision_factor_that_loses_a_pivot_is_replaced_by_a_double_one(highs_solutions, cid, monkeypatch):
    """The whole matrix kept in single precision down to μ → 0 (no reduction, single_mu = 0): once the weights D
    spread beyond single precision's range its factor loses a pivot (the failure of walls hexagons p = 300 at
    μ ≈ 2·10⁻³, before their first reduced matrix); the interior point then factorises the same matrix in double
    precision and goes on to HiGHS's active set and forces. Without that recovery these solves stop failed."""
    settings = IPMSettings(reduce_min_unknowns=0, single_min_unknowns=0, reduce_min_drop=1.0, single_mu=0.0)
    precisions, doubles, lost = [], [], []
    real_factor, real_double = PardisoFactor.factor, NormalEquations.double

    def factor(self, data=None):
        if self.mtype != 2:
            return real_factor(self, data)
        precisions.append(self.single)
        try:
            return real_factor(self, data)
        except Exception:
            lost.append(self.single)
            raise

    def double(self, threads=None):
        doubles.append(self.single)
        return real_double(self, threads)
    monkeypatch.setattr(PardisoFactor, "factor", factor)  # spies
    monkeypatch.setattr(NormalEquations, "double", double)
    ref = highs_solutions[cid, 0]
    sol = solve_ipm(ref.problem, settings=settings, progress=False)
    assert sol.success, sol.message
    agree(ref, sol)
    assert lost and all(lost) and doubles == [True]  # single factors lost pivots, then one double analysis
    first_double = precisions.index(False)
    assert all(precisions[:first_double]) and not any(precisions[first_double:])


class _Declining:
    """An exact solver that declines every set: finish then certifies the iterate's own (f, U). It is a quick
    one (no least-norm point of the face is tried) and proves nothing."""

    quick, proved, pardiso = True, False, None

    def __call__(self, active, U0):
        return None, U0, "declined by the test"

    def independent_extension(self, active, candidates):
        return np.zeros(0, dtype=np.int64)


@pytest.mark.parametrize("later", ["exact", "none"])
def test_a_solution_certified_only_from_the_iterate_is_held_while_an_exact_one_may_follow(highs_solutions,
                                                                                         monkeypatch, later):
    """The first set sent to the exact solve is declined and its iterate certified at a loose tolerance (as an
    iterate within 1e-8 whose set carries a self-stress is): that Solution is held, not returned. The iteration
    goes on, and the exact solve of a later set is what comes out ("exact"); if every later finish fails
    ("none"), the held Solution is returned, its message saying that no exact set followed. (The dense rank
    test is switched off: it would prove this small set free of self-stress.)"""
    from forcechain import certificate
    monkeypatch.setattr(certificate, "RANK_TEST_MAX", 0)
    ref = highs_solutions["walls-hex", 2]
    real = policy.finish
    calls = []

    def patched(problem, **k):  # fault injection: the first exact solve declines
        calls.append(k["iterations"])
        if len(calls) == 1:
            return real(problem, **{**k, "exact": _Declining(), "tol": 1.0})
        sol = real(problem, **k)
        if later == "none":
            return dataclasses.replace(sol, status="failed")
        return sol
    monkeypatch.setattr(policy, "finish", patched)
    sol = solve_ipm(ref.problem, progress=False)
    assert len(calls) >= 2
    assert sol.success
    if later == "exact":
        assert sol.certificate.isostaticity.self_stress_free is True and sol.exact
        agree(ref, sol)
    else:
        assert sol.certificate.isostaticity.self_stress_free is not True and not sol.exact
        assert "declined by the test not used" in sol.message and "no exact set followed" in sol.message
        assert sol.iterations == calls[0]


#: Early thresholds loosened so that every iteration below μ = 1e-6 offers its set (as an early try).
EVERY_SET_EARLY = {"early_mu": 1e-6, "early_undecided": 1.0, "early_undecided_max": 10**9}


def test_after_a_failed_early_try_the_next_sets_wait_for_the_iteration_to_settle(highs_solutions, monkeypatch):
    """With the early thresholds loosened so that every iteration below μ = 1e-6 offers its set, the first (early,
    quick) try is made to fail: the sets of the iterations after it reach the exact solve only once the iteration
    has settled, thoroughly (no budget), and the answer is HiGHS's. Before, every unsettled iteration with a new
    set paid for another early try (at 10⁶ discs, one factorisation of about 100 s each)."""
    ref = highs_solutions["periodic-30x30", 2]
    real = policy.finish
    calls = []

    def patched(problem, **k):  # fault injection: the first try fails
        calls.append((k["iterations"], k.get("budget")))
        sol = real(problem, **k)
        return dataclasses.replace(sol, status="failed") if len(calls) == 1 else sol
    monkeypatch.setattr(policy, "finish", patched)
    sol = solve_ipm(ref.problem, progress=False, **EVERY_SET_EARLY)
    assert sol.success, sol.message
    agree(ref, sol)
    first, budget = calls[0]
    assert budget is not None, "the first try was not an early one"
    later = [b for it, b in calls if it > first]
    assert later and all(b is None for b in later), calls


@pytest.mark.parametrize("limit", ["below", "above"])
def test_a_sample_above_early_max_unknowns_offers_only_settled_sets(highs_solutions, monkeypatch, limit):
    """With the early thresholds loosened so that every iteration below μ = 1e-6 would offer its set, a sample below
    early_max_unknowns makes early (quick, budgeted) tries, and one above it (the limit lowered to its size) offers
    only settled sets, thoroughly; both give HiGHS's answer."""
    ref = highs_solutions["periodic-30x30", 2]
    limits = {"early_max_unknowns": ref.problem.n_dof} if limit == "above" else {}
    real = policy.finish
    budgets = []

    def patched(problem, **k):  # a spy
        budgets.append(k.get("budget"))
        return real(problem, **k)
    monkeypatch.setattr(policy, "finish", patched)
    sol = solve_ipm(ref.problem, progress=False, **EVERY_SET_EARLY, **limits)
    assert sol.success, sol.message
    agree(ref, sol)
    assert budgets
    if limit == "above":
        assert all(b is None for b in budgets), budgets
        traj = sol.trajectory
        # the set was offered once settled, by the threshold of large samples
        assert traj["undecided"][-1] == 0 or traj["mu"][-1] < IPMSettings().large_settle_mu
    else:
        assert budgets[0] is not None, "no early try below the limit"


@pytest.mark.parametrize("kw,match", [
    ({"max_iter": 0}, "max_iter = 0 must be an integer ≥ 1"),
    ({"step_factor": 1.5}, "step_factor = 1.5 must lie in"),
    ({"regularization": -1.0}, "regularization = -1.0 must be"),
    ({"decide_ratio": 0.5}, "decide_ratio = 0.5 must be > 1"),
    ({"correctors": -1}, "correctors = -1 must be an integer"),
    ({"proximal": -1e-8}, "proximal = -1e-08 must be a finite number ≥ 0"),
    ({"proximal": float("inf")}, "proximal = inf must be a finite number ≥ 0"),
    ({"backend": "mumps"}, "backend 'mumps' is unknown"),
])
def test_bad_options(kw, match):
    p = fc.assemble(fc.hexagon(4, seed=1), "pressure")
    with pytest.raises(InputError, match=match):
        solve_ipm(p, **kw)


def test_unknown_option_through_the_front_door():
    p = fc.assemble(fc.hexagon(4, seed=1), "pressure")
    with pytest.raises(InputError, match="method 'ipm' does not take these options"):
        fc.solve(p, method="ipm", alpha=3)


def test_progress_bar_on_request_only(capsys):
    """No bar with progress=False, nor with None on a solve of well under its 3 s delay (the postfix updates used to
    draw it at once); with True, the bar."""
    p = fc.assemble(fc.hexagon(9, seed=1), "walls")
    solve_ipm(p, progress=False)
    assert "ipm" not in capsys.readouterr().err
    solve_ipm(p)
    assert "ipm" not in capsys.readouterr().err
    solve_ipm(p, progress=True)
    assert "ipm hexagon p=9" in capsys.readouterr().err


def test_trajectory_records_the_iterations():
    sol = solve_ipm(fc.assemble(fc.hexagon(9, seed=2), "pressure", (1.0, 1.2, 0.1)), progress=False)
    t = sol.trajectory
    assert len(t["mu"]) == sol.iterations
    assert t["undecided"][-1] == 0
    assert t["mu"][-1] < 1e-3 * t["mu"][0]  # the duality measure has come down


# --------------------------------------------------------------------------- auto and its fallback


def test_auto_uses_ipm_above_the_threshold(highs_solutions):
    ref = highs_solutions["periodic-30x30", 0]
    assert ref.problem.n_contacts >= fc.solvers.AUTO_IPM_MIN_CONTACTS
    sol = fc.solve(ref.problem)
    assert sol.success and sol.method == "ipm"
    agree(ref, sol)


def test_auto_uses_highs_on_tiny_problems():
    p = fc.assemble(fc.hexagon(5, seed=1), "pressure")
    assert p.n_contacts < fc.solvers.AUTO_IPM_MIN_CONTACTS
    assert fc.solve(p).method == "highs-ds"
    # face settings alone (campaigns pass them) keep it there; other ipm options send it to ipm
    assert fc.solve(p, face={"resolve_max_discs": 0}).method == "highs-ds"
    assert fc.solve(p, max_iter=80, progress=False).method == "ipm"


def test_auto_falls_back_to_highs_and_says_so(highs_solutions):
    ref = highs_solutions["periodic-30x30", 1]
    failed = fc.solve(ref.problem, method="ipm", max_iter=2, progress=False)
    assert not failed.success and failed.status == "failed"
    sol = fc.solve(ref.problem, method="auto", max_iter=2, progress=False)
    assert sol.success and sol.method == "highs-ds"
    assert sol.message.startswith("auto: ipm not certified") and "fell back to highs-ds" in sol.message
    agree(ref, sol)


def test_auto_above_the_highs_size_retries_ipm_conservatively(highs_solutions):
    """Above AUTO_EXACT_FALLBACK_MAX_CONTACTS "auto" does not call HiGHS (hours at 10⁶ discs): it retries ipm with
    IPMSettings.conservative(), which lifts the failed solve's 2-iteration cap to 120."""
    ref = highs_solutions["periodic-30x30", 1]
    failed = fc.solve(ref.problem, method="ipm", max_iter=2, progress=False)
    assert not failed.success
    sol = fc.solvers.rescue(ref.problem, failed, options={"max_iter": 2, "progress": False}, highs_max_contacts=0)
    assert sol.success and sol.exact and sol.method == "ipm"
    assert sol.message.startswith("auto: ipm not certified") and "fell back to ipm with conservative settings" in sol.message
    assert sol.solve_seconds > failed.solve_seconds
    agree(ref, sol)
    # a first answer that is already better is kept, and the message says the retry did no better
    same = fc.solvers.rescue(ref.problem, sol, options={"max_iter": 2, "progress": False}, highs_max_contacts=0)
    assert same.force is sol.force and "did no better" in same.message


def test_conservative_settings_drop_the_shortcuts():
    s = fc.solvers.IPMSettings(max_iter=30, threads=1).conservative()
    assert s.max_iter == 120 and s.threads == 1 and s.history_sets == 8 and s.after_fail_iterations == 20
    for dim in (2, 3):
        assert s.single_from(dim) > 10 ** 12 and s.reduce_from(dim) > 10 ** 12


# --------------------------------------------------------------------------- load sweeps


def test_biaxial_stresses_are_the_papers_seven():
    st = np.array(biaxial_stresses())
    assert st.shape == (7, 3)
    np.testing.assert_allclose(st[:, 0] + st[:, 1], 2.0)
    np.testing.assert_allclose(st[:, 0] / st[:, 1], [0.361, 0.5, 2 / 3, 1.0, np.sqrt(3.0), 3.0, 10.0])
    assert np.all(st[:, 2] == 0)


# the periodic sweep (seven loads at 900 discs, ~20 s) runs with -m validation: the default suite's 10 minutes
@pytest.mark.parametrize("bc,make", [pytest.param(*CASES[0], marks=pytest.mark.validation, id="periodic-30x30"),
                                     pytest.param(*CASES[2], id="walls-hex")])
def test_sweep_equals_cold_solves(bc, make):
    """The paper's seven loads, and a fine sweep (which takes the warm-start path), equal cold solves."""
    s = make(5)
    fine = [(1.0 + 0.04 * i, 1.0, 0.02 * i) for i in range(3)]
    for stresses in (biaxial_stresses(), fine):
        sweep = fc.solve_load_sweep(s, bc, stresses, progress=False)
        assert len(sweep) == len(stresses)
        for st, sol in zip(stresses, sweep):
            assert sol.success, sol.message
            np.testing.assert_allclose(sol.problem.stress, st)
            np.testing.assert_allclose(sol.stress, st, atol=1e-10)
            cold = fc.solve(fc.assemble(s, bc, st), method="highs-ds")
            agree(cold, sol)
    assert all("warm start" in sol.message for sol in sweep[1:])


def test_sweep_with_another_method_is_cold():
    s = fc.hexagon(6, seed=3)
    sweep = fc.solve_load_sweep(s, "pressure", [(1, 1, 0), (1.2, 0.8, 0)], method="highs-ds")
    assert [x.method for x in sweep] == ["highs-ds", "highs-ds"]
    with pytest.raises(InputError, match="stresses is empty"):
        fc.solve_load_sweep(s, "pressure", [])
    with pytest.raises(InputError, match="do not pass them"):
        fc.solve_load_sweep(s, "pressure", [(1, 1, 0)], start=None)


def test_unsustainable_load_in_a_sweep_is_an_error():
    with pytest.raises(fc.UnsustainableLoadError, match="eq. 11"):
        fc.solve_load_sweep(fc.hexagon(6, seed=3), "pressure", [(1, 1, 0), (0.1, 1.0, 0)])


@pytest.mark.validation
def test_paper_scale_cell_agrees_with_highs():
    """n = 12 544 (the paper's largest sample): ipm equals HiGHS dual simplex (HiGHS takes minutes)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = fc.assemble(fc.periodic_cell(112, 112, seed=1), "periodic")
    ref = fc.solve(p, method="highs-ds").raise_for_status()
    sol = fc.solve(p, method="ipm", progress=False).raise_for_status()
    agree(ref, sol)


@pytest.mark.validation
@pytest.mark.parametrize("stress", [(1.0, 1.0, 0.0), (1.5, 0.5, 0.2)], ids=["isotropic", "sheared"])
def test_a_cell_above_the_reduction_size_finds_the_set_of_the_whole_normal_matrix(stress):
    """250 × 250 (1.25e5 unknowns, above REDUCE_MIN_UNKNOWNS): the interior point on reduced normal matrices and on
    the whole one find the same exactly certified set and forces (HiGHS would take too long here)."""
    assert 2 * 250 * 250 >= IPMSettings().reduce_min_unknowns
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = fc.assemble(fc.periodic_cell(250, 250, seed=3), "periodic", stress)
    red = solve_ipm(p, progress=False).raise_for_status()
    assert red.trajectory["kept"].min() < 0.6
    whole = solve_ipm(p, progress=False, reduce_min_unknowns=10**12).raise_for_status()
    assert whole.trajectory["kept"].min() == 1.0
    for sol in (red, whole):
        assert sol.certificate.isostaticity.self_stress_free is True
    agree(whole, red)


@pytest.mark.validation
def test_a_whole_closed_row_under_sigma_ratio_10_is_resolved_by_the_proximal_term():
    """Periodic 112 × 112 (seed 2) under σ11/σ22 = 10: HiGHS's optimum holds a whole row of direction 1. With the
    proximal term (the default) the interior point's set is HiGHS's, certified, with HiGHS's forces; without it
    (proximal=0) the row's slide is lost in the normal equations, the primal residual stalls near 1e-6 and
    the interior point's sets fail their certificate."""
    p = fc.assemble(fc.periodic_cell(112, 112, alpha=0.01, seed=2), "periodic", tuple(biaxial_stresses()[6]))
    ref = fc.solve(p, method="highs-ds")
    assert ref.success, ref.message
    assert [len(d) for d in complete_lines(p, np.nonzero(ref.active)[0])] == [1, 0, 0]
    sol = solve_ipm(p)
    assert sol.success, sol.message
    agree(sol, ref)
    bare = solve_ipm(p, proximal=0.0)
    assert not bare.success and max(bare.trajectory["primal"][-5:]) > 1e-7


@pytest.mark.validation
def test_walls_hexagon_whose_final_set_drops_a_weak_structure_is_certified():
    """Walls hexagon p = 40, seed 1: the interior point's last sets miss a weak structure (12 contacts of
    2e-4 f_s) that its sets at μ ≈ 1e-7 had; the replay of those sets and the U-only mending give HiGHS's
    solution (an interior point without the replay failed on this sample and fell back to HiGHS)."""
    p = fc.assemble(fc.hexagon(40, seed=1), "walls")
    ref = fc.solve(p, method="highs-ds").raise_for_status()
    sol = fc.solve(p, method="ipm", progress=False).raise_for_status()
    agree(ref, sol)


@pytest.mark.validation
def test_an_early_set_with_a_self_stress_does_not_send_the_earlier_sets_to_the_exact_solve(monkeypatch):
    """Periodic 160×160, seed 1: the early set of iteration 23 (101 undecided) carries a self-stress. The sets of
    the iterations before are not tried until the iteration settles (trying each costs 1.75 s): one failed set,
    then iteration 24's certifies."""
    calls = []
    real = policy.finish
    monkeypatch.setattr(policy, "finish", lambda problem, **k: calls.append(k["iterations"]) or real(problem, **k))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = fc.assemble(fc.periodic_cell(160, 160, alpha=0.01, seed=1), "periodic")
    sol = fc.solve(p, method="ipm", progress=False).raise_for_status()
    assert sol.certificate.worst <= 1e-8 and sol.method == "ipm"
    assert len(calls) <= 2, f"{len(calls)} sets sent to the exact solve, at iterations {calls}"
    assert "that of iteration" not in sol.message


@pytest.mark.validation
def test_set_missing_a_weak_chain_is_certified_through_its_undecided_contacts():
    """Periodic 112×112 cell, seed 1, σ11/σ22 = 3 (the paper's sixth biaxial load): the set of iteration 21
    misses a chain of two contacts of 4.6e-5 f_s (equilibrium residual 1.2e-8, just above tolerance) that the
    mending rounds do not find; the set widened by the iteration's undecided contacts gives HiGHS's solution
    (without the widening the interior point ran to its 80-iteration cap and the sweep fell back to HiGHS)."""
    p = fc.assemble(fc.periodic_cell(112, 112, alpha=0.01, seed=1), "periodic", biaxial_stresses()[5])
    sol = fc.solve(p, method="ipm", progress=False).raise_for_status()
    ref = fc.solve(p, method="highs-ds").raise_for_status()
    agree(ref, sol)


def test_the_highs_fall_back_keeps_the_face_settings():
    """auto's HiGHS fall-back examines the face with the face settings the first solve was given: with the region
    LPs off (range_max_discs = 0) a pressure hexagon's strain range is left to the front door's re-solves."""
    p = fc.assemble(fc.hexagon(12, seed=1), "pressure")
    face = {"range_max_discs": 0, "resolve_max_discs": 0}
    failed = fc.solve(p, method="ipm", max_iter=2, progress=False, face=face)
    sol = fc.solvers.rescue(p, failed, options={"max_iter": 2, "face": face})
    assert sol.method == "highs-ds" and sol.success and sol.strain_pending is not None
    assert fc.solvers.rescue(p, failed, options={"max_iter": 2}).strain_pending is None
