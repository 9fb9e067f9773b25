"""The bordered systems of the active sets along a load path, through one kept factor and its Schur complement.

Along a path the working set changes by one contact at a time. The bordered LDLᵀ of one set C0 (the base,
:func:`~forcechain.solvers.exact.bordered.exact_bordered_ldl` with ``keep=True``) serves every later set
``C = (C0 \\ R) ∪ A`` through the border columns of its changes, as in
:class:`~forcechain.solvers.exact.update.BorderedBase`: with K0 the bordered matrix of C0 and B the border,

    [[K0, B], [Bᵀ, 0]] [z; y] = [b; c]:   y = S⁻¹ (Bᵀ K0⁻¹ b − c),   z = K0⁻¹ b − X y,   X = K0⁻¹ B,  S = Bᵀ X.

Here the solved columns X are kept, and so are Bᵀ K0⁻¹ b for the fixed load right-hand sides, so that a set costs
no factor solve for them (one gemm with X and a small Schur solve) and one for any other right-hand side; a
border column is solved once, when its contact first changes. The inverse of the current border's S is updated
as contacts join and leave it (a bordering or a deflation, O(p²)) and recomputed every ``rebuild`` changes.
Once the border would hold more than ``PathSettings.max_border`` columns, or the kept ones more than
``max_columns``, the current set is factorised afresh and becomes the base.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...errors import SolverError
from ..exact.bordered import exact_bordered_ldl
from ..linalg import PardisoFactor, upper_with_diagonal

__all__ = ["SetSystem", "disc_order_of"]


def disc_order_of(problem, pardiso=None) -> np.ndarray:
    """METIS order (perm[new] = old) of the disc unknowns of the whole contact network: it serves every set of its
    contacts (a separator of the whole graph separates each of its subgraphs; docs/benchmarks.md, "Exact solve:
    decisions that are no setting")."""
    md = problem.n_dof - problem.n_strain
    Gd = problem.G[:, :md].tocsr()
    pattern = upper_with_diagonal((abs(Gd).T @ abs(Gd)).tocsr())
    pattern.data[:] = 1.0
    pattern.setdiag(float(pattern.shape[0]))
    ordering = PardisoFactor(pattern, mtype=2, return_ordering=True, settings=pardiso)
    try:
        return ordering.perm.astype(np.int64)
    finally:
        ordering.free()


class SetSystem:
    """Solves of the bordered systems ``[[I, G_Cᵀ W], [W G_C, 0]]`` of the sets along one path.

    ``loads``: (m, r) the fixed right-hand sides (F(0), dF, the strain functionals), whose answers
    :meth:`loads_on` gives without a factor solve. ``settings``: :class:`~forcechain.solvers.settings.PathSettings`;
    ``exact``, ``pardiso``: the settings of the factorisations; ``scale``: the scale of each equilibrium equation
    (default the problem's ``equilibrium_scale``). ``stats`` counts factorisations, border columns
    solved, other solves and refinement steps.
    """

    #: The inverse of the border's S is recomputed from S after this many updates.
    rebuild = 64

    def __init__(self, problem, loads, settings, *, exact=None, pardiso=None, disc_order=None, scale=None):
        self.problem = problem
        self.scale = problem.equilibrium_scale if scale is None else np.asarray(scale)
        self.loads = np.asarray(loads, dtype=np.float64).reshape(problem.n_dof, -1)
        self.settings, self.exact, self.pardiso = settings, exact, pardiso
        self.disc_order = disc_order
        self.m = problem.n_dof
        self.fac = None
        self.stats = {"factorisations": 0, "columns": 0, "solves": 0, "refinements": 0}
        self.Gt = problem.G.T.tocsr()

    # ------------------------------------------------------------------ the base
    def rebase(self, active, U):
        """Factorise the bordered matrix of ``active`` (N,) bool afresh and make it the base."""
        idx = np.nonzero(active)[0]
        out = exact_bordered_ldl(self.problem, idx, U, keep=True, disc_order=self.disc_order, settings=self.exact,
                                 pardiso=self.pardiso)
        if out is None and self.disc_order is not None:
            # the whole network's order can leave a pivot of this set perturbed (a hexagon's set of 45 contacts
            # between walls): the set's own METIS order then decides
            out = exact_bordered_ldl(self.problem, idx, U, keep=True, settings=self.exact, pardiso=self.pardiso)
            self.stats["own_orders"] = self.stats.get("own_orders", 0) + 1
        if out is None:
            raise SolverError(f"the bordered LDLᵀ of the path's set of {idx.size} contacts gave no proof of rank "
                              "(a self-stress): the path cannot continue from this set")
        self.free()
        self.fac, self.w = out[3], out[4]
        self.stats["factorisations"] += 1
        p, m = self.problem, self.m
        self.idx0 = idx
        self.n0 = m + idx.size
        self.pos = np.full(p.n_contacts, -1, dtype=np.int64)
        self.pos[idx] = np.arange(idx.size)
        self.Gw = (p.G @ sp.diags(self.w)).tocsr()
        self.GwT = self.Gw.T.tocsr()
        b = np.zeros((self.n0, self.loads.shape[1]))
        b[:m] = self.w[:, None] * self.loads
        self.Z0 = self._base_solve(b)
        cap = self.settings.max_columns
        # the kept border columns (slot order): key (c ≥ 0 adds contact c, −1 − c removes contact c of C0), the
        # column's nonzeros (rows, values), its solve X[:, slot], S, and Bᵀ Z0
        self.slot_add = np.full(p.n_contacts, -1, dtype=np.int64)
        self.slot_rem = np.full(p.n_contacts, -1, dtype=np.int64)
        self.keys = np.zeros(cap, dtype=np.int64)
        self.cols = []
        self.X = np.zeros((self.n0, cap), order="F")
        self.S = np.zeros((cap, cap))
        self.BtZ0 = np.zeros((cap, self.loads.shape[1]))
        self.n_kept = 0
        self._bt = None
        # the current border: its slots (in order) and the inverse of S on them
        self.cur = np.zeros(0, dtype=np.int64)
        self.Sinv = np.zeros((0, 0))
        self.updates = 0

    def _base_solve(self, b):
        """K0⁻¹ b with one step of refinement on K0's true residual."""
        x = self.fac.solve(b)
        x += self.fac.solve(b - self._K0(x))
        return x

    def _K0(self, z):
        m = self.m
        Gc = self.Gw[self.idx0]
        return np.concatenate([z[:m] + Gc.T @ z[m:], Gc @ z[:m]])

    def free(self):
        if self.fac is not None:
            self.fac.free()
            self.fac = None

    def _column(self, key):
        """(rows, values) of the border column of ``key``."""
        if key >= 0:
            Gw = self.Gw
            a, b = Gw.indptr[key], Gw.indptr[key + 1]
            return Gw.indices[a:b].astype(np.int64), Gw.data[a:b].copy()
        return np.array([self.m + self.pos[-1 - key]]), np.ones(1)

    def _add_keys(self, new):
        """Solve the border columns of the keys ``new`` (not yet kept) and extend S and Bᵀ Z0."""
        q = len(new)
        n = self.n_kept
        dense = np.zeros((self.n0, q), order="F")
        cols = [self._column(int(k)) for k in new]
        for j, (r, v) in enumerate(cols):
            dense[r, j] = v
        Xn = self.fac.solve(dense)
        self.stats["columns"] += q
        self.X[:, n:n + q] = Xn
        for j, (r, v) in enumerate(cols):
            self.S[n + j, :n + q] = v @ self.X[r, :n + q]
            self.BtZ0[n + j] = v @ self.Z0[r]
        self.S[:n + q, n:n + q] = self.S[n:n + q, :n + q].T
        block = self.S[n:n + q, n:n + q]
        self.S[n:n + q, n:n + q] = 0.5 * (block + block.T)
        new = np.asarray(new, dtype=np.int64)
        at = n + np.arange(q)
        self.slot_add[new[new >= 0]] = at[new >= 0]
        self.slot_rem[-1 - new[new < 0]] = at[new < 0]
        self.keys[n:n + q] = new
        self.cols += cols
        self.n_kept = n + q
        self._bt = None

    def _Bt(self) -> sp.csr_matrix:
        """Bᵀ of the kept columns (n_kept × n0), built once per change of the kept columns."""
        if self._bt is None:
            rows = np.concatenate([np.full(r.size, j) for j, (r, _) in enumerate(self.cols)])
            cols = np.concatenate([r for r, _ in self.cols])
            vals = np.concatenate([v for _, v in self.cols])
            self._bt = sp.csr_matrix((vals, (rows, cols)), shape=(self.n_kept, self.n0))
        return self._bt

    # ------------------------------------------------------------------ the current border and its S⁻¹
    def _set_border(self, slots):
        """Make ``slots`` the current border, updating S⁻¹ by bordering (joins) and deflation (departures)."""
        cur = self.cur
        if self.updates >= self.rebuild or len(cur) == 0:
            self._invert(slots)
            return
        keep = np.isin(cur, slots)
        for i in np.nonzero(~keep)[0][::-1]:
            self._deflate(i)
        new = slots[~np.isin(slots, self.cur)]
        for s in new:
            self._border(int(s))
        if self.updates >= self.rebuild:
            self._invert(slots)

    def _invert(self, slots):
        self.cur = np.asarray(slots, dtype=np.int64).copy()
        self.updates = 0
        if self.cur.size == 0:
            self.Sinv = np.zeros((0, 0))
            return
        S = self.S[np.ix_(self.cur, self.cur)]
        d = 1.0 / np.sqrt(np.maximum(np.abs(np.diag(S)), 1e-300))
        try:
            self.Sinv = d[:, None] * np.linalg.inv(d[:, None] * S * d[None, :]) * d[None, :]
        except np.linalg.LinAlgError:
            raise SolverError("the Schur complement of the path's set is singular (a self-stress)") from None

    def _deflate(self, i):
        """Remove position i from the current border: (S without i)⁻¹ = A − b bᵀ / c."""
        Si = self.Sinv
        c = Si[i, i]
        b = np.delete(Si[:, i], i)
        A = np.delete(np.delete(Si, i, axis=0), i, axis=1)
        if c == 0.0 or not np.isfinite(c):
            self._invert(np.delete(self.cur, i))
            return
        self.Sinv = A - np.outer(b, b) / c
        self.cur = np.delete(self.cur, i)
        self.updates += 1

    def _border(self, s):
        """Append slot s to the current border: the inverse of [[S, u], [uᵀ, d]] from S⁻¹."""
        u = self.S[self.cur, s]
        d = self.S[s, s]
        v = self.Sinv @ u
        g = d - u @ v
        if not np.isfinite(g) or abs(g) <= 1e-13 * (abs(d) + np.abs(u) @ np.abs(v)):
            self._invert(np.append(self.cur, s))
            return
        n = self.cur.size
        out = np.empty((n + 1, n + 1))
        out[:n, :n] = self.Sinv + np.outer(v, v) / g
        out[:n, n] = out[n, :n] = -v / g
        out[n, n] = 1.0 / g
        self.Sinv = out
        self.cur = np.append(self.cur, s)
        self.updates += 1

    def border(self, active, U):
        """Make the border that of the set ``active`` (rebasing first when it would grow past the settings'
        limits); returns the contacts added to C0 in the order of their positions in the current border."""
        if self.fac is None:
            self.rebase(active, U)
        add = np.nonzero(active & (self.pos < 0))[0]
        rem = self.idx0[~active[self.idx0]]
        keys = np.concatenate([add, -1 - rem])
        slots = np.concatenate([self.slot_add[add], self.slot_rem[rem]])
        held = slots >= 0
        if keys.size > self.settings.max_border or self.n_kept + np.count_nonzero(~held) > self.settings.max_columns:
            self.rebase(active, U)
            return self.border(active, U)
        if not held.all():
            self._add_keys(keys[~held])
            slots = np.concatenate([self.slot_add[add], self.slot_rem[rem]])
        if slots.size != self.cur.size or not np.array_equal(np.sort(slots), np.sort(self.cur)):
            self._set_border(slots)  # the same set asked again (forces after its mechanism) keeps its S⁻¹
        return add

    def _extended(self, active, add, z, y):
        """(U part (m, r) in U's units, forces (N, r)) of C's answer from the extended unknowns, y in cur order."""
        m = self.m
        f = np.zeros((self.problem.n_contacts, z.shape[1]))
        kept = self.idx0[active[self.idx0]]
        f[kept] = z[m + self.pos[kept]]
        if add.size:
            f[add] = y[self._cur_positions(self.slot_add[add])]
        return self.w[:, None] * z[:m], f

    def _cur_positions(self, slots):
        """Positions in the current border of the kept slots ``slots``."""
        where = np.full(self.n_kept, -1, dtype=np.int64)
        where[self.cur] = np.arange(self.cur.size)
        return where[slots]

    # ------------------------------------------------------------------ answers
    def _y(self, columns):
        if not self.cur.size:
            return np.zeros((0, self.Z0[:, columns].shape[1]))
        return self._schur(self.BtZ0[self.cur, columns])

    def _schur(self, rhs):
        """S_cur⁻¹ rhs: the kept inverse, with two steps of refinement on S itself (the inverse of an S of
        condition 1e8 leaves residuals of 1e-8; the steps bring them to rounding)."""
        S = self.S[np.ix_(self.cur, self.cur)]
        y = self.Sinv @ rhs
        for _ in range(2):
            y += self.Sinv @ (rhs - S @ y)
        return y

    def _part(self, rows, columns, y):
        """Rows ``rows`` (a slice) of z = Z0 − X y for the fixed right-hand sides ``columns``."""
        z0 = self.Z0[rows, columns]
        if not self.cur.size:
            return z0.copy()
        yk = np.zeros((self.n_kept, y.shape[1]))
        yk[self.cur] = y
        return z0 - self.X[rows, :self.n_kept] @ yk

    def mechanism(self, active, U, column: int = 1):
        """The residual mechanism (m,) of the fixed right-hand side ``column`` on the set ``active``, in U's units
        (zero where the set carries it), and its approaches G x (N,). Its closure on the set is checked and the
        whole answer refined when it is off (:meth:`loads_on`)."""
        self.border(active, U)
        cols = slice(column, column + 1)
        x = self.w * self._part(slice(0, self.m), cols, self._y(cols))[:, 0]
        Gx = self.problem.G @ x
        gmax = float(np.max(np.abs(Gx), initial=0.0))
        scale = float(np.max(np.abs(self.w * self.loads[:, column])))
        if np.max(np.abs(Gx[active]), initial=0.0) > self.settings.refine_rtol * max(gmax, 1e-3 * scale):
            x = self.loads_on(active, U, cols)[0][:, 0]
            Gx = self.problem.G @ x
        return x, Gx

    def forces(self, active, U, columns=slice(0, 2)):
        """The forces (N, r) of the set ``active`` for fixed right-hand sides it carries, checked against the
        equilibrium they must satisfy and refined (:meth:`loads_on`) when off."""
        self.border(active, U)
        y = self._y(columns)
        zf = self._part(slice(self.m, self.n0), columns, y)
        f = np.zeros((self.problem.n_contacts, zf.shape[1]))
        kept = self.idx0[active[self.idx0]]
        f[kept] = zf[self.pos[kept]]
        add = np.nonzero(active & (self.pos < 0))[0]
        if add.size:
            f[add] = y[self._cur_positions(self.slot_add[add])]
        # per equation, as the certificate measures equilibrium (f_s on the disc rows, |F_ε| on the strain rows)
        err = np.abs(self.problem.G.T @ f - self.loads[:, columns]) / self.scale[:, None]
        if np.max(err) > self.settings.refine_rtol:
            f = self.loads_on(active, U, columns)[1]
        return f

    def loads_on(self, active, U, columns=slice(0, 2)):
        """The answers of the set ``active`` to the fixed right-hand sides ``loads[:, columns]``: (x (m, r), f (N, r)),
        x the U part (the residual mechanism of each load, zero where the set carries it; in U's units) and f the
        weighted least-squares forces. No factor solve once the border columns are kept; refined on the set's own
        bordered system (one solve a step) when the Schur complement left a residual above
        ``PathSettings.refine_rtol``, and from a fresh factorisation of the set if that does not bring it there."""
        err = np.inf
        for attempt in range(2):
            add = self.border(active, U)
            y = self._y(columns)
            z = np.concatenate([self._part(slice(0, self.m), columns, y), self._part(slice(self.m, self.n0), columns, y)])
            x, f = self._extended(active, add, z, y)
            for _ in range(2):
                ru, rf, err = self._residual(active, self.loads[:, columns], x, f)
                if err <= self.settings.refine_rtol:
                    return x, f
                dx, df = self.solve(active, U, ru, rf)
                x, f = x + dx, f + df
                self.stats["refinements"] += 1
            if attempt == 0:
                self.rebase(active, U)
        raise SolverError(f"the bordered system of the path's set of {int(active.sum())} contacts does not solve to "
                          f"{self.settings.refine_rtol:g} (residual {err:.2g}) even from a fresh factorisation")

    def _residual(self, active, rhs_u, x, f):
        """The residual of (x, f) in the set's own bordered system with right-hand side [W rhs_u; 0] (x in U's units),
        as (rhs_u part (m, r) in rhs_u's units, per-contact part (N, r), the largest relative entry)."""
        w = self.w[:, None]
        xw = x / w
        Gx = self.Gw @ xw
        bw = w * rhs_u
        ru = bw - (xw + self.GwT @ f)
        rf = -np.where(active[:, None], Gx, 0.0)
        scale = np.maximum(np.abs(bw).max(axis=0), 1e-300)
        # the closure of a mechanism relative to its largest approach (what the ratio tests read), that of a carried
        # load's U part (zero but for rounding) relative to a thousandth of the load
        scale_f = np.maximum(np.abs(Gx).max(axis=0), 1e-3 * scale)
        err = max(float(np.max(np.abs(ru) / scale, initial=0.0)), float(np.max(np.abs(rf) / scale_f, initial=0.0)))
        return ru / w, rf, err

    def solve(self, active, U, rhs_u, rhs_f):
        """The answer of the set's own bordered system to ``[W rhs_u; rhs_f]`` (rhs_u (m, r) in F's units, rhs_f
        (N, r) per contact, read on the set): (x (m, r) in U's units, f (N, r)); one factor solve."""
        add = self.border(active, U)
        m = self.m
        rhs_u = np.asarray(rhs_u, dtype=np.float64).reshape(m, -1)
        rhs_f = np.asarray(rhs_f, dtype=np.float64).reshape(self.problem.n_contacts, -1)
        b = np.zeros((self.n0, rhs_u.shape[1]))
        b[:m] = self.w[:, None] * rhs_u
        kept = self.idx0[active[self.idx0]]
        b[m + self.pos[kept]] = rhs_f[kept]
        z0 = self.fac.solve(b)
        self.stats["solves"] += 1
        y = np.zeros((0, rhs_u.shape[1]))
        if self.cur.size:
            Btz = self._Bt()[self.cur] @ z0
            c = np.zeros_like(Btz)
            if add.size:
                c[self._cur_positions(self.slot_add[add])] = rhs_f[add]
            y = self._schur(Btz - c)
        if self.cur.size:
            yk = np.zeros((self.n_kept, y.shape[1]))
            yk[self.cur] = y
            z0 = z0 - self.X[:, :self.n_kept] @ yk
        return self._extended(active, add, z0, y)
