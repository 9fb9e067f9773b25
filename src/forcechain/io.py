"""HDF5 files of solutions (h5py), written atomically, and their readers.

Layout (``forcechain solve --out`` and every campaign sample file):

* ``contacts/i``, ``contacts/j`` (N,) int64 — particle pairs, n_l points from i to j;
  ``contacts/direction`` (N,) int8 — the lattice direction k (1 … 3 in 2-D, 1 … 6 in FCC; 0 for a packing
  without labels); ``contacts/normal`` (N, d) the unit normals; ``contacts/force``, ``contacts/gap``,
  ``contacts/h0`` (N,) float64; ``contacts/active`` (N,) bool; a packing's ``contacts/length`` (N,) |r_l|.
* ``discs/x`` (n, d) centres, ``discs/diameter`` (n,), ``discs/u`` (n, d) displacements; a lattice's
  ``discs/delta`` (n,); a packing's ``discs/wall`` (n,) bool. (Files of format version 1 had ``discs/x`` and
  ``discs/y`` (n,) and no normals; :func:`read_h5` reads them in the current layout.) A problem assembled
  with an extra load (``assemble(..., extra_load=)``) has it in ``discs/extra_load`` (n, d).
* ``solution/U`` (m,) the generalized displacements (so the file can be re-certified).
* ``trajectory/<name>`` (steps,) for iterative methods that recorded one.
* a load path's file (``forcechain path --out``, :func:`write_load_path`; attribute ``content`` =
  ``forcechain-path``) is the solution file of its state at t = 0 plus the group ``path``: ``t`` (K,) the
  breakpoints; ``force`` (K, N) the forces at each (continuous there); ``force_start``, ``force_end`` (N,) at
  t = 0 and 1; ``opened``/``closed`` the contacts of every event, flat, with ``opened_offsets``/``closed_offsets``
  (K + 1,); ``t_start``, ``t_end``, ``n_active`` (K + 1,) and ``strain`` (K + 1, n_voigt) per interval;
  ``certified`` (K + 1,) bool; the summary of ``forcechain path --json`` in the attribute ``summary``.
* root attributes: every input (sample kind, dims, spacing, alpha, seed, bc,
  stress, method, tol), the summary numbers (JSON in ``summary``), the
  certificate (JSON in ``certificate``) and provenance (package, solver and
  dependency versions, host, time), plus any ``extra`` attributes given;
  the uniqueness of the answer (docs/theory.md, "When the answer is not unique"): ``exact`` (bool),
  ``forces_unique`` and ``strain_unique`` (int8: 1 true, 0 false, −1 not decided), ``n_self_stresses``
  (−1 when not counted), ``strain_range`` ((n_v, 2) float64 in the order of the strain, NaN when not computed) and ``uniqueness`` (text).

:func:`solution_arrays` turns any of the package's ways of holding a solution
(a :class:`~forcechain.solution.Solution`, the dict of :func:`read_h5`, a path
to a file, or a bare :class:`~forcechain.lattice.Sample`) into one frozen
:class:`SolutionArrays`; the exporter, the plots and ``reproduce`` all read
solutions through it.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, replace
from pathlib import Path

import h5py
import numpy as np

from .errors import InputError
from .provenance import provenance

FORMAT_VERSION = 2


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def to_json(obj) -> str:
    return json.dumps(obj, default=_json_default)


def write_solution(solution, path, extra: dict | None = None) -> Path:
    """Write ``solution`` to ``path`` (HDF5); written to a temporary name then renamed into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    p = solution.problem
    s = p.sample
    summ = solution.summary()
    try:
        with h5py.File(tmp, "w") as h:
            c = h.create_group("contacts")
            c["i"] = p.contact_i.astype(np.int64)
            c["j"] = p.contact_j.astype(np.int64)
            c["direction"] = p.contact_dir.astype(np.int8)
            c["normal"] = p.normal
            c["force"] = solution.force
            c["gap"] = solution.gap
            c["h0"] = p.h0
            c["active"] = solution.active
            d = h.create_group("discs")
            d["x"] = s.x
            d["diameter"] = s.diameters
            d["u"] = solution.displacement
            if p.extra_load is not None:
                d["extra_load"] = p.extra_load
            packing = s.kind == "packing"
            if packing:
                c["length"] = p.length
                d["wall"] = s.wall
            else:
                d["delta"] = s.delta
            h.create_group("solution")["U"] = solution.U
            if solution.trajectory:
                t = h.create_group("trajectory")
                for k, v in solution.trajectory.items():
                    t[k] = np.asarray(v)
            a = h.attrs
            a["format"] = "forcechain-solution"
            a["format_version"] = FORMAT_VERSION
            a["sample_kind"] = s.kind
            a["dimension"] = p.dimension
            a["dims"] = np.asarray(s.dims, dtype=np.int64)
            a["spacing"] = s.spacing
            alpha, seed = getattr(s, "alpha", None), getattr(s, "seed", None)
            a["alpha"] = np.nan if alpha is None else alpha
            a["seed"] = -1 if seed is None else int(seed)
            a["seed_spawn_key"] = np.asarray(getattr(s, "spawn_key", ()), dtype=np.int64)
            if packing:
                a["periodic"] = s.periodic
                a["box"] = np.zeros(0) if s.box is None else s.box
                a["box_lo"] = s.box_lo
                a["cutoff"] = s.cutoff
                a["shrunk"] = s.shrunk
                a["source"] = s.source
            a["bc"] = p.bc.name
            a["stress"] = p.stress
            a["stiffness"] = float(getattr(p, "stiffness", np.inf))  # κ of elastic contacts; inf: rigid
            a["method"] = solution.method
            a["status"] = solution.status
            a["message"] = solution.message
            a["success"] = solution.success
            a["tol"] = solution.certificate.tol
            a["solver_version"] = solution.solver_version
            a["solve_seconds"] = solution.solve_seconds
            a["exact"] = bool(solution.exact)
            a["forces_unique"] = _tristate(solution.forces_unique)
            a["strain_unique"] = _tristate(solution.strain_unique)
            a["n_self_stresses"] = np.int64(-1 if solution.n_self_stresses is None else solution.n_self_stresses)
            nv = solution.strain.shape[0]
            a["strain_range"] = (np.full((nv, 2), np.nan) if solution.strain_range is None
                                 else np.asarray(solution.strain_range, dtype=np.float64))
            a["uniqueness"] = solution.uniqueness
            a["summary"] = to_json(summ)
            a["certificate"] = to_json(solution.certificate.as_dict())
            for k, v in provenance().items():
                a[k] = v
            for k, v in (extra or {}).items():
                a[k] = v if isinstance(v, (int, float, str, np.ndarray, np.generic)) else to_json(v)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _tristate(v) -> np.int8:
    return np.int8(-1 if v is None else int(bool(v)))


def _from_tristate(v):
    return None if v is None or int(v) < 0 else bool(int(v))


def write_load_path(path_obj, path, extra: dict | None = None) -> Path:
    """Write a :class:`~forcechain.solvers.path.LoadPath` to ``path`` (HDF5, the layout above), atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.path-{os.getpid()}")
    try:
        write_solution(path_obj.state_at(0.0), tmp, extra=extra)
        with h5py.File(tmp, "a") as h:
            g = h.create_group("path")
            ev, iv = path_obj.events, path_obj.intervals
            g["t"] = np.array([e.t for e in ev], dtype=np.float64)
            g.create_dataset("force", data=path_obj.breakpoint_forces(), compression="gzip", shuffle=True)
            g["force_start"] = path_obj.force_at(0.0)
            g["force_end"] = path_obj.force_at(1.0)
            for name in ("opened", "closed"):
                parts = [getattr(e, name).astype(np.int64) for e in ev]
                g[name] = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
                g[f"{name}_offsets"] = np.concatenate([[0], np.cumsum([p.size for p in parts])]).astype(np.int64)
            g["t_start"] = np.array([i.t_start for i in iv])
            g["t_end"] = np.array([i.t_end for i in iv])
            g["n_active"] = np.array([i.n_active for i in iv], dtype=np.int64)
            g["strain"] = path_obj.strains
            g["certified"] = np.array([i.certificate.ok for i in iv], dtype=bool)
            h.attrs["content"] = "forcechain-path"
            h.attrs["stress_end"] = path_obj.end.stress
            h.attrs["path_summary"] = to_json(path_obj.summary())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def read_h5(path) -> dict:
    """Read a solution file into a dict: ``{"contacts": {...}, "discs": {...}, "attrs": {...}, ...}``."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"file {str(path)!r} does not exist: give an HDF5 file written by forcechain.io.write_solution")
    try:
        with h5py.File(path, "r") as h:
            if h.attrs.get("format") != "forcechain-solution":
                raise InputError(f"file {str(path)!r} is not a forcechain solution file (no format attribute)")
            out = {g: {k: h[g][k][()] for k in h[g]} for g in h if isinstance(h[g], h5py.Group)}
            out["attrs"] = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in h.attrs.items()}
    except OSError as exc:
        raise InputError(f"file {str(path)!r} is not a readable HDF5 file ({exc})") from None
    for k in ("summary", "certificate"):
        if k in out["attrs"]:
            out[k] = json.loads(out["attrs"][k])
    discs = out.get("discs", {})
    if "y" in discs and np.ndim(discs.get("x")) == 1:  # format version 1: x and y apart
        discs["x"] = np.column_stack([discs["x"], discs.pop("y")])
    return out


def is_complete(path) -> bool:
    """True when ``path`` is a whole, readable solution file (used by campaign resume)."""
    try:
        with h5py.File(path, "r") as h:
            return h.attrs.get("format") == "forcechain-solution" and "contacts/force" in h and "solution/U" in h
    except (OSError, KeyError):
        return False


def load_solution(path, *, tol: float | None = None):
    """Rebuild the sample (a lattice Sample or a Packing), Problem and Solution stored in ``path`` and re-certify it."""
    from .certificate import certify
    from .lattice import build
    from .problem import assemble
    from .solution import Solution

    d = read_h5(path)
    a = d["attrs"]
    if str(a["sample_kind"]) == "packing":
        sample = _stored_packing(d)
    else:
        dims = tuple(int(v) for v in np.atleast_1d(a["dims"]))
        alpha = float(a["alpha"])
        seed = int(a["seed"])
        # the geometry from the lattice builder, then the draw's record (δ came from the file, not from the seed)
        sample = replace(build(str(a["sample_kind"]), dims, delta=d["discs"]["delta"], spacing=float(a["spacing"])),
                         alpha=None if np.isnan(alpha) else alpha, seed=None if seed < 0 else seed,
                         spawn_key=tuple(int(k) for k in np.atleast_1d(a.get("seed_spawn_key", ()))))
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kappa = float(a.get("stiffness", np.inf))
        problem = assemble(sample, str(a["bc"]), np.asarray(a["stress"], dtype=np.float64),
                           stiffness=kappa if np.isfinite(kappa) else None, extra_load=d["discs"].get("extra_load"))
    f = d["contacts"]["force"]
    U = d["solution"]["U"]
    active = d["contacts"]["active"].astype(bool)
    tol = float(a["tol"]) if tol is None else tol
    if problem.elastic:
        from .elastic import certify_elastic
        cert = certify_elastic(problem, f, U, active, tol)
    else:
        cert = certify(problem, f, U, active, tol)
    traj = d.get("trajectory")
    # the uniqueness record (files of forcechain 0.2.0 on; older files: not decided, not known to be exact)
    n_ss = int(a.get("n_self_stresses", -1))
    rng = np.asarray(a.get("strain_range", np.full((1, 2), np.nan)), dtype=np.float64)
    return Solution(problem, f, U, active, str(a["method"]), str(a["status"]), str(a["message"]), cert,
                    float(a["solve_seconds"]), int(d["summary"].get("iterations", 0)), str(a["solver_version"]), traj,
                    bool(a.get("exact", False)), _from_tristate(a.get("forces_unique")), None if n_ss < 0 else n_ss,
                    _from_tristate(a.get("strain_unique")), None if np.isnan(rng).any() else rng,
                    str(a.get("uniqueness", "not recorded in this file")))


def _stored_packing(d):
    """The Packing of a solution file, from its stored arrays (no new neighbour search: the same network)."""
    from .packing import Packing
    a, disc, c = d["attrs"], d["discs"], d["contacts"]
    if "wall" not in disc:
        raise InputError("a packing's solution file lacks discs/wall: it was not written by this version")
    box = np.asarray(a["box"], dtype=np.float64)
    box = None if box.size == 0 else box
    directions = None
    labels = np.asarray(c["direction"], dtype=np.int8)
    if labels.size and labels.max() > 0:
        K = int(labels.max())
        directions = np.array([c["normal"][np.argmax(labels == k)] for k in range(1, K + 1)])
    # a walls problem holds only the contacts touching an inner particle: the file's contacts are the problem's
    return Packing(np.asarray(disc["x"], dtype=np.float64), np.asarray(disc["diameter"], dtype=np.float64), box,
                   bool(a["periodic"]), np.asarray(a["box_lo"], dtype=np.float64), np.asarray(disc["wall"], dtype=bool),
                   np.asarray(c["i"], dtype=np.int64), np.asarray(c["j"], dtype=np.int64),
                   np.asarray(c["normal"], dtype=np.float64), np.asarray(c["length"], dtype=np.float64),
                   np.asarray(c["h0"], dtype=np.float64), labels, directions, float(a["cutoff"]), float(a["shrunk"]),
                   str(a["source"]))


# --------------------------------------------------------------------------- one view of a solution

@dataclass(frozen=True, eq=False)
class SolutionArrays:
    """The plain arrays of a solution, whatever it was handed in as (:func:`solution_arrays`).

    Geometry (always): ``kind`` ("periodic", "rectangle", "hexagon", "fcc-cell", "fcc-block", "packing"),
    ``dims``, ``spacing`` a (a packing's mean diameter), ``alpha`` (None when unknown), ``x`` (n, d) centres,
    ``delta`` (n,) (zeros for a packing), ``box`` (d,) periodic cell lengths or None, ``diameters`` (n,).
    Solution (None for a bare sample): ``bc`` name, imposed ``stress`` (Voigt), per contact ``i``, ``j``,
    ``direction`` (lattice label, 0 without), ``normal`` (N, d), ``length`` (N,) |r_l|, ``force``, ``gap``,
    ``h0``, ``active`` (bool), and per particle ``u`` (n, d) displacements.
    Units are those of the solution (lengths in a's units, forces in σ·a).
    """

    kind: str
    dims: tuple
    spacing: float
    alpha: float | None
    x: np.ndarray
    delta: np.ndarray
    box: np.ndarray | None
    bc: str | None = None
    stress: np.ndarray | None = None
    i: np.ndarray | None = None
    j: np.ndarray | None = None
    direction: np.ndarray | None = None
    force: np.ndarray | None = None
    gap: np.ndarray | None = None
    h0: np.ndarray | None = None
    active: np.ndarray | None = None
    u: np.ndarray | None = None
    diameters: np.ndarray | None = None
    normal: np.ndarray | None = None
    length: np.ndarray | None = None

    @property
    def n_discs(self) -> int:
        return int(self.x.shape[0])

    @property
    def dimension(self) -> int:
        return int(self.x.shape[1])

    @property
    def has_contacts(self) -> bool:
        """True for a solution (contacts and forces), False for a bare sample."""
        return self.force is not None


def _f64(v):
    return None if v is None else np.asarray(v, dtype=np.float64)


def solution_arrays(obj, *, action: str = "read") -> SolutionArrays:
    """The :class:`SolutionArrays` of a Solution, a :func:`read_h5` dict, a path to a solution file, a lattice
    Sample or a Packing.

    A path is read with :func:`read_h5` (not re-solved, not re-certified). A
    sample gives its geometry only (the contact fields are None). ``action``
    names what the caller does, for the error on any other input
    ("cannot export an object of type int: …").
    """
    from .lattice import Sample
    from .packing import Packing
    from .solution import Solution

    if isinstance(obj, (str, os.PathLike)):
        obj = read_h5(obj)
    if isinstance(obj, (Sample, Packing)):
        return _geometry(obj)
    if isinstance(obj, Solution):
        p, s = obj.problem, obj.problem.sample
        length = p.length if p.length is not None else np.full(p.n_contacts, float(s.spacing))
        return replace(_geometry(s), bc=p.bc.name, stress=_f64(p.stress), i=p.contact_i, j=p.contact_j,
                       direction=p.contact_dir, force=obj.force, gap=obj.gap, h0=p.h0,
                       active=np.asarray(obj.active, dtype=bool), u=obj.displacement, normal=p.normal, length=length)
    if isinstance(obj, dict) and "discs" in obj and "attrs" in obj:
        return _stored_arrays(obj)
    raise InputError(f"cannot {action} an object of type {type(obj).__name__}: give a solution file path, "
                     "a Solution, the dict of forcechain.io.read_h5 or a sample")


def _geometry(s) -> SolutionArrays:
    alpha = getattr(s, "alpha", None)
    delta = s.delta if hasattr(s, "delta") else np.zeros(s.n_particles)
    return SolutionArrays(s.kind, tuple(s.dims), float(s.spacing), alpha, s.x, delta, s.box if s.periodic else None,
                          diameters=s.diameters)


def _stored_arrays(obj) -> SolutionArrays:
    """The arrays of a :func:`read_h5` dict (format version 1 or 2)."""
    d, a, c = obj["discs"], obj["attrs"], obj.get("contacts", {})
    spacing = float(a.get("spacing", 1.0))
    kind = str(a.get("sample_kind", ""))
    dims = tuple(int(v) for v in np.atleast_1d(a.get("dims", ())))
    alpha = float(a.get("alpha", np.nan))
    x = np.asarray(d["x"], dtype=np.float64)
    if kind == "packing":
        box = np.asarray(a.get("box", ()), dtype=np.float64) if bool(a.get("periodic", False)) else None
        delta = np.zeros(x.shape[0])
    else:
        from .mechanics import SQRT2, SQRT3
        box = None
        if kind == "periodic":
            box = np.array([dims[0], dims[1] * SQRT3 / 2]) * spacing
        elif kind == "fcc-cell":
            box = np.array(dims, dtype=np.float64) * SQRT2 * spacing
        delta = np.asarray(d["delta"], dtype=np.float64)
    diameters = np.asarray(d["diameter"], dtype=np.float64) if "diameter" in d else spacing * (1.0 - delta)
    normal, length = c.get("normal"), c.get("length")
    if normal is None and c.get("direction") is not None:  # format version 1: the triangular lattice's
        from .mechanics import DIRECTIONS
        normal = DIRECTIONS[np.asarray(c["direction"], dtype=np.int64) - 1]
    if length is None and c.get("i") is not None:
        length = np.full(np.asarray(c["i"]).shape[0], spacing)
    return SolutionArrays(kind, dims, spacing, None if np.isnan(alpha) else alpha, x, delta, box,
                          None if "bc" not in a else str(a["bc"]), _f64(a.get("stress")),
                          c.get("i"), c.get("j"), c.get("direction"), c.get("force"), c.get("gap"), c.get("h0"),
                          None if c.get("active") is None else np.asarray(c["active"], dtype=bool), d.get("u"),
                          diameters, normal, length)
