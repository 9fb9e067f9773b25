"""The load-path study of docs/benchmarks.md, "Load paths": the staircase r = σ11/σ22 = 1 → 3 at fixed pressure
(σ11 + σ22 = 2) on samples of increasing size, the strain jumps, the contacts changed per event, and the number of
events against size with the fit K ∝ n^b. Writes a JSON of the numbers and the figure.

    nice -n 5 python benchmarks/study_path.py --bc pressure --hexagons 6 9 13 18 --out docs/img/load_path
"""
from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

import forcechain as fc
from forcechain.analysis import changes_per_event, events_scaling, jump_sizes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bc", default="pressure", choices=["periodic", "walls", "pressure"])
    ap.add_argument("--hexagons", type=int, nargs="*", default=[], help="hexagon sizes P (walls, pressure)")
    ap.add_argument("--cells", type=int, nargs="*", default=[], help="periodic N×N cells")
    ap.add_argument("--alpha", type=float, default=0.01)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="load_path", help="stem of the .json and .png written")
    args = ap.parse_args(argv)
    samples = [fc.hexagon(p, alpha=args.alpha, seed=args.seed) for p in args.hexagons]
    samples += [fc.periodic_cell(n, n, alpha=args.alpha, seed=args.seed) for n in args.cells]
    a, b = fc.biaxial_stresses([1.0, 3.0])
    rows, paths = [], []
    for s in samples:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            path = fc.load_path(s, args.bc, a, b, progress=False)
        sec = time.perf_counter() - t0
        j = jump_sizes(path) / args.alpha
        k = changes_per_event(path)
        row = {"sample": s.label, "n_discs": s.n_discs, "n_events": path.n_events, "seconds": sec,
               "certified": path.certified, "median_jump_over_alpha": float(np.median(j)) if j.size else None,
               "largest_jump_over_alpha": float(j.max()) if j.size else None,
               "total_deviator_change_over_alpha": float(np.sum(j)),
               "mean_changed": float(k.mean()) if k.size else None, "max_changed": int(k.max()) if k.size else 0,
               "ties": int(sum(e.tie for e in path.events)),
               "degenerate_pivots": int(sum(e.degenerate for e in path.events)),
               "pivots": int(path.stats["pivots"])}
        print(json.dumps(row), flush=True)
        rows.append(row)
        paths.append(path)
        _write(args, rows, paths)  # after every size: a long run stopped early keeps what it measured


def _write(args, rows, paths):
    n = [r["n_discs"] for r in rows]
    K = [r["n_events"] for r in rows]
    fit = events_scaling(n, K).as_dict() if len(rows) >= 2 else None
    with open(f"{args.out}.json", "w") as fh:
        json.dump({"bc": args.bc, "alpha": args.alpha, "seed": args.seed, "rows": rows, "fit": fit,
                   "version": fc.__version__}, fh, indent=1)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from forcechain.plotting import plot_load_path, plot_staircase
    fig = plot_load_path(paths[-1], alpha=args.alpha, sizes=(n, K) if len(rows) >= 2 else None)
    for p, r in zip(paths[:-1], rows[:-1]):
        plot_staircase(p, fig.axes[0], alpha=args.alpha, lw=0.8, label=f"n = {r['n_discs']}")
    fig.axes[0].lines[0].set_label(f"n = {rows[-1]['n_discs']}")
    fig.axes[0].legend(fontsize=7)
    fig.savefig(f"{args.out}.png", dpi=110)
    plt.close(fig)
    print("fit", fit, flush=True)


if __name__ == "__main__":
    main()
