"""Speed over samples, not one sample: ipm against scipy's fastest LP method on several seeds, in one run.

For each seed, the periodic NX×NY cell (isotropic load, α = 0.01) is solved by ``forcechain.solve(method="ipm")``
(certified) and by ``scipy.optimize.linprog(method="highs-ipm")`` on the same scaled P2 (scipy's fastest method on
these LPs; ``--linprog-method highs`` for the dual simplex), each in its own subprocess and alternated seed by seed,
so that the load of a shared machine falls on both alike. Printed: a Markdown table per seed (seconds, iterations,
the ratio) and the median ratio with its spread (min–max and the quartiles). Ratios compare numbers measured in
this run only.

    python benchmarks/bench_seeds.py                         # 112×112 (12 544 discs), seeds 1–8: docs/benchmarks.md
    python benchmarks/bench_seeds.py --cell 105x120 --seeds 1 2 3
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
import warnings


def _problem(cell, seed):
    import forcechain as fc
    nx, ny = (int(v) for v in cell.split("x"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fc.assemble(fc.periodic_cell(nx, ny, alpha=0.01, seed=seed), "periodic", (1.0, 1.0, 0.0))


def run_single(kind, cell, seed, args):
    import forcechain as fc
    p = _problem(cell, seed)
    out = {"kind": kind, "seed": seed, "n": int(p.sample.n_discs), "N": int(p.n_contacts)}
    if kind == "ipm":
        t = time.perf_counter()
        sol = fc.solve(p, method="ipm", progress=False)
        out.update(seconds=time.perf_counter() - t, ok=bool(sol.success and sol.exact), iterations=int(sol.iterations),
                   work=float(sol.work), version=sol.solver_version)
    else:
        from bench_solvers import linprog_p2  # this script's directory is on sys.path
        out.update(linprog_p2(p, args.linprog_method, args.time_limit))
        out.setdefault("work", float("nan"))
    return out


def child(kind, seed, args):
    cmd = [sys.executable, os.path.abspath(__file__), "--single", kind, str(seed), "--cell", args.cell,
           "--linprog-method", args.linprog_method, "--time-limit", str(args.time_limit)]
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        err = (r.stderr or "").strip()
        return {"kind": kind, "seed": seed, "ok": False, "seconds": float("nan"),
                "message": err.splitlines()[-1] if err else f"exit {r.returncode}"}
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cell", default="112x112", help="NXxNY of the periodic cell (default 112x112, 12 544 discs)")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 9)), help="the samples' seeds (default 1–8)")
    ap.add_argument("--linprog-method", choices=["highs", "highs-ds", "highs-ipm"], default="highs-ipm")
    ap.add_argument("--time-limit", type=float, default=1200.0, help="linprog's time limit in seconds")
    ap.add_argument("--json", help="also write the raw measurements to this file")
    ap.add_argument("--single", nargs=2, metavar=("KIND", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.single:
        print(json.dumps(run_single(args.single[0], args.cell, int(args.single[1]), args), default=str))
        return 0
    import forcechain as fc
    print(f"# forcechain {fc.__version__}, python {platform.python_version()}, {os.cpu_count()} cores; "
          f"periodic {args.cell}, isotropic, α = 0.01; baseline linprog(method={args.linprog_method!r})", flush=True)
    rows = []
    for seed in args.seeds:
        ipm, lp = child("ipm", seed, args), child("linprog", seed, args)
        agree = ipm.get("ok") and lp.get("ok") and abs(ipm["work"] - lp["work"]) <= 1e-7 * abs(lp["work"])
        rows.append({"seed": seed, "ipm": ipm, "linprog": lp, "agree": bool(agree)})
        print(f"  seed {seed}: ipm {ipm['seconds']:.2f} s, linprog {lp['seconds']:.1f} s", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=str)
    print()
    print("| seed | n | ipm s | ipm iterations | linprog s | linprog iterations | ratio | same work |")
    print("|---:|---:|---:|---:|---:|---:|---:|---|")
    ratios = []
    for r in rows:
        ipm, lp = r["ipm"], r["linprog"]
        ratio = lp["seconds"] / ipm["seconds"] if ipm.get("ok") and lp.get("ok") else float("nan")
        if ratio == ratio:
            ratios.append(ratio)
        print(f"| {r['seed']} | {ipm.get('n', '')} | {ipm['seconds']:.2f}{'' if ipm.get('ok') else ' (NOT certified exact)'} | "
              f"{ipm.get('iterations', '')} | {lp['seconds']:.1f}{'' if lp.get('ok') else ' (failed)'} | "
              f"{lp.get('iterations', '')} | {ratio:.1f}× | {'yes' if r['agree'] else 'NO'} |")
    if ratios:
        q = statistics.quantiles(ratios, n=4) if len(ratios) > 1 else [ratios[0]] * 3
        print(f"\nratio linprog/ipm over {len(ratios)} seeds: median {statistics.median(ratios):.1f}×, "
              f"quartiles {q[0]:.1f}–{q[2]:.1f}×, range {min(ratios):.1f}–{max(ratios):.1f}×")
    return 0 if len(ratios) == len(rows) and all(r["agree"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
