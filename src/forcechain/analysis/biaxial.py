"""The biaxial test of section 7: loads, strain limits, the envelope φ(ε11, ε22) = 0 and its asymptotes.

Loads: ``σ12 = 0``, ``σ11 + σ22 = T`` fixed (T = 2 here, so the force unit of
fig. 7, ``a(σ11 + σ22)/2``, is a), ``r = σ11/σ22``:
``σ11 = T r/(1 + r)``, ``σ22 = T/(1 + r)``. Sustainable iff r > 1/3 (eq. 11).

Envelope. For each load the solution maximises ``σ11 ε11 + σ22 ε22`` over
the admissible strains, so the line ``σ̂·ε = h`` through the measured point
(σ̂ the unit load direction) is a supporting line of the admissible set. Its
boundary φ = 0 is the envelope of these lines. Writing σ̂ = (cos θ, sin θ), the
support function h(θ) = σ̂·ε(θ) has ``h'(θ) = t̂·ε(θ)`` (t̂ = (−sin θ, cos θ)), so
each measured point gives h at its θ (and h' = its position along the
line); a cubic spline of h through the measured values (and the known
values at the two marginal directions) gives the envelope
``ε(θ) = h(θ) σ̂ + h'(θ) t̂`` tangent to every measured line
(:func:`envelope_curve`). The discrete, assumption-free version is the
polygon of successive tangent intersections (:func:`tangent_polygon`).

Asymptotes (r → ∞ and r → 1/3): ``ε11 = α/2`` and ``ε22 = 2α/3 − ε11/3``.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from .. import published
from ..lines import bond_lines

def biaxial_stress(r: float, total: float = 2.0) -> tuple[float, float, float]:
    """(σ11, σ22, 0) with σ11/σ22 = r and σ11 + σ22 = total."""
    r = float(r)
    if not (np.isfinite(r) and r > published.SUSTAINABLE_RATIO_MIN):
        raise InputError(f"load ratio r = {r!r} cannot be carried: eq. 11 needs r = σ11/σ22 > 1/3")
    return (total * r / (1.0 + r), total / (1.0 + r), 0.0)


def asymptotes(alpha: float = 1.0) -> dict:
    """The two asymptotes of φ = 0 in the (ε11, ε22) plane, as dicts of their equations.

    ``r → ∞``: every C_1 contact closes, ``ε11 = α/2``;
    ``r → 1/3``: every C_2, C_3 contact closes, ``ε22 = 2α/3 − ε11/3``.
    """
    return {"r_inf": {"eps11": published.ASYMPTOTE_EPS11_OVER_ALPHA * alpha},
            "r_third": {"intercept": published.ASYMPTOTE_EPS22_INTERCEPT * alpha,
                        "slope": published.ASYMPTOTE_EPS22_SLOPE}}


def _theta(s11, s22):
    return np.arctan2(np.asarray(s22, dtype=np.float64), np.asarray(s11, dtype=np.float64))


def support(s11, s22, e11, e22):
    """θ, h = σ̂·ε and h' = t̂·ε of each point, sorted by θ."""
    th = _theta(s11, s22)
    c, s = np.cos(th), np.sin(th)
    e11 = np.asarray(e11, dtype=np.float64)
    e22 = np.asarray(e22, dtype=np.float64)
    h = c * e11 + s * e22
    hp = -s * e11 + c * e22
    o = np.argsort(th)
    return th[o], h[o], hp[o]


def envelope_curve(s11, s22, e11, e22, n: int = 200, *, asymptote_alpha: float | None = None):
    """Smooth envelope φ = 0 of the supporting lines σ̂·ε = h (one per measured load).

    The support function h(θ) is interpolated by a cubic spline through the
    measured h values only — the envelope of a family of lines depends on the
    lines, not on where along them the points sit — and the curve is
    ``ε(θ) = h σ̂ + h' t̂``. Each measured point's line is tangent to the curve;
    the distance from a point to its tangency point is a consistency check
    (zero for exact data). With ``asymptote_alpha`` (α in the units of ε; 1
    for ε/α) the two marginal directions are added as known support values:
    θ = 0 (r → ∞), h = α/2 and θ = atan 3 (r → 1/3), h = 2α/√10 (the
    asymptotes ε11 = α/2 and ε22 = 2α/3 − ε11/3). The curve is drawn between the
    extreme measured directions.

    Returns (ε11, ε22) arrays of ``n`` points.
    """
    from scipy.interpolate import CubicSpline
    th, h, _ = support(s11, s22, e11, e22)
    if th.size < 2:
        raise InputError("the envelope needs at least two load directions")
    if np.any(np.diff(th) <= 0):
        raise InputError("two points share one load direction: average them first")
    tt, hh = th, h
    if asymptote_alpha is not None:
        a = float(asymptote_alpha)
        t3 = float(np.arctan(3.0))
        inner = (th > 1e-9) & (th < t3 - 1e-9)
        tt = np.concatenate([[0.0], th[inner], [t3]])
        hh = np.concatenate([[a / 2.0], h[inner], [2.0 * a / np.sqrt(10.0)]])
    spl = CubicSpline(tt, hh) if tt.size >= 3 else None
    t = np.linspace(th[0], th[-1], n)
    if spl is None:
        H = np.interp(t, tt, hh)
        Hp = np.gradient(H, t)
    else:
        H, Hp = spl(t), spl(t, 1)
    c, s = np.cos(t), np.sin(t)
    return H * c - Hp * s, H * s + Hp * c


def tangent_polygon(s11, s22, e11, e22):
    """Intersections of the tangent lines of successive load directions (the discrete envelope).

    Returns (ε11, ε22) of the vertices, starting and ending at the extreme measured points.
    """
    th, h, hp = support(s11, s22, e11, e22)
    c, s = np.cos(th), np.sin(th)
    pts = [(h[0] * c[0] - hp[0] * s[0], h[0] * s[0] + hp[0] * c[0])]
    for k in range(th.size - 1):
        M = np.array([[c[k], s[k]], [c[k + 1], s[k + 1]]])
        pts.append(tuple(np.linalg.solve(M, [h[k], h[k + 1]])))
    pts.append((h[-1] * c[-1] - hp[-1] * s[-1], h[-1] * s[-1] + hp[-1] * c[-1]))
    p = np.array(pts)
    return p[:, 0], p[:, 1]


def tangent_segment(s11, s22, e11, e22, half_length: float):
    """End points of the tangent line at (e11, e22), orthogonal to (σ11, σ22), of total length 2·half_length."""
    th = float(_theta(s11, s22))
    t = np.array([-np.sin(th), np.cos(th)])
    p = np.array([e11, e22], dtype=np.float64)
    return np.vstack([p - half_length * t, p + half_length * t])


def convexity_violations(s11, s22, e11, e22, rtol: float = 1e-9) -> int:
    """Number of measured points that lie strictly outside another point's supporting half-plane.

    The optimality of each strain for its own load means σ̂_k·ε_j ≤ σ̂_k·ε_k for
    every j (all points of one sample are admissible for every load). For
    averaged or extrapolated points this holds only within errors; the count
    is a consistency check.
    """
    th = _theta(s11, s22)
    c, s = np.cos(th), np.sin(th)
    E = np.column_stack([e11, e22]).astype(np.float64)
    W = c[:, None] * E[:, 0][None, :] + s[:, None] * E[:, 1][None, :]  # W[k, j] = σ̂_k·ε_j
    own = np.diag(W)
    scale = np.max(np.abs(E)) or 1.0
    return int(np.sum(W > own[:, None] + rtol * scale))


def wrapping_line_bounds(n_discs: int, bond_i, bond_j, bond_dir, h0, spacing: float = 1.0) -> np.ndarray:
    """Upper bounds on λ1, λ2, λ3 set by the closed lattice lines of a periodic cell.

    In a periodic cell the bonds of one direction k form closed lines (cycles
    of the map i → j along n_k, found by :func:`forcechain.lines.bond_lines`).
    Around a closed line the fluctuations cancel, so
    ``Σ_line δu_l = (line length) · a λ_k`` and ``h ≥ 0`` gives
    ``λ_k ≤ mean over the line of h0_l / a`` for every line: the weakest
    line caps λ_k. When a load drives λ_k onto this cap, that straight line is
    closed from end to end and the strain is set by one row of the sample, not
    by the bulk (docs/theory.md, "Pitfalls"): a finite-size artefact of periodic
    cells (and of rigid walls, by the same argument) that fades only like the
    fluctuation of a line mean, ~α/√L.

    Returns (3,) the caps (min over lines of the mean gap per a), NaN for a
    direction whose bonds do not form closed lines (a sample with a boundary).
    """
    bi = np.asarray(bond_i, dtype=np.int64)
    bj = np.asarray(bond_j, dtype=np.int64)
    bk = np.asarray(bond_dir, dtype=np.int64)
    h = np.asarray(h0, dtype=np.float64) / spacing
    line = bond_lines(n_discs, bi, bj, bk)
    caps = np.full(3, np.nan)
    for k in (1, 2, 3):
        m = bk == k
        if m.sum() != n_discs:
            continue
        nxt = np.full(n_discs, -1, dtype=np.int64)
        nxt[bi[m]] = bj[m]
        if np.any(nxt < 0) or np.unique(nxt).size != n_discs:  # not one bond in and one out at every disc
            continue
        lab = line[m]
        count = np.bincount(lab)
        used = count > 0
        caps[k - 1] = float(np.min(np.bincount(lab, weights=h[m])[used] / count[used]))
    return caps
