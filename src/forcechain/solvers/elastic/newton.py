"""The Newton polish of elastic contacts: the exact minimiser of the potential energy from a nearby U.

The energy ``E(U) = (k/2) Σ max(0, G U − h0)² − F·U`` is convex and piecewise quadratic; on the set A of
contacts in overlap its Hessian is ``k G_Aᵀ G_A``. Each step solves ``k G_Aᵀ G_A dU = F − Gᵀ f(U)`` by
conjugate gradients preconditioned by the factor of ``Gᵀ D G``, D = k on A and ``newton_floor · k`` on the open
contacts (which hold the rattlers and the sideways motion of chain discs, free in the energy), then backtracks
on E (Armijo). It stops when A no longer changes and the equilibrium residual is below a hundredth of the
certificate's tolerance. The forces are then ``f = k max(0, G U − h0)`` exactly, so that the contact law, the
sign of the gaps left after deflection and their complementarity hold to rounding and only ``Gᵀ f = F`` (and the
duality gap, which equals its product with U) is left to the solve (docs/theory.md, "Elastic contacts").
Everything is in the interior point's scaled units (forces by f_s, lengths by h_s).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..linalg import PardisoError, pcg

__all__ = ["NewtonResult", "newton_polish", "factorise"]


def factorise(mat, D, regularization: float) -> None:
    """Factorise ``Gᵀ D G + r·diag`` on ``mat`` (a :class:`NormalEquations`), with 1 on the diagonal of an unknown
    no contact touches (the ε12 of a network without oblique contacts, say: free, and unloaded where the load can
    be carried), which would otherwise be a zero pivot."""
    data = mat.assemble(D)
    pos = mat.diagonal_positions
    diag = data[pos] * (1.0 + regularization)
    diag[diag <= 0.0] = 1.0
    data[pos] = diag
    mat.factor_values(data)


@dataclass(frozen=True)
class NewtonResult:
    """Scaled forces and displacements, the steps taken, the last relative equilibrium residual, whether it
    converged (the set fixed, the residual below target)."""

    f: np.ndarray
    U: np.ndarray
    iterations: int
    residual: float
    converged: bool


def newton_polish(ne, scaled, k: float, U0, settings, tol: float, active=None, max_steps: int | None = None) -> NewtonResult:
    """Minimise the scaled energy from ``U0`` (``ne``: the problem's :class:`NormalEquations`; ``k``: the scaled
    stiffness k h_s / f_s; ``settings``: :class:`ElasticSettings`; ``tol``: the certificate's tolerance).

    ``active``: the set of the first step (the interior point's f/s > 1) instead of the overlaps of U0, which
    near the rigid limit are of the order of f/k and change sign under U0's own error. ``max_steps``: at most
    this many steps (default ``settings.newton_iterations``)."""
    cap = settings.newton_iterations if max_steps is None else int(max_steps)
    U = np.array(U0, dtype=np.float64)
    h0, F, scale = scaled.h0, scaled.F, scaled.primal_scale
    target = 1e-2 * tol
    reg = max(settings.ipm.regularization, 1e-16)

    def state(U):
        over = ne.G(U) - h0
        f = k * np.maximum(over, 0.0)
        energy = 0.5 * float(f @ np.maximum(over, 0.0)) - float(F @ U)
        return over > 0.0, f, energy

    A, f, E = state(U)
    if active is not None:  # the given set's step: the forces k (G U − h0) on it, whatever their sign
        A = np.asarray(active, bool)
        f = np.where(A, k * (ne.G(U) - h0), 0.0)
    last_A = None
    err = np.inf
    for it in range(cap + 1):
        r = F - ne.GT(f)
        err = float(np.max(np.abs(r) / scale))
        if err <= target and last_A is not None and np.array_equal(A, last_A):
            return NewtonResult(f, U, it, err, True)
        if it == cap:
            break
        if not A.any():
            break  # no contact in overlap: a load the set cannot carry (the interior point must decide it)
        DA = np.where(A, k, 0.0)
        for floor in (settings.newton_floor, 1e2 * settings.newton_floor, 1e4 * settings.newton_floor):
            try:  # a floppy motion's pivot lost to rounding: the floor raised (the CG below stays exact)
                factorise(ne, np.where(A, k, floor * k), reg)
                break
            except (PardisoError, np.linalg.LinAlgError, RuntimeError):
                floor = None
        if floor is None:
            break
        apply = lambda x: ne.GT(DA * ne.G(x))  # noqa: E731
        dU = ne.solve_regularised(r)
        dU, _ = pcg(apply, ne.solve_regularised, r, dU, maxiter=settings.newton_cg_iterations,
                    tol=0.1 * target, scale=scale, true_residual=True)
        slope = -float(r @ dU)  # the directional derivative of E (its gradient is −r)
        t = 1.0
        for _ in range(30):
            A_t, f_t, E_t = state(U + t * dU)
            if E_t <= E + 1e-4 * t * slope + 1e-13 * abs(E) or t < 1e-6:  # rounding of E near its minimum
                break
            t *= 0.5
        last_A = A
        U = U + t * dU
        A, f, E = A_t, f_t, E_t
    return NewtonResult(f, U, it, err, False)
