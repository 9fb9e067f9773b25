"""The geometry of a response: which disc is loaded, the floor, depths and offsets from the point."""
from __future__ import annotations

import numpy as np

from ..boundary import PileBoundary
from ..errors import InputError
from ..problem import pile_fixed

__all__ = ["top_disc", "resolve_disc", "floor_mask", "depth_and_offset"]


def top_disc(problem) -> int:
    """The middle particle of the top row of free particles (layer in 3-D): of the particles with a free
    component at the greatest height, the one nearest their mean horizontal position (the lower index of two
    equally near). Under walls the sample's own top row is a wall, so this is the top row of inner discs."""
    s = problem.sample
    d = s.dimension
    free = np.nonzero((problem.disc_dof >= 0).any(axis=1))[0]
    if free.size == 0:
        raise InputError(f"bc = {problem.bc.name!r} leaves no free particle in {s.label}: no disc can be loaded")
    z = s.x[free, d - 1]
    top = free[np.isclose(z, z.max(), rtol=0.0, atol=1e-9 * s.spacing)]
    h = s.x[top, :d - 1]
    dist = np.linalg.norm(h - h.mean(axis=0), axis=1)
    return int(top[np.argmin(np.round(dist / s.spacing, 9))])


def resolve_disc(problem, disc) -> int:
    """``disc`` as an index of ``problem``'s particles: an integer in range, or ``"top"``."""
    n = problem.disc_dof.shape[0]
    if isinstance(disc, str):
        if disc != "top":
            raise InputError(f"disc = {disc!r} is not an index or 'top': give an integer 0 … {n - 1}, or 'top'")
        return top_disc(problem)
    if isinstance(disc, (bool, np.bool_)) or not isinstance(disc, (int, np.integer)):
        raise InputError(f"disc = {disc!r} is not an index: give an integer 0 … {n - 1}, or 'top'")
    if not 0 <= int(disc) < n:
        raise InputError(f"disc = {int(disc)} is out of range: {problem.sample.label} has {n} discs (0 … {n - 1})")
    return int(disc)


def floor_mask(problem) -> np.ndarray:
    """(n,) bool: the floor of a pile or box (its bottom row; the lowest particles for any other BC)."""
    s = problem.sample
    if isinstance(problem.bc, PileBoundary):
        return pile_fixed(s, PileBoundary(walls=False))
    z = s.x[:, s.dimension - 1]
    return np.isclose(z, z.min(), rtol=0.0, atol=1e-9 * s.spacing)


def depth_and_offset(sample, disc: int) -> tuple[np.ndarray, np.ndarray]:
    """(n,) depth below the loaded particle (positive downward) and (n,) horizontal offset from it (2-D: x;
    3-D: the distance in the horizontal plane), in units of the spacing a."""
    d = sample.dimension
    rel = (sample.x - sample.x[disc]) / sample.spacing
    depth = -rel[:, d - 1]
    off = rel[:, 0] if d == 2 else np.linalg.norm(rel[:, :d - 1], axis=1)
    return depth, off
