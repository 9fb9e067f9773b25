"""The short report of a response study: its numbers against the published anchors, point by point."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["ANCHORS", "write_report", "report_text"]

#: What the published studies find, the points the report compares with.
ANCHORS = {
    "Ostojic & Panja (EPL 71, 70, 2005)": "hexagonal packings of rigid frictionless grains: two sharp peaks along "
    "the two downward lattice directions, weakening with depth, while a broad central maximum grows",
    "Head, Tkachenko & Witten (EPJE 6, 99, 2001)": "minimal (isostatic) frictionless packings: the ensemble "
    "response concentrated along rays",
    "Moukarzel et al. (Granular Matter 6, 61, 2004)": "point-force response measured in isostatic networks",
}


def _fmt(v, p=3):
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{p}g}"


def report_text(summary: dict) -> str:
    spec, rows, fits = summary["spec"], summary["depth_rows"], summary["fits"]
    geom = f"hexagon p={spec['hexagon']}" if spec["hexagon"] else f"rectangle {spec['size']}"
    n = summary["samples"]
    deep = [r for r in rows if r["depth"] >= 4]
    npk = [r["n_peaks"] for r in deep]
    two = sum(k == 2 for k in npk)
    many = sum(k > 2 for k in npk)
    one = sum(k == 1 for k in npk)
    none = sum(k == 0 for k in npk)
    angle = summary["peak_angle_deg"]["median"]
    sd_b = fits["std_vs_depth"]["exponent"]
    pk_b = fits["outer_peak_offset_vs_depth"]["exponent"]
    hw_b = fits["outer_half_width_vs_depth"]["exponent"]
    h_b = fits["max_height_vs_depth"]["exponent"]
    c_b = fits["center_vs_depth"]["exponent"]
    pick = [r for r in rows if r["depth"] in {p["depth"] for p in summary["profiles"]} and r["depth"] >= 4]
    rays = ", ".join(f"{r['ray_weight']:.2f} (z={r['depth']})" for r in pick)
    ray_f = ", ".join(f"{r['ray_signed']:+.2f}/{r['axis_signed']:+.2f}" for r in pick)
    lines = [
        "# Response to a point force: report", "",
        f"{geom}, bc `{spec['bc']}`, α = {spec['alpha']:g}, stress {tuple(spec['stress'])}, force "
        f"{tuple(spec['force'])} on disc `{spec['disc']}`, {n} samples (seeds {spec['seed']} … {spec['seed'] + n - 1}).",
        f"Responses: {summary['modes']['linear']} linear (the active network carries the force), "
        f"{summary['modes']['finite']} finite (LP re-solved at scale {spec['scale']:g}, per unit force; median "
        f"{summary['rearranged_median']:g}, max {summary['rearranged_max']} contacts rearranged). Worst certificate "
        f"{_fmt(summary['residual_max'], 2)}. Active contacts {summary['n_active_mean']:.0f} of {summary['n_dof']} "
        "degrees of freedom (mean).",
        f"Floor: the extra vertical load on the floor sums to {summary['floor']['total_mean']:.4f} per unit force "
        f"(median {summary['floor']['total_median']:.4f}, range {summary['floor']['total_min']:.4f} … "
        f"{summary['floor']['total_max']:.4f}).", "",
        "## Point by point", "",
        "| point | anchor (rigid frictionless, hexagonal / isostatic) | this ensemble |", "|---|---|---|",
        f"| number of peaks | two sharp peaks (Ostojic & Panja), rays (Head et al.) | at depth ≥ 4: {two} of "
        f"{len(deep)} depths with two peaks, {one} with one, {many} with more, {none} with none (peaks of the mean ≥ 20% of its "
        f"maximum and ≥ 3 standard errors) |",
        f"| their direction | the two downward lattice directions (60° below the horizontal) | outer peaks at a "
        f"median {_fmt(angle)}° below the horizontal; offset ∝ depth^{_fmt(pk_b)}; share of the absolute Δσ_yy within ±1 a "
        f"of the rays: {rays}; vertical force carried there / within ±1 a of the axis: {ray_f} |",
        f"| width scaling | peaks sharp; elastic: one peak of width ∝ depth | std of the profile ∝ depth^"
        f"{_fmt(sd_b)}; outer peak's half width ∝ depth^{_fmt(hw_b)} |",
        f"| amplitude decay | the peaks weaken with depth, a central maximum grows | highest peak ∝ depth^"
        f"{_fmt(h_b)}; the profile at zero offset ∝ depth^{_fmt(c_b)} |", "",
        "## Profiles", "",
        "| depth | total | std (a) | peaks at (a) | heights (1/a) | half widths (a) |", "|---|---|---|---|---|---|",
    ]
    shown = {p["depth"] for p in summary["profiles"]}
    for r in rows:
        if r["depth"] in shown:
            lines.append(f"| {r['depth']} | {r['total']:.3f} | {_fmt(r['std'])} | "
                         f"{', '.join(f'{v:+.2f}' for v in r['peak_offsets'])} | "
                         f"{', '.join(f'{v:.3g}' for v in r['peak_heights'])} | "
                         f"{', '.join(f'{v:.2f}' for v in r['peak_half_widths'])} |")
    lines += ["", "Anchors:", ""] + [f"* {k}: {v}." for k, v in ANCHORS.items()]
    lines += ["", "Figures: field.png (mean Δσ_yy), profiles.png, peaks.png (positions, widths, amplitude), "
              "floor.png.", ""]
    return "\n".join(lines)


def write_report(summary: dict, path) -> Path:
    path = Path(path)
    path.write_text(report_text(summary), encoding="utf-8")
    return path
