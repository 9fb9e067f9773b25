"""summary.json's ``quantities``: each result of :mod:`forcechain.reproduce.results` as named numbers.

Each quantity is a dict ``{"paper", "paper_err", "ours", "ours_err", "z", …}``
(z = (ours − paper)/√(σ_ours² + σ_paper²) where the paper gives a value, no z
for an order of magnitude: a ratio instead), plus the details that say how it
was obtained (``what``, ``method``, sizes, counts). One function per result;
:func:`quantities` puts them together in the report's order.
"""
from __future__ import annotations

import math

import numpy as np

from .. import published
from ..analysis.fits import z_score
from .results import Results


def _f(v):
    """A JSON number: float, or None for None/NaN/inf (non-numbers are returned as they are)."""
    if v is None:
        return None
    try:
        v = float(v)
    except (TypeError, ValueError):
        return v
    return v if math.isfinite(v) else None


def _q(paper: published.Published | None, ours, err, **extra) -> dict:
    """One quantity: the published value and error (None without one), ours, our error, z, and ``extra``."""
    p, pe = paper.pair if paper is not None else (None, None)
    approx = paper is not None and paper.approximate
    z = (z_score(ours, err, p, pe) if p is not None and not approx and err is not None and np.isfinite(err)
         and ours is not None and np.isfinite(ours) else None)
    d = {"paper": p, "paper_err": pe, "ours": _f(ours), "ours_err": _f(err), "z": _f(z)}
    if approx:
        d["paper_approximate"] = True
        d["ratio_to_paper"] = _f(ours / p) if ours is not None and p else None
    d.update(extra)
    return d


def _limit_extra(lim) -> dict:
    return dict(method=lim.method, sizes=list(lim.sizes), n_samples=lim.n_samples, slope=_f(lim.slope),
                slope_err=_f(lim.slope_err))


def _order_q(prefix: str, words: str, tests) -> dict:
    """``{prefix}_order_{bc}``: the order in 1/p the nested tests choose for each BC, with the fits of every order."""
    Q = {}
    for bc, oc in tests.orders.items():
        fits = [dict(degree=f.degree, intercept=_f(f.intercept), intercept_err=_f(f.intercept_err), chi2=_f(f.chi2),
                     dof=f.dof, aic=_f(f.aic)) for f in oc.fits]
        Q[f"{prefix}_order_{bc}"] = _q(
            None, float(oc.degree), None, aic_degree=oc.aic_degree, level=oc.level, max_degree=oc.max_degree,
            used_for_limit=bool(tests.order_used), min_size=_f(tests.min_size.get(bc)),
            boundary_layer_depth=_f(tests.depths.get(bc)), layer_sizes=_f(tests.layer_sizes), fits=fits,
            tests=[dict(lower=t.lower, upper=t.upper, delta_chi2=_f(t.delta_chi2), F=_f(t.F), dof=t.dof,
                        p_value=_f(t.p_value), kind=t.kind) for t in oc.tests],
            what=f"{words}, {bc}: the order of the law in 1/p the data choose (nested Δχ² tests at level {oc.level:g}, "
                 f"up to {oc.max_degree}; 0 a plateau) on the sizes its limit uses"
                 + ("" if tests.order_used else "; reported beside the paper's law, which the limit uses"))
    return Q


def _joint_q(paper, words: str, tests) -> dict:
    """One limit for the BCs with separate corrections: its value, χ², p-value, and the separate limits' differences."""
    j = tests.joint
    if j is None:
        return _q(paper, float("nan"), None, error=tests.joint_error, what=f"{words}: joint fit of the BCs")
    diffs = {k: {"value": _f(v), "err": _f(e), "z": _f(v / e) if e else None} for k, (v, e) in j.differences.items()}
    return _q(paper, j.value, j.err_inflated, err_uninflated=_f(j.err), chi2=_f(j.chi2), dof=j.dof,
              p_value=_f(j.p_value), one_limit=j.one_limit(), common_chi2=_f(j.common_chi2), common_dof=j.common_dof,
              common_p=_f(j.common_p), separate={k: [_f(v), _f(e)] for k, (v, e) in j.separate.items()},
              separate_chi2=_f(j.separate_chi2), separate_dof=j.separate_dof, differences=diffs,
              degrees=dict(j.degrees), corrections={k: [_f(c) for c in v] for k, v in j.corrections.items()},
              n_points=j.n_points, correlated=j.correlated,
              what=f"{words}: one n → ∞ limit for {', '.join(j.degrees)} with a correction of each BC's order in 1/p "
                   "(generalised least squares over the sizes each limit uses; walls and pressure on the same "
                   "packings correlated as measured); error inflated by √(χ²/dof) when > 1; one_limit: p-values of "
                   "the fit and of common_chi2 (the χ² one limit adds to a limit per BC) both ≥ 0.01")


def _interior_q(af) -> dict:
    """The hexagons' bulk interiors: each bounded BC's limit and their joint fit with the periodic cells."""
    b = af.interior
    if b is None:
        return {}
    P = published.ACTIVE_FRACTION
    Q = {}
    for bc in ("walls", "pressure"):
        lim = b.limits.limits.get(bc)
        if lim is None:
            continue
        oc = b.tests.orders.get(bc)
        Q[f"active_fraction_interior_{bc}"] = _q(
            P, lim.value, lim.err, **_limit_extra(lim), cut=_f(b.cut.get(bc)), depths=b.depths,
            n_contacts=b.n_contacts.get(bc), dropped_sizes=list(b.dropped.get(bc, ())),
            order_tests=[dict(upper=t.upper, delta_chi2=_f(t.delta_chi2), p_value=_f(t.p_value)) for t in oc.tests]
            if oc else None,
            what=f"N*/N of the contacts deeper than {b.depths:g} boundary-layer depths ({_f(b.cut.get(bc)):.3g} a) from "
                 f"the perimeter, {bc}, extrapolated in 1/p with the order the data choose")
    Q["active_fraction_interior_joint_fit"] = {**_joint_q(P, "N*/N of the hexagons' bulk interiors and of the "
                                                             "periodic cells", b.tests), "cut": dict(b.cut)}
    return Q


def active_fraction_quantities(af) -> dict:
    """N*/N: the combined limit, each BC's, the quadratic fits of the bounded BCs, the order tests, the joint fit
    and the bulk interiors."""
    P = published.ACTIVE_FRACTION
    c = af.limits.combined
    joint = af.tests is not None and af.tests.combined_is_joint
    Q = {"active_fraction_limit": _q(P, c.value, c.err, what="N*/N as n → ∞ ("
                                     + ("the common limit of the joint fit of the three BCs" if joint else
                                        "inverse-variance mean of the three BC limits") + ")",
                                     bc_consistency_chi2=c.chi2, bc_dof=c.dof, n_samples=af.n_samples)}
    for bc, lim in af.limits.limits.items():
        Q[f"active_fraction_limit_{bc}"] = _q(P, lim.value, lim.err, **_limit_extra(lim), what=f"N*/N extrapolated, {bc}")
    for bc, qd in af.quadratic.items():
        Q[f"active_fraction_limit_{bc}_quadratic"] = _q(P, qd.value, qd.err, chi2=qd.chi2, dof=qd.dof,
                                                       what=f"N*/N, {bc}, quadratic fit in 1/p (curvature check)")
    if af.tests is not None:
        Q.update(_order_q("active_fraction", "N*/N", af.tests))
        Q["active_fraction_joint_fit"] = _joint_q(P, "N*/N", af.tests)
    Q.update(_interior_q(af))
    return Q


def isotropic_strain_quantities(lam) -> dict:
    """λ/α: the combined limit and each BC's, the order tests and the joint fit."""
    P = published.LAMBDA_OVER_ALPHA
    c = lam.limits.combined
    joint = lam.tests is not None and lam.tests.combined_is_joint
    Q = {"lambda_over_alpha_limit": _q(P, c.value, c.err,
                                       what="isotropic strain λ/α = (ε11+ε22)/2α as n → ∞ ("
                                            + ("joint fit of the BCs" if joint else "mean of BC limits") + ")",
                                       bc_consistency_chi2=c.chi2, bc_dof=c.dof)}
    for bc, lim in lam.limits.limits.items():
        Q[f"lambda_over_alpha_limit_{bc}"] = _q(P, lim.value, lim.err, **_limit_extra(lim), what=f"λ/α extrapolated, {bc}")
    if lam.tests is not None:
        Q.update(_order_q("lambda_over_alpha", "λ/α", lam.tests))
        Q["lambda_over_alpha_joint_fit"] = _joint_q(P, "λ/α", lam.tests)
    return Q


def packing_quantities(pk) -> dict:
    """k from the exact areas, k = 1 − 2λ/α from our λ/α and from the paper's, and Φ*/Φ0."""
    P = published.K_PACKING
    lim = pk.k.limits["periodic"]
    phi, phi_err = pk.phi_over_phi0
    return {
        "k_packing": _q(P, lim.value, lim.err, method=lim.method, sizes=list(lim.sizes), n_samples=lim.n_samples,
                        alpha=pk.alpha, what="k of Φ* = π/(2√3)(1 − kα), from the actual disc areas and the strained cell area"),
        "k_from_lambda": _q(P, *pk.k_from_lambda, what="k = 1 − 2λ/α from our λ/α limit (first order)"),
        "k_from_paper_lambda": _q(P, *pk.k_from_paper_lambda,
                                  what=f"the paper's own λ/α = {published.LAMBDA_OVER_ALPHA} restated as k = 1 − 2λ/α"),
        "phi_over_phi0_mean": _q(None, phi, phi_err, alpha=pk.alpha, what="Φ*/Φ0 at the campaign's α (periodic cells)"),
    }


def _paper_curve() -> str:
    return (f"{published.TAIL_AMPLITUDE.value:g} f^{published.TAIL_EXPONENT.value:g} "
            f"e^{{−{published.TAIL_RATE.value:g} f}}")


def tail_quantities(dist, tail) -> dict:
    """The f ≥ 2 tail of p(f): C, β, γ (free and with β held), their joint distance from the paper's, p(f → 0)."""
    fmin = f"f ≥ {published.TAIL_FMIN:g}"
    Q, t, note = {}, tail.fit, tail.errors
    if t is not None:
        info = dict(n_forces=dist.n_pooled, pooled_bcs=list(dist.pooled_bcs),
                    boundary_layer=dist.boundary_layer, sizes=dist.sizes,
                    n_samples={bc: dist.n_samples_of(bc) for bc in dist.pooled_bcs}, errors=note,
                    bc_agreement_with_periodic={bc: [r.as_dict() for r in rows] for bc, rows in dist.agreement.items()},
                    by_bc={k: (v.as_dict() if v is not None else None) for k, v in tail.fits.items() if k != "pooled"},
                    bootstrap=tail.bootstraps["pooled"].as_dict() if "pooled" in tail.bootstraps else None)
        Q["tail_amplitude"] = _q(published.TAIL_AMPLITUDE, t.amplitude, t.amplitude_err, **info,
                                 what=f"C of p(f) = C f^β exp(−γ f), {fmin} (units aP), active contacts, binned Poisson "
                                      "maximum likelihood; periodic cells pooled with the BCs that agree with them after the "
                                      f"boundary layer is cut; {note}")
        Q["tail_exponent"] = _q(published.TAIL_EXPONENT, t.exponent, t.exponent_err, errors=note,
                                what=f"β of the tail fit ({note})")
        Q["tail_rate"] = _q(published.TAIL_RATE, t.rate, t.rate_err, errors=note, what=f"γ of the tail fit ({note})")
        chi3, chi2bg = tail.paper_distance([math.log(published.TAIL_AMPLITUDE.value), published.TAIL_EXPONENT.value,
                                            published.TAIL_RATE.value])
        Q["tail_beta_gamma_correlation"] = _q(
            None, t.beta_gamma_correlation, None, errors=note, paper_parameters_chi2_3dof=_f(chi3),
            paper_beta_gamma_chi2_2dof=_f(chi2bg),
            fit_correlation_lnC_beta_gamma=[[_f(v) for v in row] for row in tail.fits["pooled"].correlation],
            what="corr(β, γ) of the free tail fit (≈ 1: β and γ are nearly degenerate, "
                 f"a steeper power is traded for a slower exponential; {note})")
        Q["tail_paper_curve_chi2_per_bin"] = _q(
            None, t.paper_chi2 / t.n_bins, None, n_bins=t.n_bins, our_fit_chi2_per_dof=_f(t.dispersion),
            what=f"Pearson χ²/bin of the paper's curve {_paper_curve()} (integrated over each bin) against our histogram, "
                 f"{fmin}; compare our_fit_chi2_per_dof, not 1: repeated chain forces make the counts over-dispersed")
    else:
        for p in (published.TAIL_AMPLITUDE, published.TAIL_EXPONENT, published.TAIL_RATE):
            Q[p.name] = _q(p, float("nan"), None, error=tail.failures.get("pooled"))
    tf = tail.fixed
    if tf is not None:
        fixed_what = (f"with β held at the paper's {tail.fixed_exponent:g} (pins γ: the free β and γ are nearly "
                      f"degenerate), {fmin}, same forces as tail_amplitude; {tail.errors_fixed}")
        Q["tail_rate_fixed_exponent"] = _q(published.TAIL_RATE, tf.rate, tf.rate_err, exponent=tail.fixed_exponent,
                                           errors=tail.errors_fixed, what=f"γ {fixed_what}")
        Q["tail_amplitude_fixed_exponent"] = _q(published.TAIL_AMPLITUDE, tf.amplitude, tf.amplitude_err,
                                                exponent=tail.fixed_exponent, errors=tail.errors_fixed,
                                                chi2_per_dof=_f(tf.dispersion), what=f"C {fixed_what}")
    tp, note_p = tail.periodic, tail.errors_periodic
    if tp is not None:
        Q["tail_exponent_periodic"] = _q(published.TAIL_EXPONENT, tp.exponent, tp.exponent_err, errors=note_p,
                                         what=f"β, periodic cells only ({note_p})")
        Q["tail_rate_periodic"] = _q(published.TAIL_RATE, tp.rate, tp.rate_err, errors=note_p,
                                     what=f"γ, periodic cells only ({note_p})")
    Q["p_f0"] = _q(None, float(dist.pooled.density[0]), float(dist.pooled.err[0]),
                   what="p(f → 0) (first bin): the paper says finite")
    Q["mean_active_force"] = _q(None, *dist.mean_force, what="mean active force / aP (= (1/√3)/(N*/N) in the bulk)")
    return Q


def rve_quantities(corr, dis, wall) -> dict:
    """The three RVE lengths: window and chain correlation lengths, disturbance attenuation, wall depths."""
    L = published.RVE_LENGTH
    nan = float("nan")
    Q = {}
    if corr.window_length is not None:
        Q["rve_stress_window_length"] = _q(L, corr.window_length, corr.window_length_err, n_samples=corr.n_samples,
                                           cell=corr.cell, S_v=corr.S_v, S_v_err=corr.S_v_err,
                                           what="window side at which the coarse-grained pressure fluctuates by 10 % of P "
                                                "(Var_w = S_v/w², fitted for w ≥ 3a)")
    else:
        Q["rve_stress_window_length"] = _q(L, nan, None, error=corr.window_error)
    if corr.chain_fit is not None:
        Q["rve_chain_correlation_length"] = _q(L, corr.chain_fit.length, corr.chain_fit.length_err,
                                               n_samples=corr.n_chain, cell=corr.cell,
                                               what="ξ of the force correlation along lattice lines, C(s) ≈ A e^{−s/ξ}")
    else:
        Q["rve_chain_correlation_length"] = _q(L, nan, None, error=corr.chain_error)
    Q["local_pressure_integral_length"] = _q(None, corr.integral_length, None, cell=corr.cell,
                                             what="√(S/2π) of the local (per-disc) pressure correlation C_p(r): "
                                                  "the point-to-point stress correlation is short-ranged")
    if dis is not None and dis.fit is not None:
        fit, near = dis.fit, dis.near
        Q["rve_disturbance_length"] = _q(L, fit.length, fit.length_err, n_disturbances=dis.n_disturbances,
                                         background=_f(fit.offset), background_err=_f(fit.offset_err),
                                         background_over_near=_f(fit.offset / near) if near > 0 else None, cell=dis.cell,
                                         what="l of mean |Δf|/aP ≈ c + A e^{−r/l} after changing one disc's δ to 0 or α "
                                              "(c: the part that does not decay within the cell)")
        Q["disturbance_switched_contacts"] = _q(None, dis.switched, None,
                                                what="mean number of contacts that open or close after one disc's δ changes")
    elif dis is not None:
        Q["rve_disturbance_length"] = _q(L, nan, None, error=dis.error)
    for key, bc, words in (("rve_wall_depth", "walls", "rigid walls"),
                           ("rve_wall_depth_pressure", "pressure", "free boundary under pressure")):
        w = wall.profiles[bc]
        fa = w.fit_active
        Q[key] = _q(L, fa.length if fa else nan, fa.length_err if fa else None, p=w.p,
                    bulk_value=_f(fa.offset) if fa else None,
                    what=f"depth l of N*/N(d){' = y∞ + B e^{−d/l}' if bc == 'walls' else ''}, {words}, largest hexagon")
    return Q


def biaxial_quantities(bres) -> dict:
    """Per load: ε11/α, ε22/α (periodic cells and blocks), N1*/N1, N2,3*/N2,3, the closed-row share; the asymptote
    margins, the convexity check and λ/α at r = 1."""
    Q = {}
    if bres.pressure is not None:
        for _, row in bres.pressure.iterrows():
            tag = f"r={row['r']:.4g}"
            Q[f"biaxial_pressure_eps11_over_alpha_{tag}"] = _q(None, row["e11a"], row["e11a_err"], method=row["e11a_method"],
                                                               what=f"ε11/α, square blocks under pressure BC, L → ∞, {tag}")
            Q[f"biaxial_pressure_eps22_over_alpha_{tag}"] = _q(None, row["e22a"], row["e22a_err"], method=row["e22a_method"],
                                                               what=f"ε22/α, square blocks under pressure BC, L → ∞, {tag}")
    for _, row in bres.table.iterrows():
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
    (m1, r1), (m2, r2) = bres.margin_eps11, bres.margin_eps22
    Q["biaxial_asymptote_margin_eps11"] = _q(None, m1, None, at_r=r1,
                                             what="min over r of α/2 − ε11 (in units of α): ≥ 0, → 0 as r → ∞")
    Q["biaxial_asymptote_margin_eps22"] = _q(None, m2, None, at_r=r2,
                                             what="min over r of 2α/3 − ε11/3 − ε22 (units of α): ≥ 0, → 0 as r → 1/3")
    Q["biaxial_convexity_violations"] = _q(None, float(bres.convexity_violations), None,
                                           what="points outside another load's supporting line (0 expected)")
    Q["biaxial_r1_lambda_over_alpha"] = _q(published.LAMBDA_OVER_ALPHA, *bres.r1_lambda_over_alpha,
                                           what="λ/α from the r = 1 biaxial point (same law as the isotropic campaign)")
    return Q


def fig7_quantities(d) -> dict:
    """Fig. 7: p1/p2 among weak (f < 0.5) and strong (f > 2) forces at r = 1/2, and their contrast."""
    Q = {}
    small, large = d.p1.centers < 0.5, d.p1.centers > 2.0
    for tag, sel, word in (("small_f", small, "f < 0.5"), ("large_f", large, "f > 2")):
        v, e = d.ratio(sel)
        vc, ec = d.ratio(sel, per_contact=True)
        Q[f"fig7_p1_over_p2_{tag}"] = _q(None, v, e, per_contact=_f(vc), per_contact_err=_f(ec),
                                         what=f"∫_{{{word}}} p1 / ∫_{{{word}}} p2 at r = 1/2, densities of active forces "
                                              f"(paper: {'≈ 1' if tag == 'small_f' else '≪ 1'})")
    (a_s, e_s), (a_l, e_l) = d.ratio(small), d.ratio(large)
    if a_l and np.isfinite(a_l) and a_l > 0:
        Q["fig7_anisotropy_contrast"] = _q(None, a_s / a_l, (a_s / a_l) * math.hypot((e_s or 0) / a_s, (e_l or 0) / a_l),
                                           what="(p1/p2 at f < 0.5) / (p1/p2 at f > 2), r = 1/2: independent of the "
                                                "normalisation; > 1 means the anisotropy sits in the strong forces")
    return Q


def quantities(res: Results) -> dict:
    """Every quantity of summary.json, in the report's order."""
    return {**active_fraction_quantities(res.active_fraction), **isotropic_strain_quantities(res.isotropic_strain),
            **packing_quantities(res.packing), **tail_quantities(res.forces, res.tail),
            **rve_quantities(res.stress_correlation, res.disturbance, res.wall_depth),
            **biaxial_quantities(res.biaxial), **fig7_quantities(res.fig7)}
