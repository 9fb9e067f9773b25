"""The result store of a campaign: layout, locking, atomic writes, resume scan and loaders.

Layout of ``STORE/``::

    campaign.toml             canonical spec of the last run (earlier ones in history/ after --extend)
    samples/<file>.h5         one per finished (certified) sample: the truth of the store
    samples/<file>.row.json   instead of the .h5 when the campaign has save_solutions = false
    failures/<file>.json      one per failed task: message, error, traceback (removed once it succeeds)
    failures/<file>.h5        the uncertified solution, when there was one, for inspection
    summary.parquet           one row per finished sample (columns: worker.ROW_COLUMNS)
    .lock                     held (flock) by the running driver

``<file>`` is the task key with ``/`` replaced by ``__``. Every file is written
by the driver only, to ``.<name>.tmp-<pid>`` then fsync'ed and renamed into
place, so a finished file is whole whatever happens to the driver. Each
sample file carries its own summary row (root attribute ``campaign_row``):
the summary table is rebuilt from the sample files on every run, and
:func:`load_summary` rebuilds it whenever it is missing or stale.
"""
from __future__ import annotations

import errno
import json
import os
import warnings
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError
from .spec import CampaignSpec, load_spec
from .tasks import expand_tasks
from .worker import ROW_COLUMNS

SPEC_FILE = "campaign.toml"
SUMMARY_FILE = "summary.parquet"
TMP_GLOB = ".*.tmp-*"


class Store:
    """Paths and file operations of one store directory."""

    def __init__(self, root):
        self.root = Path(root)
        self.samples = self.root / "samples"
        self.failures = self.root / "failures"
        self.history = self.root / "history"
        self.spec_path = self.root / SPEC_FILE
        self.summary_path = self.root / SUMMARY_FILE
        self.lock_path = self.root / ".lock"

    # ------------------------------------------------------------------ locking
    @contextmanager
    def locked(self):
        """Hold an exclusive lock on the store (released by the OS if the driver dies)."""
        import fcntl
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"store {str(self.root)!r} cannot be created: {exc.strerror}: give a writable directory") from None
        fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    raise
                other = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
                raise InputError(f"store {str(self.root)!r} is in use by another campaign run (pid {other}): "
                                 "wait for it to finish or use another --store") from None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            yield self
        finally:
            os.close(fd)

    # ------------------------------------------------------------------ spec
    def stored_spec(self) -> CampaignSpec | None:
        if not self.spec_path.exists():
            return None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_spec(self.spec_path)

    def prepare(self, spec: CampaignSpec, extend: bool) -> CampaignSpec | None:
        """Check that ``spec`` may use this store and record it; returns the previous spec (or None)."""
        for d in (self.samples, self.failures):
            d.mkdir(parents=True, exist_ok=True)
        old = self.stored_spec()
        if old is not None and not old.same_campaign_as(spec):
            differ = [k for k, v in spec.to_dict().items() if k != "description" and old.to_dict()[k] != v]
            if not extend:
                raise InputError(
                    f"store {str(self.root)!r} was made by a different campaign ({', '.join(differ)} differ from "
                    f"{self.spec_path}): use extend=True to add this campaign's tasks to it, or another store")
            bad = old.same_results_as(spec)
            if bad:
                k = bad[0]
                raise InputError(
                    f"store {str(self.root)!r} cannot be extended: {k} = {_show(getattr(spec, k))} but the store was made "
                    f"with {k} = {_show(getattr(old, k))}; a task key must mean the same computation throughout a "
                    "store: use another --store")
            self.history.mkdir(exist_ok=True)
            n = len(list(self.history.glob("campaign-*.toml"))) + 1
            atomic_write(self.history / f"campaign-{n:03d}.toml", self.spec_path.read_bytes())
        if old is None or old.to_toml() != spec.to_toml():
            atomic_write(self.spec_path, spec.to_toml().encode())
        return old

    # ------------------------------------------------------------------ scanning
    def remove_stray_temp(self) -> int:
        """Delete temporary files left by a driver that was killed (call with the lock held)."""
        n = 0
        for d in (self.root, self.samples, self.failures, self.history):
            if d.is_dir():
                for p in d.glob(TMP_GLOB):
                    p.unlink(missing_ok=True)
                    n += 1
        return n

    def sample_files(self) -> list[Path]:
        if not self.samples.is_dir():
            return []
        return sorted(p for p in self.samples.iterdir()
                      if not p.name.startswith(".") and (p.name.endswith(".h5") or p.name.endswith(".row.json")))

    def scan(self) -> tuple[dict, list[Path]]:
        """``({key: row} of every whole sample file, [paths that are not whole])``."""
        rows, broken = {}, []
        for p in self.sample_files():
            row = read_row(p)
            if row is None:
                broken.append(p)
            elif row["key"] not in rows or p.name.endswith(".h5"):
                rows[row["key"]] = row
        return rows, broken

    def failure_records(self) -> dict:
        out = {}
        if self.failures.is_dir():
            for p in sorted(self.failures.glob("*.json")):
                if p.name.startswith("."):
                    continue
                try:
                    rec = json.loads(p.read_text())
                    out[rec["key"]] = rec
                except (OSError, ValueError, KeyError):
                    continue
        return out

    # ------------------------------------------------------------------ writing
    def write_result(self, filename: str, result: dict) -> str:
        """Store one finished task's result (driver only); returns "done" or "failed"."""
        if result["ok"]:
            if result.get("h5") is not None:
                atomic_write(self.samples / f"{filename}.h5", result["h5"])
            else:
                atomic_write(self.samples / f"{filename}.row.json", json.dumps(result["row"]).encode())
            for suffix in (".json", ".h5"):
                (self.failures / f"{filename}{suffix}").unlink(missing_ok=True)
            return "done"
        rec = {k: result.get(k) for k in ("key", "message", "error", "traceback", "host", "seconds", "warnings")}
        rec["row"] = result.get("row")
        rec["attempted_utc"] = _utc_now()
        if result.get("h5") is not None:
            atomic_write(self.failures / f"{filename}.h5", result["h5"])
            rec["solution"] = f"failures/{filename}.h5"
        atomic_write(self.failures / f"{filename}.json", json.dumps(rec, indent=1).encode())
        return "failed"

    def write_summary(self, rows: dict) -> Path:
        """Write ``summary.parquet`` atomically from ``{key: row}``."""
        df = rows_to_frame(rows.values())
        tmp = self.summary_path.with_name(f".{SUMMARY_FILE}.tmp-{os.getpid()}")
        try:
            df.to_parquet(tmp, index=False)
            _fsync_path(tmp)
            os.replace(tmp, self.summary_path)
        finally:
            tmp.unlink(missing_ok=True)
        return self.summary_path


# ---------------------------------------------------------------------- files

def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``.<name>.tmp-<pid>``, fsync, rename over ``path``, fsync the directory."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    try:
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError:  # pragma: no cover - file systems without directory fsync
        pass


def _fsync_path(path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read_row(path) -> dict | None:
    """The summary row of a whole sample file, or None when the file is not whole.

    An ``.h5`` is whole when :func:`forcechain.io.is_complete` holds, it carries a
    ``campaign_row``, its force array has the row's ``n_contacts`` entries and the
    last entries of the force and U arrays can be read.
    """
    path = Path(path)
    try:
        if path.name.endswith(".row.json"):
            row = json.loads(path.read_text())
            return row if isinstance(row, dict) and "key" in row else None
        from ..io import is_complete
        if not is_complete(path):
            return None
        import h5py
        with h5py.File(path, "r") as h:
            raw = h.attrs.get("campaign_row")
            if raw is None:
                return None
            row = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
            f = h["contacts/force"]
            if f.shape != (row["n_contacts"],) or f.shape[0] == 0:
                return None
            f[-1]
            h["solution/U"][-1]
        return row
    except (OSError, ValueError, KeyError, TypeError):
        return None


def rows_to_frame(rows):
    """A pandas DataFrame (columns :data:`ROW_COLUMNS` first), sorted by key, with nullable ints."""
    import pandas as pd
    rows = list(rows)
    df = pd.DataFrame(rows) if rows else pd.DataFrame(columns=list(ROW_COLUMNS))
    extra = [c for c in df.columns if c not in ROW_COLUMNS]
    for c in ROW_COLUMNS:
        if c not in df.columns:
            df[c] = None
    df = df[list(ROW_COLUMNS) + extra]
    for c in ("p", "nx", "ny", "nz", "dimension"):
        df[c] = df[c].astype("Int64")
    df["self_stress_free"] = df["self_stress_free"].astype("boolean")
    if rows:
        df = df.sort_values("key", kind="stable").reset_index(drop=True)
    return df


def _utc_now() -> str:
    import datetime as _dt
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _show(v) -> str:
    from .spec import _show as show
    return show(list(v) if isinstance(v, tuple) else v)


# ---------------------------------------------------------------------- loaders

def _check_store(store) -> Store:
    st = Store(store)
    if not st.root.is_dir():
        raise InputError(f"store {str(st.root)!r} does not exist: run the campaign into it first (run_campaign)")
    return st


def load_summary(store):
    """Per-sample summary of a store as a pandas DataFrame (one row per finished sample, :data:`ROW_COLUMNS`).

    Reads ``summary.parquet`` when it lists exactly the store's sample files,
    else rebuilds the table from the sample files (the truth) without writing.
    """
    import pandas as pd
    st = _check_store(store)
    files = {f"samples/{p.name}" for p in st.sample_files()}
    if st.summary_path.exists():
        try:
            df = pd.read_parquet(st.summary_path)
            if set(df["path"]) == files and len(df) == len(files):
                return rows_to_frame(df.to_dict("records")) if len(df) else rows_to_frame([])
        except (OSError, ValueError, KeyError):
            pass
    rows, _ = st.scan()
    return rows_to_frame(rows.values())


#: Per-point columns of the summary, made coordinates of the dataset's ``point`` dimension.
POINT_COORDS = ("geometry", "kind", "size", "size_label", "bc", "s11", "s22", "s12", "alpha", "n_discs", "n_contacts")


def load_dataset(store):
    """The summary as an ``xarray.Dataset`` with dims ``(point, sample)`` (needs xarray).

    ``point`` is the task key without ``/sNNNN`` (coordinates :data:`POINT_COORDS`);
    ``sample`` the sample index. Missing samples are NaN.
    """
    try:
        import xarray  # noqa: F401 - checked before the work
    except ImportError:
        raise ImportError("load_dataset needs xarray: pip install xarray (or use load_summary)") from None
    df = load_summary(store)
    if df.empty:
        import xarray as xr
        return xr.Dataset(coords={"point": [], "sample": []})
    coords = df.groupby("point", sort=True)[list(POINT_COORDS)].first()
    skip = set(POINT_COORDS) | {"point", "sample", "p", "nx", "ny"}
    data = df.drop(columns=[c for c in df.columns if c in skip and c not in ("point", "sample")])
    for c in data.columns:
        if str(data[c].dtype) in ("Int64", "boolean"):
            data[c] = data[c].astype("float64")
    ds = data.set_index(["point", "sample"]).to_xarray()
    for c in POINT_COORDS:
        ds = ds.assign_coords({c: ("point", coords.loc[ds["point"].values, c].to_numpy())})
    ds.attrs["store"] = str(Path(store))
    return ds


def campaign_status(spec, store) -> dict:
    """Done / failed / pending counts of ``spec``'s tasks in ``store`` (JSON-ready dict).

    ``done``: a whole sample file exists; ``failed``: the last attempt failed
    (its message is in ``failures``); ``pending``: neither. ``other_in_store``
    counts finished samples of the store that are not tasks of ``spec``.
    """
    spec = load_spec(spec)
    tasks = expand_tasks(spec)
    st = Store(store)
    rows, broken = st.scan() if st.root.is_dir() else ({}, [])
    fails = st.failure_records() if st.root.is_dir() else {}
    keys = {t.key for t in tasks}
    done = [t.key for t in tasks if t.key in rows]
    failed = [t.key for t in tasks if t.key not in rows and t.key in fails]
    stored = st.stored_spec() if st.root.is_dir() else None
    return {
        "name": spec.name, "store": str(st.root), "store_exists": st.root.is_dir(),
        "store_matches": None if stored is None else stored.same_campaign_as(spec),
        "tasks": len(tasks), "done": len(done), "failed": len(failed),
        "pending": len(tasks) - len(done) - len(failed),
        "other_in_store": len([k for k in rows if k not in keys]),
        "broken_files": [str(p) for p in broken],
        "failures": [{"key": k, "message": fails[k].get("message", "")} for k in failed],
    }
