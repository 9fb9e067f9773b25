"""Assembly of the linear programs P1/P2 on any contact network, vectorised with scipy.sparse.

See docs/theory.md, "Equilibrium as a pair of dual linear programs", "Boundary conditions" and
"Any contact network".

    P1:  maximise F·U  subject to  G U ≤ h0
    P2:  minimise h0·f subject to  Gᵀ f = F,  f ≥ 0

The input is a contact network in d = 2 or 3: a lattice :class:`~forcechain.lattice.Sample` (the paper's
triangular lattice, or FCC), whose bonds are the contacts and keep their direction labels, or any
:class:`~forcechain.packing.Packing` with the candidate contacts of a neighbour search. Row l of G is contact
l: ``+n_l`` on particle i's free components, ``−n_l`` on particle j's, and ``|r_l| n_l·ε·n_l`` on the strain
entries when the boundary condition has them (``|r_l| (n_x², n_y², 2 n_x n_y)`` on (ε11, ε22, ε12) in 2-D,
Voigt order (11, 22, 33, 23, 13, 12) in 3-D; on the lattice |r_l| = a). Column order: the free components of
the particles in particle order (x before y before z), then the strain components.
"""
from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .boundary import Periodic, PileBoundary, PressureBoundary, RigidWalls, boundary_from_name
from .errors import CornerStrutWarning, InputError, SmallCellWarning
from .mechanics import (VOIGT, as_stress, check_sustainable, check_sustainable_fcc, n_voigt, strain_coefficients,
                        voigt_work)

#: Below this many discs per side a periodic cell's optimum is dominated by wrapping lines.
SMALL_PERIODIC_SIDE = 30
#: FCC cells below this many cubic cells a side are dominated by wrapping lines too (L = 4: N*/N ≈ 0.03).
SMALL_FCC_SIDE = 6


@dataclass(frozen=True, eq=False)
class Problem:
    """The assembled LP pair for one network, boundary condition and load (frozen).

    Attributes
    ----------
    sample : the input (a lattice Sample or a Packing); bc : the boundary condition.
    stress : (d(d+1)/2,) imposed stress in Voigt order (2-D (σ11, σ22, σ12), force per length; 3-D
        (σ11, σ22, σ33, σ23, σ13, σ12), force per area).
    G : (N, m) CSR — relative normal approach ``δu = G U`` (length per length of U).
    h0 : (N,) initial gaps (length).
    F : (m,) generalized external forces (force, or force·length on ε).
    contact_i, contact_j : (N,) particle pairs; ``n_l`` points from i to j.
    contact_dir : (N,) int8 — the lattice direction k ∈ {1 … K} of each contact (K = 3 in 2-D, 6 in FCC), 0 for
        a network without direction labels.
    normal : (N, d) unit vectors n_l; length : (N,) branch lengths |r_l| (a on the lattice).
    disc_dof : (n, d) column of each particle component in U, −1 where fixed or pinned.
    n_strain : d(d+1)/2 if ε is a degree of freedom, else 0 (ε occupies the last n_strain columns).
    area : V of F = V σ and of eq. 3 (an area in 2-D, a volume in 3-D): on a lattice the paper's convention
        ``N a²/(2√3)`` (FCC ``N a³/(6√2)``), N the problem's contacts; for a packing, its box.
    direction_force_target : (K,) the mean force per direction F_k of the full lattice under the imposed stress
        (eq. 5 in 2-D), or None without direction labels.
    n_gauge : rigid motions removed by pinning.
    force_scale : the typical contact force f_s: max_k |F_k| on a lattice; for a packing, the mean force of the
        load carried uniformly, ``max(|tr σ|, max |σ_ij|) V / Σ_l |r_l|``.
    extra_load : (n, d) forces on the particles added to the boundary condition's load (``assemble(...,
        extra_load=)``), or None.
    """

    sample: object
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
    direction_force_target: np.ndarray | None
    n_gauge: int
    length: np.ndarray = None
    force_scale: float = 1.0
    extra_load: np.ndarray | None = None
    stiffness: float = math.inf

    @property
    def elastic(self) -> bool:
        """Whether the contacts are elastic (a finite stiffness level κ; docs/theory.md, "Elastic contacts")."""
        return math.isfinite(self.stiffness)

    @property
    def pressure(self) -> float:
        """The mean imposed stress P: (σ11 + σ22)/2 in 2-D, (σ11 + σ22 + σ33)/3 in 3-D."""
        d = self.dimension
        return float(np.sum(self.stress[:d])) / d

    @property
    def disorder_length(self) -> float:
        """α a, the typical gap of the stiffness level: the sample's α times its spacing on a lattice; for a
        packing (no α), twice the mean initial gap (α a for δ uniform in [0, α])."""
        alpha = getattr(self.sample, "alpha", None)
        if alpha is not None and alpha > 0 and self.length is None:
            return float(alpha) * float(self.sample.spacing)
        return 2.0 * self.gap_scale

    @property
    def contact_stiffness(self) -> float:
        """k, force per length of overlap: ``k = κ P a^(d−1) / (α a)`` (κ P / α in 2-D with a = 1); inf when
        rigid."""
        if not self.elastic:
            return math.inf
        a = self.length_scale
        return self.stiffness * self.pressure * a ** (self.dimension - 1) / self.disorder_length

    @property
    def dimension(self) -> int:
        return int(self.normal.shape[1])

    @property
    def volume(self) -> float:
        """The same as :attr:`area` (its name in 3-D)."""
        return self.area

    @property
    def n_contacts(self) -> int:
        return int(self.G.shape[0])

    @property
    def n_dof(self) -> int:
        return int(self.G.shape[1])

    @property
    def labelled(self) -> bool:
        """Whether the contacts carry lattice direction labels (a lattice, or a packing of few normals)."""
        return self.direction_force_target is not None

    @property
    def length_scale(self) -> float:
        """The network's length unit: the lattice spacing a, or a packing's mean branch length."""
        return float(self.sample.spacing) if self.length is None else float(np.mean(self.length))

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

    @functools.cached_property
    def eq3_reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(target, held): the Voigt stress eq. 3 returns on every solution of this problem, and which of its
        components that is an identity for (docs/theory.md, "Boundary conditions").

        The imposed stress, every component, unless the load is not the stress's alone: with strain unknowns the
        strain rows of ``Gᵀ f = F`` are eq. 3 times V, so the target is F_ε / V (an extra load's first moment
        included); on a pile the floor's reactions have no moment about the floor's line, so the components with
        a vertical index are ``−(1/V) Σ_p (x_p,⊥ − x_floor,⊥) F_p`` over the loaded particles; with side walls
        (``box``), or an extra load under ``pressure`` (its reaction goes to the gauge pins), none is."""
        nv = self.stress.shape[0]
        d = self.dimension
        pile = isinstance(self.bc, PileBoundary)
        if self.extra_load is None and not pile:
            return self.stress, np.ones(nv, dtype=bool)
        if self.n_strain:
            Fe = self.F[-self.n_strain:] / self.area
            target = np.array([Fe[k] if i == j else 0.5 * Fe[k] for k, (i, j) in enumerate(VOIGT[d])])
            return target, np.ones(nv, dtype=bool)
        if pile and not self.bc.walls:
            free = self.disc_dof >= 0
            load = np.zeros(self.disc_dof.shape)
            load[free] = self.F[self.disc_dof[free]]
            height = self.sample.x[:, d - 1] - float(self.sample.x[:, d - 1].min())
            row = -(height @ load) / self.area  # T_{⊥b}/V for b = 1 … d
            held = np.array([d - 1 in (i, j) for i, j in VOIGT[d]])
            target = np.array([row[j if i == d - 1 else i] if h else self.stress[k]
                               for k, ((i, j), h) in enumerate(zip(VOIGT[d], held))])
            return target, held
        return self.stress, np.zeros(nv, dtype=bool)

    @property
    def direction_counts(self) -> np.ndarray:
        """|C_k| for k = 1 … K (the labelled directions)."""
        K = 0 if self.direction_force_target is None else self.direction_force_target.shape[0]
        return np.bincount(self.contact_dir, minlength=K + 1)[1:]

    def strain_tensor(self, strain) -> np.ndarray:
        """(d, d) the symmetric tensor of a Voigt strain."""
        d = self.dimension
        eps = np.zeros((d, d))
        for k, (i, j) in enumerate(VOIGT[d]):
            eps[i, j] = eps[j, i] = strain[k]
        return eps

    def displacements(self, U) -> np.ndarray:
        """(n, d) particle displacements ``u_i = ũ_i − ε·(x_i − centre)`` from a vector U."""
        U = np.asarray(U, dtype=np.float64)
        u = np.zeros(self.disc_dof.shape)
        free = self.disc_dof >= 0
        u[free] = U[self.disc_dof[free]]
        if self.n_strain:
            eps = self.strain_tensor(U[-self.n_strain:])
            u -= (self.sample.x - self.sample.center) @ eps.T
        return u


@dataclass(frozen=True)
class _Network:
    """The contacts of a sample or packing as the assembly reads them (one path for both)."""

    i: np.ndarray
    j: np.ndarray
    normal: np.ndarray
    length: np.ndarray | None   # None on a lattice: |r| = a exactly
    h0: np.ndarray
    direction: np.ndarray       # labels 1 … K, 0 without
    directions: np.ndarray | None
    wall: np.ndarray            # the particles that are walls under bc="walls"


def _network(sample) -> _Network:
    if hasattr(sample, "bond_i"):  # a lattice Sample: its bonds, normals n_k, |r| = a
        return _Network(sample.bond_i, sample.bond_j, sample.directions[sample.bond_dir - 1], None, sample.h0,
                        sample.bond_dir, sample.directions, sample.perimeter)
    return _Network(sample.contact_i, sample.contact_j, sample.normal, sample.length, sample.h0, sample.direction,
                    sample.directions, sample.wall)


def _gauge_pins(sample, bc) -> list[tuple[int, int]]:
    d = sample.dimension
    if isinstance(bc, Periodic):
        return [(0, c) for c in range(d)]
    if isinstance(bc, PressureBoundary):
        # the rigid motions: disc A (first of the bottom row) in every component, disc B (last of that row) across
        # the row; in 3-D also a disc C of the bottom layer off that row, pinned along the vertical
        x = sample.x
        lowest = np.nonzero(np.isclose(x[:, d - 1], x[:, d - 1].min()))[0]
        row = lowest[np.isclose(x[lowest, 1], x[lowest, 1].min())] if d == 3 else lowest
        a = int(row[np.argmin(x[row, 0])])
        b = int(row[np.argmax(x[row, 0])])
        if d == 2:
            return [(a, 0), (a, 1), (b, 1)]
        off = lowest[~np.isclose(x[lowest, 1], x[a, 1])]
        c = int(off[np.argmin(x[off, 0])])
        return [(a, 0), (a, 1), (a, 2), (b, 1), (b, 2), (c, 2)]
    return []


def _check_bc(sample, bc):
    """The sample kind and the boundary condition fit; the small-cell and corner-strut warnings."""
    if isinstance(bc, Periodic) and not sample.periodic:
        raise InputError(f"bc = 'periodic' needs a periodic cell, not a {sample.kind}: use bc='walls' or bc='pressure'")
    if not isinstance(bc, Periodic) and sample.periodic:
        raise InputError(f"bc = {bc.name!r} needs a bounded sample, not a periodic cell: use bc='periodic'")
    if sample.kind == "packing":
        if isinstance(bc, PileBoundary):
            raise InputError(f"bc = {bc.name!r} needs a lattice block (its floor is the bottom row, its top loads come "
                             "from the missing lattice neighbours): use bc='walls' for a packing")
        if isinstance(bc, PressureBoundary):
            raise InputError("bc = 'pressure' needs a lattice sample (its boundary loads come from the missing lattice "
                             "neighbours): use bc='periodic' or bc='walls' for a packing")
        return
    if isinstance(bc, Periodic) and sample.dimension == 2 and min(sample.dims) < SMALL_PERIODIC_SIDE:
        warnings.warn(
            f"periodic cell {sample.dims[0]}x{sample.dims[1]} is small: below about {SMALL_PERIODIC_SIDE} discs per side "
            'wrapping lattice lines dominate the optimum (docs/theory.md, "Pitfalls"); do not use it for statistics',
            SmallCellWarning, stacklevel=3)
    if isinstance(bc, Periodic) and sample.dimension == 3 and min(sample.dims) < SMALL_FCC_SIDE:
        warnings.warn(
            f"FCC cell {sample.label} is small: below about {SMALL_FCC_SIDE} cubic cells a side wrapping lattice lines "
            'dominate the optimum (docs/theory.md, "The FCC model"); do not use it for statistics',
            SmallCellWarning, stacklevel=3)
    if isinstance(bc, RigidWalls) and sample.kind == "rectangle":
        warnings.warn(
            f"rigid walls on a rectangle ({sample.label}): lines of directions 2 and 3 cut the corners into "
            "struts of a few contacts between two walls, which can carry most of the load with huge forces "
            "and make N*/N collapse; use a hexagon for wall statistics",
            CornerStrutWarning, stacklevel=3)


def pile_fixed(sample, bc) -> np.ndarray:
    """(n,) bool: the particles a pile holds fixed, the floor (the lowest row, or layer) and under side walls
    (``bc.walls``) every perimeter particle that is not on the top surface (a particle whose missing lattice
    neighbours all lie above it)."""
    d = sample.dimension
    z = sample.x[:, d - 1]
    fixed = np.isclose(z, z.min(), rtol=0.0, atol=1e-9 * sample.spacing)
    if bc.walls:
        K = sample.directions.shape[0]
        has_plus = np.zeros((sample.n_particles, K), dtype=bool)
        has_minus = np.zeros((sample.n_particles, K), dtype=bool)
        has_plus[sample.bond_i, sample.bond_dir - 1] = True
        has_minus[sample.bond_j, sample.bond_dir - 1] = True
        up = sample.directions[:, d - 1] > 0  # a missing +n_k neighbour lies above iff n_k points up
        down = sample.directions[:, d - 1] < 0
        top = np.all(has_plus | up, axis=1) & np.all(has_minus | down, axis=1)
        fixed |= sample.perimeter & ~top
    return fixed


def _extra_loads(sample, extra_load, disc_dof, n_strain, m) -> np.ndarray:
    """(m,) the generalized load of forces (n, d) on the particles: the work ``Σ_p F_p·u_p`` with
    ``u_p = ũ_p − ε·(x_p − centre)``; loads on fixed components go to the support and do not enter."""
    n, d = disc_dof.shape
    load = np.asarray(extra_load, dtype=np.float64)
    if load.shape != (n, d) or not np.all(np.isfinite(load)):
        raise InputError(f"extra_load has shape {load.shape}{'' if np.all(np.isfinite(load)) else ' and non-finite entries'}"
                         f": give finite forces of shape ({n}, {d}), one row per particle")
    F = np.zeros(m)
    free = disc_dof >= 0
    np.add.at(F, disc_dof[free], load[free])
    if n_strain:
        F[m - n_strain:] += strain_work(load, sample.x - sample.center).sum(axis=0)
    return F


def load_vector(problem: Problem, load) -> np.ndarray:
    """(m,) the generalized load of forces ``load`` (n, d) on the particles of ``problem``, as ``assemble(...,
    extra_load=load)`` adds it to F (loads on fixed components go to the support)."""
    return _extra_loads(problem.sample, load, problem.disc_dof, problem.n_strain, problem.n_dof)


def strain_work(force, arm) -> np.ndarray:
    """(…, d(d+1)/2) the generalized load on the strain unknowns of forces ``force`` (…, d) acting at ``arm``
    (…, d) = x − centre: ``−F·ε·r`` is their work when u = ũ − ε·r, i.e. ``−(F_a r_a)`` on the diagonal and
    ``−(F_a r_b + F_b r_a)`` on each off-diagonal pair, in Voigt order."""
    force, arm = np.asarray(force, dtype=np.float64), np.asarray(arm, dtype=np.float64)
    d = force.shape[-1]
    return -np.stack([force[..., i] * arm[..., i] if i == j else force[..., i] * arm[..., j] + force[..., j] * arm[..., i]
                      for i, j in VOIGT[d]], axis=-1)


def _direction_forces(sample, stress):
    """F_k, the full lattice's mean force per direction under ``stress`` (eq. 5, its 3-D form), after the
    sustainability check of eq. 11; None for a packing (whose LP says whether it carries the load)."""
    if sample.kind == "packing":
        if sample.directions is None:
            return None
        # a packing of few normals: the force each direction would carry uniformly, from σ = Σ_k c_k n_k n_k
        from .mechanics import dyads
        D = dyads(sample.directions)
        if D.shape[0] != D.shape[1] or abs(np.linalg.det(D)) < 1e-12:
            return None
        if sample.volume is None:
            return None
        c = np.linalg.solve(D.T, stress)
        K = D.shape[0]
        count = np.maximum(np.bincount(sample.direction, minlength=K + 1)[1:], 1)
        mean_length = np.bincount(sample.direction, weights=sample.length, minlength=K + 1)[1:] / count
        return c * sample.volume / (mean_length * count)
    if sample.dimension == 3:
        return check_sustainable_fcc(stress, sample.spacing)
    return check_sustainable(stress, sample.spacing)


def _pressure_loads(sample, net, b, disc_dof, dof_free, m):
    """The free boundary's loads: each perimeter particle receives ``−Σ_missing b_k n_k`` from its missing
    outside neighbours (docs/theory.md, "Boundary conditions")."""
    n, K = sample.n_particles, net.directions.shape[0]
    Fd = np.zeros((n, sample.dimension))
    has_plus = np.zeros((n, K), dtype=bool)
    has_minus = np.zeros((n, K), dtype=bool)
    has_plus[sample.bond_i, sample.bond_dir - 1] = True
    has_minus[sample.bond_j, sample.bond_dir - 1] = True
    # missing +n_k neighbour pushes along −n_k, missing −n_k neighbour along +n_k
    Fd -= (~has_plus * b) @ net.directions
    Fd += (~has_minus * b) @ net.directions
    F = np.zeros(m)
    F[disc_dof[dof_free]] = Fd[dof_free]
    return F


def assemble(sample, bc="periodic", stress=None, stiffness=None, *, extra_load=None) -> Problem:
    """Assemble G, h0 and F for ``sample`` (a lattice Sample or a Packing) under ``bc`` and ``stress``.

    ``stiffness``: the contact stiffness level κ = k α / P of elastic contacts (docs/theory.md, "Elastic
    contacts"); None or ``math.inf``: rigid contacts, the LP pair P1/P2.

    ``stress``: Voigt order, 3 entries in 2-D, 6 in 3-D (default: isotropic, (1, 1, 0) or (1, 1, 1, 0, 0, 0)).
    On a lattice the sustainability of eq. 11 (its FCC form in 3-D) is checked first (raises
    :class:`~forcechain.errors.UnsustainableLoadError`). ``extra_load``: (n, d) forces on the particles (a
    point force, say) added to the boundary condition's load by their work on U (:func:`_extra_loads`);
    kept as ``Problem.extra_load``.
    """
    bc = boundary_from_name(bc)
    dim = sample.dimension
    if stress is None:
        stress = (1.0, 1.0, 0.0) if dim == 2 else (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)
    stress = as_stress(stress, dim)
    kappa = check_stiffness(stiffness, stress, dim)
    _check_bc(sample, bc)
    Fk = _direction_forces(sample, stress)
    if sample.kind != "packing" and np.all(sample.delta == 0):
        raise InputError("delta is zero on every disc: the problem is degenerate (all gaps closed); use alpha > 0")
    net = _network(sample)
    n = sample.n_particles
    bi, bj, bk, nrm, h0, length = net.i, net.j, net.direction, net.normal, net.h0, net.length
    if isinstance(bc, RigidWalls):
        inner = ~net.wall
        if not inner.any():
            raise InputError(f"walls need at least one inner particle; {sample.label} has none: use a larger sample")
        if not net.wall.any():
            raise InputError(f"walls need wall particles; {sample.label} has none: mark them (wall_types= or "
                             "wall_distance= when reading it)")
        keep = inner[bi] | inner[bj]
        bi, bj, bk, nrm, h0 = bi[keep], bj[keep], bk[keep], nrm[keep], h0[keep]
        length = None if length is None else length[keep]
        free = inner
    elif isinstance(bc, PileBoundary):
        free = ~pile_fixed(sample, bc)
        if not free.any():
            raise InputError(f"bc = {bc.name!r} leaves no free particle in {sample.label}: use a larger sample")
        keep = free[bi] | free[bj]  # a bond between two fixed particles is part of the support
        bi, bj, bk, nrm, h0 = bi[keep], bj[keep], bk[keep], nrm[keep], h0[keep]
        length = None if length is None else length[keep]
    else:
        free = np.ones(n, dtype=bool)
    N = bi.shape[0]
    touched = np.bincount(np.concatenate([bi, bj]), minlength=n) > 0
    lonely = free & ~touched
    if lonely.any():
        k = int(np.argmax(lonely))
        raise InputError(f"particle {k} has no candidate contact ({int(lonely.sum())} such particles): it cannot be "
                         "held; raise the cutoff, or remove the loose particles")

    # particle degrees of freedom
    dof_free = np.repeat(free[:, None], dim, axis=1)
    pins = _gauge_pins(sample, bc)
    for d, c in pins:
        dof_free[d, c] = False
    disc_dof = np.full((n, dim), -1, dtype=np.int64)
    disc_dof[dof_free] = np.arange(int(dof_free.sum()))
    m_disc = int(dof_free.sum())
    n_strain = n_voigt(dim) if bc.has_strain else 0
    m = m_disc + n_strain

    if length is None:  # on the lattice h0 is a(δ_i + δ_j)/2 and |r| = a
        a = sample.spacing
        lengths = np.full(N, a)
    else:
        lengths = length
    rows, cols, vals = [], [], []
    lidx = np.arange(N)
    for disc, sign in ((bi, 1.0), (bj, -1.0)):
        for c in range(dim):
            col = disc_dof[disc, c]
            ok = col >= 0
            rows.append(lidx[ok]); cols.append(col[ok]); vals.append(sign * nrm[ok, c])
    area = sample.lattice_volume(N) if sample.kind != "packing" else sample.volume
    if n_strain and area is None:
        raise InputError(f"bc = {bc.name!r} loads the strain by V σ, and {sample.label} has no box: give its box "
                         "(box=, or the file's box bounds)")
    F = np.zeros(m)
    if n_strain:
        coef = strain_coefficients(nrm, lengths) if length is not None else _lattice_strain_coefficients(nrm, a)
        for c in range(n_strain):
            rows.append(lidx); cols.append(np.full(N, m_disc + c)); vals.append(coef[:, c])
        F[m_disc:] = area * voigt_work(stress)
    else:
        counts = np.bincount(bk, minlength=net.directions.shape[0] + 1)[1:].astype(np.float64)
        b = (N / float(net.directions.shape[0])) * Fk / counts
        F = _pressure_loads(sample, net, b, disc_dof, dof_free, m)
    if extra_load is not None:
        extra_load = np.array(extra_load, dtype=np.float64)
        F = F + _extra_loads(sample, extra_load, disc_dof, n_strain, m)
        extra_load.setflags(write=False)
    r = np.concatenate(rows); c = np.concatenate(cols); v = np.concatenate(vals)
    G = sp.csr_matrix((v, (r, c)), shape=(N, m))
    G.sum_duplicates()
    # G keeps its exact zeros (n_y of the 0° direction, its strain coefficients): the interior point's normal
    # equations drop them from their pattern, but SuperLU's orderings of the bordered matrix of the exact
    # solve depend on them (at 112 × 112 under σ11/σ22 = 10: 2.1 s with the zeros stored, 94 s without)
    fs = float(np.max(np.abs(Fk))) if Fk is not None else _packing_force_scale(stress, area, lengths)
    for arr in (h0, F, bi, bj, bk, nrm, disc_dof, stress, lengths) + ((Fk,) if Fk is not None else ()):
        arr.setflags(write=False)
    return Problem(sample, bc, stress, G, h0, F, bi, bj, bk, nrm, disc_dof, n_strain, area, Fk, len(pins),
                   None if length is None else lengths, fs, extra_load, kappa)


def check_stiffness(stiffness, stress, dim: int) -> float:
    """κ as a float (inf for None, rigid contacts); a one-line InputError for a bad value or a load without a
    compressive mean stress, which κ = k α / P cannot measure."""
    if stiffness is None:
        return math.inf
    try:
        kappa = float(stiffness)
    except (TypeError, ValueError):
        raise InputError(f"stiffness = {stiffness!r} is not a number: give the level κ = k α / P > 0, or None for "
                         "rigid contacts") from None
    if not kappa > 0:  # also NaN
        raise InputError(f"stiffness = {stiffness!r} must be positive (κ = k α / P, "
                         "docs/theory.md, \"Elastic contacts\"): give κ > 0, or None (math.inf) for rigid contacts")
    if math.isfinite(kappa) and not float(np.sum(stress[:dim])) > 0:
        raise InputError(f"stiffness = {kappa:g} needs a compressive mean stress P > 0 (κ = k α / P), and the stress "
                         f"{tuple(float(v) for v in stress)} has P = {float(np.sum(stress[:dim])) / dim:g}: "
                         "compress the sample, or use rigid contacts")
    return kappa


def _lattice_strain_coefficients(nrm, a):
    """The lattice's strain columns ``a (n_x², n_y², 2 n_x n_y)`` (3-D: the Voigt six), as the paper writes them."""
    if nrm.shape[1] == 2:
        return a * np.column_stack([nrm[:, 0] ** 2, nrm[:, 1] ** 2, 2 * nrm[:, 0] * nrm[:, 1]])
    return strain_coefficients(nrm, np.full(nrm.shape[0], a))


def _packing_force_scale(stress, volume, lengths) -> float:
    """A packing's typical contact force: the mean force of the load carried uniformly by every contact,
    ``max(|tr σ|, max |σ_ij|) V / Σ |r_l|`` (from eq. 3's trace, Σ f |r| = V tr σ)."""
    d = 2 if stress.shape[0] == 3 else 3
    tr = float(np.sum(stress[:d]))
    level = max(abs(tr), float(np.max(np.abs(stress))))
    return level * float(volume) / float(np.sum(lengths))
