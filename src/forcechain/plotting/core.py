"""Force-chain pictures and statistics plots (matplotlib, imported lazily).

Every function takes ``ax=None`` (a new figure through pyplot is made then)
and returns the :class:`matplotlib.axes.Axes` it drew on, so calls compose:
``ax = plot_sample(s); plot_force_network(sol, ax=ax)``. Nothing else in the
package imports this module, and matplotlib is imported only inside the
functions, so ``import forcechain`` never needs it (``pip install
forcechain[plot]``).

Inputs are the package's own objects or plain data:

* a :class:`~forcechain.lattice.Sample`;
* a :class:`~forcechain.solution.Solution`;
* the dict returned by :func:`forcechain.io.read_h5`, or the path of a
  solution file (no re-solve, no re-certification: the quickest way to look
  at a file).

All of them are read through :func:`forcechain.io.solution_arrays`.

Lengths are in the units of the lattice spacing ``a`` of the sample (the
plots are drawn in data coordinates, so ``a`` is the distance between two
neighbouring centres); forces are in the units of the solution's stress × a.
No Python loop runs over discs or contacts: discs are one
:class:`~matplotlib.collections.EllipseCollection`, contacts one
:class:`~matplotlib.collections.LineCollection`.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..mechanics import DIRECTIONS

#: ``gid`` of the artists drawn here, so that tests and users can find them in ``ax.collections``.
GID_DISCS = "forcechain-discs"
GID_NETWORK = "forcechain-force-network"

#: Default widening: the largest reduction δ = α is drawn as a diameter reduction of this fraction of a.
DEFAULT_WIDEN_REDUCTION = 0.3

PERIODIC_WRAP_MODES = ("skip", "split")

#: Default width of the largest force line, as a fraction of the spacing a drawn on the axes.
NETWORK_MAX_WIDTH = 0.35


# --------------------------------------------------------------------------- plain-data view

def _view(obj):
    """The :class:`~forcechain.io.SolutionArrays` of a Sample, a Solution, a read_h5 dict or a file path."""
    from ..io import solution_arrays
    return solution_arrays(obj, action="plot")


def _new_axes(ax):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt
    return plt.subplots()[1]


def _frame(ax, v, frame: bool, pad: float):
    """Equal aspect and limits around the sample (the cell for periodic samples)."""
    a = v.spacing
    if v.box is not None:  # the cell, centred on the disc centres
        lo = 0.5 * (v.x.min(axis=0) + v.x.max(axis=0) - v.box)
        hi = lo + v.box
    else:
        lo = v.x.min(axis=0) - 0.5 * a
        hi = v.x.max(axis=0) + 0.5 * a
    ax.set_xlim(lo[0] - pad * a, hi[0] + pad * a)
    ax.set_ylim(lo[1] - pad * a, hi[1] + pad * a)
    ax.set_aspect("equal")
    if not frame:
        ax.set_axis_off()


# --------------------------------------------------------------------------- sample (fig. 1)

def plot_sample(sample, ax=None, widen=None, *, facecolor="0.82", edgecolor="k", linewidth=0.4,
                frame=False, pad=0.3):
    """Draw the discs with their gaps widened, as in the paper's fig. 1.

    Disc i is drawn with diameter ``a(1 − w·δ_i)`` where ``w`` is the widening
    factor (``widen``). The real gaps, ``a(δ_i + δ_j)/2 ≤ aα``, are invisible at
    α = 0.01; the default ``w = 0.3/α`` (α the sample's draw bound, else
    max δ) draws the smallest disc at 0.7a, so the disorder shows. ``widen=1``
    draws the true diameters.

    Parameters
    ----------
    sample : Sample, Solution or read_h5 dict.
    ax : Axes or None.
    widen : float ≥ 0 or None (default ``0.3/α``).
    facecolor, edgecolor, linewidth : disc style (any matplotlib colour; ``facecolor``
        may also be an (n,) array, mapped with the default colormap).
    frame : keep the axes frame and ticks (default off, like the paper).
    pad : margin around the sample, in units of a.

    Returns
    -------
    The Axes; the discs are ``ax.collections`` entry with ``gid == GID_DISCS``.
    """
    from matplotlib.collections import EllipseCollection

    v = _view(sample)
    ax = _new_axes(ax)
    if widen is None:
        bound = v.alpha if v.alpha else float(np.max(v.delta, initial=0.0))
        widen = DEFAULT_WIDEN_REDUCTION / bound if bound > 0 else 0.0
    widen = float(widen)
    if not (np.isfinite(widen) and widen >= 0):
        raise InputError(f"widen = {widen!r} must be a finite number ≥ 0 (1 draws the true diameters)")
    diam = v.spacing * (1.0 - widen * v.delta)
    if np.any(diam <= 0):
        raise InputError(f"widen = {widen:g} makes some diameters a(1 − w·δ) ≤ 0 (max δ = {v.delta.max():g}): "
                         f"use widen < {1 / v.delta.max():g}")
    kw = {}
    fc = np.asarray(facecolor) if not isinstance(facecolor, str) else None
    if fc is not None and fc.ndim == 1 and fc.shape[0] == v.x.shape[0] and fc.dtype.kind in "fiu":
        kw["array"] = fc
    else:
        kw["facecolors"] = facecolor
    coll = EllipseCollection(diam, diam, np.zeros_like(diam), units="xy", offsets=v.x,
                             offset_transform=ax.transData, edgecolors=edgecolor,
                             linewidths=linewidth, **kw)
    coll.set_gid(GID_DISCS)
    ax.add_collection(coll)
    _frame(ax, v, frame, pad)
    return ax


# --------------------------------------------------------------------------- network (fig. 4)

def network_segments(solution, periodic_wrap="skip", active_only=True):
    """Segments of the force network: ``(segments (M, 2, 2), forces (M,), contact index (M,))``.

    Contacts join disc centres. In a periodic cell a *wrapping* contact (its
    two discs on opposite sides of the cell, |x_j − x_i| > 1.5a) is either
    skipped (``"skip"``, the default: the picture shows the cell as a plain
    patch) or drawn as two half segments ``x_i → x_i + (a/2)n_l`` and
    ``x_j − (a/2)n_l → x_j`` that end on the cell boundary (``"split"``: every
    active contact is visible, twice as half lines). ``contact index`` maps
    each segment back to its row in the problem, so a split contact appears twice.
    """
    v = _view(solution)
    if v.force is None:
        raise InputError("plot_force_network needs a Solution or a read_h5 dict with contacts, not a bare Sample")
    if periodic_wrap not in PERIODIC_WRAP_MODES:
        raise InputError(f"periodic_wrap = {periodic_wrap!r} is unknown: use 'skip' or 'split'")
    idx = np.nonzero(v.active)[0] if active_only else np.arange(v.force.shape[0])
    xi, xj = v.x[v.i[idx]], v.x[v.j[idx]]
    wrap = np.hypot(*(xj - xi).T) > 1.5 * v.spacing
    plain = idx[~wrap]
    seg = np.stack([xi[~wrap], xj[~wrap]], axis=1)
    if periodic_wrap == "split" and wrap.any():
        w = idx[wrap]
        half = 0.5 * v.spacing * DIRECTIONS[np.asarray(v.direction[w], dtype=np.int64) - 1]
        a, b = xi[wrap], xj[wrap]
        seg = np.concatenate([seg, np.stack([a, a + half], axis=1), np.stack([b - half, b], axis=1)])
        plain = np.concatenate([plain, w, w])
    return seg, np.asarray(v.force[plain], dtype=np.float64), plain


def plot_force_network(solution, ax=None, width_scale=None, color="k", periodic_wrap="skip", *,
                       max_width=None, discs=False, frame=False, pad=0.3):
    """Draw the active contacts as lines joining disc centres, width ∝ force (the paper's fig. 4).

    Parameters
    ----------
    solution : Solution or read_h5 dict.
    ax : Axes or None.
    width_scale : line width in points per unit force. Default: the largest
        force is drawn ``max_width`` points wide.
    color : any matplotlib colour, or an (M,) array mapped by the default colormap.
    periodic_wrap : ``"skip"`` (default) or ``"split"`` — contacts that wrap
        around a periodic cell are left out, or drawn as two half segments
        ending on the cell boundary (see :func:`network_segments`).
    max_width : width of the largest force when ``width_scale`` is None, in
        points; default ``NETWORK_MAX_WIDTH`` = 0.35 of the distance a between centres as it appears in
        this axes at its current size (so dense and sparse pictures look alike).
    discs : also draw the discs underneath (true diameters, faint).
    frame, pad : as in :func:`plot_sample`.

    Returns
    -------
    The Axes. The lines are the ``LineCollection`` with ``gid == GID_NETWORK``:
    one segment per active contact (two per split wrapping contact), linewidth
    ``width_scale · f_l``.
    """
    from matplotlib.collections import LineCollection

    v = _view(solution)
    seg, f, _ = network_segments(solution, periodic_wrap)
    ax = _new_axes(ax)
    if discs:
        plot_sample(solution, ax=ax, widen=1.0, facecolor="none", edgecolor="0.75", linewidth=0.3,
                    frame=frame, pad=pad)
    _frame(ax, v, frame, pad)
    if width_scale is None:
        if max_width is None:
            fig = ax.figure
            width_pts = ax.get_position().width * fig.get_figwidth() * 72.0
            height_pts = ax.get_position().height * fig.get_figheight() * 72.0
            xl, yl = ax.get_xlim(), ax.get_ylim()
            pts_per_length = min(width_pts / abs(xl[1] - xl[0]), height_pts / abs(yl[1] - yl[0]))
            max_width = NETWORK_MAX_WIDTH * pts_per_length * v.spacing
        fmax = float(f.max(initial=0.0))
        width_scale = max_width / fmax if fmax > 0 else 1.0
    width_scale = float(width_scale)
    if not (np.isfinite(width_scale) and width_scale > 0):
        raise InputError(f"width_scale = {width_scale!r} must be a positive number (points per unit force)")
    kw = {}
    col = np.asarray(color) if not isinstance(color, str) else None
    if col is not None and col.ndim == 1 and col.shape[0] == seg.shape[0] and col.dtype.kind in "fiu":
        kw["array"] = col
    else:
        kw["colors"] = color
    lc = LineCollection(seg, linewidths=width_scale * f, capstyle="round", **kw)
    lc.set_gid(GID_NETWORK)
    ax.add_collection(lc)
    return ax


# --------------------------------------------------------------------------- p(f) (figs. 3, 7)

def plot_force_pdf(forces, ax=None, unit=1.0, bins=60, log10=True, fit=None, label=None, *,
                   marker="o", range=None, fit_style=":", **style):
    """Probability density of f/unit, on the paper's log10 scale (figs. 3 and 7).

    Parameters
    ----------
    forces : (M,) array of forces — pass the forces you want counted (e.g.
        ``sol.force[sol.active]``); a Solution is accepted and means its active forces.
    unit : force unit, e.g. ``a·P`` with P the pressure (fig. 3) or
        ``a(σ11 + σ22)/2`` (fig. 7).
    bins, range : as in :func:`numpy.histogram` (on f/unit).
    log10 : plot ``log10 p`` against f/unit, as the paper does (empty bins are left
        out); False plots p on a linear axis.
    fit : optional callable ``p(f)`` of f/unit (e.g. ``lambda f: 0.92*f**1.5*np.exp(-1.28*f)``),
        drawn as a dotted line on the same scale.
    label : legend label of the data.
    marker, style : passed to ``ax.plot``.

    Returns
    -------
    The Axes; the density points are its first new line, the fit (if any) the next.
    """
    from ..solution import Solution

    if isinstance(forces, Solution):
        forces = forces.force[forces.active]
    f = np.asarray(forces, dtype=np.float64).ravel()
    unit = float(unit)
    if not (np.isfinite(unit) and unit > 0):
        raise InputError(f"unit = {unit!r} must be a positive force")
    if f.size == 0:
        raise InputError("forces is empty: nothing to histogram")
    f = f / unit
    p, edges = np.histogram(f, bins=bins, range=range, density=True)
    mid = 0.5 * (edges[1:] + edges[:-1])
    ax = _new_axes(ax)
    keep = p > 0 if log10 else np.ones_like(p, dtype=bool)
    y = np.log10(p[keep]) if log10 else p[keep]
    style.setdefault("linestyle", "none")
    ax.plot(mid[keep], y, marker=marker, label=label, **style)
    if fit is not None:
        ff = np.linspace(max(edges[0], 1e-12), edges[-1], 400)
        pf = np.asarray(fit(ff), dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            yf = np.log10(pf) if log10 else pf
        ax.plot(ff, yf, fit_style, color="k", label=None if label is None else f"{label} (fit)")
    ax.set_xlabel("$f$" if unit == 1.0 else "$f$ / unit")
    ax.set_ylabel(r"$\log_{10}\, p(f)$" if log10 else "$p(f)$")
    return ax


# --------------------------------------------------------------------------- finite size (fig. 2)

def linear_fit(x, y, yerr=None):
    """Weighted least squares ``y = intercept + slope·x`` (weights 1/yerr² when all yerr > 0).

    Returns ``(intercept, slope, intercept_err, slope_err)``; the errors are
    the standard errors from the covariance (scaled by the residuals when no
    yerr is given).
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.size < 2:
        raise InputError(f"a linear fit needs x and y of the same shape with ≥ 2 points (got {x.shape}, {y.shape})")
    A = np.column_stack([np.ones_like(x), x])
    if yerr is not None and np.all(np.asarray(yerr) > 0):
        w = 1.0 / np.asarray(yerr, dtype=np.float64)
        coef, *_ = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)
        cov = np.linalg.inv((A * w[:, None]).T @ (A * w[:, None]))
    else:
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        dof = max(x.size - 2, 1)
        s2 = float(np.sum((y - A @ coef) ** 2)) / dof
        cov = s2 * np.linalg.inv(A.T @ A)
    return float(coef[0]), float(coef[1]), float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))


def plot_finite_size(x, y, yerr=None, fit=None, ax=None, label=None, marker="o", *, xlabel=None,
                     ylabel=None, **style):
    """Points with error bars and an optional fit, e.g. N*/N against 1/p (the paper's fig. 2).

    Parameters
    ----------
    x, y : (K,) arrays; yerr : (K,) or None (e.g. one sample-to-sample standard deviation).
    fit : None; ``"linear"`` (weighted by 1/yerr², drawn from x = 0 so the
        intercept is the extrapolation to infinite size); a pair
        ``(intercept, slope)``; or a callable ``y(x)``. The fit line is drawn dashed
        in the colour of the points, labelled with the intercept for a linear fit.
    label : legend label; marker, style : passed to ``ax.errorbar``.

    Returns
    -------
    The Axes.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ax = _new_axes(ax)
    style.setdefault("capsize", 2)
    style.setdefault("linestyle", "none")
    cont = ax.errorbar(x, y, yerr=yerr, marker=marker, label=label, **style)
    color = cont.lines[0].get_color()
    if fit is not None:
        xf = np.linspace(0.0, float(x.max()) * 1.05, 200)
        flabel = None
        if isinstance(fit, str):
            if fit != "linear":
                raise InputError(f"fit = {fit!r} is unknown: use 'linear', (intercept, slope) or a callable")
            c0, c1, e0, _ = linear_fit(x, y, yerr)
            yf = c0 + c1 * xf
            flabel = f"{c0:.4g} ± {e0:.2g} + {c1:.3g}·x"
        elif callable(fit):
            yf = np.asarray(fit(xf), dtype=np.float64)
        else:
            c0, c1 = (float(v) for v in fit)
            yf = c0 + c1 * xf
        ax.plot(xf, yf, "--", color=color, label=flabel)
    if xlabel:
        ax.set_xlabel(xlabel)
    if ylabel:
        ax.set_ylabel(ylabel)
    return ax


# --------------------------------------------------------------------------- files (forcechain plot)

PLOT_KINDS = ("network", "sample", "pdf")


def plot_file(path, output, kind="network", *, dpi=150, figsize=None) -> Path:
    """Draw a solution file to an image (``forcechain plot FILE.h5 -o out.png --kind ...``).

    ``kind``: ``"network"`` (force network over faint discs; contacts wrapping
    around a periodic cell are drawn as two half segments), ``"sample"`` (the
    discs with widened gaps) or ``"pdf"`` (log10 p(f) of the active forces in
    units of ``a·P``, P = (σ11 + σ22)/2 the imposed mean pressure, the paper's
    unit). The file is read with :func:`forcechain.io.read_h5`, not re-solved.
    Any format matplotlib can save (by the suffix of ``output``). Returns the output path.
    """
    from matplotlib.figure import Figure

    from ..io import read_h5

    if kind not in PLOT_KINDS:
        raise InputError(f"kind = {kind!r} is unknown: use one of {', '.join(PLOT_KINDS)}")
    data = read_h5(path)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    v = _view(data)
    if figsize is None:
        if kind == "pdf":
            figsize = (5.0, 4.0)
        else:
            span = (v.box if v.box is not None else np.ptp(v.x, axis=0) + v.spacing) + 0.6 * v.spacing
            figsize = (7.0, max(2.0, 7.0 * span[1] / span[0]))
    fig = Figure(figsize=figsize)
    a = data["attrs"]
    title = f"{a.get('sample_kind', '')} {'x'.join(str(int(d)) for d in np.atleast_1d(a.get('dims', [])))}, bc {a.get('bc', '')}"
    if kind == "pdf":
        ax = fig.add_subplot()
        stress = v.stress if v.stress is not None else np.array([1.0, 1.0, 0.0])
        unit = v.spacing * 0.5 * (stress[0] + stress[1])
        plot_force_pdf(v.force[v.active], ax=ax, unit=unit, bins=40)
        ax.set_xlabel("$f / aP$,  $P = (\\sigma_{11}+\\sigma_{22})/2$")
        ax.set_title(title + f": {int(v.active.sum())} active contacts", fontsize=9)
        fig.tight_layout()
    else:
        ax = fig.add_axes((0.02, 0.02, 0.96, 0.92))
        if kind == "network":
            plot_force_network(data, ax=ax, discs=True, periodic_wrap="split")
            ax.set_title(title + f": {int(v.active.sum())} of {v.force.shape[0]} contacts active", fontsize=9)
        else:
            plot_sample(data, ax=ax)
            ax.set_title(title + ", gaps widened", fontsize=9)
    fig.savefig(output, dpi=dpi)
    return output
