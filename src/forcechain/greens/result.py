"""The result of a response: frozen, the same fields for the linear and the finite response."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Response:
    """The response of a solution to a point force (docs/theory.md, "Response to a point force").

    One point (``disc`` an int) or a batch (``disc`` (r,): every per-load field gains a leading axis r).

    Attributes
    ----------
    problem : the Problem responding; solution : the state responding (None for a bare network).
    disc : the disc loaded (None for a load field); load : the force applied, ``scale·force`` (d,) (a load
        field: (n, d)); scale : the factor of the force.
    force : (N,) Δf, the change of every contact force (zero off the active network; NaN where not carried).
    U : (m,) ΔU: zero on rigid contacts (the minimum-norm solution of G_C ΔU = 0; see ``stiffness``), the
        minimum-norm solution of ``G_C ΔU = Δf/k`` with a stiffness k; finite: U after − U before.
    boundary_particles : (nb,) the particles with a fixed component (floor, walls, gauge pins).
    boundary_force : (nb, d) the change of the force each of them passes to the support (its contacts' push,
        plus any load applied on its fixed components): they sum to the load applied.
    residual : the certificate: max |G_Cᵀ Δf − ΔF| / |ΔF| (linear; strain rows by the moment arm), or the worst
        residual of the re-solved solution's certificate (finite).
    carried : whether the network carries the load (always True for a point raised on in strict mode).
    opening_scale : the largest scale for which the linear response is exact (f + s Δf ≥ 0 on C: the first
        contact of C opens there; inf when none does; NaN without base forces or for a finite response).
    opening_contact : that contact (−1 for none).
    self_stress_free : proved for the network (linear), or by the re-solved solution's certificate (finite).
    message : how it was computed. stiffness : the contact stiffness of ``U`` (None: rigid).
    finite : True for a re-solved response; after : the re-solved Solution; opened, closed : the contacts
        that left and joined the active network (finite only, else None).
    """

    problem: object
    solution: object
    disc: object
    load: np.ndarray
    scale: float
    force: np.ndarray
    U: np.ndarray
    boundary_particles: np.ndarray
    boundary_force: np.ndarray
    residual: object
    carried: object
    opening_scale: object
    opening_contact: object
    self_stress_free: bool
    message: str
    stiffness: float | None = None
    finite: bool = False
    after: object = None
    opened: np.ndarray | None = None
    closed: np.ndarray | None = None

    @property
    def batched(self) -> bool:
        return np.ndim(self.disc) == 1

    @property
    def displacement(self) -> np.ndarray:
        """(n, d) ΔU as particle displacements ((r, n, d) for a batch)."""
        if self.batched:
            return np.stack([self.problem.displacements(u) for u in self.U])
        return self.problem.displacements(self.U)

    @property
    def transmitted(self) -> np.ndarray:
        """(n, d) :attr:`boundary_force` on every particle (zero on the free ones; (r, n, d) for a batch)."""
        n, d = self.problem.disc_dof.shape
        lead = self.boundary_force.shape[:-2]
        out = np.zeros(lead + (n, d))
        out[..., self.boundary_particles, :] = self.boundary_force
        return out

    @property
    def valid(self):
        """Whether the response holds as computed: linear, the scale is at most the opening scale; finite, no
        contact rearranged."""
        if self.finite:
            return self.opened.size + self.closed.size == 0
        return np.asarray(self.scale) <= self.opening_scale

    @property
    def rearranged(self) -> int | None:
        """The number of contacts that left or joined the active network (finite only)."""
        return None if not self.finite else int(self.opened.size + self.closed.size)

    def point(self, j: int) -> "Response":
        """The j-th response of a batch, as a single one."""
        if not self.batched:
            raise IndexError("a single response has no points to pick: it is one")
        from dataclasses import replace
        pick = lambda a: None if a is None else a[j]  # noqa: E731
        return replace(self, disc=int(self.disc[j]), load=self.load[j], force=self.force[j], U=self.U[j],
                       boundary_force=self.boundary_force[j], residual=float(self.residual[j]),
                       carried=bool(self.carried[j]), opening_scale=float(self.opening_scale[j]),
                       opening_contact=int(pick(self.opening_contact)))
