"""Responses to every disc of a pile's top row against one cold solve, measured in the same run.

For a hexagon with P discs per edge (α = 0.01, seed 1, isotropic stress) under ``--bc`` (default pile):

* ``solve``    — ``forcechain.solve(problem)``, cold, solved and certified (the baseline);
* ``factor``   — ``LinearResponse.from_solution``: the bordered LDLᵀ of the active network (the factor every
  response reuses);
* ``respond``  — the linear responses to a unit downward force on every free disc of the top ``--rows`` rows
  (one blocked solve through the factor, certified; loads the network cannot carry are marked, not raised);
* ``single``   — the same loads one call each (the cost of not batching), on the first ``--single`` of them.

Printed: a Markdown table of seconds and ratios to the cold solve (same run), and the count of loads carried.

    python benchmarks/bench_response.py --p 183            # 10⁵ discs, the issue's target (< 5× one solve)
    python benchmarks/bench_response.py --p 60 --rows 3
"""
from __future__ import annotations

import argparse
import platform
import time
import warnings

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--p", type=int, default=183, help="hexagon edge (n = 3p(p−1)+1 discs; default 183: 10⁵)")
    ap.add_argument("--bc", default="pile", choices=["pile", "box", "walls"])
    ap.add_argument("--rows", type=int, default=1, help="top rows of free discs loaded (default 1)")
    ap.add_argument("--single", type=int, default=20, help="loads timed one call each (default 20)")
    args = ap.parse_args(argv)

    import forcechain as fc
    from forcechain.greens import LinearResponse

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        problem = fc.assemble(fc.hexagon(args.p, alpha=0.01, seed=1), args.bc, (1.0, 1.0, 0.0))
    n = problem.disc_dof.shape[0]
    t = time.perf_counter()
    sol = fc.solve(problem, progress=False)
    t_solve = time.perf_counter() - t
    assert sol.success, sol.message
    free = np.nonzero((problem.disc_dof >= 0).any(axis=1))[0]
    y = problem.sample.x[free, 1]
    levels = np.unique(np.round(y, 9))[::-1][:args.rows]
    discs = free[np.isin(np.round(y, 9), levels)]
    t = time.perf_counter()
    op = LinearResponse.from_solution(sol)
    t_factor = time.perf_counter() - t
    t = time.perf_counter()
    batch = op(discs, (0.0, -1.0), strict=False)
    t_respond = time.perf_counter() - t
    some = discs[:args.single]
    t = time.perf_counter()
    for d in some:
        op(int(d), (0.0, -1.0), strict=False)
    t_single = (time.perf_counter() - t) / max(some.size, 1)
    op.close()
    print(f"hexagon p={args.p} ({n} discs), bc {args.bc}: {sol.n_active} active contacts, {problem.n_dof} dofs; "
          f"{discs.size} loads (top {args.rows} row(s)), {int(batch.carried.sum())} carried; "
          f"{platform.node()}, {platform.processor() or platform.machine()}")
    print("| step | seconds | / cold solve |\n|---|---|---|")
    for name, s in (("solve (cold)", t_solve), ("factor", t_factor), (f"respond ({discs.size} loads)", t_respond),
                    ("factor + respond", t_factor + t_respond), ("one load, one call", t_single),
                    (f"{discs.size} loads one call each (extrapolated)", t_factor + t_single * discs.size)):
        print(f"| {name} | {s:.3f} | {s / t_solve:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
