"""Elastic contacts from soft to rigid: N*/N, n*/n, coordination and p(f) against the stiffness level κ.

Periodic L×L cells, isotropic load, α = 0.01, δ uniform; each sample is solved at every κ of ``--kappas`` (one
:func:`solve_stiffness_sweep`, soft to stiff, each from the previous solution) and rigidly (``solve``). Every
answer is certified (an uncertified one stops the study). Printed: a Markdown table of the means (± the standard
error over samples) per L and κ; written: ``--out`` (JSON: every sample's numbers, the pooled p(f) histograms,
provenance) and ``--figure`` (PNG).

The compressed end: while every contact is closed the QP is linear, ``f = f_u − k (I − Π) h0`` (Π the projector
onto the range of G), so that every force is linear in the disorder and in κ — the linear-order disorder
expansion of Acharya, Sengupta, Chakraborty & Ramola (PRL 124, 168004, 2020), exact in this model up to the κ at
which the first contact opens. The study prints the width σ_f/⟨f⟩ at the softest κ divided by that κ (the
slope c of the linear theory, σ_f/⟨f⟩ = c κ), its prediction at every κ, and the skewness of p(f) (0 for the
Gaussian of the linear theory with uniform δ, to the central limit of the projector's sums).

    nice -n 5 python benchmarks/elastic_study.py --sizes 40 80 160 --seeds 6 3 1 \\
        --out docs/results/elastic_study.json --figure docs/img/elastic_study.png
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import warnings

import numpy as np

import forcechain as fc
from forcechain.provenance import provenance
from forcechain.solvers.elastic import solve_stiffness_sweep

#: the rigid, isostatic limit of N*/N (the paper's large-size value)
RIGID_LIMIT = 0.393
BINS = np.linspace(0.0, 4.0, 41)


def measures(sol) -> dict:
    p = sol.problem
    a = sol.active
    on = np.bincount(np.concatenate([p.contact_i[a], p.contact_j[a]]), minlength=p.disc_dof.shape[0]) > 0
    f = sol.force[a]
    fm = float(f.mean())
    z = (f - fm) / f.std() if f.size > 2 else f
    return {"active_fraction": sol.active_fraction, "carrying_fraction": float(on.mean()),
            "coordination": sol.coordination, "mean_overlap": sol.mean_overlap,
            "width": float(f.std() / fm), "skewness": float(np.mean(z ** 3)), "min_force": float(f.min() / fm),
            "seconds": sol.solve_seconds, "histogram": np.histogram(f / fm, BINS)[0].tolist()}


def run(L: int, seed: int, kappas, progress) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = fc.build("periodic", (L, L), alpha=0.01, seed=seed)
        p = fc.assemble(s, "periodic")
    t = time.perf_counter()
    sols = solve_stiffness_sweep(p, kappas, progress=progress)
    sweep = time.perf_counter() - t
    rigid = fc.solve(p, progress=progress)
    for sol in sols + [rigid]:
        if not sol.success:
            sys.exit(f"L={L} seed={seed}: not certified: {sol.message}")
    return {"L": L, "seed": seed, "sweep_seconds": sweep, "rigid": measures(rigid),
            "elastic": [measures(x) for x in sols]}


def summarise(rows, kappas):
    out = {}
    for L in sorted({r["L"] for r in rows}):
        rs = [r for r in rows if r["L"] == L]
        table = {}
        for key in ("active_fraction", "carrying_fraction", "coordination", "mean_overlap", "width", "skewness"):
            v = np.array([[r["elastic"][i][key] for i in range(len(kappas))] for r in rs])
            rv = np.array([r["rigid"][key] for r in rs])
            se = v.std(axis=0, ddof=1) / np.sqrt(len(rs)) if len(rs) > 1 else np.full(len(kappas), np.nan)
            table[key] = {"mean": v.mean(axis=0).tolist(), "stderr": se.tolist(), "rigid": float(rv.mean())}
        hist = np.array([[r["elastic"][i]["histogram"] for i in range(len(kappas))] for r in rs]).sum(axis=0)
        table["histogram"] = hist.tolist()
        table["samples"] = len(rs)
        out[L] = table
    return out


def print_table(summary, kappas):
    print("| L | κ | N*/N | n*/n | z | mean overlap (α a) | σ_f/⟨f⟩ | skewness | linear theory σ_f/⟨f⟩ |")
    print("|---|---|---|---|---|---|---|---|---|")
    for L, t in summary.items():
        c = t["width"]["mean"][0] / kappas[0]
        for i, k in enumerate(kappas):
            g = lambda key: f"{t[key]['mean'][i]:.4f} ± {t[key]['stderr'][i]:.4f}"  # noqa: E731
            print(f"| {L} | {k:.3g} | {g('active_fraction')} | {g('carrying_fraction')} | "
                  f"{t['coordination']['mean'][i]:.3f} | {t['mean_overlap']['mean'][i]:.3g} | "
                  f"{t['width']['mean'][i]:.4f} | {t['skewness']['mean'][i]:+.3f} | {c * k:.4f} |")
        print(f"| {L} | ∞ | {t['active_fraction']['rigid']:.4f} | {t['carrying_fraction']['rigid']:.4f} | "
              f"{t['coordination']['rigid']:.3f} | 0 | {t['width']['rigid']:.4f} | {t['skewness']['rigid']:+.3f} | |")


def rigid_limit(summary, kappas):
    """The smallest κ of the grid above which N*/N stays within 1 % of RIGID_LIMIT (and of the size's own
    rigid value)."""
    out = {}
    for L, t in summary.items():
        v = np.array(t["active_fraction"]["mean"])
        res = {}
        for name, ref in (("paper", RIGID_LIMIT), ("own", t["active_fraction"]["rigid"])):
            ok = np.abs(v / ref - 1.0) <= 0.01
            idx = [i for i in range(len(kappas)) if ok[i:].all()]
            res[name] = float(kappas[idx[0]]) if idx else None
        out[L] = res
    return out


def figure(summary, kappas, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    for L, t in summary.items():
        for key, lab, style in (("active_fraction", "N*/N", "-o"), ("carrying_fraction", "n*/n", "--s")):
            ax[0].errorbar(kappas, t[key]["mean"], yerr=t[key]["stderr"], fmt=style, ms=3,
                           label=f"{lab}, L = {L}")
        ax[1].plot(kappas, t["coordination"]["mean"], "-o", ms=3, label=f"L = {L}")
    ax[0].axhline(RIGID_LIMIT, color="k", lw=0.8, ls=":", label="rigid limit 0.393")
    ax[0].set(xscale="log", xlabel="κ = k α / P", ylabel="fraction", title="force-carrying contacts and discs")
    ax[0].legend(fontsize=7)
    ax[1].axhline(4.0, color="k", lw=0.8, ls=":", label="isostatic z = 4")
    ax[1].set(xscale="log", xlabel="κ", ylabel="z = 2 N*/n*", title="coordination")
    ax[1].legend(fontsize=7)
    L = max(summary)
    t = summary[L]
    centres = 0.5 * (BINS[1:] + BINS[:-1])
    width = BINS[1] - BINS[0]
    for i in range(0, len(kappas), max(1, len(kappas) // 6)):
        h = np.asarray(t["histogram"][i], float)
        ax[2].plot(centres, h / (h.sum() * width), "-", label=f"κ = {kappas[i]:.3g}")
    ax[2].set(yscale="log", xlabel="f/⟨f⟩", ylabel="p(f)", title=f"force distribution, L = {L}")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[40, 80])
    ap.add_argument("--seeds", type=int, nargs="+", default=[4, 2], help="samples per size")
    ap.add_argument("--kappas", type=float, nargs="+",
                    default=[1e-2, 1e-1, 1, 2, 3, 5, 10, 30, 100, 300, 1e3, 3e3, 1e4, 1e5])
    ap.add_argument("--out", default=None)
    ap.add_argument("--figure", default=None)
    ap.add_argument("--progress", action="store_true")
    a = ap.parse_args(argv)
    kappas = sorted(a.kappas)
    rows = []
    t0 = time.perf_counter()
    for L, n in zip(a.sizes, a.seeds):
        for seed in range(1, n + 1):
            t = time.perf_counter()
            rows.append(run(L, seed, kappas, True if a.progress else False))
            print(f"L = {L} seed {seed}: {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    summary = summarise(rows, kappas)
    print_table(summary, kappas)
    lim = rigid_limit(summary, kappas)
    print("\nκ above which N*/N stays within 1 % of 0.393 (paper) / of the size's rigid value:", lim)
    wall = time.perf_counter() - t0
    print(f"wall {wall:.0f} s on {platform.node()} ({platform.processor() or platform.machine()})")
    if a.out:
        with open(a.out, "w") as fh:
            json.dump({"kappas": kappas, "sizes": a.sizes, "seeds": a.seeds, "alpha": 0.01, "bins": BINS.tolist(),
                       "summary": {str(k): v for k, v in summary.items()}, "rigid_limit": {str(k): v for k, v in
                                                                                          lim.items()},
                       "samples": rows, "wall_seconds": wall, "provenance": provenance(),
                       "command": " ".join(sys.argv)}, fh, indent=1)
    if a.figure:
        figure(summary, kappas, a.figure)


if __name__ == "__main__":
    main()
