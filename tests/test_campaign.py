"""Campaigns: spec validation, seeds, Dask execution (local and --scheduler), kills and resume.

Every run here is tiny (hexagons p = 4, 5, a 6x6 block, an 8x8 periodic cell:
28 tasks solved in well under a second each); the time goes into starting
Dask worker processes, so each test starts as few clusters as it can.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

import forcechain as fc
from forcechain.campaign import (campaign_status, expand_tasks, load_dataset, load_spec, load_summary,
                                 run_campaign)
from forcechain.campaign.store import read_row
from forcechain.campaign.worker import RUN_DEPENDENT_COLUMNS, TEST_HOOK_ENV, run_task
from forcechain.errors import InputError

pytestmark = [pytest.mark.filterwarnings("ignore::forcechain.errors.SmallCellWarning"),
              # a test's own LocalCluster serves /health on 8787, or elsewhere when another process holds it
              pytest.mark.filterwarnings("ignore:Port .* is already in use:UserWarning")]

SPEC = {
    "name": "tiny", "seed": 7, "samples": 2, "alpha": 0.01,
    "bc": ["periodic", "walls", "pressure"],
    "periodic": ["8x8"], "rectangle": ["6x6"], "hexagon": [4, 5],
    "stress": [[1, 1, 0], [1, 0.5, 0.2]], "method": "auto",
}
N_TASKS = (1 + 3 * 2) * 2 * 2  # (periodic cell × periodic + 3 blocks × {walls, pressure}) × 2 loads × 2 samples
SPEC_TOML = """\
name = "tiny"
seed = 7
samples = 2
alpha = 0.01
bc = ["periodic", "walls", "pressure"]
periodic = ["8x8"]
rectangle = ["6x6"]
hexagon = [4, 5]
stress = [[1, 1, 0], [1, 0.5, 0.2]]
method = "auto"
"""
#: Bounded waits (seconds) for the subprocess tests.
WAIT = 120


# --------------------------------------------------------------------------- helpers

def _cli(*args, env=None, timeout=WAIT):
    return subprocess.run([sys.executable, "-m", "forcechain.cli", *args], capture_output=True, text=True,
                          env=env, timeout=timeout)


def _popen(args, log: Path, env=None):
    """Start ``python ARGS`` in its own session, output to ``log`` (a pipe nobody reads could fill and block it)."""
    with open(log, "w") as out:
        return subprocess.Popen([sys.executable, *args], stdout=out, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)


def _kill_group(proc):
    """Stop a process started by _popen and everything it spawned (its own session)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        pass
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=15)


def _wait_for(cond, timeout, what):
    t = time.monotonic() + timeout
    while time.monotonic() < t:
        if cond():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _whole_files(store):
    return sorted(p.name for p in (Path(store) / "samples").iterdir() if not p.name.startswith("."))


def _assert_same_results(store, ref):
    """Every sample of ``ref`` is in ``store`` exactly once, bit for bit the same."""
    a, b = load_summary(store), load_summary(ref)
    assert a["key"].is_unique and len(a) == len(b) == N_TASKS
    assert list(a["key"]) == list(b["key"])
    cols = [c for c in a.columns if c not in RUN_DEPENDENT_COLUMNS]
    assert a[cols].equals(b[cols])
    for path in b["path"]:
        with h5py.File(Path(ref) / path) as r, h5py.File(Path(store) / path) as s:
            for name in ("contacts/force", "contacts/active", "discs/delta", "solution/U"):
                assert np.array_equal(r[name][()], s[name][()]), (path, name)
    assert not list((Path(store) / "samples").glob(".*")), "temporary file left in the store"


def _hook_env(**hook):
    env = dict(os.environ)
    env[TEST_HOOK_ENV] = json.dumps(hook)
    return env


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The campaign run once, uninterrupted, on one local worker process."""
    store = tmp_path_factory.mktemp("campaign") / "ref"
    report = run_campaign(SPEC, store, workers=1, progress=False)
    assert report.complete and report.n_done == N_TASKS and report.n_failed == 0, report
    return store


@pytest.fixture
def spec_file(tmp_path):
    path = tmp_path / "campaign.toml"
    path.write_text(SPEC_TOML)
    return path


# --------------------------------------------------------------------------- spec

def test_solver_settings_pass_through_the_options_table_nested_ones_as_sub_tables(tmp_path):
    """[options] holds fields of the method's settings, [options.exact] those of its nested ExactSettings: the
    canonical form keeps both, and a task solves with them (here a cap of iterations the solve cannot meet,
    which shows in its answer)."""
    d = {**SPEC, "bc": ["periodic"], "periodic": ["30x30"], "rectangle": [], "hexagon": [], "stress": [[1, 1, 0]],
         "samples": 1, "method": "ipm", "options": {"max_iter": 3, "exact": {"update_min_contacts": 0}}}
    spec = load_spec(d)
    canon = tmp_path / "canon.toml"
    canon.write_text(spec.to_toml())
    assert "[options.exact]" in canon.read_text() and load_spec(canon) == spec
    assert spec.to_dict()["options"] == {"max_iter": 3, "exact": {"update_min_contacts": 0}}
    out = run_task(expand_tasks(spec)[0])
    assert not out["ok"] and out["row"]["iterations"] == 3


def test_spec_file_dict_and_canonical_form_agree(spec_file, tmp_path):
    a = load_spec(spec_file)
    b = load_spec(SPEC)
    assert a == b and a.n_tasks == N_TASKS == len(expand_tasks(a))
    canon = tmp_path / "canon.toml"
    canon.write_text(a.to_toml())
    assert load_spec(canon) == a
    # periodic BC only with the periodic cell; walls/pressure only with the blocks
    points = {(k, bc) for k, _, bc, _ in a.points}
    assert points == {("periodic", "periodic"), ("rectangle", "walls"), ("rectangle", "pressure"),
                      ("hexagon", "walls"), ("hexagon", "pressure")}
    keys = [t.key for t in expand_tasks(a)]
    assert len(set(keys)) == len(keys)
    assert "hexagon-p5/pressure/1,0.5,0.2/s0001" in keys


BAD = [
    ({"sample": 2}, r"^campaign spec: sample: unknown key \(did you mean 'samples'\?\)"),
    ({"stress": [[1, 1, 0], [1, 0.5, 0], [1, 5, 0]]},
     r"stress\[2\]: \[1, 5, 0\] cannot be carried: σ22 = 5 > 3·σ11 = 3"),
    ({"stress": [[1, -1, 0]]}, r"stress\[0\]: \[1, -1, 0\] cannot be carried: σ22 = -1 < 0"),
    ({"stress": [[1, 1, 2]]}, r"stress\[0\]: \[1, 1, 2\] cannot be carried: \|σ12\| = 2 > σ22/√3"),
    ({"stress": [[1, 1]]}, r"stress\[0\]: \[1, 1\] is not three numbers"),
    ({"stress": [[1, 1, 0], [1.0, 1.0, 0.0]]}, r"stress\[1\]: repeats stress\[0\]"),
    ({"stress": [[1, "a", 0]]}, r'stress\[0\]\[1\]: "a" is not a number'),
    ({"bc": ["wall"]}, r'bc\[0\]: "wall" is not a boundary condition: use periodic, walls or pressure'),
    ({"bc": "walls"}, r'bc: "walls" is not a list'),
    ({"periodic": ["8x9"]}, r'periodic\[0\]: "8x9": a periodic cell needs an even NY'),
    ({"rectangle": ["6by6"]}, r'rectangle\[0\]: "6by6" is not of the form "NXxNY"'),
    ({"rectangle": ["2x6"]}, r'rectangle\[0\]: "2x6" has no inner disc, which walls need'),
    ({"hexagon": [1]}, r"hexagon\[0\]: 1 must be ≥ 2"),
    ({"hexagon": [4.5]}, r"hexagon\[0\]: 4.5 is not an integer"),
    ({"samples": 0}, r"samples: 0 must be ≥ 1"),
    ({"seed": -1}, r"seed: -1 must be in \[0, "),
    ({"seed": "7"}, r'seed: "7" is not an integer'),
    ({"alpha": 0}, r"alpha: 0 is outside \(0, 1\)"),
    ({"method": "simplex"}, r'method: "simplex" is unknown'),
    ({"tol": -1}, r"tol: -1 must be in \(0, 1\)"),
    ({"save_solutions": "yes"}, r'save_solutions: "yes" is not true or false'),
    ({"options": {"a": {"b": [1]}}}, r"options.a.b: \[1\] is not a string, number or boolean"),
    ({"options": {"max_itr": 5}}, r"options: method 'ipm' does not take these options \['max_itr'\]: use fields of IPMSettings"),
    ({"options": {"exact": {"update_max": 5}}}, r"options: option 'ipm.exact' has no fields \['update_max'\]: use fields of ExactSettings"),
    ({"options": {"max_iter": 0}}, r"options: max_iter = 0 must be an integer ≥ 1"),
    ({"bc": ["walls"]}, r'periodic: periodic cells are only solved with bc "periodic"'),
    ({"bc": ["periodic"]}, r'rectangle: rectangles are solved with bc "walls" or "pressure"'),
    ({"bc": ["pressure"], "periodic": [], "rectangle": [], "hexagon": []}, r'bc: "pressure" needs rectangles or hexagons'),
    ({"bc": ["periodic"], "periodic": [], "rectangle": [], "hexagon": []}, r'bc: "periodic" needs periodic cells'),
]


@pytest.mark.parametrize("change, match", BAD, ids=[m.split(":")[0].strip("^") if ":" in m else m for _, m in BAD])
def test_bad_spec_values_are_refused_with_key_path_and_reason(change, match):
    with pytest.raises(InputError, match=match):
        load_spec({**SPEC, **change})


@pytest.mark.parametrize("drop", ["name", "seed", "samples", "bc", "stress"])
def test_required_keys(drop):
    d = {k: v for k, v in SPEC.items() if k != drop}
    with pytest.raises(InputError, match=rf"^campaign spec: {drop}: missing"):
        load_spec(d)


def test_bad_files_name_the_file(tmp_path):
    path = tmp_path / "campaign.toml"
    path.write_text(SPEC_TOML.replace("[[1, 1, 0], [1, 0.5, 0.2]]", "[[1, 1, 0], [1, 0.5, 0], [1, 5, 0]]"))
    with pytest.raises(InputError, match=rf"^{path}: stress\[2\]: \[1, 5, 0\] cannot be carried: σ22 = 5 > 3·σ11 = 3"):
        load_spec(path)
    path.write_text("name = tiny\n")
    with pytest.raises(InputError, match=rf"^{path}: not valid TOML: "):
        load_spec(path)
    with pytest.raises(InputError, match=r"no such campaign file"):
        load_spec(tmp_path / "nope.toml")


def test_cli_prints_one_line_and_touches_no_store(tmp_path):
    bad = tmp_path / "campaign.toml"
    bad.write_text(SPEC_TOML + "samplez = 3\n")
    store = tmp_path / "store"
    r = _cli("campaign", "run", str(bad), "--store", str(store))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0] == (
        f"forcechain: error: {bad}: samplez: unknown key (did you mean 'samples'?); the keys are name, description, "
        "seed, samples, alpha, bc, periodic, rectangle, hexagon, fcc, packing, stress, stiffness, method, tol, save_solutions, "
        "options, packing_options")
    assert not store.exists()


# --------------------------------------------------------------------------- seeds

def test_seed_follows_the_documented_derivation_and_not_the_other_tasks(reference):
    tasks = {t.key: t for t in expand_tasks(SPEC)}
    key = "hexagon-p5/walls/1,0.5,0.2/s0001"
    words = hashlib.sha256(b"hexagon-p5").digest()
    spawn = tuple(int.from_bytes(words[i:i + 4], "big") for i in (0, 4, 8, 12)) + (1,)
    assert tasks[key].spawn_key == spawn
    expected = np.random.default_rng(np.random.SeedSequence(7, spawn_key=spawn)).uniform(0, 0.01, 61)
    with h5py.File(reference / "samples" / f"{tasks[key].filename}.h5") as h:
        assert np.array_equal(h["discs/delta"][()], expected)
        assert list(h.attrs["campaign_seed_spawn_key"]) == list(spawn) and h.attrs["campaign_task"] == key
    # the same packing under every bc and load; another index or geometry is another packing
    def delta(k):
        with h5py.File(reference / "samples" / f"{tasks[k].filename}.h5") as h:
            return h["discs/delta"][()]
    assert np.array_equal(delta(key), delta("hexagon-p5/pressure/1,1,0/s0001"))
    assert not np.array_equal(delta(key), delta("hexagon-p5/walls/1,0.5,0.2/s0000"))
    # a campaign with other points and more samples gives this task the same sample and result
    other = {**SPEC, "hexagon": [5, 6], "rectangle": [], "bc": ["walls"], "periodic": [], "samples": 3,
             "stress": [[1, 0.5, 0.2]]}
    t = {t.key: t for t in expand_tasks(other)}[key]
    res = run_task(t)
    assert res["ok"]
    ref_row = read_row(reference / "samples" / f"{t.filename}.h5")
    assert {k: v for k, v in res["row"].items() if k not in RUN_DEPENDENT_COLUMNS} == \
           {k: v for k, v in ref_row.items() if k not in RUN_DEPENDENT_COLUMNS}


# --------------------------------------------------------------------------- results and loaders

def test_reference_store_is_physical_and_loadable(reference):
    df = load_summary(reference)
    assert len(df) == N_TASKS and df["cert_ok"].all() and df["key"].is_unique
    # docs/theory.md, "Identities that hold sample by sample": the direction forces are exactly those of eq. 5, sample by sample
    for _, r in df.iterrows():
        Fk = fc.direction_forces_from_stress((r.s11, r.s22, r.s12))
        assert np.allclose([r.F1, r.F2, r.F3], Fk, rtol=1e-7, atol=1e-9)
        assert 0 < r.active_fraction <= 1 and r.n_active == round(r.active_fraction * r.n_contacts)
    # forces do not depend on α: the same keys with α = 0.02 (run_task only) give the same forces
    t = expand_tasks({**SPEC, "alpha": 0.02})[0]
    res = run_task(t)
    row = df.set_index("key").loc[t.key]
    assert res["ok"] and res["row"]["n_active"] == row.n_active
    assert res["row"]["eps11"] == pytest.approx(2 * row.eps11, rel=1e-6)
    # a stored file re-certifies from its own arrays
    from forcechain.io import load_solution
    sol = load_solution(reference / row.path)
    assert sol.success and sol.n_active == row.n_active
    ds = load_dataset(reference)
    assert ds.sizes == {"point": N_TASKS // 2, "sample": 2}
    assert float(ds["active_fraction"].sel(point="hexagon-p4/pressure/1,1,0", sample=1)) == \
           df.set_index("key").loc["hexagon-p4/pressure/1,1,0/s0001", "active_fraction"]
    st = campaign_status(SPEC, reference)
    assert (st["tasks"], st["done"], st["failed"], st["pending"]) == (N_TASKS, N_TASKS, 0, 0)


def test_a_store_of_another_campaign_is_refused_unless_extended(reference, tmp_path):
    store = tmp_path / "store"
    shutil.copytree(reference, store)
    with pytest.raises(InputError, match=r"was made by a different campaign \(samples differ .*use extend=True"):
        run_campaign({**SPEC, "samples": 3}, store, progress=False)
    with pytest.raises(InputError, match=r"cannot be extended: seed = 8 but the store was made with seed = 7"):
        run_campaign({**SPEC, "seed": 8}, store, progress=False, extend=True)
    # same campaign again: nothing to do, no cluster started
    rep = run_campaign(SPEC, store, progress=False)
    assert rep.n_skipped == N_TASKS and rep.n_done == 0 and rep.complete
    # the summary is rebuilt from the sample files (the truth) when it is missing or stale
    (store / "summary.parquet").unlink()
    assert load_summary(store)["key"].tolist() == load_summary(reference)["key"].tolist()
    (store / "samples" / "hexagon-p4__walls__1,1,0__s0000.h5").unlink()
    assert len(load_summary(store)) == N_TASKS - 1
    assert campaign_status(SPEC, store)["pending"] == 1


def test_uncertified_solutions_and_summary_only_stores(tmp_path):
    from dataclasses import replace

    from forcechain.campaign.store import Store
    spec = load_spec({**SPEC, "save_solutions": False})
    tasks = expand_tasks(spec)
    st = Store(tmp_path / "store")
    with st.locked():
        st.prepare(spec, extend=False)
        good = run_task(tasks[0])
        assert good["ok"] and good["h5"] is None
        assert st.write_result(tasks[0].filename, good) == "done"
        # a solver stopped by its time limit: not certified, so recorded as a failure with its solution
        slow = replace(tasks[1], method="highs-ds", options=(("time_limit", 1e-9),))
        bad = run_task(slow)
        assert not bad["ok"] and bad["error"] == "Uncertified" and "not certified" in bad["message"]
        assert st.write_result(slow.filename, bad) == "failed"
    assert (st.samples / f"{tasks[0].filename}.row.json").exists()
    assert (st.failures / f"{slow.filename}.h5").exists()
    rec = json.loads((st.failures / f"{slow.filename}.json").read_text())
    assert rec["key"] == slow.key and "Time limit" in rec["message"]
    df = load_summary(st.root)
    assert df["key"].tolist() == [tasks[0].key] and df["path"][0].endswith(".row.json")
    status = campaign_status(spec, st.root)
    assert (status["done"], status["failed"], status["pending"]) == (1, 1, N_TASKS - 2)
    assert status["failures"][0]["key"] == slow.key
    with st.locked(), pytest.raises(InputError, match="is in use by another campaign run"):
        with Store(st.root).locked():
            pass


# --------------------------------------------------------------------------- executors

def test_two_workers_give_the_same_samples_as_one(reference, tmp_path):
    store = tmp_path / "store"
    rep = run_campaign(SPEC, store, workers=2, progress=False)
    assert rep.complete and rep.n_done == N_TASKS and rep.workers.startswith("local cluster (2 worker")
    _assert_same_results(store, reference)


def test_failures_are_recorded_then_retried_and_extend_adds_samples(reference, tmp_path, monkeypatch):
    from distributed import Client, LocalCluster

    store = tmp_path / "store"
    shutil.copytree(reference, store)
    # a driver killed while writing leaves a temporary file; a damaged sample file must be solved again
    (store / "samples" / ".periodic-8x8__periodic__1,1,0__s0000.h5.tmp-99999").write_bytes(b"partial")
    damaged = store / "samples" / "rectangle-6x6__walls__1,1,0__s0001.h5"
    damaged.write_bytes(damaged.read_bytes()[: damaged.stat().st_size // 2])
    assert read_row(damaged) is None
    bad = "hexagon-p4/walls/1,1,0/s0002"
    marks = tmp_path / "marks"
    marks.mkdir()
    # the task fails on its first attempt only; both runs share one caller-owned Dask client
    monkeypatch.setenv(TEST_HOOK_ENV, json.dumps({"match": bad, "fail": "injected failure", "once_dir": str(marks)}))
    more = {**SPEC, "samples": 3}
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster, set_as_default=False) as client:
        rep = run_campaign(more, store, scheduler=client, progress=False, extend=True)
        assert (rep.removed_temp_files, rep.broken_files) == (1, 1)
        assert (rep.n_skipped, rep.n_done, rep.n_failed) == (N_TASKS - 1, N_TASKS // 2 - 1 + 1, 1)
        assert read_row(damaged) is not None
        assert rep.failures[0][0] == bad and "RuntimeError: injected failure" in rep.failures[0][1]
        rec = json.loads((store / "failures" / "hexagon-p4__walls__1,1,0__s0002.json").read_text())
        assert rec["key"] == bad and "injected failure" in rec["traceback"]
        st = campaign_status(more, store)
        assert (st["done"], st["failed"], st["pending"]) == (3 * N_TASKS // 2 - 1, 1, 0)
        assert len(list((store / "history").glob("campaign-*.toml"))) == 1

        rep = run_campaign(more, store, scheduler=client, progress=False)
        assert rep.n_done == 1 and rep.complete and client.status == "running"
    assert not (store / "failures" / "hexagon-p4__walls__1,1,0__s0002.json").exists()
    df = load_summary(store)
    assert len(df) == 3 * N_TASKS // 2 and df["key"].is_unique
    ref = load_summary(reference).set_index("key")
    cols = [c for c in ref.columns if c not in RUN_DEPENDENT_COLUMNS]
    assert df.set_index("key").loc[ref.index, cols].equals(ref[cols])


@pytest.mark.slow
def test_runner_sigkilled_then_restarted_loses_nothing(reference, spec_file, tmp_path):
    store = tmp_path / "store"
    proc = _popen(["-m", "forcechain.cli", "campaign", "run", str(spec_file), "--store", str(store),
                   "--workers", "1", "--no-progress"], tmp_path / "run.log", env=_hook_env(sleep=0.3))
    try:
        _wait_for(lambda: (store / "samples").is_dir() and len(_whole_files(store)) >= 5, WAIT,
                  "the first finished samples")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        _kill_group(proc)  # the orphaned workers, if any are still alive
    assert proc.returncode == -signal.SIGKILL
    done = _whole_files(store)
    assert 5 <= len(done) < N_TASKS, "the runner was not killed mid-campaign"
    assert all(read_row(store / "samples" / f) is not None for f in done), "a partial file is in place"
    st = json.loads(_cli("campaign", "status", str(spec_file), "--store", str(store), "--json").stdout)
    assert st["done"] == len(done) and st["done"] + st["pending"] == N_TASKS and st["failed"] == 0

    # resumed with another worker count: the samples must not depend on it
    r = _cli("campaign", "run", str(spec_file), "--store", str(store), "--workers", "2", "--no-progress")
    assert r.returncode == 0, r.stderr
    assert f"{N_TASKS} done ({N_TASKS - len(done)} this run, {len(done)} before)" in r.stdout
    _assert_same_results(store, reference)


@pytest.mark.slow
def test_worker_killed_mid_task_is_retried(reference, spec_file, tmp_path):
    store = tmp_path / "store"
    marks = tmp_path / "marks"
    marks.mkdir()
    victim = "hexagon-p5__walls__1,1,0__s0001"
    proc = _popen(["-m", "forcechain.cli", "campaign", "run", str(spec_file), "--store", str(store),
                   "--workers", "1", "--no-progress"],
                  tmp_path / "run.log", env=_hook_env(sleep=WAIT, match="hexagon-p5/walls/1,1,0/s0001", once_dir=str(marks)))
    try:
        pidfile = marks / f"{victim}.pid"
        _wait_for(lambda: pidfile.exists() and pidfile.read_text().strip(), WAIT, "the task to start")
        worker_pid = int(pidfile.read_text())
        assert worker_pid != proc.pid
        os.kill(worker_pid, signal.SIGKILL)
        proc.wait(timeout=WAIT)
    finally:
        _kill_group(proc)
    assert proc.returncode == 0, (tmp_path / "run.log").read_text()
    assert (marks / f"{victim}.retry").exists(), "the task was not run again"
    assert int((marks / f"{victim}.retry").read_text()) != worker_pid
    _assert_same_results(store, reference)


@pytest.mark.slow
def test_existing_dask_scheduler_and_worker(reference, spec_file, tmp_path):
    sched_file = tmp_path / "scheduler.json"
    scheduler = _popen(["-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                        "--dashboard-address", "127.0.0.1:0",
                        "--scheduler-file", str(sched_file)], tmp_path / "scheduler.log")
    worker = None
    try:
        # the worker waits for the scheduler file; both start (import) at the same time
        worker = _popen(["-m", "dask", "worker", "--scheduler-file", str(sched_file), "--host", "127.0.0.1",
                         "--nworkers", "1", "--nthreads", "1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
                         "--death-timeout", "60"], tmp_path / "worker.log")
        _wait_for(lambda: sched_file.exists() and sched_file.stat().st_size > 0, WAIT, "the dask scheduler")
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        store = tmp_path / "store"
        r = _cli("campaign", "run", str(spec_file), "--store", str(store), "--scheduler", address, "--no-progress")
        assert r.returncode == 0, r.stderr
        assert f"on scheduler {address}" in r.stdout
        _assert_same_results(store, reference)
    finally:
        if worker is not None:
            _kill_group(worker)
        _kill_group(scheduler)


def test_unreachable_scheduler_is_one_line(spec_file, tmp_path, monkeypatch):
    import socket

    from forcechain.campaign import executor
    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", 2)
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(InputError, match=rf"scheduler = 'tcp://127.0.0.1:{port}': no Dask scheduler answered"):
        run_campaign(spec_file, tmp_path / "store", scheduler=f"tcp://127.0.0.1:{port}", progress=False)
    with pytest.raises(InputError, match="not both"):
        run_campaign(spec_file, tmp_path / "store", scheduler=f"tcp://127.0.0.1:{port}", workers=1)


def test_fcc_and_packing_files_join_a_campaign_with_the_stresses_of_their_dimension(tmp_path):
    """fcc sizes pair with every BC (a cell with periodic, a block otherwise) and with six-number stresses; a
    packing file (relative to the campaign file) is one task per BC its box allows, with the stresses of its
    dimension; the canonical form keeps both; a task of each kind solves."""
    from forcechain.packing_io import write_packing
    write_packing(tmp_path / "run.dump", fc.periodic_cell(30, 34, seed=2))
    spec_path = tmp_path / "c.toml"
    spec_path.write_text('name = "3d"\nseed = 1\nsamples = 2\nbc = ["periodic", "walls"]\nfcc = ["4x4x4"]\n'
                         'packing = ["run.dump"]\nstress = [[1, 1, 0], [1, 1, 1, 0, 0, 0]]\n'
                         '[packing_options]\ncutoff = 0.04\n')
    spec = load_spec(spec_path)
    keys = [t.key for t in expand_tasks(spec)]
    assert keys == ["fcc-cell-4x4x4/periodic/1,1,1,0,0,0/s0000", "fcc-cell-4x4x4/periodic/1,1,1,0,0,0/s0001",
                    "fcc-block-4x4x4/walls/1,1,1,0,0,0/s0000", "fcc-block-4x4x4/walls/1,1,1,0,0,0/s0001",
                    keys[4]] and keys[4].startswith("packing-run-") and keys[4].endswith("/periodic/1,1,0/s0000")
    assert spec.n_tasks == 5
    canon = tmp_path / "canon.toml"
    canon.write_text(spec.to_toml())
    assert load_spec(canon) == spec and "[packing_options]" in canon.read_text()
    for task in (expand_tasks(spec)[0], expand_tasks(spec)[4]):
        out = run_task(task)
        assert out["ok"], out.get("message")
        assert out["row"]["dimension"] == (3 if task.kind.startswith("fcc") else 2)
    row = run_task(expand_tasks(spec)[0])["row"]
    assert {"s33", "eps33", "af6", "lambda6", "F6"} <= set(row) and row["nz"] == 4


@pytest.mark.parametrize("change, match", [
    ({"fcc": ["4x4"]}, r'fcc\[0\]: "4x4" is not of the form "NXxNYxNZ"'),
    ({"fcc": ["4x4x4"], "stress": [[1, 1, 0]]}, "fcc samples need a stress of six numbers"),
    ({"fcc": ["4x4x4"], "stress": [[1, 1, 0], [1, 1, 1, 1, 0, 0]]}, r"stress\[1\]: .*cannot be carried: c_6"),
    ({"packing": ["nowhere.dump"]}, r'packing\[0\]: "nowhere.dump": no such file'),
    ({"packing_options": {"cut": 0.1}}, r"packing_options.cut: unknown \(did you mean 'cutoff'\?\)"),
])
def test_bad_3d_and_packing_spec_values_are_refused(change, match):
    with pytest.raises(InputError, match=match):
        load_spec({**SPEC, **change})


def test_campaigns_leave_out_the_strains_re_solves_unless_the_spec_asks():
    """A pressure hexagon's strain is not unique. With the region LPs off (range_max_discs = 0) a solve's range
    comes from re-solves; a campaign row leaves them out (None, strain_unique still recorded), and
    [options.face] resolve_max_discs brings them back."""
    d = {**SPEC, "bc": ["pressure"], "periodic": [], "rectangle": [], "hexagon": [12], "stress": [[1, 1, 0]],
         "samples": 1, "options": {"face": {"range_max_discs": 0}}}
    plain = run_task(expand_tasks(load_spec(d))[0])
    asked = run_task(expand_tasks(load_spec({**d, "options": {"face": {"range_max_discs": 0,
                                                                        "resolve_max_discs": 10_000}}}))[0])
    assert plain["ok"] and asked["ok"]
    assert plain["row"]["strain_unique"] is False and plain["row"]["eps11_min"] is None
    row = asked["row"]
    assert row["strain_unique"] is False and row["eps11_min"] < row["eps11"] < row["eps11_max"]
