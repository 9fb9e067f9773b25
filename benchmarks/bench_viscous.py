"""Viscous dynamics beside the exact LP solvers, on the same samples, in the same run.

For each boundary condition and size, one sample (seed given) is assembled and
solved by ``viscous`` (ξ = 1/h², θ = 2/3 unless told otherwise), ``highs-ds``
and, when it is installed, ``ipm``; the script prints wall time, steps or
iterations, whether the active sets agree exactly, and the ratio to highs-ds,
then the medians per boundary condition. Times are wall seconds of
``forcechain.solve`` (assembly excluded), measured one after the other on the
same machine; nothing is averaged over repeats.

    python benchmarks/bench_viscous.py --max-steps 300    # the table of docs/benchmarks.md
    python benchmarks/bench_viscous.py --bc periodic --sizes 30x30,50x50 --seeds 1,2
    python benchmarks/bench_viscous.py --xi 1/h --max-steps 3000 --sizes 30x30
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import statistics
import sys
import time
import warnings

import numpy as np

import forcechain as fc
from forcechain.lattice import parse_size

#: n from a few hundred to 12 600 (the paper's largest); walls on hexagons (rectangles cut corner struts).
DEFAULT_SIZES = {
    "periodic": "30x30,50x50,80x80,126x100",
    "walls": "hex12,hex29,hex46,hex65",
    "pressure": "20x20,50x50,80x80,126x100",
}


def _sample(bc, size, seed):
    """``NXxNY`` (periodic cell or rectangle) or ``hexP`` (hexagon with P discs per edge)."""
    if size.startswith("hex"):
        return fc.hexagon(int(size[3:]), seed=seed)
    nx, ny = parse_size(size)
    if bc == "periodic":
        return fc.periodic_cell(nx, ny, seed=seed)
    return fc.rectangle(nx, ny, seed=seed)


def _quiet(method):
    """Options that silence a method's progress bar (the front door passes ``progress`` to the methods that have
    one and ignores it for the others)."""
    return {"progress": False}


def _methods(requested):
    out = []
    for m in requested:
        if m == "ipm":
            try:
                import forcechain.solvers.ipm  # noqa: F401
            except ImportError as exc:
                print(f"# ipm not available ({exc}); skipped", file=sys.stderr)
                continue
        out.append(m)
    return out


def _run(problem, method, options):
    t0 = time.perf_counter()
    sol = fc.solve(problem, method=method, **options)
    return sol, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bc", default="periodic,walls,pressure", help="comma-separated boundary conditions")
    ap.add_argument("--sizes", default=None, help="comma-separated NXxNY (cell or rectangle) or hexP (hexagon)")
    ap.add_argument("--seeds", default="1", help="comma-separated seeds")
    ap.add_argument("--stress", default="1.2,0.9,0.1", help="σ11,σ22,σ12")
    ap.add_argument("--xi", default="1/h^2")
    ap.add_argument("--theta", type=float, default=2 / 3)
    ap.add_argument("--max-steps", type=int, default=1000)
    ap.add_argument("--methods", default="highs-ds,ipm", help="exact baselines beside viscous")
    args = ap.parse_args(argv)

    stress = tuple(float(x) for x in args.stress.split(","))
    seeds = [int(s) for s in args.seeds.split(",")]
    baselines = _methods([m for m in args.methods.split(",") if m])
    visc_opts = {"xi": args.xi, "theta": args.theta, "max_steps": args.max_steps, "progress": False}

    print(f"# forcechain {fc.__version__}, python {platform.python_version()}, numpy {np.__version__}, "
          f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d %H:%M')}")
    print(f"# stress {stress}, seeds {seeds}, viscous xi={args.xi} theta={args.theta:.4g}; "
          f"baselines {', '.join(baselines)}")
    head = ["bc", "sample", "n", "N", "N*", "viscous s", "steps", "exact solves"]
    for m in baselines:
        head += [f"{m} s", f"{m} it", f"{m}/viscous", "same C*"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    ratios: dict[tuple[str, str], list[float]] = {}
    steps: dict[str, list[int]] = {}
    vtimes: dict[str, list[float]] = {}
    failures = 0
    for bc in args.bc.split(","):
        sizes = (args.sizes or DEFAULT_SIZES[bc]).split(",")
        for size in sizes:
            for seed in seeds:
                s = _sample(bc, size, seed)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", fc.SmallCellWarning)
                    p = fc.assemble(s, bc, stress)
                # one baseline first would warm the caches for the next: viscous runs first, always
                vis, tv = _run(p, "viscous", visc_opts)
                found = re.search(r"(\d+) exact solve", vis.message)
                nexact = found.group(1) if found else "?"
                row = [bc, f"{s.label} seed {seed}", str(s.n_discs), str(p.n_contacts),
                       str(vis.n_active) if vis.success else "failed", f"{tv:.2f}", str(vis.iterations), nexact]
                failures += not vis.success
                steps.setdefault(bc, []).append(vis.iterations)
                vtimes.setdefault(bc, []).append(tv)
                for m in baselines:
                    ref, tr = _run(p, m, _quiet(m))
                    same = bool(ref.success and vis.success and np.array_equal(ref.active, vis.active))
                    failures += not same
                    row += [f"{tr:.2f}", str(ref.iterations), f"{tr / tv:.2f}", "yes" if same else "NO"]
                    ratios.setdefault((bc, m), []).append(tr / tv)
                print("| " + " | ".join(row) + " |", flush=True)
    print()
    print("| bc | median viscous steps | median viscous s | " + " | ".join(f"median {m}/viscous" for m in baselines) + " |")
    print("|" + "---|" * (3 + len(baselines)))
    for bc in steps:
        cells = [bc, f"{statistics.median(steps[bc]):g}", f"{statistics.median(vtimes[bc]):.2f}"]
        cells += [f"{statistics.median(ratios[(bc, m)]):.2f}" for m in baselines]
        print("| " + " | ".join(cells) + " |")
    if failures:
        print(f"\n# {failures} disagreement(s) or failure(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
