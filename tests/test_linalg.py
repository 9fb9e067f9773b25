"""The solvers' linear algebra: the normal matrix Gᵀ D G and its reduced form, the conjugate gradients it
preconditions, the Krylov iterations, and the PARDISO binding (precision, two-level factorisation, padded
solves, thread policy and release).

Every check is an identity (the matrix against its definition, a solve against its right-hand side) or a
hand-made case; nothing is a stored number.
"""
import numpy as np
import pytest
import scipy.sparse as sp

import forcechain as fc
from forcechain.solvers.linalg import (NormalEquations, PardisoFactor, cgls, pardiso, pardiso_available, pcg,
                                       upper_with_diagonal)
from forcechain.solvers.settings import PardisoSettings
from solver_cases import BACKENDS, CASES

TWO_LEVEL = PardisoSettings().two_level_min_unknowns
PAD_RHS = PardisoSettings().pad_rhs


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
def test_a_reduced_normal_matrix_replaces_the_dropped_rows_by_their_disc_blocks(bc, make, backend):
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
        err = np.abs(K @ red.solve(D, rhs, refine=1, cg_iterations=100) - rhs).max()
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
def test_the_conjugate_gradients_stop_on_the_residual_scaled_entry_by_entry(backend):
    """On a reduced matrix, NormalEquations.solve stops its conjugate gradients once max |r / scale| is below atol
    (the interior point passes the primal residual's scale: 1 on the discs, |F_ε| on the strain rows): rows with a
    large scale no longer hold them to a tolerance meant for the others, and the answer meets the scaled one."""
    p = fc.assemble(fc.periodic_cell(12, 12, alpha=0.01, seed=2), "periodic", (1.0, 1.0, 0.0))
    rng = np.random.default_rng(6)
    D = rng.lognormal(0.0, 2.0, p.n_contacts)
    ne = NormalEquations(p, backend)
    red = ne.reduced(D > np.quantile(D, 0.4))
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
            x = red.solve(D, rhs, refine=1, atol=atol, scale=sc, cg_iterations=60)
            del red.solve_regularised
            r = rhs - K @ x
            assert np.abs(r / sc).max() <= atol
            counts[name] = len(calls)
        assert counts["scaled"] < counts["unscaled"]
    finally:
        red.free()
        ne.free()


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
    fac = PardisoFactor(upper, mtype=2, threads=1, single=True).factor()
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
        PardisoFactor(upper, mtype=-2, single=True)


@pytest.mark.parametrize("others, n, cores, expected", [
    (0.0, 10**4, 2, 2), (0.4, 10**4, 2, 2), (1.0, 10**4, 2, 1), (6.0, 10**4, 2, 1),
    (6.0, 10**6, 2, 2), (2.0, 10**4, 8, 6), (0.0, 10**4, 1, 1)])
def test_default_threads_take_the_idle_cores_below_a_million_unknowns(monkeypatch, others, n, cores, expected):
    """Below a million unknowns, the cores that other processes' running threads leave; from it on, all."""
    monkeypatch.setattr(pardiso, "_others_running", lambda: others)
    assert pardiso.default_threads(n, cores) == expected


def test_other_processes_running_threads_are_the_load_count_less_this_ones(tmp_path):
    """The running-thread count of /proc/loadavg (its fourth field) less this process's threads in state R: a
    hand-made /proc with 5 running threads, 2 of them this process's (and one of its threads sleeping), leaves
    3; with none of this process's threads running, one is still taken as its own (the caller)."""
    (tmp_path / "loadavg").write_text("2.10 1.90 1.80 5/412 98765\n")
    task = tmp_path / "task"
    for tid, state in ((1, "R"), (2, "S"), (3, "R")):
        (task / str(tid)).mkdir(parents=True)
        (task / str(tid) / "stat").write_text(f"{tid} (python (a) worker) {state} 1 1 1 0 -1\n")
    glob = str(task / "*" / "stat")
    assert pardiso._others_running(str(tmp_path / "loadavg"), glob) == 3.0
    for tid in (1, 3):
        (task / str(tid) / "stat").write_text(f"{tid} (python) S 1 1 1 0 -1\n")
    assert pardiso._others_running(str(tmp_path / "loadavg"), glob) == 4.0


@pytest.mark.skipif(not pardiso_available(), reason="needs MKL PARDISO")
@pytest.mark.parametrize("n,mtype,order,two_level", [(TWO_LEVEL - 1, 2, False, False),
                                                     (TWO_LEVEL, 2, False, True),
                                                     (TWO_LEVEL, 2, True, False),
                                                     (TWO_LEVEL, -2, False, False)])
def test_pardiso_two_level_factorisation_only_where_it_pays(n, mtype, order, two_level):
    """The improved two-level factorisation is asked for on SPD matrices from two_level_min_unknowns on (below it
    PARDISO is 3–5× slower with it), never on indefinite ones nor with the caller's elimination order (with which
    it solves wrongly), and the factor solves in every case."""
    main = 4.0 + np.arange(n) % 3
    A = sp.diags([main, -np.ones(n - 1)], [0, 1], format="csr")  # upper triangle of a tridiagonal SPD matrix
    A.sort_indices()
    perm = np.random.default_rng(2).permutation(n) if order else None
    fac = PardisoFactor(A, mtype=mtype, threads=1, perm=perm)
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
    """A bordered (indefinite) factor solves 2 or 3 right-hand sides as pad_rhs columns (PARDISO's faster blocked
    path), and hands back exactly the columns asked for, each equal to its own one-column solve; 1 column and
    pad_rhs or more go as they are."""
    rng = np.random.default_rng(5)
    G = sp.hstack([sp.identity(60), sp.random(60, 40, density=0.1, random_state=rng)]).tocsr()  # full row rank
    K = sp.bmat([[sp.identity(100), G.T], [G, None]], format="csr")  # [[I, Gᵀ], [G, 0]]: nonsingular, indefinite
    fac = PardisoFactor(upper_with_diagonal(K), mtype=-2, threads=1).factor()
    seen = []
    call = fac._call
    monkeypatch.setattr(fac, "_call", lambda phase, b, x, nrhs: (seen.append(nrhs), call(phase, b, x, nrhs)))
    try:
        b = rng.standard_normal((K.shape[0], columns))
        x = fac.solve(b)
        assert x.shape == b.shape and x.dtype == np.float64
        assert seen[0] == (PAD_RHS if 1 < columns < PAD_RHS else columns)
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
    fac = PardisoFactor(sp.identity(50, format="csr"), mtype=2, threads=1).factor()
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
    solves correctly; below parallel_min_unknowns it takes the cores other processes leave idle."""
    from threadpoolctl import ThreadpoolController
    p = fc.assemble(fc.periodic_cell(30, 30, seed=1), "periodic")
    monkeypatch.setattr(pardiso, "_others_running", lambda: 9.0)  # a busy machine: one thread
    ne_small = NormalEquations(p)
    assert ne_small.factor.threads == 1
    ne_small.free()
    ne = NormalEquations(p, pardiso=PardisoSettings(parallel_min_unknowns=0))
    pinned = ne.factor.threads
    assert pinned == pardiso._load_mkl().MKL_Get_Max_Threads()
    D = np.random.default_rng(0).uniform(0.5, 2.0, p.n_contacts)
    with ThreadpoolController().select(internal_api="mkl").limit(limits=1):
        ne.assemble_factor(D, 0.0)
        assert ne.factor.threads == pinned
        rhs = np.random.default_rng(1).standard_normal(ne.m)
        x = ne.solve(D, rhs, refine=0)
    ne.free()
    np.testing.assert_allclose(ne.GT(D * ne.G(x)), rhs, atol=1e-9 * np.abs(rhs).max())



def test_pcg_solves_an_spd_system_to_its_tolerance_by_either_residual():
    """Preconditioned CG on a 2-D Laplacian plus a shift, Jacobi-preconditioned: the recurrence and the
    true-residual variants both reach the tolerance and the same answer as a direct solve; a zero right-hand
    side returns at once."""
    k = 20
    L = sp.diags([2.0 * np.ones(k), -np.ones(k - 1), -np.ones(k - 1)], [0, 1, -1])
    A = (sp.kronsum(L, L) + 0.1 * sp.eye(k * k)).tocsr()
    b = np.random.default_rng(1).standard_normal(k * k)
    d = A.diagonal()
    exact = sp.linalg.spsolve(A.tocsc(), b)
    for true_residual in (False, True):
        x, err = pcg(lambda v: A @ v, lambda r: r / d, b, np.zeros(k * k), maxiter=500, tol=1e-12,
                     true_residual=true_residual)
        assert err <= 1e-12 and np.abs(b - A @ x).max() <= 1e-11
        np.testing.assert_allclose(x, exact, rtol=1e-9, atol=1e-10)
    x, err = pcg(lambda v: A @ v, lambda r: r / d, np.zeros(k * k), np.zeros(k * k), maxiter=5, tol=1e-12)
    assert err == 0.0 and not x.any()


def test_cgls_gives_the_least_squares_answer_of_an_inconsistent_system():
    """CGLS on a tall random system with a right-hand side outside its range: the normal equations' solution
    (numpy's lstsq), with the exact preconditioner (AᵀA)⁻¹ after a step or two."""
    rng = np.random.default_rng(2)
    A = rng.standard_normal((60, 12))
    b = rng.standard_normal(60)
    AtA_inv = np.linalg.inv(A.T @ A)
    x, res = cgls(lambda v: A @ v, lambda r: A.T @ r, lambda g: AtA_inv @ g, b, np.zeros(12), 1.0)
    np.testing.assert_allclose(x, np.linalg.lstsq(A, b, rcond=None)[0], rtol=1e-10)
    assert res == pytest.approx(np.abs(b - A @ x).max())
