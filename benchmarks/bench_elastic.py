"""Elastic contacts: the interior point against the rigid one, a sweep over κ, and the choice of the reference.

Two parts, each measured in one run (the ratios compare numbers of the same run only):

* ``--size L``: on a periodic L×L cell (α = 0.01, seed 1, isotropic load) the rigid solve (``solve``, method
  auto), the elastic solve at each ``--kappas`` value (method ipm, cold), and one
  :func:`solve_stiffness_sweep` over ``--sweep`` levels; printed with their ratios to the rigid solve.
* ``--reference L``: Q2 of a periodic L×L cell at each κ handed whole to HiGHS's QP solver (an active-set
  method, capped at ``--highs-time-limit`` s) and to clarabel (an interior-point conic solver), with the
  forcechain interior point alongside.

    nice -n 5 python benchmarks/bench_elastic.py --size 112 --reference 20    # docs/benchmarks.md
"""
from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import forcechain as fc
from forcechain.solvers.elastic import solve_stiffness_sweep


def _cell(L):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fc.periodic_cell(L, L, alpha=0.01, seed=1)


def performance(L, kappas, sweep):
    s = _cell(L)
    p = fc.assemble(s, "periodic")
    t = time.perf_counter()
    r = fc.solve(p, progress=False).raise_for_status()
    rigid = time.perf_counter() - t
    print(f"| {L}×{L} (n = {L * L}) | rigid ({r.method}) | {rigid:.2f} | 1.00 | N*/N = {r.active_fraction:.4f} |")
    for k in kappas:
        t = time.perf_counter()
        e = fc.solve(fc.assemble(s, "periodic", stiffness=k), method="ipm", progress=False).raise_for_status()
        dt = time.perf_counter() - t
        print(f"| | κ = {k:g} (ipm) | {dt:.2f} | {dt / rigid:.2f} | N*/N = {e.active_fraction:.4f} |")
    ks = np.logspace(-2, 3, sweep)
    t = time.perf_counter()
    sols = solve_stiffness_sweep(p, ks, progress=False)
    dt = time.perf_counter() - t
    assert all(x.success for x in sols)
    print(f"| | sweep of {sweep} κ (10⁻² … 10³) | {dt:.2f} | {dt / rigid:.2f} | |")


def reference(L, kappas, limit):
    import clarabel  # noqa: F401
    import highspy
    from forcechain.solvers.ipm.state import ScaledProblem
    s = _cell(L)
    for k in kappas:
        p = fc.assemble(s, "periodic", stiffness=k)
        sc = ScaledProblem.of(p)
        kk = p.contact_stiffness * sc.gap_scale / sc.force_scale
        N, m = p.n_contacts, p.n_dof
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("time_limit", float(limit))
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = N, m
        lp.col_cost_ = sc.h0
        lp.col_lower_, lp.col_upper_ = np.zeros(N), np.full(N, highspy.kHighsInf)
        lp.row_lower_ = lp.row_upper_ = sc.F
        A = p.G.tocsc()  # Gᵀ f = F: rows of Gᵀ are the columns of G (CSC of G = CSR of Gᵀ)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
        lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = A.indptr, A.indices, A.data
        lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = N, m
        h.passModel(lp)
        h.passHessian(N, N, 0, np.arange(N + 1, dtype=np.int32), np.arange(N, dtype=np.int32), np.full(N, 1.0 / kk))
        t = time.perf_counter()
        h.run()
        th = time.perf_counter() - t
        status = h.modelStatusToString(h.getModelStatus())
        t = time.perf_counter()
        c = fc.solve(p, method="clarabel")
        tc = time.perf_counter() - t
        t = time.perf_counter()
        i = fc.solve(p, method="ipm", progress=False)
        ti = time.perf_counter() - t
        print(f"| {L}×{L} ({N} contacts) | κ = {k:g} | HiGHS QP: {th:.1f} s ({status}) | clarabel: {tc:.2f} s "
              f"({'certified' if c.success else 'failed'}) | ipm: {ti:.2f} s ({'certified' if i.success else 'failed'}) |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=None)
    ap.add_argument("--kappas", type=float, nargs="+", default=[1.0, 10.0, 1e3])
    ap.add_argument("--sweep", type=int, default=10)
    ap.add_argument("--reference", type=int, default=None)
    ap.add_argument("--reference-kappas", type=float, nargs="+", default=[1.0, 1e3, 1e6])
    ap.add_argument("--highs-time-limit", type=float, default=60.0)
    a = ap.parse_args()
    if a.size:
        print("| cell | solve | seconds | ratio to rigid | |\n|---|---|---|---|---|")
        performance(a.size, a.kappas, a.sweep)
    if a.reference:
        reference(a.reference, a.reference_kappas, a.highs_time_limit)


if __name__ == "__main__":
    main()
