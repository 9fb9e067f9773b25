"""Isotropic strain λ/α, packing fraction Φ* and its coefficient k (section 6 of the paper).

Under σ = P·1 the strain is ε ≈ λ·1; per sample we take
``λ = (ε11 + ε22)/2`` (half the trace, the conjugate of P in the work
``A P (ε11 + ε22)``), so ``λ/α`` is exactly α-independent (docs/theory.md,
"Geometry and disorder").

Packing fraction, derived for a periodic cell (no boundary ambiguity)
-------------------------------------------------------------------
The cell is spanned by two lattice vectors; the homogeneous part of the
displacement is ``u = −ε·x`` (shrinking positive), so every cell vector is
mapped by ``I − ε`` and the deformed cell area is exactly

    A = A0 · det(I − ε) = A0 [(1 − ε11)(1 − ε22) − ε12²],   A0 = n a² √3/2.

The discs keep their areas ``π a²(1 − δ_i)²/4``, hence

    Φ = Σ_i π a²(1 − δ_i)²/4 / A = Φ0 · mean((1 − δ)²) / det(I − ε),   Φ0 = π/(2√3).

To first order in α, with ⟨δ⟩ = α/2 and ε = λ·1:
``Φ/Φ0 = 1 − 2⟨δ⟩ + ε11 + ε22 = 1 − α(1 − 2λ/α)``, i.e. ``k = 1 − 2λ/α``.
The second-order term happens to nearly cancel for uniform δ
(α²(1/3 − 2λ/α + 3(λ/α)²) ≈ 0 at λ/α ≈ 0.344), so k computed from the exact
Φ at α = 0.01 differs from its α → 0 limit by ~1e-4 only; :func:`packing_k`
computes it from the exact areas, independently of λ's linearisation.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..mechanics import SQRT3

#: Packing fraction of the monodisperse triangular lattice, π/(2√3).
PHI0 = float(np.pi / (2 * SQRT3))


def isotropic_strain_ratio(strain, alpha) -> np.ndarray:
    """λ/α with λ = (ε11 + ε22)/2, per row of ``strain`` ((M, 3) or (3,)); ``alpha`` scalar or (M,)."""
    e = np.atleast_2d(np.asarray(strain, dtype=np.float64))
    a = np.asarray(alpha, dtype=np.float64)
    if np.any(a <= 0):
        raise InputError("alpha must be positive to form λ/α")
    return 0.5 * (e[:, 0] + e[:, 1]) / a


def cell_area(reference_area: float, strain) -> float:
    """Exact area ``A0·det(I − ε) = A0[(1 − ε11)(1 − ε22) − ε12²]`` of a cell after the strain (shrinking positive)."""
    e11, e22, e12 = np.asarray(strain, dtype=np.float64)
    return float(reference_area * ((1.0 - e11) * (1.0 - e22) - e12 ** 2))


def packing_fraction(diameters, reference_area: float, strain) -> float:
    """Φ = Σ π d_i²/4 / (A0 det(I − ε)) for a periodic cell (d: actual disc diameters, length)."""
    d = np.asarray(diameters, dtype=np.float64)
    if reference_area <= 0:
        raise InputError(f"reference_area = {reference_area!r} must be positive")
    return float(np.sum(np.pi * d ** 2 / 4.0) / cell_area(reference_area, strain))


def packing_k(phi, alpha) -> np.ndarray:
    """k of ``Φ* = Φ0 (1 − kα)``: ``k = (1 − Φ/Φ0)/α`` (elementwise)."""
    a = np.asarray(alpha, dtype=np.float64)
    if np.any(a <= 0):
        raise InputError("alpha must be positive to form k")
    return (1.0 - np.asarray(phi, dtype=np.float64) / PHI0) / a


def k_from_lambda(lambda_over_alpha, err=None):
    """First-order restatement ``k = 1 − 2λ/α`` (and its error 2σ when ``err`` is given)."""
    k = 1.0 - 2.0 * np.asarray(lambda_over_alpha, dtype=np.float64)
    if err is None:
        return k
    return k, 2.0 * np.asarray(err, dtype=np.float64)
