"""Fig. 3 and fig. 7: the densities of the active forces, the f ≥ 2 tail fit and its errors, p1 and p2 at r = 1/2."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import published
from ..analysis import forces as fo
from ..errors import InputError, SolverError
from .results import DirectionalForces, ForceDistribution, LayerAgreement, Tail

#: A bounded BC's p(f) joins the tail fit when its χ²/bin against the periodic cells is at most this.
TAIL_AGREEMENT = 2.0
#: The tail fit with β held at the paper's value (C, β, γ are nearly degenerate; this pins γ).
TAIL_FIXED_EXPONENT = published.TAIL_EXPONENT.value
#: Bootstrap of the tail fit over samples: replicates, seed, and the fewest samples per BC it needs.
TAIL_BOOTSTRAP = 200
TAIL_BOOTSTRAP_SEED = 20240501
TAIL_BOOTSTRAP_MIN_SAMPLES = 4
#: Widths (a) of the boundary layer at which each bounded BC's p(f) is compared with the periodic cells'.
LAYER_WIDTHS = (0.0, 2.0, 5.0, 10.0)


def _pooled(bcs: list, agree: dict, cut) -> list:
    """The BCs whose forces are pooled: the periodic cells, and each bounded BC whose interior beyond ``cut``
    agrees with them (χ²/bin ≤ :data:`TAIL_AGREEMENT`); every BC when there are no periodic cells."""
    if "periodic" not in bcs:
        return list(bcs)
    out = ["periodic"]
    for bc in ("walls", "pressure"):
        at_cut = [r for r in agree.get(bc, ()) if r.width == cut]
        if at_cut and at_cut[0].chi2_per_bin <= TAIL_AGREEMENT:
            out.append(bc)
    return out


def force_distribution(samples: dict, boundary_layer: float, sizes: dict | None = None) -> ForceDistribution:
    """Fig. 3: p(f) of the active forces (units of aP) with a boundary layer of ``boundary_layer`` a cut.

    ``samples``: BC → list of (forces / aP, distance of each contact from the
    boundary) of the active contacts of each sample (distances +inf in a
    periodic cell). One histogram range and bin count for all: up to the
    0.99995 quantile (at least 8), 60 bins above 20 000 forces, else 40. Each
    bounded BC is compared with the periodic density after cutting layers of
    :data:`LAYER_WIDTHS` and ``boundary_layer``; the tail is fitted to the
    periodic cells pooled with the BCs that agree with them at the cut
    (χ²/bin ≤ :data:`TAIL_AGREEMENT`).
    """
    cut = float(boundary_layer)
    raw = {bc: (np.concatenate([f for f, _ in v]), np.concatenate([d for _, d in v])) for bc, v in samples.items()}
    per_bc = {bc: f[d >= cut] for bc, (f, d) in raw.items()}
    per_sample = {bc: [f[d >= cut] for f, d in v] for bc, v in samples.items()}
    allf = np.concatenate(list(per_bc.values()))
    fmax = float(np.quantile(allf, 0.99995)) if allf.size else 10.0
    rng = (0.0, max(8.0, fmax))
    bins = 60 if allf.size > 20000 else 40
    dens_bc = {bc: fo.force_density(v, bins=bins, range=rng) for bc, v in per_bc.items() if v.size}
    per_d = dens_bc.get("periodic")
    agree = {}
    for bc in ("walls", "pressure"):
        if bc not in raw:
            continue
        f, d = raw[bc]
        rows = []
        for w in sorted({*LAYER_WIDTHS, cut}):
            sel = f[d >= w]
            if sel.size < 50 or per_d is None:
                continue
            chi, nb = fo.density_distance(fo.force_density(sel, bins=bins, range=rng), per_d)
            rows.append(LayerAgreement(w, int(sel.size), chi, nb, float(sel.mean())))
        agree[bc] = tuple(rows)
    pooled_bcs = _pooled(list(per_bc), agree, cut)
    poolf = np.concatenate([per_bc[bc] for bc in pooled_bcs])
    return ForceDistribution(fo.force_density(allf, bins=bins, range=rng), dens_bc, agree,
                             fo.force_density(poolf, bins=bins, range=rng), tuple(pooled_bcs), poolf,
                             per_sample, cut, dict(sizes or {}), bins, rng)


@dataclass(frozen=True)
class BinnedSample:
    """One sample's active forces / aP binned on fixed edges: ``widths`` → (counts (K,), forces, Σf) of the
    contacts at least that far from the boundary (every width of :data:`LAYER_WIDTHS` and the cut), and
    Σf² at the cut (``sum_f2``). What :func:`binned_force_distribution` needs, without the forces."""

    widths: dict
    cut: float
    sum_f2: float

    @property
    def counts(self) -> np.ndarray:
        return self.widths[self.cut][0]

    @property
    def n(self) -> int:
        return self.widths[self.cut][1]


def bin_sample(forces, dist, edges, boundary_layer: float) -> BinnedSample:
    """:class:`BinnedSample` of one sample's active forces / aP and their distances from the boundary."""
    f, d = np.asarray(forces, dtype=np.float64), np.asarray(dist, dtype=np.float64)
    cut = float(boundary_layer)
    widths = {}
    for w in sorted({*LAYER_WIDTHS, cut}):
        sel = f[d >= w]
        widths[w] = (np.histogram(sel, bins=edges)[0], int(sel.size), float(sel.sum()))
    return BinnedSample(widths, cut, float(np.sum(f[d >= cut] ** 2)))


def binned_force_distribution(binned: dict, boundary_layer: float, edges, sizes: dict | None = None
                              ) -> ForceDistribution:
    """Fig. 3 as :func:`force_distribution`, from per-sample histograms on fixed ``edges`` (f/aP).

    ``binned``: BC → list of :class:`BinnedSample` (one per sample). The same densities, layer
    comparisons and pooling rule; the bootstrap resamples the samples' histograms.
    """
    edges = np.asarray(edges, dtype=np.float64)
    cut = float(boundary_layer)
    binned = {bc: v for bc, v in binned.items() if v and sum(b.n for b in v) > 0}

    def total(bc, w):
        rows = [b.widths[w] for b in binned[bc]]
        return np.sum([r[0] for r in rows], axis=0), sum(r[1] for r in rows), sum(r[2] for r in rows)

    dens_bc = {bc: fo.density_from_counts(total(bc, cut)[0], edges, total(bc, cut)[1]) for bc in binned}
    per_d = dens_bc.get("periodic")
    agree = {}
    for bc in ("walls", "pressure"):
        if bc not in binned:
            continue
        rows = []
        for w in sorted({*LAYER_WIDTHS, cut}):
            c, n, sf = total(bc, w)
            if n < 50 or per_d is None:
                continue
            chi, nb = fo.density_distance(fo.density_from_counts(c, edges, n), per_d)
            rows.append(LayerAgreement(w, int(n), chi, nb, sf / n))
        agree[bc] = tuple(rows)
    pooled_bcs = _pooled(list(binned), agree, cut)
    allc = np.sum([total(bc, cut)[0] for bc in binned], axis=0)
    alln = sum(total(bc, cut)[1] for bc in binned)
    poolc = np.sum([total(bc, cut)[0] for bc in pooled_bcs], axis=0)
    pooln = sum(total(bc, cut)[1] for bc in pooled_bcs)
    moments = (pooln, sum(total(bc, cut)[2] for bc in pooled_bcs),
               sum(b.sum_f2 for bc in pooled_bcs for b in binned[bc]))
    counts = {bc: (np.stack([b.counts for b in v]), np.array([b.n for b in v], dtype=np.float64))
              for bc, v in binned.items()}
    return ForceDistribution(fo.density_from_counts(allc, edges, alln), dens_bc, agree,
                             fo.density_from_counts(poolc, edges, pooln), tuple(pooled_bcs), None, {}, cut,
                             dict(sizes or {}), int(edges.size - 1), (float(edges[0]), float(edges[-1])),
                             counts, moments)


def _bootstrap_one(dist: ForceDistribution, bcs: list, expo):
    """The tail bootstrap over the samples of ``bcs`` (from their forces, or their histograms when binned)."""
    strata = [bc for bc in bcs for _ in range(dist.n_samples_of(bc))]
    kw = dict(fmin=published.TAIL_FMIN, min_count=5, exponent=expo, n_boot=TAIL_BOOTSTRAP, seed=TAIL_BOOTSTRAP_SEED,
              strata=strata)
    if dist.sample_counts is not None:
        H = np.concatenate([dist.sample_counts[bc][0] for bc in bcs])
        N = np.concatenate([dist.sample_counts[bc][1] for bc in bcs])
        return fo.bootstrap_tail_counts(H, N, dist.all.edges, **kw)
    forces = [f for bc in bcs for f in dist.samples[bc]]
    return fo.bootstrap_tail(forces, bins=dist.bins, range=dist.range, **kw)


def _bootstraps(dist: ForceDistribution, fits: dict, fixed: dict):
    """Bootstraps over samples of the pooled and the periodic fits (errors from the sample-to-sample scatter:
    forces repeat along chains, so the counts are over-dispersed and the likelihood's errors too small)."""
    boots, boots_fixed, why_not = {}, {}, {}
    for name, bcs in (("pooled", list(dist.pooled_bcs)), ("periodic", ["periodic"])):
        if fits.get(name) is None or any(dist.n_samples_of(bc) == 0 for bc in bcs):
            continue
        if min(dist.n_samples_of(bc) for bc in bcs) < TAIL_BOOTSTRAP_MIN_SAMPLES:
            why_not[name] = f"fewer than {TAIL_BOOTSTRAP_MIN_SAMPLES} samples per BC for a bootstrap"
            continue
        jobs = [(boots, None)] + ([(boots_fixed, TAIL_FIXED_EXPONENT)] if name in fixed else [])
        for store, expo in jobs:
            try:
                store[name] = _bootstrap_one(dist, bcs, expo)
            except (InputError, SolverError) as exc:
                why_not[name] = f"the bootstrap failed: {exc}"
    return boots, boots_fixed, why_not


def _with_errors(fits: dict, boots: dict, name: str, why_not: dict):
    """The fit of ``name`` with the bootstrap's errors when there is one, and a phrase saying which."""
    t, b = fits.get(name), boots.get(name)
    if t is None:
        return None, None
    if b is not None:
        return b.fit_with_errors(), (f"errors: bootstrap over the {b.n_samples} samples ({b.n_boot - b.n_failed} "
                                     "replicates, resampled within each BC)")
    return t, (f"errors: the fit's own ({t.error_source}; no bootstrap over samples: "
               f"{why_not.get(name, 'not run')}), likely too small as forces repeated along chains make the "
               "counts over-dispersed")


def tail_fit(dist: ForceDistribution) -> Tail:
    """Fig. 3's tail C f^β e^{−γf} for f ≥ 2 (binned Poisson maximum likelihood) of the pooled density and of
    each BC, free and with β held at the paper's 1.5, with bootstrap errors where there are enough samples."""
    fits, fixed, failures = {}, {}, {}
    for name, dens in (("pooled", dist.pooled), *dist.by_bc.items()):
        try:
            fits[name] = fo.fit_tail(dens, fmin=published.TAIL_FMIN, min_count=5)
        except (InputError, SolverError) as exc:
            fits[name] = None
            failures[name] = str(exc)
    try:
        fixed["pooled"] = fo.fit_tail(dist.pooled, fmin=published.TAIL_FMIN, min_count=5, exponent=TAIL_FIXED_EXPONENT)
    except (InputError, SolverError) as exc:
        failures["pooled_fixed_exponent"] = str(exc)
    boots, boots_fixed, why_not = _bootstraps(dist, fits, fixed)
    tail, note = _with_errors(fits, boots, "pooled", why_not)
    tail_fixed, note_fixed = _with_errors(fixed, boots_fixed, "pooled", why_not)
    tail_per, note_per = _with_errors(fits, boots, "periodic", why_not)
    return Tail(tail, note, tail_fixed, note_fixed, tail_per, note_per, fits, boots, failures, TAIL_FIXED_EXPONENT)


def directional_forces(forces, directions, active, units, cell: str = "") -> DirectionalForces:
    """Fig. 7: p1 (direction 1) and p2 (directions 2, 3) of the active forces over the unit a(σ11 + σ22)/2.

    ``forces``, ``directions``, ``active``, ``units``: per sample, its contact
    forces, directions (1, 2, 3), active mask and force unit. 40 bins up to the
    0.9999 quantile (at least 6).
    """
    f1, f2, n1, n2 = [], [], 0, 0
    for f, k, act, unit in zip(forces, directions, active, units):
        f1.append(f[(k == 1) & act] / unit)
        f2.append(f[(k != 1) & act] / unit)
        n1 += int((k == 1).sum())
        n2 += int((k != 1).sum())
    f1, f2 = np.concatenate(f1), np.concatenate(f2)
    r7 = (0.0, max(6.0, float(np.quantile(np.concatenate([f1, f2]), 0.9999))))
    return DirectionalForces(fo.force_density(f1, bins=40, range=r7), fo.force_density(f2, bins=40, range=r7),
                             (n1, n2), (int(f1.size), int(f2.size)), cell, len(forces))
