"""Load paths beside cold solves, on the same sample, in the same run (docs/theory.md, "Load paths").

For each periodic NX × NX cell (α = 0.01, seed given): one cold ``ipm`` solve at σ = (1, 1, 0); the whole load path
r = σ11/σ22 = 1 → 3 at fixed pressure (σ11 + σ22 = 2) by ``forcechain.load_path`` (its cold start by ipm
included); the paper's seven biaxial loads by ``solve_load_sweep`` (warm ipm) and by ``method="path"`` (one path
from r = 0.361 to 10 read off at the seven). Prints wall seconds, the ratios to the cold solve, events and events
per second, pivots, factorisations, and whether every interval is certified. Nothing is averaged over repeats.

    nice -n 5 python benchmarks/bench_path.py --sizes 32 50
    nice -n 5 python benchmarks/bench_path.py --sizes 112 --no-sweep
"""
from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import forcechain as fc
from forcechain.published import BIAXIAL_RATIOS


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def run(n, seed, sweep, cold_method):
    sample = fc.periodic_cell(n, n, alpha=0.01, seed=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        problem = fc.assemble(sample, "periodic", (1.0, 1.0, 0.0))
    cold, t_cold = _timed(lambda: fc.solve(problem, method="ipm", progress=False))
    a, b = fc.biaxial_stresses([1.0, 3.0])
    path, t_path = _timed(lambda: fc.load_path(sample, "periodic", a, b, method=cold_method, progress=False))
    rows = [(sample.n_discs, "cold ipm", t_cold, 1.0, f"{cold.iterations} iterations, certified {cold.success}"),
            (sample.n_discs, "path r = 1 → 3", t_path, t_path / t_cold,
             f"{path.n_events} events ({path.n_events / t_path:.1f}/s), {path.stats['pivots']} pivots, "
             f"{path.stats['factorisations']} factorisations, certified {path.certified}")]
    if sweep:
        stresses = fc.biaxial_stresses(BIAXIAL_RATIOS)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sw, t_sw = _timed(lambda: fc.solve_load_sweep(sample, "periodic", stresses, progress=False))
            sp, t_sp = _timed(lambda: fc.solve_load_sweep(sample, "periodic", stresses, method="path"))
        same = all((x.active == y.active).all() for x, y in zip(sw, sp))
        rows.append((sample.n_discs, "sweep of 7, warm ipm", t_sw, t_sw / t_cold,
                     f"all certified {all(s.success for s in sw)}"))
        rows.append((sample.n_discs, "sweep of 7 on one path", t_sp, t_sp / t_cold,
                     f"all certified {all(s.success for s in sp)}, same active sets as ipm {same}"))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 50])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-sweep", dest="sweep", action="store_false")
    ap.add_argument("--cold-method", default="ipm")
    args = ap.parse_args(argv)
    print(f"forcechain {fc.__version__}, python {platform.python_version()}, {os.cpu_count()} cores")
    print("| n | what | seconds | × cold ipm | notes |")
    print("|---|---|---|---|---|")
    for n in args.sizes:
        for row in run(n, args.seed, args.sweep, args.cold_method):
            print(f"| {row[0]} | {row[1]} | {row[2]:.2f} | {row[3]:.2f} | {row[4]} |", flush=True)


if __name__ == "__main__":
    main()
