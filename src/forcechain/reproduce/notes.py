"""The report's discussion: plain-text notes on each comparison, built from the quantities (no fixed conclusion).

Every function takes summary.json's ``quantities`` dict and returns a list of
sentences; :func:`notes` joins them in the report's order. The paper's numbers
are quoted from :mod:`forcechain.published`.
"""
from __future__ import annotations

import math

from .. import published

NAN = float("nan")
#: |z| up to this is agreement.
AGREE_Z = 2.0


def _get(Q, name) -> dict:
    return Q.get(name) or {}


def _verdict(z) -> str:
    return "agrees with" if abs(z) <= AGREE_Z else "differs from"


def scale_notes(scale: dict) -> list[str]:
    """A warning when the scale's periodic cells are in the wrapping-line regime."""
    if scale and min(scale.get("periodic_nx", [40])) < 30:
        return [f"Scale {scale.get('name')}: periodic cells as small as {min(scale['periodic_nx'])} discs per side are in "
                "the wrapping-line regime (docs/theory.md, \"Pitfalls\"); their numbers check the pipeline, not the physics."]
    return []


def active_fraction_notes(Q) -> list[str]:
    """N*/N: the combined limit against the paper's, per BC, the curvature of the bounded BCs' law, the slopes."""
    v = _get(Q, "active_fraction_limit")
    z = v.get("z")
    if z is None:
        return []
    P = published.ACTIVE_FRACTION
    lim = {bc: Q.get(f"active_fraction_limit_{bc}", {}) for bc in ("walls", "pressure", "periodic")}
    parts = ", ".join(f"{bc} {d.get('ours', NAN):.4f} ± {d.get('ours_err') or NAN:.4f} ({d.get('method')})"
                      for bc, d in lim.items() if d)
    out = [f"N*/N: the combined limit {v['ours']:.4f} ± {v['ours_err']:.4f} {_verdict(z)} the paper's {P} "
           f"(z = {z:+.1f}). Per BC: {parts}. BC consistency χ² = {v.get('bc_consistency_chi2', NAN):.1f} "
           f"for {v.get('bc_dof')} dof."]
    per = lim.get("periodic") or {}
    for bc in ("walls", "pressure"):
        d, qd = lim.get(bc) or {}, _get(Q, f"active_fraction_limit_{bc}_quadratic")
        if not (d and per and d.get("ours_err") and per.get("ours_err")):
            continue
        dz = (d["ours"] - per["ours"]) / math.hypot(d["ours_err"], per["ours_err"])
        if abs(dz) > 2 and qd.get("ours") is not None and d.get("method") == "linear":
            qz = (qd["ours"] - per["ours"]) / math.hypot(qd["ours_err"], per["ours_err"])
            pz = (qd["ours"] - P.value) / math.hypot(qd["ours_err"], P.error)
            out.append(f"N*/N, {bc}: the linear fit in 1/p ends {d['ours'] - per['ours']:+.4f} ({dz:+.1f}σ) from the "
                       f"boundary-free periodic plateau; with a quadratic term it gives {qd['ours']:.4f} ± {qd['ours_err']:.4f} "
                       f"({qz:+.1f}σ from the plateau, {pz:+.1f}σ from {P.value:g}). "
                       "The boundary layer (its depth is the RVE (c) length) is not thin compared with the smaller "
                       "hexagons, so the weight of the layer is 2l/R − (l/R)², not ∝ 1/p: the linear law has curvature. "
                       "The periodic plateau, free of any boundary, is the cleanest estimate of the limit.")
    w = lim.get("walls") or {}
    if w.get("slope") is not None:
        out.append(f"Walls: N*/N rises with p, slope {w['slope']:.3g} ± {w['slope_err']:.2g} against 1/p "
                   "(fewer active contacts near a rigid wall); pressure: slope "
                   f"{(lim.get('pressure') or {}).get('slope') or NAN:.3g} (more active contacts on a loaded free boundary).")
    return out


def lambda_notes(Q) -> list[str]:
    """λ/α: the combined limit against the paper's, per BC, and whether the periodic plateau is justified."""
    v = _get(Q, "lambda_over_alpha_limit")
    z = v.get("z")
    if z is None:
        return []
    parts = ", ".join(f"{bc} {Q[f'lambda_over_alpha_limit_{bc}']['ours']:.4f} ± {Q[f'lambda_over_alpha_limit_{bc}']['ours_err']:.4f}"
                      for bc in ("walls", "pressure", "periodic") if f"lambda_over_alpha_limit_{bc}" in Q)
    out = [f"λ/α: {v['ours']:.4f} ± {v['ours_err']:.4f} {_verdict(z)} {published.LAMBDA_OVER_ALPHA} (z = {z:+.1f}); "
           f"per BC: {parts}."]
    per = _get(Q, "lambda_over_alpha_limit_periodic")
    if per.get("slope") is not None and per.get("slope_err"):
        ok = per.get("method") == "linear" or abs(per["slope"]) < 3 * per["slope_err"]
        out.append(f"λ/α in periodic cells against 1/p: slope {per['slope']:.3g} ± {per['slope_err']:.2g} "
                   f"({abs(per['slope']) / per['slope_err']:.1f}σ), so the {per.get('method')} is "
                   + ("justified." if ok else "questionable."))
    return out


def _order_words(d: dict) -> str:
    tests = "; ".join(f"{t['lower']} → {t['upper']}: Δχ² = {t['delta_chi2']:.3g}, p = {t['p_value']:.2g}"
                      for t in d.get("tests") or [])
    return f"order {int(d['ours'])} ({tests or 'no test possible'}; AIC chooses {d.get('aic_degree')})"


def joint_fit_notes(Q, prefix: str, words: str) -> list[str]:
    """The order each BC's law takes, and whether one limit fits the three BCs (and if not, by how much they differ)."""
    out = []
    orders = {bc: Q.get(f"{prefix}_order_{bc}") for bc in ("walls", "pressure", "periodic")}
    orders = {bc: d for bc, d in orders.items() if d and d.get("ours") is not None}
    if orders:
        used = next(iter(orders.values())).get("used_for_limit")
        parts = ", ".join(f"{bc} {_order_words(d)} on sizes ≥ {d.get('min_size') or NAN:.4g}" for bc, d in orders.items())
        cut = [f"{bc} {d['boundary_layer_depth']:.2f}a" for bc, d in orders.items() if d.get("boundary_layer_depth")]
        out.append(f"{words}, the order of each BC's law in 1/p chosen by nested Δχ² tests: {parts}. "
                   + ("The limits use these orders" if used else "The limits use the paper's laws (linear for walls and "
                      "pressure, plateau-or-line for the periodic cells); the tests are reported beside them")
                   + (f"; the bounded BCs' sizes are cut at an inradius of {next(iter(orders.values())).get('layer_sizes'):g} "
                      f"boundary-layer depths ({', '.join(cut)})." if cut else "."))
    j = _get(Q, f"{prefix}_joint_fit")
    if j.get("ours") is None:
        if j.get("error"):
            out.append(f"{words}: no joint fit of the BCs ({j['error']}).")
        return out
    diffs = "; ".join(f"{k} = {d['value']:+.4f} ± {d['err']:.4f} ({d['z']:+.1f}σ)" for k, d in (j.get("differences") or {}).items()
                      if d.get("value") is not None and d.get("z") is not None)
    sep = ", ".join(f"{bc} {v[0]:.4f} ± {v[1]:.4f}" for bc, v in (j.get("separate") or {}).items())
    verdict = "one limit fits all three" if j.get("one_limit") else "one limit does not fit all three"
    out.append(f"{words}, one limit for the BCs with separate corrections (orders {j.get('degrees')}; walls and pressure "
               f"{'correlated as measured on their shared packings' if j.get('correlated') else 'independent'}): "
               f"{j['ours']:.4f} ± {j['ours_err']:.4f}, χ² = {j.get('chi2') or NAN:.1f} for {j.get('dof')} dof "
               f"(p = {j.get('p_value') or NAN:.2g}); a limit per BC saves χ² = {j.get('common_chi2') or NAN:.1f} for "
               f"{j.get('common_dof')} dof (p = {j.get('common_p') or NAN:.2g}): {verdict}. Separate limits {sep}; "
               f"differences {diffs}.")
    return out


def interior_notes(Q) -> list[str]:
    """The hexagons' bulk interiors against the periodic cells."""
    j = _get(Q, "active_fraction_interior_joint_fit")
    if j.get("ours") is None:
        return []
    parts = ", ".join(f"{bc} {d['ours']:.4f} ± {d['ours_err']:.4f} ({d.get('method')}, deeper than {d.get('cut'):.3g}a)"
                      for bc in ("walls", "pressure") if (d := Q.get(f"active_fraction_interior_{bc}")) and d.get("ours") is not None)
    diffs = "; ".join(f"{k} = {d['value']:+.4f} ± {d['err']:.4f} ({d['z']:+.1f}σ)" for k, d in (j.get("differences") or {}).items()
                      if d.get("value") is not None and d.get("z") is not None)
    return [f"N*/N of the hexagons' bulk interiors: {parts}; with the periodic cells one limit {j['ours']:.4f} ± "
            f"{j['ours_err']:.4f}, χ² = {j.get('chi2') or NAN:.1f} for {j.get('dof')} dof (p = {j.get('p_value') or NAN:.2g}), "
            f"{'one limit fits' if j.get('one_limit') else 'one limit does not fit'}; differences {diffs}."]


def k_notes(Q) -> list[str]:
    """k from the areas, and the paper's k as its λ/α restated."""
    vk, vl = _get(Q, "k_packing"), _get(Q, "k_from_paper_lambda")
    if vk.get("ours") is None:
        return []
    zk = vk.get("z")
    lam = published.LAMBDA_OVER_ALPHA
    return [f"k: from the actual disc and strained-cell areas {vk['ours']:.4f} ± {vk['ours_err'] or NAN:.4f} "
            f"(z = {zk if zk is None else round(zk, 1)} against {published.K_PACKING}). The paper's k is exactly its λ/α "
            f"restated: 1 − 2·{lam.value:g} = {vl['ours']:.3f} ± {vl['ours_err']:.3f}, the same value and twice the error, "
            "so k and λ/α are one measurement, not two."]


def tail_notes(Q) -> list[str]:
    """The tail fit: parameters, their degeneracy, the paper's joint distance, and each BC's layer agreement."""
    out = []
    if _get(Q, "tail_exponent").get("ours") is not None:
        a, b, c = Q["tail_amplitude"], Q["tail_exponent"], Q["tail_rate"]
        rq = _get(Q, "tail_beta_gamma_correlation")
        rho = rq.get("ours")
        pc = _get(Q, "tail_paper_curve_chi2_per_bin")
        C0, b0, g0 = published.TAIL_AMPLITUDE.value, published.TAIL_EXPONENT.value, published.TAIL_RATE.value
        txt = (f"Tail p(f) for f ≥ {published.TAIL_FMIN:g} (aP units, {a.get('n_forces')} active forces of "
               f"{', '.join(a.get('pooled_bcs') or [])}, {a.get('boundary_layer')}a boundary layer cut; binned Poisson "
               f"maximum likelihood, {a.get('errors')}): C = {a['ours']:.3f} ± {a['ours_err']:.2g}, "
               f"β = {b['ours']:.3f} ± {b['ours_err']:.2g}, γ = {c['ours']:.3f} ± {c['ours_err']:.2g} (paper {C0:g}, "
               f"{b0:g}, {g0:g}, no errors given). The three parameters are nearly degenerate (corr(β, γ) = "
               f"{rho if rho is None else round(rho, 3)}: a steeper power law is traded for a slower exponential along a "
               "ridge of the likelihood), so β and γ alone are poorly determined and their z-scores are not independent")
        if rq.get("paper_parameters_chi2_3dof") is not None:
            txt += (f"; jointly, with the covariance of our errors, the paper's (C, β, γ) lie at χ² = "
                    f"{rq['paper_parameters_chi2_3dof']:.1f} for 3 dof from ours, its (β, γ) at "
                    f"{rq['paper_beta_gamma_chi2_2dof']:.1f} for 2 dof")
        rf, af = _get(Q, "tail_rate_fixed_exponent"), _get(Q, "tail_amplitude_fixed_exponent")
        if rf.get("ours") is not None and af.get("ours") is not None:
            txt += (f"; with β held at the paper's {rf.get('exponent'):g}, γ = {rf['ours']:.3f} ± {rf['ours_err'] or NAN:.3f} "
                    f"and C = {af['ours']:.3f} ± {af['ours_err'] or NAN:.3f} (paper {g0:g} and {C0:g})")
        if pc.get("ours") is not None:
            txt += (f". The paper's curve gives χ²/bin = {pc['ours']:.2f} on our histogram, our own fit χ²/dof = "
                    f"{pc.get('our_fit_chi2_per_dof') or NAN:.2f}: forces repeated along straight chains make the "
                    "counts over-dispersed, so neither is expected near 1")
        if b.get("z") is not None:
            txt += (f". The paper's β = {b0:g} is {'supported' if abs(b['z']) <= AGREE_Z else 'not supported'} by the "
                    f"free fit ({b['z']:+.1f}σ with the errors above)")
        out.append(txt + ".")
    for bc, rows in (_get(Q, "tail_amplitude").get("bc_agreement_with_periodic") or {}).items():
        if rows:
            txt = ", ".join(f"{r['width']:g}a → {r['chi2_per_bin']:.2f}" for r in rows)
            out.append(f"p(f), {bc} against periodic cells, χ²/bin by the width of the boundary layer discarded: {txt} "
                       "(≈ 1 means the same density).")
    return out


def rve_notes(Q) -> list[str]:
    """Each RVE length beside the paper's order of magnitude."""
    out = []
    for name, label in (("rve_stress_window_length", "coarse-grained stress (10 % window)"),
                        ("rve_chain_correlation_length", "force correlation along chains"),
                        ("rve_disturbance_length", "disturbance attenuation length"),
                        ("rve_wall_depth", "wall-effect depth (walls)"), ("rve_wall_depth_pressure", "wall-effect depth (pressure)")):
        v = Q.get(name)
        if v and v.get("ours") is not None:
            out.append(f"RVE, {label}: {v['ours']:.3g} ± {(v['ours_err'] or NAN):.2g} a "
                       f"(paper: ~{published.RVE_LENGTH.value:g} a, an order of magnitude).")
    return out


def biaxial_notes(Q) -> list[str]:
    """The asymptotes, the closed-row artefact of periodic cells, and λ/α at r = 1."""
    out = []
    m1, m2 = _get(Q, "biaxial_asymptote_margin_eps11"), _get(Q, "biaxial_asymptote_margin_eps22")
    if m1.get("ours") is not None and m2.get("ours") is not None:
        out.append(f"Biaxial: every strain lies inside both asymptotes (smallest margins {m1['ours']:.3f}α to ε11 = α/2 "
                   f"at r = {m1.get('at_r'):.3g}, {m2['ours']:.3f}α to ε22 = 2α/3 − ε11/3 at r = {m2.get('at_r'):.3g}); "
                   f"{int(_get(Q, 'biaxial_convexity_violations').get('ours') or 0)} point(s) lie outside another load's "
                   "supporting line (0 for exact optimal strains; averaged/extrapolated points may violate it within errors).")
    capped = [(k.split("=")[1], v) for k, v in Q.items() if k.startswith("biaxial_line_capped_r=")]
    hit = [(r, v) for r, v in capped if (v.get("ours") or 0) > 0]
    if hit:
        txt = ", ".join(f"r = {r}: {v['ours']:.0%}" for r, v in hit)
        cap = hit[-1][1].get("cap1_over_alpha_largest")
        out.append(f"Biaxial, finite-size artefact of periodic cells: λ1 = ε11 sits exactly on the bound set by the weakest "
                   f"closed row (Σ_row δu = L·aλ1 ≤ Σ_row h0) in {txt} of the samples (cap ≈ {cap:.3f}α in the largest cells). "
                   "There a straight wrapping row is closed end to end and the strain is that of one row, not of the bulk: "
                   "the loads r = 3 and 10 then give the same vertex (same strain), and ε11 can approach α/2 only as the "
                   "row-mean fluctuation ~α/√L shrinks. The paper's points for large r need samples much larger than these.")
    r1 = _get(Q, "biaxial_r1_lambda_over_alpha")
    if r1.get("ours") is not None:
        out.append(f"The r = 1 biaxial point gives λ/α = {r1['ours']:.4f} ± {(r1.get('ours_err') or NAN):.4f}, "
                   "an independent check of the isotropic campaign (different cells).")
    return out


def fig7_notes(Q) -> list[str]:
    """p1/p2 among weak and strong forces at r = 1/2 against the paper's statement."""
    s, l_ = _get(Q, "fig7_p1_over_p2_small_f"), _get(Q, "fig7_p1_over_p2_large_f")
    if s.get("ours") is None or l_.get("ours") is None:
        return []
    return [f"Fig. 7 (r = 1/2): among active contacts, weak forces (f < 0.5) are {s['ours']:.2f} times as "
            f"frequent in direction 1 as in 2, 3, strong ones (f > 2) {l_['ours']:.3f} times (per contact of the "
            f"direction, active or not: {s.get('per_contact') or NAN:.2f} and {l_.get('per_contact') or NAN:.3f}). "
            "The paper: p1 ≃ p2 at small f, p1 ≪ p2 at large f."]


def notes(Q: dict, scale: dict | None = None) -> list[str]:
    """Every note, in the report's order."""
    return (scale_notes(scale or {}) + active_fraction_notes(Q) + joint_fit_notes(Q, "active_fraction", "N*/N")
            + interior_notes(Q) + lambda_notes(Q) + joint_fit_notes(Q, "lambda_over_alpha", "λ/α") + k_notes(Q)
            + tail_notes(Q) + rve_notes(Q) + biaxial_notes(Q) + fig7_notes(Q))
