"""The strain's range over the optimal face: re-solves (LP sensitivity) against the solve, and the region LPs.

For each case the sample is solved three times in this run, by ``forcechain.solve`` (auto):
``face={"range_method": "resolve", "resolve_max_discs": 0}`` (the solve alone: the face examined, the range left
undone), ``face={"range_method": "resolve"}`` (the same plus its re-solves) and, up to ``--region-max`` discs,
``face={"range_method": "region", "range_max_discs": 10**9}`` (the LPs on a region of discs). Printed: a Markdown
table of the seconds, the re-solves' count and their cost as a ratio of the solve, and the largest difference of
the two methods' ranges (in units of α). Ratios compare numbers measured in this run only.

    python benchmarks/bench_strain_range.py                 # the cases of docs/benchmarks.md, "face.resolve_max_discs"
    python benchmarks/bench_strain_range.py --large         # and the pressure hexagon p = 183 (10⁵ discs)
"""
from __future__ import annotations

import argparse
import platform
import time
import warnings

import numpy as np

#: (label, builder arguments): periodic cells under (1.5, 0.5, 0) whose ε12 is free, pressure hexagons under
#: (1, 1, 0) (every component free).
CASES = [("periodic 30×34 seed 4", ("periodic", (30, 34), 4, (1.5, 0.5, 0.0))),
         ("periodic 50×58 seed 1", ("periodic", (50, 58), 1, (1.5, 0.5, 0.0))),
         ("pressure hexagon p = 30 seed 0", ("pressure", 30, 0, (1.0, 1.0, 0.0))),
         ("pressure hexagon p = 58 seed 0", ("pressure", 58, 0, (1.0, 1.0, 0.0)))]
LARGE = [("pressure hexagon p = 183 seed 0", ("pressure", 183, 0, (1.0, 1.0, 0.0)))]


def _problem(bc, size, seed, stress):
    import forcechain as fc
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sample = fc.periodic_cell(*size, seed=seed) if bc == "periodic" else fc.hexagon(size, seed=seed)
        return fc.assemble(sample, bc, stress)


def _timed(problem, face):
    import forcechain as fc
    t = time.perf_counter()
    sol = fc.solve(problem, progress=False, face=face)
    return sol, time.perf_counter() - t


def run(case, region_max):
    label, (bc, size, seed, stress) = case
    p = _problem(bc, size, seed, stress)
    alpha = 0.01
    base, t_base = _timed(p, {"range_method": "resolve", "resolve_max_discs": 0})
    full, t_full = _timed(p, {"range_method": "resolve"})
    n_resolves = int(full.uniqueness.split(" re-solve(s)")[0].rsplit("by ", 1)[1]) if "re-solve(s)" in full.uniqueness \
        else 0
    row = {"case": label, "discs": int(p.disc_dof.shape[0]), "solve": t_base, "with": t_full,
           "resolves": n_resolves, "ok": bool(base.success and full.success and full.strain_range is not None)}
    row["per"] = (t_full - t_base) / max(n_resolves, 1)
    if p.disc_dof.shape[0] <= region_max:
        reg, t_reg = _timed(p, {"range_method": "region", "range_max_discs": 10**9})
        row["region"] = t_reg - t_base
        if reg.strain_range is not None and full.strain_range is not None:
            row["diff"] = float(np.abs(np.asarray(reg.strain_range) - full.strain_range).max()) / alpha
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--large", action="store_true", help="add the pressure hexagon p = 183 (10⁵ discs)")
    ap.add_argument("--region-max", type=int, default=15_000, help="run the region LPs up to this many discs")
    args = ap.parse_args()
    print(f"# strain range by re-solves; {platform.node()}, {platform.processor() or platform.machine()}")
    print("| case | discs | solve (s) | with re-solves (s) | re-solves | s per re-solve | per re-solve / solve | "
          "region LPs (s) | max diff (α) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for case in CASES + (LARGE if args.large else []):
        r = run(case, args.region_max)
        reg = f"{r['region']:.2f}" if "region" in r else "—"
        diff = f"{r['diff']:.1e}" if "diff" in r else "—"
        print(f"| {r['case']} | {r['discs']} | {r['solve']:.2f} | {r['with']:.2f} | {r['resolves']} | {r['per']:.2f} | "
              f"{r['per'] / r['solve']:.2f} | {reg} | {diff} |{'' if r['ok'] else ' (not computed)'}", flush=True)


if __name__ == "__main__":
    main()
