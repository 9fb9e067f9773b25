"""Nearby active sets solved through a kept bordered LDLᵀ and the Schur complement of their changes.

What the mending rounds and an interior point's alternative sets need: one factorisation for many
nearby sets instead of one each (an update of 1–127 columns: 7–28 s at 10⁶ discs against 62 s for a
fresh factorisation; docs/benchmarks.md, "exact.update_max_columns").
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..settings import ExactSettings
from .bordered import bordered_answer, bordered_matrix

__all__ = ["BorderedBase"]


class BorderedBase:
    r"""The bordered LDLᵀ of one active set C0, kept to solve nearby sets by their border columns.

    A set ``C' = (C0 \ R) ∪ A`` has the bordered matrix of C0 extended by one
    column per change: for a contact a of A, ``[W g_aᵀ; 0]`` (its row of G in the
    U block), for a contact r of R, the unit vector of its force ``e_r`` (with
    the row ``e_rᵀ`` this pins f_r = 0 and frees r's closure through its
    multiplier). With K0 the bordered matrix of C0 and B the border columns,

        [[K0, B], [Bᵀ, 0]] [z; y] = [b; c]:   S y = Bᵀ K0⁻¹ b − c,  z = K0⁻¹ (b − B y),  S = Bᵀ K0⁻¹ B,

    so a mending round costs one solve per new border column
    and two per answer, not a factorisation. S is kept between calls and grows
    by the new columns only. By Haynsworth's inertia additivity the bordered
    matrix of C' has inertia (m, |C'|), i.e. C' carries no self-stress, iff S
    has |A| positive and |R| negative eigenvalues; that and the closure of C'
    (refined on the true residual of C''s own bordered matrix) are checked.
    """

    def __init__(self, problem, idx, fac, w, settings: ExactSettings | None = None):
        self.problem, self.idx, self.fac, self.w = problem, idx, fac, w
        self.settings = settings or ExactSettings()
        self.m = problem.G.shape[1]
        self.k = idx.size
        self.pos = np.full(problem.n_contacts, -1, dtype=np.int64)
        self.pos[idx] = np.arange(self.k)
        self.keys = np.zeros(0, dtype=np.int64)  # border columns: c ≥ 0 adds contact c, −1 − c removes contact c
        self.S = np.zeros((0, 0))

    def _columns(self, keys) -> sp.csc_matrix:
        """The border columns of ``keys``, in that order ((m + k) × len(keys))."""
        m, k = self.m, self.k
        j_add = np.nonzero(keys >= 0)[0]
        j_rem = np.nonzero(keys < 0)[0]
        Ga = (self.problem.G[keys[j_add]] @ sp.diags(self.w)).tocoo()
        rows = np.concatenate([Ga.col, m + self.pos[-1 - keys[j_rem]]])
        cols = np.concatenate([j_add[Ga.row], j_rem])
        data = np.concatenate([Ga.data, np.ones(j_rem.size)])
        return sp.csc_matrix((data, (rows, cols)), shape=(m + k, keys.size))

    def _update(self, keys):
        keep = np.isin(self.keys, keys)
        self.keys, self.S = self.keys[keep], self.S[np.ix_(keep, keep)]
        new = keys[~np.isin(keys, self.keys)]
        if new.size:
            Bo, Bn = self._columns(self.keys), self._columns(new)
            Son = np.zeros((self.keys.size, new.size))
            Snn = np.zeros((new.size, new.size))
            step = max(1, min(64, self.settings.update_block_floats // (self.m + self.k)))
            for j in range(0, new.size, step):
                X = self.fac.solve(Bn[:, j:j + step].toarray())
                Son[:, j:j + step] = (Bo.T @ X) if self.keys.size else 0.0
                Snn[:, j:j + step] = Bn.T @ X
            self.S = np.block([[self.S, Son], [Son.T, Snn]])
            self.keys = np.concatenate([self.keys, new])

    def _schur(self, keys) -> np.ndarray:
        """S for the border columns ``keys``, in that order (kept columns reused, new ones solved for)."""
        self._update(keys)
        order = np.argsort(self.keys)  # self.keys holds exactly keys now, in its own order
        sel = order[np.searchsorted(self.keys[order], keys)]
        return self.S[np.ix_(sel, sel)]

    def solver(self, idx_new):
        """``(solve, na, nr)``: ``solve(rhs)`` applies the inverse of the bordered matrix of the set ``idx_new``
        (sorted; rhs of shape (m + |C'|, r)) through the kept factor and the Schur complement of the changes,
        with the counts of contacts added and removed; None when the set is too far from C0 or its bordered
        matrix is singular or has the wrong inertia (a self-stress)."""
        idx_new = np.asarray(idx_new, dtype=np.int64)
        in_new = np.zeros(self.problem.n_contacts, dtype=bool)
        in_new[idx_new] = True
        add = idx_new[self.pos[idx_new] < 0]
        rem = self.idx[~in_new[self.idx]]
        keys = np.concatenate([add, -1 - rem])
        st = self.settings
        if keys.size > st.update_max_border or np.count_nonzero(~np.isin(keys, self.keys)) > st.update_max_columns:
            return None
        S = self._schur(keys)
        na = add.size
        if keys.size:
            # the inertia of S on its Jacobi scaling (a congruence: the same inertia). An added contact's column
            # (U units) and a removed contact's (force units) differ in scale by up to 1e14: at 10⁶ discs S's
            # diagonal ran from 2.5e-7 to 4.5e7, and on S itself an eigenvalue of 1.4e-15 of the largest read as
            # singular where the scaled S had (77, 3) with its smallest |eigenvalue| 1.5e-8
            dg = np.abs(np.diag(S))
            if not (np.all(dg > 0.0) and np.all(np.isfinite(S))):  # a non-finite S: the kept factor cannot say
                return None
            ev = np.linalg.eigvalsh(0.5 * (S + S.T) / np.sqrt(np.outer(dg, dg)))
            scale = max(float(np.abs(ev).max()), 1e-300)
            if (np.count_nonzero(ev > 1e-14 * scale) != na
                    or np.count_nonzero(ev < -1e-14 * scale) != rem.size):
                return None  # the bordered matrix of C' is singular or has the wrong inertia: a self-stress
            S_lu = sla.lu_factor(S)
        B = self._columns(keys)
        m, k = self.m, self.k
        n_new = idx_new.size
        # positions in the extended unknowns of C''s contacts: kept ones in the C0 block, added ones in the border
        kept_pos = self.pos[idx_new]
        is_add = kept_pos < 0
        add_slot = np.searchsorted(add, idx_new[is_add])  # add is sorted (idx_new is)
        solve0 = self.fac.solve

        def solve_new(rhs):  # rhs of C''s own bordered system (m + |C'|, r) → its solution
            b = np.zeros((m + k, rhs.shape[1]))
            b[:m] = rhs[:m]
            b[m + kept_pos[~is_add]] = rhs[m:][~is_add]
            c = np.zeros((keys.size, rhs.shape[1]))
            c[add_slot] = rhs[m:][is_add]
            if keys.size:
                y = sla.lu_solve(S_lu, B.T @ solve0(b) - c)
                z = solve0(b - B @ y)
            else:
                y, z = c, solve0(b)
            out = np.empty((m + n_new, rhs.shape[1]))
            out[:m] = z[:m]
            out[m:][~is_add] = z[m + kept_pos[~is_add]]
            out[m:][is_add] = y[add_slot]
            return out
        return solve_new, na, rem.size

    def solve(self, idx_new, U0):
        """(force, U, message) on the set ``idx_new`` (sorted), or None (too far from C0, a self-stress, or
        not closed): the caller then factorises C' afresh."""
        idx_new = np.asarray(idx_new, dtype=np.int64)
        got = self.solver(idx_new)
        if got is None:
            return None
        solve_new, na, nr = got
        m, n_new = self.m, idx_new.size
        Gc = self.problem.G[idx_new].tocsr()
        Gw = (Gc @ sp.diags(self.w)).tocsr()
        got = bordered_answer(self.problem, idx_new, Gc, self.w, U0, solve_new, bordered_matrix(Gw), self.settings)
        if got is None:
            return None
        force, U, what = got
        return force, U, (f"exact solve on the active set (LDLᵀ of a nearby set's bordered matrix, pardiso, bordered "
                          f"by the {na} contact(s) added and {nr} removed; inertia ({m}, {n_new}), so no "
                          f"self-stress{what})")

    def independent(self, candidates, rtol: float = 1e-8) -> np.ndarray:
        """The contacts of ``candidates`` (not in C0, in order of priority, at most ``update_max_columns``) that
        can join C0 one after another without a self-stress: greedy pivoted Cholesky of their Schur complement.

        For a contact a outside C0, ``S_aa = (W g_a)ᵀ P (W g_a)`` with P the projector on the mechanisms of
        C0: the part of its row that C0's rows do not span. Taken in order, a contact joins when what is
        left of it after those already taken is above ``rtol`` of its row's ``|W g_a|²``; the others would
        close a self-stress with them and C0.
        """
        cand = np.asarray(candidates, dtype=np.int64)
        cand = cand[self.pos[cand] < 0][:self.settings.update_max_columns]
        if cand.size == 0:
            return cand
        S = self._schur(cand)
        row2 = np.asarray((self.problem.G[cand] @ sp.diags(self.w)).power(2).sum(axis=1)).ravel()
        taken = []
        L = np.zeros((cand.size, cand.size))
        for j in range(cand.size):
            d = S[j, j]
            if taken:
                y = sla.solve_triangular(L[:len(taken), :len(taken)], S[taken, j], lower=True)
                d -= float(y @ y)
            if not d > rtol * row2[j]:
                continue
            if taken:
                L[len(taken), :len(taken)] = y
            L[len(taken), len(taken)] = np.sqrt(d)
            taken.append(j)
        return cand[taken]

    def free(self):
        self.fac.free()
