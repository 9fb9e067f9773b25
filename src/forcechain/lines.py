"""Straight lattice lines: which bonds of a triangular-lattice sample lie on one line (NumPy and SciPy only).

A leaf module: it knows bonds as index arrays, nothing of samples, problems or
solutions, so the analyses (the closed rows that cap λ_k in a periodic cell,
:func:`forcechain.analysis.biaxial.wrapping_line_bounds`) and the solvers (the
complete lines of an active set) find lines the same way.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .errors import InputError


def bond_lines(n_discs: int, bond_i, bond_j, bond_dir, breaks=None) -> np.ndarray:
    """Per bond, the label of its straight lattice line.

    A *line* is a maximal chain of bonds of one direction k joined at discs not
    in ``breaks``: two bonds of direction k are on one line when a chain of
    bonds of direction k links them, each consecutive pair meeting at a disc
    that is not a break disc. Each bond touching a break disc ends its line at
    that disc (the bond of direction k on the far side of that disc is on
    another line, or on the same one only if the chain closes around through
    non-break discs). Bonds of different directions are never on one line.

    Without breaks, in a periodic cell every line is a closed cycle that wraps
    around the cell; in a sample with a boundary a line ends at the discs that
    have no further bond of its direction.

    Parameters
    ----------
    n_discs : number of discs n; bond ends index 0 … n − 1.
    bond_i, bond_j : (N,) int — the two discs of each bond (``j = i + a n_k``).
    bond_dir : (N,) int — direction k ∈ {1 … K} of each bond (K = 3 on the triangular lattice, 6 in FCC).
    breaks : None or (n,) bool — discs at which lines are cut (e.g. fixed discs).

    Returns
    -------
    (N,) int64 labels ``0 … L − 1``, L the number of lines, numbered in the
    order of each line's first bond. Vectorised: one sparse connected-components
    pass over (disc, direction) nodes.
    """
    n = int(n_discs)
    bi = np.asarray(bond_i, dtype=np.int64).ravel()
    bj = np.asarray(bond_j, dtype=np.int64).ravel()
    bk = np.asarray(bond_dir, dtype=np.int64).ravel()
    if not (bi.shape == bj.shape == bk.shape):
        raise InputError(f"bond_i, bond_j and bond_dir must have one entry per bond (got {bi.size}, {bj.size}, {bk.size})")
    if bi.size == 0:
        return np.zeros(0, dtype=np.int64)
    if n < 1 or min(bi.min(), bj.min()) < 0 or max(bi.max(), bj.max()) >= n:
        raise InputError(f"bond ends must be disc indices 0 … {n - 1} (n_discs = {n})")
    if np.any(bk < 1):
        raise InputError("bond_dir must hold directions 1 … K (1, 2, 3 on the triangular lattice, 1 … 6 in FCC)")
    K = max(int(bk.max()), 3)
    if breaks is None:
        cut = np.zeros(n, dtype=bool)
    else:
        cut = np.asarray(breaks, dtype=bool).ravel()
        if cut.shape != (n,):
            raise InputError(f"breaks must be a boolean mask of the {n} discs (got shape {np.shape(breaks)})")
    m = bi.size
    # node of a bond end: (disc, direction) at a disc that joins lines, the bond end itself at a break disc
    k = bk - 1
    a = np.where(cut[bi], K * n + 2 * np.arange(m), K * bi + k)
    b = np.where(cut[bj], K * n + 2 * np.arange(m) + 1, K * bj + k)
    size = K * n + 2 * m
    graph = sp.coo_matrix((np.ones(m), (a, b)), shape=(size, size))
    _, comp = connected_components(graph, directed=False)
    lab = comp[a]
    _, first, inv = np.unique(lab, return_index=True, return_inverse=True)
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(first.size)
    return rank[inv.ravel()]


__all__ = ["bond_lines"]
