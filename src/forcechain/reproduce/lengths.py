"""Section 6's three sizes of the representative volume element ("all these procedures give l ~ 10a").

(a) the stress correlation length (periodic cells), (b) the attenuation of a
one-disc disturbance, (c) the depth of the wall effect (hexagons). Each
function returns its frozen result of :mod:`forcechain.reproduce.results`.
"""
from __future__ import annotations

import numpy as np

from ..analysis import rve
from ..errors import InputError
from ..mechanics import SQRT3
from .results import DisturbanceAttenuation, StressCorrelation, WallProfile
from .scales import square_cell

#: Largest separation (a) of the correlation functions (they decay within a few a; caps the pair count).
CORRELATION_RMAX = 15.0
#: The coarse-grained pressure of a window fluctuates by this fraction of P at the RVE side.
WINDOW_TOLERANCE = 0.1


def stress_correlation(samples, cell: str = "") -> StressCorrelation:
    """RVE (a) from periodic cells (:class:`~forcechain.reproduce.run.StoredSample` s of one size).

    Per cell: the Love–Weber pressure of each disc, its correlation function
    (up to :data:`CORRELATION_RMAX`), the variance of window means for window
    sides 2 … L/2, and the force correlation along lattice lines. The window
    side at which the window-mean pressure fluctuates by 10 % of P (Var_w =
    S_v/w², fitted for w ≥ 3a) and the decay length ξ of C(s) ≈ A e^{−s/ξ}
    (1 ≤ s ≤ 10) are the two lengths.
    """
    cors, ipl, wvar, chains = [], [], [], []
    P, sides = 1.0, None
    for d in samples:
        s = d.sample
        P = 0.5 * (d.stress[0] + d.stress[1])
        sig = rve.disc_stress(s.n_discs, d.arrays.i, d.arrays.j, d.direction, d.force, d.spacing)
        pres = 0.5 * (sig[:, 0] + sig[:, 1])
        rmax = min(0.5 * float(np.min(s.box)) - 0.5, CORRELATION_RMAX)
        c = rve.correlation_function(s.x, pres, rmax=rmax, bin_width=0.5, box=s.box, mean=P)
        cors.append(c)
        ipl.append(c[2] / s.n_discs)
        sides, var, _ = rve.window_variance(s.x, pres, s.box, range(2, int(np.min(s.box) // 2) + 1))
        wvar.append(var)
        smax = int(min(np.floor(0.5 * float(np.min(s.box)) / d.spacing - 1), CORRELATION_RMAX))
        cs = rve.chain_correlation(d.mid, d.force, d.direction, smax=smax, box=s.box, spacing=d.spacing)
        chains.append((cs[0], cs[1], cs[2], None))
    r_c, C, C_sem, _ = rve.merge_correlations(cors)
    integral = rve.integral_length(r_c, C, np.mean(ipl, axis=0), SQRT3 / 2)
    wvar = np.array(wvar)
    wmean = wvar.mean(axis=0)
    wsem = wvar.std(axis=0, ddof=1) / np.sqrt(len(wvar)) if len(wvar) > 1 else None
    lw = lwe = S_v = S_ve = w_err = None
    try:
        lw, lwe, S_v, S_ve = rve.window_rve_size(sides, wmean, P, tolerance=WINDOW_TOLERANCE, wmin=3.0,
                                                 variances_err=wsem)
    except InputError as exc:
        w_err = str(exc)
    s_ch, C_ch, C_ch_sem, n_ch = rve.merge_correlations(chains)
    chfit = ch_err = None
    try:
        chfit = rve.correlation_length(s_ch, C_ch, C_ch_sem if n_ch > 1 else None, rmin=1.0, rmax=10.0)
    except InputError as exc:
        ch_err = str(exc)
    return StressCorrelation(r_c, C, C_sem, integral, sides, wmean, wsem, P, lw, lwe, S_v, S_ve, w_err,
                             s_ch, C_ch, C_ch_sem, int(n_ch), chfit, ch_err, len(samples), cell)


def disturbance_attenuation(disturbances, nx: int) -> DisturbanceAttenuation | None:
    """RVE (b): radial profiles of |Δf|/aP and of the contacts switched around each disturbed disc
    (:class:`~forcechain.reproduce.run.Disturbance` s in cells of side ``nx``), and the fit
    c + A e^{−r/l} for r ≥ a (c: the part that does not decay within the cell). None without disturbances.
    """
    if not disturbances:
        return None
    r_all = np.concatenate([p.r for p in disturbances])
    v_all = np.concatenate([p.abs_df for p in disturbances])
    g_all = np.concatenate([np.full(p.r.shape, p.group) for p in disturbances])
    ch_all = np.concatenate([p.changed.astype(float) for p in disturbances])
    rmax = 0.5 * min(float(nx), square_cell(nx)[1] * SQRT3 / 2)
    groups = g_all if len(disturbances) > 1 else None
    prof = rve.radial_profile(r_all, v_all, bin_width=1.0, rmax=rmax, groups=groups)
    chprof = rve.radial_profile(r_all, ch_all, bin_width=1.0, rmax=rmax, groups=groups)
    fit = err = None
    try:
        fit = rve.attenuation_length(prof, rmin=1.0, offset=True)
    except InputError as exc:
        err = str(exc)
    switched = float(np.mean([p.changed.sum() for p in disturbances]))
    return DisturbanceAttenuation(prof, chprof, fit, err, len(disturbances), switched,
                                  tuple(float(p.seconds) for p in disturbances), f"{nx}x{square_cell(nx)[1]}")


def wall_profile(bc: str, p: int, distances, active, forces) -> WallProfile:
    """RVE (c), one BC: N*/N and f/aP against the distance d from the boundary (bins of √3/4 a, one row of
    bond midpoints each), averaged per sample, and the fits y∞ + B e^{−d/l}.

    ``distances``, ``active``, ``forces``: per sample of the largest hexagon (side
    ``p``), its contacts' distances, active masks and forces / aP.
    """
    dd = np.concatenate(distances)
    aa = np.concatenate([np.asarray(a, dtype=float) for a in active])
    ff = np.concatenate(forces)
    gg = np.concatenate([np.full(np.shape(d), k) for k, d in enumerate(distances)])
    w = SQRT3 / 4
    grp = gg if len(distances) > 1 else None
    pa = rve.radial_profile(dd, aa, bin_width=w, rmin=-w / 2, groups=grp)
    pf = rve.radial_profile(dd, ff, bin_width=w, rmin=-w / 2, groups=grp)
    fa = ffit = err = None
    try:
        fa = rve.boundary_depth(pa)
    except InputError as exc:
        err = str(exc)
    try:
        ffit = rve.boundary_depth(pf)
    except InputError:
        pass
    return WallProfile(bc, int(p), pa, pf, fa, ffit, err)
