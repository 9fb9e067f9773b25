"""Every analysis of the paper on the stored campaigns: reads each sample file once, calls each result's function.

Two passes read the isotropic samples — every hexagon (rows of contacts by depth for the bulk interior; the
largest size's wall profile and forces), then every periodic cell (disc areas for Φ and k; the largest
size's forces and stress correlation) — keeping of each file only what the analyses need, so that the
``large`` scale's ensembles (millions of forces) are never held at once. The biaxial samples are read as needed.
"""
from __future__ import annotations

import sys

import numpy as np
import pandas as pd

from .. import published
from ..analysis import biaxial as bx
from . import biaxial, distribution, isotropic, lengths
from .results import Results, WallDepth
from .run import Campaigns, read_sample
from .scales import get_scale

BOUNDED = ("walls", "pressure")


def _bar(total: int, desc: str, progress: bool):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, disable=not progress, file=sys.stderr, leave=False)


def _force_entry(d, sc):
    """What fig. 3 keeps of one sample: its active forces / aP and their depths, or their histograms (binned)."""
    f, dist = d.force[d.active] / d.unit, d.dist[d.active]
    if sc.force_bins is None:
        return f, dist
    fmax, bins = sc.force_bins
    return distribution.bin_sample(f, dist, np.linspace(0.0, float(fmax), int(bins) + 1), sc.boundary_layer)


def _hexagon_pass(hexdf: pd.DataFrame, sc, progress: bool):
    """One read of every hexagon: path → row counts; per BC, the largest size's (depths, active, f/aP) for the
    wall profile and its force entries."""
    counts, wall, forces = {}, {bc: [] for bc in BOUNDED}, {bc: [] for bc in BOUNDED}
    largest = {bc: hexdf.loc[hexdf["bc"] == bc, "size"].max() for bc in BOUNDED}
    bar = _bar(len(hexdf), "reading hexagons", progress)
    for _, row in hexdf.iterrows():
        d = read_sample(row["path"])
        counts[row["path"]] = isotropic.row_counts(d.dist, d.active)
        if row["size"] == largest[row["bc"]]:
            wall[row["bc"]].append((d.dist, d.active, d.force / d.unit))
            forces[row["bc"]].append(_force_entry(d, sc))
        bar.update()
    bar.close()
    return counts, wall, forces, largest


def _periodic_pass(perdf: pd.DataFrame, sc, progress: bool):
    """One read of every periodic cell: disc diameters and unstrained areas (in ``perdf``'s order), the
    largest size's force entries, and the StoredSamples RVE (a) uses (the first ``correlation_samples``)."""
    diameters, areas, forces, kept = [], [], [], []
    big = perdf["nx"].max()
    n_corr = sc.correlation_samples
    bar = _bar(len(perdf), "reading periodic cells", progress)
    for _, row in perdf.iterrows():
        d = read_sample(row["path"])
        diameters.append(d.sample.diameters)
        areas.append(float(np.prod(d.sample.box)))
        if row["nx"] == big:
            forces.append(_force_entry(d, sc))
            if n_corr is None or len(kept) < n_corr:
                kept.append(d)
        bar.update()
    bar.close()
    return diameters, areas, forces, kept


def _wall_depth(wall: dict, largest: dict) -> WallDepth:
    profiles = {}
    for bc in BOUNDED:
        rows = wall[bc]
        profiles[bc] = lengths.wall_profile(bc, int(largest[bc]), [r[0] for r in rows], [r[1] for r in rows],
                                            [r[2] for r in rows])
    return WallDepth(profiles)


#: A measured boundary-layer depth cuts sizes and interiors only when known to this relative error …
DEPTH_MAX_REL_ERR = 0.5
#: … and shorter than this fraction of the inradius of the hexagon it was measured in.
DEPTH_MAX_INRADIUS = 0.25


def usable_depth(profile) -> float | None:
    """The depth l of a :class:`~forcechain.reproduce.results.WallProfile`'s fit when it can be used to cut sizes
    and interiors (known to :data:`DEPTH_MAX_REL_ERR`, shorter than :data:`DEPTH_MAX_INRADIUS` of the
    inradius: a depth comparable with the sample is not a boundary layer), else None."""
    from ..analysis.finite_size import hexagon_inradius
    fit = profile.fit_active
    if fit is None or not (np.isfinite(fit.length) and fit.length > 0 and np.isfinite(fit.length_err)):
        return None
    if fit.length_err > DEPTH_MAX_REL_ERR * fit.length or fit.length > DEPTH_MAX_INRADIUS * hexagon_inradius(profile.p):
        return None
    return float(fit.length)


def _line_caps(bi: pd.DataFrame) -> dict:
    """(geometry, sample) → the caps on λ1, λ2, λ3 of the weakest closed lattice row of that packing."""
    caps = {}
    for (geom, smp), g in bi.groupby(["geometry", "sample"]):
        s = read_sample(g["path"].iloc[0]).sample
        caps[(geom, smp)] = bx.wrapping_line_bounds(s.n_discs, s.bond_i, s.bond_j, s.bond_dir, s.h0, s.spacing)
    return caps


def _biaxial(frames: dict, min_nx: int):
    bi = biaxial.biaxial_samples(frames["biaxial"], _line_caps(frames["biaxial"]))
    table = biaxial.biaxial_table(bi, min_nx)
    pressure = biaxial.biaxial_pressure_table(frames["biaxial-pressure"]) if "biaxial-pressure" in frames else None
    bres = biaxial.biaxial_strains(bi, table, pressure)
    g = bi[(np.abs(bi["r"] - published.FIG7_RATIO) < 1e-6) & (bi["size"] == bi["size"].max())]
    rows = [read_sample(p) for p in g["path"]]
    fig7 = distribution.directional_forces([d.force for d in rows], [d.direction for d in rows],
                                           [d.active for d in rows], [d.unit for d in rows],
                                           str(g["size_label"].iloc[0]) if "size_label" in g else "")
    return bres, fig7


def _bookkeeping(frames: dict, disturbances) -> tuple[dict, dict, tuple]:
    allrows = pd.concat(list(frames.values()), ignore_index=True)
    counts = {"samples": int(len(allrows)), "certified": int(allrows["cert_ok"].astype(bool).sum()),
              "by_campaign": {k: int(len(v)) for k, v in frames.items()}, "disturbances": len(disturbances or [])}
    seconds = {k: {"median": float(np.median(v["seconds"])), "total": float(np.sum(v["seconds"])),
                   "max": float(np.max(v["seconds"]))} for k, v in frames.items()}
    return counts, seconds, tuple(sorted(set(map(str, allrows["method"]))))


def _label(df: pd.DataFrame, size):
    big = df[df["size"] == size]
    return str(big["size_label"].iloc[0]) if "size_label" in big else float(size)


def analyse(campaigns, disturbances, scale, progress: bool = False) -> Results:
    """Every result of the paper from the stored campaigns (a :class:`~forcechain.reproduce.run.Campaigns` or its
    name → DataFrame dict) and the disturbances, as one frozen :class:`~forcechain.reproduce.results.Results`."""
    from dataclasses import replace
    frames = campaigns.frames if isinstance(campaigns, Campaigns) else campaigns
    sc = get_scale(scale)
    iso, hexdf, perdf = isotropic.isotropic_frames(frames["iso-hexagon"], frames["iso-periodic"])

    counts, wall_rows, hex_forces, largest = _hexagon_pass(hexdf, sc, progress)
    wall = _wall_depth(wall_rows, largest)
    depths = {bc: usable_depth(p) for bc, p in wall.profiles.items()}
    del wall_rows
    bounded_min = isotropic.bounded_min_sizes(sorted(set(hexdf["size"])), depths, sc.layer_sizes)
    rule = isotropic.FiniteSizeRule(isotropic.periodic_min_size(sc.periodic_min_nx), bounded_min, sc.max_order,
                                    sc.combine, depths if sc.layer_sizes else {}, sc.layer_sizes)
    afr = isotropic.active_fraction_limits(iso, rule=rule)
    afr = replace(afr, interior=isotropic.bulk_interior(hexdf, perdf, counts, depths, sc.interior_depths, rule))
    lam = isotropic.isotropic_strain_limits(iso, rule=rule)

    diameters, areas, per_forces, corr_rows = _periodic_pass(perdf, sc, progress)
    pk = isotropic.packing(perdf, diameters, areas, lam, rule.p_min, sc.alpha)
    del diameters
    sizes = {bc: _label(hexdf[hexdf["bc"] == bc], largest[bc]) for bc in BOUNDED}
    sizes["periodic"] = _label(perdf, perdf["size"].max())
    entries = {**hex_forces, "periodic": per_forces}
    if sc.force_bins is None:
        dist = distribution.force_distribution(entries, sc.boundary_layer, sizes)
    else:
        fmax, bins = sc.force_bins
        dist = distribution.binned_force_distribution(entries, sc.boundary_layer,
                                                      np.linspace(0.0, float(fmax), int(bins) + 1), sizes)
    del entries, hex_forces, per_forces
    tail = distribution.tail_fit(dist)

    big_p = perdf[perdf["nx"] == perdf["nx"].max()]
    cell = f"{int(big_p['nx'].iloc[0])}x{int(big_p['ny'].iloc[0])}"
    corr = lengths.stress_correlation(corr_rows, cell)
    del corr_rows
    dis = lengths.disturbance_attenuation(disturbances, max(sc.periodic_nx))

    bres, fig7 = _biaxial(frames, sc.periodic_min_nx)
    counts_, seconds, methods = _bookkeeping(frames, disturbances)
    counts_["iso_by_bc"] = afr.n_by_bc
    return Results(sc, afr, lam, pk, dist, tail, corr, dis, wall, bres, fig7, counts_, seconds, methods, iso, perdf)
