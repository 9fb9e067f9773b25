"""What runs on a worker: one task → build, assemble, solve, certify, HDF5 bytes and a summary row.

:func:`run_task` never raises for a problem of the task itself (bad input, a
solver exception, an uncertified solution): it returns a failure record, so
that one bad sample does not stop the campaign and Dask's retries are kept
for what they are for — a worker process that died. The HDF5 file is written
on the worker with :func:`forcechain.io.write_solution` (same layout as
``forcechain solve --out``) into a private temporary directory and returned as
bytes; the driver alone renames it into the store. So a cluster needs no
shared file system and the store has a single writer.
"""
from __future__ import annotations

import json
import os
import socket
import tempfile
import time
import traceback
import math
import warnings
from pathlib import Path

from .tasks import Task

#: Columns of the summary table, in order (one row per finished sample).
ROW_COLUMNS = (
    "key", "point", "geometry", "kind", "size", "size_label", "p", "nx", "ny", "bc", "s11", "s22", "s12",
    "alpha", "sample", "seed_entropy", "seed_spawn_key",
    "n_discs", "n_contacts", "n_active", "active_fraction", "af1", "af2", "af3",
    "eps11", "eps22", "eps12", "lambda1", "lambda2", "lambda3", "F1", "F2", "F3", "work",
    "cert_ok", "cert_worst", "dof_balance", "self_stress_free", "n_rattlers", "n_chain_discs",
    "exact", "forces_unique", "n_self_stresses", "strain_unique",
    "eps11_min", "eps11_max", "eps22_min", "eps22_max", "eps12_min", "eps12_max",
    "method", "solver_version", "iterations", "solve_seconds", "seconds", "host", "forcechain_version",
    "warnings", "path",
    # 3-D samples and packings (NaN where they do not apply: the 2-D lattice's rows are the columns above)
    "dimension", "nz", "s33", "s23", "s13", "eps33", "eps23", "eps13", "af4", "af5", "af6",
    "lambda4", "lambda5", "lambda6", "F4", "F5", "F6", "coordination", "packing_file",
    "eps33_min", "eps33_max", "eps23_min", "eps23_max", "eps13_min", "eps13_max",
    # elastic contacts (docs/theory.md, "Elastic contacts"): κ (inf: rigid) and the mean overlap in units of α a
    "stiffness", "mean_overlap",
)
#: Columns that legitimately differ between two runs of the same task.
RUN_DEPENDENT_COLUMNS = ("solve_seconds", "seconds", "host", "forcechain_version", "solver_version")

#: Test-only hook (JSON in this environment variable): ``{"sleep": s, "match": "text", "once_dir": dir,
#: "fail": "message"}`` makes every task whose key contains ``match`` (default: every task) sleep ``s``
#: seconds; with ``once_dir`` it writes ``<file>.pid`` there and sleeps only on the first attempt (a
#: retry writes ``<file>.retry``); with ``fail`` it raises ``RuntimeError(message)``.
TEST_HOOK_ENV = "FORCECHAIN_CAMPAIGN_TEST_HOOK"


def task_inputs(task: Task) -> dict:
    """The input columns of a task's row (a stress in Voigt order: the 2-D (σ11, σ22, σ12) or the 3-D six)."""
    p = task.dims[0] if task.kind == "hexagon" else None
    nx = ny = nz = None
    if task.kind not in ("hexagon", "packing"):
        nx, ny = task.dims[:2]
        nz = task.dims[2] if len(task.dims) == 3 else None
    st = task.stress
    names = ("s11", "s22", "s12") if len(st) == 3 else ("s11", "s22", "s33", "s23", "s13", "s12")
    row = {
        "key": task.key, "point": task.point, "geometry": task.geometry, "kind": task.kind,
        "size": task.size, "size_label": task.size_label, "p": p, "nx": nx, "ny": ny, "bc": task.bc,
        "alpha": task.alpha, "sample": task.sample, "seed_entropy": task.seed_entropy,
        "seed_spawn_key": ",".join(str(w) for w in task.spawn_key), "nz": nz,
        "packing_file": str(task.dims[0]) if task.kind == "packing" else None,
        "stiffness": float(getattr(task, "stiffness", math.inf)),
    }
    row.update({k: v for k, v in zip(names, st)})
    return row


def summary_row(task: Task, sol, seconds: float, host: str, warning_text: str) -> dict:
    """One summary row (:data:`ROW_COLUMNS`) from a task and its solution."""
    from ..version import __version__
    p = sol.problem
    cert = sol.certificate
    iso = cert.isostaticity
    row = task_inputs(task)
    row.update(_per_direction(sol))
    row.update({
        "n_discs": p.sample.n_discs, "n_contacts": p.n_contacts, "n_active": sol.n_active,
        "active_fraction": float(sol.active_fraction), "work": float(sol.work), "dimension": p.dimension,
        "coordination": float(sol.coordination), "mean_overlap": float(sol.mean_overlap),
        "cert_ok": bool(cert.ok), "cert_worst": float(cert.worst), "dof_balance": int(iso.dof_balance),
        "self_stress_free": iso.self_stress_free, "n_rattlers": int(iso.n_rattlers),
        "n_chain_discs": int(iso.n_chain_discs),
        # docs/theory.md, "When the answer is not unique": None where not decided or not computed
        "exact": bool(sol.exact), "forces_unique": sol.forces_unique, "n_self_stresses": sol.n_self_stresses,
        "strain_unique": sol.strain_unique,
        **_strain_range(sol),
        "method": sol.method, "solver_version": sol.solver_version, "iterations": int(sol.iterations),
        "solve_seconds": float(sol.solve_seconds), "seconds": float(seconds), "host": host,
        "forcechain_version": __version__, "warnings": warning_text,
        "path": f"samples/{task.filename}.h5" if task.save_solution else f"samples/{task.filename}.row.json",
    })
    return row


def _strain_range(sol) -> dict:
    """``eps11_min``, ``eps11_max`` …: each strain component's range over the optimal face, in the order of
    ``eps11 …`` (None where not computed; docs/theory.md, "When the answer is not unique")."""
    names = _strain_columns(sol.strain.shape[0])
    rng = sol.strain_range
    return {f"{c}_{end}": (None if rng is None else float(rng[i][e]))
            for i, c in enumerate(names) for e, end in enumerate(("min", "max"))}


def _strain_columns(nv: int) -> tuple:
    return ("eps11", "eps22", "eps12") if nv == 3 else ("eps11", "eps22", "eps33", "eps23", "eps13", "eps12")


def _per_direction(sol) -> dict:
    """The strain and the per-direction columns: ``eps11 …`` in Voigt order; ``af1 …``, ``lambda1 …``, ``F1 …``
    per lattice direction (none for a packing without labels)."""
    eps = sol.strain
    names = _strain_columns(eps.shape[0])
    out = {k: float(v) for k, v in zip(names, eps)}
    for prefix, vals in (("af", sol.active_fraction_by_direction), ("lambda", sol.lambdas),
                         ("F", sol.direction_force)):
        if vals is not None:
            out.update({f"{prefix}{k + 1}": float(v) for k, v in enumerate(vals)})
    return out


def provenance_extra(task: Task, row: dict | None, seconds: float, host: str) -> dict:
    """Attributes added to the HDF5 root beside :func:`forcechain.provenance.provenance`."""
    import numpy as np
    extra = {
        "campaign_name": task.campaign, "campaign_task": task.key, "campaign_point": task.point,
        "campaign_sample": int(task.sample), "campaign_seed_entropy": int(task.seed_entropy),
        "campaign_seed_spawn_key": np.asarray(task.spawn_key, dtype=np.int64),
        "campaign_seed_rule": "SeedSequence(entropy, spawn_key=(sha256(geometry)[0:16] as 4 big-endian uint32, sample))",
        "campaign_task_seconds": float(seconds), "campaign_host": host,
    }
    if row is not None:
        extra["campaign_row"] = json.dumps(row)
    return extra


def _test_hook(task: Task) -> None:
    spec = os.environ.get(TEST_HOOK_ENV)
    if not spec:
        return
    hook = json.loads(spec)
    if hook.get("match", "") not in task.key:
        return
    once = hook.get("once_dir")
    if once:
        try:
            fd = os.open(Path(once) / f"{task.filename}.pid", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            (Path(once) / f"{task.filename}.retry").write_text(str(os.getpid()))
            return
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
    time.sleep(float(hook.get("sleep", 0)))
    if hook.get("fail"):
        raise RuntimeError(hook["fail"])


def _h5_bytes(sol, task: Task, extra: dict) -> bytes:
    from ..io import write_solution
    with tempfile.TemporaryDirectory(prefix="forcechain-task-") as d:
        path = write_solution(sol, Path(d) / f"{task.filename}.h5", extra=extra)
        return path.read_bytes()


def run_task(task: Task) -> dict:
    """Solve one task. Returns ``{"key", "ok", "row", "h5", "message", ...}`` and never raises for task errors.

    ``ok`` is True when the solution is certified; ``h5`` holds the HDF5 file
    bytes (when the campaign saves solutions, or for inspection of an
    uncertified solution); a failure has ``message``, ``error`` and ``traceback``.
    """
    from ..lattice import build
    from ..problem import assemble
    from ..solvers import solve
    from .spec import options_dict

    host = socket.gethostname()
    t0 = time.perf_counter()
    sol = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            _test_hook(task)
            if task.kind == "packing":
                from ..packing_io import read_packing
                sample = read_packing(task.dims[0], **dict(task.packing_options))
            else:
                sample = build(task.kind, task.dims, alpha=task.alpha, seed=task.seed_sequence())
            kappa = getattr(task, "stiffness", math.inf)
            problem = assemble(sample, task.bc, task.stress, stiffness=kappa if math.isfinite(kappa) else None)
            opts = options_dict(task.options)
            opts.setdefault("progress", False)  # no per-solve bars inside the workers: the campaign has its own
            if not problem.elastic:
                # no re-solves for the strain's range unless the spec asks (options.face.resolve_max_discs): they
                # cost 2–6 solves a sample (docs/benchmarks.md, "face.resolve_max_discs"), which a campaign of
                # thousands of samples pays in hours; strain_unique is recorded all the same
                opts["face"] = {"resolve_max_discs": 0, **dict(opts.get("face") or {})}
            sol = solve(problem, method=task.method, tol=task.tol, **opts)
        except Exception as exc:  # noqa: BLE001 - recorded, the campaign goes on
            err = exc
            tb = traceback.format_exc()
    seconds = time.perf_counter() - t0
    warning_text = " | ".join(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught))
    base = {"key": task.key, "host": host, "seconds": seconds, "warnings": warning_text}
    if sol is None:
        msg = str(err).splitlines()[0] if str(err) else ""
        return {**base, "ok": False, "row": None, "h5": None, "error": type(err).__name__,
                "message": f"{type(err).__name__}: {msg}", "traceback": tb}
    row = None
    try:
        row = summary_row(task, sol, seconds, host, warning_text)
        if sol.success:
            h5 = _h5_bytes(sol, task, provenance_extra(task, row, seconds, host)) if task.save_solution else None
            return {**base, "ok": True, "row": row, "h5": h5}
        h5 = _h5_bytes(sol, task, provenance_extra(task, None, seconds, host))
    except Exception as exc:  # noqa: BLE001 - e.g. a full temporary disk
        return {**base, "ok": False, "row": row, "h5": None, "error": type(exc).__name__,
                "message": f"summarising or writing the solution failed: {type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc()}
    c = sol.certificate
    return {**base, "ok": False, "row": row, "h5": h5, "error": "Uncertified",
            "message": f"{sol.method} solution not certified (status {sol.status}, worst residual {c.worst:.2e} > tol {c.tol:g}): {sol.message}",
            "traceback": ""}
