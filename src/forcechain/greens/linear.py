"""The linear response of an active network to point forces (docs/theory.md, "Response to a point force").

On the active network C of a solution (k contacts, no self-stress) an extra load ΔF changes the forces by the
unique Δf of ``G_Cᵀ Δf = ΔF``; it exists iff ΔF does no work on any mechanism of C (ΔF ⟂ ker G_C). The same
bordered matrix the exact solve factorises, ``K = [[I, G_Cᵀ W], [W G_C, 0]]``, gives it: with right-hand side
``(W ΔF, 0)`` its solution is ``(x, Δf)``, Δf the least-squares solution of ``G_Cᵀ Δf = ΔF`` and ``W x`` the
mechanism the load excites (zero when C carries it). One factorisation serves any number of loads: the
factor solves (m + k, r) blocks.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..certificate import RANK_TEST_MAX
from ..errors import CertificateError, InputError, UnsustainableLoadError
from ..problem import load_vector, strain_work
from ..solvers.exact.bordered import bordered_matrix, exact_bordered_ldl, strain_weights
from ..solvers.linalg import resolve_backend
from ..solvers.settings import ExactSettings
from .result import Response
from .pile import resolve_disc

__all__ = ["RESPONSE_TOL", "LinearResponse", "response"]

#: The certificate of a response: ``|G_Cᵀ Δf − ΔF| ≤ RESPONSE_TOL |ΔF|`` on every equation (strain rows by the
#: moment arm, docs/theory.md, "Response to a point force").
RESPONSE_TOL = 1e-10

#: Loads whose first residual exceeds this are not refined: the network cannot carry them (a mechanism leaves a
#: residual of the order of the load), and refining them would only repeat the blocked solve.
REFINE_MAX = 1e-4


class LinearResponse:
    """The linear response of one active network: one factorisation, any number of loads.

    ``LinearResponse(problem, active)`` factorises the bordered matrix of the contacts ``active`` (the
    bordered LDLᵀ of :func:`~forcechain.solvers.exact.bordered.exact_bordered_ldl` with MKL, whose inertia
    (m, k) without perturbed pivots proves that C carries no self-stress; else SuperLU, with the proof taken
    from ``self_stress_free`` or a dense rank test up to ``RANK_TEST_MAX`` contacts). Call it with discs and
    forces (:meth:`__call__`) or with a load field (:meth:`of_load`); :meth:`from_solution` takes a
    solution's network, base forces and U. Use as a context manager (or :meth:`close`) to free the factor.

    ``base_force`` (N,): the forces of the state responding, for the opening scale; ``U`` (m,): its
    displacements (the exact solve's closure starts there); ``tol``: the certificate's bound.
    """

    def __init__(self, problem, active, *, base_force=None, U=None, backend: str = "auto",
                 settings: ExactSettings | None = None, pardiso=None, self_stress_free: bool | None = None,
                 tol: float = RESPONSE_TOL, solution=None):
        self.problem = problem
        self.solution = solution
        self.tol = float(tol)
        active = np.asarray(active, dtype=bool)
        if active.shape != (problem.n_contacts,):
            raise InputError(f"active has shape {active.shape}: give one flag per contact ({problem.n_contacts},)")
        idx = np.nonzero(active)[0]
        if idx.size == 0:
            raise InputError("the active network is empty: nothing carries a load (solve the problem first)")
        m = problem.n_dof
        if idx.size > m:
            raise CertificateError(f"the active network carries a self-stress ({idx.size} contacts > {m} degrees of "
                                   "freedom): its response to a force is not unique")
        self.idx, self.m, self.k = idx, m, idx.size
        self.base_force = None if base_force is None else np.asarray(base_force, dtype=np.float64)
        settings = settings or ExactSettings()
        Gc = problem.G[idx].tocsr()
        self.Gc, self.GcT = Gc, Gc.T.tocsr()
        U0 = np.zeros(m) if U is None else np.asarray(U, dtype=np.float64)
        self._fac = None
        self.backend = resolve_backend(backend)
        if self.backend == "pardiso":
            out = exact_bordered_ldl(problem, idx, U0, keep=True, settings=settings, pardiso=pardiso)
            if out is not None:
                self._fac, self.w = out[3], out[4]
                self._solve = self._fac.solve
                self.proof = f"LDLᵀ of the bordered matrix (pardiso): inertia ({m}, {self.k}), no perturbed pivot"
        if self._fac is None:
            self.w = strain_weights(Gc, problem.n_strain)
            self._superlu(settings, self_stress_free)
        self.K = bordered_matrix((Gc @ sp.diags(self.w)).tocsr())
        # each equation of G_Cᵀ Δf = ΔF on the scale of a unit force: the strain rows by the largest moment arm
        arm = float(np.max(np.linalg.norm(problem.sample.x - problem.sample.center, axis=1)))
        self.row_scale = np.ones(m)
        if problem.n_strain:
            self.row_scale[-problem.n_strain:] = max(arm, problem.length_scale)
        self._B = None

    def _superlu(self, settings, self_stress_free):
        """SuperLU of the bordered matrix; the proof of no self-stress from the caller or a dense rank test."""
        p, idx = self.problem, self.idx
        if self_stress_free is None and self.k <= RANK_TEST_MAX:
            self_stress_free = bool(np.linalg.matrix_rank(p.G[idx].toarray()) == self.k)
            how = "a dense rank test"
        else:
            how = "the solution's certificate"
        if not self_stress_free:
            raise CertificateError(f"cannot prove that the active network ({self.k} contacts) carries no self-stress "
                                   "without MKL's bordered LDLᵀ: install mkl (pip install mkl), or pass "
                                   "self_stress_free=True from a certified solution")
        K = bordered_matrix((self.Gc @ sp.diags(self.w)).tocsr()).tocsc()
        try:
            lu = spla.splu(K, permc_spec=settings.superlu_ordering(bool(p.n_strain)))
        except RuntimeError as exc:
            raise CertificateError(f"the bordered matrix of the active network is singular ({exc}): it carries a "
                                   "self-stress") from None
        self._solve = lu.solve
        self.proof = f"LU of the bordered matrix (SuperLU); rank {self.k} from {how}"

    @classmethod
    def from_solution(cls, solution, **kw) -> "LinearResponse":
        """The response of ``solution``'s active network, its forces and U as the state responding."""
        iso = solution.certificate.isostaticity
        kw.setdefault("self_stress_free", iso.self_stress_free)
        return cls(solution.problem, solution.active, base_force=solution.force, U=solution.U, solution=solution,
                   **kw)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        if self._fac is not None:
            self._fac.free()
            self._fac = None

    # ------------------------------------------------------------------ loads

    def __call__(self, disc, force, *, scale: float = 1.0, stiffness: float | None = None,
                 strict: bool = True) -> Response:
        """The response to ``scale·force`` on ``disc``: an index, ``"top"`` (the top row's middle particle), or
        a sequence of indices (one response each, batched through the factor; ``force`` (d,) or one row each).

        ``stiffness``: contacts of stiffness k instead of rigid ones (to first order in 1/k): ΔU is then the
        minimum-norm solution of ``G_C ΔU = Δf/k``; without it ΔU = 0 (on rigid contacts the closed contacts
        stay closed, so ΔU solves G_C ΔU = 0 and is defined only up to C's mechanisms: the minimum-norm one).
        ``strict``: raise :class:`~forcechain.errors.UnsustainableLoadError` for a force C cannot carry; else
        mark it (``carried`` False, its forces NaN)."""
        p = self.problem
        single = np.ndim(disc) == 0
        discs = np.atleast_1d(np.array([resolve_disc(p, d) for d in np.atleast_1d(np.asarray(disc, dtype=object))],
                                       dtype=np.int64))
        if discs.size == 0:
            raise InputError("disc is an empty sequence: give at least one disc")
        forces = _check_forces(force, discs.size, p.dimension)
        scale = _check_scale(scale)
        forces = scale * forces
        fixed = np.all(p.disc_dof[discs] < 0, axis=1) & (p.n_strain == 0)
        if fixed.any():
            i = int(discs[np.argmax(fixed)])
            raise InputError(f"disc = {i} is held by the support under bc={p.bc.name!r} (floor, wall or gauge pin): a "
                             "force on it goes straight to the support; give a free disc")
        Fg = self._point_loads(discs, forces)
        out = self._respond(Fg, stiffness, strict, discs, forces)
        return self._result(out, discs, forces, scale, stiffness, single)

    def of_load(self, load, *, stiffness: float | None = None, strict: bool = True) -> Response:
        """The response to a load field ``load`` (n, d): forces on any number of particles at once (the sum of
        their point responses, by linearity)."""
        p = self.problem
        load = np.asarray(load, dtype=np.float64)
        Fg = load_vector(p, load)[:, None]
        if not np.any(Fg):
            raise InputError("the load field does no work on any degree of freedom: every force in it is zero or "
                             "held by the support")
        big = np.argmax(np.abs(load).max(axis=1))
        out = self._respond(Fg, stiffness, strict, np.array([big]), load[big][None])
        return self._result(out, None, load, 1.0, stiffness, True)

    def _point_loads(self, discs, forces) -> np.ndarray:
        """(m, r) the generalized loads of the point forces (their work on U, as ``assemble(extra_load=)``)."""
        p = self.problem
        r = discs.size
        Fg = np.zeros((p.n_dof, r))
        cols = p.disc_dof[discs]
        ok = cols >= 0
        jj = np.broadcast_to(np.arange(r)[:, None], cols.shape)
        Fg[cols[ok], jj[ok]] = forces[ok]
        if p.n_strain:
            Fg[-p.n_strain:] = strain_work(forces, p.sample.x[discs] - p.sample.center).T
        return Fg

    def _respond(self, Fg, stiffness, strict, discs, forces) -> dict:
        """Solve the block of loads ``Fg`` (m, r): forces on C, their certificate, the mechanisms of the rest."""
        m, k = self.m, self.k
        r = Fg.shape[1]
        unit = np.maximum(np.abs(forces).max(axis=1), np.finfo(float).tiny)
        rhs = np.zeros((m + k, r))
        rhs[:m] = self.w[:, None] * Fg
        sol = self._solve(rhs)
        res = self._residual(sol[m:], Fg, unit)
        for _ in range(3):  # iterative refinement on the bordered system's true residual, of the loads that need it
            todo = np.nonzero((res > 1e-3 * self.tol) & (res <= REFINE_MAX))[0]  # a mechanism's residual is O(1)
            if todo.size == 0:
                break
            trial = sol[:, todo] + self._solve(rhs[:, todo] - self.K @ sol[:, todo])
            tres = self._residual(trial[m:], Fg[:, todo], unit[todo])
            better = tres < res[todo]
            if not better.any():
                break
            sol[:, todo[better]], res[todo[better]] = trial[:, better], tres[better]
        carried = res <= self.tol
        if strict and not carried.all():
            j = int(np.argmin(carried))
            raise UnsustainableLoadError(self._why(int(discs[j]), forces[j], self.w * sol[:m, j], res[j]))
        df = sol[m:]
        df[:, ~carried] = np.nan
        dU = np.zeros((m, r))
        if stiffness is not None:
            kst = float(stiffness)
            if not (np.isfinite(kst) and kst > 0):
                raise InputError(f"stiffness = {stiffness!r} must be a positive contact stiffness (force per length)")
            rhs2 = np.zeros((m + k, r))
            rhs2[m:] = np.where(carried, df, 0.0) / kst
            x = self._solve(rhs2)
            x = x + self._solve(rhs2 - self.K @ x)
            dU = self.w[:, None] * x[:m]
            dU[:, ~carried] = np.nan
        return {"df": df, "dU": dU, "residual": res, "carried": carried}

    def _residual(self, df, Fg, unit) -> np.ndarray:
        err = np.abs(self.GcT @ df - Fg) / self.row_scale[:, None]
        return err.max(axis=0) / unit

    def _why(self, disc, force, mechanism, res) -> str:
        """One line: why C cannot carry ``force`` on ``disc`` (a rattler, a disc held on one line, a mechanism)."""
        p = self.problem
        on = (p.contact_i[self.idx] == disc) | (p.contact_j[self.idx] == disc)
        what = f"the active network cannot carry the force ({', '.join(f'{v:g}' for v in force)}) on disc {disc}"
        if not on.any():
            return f"{what}: disc {disc} is a rattler (no force-carrying contact touches it); give a loaded disc"
        free = p.disc_dof[disc] >= 0
        nrm = p.normal[self.idx[on]][:, free]
        span = np.linalg.matrix_rank(nrm, tol=1e-9)
        if span < int(free.sum()):
            k = p.contact_dir[self.idx[on]]
            line = f" along direction {int(k[0])}" if k[0] else ""
            return (f"{what}: disc {disc} is held on one line{line} by {int(on.sum())} contact(s) and the force "
                    f"pushes it sideways (a mechanism; residual {res:.2g}); give a force along the line or another disc")
        u = np.linalg.norm(p.displacements(mechanism), axis=1)
        moving = np.argsort(-u)[:int(np.count_nonzero(u > 1e-6 * u.max()))] if u.max() > 0 else np.zeros(0, int)
        shown = ", ".join(str(int(v)) for v in moving[:4]) + (", …" if moving.size > 4 else "")
        return (f"{what}: it works on a mechanism of the network that moves {moving.size} disc(s) ({shown}; "
                f"residual {res:.2g}); give another disc")

    def _boundary(self, df) -> tuple[np.ndarray, np.ndarray]:
        """(particles, (nb, d, r)): the change of the force each fixed particle passes to the support (its
        contacts' push; the applied loads on its fixed components are added by the caller)."""
        p = self.problem
        n, d = p.disc_dof.shape
        if self._B is None:
            ci, cj, nrm = p.contact_i[self.idx], p.contact_j[self.idx], p.normal[self.idx]
            rows = np.repeat(np.arange(self.k), 2 * d)
            cols = np.concatenate([ci[:, None] * d + np.arange(d), cj[:, None] * d + np.arange(d)], axis=1).ravel()
            vals = np.concatenate([nrm, -nrm], axis=1).ravel()
            self._B = sp.csr_matrix((vals, (rows, cols)), shape=(self.k, n * d)).T.tocsr()
        fixed = p.disc_dof < 0
        part = np.nonzero(fixed.any(axis=1))[0]
        Q = (self._B @ np.nan_to_num(df)).reshape(n, d, -1)  # Q_p = (B_Cᵀ Δf)_p, minus the contacts' push on p
        push = -Q[part] * fixed[part][:, :, None]
        return part, push

    def _result(self, out, discs, forces, scale, stiffness, single) -> Response:
        p = self.problem
        N = p.n_contacts
        r = out["df"].shape[1]
        force = np.zeros((r, N))
        force[:, self.idx] = out["df"].T
        force[~out["carried"]] = np.nan
        part, push = self._boundary(out["df"])
        push = np.moveaxis(push, -1, 0)  # (r, nb, d)
        fixed = p.disc_dof[part] < 0
        if discs is not None:  # a load applied on a fixed component goes to the support directly
            for j, (i, f) in enumerate(zip(discs, forces)):
                hit = np.nonzero(part == i)[0]
                if hit.size:
                    push[j, hit[0]] += np.where(fixed[hit[0]], f, 0.0)
        else:
            push[0] += np.where(fixed, forces[part], 0.0)
        opening, which = self._opening(out["df"])
        pick = (lambda a: a[0]) if single else (lambda a: a)  # noqa: E731
        msg = (f"linear response on the active network ({self.k} contacts; {self.proof}); certified to "
               f"{float(np.nanmax(out['residual'])):.2g} ≤ {self.tol:g}" if out["carried"].all() else
               f"linear response on the active network ({self.k} contacts; {self.proof}); "
               f"{int((~out['carried']).sum())} of {r} load(s) not carried")
        return Response(
            problem=p, solution=self.solution, disc=None if discs is None else (int(discs[0]) if single else discs),
            load=forces[0] if (single and discs is not None) else forces, scale=float(scale),
            force=pick(force), U=pick(out["dU"].T), boundary_particles=part, boundary_force=pick(push),
            residual=float(out["residual"][0]) if single else out["residual"],
            carried=bool(out["carried"][0]) if single else out["carried"],
            opening_scale=float(opening[0]) if single else opening, opening_contact=int(which[0]) if single else which,
            self_stress_free=True, message=msg, stiffness=stiffness)

    def _opening(self, df) -> tuple[np.ndarray, np.ndarray]:
        """(r,) the scale of each load at which the first contact of C opens (f + s Δf reaches 0), and that
        contact (−1 and inf when none does, NaN without base forces)."""
        r = df.shape[1]
        if self.base_force is None:
            return np.full(r, np.nan), np.full(r, -1, dtype=np.int64)
        f = self.base_force[self.idx][:, None]
        neg = df < -1e-14 * np.nanmax(np.abs(df), axis=0, initial=0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(neg, f / -df, np.inf)
        which = np.argmin(ratio, axis=0)
        s = ratio[which, np.arange(r)]
        return s, np.where(np.isfinite(s), self.idx[which], -1)


def _check_forces(force, r: int, d: int) -> np.ndarray:
    try:
        f = np.array(force, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"force {force!r} is not numeric: give {d} components, e.g. "
                         f"{'(0, -1)' if d == 2 else '(0, 0, -1)'}") from None
    if f.ndim == 1:
        f = np.broadcast_to(f, (r, f.shape[0]))
    if f.shape != (r, d):
        raise InputError(f"force has shape {np.shape(force)}: give {d} components (a {d}-D sample), or one row of "
                         f"{d} per disc")
    if not np.all(np.isfinite(f)):
        raise InputError("force has a non-finite component: give finite numbers")
    if not np.all(np.abs(f).max(axis=1) > 0):
        raise InputError("force is zero: give a nonzero force, e.g. (0, -1)")
    return np.array(f)


def _check_scale(scale) -> float:
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise InputError(f"scale {scale!r} is not a number: give a positive factor of the force") from None
    if not (np.isfinite(s) and s > 0):
        raise InputError(f"scale = {scale!r} must be positive and finite: the load applied is scale·force")
    return s


def response(solution, disc, force, *, finite: bool = False, scale: float = 1.0, stiffness: float | None = None,
             backend: str = "auto", tol: float = RESPONSE_TOL, method: str = "auto", **solve_options) -> Response:
    """The response of ``solution`` to the point force ``scale·force`` on ``disc`` (docs/theory.md, "Response
    to a point force").

    Linear (default): on the solution's active network C, the unique Δf with ``G_Cᵀ Δf = ΔF``, certified to
    ``tol`` relative to |ΔF| with C free of self-stress; exact, not only to first order, for every scale up to
    ``opening_scale`` (the first contact of C to open). ``disc``: an index, ``"top"``, or a sequence of indices
    (one factorisation for all). Raises :class:`~forcechain.errors.UnsustainableLoadError` where C cannot carry
    the force (a rattler, a disc held on one line pushed sideways, another mechanism) and
    :class:`~forcechain.errors.InputError` for a disc out of range or held by the support.

    ``finite=True``: the LP re-solved with the force added (:func:`~forcechain.greens.finite.finite_response`;
    ``method`` and ``solve_options`` go to :func:`forcechain.solve`), with the contacts that rearranged.
    ``stiffness``: see :meth:`LinearResponse.__call__`.
    """
    if not solution.success:
        raise CertificateError(f"the solution is not certified ({solution.message}): its response is not defined")
    if finite:
        from .finite import finite_response
        if np.ndim(disc) != 0:
            raise InputError("finite=True takes one disc: the re-solve is one LP per load")
        return finite_response(solution, disc, force, scale, method=method, **solve_options)
    with LinearResponse.from_solution(solution, backend=backend, tol=tol) as op:
        return op(disc, force, scale=scale, stiffness=stiffness)
