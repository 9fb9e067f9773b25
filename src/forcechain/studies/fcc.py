"""The 3-D study: the model on periodic FCC cells, beside the 2-D triangular lattice (``forcechain study fcc``).

For every size, an ensemble of periodic cells under an isotropic stress, each solved and certified. Per sample:
N*/N (active contacts), n*/n (force-carrying particles), rattlers and chain particles per particle, the
coordination z = 2N*/n* of the carrying network, the mean λ_k/α (δu/a per lattice direction over α), the
volumetric strain over α, the spread of λ_k/α over the directions, and the active forces in units of the
sample's mean active force ⟨f⟩*. Each quantity is tabulated against L = n^(1/d) (particles per side) and
extrapolated to 1/L → 0 (:func:`forcechain.analysis.finite_size.limit_of_table`, ``auto``: a plateau unless a
1/L slope is significant at 3σ, then the linear intercept). The tail of p(f) is fitted
(``C f^β e^{−γf}``, f ≥ :data:`TAIL_FMIN` ⟨f⟩*, binned Poisson likelihood, errors by a bootstrap over samples)
pooled over the sizes and per size, whose γ and β are extrapolated the same way. The same analysis runs on a
2-D ensemble of periodic triangular cells, so that every 3-D number sits beside its 2-D counterpart measured
by the same code in the same run.

Output in ``OUT``: ``store/<campaign>/`` (one resumable campaign per size), ``study.json`` (scale, per-size
tables, limits, tail fits, provenance), ``report.md``, ``fig_sizes.png`` and ``fig_pf.png``.
"""
from __future__ import annotations

import json
import sys
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import published
from ..errors import InputError, SolverError

#: Start of the fitted tail in units of the mean active force (fig. 3's f ≥ 2 aP is ≈ 1.36 ⟨f⟩* in 2-D).
TAIL_FMIN = 1.5
#: Bootstrap replicates and seed of the tail fits' errors.
TAIL_BOOTSTRAP = 200
TAIL_BOOTSTRAP_SEED = 27
#: Upper end of the p(f) histograms (units of ⟨f⟩*): every force lies below it, it is raised when one does not.
HIST_MIN_FMAX = 8.0
#: Per-sample quantities, their labels in the report and figures.
QUANTITIES = {
    "active_fraction": "N*/N (active contacts)",
    "carrying_fraction": "n*/n (force-carrying particles)",
    "rattler_fraction": "rattlers / n",
    "chain_fraction": "chain particles / n",
    "coordination": "z = 2N*/n*",
    "lambda_over_alpha": "mean λ_k / α",
    "volumetric_strain_over_alpha": "tr ε / α",
    "weak_fraction": "P(f < 0.1 ⟨f⟩*)",
}


@dataclass(frozen=True)
class StudyScale:
    """Sizes and sample counts of one ``--scale`` of the study (recorded in study.json).

    fcc_sizes : cubic FCC cells n×n×n (4n³ spheres), with ``fcc_samples`` samples each (same length).
    tri_sizes : square-ish periodic triangular cells NX×NY (NY even, NY·√3/2 ≈ NX), ``tri_samples`` each.
    alpha : δ uniform in [0, α]; seed : campaign entropy (sample k is the same packing in every scale).
    method : the solver (``auto``: ipm, certified, with HiGHS behind it).
    """

    name: str
    fcc_sizes: tuple
    fcc_samples: tuple
    tri_sizes: tuple
    tri_samples: tuple
    alpha: float = 0.01
    seed: int = 2027
    method: str = "auto"

    def __post_init__(self):
        for sizes, counts, what in ((self.fcc_sizes, self.fcc_samples, "fcc"), (self.tri_sizes, self.tri_samples, "tri")):
            if len(sizes) != len(counts):
                raise InputError(f"{what}_samples has {len(counts)} counts for {len(sizes)} sizes: give one per size")
            if any(int(c) < 2 for c in counts):
                raise InputError(f"{what}_samples = {tuple(counts)}: every size needs ≥ 2 samples (errors come from "
                                 "the sample-to-sample scatter)")
        if not self.fcc_sizes:
            raise InputError("fcc_sizes is empty: give at least one FCC cell size")

    def as_dict(self) -> dict:
        return asdict(self)


SCALES = {
    # seconds on 2 cores: the smoke test of the pipeline (not a measurement)
    "quick": StudyScale("quick", (4, 5, 6), (4, 4, 4), (24, 32), (4, 4)),
    # about 20 min on 2 cores: 4·6³ = 864 to 4·12³ = 6 912 spheres (a 4·16³ sample alone takes ~10 min)
    "default": StudyScale("default", (6, 8, 10, 12), (16, 12, 8, 6), (40, 56, 72, 96), (16, 16, 16, 16)),
    # up to 4·20³ = 32 000 spheres; several hours
    "large": StudyScale("large", (8, 10, 12, 14, 16, 20), (16, 12, 8, 6, 4, 3), (40, 56, 72, 96, 128),
                        (16, 16, 16, 16, 8)),
}


def get_scale(scale) -> StudyScale:
    if isinstance(scale, StudyScale):
        return scale
    if scale not in SCALES:
        raise InputError(f"scale = {scale!r} is unknown: use one of {', '.join(SCALES)} (or a StudyScale)")
    return SCALES[scale]


def tri_cell(nx: int) -> tuple[int, int]:
    """The periodic triangular cell closest to a square: NY even, NY·√3/2 ≈ NX."""
    return int(nx), int(2 * round(nx / np.sqrt(3.0)))


def campaign_specs(scale) -> dict:
    """One campaign per size (name → spec dict for :func:`forcechain.campaign.load_spec`): isotropic stress, periodic."""
    sc = get_scale(scale)
    common = {"seed": sc.seed, "alpha": sc.alpha, "method": sc.method, "bc": ["periodic"]}
    specs = {}
    for n, k in zip(sc.fcc_sizes, sc.fcc_samples):
        specs[f"fcc-{int(n):03d}"] = {"name": f"study-fcc-{sc.name}-fcc-{n}", "samples": int(k),
                                      "fcc": [f"{n}x{n}x{n}"], "stress": [[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]], **common}
    for n, k in zip(sc.tri_sizes, sc.tri_samples):
        a, b = tri_cell(n)
        specs[f"tri-{int(n):03d}"] = {"name": f"study-fcc-{sc.name}-tri-{n}", "samples": int(k),
                                      "periodic": [f"{a}x{b}"], "stress": [[1.0, 1.0, 0.0]], **common}
    return specs


# --------------------------------------------------------------------------- running

def run_campaigns(scale, out, *, workers=None, scheduler=None, progress=True) -> dict:
    """Run (or resume) every campaign of ``scale`` into ``OUT/store/<name>`` on one Dask client; name → DataFrame
    of the finished samples (absolute paths). A campaign with no finished sample is an error."""
    from ..campaign import load_spec
    from ..campaign.executor import run_together
    from ..errors import quiet_ensemble_warnings
    out = Path(out)
    specs = {}
    with warnings.catch_warnings():
        quiet_ensemble_warnings()
        for name, d in campaign_specs(scale).items():
            specs[name] = load_spec(d, source=f"study fcc {name}")
        total = sum(s.n_tasks for s in specs.values())
        if progress:
            print(f"forcechain study fcc: {len(specs)} campaigns, {total} samples → {out / 'store'}", file=sys.stderr)
        frames = run_together(specs, out / "store", workers=workers, scheduler=scheduler, progress=progress)
    for name, spec in specs.items():
        store, df = out / "store" / name, frames[name]
        if len(df) == 0:
            raise SolverError(f"campaign {name}: no sample finished (see {store}/failures); rerun to retry")
        if len(df) < spec.n_tasks:
            print(f"forcechain study fcc: warning: campaign {name}: {spec.n_tasks - len(df)} of {spec.n_tasks} "
                  f"samples did not finish (see {store}/failures); rerun to retry them", file=sys.stderr)
    return frames


# --------------------------------------------------------------------------- per-sample quantities

def sample_quantities(row: dict) -> tuple[dict, np.ndarray]:
    """The :data:`QUANTITIES` of one sample (its summary row and its HDF5 file) and its active forces / ⟨f⟩*."""
    from ..io import solution_arrays
    d = solution_arrays(row["path"])
    n = d.n_discs
    dim = d.dimension
    act = np.asarray(d.active, bool)
    carrying = np.unique(np.concatenate([d.i[act], d.j[act]])).size
    K = 3 if dim == 2 else 6
    lam = np.array([row[f"lambda{k + 1}"] for k in range(K)], dtype=float) / float(row["alpha"])
    eps = ["eps11", "eps22"] if dim == 2 else ["eps11", "eps22", "eps33"]
    f = np.asarray(d.force)[act]
    f = f / f.mean()
    q = {
        "active_fraction": float(row["active_fraction"]),
        "carrying_fraction": carrying / n,
        # the study's cells are periodic, every particle free: a rattler is one that carries no force (the
        # certificate's count leaves out the particle pinned against the translations)
        "rattler_fraction": (n - carrying) / n,
        "chain_fraction": float(row["n_chain_discs"]) / n,
        "coordination": float(row["coordination"]),
        "lambda_over_alpha": float(lam.mean()),
        "lambda_spread": float(lam.std(ddof=1)),  # per sample only: a spread of noise, not extrapolated
        "volumetric_strain_over_alpha": float(sum(row[e] for e in eps)) / float(row["alpha"]),
        "weak_fraction": float(np.mean(f < 0.1)),
        "dof_balance": int(row["dof_balance"]),
    }
    return q, f


def sample_table(frames: dict, progress: bool = True):
    """One row per sample (dimension, L = n^(1/d), the :data:`QUANTITIES`, solve time) and the forces of each."""
    import pandas as pd
    from tqdm import tqdm
    rows, forces = [], []
    all_rows = [(name, r) for name, df in frames.items() for r in df.to_dict("records")]
    for name, r in tqdm(all_rows, desc="reading samples", disable=not progress, file=sys.stderr):
        q, f = sample_quantities(r)
        dim = 3 if name.startswith("fcc") else 2
        rows.append({"campaign": name, "dimension": dim, "n": int(r["n_discs"]), "L": int(r["n_discs"]) ** (1.0 / dim),
                     "sample": int(r["sample"]), "solve_seconds": float(r["solve_seconds"]),
                     "method": r["method"], "forces_unique": _flag(r.get("forces_unique")), **q})
        forces.append(f)
    return pd.DataFrame(rows), forces


def _flag(v):
    """A summary row's true / false / undecided (None, NaN: not decided, or a store from before the column)."""
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return None
    return bool(v)


# --------------------------------------------------------------------------- analysis

def _edges(forces) -> np.ndarray:
    fmax = max(HIST_MIN_FMAX, float(max(f.max() for f in forces)) * 1.0001)
    n = sum(f.size for f in forces)
    bins = 80 if n > 200_000 else 60 if n > 20_000 else 40
    return np.linspace(0.0, fmax, bins + 1)


def tail_fit(forces, strata=None):
    """The bootstrap tail fit (β and γ free) of a list of per-sample force arrays (units of ⟨f⟩*), or the reason
    it could not be made."""
    from ..analysis.forces import bootstrap_tail
    try:
        edges = _edges(forces)
        return bootstrap_tail(forces, bins=edges, fmin=TAIL_FMIN, n_boot=TAIL_BOOTSTRAP, seed=TAIL_BOOTSTRAP_SEED,
                              strata=strata)
    except (InputError, SolverError) as exc:
        return str(exc)


def _fit_dict(b) -> dict:
    if isinstance(b, str):
        return {"error": b}
    f = b.fit_with_errors()
    return {"amplitude": f.amplitude, "amplitude_err": f.amplitude_err, "exponent": f.exponent,
            "exponent_err": f.exponent_err, "rate": f.rate, "rate_err": f.rate_err, "fmin": f.fmin,
            "chi2": f.chi2, "dof": f.dof, "dispersion": f.dispersion, "n_forces": f.n_forces, "n_tail": f.n_tail,
            "n_samples": b.n_samples, "beta_gamma_correlation": f.beta_gamma_correlation}


def analyse(table, forces) -> dict:
    """Per-size tables and limits of every quantity and of the tail's β and γ, per dimension (JSON-ready)."""
    import pandas as pd

    from ..analysis.finite_size import limit_of_table, size_table
    out = {}
    for dim in sorted(table["dimension"].unique()):
        t = table[table["dimension"] == dim]
        idx = list(t.index)
        res = {"quantities": {}, "tail": {}}
        for q in QUANTITIES:
            st = size_table(t, q, size="L", by="dimension")
            lim = limit_of_table(st, "auto", size="L")
            res["quantities"][q] = {"label": QUANTITIES[q], "limit": lim.value, "limit_err": lim.err,
                                    "method": lim.method, "slope": lim.slope, "slope_err": lim.slope_err,
                                    "table": st.drop(columns=["dimension"]).to_dict(orient="records")}
        sizes = t["L"].to_numpy()
        pooled = tail_fit([forces[i] for i in idx], strata=[f"{v:.6g}" for v in sizes])
        res["tail"]["pooled"] = _fit_dict(pooled)
        per = []
        for L in sorted(set(sizes)):
            sel = [i for i in idx if table.loc[i, "L"] == L]
            fit = tail_fit([forces[i] for i in sel])
            per.append({"L": float(L), "n": int(table.loc[sel[0], "n"]), "count": len(sel), **_fit_dict(fit)})
        res["tail"]["per_size"] = per
        for par in ("rate", "exponent"):
            ok = [p for p in per if "error" not in p and np.isfinite(p[f"{par}_err"]) and p[f"{par}_err"] > 0]
            if len(ok) >= 2:
                st = pd.DataFrame({"L": [p["L"] for p in ok], "x": [1.0 / p["L"] for p in ok],
                                   "mean": [p[par] for p in ok], "std": np.nan,
                                   "sem": [p[f"{par}_err"] for p in ok], "count": [p["count"] for p in ok]})
                lim = limit_of_table(st, "auto", size="L")
                res["tail"][f"{par}_limit"] = {"limit": lim.value, "limit_err": lim.err, "method": lim.method,
                                               "slope": lim.slope, "slope_err": lim.slope_err}
        bal = t["dof_balance"].to_numpy()
        res["isostatic_samples"] = int(np.count_nonzero(bal == 0))
        res["dof_balance_range"] = [int(bal.min()), int(bal.max())]
        res["n_samples"] = int(len(t))
        fu = t["forces_unique"].tolist()
        res["forces_unique_samples"] = {"true": sum(v is True for v in fu), "false": sum(v is False for v in fu),
                                        "undecided": sum(v is None for v in fu)}
        res["solve_seconds_median"] = {f"{L:.6g}": float(np.median(t[t["L"] == L]["solve_seconds"]))
                                       for L in sorted(set(sizes))}
        out[f"d{dim}"] = res
    return out


# --------------------------------------------------------------------------- output

def _fmt(v, e) -> str:
    if v is None or not np.isfinite(v):
        return "—"
    if e is None or not np.isfinite(e) or e <= 0:
        return f"{v:.4g}"
    digits = max(0, 1 - int(np.floor(np.log10(e))))
    return f"{v:.{digits}f} ± {e:.{digits}f}"


def report_lines(study: dict) -> list[str]:
    """The Markdown report: the limits side by side, the per-size tables, the tail fits."""
    res = study["results"]
    d2, d3 = res.get("d2"), res.get("d3")
    L = ["# The 3-D model: periodic FCC cells beside the 2-D triangular lattice", "",
         f"Scale `{study['scale']['name']}`, α = {study['scale']['alpha']}, isotropic stress, periodic cells, "
         f"method `{study['scale']['method']}`; produced by `{study['command']}` with forcechain "
         f"{study['provenance']['forcechain_version']}.", "",
         "## Limits 1/L → 0 (L = n^(1/d))", "",
         "| quantity | 3-D (FCC) | 2-D (triangular) | 2-D, the paper |", "|---|---|---|---|"]
    paper = {"active_fraction": published.ACTIVE_FRACTION, "lambda_over_alpha": published.LAMBDA_OVER_ALPHA}
    for q, label in QUANTITIES.items():
        cells = []
        for r in (d3, d2):
            if r is None:
                cells.append("—")
                continue
            v = r["quantities"][q]
            cells.append(f"{_fmt(v['limit'], v['limit_err'])} ({v['method']})")
        pub = paper.get(q)
        L.append(f"| {label} | {cells[0]} | {cells[1]} | {'' if pub is None else f'{pub.value:g} ± {pub.error:g}'} |")
    for par, label in (("exponent", "tail β"), ("rate", "tail γ (per ⟨f⟩*)")):
        cells = []
        for r in (d3, d2):
            v = None if r is None else r["tail"].get(f"{par}_limit")
            cells.append("—" if v is None else f"{_fmt(v['limit'], v['limit_err'])} ({v['method']})")
        L.append(f"| {label} | {cells[0]} | {cells[1]} | |")
    L += ["", "A limit is a plateau (weighted mean over the sizes) unless the 1/L slope is significant at 3σ, then "
          "the intercept of the weighted linear fit. Errors: one standard error from the sample-to-sample scatter.", ""]
    for key, title in (("d3", "3-D, FCC cells n×n×n"), ("d2", "2-D, triangular cells")):
        r = res.get(key)
        if r is None:
            continue
        L += [f"## {title}: per size", "", "| n | L | samples | " + " | ".join(QUANTITIES) + " |",
              "|---|---|---|" + "---|" * len(QUANTITIES)]
        tabs = {q: r["quantities"][q]["table"] for q in QUANTITIES}
        for k, row in enumerate(tabs["active_fraction"]):
            n = int(round(row["L"] ** (3 if key == "d3" else 2)))
            vals = [_fmt(tabs[q][k]["mean"], tabs[q][k]["sem"]) for q in QUANTITIES]
            L.append(f"| {n} | {row['L']:.3g} | {row['count']} | " + " | ".join(vals) + " |")
        worst = -int(r["dof_balance_range"][0])
        others = ("" if worst <= 0 else
                  f"; the others have 1 to {worst} floppy modes the load does not excite (dof balance −1 to −{worst}: "
                  "the displacements are not unique there)")
        L += ["", f"Active networks without a further mechanism (dof balance 0) in {r['isostatic_samples']} of "
              f"{r['n_samples']} samples{others}. Forces proved unique (`forces_unique`) in "
              f"{r['forces_unique_samples']['true']} samples, not unique in {r['forces_unique_samples']['false']}, "
              f"undecided in {r['forces_unique_samples']['undecided']}. Median solve seconds per size: "
              + ", ".join(f"L = {float(k):.3g}: {v:.3g} s" for k, v in r["solve_seconds_median"].items()) + ".", ""]
        p = r["tail"]["pooled"]
        if "error" in p:
            L += [f"Tail fit of the pooled sizes: not made ({p['error']}).", ""]
        else:
            L += [f"Tail fit, all sizes pooled, f ≥ {p['fmin']:g} ⟨f⟩*: p(f) = C f^β e^(−γf), "
                  f"C = {_fmt(p['amplitude'], p['amplitude_err'])}, β = {_fmt(p['exponent'], p['exponent_err'])}, "
                  f"γ = {_fmt(p['rate'], p['rate_err'])} (bootstrap over {p['n_samples']} samples; "
                  f"corr(β, γ) = {p['beta_gamma_correlation']:.3f}; {int(p['n_tail'])} tail forces).", ""]
    L += ["![sizes](fig_sizes.png)", "", "![p(f)](fig_pf.png)", ""]
    return L


def figures(study: dict, table, forces, out: Path) -> list[Path]:
    """fig_sizes.png (every quantity against 1/L, both dimensions, with the limits) and fig_pf.png (p(f) of the
    largest sizes of each dimension, with the pooled tail fits)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..analysis.forces import force_density
    res = study["results"]
    style = {"d3": ("C0", "o", "3-D FCC"), "d2": ("C3", "s", "2-D triangular")}
    qs = list(QUANTITIES)
    ncol = 3
    fig, axes = plt.subplots((len(qs) + ncol - 1) // ncol, ncol, figsize=(12, 3.2 * ((len(qs) + ncol - 1) // ncol)))
    for ax, q in zip(axes.ravel(), qs):
        for key, (c, m, lab) in style.items():
            if key not in res:
                continue
            v = res[key]["quantities"][q]
            x = [1.0 / r["L"] for r in v["table"]]
            y = [r["mean"] for r in v["table"]]
            e = [r["sem"] if r["sem"] == r["sem"] else 0.0 for r in v["table"]]
            ax.errorbar(x, y, yerr=e, fmt=m, color=c, ms=4, capsize=2, label=lab)
            if np.isfinite(v["limit"]):
                ax.errorbar([0.0], [v["limit"]], yerr=[v["limit_err"] if np.isfinite(v["limit_err"]) else 0.0],
                            fmt="*", color=c, ms=9, capsize=2)
        ax.set_title(QUANTITIES[q], fontsize=9)
        ax.set_xlabel("1/L")
        ax.set_xlim(left=-0.005)
    for ax in axes.ravel()[len(qs):]:
        ax.axis("off")
    axes.ravel()[0].legend(fontsize=8)
    fig.tight_layout()
    p1 = out / "fig_sizes.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    for key, (c, m, lab) in style.items():
        if key not in res:
            continue
        dim = int(key[1])
        t = table[table["dimension"] == dim]
        Lmax = t["L"].max()
        fs = [forces[i] for i in t.index if t.loc[i, "L"] == Lmax]
        dens = force_density(np.concatenate(fs), bins=_edges(fs))
        ok = dens.counts > 0
        n = int(round(Lmax ** dim))
        for ax in (a1, a2):
            ax.plot(dens.centers[ok], dens.density[ok], m, color=c, ms=3, label=f"{lab}, n = {n}")
        p = res[key]["tail"]["pooled"]
        if "error" not in p:
            ff = np.linspace(TAIL_FMIN, dens.centers[ok].max(), 200)
            a1.plot(ff, p["amplitude"] * ff ** p["exponent"] * np.exp(-p["rate"] * ff), "-", color=c, lw=1,
                    label=f"fit β = {p['exponent']:.2f}, γ = {p['rate']:.2f}")
    a1.set_yscale("log")
    for ax in (a1, a2):
        ax.set_xlabel("f / ⟨f⟩*")
        ax.set_ylabel("p(f)")
    a2.set_xlim(0, 4)
    a1.legend(fontsize=8)
    a1.set_title("p(f) of the active forces (largest size of each)", fontsize=9)
    a2.set_title("the weak forces", fontsize=9)
    fig.tight_layout()
    p2 = out / "fig_pf.png"
    fig.savefig(p2, dpi=110)
    plt.close(fig)
    return [p1, p2]


def run(scale="default", out="study_fcc", *, workers=None, scheduler=None, progress=True) -> dict:
    """Run (or resume) the study, analyse it, write ``study.json``, ``report.md`` and the figures; the study dict."""
    from ..provenance import provenance
    sc = get_scale(scale)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    frames = run_campaigns(sc, out, workers=workers, scheduler=scheduler, progress=progress)
    table, forces = sample_table(frames, progress=progress)
    study = {"study": "fcc", "scale": sc.as_dict(), "command": f"forcechain study fcc --scale {sc.name} --out {out}",
             "tail_fmin": TAIL_FMIN, "tail_bootstrap": TAIL_BOOTSTRAP, "tail_bootstrap_seed": TAIL_BOOTSTRAP_SEED,
             "results": analyse(table, forces), "provenance": provenance(),
             "samples": table.to_dict(orient="records")}
    figures(study, table, forces, out)
    (out / "study.json").write_text(json.dumps(_finite(study), indent=1, default=_json_default, allow_nan=False) + "\n")
    (out / "report.md").write_text("\n".join(report_lines(study)))
    return study


def _finite(v):
    """NaN and ±inf → None, recursively (study.json is strict JSON)."""
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    if isinstance(v, (float, np.floating)) and not np.isfinite(v):
        return None
    return v


def _json_default(v):
    if isinstance(v, np.generic):
        return v.item()
    raise TypeError(f"{type(v).__name__} is not JSON serialisable")
