"""Robustness across loads and boundary conditions: is every case certified exact, and how long does it take?

The table of the robustness benchmark (docs/theory.md, "When the answer is not unique"; issue's sizes): periodic
cells NX×round(NX·2/√3) under σ11/σ22 ∈ {0.361, ½, 1, 3, 10} and the sheared (1, 1, 0.5); walls and pressure
hexagons of P discs per edge under (1, 1, 0) and (1, 0.5, 0). α = 0.01, seed 1 unless ``--seed``. Every case
runs in its own subprocess, so that its peak memory (max RSS) is its own; ``--method`` (default ``auto``) is
the front door's.

Printed: a Markdown table with the case, n, seconds, iterations, peak RSS, the method that answered ("rescued"
when ``auto``'s fall-back did), status, ``exact``, ``forces_unique``, ``n_self_stresses``, ``strain_unique``, the
widest component of ``strain_range`` in units of α (None: not computed) and the certificate's worst residual; a
case that is not certified exact is marked. Seconds compare within one run only.

    python benchmarks/bench_robustness.py --periodic 316 --hexagons 183              # the 10⁵-disc rows
    python benchmarks/bench_robustness.py --periodic 1000 --hexagons 578 --timeout 1200   # the 10⁶-disc rows
    python benchmarks/bench_robustness.py --periodic 40 --hexagons 12                 # a smoke run
"""
from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time

RATIOS = (0.361, 0.5, 1.0, 3.0, 10.0)


def cases(periodic, hexagons, ratios=RATIOS, shear=True):
    out = []
    for nx in periodic:
        ny = int(round(nx * 2 / math.sqrt(3)))
        ny += ny % 2
        for r in ratios:
            out.append(("periodic", f"{nx}x{ny}", (r, 1.0, 0.0) if r >= 1 else (1.0, 1.0 / r, 0.0)))
        if shear:
            out.append(("periodic", f"{nx}x{ny}", (1.0, 1.0, 0.5)))
    for p in hexagons:
        for bc in ("walls", "pressure"):
            for st in ((1.0, 1.0, 0.0), (1.0, 0.5, 0.0)):
                out.append((bc, str(p), st))
    return out


def _one(bc, size, stress, method, seed):
    """Solve one case in this process and print its record as JSON."""
    import warnings
    import forcechain as fc
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if bc == "periodic":
            nx, ny = (int(v) for v in size.split("x"))
            sample = fc.periodic_cell(nx, ny, alpha=0.01, seed=seed)
        else:
            sample = fc.hexagon(int(size), alpha=0.01, seed=seed)
        problem = fc.assemble(sample, bc, stress)
        t = time.perf_counter()
        sol = fc.solve(problem, method=method, progress=False)
        sec = time.perf_counter() - t
    print(json.dumps({"n": int(sample.n_discs), "seconds": sec, "iterations": int(sol.iterations),
                      "status": sol.status, "exact": bool(sol.exact), "forces_unique": sol.forces_unique,
                      "n_self_stresses": sol.n_self_stresses, "strain_unique": sol.strain_unique,
                      "worst": float(sol.certificate.worst), "method": sol.method,
                      "rescued": sol.message.startswith("auto:"),
                      "strain_width": (None if sol.strain_range is None else
                                       float((sol.strain_range[:, 1] - sol.strain_range[:, 0]).max() / 0.01)),
                      "rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20}))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periodic", type=int, nargs="*", default=[316], metavar="NX")
    ap.add_argument("--hexagons", type=int, nargs="*", default=[183], metavar="P")
    ap.add_argument("--ratios", type=float, nargs="*", default=list(RATIOS), metavar="R",
                    help="the periodic cells' σ11/σ22 (default 0.361 0.5 1 3 10)")
    ap.add_argument("--no-shear", action="store_true", help="leave out the periodic cells' sheared load (1, 1, 0.5)")
    ap.add_argument("--method", default="auto")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds a case may take (default 1800)")
    ap.add_argument("--one", nargs=3, metavar=("BC", "SIZE", "STRESS"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        bc, size, st = args.one
        _one(bc, size, tuple(float(v) for v in st.split(",")), args.method, args.seed)
        return 0
    print("| case | n | s | it | GB | method | status | exact | forces_unique | n_ss | strain_unique | "
          "strain range / α | worst |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    bad = 0
    for bc, size, st in cases(args.periodic, args.hexagons, args.ratios, not args.no_shear):
        label = f"{bc} {size} σ = {st}"
        cmd = [sys.executable, __file__, "--one", bc, size, ",".join(map(repr, st)), "--method", args.method,
               "--seed", str(args.seed)]
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
            rec = json.loads(out.stdout.strip().splitlines()[-1])
        except (subprocess.TimeoutExpired, IndexError, json.JSONDecodeError) as exc:
            bad += 1
            print(f"| {label} | | | | | | **not finished** ({type(exc).__name__}) | | | | | | |", flush=True)
            continue
        ok = rec["status"] == "optimal" and rec["exact"]
        bad += not ok
        mark = "" if ok else " **not certified exact**"
        route = rec["method"] + (" (rescued)" if rec["rescued"] else "")
        width = "—" if rec["strain_unique"] else ("None" if rec["strain_width"] is None else f"{rec['strain_width']:.2e}")
        print(f"| {label} | {rec['n']} | {rec['seconds']:.1f} | {rec['iterations']} | {rec['rss_gb']:.2f} | {route} | "
              f"{rec['status']}{mark} | {rec['exact']} | {rec['forces_unique']} | {rec['n_self_stresses']} | "
              f"{rec['strain_unique']} | {width} | {rec['worst']:.1e} |", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
