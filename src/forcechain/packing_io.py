"""Packings from files, and back: LAMMPS dump files, GSD files (HOOMD-blue), and plain text / CSV / NumPy.

:func:`read_packing` returns a :class:`~forcechain.packing.Packing` with its candidate contacts (the neighbour
search of :func:`forcechain.packing.make_packing`); :func:`write_packing` writes a packing, or a lattice sample,
in any of the formats (the round trip gives the same network).

* **LAMMPS** dump (``ITEM: ATOMS`` with ``id``, ``type``, ``x y [z]`` (or ``xs ys zs`` scaled, ``xu yu zu``
  unwrapped) and ``radius`` or ``diameter``): ``ITEM: BOX BOUNDS`` with ``pp`` flags in every direction make
  the box periodic, without them it bounds the sample (its volume, its faces for ``wall_distance``); a dump is
  2-D when it has no z column or every z is equal (LAMMPS writes z = 0 under ``dimension 2``). The last frame
  is read unless ``frame`` says otherwise.
* **GSD** (the ``gsd`` package, optional): ``particles.position``, ``particles.diameter``,
  ``configuration.box`` (periodic, centred on the origin) and ``configuration.dimensions``.
* **text / CSV / NumPy** (``.txt``, ``.dat``, ``.csv``, ``.npy``): one row ``x y [z] diameter`` per particle;
  the box, if any, is given apart (``box=``, and ``periodic=``).

Walls (for ``bc="walls"``): particles of the LAMMPS/GSD types ``wall_types``, or those within
``wall_distance`` mean diameters of a non-periodic box face.
"""
from __future__ import annotations

import functools
import io
import os

import numpy as np

from .errors import InputError
from .packing import DEFAULT_CUTOFF, Packing, make_packing

__all__ = ["read_packing", "write_packing", "probe", "FORMATS"]

FORMATS = ("lammps", "gsd", "text")
_EXTENSIONS = {".dump": "lammps", ".lammpstrj": "lammps", ".lammps": "lammps", ".gsd": "gsd", ".txt": "text",
               ".dat": "text", ".csv": "text", ".npy": "text", ".xyz": "text"}


def _format_of(path, fmt):
    if fmt is not None:
        if fmt not in FORMATS:
            raise InputError(f"format {fmt!r} is unknown: use one of {', '.join(FORMATS)}")
        return fmt
    ext = os.path.splitext(str(path))[1].lower()
    try:
        return _EXTENSIONS[ext]
    except KeyError:
        raise InputError(f"the format of {str(path)!r} is not known from its extension {ext!r}: give format= "
                         f"({', '.join(FORMATS)})") from None


@functools.lru_cache(maxsize=256)
def probe(path, format: str | None = None) -> tuple[int, bool]:
    """(dimension, periodic) of a packing file, without its contact search (campaigns pair each file with the
    stresses of its dimension and the boundary conditions its box allows; a text file's box is given apart, so
    it counts as not periodic here). Cached by path."""
    path = os.fspath(path)
    fmt = _format_of(path, format)
    if fmt == "lammps":
        out = _read_lammps(path, -1)
        return out[0].shape[1], bool(out[5])
    if fmt == "gsd":
        return _read_gsd(path, -1)[0].shape[1], True
    return _read_text(path)[0].shape[1], False


def read_packing(path, format: str | None = None, *, cutoff: float = DEFAULT_CUTOFF, shrink: bool = False,
                 wall_types=None, wall_distance: float | None = None, box=None, periodic=None,
                 frame: int = -1) -> Packing:
    """Read a packing from ``path`` and find its candidate contacts (see the module docstring).

    Parameters
    ----------
    format : "lammps", "gsd" or "text" (default: from the extension).
    cutoff : neighbour cutoff in mean diameters (pairs at most that far from touching are candidates).
    shrink : remove overlaps by the smallest uniform diameter reduction instead of refusing them.
    wall_types : the particle types (LAMMPS type numbers, GSD type names or ids) that are walls.
    wall_distance : or: the particles within this many mean diameters of a non-periodic box face are walls.
    box, periodic : the box of a text file (lengths, lower corner at the origin), and whether it wraps.
    frame : which frame of a LAMMPS dump or GSD file (default: the last).
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise InputError(f"packing file {path!r} does not exist: give a LAMMPS dump, a GSD file or a text file")
    fmt = _format_of(path, format)
    if fmt == "lammps":
        x, d, types, box_, lo, per, flags = _read_lammps(path, frame)
    elif fmt == "gsd":
        x, d, types, box_, lo, per, flags = _read_gsd(path, frame)
    else:
        x, d = _read_text(path)
        types, lo, flags = None, None, None
        box_ = None if box is None else np.asarray(box, dtype=np.float64)
        per = box_ is not None if periodic is None else bool(periodic)
    if box is not None and fmt != "text":
        raise InputError(f"box= is for text files: a {fmt} file gives its own box")
    wall = _walls(x, d, types, box_, lo, per, wall_types, wall_distance)
    return make_packing(x, d, box=box_, periodic=per, box_lo=lo, wall=wall, cutoff=cutoff, shrink=shrink,
                        source=os.path.basename(path))


def _walls(x, d, types, box, lo, periodic, wall_types, wall_distance):
    n = x.shape[0]
    wall = np.zeros(n, dtype=bool)
    if wall_types is not None:
        if types is None:
            raise InputError("wall_types needs particle types: a text file has none (use wall_distance=)")
        wanted = {str(t) for t in (wall_types if isinstance(wall_types, (list, tuple, set)) else [wall_types])}
        wall |= np.isin(types.astype(str), sorted(wanted))
        if not wall.any():
            raise InputError(f"wall_types {sorted(wanted)} match no particle: the types present are "
                             f"{sorted(set(types.astype(str).tolist()))}")
    if wall_distance is not None:
        if box is None or periodic:
            raise InputError("wall_distance needs a box with faces (a non-periodic box): use wall_types=")
        reach = float(wall_distance) * float(d.mean())
        rel = x - lo
        wall |= np.any((rel <= reach) | (rel >= box - reach), axis=1)
    return wall


# --------------------------------------------------------------------------- LAMMPS

def _read_lammps(path, frame):
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    starts = [k for k in _find_all(text, "ITEM: TIMESTEP")]
    if not starts:
        raise InputError(f"{path!r} is not a LAMMPS dump: no 'ITEM: TIMESTEP' line")
    try:
        a = starts[frame]
    except IndexError:
        raise InputError(f"frame {frame} is out of range: {path!r} has {len(starts)} frame(s)") from None
    b = next((k for k in starts if k > a), len(text))
    lines = text[a:b].splitlines()
    try:
        k_n = lines.index("ITEM: NUMBER OF ATOMS")
        n = int(lines[k_n + 1])
        k_box = next(k for k, line in enumerate(lines) if line.startswith("ITEM: BOX BOUNDS"))
        k_atoms = next(k for k, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    except (ValueError, StopIteration, IndexError):
        raise InputError(f"{path!r}: a frame lacks NUMBER OF ATOMS, BOX BOUNDS or ATOMS") from None
    head = lines[k_box].split()[3:]
    if any(t in ("xy", "xz", "yz") for t in head):
        raise InputError(f"{path!r} has a triclinic box ({' '.join(head)}): forcechain takes orthorhombic boxes; "
                         "write the dump from an orthogonal box")
    flags = [t for t in head if len(t) == 2 and set(t) <= set("pfsm")]
    bounds = np.array([[float(v) for v in lines[k_box + 1 + i].split()[:2]] for i in range(3)])
    cols = lines[k_atoms].split()[2:]
    data = np.loadtxt(io.StringIO("\n".join(lines[k_atoms + 1:k_atoms + 1 + n])), ndmin=2)
    if data.shape != (n, len(cols)):
        raise InputError(f"{path!r}: {data.shape[0]} atom rows of {data.shape[1]} columns, for {n} atoms and the "
                         f"columns {cols}")
    col = {c: i for i, c in enumerate(cols)}
    if "radius" in col:
        d = 2.0 * data[:, col["radius"]]
    elif "diameter" in col:
        d = data[:, col["diameter"]]
    else:
        raise InputError(f"{path!r} has no radius or diameter column (columns {cols}): dump them too")
    lo, hi = bounds[:, 0], bounds[:, 1]
    x = np.zeros((n, 3))
    for k, axis in enumerate("xyz"):
        if axis in col:
            x[:, k] = data[:, col[axis]]
        elif f"{axis}u" in col:
            x[:, k] = data[:, col[f"{axis}u"]]
        elif f"{axis}s" in col:
            x[:, k] = lo[k] + data[:, col[f"{axis}s"]] * (hi[k] - lo[k])
        elif axis == "z":
            x[:, 2] = 0.0
        else:
            raise InputError(f"{path!r} has no {axis} column (columns {cols})")
    order = np.argsort(data[:, col["id"]]) if "id" in col else np.arange(n)
    x, d = x[order], d[order]
    types = data[order, col["type"]].astype(np.int64) if "type" in col else None
    flat = np.all(x[:, 2] == x[0, 2]) if n else True
    dim = 2 if flat else 3
    x, lo, length = x[:, :dim], lo[:dim], (hi - lo)[:dim]
    flags = (flags + ["ff"] * 3)[:dim]
    per = _periodicity(flags, path)
    return x, d, types, length, lo, per, flags


def _find_all(text, word):
    k = text.find(word)
    while k >= 0:
        yield k
        k = text.find(word, k + 1)


def _periodicity(flags, path) -> bool:
    p = [f == "pp" for f in flags]
    if all(p):
        return True
    if not any(p):
        return False
    raise InputError(f"{path!r} is periodic in some directions only (box flags {' '.join(flags)}): forcechain takes a "
                     "box periodic in every direction or in none")


# --------------------------------------------------------------------------- GSD

def _gsd():
    try:
        import gsd.hoomd
    except ImportError:
        raise InputError("reading GSD files needs the gsd package: pip install gsd (the 'files' extra)") from None
    return gsd.hoomd


def _read_gsd(path, frame):
    hoomd = _gsd()
    with hoomd.open(path, "r") as traj:
        if len(traj) == 0:
            raise InputError(f"{path!r} holds no frame")
        try:
            f = traj[frame]
        except IndexError:
            raise InputError(f"frame {frame} is out of range: {path!r} has {len(traj)} frame(s)") from None
        x = np.asarray(f.particles.position, dtype=np.float64)
        d = np.asarray(f.particles.diameter, dtype=np.float64)
        box = np.asarray(f.configuration.box, dtype=np.float64)
        dim = int(f.configuration.dimensions)
        types = None
        if f.particles.types:
            names = np.asarray(f.particles.types)
            ids = np.asarray(f.particles.typeid, dtype=np.int64)
            types = names[ids]
    if np.any(box[3:] != 0):
        raise InputError(f"{path!r} has a tilted (triclinic) box {box.tolist()}: forcechain takes orthorhombic boxes")
    length = box[:dim]
    lo = -0.5 * length
    return x[:, :dim], d, types, length, lo, True, ["pp"] * dim


# --------------------------------------------------------------------------- text

def _read_text(path):
    if path.endswith(".npy"):
        arr = np.load(path, allow_pickle=False)
    else:
        delim = "," if path.endswith(".csv") else None
        try:
            arr = np.loadtxt(path, delimiter=delim, ndmin=2)
        except ValueError:  # a header line
            arr = np.loadtxt(path, delimiter=delim, ndmin=2, skiprows=1)
    arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] not in (3, 4):
        raise InputError(f"{path!r} has rows of {arr.shape[-1] if arr.ndim == 2 else '?'} numbers: give x y diameter "
                         "(2-D) or x y z diameter (3-D) per particle")
    return arr[:, :-1], arr[:, -1]


# --------------------------------------------------------------------------- writing

def _arrays(obj):
    """(x, diameters, box, box_lo, periodic, wall) of a Packing or a lattice Sample."""
    if isinstance(obj, Packing):
        return obj.x, obj.diameters, obj.box, obj.box_lo, obj.periodic, obj.wall
    x, d = obj.x, obj.diameters
    if obj.periodic:
        return x, d, obj.box, np.zeros(obj.dimension), True, np.zeros(obj.n_particles, dtype=bool)
    lo = x.min(axis=0) - obj.spacing
    box = x.max(axis=0) + obj.spacing - lo
    return x, d, box, lo, False, obj.perimeter


def write_packing(path, obj, format: str | None = None) -> str:
    """Write a :class:`Packing` or a lattice Sample to ``path`` (format from the extension, or ``format``): its
    centres, diameters and box; wall particles (a lattice's perimeter when it is bounded) get type 2 in LAMMPS and
    GSD. Returns the path."""
    path = os.fspath(path)
    fmt = _format_of(path, format)
    x, d, box, lo, periodic, wall = _arrays(obj)
    n, dim = x.shape
    if fmt == "text":
        if path.endswith(".npy"):
            np.save(path, np.column_stack([x, d]))
        else:
            np.savetxt(path, np.column_stack([x, d]), fmt="%.17g", delimiter="," if path.endswith(".csv") else " ")
        return path
    types = np.where(wall, 2, 1)
    if fmt == "lammps":
        x3 = np.column_stack([x, np.zeros(n)]) if dim == 2 else x
        lo3 = np.append(lo, -0.5) if dim == 2 else lo
        box3 = np.append(box, 1.0) if dim == 2 else box
        flag = "pp" if periodic else "ff"
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS {flag} {flag} "
                     f"{flag if dim == 3 else 'pp'}\n")
            for k in range(3):
                fh.write(f"{float(lo3[k])!r} {float(lo3[k] + box3[k])!r}\n")
            fh.write("ITEM: ATOMS id type x y z diameter\n")
            np.savetxt(fh, np.column_stack([np.arange(1, n + 1), types, x3, d]),
                       fmt=["%d", "%d", "%.17g", "%.17g", "%.17g", "%.17g"])
        return path
    hoomd = _gsd()
    if not periodic:
        raise InputError("a GSD box is periodic: write a bounded sample as lammps or text")
    f = hoomd.Frame()
    f.particles.N = n
    centred = (x - lo) - 0.5 * box
    f.particles.position = (np.column_stack([centred, np.zeros(n)]) if dim == 2 else centred).astype(np.float32)
    f.particles.diameter = d.astype(np.float32)
    f.particles.types = ["A", "W"]
    f.particles.typeid = (types - 1).astype(np.uint32)
    f.configuration.box = [*box, 0.0][:3] + [0.0, 0.0, 0.0] if dim == 3 else [box[0], box[1], 0.0, 0.0, 0.0, 0.0]
    f.configuration.dimensions = dim
    with hoomd.open(path, "w") as traj:
        traj.append(f)
    return path
