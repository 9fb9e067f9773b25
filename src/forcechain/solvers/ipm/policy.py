"""When the interior point offers an active set to the exact finish, and which sets it tries after a failure.

A set is offered once the iteration has *settled* (every contact decided by f/s far from 1, or μ below
``settle_mu``, or stalled below μ = 1e-8), or *early* (μ < ``early_mu`` with few contacts undecided, below
``early_max_unknowns`` unknowns only, and not after an early try has failed). An early set gets a quick
try (one choice of J, mending rounds on a budget of ``early_mending_iterations`` iterations' time) and a
thorough one if the iteration settles on it. When the certificate fails, the set widened by those
undecided contacts that close no self-stress with it (or by all of them, if few), then the distinct sets
of the last iterations with μ < ``history_mu`` are tried, newest first, each from its own iterate. Only a
set proved free of self-stress ends the iteration; one certified from the iterate alone is held until the
iteration ends.
"""
from __future__ import annotations

import numpy as np

from ..exact import ExactSolver
from ..finish import finish

__all__ = ["CandidateSets", "STOP", "GO_ON"]

#: What :meth:`CandidateSets.consider` tells the iteration besides a Solution (which ends it): go on, or stop.
GO_ON = "go on"
STOP = "stop"


class CandidateSets:
    """The candidate-set policy of one interior-point solve (its state across iterations)."""

    def __init__(self, problem, ne, scaled, traj, *, settings, tol, t0, version, warm, report):
        self.problem, self.ne, self.scaled, self.traj = problem, ne, scaled, traj
        self.settings, self.tol, self.t0, self.version, self.report = settings, tol, t0, version, report
        self.warm = warm
        st = settings
        self.early_on = ne.m < st.early_max_unknowns
        self.settle_mu = st.settle_mu if self.early_on else st.large_settle_mu
        self.attempts = 0
        self.first_fail = None      # the iteration of the first failed set at μ < 1e-12
        self.last_cand = None
        self.last_quick = False     # last_cand had only an early, quick try
        self.early_failed = False   # an early try has failed: the next sets wait for the iteration to settle
        self.last_msg = "iteration cap reached before the active set was clear"
        self.history = []           # (iteration, μ, set f/s > 1, f, U) of the last iterations with μ < history_mu
        self.tried = set()          # sets already certified in vain
        self.history_tried = False
        self.held = []              # a Solution certified from the iterate alone (exact_or_hold)

    # ------------------------------------------------------------------ bookkeeping
    def record(self, it: int, mu: float, ratio, f, U) -> None:
        """Keep the iterate's set in the history when μ < history_mu and it differs from the last one."""
        st = self.settings
        if mu < st.history_mu:
            now = ratio > 1.0
            if not self.history or not np.array_equal(self.history[-1][2], now):
                self.history.append((it, mu, now, f.copy(), U.copy()))
                del self.history[:-st.history_sets - 1]

    def exact_or_hold(self, sol) -> bool:
        """True for a Solution certified through an exact solve (``sol.exact``: on a set proved free of
        self-stress, or the least-norm point of a face that is not). One that only the iterate's own (f, U)
        certified is held, the iteration goes on, and it is returned only if no exact one follows (a pressure
        hexagon p = 40 was certified that way one iteration before its exact set)."""
        if not sol.success:
            return False
        if sol.exact:
            return True
        if not self.held:
            self.held.append(sol)
        return False

    def history_sets(self):
        return [(mask, f_h, U_h, f"that of iteration {it_h} (μ = {mu_h:.1e}) is used")
                for it_h, mu_h, mask, f_h, U_h in reversed(self.history)]

    def finish(self, it: int, f, U, what: str, **kw):
        """The shared finish of a set (the mask ``kw['active']``, or f > ACTIVE_RTOL·f_s) from the scaled f, U."""
        sc = self.scaled
        return finish(self.problem, force=f * sc.force_scale, U=U * sc.gap_scale, method="ipm", version=self.version,
                      what=what, t0=self.t0, iterations=it, tol=self.tol, trajectory=self.traj.arrays(),
                      repair=self.settings.repair, face=self.settings.face, **kw)

    def exact_solver(self, quick: bool = False) -> ExactSolver:
        ne, st = self.ne, self.settings
        return ExactSolver(self.problem, backend=ne.backend, quick=quick, disc_order=ne.disc_order,
                           settings=st.exact, pardiso=st.pardiso)

    def try_sets(self, alternatives, it: int, exact=None, budget=None):
        """Certify each set not tried yet, from its own iterate; the first Solution that passes, or None."""
        for mask, f_a, U_a, how in alternatives:
            if mask.tobytes() in self.tried:
                continue
            self.tried.add(mask.tobytes())
            sol_a = self.finish(it, np.where(mask, f_a, 0.0), U_a, f"interior point: the set of iteration {it} failed, "
                                f"{how}", active=mask, exact=exact, report=self.report, budget=budget)
            if self.exact_or_hold(sol_a):
                return sol_a
        return None

    # ------------------------------------------------------------------ the policy
    def consider(self, it: int, point, ratio, undecided: int):
        """After iteration ``it``: a certified Solution, or :data:`GO_ON` (iterate on), or :data:`STOP`."""
        st, traj = self.settings, self.traj
        f, U = point.f, point.U
        mu_now = traj.last("mu")
        stalled = len(traj) > 3 and mu_now > 0.5 * traj.last("mu", 4)
        early = (self.early_on and mu_now < st.early_mu and not self.early_failed
                 and undecided <= min(st.early_undecided * f.size, st.early_undecided_max))
        settled = undecided == 0 or mu_now < self.settle_mu or (stalled and mu_now < 1e-8)
        if not (settled or early):
            return GO_ON
        cand = ratio > 1.0
        # an early set tried quickly gets its thorough try once the iteration has settled on it (three walls
        # hexagons of the default campaign otherwise iterated on to after_fail_iterations)
        again = settled and self.last_quick
        if self.last_cand is not None and np.array_equal(cand, self.last_cand) and not again:
            if self.first_fail is None and mu_now < 1e-12:
                # converged onto a set that already failed (found at a larger μ): the count of
                # after_fail_iterations starts here too
                self.first_fail = it
            if settled and not self.history_tried:  # the same set, now settled: the earlier sets' turn
                self.history_tried = True
                sol_a = self.try_sets(self.history_sets(), it)
                if sol_a is not None:
                    return sol_a
            return GO_ON  # the same set already failed its certificate: iterate on
        self.attempts += 1
        self.last_cand, self.last_quick = cand, not settled
        sol = self._offer(it, f, U, ratio, cand, settled)
        if sol is not None:
            return sol
        if self.first_fail is None and mu_now < 1e-12:  # a set found early may just be premature
            self.first_fail = it
        return STOP if self.attempts >= 4 else GO_ON

    def _offer(self, it, f, U, ratio, cand, settled):
        """The set ``cand`` through the finish, then its widened set and the earlier sets; a Solution or None."""
        st = self.settings
        # before the iteration has settled: a quick try, its mending rounds on a budget (early_mending_iterations)
        budget = None if settled else st.early_mending_iterations * float(np.median(self.traj.seconds))
        warm = " (warm start)" if self.warm else ""
        with self.exact_solver(quick=not settled) as exact:  # cand's factor also serves its widened set
            sol = self.finish(it, np.where(cand, f, 0.0), U,
                              f"interior point{warm}: active set clear after {it} iterations", exact=exact,
                              report=self.report, budget=budget)
            if self.exact_or_hold(sol):
                return sol
            self.last_msg = sol.message
            self.tried.add(cand.tobytes())
            self.early_failed = self.early_failed or not settled
            # then the set widened by the undecided contacts: a weak structure the set misses is often among
            # them; only those that close no self-stress with the set join (ExactSolver.independent_extension,
            # through cand's kept factor), the rest of larger f/s first
            pool = np.nonzero((ratio > 1.0 / st.decide_ratio) & ~cand)[0]
            pool = pool[np.argsort(-ratio[pool], kind="stable")]
            join = exact.independent_extension(cand, pool) if pool.size else pool
            wide = cand.copy()
            if join.size:
                wide[join] = True
                sol_a = self.try_sets([(wide, f, U, f"widened by {join.size} of its {pool.size} undecided contact(s) "
                                                    f"(those independent of it)")], it, exact, budget)
                if sol_a is not None:
                    return sol_a
        alternatives = []
        if not join.size and 0 < pool.size <= st.widen_max_undecided:
            # without a kept factor: all the undecided contacts, if few
            wide[pool] = True
            alternatives = [(wide, f, U, f"widened by its {pool.size} undecided contact(s)")]
        if settled:
            # then the sets of the iterations before, newest first, each from its own iterate, but only once the
            # iteration has settled: after an early try the next iterations usually decide the undecided contacts
            self.history_tried = True
            alternatives += self.history_sets()
        return self.try_sets(alternatives, it)
