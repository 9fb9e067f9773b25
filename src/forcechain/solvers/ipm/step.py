"""One Newton step of the interior point: Mehrotra's predictor–corrector with Gondzio's centrality correctors.

With the proximal term ρ/2 |f − f_k|² each direction solves

    (Gᵀ D G) dU = r_p − Gᵀ((r_c − f r_d)/(s + ρ f)),   D = diag(f/(s + ρ f)),
    df = (r_c − f r_d)/(s + ρ f) + D G dU,   ds = r_d − G dU + ρ df,

with r_p = F − Gᵀ f (primal), r_d = h0 − G U − s (dual) and r_c the complementarity target.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..linalg import PardisoError
from .state import Iterate

__all__ = ["max_step", "factorise", "newton_step", "Step"]


def max_step(x, dx) -> float:
    """The largest α with x + α dx ≥ 0, for x > 0 (an interior iterate): 1 / max(−dx/x), inf if dx ≥ 0.

    One division and one reduction, no masks: 10 ms against 87 ms for ``min(−x[dx<0] / dx[dx<0])`` at
    3 × 10⁶ contacts, where each iteration takes it 4–8 times. A zero entry of x (not an interior point)
    falls back to the masked form."""
    with np.errstate(divide="ignore", invalid="ignore"):
        low = float(np.min(dx / x))
    if low != low:  # nan: 0/0 somewhere
        neg = dx < 0
        return float(np.min(-x[neg] / dx[neg])) if neg.any() else np.inf
    return np.inf if low >= 0.0 else -1.0 / low


def factorise(mat, D, regularization: float, it: int) -> str | None:
    """Factorise ``Gᵀ D G + r·diag`` on ``mat``; a pivot lost to rounding is retried with r raised 100× and
    10⁴×. Returns None, or the message of the last failure when none succeeded."""
    msg = None
    for boost in (1.0, 1e2, 1e4):
        try:
            mat.assemble_factor(D, max(regularization, 1e-16) * boost)
            return None
        except (PardisoError, np.linalg.LinAlgError, RuntimeError) as exc:
            msg = f"normal equations could not be factorised at iteration {it} ({exc})"
    return msg


@dataclass(frozen=True)
class Step:
    """The step taken: the new iterate and the primal and dual step lengths."""

    iterate: Iterate
    primal: float
    dual: float


def newton_step(point: Iterate, mat, ne, scaled, *, D, s_prox, r_p, r_d, settings, atol: float) -> Step:
    """Predictor, corrector and up to ``settings.correctors`` Gondzio correctors on the factorised ``mat``.

    ``ne`` applies G and Gᵀ exactly (``mat`` may be a reduced or single-precision matrix whose solves the
    conjugate gradients refine to ``atol``); ``D``, ``s_prox``, ``r_p``, ``r_d``: the weights and residuals of
    this iteration."""
    f, U, s = point.f, point.U, point.s
    N = f.size
    prox = settings.proximal
    p_scale = scaled.primal_scale
    cg = settings.reduced_cg_iterations
    mu = float(f @ s) / N

    def direction(r_c, refine, residuals=True):
        rp, rd = (r_p, r_d) if residuals else (0.0, 0.0)
        w = (r_c - f * rd) / s_prox
        rhs = rp - ne.GT(w)
        dU = mat.solve(D, rhs, refine, atol, p_scale, cg)
        GdU = ne.G(dU)
        df = w + D * GdU
        ds = rd - GdU + prox * df
        return df, dU, ds

    df_a, dU_a, ds_a = direction(-f * s, 0)
    ap = min(1.0, max_step(f, df_a))
    ad = min(1.0, max_step(s, ds_a))
    mu_aff = float((f + ap * df_a) @ (s + ad * ds_a)) / N
    sigma = (mu_aff / mu) ** 3
    df, dU, ds = direction(sigma * mu - f * s - df_a * ds_a, 3)
    ap = min(1.0, max_step(f, df))
    ad = min(1.0, max_step(s, ds))
    # Gondzio's centrality correctors: aim at a longer step by pulling the complementarity
    # products of the trial point back into [β_lo σμ, β_hi σμ]; keep a corrector only if it pays
    for _ in range(settings.correctors):
        tp, td = min(1.0, 1.5 * ap + 0.1), min(1.0, 1.5 * ad + 0.1)
        v = (f + tp * df) * (s + td * ds)
        target = np.clip(v, 0.1 * sigma * mu, 10.0 * sigma * mu)
        r_c = np.maximum(target - v, -10.0 * sigma * mu)
        cf, cU, cs = direction(r_c, 0, residuals=False)
        nf, nU, ns_ = df + cf, dU + cU, ds + cs
        nap, nad = min(1.0, max_step(f, nf)), min(1.0, max_step(s, ns_))
        if min(nap, nad) < 1.01 * min(ap, ad) + 0.01:
            break
        df, dU, ds, ap, ad = nf, nU, ns_, nap, nad
    eta = settings.step_factor
    ap = min(1.0, eta * ap)
    ad = min(1.0, eta * ad)
    return Step(Iterate(f + ap * df, U + ad * dU, s + ad * ds), ap, ad)
