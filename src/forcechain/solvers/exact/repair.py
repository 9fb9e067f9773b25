"""Mending an almost-right active set: the rounds of a primal–dual active-set method on top of the exact solve.

A method that identifies C from an approximate optimum can misjudge the few contacts whose force is far
below the typical one, or whose gap is far below the typical one; :func:`repair_rounds` iterates on the
set, one exact solve per round (a Schur-complement update of the failed set's kept factor where it can).
"""
from __future__ import annotations

import numpy as np

from ...solution import ACTIVE_RTOL
from ..settings import RepairSettings
from .lines import n_directions
from .solver import ExactSolver

__all__ = ["repair_rounds", "residual_mechanism", "closing_groups"]


def residual_mechanism(problem, active, res) -> np.ndarray:
    """The mechanism of C that the least-squares residual ``res = F − G_Cᵀ f`` stands for: ``v`` with
    ``G_C v = 0`` and ``F·v > 0``.

    The exact routes weight the dense strain equations (``bordered.strain_weights``): their least-squares forces
    make ``G_C W² res = 0``, not ``G_C res = 0``. The disc part of ``res`` is the mechanism's; its strain part
    is scaled by w² (~1/k), and taken unscaled it dominates ``G res`` with an affine rate, the same for every
    contact of a direction, whatever the set misses. So the strain part is fitted anew, as the least-squares
    solution of ``G_Cε v_ε = −G_Cd res_d`` (three unknowns), which is right whatever weights the route used.
    Measured on a periodic 112×112 set without a chain of 4 contacts: ``|G_C res| / |res|`` 0.99,
    ``|G_C v| / |v|`` 1.5e-10."""
    ns = problem.n_strain
    if not ns:
        return res
    md = problem.n_dof - ns
    Gc = problem.G[np.nonzero(active)[0]]
    Ge = Gc[:, md:].toarray()
    b = -(Gc[:, :md] @ res[:md])
    x = np.linalg.lstsq(Ge, b, rcond=None)[0]
    v = res.copy()
    v[md:] = x
    if float(problem.F @ v) < 0.0:
        v = -v
    return v




def closing_groups(problem, active, force, gap, rate, res, chain_max_length: int = 1024):
    """What can enter C along the residual mechanism, in the order it closes: ``(t, ptr, members)``.

    The ratio test of the primal simplex along the mechanism v (``rate = G v``) must not treat the discs
    that carry no force and no load as fixed (rattlers: v = 0 on them, as the residual is): they are free
    to move out of the way, so a contact between two of them, or from a held disc to one of them, never has
    to close. A free disc takes up force only where two held discs squeeze it along a lattice line: a
    straight chain a → r_1 → … → b of contacts of one direction (followed at most ``chain_max_length``
    contacts) closes as a whole, when its ``Σ gap``
    (which does not depend on where the free discs sit) is used up at the rate ``Σ rate``.

    Groups: each open contact between two held discs (held: a contact of C carrying force, a residual on
    the disc, or no degrees of freedom of its own: pinned and wall discs) with ``rate > 0``, and each
    such chain with ``Σ rate > 0``. Group g, by closing time ``t[g]`` ascending, has the contacts
    ``members[ptr[g]:ptr[g + 1]]``.

    Measured on sets without one straight chain of C* (2 to 5 contacts, 1e-4 to 1e-1 f_s; periodic
    112×112 under σ = (1, 1, 0) and (1.5, 0.5, 0), walls 60×60 under (1.6, 0.4, 0.2), pressure 80×80): the
    first round brought C* back in 40 of 42 cases and the second in the other 2; the former ratio test, on
    single contacts along r itself, failed in 22 of them and took 2–4 rounds in the others. On the 10⁶-disc
    interior point's set 14 of its former first 20 picks had a free disc at an end.
    """
    n = problem.sample.n_discs
    ci, cj = problem.contact_i, problem.contact_j
    cd = problem.contact_dir.astype(np.int64)
    dd = np.asarray(problem.disc_dof)
    carrying = active & (force > ACTIVE_RTOL * problem.force_scale)
    held = np.zeros(n, dtype=bool)
    held[ci[carrying]] = True
    held[cj[carrying]] = True
    has = dd >= 0
    disc_res = np.zeros(dd.shape)
    disc_res[has] = res[dd[has]]
    held |= ~has.all(axis=1) | (disc_res != 0.0).any(axis=1)
    is_open = ~active
    single = np.nonzero(is_open & held[ci] & held[cj] & (rate > 0))[0]
    # chains: from a held tail over a free head, walked along the line (all walkers at once) to a held disc; a
    # network without lattice labels has no straight lines to follow
    K = n_directions(problem)
    by = np.full((n, K + 1), -1, dtype=np.int64)
    by[ci, cd] = np.arange(problem.n_contacts)
    start = np.nonzero(is_open & held[ci] & ~held[cj])[0] if K else np.zeros(0, dtype=np.int64)
    g_sum, r_sum = gap[start].copy(), rate[start].copy()
    walker, cur = np.arange(start.size), start
    mem_w, mem_c, done = [walker], [cur], np.zeros(start.size, dtype=bool)
    for _ in range(chain_max_length):
        nxt = by[cj[cur], cd[cur]]
        go = nxt >= 0
        walker, nxt = walker[go], nxt[go]
        if walker.size == 0:
            break
        g_sum[walker] += gap[nxt]
        r_sum[walker] += rate[nxt]
        mem_w.append(walker)
        mem_c.append(nxt)
        end = held[cj[nxt]]
        done[walker[end]] = True
        walker, cur = walker[~end], nxt[~end]
    chain = done & (r_sum > 0)
    # one group per single contact, then one per chain; each member labelled by its group
    chain_group = np.cumsum(chain) - 1 + single.size
    mw, mc = np.concatenate(mem_w), np.concatenate(mem_c)
    keep = chain[mw]
    group = np.concatenate([np.arange(single.size), chain_group[mw[keep]]])
    contact = np.concatenate([single, mc[keep]])
    t = np.concatenate([np.maximum(gap[single], 1e-13 * problem.gap_scale) / rate[single],  # ties of closed
                        np.maximum(g_sum[chain], 1e-13 * problem.gap_scale) / r_sum[chain]])  # ones: fastest first
    order = np.argsort(t, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    by_rank = np.argsort(rank[group], kind="stable")  # a chain's contacts stay in their order along the line
    ptr = np.concatenate([[0], np.cumsum(np.bincount(rank[group], minlength=order.size))])
    return t[order], ptr, contact[by_rank]


def repair_rounds(problem, active, force, U, *, backend: str = "auto", exact: ExactSolver | None = None,
                  settings: RepairSettings | None = None):
    """Mend an active set that is almost right: yields ``(active, force, U, message)`` once per round.

    A method that identifies C from an approximate optimum can misjudge the few
    contacts whose force is far below the typical one (on a free boundary: short
    chains with f ~ 1e-6 f_s, below an interior-point method's resolution) or
    whose gap is far below the typical one. The exact solve on such a set then
    leaves a residual, and this function iterates on the set, one exact solve
    (one factorisation) per round, as a primal–dual active-set method does:

    * if equilibrium fails (the load is not carried by C, ``carried_rtol``), or
      holds within the tolerance but above rounding (``exact_rtol``) with
      nothing else to mend, what closes first along the mechanism left by C
      (that of the least-squares residual r, :func:`residual_mechanism`, moved
      along as in the ratio test of the primal simplex) enters C: single
      contacts between held discs and straight chains of free discs, each as
      one group (:func:`closing_groups`), 1, 2, 4, … groups a round (from
      ``first_take`` of the set's size on a large set);
    * if C carries the load (within ``carried_rtol``) and some of its contacts
      carry no force (none below −``carried_rtol``·f_s), those leave C, no
      force changing, and any overlaps are closed on U as below;
    * otherwise contacts of C with a force ≤ 0 leave C and contacts outside C
      with a negative gap (an interpenetration) enter it;
    * if all forces are positive and only gaps are negative, the set is right
      and U is not: U is not unique on C, and the overlapping contacts are
      closed as constraints on U alone (cumulatively over the rounds), the
      forces kept (when those closed in earlier rounds close a self-stress
      with C, the present ones alone). Measured on a walls hexagon p = 40: the
      right set, solved from an interior point's U, overlapped 24 open
      contacts by up to 9e-3 h_s; five such rounds certified it.

    ``force, U`` are the exact solution on ``active`` that failed its
    certificate. ``settings.rounds`` bounds the rounds that change C and
    ``settings.close_rounds`` those that close overlaps on U alone (a pressure block
    56×64 needed 4 and 5). The caller certifies each yielded solution and
    stops at the first that passes; the rounds end early when a set repeats,
    when nothing is left to change, when a set carries a self-stress, or, on a
    large set, when the contacts added have stopped reducing the equilibrium
    residual (``settings.stalls``).

    ``exact``: the :class:`ExactSolver` to use (the caller's, holding the factor of the set that failed, so
    that the rounds are Schur-complement updates of it); None: one of its own, freed when the rounds end.
    """
    if exact is None:
        with ExactSolver(problem, backend=backend) as own:
            yield from repair_rounds(problem, active, force, U, exact=own, settings=settings)
        return
    fs, hs = problem.force_scale, problem.gap_scale
    G, h0, F = problem.G, problem.h0, problem.F
    st = settings or RepairSettings()
    rounds, close_rounds = st.rounds, st.close_rounds
    eq_scale = problem.equilibrium_scale
    active = np.asarray(active, dtype=bool).copy()
    seen = {active.tobytes()}
    take = max(1, int(round(st.first_take * active.sum())))
    closing = None  # open contacts closed as constraints on U only (see below)
    prev_worst, stalls = np.inf, 0
    closed = 0  # rounds that closed overlaps on U alone, budgeted apart from those that change C
    for r in range(rounds + close_rounds):
        if r - closed >= rounds:
            return
        gap = h0 - G @ U
        res = F - G.T @ force
        worst = float(np.max(np.abs(res) / eq_scale, initial=0.0))
        forceless_out = f"contacts without force left out; active set mended in {r + 1} round(s)"
        # mend: "add" (ratio test), "swap" (drop forces ≤ 0, add overlaps) or "close" (U only)
        if worst > st.carried_rtol:
            mend = "add"
        else:
            neg = active & (force <= ACTIVE_RTOL * fs)
            pen = ~active & (gap < -1e-12 * hs)
            if neg.any() and float(force[neg].min()) >= -st.carried_rtol * fs:
                # C carries the load (within the tolerance) and its contacts without force carry none to within
                # it either: they leave C and no force changes. Swapping them for the overlapping contacts cycles
                # (the overlaps are U's motions along C's mechanisms, and a contact closed there carries no force
                # in its turn: at 10⁶ discs seven swap rounds never certified, seven close rounds did)
                active = active & ~neg
                force = np.where(neg, 0.0, force)
                neg = np.zeros_like(neg)
                if not pen.any():
                    yield active, force, U, forceless_out
                    continue
            if neg.any():  # a force below −carried_rtol·f_s: the set is wrong
                mend = "swap"
            elif pen.any():
                if closed >= close_rounds:
                    return
                mend = "close"
                closed += 1
            elif worst > st.exact_rtol:
                # within the tolerance but not rounding: a set missing weak contacts, whose residual the
                # certificate's stress test (eq. 3, a sum over the boundary) can see summed beyond it. The set
                # as it stands has been offered (it may certify); the ratio test goes on from it
                mend = "add"
            else:
                return  # nothing to mend: the failure is elsewhere
        if mend == "add":
            stalls = stalls + 1 if worst > st.progress * prev_worst else 0
            if stalls >= st.stalls and active.sum() > st.stall_min_contacts:
                return  # the added contacts do not take up the load: this set is not almost right
            prev_worst = worst
            pick = _first_to_close(problem, active, force, gap, res, take, st.chain_max_length)
            if pick is None:
                return
            take *= 2
            new = active.copy()
            new[pick] = True
        elif mend == "close":
            # the forces are right (equilibrium holds, all positive); only U overlaps open contacts. U is not
            # unique on C (its mechanisms: rattlers, sideways slides, floppy groups), and the minimum-norm
            # correction from the method's U moved a mechanism into a neighbour: close the overlapping contacts
            # too, as constraints on U alone (cumulatively, so that a mended overlap stays mended), keep f
            closed_now = _close_on_U(exact, active, closing, pen, U)
            if closed_now is None:
                return  # the overlapping contacts cannot all be closed with C (a self-stress): give up
            closing, U, msg = closed_now
            yield active, force, U, (f"{msg} for U on C and {int(closing.sum())} overlapping contact(s); "
                                     f"active set mended in {r + 1} round(s)")
            continue
        else:
            new = (active & ~neg) | pen
        key = new.tobytes()
        if key in seen:
            return
        seen.add(key)
        f1, U1, msg = exact(new, U)
        if f1 is None:
            return
        active, force, U = new, f1, U1
        yield active, force, U, f"{msg}; active set mended in {r + 1} round(s)"


def _first_to_close(problem, active, force, gap, res, take: int, chain_max_length: int):
    """The contacts of the first ``take`` groups that close along the residual mechanism, or None.

    The load is not carried: the least-squares residual r = F − G_Cᵀ f stands for a mechanism v of C
    (G_C v = 0) along which the load does work F·v > 0. The primal simplex ratio test along it names what
    closes first and so must take up force, the first of t = gap / (G v) over G v > 0, for single contacts
    between held discs and for straight chains of free discs as a whole (:func:`closing_groups`)."""
    rate = problem.G @ residual_mechanism(problem, active, res)
    t_close, ptr, members = closing_groups(problem, active, force, gap, rate, res, chain_max_length)
    if t_close.size == 0:
        return None
    return members[:ptr[min(take, t_close.size)]]


def _close_on_U(exact, active, closing, pen, U):
    """Close the overlapping contacts ``pen`` (with those closed in earlier rounds, ``closing``) as constraints
    on U alone, C and its forces kept: ``(closing, U, message)``, or None when they close a self-stress with C.

    When those closed before close a self-stress with C and the present overlaps, the present ones alone are
    closed (a pressure hexagon of 9 rings needed it in its third round)."""
    closing = pen if closing is None else closing | pen
    f_closing, U1, msg = exact(active | closing, U)
    if f_closing is None and (closing & ~pen).any():
        closing = pen
        f_closing, U1, msg = exact(active | closing, U)
    if f_closing is None:
        return None
    return closing, U1, msg
