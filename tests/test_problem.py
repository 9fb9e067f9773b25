"""Assembly: the affine field, the loads and the virtual-work identities (docs/theory.md, "Boundary conditions")."""
import numpy as np
import pytest

import forcechain as fc
from forcechain.mechanics import lambdas_from_strain


EVERY_BC = [
    (fc.periodic_cell(8, 6, seed=0), "periodic"),
    (fc.rectangle(7, 6, seed=0), "walls"),
    (fc.hexagon(5, seed=0), "walls"),
    (fc.rectangle(7, 6, seed=0), "pressure"),
    (fc.hexagon(5, seed=0), "pressure"),
]


def _affine_U(problem, eps):
    """U of the affine field u = −ε·(x − centre); on a free boundary plus the rigid motion that zeroes the pins."""
    U = np.zeros(problem.n_dof)
    if problem.n_strain:
        U[-3:] = eps
        return U
    s = problem.sample
    xc = s.x - s.center
    u = -xc @ np.array([[eps[0], eps[2]], [eps[2], eps[1]]]).T
    pinned = np.argwhere(problem.disc_dof < 0)  # (disc, component) pairs
    # rigid motion t + ω(−y, x) chosen so that u vanishes on the pinned components
    M = np.array([[1.0 if c == 0 else 0.0, 1.0 if c == 1 else 0.0, -xc[d, 1] if c == 0 else xc[d, 0]] for d, c in pinned])
    t = np.linalg.solve(M, -u[pinned[:, 0], pinned[:, 1]])
    u = u + t[:2] + t[2] * np.column_stack([-xc[:, 1], xc[:, 0]])
    ok = problem.disc_dof >= 0
    U[problem.disc_dof[ok]] = u[ok]
    return U


@pytest.mark.parametrize("sample,bc", EVERY_BC)
def test_affine_field_gives_n_eps_n(sample, bc):
    """u = −ε·x is admissible for every BC: δu_l = a n_l·ε·n_l (pressure: up to the pinned gauge)."""
    p = fc.assemble(sample, bc)
    eps = np.array([0.3, -0.1, 0.07])
    lam = lambdas_from_strain(eps)
    du = p.G @ _affine_U(p, eps)
    np.testing.assert_allclose(du, sample.spacing * lam[p.contact_dir - 1], atol=1e-12)


@pytest.mark.parametrize("sample,bc", EVERY_BC)
@pytest.mark.parametrize("stress", [(1.0, 1.0, 0.0), (2.0, 1.0, 0.3), (0.7, 1.5, -0.2)])
def test_uniform_field_is_admissible_and_gives_eq3(sample, bc, stress):
    """f_l = b_k = (N/3) F_k/|C_k| balances the load, and eq. 3 returns the imposed σ."""
    p = fc.assemble(sample, bc, stress)
    b = (p.n_contacts / 3) * p.direction_force_target / p.direction_counts
    f = b[p.contact_dir - 1]
    np.testing.assert_allclose(p.G.T @ f, p.F, atol=1e-12 * max(1, np.abs(p.F).max()))
    np.testing.assert_allclose(fc.certificate.stress_from_forces(p, f), stress, atol=1e-12)


def test_pressure_load_is_self_equilibrated():
    for s in (fc.rectangle(9, 8, seed=0), fc.hexagon(6, seed=0)):
        p = fc.assemble(s, "pressure", (1.3, 0.8, 0.2))
        b = (p.n_contacts / 3) * p.direction_force_target / p.direction_counts
        # rebuild the full disc loads (pins included) from the uniform field
        f = b[p.contact_dir - 1]
        Fd = np.zeros((s.n_discs, 2))
        np.add.at(Fd, p.contact_i, f[:, None] * p.normal)
        np.add.at(Fd, p.contact_j, -f[:, None] * p.normal)
        np.testing.assert_allclose(Fd.sum(axis=0), 0, atol=1e-11)
        xc = s.x - s.center
        torque = np.sum(xc[:, 0] * Fd[:, 1] - xc[:, 1] * Fd[:, 0])
        assert abs(torque) < 1e-10


def test_area_conventions():
    s = fc.periodic_cell(10, 8, seed=0)
    p = fc.assemble(s, "periodic")
    np.testing.assert_allclose(p.area, np.prod(s.box))  # A = N a²/(2√3) is the cell area
    w = fc.assemble(fc.hexagon(6, seed=0), "walls")
    assert w.n_contacts == fc.hexagon(6).n_bonds - 6 * 5  # bonds between two wall discs belong to the wall
    np.testing.assert_allclose(w.area, w.n_contacts / (2 * np.sqrt(3)))


def test_bc_sample_mismatch_errors():
    with pytest.raises(fc.InputError, match="bc = 'periodic' needs a periodic cell, not a hexagon: use bc='walls'"):
        fc.assemble(fc.hexagon(4), "periodic")
    with pytest.raises(fc.InputError, match="bc = .walls. needs a bounded sample, not a periodic cell: use bc=.periodic."):
        fc.assemble(fc.periodic_cell(6, 6), "walls")
    with pytest.raises(fc.InputError, match="unknown: use one of periodic, walls, pressure"):
        fc.assemble(fc.hexagon(4), "slip")
    with pytest.raises(fc.InputError, match="no inner disc|has none"):
        fc.assemble(fc.rectangle(2, 5), "walls")
    with pytest.raises(fc.InputError, match="degenerate"):
        fc.assemble(fc.hexagon(4, alpha=0.0), "pressure")


def test_small_periodic_cell_warns():
    import warnings
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        fc.assemble(fc.periodic_cell(10, 10), "periodic")
    assert any(issubclass(x.category, fc.SmallCellWarning) for x in w)


def test_walls_on_rectangle_warn_of_corner_struts():
    with pytest.warns(fc.CornerStrutWarning, match="cut the corners"):
        fc.assemble(fc.rectangle(10, 10, seed=0), "walls")
