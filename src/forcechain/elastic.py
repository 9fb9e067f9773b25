"""Elastic contacts: the contact law, the QP pair and its certificate (docs/theory.md, "Elastic contacts").

A contact of stiffness k carries ``f_l = k max(0, δu_l − h0_l)``. The equilibrium is the pair

    Q1:  maximise  F·U − (k/2) Σ max(0, G U − h0)²               (potential energy, negated)
    Q2:  minimise  h0·f + (1/2k) f·f   subject to  Gᵀ f = F,  f ≥ 0

whose optimality conditions are: the contact law (stationarity of Q2's Lagrangian, ``s = h0 − G U + f/k``),
``Gᵀ f = F``, ``f ≥ 0``, ``s ≥ 0`` (the gap left after deflection) and ``f·s = 0``; at the optimum the two
values agree. κ = k α / P is the stiffness level of :func:`forcechain.problem.assemble` (``stiffness=``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .certificate import Certificate, isostaticity, stress_from_forces

__all__ = ["ElasticCertificate", "certify_elastic", "contact_law", "residual_gap", "primal_value", "dual_value",
           "mean_overlap"]


@dataclass(frozen=True)
class ElasticCertificate(Certificate):
    """The certificate of docs/theory.md, "Elastic contacts": the rigid one's residuals, with ``most_negative_gap``
    and ``complementarity`` measured on the gap left after deflection ``s = h0 − G U + f/k``, ``duality_gap``
    between Q1 and Q2, and ``stationarity``: ``max |f − k max(0, G U − h0)| / (f_s + k h_s)`` (the contact law, in forces where
    the contacts are soft and in lengths where they are stiff)."""

    stationarity: float = 0.0

    @property
    def worst(self) -> float:
        return max(super().worst, self.stationarity)


def contact_law(problem, U) -> np.ndarray:
    """(N,) ``k max(0, G U − h0)``: the forces of the contact law for displacements U."""
    return problem.contact_stiffness * np.maximum(problem.G @ np.asarray(U, dtype=np.float64) - problem.h0, 0.0)


def residual_gap(problem, force, U) -> np.ndarray:
    """(N,) ``s = h0 − G U + f/k``: the gap left after the deflection f/k (zero on a contact in force)."""
    return problem.h0 - problem.G @ np.asarray(U, dtype=np.float64) + np.asarray(force) / problem.contact_stiffness


def primal_value(problem, force) -> float:
    """Q2's objective ``h0·f + f·f/(2k)``."""
    f = np.asarray(force, dtype=np.float64)
    return float(problem.h0 @ f + 0.5 * (f @ f) / problem.contact_stiffness)


def dual_value(problem, U) -> float:
    """Q1's objective ``F·U − (k/2) Σ max(0, G U − h0)²``."""
    U = np.asarray(U, dtype=np.float64)
    over = np.maximum(problem.G @ U - problem.h0, 0.0)
    return float(problem.F @ U - 0.5 * problem.contact_stiffness * (over @ over))


def mean_overlap(problem, force, active) -> float:
    """The mean of ``f_l / k`` over the force-carrying contacts, in units of α a (0 for rigid contacts or none)."""
    active = np.asarray(active, bool)
    if not problem.elastic or not active.any():
        return 0.0
    return float(np.mean(np.asarray(force)[active])) / problem.contact_stiffness / problem.disorder_length


def certify_elastic(problem, force, U, active, tol: float = 1e-8) -> ElasticCertificate:
    """The certificate of (force, U) for an elastic ``problem``; every residual relative, ``ok`` when each is at
    most ``tol``."""
    f = np.asarray(force, dtype=np.float64)
    U = np.asarray(U, dtype=np.float64)
    fs, hs = problem.force_scale, problem.gap_scale
    s = residual_gap(problem, f, U)
    pv, dv = primal_value(problem, f), dual_value(problem, U)
    dual_gap = abs(pv - dv) / max(abs(pv), fs * hs * 1e-300, np.finfo(float).tiny)
    eq = float(np.max(np.abs(problem.G.T @ f - problem.F) / problem.equilibrium_scale, initial=0.0))
    comp = float(np.max(np.abs(f * s), initial=0.0)) / (fs * hs)
    neg_gap = max(0.0, -float(s.min(initial=0.0))) / hs
    neg_f = max(0.0, -float(f.min(initial=0.0))) / fs
    # the contact law on its natural scale f_s + k h_s: forces where k h_s ≪ f_s (soft), lengths where ≫ (stiff)
    stat = float(np.max(np.abs(f - contact_law(problem, U)), initial=0.0)) / (fs + problem.contact_stiffness * hs)
    sig = stress_from_forces(problem, f)
    s_err = float(np.max(np.abs(sig - problem.stress))) / float(np.max(np.abs(problem.stress)))
    vals = (dual_gap, eq, comp, neg_gap, neg_f, s_err)
    ok = bool(all(np.isfinite(v) and v <= tol for v in vals + (stat,)))
    return ElasticCertificate(*map(float, vals), tol, ok, isostaticity(problem, np.asarray(active, bool)),
                              stationarity=float(stat))
