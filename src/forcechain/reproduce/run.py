"""The running: the campaigns of a scale, the one-disc disturbances, and reading a stored sample back.

Every ensemble runs through the campaign engine, so an interrupted run
resumes where it stopped (stores under ``OUT/store/<campaign>``). The
disturbances are not campaign tasks (their δ is not drawn from a seed): each
is one small ``.npz`` in ``OUT/store/perturb/``, skipped when present, so they
resume too.
"""
from __future__ import annotations

import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..errors import InputError, SolverError
from ..errors import quiet_ensemble_warnings as quiet_warnings
from .scales import campaign_specs, family, get_scale

if TYPE_CHECKING:
    from ..io import SolutionArrays
    from ..lattice import Sample


# --------------------------------------------------------------------------- a stored sample

@dataclass(frozen=True, eq=False)
class StoredSample:
    """One solved sample read back from its file: its arrays, its rebuilt lattice and its contacts' geometry.

    ``arrays`` is the file's :class:`~forcechain.io.SolutionArrays`; ``sample``
    the :class:`~forcechain.lattice.Sample` rebuilt from the file's kind, dims,
    spacing and δ; ``mid`` the (N, 2) contact midpoints and ``dist`` their
    distance from the perimeter (units of a; +inf in a periodic cell).
    """

    arrays: SolutionArrays
    sample: Sample
    mid: np.ndarray
    dist: np.ndarray

    @property
    def force(self) -> np.ndarray:
        return self.arrays.force

    @property
    def active(self) -> np.ndarray:
        return self.arrays.active

    @property
    def direction(self) -> np.ndarray:
        return self.arrays.direction

    @property
    def stress(self) -> np.ndarray:
        return self.arrays.stress

    @property
    def spacing(self) -> float:
        return self.arrays.spacing

    @property
    def alpha(self) -> float:
        """The draw's α (NaN when the file does not know it)."""
        return float("nan") if self.arrays.alpha is None else self.arrays.alpha

    @property
    def unit(self) -> float:
        """The paper's force unit a·P, P = (σ11 + σ22)/2 (fig. 3; fig. 7's a(σ11 + σ22)/2 is the same)."""
        return self.spacing * 0.5 * (self.stress[0] + self.stress[1])


def read_sample(path) -> StoredSample:
    """The :class:`StoredSample` of one solution file (read, not re-solved)."""
    from ..analysis.forces import contact_midpoints, distance_from_boundary
    from ..io import solution_arrays
    from ..lattice import build
    d = solution_arrays(path)
    sample = build(d.kind, d.dims, delta=d.delta, spacing=d.spacing)
    mid = contact_midpoints(sample.x, d.i, d.direction, d.spacing)
    if d.kind == "periodic":
        dist = np.full(mid.shape[0], np.inf)
    else:
        dist = distance_from_boundary(mid, sample.x[sample.perimeter])
    return StoredSample(d, sample, mid, dist)


# --------------------------------------------------------------------------- campaigns

@dataclass(frozen=True)
class Campaigns:
    """The finished samples of each campaign (name → summary DataFrame, absolute paths) and the unfinished counts
    (by store: a family run as one campaign per sample count has a store for each)."""

    frames: dict
    unfinished: dict = field(default_factory=dict)


def _campaign_api():
    """(run_campaign, load_summary) of the campaign engine."""
    try:
        from ..campaign import load_summary, run_campaign
    except ImportError as exc:
        raise InputError(f"the campaign engine is not available ({exc}): reproduce runs its ensembles through "
                         "forcechain.campaign; install forcechain[campaign]") from None
    return run_campaign, load_summary




def run_campaigns(scale, out, *, workers=None, scheduler=None, progress=True) -> Campaigns:
    """Run (or resume) the campaigns of ``scale`` into ``OUT/store/<name>``.

    The campaigns run at the same time on one Dask client (a local cluster of ``workers``
    processes, or the scheduler at ``scheduler``), so that a campaign's slowest last samples
    do not leave the other workers idle. A campaign with unfinished samples is analysed
    as far as it got (the report counts the rest); one with none finished is an error.
    """
    _campaign_api()  # the engine is there, or a one-line error naming the extra
    from ..campaign import load_spec
    from ..campaign.executor import run_together
    out = Path(out)
    frames, missing, specs = {}, {}, {}
    with warnings.catch_warnings():
        quiet_warnings()
        for name, d in campaign_specs(scale).items():
            specs[name] = load_spec(d, source=f"reproduce {name}")
            if progress:
                print(f"forcechain reproduce: campaign {name}: {specs[name].n_tasks} samples → "
                      f"{out / 'store' / name}", file=sys.stderr)
        done = run_together(specs, out / "store", workers=workers, scheduler=scheduler, progress=progress)
    for name, spec in specs.items():
        store = out / "store" / name
        df = done[name]
        if len(df) == 0:
            raise SolverError(f"campaign {name}: no sample finished (see {store}/failures)")
        if len(df) < spec.n_tasks:
            missing[name] = spec.n_tasks - len(df)
            print(f"forcechain reproduce: warning: campaign {name}: {missing[name]} of {spec.n_tasks} samples did not "
                  f"finish (see {store}/failures); rerun to retry them", file=sys.stderr)
        frames.setdefault(family(name), []).append(df)
    # a family run as one campaign per sample count is analysed as one table
    frames = {k: v[0] if len(v) == 1 else pd.concat(v, ignore_index=True) for k, v in frames.items()}
    return Campaigns(frames, missing)


# --------------------------------------------------------------------------- disturbances

@dataclass(frozen=True, eq=False)
class Disturbance:
    """One disc of a periodic packing changed (δ → 0 or α) and re-solved: |Δf| of every contact.

    ``r`` (N,) distance of each contact midpoint from the disturbed disc (a,
    minimum image), ``abs_df`` (N,) |Δf| / aP, ``changed`` (N,) contacts that
    opened or closed, ``disc`` its index, ``delta_old``/``delta_new``, the
    re-solve's ``seconds``, and ``group`` (its rank among the run's
    disturbances: the profiles average per disturbance).
    """

    r: np.ndarray
    abs_df: np.ndarray
    changed: np.ndarray
    disc: int
    seconds: float
    delta_old: float
    delta_new: float
    group: int = -1

    _STORED = ("r", "abs_df", "changed", "disc", "seconds", "delta_old", "delta_new")

    def save(self, path) -> None:
        """Write the ``.npz`` (to a temporary name, then renamed into place)."""
        path = Path(path)
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}.npz")
        np.savez(tmp, **{k: np.asarray(getattr(self, k)) for k in self._STORED})
        os.replace(tmp, path)

    @classmethod
    def load(cls, path, group: int = -1) -> "Disturbance":
        with np.load(path) as z:
            v = {k: (z[k].item() if z[k].ndim == 0 else z[k]) for k in cls._STORED}
        return cls(**v, group=group)


def _one_thread():
    """MKL (PARDISO) held to one thread for a disturbance run, as the campaign's Dask workers are (Dask sets
    OMP_NUM_THREADS = 1 in them). Otherwise the thread policy gives a run the cores that happen to be idle, and
    a factorisation's rounding, and so the |Δf| at rounding level that the attenuation fit sees, depend on its
    thread count: the same disturbances gave an attenuation length differing in the ninth digit on a loaded
    machine."""
    from threadpoolctl import ThreadpoolController

    from ..solvers.linalg import pardiso_available
    pardiso_available()  # MKL loaded, so that the controller sees it
    return ThreadpoolController().select(internal_api="mkl").limit(limits=1)


def _perturb_one(args):
    """Disturb one disc of a stored periodic packing, re-solve: a :class:`Disturbance`, or a failure message (worker)."""
    path, k, seed, method, out_path = args
    from ..analysis.rve import periodic_distance
    from ..problem import assemble
    from ..solvers import solve
    with warnings.catch_warnings():
        quiet_warnings()
        base = read_sample(path)
        s = base.sample
        alpha = base.alpha if np.isfinite(base.alpha) else float(s.delta.max())
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(k)]))
        i0 = int(rng.integers(s.n_discs))
        delta = np.array(s.delta)
        delta[i0] = 0.0 if delta[i0] > alpha / 2 else alpha  # the largest possible change of one disc
        t0 = time.perf_counter()
        try:
            prob = assemble(s.with_delta(delta), "periodic", tuple(base.stress))
            with _one_thread():
                sol = solve(prob, method=method, progress=False)  # no per-solve bars inside the workers
            sol.raise_for_status()
        except SolverError as exc:  # one failed disturbance is reported, not fatal (it is retried on the next run)
            return f"{Path(path).name} disturbance {k}: {exc}"
        dt = time.perf_counter() - t0
    unit = float(np.mean(base.stress[:2])) * s.spacing  # a·P
    res = Disturbance(periodic_distance(base.mid, s.x[i0], s.box), np.abs(sol.force - base.force) / unit,
                      sol.active != base.active, i0, dt, float(s.delta[i0]), float(delta[i0]))
    if out_path is not None:
        res.save(out_path)
    return res


def run_perturbations(campaigns, scale, out, *, workers=None, progress=True) -> list[Disturbance]:
    """The disturbance runs on the largest ``iso-periodic`` cells (resumable: one ``.npz`` each in ``OUT/store/perturb``).

    ``campaigns``: a :class:`Campaigns` or its name → DataFrame dict. Failed
    disturbances are reported on stderr and left out (a rerun retries them).
    """
    frames = campaigns.frames if isinstance(campaigns, Campaigns) else campaigns
    sc = get_scale(scale)
    df = frames["iso-periodic"]
    base = df[df["nx"] == max(sc.periodic_nx)].sort_values("sample").head(sc.perturb_bases)
    pdir = Path(out) / "store" / "perturb"
    pdir.mkdir(parents=True, exist_ok=True)
    jobs = [(row["path"], k, sc.seed * 1000003 + int(row["sample"]), sc.method,
             str(pdir / f"{Path(row['path']).stem}__disturb{k:02d}.npz"))
            for _, row in base.iterrows() for k in range(sc.perturb_per_base)]
    results = [Disturbance.load(j[4]) for j in jobs if Path(j[4]).exists()]
    todo = [j for j in jobs if not Path(j[4]).exists()]
    if todo:
        from tqdm import tqdm
        nw = max(1, min(len(todo), workers or os.cpu_count() or 1))
        bar = tqdm(total=len(todo), desc="disturbances", disable=not progress, file=sys.stderr)
        if nw == 1:
            for j in todo:
                results.append(_perturb_one(j))
                bar.update()
        else:
            from concurrent.futures import ProcessPoolExecutor
            with ProcessPoolExecutor(nw) as ex:
                for res in ex.map(_perturb_one, todo):
                    results.append(res)
                    bar.update()
        bar.close()
    for msg in (r for r in results if isinstance(r, str)):
        print(f"forcechain reproduce: warning: {msg}", file=sys.stderr)
    done = [r for r in results if not isinstance(r, str)]
    return [Disturbance(r.r, r.abs_df, r.changed, r.disc, r.seconds, r.delta_old, r.delta_new, i)
            for i, r in enumerate(done)]
