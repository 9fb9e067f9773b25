"""Shared cases and comparisons of the solver tests (test_ipm, test_exact, test_linalg, test_contract)."""
import numpy as np

from forcechain.solvers.linalg import pardiso_available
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


def agree(a, b):
    """Same active set (boolean mask), same forces (rel 1e-8), same work A σ:ε; same strain where unique.

    ε is unique only when the active network resists every macroscopic strain: never on a free
    boundary (docs/theory.md, "Pitfalls"), and not when the active network of a cell or a walled sample is
    floppy in a strain that does no work. When the two strains differ, that is checked instead.
    """
    p = a.problem
    np.testing.assert_array_equal(a.active, b.active)
    np.testing.assert_allclose(b.force, a.force, rtol=1e-8, atol=1e-10 * p.force_scale)
    np.testing.assert_allclose(b.work, a.work, rtol=1e-10)
    if p.n_strain:
        np.testing.assert_allclose(p.F[-p.n_strain:] @ b.strain, p.F[-p.n_strain:] @ a.strain, rtol=1e-10)
        if not np.allclose(b.strain, a.strain, rtol=1e-8, atol=1e-12):
            assert not _strain_is_unique(a), "the strain is unique but the two solvers disagree"


def flower(p, ref):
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


def face_lp_range(problem, sol, j):
    """[min, max] of strain component j over the dual optimal face {U : G U ≤ h0, G_B U = h0_B} (B the
    support of sol's forces), by scipy's linprog on the whole face (units: h_s for U)."""
    from scipy.optimize import linprog

    from forcechain.solution import strain_gradient
    hs = problem.gap_scale
    c = strain_gradient(problem)[:, j]
    gap = (problem.h0 - problem.G @ sol.U) / hs
    B = sol.active
    A = problem.G.tocsr()
    ends = []
    for sign in (1.0, -1.0):
        res = linprog(-sign * c, A_ub=A[~B], b_ub=gap[~B], A_eq=A[B], b_eq=np.zeros(int(B.sum())),
                      bounds=(None, None), method="highs-ds")
        assert res.status == 0, res.message
        ends.append(float(c @ sol.U + c @ res.x * hs))
    return sorted(ends)
