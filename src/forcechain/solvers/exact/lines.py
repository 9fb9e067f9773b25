"""Complete lattice lines of an active set, and the choice of the three rows J they constrain.

Shared by the exact routes (:mod:`.bordered`, :mod:`.gram`): with strain columns, the disc part G_d of
G_C carries the self-stresses of the stresses the network holds (a rank deficit of 3), so three contacts
J (one per direction) are set apart; a complete lattice line of a direction must hold that direction's J.
"""
from __future__ import annotations

import numpy as np

from ...lines import bond_lines

__all__ = ["complete_lines", "pick_rows"]


def n_directions(problem) -> int:
    """K, the number of labelled lattice directions of the problem (0 for a network without labels)."""
    return 0 if problem.direction_force_target is None else int(problem.direction_force_target.shape[0])


def complete_lines(problem, idx) -> list[list[np.ndarray]]:
    """Lattice lines all of whose contacts are in C: per direction k = 1 … K, a list of arrays of positions in
    ``idx`` (K lists; none for a network without direction labels).

    A line is a maximal chain of contacts of one direction joined at movable
    discs: a cycle around a periodic cell, or a segment from a fixed disc (a
    wall's, a gauge pin's) to another. When all its contacts are in C, equal
    forces along it balance every disc on it, so it is a self-stress of the
    disc columns G_d alone, carried by the strain columns only. Its support is
    that line: a choice of J (:func:`pick_rows`) off the line leaves it among
    the rows eliminated first, and the factor of G_d without J is singular.
    Two complete lines of one direction (of n1, n2 contacts; forces 1/n1 and
    −1/n2) are a self-stress of G_C itself.
    """
    idx = np.asarray(idx, dtype=np.int64)
    K = n_directions(problem)
    out: list[list[np.ndarray]] = [[] for _ in range(K)]
    if idx.size == 0 or K == 0:
        return out
    n = problem.sample.n_discs
    movable = np.any(problem.disc_dof >= 0, axis=1)
    ci, cj = problem.contact_i, problem.contact_j
    # the lines of the whole contact network, cut at the fixed discs; a line is complete when C holds all of it
    label = bond_lines(n, ci, cj, problem.contact_dir, breaks=~movable)
    in_c = np.zeros(problem.n_contacts, dtype=bool)
    in_c[idx] = True
    complete = np.ones(int(label.max()) + 1, dtype=bool)
    complete[label[~in_c]] = False
    lab = label[idx]
    pos = np.nonzero(complete[lab])[0]
    if pos.size:
        # lines in the order of their least node (disc, direction) among C's contacts, positions ascending
        i, j, d = ci[idx], cj[idx], problem.contact_dir[idx].astype(np.int64) - 1
        own = max(K, 3) * n + np.arange(idx.size)
        node = np.minimum(np.where(movable[i], max(K, 3) * i + d, own), np.where(movable[j], max(K, 3) * j + d, own))
        first = np.full(complete.size, np.iinfo(np.int64).max)
        np.minimum.at(first, lab, node)
        pos = pos[np.argsort(first[lab[pos]], kind="stable")]
        for line in np.split(pos, np.nonzero(np.diff(lab[pos]))[0] + 1):
            out[int(d[line[0]])].append(line)
    return out


def pick_rows(problem, idx, attempt: int, lines=None) -> np.ndarray:
    """n_strain active contacts J (three in 2-D, one per lattice direction; six in FCC) that leave G_d's other rows
    independent.

    In a direction with a complete lattice line (:func:`complete_lines`) J takes
    a contact of that line (its middle at attempt 0, one at random later):
    otherwise the line's self-stress is left among the rows eliminated first.
    Measured: every optimum checked under σ11/σ22 = 10 held one whole row of
    direction 1 (HiGHS's, periodic cells of 24–112 discs a side; the interior
    point's sets at 316 × 316); with J off it, the bordered LDLᵀ lost a pivot
    in all three attempts (at 316 × 316, k = 113 582: 17.1 s for the three, then
    SuperLU 10.7 s), with J on it one clean factorisation (5.9–7.2 s, METIS keys
    included). Elsewhere one contact far from the others (attempt 0) or at
    random (later attempts). ``lines``: :func:`complete_lines` of ``idx`` if at hand.
    """
    if not problem.n_strain:
        return np.zeros(0, dtype=np.int64)
    K = n_directions(problem)
    if K != problem.n_strain:  # no lattice labels (or not one per strain component): by the strain columns
        return _independent_strain_rows(problem, idx, attempt)
    kd = problem.contact_dir[idx]
    lines = complete_lines(problem, idx) if lines is None else lines
    rng = np.random.default_rng(attempt)
    J = []
    for d in range(1, K + 1):
        if lines[d - 1]:
            cand = lines[d - 1][0]  # ascending: complete_lines keeps each line's positions in order
            J.append(int(cand[cand.size // 2]) if attempt == 0 else int(rng.choice(cand)))
            continue
        cand = np.nonzero(kd == d)[0]
        if cand.size == 0:
            cand = np.setdiff1d(np.arange(idx.size), J)
        if attempt == 0:
            J.append(int(cand[(cand.size * (2 * d - 1)) // (2 * K)]))
        else:
            J.append(int(rng.choice(np.setdiff1d(cand, J))))
    return np.array(sorted(set(J)), dtype=np.int64)


def _independent_strain_rows(problem, idx, attempt: int) -> np.ndarray:
    """J for a network without lattice labels: the n_strain rows of C whose strain coefficients are the most
    independent (column-pivoted QR of the strain block, so that the Schur complement on J is well conditioned);
    at a later attempt, the same among a random half of the rows."""
    import scipy.linalg as sla
    ns = problem.n_strain
    S = problem.G[idx][:, problem.n_dof - ns:].toarray()
    pool = np.arange(idx.size)
    if attempt:
        rng = np.random.default_rng(attempt)
        pool = np.sort(rng.choice(pool, size=max(ns, pool.size // 2), replace=False))
    _, _, piv = sla.qr(S[pool].T, mode="economic", pivoting=True)
    return np.sort(pool[piv[:ns]]).astype(np.int64)
