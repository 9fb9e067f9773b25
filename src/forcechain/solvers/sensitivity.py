"""The range of a strain component over the optimal face by re-solves: LP sensitivity (docs/theory.md, "When the
answer is not unique").

The dual LP is ``max F·U`` over ``{G U ≤ h0}``; its optimal face is ``Φ = {U : G U ≤ h0, G_B U = h0_B}`` (B the
support of any optimal forces). The load ``F̃ = G_Bᵀ f̃`` of uniform forces f̃ = f_s on B has the same optimal
face (:func:`face_load`). For a component with gradient c (``strain = cᵀ U``), an optimal U(δ) under the load
``F̃ + δ c`` (δ > 0) that lies on Φ maximises c·U over Φ: for U' on it, ``(F̃ + δc)·U' ≤ (F̃ + δc)·U(δ)`` and
``F̃·U' = F̃·U(δ)``. With −δ: the minimum. Each end costs one solve of a problem that differs from the original in
its load only; where U(δ) is off Φ, δ was beyond the first breakpoint of the value function: it is divided by 10
and the problem solved again.

:func:`strain_by_resolves` runs after a method returns (the front door calls it, with a callable that solves a
problem by the same method without examining its face), for the components that
:func:`~forcechain.solvers.exact.uniqueness.examine` left pending: those whose range the LPs on a region of
discs would have needed more than ``FaceSettings.range_max_discs`` discs for (a periodic cell's strain moves
every contact), or all under ``FaceSettings.range_method = "resolve"``.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..solution import strain_gradient, strain_names
from .exact.uniqueness import PENDING
from .settings import FaceSettings

__all__ = ["strain_by_resolves", "perturbed_problem", "face_load"]


def perturbed_problem(problem, F):
    """``problem`` under the load ``F`` (m,), all else the same (G, h0, the scales of gaps and forces).

    What the load changes goes with it: the difference ``F − problem.F`` on the particles is an extra load on them
    (``Problem.extra_load``), so that the certificate's eq. 3 is checked against ``F_ε / V`` where the strain is a
    degree of freedom (the strain rows of ``Gᵀ f = F`` are eq. 3 times V) and not against the imposed stress
    under the pressure or walls BC, which no longer balances the load; the lattice's direction forces stay (the
    interior point's uniform start only)."""
    F = np.array(F, dtype=np.float64)
    F.setflags(write=False)
    n, d = problem.disc_dof.shape
    load = np.zeros((n, d))
    free = problem.disc_dof >= 0
    load[free] = (F - problem.F)[problem.disc_dof[free]]
    if problem.extra_load is not None:
        load += problem.extra_load
    load.setflags(write=False)
    return dataclasses.replace(problem, F=F, extra_load=load)


def face_load(problem, support):
    """``(F̃, f̃)``: f̃ = f_s on every contact of ``support`` (B), 0 elsewhere, and its load ``F̃ = Gᵀ f̃``.

    For f̃ > 0 exactly on B, ``F̃·U = f̃·G U ≤ f̃·h0`` on the feasible set with equality iff ``G_B U = h0_B``: the
    optimal face of F̃ is the face of F (which holds U*), and the re-solves move F̃, not F. The first breakpoint
    of W(F̃ + δc) is then not set by the smallest forces of B (f_l/|y_l| at F: 1e-5 of |F|∞ was already past it
    on a pressure hexagon p = 58, and the interior point could not resolve the new forces of 1e-6)."""
    f = np.where(np.asarray(support, dtype=bool), problem.force_scale, 0.0)
    return np.asarray(problem.G.T @ f), f


def _end(problem, sol, c, sign: float, load, resolve, st: FaceSettings):
    """(c·U at the end ``sign`` of the face, |dual bound − c·U| in units of h_s/a, solves) or a reason (str).

    ``load`` = (F̃, f̃) of :func:`face_load`. An end is accepted when the re-solve under F̃ + δc is certified and
    exact (an exact solve on its active set: optimal at rounding), its U closes every contact of B
    (FaceSettings.closed_rtol), and the dual bound ``h0·(f(δ) − f̃)/δ`` of the face's LP (docs/theory.md, "When
    the answer is not unique") agrees with ``c·U(δ)`` below FaceSettings.range_unique_rtol · h_s/a."""
    B = np.asarray(sol.active, dtype=bool)
    Ft, ft = load
    hs, unit = problem.gap_scale, problem.gap_scale / problem.length_scale
    delta = sign * st.resolve_step * float(np.abs(Ft).max()) / max(float(np.abs(c).max()), 1e-300)
    why = ""
    for k in range(1, st.resolve_rounds + 1):
        got = resolve(perturbed_problem(problem, Ft + delta * c), (ft, sol.U))
        if not (got.success and got.exact):
            why = f"the re-solve at δ = {delta:.3g} is not {'exact' if got.success else 'certified'} ({got.message})"
        else:
            # on the face: every contact of B is closed at U(δ) (U(δ) is feasible: its certificate says so)
            off = float(np.abs(problem.h0[B] - problem.G[B] @ got.U).max(initial=0.0)) / hs
            value = float(c @ got.U)
            gap = abs(float(problem.h0 @ (got.force - ft)) / delta - value) / unit
            if off <= st.closed_rtol and gap <= st.range_unique_rtol:
                return value, gap, k
            why = (f"at δ = {delta:.3g} the re-solve's U opens a contact of the face by {off:.2g} h_s"
                   if off > st.closed_rtol else
                   f"at δ = {delta:.3g} the face's dual bound and c·U(δ) differ by {gap:.2g} h_s/a")
        delta /= 10.0
    return f"{why}, after FaceSettings.resolve_rounds = {st.resolve_rounds} re-solve(s)"


def strain_by_resolves(problem, sol, resolve, settings: FaceSettings | None = None):
    """``sol`` with the range of its pending strain components (``sol.strain_pending``) computed by re-solves,
    and ``strain_unique``, ``strain_range``, ``uniqueness`` and ``solve_seconds`` (their time added) to match.

    ``resolve(problem', start)`` solves ``problem'`` (the face's load moved along a gradient) by the method that
    solved ``sol``, without examining its face; ``start`` = (f̃, U*), the optimum of the unmoved face load. Above
    ``FaceSettings.resolve_max_discs`` discs nothing is solved: the range stays None, the note naming the field. Two solves per pending component where the first δ is within
    the value function's first piece; each failure divides δ by 10, at most ``resolve_rounds`` solves an end."""
    st = settings or FaceSettings()
    pending = np.asarray(sol.strain_pending, dtype=bool)
    # the note is "<forces>; <strain>", the strain part starting with PENDING; either part may hold "; " itself
    note = sol.uniqueness
    at = 0 if note.startswith(PENDING) else note.find(f"; {PENDING}")
    head, tail = (note[:at], note[at:].removeprefix("; ")) if at >= 0 else (note, "")
    names = strain_names(problem.dimension)
    free = ", ".join(n for n, p in zip(names, pending) if p)
    key = "the region LPs not used: "
    why = key + tail.split(key, 1)[1][:-1] if key in tail else "the region LPs not used"

    def done(unique, rng, strain_note, seconds=0.0):
        note = f"{head}; {strain_note}" if head else strain_note
        return dataclasses.replace(sol, strain_unique=unique, strain_range=rng, uniqueness=note, strain_pending=None,
                                   solve_seconds=sol.solve_seconds + seconds)

    n = problem.disc_dof.shape[0]
    undecided = "strain not unique" if sol.strain_unique is False else "strain not decided"
    if n > st.resolve_max_discs:
        return done(sol.strain_unique, None, (
            f"{undecided} ({free} outside the row space of the active set; its range not computed: {why}, and its "
            f"re-solves are off above FaceSettings.resolve_max_discs = {st.resolve_max_discs} discs ({n} here): "
            f"raise it for two more solves per component)"))
    t0 = time.perf_counter()
    grad = strain_gradient(problem)
    strain = grad.T @ sol.U
    rng = np.column_stack([strain, strain])
    parts, solves, worst = [], 0, 0.0
    load = face_load(problem, sol.active)
    for j in np.nonzero(pending)[0]:
        ends = []
        for sign in (1.0, -1.0):
            got = _end(problem, sol, grad[:, j], sign, load, resolve, st)
            if isinstance(got, str):
                return done(sol.strain_unique, None, f"{undecided} ({free} outside the row space of the active set; "
                                                     f"its range not computed: {why}; the re-solves failed: {got})",
                            time.perf_counter() - t0)
            ends.append(got[0])
            worst = max(worst, got[1])
            solves += got[2]
        # U* is on the face: its strain lies in the range (the ends' rounding aside)
        rng[j] = [min(ends[1], strain[j]), max(ends[0], strain[j])]
        parts.append(f"{names[j]} over {rng[j, 1] - rng[j, 0]:.3g}")
    seconds = time.perf_counter() - t0
    how = (f"{', '.join(parts)}, by {solves} re-solve(s) with the face's load moved along the gradient (δ = "
           f"{st.resolve_step:g} |F̃|∞/|c|∞ first; the face's dual bound within {worst:.2g} h_s/a), {seconds:.3g} s; "
           f"{why}")
    width = rng[:, 1] - rng[:, 0]
    wide = width > st.range_unique_rtol * problem.gap_scale / problem.length_scale
    if not wide.any():
        return done(True, np.column_stack([strain, strain]), (
            "strain unique (the range over the optimal face of the components outside the row space of the active "
            f"set is below FaceSettings.range_unique_rtol: {how})"), seconds)
    wide_names = ", ".join(n for n, w in zip(names, wide) if w)
    return done(False, rng, f"strain not unique ({wide_names} free on the face: {how})", seconds)
