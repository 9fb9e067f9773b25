"""``forcechain response``: the ensemble response of a pile to a point force on its top (docs/theory.md,
"Response to a point force"; the study in docs/response.md).

Per sample: build the lattice (seed ``seed + i``), assemble it under the pile's boundary condition, solve and
certify, then the response to ``force`` on ``disc``: linear on the active network where it carries the force,
else finite (the LP re-solved with ``scale·force`` added, divided by ``scale``: the response per unit force of
the LP, whose active set rearranges). Each sample's solution and response go to ``sample_NNN.h5``; the
ensemble means (the floor's vertical load per floor disc, the coarse-grained Δσ(x) below the point, profiles at
several depths, their peaks and widths) go to ``summary.json``, ``field.h5`` (the whole mean field), the
figures and ``report.md``.
"""
from __future__ import annotations

import json
import sys
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import h5py
import numpy as np

from ..boundary import PileBoundary, RigidWalls
from ..errors import CertificateError, CornerStrutWarning, InputError
from ..io import to_json, write_solution
from ..lattice import hexagon, rectangle
from ..problem import assemble
from ..provenance import provenance
from ..solvers import solve
from .linear import LinearResponse, _check_forces, _check_scale
from .finite import finite_response
from .pile import floor_mask, resolve_disc
from .profiles import BIN, floor_profile, moments, peaks, power_fit, ray_offset, stress_grid

__all__ = ["ResponseSpec", "pile_boundary", "respond_sample", "run_response", "aggregate"]

#: The --bc names of ``forcechain response`` and the boundary condition each one means for a pile.
PILE_BCS = {"walls": "the paper's rigid walls (the bottom row is the floor; stress-controlled container)",
            "pressure": "a pile: the bottom row fixed, the other sides free under the stress",
            "pile": "the same as pressure",
            "box": "the bottom row and the side walls fixed, the top row free under the stress"}


#: The kernel the mean profile is smoothed by before its peaks are found: [1, 2, 1]/4 over cells of a/2.
SMOOTH = np.array([0.25, 0.5, 0.25])


#: A peak of the mean profile counts when it stands this many standard errors (of the smoothed mean) above 0.
PEAK_Z = 3.0


def pile_boundary(name: str):
    """The boundary condition of ``--bc name`` for a pile (:data:`PILE_BCS`)."""
    if name == "walls":
        return RigidWalls()
    if name in ("pressure", "pile"):
        return PileBoundary(walls=False)
    if name == "box":
        return PileBoundary(walls=True)
    raise InputError(f"--bc {name!r} is not a pile's boundary: give one of {', '.join(PILE_BCS)} (periodic has no "
                     "floor)")


@dataclass(frozen=True)
class ResponseSpec:
    """The parameters of a response study (every one recorded in each file and in summary.json)."""

    bc: str = "walls"
    hexagon: int | None = 40
    size: tuple | None = None
    seed: int = 1
    alpha: float = 0.01
    stress: tuple = (1.0, 1.0, 0.0)
    disc: object = "top"
    force: tuple = (0.0, -1.0)
    samples: int = 32
    scale: float = 1e-3
    method: str = "auto"
    depths: tuple = ()

    def sample(self, i: int):
        seed = self.seed + i
        if self.hexagon is not None:
            return hexagon(self.hexagon, alpha=self.alpha, seed=seed)
        nx, ny = self.size
        return rectangle(nx, ny, alpha=self.alpha, seed=seed)


def respond_sample(spec: ResponseSpec, i: int) -> dict:
    """Sample i of ``spec``: its solution and response per unit force (a dict of arrays and scalars)."""
    sample = spec.sample(i)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CornerStrutWarning)
        problem = assemble(sample, pile_boundary(spec.bc), spec.stress)
    sol = solve(problem, method=spec.method, progress=False)
    if not sol.success:
        raise CertificateError(f"sample {i} (seed {spec.seed + i}) is not certified: {sol.message}")
    disc = resolve_disc(problem, spec.disc)
    force = _check_forces(spec.force, 1, 2)[0]
    with LinearResponse.from_solution(sol) as op:
        lin = op(disc, force, strict=False)
    if lin.carried:
        r, mode, per = lin, "linear", 1.0
    else:
        r = finite_response(sol, disc, force, spec.scale, method=spec.method, progress=False)
        mode, per = "finite", 1.0 / spec.scale
    return {"solution": sol, "problem": problem, "disc": disc, "mode": mode, "force": r.force * per,
            "transmitted": r.transmitted * per, "residual": float(r.residual),
            "opening_scale": float(lin.opening_scale) if lin.carried else float("nan"),
            "opened": np.zeros(0, np.int64) if r.opened is None else r.opened,
            "closed": np.zeros(0, np.int64) if r.closed is None else r.closed, "message": r.message}


def _arrays(res: dict) -> dict:
    """What the ensemble keeps of one sample's response (the same from a new solve or from its file)."""
    p, sol = res["problem"], res["solution"]
    s = p.sample
    return {"solution": sol, "x": s.x, "spacing": float(s.spacing), "seed": int(s.seed),
            "contact_i": p.contact_i, "contact_j": p.contact_j, "normal": p.normal, "floor": floor_mask(p),
            "disc": res["disc"], "mode": res["mode"], "force": res["force"], "transmitted": res["transmitted"],
            "residual": res["residual"], "opening_scale": res["opening_scale"], "opened": res["opened"],
            "closed": res["closed"], "message": res["message"], "n_active": int(sol.n_active), "n_dof": int(p.n_dof),
            "solve_seconds": float(sol.solve_seconds)}


_SCALARS = ("disc", "mode", "residual", "opening_scale", "message", "n_active", "n_dof", "solve_seconds")


def _write(path: Path, spec: ResponseSpec, i: int, arr: dict) -> Path:
    path = write_solution(arr["solution"], path, extra={"response_spec": to_json(asdict(spec)),
                                                        "response_sample": i})
    with h5py.File(path, "a") as h:
        g = h.create_group("response")
        for k in ("force", "transmitted", "opened", "closed", "floor"):
            g[k] = arr[k]
        for k in _SCALARS:
            g.attrs[k] = arr[k]
        g.attrs["load"] = np.asarray(spec.force, dtype=np.float64)
        g.attrs["per_unit_force"] = "force and transmitted are per unit force: linear, or finite Δf / scale"
    return path


def _read(path: Path, spec: ResponseSpec) -> dict | None:
    """The arrays of a sample file written by the same study (same spec), or None (absent, or another study's:
    then it is recomputed and overwritten)."""
    if not path.exists():
        return None
    try:
        with h5py.File(path, "r") as h:
            if "response" not in h or h.attrs.get("response_spec") != to_json(asdict(spec)):
                return None
            g = h["response"]
            arr = {k: g[k][()] for k in ("force", "transmitted", "opened", "closed", "floor")}
            arr.update({k: g.attrs[k] for k in _SCALARS})
            arr["mode"], arr["message"] = str(arr["mode"]), str(arr["message"])
            arr["disc"] = int(arr["disc"])
            c, d = h["contacts"], h["discs"]
            arr.update(contact_i=c["i"][()], contact_j=c["j"][()], normal=c["normal"][()], x=d["x"][()],
                       spacing=float(h.attrs["spacing"]), seed=int(h.attrs["seed"]))
    except (OSError, KeyError):
        return None
    return arr


def _write_field(path: Path, acc: dict, spec: ResponseSpec) -> Path:
    """The ensemble's coarse-grained field: mean and standard error of Δσ (σxx, σyy, σxy) per cell, the median
    of Δσ_yy, the cells' offsets and depths, and the floor's mean load per disc."""
    with h5py.File(path, "w") as h:
        h["offsets"], h["depths"] = acc["offsets"], acc["depths"]
        h["mean"], h["sem"] = acc["mean"], acc["sem"]
        h["median_yy"] = np.median(np.stack(acc["yy"]), axis=0)
        h["floor_offsets"], h["floor_mean"] = acc["floor_x"], acc["floor_sum"] / acc["n"]
        h.attrs["spec"] = to_json(asdict(spec))
        h.attrs["samples"] = acc["n"]
        h.attrs["cells"] = "one row (√3 a/2) high, a/2 wide; depth z: the mid-row line z − ½ rows below the point"
        for k, v in provenance().items():
            h.attrs[k] = v
    return path


def default_depths(max_depth: int) -> list[int]:
    """Profiles at depths 2, 4, 8, … below the point, and the deepest row above the floor."""
    out, d = [], 2
    while d < max_depth:
        out.append(d)
        d *= 2
    return sorted(set(out + [max_depth]))


def run_response(spec: ResponseSpec, out, *, progress: bool = True) -> dict:
    """Run the study ``spec`` into directory ``out`` (files, summary.json, figures, report.md); returns the
    summary."""
    force = _check_forces(spec.force, 1, 2)[0]
    _check_scale(spec.scale)
    if not (isinstance(spec.samples, int) and spec.samples >= 1):
        raise InputError(f"--samples {spec.samples!r} must be a positive integer")
    pile_boundary(spec.bc)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=spec.samples, desc="response", unit="sample", file=sys.stderr)
    acc = None
    reused = 0
    for i in range(spec.samples):
        path = out / f"sample_{i:03d}.h5"
        arrays = _read(path, spec)
        if arrays is None:
            arrays = _arrays(respond_sample(spec, i))
            _write(path, spec, i, arrays)
        else:
            reused += 1
        acc = _accumulate(acc, arrays)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    summary = aggregate(acc, spec, force)
    _write_field(out / "field.h5", acc, spec)
    summary["reused_files"] = reused
    summary["seconds"] = time.perf_counter() - t0
    summary["provenance"] = provenance()
    (out / "summary.json").write_text(to_json(summary))
    from .figures import draw_figures
    from .report import write_report
    summary["figures"] = draw_figures(summary, acc, out)
    (out / "summary.json").write_text(to_json(summary))
    write_report(summary, out / "report.md")
    return summary


def _accumulate(acc, res: dict) -> dict:
    x, a, disc, floor = res["x"], res["spacing"], res["disc"], res["floor"]
    row = np.sqrt(3.0) / 2.0 * a
    max_depth = int(round((x[disc, 1] - x[floor, 1].max()) / row))
    half = float(np.max(np.abs(x[:, 0] - x[disc, 0]))) / a + 1.0
    xs, zs, grid = stress_grid(x, a, res["contact_i"], res["contact_j"], res["normal"], res["force"], disc, max_depth,
                               half)
    fx, fy = floor_profile(x, a, floor, res["transmitted"], disc)
    if acc is None:
        acc = {"offsets": xs, "depths": zs, "sum": np.zeros_like(grid), "sum2": np.zeros_like(grid),
               "floor_x": fx, "floor_sum": np.zeros_like(fy), "floor_sum2": np.zeros_like(fy), "n": 0,
               "modes": [], "rearranged": [], "residual": [], "floor_total": [], "opening_scale": [],
               "seeds": [], "n_active": [], "n_dof": [], "solve_seconds": []}
    elif grid.shape != acc["sum"].shape or fx.shape != acc["floor_x"].shape:
        raise InputError("the samples of a response study differ in geometry: give one size")
    acc["sum"] += grid
    acc["sum2"] += grid ** 2
    acc.setdefault("yy", []).append(grid[:, :, 1].astype(np.float32))
    acc["floor_sum"] += fy
    acc["floor_sum2"] += fy ** 2
    acc["n"] += 1
    acc["modes"].append(res["mode"])
    acc["rearranged"].append(int(res["opened"].size + res["closed"].size))
    acc["floor_total"].append(float(fy.sum()))
    for k in ("residual", "opening_scale", "seed", "n_active", "n_dof", "solve_seconds"):
        acc["seeds" if k == "seed" else k].append(res[k])
    return acc


def _mean_sem(total, total2, n):
    mean = total / n
    var = np.clip(total2 / n - mean ** 2, 0.0, None) * (n / max(n - 1, 1))
    return mean, np.sqrt(var / n)


def aggregate(acc: dict, spec: ResponseSpec, force) -> dict:
    """The ensemble means of the accumulated samples: field, floor, profiles at depths, peaks, widths, fits."""
    n = acc["n"]
    mean, sem = _mean_sem(acc["sum"], acc["sum2"], n)
    acc["mean"], acc["sem"] = mean, sem
    median = np.median(np.stack(acc["yy"]), axis=0).astype(np.float64)
    fmean, fsem = _mean_sem(acc["floor_sum"], acc["floor_sum2"], n)
    xs, zs = acc["offsets"], acc["depths"]
    depths = list(spec.depths) or default_depths(int(zs[-1]))
    rows = []
    for z in zs:
        y = mean[z - 1, :, 1]
        ys = np.convolve(y, SMOOTH, mode="same")  # peaks of the mean over one a: a single bond's cell is no peak
        es = np.sqrt(np.convolve(sem[z - 1, :, 1] ** 2, SMOOTH ** 2, mode="same"))
        idx, hw = peaks(xs, ys, noise=es, z=PEAK_Z)
        tot, mu, sd = moments(xs, y)
        w = np.abs(y)
        near_ray = np.abs(np.abs(xs) - ray_offset(z)) <= 1.0
        near_axis = np.abs(xs) <= 1.0
        rows.append({"depth": int(z), "total": tot * BIN, "std": sd, "n_peaks": int(idx.size),
                     "peak_offsets": xs[idx].tolist(), "peak_heights": ys[idx].tolist(), "peak_half_widths": hw.tolist(),
                     "center": float(y[np.argmin(np.abs(xs))]) if xs.size else float("nan"),
                     "ray_weight": float(w[near_ray].sum() / w.sum()) if w.sum() > 0 else float("nan"),
                     "ray_signed": float(y[near_ray].sum() * BIN), "axis_signed": float(y[near_axis].sum() * BIN)})
    acc["rows"] = rows
    side = [(r["depth"], max(r["peak_offsets"], key=abs), r) for r in rows if r["n_peaks"]]
    outer = np.array([[d, abs(o)] for d, o, _ in side]) if side else np.zeros((0, 2))
    row_h = np.sqrt(3.0) / 2.0
    two = [r for r in rows if r["n_peaks"] >= 2]
    depth_arr = np.array([r["depth"] for r in rows], dtype=float)
    fits = {
        "std_vs_depth": power_fit(depth_arr, [r["std"] for r in rows]),
        "outer_peak_offset_vs_depth": power_fit(outer[:, 0], outer[:, 1]) if outer.size else (np.nan, np.nan),
        "max_height_vs_depth": power_fit(depth_arr, [max(r["peak_heights"], default=np.nan) for r in rows]),
        "center_vs_depth": power_fit(depth_arr, [r["center"] for r in rows]),
        "outer_half_width_vs_depth": power_fit(
            [d for d, _, r in side], [r["peak_half_widths"][r["peak_offsets"].index(o)] for d, o, r in side]),
    }
    angle = (np.degrees(np.arctan2(outer[:, 0] * row_h, np.maximum(outer[:, 1], 1e-12))) if outer.size
             else np.zeros(0))
    modes = acc["modes"]
    summary = {
        "spec": asdict(spec), "samples": n, "modes": {m: modes.count(m) for m in ("linear", "finite")},
        "rearranged_median": float(np.median(acc["rearranged"])), "rearranged_max": int(max(acc["rearranged"])),
        "residual_max": float(max(acc["residual"])), "seeds": acc["seeds"],
        "n_active_mean": float(np.mean(acc["n_active"])), "n_dof": int(acc["n_dof"][0]),
        "solve_seconds_median": float(np.median(acc["solve_seconds"])),
        "floor": {"offset": acc["floor_x"].tolist(), "mean": fmean.tolist(), "sem": fsem.tolist(),
                  "total_mean": float(np.mean(acc["floor_total"])),
                  "total_min": float(np.min(acc["floor_total"])), "total_max": float(np.max(acc["floor_total"])),
                  "total_median": float(np.median(acc["floor_total"]))},
        "profiles": [{"depth": int(z), "offset": xs.tolist(), "sigma_yy": mean[z - 1, :, 1].tolist(),
                      "sem": sem[z - 1, :, 1].tolist(), "median": median[z - 1].tolist()} for z in depths if 1 <= z <= zs[-1]],
        "depth_rows": rows,
        "fits": {k: {"exponent": v[0], "prefactor": v[1]} for k, v in fits.items()},
        "peak_angle_deg": {"median": float(np.median(angle)) if angle.size else float("nan"),
                           "depths": outer[:, 0].tolist(), "values": angle.tolist()},
        "two_peak_depths": [r["depth"] for r in two], "ray_offset_per_depth": float(ray_offset(1.0)),
        "bin": BIN, "force": list(map(float, force)),
    }
    return summary


def load_summary(out) -> dict:
    return json.loads((Path(out) / "summary.json").read_text())
