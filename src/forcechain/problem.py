"""Assembly of the linear programs P1/P2, vectorised with scipy.sparse.

See docs/theory.md, "Equilibrium as a pair of dual linear programs" and "Boundary conditions".

    P1:  maximise F·U  subject to  G U ≤ h0
    P2:  minimise h0·f subject to  Gᵀ f = F,  f ≥ 0

Row l of G is contact l: ``+n_l`` on disc i's free components, ``−n_l`` on disc
j's, and ``a(n_x², n_y², 2 n_x n_y)`` on the strain entries (ε11, ε22, ε12)
when the boundary condition has them. Column order: the free components of
the discs in disc order (x before y), then ε11, ε22, ε12.
"""
from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .boundary import Periodic, PressureBoundary, RigidWalls, boundary_from_name
from .errors import CornerStrutWarning, InputError, SmallCellWarning
from .lattice import Sample
from .mechanics import DIRECTIONS, SQRT3, check_sustainable

#: Below this many discs per side a periodic cell's optimum is dominated by wrapping lines.
SMALL_PERIODIC_SIDE = 30


@dataclass(frozen=True, eq=False)
class Problem:
    """The assembled LP pair for one sample, boundary condition and load (frozen).

    Attributes
    ----------
    sample, bc : the inputs.
    stress : (3,) imposed (σ11, σ22, σ12), force per length.
    G : (N, m) CSR — relative normal approach ``δu = G U`` (length per length of U).
    h0 : (N,) initial gaps (length).
    F : (m,) generalized external forces (force, or force·length on ε).
    contact_i, contact_j : (N,) disc pairs; ``n_l`` points from i to j.
    contact_dir : (N,) int8 in {1, 2, 3}.
    normal : (N, 2) unit vectors n_l.
    disc_dof : (n, 2) column of each disc component in U, −1 where fixed or pinned.
    n_strain : 3 if ε is a degree of freedom, else 0 (ε occupies the last 3 columns).
    area : A of eq. 3, ``N a²/(2√3)``.
    direction_force_target : (3,) F_k of eq. 5 for the imposed stress.
    n_gauge : rigid motions removed by pinning (2 periodic, 0 walls, 3 pressure).
    """

    sample: Sample
    bc: object
    stress: np.ndarray
    G: sp.csr_matrix
    h0: np.ndarray
    F: np.ndarray
    contact_i: np.ndarray
    contact_j: np.ndarray
    contact_dir: np.ndarray
    normal: np.ndarray
    disc_dof: np.ndarray
    n_strain: int
    area: float
    direction_force_target: np.ndarray
    n_gauge: int

    @property
    def n_contacts(self) -> int:
        return int(self.G.shape[0])

    @property
    def n_dof(self) -> int:
        return int(self.G.shape[1])

    @property
    def force_scale(self) -> float:
        """Typical contact force: max_k |F_k| (eq. 5)."""
        return float(np.max(np.abs(self.direction_force_target)))

    @property
    def gap_scale(self) -> float:
        """Typical gap: the mean of h0 (a ᾱ/2 for uniform δ)."""
        m = float(np.mean(self.h0))
        return m if m > 0 else 1.0

    @functools.cached_property
    def equilibrium_scale(self) -> np.ndarray:
        """(m,) the scale of each equation of ``Gᵀ f = F``: f_s on the disc rows, max |F_ε| on the strain rows.
        The certificate, the exact solve and the interior point measure the equilibrium residual by it."""
        scale = np.full(self.n_dof, self.force_scale)
        ns = self.n_strain
        if ns:
            scale[-ns:] = max(float(np.abs(self.F[-ns:]).max()), 1e-300)
        scale.setflags(write=False)
        return scale

    @property
    def direction_counts(self) -> np.ndarray:
        """|C_k| for k = 1, 2, 3."""
        return np.bincount(self.contact_dir, minlength=4)[1:]

    def displacements(self, U) -> np.ndarray:
        """(n, 2) disc displacements ``u_i = ũ_i − ε·(x_i − centre)`` from a vector U."""
        U = np.asarray(U, dtype=np.float64)
        u = np.zeros((self.sample.n_discs, 2))
        free = self.disc_dof >= 0
        u[free] = U[self.disc_dof[free]]
        if self.n_strain:
            e11, e22, e12 = U[-3:]
            eps = np.array([[e11, e12], [e12, e22]])
            u -= (self.sample.x - self.sample.center) @ eps.T
        return u


def _gauge_pins(sample: Sample, bc) -> list[tuple[int, int]]:
    if isinstance(bc, Periodic):
        return [(0, 0), (0, 1)]
    if isinstance(bc, PressureBoundary):
        y = sample.x[:, 1]
        bottom = np.nonzero(np.isclose(y, y.min()))[0]
        a = int(bottom[np.argmin(sample.x[bottom, 0])])
        b = int(bottom[np.argmax(sample.x[bottom, 0])])
        return [(a, 0), (a, 1), (b, 1)]
    return []


def assemble(sample: Sample, bc="periodic", stress=(1.0, 1.0, 0.0)) -> Problem:
    """Assemble G, h0 and F for ``sample`` under boundary condition ``bc`` and ``stress``.

    Checks eq. 11 first (raises :class:`~forcechain.errors.UnsustainableLoadError`).
    """
    bc = boundary_from_name(bc)
    a = sample.spacing
    Fk = check_sustainable(stress, a)
    stress = np.asarray(stress, dtype=np.float64)
    if isinstance(bc, Periodic) and not sample.periodic:
        raise InputError(f"bc = 'periodic' needs a periodic cell, not a {sample.kind}: use bc='walls' or bc='pressure'")
    if not isinstance(bc, Periodic) and sample.periodic:
        raise InputError(f"bc = {bc.name!r} needs a rectangle or a hexagon, not a periodic cell: use bc='periodic'")
    if isinstance(bc, Periodic) and min(sample.dims) < SMALL_PERIODIC_SIDE:
        warnings.warn(
            f"periodic cell {sample.dims[0]}x{sample.dims[1]} is small: below about {SMALL_PERIODIC_SIDE} discs per side "
            'wrapping lattice lines dominate the optimum (docs/theory.md, "Pitfalls"); do not use it for statistics',
            SmallCellWarning, stacklevel=2)
    if isinstance(bc, RigidWalls) and sample.kind == "rectangle":
        warnings.warn(
            f"rigid walls on a rectangle ({sample.label}): lines of directions 2 and 3 cut the corners into "
            "struts of a few contacts between two walls, which can carry most of the load with huge forces "
            "and make N*/N collapse; use a hexagon for wall statistics",
            CornerStrutWarning, stacklevel=2)
    if np.all(sample.delta == 0):
        raise InputError("delta is zero on every disc: the problem is degenerate (all gaps closed); use alpha > 0")

    n = sample.n_discs
    bi, bj, bk = sample.bond_i, sample.bond_j, sample.bond_dir
    if isinstance(bc, RigidWalls):
        inner = ~sample.perimeter
        if not inner.any():
            raise InputError(f"walls need at least one inner disc; {sample.label} has none: use a larger sample")
        keep = inner[bi] | inner[bj]
        bi, bj, bk = bi[keep], bj[keep], bk[keep]
        free = inner
    else:
        free = np.ones(n, dtype=bool)
    N = bi.shape[0]

    # disc degrees of freedom
    dof_free = np.repeat(free[:, None], 2, axis=1)
    for d, c in _gauge_pins(sample, bc):
        dof_free[d, c] = False
    disc_dof = np.full((n, 2), -1, dtype=np.int64)
    disc_dof[dof_free] = np.arange(int(dof_free.sum()))
    m_disc = int(dof_free.sum())
    n_strain = 3 if bc.has_strain else 0
    m = m_disc + n_strain

    nrm = DIRECTIONS[bk - 1]
    h0 = a * 0.5 * (sample.delta[bi] + sample.delta[bj])
    rows, cols, vals = [], [], []
    lidx = np.arange(N)
    for disc, sign in ((bi, 1.0), (bj, -1.0)):
        for c in (0, 1):
            col = disc_dof[disc, c]
            ok = col >= 0
            rows.append(lidx[ok]); cols.append(col[ok]); vals.append(sign * nrm[ok, c])
    area = N * a * a / (2 * SQRT3)
    F = np.zeros(m)
    if n_strain:
        strain_coef = a * np.column_stack([nrm[:, 0] ** 2, nrm[:, 1] ** 2, 2 * nrm[:, 0] * nrm[:, 1]])
        for c in range(3):
            rows.append(lidx); cols.append(np.full(N, m_disc + c)); vals.append(strain_coef[:, c])
        F[m_disc:] = area * np.array([stress[0], stress[1], 2 * stress[2]])
    else:
        counts = np.bincount(bk, minlength=4)[1:].astype(np.float64)
        b = (N / 3.0) * Fk / counts
        Fd = np.zeros((n, 2))
        has_plus = np.zeros((n, 3), dtype=bool)
        has_minus = np.zeros((n, 3), dtype=bool)
        has_plus[sample.bond_i, sample.bond_dir - 1] = True
        has_minus[sample.bond_j, sample.bond_dir - 1] = True
        # missing +n_k neighbour pushes along −n_k, missing −n_k neighbour along +n_k
        Fd -= (~has_plus * b) @ DIRECTIONS
        Fd += (~has_minus * b) @ DIRECTIONS
        F[disc_dof[dof_free]] = Fd[dof_free]
    r = np.concatenate(rows); c = np.concatenate(cols); v = np.concatenate(vals)
    G = sp.csr_matrix((v, (r, c)), shape=(N, m))
    G.sum_duplicates()
    # G keeps its exact zeros (n_y of the 0° direction, its strain coefficients): the interior point's normal
    # equations drop them from their pattern, but SuperLU's orderings of the bordered matrix of the exact
    # solve depend on them. Measured at 112 × 112 under σ11/σ22 = 10, the set of HiGHS (k = 14 503): bordered
    # LU with MMD_AT_PLUS_A 2.1 s (6.5e6 factor entries) with the zeros stored, 94 s (1.6e7) without
    for arr in (h0, F, bi, bj, bk, nrm, disc_dof, stress):
        arr.setflags(write=False)
    return Problem(sample, bc, stress, G, h0, F, bi, bj, bk, nrm, disc_dof, n_strain, area, Fk, len(_gauge_pins(sample, bc)))
