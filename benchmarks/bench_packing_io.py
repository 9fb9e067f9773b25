"""Reading a packing from a file and finding its candidate contacts, against the bare neighbour search.

A jittered, polydisperse triangular packing of NX × NY discs (periodic) is written in each format, then read back
by ``forcechain.read_packing`` (parse + contact search + checks); the baseline, measured in the same run, is
scipy's ``cKDTree.query_pairs`` on the same positions alone. Prints one table (median of ``--repeat`` runs)::

    python benchmarks/bench_packing_io.py                      # 316 × 316 ≈ 10⁵ discs
    python benchmarks/bench_packing_io.py --size 1000x1000 --formats lammps
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import forcechain as fc

SUFFIX = {"lammps": ".dump", "gsd": ".gsd", "text": ".txt", "npy": ".npy"}


def _median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="316x316", help="NXxNY discs of the packing (default 316x316)")
    ap.add_argument("--formats", nargs="+", default=["lammps", "gsd", "text"], choices=sorted(SUFFIX),
                    help="file formats to time (gsd needs the gsd package)")
    ap.add_argument("--cutoff", type=float, default=0.05, help="contact cutoff, in mean diameters")
    ap.add_argument("--repeat", type=int, default=3, help="runs per format (the median is printed)")
    args = ap.parse_args(argv)
    nx, ny = (int(v) for v in args.size.lower().split("x"))
    lattice = fc.periodic_cell(nx, ny, seed=1)
    rng = np.random.default_rng(1)
    x = lattice.x + rng.uniform(-0.002, 0.002, lattice.x.shape)
    d = 1.0 - rng.uniform(0.006, 0.016, lattice.n_discs)
    packing = fc.make_packing(x, d, box=lattice.box)
    box = np.asarray(lattice.box, float)
    base, _ = _median_time(lambda: cKDTree(np.mod(x, box), boxsize=box).query_pairs(
        d.max() * (1 + args.cutoff), output_type="ndarray"), args.repeat)
    print(f"# forcechain {fc.__version__}, {packing.n_particles} discs, cutoff {args.cutoff}, median of {args.repeat}")
    print("| format | file (MB) | write (s) | read + search (s) | contacts | vs cKDTree alone (same run) |")
    print("|---|---:|---:|---:|---:|---:|")
    print(f"| cKDTree.query_pairs alone | — | — | {base:.2f} | — | 1 |")
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in args.formats:
            path = Path(tmp) / f"packing{SUFFIX[fmt]}"
            try:
                tw, _ = _median_time(lambda: fc.write_packing(path, packing, format=fmt), 1)
            except Exception as exc:  # a missing optional package: say so and go on
                print(f"| {fmt} | — | — | — | — | skipped: {exc} |")
                continue
            kw = {"box": tuple(box)} if fmt in ("text", "npy") else {}
            tr, got = _median_time(lambda: fc.read_packing(path, format=fmt, cutoff=args.cutoff, **kw), args.repeat)
            mb = path.stat().st_size / 1e6
            print(f"| {fmt} | {mb:.1f} | {tw:.2f} | {tr:.2f} | {got.n_contacts} | {tr / base:.1f}× |")


if __name__ == "__main__":
    main()
