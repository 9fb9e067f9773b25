"""Exact solvers side by side: forcechain's interior point ("ipm") against HiGHS, in one run.

For each periodic NX×NX cell (isotropic load, α = 0.01, seed 1) every measurement runs in its
own subprocess, so that the peak memory (max RSS) belongs to that measurement alone:

* ``ipm``      — ``forcechain.solve(problem, method="ipm")``, solved and certified;
* ``linprog``  — ``scipy.optimize.linprog(method="highs")`` on the same (scaled) P2, skipped
  above ``--highs-max-n`` discs and capped at ``--highs-time-limit`` seconds;
* ``chol``     — one sparse Cholesky (analysis + numerical factorisation, same back end) of the
  final active set's stiffness ``G_CᵀG_C`` (disc block, +1e-12·diag for its mechanisms):
  the cost of merely verifying an answer, the yardstick of the targets in docs/benchmarks.md;
* ``sweep``    — (``--sweep``) the paper's seven biaxial loads by ``solve_load_sweep``.

Printed: a Markdown table with n, method, seconds, peak RSS, ratio to linprog (same run) and
ratio to one factorisation. Ratios compare numbers measured in this run only.

    python benchmarks/bench_solvers.py --sizes 32 100 112 316 --sweep 112 --repeat 3   # docs/benchmarks.md
    python benchmarks/bench_solvers.py --sizes 1000 --highs-max-n 0
    python benchmarks/bench_solvers.py --lattice fcc --sizes 8 12 16 20 --highs-max-n 2048 --linprog-method highs-ipm
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
import warnings


def _problem(nx, lattice="triangular"):
    """The periodic NX×NX triangular cell, or the FCC cell of NX×NX×NX cubic cells (isotropic load, α = 0.01, seed 1)."""
    import forcechain as fc
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if lattice == "fcc":
            return fc.assemble(fc.fcc_cell(nx, nx, nx, alpha=0.01, seed=1), "periodic", (1, 1, 1, 0, 0, 0))
        return fc.assemble(fc.periodic_cell(nx, nx, alpha=0.01, seed=1), "periodic", (1.0, 1.0, 0.0))


def _n(nx, lattice):
    return 4 * nx ** 3 if lattice == "fcc" else nx * nx


def _peak_gb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # Linux: kB


def linprog_p2(p, method, time_limit):
    """scipy's ``linprog(method=method)`` on the scaled P2 of problem ``p`` (gaps by h_s, forces by f_s), timed:
    a dict of seconds, ok, iterations, message, version and (when optimal) the work h0·f."""
    import scipy
    from scipy.optimize import linprog
    hs, fs = p.gap_scale, p.force_scale
    t = time.perf_counter()
    res = linprog(p.h0 / hs, A_eq=p.G.T.tocsr(), b_eq=p.F / fs, bounds=(0, None), method=method,
                  options={"time_limit": float(time_limit)})
    out = {"seconds": time.perf_counter() - t, "ok": bool(res.status == 0), "iterations": int(getattr(res, "nit", 0)),
           "message": res.message, "version": f"scipy {scipy.__version__}"}
    if res.status == 0:
        out["work"] = float(res.fun * hs * fs)
    return out


def run_single(kind, nx, args):
    """One measurement in this process; returns a dict (printed as JSON by the child)."""
    import numpy as np
    import forcechain as fc
    p = _problem(nx, args.lattice)
    out = {"kind": kind, "nx": nx, "n": p.sample.n_discs, "N": p.n_contacts}
    if kind == "ipm":
        t = time.perf_counter()
        sol = fc.solve(p, method="ipm", progress=bool(args.progress), threads=args.threads)
        out.update(seconds=time.perf_counter() - t, ok=sol.success, iterations=sol.iterations,
                   n_active=sol.n_active, worst=sol.certificate.worst, version=sol.solver_version,
                   message=sol.message)
        if args.save_active:
            np.save(args.save_active, sol.active)
    elif kind == "linprog":
        out.update(linprog_p2(p, args.linprog_method, args.highs_time_limit))
    elif kind == "chol":
        import scipy.sparse as sp
        from forcechain.solvers.linalg import symmetric_factor
        active = np.load(args.load_active)
        Gc = p.G[np.nonzero(active)[0]][:, :p.n_dof - p.n_strain].tocsc()
        K = (Gc.T @ Gc).tocsr()
        K = K + sp.diags(1e-12 * K.diagonal() + 1e-12 * K.diagonal().mean())
        up = sp.triu(K, format="csr")
        up.sort_indices()
        t = time.perf_counter()
        fac = symmetric_factor(up, mtype=2, backend="auto", threads=args.threads)
        t1 = time.perf_counter()
        fac.factor()
        t2 = time.perf_counter()
        out.update(seconds=t2 - t, analysis=t1 - t, factor=t2 - t1, ok=True, version=fac.name,
                   factor_nnz=getattr(fac, "factor_nnz", 0))
    elif kind == "sweep":
        t = time.perf_counter()
        sols = fc.solve_load_sweep(p.sample, "periodic", fc.biaxial_stresses(), progress=False, threads=args.threads)
        out.update(seconds=time.perf_counter() - t, ok=all(s.success for s in sols),
                   iterations=[s.iterations for s in sols], per_load=[s.solve_seconds for s in sols],
                   # how much two neighbouring loads' solutions share: what any warm start could reuse
                   changed=[float(np.count_nonzero(a.active != b.active) / max(a.n_active, 1))
                            for a, b in zip(sols[:-1], sols[1:])])
    out["peak_gb"] = _peak_gb()
    return out


def child(kind, nx, args, extra=()):
    cmd = [sys.executable, os.path.abspath(__file__), "--single", kind, str(nx),
           "--threads", str(args.threads or 0), "--highs-time-limit", str(args.highs_time_limit),
           "--lattice", args.lattice, "--linprog-method", args.linprog_method, *extra]
    if args.progress:
        cmd.append("--progress")
    # with --progress the child's stderr (its progress bar) goes to this process's stderr
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=None if args.progress else subprocess.PIPE, text=True)
    if r.returncode != 0:
        err = (r.stderr or "").strip()
        return {"kind": kind, "nx": nx, "ok": False, "seconds": float("nan"), "peak_gb": float("nan"),
                "message": err.splitlines()[-1] if err else f"exit {r.returncode}"}
    return json.loads(r.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 100, 112, 316],
                    help="NX of the NX×NX periodic cells (n = NX² discs)")
    ap.add_argument("--highs-max-n", type=int, default=20000, help="run linprog only up to this many discs")
    ap.add_argument("--lattice", choices=["triangular", "fcc"], default="triangular",
                    help="periodic NX×NX discs (default), or FCC cells of NX×NX×NX cubic cells (4·NX³ spheres)")
    ap.add_argument("--linprog-method", choices=["highs", "highs-ds", "highs-ipm"], default="highs",
                    help="scipy linprog's method for the baseline (default highs)")
    ap.add_argument("--highs-time-limit", type=float, default=1200.0, help="linprog time limit (s)")
    ap.add_argument("--sweep", type=int, nargs="*", default=[], help="NX at which to time the 7-load sweep")
    ap.add_argument("--repeat", type=int, default=1, help="ipm runs per size (the median is printed)")
    ap.add_argument("--threads", type=int, default=0, help="PARDISO threads (0: the thread policy of forcechain.solvers.linalg.pardiso, the idle cores)")
    ap.add_argument("--json", help="also write the raw measurements to this file")
    ap.add_argument("--progress", action="store_true", help="show the interior point's progress bar (stderr)")
    ap.add_argument("--single", nargs=2, metavar=("KIND", "NX"), help=argparse.SUPPRESS)
    ap.add_argument("--save-active", help=argparse.SUPPRESS)
    ap.add_argument("--load-active", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    args.threads = args.threads or None
    if args.single:
        print(json.dumps(run_single(args.single[0], int(args.single[1]), args), default=str))
        return 0

    import tempfile

    import forcechain as fc
    from forcechain.solvers.linalg import resolve_backend
    rows = []
    print(f"# forcechain {fc.__version__}, back end {resolve_backend()}, python {platform.python_version()}, "
          f"{os.cpu_count()} cores, threads={args.threads or 'default (idle cores)'}", flush=True)
    for nx in args.sizes:
        tmp = tempfile.NamedTemporaryFile(suffix=".npy", delete=False).name
        runs = [child("ipm", nx, args, ["--save-active", tmp]) for _ in range(max(1, args.repeat))]
        ipm = sorted(runs, key=lambda r: r["seconds"])[len(runs) // 2]
        ipm["seconds_all"] = [r["seconds"] for r in runs]
        chol = child("chol", nx, args, ["--load-active", tmp]) if ipm.get("ok") else None
        os.unlink(tmp)
        lp = child("linprog", nx, args) if _n(nx, args.lattice) <= args.highs_max_n else None
        sw = child("sweep", nx, args) if nx in args.sweep else None
        rows.append({"nx": nx, "ipm": ipm, "chol": chol, "linprog": lp, "sweep": sw})
        print(f"  measured NX = {nx}: ipm {ipm['seconds']:.2f} s ok={ipm.get('ok')}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=str)

    def fmt(x, d=2):
        return "—" if x is None or x != x else f"{x:.{d}f}"

    print()
    print("| n | method | seconds | peak RSS (GB) | vs linprog (same run) | vs one Cholesky | notes |")
    print("|---:|---|---:|---:|---:|---:|---|")
    for r in rows:
        n = _n(r["nx"], args.lattice)
        ipm, chol, lp, sw = r["ipm"], r["chol"], r["linprog"], r["sweep"]
        lp_ok = lp is not None and lp.get("ok")
        ch = chol["seconds"] if chol else None
        note = (f"{ipm.get('iterations')} iterations, certified, worst residual {ipm.get('worst', float('nan')):.1e}"
                if ipm.get("ok") else f"NOT certified: {ipm.get('message', '')[:80]}")
        if len(ipm.get("seconds_all", [])) > 1:
            note += f"; median of {len(ipm['seconds_all'])}"
        print(f"| {n} | ipm | {fmt(ipm['seconds'])} | {fmt(ipm.get('peak_gb'))} | "
              f"{fmt(lp['seconds'] / ipm['seconds'], 1) + '× faster' if lp_ok else '—'} | "
              f"{fmt(ipm['seconds'] / ch, 1) + '×' if ch else '—'} | {note} |")
        if chol:
            print(f"| {n} | one Cholesky of G_CᵀG_C | {fmt(ch)} | {fmt(chol.get('peak_gb'))} | — | 1 | "
                  f"analysis {fmt(chol.get('analysis'))} s + factorisation {fmt(chol.get('factor'))} s ({chol.get('version')}) |")
        if lp is not None:
            print(f"| {n} | scipy linprog({args.linprog_method}) | {fmt(lp['seconds'])} | {fmt(lp.get('peak_gb'))} | 1 | "
                  f"{fmt(lp['seconds'] / ch, 1) + '×' if ch else '—'} | "
                  f"{'optimal' if lp_ok else str(lp.get('message'))[:60]} |")
        if sw is not None:
            print(f"| {n} | ipm sweep, 7 biaxial loads | {fmt(sw['seconds'])} | {fmt(sw.get('peak_gb'))} | — | "
                  f"{fmt(sw['seconds'] / ch, 1) + '×' if ch else '—'} | "
                  f"{fmt(sw['seconds'] / ipm['seconds'], 2)}× one cold solve; iterations {sw.get('iterations')}; "
                  f"contacts changing status from one load to the next: "
                  f"{min(sw.get('changed', [0])):.0%}–{max(sw.get('changed', [0])):.0%} of N*"
                  f"{'' if sw.get('ok') else ' NOT all certified'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
