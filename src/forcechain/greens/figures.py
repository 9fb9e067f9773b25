"""Figures of a response study: the mean field, the profiles at depths, peaks and widths against depth."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["draw_figures"]


def _figure(w=6.4, h=4.8):
    from matplotlib.figure import Figure
    return Figure(figsize=(w, h), dpi=110, layout="constrained")


def draw_figures(summary: dict, acc: dict, out) -> list[str]:
    """Write ``field.png``, ``profiles.png``, ``peaks.png`` and ``floor.png`` into ``out``; their names."""
    out = Path(out)
    spec = summary["spec"]
    title = (f"{'hexagon p=' + str(spec['hexagon']) if spec['hexagon'] else 'rectangle'}, bc {spec['bc']}, "
             f"α={spec['alpha']:g}, {summary['samples']} samples")
    xs, zs, mean = acc["offsets"], acc["depths"], acc["mean"]
    names = []

    fig = _figure(7.0, 5.6)
    ax = fig.add_subplot()
    field = mean[:, :, 1]
    vmax = float(np.quantile(np.abs(field[np.abs(field) > 0]), 0.99)) if np.any(field) else 1.0
    im = ax.imshow(field, extent=(xs[0] - 0.25, xs[-1] + 0.25, zs[-1] + 0.5, zs[0] - 0.5), aspect=np.sqrt(3) / 2,
                   cmap="RdBu_r", vmin=-vmax, vmax=vmax, interpolation="nearest")
    z = np.array([0, zs[-1]])
    for sgn in (-1, 1):
        ax.plot(sgn * z / 2, z, "k--", lw=0.7, alpha=0.6)
    ax.set_xlabel("offset from the point (a)")
    ax.set_ylabel("depth below the point (rows of √3a/2)")
    ax.set_title(f"mean Δσ_yy per unit force\n{title}", fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8, label="Δσ_yy (1/a)")
    fig.savefig(out / "field.png")
    names.append("field.png")

    fig = _figure()
    ax = fig.add_subplot()
    for prof in summary["profiles"]:
        y, e = np.array(prof["sigma_yy"]), np.array(prof["sem"])
        line, = ax.plot(xs, y, lw=1.0, label=f"depth {prof['depth']}")
        ax.fill_between(xs, y - e, y + e, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("offset from the point (a)")
    ax.set_ylabel("mean Δσ_yy per unit force (1/a)")
    ax.set_title(f"profiles below the point (dashes: ±depth/2, the 60° rays)\n{title}", fontsize=9)
    for prof in summary["profiles"]:
        for sgn in (-1, 1):
            ax.axvline(sgn * prof["depth"] / 2, color="0.7", lw=0.5, ls="--")
    ax.legend(fontsize=8)
    fig.savefig(out / "profiles.png")
    names.append("profiles.png")

    fig = _figure(9.6, 4.0)
    a1, a2 = fig.subplots(1, 2)
    rows = summary["depth_rows"]
    for r in rows:
        if r["n_peaks"]:
            a1.plot(r["peak_offsets"], [r["depth"]] * r["n_peaks"], "o", ms=3, color="C0")
    zz = np.array([r["depth"] for r in rows])
    a1.plot(zz / 2, zz, "k--", lw=0.7, label="60° rays")
    a1.plot(-zz / 2, zz, "k--", lw=0.7)
    a1.invert_yaxis()
    a1.set_xlabel("peak offset (a)")
    a1.set_ylabel("depth (rows)")
    a1.legend(fontsize=8)
    a1.set_title("peaks of the mean (≥ 20% of its maximum, ≥ 3 standard errors)", fontsize=9)
    sd = np.array([r["std"] for r in rows])
    a2.loglog(zz, sd, "o-", ms=3, label="std of the profile")
    hw = [(r["depth"], max(zip(r["peak_offsets"], r["peak_half_widths"]), key=lambda t: abs(t[0]))[1])
          for r in rows if r["n_peaks"]]
    if hw:
        a2.loglog(*np.array(hw).T, "s", ms=3, label="outer peak's half width")
    hts = [(r["depth"], max(r["peak_heights"])) for r in rows if r["n_peaks"]]
    if hts:
        a2.loglog(*np.array(hts).T, "^", ms=3, label="highest peak (1/a)")
    a2.loglog(zz, zz / 2, "k:", lw=0.7, label="∝ depth")
    a2.loglog(zz, np.sqrt(zz), "k-.", lw=0.7, label="∝ √depth")
    a2.set_xlabel("depth (rows)")
    a2.legend(fontsize=7)
    a2.set_title("widths and amplitude against depth", fontsize=9)
    fig.suptitle(title, fontsize=9)
    fig.savefig(out / "peaks.png")
    names.append("peaks.png")

    fig = _figure()
    ax = fig.add_subplot()
    fl = summary["floor"]
    ax.errorbar(fl["offset"], fl["mean"], yerr=fl["sem"], fmt="o-", ms=2, lw=0.8, capsize=0)
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_xlabel("floor disc offset from the point (a)")
    ax.set_ylabel("mean extra vertical load per unit force")
    ax.set_title(f"the floor's response (total {fl['total_mean']:.3f})\n{title}", fontsize=9)
    fig.savefig(out / "floor.png")
    names.append("floor.png")
    return names
