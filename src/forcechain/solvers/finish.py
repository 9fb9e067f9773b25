"""The ending every method shares: active set by force, exact isostatic solve, mending, the optimal face,
certificate.

A method (HiGHS, the interior point, the viscous dynamics) hands over its approximate optimum (f0, U0).
:func:`finish` reads the active set ``f0 > ACTIVE_RTOL · f_s`` (or takes the caller's), solves the
equilibrium exactly on it (:class:`~forcechain.solvers.exact.ExactSolver`), mends it if the certificate
fails (:func:`~forcechain.solvers.exact.repair_rounds`), decides whether the forces and the strain are unique
and, where the forces are not, returns the forces of least norm on the optimal face, the same point whatever
the method (:func:`~forcechain.solvers.exact.uniqueness.examine`; docs/theory.md, "When the answer is not
unique"). The :class:`~forcechain.solution.Solution`'s ``status`` is the certificate's; ``exact`` says
whether its forces come from an exact solve (False: the method's own iterate, certified as it is).
Data flow is one way: methods → finish → exact → linalg.
"""
from __future__ import annotations

import contextlib
import time

import numpy as np

from ..certificate import CERTIFICATE_TOL, certify
from ..solution import ACTIVE_RTOL, Solution
from .exact import ExactSolver, repair_rounds
from .exact.uniqueness import Uniqueness, examine, not_examined
from .settings import FaceSettings, RepairSettings

__all__ = ["finish", "without_forceless"]


def without_forceless(problem, active, force):
    """``(active, force, k)`` with the k closed contacts that carry no force (≤ ACTIVE_RTOL·f_s) left out.

    A closed contact without force (a contact to a rattler, say, that the method's U closed) is not active: it
    leaves the set, its force 0. No residual changes, and the set stays free of self-stress (the default campaign
    had such contacts of 4e-19, −1.5e-18 and 2.6e-18 f_s)."""
    forceless = active & (force <= ACTIVE_RTOL * problem.force_scale)
    if not forceless.any():
        return active, force, 0
    return active & ~forceless, np.where(forceless, 0.0, force), int(forceless.sum())


def finish(problem, *, force, U, method: str, version: str, what: str, t0: float, iterations: int,
           tol: float = CERTIFICATE_TOL, trajectory=None, active=None, exact: ExactSolver | None = None,
           report=None, budget: float | None = None, repair: RepairSettings | None = None,
           face: FaceSettings | None = None) -> Solution:
    """The certified :class:`Solution` of ``problem`` from a method's approximate optimum.

    Parameters (keyword-only)
    -------------------------
    force, U : the method's approximate forces (N,) and displacements (m,).
    method, version : the method's name and version string (recorded in the Solution).
    what : how the method got here (the message's first part, e.g. "HiGHS optimal").
    t0 : the method's start (``time.perf_counter()``), for ``solve_seconds``; iterations : its count.
    tol : the certificate's tolerance; trajectory : the method's record (dict of arrays) or None.
    active : the set to solve on (N,) bool, instead of ``force > ACTIVE_RTOL · f_s``.
    exact : the caller's :class:`ExactSolver` (kept open, with the factor it holds), else one of its own.
    report : called with a short status string before the exact solve and before each mending round (a
        progress bar's postfix).
    budget : seconds the mending rounds may take (no round is started after; None: no limit).
    repair : the mending rounds' :class:`~forcechain.solvers.settings.RepairSettings`.
    face : the optimal face's :class:`~forcechain.solvers.settings.FaceSettings`.

    The exact solution is kept when it certifies; otherwise the set is mended by :func:`repair_rounds`;
    otherwise (unless the exact solver is a quick one) the forces of least norm on the face of the method's
    closed contacts are tried (:func:`~forcechain.solvers.exact.uniqueness.examine`: a set with self-stresses
    has no exact solve of its own); otherwise an exact solve certified although its set carries the load only
    to a residual above ``RepairSettings.exact_rtol`` (held meanwhile), or else the method's own (force, U), is
    certified with ``exact`` False
    and, if that fails too, the result is marked failed. Every exact answer is examined for uniqueness, and
    one whose forces are not unique is replaced by the least-norm point of its face. Closed contacts without
    force leave every set before it is certified (:func:`without_forceless`).
    """
    f0, U0 = force, U
    fs = problem.force_scale
    rp = repair or RepairSettings()
    held = []  # a certified answer that is not exact, returned if no exact one follows
    active = f0 > ACTIVE_RTOL * fs if active is None else np.asarray(active, dtype=bool)
    report = report or (lambda status: None)

    def solution(a, f, U_, status, message, cert, uq: Uniqueness, is_exact: bool):
        return Solution(problem, f, U_, a, method, status, message, cert, time.perf_counter() - t0, iterations,
                        version, trajectory, is_exact, uq.forces_unique, uq.n_self_stresses, uq.strain_unique,
                        uq.strain_range, uq.note, uq.strain_pending)

    def exact_solution(a, f, U_, how):
        """(Solution or None, certificate) of an exact solve's answer, its closed contacts without force left
        out, examined for uniqueness (the least-norm point of its face if its forces are not unique)."""
        a, f, k = without_forceless(problem, a, f)
        # the route proved the set free of self-stress (a subset of it, without its forceless contacts, too),
        # or it did not (SuperLU): then the face decides
        proved = exact.proved
        cert = certify(problem, f, U_, a, tol, self_stress_free=True if proved else None)
        if not cert.ok:
            return None, cert
        left = f" ({k} closed contact(s) without force left out)" if k else ""
        if cert.equilibrium > rp.exact_rtol:
            # least-squares forces of a set that carries the load only to within the tolerance: not an exact
            # answer; held while the mending rounds and the face look for one
            if not held:
                held.append(solution(a, f, U_, "optimal", (
                    f"{what}; {how}{left}; certified, but the set carries the load only to a residual of "
                    f"{cert.equilibrium:.2g} (not rounding: above RepairSettings.exact_rtol = {rp.exact_rtol:g})"),
                    cert, not_examined("not decided: the forces are the least-squares forces of a set that does not "
                                       "carry the load exactly, not an exact solve"), False))
            return None, cert
        if face is not None and not face.examine:
            return solution(a, f, U_, "optimal", f"{what}; {how}{left}; certified", cert,
                            not_examined("not examined (FaceSettings.examine False)"), True), cert
        report("examining the optimal face")
        ex = examine(problem, f, U_, a, exact=exact, proved=proved, settings=face, pardiso=exact.pardiso)
        if ex is None:
            uq = not_examined("forces not decided: the active set closes a self-stress with other closed contacts, "
                              "and the least-norm point of the face could not be computed")
        elif ex.moved:
            cert2 = certify(problem, ex.force, ex.U, ex.active, tol,
                            self_stress_free=None if ex.uniqueness.n_self_stresses is None
                            else ex.uniqueness.n_self_stresses == 0)
            if cert2.ok:
                return solution(ex.active, ex.force, ex.U, "optimal", f"{what}; {how}{left}; then {ex.how}; certified",
                                cert2, ex.uniqueness, True), cert2
            uq = not_examined(f"forces not unique, but the least-norm point of the face failed its certificate "
                              f"(worst residual {cert2.worst:.2g}): the exact solve's point is returned")
            uq = Uniqueness(False, ex.uniqueness.n_self_stresses, None, None, uq.note)
        else:
            uq = ex.uniqueness
        return solution(a, f, U_, "optimal", f"{what}; {how}{left}; certified", cert, uq, True), cert

    def face_solution(f_start, U_start):
        """The least-norm point of the face of the method's closed contacts, certified, or None."""
        report("the least-norm forces of the optimal face")
        ex = examine(problem, f_start, U_start, active, exact=exact, proved=False, settings=face, pardiso=exact.pardiso)
        if ex is None:
            return None
        n_ss = ex.uniqueness.n_self_stresses
        cert = certify(problem, ex.force, ex.U, ex.active, tol, self_stress_free=None if n_ss is None else n_ss == 0)
        if not cert.ok:
            return None
        return solution(ex.active, ex.force, ex.U, "optimal", f"{what}; {msg}; then {ex.how}; certified", cert,
                        ex.uniqueness, True)
    with contextlib.nullcontext(exact) if exact is not None else ExactSolver(problem) as exact:
        # the factor of this set serves the mending rounds
        report(f"exact solve on {int(active.sum())} contacts")
        f1, U1, msg = exact(active, U0)
        deadline = None if budget is None else time.perf_counter() + budget
        if f1 is not None:
            sol, cert = exact_solution(active, f1, U1, msg)
            if sol is not None:
                return sol
            stopped = budget is not None and budget <= 0
            rounds = () if stopped else repair_rounds(problem, active, f1, U1, exact=exact, settings=repair)
            if not stopped:
                report(f"mending the set (worst residual {cert.worst:.1e})")
            r = 0
            for r, (a2, f2, U2, msg2) in enumerate(rounds, 1):
                sol, cert2 = exact_solution(a2, f2, U2, msg2)
                if sol is not None:
                    return sol
                stopped = deadline is not None and time.perf_counter() > deadline
                if stopped:
                    break
                report(f"mending round {r + 1} (worst residual {cert2.worst:.1e})")
            if stopped:
                msg += f"; mending stopped after {r} round(s), its budget of {budget:.3g} s spent"
        if not exact.quick and not (budget is not None and budget <= 0):
            sol = face_solution(f0, U0)
            if sol is not None:
                return sol
    if held:
        return held[0]
    cert0 = certify(problem, f0, U0, active, tol)
    if cert0.ok:
        return solution(active, f0, U0, "optimal", f"{what}; certified ({msg} not used)", cert0,
                        not_examined("not decided: the forces are the method's own iterate, not an exact solve"), False)
    if f1 is not None:
        cert0 = certify(problem, f1, U1, active, tol)
        f0, U0 = f1, U1
    return solution(active, f0, U0, "failed",
                    f"{what} but certificate fails (worst residual {cert0.worst:.3g} > {tol:g}; {msg})", cert0,
                    not_examined("not decided: not certified"), False)
