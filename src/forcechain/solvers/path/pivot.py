"""The pivots at one t of a load path: from the set optimal just before t to the set optimal just after.

At a breakpoint t the optimum of P1 is a face: every U with ``G_C U = h0_C`` on the contacts C that carry force
at t, and ``G U ≤ h0``. The state of the next interval maximises dF·U over that face (dF = F(1) − F(0), the
direction of the load change), and its forces f(t) + (t' − t) df solve ``G_Cᵀ df = dF`` with df ≥ 0 on the
contacts of zero force. :func:`settle` reaches it by the pivots of a primal simplex on that face (docs/theory.md,
"Load paths"):

* the set does not carry dF: the least-squares residual of ``G_Cᵀ df = dF`` is a mechanism v of C with
  dF·v > 0; U moves along it until the first open contact closes (ratio test on the gaps, h_j / (G v)_j), which
  joins the set (a closing pivot; zero-length when that contact was closed already: degenerate);
* the set carries dF, but a contact of zero force has df < 0: it leaves (an opening pivot);
* otherwise closed contacts without force leave (f = df = 0 on the next interval) and the set is optimal.

Ties (several forces zero at t, several gaps closing at one step) are taken one contact at a time, the largest
first; after ``PathSettings.bland_after`` pivots at one t the lowest index is taken instead (Bland's rule, which
cannot cycle).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import SolverError

__all__ = ["Settled", "settle", "carried_residual"]


@dataclass
class Settled:
    """What :func:`settle` did at one t, and the state it left (mutable, the driver's working record)."""

    force: np.ndarray      # (N,) forces at t on the set
    rate: np.ndarray       # (N,) df on the set
    pivots: int = 0
    degenerate: int = 0
    tie: bool = False
    bland: bool = False


def carried_residual(problem, Gt, force, F, scale) -> float:
    """max |Gᵀ f − F| / scale (the certificate's equilibrium measure, scale per equation)."""
    return float(np.max(np.abs(Gt @ force - F) / scale, initial=0.0))


def _mechanism(system, active, U, scale, st):
    """The set's residual mechanism of the load change (v, G v, max |G v|), or (None, None, 0) when the set carries
    it. v = W² (dF − G_Cᵀ df), the least-squares residual, measured as the certificate measures equilibrium; a v
    above ``carried_rtol`` is a mechanism only if it is closed on the set (G_C v = 0 to ``mechanism_rtol`` of
    max |G v|): the rounding of the Schur complement of a long border leaves residuals of 1e-11 that are no
    motion at all, and following one moves U by a gap over rounding. Such a v is computed again from a fresh
    factorisation of the set; still open there, it is rounding, accepted as carried when below ``residual_max``."""
    for attempt in range(2):
        v, Gv = system.mechanism(active, U)
        size = float(np.max(np.abs(v / system.w ** 2) / scale))
        if size <= st.carried_rtol:
            return None, None, 0.0
        gmax = float(np.max(np.abs(Gv)))
        if gmax > 0.0 and float(np.max(np.abs(Gv[active]), initial=0.0)) <= st.mechanism_rtol * gmax:
            return v, Gv, gmax
        system.stats["rounding_mechanisms"] = system.stats.get("rounding_mechanisms", 0) + 1
        if attempt == 0:
            system.rebase(active, U)
    if size <= st.residual_max:
        return None, None, 0.0
    raise SolverError(f"the residual mechanism of the path's set of {int(active.sum())} contacts is not closed on the "
                      f"set (residual {size:.2g}) even from a fresh factorisation: a solve lost its accuracy")


def settle(system, problem, active, U, t, F0, dF, scale, settings, report=None) -> Settled:
    """Pivot the set ``active`` (N,) bool, modified in place, and ``U`` (m,), modified in place, at ``t`` until the
    set is optimal for the loads just after t. ``F0``, ``dF``: the load at t = 0 and its change; ``scale``: the
    equilibrium scale per equation (the larger of the two ends'). Returns the forces at t and their rates."""
    st = settings
    G, h0 = problem.G, problem.h0
    Gt = system.Gt
    fs = float(np.max(scale[:problem.n_dof - problem.n_strain], initial=0.0)) or float(np.max(scale))
    hs = problem.gap_scale
    ftol = st.tie_rtol * fs
    Ft = F0 + t * dF
    pivots = degenerate = 0
    tie = bland = False
    while True:
        if pivots > st.max_event_pivots:
            raise SolverError(f"the load path did not settle at t = {t:.17g} after {pivots} pivots "
                              f"({degenerate} of zero length): raise PathSettings.max_event_pivots or report the sample")
        bland = bland or pivots >= st.bland_after
        v, Gv, gmax = _mechanism(system, active, U, scale, st)
        if v is not None:
            # a mechanism of the set takes the load change: follow it until an open contact closes
            gap = h0 - G @ U
            cand = np.nonzero(~active & (Gv > st.pivot_rtol * gmax))[0]
            if cand.size == 0:
                raise SolverError(f"no contact stops the mechanism at t = {t:.17g}: the load just after t is not "
                                  "carried (it leaves the cone of eq. 11), or a solve lost its accuracy")
            s = np.maximum(gap[cand], 0.0) / Gv[cand]
            smin = float(s.min())
            close = cand[s <= smin + st.gap_rtol * hs / gmax]
            tie = tie or close.size > 1
            j = int(close.min()) if bland else int(close[np.argmax(Gv[close])])
            if smin * gmax <= st.gap_rtol * hs:
                degenerate += 1
            U += smin * v
            active[j] = True
            pivots += 1
            if report:
                report(pivots, degenerate)
            continue
        for attempt in range(2):
            f = system.forces(active, U)
            ft = f[:, 0] + t * f[:, 1]
            df = f[:, 1]
            res = max(carried_residual(problem, Gt, ft, Ft, scale), carried_residual(problem, Gt, df, dF, scale))
            if res <= st.residual_max:
                break
            if attempt == 0:
                # the Schur complement of a long border has lost digits: the set's own factor decides
                system.stats["accuracy_rebases"] = system.stats.get("accuracy_rebases", 0) + 1
                system.rebase(active, U)
        if res > st.residual_max:
            raise SolverError(f"the load path's set of {int(active.sum())} contacts does not carry the load at "
                              f"t = {t:.17g} (residual {res:.2g}): a solve lost its accuracy")
        zero = active & (ft <= ftol)
        leaving = np.nonzero(zero & (df < -ftol))[0]
        if leaving.size:
            tie = tie or leaving.size > 1
            lv = int(leaving.min()) if bland else int(leaving[np.argmin(df[leaving])])
            active[lv] = False
            pivots += 1
            if report:
                report(pivots, degenerate)
            continue
        if st.drop_forceless:
            active &= ~(zero & (df <= ftol))
        return Settled(np.where(active, ft, 0.0), np.where(active, df, 0.0), pivots, degenerate, tie, bland)
