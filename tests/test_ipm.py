"""The structure-aware interior-point solver (issue 4) against HiGHS, its linear algebra, the
scalable exact solve on the active set, the fallback of method="auto", and load sweeps.

Every comparison is between independent solvers (HiGHS dual simplex versus the interior
point, PARDISO versus SuperLU) or against an identity; nothing is a stored number.
"""
import dataclasses
import os
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

import forcechain as fc
from forcechain.errors import InputError
from forcechain.solvers import finalize
from forcechain.solvers.finalize import exact_on_active_set, pardiso_available
from forcechain.solvers import ipm as ipm_module
from forcechain.solvers.ipm import NormalEquations, biaxial_stresses, solve_ipm
from conftest import make_cases

BACKENDS = ["superlu"] + (["pardiso"] if pardiso_available() else [])

CASES, CASE_IDS = make_cases(30)
#: isotropic, sheared, anisotropic (σ11 > σ22 and σ22 > σ11), sheared and anisotropic
STRESSES = [(1.0, 1.0, 0.0), (1.0, 1.0, 0.3), (1.5, 0.5, 0.0), (0.6, 1.4, -0.2)]


def _strain_is_unique(sol) -> bool:
    """ε is fixed by ``G_C U = h0_C`` iff the strain columns are independent of the disc columns on C (dense rank)."""
    p = sol.problem
    Gc = p.G[np.nonzero(sol.active)[0]].toarray()
    return np.linalg.matrix_rank(Gc) - np.linalg.matrix_rank(Gc[:, :p.n_dof - p.n_strain]) == p.n_strain


def _agree(a, b):
    """Same active set (boolean mask), same forces (rel 1e-8), same work A σ:ε; same strain where unique.

    ε is unique only when the active network resists every macroscopic strain: never on a free
    boundary (THEORY.md §6), and not when the active network of a cell or a walled sample is
    floppy in a strain that does no work. When the two strains differ, that is checked instead.
    """
    p = a.problem
    np.testing.assert_array_equal(a.active, b.active)
    np.testing.assert_allclose(b.force, a.force, rtol=1e-8, atol=1e-10 * p.force_scale)
    np.testing.assert_allclose(b.work, a.work, rtol=1e-10)
    if p.n_strain:
        np.testing.assert_allclose(p.F[-3:] @ b.strain, p.F[-3:] @ a.strain, rtol=1e-10)
        if not np.allclose(b.strain, a.strain, rtol=1e-8, atol=1e-12):
            assert not _strain_is_unique(a), "the strain is unique but the two solvers disagree"


@pytest.fixture(scope="module")
def highs_solutions():
    out = {}
    for (bc, make), cid in zip(CASES, CASE_IDS):
        for k, st in enumerate(STRESSES):
            p = fc.assemble(make(7), bc, st)
            out[cid, k] = fc.solve(p, method="highs-ds").raise_for_status()
    return out


@pytest.mark.parametrize("cid", CASE_IDS)
@pytest.mark.parametrize("k", range(len(STRESSES)))
def test_ipm_agrees_with_highs(highs_solutions, cid, k):
    ref = highs_solutions[cid, k]
    sol = fc.solve(ref.problem, method="ipm", progress=False)
    assert sol.success, sol.message
    assert sol.method == "ipm" and sol.status == "optimal"
    assert sol.certificate.worst <= 1e-8
    assert sol.certificate.isostaticity.self_stress_free is True
    _agree(ref, sol)


@pytest.mark.parametrize("backend", BACKENDS)
def test_ipm_backends_agree(highs_solutions, backend):
    ref = highs_solutions["periodic-30x30", 2]
    sol = solve_ipm(ref.problem, backend=backend, progress=False)
    assert sol.success, sol.message
    assert backend in sol.solver_version
    _agree(ref, sol)


# --------------------------------------------------------------------------- linear algebra

@pytest.mark.parametrize("bc,make", [CASES[0], CASES[1], CASES[3]], ids=["periodic", "walls", "pressure"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_normal_equations_identity(bc, make, backend):
    """The matrix assembled through the map P and the strain products is Gᵀ D G (upper triangle, its
    three dense strain columns included), and the solve inverts it."""
    p = fc.assemble(make(2), bc, (1.2, 0.9, 0.1))
    ne = NormalEquations(p, backend)
    try:
        D = np.random.default_rng(0).lognormal(0.0, 2.0, p.n_contacts)
        M = (p.G.T @ sp.diags(D) @ p.G).toarray()
        up = sp.csr_matrix((ne.assemble(D), ne.upper.indices, ne.upper.indptr), shape=ne.upper.shape).toarray()
        np.testing.assert_allclose(np.triu(M), up, rtol=1e-12, atol=1e-12 * np.abs(M).max())
        assert np.all(np.diff(ne.upper.indices[ne.upper.indptr[0]:ne.upper.indptr[1]]) > 0)  # sorted rows
        # no entry for G's stored zeros (n_y of the 0° direction): they would only add fill to every factorisation
        Gnz = p.G.copy()
        Gnz.eliminate_zeros()
        assert Gnz.nnz < p.G.nnz
        assert ne.upper.nnz == sp.triu(abs(Gnz).T @ abs(Gnz)).nnz
        ne.assemble_factor(D, 1e-14)
        rhs = np.random.default_rng(1).standard_normal(p.n_dof)
        dU = ne.solve(D, rhs)
        np.testing.assert_allclose(M @ dU, rhs, rtol=0, atol=1e-9 * np.abs(rhs).max())
    finally:
        ne.free()


def test_max_step_is_the_distance_to_the_boundary():
    """_max_step(x, dx) is min over dx < 0 of −x/dx (inf if dx ≥ 0), for interior x and, through its fallback,
    for an x with zeros; x + α dx then has a zero and no negative entry."""
    rng = np.random.default_rng(3)
    x = rng.uniform(1e-6, 2.0, 1000)
    dx = rng.standard_normal(1000)
    neg = dx < 0
    alpha = ipm_module._max_step(x, dx)
    assert alpha == pytest.approx(float(np.min(-x[neg] / dx[neg])), rel=1e-15)
    after = x + alpha * dx
    assert after.min() >= -1e-15 and np.abs(after).min() <= 1e-15 * np.abs(x).max()
    assert ipm_module._max_step(x, np.abs(dx)) == np.inf
    assert ipm_module._max_step(x, np.zeros_like(x)) == np.inf
    x0, dx0 = x.copy(), dx.copy()
    x0[:3], dx0[:3] = 0.0, (0.0, 1.0, 0.0)  # 0/0 entries: the masked form
    assert ipm_module._max_step(x0, dx0) == pytest.approx(float(np.min(-x0[dx0 < 0] / dx0[dx0 < 0])), rel=1e-15)
    dx0[1] = -1.0  # a zero entry that decreases: no step at all
    assert ipm_module._max_step(x0, dx0) == 0.0


def _disc_block_matrix(p, D, keep):
    """M of :meth:`NormalEquations.reduced`, built contact by contact: G_Kᵀ D G_K, plus for each dropped contact l
    touching c discs its exact term D_l g gᵀ with the blocks between two different discs removed and each disc's
    own block multiplied by c (dense, n_dof × n_dof); the strain's rows and columns stay exact."""
    G = p.G.tocsr()
    groups = np.full(p.n_dof, -1)
    for disc, cols in enumerate(p.disc_dof):
        groups[cols[cols >= 0]] = disc
    strain = p.sample.n_discs
    groups[p.n_dof - p.n_strain:] = strain
    Gk = G[np.nonzero(keep)[0]]
    M = (Gk.T @ sp.diags(D[keep]) @ Gk).toarray()
    for l in np.nonzero(~keep)[0]:
        idx, val = G.indices[G.indptr[l]:G.indptr[l + 1]], G.data[G.indptr[l]:G.indptr[l + 1]]
        idx, val = idx[val != 0], val[val != 0]
        part = groups[idx]
        c = np.unique(part[part != strain]).size
        term = D[l] * np.outer(val, val)
        disc_pair = (part[:, None] != strain) & (part[None, :] != strain)
        term[disc_pair & (part[:, None] != part[None, :])] = 0.0  # the coupling between two discs goes
        term[disc_pair & (part[:, None] == part[None, :])] *= c  # each disc's own block counts c times
        M[np.ix_(idx, idx)] += term
    return M


@pytest.mark.parametrize("bc,make", [CASES[0], CASES[1], CASES[3]], ids=["periodic", "walls", "pressure"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_reduced_normal_matrix_replaces_the_dropped_rows_by_their_disc_blocks(bc, make, backend, monkeypatch):
    """The matrix of :meth:`NormalEquations.reduced` equals its definition built contact by contact, bounds Gᵀ D G
    from above, has a sparser pattern, and its solve inverts it; the conjugate gradients it preconditions solve
    Gᵀ D G itself."""
    p = fc.assemble(make(2), bc, (1.2, 0.9, 0.1))
    rng = np.random.default_rng(4)
    D = rng.lognormal(0.0, 2.0, p.n_contacts)
    keep = D > np.quantile(D, 0.4)  # the weakest contacts dropped, as the interior point drops the open ones
    ne = NormalEquations(p, backend)
    red = ne.reduced(keep)
    try:
        M = _disc_block_matrix(p, D, keep)
        up = sp.csr_matrix((red.assemble(D), red.upper.indices, red.upper.indptr), shape=red.upper.shape).toarray()
        np.testing.assert_allclose(np.triu(M), up, rtol=1e-12, atol=1e-12 * np.abs(M).max())
        K = (p.G.T @ sp.diags(D) @ p.G).toarray()
        assert np.linalg.eigvalsh(M - K).min() >= -1e-10 * np.abs(K).max()
        assert red.upper.nnz < ne.upper.nnz
        pattern = lambda A: sp.csr_matrix((np.ones(A.nnz), A.indices, A.indptr), shape=A.shape).toarray() > 0
        assert not np.any(pattern(red.upper) & ~pattern(ne.upper))  # a sub-pattern of the whole matrix's
        with pytest.raises(ValueError, match="of the whole normal matrix"):
            red.reduced(keep)
        red.assemble_factor(D, 1e-14)
        rhs = rng.standard_normal(p.n_dof)
        np.testing.assert_allclose(M @ red.solve_regularised(rhs), rhs, rtol=0, atol=1e-9 * np.abs(rhs).max())
        err0 = np.abs(K @ red.solve(D, rhs, refine=0) - rhs).max()
        monkeypatch.setattr(ipm_module, "REDUCED_CG_ITERATIONS", 100)
        err = np.abs(K @ red.solve(D, rhs, refine=1) - rhs).max()
        assert err0 > 1e-2 * np.abs(rhs).max() and err < 1e-5 * np.abs(rhs).max()
        # keeping every contact gives back the matrix of ne itself
        whole = ne.reduced(np.ones(p.n_contacts, dtype=bool))
        try:
            np.testing.assert_array_equal(whole.upper.indptr, ne.upper.indptr)
            np.testing.assert_array_equal(whole.upper.indices, ne.upper.indices)
            np.testing.assert_allclose(whole.assemble(D), ne.assemble(D), rtol=1e-14)
        finally:
            whole.free()
    finally:
        red.free()
        ne.free()


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_conjugate_gradients_stop_on_the_residual_scaled_entry_by_entry(backend, monkeypatch):
    """On a reduced matrix, NormalEquations.solve stops its conjugate gradients once max |r / scale| is below atol
    (the interior point passes the primal residual's scale: 1 on the discs, |F_ε| on the strain rows): rows with a
    large scale no longer hold them to a tolerance meant for the others, and the answer meets the scaled one."""
    p = fc.assemble(fc.periodic_cell(12, 12, alpha=0.01, seed=2), "periodic", (1.0, 1.0, 0.0))
    rng = np.random.default_rng(6)
    D = rng.lognormal(0.0, 2.0, p.n_contacts)
    ne = NormalEquations(p, backend)
    red = ne.reduced(D > np.quantile(D, 0.4))
    monkeypatch.setattr(ipm_module, "REDUCED_CG_ITERATIONS", 60)
    try:
        red.assemble_factor(D, 1e-14)
        K = p.G.T @ sp.diags(D) @ p.G
        rhs = rng.standard_normal(p.n_dof)
        scale = np.ones(p.n_dof)
        scale[: p.n_dof - 3] = 1e4  # the disc rows measured loosely, the strain rows as they are
        atol = 1e-6
        counts = {}
        solve = red.solve_regularised
        for name, sc in (("unscaled", 1.0), ("scaled", scale)):
            calls = []
            red.solve_regularised = lambda r: (calls.append(1), solve(r))[1]
            x = red.solve(D, rhs, refine=1, atol=atol, scale=sc)
            del red.solve_regularised
            r = rhs - K @ x
            assert np.abs(r / sc).max() <= atol
            counts[name] = len(calls)
        assert counts["scaled"] < counts["unscaled"]
    finally:
        red.free()
        ne.free()


@pytest.mark.parametrize("readmit", ["default", "every-iteration"])
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_an_interior_point_on_reduced_normal_matrices_agrees_with_highs(highs_solutions, cid, readmit, monkeypatch):
    """With the reduction on at every size, the interior point still finds HiGHS's active set and forces; also when
    any dropped contact with a force readmits (a new reduced matrix at nearly every iteration)."""
    monkeypatch.setattr(ipm_module, "REDUCE_MIN_UNKNOWNS", 0)
    if readmit == "every-iteration":
        monkeypatch.setattr(ipm_module, "REDUCE_READMIT", 0.0)
    ref = highs_solutions[cid, 2]
    sol = solve_ipm(ref.problem, progress=False)
    assert sol.success, sol.message
    assert sol.certificate.isostaticity.self_stress_free is True
    kept = sol.trajectory["kept"]
    assert kept[0] == 1.0 and kept.min() < 0.7  # the matrix was reduced
    if readmit == "every-iteration":
        assert np.count_nonzero(np.diff(kept)) >= 0.5 * np.count_nonzero(kept < 1.0)
    _agree(ref, sol)


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("switch", ["after-reduction", "at-once"])
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_an_interior_point_on_a_single_precision_whole_matrix_agrees_with_highs(highs_solutions, cid, switch,
                                                                                monkeypatch):
    """With the whole normal matrix factorised in single precision (its solves refined by conjugate gradients) up to
    the first reduced matrix, the interior point finds HiGHS's active set and forces; with SINGLE_MU above every μ,
    the whole matrix is analysed again in double precision at the first iteration, and no single factor is used."""
    monkeypatch.setattr(ipm_module, "REDUCE_MIN_UNKNOWNS", 0)
    monkeypatch.setattr(ipm_module, "SINGLE_MIN_UNKNOWNS", 0)
    if switch == "at-once":
        monkeypatch.setattr(ipm_module, "SINGLE_MU", np.inf)
    precisions, doubles = [], []
    real_factor, real_double = finalize.PardisoFactor.factor, NormalEquations.double

    def factor(self, data=None):
        if self.mtype == 2:
            precisions.append(self.single)
        return real_factor(self, data)

    def double(self, threads=None):
        doubles.append(self.single)
        return real_double(self, threads)
    monkeypatch.setattr(finalize.PardisoFactor, "factor", factor)
    monkeypatch.setattr(NormalEquations, "double", double)
    ref = highs_solutions[cid, 2]
    sol = solve_ipm(ref.problem, progress=False)
    assert sol.success, sol.message
    assert sol.certificate.isostaticity.self_stress_free is True
    _agree(ref, sol)
    kept = sol.trajectory["kept"]
    if switch == "at-once":
        assert doubles == [True] and not any(precisions)
    else:
        singles = int(np.sum(precisions[:np.argmax(kept < 1.0)]))
        assert precisions[0] and singles == np.argmax(kept < 1.0) >= 1  # single until the first reduction
        assert not any(precisions[singles:]) and doubles == []


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
def test_a_single_precision_pardiso_factor_is_a_preconditioner_of_float32_accuracy():
    """PARDISO in single precision (iparm[27] = 1) solves an SPD matrix to about float32's accuracy and returns
    float64; refinement against the double matrix then reaches double accuracy. Indefinite matrices are refused."""
    k = 60
    L = sp.diags([2.0 * np.ones(k), -np.ones(k - 1), -np.ones(k - 1)], [0, 1, -1])
    A = (sp.kronsum(L, L) + 0.05 * sp.eye(k * k)).tocsr()
    upper = sp.triu(A, format="csr")
    upper.sort_indices()
    b = np.random.default_rng(0).standard_normal(k * k)
    fac = finalize.PardisoFactor(upper, mtype=2, threads=1, single=True).factor()
    try:
        assert fac.iparm[27] == 1 and fac.data.dtype == np.float32
        x = fac.solve(b)
        assert x.dtype == np.float64
        err = np.abs(A @ x - b).max() / np.abs(b).max()
        assert 1e-9 < err < 1e-4  # float32's rounding, not float64's
        for _ in range(3):
            x = x + fac.solve(b - A @ x)
        assert np.abs(A @ x - b).max() < 1e-12 * np.abs(b).max()
    finally:
        fac.free()
    with pytest.raises(ValueError, match="single=True is for SPD matrices .* pass single=False"):
        finalize.PardisoFactor(upper, mtype=-2, single=True)


@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_exact_solve_backends_and_bordered_form_agree(highs_solutions, cid, backend):
    """The contact-space Cholesky solve equals the bordered SuperLU solve (the former method)."""
    ref = highs_solutions[cid, 1]
    p = ref.problem
    U0 = ref.U + 1e-3 * p.gap_scale * np.random.default_rng(3).standard_normal(p.n_dof)
    f, U, msg = exact_on_active_set(p, ref.active, U0, backend=backend)
    assert f is not None and ("positive definite" in msg or "inertia" in msg)
    idx = np.nonzero(ref.active)[0]
    f_b, U_b, msg_b = finalize._exact_superlu(p, idx, p.G[idx], U0, "MMD_AT_PLUS_A")
    assert "SuperLU" in msg_b
    np.testing.assert_allclose(f, f_b, rtol=1e-9, atol=1e-11 * p.force_scale)
    # the default ordering (the bordered LDLᵀ's METIS order where PARDISO is available) and the plain-scipy one
    for spec in (None, finalize.SUPERLU_ORDERING[bool(p.n_strain)]):
        f_c, _, msg_c = finalize._exact_superlu(p, idx, p.G[idx], U0, spec)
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
    f, U, msg = finalize._exact_bordered_ldl(p, idx, U0)
    assert f"inertia ({p.n_dof}, {idx.size})" in msg and "not carried" not in msg
    np.testing.assert_allclose(f, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    np.testing.assert_allclose((p.h0 - p.G @ U)[idx], 0.0, atol=1e-12 * p.gap_scale)
    wrong = idx[idx != idx[np.argmax(ref.force[idx])]]
    out = finalize._exact_bordered_ldl(p, wrong, ref.U)
    if out is None:
        assert p.n_strain  # no three rows J leaving G_d's others independent: the other routes decide
        return
    f_l, _, msg_l = out
    assert "not carried" in msg_l
    res = np.abs(p.F - p.G.T @ f_l)[:p.n_dof - p.n_strain].max() / p.force_scale
    assert res > 1e-6
    if not p.n_strain:  # unweighted, the bordered SuperLU solves the same least-squares problem
        f_s, _, _ = finalize._exact_superlu(p, wrong, p.G[wrong], ref.U, "MMD_AT_PLUS_A")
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
    with finalize.ExactSolver(p, backend="pardiso", disc_order=order) as exact:
        f, U, msg = exact(ref.active, ref.U)
    assert "LDLᵀ of the bordered matrix" in msg
    f_own, _, _ = finalize._exact_bordered_ldl(p, idx, ref.U)
    np.testing.assert_allclose(f, f_own, rtol=1e-10, atol=1e-12 * p.force_scale)
    np.testing.assert_allclose(f, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    np.testing.assert_allclose((p.h0 - p.G @ U)[idx], 0.0, atol=1e-12 * p.gap_scale)
    with pytest.raises(ValueError, match=f"disc_order has {md - 1} entries for {md} disc unknowns"):
        finalize._exact_bordered_ldl(p, idx, ref.U, disc_order=order[1:])


def test_bordered_refinement_goes_on_while_it_pays(highs_solutions):
    """The bordered answer's refinement with approximate inverses (1 − ρ) K⁻¹, each step cutting the error by
    exactly 1/ρ: at ρ = 1e-4 it refines to rounding and the forces are HiGHS's; a closed answer (first solve to
    1e-11) refined at ρ = 0.5, a gain below BORDERED_REFINE_GAIN, stops after one step; an answer not closed goes
    on while it gains (ρ = 0.5 throughout: all three steps), and the set, still not closed, is refused (None)."""
    assert 2.0 < finalize.BORDERED_REFINE_GAIN < 1e4
    ref = highs_solutions["periodic-30x30", 1]
    p = ref.problem
    idx = np.nonzero(ref.active)[0]
    Gc = p.G[idx].tocsr()
    w = finalize._strain_weights(Gc, p.n_strain)
    K = finalize._bordered_matrix((Gc @ sp.diags(w)).tocsr()).tocsc()
    lu = sp.linalg.splu(K)
    U0 = ref.U + 1e-3 * p.gap_scale * np.random.default_rng(2).standard_normal(p.n_dof)

    def run(rho, rho_first=None):
        calls = []

        def solve(b):
            r = rho_first if (rho_first is not None and not calls) else rho
            calls.append(1)
            return (1.0 - r) * lu.solve(b)
        return finalize._bordered_answer(p, idx, Gc, w, U0, solve, K), len(calls)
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


def _flower(p, ref):
    """The 12 contacts among an interior disc and its six neighbours (a rigid cluster of 7 discs, 11 internal
    degrees of freedom: one self-stress), for the most central disc whose neighbours all carry forces."""
    ci, cj, deg = p.contact_i, p.contact_j, p.sample.n_neighbors
    loaded = np.zeros(p.sample.n_discs, dtype=bool)
    loaded[ci[ref.active]] = loaded[cj[ref.active]] = True
    for i in np.argsort(np.linalg.norm(p.sample.x - p.sample.center, axis=1)):
        nb = np.concatenate([cj[ci == i], ci[cj == i]])
        if nb.size == 6 and loaded[nb].all() and (deg[nb] == 6).all():
            members = np.append(nb, i)
            return np.isin(ci, members) & np.isin(cj, members)
    raise AssertionError("no interior disc with six loaded neighbours")


@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_exact_solve_rejects_a_set_with_a_self_stress_below_the_count(highs_solutions, cid, backend):
    """k ≤ m contacts with a self-stress (the right set and a rigid flower of 7 discs): rank G_C < k, so no
    route may return an exact solve; the bordered LU once gave one that closed C only to 5e-5 h_s."""
    ref = highs_solutions[cid, 0]
    p = ref.problem
    flower = _flower(p, ref)
    assert flower.sum() == 12
    bad = ref.active | flower
    assert bad.sum() <= p.n_dof
    f, U, msg = exact_on_active_set(p, bad, ref.U, backend=backend)
    assert f is None and "self-stress" in msg
    idx = np.nonzero(bad)[0]
    f_b, _, msg_b = finalize._exact_superlu(p, idx, p.G[idx], ref.U, finalize.SUPERLU_ORDERING[bool(p.n_strain)])
    assert f_b is None and "closes C only to" in msg_b
    # the METIS order without pivoting meets the self-stress as a zero pivot, or as the same failed closure
    f_m, _, msg_m = finalize._exact_superlu(p, idx, p.G[idx], ref.U, finalize.BORDERED_METIS)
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
    lines = finalize.complete_lines(p, idx)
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
    lines = finalize.complete_lines(p, np.arange(p.n_contacts))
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
    lines = finalize.complete_lines(p, idx)
    assert [len(d) for d in lines] == [1, 0, 0] and lines[0][0].size == 48
    J = finalize._pick_rows(p, idx, 0)
    assert np.isin(J, lines[0][0]).sum() == 1 and sorted(p.contact_dir[idx[J]]) == [1, 2, 3]
    f, U, msg = finalize._exact_bordered_ldl(p, idx, ref.U)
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
    real = finalize.PardisoFactor.factor

    def counted(self, data=None):
        if self.mtype == -2:
            calls.append(self.n)
        return real(self, data)
    monkeypatch.setattr(finalize.PardisoFactor, "factor", counted)
    assert finalize._exact_bordered_ldl(p, np.nonzero(ref.active | patch)[0], ref.U) is None
    assert len(calls) == 1


class _Declining:
    """An exact solver that declines every set: finish then certifies the iterate's own (f, U)."""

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
    from forcechain.solvers import ipm
    monkeypatch.setattr(certificate, "RANK_TEST_MAX", 0)
    ref = highs_solutions["walls-hex", 2]
    real = ipm.finish
    calls = []

    def patched(problem, f0, U0, name, t0, it, version, tol, what, *a, **k):
        calls.append(it)
        if len(calls) == 1:
            k["exact"] = _Declining()
            return real(problem, f0, U0, name, t0, it, version, 1.0, what, *a, **k)
        sol = real(problem, f0, U0, name, t0, it, version, tol, what, *a, **k)
        if later == "none":
            return dataclasses.replace(sol, status="failed")
        return sol
    monkeypatch.setattr(ipm, "finish", patched)
    sol = solve_ipm(ref.problem, progress=False)
    assert len(calls) >= 2
    assert sol.success
    if later == "exact":
        assert sol.certificate.isostaticity.self_stress_free is True
        _agree(ref, sol)
    else:
        assert sol.certificate.isostaticity.self_stress_free is not True
        assert "declined by the test not used" in sol.message and "no exact set followed" in sol.message
        assert sol.iterations == calls[0]


def _offer_every_set_early(monkeypatch):
    """Early thresholds loosened so that every iteration below μ = 1e-6 offers its set (as an early try)."""
    monkeypatch.setattr(ipm_module, "EARLY_MU", 1e-6)
    monkeypatch.setattr(ipm_module, "EARLY_UNDECIDED", 1.0)
    monkeypatch.setattr(ipm_module, "EARLY_UNDECIDED_MAX", 10**9)


def test_after_a_failed_early_try_the_next_sets_wait_for_the_iteration_to_settle(highs_solutions, monkeypatch):
    """With the early thresholds loosened so that every iteration below μ = 1e-6 offers its set, the first (early,
    quick) try is made to fail: the sets of the iterations after it reach the exact solve only once the iteration
    has settled, thoroughly (no budget), and the answer is HiGHS's. Before, every unsettled iteration with a new
    set paid for another early try (at 10⁶ discs, one factorisation of about 100 s each)."""
    _offer_every_set_early(monkeypatch)
    ref = highs_solutions["periodic-30x30", 2]
    real = ipm_module.finish
    calls = []

    def patched(*a, **k):
        calls.append((a[5], k.get("budget")))  # a[5]: the iteration
        sol = real(*a, **k)
        return dataclasses.replace(sol, status="failed") if len(calls) == 1 else sol
    monkeypatch.setattr(ipm_module, "finish", patched)
    sol = solve_ipm(ref.problem, progress=False)
    assert sol.success, sol.message
    _agree(ref, sol)
    first, budget = calls[0]
    assert budget is not None, "the first try was not an early one"
    later = [b for it, b in calls if it > first]
    assert later and all(b is None for b in later), calls


@pytest.mark.parametrize("limit", ["below", "above"])
def test_a_sample_above_early_max_unknowns_offers_only_settled_sets(highs_solutions, monkeypatch, limit):
    """With the early thresholds loosened so that every iteration below μ = 1e-6 would offer its set, a sample below
    EARLY_MAX_UNKNOWNS makes early (quick, budgeted) tries, and one above it (the limit lowered to its size) offers
    only settled sets, thoroughly; both give HiGHS's answer."""
    _offer_every_set_early(monkeypatch)
    ref = highs_solutions["periodic-30x30", 2]
    if limit == "above":
        monkeypatch.setattr(ipm_module, "EARLY_MAX_UNKNOWNS", ref.problem.n_dof)
    real = ipm_module.finish
    budgets = []

    def patched(*a, **k):
        budgets.append(k.get("budget"))
        return real(*a, **k)
    monkeypatch.setattr(ipm_module, "finish", patched)
    sol = solve_ipm(ref.problem, progress=False)
    assert sol.success, sol.message
    _agree(ref, sol)
    assert budgets
    if limit == "above":
        assert all(b is None for b in budgets), budgets
        traj = sol.trajectory
        # the set was offered once settled, by the threshold of large samples
        assert traj["undecided"][-1] == 0 or traj["mu"][-1] < ipm_module.LARGE_SETTLE_MU
    else:
        assert budgets[0] is not None, "no early try below the limit"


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
    real, gram = finalize.PardisoFactor.factor, finalize._exact_gram

    def counted(self, data=None):
        if self.mtype == -2:
            calls.append(self.n)
        return real(self, data)

    def spied(*a, **k):
        routes.append("gram")
        return gram(*a, **k)
    monkeypatch.setattr(finalize.PardisoFactor, "factor", counted)
    monkeypatch.setattr(finalize, "_exact_gram", spied)
    with finalize.ExactSolver(p, quick=True) as exact:
        f, U, msg = exact(act, ref.U)
    assert f is None and "quick try" in msg and "first choice of J" in msg
    assert len(calls) == 1 and routes == []
    calls.clear()
    with finalize.ExactSolver(p) as exact:
        exact(act, ref.U)
    assert len(calls) == 3 and routes == ["gram"]


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
def test_a_set_whose_ldl_lost_a_pivot_goes_to_superlu_up_to_the_limit(highs_solutions, monkeypatch):
    """With MKL, a set whose bordered LDLᵀ and contact-space routes both fail is solved by SuperLU in the
    METIS order, with HiGHS's forces, up to BORDERED_METIS_MAX_CONTACTS contacts; above it the set is given
    up with a message that names the limit."""
    ref = highs_solutions["periodic-30x30", 1]
    p = ref.problem
    monkeypatch.setattr(finalize, "_exact_bordered_ldl", lambda *a, **k: None)
    monkeypatch.setattr(finalize, "_exact_gram", lambda *a, **k: None)
    with finalize.ExactSolver(p) as exact:
        f, U, msg = exact(ref.active, ref.U)
    assert f is not None and "SuperLU" in msg
    np.testing.assert_allclose(f, ref.force, rtol=1e-9, atol=1e-11 * p.force_scale)
    monkeypatch.setattr(finalize, "BORDERED_METIS_MAX_CONTACTS", int(ref.active.sum()) - 1)
    with finalize.ExactSolver(p) as exact:
        f, U, msg = exact(ref.active, ref.U)
    assert f is None and f"SuperLU is not tried above {int(ref.active.sum()) - 1}" in msg


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_a_nearby_set_solved_through_the_kept_factor_equals_a_fresh_solve(highs_solutions, cid, monkeypatch):
    """ExactSolver keeps the bordered LDLᵀ of its first set; a set differing by contacts added and removed
    is solved by the Schur complement of those changes, with the exact forces and closure, and a set with a
    self-stress (a rigid flower added) is refused by the update's inertia and by every route."""
    monkeypatch.setattr(finalize, "UPDATE_MIN_CONTACTS", 0)  # these sets are small: updates made to apply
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
    with finalize.ExactSolver(p) as exact:
        f0, _, msg0 = exact(base, ref.U)
        assert f0 is not None and "nearby" not in msg0 and exact.updates == 0
        f1, U1, msg1 = exact(ref.active, ref.U)  # from the base: x added, y removed
        assert exact.updates == 1 and "4 contact(s) added and 2 removed" in msg1
        np.testing.assert_allclose(f1, ref.force, rtol=0, atol=1e-9 * fs)
        assert np.abs(p.G[ref.active] @ U1 - p.h0[ref.active]).max() < 1e-10 * hs
        assert fc.certify(p, f1, U1, ref.active, self_stress_free=True).ok
        bad = ref.active | _flower(p, ref)
        assert exact._base.solve(np.nonzero(bad)[0], ref.U) is None
        f3, _, msg3 = exact(bad, ref.U)
        assert f3 is None and "self-stress" in msg3 and exact.updates == 1


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_an_update_is_limited_by_its_new_columns_and_by_its_whole_border(highs_solutions, cid, monkeypatch):
    """Border columns solved in an earlier call are kept: a set whose border exceeds UPDATE_MAX_COLUMNS but
    whose new columns do not is still an update, with HiGHS's forces; a border beyond UPDATE_MAX_BORDER, or
    more new columns than UPDATE_MAX_COLUMNS, is factorised afresh."""
    monkeypatch.setattr(finalize, "UPDATE_MIN_CONTACTS", 0)  # these sets are small: updates made to apply
    monkeypatch.setattr(finalize, "UPDATE_MAX_COLUMNS", 3)
    monkeypatch.setattr(finalize, "UPDATE_MAX_BORDER", 5)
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
    with finalize.ExactSolver(p) as exact:
        assert exact(base, ref.U)[0] is not None and exact.updates == 0
        assert exact(near, ref.U)[0] is not None and exact.updates == 1
        f, U, msg = exact(ref.active, ref.U)  # 5 columns in all (x[:4] in, y out), 3 of them new: an update
        assert exact.updates == 2 and "4 contact(s) added and 1 removed" in msg
        np.testing.assert_allclose(f, ref.force, rtol=0, atol=1e-9 * fs)
        assert fc.certify(p, f, U, ref.active, self_stress_free=True).ok
        f, U, msg = exact(far, ref.U)  # beyond the border: factorised afresh
        assert exact.updates == 2 and "nearby" not in msg
    with finalize.ExactSolver(p) as exact:
        exact(base, ref.U)
        f, U, msg = exact(ref.active, ref.U)  # the same 5 columns, all new to this solver: afresh
        assert exact.updates == 0 and "nearby" not in msg
        np.testing.assert_allclose(f, ref.force, rtol=0, atol=1e-9 * fs)


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("cid", ["periodic-30x30", "walls-hex", "pressure-rect"])
def test_independent_extension_keeps_the_contacts_that_close_no_self_stress(highs_solutions, cid, monkeypatch):
    """C* less four contacts x, offered x and then open contacts y between discs held by three or more contacts
    of C* (each closes a self-stress with C*): exactly x joins, and the widened set is C*, solved by the update."""
    monkeypatch.setattr(finalize, "UPDATE_MIN_CONTACTS", 0)  # these sets are small: updates made to apply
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
    with finalize.ExactSolver(p) as exact:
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
    p = fc.assemble(fc.hexagon(9, seed=1), "walls")
    solve_ipm(p, progress=False)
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
    _agree(ref, sol)


def test_auto_uses_highs_on_tiny_problems():
    p = fc.assemble(fc.hexagon(5, seed=1), "pressure")
    assert p.n_contacts < fc.solvers.AUTO_IPM_MIN_CONTACTS
    assert fc.solve(p).method == "highs-ds"


def test_auto_falls_back_to_highs_and_says_so(highs_solutions):
    ref = highs_solutions["periodic-30x30", 1]
    failed = fc.solve(ref.problem, method="ipm", max_iter=2, progress=False)
    assert not failed.success and failed.status == "failed"
    sol = fc.solve(ref.problem, method="auto", max_iter=2, progress=False)
    assert sol.success and sol.method == "highs-ds"
    assert sol.message.startswith("auto: ipm not certified") and "fell back to highs-ds" in sol.message
    _agree(ref, sol)


# --------------------------------------------------------------------------- load sweeps

def test_biaxial_stresses_are_the_papers_seven():
    st = np.array(biaxial_stresses())
    assert st.shape == (7, 3)
    np.testing.assert_allclose(st[:, 0] + st[:, 1], 2.0)
    np.testing.assert_allclose(st[:, 0] / st[:, 1], [0.361, 0.5, 2 / 3, 1.0, np.sqrt(3.0), 3.0, 10.0])
    assert np.all(st[:, 2] == 0)


@pytest.mark.parametrize("bc,make", [CASES[0], CASES[2]], ids=["periodic-30x30", "walls-hex"])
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
            _agree(cold, sol)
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
    _agree(ref, sol)


@pytest.mark.validation
@pytest.mark.parametrize("stress", [(1.0, 1.0, 0.0), (1.5, 0.5, 0.2)], ids=["isotropic", "sheared"])
def test_a_cell_above_the_reduction_size_finds_the_set_of_the_whole_normal_matrix(stress, monkeypatch):
    """250 × 250 (1.25e5 unknowns, above REDUCE_MIN_UNKNOWNS): the interior point on reduced normal matrices and on
    the whole one find the same exactly certified set and forces (HiGHS would take too long here)."""
    assert 2 * 250 * 250 >= ipm_module.REDUCE_MIN_UNKNOWNS
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = fc.assemble(fc.periodic_cell(250, 250, seed=3), "periodic", stress)
    red = solve_ipm(p, progress=False).raise_for_status()
    assert red.trajectory["kept"].min() < 0.6
    monkeypatch.setattr(ipm_module, "REDUCE_MIN_UNKNOWNS", 10**12)
    whole = solve_ipm(p, progress=False).raise_for_status()
    assert whole.trajectory["kept"].min() == 1.0
    for sol in (red, whole):
        assert sol.certificate.isostaticity.self_stress_free is True
    _agree(whole, red)


@pytest.mark.validation
def test_a_whole_closed_row_under_sigma_ratio_10_is_resolved_by_the_proximal_term():
    """Periodic 112 × 112 (seed 2) under σ11/σ22 = 10: HiGHS's optimum holds a whole row of direction 1. With the
    proximal term (the default) the interior point's set is HiGHS's, certified, with HiGHS's forces; without it
    (proximal=0) the row's slide is lost in the normal equations, the primal residual stalls near 1e-6 and
    the interior point's sets fail their certificate."""
    p = fc.assemble(fc.periodic_cell(112, 112, alpha=0.01, seed=2), "periodic", tuple(biaxial_stresses()[6]))
    ref = fc.solve(p, method="highs-ds")
    assert ref.success, ref.message
    assert [len(d) for d in finalize.complete_lines(p, np.nonzero(ref.active)[0])] == [1, 0, 0]
    sol = solve_ipm(p)
    assert sol.success, sol.message
    _agree(sol, ref)
    bare = solve_ipm(p, proximal=0.0)
    assert not bare.success and max(bare.trajectory["primal"][-5:]) > 1e-7


@pytest.mark.validation
def test_walls_hexagon_whose_final_set_drops_a_weak_structure_is_certified():
    """Walls hexagon p = 40, seed 1: the interior point's last sets miss a weak structure (12 contacts of
    2e-4 f_s) that its sets at μ ≈ 1e-7 had; the replay of those sets and the U-only mending give HiGHS's
    solution (before session 3 this sample failed under ipm and fell back to HiGHS)."""
    p = fc.assemble(fc.hexagon(40, seed=1), "walls")
    ref = fc.solve(p, method="highs-ds").raise_for_status()
    sol = fc.solve(p, method="ipm", progress=False).raise_for_status()
    _agree(ref, sol)


@pytest.mark.validation
def test_an_early_set_with_a_self_stress_does_not_send_the_earlier_sets_to_the_exact_solve(monkeypatch):
    """Periodic 160×160, seed 1: the early set of iteration 23 (101 undecided) carries a self-stress. The sets of
    the iterations before are not tried until the iteration settles (they were, at 1.75 s each, before session
    6): one failed set, then iteration 24's certifies."""
    from forcechain.solvers import ipm
    calls = []
    real = ipm.finish
    monkeypatch.setattr(ipm, "finish", lambda *a, **k: calls.append(a[5]) or real(*a, **k))  # a[5]: the iteration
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
    (before session 4 the interior point ran to its 80-iteration cap and the sweep fell back to HiGHS)."""
    from forcechain.solvers.ipm import biaxial_stresses
    p = fc.assemble(fc.periodic_cell(112, 112, alpha=0.01, seed=1), "periodic", biaxial_stresses()[5])
    sol = fc.solve(p, method="ipm", progress=False).raise_for_status()
    ref = fc.solve(p, method="highs-ds").raise_for_status()
    _agree(ref, sol)


@pytest.mark.parametrize("others, n, cores, expected", [
    (0.0, 10**4, 2, 2), (0.4, 10**4, 2, 2), (1.0, 10**4, 2, 1), (6.0, 10**4, 2, 1),
    (6.0, 10**6, 2, 2), (2.0, 10**4, 8, 6), (0.0, 10**4, 1, 1)])
def test_default_threads_take_the_idle_cores_below_a_million_unknowns(monkeypatch, others, n, cores, expected):
    """Below a million unknowns, the cores that other processes' running threads leave; from it on, all."""
    monkeypatch.setattr(finalize, "_others_running", lambda: others)
    assert finalize.default_threads(n, cores) == expected


@pytest.mark.skipif(not os.path.exists("/proc/loadavg"), reason="Linux /proc")
def test_other_processes_running_threads_are_counted_without_this_ones():
    """A spinning child process is counted as a running thread of another process."""
    import subprocess
    import sys
    import time
    child = subprocess.Popen([sys.executable, "-c", "import time\nt = time.time()\nwhile time.time() - t < 20: pass"])
    try:
        time.sleep(0.5)
        busy = max(finalize._others_running() for _ in range(5))
    finally:
        child.kill()
        child.wait()
    assert busy >= 1.0


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("n,mtype,order,two_level", [(finalize.TWO_LEVEL_MIN_UNKNOWNS - 1, 2, False, False),
                                                     (finalize.TWO_LEVEL_MIN_UNKNOWNS, 2, False, True),
                                                     (finalize.TWO_LEVEL_MIN_UNKNOWNS, 2, True, False),
                                                     (finalize.TWO_LEVEL_MIN_UNKNOWNS, -2, False, False)])
def test_pardiso_two_level_factorisation_only_where_it_pays(n, mtype, order, two_level):
    """The improved two-level factorisation is asked for on SPD matrices from TWO_LEVEL_MIN_UNKNOWNS on (below it
    PARDISO is 3–5× slower with it), never on indefinite ones nor with the caller's elimination order (with which
    it solves wrongly), and the factor solves in every case."""
    main = 4.0 + np.arange(n) % 3
    A = sp.diags([main, -np.ones(n - 1)], [0, 1], format="csr")  # upper triangle of a tridiagonal SPD matrix
    A.sort_indices()
    perm = np.random.default_rng(2).permutation(n) if order else None
    fac = finalize.PardisoFactor(A, mtype=mtype, threads=1, perm=perm)
    try:
        assert bool(fac.iparm[23] == 10) == two_level
        b = np.random.default_rng(0).standard_normal(n)
        x = fac.factor().solve(b)
        full = A + sp.triu(A, k=1).T
        np.testing.assert_allclose(full @ x, b, atol=1e-12 * np.abs(b).max())
    finally:
        fac.free()


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("columns", [1, 2, 3, 4, 5])
def test_an_indefinite_pardiso_solve_of_a_few_columns_pads_them_and_gives_each_column_its_own_answer(columns,
                                                                                                    monkeypatch):
    """A bordered (indefinite) factor solves 2 or 3 right-hand sides as PAD_RHS columns (PARDISO's faster blocked
    path), and hands back exactly the columns asked for, each equal to its own one-column solve; 1 column and
    PAD_RHS or more go as they are."""
    rng = np.random.default_rng(5)
    G = sp.hstack([sp.identity(60), sp.random(60, 40, density=0.1, random_state=rng)]).tocsr()  # full row rank
    K = finalize._bordered_matrix(G)  # [[I, Gᵀ], [G, 0]]: nonsingular, indefinite
    fac = finalize.PardisoFactor(finalize._upper_with_diagonal(K), mtype=-2, threads=1).factor()
    seen = []
    call = fac._call
    monkeypatch.setattr(fac, "_call", lambda phase, b, x, nrhs: (seen.append(nrhs), call(phase, b, x, nrhs)))
    try:
        b = rng.standard_normal((K.shape[0], columns))
        x = fac.solve(b)
        assert x.shape == b.shape and x.dtype == np.float64
        assert seen[0] == (finalize.PAD_RHS if 1 < columns < finalize.PAD_RHS else columns)
        np.testing.assert_allclose(K @ x, b, atol=1e-9 * np.abs(b).max())
        for j in range(columns):
            np.testing.assert_allclose(x[:, j], fac.solve(b[:, j]), rtol=1e-10, atol=1e-12 * np.abs(x).max())
        assert fac.solve(b[:, 0]).shape == (K.shape[0],)
    finally:
        fac.free()


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
def test_a_pardiso_factor_still_held_at_interpreter_exit_is_not_released_through_mkl(monkeypatch):
    """A factor nobody freed is left to the process's exit: its __del__ calls into MKL only while the interpreter
    runs (at exit the ctypes call could no longer import what it needs and printed "Exception ignored ...
    sys.meta_path is None"); otherwise __del__ releases it."""
    import sys
    fac = finalize.PardisoFactor(sp.identity(50, format="csr"), mtype=2, threads=1).factor()
    calls = []
    monkeypatch.setattr(fac, "_call", lambda *a: calls.append(a[0]))
    monkeypatch.setattr(sys, "is_finalizing", lambda: True)
    fac.__del__()
    assert calls == []
    monkeypatch.setattr(sys, "is_finalizing", lambda: False)
    fac.__del__()
    assert calls == [-1]
    assert not fac._alive
    monkeypatch.undo()
    fac._alive = True
    fac.free()  # the real release


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
def test_pardiso_keeps_the_thread_count_of_its_analysis(monkeypatch):
    """PARDISO keeps per-thread state from its analysis: a factor made with MKL's default count keeps it
    when MKL's global count changes before its factorisation (as a caller's threadpoolctl may), and
    solves correctly; below PARALLEL_MIN_UNKNOWNS it takes the cores other processes leave idle."""
    from threadpoolctl import ThreadpoolController
    p = fc.assemble(fc.periodic_cell(30, 30, seed=1), "periodic")
    monkeypatch.setattr(finalize, "_others_running", lambda: 9.0)  # a busy machine: one thread
    ne_small = NormalEquations(p)
    assert ne_small.factor.threads == 1
    ne_small.free()
    monkeypatch.setattr(finalize, "PARALLEL_MIN_UNKNOWNS", 0)
    ne = NormalEquations(p)
    pinned = ne.factor.threads
    assert pinned == finalize._load_mkl().MKL_Get_Max_Threads()
    D = np.random.default_rng(0).uniform(0.5, 2.0, p.n_contacts)
    with ThreadpoolController().select(internal_api="mkl").limit(limits=1):
        ne.assemble_factor(D, 0.0)
        assert ne.factor.threads == pinned
        rhs = np.random.default_rng(1).standard_normal(ne.m)
        x = ne.solve(D, rhs, refine=0)
    ne.free()
    np.testing.assert_allclose(ne.GT(D * ne.G(x)), rhs, atol=1e-9 * np.abs(rhs).max())
