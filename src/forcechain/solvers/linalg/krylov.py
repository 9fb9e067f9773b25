"""The two Krylov iterations of the package: preconditioned conjugate gradients and CGLS.

Both take their operators as callables (``apply(x)``, ``precondition(r)``), so that the matrices
involved (``Gᵀ D G``, ``G_C W G_Cᵀ``) are never formed, and measure a residual entry by entry
relative to a scale (a number or an array), ``max |r| / scale``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["pcg", "cgls"]


def _err(r, scale) -> float:
    return float(np.max(np.abs(r) / scale, initial=0.0))


def pcg(apply, precondition, b, x, *, maxiter: int, tol: float, scale=1.0, true_residual: bool = False):
    """Preconditioned conjugate gradients for ``A x = b`` (A SPD, applied by ``apply``) from ``x``.

    The iteration stops once the residual, ``max |r| / scale``, is at most ``tol``, after ``maxiter``
    steps, or on a breakdown (a direction of non-positive curvature). Two ways of reading the residual:

    * ``true_residual=False``: the recurrence ``r ← r − α A p`` (no extra product); returns the last iterate.
    * ``true_residual=True``: ``b − A x`` recomputed after each step (one more product), the best iterate
      kept, and the iteration stopped when that residual grows tenfold (a preconditioner too poor for the
      rounding of A): for the ill-conditioned systems of the exact solve, whose recurrence residual drifts
      from the true one.

    Returns ``(x, residual)``.
    """
    r = b - apply(x)
    err = _err(r, scale)
    best_x, best = x, err
    if err <= tol:
        return x, err
    z = precondition(r)
    p = z
    rz = float(r @ z)
    for _ in range(maxiter):
        if rz <= 0.0:
            break
        q = apply(p)
        pq = float(p @ q)
        if not pq > 0.0:
            break
        alpha = rz / pq
        x = x + alpha * p
        r = r - alpha * q
        if true_residual:
            err = _err(b - apply(x), scale)
            if err < best:
                best_x, best = x, err
            elif err > 10 * best:
                break
            if best <= tol:
                break
        else:
            err = _err(r, scale)
            if err <= tol:
                break
        z = precondition(r)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return (best_x, best) if true_residual else (x, err)


def cgls(A, AT, precondition, b, x, scale, maxiter: int = 100):
    """Preconditioned CGLS for a consistent ``A x = b``: minimises ``‖b − A x‖`` over x.

    ``A``/``AT`` apply A and Aᵀ, ``precondition`` applies ``(AᵀA)⁻¹`` approximately (the Cholesky of the
    Gram matrix). Unlike iterative refinement of the normal equations, the residual r = b − A x
    is tracked directly, so the attainable accuracy is that of A, not of AᵀA (cond² would stall
    refinement for the ill-conditioned active networks of large samples). The true residual decides;
    the iteration stops below 1e-15, when it diverges (tenfold), or after five steps without a 1 % gain
    (an inconsistent system's least squares). Returns (x, max|r|/scale), keeping the best iterate.
    """
    r = b - A(x)
    best_x, best = x, _err(r, scale)
    sv = AT(r)
    z = precondition(sv)
    pdir = z
    gamma = float(sv @ z)
    stale = 0
    for _ in range(maxiter):
        if best < 1e-15 or gamma <= 0.0:
            break
        q = A(pdir)
        qq = float(q @ q)
        if qq <= 0.0:
            break
        alpha = gamma / qq
        x = x + alpha * pdir
        r = r - alpha * q
        err = _err(b - A(x), scale)
        if err < 0.99 * best:
            best_x, best, stale = x, err, 0
        else:
            if err < best:
                best_x, best = x, err
            stale += 1
            if err > 10 * best or stale >= 5:
                break
        sv = AT(r)
        z = precondition(sv)
        gamma_new = float(sv @ z)
        pdir = z + (gamma_new / gamma) * pdir
        gamma = gamma_new
    return best_x, best
