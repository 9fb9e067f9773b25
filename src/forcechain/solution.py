"""The result of a solve: frozen, the same fields whatever the method."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .certificate import Certificate, stress_from_forces
from .errors import CertificateError
from .mechanics import strain_coefficients, strain_from_lambdas

#: An contact is active when its force exceeds ACTIVE_RTOL · f_scale (f_scale = max_k |F_k|, eq. 5).
ACTIVE_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class Solution:
    """Equilibrium of one :class:`~forcechain.problem.Problem`.

    Attributes
    ----------
    problem : the Problem solved.
    force : (N,) contact forces f_l ≥ 0 (force units, those of σ·a).
    U : (m,) generalized displacements (length; ε dimensionless).
    active : (N,) bool, ``f_l > ACTIVE_RTOL · f_scale`` (never decided by gap).
    method : the solver's name; status : "optimal" or "failed"; message : human text.
    certificate : the residuals and the isostaticity report (docs/theory.md, "The certificate").
    solve_seconds : wall time; iterations : solver iterations (steps for viscous).
    solver_version : e.g. "highspy 1.16.0".
    trajectory : optional record (dict of arrays) of an iterative method.
    exact : True when the forces come from an exact solve (on the active set, or the least-norm point of the
        optimal face), False when they are a method's own iterate certified as it is (within ``tol`` of the
        exact answer, not at rounding), or not certified.
    forces_unique : True, False, or None (not decided; ``uniqueness`` says why).
    n_self_stresses : |C| − rank G_C on the active set C (the dimension of the forces' freedom on it), None
        when not counted.
    strain_unique : whether ``strain`` is the same at every optimum (None: not decided).
    strain_range : (3, 2) [min, max] of each component of ``strain`` over the optimal face (equal bounds where
        unique), None when not computed.
    uniqueness : how the four were decided, or why not (docs/theory.md, "When the answer is not unique").
    strain_pending : (n_v,) bool, the components whose range the front door computes by re-solves
        (:mod:`forcechain.solvers.sensitivity`) after a method returns; None once it has (or where nothing is).
    """

    problem: object
    force: np.ndarray
    U: np.ndarray
    active: np.ndarray
    method: str
    status: str
    message: str
    certificate: Certificate
    solve_seconds: float
    iterations: int
    solver_version: str
    trajectory: dict | None = field(default=None)
    exact: bool = False
    forces_unique: bool | None = None
    n_self_stresses: int | None = None
    strain_unique: bool | None = None
    strain_range: np.ndarray | None = None
    uniqueness: str = "not decided"
    strain_pending: np.ndarray | None = None

    @property
    def success(self) -> bool:
        return self.status == "optimal" and self.certificate.ok

    def raise_for_status(self) -> "Solution":
        """Raise :class:`CertificateError` unless the solution is certified; return self."""
        if not self.success:
            raise CertificateError(f"{self.method} solution of {self.problem.sample.label} is not certified: {self.message}")
        return self

    @property
    def gap(self) -> np.ndarray:
        """(N,) gaps ``h = h0 − G U`` (length). Not unique for open contacts."""
        return self.problem.h0 - self.problem.G @ self.U

    @property
    def delta_u(self) -> np.ndarray:
        return self.problem.G @ self.U

    @property
    def displacement(self) -> np.ndarray:
        """(n, d) particle displacements (length)."""
        return self.problem.displacements(self.U)

    @property
    def lambdas(self) -> np.ndarray | None:
        """(λ_1 … λ_K): the mean of δu_l/a over the contacts of each lattice direction C_k (K = 3 in 2-D, 6 in
        FCC); None for a network without direction labels."""
        p = self.problem
        if p.direction_force_target is None:
            return None
        K = p.direction_force_target.shape[0]
        du = self.delta_u / p.sample.spacing
        k = p.contact_dir - 1
        return np.bincount(k, weights=du, minlength=K) / np.bincount(k, minlength=K)

    @property
    def strain(self) -> np.ndarray:
        """The strain in Voigt order (2-D (ε11, ε22, ε12), 3-D (ε11, ε22, ε33, ε23, ε13, ε12)): the cell or
        container strain where it is a degree of freedom, else eq. 7 (its FCC form in 3-D: λ_k = n_k·ε·n_k over
        the six directions)."""
        p = self.problem
        if p.n_strain:
            return np.array(self.U[-p.n_strain:])
        lam = self.lambdas
        if p.dimension == 2:
            return strain_from_lambdas(lam)
        dirs = p.sample.directions  # λ_k = n_k·ε·n_k: the off-diagonal terms counted twice
        return np.linalg.solve(strain_coefficients(dirs, np.ones(dirs.shape[0])), lam)

    @property
    def stress(self) -> np.ndarray:
        """(σ11, σ22, σ12) recomputed from the forces by eq. 3."""
        return stress_from_forces(self.problem, self.force)

    @property
    def direction_force(self) -> np.ndarray | None:
        """(F_1 … F_K) = (K/N) Σ_{l∈C_k} f_l, so that eq. 4 holds exactly (the mean force per direction when
        |C_k| = N/K); None without direction labels."""
        p = self.problem
        if p.direction_force_target is None:
            return None
        K = p.direction_force_target.shape[0]
        return float(K) / p.n_contacts * np.bincount(p.contact_dir - 1, weights=self.force, minlength=K)

    @property
    def work(self) -> float:
        """Σ f_l h0_l = F·U at the optimum (force·length)."""
        return float(self.problem.h0 @ self.force)

    @property
    def n_active(self) -> int:
        return int(self.active.sum())

    @property
    def active_fraction(self) -> float:
        return self.n_active / self.problem.n_contacts

    @property
    def active_fraction_by_direction(self) -> np.ndarray | None:
        p = self.problem
        if p.direction_force_target is None:
            return None
        K = p.direction_force_target.shape[0]
        k = p.contact_dir - 1
        return np.bincount(k, weights=self.active.astype(float), minlength=K) / np.bincount(k, minlength=K)

    @property
    def coordination(self) -> float:
        """z = 2 N*/n*: twice the force-carrying contacts over the particles that carry force."""
        p = self.problem
        on = np.bincount(np.concatenate([p.contact_i[self.active], p.contact_j[self.active]]),
                         minlength=p.disc_dof.shape[0])
        carrying = int(np.count_nonzero(on))
        return 2.0 * self.n_active / carrying if carrying else 0.0

    @property
    def mean_overlap(self) -> float:
        """The mean of f_l / k over the force-carrying contacts in units of α a (docs/theory.md, "Elastic
        contacts"); 0 for rigid contacts."""
        from .elastic import mean_overlap
        return mean_overlap(self.problem, self.force, self.active)

    def summary(self) -> dict:
        """JSON-ready summary (the keys of ``forcechain solve --json``)."""
        p = self.problem
        s = p.sample
        listed = lambda v: None if v is None else v.tolist()  # noqa: E731
        return {
            "sample": s.kind, "dims": list(s.dims), "bc": p.bc.name, "dimension": p.dimension,
            "alpha": getattr(s, "alpha", None), "seed": getattr(s, "seed", None),
            "seed_spawn_key": list(getattr(s, "spawn_key", ())),
            "n_discs": s.n_discs, "n_contacts": p.n_contacts, "n_active": self.n_active,
            "active_fraction": self.active_fraction,
            "active_fraction_by_direction": listed(self.active_fraction_by_direction),
            "coordination": self.coordination,
            "stiffness": p.stiffness if getattr(p, "elastic", False) else None, "mean_overlap": self.mean_overlap,
            "strain": self.strain.tolist(), "stress": self.stress.tolist(),
            "imposed_stress": p.stress.tolist(),
            "lambda": listed(self.lambdas), "direction_force": listed(self.direction_force),
            "work": self.work, "area": p.area,
            "certificate": self.certificate.as_dict(),
            "method": self.method, "status": self.status, "message": self.message,
            "success": self.success, "solve_seconds": self.solve_seconds,
            "iterations": self.iterations, "solver_version": self.solver_version,
            "exact": bool(self.exact), "forces_unique": self.forces_unique, "n_self_stresses": self.n_self_stresses,
            "strain_unique": self.strain_unique,
            "strain_range": None if self.strain_range is None else np.asarray(self.strain_range).tolist(),
            "uniqueness": self.uniqueness,
        }


def strain_names(dimension: int) -> tuple:
    """The names of the strain's components in Voigt order (those of ``Solution.strain``)."""
    return ("ε11", "ε22", "ε12") if dimension == 2 else ("ε11", "ε22", "ε33", "ε23", "ε13", "ε12")


def strain_gradient(problem) -> np.ndarray | None:
    """(m, n_v): column j is the gradient of ``Solution.strain[j]`` with respect to U (the strain is linear in
    U; n_v = d(d+1)/2 components in Voigt order): a unit vector on ε_j where the strain is a degree of freedom,
    else eq. 7's combination of the rows of G (``λ_k`` is the mean of ``δu_l / a`` over C_k). None for a
    network without direction labels and no strain degree of freedom (it has no strain of eq. 7)."""
    m, ns = problem.n_dof, problem.n_strain
    if ns:
        out = np.zeros((m, ns))
        out[m - ns:] = np.eye(ns)
        return out
    wts = _eq7_weights(problem)
    return None if wts is None else np.asarray(problem.G.T @ wts)


def strain_gradient_by_disc(problem) -> np.ndarray | None:
    """(n_v, n, d): the gradient of eq. 7's strain on every particle's d displacement components, the pinned
    ones included (zero where the strain is a degree of freedom: its gradient lies on ε alone); None where
    :func:`strain_gradient` is."""
    n, d = problem.disc_dof.shape
    nv = d * (d + 1) // 2
    out = np.zeros((nv, n, d))
    if problem.n_strain:
        return out
    wts = _eq7_weights(problem)
    if wts is None:
        return None
    nrm = problem.normal
    for j in range(nv):
        for c in range(d):
            out[j, :, c] = (np.bincount(problem.contact_i, weights=wts[:, j] * nrm[:, c], minlength=n)
                            - np.bincount(problem.contact_j, weights=wts[:, j] * nrm[:, c], minlength=n))
    return out


def _eq7_weights(problem) -> np.ndarray | None:
    """(N, n_v): ``strain_j = Σ_l weights[l, j] δu_l`` under eq. 7 (2-D: :func:`~forcechain.mechanics.
    strain_from_lambdas`; 3-D: λ_k = n_k·ε·n_k solved for ε, as :attr:`Solution.strain`); None without
    direction labels."""
    if problem.direction_force_target is None:
        return None
    K = problem.direction_force_target.shape[0]
    k = problem.contact_dir.astype(np.int64) - 1
    per = 1.0 / (problem.sample.spacing * np.bincount(k, minlength=K))
    if problem.dimension == 2:
        M = np.column_stack([strain_from_lambdas(e) for e in np.eye(3)])  # strain = M λ
    else:
        dirs = problem.sample.directions
        M = np.linalg.inv(strain_coefficients(dirs, np.ones(dirs.shape[0])))
    return (M[:, k] * per[k]).T
