"""Any packing in 2-D and 3-D: the FCC model, packings built from arrays and read from files, the generic
assembly, and the 2-D lattice as one generator of the same core.

Every check is an identity, an independent solver (HiGHS) or a round trip; nothing is a stored number.
"""
import json
import warnings

import numpy as np
import pytest

import forcechain as fc
from forcechain.errors import InputError, UnsustainableLoadError
from forcechain.mechanics import FCC_DIRECTIONS, SQRT2, check_sustainable_fcc, fcc_direction_coefficients
from forcechain.packing_io import read_packing, write_packing
from solver_cases import agree

ISO3 = (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
ANISO3 = (1.3, 0.9, 1.0, 0.1, -0.05, 0.08)


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.SmallCellWarning)
        yield


# --------------------------------------------------------------------------- the FCC model

def test_fcc_numbering_basis_and_bond_directions_are_the_documented_ones():
    """Sphere ((ix·ny + iy)·nz + iz)·4 + b sits at a√2·((ix, iy, iz) + basis_b); every bond j of i along k is the
    sphere at x_i + a n_k (modulo the cell); twelve neighbours each, 6n bonds."""
    nx, ny, nz, a = 3, 4, 5, 1.3
    s = fc.fcc_cell(nx, ny, nz, seed=1, spacing=a)
    basis = np.array([[0, 0, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]])
    ix, iy, iz, b = 2, 1, 3, 2
    k = ((ix * ny + iy) * nz + iz) * 4 + b
    np.testing.assert_allclose(s.x[k], a * SQRT2 * (np.array([ix, iy, iz]) + basis[b]), rtol=1e-14)
    assert s.n_discs == 4 * nx * ny * nz and s.n_bonds == 6 * s.n_discs and np.all(s.n_neighbors == 12)
    r = s.x[s.bond_j] - s.x[s.bond_i]
    r -= s.box * np.round(r / s.box)
    np.testing.assert_allclose(r, a * FCC_DIRECTIONS[s.bond_dir - 1], atol=1e-12)
    np.testing.assert_allclose(s.box, a * SQRT2 * np.array([nx, ny, nz]))
    block = fc.fcc_block(2, 2, 2, seed=1)
    assert block.perimeter.sum() == np.count_nonzero(block.n_neighbors < 12) and not block.perimeter.all()
    assert block.dimension == 3 and block.label == "fcc-block 2x2x2"


def test_fcc_sustainability_is_every_direction_coefficient_non_negative():
    """σ = Σ c_k n_k n_k with unique c (isotropic: c_k = P/2); a shear beyond the cone names the direction."""
    np.testing.assert_allclose(fcc_direction_coefficients(ISO3), 0.5, rtol=1e-14)
    c = fcc_direction_coefficients(ANISO3)
    rebuilt = sum(ck * np.outer(n, n) for ck, n in zip(c, FCC_DIRECTIONS))
    np.testing.assert_allclose(rebuilt[[0, 1, 2, 1, 0, 0], [0, 1, 2, 2, 2, 1]], ANISO3, atol=1e-14)
    np.testing.assert_allclose(check_sustainable_fcc(ISO3, 2.0), 0.5 * 4 / SQRT2)
    with pytest.raises(UnsustainableLoadError, match=r"c_6 = -0.5 < 0 along direction 6, n = \(0, 1, -1\)/√2"):
        fc.assemble(fc.fcc_cell(4, 4, 4, seed=1), "periodic", (1, 1, 1, 1, 0, 0))
    with pytest.raises(InputError, match="not six numbers: give σ11, σ22, σ33, σ23, σ13, σ12"):
        fc.assemble(fc.fcc_cell(4, 4, 4, seed=1), "periodic", (1, 1, 0))


@pytest.mark.parametrize("bc,make", [("periodic", lambda: fc.fcc_cell(5, 5, 5, seed=2)),
                                     ("walls", lambda: fc.fcc_block(4, 4, 4, seed=2)),
                                     ("pressure", lambda: fc.fcc_block(4, 4, 4, seed=2))],
                         ids=["periodic", "walls", "pressure"])
@pytest.mark.parametrize("stress", [ISO3, ANISO3], ids=["isotropic", "anisotropic"])
def test_fcc_identities_and_agreement_with_highs(bc, make, stress):
    """The interior point and HiGHS give the same active set and forces; duality, Gᵀf = F, eq. 3 and the
    direction sums hold; the six strain components are those of the cell, or eq. 7's FCC form."""
    p = fc.assemble(make(), bc, stress)
    ref = fc.solve(p, method="highs-ds")
    sol = fc.solve(p, method="ipm", progress=False)
    assert ref.success and sol.success, (ref.message, sol.message)
    agree(ref, sol)
    np.testing.assert_allclose(p.G.T @ sol.force, p.F, atol=1e-9 * np.abs(p.F).max())
    np.testing.assert_allclose(p.h0 @ sol.force, p.F @ sol.U, rtol=1e-9)
    np.testing.assert_allclose(sol.stress, stress, atol=1e-9)
    assert sol.strain.shape == (6,) and sol.lambdas.shape == (6,) and p.dimension == 3
    sums = np.bincount(p.contact_dir - 1, weights=sol.force, minlength=6)
    np.testing.assert_allclose(sums, p.n_contacts / 6 * p.direction_force_target, rtol=1e-9)
    if bc == "pressure":  # λ_k = n_k·ε·n_k: eq. 7's inverse
        eps = p.strain_tensor(sol.strain)
        np.testing.assert_allclose(np.einsum("ki,ij,kj->k", FCC_DIRECTIONS, eps, FCC_DIRECTIONS), sol.lambdas,
                                   rtol=1e-10)
    assert sol.certificate.isostaticity.self_stress_free is True


def test_fcc_periodic_approaches_sum_to_the_trace_of_the_strain():
    """In a periodic FCC cell the fluctuations cancel along every closed line, so Σ_l δu_l = a Σ_k |C_k|
    n_k·ε·n_k = 2 n a tr ε (|C_k| = n, and Σ_k n_k n_k = 2·I)."""
    s = fc.fcc_cell(6, 6, 6, seed=4)
    sol = fc.solve(fc.assemble(s, "periodic"), method="ipm", progress=False).raise_for_status()
    e = sol.strain
    np.testing.assert_allclose((sol.problem.G @ sol.U).sum(), 2 * s.n_discs * s.spacing * (e[0] + e[1] + e[2]),
                               rtol=1e-9)


# --------------------------------------------------------------------------- packings from arrays

def _jittered(seed=0, n=(30, 34), jitter=0.002):
    """A disordered 2-D packing: a triangular lattice with jittered centres and polydisperse diameters."""
    s = fc.periodic_cell(*n, seed=seed)
    rng = np.random.default_rng(seed)
    x = s.x + rng.uniform(-jitter, jitter, s.x.shape)
    d = 1.0 - rng.uniform(0.006, 0.016, s.n_discs)
    return fc.make_packing(x, d, box=s.box)


def test_a_jittered_packing_has_no_lattice_labels_and_the_two_solvers_agree():
    pk = _jittered()
    assert pk.directions is None and np.all(pk.direction == 0)
    p = fc.assemble(pk, "periodic")
    assert p.direction_force_target is None and p.length is not None
    ref = fc.solve(p, method="highs-ds")
    sol = fc.solve(p, method="ipm", progress=False)
    assert ref.success and sol.success
    agree(ref, sol)
    np.testing.assert_allclose(sol.stress, (1, 1, 0), atol=1e-9)
    s = sol.summary()
    assert s["dimension"] == 2 and s["lambda"] is None and len(s["strain"]) == 3


def test_contacts_are_the_pairs_within_the_cutoff_and_their_normals_point_from_i_to_j():
    pk = _jittered(seed=3)
    r = pk.x[pk.contact_j] - pk.x[pk.contact_i]
    r -= pk.box * np.round(r / pk.box)
    np.testing.assert_allclose(r, pk.length[:, None] * pk.normal, atol=1e-12)
    gap = pk.length - 0.5 * (pk.diameters[pk.contact_i] + pk.diameters[pk.contact_j])
    np.testing.assert_allclose(pk.h0, gap, atol=1e-15)
    assert pk.h0.max() <= pk.cutoff * pk.diameters.mean() and pk.h0.min() >= 0
    # every pair within the cutoff is found (brute force on this small packing)
    i, j = np.triu_indices(pk.n_particles, 1)
    rr = pk.x[j] - pk.x[i]
    rr -= pk.box * np.round(rr / pk.box)
    g = np.linalg.norm(rr, axis=1) - 0.5 * (pk.diameters[i] + pk.diameters[j])
    assert np.count_nonzero(g <= pk.cutoff * pk.diameters.mean()) == pk.n_contacts


def test_overlaps_are_refused_with_the_worst_one_and_shrink_removes_them():
    s = fc.periodic_cell(20, 24, seed=1)
    d = np.array(s.diameters)
    d[5] = 1.01  # overlaps its neighbours by up to 0.01 − their δ
    with pytest.raises(InputError, match=r"particles \d+ and \d+ overlap by .*pass shrink=True"):
        fc.make_packing(s.x, d, box=s.box)
    pk = fc.make_packing(s.x, d, box=s.box, shrink=True)
    neighbours = np.concatenate([s.bond_j[s.bond_i == 5], s.bond_i[s.bond_j == 5]])
    worst = 0.5 * (1.01 + d[neighbours].max()) - 1.0  # the worst overlap: with disc 5's largest neighbour
    assert pk.shrunk == pytest.approx(worst, rel=1e-9) and pk.h0.min() == 0.0
    np.testing.assert_allclose(pk.diameters, d - pk.shrunk)


@pytest.mark.parametrize("change, match", [
    ({"x": [[0.0, np.nan]]}, "non-finite position or diameter"),
    ({"diameters": [-1.0]}, "must be positive"),
    ({"box": [1.0]}, "must give 2 positive lengths"),
    ({"cutoff": -1}, "cutoff = -1 must be a finite number ≥ 0"),
])
def test_bad_packing_arrays_are_one_line_errors(change, match):
    base = {"x": [[0.0, 0.0]], "diameters": [1.0], "box": [3.0, 3.0], "cutoff": 0.05}
    args = {**base, **change}
    with pytest.raises(InputError, match=match):
        fc.make_packing(args["x"], args["diameters"], box=args["box"], cutoff=args["cutoff"])


def test_a_loose_particle_and_a_load_the_network_cannot_carry_are_one_line_errors():
    s = fc.periodic_cell(20, 24, seed=1)
    d = np.array(s.diameters)
    d[7] = 0.5  # far from all its neighbours: no candidate contact
    pk = fc.make_packing(s.x, d, box=s.box)
    with pytest.raises(InputError, match=r"particle 7 has no candidate contact .*raise the cutoff"):
        fc.assemble(pk, "periodic")
    # a single periodic row of touching discs carries σ11 but not σ22
    x = np.column_stack([np.arange(10.0), np.zeros(10)])
    row = fc.make_packing(x, np.full(10, 0.99), box=[10.0, 5.0])
    with pytest.raises(UnsustainableLoadError, match="cannot carry the stress .* infeasible"):
        fc.solve(fc.assemble(row, "periodic", (1.0, 1.0, 0.0)), method="highs-ds")


# --------------------------------------------------------------------------- files

@pytest.mark.parametrize("fmt,ext", [("lammps", "dump"), ("text", "txt"), ("text", "csv"), ("text", "npy"),
                                     ("gsd", "gsd")])
@pytest.mark.parametrize("dim", [2, 3])
def test_a_packing_written_and_read_back_is_the_same_network(tmp_path, fmt, ext, dim):
    if fmt == "gsd":
        pytest.importorskip("gsd")
    s = fc.periodic_cell(20, 24, seed=5) if dim == 2 else fc.fcc_cell(4, 4, 4, seed=5)
    pk = fc.make_packing(s.x, s.diameters, box=s.box)
    path = write_packing(tmp_path / f"p.{ext}", pk)
    back = read_packing(path, box=s.box if fmt == "text" else None)
    tol = 1e-6 if fmt == "gsd" else 1e-12  # GSD stores single precision
    assert back.dimension == dim and back.periodic
    np.testing.assert_array_equal(back.contact_i, pk.contact_i)
    np.testing.assert_array_equal(back.contact_j, pk.contact_j)
    np.testing.assert_allclose(back.normal, pk.normal, atol=tol)
    np.testing.assert_allclose(back.h0, pk.h0, atol=tol)
    np.testing.assert_allclose(back.box, pk.box, rtol=1e-7 if fmt == "gsd" else 1e-15)


@pytest.mark.parametrize("bc", ["periodic", "walls"])
def test_a_lattice_written_as_a_packing_gives_the_lattice_forces(tmp_path, bc):
    """The periodic lattice written to a LAMMPS dump and solved as a packing: the same contacts and forces as
    the lattice path (to rounding of |r|). Under walls the packing's volume is its box's, so its load, and
    its forces, are those of the lattice's scaled by the ratio of the two volumes."""
    s = fc.periodic_cell(40, 46, seed=3) if bc == "periodic" else fc.hexagon(12, seed=3)
    ref = fc.solve(fc.assemble(s, bc), method="ipm", progress=False).raise_for_status()
    path = write_packing(tmp_path / "lattice.dump", s)
    pk = read_packing(path, wall_types=[2]) if bc == "walls" else read_packing(path)
    assert pk.directions is not None  # the lattice's three directions are found again
    p = fc.assemble(pk, bc)
    sol = fc.solve(p, method="ipm", progress=False).raise_for_status()
    lookup = {(min(a, b), max(a, b)): k for k, (a, b) in enumerate(zip(ref.problem.contact_i, ref.problem.contact_j))}
    idx = np.array([lookup[(min(a, b), max(a, b))] for a, b in zip(p.contact_i, p.contact_j)])
    assert p.n_contacts == ref.problem.n_contacts
    scale = p.area / ref.problem.area
    np.testing.assert_allclose(sol.force, scale * ref.force[idx], rtol=1e-8, atol=1e-10 * p.force_scale)


def test_lammps_files_that_cannot_be_read_say_why(tmp_path):
    good = write_packing(tmp_path / "g.dump", fc.make_packing([[0, 0], [1, 0]], [1, 1], box=[4.0, 3.0]))
    text = open(good).read()
    tri = tmp_path / "tri.dump"
    tri.write_text(text.replace("ITEM: BOX BOUNDS pp pp pp", "ITEM: BOX BOUNDS xy xz yz pp pp pp"))
    with pytest.raises(InputError, match="triclinic box"):
        read_packing(tri)
    mixed = tmp_path / "mixed.dump"
    mixed.write_text(text.replace("ITEM: BOX BOUNDS pp pp pp", "ITEM: BOX BOUNDS pp ff pp"))
    with pytest.raises(InputError, match="periodic in some directions only"):
        read_packing(mixed)
    norad = tmp_path / "norad.dump"
    norad.write_text(text.replace(" diameter\n", " mass\n"))
    with pytest.raises(InputError, match="no radius or diameter column"):
        read_packing(norad)
    with pytest.raises(InputError, match="does not exist"):
        read_packing(tmp_path / "none.dump")
    weird = tmp_path / "p.weird"
    weird.write_text(text)
    with pytest.raises(InputError, match="not known from its extension '.weird': give format="):
        read_packing(weird)


def test_a_2d_lammps_dump_is_recognised_by_its_flat_z(tmp_path):
    s = fc.periodic_cell(20, 24, seed=2)
    path = write_packing(tmp_path / "flat.dump", s)
    rows = np.loadtxt(path, skiprows=9)
    assert rows.shape == (s.n_discs, 6) and np.all(rows[:, 4] == 0.0)  # z = 0, as LAMMPS writes under dimension 2
    back = read_packing(path)
    assert back.dimension == 2 and back.n_particles == s.n_discs


# --------------------------------------------------------------------------- the command line and files

def test_cli_solves_an_fcc_cell_and_a_packing_file(tmp_path):
    from forcechain.cli import main
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["solve", "--fcc", "5x5x5", "--bc", "periodic", "--alpha", "0.01", "--seed", "1",
                     "--stress", "1,1,1,0,0,0", "--json", "--out", str(tmp_path / "fcc.h5")]) == 0
    d = json.loads(buf.getvalue())
    assert d["dimension"] == 3 and len(d["strain"]) == len(d["stress"]) == 6 and d["certificate"]["ok"]
    back = fc.io.load_solution(tmp_path / "fcc.h5")
    assert back.certificate.ok and back.problem.dimension == 3
    pk_path = write_packing(tmp_path / "p.dump", _jittered(seed=4))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["solve", "--packing", str(pk_path), "--bc", "periodic", "--json", "--out",
                     str(tmp_path / "pk.h5"), "--method", "highs-ds"]) == 0
    d = json.loads(buf.getvalue())
    assert d["dimension"] == 2 and d["sample"] == "packing" and d["certificate"]["ok"]
    back = fc.io.load_solution(tmp_path / "pk.h5")
    assert back.certificate.ok and back.problem.sample.kind == "packing"


def test_vtk_export_of_a_3d_solution_has_spheres_and_tubes(tmp_path):
    from forcechain.export import export_vtk
    sol = fc.solve(fc.assemble(fc.fcc_cell(4, 4, 4, seed=1), "periodic"), method="highs-ds").raise_for_status()
    out = export_vtk(sol, tmp_path / "fcc.vtp", ascii=True)
    text = out.read_text()
    for name in ("radius", "tube_radius", "force", "stress"):
        assert f'Name="{name}"' in text
    vtk = pytest.importorskip("vtk")
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(out))
    r.Update()
    pts = r.GetOutput().GetPoints()
    z = np.array([pts.GetPoint(i)[2] for i in range(pts.GetNumberOfPoints())])
    assert np.ptp(z) > 1.0  # 3-D points
