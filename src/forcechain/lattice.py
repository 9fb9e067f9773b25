"""Lattice samples (the triangular lattice in 2-D, FCC in 3-D), disorder draws and δ files
(docs/theory.md, "Geometry and disorder", "The FCC model").

A :class:`Sample` is frozen data: particle centres, the disorder δ, and every
lattice bond (contact) with its direction. Builders:

* :func:`periodic_cell` — ``NX×NY`` cell (NY even) with wrapping bonds;
* :func:`rectangle` — ``NX×NY`` block;
* :func:`hexagon` — hexagon with ``p`` discs per edge (n = 3p(p−1)+1).

Numbering (the interchange convention, so that users can hand in their own δ):
block and cell disc (column c, row r) has index ``r*NX + c`` and centre
``a·(c + (r mod 2)/2, r·√3/2)``; the hexagon's rows r = 0 … 2p−2 run from the
bottom, row r holds ``p + min(r, 2p−2−r)`` discs indexed from the left, and
starts at ``x = −a·min(r, 2p−2−r)/2``.

Disorder: disc i has diameter ``a(1 − δ_i)``. From a seed, δ is drawn as
``numpy.random.default_rng(numpy.random.SeedSequence(seed)).uniform(0, alpha, n)``
(PCG64), so a seed always gives the same sample; ``seed`` may also be a
``SeedSequence`` (campaigns pass one with a spawn key).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .mechanics import DIRECTIONS, FCC_DIRECTIONS, SQRT2, SQRT3

# integer lattice offsets (2x/a, row) of the three bond directions n1, n2, n3
_OFFSETS = np.array([[2, 0], [1, 1], [-1, 1]])
# integer offsets, in half cube sides, of the six FCC bond directions (FCC_DIRECTIONS = these / √2)
_FCC_OFFSETS = np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]])
# the four sites of the cubic cell, in half cube sides
_FCC_BASIS = np.array([[0, 0, 0], [0, 1, 1], [1, 0, 1], [1, 1, 0]])

#: Sample kinds whose bonds wrap around a periodic cell.
PERIODIC_KINDS = ("periodic", "fcc-cell")


def _readonly(*arrays):
    for a in arrays:
        a.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Sample:
    """A packing of discs on a triangular lattice, or of spheres on an FCC lattice (frozen).

    Attributes
    ----------
    kind : {"periodic", "rectangle", "hexagon"} (2-D) or {"fcc-cell", "fcc-block"} (3-D)
    dims : tuple of int — ``(NX, NY)``, ``(p,)`` or ``(NX, NY, NZ)`` (FCC: cubic cells of side a√2).
    spacing : float — lattice spacing ``a``, the distance of nearest neighbours (length unit).
    x : (n, d) float64 — particle centres in the reference configuration, units of length.
    delta : (n,) float64 — relative diameter reductions, diameter ``a(1 − δ)``.
    alpha : float or None — the upper bound of the δ draw (None if δ came from a file).
    seed : int or None — the seed of the δ draw.
    bond_i, bond_j : (N,) int64 — disc pairs of every lattice bond, ``j = i + a n_k``.
    bond_dir : (N,) int8 — direction k ∈ {1, 2, 3} (FCC: 1 … 6) of each bond, :attr:`directions` row k − 1.
    box : (d,) float64 or None — periodic cell lengths (``(NX a, NY a √3/2)``; FCC ``(NX, NY, NZ) a√2``).
    n_neighbors : (n,) int — lattice neighbours present (6 in the bulk; FCC 12).
    spawn_key : tuple of int — the spawn key of the seed's ``SeedSequence`` (empty for a plain
        int seed); δ is reproduced by ``draw_delta(n, alpha, SeedSequence(seed, spawn_key=spawn_key))``.
    """

    kind: str
    dims: tuple
    spacing: float
    x: np.ndarray
    delta: np.ndarray
    alpha: float | None
    seed: int | None
    bond_i: np.ndarray
    bond_j: np.ndarray
    bond_dir: np.ndarray
    box: np.ndarray | None = None
    n_neighbors: np.ndarray = field(default=None)
    spawn_key: tuple = ()

    @property
    def n_discs(self) -> int:
        return int(self.x.shape[0])

    @property
    def n_bonds(self) -> int:
        return int(self.bond_i.shape[0])

    @property
    def dimension(self) -> int:
        """d = 2 (discs on the triangular lattice) or 3 (spheres on the FCC lattice)."""
        return int(self.x.shape[1])

    @property
    def directions(self) -> np.ndarray:
        """(K, d) the unit bond directions n_k (K = 3 in 2-D, 6 in FCC)."""
        return FCC_DIRECTIONS if self.dimension == 3 else DIRECTIONS

    @property
    def periodic(self) -> bool:
        return self.kind in PERIODIC_KINDS

    @property
    def n_particles(self) -> int:
        return int(self.x.shape[0])

    def lattice_volume(self, n_contacts: int) -> float:
        """The paper's area convention A = N a²/(2√3), N the problem's contacts (docs/theory.md, "Boundary
        conditions"); in FCC its 3-D form V = N a³/(6√2) (the volume per bond of the full lattice)."""
        a = self.spacing
        if self.dimension == 3:
            return n_contacts * a ** 3 / (6 * SQRT2)
        return n_contacts * a * a / (2 * SQRT3)

    @property
    def center(self) -> np.ndarray:
        """Geometric centre (mean of the disc centres); origin of the affine field u = −ε·(x − centre)."""
        return self.x.mean(axis=0)

    @property
    def perimeter(self) -> np.ndarray:
        """Boolean mask of particles with fewer lattice neighbours than in the bulk (6; FCC 12): the outer ring."""
        return self.n_neighbors < 2 * self.directions.shape[0]

    @property
    def diameters(self) -> np.ndarray:
        return self.spacing * (1.0 - self.delta)

    @property
    def h0(self) -> np.ndarray:
        """Initial gap of every bond, ``a(δ_i + δ_j)/2`` (length)."""
        return self.spacing * 0.5 * (self.delta[self.bond_i] + self.delta[self.bond_j])

    @property
    def label(self) -> str:
        if self.kind == "hexagon":
            return f"hexagon p={self.dims[0]}"
        return f"{self.kind} {'x'.join(str(v) for v in self.dims)}"

    def with_delta(self, delta) -> "Sample":
        """The same geometry with another disorder δ (validated)."""
        d = _check_delta(delta, self.n_discs, None)
        _readonly(d)
        return Sample(self.kind, self.dims, self.spacing, self.x, d, None, None,
                      self.bond_i, self.bond_j, self.bond_dir, self.box, self.n_neighbors, ())


# --------------------------------------------------------------------------- disorder

def draw_delta(n: int, alpha: float, seed) -> np.ndarray:
    """δ_i uniform in [0, alpha], reproducibly from ``seed`` (int or SeedSequence)."""
    alpha = _check_alpha(alpha)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(_check_seed(seed))
    return np.random.default_rng(ss).uniform(0.0, alpha, size=n)


def load_delta(path) -> np.ndarray:
    """Read δ from a ``.npy`` file or a text file with one value per line."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise InputError(f"delta file {path!r} does not exist: give a .npy or a text file with one δ per line")
    try:
        if path.endswith(".npy"):
            d = np.load(path, allow_pickle=False)
        else:
            d = np.loadtxt(path, dtype=np.float64, ndmin=1)
    except Exception as exc:  # noqa: BLE001 - any parse failure becomes one clear line
        raise InputError(f"delta file {path!r} could not be read ({exc}): give one number per line or a .npy array") from None
    return np.asarray(d, dtype=np.float64).ravel()


def _check_alpha(alpha) -> float:
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        raise InputError(f"alpha {alpha!r} is not a number: give 0 ≤ alpha < 1, e.g. 0.01") from None
    if not (np.isfinite(a) and 0.0 <= a < 1.0):
        raise InputError(f"alpha = {alpha!r} is outside [0, 1): the diameters a(1 − δ) must stay positive; give e.g. 0.01")
    return a


def _check_seed(seed) -> int:
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed {seed!r} is not a non-negative integer: give e.g. 0")
    return int(seed)


def _check_delta(delta, n: int, alpha: float | None) -> np.ndarray:
    try:
        d = np.array(delta, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise InputError("delta is not numeric: give one number per disc") from None
    if d.shape[0] != n:
        raise InputError(f"delta has {d.shape[0]} values but the sample has {n} discs: give one δ per disc, in the numbering of "
                         'docs/theory.md, "Geometry and disorder"')
    bad = ~np.isfinite(d)
    if bad.any():
        raise InputError(f"delta has {int(bad.sum())} non-finite value(s) (NaN or inf), first at disc {int(np.argmax(bad))}: every δ must be a number in [0, 1)")
    out = (d < 0) | (d >= 1)
    if out.any():
        k = int(np.argmax(out))
        raise InputError(f"delta[{k}] = {d[k]:g} is outside [0, 1): diameters a(1 − δ) must be positive and not larger than a")
    if alpha is not None and d.max() > alpha * (1 + 1e-12):
        k = int(np.argmax(d))
        raise InputError(f"delta[{k}] = {d[k]:g} exceeds alpha = {alpha:g}: give a larger alpha or omit it")
    return d


def _resolve_delta(n, delta, alpha, seed):
    if delta is not None:
        if seed is not None:
            raise InputError("give either delta or seed, not both")
        a = None if alpha is None else _check_alpha(alpha)
        return _check_delta(delta, n, a), a, (None, ())
    if alpha is None:
        alpha = 0.01
    a = _check_alpha(alpha)
    s = 0 if seed is None else seed
    if isinstance(s, np.random.SeedSequence):
        ent = s.entropy if isinstance(s.entropy, (int, np.integer)) else None
        return draw_delta(n, a, s), a, (ent, tuple(int(k) for k in s.spawn_key))
    return draw_delta(n, a, s), a, (_check_seed(s), ())


# --------------------------------------------------------------------------- builders

def _bonds(ix2, row, grid_w, grid_h, periodic):
    """All bonds from integer lattice coordinates (2x/a, row), vectorised through a dense grid."""
    n = ix2.shape[0]
    off_x = 0 if periodic else int(-ix2.min()) + 2
    gw = grid_w if periodic else int(ix2.max()) + off_x + 3
    gh = grid_h if periodic else int(row.max()) + 2
    grid = np.full((gh, gw), -1, dtype=np.int64)
    grid[row, ix2 + off_x] = np.arange(n)
    I, J, K = [], [], []
    neighbors = np.zeros(n, dtype=np.int64)
    for k, (dx, dy) in enumerate(_OFFSETS, start=1):
        cx, cy = ix2 + off_x + dx, row + dy
        if periodic:
            cx, cy = cx % gw, cy % gh
            j = grid[cy, cx]
        else:
            ok = (cy < gh) & (cx >= 0) & (cx < gw)
            j = np.full(n, -1, dtype=np.int64)
            j[ok] = grid[cy[ok], cx[ok]]
        has = j >= 0
        I.append(np.nonzero(has)[0])
        J.append(j[has])
        K.append(np.full(int(has.sum()), k, dtype=np.int8))
    bi, bj, bk = np.concatenate(I), np.concatenate(J), np.concatenate(K)
    np.add.at(neighbors, bi, 1)
    np.add.at(neighbors, bj, 1)
    order = np.lexsort((bj, bi, bk))  # group by direction, then by disc: stable and documented
    return bi[order], bj[order], bk[order], neighbors


def _check_dim(name, v, minimum):
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < minimum:
        raise InputError(f"{name} = {v!r} must be an integer ≥ {minimum}")
    return int(v)


def _make(kind, dims, ix2, row, periodic, spacing, delta, alpha, seed, box=None, grid=(0, 0)):
    spacing = float(spacing)
    if not (np.isfinite(spacing) and spacing > 0):
        raise InputError(f"spacing = {spacing!r} must be a positive length")
    n = ix2.shape[0]
    d, a, (s, key) = _resolve_delta(n, delta, alpha, seed)
    x = np.column_stack([ix2 * 0.5, row * (SQRT3 / 2)]) * spacing
    bi, bj, bk, nb = _bonds(ix2, row, grid[0], grid[1], periodic)
    if box is not None:
        box = np.asarray(box, dtype=np.float64) * spacing
        _readonly(box)
    _readonly(x, d, bi, bj, bk, nb)
    return Sample(kind, dims, spacing, x, d, a, s, bi, bj, bk, box, nb, key)


def periodic_cell(nx: int, ny: int, *, alpha=None, seed=None, delta=None, spacing: float = 1.0) -> Sample:
    """Periodic ``nx×ny`` cell (``ny`` even), ``3·nx·ny`` bonds, cell ``nx·a`` by ``ny·a·√3/2``.

    Give either ``delta`` (one value per disc) or ``alpha`` and ``seed`` (defaults 0.01 and 0).
    """
    nx = _check_dim("NX", nx, 2)
    ny = _check_dim("NY", ny, 2)
    if ny % 2:
        raise InputError(f"NY = {ny} is odd: a periodic cell needs an even number of rows so that the row offsets match across the boundary; use NY = {ny + 1}")
    r, c = np.divmod(np.arange(nx * ny), nx)
    return _make("periodic", (nx, ny), 2 * c + (r % 2), r, True, spacing, delta, alpha, seed,
                 box=(nx, ny * SQRT3 / 2), grid=(2 * nx, ny))


def rectangle(nx: int, ny: int, *, alpha=None, seed=None, delta=None, spacing: float = 1.0) -> Sample:
    """Rectangular ``nx×ny`` block (rows alternate offsets 0 and a/2)."""
    nx = _check_dim("NX", nx, 2)
    ny = _check_dim("NY", ny, 2)
    r, c = np.divmod(np.arange(nx * ny), nx)
    return _make("rectangle", (nx, ny), 2 * c + (r % 2), r, False, spacing, delta, alpha, seed)


def hexagon(p: int, *, alpha=None, seed=None, delta=None, spacing: float = 1.0) -> Sample:
    """Hexagon with ``p`` discs per edge: ``n = 3p(p−1)+1`` discs, ``N = 3(p−1)(3p−2)`` bonds."""
    p = _check_dim("p", p, 2)
    rows = np.arange(2 * p - 1)
    m = np.minimum(rows, 2 * p - 2 - rows)
    counts = p + m
    row = np.repeat(rows, counts)
    start = np.repeat(np.cumsum(counts) - counts, counts)
    idx = np.arange(row.shape[0]) - start
    ix2 = -np.repeat(m, counts) + 2 * idx
    return _make("hexagon", (p,), ix2, row, False, spacing, delta, alpha, seed)


def _fcc_bonds(X, dims, periodic):
    """All FCC bonds from integer coordinates X (n, 3) in half cube sides, through a dense grid of them."""
    n = X.shape[0]
    shape = tuple(2 * int(v) for v in dims)
    grid = np.full(shape, -1, dtype=np.int64)
    grid[X[:, 0], X[:, 1], X[:, 2]] = np.arange(n)
    I, J, K = [], [], []
    for k, off in enumerate(_FCC_OFFSETS, start=1):
        Y = X + off
        if periodic:
            Y = Y % np.array(shape)
            j = grid[Y[:, 0], Y[:, 1], Y[:, 2]]
        else:
            ok = np.all((Y >= 0) & (Y < np.array(shape)), axis=1)
            j = np.full(n, -1, dtype=np.int64)
            j[ok] = grid[Y[ok, 0], Y[ok, 1], Y[ok, 2]]
        has = j >= 0
        I.append(np.nonzero(has)[0])
        J.append(j[has])
        K.append(np.full(int(has.sum()), k, dtype=np.int8))
    bi, bj, bk = np.concatenate(I), np.concatenate(J), np.concatenate(K)
    neighbors = np.bincount(np.concatenate([bi, bj]), minlength=n)
    order = np.lexsort((bj, bi, bk))  # grouped by direction, then by sphere, as in 2-D
    return bi[order], bj[order], bk[order], neighbors


def _fcc(kind, nx, ny, nz, periodic, spacing, delta, alpha, seed):
    nx, ny, nz = (_check_dim(name, v, 2 if periodic else 1) for name, v in (("NX", nx), ("NY", ny), ("NZ", nz)))
    spacing = float(spacing)
    if not (np.isfinite(spacing) and spacing > 0):
        raise InputError(f"spacing = {spacing!r} must be a positive length")
    cell = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), axis=-1).reshape(-1, 3)
    # sphere ((ix·ny + iy)·nz + iz)·4 + b: the cells in that order, the four basis sites within each
    X = (2 * cell[:, None, :] + _FCC_BASIS[None, :, :]).reshape(-1, 3)
    n = X.shape[0]
    d, a, (s, key) = _resolve_delta(n, delta, alpha, seed)
    side = SQRT2 * spacing  # the cube side a√2
    x = X * (0.5 * side)
    bi, bj, bk, nb = _fcc_bonds(X, (nx, ny, nz), periodic)
    box = np.array([nx, ny, nz], dtype=np.float64) * side if periodic else None
    for arr in (x, d, bi, bj, bk, nb) + ((box,) if box is not None else ()):
        arr.setflags(write=False)
    return Sample(kind, (nx, ny, nz), spacing, x, d, a, s, bi, bj, bk, box, nb, key)


def fcc_cell(nx: int, ny: int, nz: int, *, alpha=None, seed=None, delta=None, spacing: float = 1.0) -> Sample:
    """Periodic FCC cell of ``nx×ny×nz`` cubic cells (side a√2, 4 spheres each): ``n = 4 nx ny nz`` spheres,
    ``N = 6n`` bonds, each sphere with 12 neighbours (docs/theory.md, "The FCC model").

    Numbering: sphere ``((ix·ny + iy)·nz + iz)·4 + b`` at ``a√2·((ix, iy, iz) + basis_b)``, basis (0,0,0),
    (0,½,½), (½,0,½), (½,½,0); bond directions (1,1,0), (1,−1,0), (1,0,1), (1,0,−1), (0,1,1), (0,1,−1) over √2,
    each bond from sphere i to the sphere at ``x_i + a n_k``. δ as in 2-D: ``delta``, or ``alpha`` and ``seed``.
    """
    return _fcc("fcc-cell", nx, ny, nz, True, spacing, delta, alpha, seed)


def fcc_block(nx: int, ny: int, nz: int, *, alpha=None, seed=None, delta=None, spacing: float = 1.0) -> Sample:
    """FCC block of ``nx×ny×nz`` cubic cells with no wrapping bonds (numbered as :func:`fcc_cell`); under rigid
    walls its perimeter spheres (fewer than 12 neighbours) move with the homogeneous strain."""
    return _fcc("fcc-block", nx, ny, nz, False, spacing, delta, alpha, seed)


def build(kind: str, dims, **kw) -> Sample:
    """Build a sample by kind name: ``build("hexagon", (p,), seed=1)``."""
    if kind == "periodic":
        return periodic_cell(*dims, **kw)
    if kind == "rectangle":
        return rectangle(*dims, **kw)
    if kind == "hexagon":
        return hexagon(*dims, **kw)
    if kind == "fcc-cell":
        return fcc_cell(*dims, **kw)
    if kind == "fcc-block":
        return fcc_block(*dims, **kw)
    raise InputError(f"sample kind {kind!r} is unknown: use periodic, rectangle, hexagon, fcc-cell or fcc-block")


def parse_size(text: str) -> tuple[int, int]:
    """Parse ``"NXxNY"`` (e.g. ``"40x40"``)."""
    parts = str(text).lower().split("x")
    try:
        if len(parts) != 2:
            raise ValueError
        nx, ny = int(parts[0]), int(parts[1])
    except ValueError:
        raise InputError(f"size {text!r} is not of the form NXxNY, e.g. 40x40") from None
    return nx, ny
