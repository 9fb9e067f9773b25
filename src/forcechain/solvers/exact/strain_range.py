"""The range of each strain component over the optimal face of U, by small LPs grown to an exact answer.

The dual optimal face is ``{U : G_B U = h0_B, G_N U ≤ h0_N}`` (B the support of the optimal forces, N the
other contacts): U* plus the mechanisms of B that open no gap below zero. A strain component that is not
unique (its gradient c is not in the row space of G_B) ranges over ``c·U* + [min, max] c·dU`` on it: two LPs.
On the whole face they are as large as the problem (125 s for HiGHS at 9 359 unknowns, against 3 s for the
solve), so they are solved on a region and grown until they are exact:

* unknowns: the displacements ξ of the particles of a region D (all d components, a gauge-pinned particle's
  too: the particles outside D stand still, which fixes the rigid motions instead of the pins; strain, gaps
  and the face do not depend on a rigid motion), and, where the strain is a degree of freedom, the change t_k
  of each free component k (its own column of G);
* rows: every contact that D or a t_k moves, an equality for those of B, ``≤ gap`` for the others;
* start: D = the particles the strain's gradient touches (the perimeter under the pressure boundary
  condition); where the strain is a degree of freedom, which moves every contact, every movable particle
  but one (the one left out fixes the translations): the whole face in one LP;
* exactness: the region's optimum is the face's when its multipliers y leave ``r = c − G_Lᵀ y`` in the row
  space of G_B (then ``c = G_Bᵀ z + G_Nᵀ y`` with y ≥ 0 on N: the face's LP dual is feasible at the same
  value), which one solve with the active set's factor tests, or when D holds every movable particle but
  one; else D grows by the particles of the rows whose multiplier is not zero, and the LP is solved again.

Measured (pressure hexagons p = 12 and 20, continuous δ, each component's range against HiGHS's LP on the
whole face): the same to 5e-15 of the strain, 2–14 LPs a component.
"""
from __future__ import annotations

import numpy as np

from ...solution import strain_gradient, strain_gradient_by_disc, strain_names
from ..settings import FaceSettings
from .lp import quiet_highs

__all__ = ["strain_ranges"]



def strain_ranges(problem, U, support, in_range, free, *, settings: FaceSettings | None = None):
    """``(ranges (n_v, 2) or None, note, oversize)``: [min, max] of each component of the strain over the dual
    face of the support ``support`` (N,) bool; components not ``free`` (unique) get ``[ε, ε]``; ``oversize``:
    None because the region would exceed ``FaceSettings.range_max_discs``.

    ``in_range(V)`` returns, for the columns of V (m, r), ``(|what of W v the rows of W G_B do not span|,
    |W v|)`` (W the strain-column weights). One LP, warm-started from its last basis, serves every component
    and both ends: its region only grows."""
    st = settings or FaceSettings()
    grad = strain_gradient(problem)
    strain = grad.T @ U
    out = np.column_stack([strain, strain])
    T = np.nonzero(free)[0] if problem.n_strain else np.zeros(0, dtype=np.int64)
    m, ns = problem.n_dof, problem.n_strain
    phi = np.zeros((m, T.size))
    phi[m - ns + T, np.arange(T.size)] = 1.0  # the free strain components' own columns
    lp = _RegionLP(problem, U, support, phi, grad)
    if T.size:
        # the strain moves every contact: the whole face at once (one particle left out fixes the translations)
        everyone = lp.movable.copy()
        everyone[np.argmax(everyone)] = False
        if int(everyone.sum()) > st.range_max_discs:
            return None, (f"the range of a strain degree of freedom needs an LP over the whole sample, more than "
                          f"FaceSettings.range_max_discs = {st.range_max_discs} particles"), True
        lp.grow(everyone)
    notes = []
    for j in np.nonzero(free)[0]:
        got = lp.range_of(j, in_range, st)
        if isinstance(got, tuple) and isinstance(got[0], str):
            return None, got[0], got[1]
        (lo, hi), rounds = got
        out[j] = strain[j] + np.array([lo, hi])
        notes.append(f"{strain_names(problem.dimension)[j]} over {hi - lo:.3g} ({rounds} LP(s))")
    return out, "; ".join(notes) + f"; the LPs' region: {int(lp.region.sum())} disc(s)", False



class _RegionLP:
    """The face's LP on a growing region of discs, kept in one HiGHS model (new discs: new columns, and new rows
    for the contacts they bring), re-solved from its last basis after each change."""

    def __init__(self, problem, U, support, phi, grad):
        import highspy
        from ...certificate import active_structure
        p = self.p = problem
        self.support = np.asarray(support, dtype=bool)
        gap = problem.h0 - problem.G @ U
        self.room = np.maximum(gap, 0.0) / problem.gap_scale     # rhs of the open rows, in units of h_s
        self.T = phi.shape[1]
        self.phi = phi                                           # (m, T) the free strain components' columns
        self.Gphi = np.asarray(problem.G @ phi) if self.T else np.zeros((problem.n_contacts, 0))
        self.grad = grad
        self.cdisc = strain_gradient_by_disc(problem)            # (n_v, n, d)
        self.d = problem.dimension
        self.names = strain_names(self.d)
        self.movable = (problem.disc_dof >= 0).any(axis=1) | (problem.n_gauge > 0)
        stc = active_structure(problem, self.support)
        # rattlers and discs held on one line: the discs whose own motion the face allows
        self.floppy = stc["movable"] & ((stc["total"] == 0) | stc["line"])
        n = problem.disc_dof.shape[0]
        self.region = np.zeros(n, dtype=bool)
        self.col = np.full(n, -1, dtype=np.int64)                # first of the particle's d columns
        self.row = np.full(problem.n_contacts, -1, dtype=np.int64)
        self.rows = np.zeros(0, dtype=np.int64)                  # the contact of each row
        self.ncol = self.T
        self.inf = highspy.kHighsInf
        self.h = quiet_highs()
        self.h.setOptionValue("solver", "simplex")
        # the primal simplex: the same ranges, 4.7× faster on a pressure hexagon p = 20 (17 LPs: 1.0 s against
        # 4.8 s for the dual) and 7× on an FCC cell 4×4×4 (12 LPs: 8.7 s against 61 s)
        self.h.setOptionValue("simplex_strategy", 4)
        if self.T:
            self.h.addCols(self.T, np.zeros(self.T), np.full(self.T, -self.inf), np.full(self.T, self.inf), 0,
                           np.zeros(self.T, dtype=np.int32), np.zeros(0, dtype=np.int32), np.zeros(0))
            moved = np.abs(self.Gphi).max(axis=1) > 0
            rows = np.nonzero(moved)[0]
            if self.T == 1:
                # rows that only t moves are bounds on t: the tightest of each sign is all they say (a row that a
                # region disc joins later is added then)
                a = self.Gphi[rows, 0]
                keep = [rows[self.support[rows]]]
                for s in (a > 0, a < 0):
                    q = rows[s & ~self.support[rows]]
                    if q.size:
                        keep.append(q[[np.argmin(self.room[q] / np.abs(self.Gphi[q, 0]))]])
                rows = np.unique(np.concatenate(keep))
            self._add_rows(rows)

    def _entries(self, rows):
        """(row positions, columns, values) of the present columns in the contacts ``rows``."""
        p = self.p
        r_i = np.arange(rows.size)
        R, C, V = [], [], []
        for k in range(self.T):
            R.append(r_i); C.append(np.full(rows.size, k)); V.append(self.Gphi[rows, k])
        for disc, sgn in ((p.contact_i[rows], 1.0), (p.contact_j[rows], -1.0)):
            ok = self.region[disc]
            for c in range(self.d):
                R.append(r_i[ok]); C.append(self.col[disc[ok]] + c); V.append(sgn * p.normal[rows[ok], c])
        return np.concatenate(R), np.concatenate(C), np.concatenate(V)

    def _add_rows(self, rows):
        rows = rows[self.row[rows] < 0]
        if rows.size == 0:
            return
        R, C, V = self._entries(rows)
        keep = V != 0.0
        R, C, V = R[keep], C[keep], V[keep]
        order = np.lexsort((C, R))
        R, C, V = R[order], C[order], V[order]
        starts = np.searchsorted(R, np.arange(rows.size)).astype(np.int32)
        eq = self.support[rows]
        lo = np.where(eq, 0.0, -self.inf)
        hi = np.where(eq, 0.0, self.room[rows])
        self.h.addRows(rows.size, lo, hi, V.size, starts, C.astype(np.int32), V)
        self.row[rows] = self.rows.size + np.arange(rows.size)
        self.rows = np.concatenate([self.rows, rows])

    def grow(self, discs):
        """Add the discs ``discs`` (bool (n,)): their columns in the rows present, then the rows they bring."""
        p = self.p
        new = np.nonzero(discs & ~self.region)[0]
        if new.size == 0:
            return
        self.col[new] = self.ncol + self.d * np.arange(new.size)
        self.ncol += self.d * new.size
        touch = discs[p.contact_i] | discs[p.contact_j]
        present = np.nonzero(touch & (self.row >= 0))[0]
        # the new columns' entries in the rows already there (column-wise)
        R, C, V = [], [], []
        for disc, sgn in ((p.contact_i[present], 1.0), (p.contact_j[present], -1.0)):
            ok = discs[disc] & ~self.region[disc]
            for c in range(self.d):
                R.append(self.row[present[ok]]); C.append(self.col[disc[ok]] + c - self.col[new[0]])
                V.append(sgn * p.normal[present[ok], c])
        R, C, V = np.concatenate(R), np.concatenate(C), np.concatenate(V)
        keep = V != 0.0
        R, C, V = R[keep], C[keep], V[keep]
        order = np.lexsort((R, C))
        R, C, V = R[order], C[order], V[order]
        ncols = self.d * new.size
        starts = np.searchsorted(C, np.arange(ncols)).astype(np.int32)
        self.h.addCols(ncols, np.zeros(ncols), np.full(ncols, -self.inf), np.full(ncols, self.inf), V.size, starts,
                       R.astype(np.int32), V)
        self.region[new] = True
        self._add_rows(np.nonzero(touch)[0])

    def range_of(self, j, in_range, st: FaceSettings):
        """((min, max) of the change of strain j, LPs solved), or (a reason, oversize: the region's limit hit)."""
        p = self.p
        n = p.disc_dof.shape[0]
        self.grow(self.movable & (np.abs(self.cdisc[j]).max(axis=1) > 0))
        ref = in_range(self.grad[:, j])[1][0]  # |W c|: the scale of what the test leaves
        ends, total = [], 0
        for sign in (1.0, -1.0):
            for _ in range(st.range_rounds):
                total += 1
                if self.region.sum() > st.range_max_discs:
                    return (f"the range of {self.names[j]} needs an LP over more than FaceSettings.range_max_discs = "
                            f"{st.range_max_discs} discs"), True
                got = self._solve(j, sign)
                if isinstance(got, str):
                    return got, False
                value, y = got
                r = self.grad[:, j] - p.G[self.rows].T @ y
                rel = in_range(r)[0][0] / max(ref, 1e-300) if np.any(r) else 0.0
                # a region of every movable particle but at most one is the whole face (the one left out fixes
                # the translations, which change neither a gap nor the strain): its LP is the face's, whatever the
                # test leaves at rounding (2.8e-6 on a periodic 16×18 cell)
                if rel <= st.range_rtol or (self.movable & ~self.region).sum() <= 1:
                    ends.append(value)
                    break
                # grow by the discs of the rows that bind, and the rattlers and line discs next to them
                tight = self.rows[np.abs(y) > 1e-9 * max(float(np.abs(y).max()), 1e-300)]
                grow = np.zeros(n, dtype=bool)
                grow[p.contact_i[tight]] = True
                grow[p.contact_j[tight]] = True
                near = grow[p.contact_i] | grow[p.contact_j]
                grow[p.contact_i[near]] |= self.floppy[p.contact_i[near]]
                grow[p.contact_j[near]] |= self.floppy[p.contact_j[near]]
                grow &= self.movable & ~self.region
                if not grow.any():
                    return (f"the range of {self.names[j]} is not exact after {total} LP(s) and its region cannot grow "
                            f"(relative residual {rel:.2g})"), False
                self.grow(grow)
            else:
                return (f"the range of {self.names[j]} is not exact after FaceSettings.range_rounds = {st.range_rounds} "
                        "rounds"), False
        return (min(ends), max(ends)), total

    def _solve(self, j, sign):
        """max (sign = 1) or min (−1) of the change of strain j: (value, multipliers y of the rows), or a reason.

        Columns: t_k (dU = h_s t φ_k), then the d components of each region disc (dU = h_s ξ); rows in units
        of h_s, so that the multipliers of ``c = G_Lᵀ y`` are the row duals times scale/h_s."""
        p = self.p
        hs = p.gap_scale
        obj = np.zeros(self.ncol)
        if self.T:
            obj[:self.T] = self.grad[:, j] @ self.phi * hs
        d = np.nonzero(self.region)[0]
        for c in range(self.d):
            obj[self.col[d] + c] = self.cdisc[j][d, c] * hs
        scale = max(float(np.abs(obj).max(initial=0.0)), 1e-300)
        import highspy
        self.h.changeColsCost(self.ncol, np.arange(self.ncol, dtype=np.int32), -sign * obj / scale)
        self.h.run()
        status = self.h.getModelStatus()
        if status != highspy.HighsModelStatus.kOptimal:
            return (f"the LP of the range of {self.names[j]} has no optimum (HiGHS: {self.h.modelStatusToString(status)}): "
                    "a mechanism that no contact limits")
        sol = self.h.getSolution()
        x = np.asarray(sol.col_value, dtype=np.float64)
        y = -sign * np.asarray(sol.row_dual, dtype=np.float64) * scale / hs
        return float(obj @ x), y
