"""VTK export: the .vtp read back by VTK's own reader holds the solution (counts, arrays, disc stresses)."""
import os
import warnings

import numpy as np
import pytest

import forcechain as fc
from forcechain.cli import main
from forcechain.analysis.rve import disc_stress
from forcechain.export import TUBE_RADIUS_MAX, export_vtk
from forcechain.io import read_h5, write_solution

if os.environ.get("CI"):  # in CI the reader must be there (the test extra installs vtk)
    import vtkmodules  # noqa: F401
else:
    pytest.importorskip("vtkmodules", reason="vtk is in the test extra: pip install -e '.[test]'")

from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader  # noqa: E402


def _solve(sample, bc, stress=(1.0, 1.0, 0.0)):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.SmallCellWarning)
        sol = fc.solve(fc.assemble(sample, bc, stress), method="highs-ds")
    assert sol.success, sol.message
    return sol


@pytest.fixture(scope="module")
def hexsol():
    return _solve(fc.hexagon(6, alpha=0.02, seed=4, spacing=2.0), "pressure", (1.0, 1.5, 0.1))


@pytest.fixture(scope="module")
def persol():
    return _solve(fc.periodic_cell(10, 10, seed=5), "periodic", (1.0, 2.0, 0.0))


@pytest.fixture(scope="module")
def hexfile(hexsol, tmp_path_factory):
    return write_solution(hexsol, tmp_path_factory.mktemp("export") / "hex.h5")


def read_vtp(path):
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    assert r.GetErrorCode() == 0
    return r.GetOutput()


def point_array(poly, name):
    return vtk_to_numpy(poly.GetPointData().GetArray(name))


def cell_array(poly, name):
    return vtk_to_numpy(poly.GetCellData().GetArray(name))


def lines(poly):
    conn = vtk_to_numpy(poly.GetLines().GetConnectivityArray())
    off = vtk_to_numpy(poly.GetLines().GetOffsetsArray())
    assert np.all(np.diff(off) == 2)
    return conn.reshape(-1, 2)


def test_cli_export_round_trips_every_array(hexsol, hexfile, tmp_path, capsys):
    out = tmp_path / "net.vtp"
    assert main(["export", str(hexfile), "--vtk", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    poly = read_vtp(out)
    p, s = hexsol.problem, hexsol.problem.sample
    assert poly.GetNumberOfPoints() == s.n_discs
    assert poly.GetNumberOfLines() == poly.GetNumberOfCells() == p.n_contacts
    np.testing.assert_allclose(vtk_to_numpy(poly.GetPoints().GetData())[:, :2], s.x)
    np.testing.assert_allclose(point_array(poly, "diameter"), s.spacing * (1 - s.delta))
    np.testing.assert_allclose(point_array(poly, "delta"), s.delta)
    u = point_array(poly, "displacement")
    assert u.shape == (s.n_discs, 3)
    np.testing.assert_allclose(u[:, :2], hexsol.displacement)
    assert np.all(u[:, 2] == 0)
    np.testing.assert_array_equal(lines(poly), np.column_stack([p.contact_i, p.contact_j]))
    np.testing.assert_allclose(cell_array(poly, "force"), hexsol.force)
    np.testing.assert_allclose(cell_array(poly, "gap"), hexsol.gap)
    np.testing.assert_allclose(cell_array(poly, "h0"), p.h0)
    np.testing.assert_array_equal(cell_array(poly, "direction"), p.contact_dir)
    np.testing.assert_array_equal(cell_array(poly, "active"), hexsol.active.astype(np.uint8))
    np.testing.assert_array_equal(cell_array(poly, "contact_index"), np.arange(p.n_contacts))
    np.testing.assert_allclose(cell_array(poly, "tube_radius"),
                               TUBE_RADIUS_MAX * s.spacing * hexsol.force / hexsol.force.max())
    np.testing.assert_allclose(vtk_to_numpy(poly.GetFieldData().GetArray("imposed_stress")).ravel(), p.stress)


def test_solution_and_file_and_ascii_exports_agree(hexsol, hexfile, tmp_path):
    a = read_vtp(export_vtk(hexsol, tmp_path / "a.vtp"))
    b = read_vtp(export_vtk(read_h5(hexfile), tmp_path / "b.vtp", ascii=True))
    for name in ("diameter", "displacement", "stress", "pressure"):
        np.testing.assert_allclose(point_array(a, name), point_array(b, name), rtol=1e-15)
    for name in ("force", "gap", "direction", "active"):
        np.testing.assert_allclose(cell_array(a, name), cell_array(b, name), rtol=1e-15)


def test_disc_stresses_average_to_eq3_in_a_periodic_cell(persol, tmp_path):
    # each contact is shared by two discs, so mean σ_i = (a/A) Σ f n⊗n = the stress of eq. 3 = the imposed one
    poly = read_vtp(export_vtk(persol, tmp_path / "p.vtp", periodic_wrap="split"))
    n = persol.problem.sample.n_discs
    sig = point_array(poly, "stress")[:n].reshape(n, 3, 3)
    mean = sig.mean(axis=0)
    np.testing.assert_allclose([mean[0, 0], mean[1, 1], mean[0, 1]], persol.problem.stress, atol=1e-9)
    np.testing.assert_allclose(sig, np.transpose(sig, (0, 2, 1)))
    assert np.all(sig[:, 2, :] == 0) and np.all(sig[:, :, 2] == 0)
    np.testing.assert_allclose(point_array(poly, "pressure")[:n], 0.5 * (sig[:, 0, 0] + sig[:, 1, 1]))
    assert np.all(point_array(poly, "pressure")[:n] >= 0)  # compression positive


def test_disc_stress_of_one_horizontal_contact_by_hand():
    # one contact along n1 with f = 2 between discs 0 and 1, a = 1: σ_xx = f (a/2) / (a²√3/2) = 2/√3 on both
    sig = disc_stress(3, [0], [1], [1], [2.0], 1.0)  # (σ11, σ22, σ12) of each disc
    np.testing.assert_allclose(sig[0], [2 / np.sqrt(3), 0, 0])
    np.testing.assert_allclose(sig[1], sig[0])
    np.testing.assert_array_equal(sig[2], 0)


def test_periodic_wrapping_contacts_skipped_or_split(persol, tmp_path):
    p = persol.problem
    x, a = p.sample.x, p.sample.spacing
    wrap = np.hypot(*(x[p.contact_j] - x[p.contact_i]).T) > 1.5 * a
    n, n_wrap = p.sample.n_discs, int(wrap.sum())
    assert n_wrap > 0
    skip = read_vtp(export_vtk(persol, tmp_path / "skip.vtp"))
    assert skip.GetNumberOfPoints() == n and skip.GetNumberOfLines() == p.n_contacts - n_wrap
    np.testing.assert_array_equal(cell_array(skip, "contact_index"), np.nonzero(~wrap)[0])

    split = read_vtp(export_vtk(persol, tmp_path / "split.vtp", periodic_wrap="split"))
    assert split.GetNumberOfPoints() == n + 2 * n_wrap
    assert split.GetNumberOfLines() == p.n_contacts + n_wrap
    rows = cell_array(split, "contact_index")
    np.testing.assert_array_equal(np.bincount(rows), np.where(wrap, 2, 1))
    np.testing.assert_array_equal(cell_array(split, "half"), wrap[rows].astype(np.uint8))
    np.testing.assert_allclose(cell_array(split, "force"), persol.force[rows])
    pts = vtk_to_numpy(split.GetPoints().GetData())[:, :2]
    seg = pts[lines(split)]
    length = np.hypot(*(seg[:, 1] - seg[:, 0]).T)
    np.testing.assert_allclose(length, np.where(wrap[rows], 0.5 * a, a))
    assert np.all(point_array(split, "diameter")[n:] == 0)


def test_paraview_tube_recipe_gives_radius_proportional_to_force(hexfile, tmp_path):
    """The steps of docs/paraview.md with the VTK classes behind ParaView's filters."""
    from vtkmodules.vtkCommonDataModel import vtkDataObject
    from vtkmodules.vtkFiltersCore import vtkCellDataToPointData, vtkThreshold, vtkTubeFilter
    from vtkmodules.vtkFiltersGeneral import vtkShrinkFilter
    from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter

    path = export_vtk(hexfile, tmp_path / "t.vtp")
    r = vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    th = vtkThreshold()
    th.SetInputConnection(r.GetOutputPort())
    th.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "active")
    th.SetLowerThreshold(1)
    th.SetUpperThreshold(1)
    sh = vtkShrinkFilter()
    sh.SetShrinkFactor(1.0)
    sh.SetInputConnection(th.GetOutputPort())
    c2p = vtkCellDataToPointData()
    c2p.SetInputConnection(sh.GetOutputPort())
    surf = vtkDataSetSurfaceFilter()
    surf.SetInputConnection(c2p.GetOutputPort())
    tube = vtkTubeFilter()
    tube.SetInputConnection(surf.GetOutputPort())
    tube.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, "tube_radius")
    tube.SetVaryRadiusToVaryRadiusByAbsoluteScalar()
    tube.SetNumberOfSides(8)
    tube.Update()
    d = read_h5(hexfile)
    f = d["contacts"]["force"][d["contacts"]["active"]]
    ends = surf.GetOutput()
    assert ends.GetNumberOfLines() == f.size
    np.testing.assert_allclose(np.sort(point_array(ends, "force")), np.sort(np.repeat(f, 2)))
    out = tube.GetOutput()
    assert out.GetNumberOfCells() > 0
    z = vtk_to_numpy(out.GetPoints().GetData())[:, 2]
    spacing = float(d["attrs"]["spacing"])
    assert np.abs(z).max() == pytest.approx(TUBE_RADIUS_MAX * spacing, rel=1e-6)  # largest force, radius 0.2a


def test_export_errors_name_the_argument(hexfile, tmp_path, capsys):
    with pytest.raises(fc.InputError, match="must end in .vtp"):
        export_vtk(hexfile, tmp_path / "x.vtk")
    with pytest.raises(fc.InputError, match="periodic_wrap = 'both' is unknown"):
        export_vtk(hexfile, tmp_path / "x.vtp", periodic_wrap="both")
    with pytest.raises(fc.InputError, match="cannot export an object of type int"):
        export_vtk(3, tmp_path / "x.vtp")
    with pytest.raises(fc.InputError, match="cannot export a bare Sample"):
        export_vtk(fc.hexagon(3, seed=0), tmp_path / "x.vtp")
    assert main(["export", str(tmp_path / "missing.h5"), "--vtk", str(tmp_path / "x.vtp")]) == 2
    assert "does not exist" in capsys.readouterr().err
