"""Profiles of a response below the point: pure functions over arrays (docs/theory.md, "Response to a point
force").

The coarse-grained stress of a change of forces Δf is eq. 3 restricted to a cell: ``Δσ(cell) = (1/A_cell)
Σ_{l: midpoint in cell} |r_l| Δf_l n_l⊗n_l``. On the triangular lattice the cells here are one row high
(√3 a/2, centred on the mid-row line between two rows of discs) and a/2 wide, so that each cell holds at most
one inclined bond: ``Δσ_yy`` of a cell is then the vertical force that bond passes downward across the mid-row
line, per unit length (``Δf |n_y| / (a/2)``), and the profile at a depth sums (times a/2) to the vertical force
transmitted across that line. Depth is counted in rows below the loaded disc (row spacing √3 a/2), offsets in
units of a from it.
"""
from __future__ import annotations

import numpy as np

__all__ = ["BIN", "stress_grid", "floor_profile", "peaks", "moments", "power_fit", "ray_offset"]

#: Horizontal width of a cell of the coarse-grained field, in units of a (one inclined bond per cell and row).
BIN = 0.5


def ray_offset(depth) -> np.ndarray:
    """The horizontal offset (units of a) of the two downward lattice directions (±60° from the horizontal)
    at ``depth`` rows below the point: ±depth/2."""
    return 0.5 * np.asarray(depth, dtype=np.float64)


def stress_grid(x, spacing: float, contact_i, contact_j, normal, df, disc: int, depths: int, half_width: float):
    """(offsets (nx,), depths (nz,), Δσ (nz, nx, 3)): the coarse-grained Voigt stress (σxx, σyy, σxy) of the
    change of forces ``df`` (N,) on the contacts (i, j, normal) of particles at ``x`` (n, 2), spacing a, in cells one row high (centred on the mid-row lines at depth z − ½, z = 1 …
    ``depths``) and :data:`BIN` wide, |offset| ≤ ``half_width``, around the loaded ``disc``; 2-D lattice.

    NaN forces (a load not carried) count as zero: the caller does not average them."""
    a = float(spacing)
    row = np.sqrt(3.0) / 2.0 * a
    mid = 0.5 * (x[contact_i] + x[contact_j])
    rel = (mid - x[disc]) / a
    z = -rel[:, 1] * a / row + 0.5  # mid-row line between rows z−1 and z is at z − ½: cell index z
    iz = np.rint(z).astype(np.int64)
    nx = int(np.ceil(half_width / BIN))
    ix = np.floor(rel[:, 0] / BIN).astype(np.int64) + nx
    ok = (np.abs(z - iz) < 0.25) & (iz >= 1) & (iz <= depths) & (ix >= 0) & (ix < 2 * nx)
    f = np.nan_to_num(np.asarray(df, dtype=np.float64))
    dyad = np.column_stack([normal[:, 0] ** 2, normal[:, 1] ** 2, normal[:, 0] * normal[:, 1]])
    contrib = (a * f)[:, None] * dyad / (BIN * a * row)
    out = np.zeros((depths, 2 * nx, 3))
    np.add.at(out, (iz[ok] - 1, ix[ok]), contrib[ok])
    offsets = (np.arange(2 * nx) - nx + 0.5) * BIN
    return offsets, np.arange(1, depths + 1), out


def floor_profile(x, spacing: float, floor, transmitted, disc: int):
    """(offsets (nf,), load (nf,)): the downward force each floor particle receives, −ΔF_y of what it passes
    to the support (``transmitted`` (n, d)), against its horizontal offset from the loaded disc (units of a),
    sorted by offset."""
    idx = np.nonzero(floor)[0]
    off = (x[idx, 0] - x[disc, 0]) / float(spacing)
    order = np.argsort(off, kind="stable")
    return off[order], -np.asarray(transmitted)[idx[order], x.shape[1] - 1]


def peaks(x, y, *, rel: float = 0.2, noise=None, z: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """(indices, half widths): the local maxima of a profile y(x) on a uniform grid that reach ``rel`` of its
    maximum (a plateau counts once, at its middle; ``scipy.signal.find_peaks``) and, given ``noise`` (the
    standard error of each point), stand ``z`` standard errors above zero; and the half width at half height
    of each (``peak_widths``, in the units of x). Empty for a profile without a positive maximum."""
    from scipy.signal import find_peaks, peak_widths
    y = np.nan_to_num(np.asarray(y, dtype=np.float64))
    if y.size < 3 or not y.max() > 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    low = [min(float(y.min()), 0.0) - 1.0]  # a maximum at an end of the profile counts
    idx, _ = find_peaks(np.concatenate([low, y, low]), height=rel * y.max())
    idx = idx - 1
    if noise is not None:
        idx = idx[y[idx] > z * np.nan_to_num(np.asarray(noise, dtype=np.float64))[idx]]
    if idx.size == 0:
        return idx, np.zeros(0)
    dx = float(x[1] - x[0]) if len(x) > 1 else 1.0
    w = peak_widths(y, idx, rel_height=0.5)[0]
    return idx, 0.5 * w * dx


def moments(x, y) -> tuple[float, float, float]:
    """(total, mean, standard deviation) of a profile y(x) of either sign: Σ y, and the first moment and the
    square root of the second central moment with the weights |y| (NaN for no weight)."""
    y = np.nan_to_num(np.asarray(y, dtype=np.float64))
    w = np.abs(y)
    tot = float(y.sum())
    if not w.sum() > 0:
        return tot, float("nan"), float("nan")
    mu = float(w @ x / w.sum())
    return tot, mu, float(np.sqrt(max(float(w @ (x - mu) ** 2) / w.sum(), 0.0)))


def power_fit(x, y) -> tuple[float, float]:
    """(exponent, prefactor) of the least-squares fit ``log y = log c + b log x`` over the positive pairs (NaN
    with fewer than three)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if ok.sum() < 3:
        return float("nan"), float("nan")
    b, c = np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)
    return float(b), float(np.exp(c))
