"""Straight lattice lines (forcechain.lines.bond_lines) and the closed-row caps built on them."""
from __future__ import annotations

import numpy as np
import pytest

import forcechain as fc
from forcechain.analysis.biaxial import wrapping_line_bounds
from forcechain.errors import InputError
from forcechain.lines import bond_lines


def _same_partition(a, b) -> bool:
    """True when two labelings group the bonds alike (whatever the label numbers)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and len(set(zip(a.tolist(), b.tolist()))) == len(set(a.tolist())) == len(set(b.tolist()))


def test_a_row_is_one_line_and_a_break_cuts_it_in_two():
    # discs 0-1-2-3-4 in a row (direction 1), a bond of direction 2 from disc 1 to disc 5
    bi, bj, bk = [0, 1, 2, 3, 1], [1, 2, 3, 4, 5], [1, 1, 1, 1, 2]
    assert bond_lines(6, bi, bj, bk).tolist() == [0, 0, 0, 0, 1]
    brk = np.zeros(6, dtype=bool)
    brk[2] = True  # the row ends at disc 2 from both sides
    assert bond_lines(6, bi, bj, bk, breaks=brk).tolist() == [0, 0, 1, 1, 2]
    brk[1] = True  # bond (1, 2) is now a line of its own, and the direction-2 bond is untouched
    assert bond_lines(6, bi, bj, bk, breaks=brk).tolist() == [0, 1, 2, 2, 3]


def test_a_closed_ring_stays_one_line_when_cut_once():
    bi, bj, bk = [0, 1, 2], [1, 2, 0], [3, 3, 3]
    assert bond_lines(3, bi, bj, bk).tolist() == [0, 0, 0]
    # one break: the chain 0→1→2→0 opens at disc 0 but its bonds still meet at discs 1 and 2
    assert bond_lines(3, bi, bj, bk, breaks=[True, False, False]).tolist() == [0, 0, 0]
    assert bond_lines(3, bi, bj, bk, breaks=[True, True, False]).tolist() == [0, 1, 1]


def test_periodic_cell_rows_and_hexagon_rows():
    s = fc.periodic_cell(6, 4, alpha=0.01, seed=0)
    lab = bond_lines(s.n_discs, s.bond_i, s.bond_j, s.bond_dir)
    d1 = lab[s.bond_dir == 1]
    assert np.unique(d1).size == 4  # one closed row per lattice row
    for k in (1, 2, 3):  # closed lines: each has as many bonds as discs, all lines of a direction equally long
        sizes = np.bincount(lab[s.bond_dir == k])
        sizes = sizes[sizes > 0]
        assert sizes.sum() == s.n_discs and np.all(sizes == sizes[0])
    h = fc.hexagon(5, alpha=0.01, seed=0)
    lab = bond_lines(h.n_discs, h.bond_i, h.bond_j, h.bond_dir)
    # a hexagon with p = 5 discs per edge has 2p − 1 = 9 rows in each direction, each one open line
    for k in (1, 2, 3):
        assert np.unique(lab[h.bond_dir == k]).size == 9
    assert np.unique(lab).size == 27


def test_labels_are_compact_and_follow_the_first_bond():
    s = fc.rectangle(5, 3, alpha=0.01, seed=1)
    lab = bond_lines(s.n_discs, s.bond_i, s.bond_j, s.bond_dir)
    assert lab.dtype == np.int64 and lab.min() == 0
    first = [int(np.argmax(lab == v)) for v in range(lab.max() + 1)]
    assert first == sorted(first)


def test_bond_lines_rejects_bad_input():
    with pytest.raises(InputError, match="one entry per bond"):
        bond_lines(3, [0, 1], [1], [1, 1])
    with pytest.raises(InputError, match="disc indices 0 … 2"):
        bond_lines(3, [0], [3], [1])
    with pytest.raises(InputError, match="directions 1 … K"):
        bond_lines(3, [0], [1], [0])
    with pytest.raises(InputError, match="boolean mask of the 3 discs"):
        bond_lines(3, [0], [1], [1], breaks=[True])


def _old_wrapping_line_bounds(n_discs, bond_i, bond_j, bond_dir, h0, spacing=1.0):
    """The former Python loop over discs (kept here as the reference)."""
    bi, bj, bk = (np.asarray(v, dtype=np.int64) for v in (bond_i, bond_j, bond_dir))
    h = np.asarray(h0, dtype=np.float64) / spacing
    caps = np.full(3, np.nan)
    for k in (1, 2, 3):
        m = bk == k
        if m.sum() != n_discs:
            continue
        nxt = np.full(n_discs, -1, dtype=np.int64)
        gap = np.zeros(n_discs)
        nxt[bi[m]] = bj[m]
        gap[bi[m]] = h[m]
        if np.any(nxt < 0) or np.unique(nxt).size != n_discs:
            continue
        label = np.full(n_discs, -1, dtype=np.int64)
        best = np.inf
        for start in range(n_discs):
            if label[start] >= 0:
                continue
            tot, cnt, i = 0.0, 0, start
            while label[i] < 0:
                label[i] = start
                tot += gap[i]
                cnt += 1
                i = nxt[i]
            best = min(best, tot / cnt)
        caps[k - 1] = best
    return caps


@pytest.mark.parametrize("nx, ny, seed", [(6, 4, 0), (12, 14, 3), (32, 36, 7), (9, 10, 2)])
def test_wrapping_line_bounds_matches_the_former_loop(nx, ny, seed):
    s = fc.periodic_cell(nx, ny, alpha=0.01, seed=seed)
    new = wrapping_line_bounds(s.n_discs, s.bond_i, s.bond_j, s.bond_dir, s.h0, s.spacing)
    old = _old_wrapping_line_bounds(s.n_discs, s.bond_i, s.bond_j, s.bond_dir, s.h0, s.spacing)
    np.testing.assert_allclose(new, old, rtol=1e-13)
    assert np.all(np.isfinite(new))


def test_wrapping_line_bounds_by_hand_and_nan_with_a_boundary():
    # a 2x2 periodic cell: rows of direction 1 are the cycles {0, 1} and {2, 3}
    s = fc.periodic_cell(2, 2, delta=[0.0, 0.02, 0.04, 0.04])
    caps = wrapping_line_bounds(s.n_discs, s.bond_i, s.bond_j, s.bond_dir, s.h0, s.spacing)
    assert caps[0] == pytest.approx(0.01)  # the weaker row: mean of (0 + 0.02)/2 over its two bonds
    r = fc.rectangle(4, 4, alpha=0.01, seed=0)
    assert np.all(np.isnan(wrapping_line_bounds(r.n_discs, r.bond_i, r.bond_j, r.bond_dir, r.h0, r.spacing)))


def test_bond_lines_of_an_fcc_cell_are_its_closed_rows_in_six_directions():
    """FCC cell 4×4×4: each of the six directions' bonds form closed lines of 2·4 bonds (a line advances one
    half cube side along two axes per bond, and wraps after 8 bonds), 6 · 256 / 8 lines in all."""
    import forcechain as fc
    s = fc.fcc_cell(4, 4, 4, seed=1)
    lab = bond_lines(s.n_discs, s.bond_i, s.bond_j, s.bond_dir)
    counts = np.bincount(lab)
    assert np.all(counts == 8) and counts.size == 6 * s.n_discs // 8
    for k in range(1, 7):  # a line holds bonds of one direction only
        assert np.unique(s.bond_dir[np.isin(lab, lab[s.bond_dir == k])]).tolist() == [k]
