"""The contract every method of the front door keeps (scipy.optimize-style): the same Solution fields, a
certificate that holds, the identities of docs/theory.md, "Identities that hold sample by sample", and the
same active set and forces as HiGHS dual simplex, on one sample of each boundary condition.

The class is run once per method of :func:`forcechain.available_methods`; a new method is covered by
registering it, not by writing new tests.
"""
import numpy as np
import pytest

import forcechain as fc
from solver_cases import agree

#: One small sample per boundary condition (the cases of the solver grid), and a load that is not isotropic.
SAMPLES = {
    "periodic": lambda: fc.periodic_cell(30, 30, alpha=0.01, seed=11),
    "walls": lambda: fc.hexagon(9, seed=11),
    "pressure": lambda: fc.hexagon(9, seed=11),
}
STRESS = (1.2, 0.9, 0.1)


@pytest.fixture(scope="module")
def references():
    out = {}
    for bc, make in SAMPLES.items():
        p = fc.assemble(make(), bc, STRESS)
        out[bc] = (p, fc.solve(p, method="highs-ds").raise_for_status())
    return out


@pytest.fixture(scope="module")
def solved(references):
    cache = {}

    def get(method, bc):
        if (method, bc) not in cache:
            p, _ = references[bc]
            cache[method, bc] = fc.solve(p, method=method, progress=False)
        return cache[method, bc]
    return get


@pytest.mark.parametrize("bc", list(SAMPLES))
@pytest.mark.parametrize("method", fc.available_methods())
class TestContract:
    """What every method returns on every boundary condition."""

    def test_is_certified_with_its_name_and_status(self, solved, method, bc):
        sol = solved(method, bc)
        assert sol.success and sol.status == "optimal", sol.message
        assert sol.certificate.ok and sol.certificate.worst <= sol.certificate.tol
        if method != "auto":
            assert sol.method == ("highs-ds" if method == "highs" else method)
        assert sol.solve_seconds > 0 and sol.iterations >= 0 and sol.solver_version

    def test_the_lp_identities_hold(self, solved, method, bc):
        sol = solved(method, bc)
        p = sol.problem
        fs, hs = p.force_scale, p.gap_scale
        assert sol.force.min() >= -1e-9 * fs
        assert np.all(sol.force[~sol.active] == 0.0)
        np.testing.assert_allclose(p.G.T @ sol.force, p.F, atol=1e-8 * np.abs(p.F).max())
        gap = sol.gap
        assert gap.min() >= -1e-8 * hs
        assert np.abs(sol.force * gap).max() <= 1e-8 * fs * hs
        np.testing.assert_allclose(p.h0 @ sol.force, p.F @ sol.U, rtol=1e-8)  # no duality gap
        np.testing.assert_allclose(sol.stress, STRESS, atol=1e-8 * max(STRESS))  # eq. 3
        # direction sums: Σ_{C_k} f = (N/3) F_k (eq. 4 and 5 with A = N a²/(2√3))
        sums = np.bincount(p.contact_dir - 1, weights=sol.force, minlength=3)
        np.testing.assert_allclose(sums, p.n_contacts / 3 * p.direction_force_target, rtol=1e-8)
        if bc == "periodic":  # Σ h = 3n a (δ̄ − (ε11 + ε22)/2)
            s, e = p.sample, sol.strain
            np.testing.assert_allclose(gap.sum(), 3 * s.n_discs * s.spacing * (s.delta.mean() - (e[0] + e[1]) / 2),
                                       rtol=1e-9)

    def test_agrees_with_highs_dual_simplex(self, references, solved, method, bc):
        _, ref = references[bc]
        agree(ref, solved(method, bc))

    def test_reports_the_same_fields(self, references, solved, method, bc):
        _, ref = references[bc]
        sol = solved(method, bc)
        assert set(sol.summary()) == set(ref.summary())
        assert sol.certificate.isostaticity.self_stress_free is True
        iso = sol.certificate.isostaticity
        assert iso.n_active == sol.n_active and iso.dof_balance <= 0


def test_the_contract_covers_every_method():
    """The parametrisation above is the front door's own list: nothing registered escapes the contract."""
    assert set(fc.available_methods()) == {"auto", *fc.solvers.METHODS}
    assert len(fc.available_methods()) >= 6

