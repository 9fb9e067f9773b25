"""Export a solution to VTK XML PolyData (``.vtp``) for ParaView, written with NumPy only.

``forcechain export FILE.h5 --vtk OUT.vtp`` and :func:`export_vtk` write one
PolyData file:

**Points = particles**, in particle order (index i of the sample is point i), at
``(x, y, 0)`` in 2-D and ``(x, y, z)`` in 3-D, in the reference configuration (lengths in units of the
sample's spacing ``a``, as in the solution). Point data:

* ``diameter`` — ``a(1 − δ_i)`` on a lattice, the packing's diameter otherwise (length); ``radius`` — half of
  it, for ParaView's sphere glyphs scaled by a point array (3-D);
* ``delta`` — δ_i (0 for a packing);
* ``displacement`` — 3 components ``(u_x, u_y, u_z)`` (length; u_z = 0 in 2-D). Under the
  ASD displacements scale with α; only the parts the theory makes unique are
  meaningful (rattlers and chain discs slide freely: docs/theory.md,
  "Equilibrium as a pair of dual linear programs");
* ``stress`` — 9 components (a 3×3 tensor, row major, zz = 0): the
  Love–Weber disc stress of :func:`forcechain.analysis.rve.disc_stress`,
  ``σ_i = (1/V_i) Σ_{l∋i} f_l (a/2) n_l⊗n_l`` with
  ``V_i = a²√3/2`` the disc's Voronoi cell. Sign: compression positive (the
  package's convention, f_l ≥ 0 pushes the discs apart), units of force per
  length, the units of the imposed stress. Only contacts of the problem count:
  the boundary load of the pressure BC and the bonds between wall discs are
  not included, so perimeter discs show a partial stress. In a periodic cell
  the mean over discs equals eq. 3 exactly (each contact is shared by two
  discs: ``mean σ_i = (a/A) Σ f_l n_l⊗n_l`` with ``A = n a²√3/2``);
  In 3-D and for packings the same with each contact's ``|r_l|/2`` and the particle's share of the volume
  (FCC: a³/√2; a packing: its box over n);
* ``pressure`` — the mean normal stress, ``tr σ_i / d`` (2-D: ``(σ_i,11 + σ_i,22)/2``), for quick colouring.

**Line cells = contacts**, one per contact of the problem, in the problem's
contact order, joining the centres of discs i and j. Cell data: ``force``
(f_l, force), ``gap`` (h_l, length; not unique for open contacts), ``h0``
(initial gap), ``direction`` (k ∈ {1, 2, 3}), ``active`` (1 if f_l carries
force, else 0), ``contact_index`` (row of the contact in the solution file),
``half`` (0, or 1 for the half segments of a split wrapping contact), and
``tube_radius`` = ``TUBE_RADIUS_MAX · a · f_l / max f`` (length), a radius
∝ force ready for ParaView's Tube filter (the largest force gets a tube
0.4a wide, like the paper's fig. 4).

**Periodic cells.** A contact that wraps around the cell joins discs on
opposite sides. ``periodic_wrap="skip"`` (the default) leaves it out: the
file holds the contacts drawn inside the cell, and ``contact_index`` says
which. ``"split"`` draws it as two half segments ``x_i → x_i + (a/2) n_l`` and
``x_j − (a/2) n_l → x_j``, each carrying the contact's data (``half = 1``);
their outer ends are extra points appended after the discs, with zero point
data (``diameter = 0``, so a glyph of them is invisible).

**Field data**: ``imposed_stress`` (σ11, σ22, σ12) and ``spacing``.

ParaView: open the file, *Threshold* on ``active`` (1 to 1), *Extract
Surface*, then *Tube* coloured by ``force``. The Tube filter sizes tubes by
point data only, so for a radius ∝ force insert *Shrink* (factor 1: every
line gets its own two points) and *Cell Data to Point Data* (now exact)
after the Threshold, and set the Tube's *Vary Radius → By Absolute Scalar* on
``tube_radius`` (docs/howto/paraview.md has the steps; tests/test_export.py
runs the same VTK pipeline).
The vtk package's ``vtkXMLPolyDataReader`` reads the file (meshio 5.3 has no
``.vtp`` reader).
"""
from __future__ import annotations

import base64
import os
from pathlib import Path

import numpy as np

from .errors import InputError
from .mechanics import VOIGT

PERIODIC_WRAP_MODES = ("skip", "split")

#: ``tube_radius`` of the largest force, in units of the spacing a.
TUBE_RADIUS_MAX = 0.2

_VTK_TYPES = {
    np.dtype("<f8"): "Float64", np.dtype("<f4"): "Float32", np.dtype("<i8"): "Int64",
    np.dtype("<i4"): "Int32", np.dtype("<i1"): "Int8", np.dtype("<u1"): "UInt8",
}


# --------------------------------------------------------------------------- XML writing

def _encode(arr: np.ndarray) -> str:
    """VTK XML ``format="binary"``: base64 of a UInt64 byte count followed by the raw little-endian data."""
    raw = np.ascontiguousarray(arr).tobytes()
    return base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")


def _data_array(name, arr, ascii: bool) -> str:
    arr = np.asarray(arr)
    if arr.dtype == bool:
        arr = arr.astype(np.uint8)
    arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
    vtype = _VTK_TYPES[arr.dtype]
    ncomp = 1 if arr.ndim == 1 else int(arr.shape[1])
    name_attr = f' Name="{name}"' if name else ""
    head = f'<DataArray type="{vtype}"{name_attr} NumberOfComponents="{ncomp}" NumberOfTuples="{arr.shape[0]}" format="{"ascii" if ascii else "binary"}">'
    if ascii:
        fmt = "%.17g" if arr.dtype.kind == "f" else "%d"
        body = " ".join(np.char.mod(fmt, arr.ravel()).tolist())
    else:
        body = _encode(arr)
    return f"{head}\n{body}\n</DataArray>\n"


def export_vtk(h5_path_or_solution, out_path, *, periodic_wrap: str = "skip", ascii: bool = False) -> Path:
    """Write a solution as VTK XML PolyData (``.vtp``): discs as points, contacts as line cells.

    Parameters
    ----------
    h5_path_or_solution : path of a solution file (``forcechain solve --out``), a
        :class:`~forcechain.solution.Solution`, or the dict of :func:`forcechain.io.read_h5`.
    out_path : the ``.vtp`` file to write (parent folders are made; written to a
        temporary name and renamed into place).
    periodic_wrap : ``"skip"`` (default) or ``"split"`` for contacts wrapping
        around a periodic cell (see the module docstring).
    ascii : write readable ASCII arrays instead of base64 binary (larger files).

    Returns
    -------
    The path written. Layout, units and signs: module docstring of :mod:`forcechain.export`.
    """
    if periodic_wrap not in PERIODIC_WRAP_MODES:
        raise InputError(f"periodic_wrap = {periodic_wrap!r} is unknown: use 'skip' or 'split'")
    from .analysis.rve import disc_stress, particle_stress
    from .io import solution_arrays

    d = solution_arrays(h5_path_or_solution, action="export")
    if not d.has_contacts:
        raise InputError("cannot export a bare Sample: give a solution file path, a Solution or the dict of "
                         "forcechain.io.read_h5")
    out_path = Path(out_path)
    if out_path.suffix.lower() != ".vtp":
        raise InputError(f"output {str(out_path)!r} must end in .vtp (VTK XML PolyData)")
    x, a = np.asarray(d.x, dtype=np.float64), float(d.spacing)
    n, dim = x.shape
    ci, cj = np.asarray(d.i, dtype=np.int64), np.asarray(d.j, dtype=np.int64)
    cdir = np.asarray(d.direction, dtype=np.int64)
    force = np.asarray(d.force, dtype=np.float64)
    normal, length = np.asarray(d.normal, dtype=np.float64), np.asarray(d.length, dtype=np.float64)

    # particle (point) data: the Love–Weber stress of each particle as a 3×3 tensor
    if dim == 2 and d.kind != "packing":
        s_v = disc_stress(n, ci, cj, cdir, force, a)
    else:
        s_v = particle_stress(n, ci, cj, normal, length, force, _particle_volume(d))
    stress9 = np.zeros((n, 3, 3))
    for k, (p_, q_) in enumerate(VOIGT[dim]):
        stress9[:, p_, q_] = stress9[:, q_, p_] = s_v[:, k]
    u3 = np.zeros((n, 3))
    u3[:, :dim] = d.u

    # contacts (cells), wrapping ones skipped or split
    wrap = np.linalg.norm(x[cj] - x[ci], axis=1) > 1.5 * length
    plain = np.nonzero(~wrap)[0]
    conn = [np.column_stack([ci[plain], cj[plain]])]
    rows, half = [plain], [np.zeros(plain.size, dtype=np.uint8)]
    extra = np.zeros((0, dim))
    if periodic_wrap == "split" and wrap.any():
        w = np.nonzero(wrap)[0]
        hv = 0.5 * length[w, None] * normal[w]
        extra = np.concatenate([x[ci[w]] + hv, x[cj[w]] - hv])
        k = np.arange(w.size)
        conn += [np.column_stack([ci[w], n + k]), np.column_stack([n + w.size + k, cj[w]])]
        rows += [w, w]
        half += [np.ones(w.size, dtype=np.uint8)] * 2
    conn = np.concatenate(conn).astype(np.int64)
    rows = np.concatenate(rows)
    half = np.concatenate(half)
    n_pts = n + extra.shape[0]
    pts = np.zeros((n_pts, 3))
    pts[:n, :dim] = x
    pts[n:, :dim] = extra

    def pad(arr):  # zero point data on the extra (split) points
        arr = np.asarray(arr)
        if extra.shape[0] == 0:
            return arr
        return np.concatenate([arr, np.zeros((extra.shape[0],) + arr.shape[1:], dtype=arr.dtype)])

    delta = np.asarray(d.delta, dtype=np.float64)
    diameter = np.asarray(d.diameters, dtype=np.float64)
    fmax = float(force.max(initial=0.0)) or 1.0
    trace = np.trace(stress9, axis1=1, axis2=2) / dim
    point_data = {
        "diameter": pad(diameter), "radius": pad(0.5 * diameter), "delta": pad(delta), "displacement": pad(u3),
        "stress": pad(stress9.reshape(n, 9)), "pressure": pad(trace),
    }
    cell_data = {
        "force": force[rows], "gap": np.asarray(d.gap, dtype=np.float64)[rows],
        "h0": np.asarray(d.h0, dtype=np.float64)[rows], "direction": cdir[rows].astype(np.int8),
        "active": np.asarray(d.active, dtype=bool)[rows], "contact_index": rows.astype(np.int64),
        "half": half,
        "tube_radius": TUBE_RADIUS_MAX * a * force[rows] / fmax,
    }
    n_lines = conn.shape[0]
    parts = ['<?xml version="1.0"?>\n',
             '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n',
             "<PolyData>\n<FieldData>\n",
             _data_array("imposed_stress", np.asarray(d.stress, dtype=np.float64)[None, :], ascii),
             _data_array("spacing", np.array([a]), ascii),
             "</FieldData>\n",
             f'<Piece NumberOfPoints="{n_pts}" NumberOfVerts="0" NumberOfLines="{n_lines}" '
             'NumberOfStrips="0" NumberOfPolys="0">\n',
             '<PointData Scalars="diameter" Vectors="displacement" Tensors="stress">\n']
    parts += [_data_array(k, v, ascii) for k, v in point_data.items()]
    parts += ["</PointData>\n", '<CellData Scalars="force">\n']
    parts += [_data_array(k, v, ascii) for k, v in cell_data.items()]
    parts += ["</CellData>\n", "<Points>\n", _data_array("Points", pts, ascii), "</Points>\n",
              "<Lines>\n", _data_array("connectivity", conn.ravel(), ascii),
              _data_array("offsets", 2 * np.arange(1, n_lines + 1, dtype=np.int64), ascii), "</Lines>\n",
              "</Piece>\n</PolyData>\n</VTKFile>\n"]
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_name(f".{out_path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text("".join(parts), encoding="ascii")
        os.replace(tmp, out_path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return out_path


def _particle_volume(d) -> float:
    """The volume (area) per particle of the coarse-grained stress: the lattice's Voronoi cell (a²√3/2; FCC
    a³/√2), a packing's box shared equally, else the mean diameter to the power d."""
    from .mechanics import SQRT2, SQRT3
    a, dim = float(d.spacing), d.dimension
    if d.kind in ("fcc-cell", "fcc-block"):
        return a ** 3 / SQRT2
    if d.kind != "packing":
        return a * a * SQRT3 / 2
    if d.box is not None:
        return float(np.prod(d.box)) / d.n_discs
    return float(np.mean(d.diameters)) ** dim
