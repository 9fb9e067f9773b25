"""Run a campaign on Dask: an embedded local cluster of worker processes, or an existing scheduler.

The driver (the process that calls :func:`run_campaign`) holds the store's
lock, submits every pending task, and is the only writer of the store: each
result comes back from a worker as HDF5 bytes plus a summary row and is
renamed into ``samples/`` as soon as it arrives (see :mod:`.store`). So:

* a SIGKILLed driver loses at most the tasks that were running (their
  workers stop with it); the next run skips every whole sample file, deletes
  stray temporary files, rebuilds the summary from the sample files, and
  retries failed tasks;
* a worker process that dies (killed, out of memory) is replaced by its
  nanny and Dask runs its task again elsewhere; a task whose workers die more
  than ``distributed.scheduler.allowed-failures`` times (default 3, the
  scheduler's setting) is recorded as a failure ``KilledWorker``;
* a task that raises, or returns an uncertified solution, is recorded in
  ``failures/`` and the campaign goes on.
"""
from __future__ import annotations

import logging
import os
import sys
import time
import traceback
import uuid
import warnings
from contextlib import contextmanager
from dataclasses import dataclass

from ..errors import ForceChainError, InputError
from .spec import load_spec
from .store import Store
from .tasks import expand_tasks
from .worker import run_task

#: Seconds between two rewrites of summary.parquet while the campaign runs (always rewritten at the end).
SUMMARY_INTERVAL = 10.0
#: Seconds allowed to connect to an existing scheduler.
CONNECT_TIMEOUT = 15
#: Dask retries of a task that raised out of run_task (it catches its own errors; this is for transport failures).
TASK_RETRIES = 2


@dataclass(frozen=True)
class CampaignReport:
    """What one :func:`run_campaign` call did.

    ``n_skipped`` tasks were already finished; ``n_done`` finished and
    ``n_failed`` failed in this run; ``n_lost`` were not finished (the run
    was interrupted or lost its scheduler: run again to resume). ``failures``
    holds ``(key, message)`` of this run's failures.
    """

    name: str
    store: str
    n_tasks: int
    n_skipped: int
    n_done: int
    n_failed: int
    n_lost: int
    failures: tuple
    seconds: float
    summary_path: str
    removed_temp_files: int
    broken_files: int
    workers: str

    @property
    def complete(self) -> bool:
        """Every task of the campaign has a whole sample file."""
        return self.n_skipped + self.n_done == self.n_tasks

    def as_dict(self) -> dict:
        from dataclasses import asdict
        d = asdict(self)
        d["failures"] = [{"key": k, "message": m} for k, m in self.failures]
        d["complete"] = self.complete
        return d


def default_workers() -> int:
    """Cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _log(progress: bool, msg: str) -> None:
    if progress:
        print(f"forcechain: {msg}", file=sys.stderr, flush=True)


@contextmanager
def _client(workers, scheduler, n_pending: int, progress: bool):
    from distributed import Client, LocalCluster

    if scheduler is not None and not isinstance(scheduler, str):  # a distributed.Client of the caller's
        n = len(scheduler.scheduler_info().get("workers", {}))
        yield scheduler, f"the given Dask client ({n} workers at start)"
        return
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputError(f"scheduler = {scheduler!r}: no Dask scheduler answered ({msg}): start one with "
                             "`dask scheduler` and workers with `dask worker ADDRESS`, or give scheduler=None") from None
        try:
            n = len(client.scheduler_info().get("workers", {}))
            if n == 0:
                _log(progress, f"no Dask worker is connected to {scheduler} yet: tasks wait until one joins "
                               f"(`dask worker {scheduler}`)")
            _check_versions(client, progress)
            yield client, f"scheduler {scheduler} ({n} workers at start)"
        finally:
            client.close()
        return
    n = min(workers or default_workers(), max(n_pending, 1))
    _log(progress, f"starting {n} local Dask worker process{'es' if n > 1 else ''}")
    with warnings.catch_warnings():
        # without a dashboard the scheduler still serves /health on 8787, or on a free port if that one is taken
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client, f"local cluster ({n} worker process{'es' if n > 1 else ''})"
        finally:
            client.close()
    finally:
        cluster.close()


def _check_executor(workers, scheduler) -> None:
    """The one check of ``workers``/``scheduler`` shared by :func:`cluster` and :func:`run_campaign`."""
    if workers is not None and scheduler is not None:
        raise InputError("give either workers (a local cluster) or scheduler (an existing cluster), not both")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers = {workers!r} must be an integer ≥ 1, e.g. 2")
    if isinstance(scheduler, str) and not scheduler.strip():
        raise InputError("scheduler is empty: give an address such as tcp://127.0.0.1:8786")


@contextmanager
def cluster(workers: int | None = None, scheduler: str | None = None, progress: bool = True):
    """A Dask client to share between campaigns: ``with cluster(2) as client: run_campaign(..., scheduler=client)``.

    A local cluster of ``workers`` processes (default: the cores), or a client of the scheduler at
    address ``scheduler``; closed on exit. Campaigns run at the same time on one client share its
    workers, so the slow last tasks of one campaign do not leave the others' workers idle.
    """
    _check_executor(workers, scheduler)
    with _client(workers, scheduler, n_pending=workers or default_workers(), progress=progress) as (client, _):
        yield client


def _worker_version():
    from forcechain.version import __version__
    return __version__


def _check_versions(client, progress):
    from ..version import __version__
    try:
        versions = client.run(_worker_version)
    except Exception:  # noqa: BLE001 - a worker without forcechain fails its tasks with a clear error anyway
        return
    other = {v for v in versions.values() if v != __version__}
    if other:
        _log(progress, f"warning: workers run forcechain {', '.join(sorted(other))}, this driver {__version__}")


def _error_result(task, fut) -> dict:
    exc = fut.exception()
    name = type(exc).__name__
    text = str(exc).splitlines()[0] if str(exc) else ""
    if name == "KilledWorker":
        msg = f"KilledWorker: every worker that ran this task died (out of memory or killed): {text}"
    else:
        msg = f"{name}: {text}"
    try:
        tb = "".join(traceback.format_tb(fut.traceback()))
    except Exception:  # noqa: BLE001
        tb = ""
    return {"key": task.key, "ok": False, "row": None, "h5": None, "error": name, "message": msg,
            "traceback": tb, "host": None, "seconds": None, "warnings": ""}


def _run_pending(client, pending, st: Store, rows: dict, make_bar) -> tuple[int, int, tuple]:
    """Submit ``pending``, store each result as it arrives; returns (done, failed, ((key, message), ...))."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    futures = client.map(run_task, pending, key=[f"forcechain-{t.filename}-{token}" for t in pending],
                         pure=False, retries=TASK_RETRIES)
    task_of = {f.key: t for f, t in zip(futures, pending)}
    n_done = n_failed = 0
    failures = []
    last = time.monotonic()
    bar = make_bar()
    try:
        for fut in as_completed(futures, loop=client.loop):
            task = task_of[fut.key]
            if fut.status == "finished":
                result = fut.result()
            elif fut.status == "error":
                result = _error_result(task, fut)
            else:  # cancelled or lost: the scheduler went away; the task stays pending
                continue
            fut.release()
            if st.write_result(task.filename, result) == "done":
                rows[task.key] = result["row"]
                n_done += 1
            else:
                n_failed += 1
                failures.append((task.key, result["message"]))
            bar.update(1)
            if n_failed:
                bar.set_postfix(failed=n_failed, refresh=False)
            if time.monotonic() - last > SUMMARY_INTERVAL:
                st.write_summary(rows)
                last = time.monotonic()
    finally:  # an interrupted run must not leave its tasks queued on a cluster that outlives it
        bar.close()
        try:
            client.cancel([f for f in futures if not f.done()])
        except Exception:  # noqa: BLE001 - the scheduler may be gone already
            pass
    return n_done, n_failed, tuple(failures)


def run_campaign(spec, store, workers: int | None = None, scheduler: str | None = None, progress: bool = True,
                 extend: bool = False) -> CampaignReport:
    """Run (or resume) every task of ``spec`` into the store directory ``store``.

    Parameters
    ----------
    spec : CampaignSpec, dict or path of a TOML file (see :mod:`.spec`).
    store : directory of results (created).
    workers : local worker processes (default: the cores of this machine); not with ``scheduler``.
    scheduler : address of an existing Dask scheduler, e.g. ``"tcp://127.0.0.1:8786"``, or a
        ``distributed.Client`` to reuse across several campaigns (it is left open).
    progress : progress bar (tqdm: counts, rate, ETA) and notes on stderr.
    extend : allow a store made by a different campaign, provided seed, alpha, method, tol and
        options agree (a task key must mean the same computation throughout a store).

    Returns a :class:`CampaignReport`. Finished tasks are skipped, failed ones retried.
    Raises :class:`~forcechain.errors.InputError` for a bad spec, store or executor argument.
    """
    t0 = time.monotonic()
    spec = load_spec(spec)
    _check_executor(workers, scheduler)
    tasks = expand_tasks(spec)
    st = Store(store)
    n_done = n_failed = n_lost = 0
    failures = ()
    where = "no worker (nothing to run)"
    with st.locked():
        st.prepare(spec, extend)
        removed = st.remove_stray_temp()
        rows, broken = st.scan()
        pending = sorted((t for t in tasks if t.key not in rows), key=lambda t: -t.n_discs)
        n_skipped = len(tasks) - len(pending)
        st.write_summary(rows)
        if pending:
            from tqdm.auto import tqdm

            def make_bar():  # once the workers are up, so that rate and ETA are those of the tasks
                return tqdm(total=len(tasks), initial=n_skipped, desc=spec.name, unit="task", file=sys.stderr,
                            disable=not progress, dynamic_ncols=True, smoothing=0.05)
            try:
                with _client(workers, scheduler, len(pending), progress) as (client, where):
                    n_done, n_failed, failures = _run_pending(client, pending, st, rows, make_bar)
            finally:
                st.write_summary(rows)
            n_lost = len(pending) - n_done - n_failed
    report = CampaignReport(spec.name, str(st.root), len(tasks), n_skipped, n_done, n_failed, n_lost,
                            tuple(failures), time.monotonic() - t0, str(st.summary_path), removed, len(broken), where)
    if n_lost and scheduler is not None:
        raise ForceChainError(f"lost the Dask scheduler {scheduler} with {n_lost} task(s) unfinished: "
                              "run the same command again to resume")
    return report


def run_together(specs: dict, root, *, workers: int | None = None, scheduler: str | None = None,
                 progress: bool = True) -> dict:
    """Run (or resume) several campaigns at the same time on one Dask client (:func:`cluster`), ``specs[name]``
    into ``root/name``, so that one campaign's slow last samples do not leave the workers idle; name → the
    summary table of its finished samples, with absolute ``path`` s. The caller decides what too few means."""
    from concurrent.futures import ThreadPoolExecutor
    from pathlib import Path

    from .store import load_summary
    root = Path(root)
    if specs:
        with cluster(None if scheduler else workers, scheduler, progress) as client, \
                ThreadPoolExecutor(len(specs), thread_name_prefix="campaign") as pool:
            running = [pool.submit(run_campaign, spec, root / name, scheduler=client, progress=progress)
                       for name, spec in specs.items()]
            for fut in running:
                fut.result()
    frames = {}
    for name in specs:
        store = root / name
        df = load_summary(store).copy()
        df["path"] = [str(p if os.path.isabs(str(p)) else store / str(p)) for p in df["path"]]
        frames[name] = df
    return frames
