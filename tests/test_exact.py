"""The exact solve on an active set: its three routes against one another and against HiGHS, the rank proofs
(no self-stress), the complete lattice lines and the rows J, the quick try, the SuperLU limit, and the
Schur-complement updates of a kept factor.

Every comparison is between independent routes (bordered LDLᵀ, contact-space Gram, bordered SuperLU, HiGHS)
or against an identity; nothing is a stored number.
"""
import numpy as np
import pytest
import scipy.sparse as sp

import forcechain as fc
from forcechain.errors import InputError
from forcechain.solvers.exact import ExactSolver, bordered, complete_lines, exact_on_active_set, pick_rows
from forcechain.solvers.exact import solver as exact_solver_module
from forcechain.solvers.linalg import NormalEquations, PardisoFactor, pardiso_available
from forcechain.solvers.settings import ExactSettings
from forcechain.solvers.sweep import biaxial_stresses
from solver_cases import BACKENDS, flower


@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_exact_solve_backends_and_bordered_formagree(highs_solutions, cid, backend):
    """The contact-space Cholesky solve equals the bordered SuperLU solve (the former method)."""
    ref = highs_solutions[cid, 1]
    p = ref.problem
    U0 = ref.U + 1e-3 * p.gap_scale * np.random.default_rng(3).standard_normal(p.n_dof)
    f, U, msg = exact_on_active_set(p, ref.active, U0, backend=backend)
    assert f is not None and ("positive definite" in msg or "inertia" in msg)
    idx = np.nonzero(ref.active)[0]
    f_b, U_b, msg_b = bordered.exact_superlu(p, idx, p.G[idx], U0, "MMD_AT_PLUS_A")
    assert "SuperLU" in msg_b
    np.testing.assert_allclose(f, f_b, rtol=1e-9, atol=1e-11 * p.force_scale)
    # the default ordering (the bordered LDLᵀ's METIS order where PARDISO is available) and the plain-scipy one
    for spec in (None, ExactSettings().superlu_ordering(bool(p.n_strain))):
        f_c, _, msg_c = bordered.exact_superlu(p, idx, p.G[idx], U0, spec)
        assert "SuperLU" in msg_c
        np.testing.assert_allclose(f_c, f_b, rtol=1e-9, atol=1e-11 * p.force_scale)
    np.testing.assert_allclose(f, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    # both close every active contact exactly
    for UU in (U, U_b):
        np.testing.assert_allclose((p.h0 - p.G @ UU)[idx], 0.0, atol=1e-12 * p.gap_scale)
    np.testing.assert_allclose(p.G.T @ f, p.F, atol=1e-11 * max(p.force_scale, np.abs(p.F).max()))


@pytest.mark.skipif(not pardiso_available(), reason="the bordered LDLᵀ needs MKL PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-rect", "walls-hex", "pressure-rect", "pressure-hex"])
def test_bordered_ldl_gives_highs_forces_proves_the_rank_and_solves_least_squares(highs_solutions, cid):
    """The bordered LDLᵀ (PARDISO, discs first) gives HiGHS's forces and a U closing C, with a clean
    factorisation of inertia (m, k); on a set missing its strongest contact it says that the load is not
    carried and gives the least-squares forces of the bordered SuperLU (compared without strain rows,
    where the two weight the equations alike)."""
    ref = highs_solutions[cid, 1]
    p = ref.problem
    idx = np.nonzero(ref.active)[0]
    U0 = ref.U + 1e-3 * p.gap_scale * np.random.default_rng(5).standard_normal(p.n_dof)
    f, U, msg = bordered.exact_bordered_ldl(p, idx, U0)
    assert f"inertia ({p.n_dof}, {idx.size})" in msg and "not carried" not in msg
    np.testing.assert_allclose(f, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    np.testing.assert_allclose((p.h0 - p.G @ U)[idx], 0.0, atol=1e-12 * p.gap_scale)
    wrong = idx[idx != idx[np.argmax(ref.force[idx])]]
    out = bordered.exact_bordered_ldl(p, wrong, ref.U)
    if out is None:
        assert p.n_strain  # no three rows J leaving G_d's others independent: the other routes decide
        return
    f_l, _, msg_l = out
    assert "not carried" in msg_l
    res = np.abs(p.F - p.G.T @ f_l)[:p.n_dof - p.n_strain].max() / p.force_scale
    assert res > 1e-6
    if not p.n_strain:  # unweighted, the bordered SuperLU solves the same least-squares problem
        f_s, _, _ = bordered.exact_superlu(p, wrong, p.G[wrong], ref.U, "MMD_AT_PLUS_A")
        np.testing.assert_allclose(f_l, f_s, rtol=1e-7, atol=1e-9 * p.force_scale)


@pytest.mark.skipif(not pardiso_available(), reason="the whole matrix's METIS order comes from PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_bordered_ldl_in_the_whole_normal_matrix_order_gives_the_same_answer(highs_solutions, cid):
    """The whole normal matrix's METIS order of the disc unknowns (a permutation of them) serves the bordered
    LDLᵀ of an active set: the same forces and closure as its own METIS order, both HiGHS's; a wrong-length
    order is refused by name."""
    ref = highs_solutions[cid, 1]
    p = ref.problem
    md = p.n_dof - p.n_strain
    ne = NormalEquations(p, "pardiso")
    try:
        order = ne.disc_order
    finally:
        ne.free()
    np.testing.assert_array_equal(np.sort(order), np.arange(md))
    idx = np.nonzero(ref.active)[0]
    with ExactSolver(p, backend="pardiso", disc_order=order) as exact:
        f, U, msg = exact(ref.active, ref.U)
    assert "LDLᵀ of the bordered matrix" in msg
    f_own, _, _ = bordered.exact_bordered_ldl(p, idx, ref.U)
    np.testing.assert_allclose(f, f_own, rtol=1e-10, atol=1e-12 * p.force_scale)
    np.testing.assert_allclose(f, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    np.testing.assert_allclose((p.h0 - p.G @ U)[idx], 0.0, atol=1e-12 * p.gap_scale)
    with pytest.raises(ValueError, match=f"disc_order has {md - 1} entries for {md} disc unknowns"):
        bordered.exact_bordered_ldl(p, idx, ref.U, disc_order=order[1:])


def test_bordered_refinement_goes_on_while_it_pays(highs_solutions):
    """The bordered answer's refinement with approximate inverses (1 − ρ) K⁻¹, each step cutting the error by
    exactly 1/ρ: at ρ = 1e-4 it refines to rounding and the forces are HiGHS's; a closed answer (first solve to
    1e-11) refined at ρ = 0.5, a gain below bordered_refine_gain, stops after one step; an answer not closed goes
    on while it gains (ρ = 0.5 throughout: all three steps), and the set, still not closed, is refused (None)."""
    assert 2.0 < ExactSettings().bordered_refine_gain < 1e4
    ref = highs_solutions["periodic-30x30", 1]
    p = ref.problem
    idx = np.nonzero(ref.active)[0]
    Gc = p.G[idx].tocsr()
    w = bordered.strain_weights(Gc, p.n_strain)
    K = bordered.bordered_matrix((Gc @ sp.diags(w)).tocsr()).tocsc()
    lu = sp.linalg.splu(K)
    U0 = ref.U + 1e-3 * p.gap_scale * np.random.default_rng(2).standard_normal(p.n_dof)

    def run(rho, rho_first=None):
        calls = []

        def solve(b):
            r = rho_first if (rho_first is not None and not calls) else rho
            calls.append(1)
            return (1.0 - r) * lu.solve(b)
        return bordered.bordered_answer(p, idx, Gc, w, U0, solve, K), len(calls)
    out, n = run(1e-4)
    assert n >= 3  # 1e-4, 1e-8, 1e-12 of the answer: each step paid
    np.testing.assert_allclose(out[0], ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    np.testing.assert_allclose((p.h0 - p.G @ out[1])[idx], 0.0, atol=1e-12 * p.gap_scale)
    out, n = run(0.5, rho_first=1e-11)
    assert n == 2 and out is not None
    np.testing.assert_allclose(out[0], ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    out, n = run(0.5)
    assert n == 4 and out is None


def test_exact_solve_detects_a_self_stress(highs_solutions):
    ref = highs_solutions["walls-rect", 0]
    p = ref.problem
    everything = np.ones(p.n_contacts, dtype=bool)  # N > m: the whole lattice is hyperstatic
    f, U, msg = exact_on_active_set(p, everything, ref.U)
    assert f is None and "self-stress" in msg


@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_exact_solve_rejects_a_set_with_a_self_stress_below_the_count(highs_solutions, cid, backend):
    """k ≤ m contacts with a self-stress (the right set and a rigid flower of 7 discs): rank G_C < k, so no
    route may return an exact solve; the bordered LU once gave one that closed C only to 5e-5 h_s."""
    ref = highs_solutions[cid, 0]
    p = ref.problem
    petals = flower(p, ref)
    assert petals.sum() == 12
    bad = ref.active | petals
    assert bad.sum() <= p.n_dof
    f, U, msg = exact_on_active_set(p, bad, ref.U, backend=backend)
    assert f is None and "self-stress" in msg
    idx = np.nonzero(bad)[0]
    f_b, _, msg_b = bordered.exact_superlu(p, idx, p.G[idx], ref.U, ExactSettings().superlu_ordering(bool(p.n_strain)))
    assert f_b is None and "closes C only to" in msg_b
    # the METIS order without pivoting meets the self-stress as a zero pivot, or as the same failed closure
    f_m, _, msg_m = bordered.exact_superlu(p, idx, p.G[idx], ref.U, bordered.BORDERED_METIS)
    assert f_m is None and "self-stress" in msg_m


def test_complete_lines_of_a_periodic_cell_are_its_closed_lattice_rows():
    """With every contact of a periodic cell but one of direction 1 and one of direction 2 in C, the complete
    lines of direction 1 are the other rows (nx contacts at one height each), and those of directions 2 and 3
    are disjoint cycles (each of their discs touched twice) that cover every contact of the direction but
    the broken line's, whose discs lie on none of them."""
    p = fc.assemble(fc.periodic_cell(30, 30, seed=1), "periodic")
    y = p.sample.x[:, 1]
    d1 = np.nonzero(p.contact_dir == 1)[0]
    d2 = np.nonzero(p.contact_dir == 2)[0]
    cut = np.array([d1[100], d2[37]])
    idx = np.setdiff1d(np.arange(p.n_contacts), cut)
    lines = complete_lines(p, idx)
    rows = [np.unique(np.round(y[p.contact_i[idx[line]]], 9)) for line in lines[0]]
    assert len(lines[0]) == 29 and all(r.size == 1 and idx[line].size == 30 for r, line in zip(rows, lines[0]))
    assert np.round(y[p.contact_i[cut[0]]], 9) not in np.concatenate(rows)
    for d in (2, 3):
        members = [idx[line] for line in lines[d - 1]]
        assert all(np.all(p.contact_dir[c] == d) for c in members)
        every = np.concatenate(members)
        assert np.unique(every).size == every.size
        for c in members:
            discs = np.concatenate([p.contact_i[c], p.contact_j[c]])
            assert np.all(np.bincount(discs)[np.unique(discs)] == 2)
        missing = np.setdiff1d(np.nonzero(p.contact_dir == d)[0], every)
        if d == 2:
            assert cut[1] in missing and missing.size < 2 * 30 + 1
            on_lines = np.concatenate([p.contact_i[every], p.contact_j[every]])
            assert not np.isin([p.contact_i[cut[1]], p.contact_j[cut[1]]], on_lines).any()
        else:
            assert missing.size == 0


def test_complete_lines_of_a_walled_hexagon_run_from_wall_to_wall():
    """All contacts in C: every contact lies on one complete line, a chain of movable discs (each touched
    twice) whose two ends are wall discs."""
    p = fc.assemble(fc.hexagon(9, seed=2), "walls")
    lines = complete_lines(p, np.arange(p.n_contacts))
    every = np.concatenate([line for d in lines for line in d])
    assert np.array_equal(np.sort(every), np.arange(p.n_contacts))
    movable = np.any(p.disc_dof >= 0, axis=1)
    for d in (1, 2, 3):
        for c in lines[d - 1]:
            discs = np.concatenate([p.contact_i[c], p.contact_j[c]])
            count = np.bincount(discs)
            assert np.all(p.contact_dir[c] == d)
            assert np.all(count[np.unique(discs[movable[discs]])] == 2)
            ends = np.unique(discs[~movable[discs]])
            assert ends.size == 2 and np.all(count[ends] == 1)


@pytest.mark.skipif(not pardiso_available(), reason="the bordered LDLᵀ needs MKL PARDISO")
def test_a_complete_line_under_an_anisotropic_load_takes_one_of_the_three_rows_and_the_ldl_proves_the_rank():
    """Under σ11/σ22 = 10 the optimum of a periodic cell holds one whole lattice row of direction 1, a
    self-stress of the disc columns alone. J takes a contact of that row, and the bordered LDLᵀ then
    factorises cleanly (inertia (m, k)) and gives HiGHS's forces. With J off the row (the choice before)
    its factorisation lost a pivot and the set went to SuperLU."""
    p = fc.assemble(fc.periodic_cell(48, 48, alpha=0.01, seed=0), "periodic", tuple(biaxial_stresses()[6]))
    ref = fc.solve(p, method="highs-ds")
    assert ref.success, ref.message
    idx = np.nonzero(ref.active)[0]
    lines = complete_lines(p, idx)
    assert [len(d) for d in lines] == [1, 0, 0] and lines[0][0].size == 48
    J = pick_rows(p, idx, 0)
    assert np.isin(J, lines[0][0]).sum() == 1 and sorted(p.contact_dir[idx[J]]) == [1, 2, 3]
    f, U, msg = bordered.exact_bordered_ldl(p, idx, ref.U)
    assert f"inertia ({p.n_dof}, {idx.size})" in msg and "not carried" not in msg
    np.testing.assert_allclose(f, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    np.testing.assert_allclose((p.h0 - p.G @ U)[idx], 0.0, atol=1e-12 * p.gap_scale)


@pytest.mark.skipif(not pardiso_available(), reason="the bordered LDLᵀ needs MKL PARDISO")
def test_a_set_with_more_self_stresses_than_j_can_explain_is_factorised_once(highs_solutions, monkeypatch):
    """C* of a periodic cell plus every contact among the 19 discs within two spacings of a disc: a complete
    triangular patch (42 contacts on 38 dofs less 3 rigid motions), so at least seven self-stresses, more than
    the three pivots a choice of J can lose. The bordered LDLᵀ declines after one factorisation; it made three,
    one per choice of J, before."""
    ref = highs_solutions["periodic-30x30", 1]
    p = ref.problem
    x = p.sample.x
    centre = np.argmin(np.linalg.norm(x - x.mean(axis=0), axis=1))
    near = np.linalg.norm(x - x[centre], axis=1) < 2.1 * p.sample.spacing
    patch = near[p.contact_i] & near[p.contact_j]
    assert near.sum() == 19 and patch.sum() == 42
    calls = []
    real = PardisoFactor.factor

    def counted(self, data=None):
        if self.mtype == -2:
            calls.append(self.n)
        return real(self, data)
    monkeypatch.setattr(PardisoFactor, "factor", counted)
    assert bordered.exact_bordered_ldl(p, np.nonzero(ref.active | patch)[0], ref.U) is None
    assert len(calls) == 1


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
def test_a_quick_exact_solver_gives_up_a_set_with_a_self_stress_after_one_factorisation(highs_solutions,
                                                                                        monkeypatch):
    """C* of a periodic cell plus one contact between two of its held discs: one self-stress (dense rank), so
    the bordered LDLᵀ loses one pivot whatever J. A thorough ExactSolver tries the three choices of J and then
    the contact-space route; a quick one (an interior point's early try) factorises once, tries no other
    route, and says so."""
    ref = highs_solutions["periodic-30x30", 1]
    p = ref.problem
    x = p.sample.x
    centre = np.argmin(np.linalg.norm(x - x.mean(axis=0), axis=1))
    near = np.linalg.norm(x - x[centre], axis=1) < 1.1 * p.sample.spacing
    act = None
    for j in np.nonzero(near[p.contact_i] & near[p.contact_j] & ~ref.active)[0]:
        trial = ref.active.copy()
        trial[j] = True
        idx = np.nonzero(trial)[0]
        if idx.size - np.linalg.matrix_rank(p.G[idx].toarray()) == 1:
            act = trial
            break
    assert act is not None, "no contact of the patch closes a self-stress with C*"
    calls, routes = [], []
    real, gram = PardisoFactor.factor, exact_solver_module.exact_gram

    def counted(self, data=None):
        if self.mtype == -2:
            calls.append(self.n)
        return real(self, data)

    def spied(*a, **k):
        routes.append("gram")
        return gram(*a, **k)
    monkeypatch.setattr(PardisoFactor, "factor", counted)
    monkeypatch.setattr(exact_solver_module, "exact_gram", spied)
    with ExactSolver(p, quick=True) as exact:
        f, U, msg = exact(act, ref.U)
    assert f is None and "quick try" in msg and "first choice of J" in msg
    assert len(calls) == 1 and routes == []
    calls.clear()
    with ExactSolver(p) as exact:
        exact(act, ref.U)
    assert len(calls) == 3 and routes == ["gram"]


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
def test_a_set_whose_ldl_lost_a_pivot_goes_to_superlu_up_to_the_limit(highs_solutions, monkeypatch):
    """With MKL, a set whose bordered LDLᵀ and contact-space routes both fail is solved by SuperLU in the
    METIS order, with HiGHS's forces, up to bordered_metis_max_contacts contacts; above it the set is given
    up with a message that names the limit."""
    ref = highs_solutions["periodic-30x30", 1]
    p = ref.problem
    monkeypatch.setattr(exact_solver_module, "exact_bordered_ldl", lambda *a, **k: None)  # fault injection
    monkeypatch.setattr(exact_solver_module, "exact_gram", lambda *a, **k: None)
    with ExactSolver(p) as exact:
        f, U, msg = exact(ref.active, ref.U)
    assert f is not None and "SuperLU" in msg
    np.testing.assert_allclose(f, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    with ExactSolver(p, settings=ExactSettings(bordered_metis_max_contacts=int(ref.active.sum()) - 1)) as exact:
        f, U, msg = exact(ref.active, ref.U)
    assert f is None and f"SuperLU is not tried above {int(ref.active.sum()) - 1}" in msg


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_a_nearby_set_solved_through_the_kept_factor_equals_a_fresh_solve(highs_solutions, cid):
    """ExactSolver keeps the bordered LDLᵀ of its first set; a set differing by contacts added and removed
    is solved by the Schur complement of those changes, with the exact forces and closure, and a set with a
    self-stress (a rigid flower added) is refused by the update's inertia and by every route."""
    small = ExactSettings(update_min_contacts=0)  # these sets are small: updates made to apply
    ref = highs_solutions[cid, 0]
    p = ref.problem
    fs, hs = p.force_scale, p.gap_scale
    on = np.nonzero(ref.active)[0]
    x = np.random.default_rng(5).choice(on, 4, replace=False)
    gap = p.h0 - p.G @ ref.U
    y = np.nonzero(~ref.active)[0][np.argsort(gap[~ref.active])[:2]]  # the two open contacts nearest to closing
    base = ref.active.copy()
    base[x] = False
    base[y] = True
    with ExactSolver(p, settings=small) as exact:
        f0, _, msg0 = exact(base, ref.U)
        assert f0 is not None and "nearby" not in msg0 and exact.updates == 0
        f1, U1, msg1 = exact(ref.active, ref.U)  # from the base: x added, y removed
        assert exact.updates == 1 and "4 contact(s) added and 2 removed" in msg1
        np.testing.assert_allclose(f1, ref.force, rtol=0, atol=1e-9 * fs)
        assert np.abs(p.G[ref.active] @ U1 - p.h0[ref.active]).max() < 1e-10 * hs
        assert fc.certify(p, f1, U1, ref.active, self_stress_free=True).ok
        bad = ref.active | flower(p, ref)
        assert exact._base.solve(np.nonzero(bad)[0], ref.U) is None
        f3, _, msg3 = exact(bad, ref.U)
        assert f3 is None and "self-stress" in msg3 and exact.updates == 1


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_an_update_is_limited_by_its_new_columns_and_by_its_whole_border(highs_solutions, cid):
    """Border columns solved in an earlier call are kept: a set whose border exceeds update_max_columns but
    whose new columns do not is still an update, with HiGHS's forces; a border beyond update_max_border, or
    more new columns than update_max_columns, is factorised afresh."""
    limits = ExactSettings(update_min_contacts=0, update_max_columns=3, update_max_border=5)
    ref = highs_solutions[cid, 0]
    p = ref.problem
    fs = p.force_scale
    x = np.random.default_rng(5).choice(np.nonzero(ref.active)[0], 6, replace=False)
    gap = p.h0 - p.G @ ref.U
    y = np.nonzero(~ref.active)[0][np.argmin(gap[~ref.active])]  # the open contact nearest to closing
    base = ref.active.copy()
    base[x[:4]] = False
    base[y] = True
    near = base.copy()
    near[x[:2]] = True  # 2 new columns
    far = ref.active.copy()
    far[x[4:]] = False  # 7 columns from base
    with ExactSolver(p, settings=limits) as exact:
        assert exact(base, ref.U)[0] is not None and exact.updates == 0
        assert exact(near, ref.U)[0] is not None and exact.updates == 1
        f, U, msg = exact(ref.active, ref.U)  # 5 columns in all (x[:4] in, y out), 3 of them new: an update
        assert exact.updates == 2 and "4 contact(s) added and 1 removed" in msg
        np.testing.assert_allclose(f, ref.force, rtol=0, atol=1e-9 * fs)
        assert fc.certify(p, f, U, ref.active, self_stress_free=True).ok
        f, U, msg = exact(far, ref.U)  # beyond the border: factorised afresh
        assert exact.updates == 2 and "nearby" not in msg
    with ExactSolver(p, settings=limits) as exact:
        exact(base, ref.U)
        f, U, msg = exact(ref.active, ref.U)  # the same 5 columns, all new to this solver: afresh
        assert exact.updates == 0 and "nearby" not in msg
        np.testing.assert_allclose(f, ref.force, rtol=0, atol=1e-9 * fs)


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_independent_extension_keeps_the_contacts_that_close_no_self_stress(highs_solutions, cid):
    """C* less four contacts x, offered x and then open contacts y between discs held by three or more contacts
    of C* (each closes a self-stress with C*): exactly x joins, and the widened set is C*, solved by the update."""
    small = ExactSettings(update_min_contacts=0)  # these sets are small: updates made to apply
    ref = highs_solutions[cid, 0]
    p = ref.problem
    on = np.nonzero(ref.active)[0]
    x = np.sort(np.random.default_rng(7).choice(on, 4, replace=False))
    held = np.bincount(np.concatenate([p.contact_i[on], p.contact_j[on]]), minlength=p.sample.n_discs) >= 3
    gap = p.h0 - p.G @ ref.U
    opens = np.nonzero(~ref.active & held[p.contact_i] & held[p.contact_j])[0]
    opens = opens[~np.isin(p.contact_i[opens], p.contact_i[x]) & ~np.isin(p.contact_j[opens], p.contact_j[x])]
    y = opens[np.argsort(gap[opens])[:6]]
    base = ref.active.copy()
    base[x] = False
    with ExactSolver(p, settings=small) as exact:
        assert exact(base, ref.U)[0] is not None
        assert exact.independent_extension(ref.active, x).size == 0  # not the kept set: nothing to say
        np.testing.assert_array_equal(np.sort(exact.independent_extension(base, np.concatenate([x, y]))), x)
        wide = base.copy()
        wide[exact.independent_extension(base, np.concatenate([x, y]))] = True
        f, _, msg = exact(wide, ref.U)
        assert "nearby" in msg
        np.testing.assert_allclose(f, ref.force, rtol=0, atol=1e-9 * p.force_scale)


def test_backend_name_is_checked():
    p = fc.assemble(fc.hexagon(4, seed=1), "pressure")
    with pytest.raises(InputError, match="backend 'cholmod' is unknown"):
        exact_on_active_set(p, np.ones(p.n_contacts, bool), np.zeros(p.n_dof), backend="cholmod")


# --------------------------------------------------------------------------- options, progress
