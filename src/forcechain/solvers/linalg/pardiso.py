"""MKL PARDISO through ctypes: the sparse symmetric factorisation of every large solve.

The pip package ``mkl`` (the ``fast`` extra) ships ``libmkl_rt``; :func:`pardiso_available` says whether it
loads (``FORCECHAIN_MKL_RT=none`` disables it, a path to ``libmkl_rt`` selects one). :class:`PardisoFactor`
holds one analysed pattern (METIS ordering, symbolic factorisation) whose numerical factorisation can be
redone with new values, as the interior point does every iteration. The thread policy
(:func:`default_threads`) gives a factorisation the cores that other processes leave idle below
``PardisoSettings.parallel_min_unknowns`` unknowns, all of them above.
"""
from __future__ import annotations

import ctypes
import glob
import os
import site
import sys
from ctypes.util import find_library

import numpy as np
import scipy.sparse as sp

from ...errors import InputError, SolverError
from ..settings import PardisoSettings

__all__ = ["PardisoFactor", "PardisoError", "pardiso_available", "mkl_error", "default_threads"]

_MKL = None        # ctypes handle, False when looked for and not found
_MKL_ERROR = ""

def _load_mkl():
    """The MKL runtime (``libmkl_rt``) shipped by the pip package ``mkl``, or None."""
    global _MKL, _MKL_ERROR
    if _MKL is not None:
        return _MKL or None
    names = []
    env = os.environ.get("FORCECHAIN_MKL_RT")
    if env == "none":  # FORCECHAIN_MKL_RT=none: behave as without MKL (the plain-scipy path)
        _MKL, _MKL_ERROR = False, "disabled by FORCECHAIN_MKL_RT=none"
        return None
    if env:
        names.append(env)
    lib = find_library("mkl_rt")
    if lib:
        names.append(lib)
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix, getattr(site, "USER_BASE", None) or "")):
        if prefix:
            names += sorted(glob.glob(os.path.join(prefix, "lib", "libmkl_rt.so*")), key=len)
            names += sorted(glob.glob(os.path.join(prefix, "lib", "libmkl_rt*.dylib")), key=len)
            names += sorted(glob.glob(os.path.join(prefix, "Library", "bin", "mkl_rt*.dll")), key=len)
    for name in names:
        try:
            h = ctypes.CDLL(name)
            h.pardiso  # noqa: B018 - the symbol must exist
        except (OSError, AttributeError) as exc:
            _MKL_ERROR = f"{name}: {exc}"
            continue
        f = h.pardiso
        f.restype = None
        f.argtypes = [ctypes.c_void_p] + [ctypes.POINTER(ctypes.c_int32)] * 5 + [ctypes.c_void_p] * 2 \
            + [ctypes.c_void_p] * 2 + [ctypes.POINTER(ctypes.c_int32)] * 3 + [ctypes.c_void_p] * 2 \
            + [ctypes.POINTER(ctypes.c_int32)]
        h.MKL_Set_Num_Threads_Local.restype = ctypes.c_int
        h.MKL_Set_Num_Threads_Local.argtypes = [ctypes.c_int]
        h.MKL_Get_Max_Threads.restype = ctypes.c_int
        h.MKL_Get_Max_Threads.argtypes = []
        _MKL = h
        return h
    _MKL = False
    if not _MKL_ERROR:
        _MKL_ERROR = "libmkl_rt not found (pip install mkl, or pip install forcechain[fast])"
    return None


def pardiso_available() -> bool:
    """True when MKL PARDISO can be loaded."""
    return _load_mkl() is not None


def _i32(v):
    return ctypes.byref(ctypes.c_int32(int(v)))


_PARDISO_ERRORS = {
    -1: "input inconsistent", -2: "not enough memory", -3: "reordering problem",
    -4: "zero pivot (matrix numerically singular)", -5: "unclassified internal error",
    -6: "reordering failed", -7: "diagonal matrix is singular", -8: "32-bit integer overflow",
    -9: "not enough memory for out-of-core", -10: "error opening out-of-core files",
    -11: "read/write error with out-of-core files",
}



class PardisoError(SolverError):
    """PARDISO returned a nonzero error code."""


def mkl_error() -> str:
    """Why MKL PARDISO is not available ("" when it is)."""
    _load_mkl()
    return _MKL_ERROR


def _others_running(loadavg: str = "/proc/loadavg", tasks: str = "/proc/self/task/*/stat") -> float:
    """Threads of other processes running or runnable now: ``loadavg``'s count (its fourth field, running/total)
    less this process's own threads in state R (the ``tasks`` stat files, Linux); elsewhere the 1-minute load
    average less one. The snapshot is taken rather than the load average because the average lags by a
    minute (a benchmark's child process, started right after the test suite, saw a load of 2.5 on an idle
    machine)."""
    try:
        with open(loadavg) as fh:
            running = int(fh.read().split()[3].split("/")[0])
        ours = 0
        for path in glob.glob(tasks):
            try:
                with open(path) as fh:
                    ours += fh.read().rsplit(")", 1)[1].split()[0] == "R"
            except (OSError, IndexError):  # pragma: no cover - a thread that ended meanwhile
                pass
        return float(max(0, running - max(ours, 1)))
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        return max(0.0, os.getloadavg()[0] - 1.0)


def default_threads(n_unknowns: int, max_threads: int, parallel_min_unknowns: int = 1_000_000) -> int:
    """PARDISO's thread count for a matrix of ``n_unknowns`` when the caller gives none.

    ``max_threads`` is MKL's count (the cores, or MKL_NUM_THREADS / OMP_NUM_THREADS). From
    ``parallel_min_unknowns`` on (``PardisoSettings``), all of them; below it, those that other processes
    leave idle now (:func:`_others_running`, rounded; one thread when that cannot be read): a
    barrier-synchronised factorisation loses more to a core taken by another process than it gains from the
    second core (docs/benchmarks.md, "pardiso.parallel_min_unknowns"). Campaign workers run one thread anyway
    (Dask sets OMP_NUM_THREADS = 1 in its worker processes).
    """
    max_threads = max(1, int(max_threads))
    if max_threads == 1 or n_unknowns >= parallel_min_unknowns:
        return max_threads
    try:
        others = _others_running()
    except (AttributeError, OSError):  # pragma: no cover - no load figure on this platform
        return 1
    return int(min(max_threads, max(1, round(max_threads - others))))


class PardisoFactor:
    """MKL PARDISO on a real symmetric matrix given by its upper triangle.

    ``mtype`` 2 (SPD, Cholesky) or −2 (indefinite, Bunch–Kaufman LDLᵀ with
    matching and scaling). The symbolic analysis (METIS ordering, phase 11) is
    done once in the constructor; :meth:`factor` (phase 22) can be called again
    with new values on the same pattern, as the interior-point method does.

    Parameters
    ----------
    upper : (n, n) CSR, upper triangle with every diagonal entry stored
        (explicit zeros allowed), sorted column indices.
    mtype : 2 or −2.
    threads : OpenMP threads of every phase (None: :func:`default_threads`, all cores from
        ``settings.parallel_min_unknowns`` unknowns on, below it the cores other processes leave idle).
    perm : the caller's elimination order (perm[new] = old), kept as given (no matching or scaling).
    return_ordering : keep METIS's order in :attr:`perm` (``iparm[4] = 2``).
    single : factorise and solve in single precision (``iparm[27] = 1``; SPD only, chosen at the analysis).
        The values are rounded to float32, each solve takes and returns float64. Such a factor is a
        preconditioner, not a solver: its solves have a relative error of about cond · 6e-8.
    settings : :class:`~forcechain.solvers.settings.PardisoSettings` (thread policy, two-level factorisation,
        padded solves).
    """

    name = "pardiso"

    def __init__(self, upper: sp.csr_matrix, mtype: int = 2, threads: int | None = None,
                 perm: np.ndarray | None = None, return_ordering: bool = False, single: bool = False,
                 settings: PardisoSettings | None = None):
        lib = _load_mkl()
        if lib is None:
            raise ImportError(f"MKL PARDISO is not available ({_MKL_ERROR})")
        self.settings = settings = settings or PardisoSettings()
        self._lib = lib
        self.n = int(upper.shape[0])
        if threads is None:
            # pinned now for every later phase: PARDISO keeps per-thread state from its analysis, and a
            # caller may change MKL's global count in between (threadpoolctl, mkl.set_num_threads).
            # Measured at 10⁶ discs: analysis with 2 threads, factorisations with 1 gave an interior point
            # converging to a wrong set of a few hundred contacts
            threads = default_threads(self.n, lib.MKL_Get_Max_Threads(), settings.parallel_min_unknowns)
        self.threads = max(1, int(threads))
        self.mtype = int(mtype)
        self.single = bool(single)
        if self.single and self.mtype != 2:
            raise InputError(f"single=True is for SPD matrices (mtype 2), not mtype {self.mtype}: pass single=False")
        self._dtype = np.float32 if self.single else np.float64
        self.indptr = np.ascontiguousarray(upper.indptr, dtype=np.int32)
        self.indices = np.ascontiguousarray(upper.indices, dtype=np.int32)
        self.data = np.ascontiguousarray(upper.data, dtype=self._dtype)
        self.pt = np.zeros(64, dtype=np.int64)
        ip = np.zeros(64, dtype=np.int32)
        ip[0] = 1           # iparm given
        ip[1] = 3           # parallel nested dissection (METIS)
        ip[7] = 0           # no iterative refinement inside PARDISO (done by the caller on the true residual)
        if self.mtype == -2:
            ip[9] = 8       # pivot perturbation 1e-8 (counted in iparm[13]; a clean factor has none)
            ip[10] = 1      # symmetric scaling
            ip[12] = 1      # symmetric weighted matching (saddle-point systems)
            ip[20] = 1      # Bunch–Kaufman 1x1 and 2x2 pivots
        else:
            ip[9] = 13
            if self.n >= settings.two_level_min_unknowns and perm is None:
                # the improved two-level parallel factorisation (docs/benchmarks.md, "pardiso.two_level_min_unknowns";
                # the indefinite LDLᵀ keeps the classic algorithm: with it the bordered matrices fail). Not with a caller's
                # order: measured (MKL 2026.2), a tridiagonal or 2-D Laplacian of 10⁴–3·10⁴ unknowns in its own or
                # a random order then solved with a relative residual of 0.7 to 1e32, 1e-16 without it
                ip[23] = 10
        if self.single:
            ip[27] = 1      # single precision: a, b and x in float32, kept in the handle from the analysis on
        ip[17] = -1         # report nnz(L)
        ip[18] = 0
        ip[34] = 1          # zero-based indices
        self.perm = np.zeros(self.n, dtype=np.int32)
        if perm is not None:
            # the caller's elimination order (perm[new] = old index), kept as given: no matching or
            # scaling, which would reorder it (the bordered matrix needs each contact after its discs)
            self.perm[:] = perm
            ip[4] = 1
            ip[10] = 0
            ip[12] = 0
        elif return_ordering:
            ip[4] = 2       # return METIS's ordering in self.perm
        self.iparm = ip
        self._alive = True
        self._call(11, np.zeros(1, self._dtype), np.zeros(1, self._dtype), 1)

    def _call(self, phase, b, x, nrhs):
        err = ctypes.c_int32(0)
        # the same in every phase: PARDISO keeps per-thread state between phases
        prev = self._lib.MKL_Set_Num_Threads_Local(self.threads)
        try:
            self._pardiso(phase, b, x, nrhs, err)
        finally:
            self._lib.MKL_Set_Num_Threads_Local(prev)
        if err.value != 0:
            raise PardisoError(f"PARDISO phase {phase}: error {err.value} ({_PARDISO_ERRORS.get(err.value, 'unknown')})")

    def _pardiso(self, phase, b, x, nrhs, err):
        self._lib.pardiso(self.pt.ctypes.data, _i32(1), _i32(1), _i32(self.mtype), _i32(phase), _i32(self.n),
                          self.data.ctypes.data, self.indptr.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
                          self.indices.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)),
                          self.perm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)), _i32(nrhs),
                          self.iparm.ctypes.data_as(ctypes.POINTER(ctypes.c_int32)), _i32(0),
                          b.ctypes.data, x.ctypes.data, ctypes.byref(err))

    def factor(self, data=None) -> "PardisoFactor":
        """Numerical factorisation (phase 22), with new values ``data`` on the analysed pattern if given."""
        if data is not None:
            self.data[:] = data
        self._call(22, np.zeros(1, self._dtype), np.zeros(1, self._dtype), 1)
        return self

    def solve(self, b) -> np.ndarray:
        """Solve ``A x = b`` for b of shape (n,) or (n, r)."""
        b = np.asarray(b, dtype=np.float64)
        shape = b.shape
        bb = b.reshape(self.n, -1)
        r = bb.shape[1]
        pad = self.settings.pad_rhs
        if self.mtype == -2 and 1 < r < pad:
            # PARDISO solves 4 columns by a blocked path that 2 and 3 miss (docs/benchmarks.md, "pardiso.pad_rhs");
            # not for SPD factors, where one column is the cheapest per column
            bb = np.concatenate([bb, np.zeros((self.n, pad - r))], axis=1)
        bb = np.asfortranarray(bb, dtype=self._dtype)
        x = np.zeros_like(bb, order="F")
        self._call(33, bb, x, bb.shape[1])
        return x[:, :r].reshape(shape).astype(np.float64, copy=False)

    @property
    def perturbed_pivots(self) -> int:
        return int(self.iparm[13])

    @property
    def inertia(self) -> tuple[int, int]:
        """(positive, negative) pivots of the last indefinite factorisation."""
        return int(self.iparm[21]), int(self.iparm[22])

    @property
    def factor_nnz(self) -> int:
        return int(self.iparm[17])

    def free(self) -> None:
        if getattr(self, "_alive", False):
            self._alive = False
            try:
                self._call(-1, np.zeros(1), np.zeros(1), 1)
            except PardisoError:  # pragma: no cover - release never fails in practice
                pass

    def __del__(self):  # pragma: no cover - depends on the garbage collector
        # at interpreter exit the process's memory goes anyway, and the ctypes call may no longer import what it
        # needs (it raised "sys.meta_path is None" for a factor still referenced then)
        if not sys.is_finalizing():
            self.free()

