"""report.html and report.md, laid out as a paper's results section.

1. the paper's numbers beside ours, each with a verdict, in words (:func:`comparisons`);
2. each figure with its caption, the paper's claim and ours (:func:`figure_texts`);
3. the discussion (the notes), then every quantity of summary.json by key, then provenance.

Both read a summary dict (:func:`forcechain.reproduce.summary.build_summary`,
or summary.json read back), so a report can be written again from a stored
summary. report.html is self-contained (figures embedded as base64 PNG).
"""
from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass
from pathlib import Path

from .. import published

#: |z| up to this is agreement, up to MARGINAL_Z marginal, beyond it a difference.
AGREE_Z = 2.0
MARGINAL_Z = 3.0
#: An order of magnitude ("l ~ 10a") agrees when our value is within this factor of it.
ORDER_FACTOR = 3.0
#: Fig. 7: "p1 ≃ p2" for weak forces holds within this factor; "p1 ≪ p2" for strong forces below this ratio.
WEAK_FACTOR = 1.5
STRONG_MAX = 0.5


@dataclass(frozen=True)
class Comparison:
    """One row of the report's first table: a published number and ours.

    ``verdict`` is a short phrase; ``grade`` one of "agree", "marginal",
    "differ", "none" (nothing to compare: ours is missing).
    """

    quantity: str
    where: str
    paper: str
    ours: str
    z: float | None
    verdict: str
    grade: str
    key: str


def fmt(v, err=None, digits: int = 4) -> str:
    """``v ± err`` with ``digits`` significant digits for v and 2 for err ("—" for None)."""
    if v is None:
        return "—"
    if isinstance(v, str):
        return v
    s = f"{v:.{digits}g}"
    if err is not None:
        s += f" ± {err:.2g}"
    return s


def _z_verdict(z):
    if z is None:
        return "no error bar to compare", "none"
    if abs(z) <= AGREE_Z:
        return f"agrees ({abs(z):.1f}σ)", "agree"
    if abs(z) <= MARGINAL_Z:
        return f"marginal ({abs(z):.1f}σ)", "marginal"
    return f"differs ({abs(z):.1f}σ)", "differ"


def _row(Q, key, words, pub: published.Published) -> Comparison:
    v = Q.get(key) or {}
    ours = v.get("ours")
    if ours is None:
        return Comparison(words, pub.where, str(pub), "not measured", None, v.get("error") or "not measured", "none", key)
    if pub.approximate:
        ratio = ours / pub.value
        ok = 1 / ORDER_FACTOR <= ratio <= ORDER_FACTOR
        return Comparison(words, pub.where, f"{pub} a", fmt(ours, v.get("ours_err"), 3) + " a", None,
                          f"{'same order' if ok else 'differs'} (×{ratio:.2f})", "agree" if ok else "differ", key)
    verdict, grade = _z_verdict(v.get("z"))
    return Comparison(words, pub.where, str(pub), fmt(ours, v.get("ours_err")), v.get("z"), verdict, grade, key)


#: The headline rows: summary key, the quantity in words, the published value it is compared with.
HEADLINE = (
    ("active_fraction_limit", "Fraction of active contacts N*/N, n → ∞ (three boundary conditions combined)",
     published.ACTIVE_FRACTION),
    ("active_fraction_limit_periodic", "Fraction of active contacts N*/N, periodic cells (no boundary)",
     published.ACTIVE_FRACTION),
    ("active_fraction_joint_fit", "Fraction of active contacts N*/N: one limit fitted to the three boundary conditions "
     "at once, each with its own corrections in 1/p", published.ACTIVE_FRACTION),
    ("active_fraction_interior_joint_fit", "Fraction of active contacts N*/N of the hexagons' bulk interiors and of the "
     "periodic cells, one limit", published.ACTIVE_FRACTION),
    ("lambda_over_alpha_limit", "Isotropic strain λ/α under σ = P·1, L → ∞", published.LAMBDA_OVER_ALPHA),
    ("lambda_over_alpha_joint_fit", "Isotropic strain λ/α: one limit fitted to the three boundary conditions at once",
     published.LAMBDA_OVER_ALPHA),
    ("k_packing", "Packing coefficient k of Φ* = π/(2√3)(1 − kα)", published.K_PACKING),
    ("tail_amplitude", "Force distribution tail C f^β exp(−γf), f ≥ 2aP: amplitude C", published.TAIL_AMPLITUDE),
    ("tail_exponent", "Force distribution tail: power β", published.TAIL_EXPONENT),
    ("tail_rate", "Force distribution tail: decay rate γ", published.TAIL_RATE),
    ("tail_rate_fixed_exponent", "Force distribution tail: decay rate γ with β held at 1.5", published.TAIL_RATE),
    ("rve_stress_window_length", "Size l of the representative volume element: stress homogeneity",
     published.RVE_LENGTH),
    ("rve_disturbance_length", "Size l of the representative volume element: attenuation of a disturbance",
     published.RVE_LENGTH),
    ("rve_wall_depth", "Size l of the representative volume element: depth of the wall effect", published.RVE_LENGTH),
    ("biaxial_r1_lambda_over_alpha", "Isotropic strain λ/α again, from the biaxial load r = 1",
     published.LAMBDA_OVER_ALPHA),
)


def _qualitative(Q) -> list[Comparison]:
    """The paper's qualitative statements: p(f → 0) finite, the asymptotes of fig. 5, fig. 7's anisotropy."""
    rows = []
    p0 = Q.get("p_f0") or {}
    if p0.get("ours") is not None:
        ok = p0["ours"] - 3 * (p0.get("ours_err") or 0.0) > 0
        rows.append(Comparison("Density of the weakest active forces p(f → 0)", "fig. 3", "finite",
                               fmt(p0["ours"], p0.get("ours_err"), 3), None, "finite" if ok else "not resolved",
                               "agree" if ok else "marginal", "p_f0"))
    m1, m2 = Q.get("biaxial_asymptote_margin_eps11") or {}, Q.get("biaxial_asymptote_margin_eps22") or {}
    if m1.get("ours") is not None and m2.get("ours") is not None:
        ok = min(m1["ours"], m2["ours"]) >= -1e-9
        rows.append(Comparison("Strains of the seven loads inside ε11 ≤ α/2 and ε22 ≤ 2α/3 − ε11/3", "fig. 5",
                               "asymptotes", f"smallest margins {m1['ours']:.3f}α, {m2['ours']:.3f}α", None,
                               "inside" if ok else "outside", "agree" if ok else "differ",
                               "biaxial_asymptote_margin_eps11"))
    s, l_ = Q.get("fig7_p1_over_p2_small_f") or {}, Q.get("fig7_p1_over_p2_large_f") or {}
    if s.get("ours") is not None and l_.get("ours") is not None:
        weak = 1 / WEAK_FACTOR <= s["ours"] <= WEAK_FACTOR
        strong = l_["ours"] + 2 * (l_.get("ours_err") or 0.0) < STRONG_MAX
        verdict = ("both hold" if weak and strong else "strong forces only" if strong else
                   "weak forces only" if weak else "neither holds")
        rows.append(Comparison("Direction 1 against 2, 3 at r = 1/2: p1/p2 for weak (f < 0.5) and strong (f > 2) "
                               "active forces", "fig. 7", "≃ 1 and ≪ 1",
                               f"{fmt(s['ours'], s.get('ours_err'), 3)} and {fmt(l_['ours'], l_.get('ours_err'), 3)}",
                               None, verdict, "agree" if weak and strong else "marginal" if strong or weak else "differ",
                               "fig7_p1_over_p2_small_f"))
    return rows


def comparisons(Q: dict) -> list[Comparison]:
    """The first table: every published number beside ours, then the paper's qualitative statements."""
    return [_row(Q, k, words, pub) for k, words, pub in HEADLINE if k in Q] + _qualitative(Q)


# --------------------------------------------------------------------------- figures

@dataclass(frozen=True)
class FigureText:
    """A figure of the report: its file key, title, what it shows, the paper's claim and ours."""

    key: str
    title: str
    caption: str
    paper: str
    ours: str


def _q(Q, key, digits=4):
    v = Q.get(key) or {}
    return fmt(v.get("ours"), v.get("ours_err"), digits)


def _fig_ours(Q, sc) -> dict:
    """Our result for each figure, in one sentence, from the quantities."""
    bcs = ", ".join(f"{bc} {_q(Q, f'active_fraction_limit_{bc}')}" for bc in ("walls", "pressure", "periodic")
                    if f"active_fraction_limit_{bc}" in Q)
    af = {r: (Q.get(f"biaxial_active_fraction_dir1_r={r}") or {}).get("ours") for r in ("0.361", "10")}
    af23 = {r: (Q.get(f"biaxial_active_fraction_dir23_r={r}") or {}).get("ours") for r in ("0.361", "10")}
    capped = [k.split("=")[1] for k, v in Q.items() if k.startswith("biaxial_line_capped_r=") and (v.get("ours") or 0) >= 0.5]
    return {
        "fig1": f"δ uniform in [0, α], α = {sc.get('alpha')}, hexagon p = {sc.get('fig1_p')}; drawn with diameters "
                "a(1 − 0.3δ/α) so that the disorder shows.",
        "fig2": f"combined limit {_q(Q, 'active_fraction_limit')}; per boundary condition {bcs}.",
        "fig3": f"tail fit C = {_q(Q, 'tail_amplitude', 3)}, β = {_q(Q, 'tail_exponent', 3)}, γ = {_q(Q, 'tail_rate', 3)} "
                f"(with β = 1.5 held: γ = {_q(Q, 'tail_rate_fixed_exponent', 3)}); p(f → 0) = {_q(Q, 'p_f0', 3)}.",
        "fig4": ("the share of active contacts of direction 1 grows from "
                 f"{fmt(af['0.361'], None, 2)} at r = 0.361 to {fmt(af['10'], None, 2)} at r = 10."
                 if None not in af.values() else "see the networks."),
        "fig5": (f"smallest margins to the asymptotes {_q(Q, 'biaxial_asymptote_margin_eps11', 3)}α (ε11) and "
                 f"{_q(Q, 'biaxial_asymptote_margin_eps22', 3)}α (ε22); "
                 f"{int((Q.get('biaxial_convexity_violations') or {}).get('ours') or 0)} point(s) outside another load's "
                 "supporting line"
                 + (f"; λ on the closed-row cap of periodic cells (an artefact, left out of the envelope) at r = "
                    f"{', '.join(capped)}." if capped else ".")),
        "fig6": (f"from r = 0.361 to r = 10, N1*/N1 goes from {fmt(af['0.361'], None, 2)} to {fmt(af['10'], None, 2)} and "
                 f"N2,3*/N2,3 from {fmt(af23['0.361'], None, 2)} to {fmt(af23['10'], None, 2)} (L → ∞)."
                 if None not in (*af.values(), *af23.values()) else "see the figure."),
        "fig7": (f"p1/p2 = {_q(Q, 'fig7_p1_over_p2_small_f', 3)} for f < 0.5 and {_q(Q, 'fig7_p1_over_p2_large_f', 3)} "
                 f"for f > 2; their contrast {_q(Q, 'fig7_anisotropy_contrast', 3)}."),
        "figS1": (f"l = {_q(Q, 'rve_stress_window_length', 3)} a (stress homogeneity), "
                  f"ξ = {_q(Q, 'rve_chain_correlation_length', 3)} a (correlation along chains), "
                  f"{_q(Q, 'rve_disturbance_length', 3)} a (disturbance), {_q(Q, 'rve_wall_depth', 3)} a (wall depth)."),
        "figS2": f"combined limit λ/α = {_q(Q, 'lambda_over_alpha_limit')}; periodic cells {_q(Q, 'lambda_over_alpha_limit_periodic')}.",
        "figS3": (f"walls {_q(Q, 'active_fraction_interior_walls')}, pressure {_q(Q, 'active_fraction_interior_pressure')}; "
                  f"one limit with the periodic cells {_q(Q, 'active_fraction_interior_joint_fit')} (χ² = "
                  f"{fmt((Q.get('active_fraction_interior_joint_fit') or {}).get('chi2'), None, 3)} for "
                  f"{(Q.get('active_fraction_interior_joint_fit') or {}).get('dof')} dof)."),
    }


def figure_texts(summary: dict) -> list[FigureText]:
    """Title, caption, the paper's claim and ours for each figure of the run, in the paper's order."""
    Q, sc = summary["quantities"], summary.get("scale", {})
    ours = _fig_ours(Q, sc)
    layer = sc.get("boundary_layer")
    spec = (
        ("fig1", "Fig. 1 — a hexagonal sample", "Discs of diameter a(1 − δ), gaps widened.", published.FIG1_CLAIM),
        ("fig2", "Fig. 2 — fraction of active contacts against 1/p",
         "N*/N per boundary condition (rigid walls, uniform pressure, periodic cells), error bars one sample-to-sample "
         "standard deviation, the fits in 1/p each limit uses and the combined n → ∞ limit.",
         published.ACTIVE_FRACTION.claim),
        ("fig3", "Fig. 3 — distribution of the contact forces",
         f"log10 p(f) of the active forces in units of aP, a boundary layer of {layer}a discarded, with the paper's "
         "curve and our fit.", f"{published.P_F0_CLAIM}; {published.TAIL_AMPLITUDE.claim}"),
        ("fig4", "Fig. 4 — force networks under the seven loads",
         "Active contacts as lines joining disc centres, width ∝ force, r = σ11/σ22 growing.", published.FIG4_CLAIM),
        ("fig5", "Fig. 5 — strain states of the seven loads",
         "(ε11, ε22)/α at L → ∞ with the tangent of each load, the envelope φ = 0 and the two asymptotes.",
         published.FIG5_CLAIM),
        ("fig6", "Fig. 6 — active contacts by direction against 1/r",
         "Fraction of the contacts of direction 1 and of directions 2 and 3 that are active.", published.FIG6_CLAIM),
        ("fig7", "Fig. 7 — force distributions by direction at r = 1/2",
         "log10 p1(f) and log10 p2(f) of the active forces, unit a(σ11 + σ22)/2.", published.FIG7_CLAIM),
        ("figS1", "Supplementary fig. S1 — three sizes of the representative volume",
         "(a) fluctuation of the window-mean pressure and the force correlation along lattice lines, (b) |Δf| around a "
         "disc whose δ changed, (c) N*/N against the distance from the boundary.", published.RVE_LENGTH.claim),
        ("figS2", "Supplementary fig. S2 — isotropic strain against 1/p",
         "λ/α per boundary condition, the same procedure as fig. 2.", published.LAMBDA_OVER_ALPHA.claim),
        ("figS3", "Supplementary fig. S3 — N*/N of the hexagons' bulk interiors against 1/p",
         "N*/N of the contacts deeper than a few boundary-layer depths from the perimeter, walls and pressure, beside "
         "the periodic cells, each BC's fit of the order the data choose and the one limit of the three.",
         published.ACTIVE_FRACTION.claim),
    )
    return [FigureText(k, t, c, p, ours.get(k, "")) for k, t, c, p in spec]


# --------------------------------------------------------------------------- the two documents

def _sizes(sizes, counts) -> str:
    """"10, 20 × 32" for one count, "50 × 64, 75 × 48" for one per size."""
    if isinstance(counts, (list, tuple)):
        return ", ".join(f"{a} × {n}" for a, n in zip(sizes, counts))
    return f"{', '.join(map(str, sizes))} × {counts}"


def _setup(summary: dict) -> str:
    sc, c, t = summary["scale"], summary["counts"], summary.get("timing_seconds", {})
    unfinished = sum((c.get("unfinished") or {}).values())
    return (f"Scale {sc['name']}: hexagons p = {_sizes(sc['hex_p'], sc['hex_samples'])} samples (rigid walls "
            f"and uniform pressure); periodic cells {_sizes(sc['periodic_cells'], sc['periodic_samples'])}; biaxial "
            f"cells {', '.join(sc['biaxial_cells'])} × {sc['biaxial_samples']} under 7 loads; α = {sc['alpha']}. "
            f"{c['samples']} samples solved exactly ({c['certified']} certified"
            + (f", {unfinished} unfinished" if unfinished else "") + f"), {c['disturbances']} disturbances"
            + (f", {t['total']:.0f} s." if "total" in t else "."))


def _key_rows(summary):
    for k, v in summary["quantities"].items():
        paper = "—" if v.get("paper") is None else (fmt(v["paper"]) + ("" if v.get("paper_err") is None else f" ± {v['paper_err']:g}"))
        yield k, paper, fmt(v.get("ours"), v.get("ours_err")), ("—" if v.get("z") is None else f"{v['z']:+.2f}"), v.get("what", "")


TITLE = "Contact disorder and force distribution in granular materials — recomputed"
CITATION = ("Ouaguenouni & Roux, Powders & Grains 97. Every equilibrium is the exact optimum of the paper's pair of "
            "linear programs, certified, computed with forcechain")
Z_NOTE = ("z = (ours − paper)/√(σ_ours² + σ_paper²); a paper value given without an error counts as exact. Agreement "
          f"within {AGREE_Z:g}σ, marginal up to {MARGINAL_Z:g}σ; an order of magnitude agrees within a factor {ORDER_FACTOR:g}.")


def _md_table(header, rows) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return out + ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]


def write_markdown(summary: dict, path) -> Path:
    """report.md: the same sections as report.html, figures as links to the PNG files beside it."""
    L = [f"# {TITLE}", "", f"{CITATION}. {_setup(summary)}", "", "## The paper's numbers beside ours", ""]
    L += _md_table(("quantity", "paper", "where", "ours", "verdict"),
                   [(c.quantity, c.paper, c.where, c.ours, c.verdict) for c in comparisons(summary["quantities"])])
    L += ["", Z_NOTE, "", "## Figures", ""]
    files = summary.get("figures", {})
    for f in figure_texts(summary):
        if f.key in files:
            L += [f"### {f.title}", "", f"![{f.title}]({files[f.key]})", "", f"{f.caption}", "",
                  f"- **Paper:** {f.paper}.", f"- **Ours:** {f.ours}", ""]
    L += ["## Discussion", ""] + [f"- {n}" for n in summary["notes"]]
    L += ["", "## Every quantity", ""] + _md_table(("key", "paper", "ours", "z", "what"), _key_rows(summary))
    L += ["", "## Provenance", "", "```", json.dumps(summary["provenance"], indent=1), "```", ""]
    Path(path).write_text("\n".join(L), encoding="utf-8")
    return Path(path)


CSS = """body{font-family:Georgia,'DejaVu Serif',serif;max-width:1080px;margin:1.2em auto;padding:0 1em;line-height:1.4;color:#222}
h1{font-size:1.5em;margin:0 0 .2em}h2{font-size:1.2em;margin:1.2em 0 .4em;border-bottom:1px solid #ccc}
h3{font-size:1em;margin:0 0 .3em}p.lede{margin:.2em 0 .8em;color:#444;font-size:.93em}
table{border-collapse:collapse;font-size:.86em;width:100%;line-height:1.25}td,th{border-bottom:1px solid #ddd;padding:2px 6px;text-align:left;
vertical-align:top}th{background:#f3f3f3}td.num,td.w{white-space:nowrap}td.num{font-family:'DejaVu Sans Mono',monospace;font-size:.92em}
td.v{white-space:nowrap}.agree{color:#176d2b}.marginal{color:#9a6200}.differ{color:#b3261e}.none{color:#777}td.v{font-weight:bold}
p.note{font-size:.8em;color:#555;margin:.3em 0}figure{margin:1em 0 1.6em;display:grid;grid-template-columns:minmax(0,3fr) minmax(0,2fr);
gap:1em;align-items:start}figure.wide{grid-template-columns:1fr}figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.9em}figcaption p{margin:.2em 0 .5em}table.keys{font-size:.78em}
table.keys code{font-size:.95em}pre{background:#f4f4f4;font-size:.75em;overflow-x:auto}"""


def write_html(summary: dict, fig_paths: dict, path) -> Path:
    """report.html (self-contained: every figure embedded as a base64 PNG)."""
    e = html.escape
    rows = "\n".join(f'<tr><td>{e(c.quantity)}</td><td class="num">{e(c.paper)}</td><td class="w">{e(c.where)}</td>'
                     f'<td class="num">{e(c.ours)}</td><td class="v {c.grade}">{e(c.verdict)}</td></tr>'
                     for c in comparisons(summary["quantities"]))
    figs = []
    for f in figure_texts(summary):
        if f.key not in fig_paths:
            continue
        b64 = base64.b64encode(Path(fig_paths[f.key]).read_bytes()).decode("ascii")
        wide = ' class="wide"' if f.key in ("fig4", "fig5", "figS1") else ""
        figs.append(f'<figure id="{f.key}"{wide}><img alt="{e(f.title)}" src="data:image/png;base64,{b64}">'
                    f"<figcaption><h3>{e(f.title)}</h3><p>{e(f.caption)}</p><p><b>Paper:</b> {e(f.paper)}.</p>"
                    f"<p><b>Ours:</b> {e(f.ours)}</p></figcaption></figure>")
    keys = "\n".join(f'<tr><td><code>{e(k)}</code></td><td class="num">{e(p)}</td><td class="num">{e(o)}</td>'
                      f'<td class="num">{e(z)}</td><td>{e(w)}</td></tr>' for k, p, o, z, w in _key_rows(summary))
    notes = "\n".join(f"<li>{e(n)}</li>" for n in summary["notes"])
    doc = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(TITLE)} ({e(summary['scale']['name'])})</title>
<style>{CSS}</style></head><body>
<h1>{e(TITLE)}</h1>
<p class="lede">{e(CITATION)}. {e(_setup(summary))}</p>
<h2>The paper's numbers beside ours</h2>
<table><tr><th>quantity</th><th>paper</th><th>where</th><th>ours</th><th>verdict</th></tr>
{rows}</table>
<p class="note">{e(Z_NOTE)}</p>
<h2>Figures</h2>
{''.join(figs)}
<h2>Discussion</h2><ul>{notes}</ul>
<h2>Every quantity</h2><table class="keys"><tr><th>key</th><th>paper</th><th>ours</th><th>z</th><th>what</th></tr>
{keys}</table>
<h2>Provenance</h2><pre>{e(json.dumps(summary['provenance'], indent=1))}</pre>
</body></html>"""
    Path(path).write_text(doc, encoding="utf-8")
    return Path(path)


def headline_lines(summary: dict) -> list[str]:
    """The first table as plain text lines (the CLI prints them)."""
    rows = comparisons(summary["quantities"])
    w = max((len(c.quantity) for c in rows), default=10)
    out = [f"{'quantity':{w}s}  {'paper':>22s}  {'ours':>22s}  verdict"]
    out += [f"{c.quantity:{w}s}  {c.paper:>22s}  {c.ours:>22s}  {c.verdict}" for c in rows]
    return out


__all__ = ["Comparison", "FigureText", "comparisons", "figure_texts", "write_markdown", "write_html", "headline_lines",
           "fmt"]
