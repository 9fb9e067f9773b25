"""Every analysis of the paper on the stored campaigns: reads the samples each result needs, calls its function."""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import published
from ..analysis import biaxial as bx
from . import biaxial, distribution, isotropic, lengths
from .results import Results, WallDepth
from .run import Campaigns, read_sample
from .scales import get_scale


class _Reader:
    """:func:`read_sample` with a cache for the files several analyses read (others are read once, not kept)."""

    def __init__(self):
        self._kept = {}

    def __call__(self, path, keep: bool = False):
        if path in self._kept:
            return self._kept[path]
        d = read_sample(path)
        if keep:
            self._kept[path] = d
        return d


def _largest(df: pd.DataFrame) -> pd.DataFrame:
    return df[df["size"] == df["size"].max()]


def _force_samples(by_bc: dict, read) -> tuple[dict, dict]:
    """BC → per-sample (active forces / aP, their distances from the boundary) of its largest size; BC → size."""
    samples, sizes = {}, {}
    for bc, dfb in by_bc.items():
        big = _largest(dfb)
        sizes[bc] = str(big["size_label"].iloc[0]) if "size_label" in big else float(big["size"].iloc[0])
        rows = [read(p, keep=True) for p in big["path"]]
        samples[bc] = [(d.force[d.active] / d.unit, d.dist[d.active]) for d in rows]
    return samples, sizes


def _wall_depth(hexdf: pd.DataFrame, read) -> WallDepth:
    profiles = {}
    for bc in ("walls", "pressure"):
        dfb = hexdf[(hexdf["bc"] == bc) & (hexdf["size"] == hexdf["size"].max())]
        rows = [read(p, keep=True) for p in dfb["path"]]
        profiles[bc] = lengths.wall_profile(bc, int(dfb["size"].max()), [d.dist for d in rows],
                                            [d.active for d in rows], [d.force / d.unit for d in rows])
    return WallDepth(profiles)


def _line_caps(bi: pd.DataFrame, read) -> dict:
    """(geometry, sample) → the caps on λ1, λ2, λ3 of the weakest closed lattice row of that packing."""
    caps = {}
    for (geom, smp), g in bi.groupby(["geometry", "sample"]):
        s = read(g["path"].iloc[0]).sample
        caps[(geom, smp)] = bx.wrapping_line_bounds(s.n_discs, s.bond_i, s.bond_j, s.bond_dir, s.h0, s.spacing)
    return caps


def _biaxial(frames: dict, read, min_nx: int):
    bi = biaxial.biaxial_samples(frames["biaxial"], _line_caps(frames["biaxial"], read))
    table = biaxial.biaxial_table(bi, min_nx)
    pressure = biaxial.biaxial_pressure_table(frames["biaxial-pressure"]) if "biaxial-pressure" in frames else None
    bres = biaxial.biaxial_strains(bi, table, pressure)
    g = bi[(np.abs(bi["r"] - published.FIG7_RATIO) < 1e-6) & (bi["size"] == bi["size"].max())]
    rows = [read(p) for p in g["path"]]
    fig7 = distribution.directional_forces([d.force for d in rows], [d.direction for d in rows],
                                           [d.active for d in rows], [d.unit for d in rows],
                                           str(g["size_label"].iloc[0]) if "size_label" in g else "")
    return bres, fig7


def _exact(rows) -> np.ndarray:
    """Per row: the forces come from an exact solve (a row written before the flag existed counts as exact)."""
    if "exact" not in rows:
        return np.ones(len(rows), dtype=bool)
    return rows["exact"].astype("boolean").fillna(True).to_numpy(dtype=bool)


def _uniqueness(allrows) -> dict:
    """How many samples have an answer that is not unique, or not decided (docs/theory.md, "When the answer is
    not unique"), and how many were certified from a method's iterate only."""
    def count(col, value):
        if col not in allrows:
            return None
        v = allrows[col].astype("boolean")
        return int((v.isna() if value is None else (v == value)).fillna(False).sum())
    cert = allrows["cert_ok"].astype(bool).to_numpy()
    return {"certified_not_exact": int((cert & ~_exact(allrows)).sum()),
            "forces_not_unique": count("forces_unique", False), "forces_undecided": count("forces_unique", None),
            "strain_not_unique": count("strain_unique", False), "strain_undecided": count("strain_unique", None)}


def _bookkeeping(frames: dict, disturbances) -> tuple[dict, dict, tuple]:
    allrows = pd.concat(list(frames.values()), ignore_index=True)
    # certified exact: a solution certified from a method's own iterate is not counted (its uniqueness record)
    certified = allrows["cert_ok"].astype(bool).to_numpy() & _exact(allrows)
    counts = {"samples": int(len(allrows)), "certified": int(certified.sum()),
              "by_campaign": {k: int(len(v)) for k, v in frames.items()}, "disturbances": len(disturbances or [])}
    seconds = {k: {"median": float(np.median(v["seconds"])), "total": float(np.sum(v["seconds"])),
                   "max": float(np.max(v["seconds"]))} for k, v in frames.items()}
    return counts, seconds, tuple(sorted(set(map(str, allrows["method"]))))


def analyse(campaigns, disturbances, scale) -> Results:
    """Every result of the paper from the stored campaigns (a :class:`~forcechain.reproduce.run.Campaigns` or its
    name → DataFrame dict) and the disturbances, as one frozen :class:`~forcechain.reproduce.results.Results`."""
    frames = campaigns.frames if isinstance(campaigns, Campaigns) else campaigns
    sc = get_scale(scale)
    read = _Reader()
    iso, hexdf, perdf = isotropic.isotropic_frames(frames["iso-hexagon"], frames["iso-periodic"])
    p_min = isotropic.periodic_min_size(sc.periodic_min_nx)
    afr = isotropic.active_fraction_limits(iso, p_min)
    lam = isotropic.isotropic_strain_limits(iso, p_min)
    per_rows = [read(p, keep=True) for p in perdf["path"]]
    pk = isotropic.packing(perdf, [d.sample.diameters for d in per_rows],
                           [float(np.prod(d.sample.box)) for d in per_rows], lam, p_min, sc.alpha)

    samples, sizes = _force_samples({"walls": hexdf[hexdf["bc"] == "walls"],
                                     "pressure": hexdf[hexdf["bc"] == "pressure"], "periodic": perdf}, read)
    dist = distribution.force_distribution(samples, sc.boundary_layer, sizes)
    tail = distribution.tail_fit(dist)

    big_p = perdf[perdf["nx"] == perdf["nx"].max()]
    cell = f"{int(big_p['nx'].iloc[0])}x{int(big_p['ny'].iloc[0])}"
    corr = lengths.stress_correlation([read(p, keep=True) for p in big_p["path"]], cell)
    dis = lengths.disturbance_attenuation(disturbances, max(sc.periodic_nx))
    wall = _wall_depth(hexdf, read)

    bres, fig7 = _biaxial(frames, read, sc.periodic_min_nx)
    counts, seconds, methods = _bookkeeping(frames, disturbances)
    counts["iso_by_bc"] = afr.n_by_bc
    uniq = _uniqueness(pd.concat(list(frames.values()), ignore_index=True))
    return Results(sc, afr, lam, pk, dist, tail, corr, dis, wall, bres, fig7, counts, seconds, methods, iso, perdf, uniq)
