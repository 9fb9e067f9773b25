"""``forcechain reproduce``: recompute the paper's numbers and figures 1–7, with error bars.

What runs (every ensemble through the campaign engine, so an interrupted run
resumes where it stopped; stores under ``OUT/store/``):

* ``iso-hexagon`` — hexagons with p discs per edge under rigid walls and
  under pressure, σ = (1, 1, 0): fig. 2 (N*/N against 1/p), λ/α, fig. 3's
  p(f), the depth of the wall effect;
* ``iso-periodic`` — square periodic cells under σ = (1, 1, 0): fig. 2's
  plateau, λ/α, the packing fraction Φ and k, the stress correlation length;
* ``biaxial`` — square periodic cells under the seven loads
  σ = (2r/(1+r), 2/(1+r), 0) of section 7 on the same packings: figs. 4–7;
* ``perturb`` — for the disturbance-attenuation length: one disc of an
  ``iso-periodic`` packing changed (δ → 0 or α), re-solved, |Δf| against
  distance. These are not campaign tasks (their δ is not drawn from a seed);
  each result is one small ``.npz`` in ``OUT/store/perturb/``, also skipped
  when present, so they resume too.

Why periodic cells for the biaxial "square systems": they are the only
square samples without a boundary layer (THEORY.md §6: walls make fewer
contacts active near the wall, a free boundary more), the strain is a degree
of freedom of the cell (no eq. 7 estimate from boundary-affected λ_k), and the
paper notes that the statistics depend on the BC only at the marginal loads.
Their pitfall — wrapping lattice lines in small cells — is avoided by sizes
of 40 discs per side and more (``quick`` goes below, and says so).

Then :func:`analyse` turns the stores into one results dict and
:mod:`forcechain.plotting.paper` into ``fig1.png`` … ``fig7.png`` (plus
``figS1.png``, the RVE profiles, and ``figS2.png``, λ/α against 1/p), and the
report writers into ``report.html`` (self-contained, figures base64),
``report.md`` and ``summary.json``.
"""
from __future__ import annotations

import base64
import json
import math
import os
import sys
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from . import published
from .errors import InputError, SolverError
from .mechanics import SQRT3

#: Published values by summary key: (value, error or None), read from :mod:`forcechain.published`.
PAPER = {k: v.pair for k, v in published.VALUES.items()}
PAPER["tail_amplitude_fixed_exponent"] = published.TAIL_AMPLITUDE.pair  # fig. 3's fit, read with its β held fixed
PAPER["tail_rate_fixed_exponent"] = published.TAIL_RATE.pair
#: A bounded BC's p(f) joins the tail fit when its χ²/bin against the periodic cells is at most this.
TAIL_AGREEMENT = 2.0
#: The tail fit with β held at the paper's value (C, β, γ are nearly degenerate; this pins γ).
TAIL_FIXED_EXPONENT = published.TAIL_EXPONENT.value
#: Bootstrap of the tail fit over samples: replicates, seed, and the fewest samples per BC it needs.
TAIL_BOOTSTRAP = 200
TAIL_BOOTSTRAP_SEED = 20240501
TAIL_BOOTSTRAP_MIN_SAMPLES = 4

#: Largest separation (a) of the correlation functions (they decay within a few a; caps the pair count).
CORRELATION_RMAX = 15.0

#: Paper values stated only as an order of magnitude ("l ~ 10a"): no z, a ratio instead.
APPROXIMATE = {k for k, v in published.VALUES.items() if v.approximate}


# --------------------------------------------------------------------------- scales

def square_cell(nx: int) -> tuple[int, int]:
    """The periodic cell ``NX×NY`` closest to a square: NY even, ``NY·√3/2 ≈ NX``."""
    return int(nx), int(2 * round(nx / SQRT3))


@dataclass(frozen=True)
class Scale:
    """Sizes and sample counts of one ``--scale`` (frozen, recorded in summary.json).

    hex_p : hexagon sizes (discs per edge) of ``iso-hexagon`` (walls and pressure).
    periodic_nx : square periodic cells (:func:`square_cell`) of ``iso-periodic``.
    biaxial_nx : square periodic cells of ``biaxial`` (seven loads each).
    perturb_bases, perturb_per_base : packings of the largest ``iso-periodic``
        size that are disturbed, and disturbances per packing.
    biaxial_pressure_nx : square blocks of ``biaxial-pressure`` (None: as biaxial_nx). The
        free-boundary blocks are the costly part of a run (their LP is nearly degenerate on the
        perimeter, so the interior-point method often hands over to HiGHS, ~n² in time).
    boundary_layer : width (a) of the layer discarded from fig. 3's p(f)
        (distance of a contact midpoint from the perimeter).
    periodic_min_nx : smallest periodic side used in a limit (smaller cells
        are shown but not used: THEORY.md §6).
    """

    name: str
    hex_p: tuple
    hex_samples: int
    periodic_nx: tuple
    periodic_samples: int
    biaxial_nx: tuple
    biaxial_samples: int
    perturb_bases: int
    perturb_per_base: int
    biaxial_pressure_nx: tuple | None = None
    boundary_layer: float = 5.0
    periodic_min_nx: int = 40
    alpha: float = 0.01
    seed: int = 1997
    method: str = "auto"
    fig1_p: int = 8

    @property
    def fig4_nx(self) -> int:
        return int(self.biaxial_nx[0])

    def as_dict(self) -> dict:
        d = asdict(self)
        d["periodic_cells"] = [f"{a}x{b}" for a, b in map(square_cell, self.periodic_nx)]
        d["biaxial_cells"] = [f"{a}x{b}" for a, b in map(square_cell, self.biaxial_nx)]
        d["biaxial_pressure_blocks"] = [f"{a}x{b}" for a, b in map(square_cell, self.biaxial_pressure_nx or self.biaxial_nx)]
        return d


SCALES = {
    # smoke test of the whole chain (≤ 3 min on 2 cores); its 32-per-side periodic cells are just above
    # THEORY.md §6's wrapping-line regime, so its periodic numbers check the pipeline more than the physics
    "quick": Scale("quick", hex_p=(6, 9, 12, 16), hex_samples=3, periodic_nx=(32, 40), periodic_samples=3,
                   biaxial_nx=(32, 40), biaxial_samples=2, perturb_bases=2, perturb_per_base=2,
                   boundary_layer=2.0, periodic_min_nx=32),
    "default": Scale("default", hex_p=(10, 15, 20, 30, 40, 50), hex_samples=16, periodic_nx=(40, 56, 72),
                     periodic_samples=16, biaxial_nx=(40, 56, 72), biaxial_samples=4, perturb_bases=6,
                     perturb_per_base=4, boundary_layer=5.0),
    "paper": Scale("paper", hex_p=(10, 20, 30, 40, 50, 60), hex_samples=32, periodic_nx=(40, 56, 72, 88, 96),
                   periodic_samples=32, biaxial_nx=(40, 56, 80, 104), biaxial_samples=4, perturb_bases=8,
                   perturb_per_base=4, biaxial_pressure_nx=(40, 56, 72), boundary_layer=5.0),
}


def get_scale(scale) -> Scale:
    if isinstance(scale, Scale):
        return scale
    try:
        return SCALES[str(scale)]
    except KeyError:
        raise InputError(f"scale {scale!r} is unknown: use one of {', '.join(SCALES)}") from None


def biaxial_loads() -> list[tuple[float, float, float]]:
    from .analysis.biaxial import biaxial_stress
    return [biaxial_stress(r) for r in published.BIAXIAL_RATIOS]


def campaign_specs(scale) -> dict:
    """The three campaign specs (dicts for :func:`forcechain.campaign.load_spec`) of a scale."""
    sc = get_scale(scale)
    common = {"seed": sc.seed, "alpha": sc.alpha, "method": sc.method}
    cells = lambda nxs: [f"{a}x{b}" for a, b in map(square_cell, nxs)]  # noqa: E731
    return {
        "iso-hexagon": {"name": f"reproduce-{sc.name}-iso-hexagon", "samples": sc.hex_samples,
                        "bc": ["walls", "pressure"], "hexagon": list(sc.hex_p), "stress": [[1.0, 1.0, 0.0]], **common},
        "iso-periodic": {"name": f"reproduce-{sc.name}-iso-periodic", "samples": sc.periodic_samples,
                         "bc": ["periodic"], "periodic": cells(sc.periodic_nx), "stress": [[1.0, 1.0, 0.0]], **common},
        "biaxial": {"name": f"reproduce-{sc.name}-biaxial", "samples": sc.biaxial_samples, "bc": ["periodic"],
                    "periodic": cells(sc.biaxial_nx), "stress": [list(s) for s in biaxial_loads()], **common},
        # the same loads on square blocks with a free boundary under the imposed stress: no closed lattice
        # lines (no row cap), at the price of a boundary layer (strains from eq. 7, extrapolated in 1/L)
        "biaxial-pressure": {"name": f"reproduce-{sc.name}-biaxial-pressure", "samples": sc.biaxial_samples,
                             "bc": ["pressure"], "rectangle": cells(sc.biaxial_pressure_nx or sc.biaxial_nx),
                             "stress": [list(s) for s in biaxial_loads()], **common},
    }


# --------------------------------------------------------------------------- running

def _campaign_api():
    """(run_campaign, load_summary) of the campaign engine."""
    try:
        from .campaign import load_summary, run_campaign
    except ImportError as exc:
        raise InputError(f"the campaign engine is not available ({exc}): reproduce runs its ensembles through "
                         "forcechain.campaign; install forcechain[campaign]") from None
    return run_campaign, load_summary


def _quiet_warnings():
    from .errors import MarginalLoadWarning, SmallCellWarning
    warnings.simplefilter("ignore", SmallCellWarning)
    warnings.simplefilter("ignore", MarginalLoadWarning)


def run_campaigns(scale, out, *, workers=None, scheduler=None, progress=True) -> dict:
    """Run (or resume) the campaigns of ``scale`` into ``OUT/store/<name>``; returns name → summary DataFrame.

    The campaigns run at the same time on one Dask client (a local cluster of ``workers``
    processes, or the scheduler at ``scheduler``), so that a campaign's slowest last samples
    do not leave the other workers idle.
    """
    from concurrent.futures import ThreadPoolExecutor

    from .campaign import load_spec
    from .campaign.executor import cluster
    run_campaign, load_summary = _campaign_api()
    out = Path(out)
    frames = {}
    missing = {}
    specs = {}
    with warnings.catch_warnings():
        _quiet_warnings()
        for name, d in campaign_specs(scale).items():
            specs[name] = load_spec(d, source=f"reproduce {name}")
            if progress:
                print(f"forcechain reproduce: campaign {name}: {specs[name].n_tasks} samples → "
                      f"{out / 'store' / name}", file=sys.stderr)
        with cluster(None if scheduler else workers, scheduler, progress) as client, \
                ThreadPoolExecutor(len(specs), thread_name_prefix="campaign") as pool:
            running = [pool.submit(run_campaign, spec, out / "store" / name, scheduler=client, progress=progress)
                       for name, spec in specs.items()]
            for fut in running:
                fut.result()
    for name, spec in specs.items():
        store = out / "store" / name
        df = load_summary(store)
        if len(df) == 0:
            raise SolverError(f"campaign {name}: no sample finished (see {store}/failures)")
        if len(df) < spec.n_tasks:  # analyse what finished; the report counts the rest
            missing[name] = spec.n_tasks - len(df)
            print(f"forcechain reproduce: warning: campaign {name}: {missing[name]} of {spec.n_tasks} samples did not "
                  f"finish (see {store}/failures); rerun to retry them", file=sys.stderr)
        df = df.copy()
        df["path"] = [str(p if os.path.isabs(str(p)) else store / str(p)) for p in df["path"]]
        frames[name] = df
    frames["_missing"] = missing
    return frames


def _read(path) -> dict:
    """Per-contact and per-disc arrays of one stored sample (+ its rebuilt geometry)."""
    from .analysis.forces import contact_midpoints, distance_from_boundary
    from .io import solution_arrays
    from .lattice import build
    d = solution_arrays(path)
    sample = build(d.kind, d.dims, delta=d.delta, spacing=d.spacing)
    x = sample.x
    mid = contact_midpoints(x, d.i, d.direction, d.spacing)
    if d.kind == "periodic":
        dist = np.full(mid.shape[0], np.inf)
    else:
        dist = distance_from_boundary(mid, x[sample.perimeter])
    return {"sample": sample, "x": x, "delta": sample.delta, "i": d.i, "j": d.j, "dir": d.direction,
            "force": d.force, "active": d.active, "mid": mid, "dist": dist, "bc": d.bc, "stress": d.stress,
            "alpha": float("nan") if d.alpha is None else d.alpha, "box": sample.box, "spacing": d.spacing}


def _perturb_one(args):
    """Disturb one disc of a stored periodic packing, re-solve, return (r, |Δf|, changed) (worker)."""
    path, k, seed, method, out_path = args
    from .analysis.rve import periodic_distance
    from .errors import SolverError as _SolverError
    from .problem import assemble
    from .solvers import solve
    with warnings.catch_warnings():
        _quiet_warnings()
        base = _read(path)
        s = base["sample"]
        n = s.n_discs
        alpha = base["alpha"] if np.isfinite(base["alpha"]) else float(s.delta.max())
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(k)]))
        i0 = int(rng.integers(n))
        delta = np.array(s.delta)
        delta[i0] = 0.0 if delta[i0] > alpha / 2 else alpha  # the largest possible change of one disc
        t0 = time.perf_counter()
        try:
            prob = assemble(s.with_delta(delta), "periodic", tuple(base["stress"]))
            sol = solve(prob, method=method, progress=False)  # no per-solve bars inside the workers
            sol.raise_for_status()
        except _SolverError as exc:  # one failed disturbance is reported, not fatal (it is retried on the next run)
            return {"failed": f"{Path(path).name} disturbance {k}: {exc}"}
        dt = time.perf_counter() - t0
    df = sol.force - base["force"]
    r = periodic_distance(base["mid"], s.x[i0], s.box)
    changed = sol.active != base["active"]
    unit = float(np.mean(base["stress"][:2])) * s.spacing  # a·P
    res = {"r": r, "abs_df": np.abs(df) / unit, "changed": changed, "disc": i0, "seconds": dt,
           "delta_old": float(s.delta[i0]), "delta_new": float(delta[i0])}
    if out_path is not None:
        tmp = Path(out_path).with_name(f".{Path(out_path).name}.tmp-{os.getpid()}.npz")
        np.savez(tmp, **{k2: np.asarray(v) for k2, v in res.items()})
        os.replace(tmp, out_path)
    return res


def run_perturbations(frames, scale, out, *, workers=None, progress=True) -> list[dict]:
    """The disturbance runs (resumable: one ``.npz`` per run in ``OUT/store/perturb``)."""
    sc = get_scale(scale)
    df = frames["iso-periodic"]
    nx = max(sc.periodic_nx)
    base = df[df["nx"] == nx].sort_values("sample").head(sc.perturb_bases)
    pdir = Path(out) / "store" / "perturb"
    pdir.mkdir(parents=True, exist_ok=True)
    jobs = []
    for _, row in base.iterrows():
        for k in range(sc.perturb_per_base):
            name = f"{Path(row['path']).stem}__disturb{k:02d}.npz"
            seed = sc.seed * 1000003 + int(row["sample"])
            jobs.append((row["path"], k, seed, sc.method, str(pdir / name)))
    results, todo = [], []
    for j in jobs:
        if Path(j[4]).exists():
            with np.load(j[4]) as z:
                results.append({k: (z[k].item() if z[k].ndim == 0 else z[k]) for k in z.files})
        else:
            todo.append(j)
    if todo:
        from tqdm import tqdm
        nw = max(1, min(len(todo), workers or os.cpu_count() or 1))
        bar = tqdm(total=len(todo), desc="disturbances", disable=not progress, file=sys.stderr)
        if nw == 1:
            for j in todo:
                results.append(_perturb_one(j)); bar.update()
        else:
            from concurrent.futures import ProcessPoolExecutor
            with ProcessPoolExecutor(nw) as ex:
                for res in ex.map(_perturb_one, todo):
                    results.append(res); bar.update()
        bar.close()
    failed = [r["failed"] for r in results if "failed" in r]
    results = [r for r in results if "failed" not in r]
    for msg in failed:
        print(f"forcechain reproduce: warning: {msg}", file=sys.stderr)
    for i, r in enumerate(results):
        r["group"] = i
    return results


# --------------------------------------------------------------------------- analysis

def _q(paper_key, ours, err, **extra) -> dict:
    """One summary.json quantity: paper value and error, ours, our error, z."""
    from .analysis.fits import z_score
    p, pe = PAPER.get(paper_key, (None, None)) if paper_key else (None, None)
    approx = paper_key in APPROXIMATE
    z = (z_score(ours, err, p, pe) if p is not None and not approx and err is not None and np.isfinite(err)
         and ours is not None and np.isfinite(ours) else None)
    d = {"paper": p, "paper_err": pe, "ours": _f(ours), "ours_err": _f(err), "z": _f(z)}
    if approx:
        d["paper_approximate"] = True
        d["ratio_to_paper"] = _f(ours / p) if ours is not None and p else None
    d.update(extra)
    return d


def _f(v):
    if v is None:
        return None
    try:
        v = float(v)
    except (TypeError, ValueError):
        return v
    return v if math.isfinite(v) else None


def analyse(frames, perturbations, scale) -> dict:
    """Every analysis of the paper on the stored campaigns; returns the results dict (JSON-ready parts)."""
    import pandas as pd
    from .analysis import biaxial as bx
    from .analysis import finite_size as fs
    from .analysis import forces as fo
    from .analysis import rve
    from .analysis import strain as st

    sc = get_scale(scale)
    res: dict = {"quantities": {}, "data": {}}
    Q = res["quantities"]

    # ---------------------------------------------------------------- fig. 2 and λ/α
    hexdf = frames["iso-hexagon"].copy()
    hexdf["size"] = hexdf["p"].astype(float)
    perdf = frames["iso-periodic"].copy()
    perdf["size"] = fs.equivalent_p(perdf["n_discs"].to_numpy(float))
    iso = pd.concat([hexdf, perdf], ignore_index=True)
    iso["lam"] = 0.5 * (iso["eps11"] + iso["eps22"]) / iso["alpha"]
    p_min = float(fs.equivalent_p(np.prod(square_cell(sc.periodic_min_nx))))
    per_methods = {"periodic": "auto"}
    afr = fs.finite_size_limits(iso, "active_fraction", methods=per_methods, min_size={"periodic": p_min - 1e-9})
    lam = fs.finite_size_limits(iso, "lam", methods=per_methods, min_size={"periodic": p_min - 1e-9})
    res["data"]["active_fraction"] = afr
    res["data"]["lambda"] = lam
    n_iso = {bc: int((iso["bc"] == bc).sum()) for bc in ("walls", "pressure", "periodic")}
    Q["active_fraction_limit"] = _q("active_fraction", afr.combined.value, afr.combined.err,
                                    what="N*/N as n → ∞ (inverse-variance mean of the three BC limits)",
                                    bc_consistency_chi2=afr.combined.chi2, bc_dof=afr.combined.dof, n_samples=int(len(iso)))
    for bc, lim in afr.limits.items():
        Q[f"active_fraction_limit_{bc}"] = _q("active_fraction", lim.value, lim.err, method=lim.method,
                                              sizes=list(lim.sizes), n_samples=lim.n_samples, slope=_f(lim.slope),
                                              slope_err=_f(lim.slope_err), what=f"N*/N extrapolated, {bc}")
    from .analysis.fits import weighted_polynomial_intercept
    for bc in ("walls", "pressure"):
        tb = afr.table[afr.table["bc"] == bc]
        if len(tb) >= 4:
            e = tb["sem"].to_numpy(float)
            qd = weighted_polynomial_intercept(tb["x"], tb["mean"], e if np.all(np.isfinite(e) & (e > 0)) else None, 2)
            Q[f"active_fraction_limit_{bc}_quadratic"] = _q("active_fraction", qd.value, qd.err, chi2=qd.chi2, dof=qd.dof,
                                                           what=f"N*/N, {bc}, quadratic fit in 1/p (curvature check)")
    Q["lambda_over_alpha_limit"] = _q("lambda_over_alpha", lam.combined.value, lam.combined.err,
                                      what="isotropic strain λ/α = (ε11+ε22)/2α as n → ∞ (mean of BC limits)",
                                      bc_consistency_chi2=lam.combined.chi2, bc_dof=lam.combined.dof)
    for bc, lim in lam.limits.items():
        Q[f"lambda_over_alpha_limit_{bc}"] = _q("lambda_over_alpha", lim.value, lim.err, method=lim.method,
                                                sizes=list(lim.sizes), n_samples=lim.n_samples, slope=_f(lim.slope),
                                                slope_err=_f(lim.slope_err), what=f"λ/α extrapolated, {bc}")

    # ---------------------------------------------------------------- Φ and k (periodic cells, exact areas)
    phis, ks = [], []
    per_reads = {}
    for _, row in perdf.iterrows():
        d = _read(row["path"])
        per_reads[row["path"]] = d
        s = d["sample"]
        strain = np.array([row["eps11"], row["eps22"], row["eps12"]])
        phi = st.packing_fraction(s.diameters, float(np.prod(s.box)), strain)
        phis.append(phi)
        ks.append(float(st.packing_k(phi, row["alpha"])))
    perdf["phi"] = phis
    perdf["k"] = ks
    kres = fs.finite_size_limits(perdf, "k", methods=per_methods, min_size={"periodic": p_min - 1e-9})
    klim = kres.limits["periodic"]
    Q["k_packing"] = _q("k_packing", klim.value, klim.err, method=klim.method, sizes=list(klim.sizes),
                        n_samples=klim.n_samples, alpha=sc.alpha,
                        what="k of Φ* = π/(2√3)(1 − kα), from the actual disc areas and the strained cell area")
    kl, kle = st.k_from_lambda(lam.combined.value, lam.combined.err)
    Q["k_from_lambda"] = _q("k_packing", float(kl), float(kle), what="k = 1 − 2λ/α from our λ/α limit (first order)")
    kp, kpe = st.k_from_lambda(*PAPER["lambda_over_alpha"])
    Q["k_from_paper_lambda"] = _q("k_packing", float(kp), float(kpe),
                                  what="the paper's own λ/α = 0.344 ± 0.003 restated as k = 1 − 2λ/α")
    Q["phi_over_phi0_mean"] = _q(None, float(np.mean(np.array(phis) / st.PHI0)), float(np.std(np.array(phis) / st.PHI0, ddof=1) / np.sqrt(len(phis))) if len(phis) > 1 else None,
                                 alpha=sc.alpha, what="Φ*/Φ0 at the campaign's α (periodic cells)")
    res["data"]["k"] = kres

    # ---------------------------------------------------------------- fig. 3: p(f) in units of aP, boundary layer cut
    raw = {}  # bc -> (active forces / aP, their distance from the boundary)
    raw_samples = {}  # bc -> [(forces / aP, distances) of each sample]: the tail bootstrap resamples samples
    hex_reads = {}
    sizes_used = {}
    for bc, dfb in (("walls", hexdf[hexdf["bc"] == "walls"]), ("pressure", hexdf[hexdf["bc"] == "pressure"]),
                    ("periodic", perdf)):
        big = dfb[dfb["size"] == dfb["size"].max()]
        sizes_used[bc] = str(big["size_label"].iloc[0]) if "size_label" in big else float(big["size"].iloc[0])
        fl, dl = [], []
        for _, row in big.iterrows():
            d = per_reads.get(row["path"]) or hex_reads.get(row["path"]) or _read(row["path"])
            if bc != "periodic":
                hex_reads[row["path"]] = d
            P = 0.5 * (d["stress"][0] + d["stress"][1])
            fl.append(d["force"][d["active"]] / (d["spacing"] * P))
            dl.append(d["dist"][d["active"]])
        raw[bc] = (np.concatenate(fl), np.concatenate(dl))
        raw_samples[bc] = list(zip(fl, dl))
    cut = sc.boundary_layer
    per_bc_forces = {bc: f[dd >= cut] for bc, (f, dd) in raw.items()}
    per_bc_samples = {bc: [f[dd >= cut] for f, dd in v] for bc, v in raw_samples.items()}
    allf = np.concatenate(list(per_bc_forces.values()))
    fmax = float(np.quantile(allf, 0.99995)) if allf.size else 10.0
    rng_f = (0.0, max(8.0, fmax))
    bins = 60 if allf.size > 20000 else 40
    dens_all = fo.force_density(allf, bins=bins, range=rng_f)
    dens_bc = {bc: fo.force_density(v, bins=bins, range=rng_f) for bc, v in per_bc_forces.items() if v.size}
    # agreement of each bounded BC with the periodic (boundary-free) density, against the width discarded
    agree = {}
    per_d = dens_bc.get("periodic")
    for bc in ("walls", "pressure"):
        f, dd = raw[bc]
        rows_ = []
        for w in sorted({0.0, 2.0, 5.0, 10.0, float(cut)}):
            sel = f[dd >= w]
            if sel.size < 50 or per_d is None:
                continue
            chi, nb = fo.density_distance(fo.force_density(sel, bins=bins, range=rng_f), per_d)
            rows_.append({"width": w, "n_forces": int(sel.size), "chi2_per_bin": chi, "n_bins": nb,
                          "mean_force": float(sel.mean())})
        agree[bc] = rows_
    res["data"]["pdf"] = {"all": dens_all, "by_bc": dens_bc, "agreement": agree}
    # the tail fit pools the boundary-free periodic cells with the bounded BCs whose density agrees with
    # theirs once the layer is cut (χ²/bin ≤ TAIL_AGREEMENT); a BC still dominated by its boundary is left out
    pooled_bcs = ["periodic"] if "periodic" in per_bc_forces else list(per_bc_forces)
    for bc in ("walls", "pressure"):
        at_cut = [r_ for r_ in agree.get(bc, []) if r_["width"] == float(cut)]
        if "periodic" in per_bc_forces and at_cut and at_cut[0]["chi2_per_bin"] <= TAIL_AGREEMENT:
            pooled_bcs.append(bc)
    poolf = np.concatenate([per_bc_forces[bc] for bc in pooled_bcs])
    dens_pool = fo.force_density(poolf, bins=bins, range=rng_f)
    res["data"]["pdf"]["pooled"] = dens_pool
    res["data"]["pdf"]["pooled_bcs"] = pooled_bcs
    tails, tails_fixed, boots, boots_fixed = {}, {}, {}, {}
    for name, dens in (("pooled", dens_pool), *((bc, d) for bc, d in dens_bc.items())):
        try:
            tails[name] = fo.fit_tail(dens, fmin=2.0, min_count=5)
        except (InputError, SolverError) as exc:
            tails[name] = None
            res["data"][f"tail_error_{name}"] = str(exc)
    try:
        tails_fixed["pooled"] = fo.fit_tail(dens_pool, fmin=2.0, min_count=5, exponent=TAIL_FIXED_EXPONENT)
    except (InputError, SolverError) as exc:
        res["data"]["tail_error_pooled_fixed_exponent"] = str(exc)
    # errors from the scatter between samples (forces repeat along chains, so the counts are over-dispersed and the
    # likelihood's errors too small): samples resampled within each BC, when every BC of the fit has enough of them
    no_boot = {}
    for name, bcs_ in (("pooled", pooled_bcs), ("periodic", ["periodic"])):
        if tails.get(name) is None or any(bc not in per_bc_samples for bc in bcs_):
            continue
        if min(len(per_bc_samples[bc]) for bc in bcs_) < TAIL_BOOTSTRAP_MIN_SAMPLES:
            no_boot[name] = f"fewer than {TAIL_BOOTSTRAP_MIN_SAMPLES} samples per BC for a bootstrap"
            continue
        samples_ = [f for bc in bcs_ for f in per_bc_samples[bc]]
        strata_ = [bc for bc in bcs_ for _ in per_bc_samples[bc]]
        jobs = [(boots, None)] + ([(boots_fixed, TAIL_FIXED_EXPONENT)] if name in tails_fixed else [])
        for store, expo in jobs:
            try:
                store[name] = fo.bootstrap_tail(samples_, bins=bins, range=rng_f, fmin=2.0, min_count=5, exponent=expo,
                                                n_boot=TAIL_BOOTSTRAP, seed=TAIL_BOOTSTRAP_SEED, strata=strata_)
            except (InputError, SolverError) as exc:
                no_boot[name] = f"the bootstrap failed: {exc}"

    def _with_errors(fits_, boots_, name):
        """The fit of ``name`` with the bootstrap's errors when there is one, and a phrase saying which."""
        t_, b_ = fits_.get(name), boots_.get(name)
        if t_ is None:
            return None, None
        if b_ is not None:
            return b_.fit_with_errors(), (f"errors: bootstrap over the {b_.n_samples} samples ({b_.n_boot - b_.n_failed} "
                                          "replicates, resampled within each BC)")
        return t_, (f"errors: the fit's own ({t_.error_source}; no bootstrap over samples: "
                    f"{no_boot.get(name, 'not run')}), likely too small as forces repeated along chains make the "
                    "counts over-dispersed")

    tail, err_note = _with_errors(tails, boots, "pooled")
    tail_fixed, err_note_fixed = _with_errors(tails_fixed, boots_fixed, "pooled")
    res["data"]["tail"] = tail
    res["data"]["tails"] = tails
    res["data"]["tail_fixed_exponent"] = tail_fixed
    res["data"]["tail_bootstrap"] = boots
    tail_info = dict(n_forces=int(poolf.size), pooled_bcs=pooled_bcs, boundary_layer=cut, sizes=sizes_used,
                     n_samples={bc: len(per_bc_samples[bc]) for bc in pooled_bcs}, errors=err_note,
                     bc_agreement_with_periodic=agree,
                     by_bc={k: (v.as_dict() if v is not None else None) for k, v in tails.items() if k != "pooled"},
                     bootstrap=boots["pooled"].as_dict() if "pooled" in boots else None)
    if tail is not None:
        Q["tail_amplitude"] = _q("tail_amplitude", tail.amplitude, tail.amplitude_err, **tail_info,
                                 what="C of p(f) = C f^β exp(−γ f), f ≥ 2 (units aP), active contacts, binned Poisson "
                                      "maximum likelihood; periodic cells pooled with the BCs that agree with them after the "
                                      f"boundary layer is cut; {err_note}")
        Q["tail_exponent"] = _q("tail_exponent", tail.exponent, tail.exponent_err, errors=err_note,
                                what=f"β of the tail fit ({err_note})")
        Q["tail_rate"] = _q("tail_rate", tail.rate, tail.rate_err, errors=err_note, what=f"γ of the tail fit ({err_note})")
        # the paper's (ln C, β, γ) against ours, jointly, with the covariance of our errors
        dth = np.array([math.log(PAPER["tail_amplitude"][0]), PAPER["tail_exponent"][0], PAPER["tail_rate"][0]]) - tail.theta
        try:
            chi3 = float(dth @ np.linalg.solve(tail.cov, dth))
            chi2bg = float(dth[1:] @ np.linalg.solve(tail.cov[1:, 1:], dth[1:]))
        except np.linalg.LinAlgError:
            chi3 = chi2bg = float("nan")
        Q["tail_beta_gamma_correlation"] = _q(None, tail.beta_gamma_correlation, None, errors=err_note,
                                              paper_parameters_chi2_3dof=_f(chi3), paper_beta_gamma_chi2_2dof=_f(chi2bg),
                                              fit_correlation_lnC_beta_gamma=[[_f(v) for v in row_]
                                                                              for row_ in tails["pooled"].correlation],
                                              what="corr(β, γ) of the free tail fit (≈ 1: β and γ are nearly degenerate, "
                                                   f"a steeper power is traded for a slower exponential; {err_note})")
        Q["tail_paper_curve_chi2_per_bin"] = _q(None, tail.paper_chi2 / tail.n_bins, None, n_bins=tail.n_bins,
                                                our_fit_chi2_per_dof=_f(tail.dispersion),
                                                what="Pearson χ²/bin of the paper's curve 0.92 f^1.5 e^{−1.28 f} (integrated over "
                                                     "each bin) against our histogram, f ≥ 2; compare our_fit_chi2_per_dof, not 1: "
                                                     "repeated chain forces make the counts over-dispersed")
    else:
        for k in ("tail_amplitude", "tail_exponent", "tail_rate"):
            Q[k] = _q(k, float("nan"), None, error=res["data"].get("tail_error_pooled"))
    if tail_fixed is not None:
        fixed_what = (f"with β held at the paper's {TAIL_FIXED_EXPONENT:g} (pins γ: the free β and γ are nearly degenerate), "
                      f"f ≥ 2, same forces as tail_amplitude; {err_note_fixed}")
        Q["tail_rate_fixed_exponent"] = _q("tail_rate_fixed_exponent", tail_fixed.rate, tail_fixed.rate_err,
                                           exponent=TAIL_FIXED_EXPONENT, errors=err_note_fixed, what=f"γ {fixed_what}")
        Q["tail_amplitude_fixed_exponent"] = _q("tail_amplitude_fixed_exponent", tail_fixed.amplitude,
                                                tail_fixed.amplitude_err, exponent=TAIL_FIXED_EXPONENT,
                                                errors=err_note_fixed, chi2_per_dof=_f(tail_fixed.dispersion),
                                                what=f"C {fixed_what}")
    tp, err_p = _with_errors(tails, boots, "periodic")
    if tp is not None:
        Q["tail_exponent_periodic"] = _q("tail_exponent", tp.exponent, tp.exponent_err, errors=err_p,
                                         what=f"β, periodic cells only ({err_p})")
        Q["tail_rate_periodic"] = _q("tail_rate", tp.rate, tp.rate_err, errors=err_p, what=f"γ, periodic cells only ({err_p})")
    Q["p_f0"] = _q(None, float(dens_pool.density[0]), float(dens_pool.err[0]),
                   what="p(f → 0) (first bin): the paper says finite")
    Q["mean_active_force"] = _q(None, float(poolf.mean()), float(poolf.std() / np.sqrt(max(poolf.size, 1))),
                                what="mean active force / aP (= (1/√3)/(N*/N) in the bulk)")

    # ---------------------------------------------------------------- RVE (a): stress correlation length
    big_p = perdf[perdf["nx"] == perdf["nx"].max()]
    cors, ipl, wvar, chains = [], [], [], []
    P_iso = 1.0
    for _, row in big_p.iterrows():
        d = per_reads[row["path"]]
        s = d["sample"]
        P_iso = 0.5 * (d["stress"][0] + d["stress"][1])
        sig = rve.disc_stress(s.n_discs, d["i"], d["j"], d["dir"], d["force"], d["spacing"])
        pres = 0.5 * (sig[:, 0] + sig[:, 1])
        rmax = min(0.5 * float(np.min(s.box)) - 0.5, CORRELATION_RMAX)
        c = rve.correlation_function(s.x, pres, rmax=rmax, bin_width=0.5, box=s.box, mean=P_iso)
        cors.append(c)
        ipl.append(c[2] / s.n_discs)
        m_max = int(np.min(s.box) // 2)
        sides, var, _ = rve.window_variance(s.x, pres, s.box, range(2, m_max + 1))
        wvar.append(var)
        smax = int(min(np.floor(0.5 * float(np.min(s.box)) / d["spacing"] - 1), CORRELATION_RMAX))
        cs = rve.chain_correlation(d["mid"], d["force"], d["dir"], smax=smax, box=s.box, spacing=d["spacing"])
        chains.append((cs[0], cs[1], cs[2], None))
    r_c, C, C_sem, n_c = rve.merge_correlations(cors)
    integral = rve.integral_length(r_c, C, np.mean(ipl, axis=0), SQRT3 / 2)
    wvar = np.array(wvar)
    wmean = wvar.mean(axis=0)
    wsem = wvar.std(axis=0, ddof=1) / np.sqrt(len(wvar)) if len(wvar) > 1 else None
    cell_label = f"{int(big_p['nx'].iloc[0])}x{int(big_p['ny'].iloc[0])}"
    try:
        lw, lwe, S_v, S_ve = rve.window_rve_size(sides, wmean, P_iso, tolerance=0.1, wmin=3.0, variances_err=wsem)
        Q["rve_stress_window_length"] = _q("rve_length", lw, lwe, n_samples=int(len(big_p)), cell=cell_label,
                                           S_v=S_v, S_v_err=S_ve,
                                           what="window side at which the coarse-grained pressure fluctuates by 10 % of P "
                                                "(Var_w = S_v/w², fitted for w ≥ 3a)")
    except InputError as exc:
        lw = None
        Q["rve_stress_window_length"] = _q("rve_length", float("nan"), None, error=str(exc))
    s_ch, C_ch, C_ch_sem, n_ch = rve.merge_correlations(chains)
    try:
        chfit = rve.correlation_length(s_ch, C_ch, C_ch_sem if n_ch > 1 else None, rmin=1.0, rmax=10.0)
        Q["rve_chain_correlation_length"] = _q("rve_length", chfit.length, chfit.length_err, n_samples=int(n_ch),
                                               cell=cell_label,
                                               what="ξ of the force correlation along lattice lines, C(s) ≈ A e^{−s/ξ}")
    except InputError as exc:
        chfit = None
        Q["rve_chain_correlation_length"] = _q("rve_length", float("nan"), None, error=str(exc))
    Q["local_pressure_integral_length"] = _q(None, integral, None, cell=cell_label,
                                             what="√(S/2π) of the local (per-disc) pressure correlation C_p(r): "
                                                  "the point-to-point stress correlation is short-ranged")
    res["data"]["correlation"] = {"r": r_c, "C": C, "sem": C_sem, "integral_length": integral,
                                  "window_sides": sides, "window_var": wmean, "window_sem": wsem, "window_length": lw,
                                  "P": P_iso, "chain_s": s_ch, "chain_C": C_ch, "chain_sem": C_ch_sem, "chain_fit": chfit}

    # ---------------------------------------------------------------- RVE (b): disturbance attenuation
    if perturbations:
        r_all = np.concatenate([p["r"] for p in perturbations])
        v_all = np.concatenate([p["abs_df"] for p in perturbations])
        g_all = np.concatenate([np.full(p["r"].shape, p["group"]) for p in perturbations])
        ch_all = np.concatenate([p["changed"].astype(float) for p in perturbations])
        nx_b = max(sc.periodic_nx)
        rmax = 0.5 * min(float(nx_b), square_cell(nx_b)[1] * SQRT3 / 2)
        prof = rve.radial_profile(r_all, v_all, bin_width=1.0, rmax=rmax, groups=g_all if len(perturbations) > 1 else None)
        chprof = rve.radial_profile(r_all, ch_all, bin_width=1.0, rmax=rmax, groups=g_all if len(perturbations) > 1 else None)
        try:
            afit = rve.attenuation_length(prof, rmin=1.0, offset=True)
            near = float(afit(1.0))
            Q["rve_disturbance_length"] = _q("rve_length", afit.length, afit.length_err, n_disturbances=len(perturbations),
                                             background=_f(afit.offset), background_err=_f(afit.offset_err),
                                             background_over_near=_f(afit.offset / near) if near > 0 else None,
                                             cell=f"{nx_b}x{square_cell(nx_b)[1]}",
                                             what="l of mean |Δf|/aP ≈ c + A e^{−r/l} after changing one disc's δ to 0 or α "
                                                  "(c: the part that does not decay within the cell)")
            Q["disturbance_switched_contacts"] = _q(None, float(np.mean([p["changed"].sum() for p in perturbations])), None,
                                                    what="mean number of contacts that open or close after one disc's δ changes")
        except InputError as exc:
            afit = None
            Q["rve_disturbance_length"] = _q("rve_length", float("nan"), None, error=str(exc))
        res["data"]["disturbance"] = {"profile": prof, "changed": chprof, "fit": afit,
                                      "seconds": [float(p["seconds"]) for p in perturbations]}

    # ---------------------------------------------------------------- RVE (c): wall depth
    wall = {}
    for bc in ("walls", "pressure"):
        dfb = hexdf[(hexdf["bc"] == bc) & (hexdf["size"] == hexdf["size"].max())]
        dd, aa, ff, gg = [], [], [], []
        for k, (_, row) in enumerate(dfb.iterrows()):
            d = hex_reads.get(row["path"]) or _read(row["path"])
            dd.append(d["dist"]); aa.append(d["active"].astype(float)); gg.append(np.full(d["dist"].shape, k))
            ff.append(d["force"] / (d["spacing"] * 0.5 * (d["stress"][0] + d["stress"][1])))
        dd, aa, ff, gg = map(np.concatenate, (dd, aa, ff, gg))
        w = SQRT3 / 4
        grp = gg if len(dfb) > 1 else None
        pa = rve.radial_profile(dd, aa, bin_width=w, rmin=-w / 2, groups=grp)
        pf = rve.radial_profile(dd, ff, bin_width=w, rmin=-w / 2, groups=grp)
        try:
            fa = rve.boundary_depth(pa)
        except InputError as exc:
            fa = None
            wall[f"{bc}_error"] = str(exc)
        try:
            ffit = rve.boundary_depth(pf)
        except InputError:
            ffit = None
        wall[bc] = {"active": pa, "force": pf, "fit_active": fa, "fit_force": ffit, "p": int(dfb["size"].max())}
    res["data"]["wall"] = wall
    fw = wall["walls"]["fit_active"]
    Q["rve_wall_depth"] = _q("rve_length", fw.length if fw else float("nan"), fw.length_err if fw else None,
                             p=wall["walls"]["p"], bulk_value=_f(fw.offset) if fw else None,
                             what="depth l of N*/N(d) = y∞ + B e^{−d/l}, rigid walls, largest hexagon")
    fpz = wall["pressure"]["fit_active"]
    Q["rve_wall_depth_pressure"] = _q("rve_length", fpz.length if fpz else float("nan"), fpz.length_err if fpz else None,
                                      p=wall["pressure"]["p"], bulk_value=_f(fpz.offset) if fpz else None,
                                      what="depth l of N*/N(d), free boundary under pressure, largest hexagon")

    # ---------------------------------------------------------------- biaxial
    bi = frames["biaxial"].copy()
    bi["r"] = (bi["s11"] / bi["s22"]).round(6)
    bi["size"] = bi["nx"].astype(float)
    bi["e11a"] = bi["eps11"] / bi["alpha"]
    bi["e22a"] = bi["eps22"] / bi["alpha"]
    bi["af23"] = 0.5 * (bi["af2"] + bi["af3"])
    # caps on λ_k from the weakest closed lattice line of each periodic cell (analysis.biaxial.wrapping_line_bounds)
    caps = {}
    for (geom, smp), g0 in bi.groupby(["geometry", "sample"]):
        d0 = _read(g0["path"].iloc[0])
        s0 = d0["sample"]
        caps[(geom, smp)] = bx.wrapping_line_bounds(s0.n_discs, s0.bond_i, s0.bond_j, s0.bond_dir, s0.h0, s0.spacing)
    cap_arr = np.array([caps[(g_, s_)] for g_, s_ in zip(bi["geometry"], bi["sample"])])
    lam_arr = bi[["lambda1", "lambda2", "lambda3"]].to_numpy(float)
    on_cap = np.abs(lam_arr - cap_arr) <= 1e-6 * bi["alpha"].to_numpy(float)[:, None]
    bi["row_capped1"] = on_cap[:, 0].astype(float)
    bi["row_capped23"] = (on_cap[:, 1] | on_cap[:, 2]).astype(float)
    bi["cap1_over_alpha"] = cap_arr[:, 0] / bi["alpha"]
    brows = []
    for r, g in bi.groupby("r", sort=True):
        row = {"r": float(r), "s11": float(g["s11"].iloc[0]), "s22": float(g["s22"].iloc[0])}
        for qn in ("e11a", "e22a", "af1", "af23", "active_fraction"):
            fr = fs.finite_size_limits(g, qn, methods={"periodic": "auto"},
                                       min_size={"periodic": sc.periodic_min_nx - 1e-9})
            lim = fr.limits["periodic"]
            row[qn], row[qn + "_err"], row[qn + "_method"] = lim.value, lim.err, lim.method
            big = fr.table[fr.table["size"] == fr.table["size"].max()]
            row[qn + "_largest"], row[qn + "_largest_sem"] = float(big["mean"].iloc[0]), float(big["sem"].iloc[0])
        row["row_capped1"] = float(g["row_capped1"].mean())
        row["row_capped23"] = float(g["row_capped23"].mean())
        row["cap1_over_alpha_largest"] = float(g[g["size"] == g["size"].max()]["cap1_over_alpha"].mean())
        brows.append(row)
    btab = pd.DataFrame(brows).sort_values("r").reset_index(drop=True)
    res["data"]["biaxial"] = btab
    if "biaxial-pressure" in frames:
        bp = frames["biaxial-pressure"].copy()
        bp["r"] = (bp["s11"] / bp["s22"]).round(6)
        bp["size"] = bp["nx"].astype(float)
        bp["e11a"], bp["e22a"] = bp["eps11"] / bp["alpha"], bp["eps22"] / bp["alpha"]
        prow = []
        for r, g in bp.groupby("r", sort=True):
            row = {"r": float(r), "s11": float(g["s11"].iloc[0]), "s22": float(g["s22"].iloc[0])}
            for qn in ("e11a", "e22a"):
                lim = fs.finite_size_limits(g, qn, methods={"pressure": "linear" if g["size"].nunique() > 1 else "plateau"}
                                            ).limits["pressure"]
                row[qn], row[qn + "_err"], row[qn + "_method"] = lim.value, lim.err, lim.method
            prow.append(row)
        ptab = pd.DataFrame(prow).sort_values("r").reset_index(drop=True)
        res["data"]["biaxial_pressure"] = ptab
        for _, row in ptab.iterrows():
            tag = f"r={row['r']:.4g}"
            Q[f"biaxial_pressure_eps11_over_alpha_{tag}"] = _q(None, row["e11a"], row["e11a_err"], method=row["e11a_method"],
                                                               what=f"ε11/α, square blocks under pressure BC, L → ∞, {tag}")
            Q[f"biaxial_pressure_eps22_over_alpha_{tag}"] = _q(None, row["e22a"], row["e22a_err"], method=row["e22a_method"],
                                                               what=f"ε22/α, square blocks under pressure BC, L → ∞, {tag}")
    res["data"]["biaxial_samples"] = bi
    # the envelope is drawn through the loads whose strain is a bulk property: a load that drives λ1 (or λ2, λ3)
    # onto the cap of the weakest closed lattice line in most samples is a periodic-cell artefact and left out
    free = ((btab["row_capped1"] < 0.5) & (btab["row_capped23"] < 0.5)).to_numpy()
    bt = btab[free] if free.sum() >= 2 else btab
    env11, env22 = bx.envelope_curve(bt["s11"], bt["s22"], bt["e11a"], bt["e22a"], asymptote_alpha=1.0)
    res["data"]["envelope"] = (env11, env22)
    res["data"]["envelope_loads"] = bt["r"].tolist()
    res["data"]["tangent_polygon"] = bx.tangent_polygon(bt["s11"], bt["s22"], bt["e11a"], bt["e22a"])
    viol = bx.convexity_violations(btab["s11"], btab["s22"], btab["e11a"], btab["e22a"])
    for _, row in btab.iterrows():
        tag = f"r={row['r']:.4g}"
        Q[f"biaxial_eps11_over_alpha_{tag}"] = _q(None, row["e11a"], row["e11a_err"], method=row["e11a_method"],
                                                  what=f"ε11/α, L → ∞, {tag}")
        Q[f"biaxial_eps22_over_alpha_{tag}"] = _q(None, row["e22a"], row["e22a_err"], method=row["e22a_method"],
                                                  what=f"ε22/α, L → ∞, {tag}")
        Q[f"biaxial_active_fraction_dir1_{tag}"] = _q(None, row["af1"], row["af1_err"], what=f"N1*/N1, {tag} (fig. 6)")
        Q[f"biaxial_active_fraction_dir23_{tag}"] = _q(None, row["af23"], row["af23_err"], what=f"N2,3*/N2,3, {tag} (fig. 6)")
        Q[f"biaxial_line_capped_{tag}"] = _q(None, row["row_capped1"], None, directions_2_3=_f(row["row_capped23"]),
                                             cap1_over_alpha_largest=_f(row["cap1_over_alpha_largest"]),
                                             what=f"fraction of samples whose λ1 equals the cap of the weakest closed row "
                                                  f"(a wrapping line closed end to end), {tag}")
    # asymptote margins: ε11/α ≤ 1/2 and ε22/α ≤ 2/3 − ε11/(3α) for every load
    m1 = 0.5 - btab["e11a"].to_numpy()
    m2 = 2.0 / 3.0 - btab["e22a"].to_numpy() - btab["e11a"].to_numpy() / 3.0
    Q["biaxial_asymptote_margin_eps11"] = _q(None, float(m1.min()), None, at_r=float(btab["r"].iloc[int(np.argmin(m1))]),
                                             what="min over r of α/2 − ε11 (in units of α): ≥ 0, → 0 as r → ∞")
    Q["biaxial_asymptote_margin_eps22"] = _q(None, float(m2.min()), None, at_r=float(btab["r"].iloc[int(np.argmin(m2))]),
                                             what="min over r of 2α/3 − ε11/3 − ε22 (units of α): ≥ 0, → 0 as r → 1/3")
    Q["biaxial_convexity_violations"] = _q(None, float(viol), None, what="points outside another load's supporting line (0 expected)")
    iso_r = btab.iloc[int(np.argmin(np.abs(btab["r"] - 1.0)))]
    Q["biaxial_r1_lambda_over_alpha"] = _q("lambda_over_alpha", 0.5 * (iso_r["e11a"] + iso_r["e22a"]),
                                           0.5 * math.hypot(iso_r["e11a_err"], iso_r["e22a_err"]),
                                           what="λ/α from the r = 1 biaxial point (same law as the isotropic campaign)")

    # fig. 7: p_1, p_2 at r = 1/2, unit a(σ11+σ22)/2, each the density of the active forces of its direction
    # (the definition of fig. 3, per direction); the per-contact normalisation is reported beside it
    g = bi[(np.abs(bi["r"] - 0.5) < 1e-6) & (bi["size"] == bi["size"].max())]
    f1, f2, n1, n2 = [], [], 0, 0
    for _, row in g.iterrows():
        d = _read(row["path"])
        unit = d["spacing"] * 0.5 * (d["stress"][0] + d["stress"][1])
        k = d["dir"]
        f1.append(d["force"][(k == 1) & d["active"]] / unit)
        f2.append(d["force"][(k != 1) & d["active"]] / unit)
        n1 += int((k == 1).sum()); n2 += int((k != 1).sum())
    f1, f2 = np.concatenate(f1), np.concatenate(f2)
    r7 = (0.0, max(6.0, float(np.quantile(np.concatenate([f1, f2]), 0.9999))))
    p1 = fo.force_density(f1, bins=40, range=r7)
    p2 = fo.force_density(f2, bins=40, range=r7)
    res["data"]["fig7"] = {"p1": p1, "p2": p2, "n_contacts": (n1, n2), "n_active": (int(f1.size), int(f2.size)),
                           "cell": str(g["size_label"].iloc[0]) if "size_label" in g else "", "n_samples": int(len(g))}

    def _ratio(sel, per_contact):
        a = np.sum(p1.counts[sel]) / (n1 if per_contact else max(f1.size, 1))
        b = np.sum(p2.counts[sel]) / (n2 if per_contact else max(f2.size, 1))
        ca, cb = np.sum(p1.counts[sel]), np.sum(p2.counts[sel])
        err = (a / b) * math.sqrt(1 / max(ca, 1) + 1 / max(cb, 1)) if b > 0 else None
        return (a / b if b > 0 else float("nan")), err

    small = p1.centers < 0.5
    large = p1.centers > 2.0
    for tag, sel, word in (("small_f", small, "f < 0.5"), ("large_f", large, "f > 2")):
        v, e = _ratio(sel, False)
        vc, ec = _ratio(sel, True)
        Q[f"fig7_p1_over_p2_{tag}"] = _q(None, v, e, per_contact=_f(vc), per_contact_err=_f(ec),
                                         what=f"∫_{{{word}}} p1 / ∫_{{{word}}} p2 at r = 1/2, densities of active forces "
                                              f"(paper: {'≈ 1' if tag == 'small_f' else '≪ 1'})")
    (a_s, e_s), (a_l, e_l) = _ratio(small, False), _ratio(large, False)
    if a_l and np.isfinite(a_l) and a_l > 0:
        Q["fig7_anisotropy_contrast"] = _q(None, a_s / a_l, (a_s / a_l) * math.hypot((e_s or 0) / a_s, (e_l or 0) / a_l),
                                           what="(p1/p2 at f < 0.5) / (p1/p2 at f > 2), r = 1/2: independent of the "
                                                "normalisation; > 1 means the anisotropy sits in the strong forces")

    # ---------------------------------------------------------------- bookkeeping
    allrows = pd.concat(list(frames.values()), ignore_index=True)
    res["counts"] = {"samples": int(len(allrows)), "certified": int(allrows["cert_ok"].astype(bool).sum()),
                     "by_campaign": {k: int(len(v)) for k, v in frames.items()},
                     "disturbances": len(perturbations or []), "iso_by_bc": n_iso}
    res["solve_seconds"] = {k: {"median": float(np.median(v["seconds"])), "total": float(np.sum(v["seconds"])),
                                "max": float(np.max(v["seconds"]))} for k, v in frames.items()}
    res["methods"] = sorted(set(map(str, allrows["method"])))
    res["scale"] = sc.as_dict()
    res["frames"] = {"iso": iso, "periodic": perdf}
    return res


# --------------------------------------------------------------------------- the job

def reproduce(scale="default", out="reproduce_out", workers=None, scheduler=None, progress=True) -> dict:
    """Run the campaigns of ``scale``, analyse, and write report.html, report.md, fig1–7.png, summary.json.

    Returns the summary dict written to ``OUT/summary.json``.
    """
    from .plotting import paper as figs
    from .provenance import provenance

    sc = get_scale(scale)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    frames = run_campaigns(sc, out, workers=workers, scheduler=scheduler, progress=progress)
    missing = frames.pop("_missing", {})
    t_camp = time.perf_counter() - t0
    pert = run_perturbations(frames, sc, out, workers=workers, progress=progress)
    t_pert = time.perf_counter() - t0 - t_camp
    res = analyse(frames, pert, sc)
    t_an = time.perf_counter() - t0 - t_camp - t_pert
    paths = figs.write_all(res, out, scale=sc)
    t_fig = time.perf_counter() - t0 - t_camp - t_pert - t_an
    summary = {
        "scale": sc.as_dict(),
        "quantities": res["quantities"],
        "counts": {**res["counts"], "unfinished": missing},
        "solve_seconds": res["solve_seconds"],
        "methods": res["methods"],
        "timing_seconds": {"campaigns": t_camp, "disturbances": t_pert, "analysis": t_an, "figures": t_fig,
                           "total": time.perf_counter() - t0},
        "campaigns": {k: v for k, v in campaign_specs(sc).items()},
        "stores": {k: str(out / "store" / k) for k in frames},
        "figures": {k: str(v.name) for k, v in paths.items()},
        "provenance": provenance(),
        "notes": interpretation(res),
    }
    from .io import to_json
    (out / "summary.json").write_text(json.dumps(json.loads(to_json(summary)), indent=1, ensure_ascii=False), encoding="utf-8")
    write_markdown(summary, out / "report.md")
    write_html(summary, paths, out / "report.html")
    summary["timing_seconds"]["total"] = time.perf_counter() - t0
    if progress:
        print(f"forcechain reproduce: wrote {out}/report.html, report.md, summary.json and "
              f"{len(paths)} figures in {summary['timing_seconds']['total']:.0f} s", file=sys.stderr)
    return summary


def reproduce_cli(args) -> int:
    """``forcechain reproduce`` entry point (called by :mod:`forcechain.cli`)."""
    s = reproduce(scale=args.scale, out=args.out, workers=args.workers, scheduler=args.scheduler,
                  progress=args.progress)
    rows = [(k, v) for k, v in s["quantities"].items() if v.get("paper") is not None]
    print(f"{'quantity':40s} {'paper':>14s} {'ours':>18s} {'z':>6s}")
    for k, v in rows:
        pe = "" if v["paper_err"] is None else f" ± {v['paper_err']:g}"
        oe = "" if v["ours_err"] is None else f" ± {v['ours_err']:.2g}"
        ours = "n/a" if v["ours"] is None else f"{v['ours']:.4g}{oe}"
        z = "" if v["z"] is None else f"{v['z']:+.1f}"
        print(f"{k:40s} {str(v['paper']) + pe:>14s} {ours:>18s} {z:>6s}")
    print(f"report: {Path(args.out) / 'report.html'}")
    return 0


# --------------------------------------------------------------------------- interpretation and reports

def interpretation(res) -> list[str]:
    """Plain-text notes on each comparison, built from the numbers (no fixed conclusions)."""
    Q = res["quantities"]
    notes = []
    sc = res.get("scale", {})
    if sc and min(sc.get("periodic_nx", [40])) < 30:
        notes.append(f"Scale {sc.get('name')}: periodic cells as small as {min(sc['periodic_nx'])} discs per side are in the "
                     "wrapping-line regime of THEORY.md §6; their numbers check the pipeline, not the physics.")

    def zq(name):
        v = Q.get(name) or {}
        return v.get("z"), v

    z, v = zq("active_fraction_limit")
    if z is not None:
        lim = {bc: Q.get(f"active_fraction_limit_{bc}", {}) for bc in ("walls", "pressure", "periodic")}
        parts = ", ".join(f"{bc} {d.get('ours', float('nan')):.4f} ± {d.get('ours_err') or float('nan'):.4f} ({d.get('method')})"
                          for bc, d in lim.items() if d)
        verdict = "agrees with" if abs(z) <= 2 else "differs from"
        notes.append(f"N*/N: the combined limit {v['ours']:.4f} ± {v['ours_err']:.4f} {verdict} the paper's 0.393 ± 0.003 "
                     f"(z = {z:+.1f}). Per BC: {parts}. BC consistency χ² = {v.get('bc_consistency_chi2', float('nan')):.1f} "
                     f"for {v.get('bc_dof')} dof.")
        per = lim.get("periodic") or {}
        for bc in ("walls", "pressure"):
            d, qd = lim.get(bc) or {}, Q.get(f"active_fraction_limit_{bc}_quadratic") or {}
            if not (d and per and d.get("ours_err") and per.get("ours_err")):
                continue
            dz = (d["ours"] - per["ours"]) / math.hypot(d["ours_err"], per["ours_err"])
            if abs(dz) > 2 and qd.get("ours") is not None:
                qz = (qd["ours"] - per["ours"]) / math.hypot(qd["ours_err"], per["ours_err"])
                notes.append(f"N*/N, {bc}: the linear fit in 1/p ends {d['ours'] - per['ours']:+.4f} ({dz:+.1f}σ) from the "
                             f"boundary-free periodic plateau; with a quadratic term it gives {qd['ours']:.4f} ± {qd['ours_err']:.4f} "
                             f"({qz:+.1f}σ from the plateau, {(qd['ours'] - 0.393) / math.hypot(qd['ours_err'], 0.003):+.1f}σ from 0.393). "
                             "The boundary layer (its depth is the RVE (c) length) is not thin compared with the smaller "
                             "hexagons, so the weight of the layer is 2l/R − (l/R)², not ∝ 1/p: the linear law has curvature. "
                             "The periodic plateau, free of any boundary, is the cleanest estimate of the limit.")
        w = lim.get("walls") or {}
        if w.get("slope") is not None:
            notes.append(f"Walls: N*/N rises with p, slope {w['slope']:.3g} ± {w['slope_err']:.2g} against 1/p "
                         "(fewer active contacts near a rigid wall); pressure: slope "
                         f"{(lim.get('pressure') or {}).get('slope') or float('nan'):.3g} (more active contacts on a loaded free boundary).")
    z, v = zq("lambda_over_alpha_limit")
    if z is not None:
        parts = ", ".join(f"{bc} {Q[f'lambda_over_alpha_limit_{bc}']['ours']:.4f} ± {Q[f'lambda_over_alpha_limit_{bc}']['ours_err']:.4f}"
                          for bc in ("walls", "pressure", "periodic") if f"lambda_over_alpha_limit_{bc}" in Q)
        verdict = "agrees with" if abs(z) <= 2 else "differs from"
        notes.append(f"λ/α: {v['ours']:.4f} ± {v['ours_err']:.4f} {verdict} 0.344 ± 0.003 (z = {z:+.1f}); per BC: {parts}.")
        per = Q.get("lambda_over_alpha_limit_periodic") or {}
        if per.get("slope") is not None and per.get("slope_err"):
            notes.append(f"λ/α in periodic cells against 1/p: slope {per['slope']:.3g} ± {per['slope_err']:.2g} "
                         f"({abs(per['slope']) / per['slope_err']:.1f}σ), so the {per.get('method')} is "
                         + ("justified." if per.get("method") == "linear" or abs(per["slope"]) < 3 * per["slope_err"]
                            else "questionable."))
    zk, vk = zq("k_packing")
    zl, vl = zq("k_from_paper_lambda")
    if vk.get("ours") is not None:
        notes.append(f"k: from the actual disc and strained-cell areas {vk['ours']:.4f} ± {vk['ours_err'] or float('nan'):.4f} "
                     f"(z = {zk if zk is None else round(zk, 1)} against 0.312 ± 0.006). The paper's k is exactly its λ/α restated: "
                     f"1 − 2·0.344 = {vl['ours']:.3f} ± {vl['ours_err']:.3f}, the same value and twice the error, so k and λ/α "
                     "are one measurement, not two.")
    if (Q.get("tail_exponent") or {}).get("ours") is not None:
        a, b, c = Q["tail_amplitude"], Q["tail_exponent"], Q["tail_rate"]
        rho = (Q.get("tail_beta_gamma_correlation") or {}).get("ours")
        pc = Q.get("tail_paper_curve_chi2_per_bin") or {}
        txt = (f"Tail p(f) for f ≥ 2 (aP units, {a.get('n_forces')} active forces of {', '.join(a.get('pooled_bcs') or [])}, "
               f"{a.get('boundary_layer')}a boundary layer cut; binned Poisson maximum likelihood, {a.get('errors')}): "
               f"C = {a['ours']:.3f} ± {a['ours_err']:.2g}, β = {b['ours']:.3f} ± {b['ours_err']:.2g}, "
               f"γ = {c['ours']:.3f} ± {c['ours_err']:.2g} (paper 0.92, 1.5, 1.28, no errors given). The three parameters "
               f"are nearly degenerate (corr(β, γ) = {rho if rho is None else round(rho, 3)}: a steeper power law is traded "
               "for a slower exponential along a ridge of the likelihood), so β and γ alone are poorly determined and "
               "their z-scores are not independent")
        rq = Q.get("tail_beta_gamma_correlation") or {}
        if rq.get("paper_parameters_chi2_3dof") is not None:
            txt += (f"; jointly, with the covariance of our errors, the paper's (C, β, γ) lie at χ² = "
                    f"{rq['paper_parameters_chi2_3dof']:.1f} for 3 dof from ours, its (β, γ) at "
                    f"{rq['paper_beta_gamma_chi2_2dof']:.1f} for 2 dof")
        rf, af = Q.get("tail_rate_fixed_exponent") or {}, Q.get("tail_amplitude_fixed_exponent") or {}
        if rf.get("ours") is not None and af.get("ours") is not None:
            txt += (f"; with β held at the paper's {rf.get('exponent'):g}, γ = {rf['ours']:.3f} ± {rf['ours_err'] or float('nan'):.3f} "
                    f"and C = {af['ours']:.3f} ± {af['ours_err'] or float('nan'):.3f} (paper 1.28 and 0.92)")
        if pc.get("ours") is not None:
            txt += (f". The paper's curve gives χ²/bin = {pc['ours']:.2f} on our histogram, our own fit χ²/dof = "
                    f"{pc.get('our_fit_chi2_per_dof') or float('nan'):.2f}: forces repeated along straight chains make the "
                    "counts over-dispersed, so neither is expected near 1")
        notes.append(txt + ".")
    ag = (Q.get("tail_amplitude") or {}).get("bc_agreement_with_periodic") or {}
    for bc, rows_ in ag.items():
        if rows_:
            txt = ", ".join(f"{r['width']:g}a → {r['chi2_per_bin']:.2f}" for r in rows_)
            notes.append(f"p(f), {bc} against periodic cells, χ²/bin by the width of the boundary layer discarded: {txt} "
                         "(≈ 1 means the same density).")
    for name, label in (("rve_stress_window_length", "coarse-grained stress (10 % window)"),
                        ("rve_chain_correlation_length", "force correlation along chains"),
                        ("rve_disturbance_length", "disturbance attenuation length"),
                        ("rve_wall_depth", "wall-effect depth (walls)"), ("rve_wall_depth_pressure", "wall-effect depth (pressure)")):
        v = Q.get(name)
        if v and v.get("ours") is not None:
            notes.append(f"RVE, {label}: {v['ours']:.3g} ± {(v['ours_err'] or float('nan')):.2g} a (paper: ~10 a, an order of magnitude).")
    m1 = Q.get("biaxial_asymptote_margin_eps11") or {}
    m2 = Q.get("biaxial_asymptote_margin_eps22") or {}
    if m1.get("ours") is not None and m2.get("ours") is not None:
        notes.append(f"Biaxial: every strain lies inside both asymptotes (smallest margins {m1['ours']:.3f}α to ε11 = α/2 "
                     f"at r = {m1.get('at_r'):.3g}, {m2['ours']:.3f}α to ε22 = 2α/3 − ε11/3 at r = {m2.get('at_r'):.3g}); "
                     f"{int((Q.get('biaxial_convexity_violations') or {}).get('ours') or 0)} point(s) lie outside another load's "
                     "supporting line (0 for exact optimal strains; averaged/extrapolated points may violate it within errors).")
    capped = [(k.split("=")[1], v) for k, v in Q.items() if k.startswith("biaxial_line_capped_r=")]
    hit = [(r_, v) for r_, v in capped if (v.get("ours") or 0) > 0]
    if hit:
        txt = ", ".join(f"r = {r_}: {v['ours']:.0%}" for r_, v in hit)
        cap = hit[-1][1].get("cap1_over_alpha_largest")
        notes.append(f"Biaxial, finite-size artefact of periodic cells: λ1 = ε11 sits exactly on the bound set by the weakest "
                     f"closed row (Σ_row δu = L·aλ1 ≤ Σ_row h0) in {txt} of the samples (cap ≈ {cap:.3f}α in the largest cells). "
                     "There a straight wrapping row is closed end to end and the strain is that of one row, not of the bulk: "
                     "the loads r = 3 and 10 then give the same vertex (same strain), and ε11 can approach α/2 only as the "
                     "row-mean fluctuation ~α/√L shrinks. The paper's points for large r need samples much larger than these.")
    r1 = Q.get("biaxial_r1_lambda_over_alpha") or {}
    if r1.get("ours") is not None:
        notes.append(f"The r = 1 biaxial point gives λ/α = {r1['ours']:.4f} ± {(r1.get('ours_err') or float('nan')):.4f}, "
                     "an independent check of the isotropic campaign (different cells).")
    s_, l_ = Q.get("fig7_p1_over_p2_small_f") or {}, Q.get("fig7_p1_over_p2_large_f") or {}
    if s_.get("ours") is not None and l_.get("ours") is not None:
        notes.append(f"Fig. 7 (r = 1/2): among active contacts, weak forces (f < 0.5) are {s_['ours']:.2f} times as "
                     f"frequent in direction 1 as in 2, 3, strong ones (f > 2) {l_['ours']:.3f} times (per contact of the "
                     f"direction, active or not: {s_.get('per_contact') or float('nan'):.2f} and {l_.get('per_contact') or float('nan'):.3f}). "
                     "The paper: p1 ≃ p2 at small f, p1 ≪ p2 at large f.")
    return notes


def _fmt(v, err=None, digits=4):
    if v is None:
        return "—"
    if isinstance(v, str):
        return v
    s = f"{v:.{digits}g}"
    if err is not None:
        s += f" ± {err:.2g}"
    return s


def _table_rows(summary):
    for k, v in summary["quantities"].items():
        paper = "—" if v.get("paper") is None else (_fmt(v["paper"]) + ("" if v.get("paper_err") is None else f" ± {v['paper_err']:g}"))
        yield k, paper, _fmt(v.get("ours"), v.get("ours_err")), ("—" if v.get("z") is None else f"{v['z']:+.2f}"), v.get("what", "")


def write_markdown(summary, path) -> Path:
    sc = summary["scale"]
    L = [f"# forcechain reproduce — scale `{sc['name']}`", "",
         "Ouaguenouni & Roux, *Contact disorder and force distribution in granular materials* (Powders & Grains 97), "
         "recomputed exactly (LP optimum, certified) with forcechain.", "",
         f"- hexagons p = {sc['hex_p']} × {sc['hex_samples']} samples (walls, pressure); periodic cells "
         f"{sc['periodic_cells']} × {sc['periodic_samples']}; biaxial cells {sc['biaxial_cells']} × {sc['biaxial_samples']} "
         f"× 7 loads; {summary['counts']['disturbances']} disturbances; α = {sc['alpha']}.",
         f"- samples solved: {summary['counts']['samples']} ({summary['counts']['certified']} certified); methods: "
         f"{', '.join(summary['methods'])}.",
         f"- wall time: {summary['timing_seconds']['total']:.0f} s (campaigns {summary['timing_seconds']['campaigns']:.0f} s, "
         f"disturbances {summary['timing_seconds']['disturbances']:.0f} s).", "",
         "## Results", "", "| quantity | paper | ours | z | what |", "|---|---|---|---|---|"]
    for row in _table_rows(summary):
        L.append("| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |")
    L += ["", "z = (ours − paper)/√(σ_ours² + σ_paper²); a paper value without an error counts as exact.", "",
          "## Discussion", ""]
    L += [f"- {n}" for n in summary["notes"]]
    L += ["", "## Figures", ""] + [f"![{k}]({v})" for k, v in summary["figures"].items()]
    L += ["", "## Provenance", "", "```", json.dumps(summary["provenance"], indent=1), "```", ""]
    Path(path).write_text("\n".join(L), encoding="utf-8")
    return Path(path)


def write_html(summary, fig_paths, path) -> Path:
    import html
    sc = summary["scale"]
    rows = "\n".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>"
                     for row in _table_rows(summary))
    figs = []
    for k, p in fig_paths.items():
        b64 = base64.b64encode(Path(p).read_bytes()).decode("ascii")
        figs.append(f'<figure><img alt="{k}" src="data:image/png;base64,{b64}"><figcaption>{html.escape(k)}</figcaption></figure>')
    notes = "\n".join(f"<li>{html.escape(n)}</li>" for n in summary["notes"])
    doc = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>forcechain reproduce ({html.escape(sc['name'])})</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}}
table{{border-collapse:collapse;font-size:0.9em}}td,th{{border:1px solid #bbb;padding:2px 6px}}
img{{max-width:100%}}figure{{margin:1em 0}}code,pre{{background:#f4f4f4}}</style></head><body>
<h1>forcechain reproduce — scale <code>{html.escape(sc['name'])}</code></h1>
<p>Ouaguenouni &amp; Roux, <em>Contact disorder and force distribution in granular materials</em>, recomputed exactly.
Hexagons p = {sc['hex_p']} × {sc['hex_samples']}; periodic {sc['periodic_cells']} × {sc['periodic_samples']};
biaxial {sc['biaxial_cells']} × {sc['biaxial_samples']} × 7 loads; α = {sc['alpha']}.
{summary['counts']['samples']} samples ({summary['counts']['certified']} certified), {summary['counts']['disturbances']} disturbances,
{summary['timing_seconds']['total']:.0f} s.</p>
<h2>Results</h2><table><tr><th>quantity</th><th>paper</th><th>ours</th><th>z</th><th>what</th></tr>
{rows}</table>
<p>z = (ours − paper)/√(σ_ours² + σ_paper²).</p>
<h2>Discussion</h2><ul>{notes}</ul>
<h2>Figures</h2>{''.join(figs)}
<h2>Provenance</h2><pre>{html.escape(json.dumps(summary['provenance'], indent=1))}</pre>
</body></html>"""
    Path(path).write_text(doc, encoding="utf-8")
    return Path(path)
