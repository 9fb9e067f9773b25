"""Stress, strain and direction forces of the triangular lattice (paper eqs. 4, 5, 7, 11).

Conventions (docs/theory.md, "Signs and units"): lattice spacing ``a``; compression and shrinking
are positive; stresses are given as ``(σ11, σ22, σ12)`` in units of force per
length (2-D), strains as ``(ε11, ε22, ε12)`` (dimensionless).
"""
from __future__ import annotations

import warnings

import numpy as np

from .errors import InputError, MarginalLoadWarning, UnsustainableLoadError

SQRT3 = float(np.sqrt(3.0))
SQRT2 = float(np.sqrt(2.0))

#: Unit vectors of the three bond directions, rows n1, n2, n3.
DIRECTIONS = np.array([[1.0, 0.0], [0.5, SQRT3 / 2], [-0.5, SQRT3 / 2]])
#: Unit vectors of the six FCC bond directions (1,1,0), (1,−1,0), (1,0,1), (1,0,−1), (0,1,1), (0,1,−1) over √2.
FCC_DIRECTIONS = np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]]) / SQRT2
DIRECTIONS.setflags(write=False)
FCC_DIRECTIONS.setflags(write=False)

#: Voigt order of symmetric tensors: 2-D (11, 22, 12), 3-D (11, 22, 33, 23, 13, 12).
VOIGT = {2: ((0, 0), (1, 1), (0, 1)), 3: ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))}


def n_voigt(dimension: int) -> int:
    """d(d+1)/2: the number of independent components of a symmetric tensor in d dimensions."""
    return dimension * (dimension + 1) // 2


def dyads(normals) -> np.ndarray:
    """(N, d(d+1)/2) the Voigt components of n_l ⊗ n_l (no doubling): eq. 3's ``n_i n_j`` per contact."""
    n = np.asarray(normals, dtype=np.float64)
    return np.column_stack([n[:, i] * n[:, j] for i, j in VOIGT[n.shape[1]]])


def strain_coefficients(normals, lengths) -> np.ndarray:
    """(N, d(d+1)/2) the strain columns of G: ``|r_l| n_l·ε·n_l`` on the Voigt ε, the off-diagonals doubled
    (2-D: ``|r| (n_x², n_y², 2 n_x n_y)``)."""
    n = np.asarray(normals, dtype=np.float64)
    r = np.asarray(lengths, dtype=np.float64)
    return np.column_stack([r * (n[:, i] ** 2) if i == j else r * (2 * n[:, i] * n[:, j]) for i, j in VOIGT[n.shape[1]]])


def voigt_work(stress) -> np.ndarray:
    """The Voigt stress with its off-diagonals doubled: the load per volume on the strain dofs (work conjugacy
    V σ:ε = V Σ σ_ij ε_ij)."""
    s = np.asarray(stress, dtype=np.float64)
    d = {3: 2, 6: 3}[s.shape[0]]
    return np.array([s[k] if i == j else 2 * s[k] for k, (i, j) in enumerate(VOIGT[d])])

#: Relative tolerance under which a direction force F_k counts as zero (edge of eq. 11).
MARGINAL_RTOL = 1e-9


def as_stress(stress, dimension: int = 2) -> np.ndarray:
    """Validate and return a stress as float64: ``(σ11, σ22, σ12)`` in 2-D, ``(σ11, σ22, σ33, σ23, σ13, σ12)``
    in 3-D (Voigt order)."""
    want, names, example = ((3, "σ11, σ22, σ12", "(1, 1, 0)") if dimension == 2 else
                            (6, "σ11, σ22, σ33, σ23, σ13, σ12", "(1, 1, 1, 0, 0, 0)"))
    try:
        s = np.asarray(stress, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            f"stress {stress!r} is not numeric: give {want} numbers {names}, e.g. {example}"
        ) from None
    if s.shape != (want,):
        raise InputError(
            f"stress {stress!r} has shape {s.shape}, not {'three' if want == 3 else 'six'} numbers: give {names}, "
            f"e.g. {example}"
        )
    if not np.all(np.isfinite(s)):
        raise InputError(f"stress {tuple(s)} has a non-finite entry: give {want} finite numbers")
    return s


def direction_forces_from_stress(stress, a: float = 1.0) -> np.ndarray:
    """Eq. 5: mean contact forces ``(F1, F2, F3)`` carried by each direction under ``stress``.

    F1 = (a√3/2)(σ11 − σ22/3),  F2,3 = a(σ22/√3 ± σ12).  Units: force.
    """
    s11, s22, s12 = as_stress(stress)
    return np.array(
        [a * SQRT3 / 2 * (s11 - s22 / 3), a * (s22 / SQRT3 + s12), a * (s22 / SQRT3 - s12)]
    )


def stress_from_direction_forces(F, a: float = 1.0) -> np.ndarray:
    """Eq. 4 (with σ22's coefficient corrected to √3/(2a), docs/theory.md, "Signs and units"): inverse of eq. 5."""
    F1, F2, F3 = np.asarray(F, dtype=np.float64)
    return np.array(
        [(2 * F1 + 0.5 * (F2 + F3)) / (a * SQRT3), SQRT3 * (F2 + F3) / (2 * a), (F2 - F3) / (2 * a)]
    )


def strain_from_lambdas(lam) -> np.ndarray:
    """Eq. 7: ``(ε11, ε22, ε12)`` from the mean relative approaches ``(λ1, λ2, λ3)``."""
    l1, l2, l3 = np.asarray(lam, dtype=np.float64)
    return np.array([l1, (-l1 + 2 * l2 + 2 * l3) / 3, (l2 - l3) / SQRT3])


def lambdas_from_strain(strain) -> np.ndarray:
    """λ_k = n_k·ε·n_k, the inverse of eq. 7."""
    e11, e22, e12 = np.asarray(strain, dtype=np.float64)
    n = DIRECTIONS
    return n[:, 0] ** 2 * e11 + n[:, 1] ** 2 * e22 + 2 * n[:, 0] * n[:, 1] * e12


def check_sustainable(stress, a: float = 1.0) -> np.ndarray:
    """Check eq. 11 and return ``(F1, F2, F3)``.

    Raises :class:`UnsustainableLoadError` naming the violated inequality when a
    direction force is negative, and warns :class:`MarginalLoadWarning` when one
    is zero (the load is on the edge of the cone: the optimum degenerates to
    straight force lines).
    """
    s = as_stress(stress)
    F = direction_forces_from_stress(s, a)
    scale = float(np.max(np.abs(F)))
    s11, s22, s12 = s
    st = f"({s11:g}, {s22:g}, {s12:g})"
    if scale == 0.0:
        raise UnsustainableLoadError(f"stress {st} is zero: give a nonzero compressive stress, e.g. (1, 1, 0)")
    tol = MARGINAL_RTOL * scale
    if F[1] < -tol and F[2] < -tol or s22 < -tol / a:
        raise UnsustainableLoadError(
            f"stress {st} cannot be carried: σ22 = {s22:g} < 0 (eq. 11 needs 0 ≤ σ22 ≤ 3·σ11); "
            "compression is positive"
        )
    if F[0] < -tol:
        raise UnsustainableLoadError(
            f"stress {st} cannot be carried: σ22 = {s22:g} > 3·σ11 = {3 * s11:g} (eq. 11 needs 0 ≤ σ22 ≤ 3·σ11)"
        )
    if F[1] < -tol or F[2] < -tol:
        raise UnsustainableLoadError(
            f"stress {st} cannot be carried: |σ12| = {abs(s12):g} > σ22/√3 = {s22 / SQRT3:g} "
            "(eq. 11 needs |σ12| ≤ σ22/√3)"
        )
    if np.any(np.abs(F) <= tol):
        k = int(np.argmin(np.abs(F))) + 1
        warnings.warn(
            f"stress {st} is on the edge of the sustainable cone (F{k} = 0, eq. 11): "
            "force is carried by straight lattice lines and statistics depend on the boundary",
            MarginalLoadWarning,
            stacklevel=2,
        )
    return F


def fcc_direction_coefficients(stress) -> np.ndarray:
    """The unique ``c_k`` with ``σ = Σ_k c_k n_k ⊗ n_k`` over the six FCC directions (their dyads are a basis
    of symmetric 3 × 3 tensors); stress in Voigt order (11, 22, 33, 23, 13, 12)."""
    s = as_stress(stress, 3)
    return np.linalg.solve(dyads(FCC_DIRECTIONS).T, s)


def check_sustainable_fcc(stress, a: float = 1.0) -> np.ndarray:
    """The 3-D eq. 11: an FCC packing carries σ iff every ``c_k ≥ 0`` in ``σ = Σ_k c_k n_k ⊗ n_k``; returns the
    mean contact force of each direction in the full lattice, ``F_k = c_k a²/√2`` (docs/theory.md, "The FCC
    model"). Raises :class:`UnsustainableLoadError` naming the first violated direction; warns
    :class:`MarginalLoadWarning` when a ``c_k`` is zero."""
    s = as_stress(stress, 3)
    c = fcc_direction_coefficients(s)
    scale = float(np.max(np.abs(c)))
    st = "(" + ", ".join(f"{v:g}" for v in s) + ")"
    if scale == 0.0:
        raise UnsustainableLoadError(f"stress {st} is zero: give a nonzero compressive stress, e.g. (1, 1, 1, 0, 0, 0)")
    tol = MARGINAL_RTOL * scale
    bad = np.nonzero(c < -tol)[0]
    if bad.size:
        k = int(bad[0])
        nk = "(" + ", ".join(f"{int(v):d}" for v in np.round(FCC_DIRECTIONS[k] * SQRT2)) + ")/√2"
        raise UnsustainableLoadError(
            f"stress {st} cannot be carried: c_{k + 1} = {c[k]:.4g} < 0 along direction {k + 1}, n = {nk} (an FCC "
            "packing carries σ = Σ c_k n_k n_k with every c_k ≥ 0); compression is positive")
    if np.any(np.abs(c) <= tol):
        k = int(np.argmin(np.abs(c))) + 1
        warnings.warn(f"stress {st} is on the edge of the sustainable cone (c_{k} = 0): force is carried by "
                      "lattice planes and statistics depend on the boundary", MarginalLoadWarning, stacklevel=2)
    return c * a * a / SQRT2
