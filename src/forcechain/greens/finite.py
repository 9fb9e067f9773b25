"""The finite response: the LP re-solved with the point force added (docs/theory.md, "Response to a point force").

The linear response is exact as long as no contact of the active network opens (up to its opening scale);
beyond, the network rearranges and only a new solve says how. :func:`finite_response` assembles the same
sample, boundary condition and stress with the extra point load (``assemble(..., extra_load=)``), solves and
certifies it, and reports the change of every force and the contacts that left or joined the network.
"""
from __future__ import annotations

import warnings

import numpy as np

from ..errors import CertificateError, CornerStrutWarning, InputError, SmallCellWarning
from ..problem import assemble
from ..solvers import solve
from .linear import _check_forces, _check_scale
from .pile import resolve_disc
from .result import Response

__all__ = ["with_point_load", "finite_response"]


def with_point_load(problem, disc: int, force):
    """The Problem of ``problem``'s sample, BC and stress with ``force`` (d,) added on ``disc`` (to any extra
    load it already has)."""
    n, d = problem.disc_dof.shape
    load = np.zeros((n, d)) if problem.extra_load is None else np.array(problem.extra_load)
    load[disc] += np.asarray(force, dtype=np.float64)
    with warnings.catch_warnings():  # the problem responding has given them already
        warnings.simplefilter("ignore", CornerStrutWarning)
        warnings.simplefilter("ignore", SmallCellWarning)
        return assemble(problem.sample, problem.bc, problem.stress, extra_load=load)


def finite_response(solution, disc, force, scale: float = 1.0, *, method: str = "auto", **options) -> Response:
    """The response of ``solution`` to ``scale·force`` on ``disc`` by a new solve (any size of force).

    ``force`` is Δf = f after − f before (N,), ``U`` the change of U (the rigid network's U is defined up to
    its mechanisms, which each solve fixes its own way), ``boundary_force`` the change of the force each fixed
    particle passes to the support, ``opened``/``closed`` the contacts that left/joined the active network.
    ``method`` and ``options`` go to :func:`forcechain.solve`; a re-solve that is not certified raises
    :class:`~forcechain.errors.CertificateError`.
    """
    p = solution.problem
    i = resolve_disc(p, disc)
    f = _check_forces(force, 1, p.dimension)[0]
    s = _check_scale(scale)
    load = s * f
    if np.all(p.disc_dof[i] < 0) and not p.n_strain:
        raise InputError(f"disc = {i} is held by the support under bc={p.bc.name!r} (floor, wall or gauge pin): a "
                         "force on it goes straight to the support; give a free disc")
    p2 = with_point_load(p, i, load)
    after = solve(p2, method=method, **options)
    if not after.success:
        raise CertificateError(f"the re-solve with the force added is not certified: {after.message}")
    df = after.force - solution.force
    opened = np.nonzero(solution.active & ~after.active)[0]
    closed = np.nonzero(~solution.active & after.active)[0]
    n, d = p.disc_dof.shape
    fixed = p.disc_dof < 0
    part = np.nonzero(fixed.any(axis=1))[0]
    push = np.zeros((n, d))  # the contacts' push on each particle: −(Bᵀ Δf)
    for sign, ends in ((-1.0, p.contact_i), (1.0, p.contact_j)):
        for c in range(d):
            push[:, c] += sign * np.bincount(ends, weights=df * p.normal[:, c], minlength=n)
    push[i] += load  # a load on a fixed component goes to the support directly
    boundary = np.where(fixed[part], push[part], 0.0)
    msg = (f"finite response: the LP re-solved with the force added ({after.method}; {after.n_active} active "
           f"contacts, {opened.size} opened, {closed.size} closed); certified")
    return Response(problem=p, solution=solution, disc=i, load=load, scale=s, force=df, U=after.U - solution.U,
                    boundary_particles=part, boundary_force=boundary, residual=float(after.certificate.worst),
                    carried=True, opening_scale=float("nan"), opening_contact=-1,
                    self_stress_free=bool(after.certificate.isostaticity.self_stress_free), message=msg,
                    finite=True, after=after, opened=opened, closed=closed)
