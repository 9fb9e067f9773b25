"""Any packing of discs or spheres, as the input of the LP core: positions, diameters, a box, walls, and the
candidate contacts found by a neighbour search (docs/theory.md, "Any contact network").

Under the approximation of small displacements the equilibrium of any rigid frictionless packing with small
gaps is the same pair of linear programs as the paper's lattice: a candidate contact l = (i, j) with branch
vector r_l = x_j − x_i (the nearest periodic image), normal n_l = r_l/|r_l| and gap
h0_l = |r_l| − (d_i + d_j)/2 ≥ 0 closes when ``n_l·(u_i − u_j) + |r_l| n_l·ε·n_l`` reaches h0_l.
:func:`find_contacts` takes every pair within ``cutoff`` (in units of the mean diameter) of touching.

Overlapping pairs (h0 < 0, common in soft-DEM output) are not a rigid packing: they are refused, naming the
worst overlap, unless ``shrink=True``, which reduces every diameter by the smallest uniform amount that
leaves no overlap (recorded in :attr:`Packing.shrunk`).

The files themselves are read by :mod:`forcechain.packing_io` (LAMMPS dumps, GSD, text/CSV/NumPy).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError

__all__ = ["Packing", "make_packing", "find_contacts", "lattice_labels", "DEFAULT_CUTOFF"]

#: Default neighbour cutoff, in units of the mean diameter: pairs at most this far from touching are candidates.
#: It holds every bond of a lattice sample up to α ≈ 0.05 and none of its second neighbours (√3 a or √2 a away).
DEFAULT_CUTOFF = 0.05


@dataclass(frozen=True, eq=False)
class Packing:
    """A packing of n discs (d = 2) or spheres (d = 3) with its candidate contacts (frozen).

    Attributes
    ----------
    x : (n, d) centres (length; inside [0, box) when periodic).
    diameters : (n,) diameters (length), after any shrink.
    box : (d,) box lengths, or None; ``periodic``: whether every direction wraps (orthorhombic).
    box_lo : (d,) the box's lower corner (centres are given relative to it when periodic).
    wall : (n,) bool — the particles that are walls under ``bc="walls"`` (they move with the homogeneous strain).
    contact_i, contact_j : (N,) the candidate contacts, ``i`` → ``j``; ``normal`` (N, d) unit n_l;
        ``length`` (N,) |r_l|; ``h0`` (N,) initial gaps (length, ≥ 0).
    direction : (N,) int8 — lattice direction labels 1 … K when the normals take K ≤ d(d+1)/2 values (a lattice
        read as a packing), else 0; ``directions`` (K, d) or None.
    cutoff : the neighbour cutoff used (units of the mean diameter); shrunk : the uniform diameter reduction
        applied by ``shrink`` (length, 0 if none); source : where it came from (a file name, "arrays").
    """

    x: np.ndarray
    diameters: np.ndarray
    box: np.ndarray | None
    periodic: bool
    box_lo: np.ndarray
    wall: np.ndarray
    contact_i: np.ndarray
    contact_j: np.ndarray
    normal: np.ndarray
    length: np.ndarray
    h0: np.ndarray
    direction: np.ndarray
    directions: np.ndarray | None
    cutoff: float
    shrunk: float = 0.0
    source: str = "arrays"

    kind = "packing"

    @property
    def dimension(self) -> int:
        return int(self.x.shape[1])

    @property
    def n_particles(self) -> int:
        return int(self.x.shape[0])

    n_discs = n_particles

    @property
    def n_contacts(self) -> int:
        return int(self.contact_i.shape[0])

    @property
    def center(self) -> np.ndarray:
        """Origin of the affine field u = −ε·(x − centre): the mean of the centres."""
        return self.x.mean(axis=0)

    @property
    def spacing(self) -> float:
        """The length unit of the packing: its mean diameter."""
        return float(self.diameters.mean())

    @property
    def volume(self) -> float | None:
        """The box's volume (area in 2-D), the V of F = V σ, or None without a box."""
        return None if self.box is None else float(np.prod(self.box))

    @property
    def label(self) -> str:
        what = "spheres" if self.dimension == 3 else "discs"
        return f"packing {self.n_particles} {what} ({self.source})"

    @property
    def dims(self) -> tuple:
        return (self.n_particles,)


def _wrap(x, box, lo):
    return np.mod(x - lo, box)


def find_contacts(x, diameters, box=None, periodic=False, cutoff: float = DEFAULT_CUTOFF):
    """The candidate contacts of a packing: (i, j, normal, length, gap) of every pair whose gap
    ``|r| − (d_i + d_j)/2`` is at most ``cutoff`` mean diameters (negative gaps, overlaps, included), by a
    :class:`scipy.spatial.cKDTree` search (``boxsize`` when periodic), vectorised. Pairs are oriented so that
    the normal's first nonzero component is positive (a lattice bond then points along +n_k)."""
    from scipy.spatial import cKDTree
    x = np.asarray(x, dtype=np.float64)
    d = np.asarray(diameters, dtype=np.float64)
    reach = float(d.max() + cutoff * d.mean())
    if periodic:
        if np.any(reach >= 0.5 * np.asarray(box)):
            raise InputError(f"box {np.round(np.asarray(box, dtype=float), 6).tolist()} is shorter than twice the contact reach {reach:.4g}: "
                             "a particle would touch its own image; give a larger periodic box")
        tree = cKDTree(x, boxsize=np.asarray(box, dtype=np.float64))
    else:
        tree = cKDTree(x)
    pairs = tree.query_pairs(reach, output_type="ndarray")
    if pairs.size == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, np.zeros((0, x.shape[1])), np.zeros(0), np.zeros(0)
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    r = x[j] - x[i]
    if periodic:
        r -= np.asarray(box) * np.round(r / np.asarray(box))
    length = np.sqrt(np.einsum("ij,ij->i", r, r))
    gap = length - 0.5 * (d[i] + d[j])
    keep = gap <= cutoff * d.mean()
    i, j, r, length, gap = i[keep], j[keep], r[keep], length[keep], gap[keep]
    normal = r / length[:, None]
    # orientation: the first nonzero component of n positive (swap i, j otherwise)
    first = normal[np.arange(normal.shape[0]), np.argmax(np.abs(normal) > 1e-12, axis=1)]
    flip = first < 0
    i, j = np.where(flip, j, i), np.where(flip, i, j)
    normal = np.where(flip[:, None], -normal, normal)
    order = np.lexsort((j, i))
    return i[order], j[order], normal[order], length[order], gap[order]


def lattice_labels(normal, dimension: int, tol: float = 1e-8):
    """Direction labels of a network whose normals take few distinct values (a lattice read as a packing, even
    one stored in single precision): ``(labels (N,) int8 in 1 … K, directions (K, d))`` when every normal is
    within ``1 − n·n_k ≤ tol`` (an angle of about 1.4e-4 rad) of one of at most d(d+1)/2 directions, else
    ``(zeros, None)``. The labels let the solvers follow the straight lines of a lattice; a jittered or
    disordered packing has none."""
    n = np.asarray(normal, dtype=np.float64)
    N = n.shape[0]
    none = (np.zeros(N, dtype=np.int8), None)
    if N == 0:
        return none
    labels = np.zeros(N, dtype=np.int8)
    directions = []
    for k in range(1, dimension * (dimension + 1) // 2 + 2):
        left = np.nonzero(labels == 0)[0]
        if left.size == 0:
            break
        if k > dimension * (dimension + 1) // 2:
            return none
        ref = n[left[0]]
        near = left[1.0 - n[left] @ ref <= tol]
        labels[near] = k
        directions.append(n[near].mean(axis=0) / np.linalg.norm(n[near].mean(axis=0)))
    return labels, np.array(directions)


def make_packing(x, diameters, *, box=None, periodic=None, box_lo=None, wall=None, cutoff: float = DEFAULT_CUTOFF,
                 shrink: bool = False, source: str = "arrays") -> Packing:
    """A :class:`Packing` from arrays: centres ``x`` (n, 2) or (n, 3), ``diameters`` (n,), an orthorhombic
    ``box`` (lengths; ``periodic`` True by default when a box is given), ``box_lo`` its lower corner (default 0),
    ``wall`` (n,) bool, the neighbour ``cutoff`` in mean diameters, and ``shrink`` (remove overlaps by the
    smallest uniform diameter reduction instead of refusing them)."""
    x = np.array(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] not in (2, 3):
        raise InputError(f"x has shape {x.shape}: give one row (x, y) or (x, y, z) per particle")
    n, dim = x.shape
    d = np.array(diameters, dtype=np.float64).ravel()
    if d.shape != (n,):
        raise InputError(f"diameters has {d.size} values for {n} particles: give one diameter per particle")
    bad = ~np.isfinite(x).all(axis=1) | ~np.isfinite(d)
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(f"particle {k} has a non-finite position or diameter (NaN or inf): fix or remove it")
    if np.any(d <= 0):
        k = int(np.argmin(d))
        raise InputError(f"diameter of particle {k} is {d[k]:g}: every diameter must be positive")
    if not (np.isfinite(cutoff) and cutoff >= 0):
        raise InputError(f"cutoff = {cutoff!r} must be a finite number ≥ 0 (mean diameters), e.g. {DEFAULT_CUTOFF}")
    if box is not None:
        box = np.array(box, dtype=np.float64).ravel()
        if box.shape != (dim,) or not np.all(np.isfinite(box) & (box > 0)):
            raise InputError(f"box {box.tolist()} must give {dim} positive lengths (an orthorhombic box)")
    periodic = bool(box is not None) if periodic is None else bool(periodic)
    if periodic and box is None:
        raise InputError("periodic=True needs a box: give its lengths (box=...)")
    lo = np.zeros(dim) if box_lo is None else np.array(box_lo, dtype=np.float64).ravel()
    if periodic:
        x = _wrap(x, box, lo)
    wall = np.zeros(n, dtype=bool) if wall is None else np.array(wall, dtype=bool).ravel()
    if wall.shape != (n,):
        raise InputError(f"wall has {wall.size} entries for {n} particles: give one bool per particle")
    i, j, normal, length, gap = find_contacts(x, d, box, periodic, cutoff)
    shrunk = 0.0
    if gap.size and gap.min() < 0:
        worst = int(np.argmin(gap))
        if not shrink:
            raise InputError(
                f"particles {int(i[worst])} and {int(j[worst])} overlap by {-gap[worst]:.4g} "
                f"({-gap[worst] / d.mean():.3g} mean diameters): a rigid packing has no overlaps; pass shrink=True "
                f"(--shrink) to reduce every diameter by {-gap[worst]:.4g}, or give the packing without overlaps")
        shrunk = float(-gap[worst])
        d = d - shrunk
        if np.any(d <= 0):
            raise InputError(f"shrinking every diameter by {shrunk:.4g} leaves a diameter ≤ 0: the overlaps are "
                             "too large for a rigid packing")
        i, j, normal, length, gap = find_contacts(x, d, box, periodic, cutoff)
        gap = np.maximum(gap, 0.0)  # the worst pair touches exactly (its gap is rounding)
    labels, directions = lattice_labels(normal, dim)
    for arr in (x, d, wall, i, j, normal, length, gap, labels, lo) + ((box,) if box is not None else ()):
        arr.setflags(write=False)
    return Packing(x, d, box, periodic, lo, wall, i, j, normal, length, gap, labels, directions, float(cutoff),
                   shrunk, str(source))
