"""Size of the representative volume element by the paper's three procedures (section 6).

1. **Stress correlation length.** (i) The coarse-grained stress in windows of
   growing side w: its fluctuation falls as 1/w beyond the correlation length,
   and the RVE side is the w at which it is a set fraction (10 %) of the mean
   (:func:`window_variance`, :func:`window_rve_size`). (ii) The correlation of
   contact forces along the lattice lines, where force chains run
   (:func:`chain_correlation`, fit ``e^{−s/ξ}``). (iii) Coarse-grain the stress on each disc,
   ``σ_i = (a / 2V0) Σ_{l∋i} f_l n_l⊗n_l`` with ``V0 = a²√3/2`` the area per disc
   (each contact is shared by its two discs, so ``Σ_i V0 σ_i = A σ``, eq. 3), take
   the local pressure ``p_i = (σ_i,11 + σ_i,22)/2`` and its normalised
   correlation function ``C(r) = ⟨δp(x) δp(x+r)⟩ / ⟨δp²⟩``; the length is that of
   an exponential fit ``C ≈ A e^{−r/ξ}`` for r ≥ a (:func:`correlation_function`,
   :func:`correlation_length`). Cross-check: the variance of window averages,
   ``Var_w ≈ Var_1 · S / w²`` for windows of side w ≫ ξ, with S the correlation
   area (``2πξ²`` for an exponential): :func:`window_variance`.
2. **Attenuation of a local disturbance.** Change one disc, re-solve, and
   profile ``|Δf|`` of the contacts against their distance to that disc
   (:func:`radial_profile`), then fit ``A e^{−r/l}``. (Under the ASD the
   forces depend on the active set only, so a disturbance acts through the
   contacts it opens and closes.)
3. **Depth of the wall effect.** Profile the active fraction (and mean force)
   of the contacts against their distance from the boundary and fit
   ``y∞ + B e^{−d/l}`` (:func:`boundary_depth`).

All lengths are in units of the lattice spacing a when the coordinates are.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from ..mechanics import DIRECTIONS, SQRT3
from .fits import ExponentialFit, exponential_fit


# --------------------------------------------------------------------------- stress field

def disc_stress(n_discs: int, contact_i, contact_j, contact_dir, force, spacing: float = 1.0) -> np.ndarray:
    """(n, 3) coarse-grained stress ``(σ11, σ22, σ12)`` of every disc (force per length).

    ``σ_i = (a / 2V0) Σ_{l∋i} f_l n_l⊗n_l``, ``V0 = a²√3/2``: half of each
    contact's ``a f n⊗n`` goes to each of its discs, so that the area-weighted
    sum over discs is eq. 3's ``A σ`` for a periodic cell.
    """
    ci, cj = np.asarray(contact_i), np.asarray(contact_j)
    d = np.asarray(contact_dir).astype(np.int64) - 1
    f = np.asarray(force, dtype=np.float64)
    nrm = DIRECTIONS[d]
    t = np.column_stack([nrm[:, 0] ** 2, nrm[:, 1] ** 2, nrm[:, 0] * nrm[:, 1]]) * f[:, None]
    v0 = spacing ** 2 * SQRT3 / 2
    out = np.zeros((int(n_discs), 3))
    for c in range(3):
        out[:, c] = (np.bincount(ci, weights=t[:, c], minlength=n_discs)
                     + np.bincount(cj, weights=t[:, c], minlength=n_discs))
    return out * spacing / (2 * v0)


def particle_stress(n_particles: int, contact_i, contact_j, normal, length, force, volume) -> np.ndarray:
    """(n, d(d+1)/2) coarse-grained stress of every particle in Voigt order, any network in 2-D or 3-D:
    ``σ_i = (1/V_i) Σ_{l∋i} f_l (|r_l|/2) n_l⊗n_l`` (half of each contact's ``f |r| n⊗n`` to each of its
    particles), ``volume`` the volume (area) V_i per particle, a number or (n,). On the triangular lattice with
    V_i = a²√3/2 it is :func:`disc_stress`."""
    from ..mechanics import dyads
    ci, cj = np.asarray(contact_i), np.asarray(contact_j)
    t = dyads(normal) * (np.asarray(force, dtype=np.float64) * 0.5 * np.asarray(length, dtype=np.float64))[:, None]
    out = np.zeros((int(n_particles), t.shape[1]))
    for c in range(t.shape[1]):
        out[:, c] = (np.bincount(ci, weights=t[:, c], minlength=n_particles)
                     + np.bincount(cj, weights=t[:, c], minlength=n_particles))
    return out / np.asarray(volume, dtype=np.float64).reshape(-1, 1)


@dataclass(frozen=True)
class Profile:
    """A binned profile: centres, mean, standard error of the mean, count per bin (+ sums for merging)."""

    r: np.ndarray
    mean: np.ndarray
    sem: np.ndarray
    count: np.ndarray

    def valid(self, min_count: int = 2) -> np.ndarray:
        return (self.count >= min_count) & np.isfinite(self.mean) & np.isfinite(self.sem) & (self.sem > 0)

    def as_dict(self) -> dict:
        return {"r": self.r.tolist(), "mean": self.mean.tolist(), "sem": self.sem.tolist(), "count": self.count.tolist()}


def radial_profile(distance, values, *, bin_width: float = 1.0, rmax: float | None = None,
                   rmin: float = 0.0, groups=None) -> Profile:
    """Mean of ``values`` in distance bins ``[rmin + k·w, rmin + (k+1)·w)``, with its standard error.

    ``groups`` (optional, one label per value, e.g. the sample or the
    perturbation it came from): the error is then the standard error over the
    group means of each bin, which keeps correlated values of one group from
    passing for independent ones. Without groups the error is std/√count.
    The reported centre of a bin is the mean distance of its values.
    """
    r = np.asarray(distance, dtype=np.float64).ravel()
    v = np.asarray(values, dtype=np.float64).ravel()
    if r.shape != v.shape:
        raise InputError(f"distance and values differ in length ({r.size}, {v.size})")
    if bin_width <= 0:
        raise InputError(f"bin_width = {bin_width!r} must be positive")
    ok = np.isfinite(r) & np.isfinite(v) & (r >= rmin)
    if rmax is not None:
        ok &= r < rmax
    r, v = r[ok], v[ok]
    if r.size == 0:
        raise InputError("no values inside the distance range")
    k = np.floor((r - rmin) / bin_width).astype(np.int64)
    nb = int(k.max()) + 1
    cnt = np.bincount(k, minlength=nb).astype(float)
    s1 = np.bincount(k, weights=v, minlength=nb)
    sr = np.bincount(k, weights=r, minlength=nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s1 / cnt
        rc = sr / cnt
        if groups is None:
            s2 = np.bincount(k, weights=v * v, minlength=nb)
            var = (s2 - cnt * mean ** 2) / (cnt - 1)
            sem = np.sqrt(np.maximum(var, 0) / cnt)
        else:
            g = np.asarray(groups).ravel()[ok]
            _, gi = np.unique(g, return_inverse=True)
            ng = int(gi.max()) + 1
            key = k * ng + gi
            gc = np.bincount(key, minlength=nb * ng).reshape(nb, ng)
            gs = np.bincount(key, weights=v, minlength=nb * ng).reshape(nb, ng)
            gm = np.where(gc > 0, gs / np.maximum(gc, 1), np.nan)
            m = np.sum(gc > 0, axis=1).astype(float)
            import warnings
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                gmean = np.nanmean(np.where(gc > 0, gm, np.nan), axis=1)
            gvar = np.nansum((gm - gmean[:, None]) ** 2, axis=1) / (m - 1)
            sem = np.sqrt(gvar / m)
            sem[m < 2] = np.nan
    emp = rc != rc
    rc[emp] = rmin + (np.arange(nb)[emp] + 0.5) * bin_width
    return Profile(rc, mean, sem, cnt.astype(np.int64))


def correlation_function(x, values, *, rmax: float, bin_width: float = 0.5, box=None, mean: float | None = None):
    """Normalised two-point correlation of a scalar field on points, binned in distance.

    ``C(r) = ⟨δv_i δv_j⟩_{|x_i−x_j|∈bin} / ⟨δv²⟩`` with ``δv = v − m`` (ordered
    pairs i ≠ j), m the known ensemble mean when given (e.g. the imposed P for
    the local pressure of a periodic cell, whose sample mean is exactly P),
    else the sample mean (which biases C low by about the mean correlation
    over the sample). Bins are centred on multiples of ``bin_width`` (lattice
    distances fall mid-bin). ``box``: periodic cell lengths (minimum-image
    distances), or None.

    Returns
    -------
    (r, C, n_pairs, variance): bin centres (mean pair distance), C, pair counts
    per bin, and the variance of v (for merging samples use
    :func:`merge_correlations`).
    """
    x = np.asarray(x, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64).ravel()
    if x.shape != (v.size, 2):
        raise InputError(f"x must be (n, 2) for n = {v.size} values, got {x.shape}")
    dv = v - (v.mean() if mean is None else float(mean))
    var = float(np.mean(dv ** 2))
    if var <= 0:
        raise InputError("the field is constant: no correlation to measure")
    if box is not None:
        box = np.asarray(box, dtype=np.float64)
        if rmax >= 0.5 * box.min():
            raise InputError(f"rmax = {rmax:g} must be below half the cell ({0.5 * box.min():g}) with periodic distances")
        tree = cKDTree(np.mod(x, box), boxsize=box)
    else:
        tree = cKDTree(x)
    pairs = tree.query_pairs(rmax, output_type="ndarray")
    if pairs.shape[0] == 0:
        raise InputError(f"no pairs closer than rmax = {rmax:g}")
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    if box is not None:
        d -= box * np.round(d / box)
    r = np.hypot(d[:, 0], d[:, 1])
    prod = dv[pairs[:, 0]] * dv[pairs[:, 1]]
    k = np.floor(r / bin_width + 0.5).astype(np.int64)
    nb = int(np.floor(rmax / bin_width + 0.5)) + 1
    cnt = np.bincount(k, minlength=nb)[:nb].astype(float)
    s = np.bincount(k, weights=prod, minlength=nb)[:nb]
    sr = np.bincount(k, weights=r, minlength=nb)[:nb]
    with np.errstate(invalid="ignore", divide="ignore"):
        C = s / cnt / var
        rc = sr / cnt
    return rc, C, (2 * cnt).astype(np.int64), var


def merge_correlations(results):
    """Pair-count-weighted mean of several :func:`correlation_function` results with the same bins.

    Returns (r, C, sem, n_samples): the error is the standard error of C over
    the samples (each sample one independent estimate).
    """
    results = list(results)
    if not results:
        raise InputError("no correlation functions to merge")
    Cs = np.array([res[1] for res in results])
    ns = np.array([res[2] for res in results], dtype=float)
    rs = np.array([res[0] for res in results])
    w = ns / np.maximum(ns.sum(axis=0), 1)
    import warnings
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        C = np.nansum(Cs * w, axis=0)
        r = np.nansum(rs * w, axis=0)
        m = Cs.shape[0]
        sem = np.nanstd(Cs, axis=0, ddof=1) / np.sqrt(m) if m > 1 else np.full(C.shape, np.nan)
    return r, C, sem, m


def correlation_length(r, C, sem=None, *, rmin: float = 1.0, rmax: float | None = None) -> ExponentialFit:
    """Exponential fit ``C(r) ≈ A e^{−r/ξ}`` on rmin ≤ r ≤ rmax (bins with positive C only, first run).

    The fit stops at the first bin where C ≤ 0 (noise floor), so a decayed
    tail does not pull the length. Returns the fit; ``length`` is ξ.
    """
    r = np.asarray(r, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    keep = np.isfinite(r) & np.isfinite(C) & (r >= rmin)
    if rmax is not None:
        keep &= r <= rmax
    idx = np.nonzero(keep)[0]
    if idx.size == 0:
        raise InputError("no correlation bins in the fit range")
    # stop at the first non-positive bin
    neg = np.nonzero(C[idx] <= 0)[0]
    if neg.size:
        idx = idx[:neg[0]]
    if idx.size < 3:
        raise InputError(f"the correlation is positive in only {idx.size} bins above r = {rmin:g}: no length to fit")
    e = None if sem is None else np.asarray(sem, dtype=np.float64)[idx]
    return exponential_fit(r[idx], C[idx], e)


def integral_length(r, C, n_pairs_per_point, cell_area: float) -> float:
    """Correlation area ``S = V0 (1 + Σ_bins ν_b C_b)`` as a length ``√(S/2π)`` (= ξ for an exponential).

    ``n_pairs_per_point`` is the mean number of neighbours per point in each bin
    (ordered pairs / n); ``cell_area`` the area per point V0.
    """
    C = np.nan_to_num(np.asarray(C, dtype=np.float64))
    nu = np.asarray(n_pairs_per_point, dtype=np.float64)
    S = cell_area * (1.0 + float(np.sum(nu * C)))
    return float(np.sqrt(max(S, 0.0) / (2 * np.pi)))


def window_variance(x, values, box, divisions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Variance of the mean of ``values`` over windows tiling a periodic cell.

    For each m in ``divisions`` the cell is cut into m × m windows of side
    ``box/m``; returns (window side √(w_x w_y), variance of the window means,
    number of windows).
    """
    x = np.mod(np.asarray(x, dtype=np.float64), np.asarray(box, dtype=np.float64))
    v = np.asarray(values, dtype=np.float64).ravel()
    box = np.asarray(box, dtype=np.float64)
    sides, var, nw = [], [], []
    for m in divisions:
        m = int(m)
        if m < 2:
            continue
        ij = np.minimum(np.floor(x / (box / m)).astype(np.int64), m - 1)
        key = ij[:, 0] * m + ij[:, 1]
        c = np.bincount(key, minlength=m * m)
        s = np.bincount(key, weights=v, minlength=m * m)
        ok = c > 0
        means = s[ok] / c[ok]
        sides.append(float(np.sqrt(np.prod(box / m))))
        var.append(float(np.var(means, ddof=1)))
        nw.append(int(ok.sum()))
    return np.array(sides), np.array(var), np.array(nw)


def chain_correlation(midpoints, force, contact_dir, *, smax: int, box=None, spacing: float = 1.0):
    """Correlation of contact forces along the lattice lines (the direction of force chains).

    For each direction k, pairs of C_k contacts whose midpoints are separated by
    ``s·a·n_k`` (s = 1 … smax, on the same lattice line) give
    ``C(s) = ⟨δf δf'⟩ / ⟨δf²⟩`` with δf = f − mean over C_k (open contacts
    included, f = 0). The three directions are pooled (pair-count weights).

    Returns (s, C, n_pairs): s = 1 … smax as floats.
    """
    mid = np.asarray(midpoints, dtype=np.float64)
    f = np.asarray(force, dtype=np.float64)
    dirs = np.asarray(contact_dir).astype(np.int64)
    if box is not None:
        box = np.asarray(box, dtype=np.float64)
        if (smax + 0.5) * spacing >= 0.5 * box.min():
            raise InputError(f"smax = {smax} must stay below half the cell ({0.5 * box.min() / spacing:g} a)")
    num = np.zeros(smax + 1)
    cnt = np.zeros(smax + 1)
    den = 0.0
    nden = 0
    for k in (1, 2, 3):
        m = dirs == k
        if m.sum() < 2:
            continue
        x = mid[m]
        df = f[m] - f[m].mean()
        den += float(np.sum(df ** 2))
        nden += int(m.sum())
        tree = cKDTree(np.mod(x, box), boxsize=box) if box is not None else cKDTree(x)
        pairs = tree.query_pairs((smax + 0.25) * spacing, output_type="ndarray")
        if pairs.shape[0] == 0:
            continue
        d = x[pairs[:, 1]] - x[pairs[:, 0]]
        if box is not None:
            d -= box * np.round(d / box)
        nk = DIRECTIONS[k - 1]
        cross = np.abs(d[:, 0] * nk[1] - d[:, 1] * nk[0])
        on_line = cross < 1e-6 * spacing
        sdist = np.rint(np.hypot(d[:, 0], d[:, 1]) / spacing).astype(np.int64)
        sel = on_line & (sdist >= 1) & (sdist <= smax)
        prod = df[pairs[sel, 0]] * df[pairs[sel, 1]]
        num += np.bincount(sdist[sel], weights=prod, minlength=smax + 1)
        cnt += np.bincount(sdist[sel], minlength=smax + 1)
    if nden == 0 or den <= 0:
        raise InputError("no force variance to correlate")
    var = den / nden
    with np.errstate(invalid="ignore", divide="ignore"):
        C = num / cnt / var
    s = np.arange(smax + 1, dtype=np.float64)
    return s[1:], C[1:], cnt[1:].astype(np.int64)


def window_rve_size(sides, variances, mean: float, *, tolerance: float = 0.1, wmin: float = 3.0,
                    variances_err=None):
    """RVE side from coarse-grained stress: the window over which the mean fluctuates by ``tolerance``.

    For windows larger than the correlation length, ``Var_w = S_v / w²`` with
    ``S_v = Var_1 · S`` (the variance per point times the correlation area):
    the central-limit law of a short-range-correlated field. ``S_v`` is the
    weighted mean of ``w² Var_w`` over windows w ≥ wmin, and the RVE side is
    the w at which the relative standard deviation of the window mean equals
    ``tolerance``: ``l = √S_v / (tolerance · |mean|)``.

    Parameters
    ----------
    sides : (K,) window sides w (a); variances : (K,) variance of the window means.
    mean : the macroscopic mean of the field (e.g. P).
    variances_err : (K,) standard errors of ``variances`` (e.g. over samples); None → scatter.

    Returns
    -------
    (l, l_err, S_v, S_v_err).
    """
    w = np.asarray(sides, dtype=np.float64)
    v = np.asarray(variances, dtype=np.float64)
    keep = (w >= wmin) & np.isfinite(v) & (v > 0)
    if keep.sum() < 2:
        raise InputError(f"only {int(keep.sum())} window sizes ≥ {wmin:g}: use a larger cell")
    y = (w ** 2 * v)[keep]
    if variances_err is not None:
        e = (w ** 2 * np.asarray(variances_err, dtype=np.float64))[keep]
        from .fits import weighted_mean
        m = weighted_mean(y, e)
        S, Se = m.value, m.err
    else:
        S = float(np.mean(y))
        Se = float(np.std(y, ddof=1) / np.sqrt(y.size))
    if not (tolerance > 0 and mean != 0):
        raise InputError("tolerance must be positive and the mean nonzero")
    lval = float(np.sqrt(S) / (tolerance * abs(mean)))
    return lval, float(lval * Se / (2 * S)), float(S), float(Se)


# --------------------------------------------------------------------------- disturbance and walls

def periodic_distance(points, origin, box=None) -> np.ndarray:
    """Distance of each point to ``origin``, minimum image when ``box`` is given."""
    d = np.asarray(points, dtype=np.float64).reshape(-1, 2) - np.asarray(origin, dtype=np.float64)
    if box is not None:
        box = np.asarray(box, dtype=np.float64)
        d -= box * np.round(d / box)
    return np.hypot(d[:, 0], d[:, 1])


def attenuation_length(profile: Profile, *, rmin: float = 1.0, rmax: float | None = None,
                       min_count: int = 2, offset: bool = True) -> ExponentialFit:
    """Fit ``c + A e^{−r/l}`` (``offset=True``) or ``A e^{−r/l}`` to a |Δf| profile.

    Bins rmin ≤ r ≤ rmax with an error bar. The offset c is the part of the
    response that does not decay within the sample: under a fixed stress a
    disturbance that reroutes a force chain changes forces along it across the
    whole cell, at a level set by the cell size; l is the decay length of the
    local part.
    """
    ok = profile.valid(min_count) & (profile.r >= rmin) & (profile.mean > 0)
    if rmax is not None:
        ok &= profile.r <= rmax
    if ok.sum() < 3 + int(offset):
        raise InputError(f"only {int(ok.sum())} usable bins in the disturbance profile: need more perturbations or a larger cell")
    return exponential_fit(profile.r[ok], profile.mean[ok], profile.sem[ok], offset=offset)


def boundary_depth(profile: Profile, *, dmin: float = 0.0, dmax: float | None = None,
                   min_count: int = 2) -> ExponentialFit:
    """Fit ``y∞ + B e^{−d/l}`` to a profile against distance from the boundary; ``length`` is the depth l."""
    ok = profile.valid(min_count) & (profile.r >= dmin)
    if dmax is not None:
        ok &= profile.r <= dmax
    if ok.sum() < 4:
        raise InputError(f"only {int(ok.sum())} usable bins in the boundary profile: need larger samples")
    return exponential_fit(profile.r[ok], profile.mean[ok], profile.sem[ok], offset=True)
