"""Solutions: certificate, the identities of docs/theory.md, "Identities that hold sample by sample", two HiGHS
algorithms, invariances, a hand-solved case."""
import dataclasses
import re
import warnings

import numpy as np
import pytest

import forcechain as fc
from forcechain.mechanics import SQRT3, lambdas_from_strain
from forcechain.solvers.settings import RepairSettings

from conftest import CASE_IDS, CASES, solve_ok

STRESSES = [(1.0, 1.0, 0.0), (1.5, 0.8, 0.2)]


@pytest.fixture(scope="module")
def solved():
    out = {}
    for (bc, make), cid in zip(CASES, CASE_IDS):
        for k, st in enumerate(STRESSES):
            out[cid, k] = solve_ok(make(11), bc, st)
    return out


@pytest.mark.parametrize("cid", CASE_IDS)
@pytest.mark.parametrize("k", range(len(STRESSES)))
def test_identities(solved, cid, k):
    sol = solved[cid, k]
    p = sol.problem
    c = sol.certificate
    assert c.ok and c.worst <= 1e-8
    f, h = sol.force, sol.gap
    hs, fs = p.gap_scale, p.force_scale
    # primal/dual feasibility, complementarity, strong duality
    assert f.min() >= -1e-10 * fs and h.min() >= -1e-10 * hs
    assert np.max(f * h) <= 1e-10 * fs * hs
    np.testing.assert_allclose(p.F @ sol.U, p.h0 @ f, rtol=1e-10)
    np.testing.assert_allclose(p.G.T @ f, p.F, atol=1e-10 * max(fs, np.abs(p.F).max()))
    # eq. 3 returns the imposed stress
    np.testing.assert_allclose(sol.stress, STRESSES[k], atol=1e-10)
    # direction sums Σ_{C_k} f = (N/3) F_k (eq. 5)
    sums = np.bincount(p.contact_dir - 1, weights=f, minlength=3)
    np.testing.assert_allclose(sums, p.n_contacts / 3 * fc.direction_forces_from_stress(STRESSES[k]), rtol=1e-10)
    np.testing.assert_allclose(sol.direction_force, p.direction_force_target, rtol=1e-10)
    # active by force, and active contacts are closed
    assert np.all(f[~sol.active] <= 1e-9 * fs)
    assert np.all(np.abs(h[sol.active]) <= 1e-9 * hs)
    iso = c.isostaticity
    assert iso.n_active == sol.n_active
    assert iso.self_stress_free is True
    assert iso.dof_balance <= 0  # a positive balance would be a self-stress


@pytest.mark.parametrize("cid", [c for c in CASE_IDS if not c.startswith("pressure")])
def test_strain_is_lambda_for_strain_bcs(solved, cid):
    """Periodic and walls: λ_k = n_k·ε·n_k exactly (fluctuations cancel in each C_k), so eq. 7 returns ε."""
    sol = solved[cid, 1]
    np.testing.assert_allclose(sol.lambdas, lambdas_from_strain(sol.strain), rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(fc.strain_from_lambdas(sol.lambdas), sol.strain, rtol=1e-9, atol=1e-14)


def test_periodic_gap_sum_and_lambda_bound(solved):
    sol = solved["periodic-40x40", 0]
    p, s = sol.problem, sol.problem.sample
    e = sol.strain
    np.testing.assert_allclose(sol.gap.sum(), 3 * s.n_discs * s.spacing * (s.delta.mean() - (e[0] + e[1]) / 2), rtol=1e-9)
    assert np.all(sol.lambdas <= s.alpha / 2)
    # isotropic: the work is F·U = A σ:ε
    np.testing.assert_allclose(sol.work, p.area * (e[0] + e[1]), rtol=1e-10)


@pytest.mark.parametrize("bc,make", CASES, ids=CASE_IDS)
def test_simplex_and_interior_point_agree(bc, make):
    s = make(5)
    a = solve_ok(s, bc, (1.2, 0.9, 0.1), method="highs-ds")
    b = solve_ok(s, bc, (1.2, 0.9, 0.1), method="highs-ipm")
    np.testing.assert_array_equal(a.active, b.active)
    np.testing.assert_allclose(a.force, b.force, rtol=1e-8, atol=1e-10 * a.problem.force_scale)
    np.testing.assert_allclose(a.work, b.work, rtol=1e-10)
    if bc != "pressure":  # with a free boundary ε is not unique (docs/theory.md, "Pitfalls")
        np.testing.assert_allclose(a.strain, b.strain, rtol=1e-6, atol=1e-12)


@pytest.mark.parametrize("bc,make", CASES[:2] + CASES[4:], ids=[CASE_IDS[0], CASE_IDS[1], CASE_IDS[4]])
def test_invariance_under_alpha_and_load_magnitude(bc, make):
    s = make(3)
    base = solve_ok(s, bc)
    scaled_d = solve_ok(s.with_delta(s.delta * 3.0), bc)
    np.testing.assert_array_equal(base.active, scaled_d.active)
    np.testing.assert_allclose(scaled_d.force, base.force, rtol=1e-8, atol=1e-12)
    if bc != "pressure":
        np.testing.assert_allclose(scaled_d.strain, 3.0 * base.strain, rtol=1e-8)
    loud = solve_ok(s, bc, (7.0, 7.0, 0.0))
    np.testing.assert_array_equal(base.active, loud.active)
    np.testing.assert_allclose(loud.force, 7.0 * base.force, rtol=1e-8, atol=1e-12)
    if bc != "pressure":
        np.testing.assert_allclose(loud.strain, base.strain, rtol=1e-8)


def test_periodic_translation_invariance():
    """Shifting the numbering by two rows and one column is the same packing: same forces, same strain."""
    nx, ny = 30, 30
    s = fc.periodic_cell(nx, ny, seed=4)
    r, c = np.divmod(np.arange(nx * ny), nx)
    src = ((r + 2) % ny) * nx + (c + 1) % nx   # new disc (c, r) is old disc (c+1, r+2)
    t = fc.periodic_cell(nx, ny, delta=s.delta[src])
    a, b = solve_ok(s, "periodic"), solve_ok(t, "periodic")
    np.testing.assert_allclose(b.strain, a.strain, rtol=1e-9)
    np.testing.assert_allclose(np.sort(b.force), np.sort(a.force), rtol=1e-8, atol=1e-12)
    assert a.n_active == b.n_active


def test_hand_solved_single_inner_disc():
    """Hexagon p=2 with walls: one inner disc, six contacts. By hand (see docstring of this test's module):

    direction sums fix f(+k) + f(−k) = 2F with F = aP/√3; the disc balance leaves one parameter t with
    f(±k) = F ± (sign_k) t/2 ... the optimum is one of the two 120° triples {+n2, −n1, −n3} or
    {−n2, +n1, +n3}, whichever has the smaller Σ h0, each force 2F = 2aP/√3.
    """
    rng = np.random.default_rng(12)
    P = 2.5
    for _ in range(5):
        s = fc.hexagon(2, delta=rng.uniform(0, 0.02, 7))
        sol = solve_ok(s, "walls", (P, P, 0.0))
        p = sol.problem
        c = 3  # the centre disc is index 3 (row 1 holds 3 discs: 2, 3, 4)
        assert not s.perimeter[c] and s.perimeter.sum() == 6
        plus = {k: np.nonzero((p.contact_i == c) & (p.contact_dir == k))[0][0] for k in (1, 2, 3)}
        minus = {k: np.nonzero((p.contact_j == c) & (p.contact_dir == k))[0][0] for k in (1, 2, 3)}
        A = [plus[2], minus[1], minus[3]]
        B = [minus[2], plus[1], plus[3]]
        win = A if p.h0[A].sum() < p.h0[B].sum() else B
        expect = np.zeros(6)
        expect[win] = 2 * P / SQRT3
        np.testing.assert_allclose(sol.force, expect, atol=1e-12)
        np.testing.assert_allclose(sol.work, 2 * P / SQRT3 * p.h0[win].sum(), rtol=1e-12)
        assert sol.n_active == 3


def test_uncertified_is_reported_failed():
    sol = fc.solve(fc.assemble(fc.hexagon(6, seed=1), "pressure"), method="highs-ds", tol=1e-300)
    assert not sol.success and sol.status == "failed"
    assert "certificate fails" in sol.message
    with pytest.raises(fc.CertificateError, match="not certified"):
        sol.raise_for_status()


def test_unknown_method_and_option():
    p = fc.assemble(fc.hexagon(3, seed=1), "pressure")
    with pytest.raises(fc.InputError, match="method 'simplex' is unknown: use one of auto"):
        fc.solve(p, method="simplex")
    with pytest.raises(fc.InputError, match="does not take these options"):
        fc.solve(p, method="highs-ds", bogus=1)


def test_io_roundtrip_recertifies(tmp_path):
    sol = solve_ok(fc.hexagon(7, seed=2), "walls", (1.0, 0.6, 0.1))
    path = fc.io.write_solution(sol, tmp_path / "s.h5")
    back = fc.io.load_solution(path)
    assert back.certificate.ok
    np.testing.assert_array_equal(back.force, sol.force)
    np.testing.assert_allclose(back.strain, sol.strain)
    assert fc.io.is_complete(path)


@pytest.mark.parametrize(("bc", "make"), CASES, ids=CASE_IDS)
def test_exact_solve_of_a_set_missing_a_contact_is_least_squares_and_repaired(bc, make):
    """Drop one force-carrying contact from C*: the exact solve says the load is not carried (its forces
    are the least-squares answer, with a residual), and the repair rounds bring back C* exactly."""
    from forcechain.certificate import certify
    from forcechain.solvers.exact import exact_on_active_set, repair_rounds
    ref = solve_ok(make(3), bc)
    p = ref.problem
    idx = np.nonzero(ref.active)[0]
    drop = idx[np.argmax(ref.force[idx])]  # the strongest contact: its loss is never a rounding matter
    wrong = ref.active.copy()
    wrong[drop] = False
    f1, U1, msg = exact_on_active_set(p, wrong, ref.U)
    assert f1 is not None, msg
    cert = certify(p, f1, U1, wrong)
    assert not cert.ok and cert.equilibrium > 1e-6
    if "Cholesky" in msg:
        assert "not carried" in msg
    for a2, f2, U2, msg2 in repair_rounds(p, wrong, f1, U1):
        if certify(p, f2, U2, a2).ok and not (a2 & (f2 <= 1e-9 * p.force_scale)).any():
            break
    else:
        pytest.fail("repair_rounds did not mend a set missing one contact")
    np.testing.assert_array_equal(a2, ref.active)
    np.testing.assert_allclose(f2, ref.force, rtol=1e-8, atol=1e-10 * p.force_scale)
    assert "mended" in msg2


def test_progress_is_a_front_door_option(capsys):
    """progress= reaches the methods that report progress and is ignored by HiGHS (no error, same answer)."""
    p = fc.assemble(fc.periodic_cell(16, 16, seed=2), "periodic")  # 768 contacts: below AUTO_IPM_MIN_CONTACTS
    a = fc.solve(p, method="highs-ds", progress=False)
    b = fc.solve(p, method="auto", progress=False)  # small: auto still picks HiGHS
    c = fc.solve(p, method="ipm", progress=False)
    assert a.success and b.success and c.success
    assert b.method == "highs-ds"
    np.testing.assert_array_equal(a.active, c.active)
    assert "ipm" not in capsys.readouterr().err


@pytest.mark.parametrize(("bc", "make"), CASES, ids=CASE_IDS)
def test_right_set_with_overlapping_U_is_mended_without_changing_the_set(bc, make):
    """U is not unique on C*: from a displacement field off by noise of 1e-3 h_s (as an interior point's), the
    exact solve closes C* but leaves open contacts overlapping (its minimum-norm correction keeps U's motions
    along the mechanisms of C*); the repair rounds close those as constraints on U only and certify C* with
    its forces unchanged (3–5 rounds on the five cases)."""
    from forcechain.certificate import certify
    from forcechain.solvers.exact import exact_on_active_set, repair_rounds
    ref = solve_ok(make(4), bc)
    p = ref.problem
    U0 = ref.U + 1e-3 * p.gap_scale * np.random.default_rng(11).standard_normal(p.n_dof)
    f1, U1, msg = exact_on_active_set(p, ref.active, U0)
    cert = certify(p, f1, U1, ref.active)
    assert not cert.ok and cert.most_negative_gap > 1e-6 and cert.equilibrium < 1e-12
    for a2, f2, U2, msg2 in repair_rounds(p, ref.active, f1, U1):
        if certify(p, f2, U2, a2).ok:
            break
    else:
        pytest.fail("repair_rounds did not open the overlapping contacts")
    np.testing.assert_array_equal(a2, ref.active)
    np.testing.assert_array_equal(f2, f1)
    assert "overlapping contact" in msg2


def _straight_chains(problem, active, force, min_len):
    """Chains of C (a held disc, then discs with exactly two contacts of C on one lattice line and no load,
    then a held disc) of at least min_len contacts, weakest first: a list of contact index arrays."""
    from forcechain.certificate import active_structure
    n = problem.sample.n_discs
    ci, cj, cd = problem.contact_i, problem.contact_j, problem.contact_dir.astype(int)
    st = active_structure(problem, active)  # the certificate's chain discs: two contacts of C, one line
    dd = problem.disc_dof
    own = (dd >= 0).all(axis=1)
    loaded = np.zeros(n, dtype=bool)
    loaded[own] = (np.abs(problem.F[dd[own]]) > 0).any(axis=1)
    free = st["line"] & (st["total"] == 2) & ~loaded & own
    by = np.full((n, 4), -1)
    by[ci, cd] = np.arange(problem.n_contacts)
    out = []
    for c in np.nonzero(active & ~free[ci] & free[cj])[0]:
        chain = [c]
        while free[cj[chain[-1]]]:
            k = by[cj[chain[-1]], cd[c]]
            if k < 0 or not active[k]:
                break
            chain.append(k)
        if not free[cj[chain[-1]]] and len(chain) >= min_len:
            out.append(np.array(chain))
    return sorted(out, key=lambda ch: force[ch[0]])


@pytest.mark.parametrize(("bc", "sample", "stress"), [
    ("periodic", lambda: fc.periodic_cell(40, 40, seed=1), (1.0, 1.0, 0.0)),
    ("periodic", lambda: fc.periodic_cell(40, 40, seed=2), (1.5, 0.5, 0.2)),
    ("walls", lambda: fc.rectangle(30, 30, seed=1), (1.6, 0.4, 0.2)),
    ("pressure", lambda: fc.rectangle(30, 30, seed=1), (1.0, 1.0, 0.0)),
], ids=["periodic", "periodic-sheared", "walls-sheared", "pressure"])
def test_repair_rounds_bring_back_a_missing_straight_chain_in_one_round(bc, sample, stress):
    """Drop a straight chain of C* (free discs squeezed between two held ones): its free discs carry no force
    and no load in the set without it, so the ratio test counts the chain as one candidate (Σ gap over Σ rate)
    and not its contacts one by one, along the set's true mechanism (the strain part of the least-squares
    residual refitted, so that G_C v = 0). The first round brings back exactly C* (measured on 112×112 cells:
    12 of 12 chains; 1 of 12 by the former ratio test)."""
    from forcechain.certificate import certify
    from forcechain.solvers import exact as fz
    from forcechain.solvers.exact.repair import residual_mechanism
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = fc.assemble(sample(), bc, stress)
    ref = fc.solve(p, method="ipm", progress=False).raise_for_status()  # U as an interior point leaves it
    chains = _straight_chains(p, ref.active, ref.force, 3)
    assert chains
    for chain in chains[:3]:
        wrong = ref.active.copy()
        wrong[chain] = False
        f1, U1, _ = fz.exact_on_active_set(p, wrong, ref.U)
        assert not certify(p, f1, U1, wrong).ok
        a2, f2, U2, msg = next(fz.repair_rounds(p, wrong, f1, U1))
        assert certify(p, f2, U2, a2).ok, msg
        np.testing.assert_array_equal(a2, ref.active)
        np.testing.assert_allclose(f2, ref.force, rtol=1e-8, atol=1e-10 * p.force_scale)
    # the mechanism: G_C v = 0 to rounding, and the load does work along it
    v = residual_mechanism(p, wrong, p.F - p.G.T @ f1)
    Gc = p.G[np.nonzero(wrong)[0]]
    assert np.abs(Gc @ v).max() <= 1e-8 * np.abs(Gc).max() * np.abs(v).max()
    assert p.F @ v > 0


def test_repair_rounds_give_up_on_a_set_whose_residual_the_added_contacts_do_not_move():
    """Drop a weak structure of 5 contacts of equal force between loaded boundary discs from C* of a pressure
    block: its contacts close first along the residual mechanism, but one by one (1, 2, 4 a round, one of them
    at rate ~0), and until all are back the least-squares residual stays put; the rounds stop after
    ``stalls`` of them instead of spending their whole budget (each round: one factorisation) when the set
    is large (``stall_min_contacts``, lowered here to apply to this block)."""
    from forcechain.solvers import exact as fz
    from forcechain.solvers.exact.repair import residual_mechanism
    ref = solve_ok(fc.rectangle(16, 18, seed=3), "pressure")
    p = ref.problem
    idx = np.nonzero(ref.active)[0]
    vals, inv, cnt = np.unique(np.round(ref.force[idx] / p.force_scale, 12), return_inverse=True, return_counts=True)
    chains = np.nonzero(cnt >= 4)[0]
    drop = idx[inv == chains[np.argmin(vals[chains])]]  # the weakest chain
    wrong = ref.active.copy()
    wrong[drop] = False
    f1, U1, _ = fz.exact_on_active_set(p, wrong, ref.U)
    scale = p.equilibrium_scale

    def residual(f):
        return float(np.max(np.abs(p.F - p.G.T @ f) / scale))
    r0 = residual(f1)
    assert r0 > 1e-6
    st = RepairSettings(stall_min_contacts=0)
    rounds = list(fz.repair_rounds(p, wrong, f1, U1, settings=st))
    assert len(rounds) == st.stalls
    assert all(abs(residual(f) / r0 - 1) < 1 - st.progress for _, f, _, _ in rounds)
    patient = dataclasses.replace(st, stalls=99)
    assert len(list(fz.repair_rounds(p, wrong, f1, U1, settings=patient))) > st.stalls  # the rule stopped them
    small = RepairSettings(stall_min_contacts=p.n_contacts)
    assert len(list(fz.repair_rounds(p, wrong, f1, U1, settings=small))) > st.stalls  # a small set keeps its budget


def test_repair_rounds_mend_a_set_that_is_within_the_tolerance_but_not_exact():
    """A set missing its weakest contact carries the load only to the least-squares residual that contact
    leaves. With the carried threshold raised above that residual (as a 3e-9 residual is below the
    certificate's 1e-8), the rounds still add contacts along the residual mechanism, leave out those that
    end without force, and reach C* with its forces; before, such a set was given up at once."""
    from forcechain.solvers import exact as fz
    ref = solve_ok(fc.hexagon(9, seed=2), "pressure", (1.0, 0.7, 0.1))
    p = ref.problem
    idx = np.nonzero(ref.active)[0]
    wrong = ref.active.copy()
    wrong[idx[np.argmin(ref.force[idx])]] = False
    f1, U1, _ = fz.exact_on_active_set(p, wrong, ref.U)
    res = float(np.max(np.abs(p.F - p.G.T @ f1) / p.equilibrium_scale))
    assert res > RepairSettings().exact_rtol
    loose = RepairSettings(carried_rtol=10 * res)
    hits = [(a, f) for a, f, _, _ in fz.repair_rounds(p, wrong, f1, U1, settings=loose) if np.array_equal(a, ref.active)]
    assert hits, "the rounds never reached C*"
    np.testing.assert_allclose(hits[0][1], ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)


def _rattlers(problem, active):
    """Movable discs with no contact of C: the certificate's own definition (certificate.active_structure)."""
    from forcechain.certificate import active_structure
    st = active_structure(problem, active)
    return st["movable"] & (st["total"] == 0)


@pytest.mark.parametrize("bc,sample", [("periodic", fc.periodic_cell(24, 24, seed=4)),
                                       ("walls", fc.hexagon(8, seed=4)), ("pressure", fc.hexagon(8, seed=4))],
                         ids=["periodic", "walls-hex", "pressure-hex"])
def test_a_certified_set_leaves_out_its_closed_contacts_without_force(bc, sample):
    """C* plus, for three rattlers, the rattler's contact of smallest gap, given to the shared ending with
    HiGHS's U moved so as to close those three (each rattler slid by that gap along the contact's normal,
    which opens none of its other contacts): the exact solve keeps U, the three carry no force (nothing
    else holds a rattler), and the certified solution has C* as its active set, HiGHS's forces, and says
    how many contacts it left out. Before, the three stayed in the active set with forces ~1e-19 f_s."""
    from forcechain.solvers.finish import finish
    ref = solve_ok(sample, bc)
    p = ref.problem
    U0, extra = _close_rattler_contacts(p, ref.active, ref.U)
    assert np.abs((p.h0 - p.G @ U0)[extra]).max() < 1e-12 * p.gap_scale and (p.h0 - p.G @ U0).min() > -1e-12 * p.gap_scale
    wrong = ref.active.copy()
    wrong[extra] = True
    sol = finish(p, force=ref.force, U=U0, method="test", version="test", what="test", t0=0.0, iterations=0,
                 active=wrong)
    assert sol.success, sol.message
    assert "3 closed contact(s) without force left out" in sol.message
    np.testing.assert_array_equal(sol.active, ref.active)
    np.testing.assert_allclose(sol.force, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)


def _close_rattler_contacts(p, active, U, k=3):
    """U with k rattlers each slid by its smallest gap along that contact's normal (closing it and opening
    none of its other contacts); the k contacts so closed."""
    ci, cj = p.contact_i, p.contact_j
    rattler = _rattlers(p, active) & np.all(p.disc_dof >= 0, axis=1)
    gap = p.h0 - p.G @ U
    U0 = U.copy()
    extra = []
    for r in np.nonzero(rattler)[0][:k]:
        mine = np.nonzero((ci == r) | (cj == r))[0]
        c = mine[np.argmin(gap[mine])]
        U0[p.disc_dof[r]] += (1.0 if ci[c] == r else -1.0) * gap[c] * p.normal[c]
        extra.append(c)
    assert len(extra) == k
    return U0, extra


@pytest.mark.parametrize("bc,sample", [("periodic", fc.periodic_cell(24, 24, seed=4)),
                                       ("walls", fc.hexagon(8, seed=4)), ("pressure", fc.hexagon(8, seed=4))],
                         ids=["periodic", "walls-hex", "pressure-hex"])
def test_a_mended_set_leaves_out_its_closed_contacts_without_force_in_the_same_round(bc, sample):
    """C* without its strongest contact, plus three closed contacts to rattlers: the exact solve leaves the load
    uncarried, a mending round brings the strongest contact back, and its set is certified with the three (and
    any other closed contact without force) left out in that round (before, a round result holding contacts
    without force was skipped, and a later round had to drop them). The status hook of the shared ending hears
    of the exact solve and of the mending."""
    from forcechain.solvers.finish import finish
    ref = solve_ok(sample, bc)
    p = ref.problem
    U0, extra = _close_rattler_contacts(p, ref.active, ref.U)
    idx = np.nonzero(ref.active)[0]
    wrong = ref.active.copy()
    wrong[idx[np.argmax(ref.force[idx])]] = False
    wrong[extra] = True
    status = []
    sol = finish(p, force=ref.force, U=U0, method="test", version="test", what="test", t0=0.0, iterations=0,
                 active=wrong, report=status.append)
    assert sol.success, sol.message
    left = re.search(r"mended in \d+ round\(s\) \((\d+) closed contact\(s\) without force left out\)", sol.message)
    assert left and int(left.group(1)) >= 3, sol.message
    np.testing.assert_array_equal(sol.active, ref.active)
    np.testing.assert_allclose(sol.force, ref.force, rtol=1e-8, atol=1e-10 * p.force_scale)
    assert status[0] == f"exact solve on {int(wrong.sum())} contacts"
    assert status[1].startswith("mending the set (worst residual ")


def test_a_finish_on_a_budget_starts_no_mending_round_once_it_is_spent():
    """The same wrong set (C* of a walls hexagon without its strongest contact) certified three ways: without a
    budget the mending rounds bring back C*; with a budget of 0 s no round is run and the result is marked
    failed, with a message that says why; with a generous budget the rounds run as without one."""
    from forcechain.solvers.finish import finish
    ref = solve_ok(fc.hexagon(8, seed=4), "walls")
    p = ref.problem
    idx = np.nonzero(ref.active)[0]
    wrong = ref.active.copy()
    wrong[idx[np.argmax(ref.force[idx])]] = False
    args = dict(force=np.where(wrong, ref.force, 0.0), U=ref.U, method="test", version="test", what="test", t0=0.0,
                iterations=0)
    status = []
    spent = finish(p, **args, active=wrong, budget=0.0, report=status.append)
    assert not spent.success and spent.status == "failed"
    assert "mending stopped after 0 round(s), its budget of 0 s spent" in spent.message
    assert status == [f"exact solve on {int(wrong.sum())} contacts"]
    for budget in (None, 1e6):
        sol = finish(p, **args, active=wrong, budget=budget)
        assert sol.success and "mended in" in sol.message, sol.message
        np.testing.assert_array_equal(sol.active, ref.active)


@pytest.mark.parametrize(("bc", "sample", "stress"), [
    ("periodic", fc.periodic_cell(24, 24, alpha=0.01, seed=3), (1.0, 1.0, 0.0)),
    ("walls", fc.hexagon(9, seed=2), (1.2, 0.8, 0.1)),
    ("pressure", fc.hexagon(9, seed=2), (1.0, 0.7, 0.1)),
], ids=["periodic", "walls-hexagon", "pressure-hexagon"])
def test_repair_rounds_drop_forceless_contacts_and_close_overlaps_when_the_load_is_not_carried_to_rounding(
        bc, sample, stress):
    """The state the 10⁶-disc interior point's set reached: C carries the load within the tolerance but not to
    rounding, some of its contacts carry no force, and U overlaps open contacts. Here C* plus six contacts
    from a held disc to a rattler (one per rattler: no force, no self-stress), solved from U off by 1e-3 h_s,
    with exact_rtol at 0 so that rounding counts as "not exact" (at 10⁶ the residual stayed at 5e-9). The
    forceless contacts must leave C with the forces kept, and the overlaps be closed on U alone; swapping them
    for the overlapping contacts instead cycled (8–180 contacts without force in every round, never
    certified). The pressure hexagon also needs a close round that, when those closed before close a
    self-stress with C, closes the present overlaps alone."""
    from forcechain.certificate import certify
    from forcechain.solution import ACTIVE_RTOL
    from forcechain.solvers import exact as fz
    strict = RepairSettings(exact_rtol=0.0)
    ref = solve_ok(sample, bc, stress)
    p = ref.problem
    ci, cj = p.contact_i, p.contact_j
    rattler = _rattlers(p, ref.active)
    cand = np.nonzero(~ref.active & (rattler[ci] ^ rattler[cj]))[0]
    _, first = np.unique(np.where(rattler[ci[cand]], ci[cand], cj[cand]), return_index=True)
    extra = cand[first][:6]
    assert extra.size == 6
    wrong = ref.active.copy()
    wrong[extra] = True
    U0 = ref.U + 1e-3 * p.gap_scale * np.random.default_rng(11).standard_normal(p.n_dof)
    f1, U1, _ = fz.exact_on_active_set(p, wrong, U0)
    assert np.all(np.abs(f1[extra]) <= ACTIVE_RTOL * p.force_scale)
    kept = np.where(wrong & ~ref.active, 0.0, f1)
    for a2, f2, U2, msg2 in fz.repair_rounds(p, wrong, f1, U1, settings=strict):
        np.testing.assert_array_equal(a2, ref.active)  # every round: C*, no contact swapped in
        np.testing.assert_array_equal(f2, kept)  # and the forces as they were
        if certify(p, f2, U2, a2).ok:
            break
    else:
        pytest.fail("repair_rounds did not certify C* with its forces")
    assert "overlapping contact" in msg2
    np.testing.assert_allclose(f2, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
