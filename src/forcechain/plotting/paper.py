"""The paper's composite figures 1–7 (and two supplementary ones) from the typed results of ``reproduce``.

Each ``figN`` takes the result it draws — the frozen types of
:mod:`forcechain.reproduce.results`, read by attribute (this module imports
nothing from :mod:`forcechain.reproduce`, so any object with the same
attributes will do) — and returns a matplotlib Figure:

* :func:`fig1` (a Scale: ``fig1_p``, ``alpha``, ``seed``), :func:`fig2`
  (``ActiveFraction``), :func:`figS2` (``IsotropicStrain``), :func:`fig3`
  (``ForceDistribution`` and ``Tail``), :func:`fig4` (``Biaxial`` and the cell
  side), :func:`fig5` and :func:`fig6` (``Biaxial``), :func:`fig7`
  (``DirectionalForces``), :func:`figS1` (``StressCorrelation``,
  ``DisturbanceAttenuation`` or None, ``WallDepth``).

:func:`write_all` draws them from one ``Results`` and saves ``OUT/fig1.png`` …
``fig7.png``, ``figS1.png`` (the three RVE procedures), ``figS2.png`` (λ/α
against 1/p) and ``figS3.png`` (N*/N of the hexagons' bulk interiors). The
building blocks are those of :mod:`forcechain.plotting.core`;
matplotlib is imported when a function runs (Agg backend), never by the package.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import published

BC_STYLE = {"walls": dict(marker="x", label="rigid rough walls"),
            "periodic": dict(marker="s", mfc="none", label="periodic"),
            "pressure": dict(marker="s", label="uniform pressure")}
BC_COLOR = {"walls": "C3", "periodic": "C0", "pressure": "k"}


def _plt():
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    return plt


def fig1(scale):
    """A hexagonal sample with its gaps widened (plot_sample); ``scale``: ``fig1_p``, ``alpha``, ``seed``."""
    from ..lattice import hexagon
    from .core import plot_sample
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 4.6))
    s = hexagon(int(scale.fig1_p), alpha=scale.alpha, seed=scale.seed)
    plot_sample(s, ax=ax)
    ax.set_title(f"fig. 1 — hexagon p = {scale.fig1_p}, δ ∈ [0, α], gaps widened (diameter a(1 − 0.3δ/α))", fontsize=8)
    return fig


def _finite_size_panel(ax, fsr, ylabel, paper=None, size_col="size"):
    """One BC's points, the fit its limit uses (sizes it leaves out drawn faint), and the combined limit."""
    from .core import plot_finite_size
    t = fsr.table
    for bc, tb in t.groupby("bc"):
        lim = fsr.limits[bc]
        st = dict(BC_STYLE.get(bc, {"marker": "o", "label": bc}))
        st["label"] = f"{st['label']}: {lim.value:.4f} ± {lim.err:.4f} ({lim.method})"
        if lim.method in ("linear", "plateau"):
            fit = (lim.fit.intercept, lim.fit.slope) if lim.method == "linear" else (lim.value, 0.0)
        else:  # a higher order chosen by the data: the fitted polynomial itself
            fit = lim.fit
        used = tb[size_col].isin(list(lim.sizes)).to_numpy()
        plot_finite_size(tb["x"][used], tb["mean"][used], yerr=tb["std"].fillna(0.0)[used], fit=fit, ax=ax,
                         color=BC_COLOR.get(bc), **st)
        if not used.all():  # sizes the limit leaves out (below the periodic minimum, inside the layer cut)
            ax.errorbar(tb["x"][~used], tb["mean"][~used], yerr=tb["std"].fillna(0.0)[~used], fmt=st.get("marker", "o"),
                        mfc="none", color=BC_COLOR.get(bc), alpha=0.4, capsize=2, ls="none")
    c = fsr.combined
    ax.errorbar([0.0], [c.value], yerr=[c.err], fmt="D", color="C2", ms=6, capsize=3,
                label=f"combined n → ∞: {c.value:.4f} ± {c.err:.4f}")
    if paper is not None:
        ax.axhspan(paper[0] - paper[1], paper[0] + paper[1], color="0.8", alpha=0.6, label=f"paper {paper[0]} ± {paper[1]}")
    ax.set_xlim(left=-0.005)
    ax.set_xlabel("1/p  (periodic cells: p of the hexagon with as many discs)")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=7)


def fig2(active_fraction):
    """N*/N against 1/p for the three BCs, error bars one sample-to-sample std, fits and limit (an ActiveFraction)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    _finite_size_panel(ax, active_fraction.limits, "N*/N", published.ACTIVE_FRACTION.pair)
    ax.set_title("fig. 2 — proportion of active contacts (error bars: 1 sample-to-sample std)", fontsize=9)
    return fig


def figS2(isotropic_strain):
    """λ/α against 1/p (same procedure as fig. 2; an IsotropicStrain)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    _finite_size_panel(ax, isotropic_strain.limits, "λ/α = (ε11 + ε22)/2α", published.LAMBDA_OVER_ALPHA.pair)
    ax.set_title("isotropic strain λ/α against 1/p", fontsize=9)
    return fig


def figS3(active_fraction):
    """N*/N of the hexagons' bulk interiors (contacts deeper than the cut) against 1/p beside the periodic cells,
    with each BC's fit and the joint limit (an ActiveFraction's ``interior``); None when it was not measured."""
    b = active_fraction.interior
    if b is None:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    _finite_size_panel(ax, b.limits, "N*/N of the interior", published.ACTIVE_FRACTION.pair)
    cuts = ", ".join(f"{bc} {c:.3g}a" for bc, c in b.cut.items())
    ax.set_title(f"N*/N of the hexagons' bulk interiors\n(contacts deeper than {b.depths:g} boundary-layer depths: {cuts})",
                 fontsize=9)
    return fig


def fig3(forces, tail):
    """log10 p(f) in units of aP (boundary layer discarded), per BC, with the paper's and our tail fits.

    ``forces``: a ForceDistribution (``by_bc``, ``all``, ``pooled_bcs``, ``boundary_layer``); ``tail``: a Tail
    (its ``fit``, or None).
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for bc, d in forces.by_bc.items():
        st = BC_STYLE.get(bc, {})
        ax.errorbar(d.centers[d.counts > 0], d.log10[d.counts > 0], yerr=d.log10_err[d.counts > 0], fmt=st.get("marker", "o"),
                    mfc=st.get("mfc"), color=BC_COLOR.get(bc), ms=3.5, capsize=0, lw=0.6,
                    label=f"{st.get('label', bc)} ({int(d.counts.sum())} forces)")
    ff = np.linspace(published.TAIL_FMIN, forces.all.edges[-1], 300)
    ax.plot(ff, np.log10(published.paper_tail(ff)), ":", color="k", lw=1.5, label=f"paper (f ≥ {published.TAIL_FMIN:g}): "
            f"{published.TAIL_AMPLITUDE.value:g} f^{published.TAIL_EXPONENT.value:g} exp(−{published.TAIL_RATE.value:g} f)")
    fit = tail.fit
    if fit is not None:
        fz = ff[ff >= fit.fmin]
        band = fit.log10_err_at(fz)
        y = np.log10(fit(fz))
        ax.plot(fz, y, "-", color="C1", lw=1.2,
                label=f"ours (f ≥ {fit.fmin:g}, {'+'.join(forces.pooled_bcs)}): "
                      f"{fit.amplitude:.2f} f^{fit.exponent:.2f} exp(−{fit.rate:.2f} f)")
        ax.fill_between(fz, y - band, y + band, color="C1", alpha=0.3)
    ax.set_xlabel("f / aP")
    ax.set_ylabel("log10 p(f)")
    ax.set_title(f"fig. 3 — p(f) of active contacts, layer of {forces.boundary_layer:g}a at the boundary discarded", fontsize=9)
    ax.legend(fontsize=7)
    return fig


def fig4(biaxial, nx: int):
    """Force networks for the seven loads (one sample each, the biaxial cells of side ``nx``; a Biaxial's ``samples``)."""
    from .core import plot_force_network
    plt = _plt()
    bi = biaxial.samples
    sel = bi[(bi["size"] == nx) & (bi["sample"] == bi["sample"].min())].sort_values("r")
    n = len(sel)
    cols = 4
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.3 * rows))
    axes = np.atleast_1d(axes).ravel()
    for ax, (_, row) in zip(axes, sel.iterrows()):
        plot_force_network(row["path"], ax=ax)
        ax.set_title(f"r = σ11/σ22 = {row['r']:.3g}", fontsize=9)
    for ax in axes[n:]:
        ax.set_axis_off()
    fig.suptitle(f"fig. 4 — active contacts, width ∝ force (periodic {int(sel['nx'].iloc[0])}×{int(sel['ny'].iloc[0])})", fontsize=10)
    fig.tight_layout()
    return fig


def fig5(biaxial):
    """Strains (ε11, ε22)/α per load with L → ∞ error bars, tangents, envelope and asymptotes (a Biaxial)."""
    from ..analysis.biaxial import tangent_segment
    plt = _plt()
    t = biaxial.table
    fig, ax = plt.subplots(figsize=(9, 5))
    fig.subplots_adjust(right=0.6)
    e11, e22 = t["e11a"].to_numpy(), t["e22a"].to_numpy()
    span = max(np.ptp(e11), np.ptp(e22), 0.05)
    for _, row in t.iterrows():
        seg = tangent_segment(row["s11"], row["s22"], row["e11a"], row["e22a"], 0.25 * span)
        ax.plot(seg[:, 0], seg[:, 1], "-", color="0.6", lw=0.8)
    env = biaxial.envelope
    ax.plot(env[0], env[1], "-", color="C0", lw=1.2,
            label="envelope φ = 0 (spline of the support function)\nthrough r = "
                  + ", ".join(f"{r:.3g}" for r in biaxial.envelope_loads))
    tp = biaxial.tangent_polygon
    ax.plot(tp[0], tp[1], "--", color="C0", lw=0.6, label="tangent polygon")
    capped = ((t["row_capped1"] >= 0.5) | (t["row_capped23"] >= 0.5)).to_numpy() if "row_capped1" in t else np.zeros(len(t), bool)
    ax.errorbar(e11[~capped], e22[~capped], xerr=t["e11a_err"][~capped], yerr=t["e22a_err"][~capped], fmt="o", color="k",
                ms=4, capsize=2, label="periodic cells, L → ∞ (error bars)")
    if capped.any():
        ax.errorbar(e11[capped], e22[capped], xerr=t["e11a_err"][capped], yerr=t["e22a_err"][capped], fmt="o", mfc="none",
                    color="k", ms=5, capsize=2, label="periodic, λ on the weakest-row cap (artefact)")
    for _, row in t.iterrows():
        ax.annotate(f"{row['r']:.3g}", (row["e11a"], row["e22a"]), textcoords="offset points", xytext=(4, 4), fontsize=7)
    tp_ = biaxial.pressure
    if tp_ is not None and len(tp_):
        ax.errorbar(tp_["e11a"], tp_["e22a"], xerr=tp_["e11a_err"], yerr=tp_["e22a_err"], fmt="s", mfc="none", color="C3",
                    ms=4, capsize=2, label="square blocks, pressure BC (L → ∞)")
    allx = np.concatenate([e11] + ([tp_["e11a"].to_numpy()] if tp_ is not None and len(tp_) else []))
    lo = max(min(allx.min(), 0.0) - 0.05, -2.5)
    x = np.linspace(lo, 0.55, 50)
    ax.axvline(published.ASYMPTOTE_EPS11_OVER_ALPHA, color="k", lw=2.5, label="ε11 = α/2")
    ax.plot(x, published.ASYMPTOTE_EPS22_INTERCEPT + published.ASYMPTOTE_EPS22_SLOPE * x, "k-", lw=2.5, alpha=0.5,
            label="ε22 = 2α/3 − ε11/3")
    ax.set_xlim(lo, 0.56)
    ally = np.concatenate([e22] + ([tp_["e22a"].to_numpy()] if tp_ is not None and len(tp_) else []))
    ax.set_ylim(min(ally.min(), 0.0) - 0.05, min(max(0.72, ally.max() + 0.05), 2.0))
    ax.set_xlabel("ε11/α")
    ax.set_ylabel("ε22/α")
    ax.set_title("fig. 5 — strain states of the seven load directions", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return fig


def fig6(biaxial):
    """Active fraction per direction against 1/r (L → ∞; a Biaxial's table)."""
    plt = _plt()
    t = biaxial.table
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    x = 1.0 / t["r"].to_numpy()
    ax.errorbar(x, t["af1"], yerr=t["af1_err"], fmt="x", color="k", ms=6, capsize=2, ls=":", label="direction 1")
    ax.errorbar(x, t["af23"], yerr=t["af23_err"], fmt="s", mfc="none", color="k", ms=5, capsize=2, ls=":",
                label="directions 2 and 3")
    ax.set_xlabel("1/r = σ22/σ11")
    ax.set_ylabel("fraction of contacts active")
    ax.set_title("fig. 6 — active contacts per direction", fontsize=9)
    ax.legend(fontsize=8)
    return fig


def fig7(directional):
    """log10 p1(f), p2(f) at r = 1/2, unit a(σ11+σ22)/2: densities of the active forces of each direction
    (a DirectionalForces)."""
    plt = _plt()
    d = directional
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    for p, fmt, lab in ((d.p1, "x", "p1 (direction 1)"), (d.p2, "s", "p2 (directions 2, 3)")):
        ok = p.counts > 0
        ax.errorbar(p.centers[ok], p.log10[ok], yerr=p.log10_err[ok], fmt=fmt, mfc="none", color="k", ms=4, lw=0.6,
                    label=lab)
    ax.set_xlabel("f / [a(σ11 + σ22)/2]")
    ax.set_ylabel("log10 p_k(f)")
    ax.set_title(f"fig. 7 — r = 1/2, active forces of each direction ({d.cell}, {d.n_samples} samples)", fontsize=9)
    ax.legend(fontsize=8)
    return fig


def _window_panel(ax, c):
    """(a): the window-mean pressure fluctuation and the force correlation along lines (a StressCorrelation)."""
    w, v = c.window_sides, c.window_var
    rel = np.sqrt(v) / c.P
    err = None if c.window_sem is None else 0.5 * c.window_sem / np.sqrt(v) / c.P
    ax.errorbar(w, rel, yerr=err, fmt="o", ms=3, color="k", label="std of window-mean pressure / P")
    if c.window_length is not None:
        ww = np.linspace(w.min(), w.max(), 100)
        ax.plot(ww, 0.1 * c.window_length / ww, "C1-", label=f"∝ 1/w; 10 % at w = {c.window_length:.1f} a")
    ax.axhline(0.1, color="0.6", ls=":")
    cf = c.chain_fit
    ok = np.isfinite(c.chain_C)
    ax.plot(c.chain_s[ok], c.chain_C[ok], "s", ms=3, mfc="none", color="C0", label="force correlation along lines C(s)")
    if cf is not None:
        ss = np.linspace(1, c.chain_s[ok].max(), 100)
        ax.plot(ss, cf(ss), "C0-", lw=0.8, label=f"e^(−s/ξ), ξ = {cf.length:.2f} ± {cf.length_err:.2f} a")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("window side w / a   (or separation s / a)")
    ax.set_title(f"(a) stress homogeneity (local-pressure integral length {c.integral_length:.2f} a)", fontsize=9)
    ax.legend(fontsize=7)


def _disturbance_panel(ax, dist):
    """(b): mean |Δf| and the contacts switched around a disturbed disc (a DisturbanceAttenuation or None)."""
    if dist is not None:
        p = dist.profile
        ok = p.valid(1) & (p.mean > 0)
        ax.errorbar(p.r[ok], p.mean[ok], yerr=p.sem[ok], fmt="o", ms=3, color="k", label="mean |Δf| / aP")
        ch = dist.changed
        okc = ch.count > 0
        ax.plot(ch.r[okc], ch.mean[okc], "s", ms=3, mfc="none", color="C0", label="fraction of contacts switched")
        if dist.fit is not None:
            rr = np.linspace(1.0, p.r[ok].max(), 100)
            ax.plot(rr, dist.fit(rr), "C1-", label=f"c + A e^(−r/l), l = {dist.fit.length:.2f} ± {dist.fit.length_err:.2f}, "
                                                 f"c = {dist.fit.offset:.3f}")
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    ax.set_xlabel("distance to the disturbed disc / a")
    ax.set_title("(b) attenuation of a one-disc disturbance", fontsize=9)


def _wall_panel(ax, wall):
    """(c): N*/N against the distance from the boundary per BC, with its fit (a WallDepth)."""
    for bc, w in wall.profiles.items():
        p = w.active
        ok = p.count > 0
        st = BC_STYLE.get(bc, {})
        ax.errorbar(p.r[ok], p.mean[ok], yerr=np.nan_to_num(p.sem[ok]), fmt=st.get("marker", "o"), mfc=st.get("mfc"),
                    ms=3.5, color=BC_COLOR.get(bc), label=f"{bc}, p = {w.p}")
        if w.fit_active is not None:
            dd = np.linspace(0, p.r[ok].max(), 200)
            ax.plot(dd, w.fit_active(dd), "-", color=BC_COLOR.get(bc), lw=0.8,
                    label=f"l = {w.fit_active.length:.2f} ± {w.fit_active.length_err:.2f}, y∞ = {w.fit_active.offset:.3f}")
    ax.axhline(published.ACTIVE_FRACTION.value, color="0.6", ls=":",
               label=f"{published.ACTIVE_FRACTION.value:g} (paper bulk)")
    ax.set_xlabel("distance of the contact from the boundary / a")
    ax.set_ylabel("N*/N")
    ax.set_title("(c) depth of the wall effect", fontsize=9)
    ax.legend(fontsize=7)


def figS1(stress_correlation, disturbance, wall_depth):
    """The three RVE procedures: window fluctuation and C(s), the |Δf| profile, the wall profiles, with their fits."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    _window_panel(axes[0], stress_correlation)
    _disturbance_panel(axes[1], disturbance)
    _wall_panel(axes[2], wall_depth)
    fig.tight_layout()
    return fig


#: name → the figure drawn from one Results (``res``).
FIGURES = {
    "fig1": lambda res: fig1(res.scale),
    "fig2": lambda res: fig2(res.active_fraction),
    "fig3": lambda res: fig3(res.forces, res.tail),
    "fig4": lambda res: fig4(res.biaxial, res.scale.fig4_nx),
    "fig5": lambda res: fig5(res.biaxial),
    "fig6": lambda res: fig6(res.biaxial),
    "fig7": lambda res: fig7(res.fig7),
    "figS1": lambda res: figS1(res.stress_correlation, res.disturbance, res.wall_depth),
    "figS2": lambda res: figS2(res.isotropic_strain),
    "figS3": lambda res: figS3(res.active_fraction),
}


def write_all(res, out, *, dpi: int = 110) -> dict:
    """Draw every figure of a ``Results`` and save it as ``OUT/<name>.png``; returns name → Path."""
    plt = _plt()
    out = Path(out)
    paths = {}
    for name, draw in FIGURES.items():
        fig = draw(res)
        if fig is None:  # nothing to draw at this scale
            continue
        p = out / f"{name}.png"
        fig.savefig(p, dpi=dpi)
        plt.close(fig)
        paths[name] = p
    return paths
