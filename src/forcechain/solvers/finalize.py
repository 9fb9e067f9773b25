"""From an active set to the exact equilibrium (the paper's isostatic solve, section 4).

Given the set C of force-carrying contacts (k of them), the forces solve
``G_Cᵀ f_C = F`` and the displacements close every contact of C,
``G_C U = h0_C``. The active network has mechanisms (discs held on one lattice
line slide sideways, rattlers, floppy groups, and on a free boundary discs
balanced by a lattice-aligned load with fewer contacts), so no square system
in U is solved. U0 (the approximate displacements of whichever method found
C) keeps the undetermined motions where that method left them.

Three exact routes, one answer (:func:`exact_on_active_set`):

1. *Contact space* (first choice without MKL; O(n) memory): the Gram
   matrix ``M = G_C W G_Cᵀ`` (k × k; W a column scaling) is positive definite
   exactly when C carries no self-stress. It is factorised once by a sparse
   Cholesky (:class:`_GramSolver`, the dense strain columns by a rank-3
   Woodbury update and a 3 × 3 Schur complement), and that factor
   preconditions CGLS for the forces and CG for the displacements on the true
   residuals. A clean factorisation is the scalable form of the rank test; the
   answer is kept only if both residuals reach 1e-9 (the certificate asks 1e-8).
2. *Bordered LDLᵀ* (first choice with MKL, :func:`_exact_bordered_ldl`): the symmetric
   indefinite ``[[I, G_Cᵀ], [G_C, 0]]`` (size m + k, nonsingular iff rank G_C
   = k), ordered discs first (METIS) with each contact after its discs (three
   contacts last with the strain dofs), so that no pivot is a structural
   zero; a factorisation without perturbed
   pivots and of inertia (m, k) proves the rank. Nothing is squared, so it
   decides where route 1's CGLS stalls at ε·cond(G_C) (≈ 5e-8 at 10⁵ discs):
   whether such a residual is rounding or a set that does not carry the load.
3. *Bordered LU* (last resort, the former method): SuperLU on the same
   matrix, whose Schur complement is −G_C G_Cᵀ. Used when routes 1 and 2 fail
   (a Gram matrix too ill-conditioned for its factor, e.g. an anisotropic
   load whose active network is floppy in a strain) or MKL is missing.

Sparse factorisation back ends (:func:`symmetric_factor`, shared with the
interior-point solver): ``"pardiso"`` — MKL PARDISO through ctypes (pip
package ``mkl``, the ``fast`` extra), METIS ordering, symbolic analysis
reusable across numerical factorisations; ``"superlu"`` — scipy's SuperLU
(always available). ``"auto"`` takes PARDISO when MKL loads
(``FORCECHAIN_MKL_RT=none`` disables it, a path to ``libmkl_rt`` selects one).
"""
from __future__ import annotations

import ctypes
import glob
import os
import site
import sys
from ctypes.util import find_library

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from ..certificate import CERTIFICATE_TOL
from ..errors import InputError

#: Names accepted by ``backend=``.
BACKENDS = ("auto", "pardiso", "superlu")


# --------------------------------------------------------------------------- MKL PARDISO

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


class PardisoError(RuntimeError):
    """PARDISO returned a nonzero error code."""


#: PardisoFactor with ``threads=None`` uses MKL's count (all cores, or what MKL_NUM_THREADS / OMP_NUM_THREADS
#: allow) from this many unknowns on, and below it as many cores as other processes leave idle (``default_threads``).
#: Measured on the project's 2-core machine, whole ipm solves of periodic cells (seed 1, runs alternating):
#:
#: * quiet (load average < 1): two threads win at every size, n = 1 024 discs 0.19 s against 0.20 s,
#:   2 500 0.36 against 0.43, 4 900 0.71 against 0.91, 10⁴ 1.65 against 2.2–2.4, 25 600 14.2 against 16.6,
#:   50 176 18.1–18.7 against 23.7, 10⁵ 38.5 against 55.1 (session 6);
#: * shared with other jobs (load average 2–7): one thread wins, n = 10⁴ 2.7–3.1 s against 4.4–4.6 s,
#:   10⁵ 42–59 s against 55–60 s (session 4): a barrier-synchronised factorisation loses more to a core
#:   taken by another process than it gains from the second core.
#:
#: Campaign workers run one thread anyway (Dask sets OMP_NUM_THREADS = 1 in its worker processes).
PARALLEL_MIN_UNKNOWNS = 1_000_000


def _others_running() -> float:
    """Threads of other processes running or runnable now: /proc/loadavg's count less this process's own
    threads in state R (Linux); elsewhere the 1-minute load average less one. The snapshot is taken
    rather than the load average because the average lags by a minute: measured, a benchmark's child
    process, started right after the test suite, saw a load of 2.5 on an idle machine."""
    try:
        with open("/proc/loadavg") as fh:
            running = int(fh.read().split()[3].split("/")[0])
        ours = 0
        for path in glob.glob("/proc/self/task/*/stat"):
            try:
                with open(path) as fh:
                    ours += fh.read().rsplit(")", 1)[1].split()[0] == "R"
            except (OSError, IndexError):  # pragma: no cover - a thread that ended meanwhile
                pass
        return float(max(0, running - max(ours, 1)))
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        return max(0.0, os.getloadavg()[0] - 1.0)


def default_threads(n_unknowns: int, max_threads: int) -> int:
    """PARDISO's thread count for a matrix of ``n_unknowns`` when the caller gives none.

    ``max_threads`` is MKL's count (the cores, or MKL_NUM_THREADS / OMP_NUM_THREADS). From
    ``PARALLEL_MIN_UNKNOWNS`` on, all of them; below it, those that other processes leave idle now
    (:func:`_others_running`, rounded; one thread when that cannot be read). See
    ``PARALLEL_MIN_UNKNOWNS`` for the measurements.
    """
    max_threads = max(1, int(max_threads))
    if max_threads == 1 or n_unknowns >= PARALLEL_MIN_UNKNOWNS:
        return max_threads
    try:
        others = _others_running()
    except (AttributeError, OSError):  # pragma: no cover - no load figure on this platform
        return 1
    return int(min(max_threads, max(1, round(max_threads - others))))


#: PARDISO's improved two-level factorisation (iparm[23] = 10) on SPD matrices of at least this many unknowns.
#: Measured on the interior point's normal matrix (periodic cells, METIS order, one factorisation, median of 5):
#: from 10 369 unknowns on it is faster with the same factor, 0.48 s against 0.60 s at 316 × 316 with two
#: threads (0.82 against 0.94 with one), 0.037 against 0.048 at 112 × 112, 0.019 against 0.022 at 72 × 72 with
#: one thread; at 9 801 unknowns and below PARDISO takes another path with it, 3–5× slower (70 × 70: 0.123
#: against 0.024 s; 48 × 48: 0.037 against 0.011 s). The indefinite LDLᵀ keeps the classic algorithm: with
#: iparm[23] = 10 the bordered matrices fail.
TWO_LEVEL_MIN_UNKNOWNS = 10_000


#: An indefinite factor's solve of 2 or 3 right-hand sides is padded with zero columns to this many: PARDISO (MKL
#: 2026.2) solves 4 columns with a blocked code path that 2 and 3 miss. Measured on the bordered LDLᵀ of certified
#: sets (periodic cells, two threads, medians of 3–5): 316 × 316 (3.2·10⁵ unknowns), 1, 2, 3, 4 columns in 130, 299,
#: 361, 233 ms; 112 × 112, 16, 43, 41, 27 ms. Not for SPD factors: there 1 column is the cheapest per column, and
#: a single-precision factor's solve of 2–4 columns took 12–14× that of one (316 × 316).
PAD_RHS = 4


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
        ``PARALLEL_MIN_UNKNOWNS`` unknowns on, below it the cores other processes leave idle).
    single : factorise and solve in single precision (``iparm[27] = 1``; SPD only, chosen at the analysis).
        The values are rounded to float32, each solve takes and returns float64. Such a factor is a
        preconditioner, not a solver: its solves have a relative error of about cond · 6e-8.
    """

    name = "pardiso"

    def __init__(self, upper: sp.csr_matrix, mtype: int = 2, threads: int | None = None,
                 perm: np.ndarray | None = None, return_ordering: bool = False, single: bool = False):
        lib = _load_mkl()
        if lib is None:
            raise ImportError(f"MKL PARDISO is not available ({_MKL_ERROR})")
        self._lib = lib
        self.n = int(upper.shape[0])
        if threads is None:
            # pinned now for every later phase: PARDISO keeps per-thread state from its analysis, and a
            # caller may change MKL's global count in between (threadpoolctl, mkl.set_num_threads).
            # Measured at 10⁶ discs: analysis with 2 threads, factorisations with 1 gave an interior point
            # converging to a wrong set of a few hundred contacts
            threads = default_threads(self.n, lib.MKL_Get_Max_Threads())
        self.threads = max(1, int(threads))
        self.mtype = int(mtype)
        self.single = bool(single)
        if self.single and self.mtype != 2:
            raise ValueError(f"single=True is for SPD matrices (mtype 2), not mtype {self.mtype}: pass single=False")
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
            if self.n >= TWO_LEVEL_MIN_UNKNOWNS and perm is None:
                # the improved two-level parallel factorisation (see TWO_LEVEL_MIN_UNKNOWNS). Not with a caller's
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
        if self.mtype == -2 and 1 < r < PAD_RHS:
            bb = np.concatenate([bb, np.zeros((self.n, PAD_RHS - r))], axis=1)  # the faster blocked solve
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


class SuperLUFactor:
    """scipy SuperLU on a symmetric matrix given by its upper triangle (the plain-scipy fallback).

    SuperLU has no separate symbolic phase in scipy, so :meth:`factor` redoes
    the ordering (MMD on AᵀA + A). ``mtype`` 2 uses diagonal pivots only
    (symmetric mode, the matrix is SPD); −2 keeps partial pivoting.
    """

    name = "superlu"

    def __init__(self, upper: sp.csr_matrix, mtype: int = 2, permc_spec: str = "MMD_AT_PLUS_A"):
        self.upper = upper.tocsr()
        self.n = int(upper.shape[0])
        self.mtype = int(mtype)
        self.permc_spec = permc_spec
        self._lu = None

    def factor(self, data=None) -> "SuperLUFactor":
        if data is not None:
            self.upper.data[:] = data
        U = self.upper
        A = (U + sp.triu(U, k=1, format="csr").T).tocsc()
        if self.mtype == 2:
            self._lu = spla.splu(A, permc_spec=self.permc_spec, diag_pivot_thresh=0.0,
                                 options={"SymmetricMode": True})
        else:
            self._lu = spla.splu(A, permc_spec=self.permc_spec)
        return self

    def solve(self, b) -> np.ndarray:
        return self._lu.solve(np.asarray(b, dtype=np.float64))

    @property
    def factor_nnz(self) -> int:
        return int(self._lu.L.nnz + self._lu.U.nnz - self.n) if self._lu is not None else 0

    def free(self) -> None:
        self._lu = None


def resolve_backend(backend: str = "auto") -> str:
    """``"auto"`` → ``"pardiso"`` when MKL loads, else ``"superlu"``; checks the name."""
    if backend not in BACKENDS:
        raise InputError(f"backend {backend!r} is unknown: use one of {', '.join(BACKENDS)}")
    if backend == "auto":
        return "pardiso" if pardiso_available() else "superlu"
    if backend == "pardiso" and not pardiso_available():
        raise InputError(f"backend 'pardiso' is not available ({_MKL_ERROR}): pip install mkl, or use backend='superlu'")
    return backend


def symmetric_factor(upper: sp.csr_matrix, mtype: int = 2, backend: str = "auto", threads: int | None = None,
                     single: bool = False, return_ordering: bool = False):
    """Analysed (not yet factorised) symmetric solver for the pattern ``upper`` (see :class:`PardisoFactor`);
    ``single``: in single precision (PARDISO only; SuperLU stays in double); ``return_ordering``: PARDISO's
    METIS order kept in its ``perm`` (SuperLU has none to give)."""
    name = resolve_backend(backend)
    if name == "pardiso":
        return PardisoFactor(upper, mtype, threads, single=single, return_ordering=return_ordering)
    return SuperLUFactor(upper, mtype)


# --------------------------------------------------------------------------- the exact solve

def _finish_solution(problem, idx, sol, U0):
    N = problem.G.shape[0]
    m = problem.G.shape[1]
    f = np.zeros(N)
    f[idx] = sol[m:, 0]
    U = U0 + sol[:m, 1]
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(U))):
        return None, U0, "bordered matrix numerically singular"
    return f, U, None


def _bordered_matrix(Gw: sp.csr_matrix) -> sp.csr_matrix:
    """``[[I, G_wᵀ], [G_w, 0]]`` in CSR."""
    m = Gw.shape[1]
    return sp.bmat([[sp.identity(m, format="csr"), Gw.T], [Gw, None]], format="csr")


#: SuperLU's column ordering of the bordered matrix, by whether the problem has strain columns. Measured
#: (bordered LU of an interior point's set, seconds): free boundary (no strain columns) COLAMD 0.04 against
#: MMD_AT_PLUS_A 5.9 (rectangle 60×60, k = 4 823), 0.07 against 25 (hexagon p = 45, k = 7 740), 0.1 against
#: 54 (p = 50, k = 9 740); with the three dense strain columns MMD_AT_PLUS_A 0.24 against COLAMD 2.8
#: (periodic 64×64, k = 4 750), 0.11 against 0.20 (walls hexagon p = 40), and COLAMD 33 s at k = 11 669.
SUPERLU_ORDERING = {False: "COLAMD", True: "MMD_AT_PLUS_A"}
#: ... but where PARDISO is available (its METIS orders the discs), SuperLU gets the order of the bordered LDLᵀ
#: (:func:`_bordered_keys`: METIS on the discs, each contact after its discs) and keeps it (no pivoting: the
#: pivots are the LDLᵀ's, a tiny one taken as it is where PARDISO perturbs it; an exactly singular matrix, a
#: self-stress, stops at a zero pivot; the refinement step and the closure check stay). MMD_AT_PLUS_A is
#: fragile: measured at 112 × 112 under σ11/σ22 = 10 (HiGHS's set, k = 14 503, whose LDLᵀ has a perturbed pivot),
#: 1.9–2.3 s for this route with G's stored zeros, 91–94 s without them or with weighted strain columns; the METIS
#: order 0.37 s (1.8e6 factor entries), the MMD route's forces to 7e-14. Threshold pivoting 0.1 or 0.01 on that order:
#: 2.0–2.2 s (1.1e7 entries).
BORDERED_METIS = "METIS_BORDERED"


def _exact_superlu(problem, idx, Gc, U0, permc_spec=None, backend: str = "auto", lines=None):
    """Bordered LU (SuperLU) of ``[[I, G_Cᵀ], [G_C, 0]]``; (f, U, message), f None when C cannot be closed.

    ``permc_spec``: the ordering; None: ``BORDERED_METIS`` when ``backend`` resolves to PARDISO, else
    ``SUPERLU_ORDERING`` by whether there are strain columns. ``lines``: :func:`complete_lines` of ``idx`` if at hand.

    A set with a self-stress (rank G_C < k) makes the matrix singular; SuperLU may still return numbers
    (rounding keeps its pivots nonzero), but then the closure ``G_C U = h0_C`` fails: measured on a
    pressure hexagon p = 50, a set with one self-stress (smallest eigenvalue of G_C G_Cᵀ 1e-16 of the
    largest) was closed only to 5e-5 h_s, its forces were off by O(1) and 1 905 of them ≤ 0. Such an
    answer is not an exact solve and is not returned.
    """
    m = problem.G.shape[1]
    if permc_spec is None:
        pardiso = resolve_backend(backend) == "pardiso"
        permc_spec = BORDERED_METIS if pardiso else SUPERLU_ORDERING[bool(problem.n_strain)]
    K = _bordered_matrix(Gc).tocsc()
    perm = None
    try:
        if permc_spec == BORDERED_METIS:
            # the bordered LDLᵀ's disc-first METIS order, kept by SuperLU (no pivoting: see BORDERED_METIS)
            perm = _bordered_order(_bordered_keys(Gc, problem.n_strain), m, _pick_rows(problem, idx, 0, lines))
            lu = spla.splu(K[perm][:, perm].tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0)
        else:
            lu = spla.splu(K, permc_spec=permc_spec)
    except RuntimeError as exc:
        return None, U0, f"active set carries a self-stress (singular bordered matrix: {exc})"

    def solve(b):
        if perm is None:
            return lu.solve(b)
        x = np.empty_like(b)
        x[perm] = lu.solve(np.ascontiguousarray(b[perm]))
        return x
    r = problem.h0[idx] - Gc @ U0
    rhs = np.zeros((m + idx.size, 2))
    rhs[:m, 0] = problem.F
    rhs[m:, 1] = r
    sol = solve(rhs)
    sol += solve(rhs - K @ sol)  # one step of iterative refinement
    f, U, err = _finish_solution(problem, idx, sol, U0)
    if err:
        return None, U0, err
    closure = float(np.max(np.abs(Gc @ sol[:m, 1] - r), initial=0.0)) / problem.gap_scale
    if closure > EXACT_RESIDUAL_MAX:
        return None, U0, (f"active set carries a self-stress (the bordered LU closes C only to {closure:.2g} h_s: "
                          f"rank G_C < {idx.size})")
    return f, U, "exact solve on the active set (SuperLU)"


class _GramSolver:
    """Solves ``M x = b`` with the contact-space Gram matrix ``M = G_C G_Cᵀ`` (k × k), never formed densely.

    ``G_C = [A_d, A_ε]``: disc columns (sparse) and, for periodic cells and
    walls, three dense strain columns. M = A_dA_dᵀ + A_εA_εᵀ is dense through
    the rank-3 strain term, and A_dA_dᵀ alone is singular (the disc-balanced
    force fields, one per stress the network can carry, are its null space).
    So the rows are split into a set J of three contacts (one per direction)
    and the rest r:

    * ``K_c = A_{d,r} A_{d,r}ᵀ`` (sparse, (k−3) × (k−3)) is factorised by a
      sparse Cholesky (PARDISO or SuperLU);
    * ``M_rr = K_c + A_{ε,r} A_{ε,r}ᵀ`` is applied by the Woodbury formula
      (a 3 × 3 capacitance matrix);
    * the J rows are eliminated by their 3 × 3 Schur complement S_J.

    M is positive definite iff rank G_C = k (no self-stress); the proof is
    that K_c factorises, S_J has a Cholesky factor and is well conditioned.
    A free boundary has no strain columns: J is empty and M = K_c.
    """

    def __init__(self, Gc: sp.csr_matrix, n_strain: int, backend: str, J):
        k, m = Gc.shape
        md = m - n_strain
        self.k = k
        self.J = np.asarray(J, dtype=np.int64)
        rest = np.ones(k, dtype=bool)
        rest[self.J] = False
        self.rest = np.nonzero(rest)[0]
        Ad = Gc[:, :md].tocsr()
        Ar = Ad[self.rest]
        Kc = (Ar @ Ar.T).tocsr()
        upper = sp.triu(Kc, format="csr")
        upper.sort_indices()
        self.fac = symmetric_factor(upper, mtype=2, backend=backend).factor()
        self.ns = n_strain
        self.cond_schur = 1.0
        if n_strain:
            Ae = Gc[:, md:].toarray()
            Ae_r, Ae_J = Ae[self.rest], Ae[self.J]
            AJ = Ad[self.J]
            Y = self.fac.solve(Ae_r)                                   # K_c⁻¹ A_εr
            Cap = np.eye(n_strain) + Ae_r.T @ Y
            self._Y, self._Ae_r, self._Cap = Y, Ae_r, np.linalg.cholesky(0.5 * (Cap + Cap.T))
            MrJ = (Ar @ AJ.T).toarray() + Ae_r @ Ae_J.T                # (k−3, 3)
            MJJ = (AJ @ AJ.T).toarray() + Ae_J @ Ae_J.T
            X = self._Mrr_solve(MrJ)
            SJ = MJJ - MrJ.T @ X
            SJ = 0.5 * (SJ + SJ.T)
            self.SJ_chol = np.linalg.cholesky(SJ)                      # LinAlgError unless SPD
            ev = np.linalg.eigvalsh(SJ)
            self.cond_schur = float(ev[-1] / ev[0]) if ev[0] > 0 else np.inf
            self._MrJ, self._X = MrJ, X

    def _chol_solve(self, L, b):
        return np.linalg.solve(L.T, np.linalg.solve(L, b))

    def _Mrr_solve(self, b):
        z = self.fac.solve(b)
        return z - self._Y @ self._chol_solve(self._Cap, self._Ae_r.T @ z)

    def solve(self, b) -> np.ndarray:
        if not self.ns:
            return self.fac.solve(b)
        x = np.empty_like(b)
        xr0 = self._Mrr_solve(b[self.rest])
        xJ = self._chol_solve(self.SJ_chol, b[self.J] - self._MrJ.T @ xr0)
        x[self.rest] = xr0 - self._X @ xJ
        x[self.J] = xJ
        return x

    def free(self):
        self.fac.free()


def complete_lines(problem, idx) -> list[list[np.ndarray]]:
    """Lattice lines all of whose contacts are in C: per direction d = 1, 2, 3, a list of arrays of positions in ``idx``.

    A line is a maximal chain of contacts of one direction joined at movable
    discs: a cycle around a periodic cell, or a segment from a fixed disc (a
    wall's, a gauge pin's) to another. When all its contacts are in C, equal
    forces along it balance every disc on it, so it is a self-stress of the
    disc columns G_d alone, carried by the strain columns only. Its support is
    that line: a choice of J (:func:`_pick_rows`) off the line leaves it among
    the rows eliminated first, and the factor of G_d without J is singular.
    Two complete lines of one direction (of n1, n2 contacts; forces 1/n1 and
    −1/n2) are a self-stress of G_C itself.
    """
    idx = np.asarray(idx, dtype=np.int64)
    out: list[list[np.ndarray]] = [[], [], []]
    if idx.size == 0:
        return out
    n = problem.sample.n_discs
    movable = np.any(problem.disc_dof >= 0, axis=1)
    ci, cj, cd = problem.contact_i, problem.contact_j, problem.contact_dir.astype(np.int64) - 1
    # nodes: (disc, direction) for movable discs; each fixed end is a node of its own, so lines end there
    full = np.bincount(np.concatenate([3 * ci[movable[ci]] + cd[movable[ci]], 3 * cj[movable[cj]] + cd[movable[cj]]]),
                       minlength=3 * n)
    i, j, d = ci[idx], cj[idx], cd[idx]
    k = idx.size
    own = 3 * n + np.arange(k)
    a = np.where(movable[i], 3 * i + d, own)
    b = np.where(movable[j], 3 * j + d, own)
    inc = np.bincount(np.concatenate([a[movable[i]], b[movable[j]]]), minlength=3 * n + k)
    graph = sp.coo_matrix((np.ones(k), (a, b)), shape=(3 * n + k, 3 * n + k))
    _, label = connected_components(graph, directed=False)
    # a line is complete when each of its movable discs has all its contacts of that direction in C
    short = np.zeros(3 * n + k, dtype=bool)
    short[: 3 * n] = inc[: 3 * n] < full
    broken = np.zeros(int(label.max()) + 1, dtype=bool)
    broken[label[short]] = True
    comp = label[a]
    pos = np.nonzero(~broken[comp])[0]
    if pos.size:
        pos = pos[np.argsort(comp[pos], kind="stable")]
        for line in np.split(pos, np.nonzero(np.diff(comp[pos]))[0] + 1):
            out[int(d[line[0]])].append(line)
    return out


def _pick_rows(problem, idx, attempt: int, lines=None) -> np.ndarray:
    """Three active contacts J, one per direction, that leave G_d's other rows independent.

    In a direction with a complete lattice line (:func:`complete_lines`) J takes
    a contact of that line (its middle at attempt 0, one at random later):
    otherwise the line's self-stress is left among the rows eliminated first.
    Measured: every optimum checked under σ11/σ22 = 10 held one whole row of
    direction 1 (HiGHS's, periodic cells of 24–112 discs a side; the interior
    point's sets at 316 × 316); with J off it, the bordered LDLᵀ lost a pivot
    in all three attempts (at 316 × 316, k = 113 582: 17.1 s for the three, then
    SuperLU 10.7 s), with J on it one clean factorisation (5.9–7.2 s, METIS keys
    included). Elsewhere one contact far from the others (attempt 0) or at
    random (later attempts). ``lines``: :func:`complete_lines` of ``idx`` if at hand.
    """
    if not problem.n_strain:
        return np.zeros(0, dtype=np.int64)
    kd = problem.contact_dir[idx]
    lines = complete_lines(problem, idx) if lines is None else lines
    rng = np.random.default_rng(attempt)
    J = []
    for d in (1, 2, 3):
        if lines[d - 1]:
            cand = lines[d - 1][0]  # ascending: complete_lines keeps each line's positions in order
            J.append(int(cand[cand.size // 2]) if attempt == 0 else int(rng.choice(cand)))
            continue
        cand = np.nonzero(kd == d)[0]
        if cand.size == 0:
            cand = np.setdiff1d(np.arange(idx.size), J)
        if attempt == 0:
            J.append(int(cand[(cand.size * (2 * d - 1)) // 6]))
        else:
            J.append(int(rng.choice(np.setdiff1d(cand, J))))
    return np.array(sorted(set(J)), dtype=np.int64)


def _pcgls(A, AT, prec, b, x, scale, maxiter=100):
    """Preconditioned CGLS for a consistent ``A x = b``: minimises ``‖b − A x‖`` over x.

    ``A``/``AT`` apply A and Aᵀ, ``prec`` applies ``(AᵀA)⁻¹`` approximately (the Cholesky of the
    Gram matrix). Unlike iterative refinement of the normal equations, the residual r = b − A x
    is tracked directly, so the attainable accuracy is that of A, not of AᵀA (cond² would stall
    refinement for the ill-conditioned active networks of large samples). Returns
    (x, max|r|/scale), keeping the best iterate.
    """
    r = b - A(x)
    best_x, best = x, float(np.max(np.abs(r) / scale, initial=0.0))
    sv = AT(r)
    z = prec(sv)
    pdir = z
    gamma = float(sv @ z)
    stale = 0
    for _ in range(maxiter):
        if best < 1e-15 or gamma <= 0.0:
            break
        q = A(pdir)
        qq = float(q @ q)
        if qq <= 0.0:
            break
        alpha = gamma / qq
        x = x + alpha * pdir
        r = r - alpha * q
        err = float(np.max(np.abs(b - A(x)) / scale, initial=0.0))   # the true residual decides
        if err < 0.99 * best:
            best_x, best, stale = x, err, 0
        else:
            if err < best:
                best_x, best = x, err
            stale += 1
            if err > 10 * best or stale >= 5:  # diverging, or stagnant: an inconsistent system's least squares
                break
        sv = AT(r)
        z = prec(sv)
        gamma_new = float(sv @ z)
        pdir = z + (gamma_new / gamma) * pdir
        gamma = gamma_new
    return best_x, best


def _pcg(M, prec, b, y, residual, scale, maxiter=40):
    """Preconditioned CG for ``M y = b`` (M SPD); ``residual(y)`` gives the true b − M y. Returns (y, max|res|/scale)."""
    r = residual(y)
    best_y, best = y, float(np.max(np.abs(r) / scale, initial=0.0))
    z = prec(r)
    pdir = z
    rz = float(r @ z)
    for _ in range(maxiter):
        if best < 1e-15 or rz <= 0.0:
            break
        q = M(pdir)
        pq = float(pdir @ q)
        if pq <= 0.0:
            break
        alpha = rz / pq
        y = y + alpha * pdir
        r = r - alpha * q
        err = float(np.max(np.abs(residual(y)) / scale, initial=0.0))
        if err < best:
            best_y, best = y, err
        elif err > 10 * best:
            break
        z = prec(r)
        rz_new = float(r @ z)
        pdir = z + (rz_new / rz) * pdir
        rz = rz_new
    return best_y, best


#: Largest condition number of the 3 × 3 Schur complement S_J accepted as a rank proof.
SCHUR_COND_MAX = 1e8
#: The contact-space solve is kept only if it brings both relative residuals (equilibrium per
#: f_s or per |F_ε|, closure per mean h0) below this; otherwise the bordered SuperLU solve is used.
EXACT_RESIDUAL_MAX = 1e-9


#: A least-squares residual of the forces below this may be the rounding of an ill-conditioned
#: G_C rather than a set that does not carry the load: the bordered LU decides. Measured on two
#: periodic 96×110 cells of the paper-scale run: CGLS stalled at 4.2e-8 on a right set (certified
#: after the LU, 77 s, instead of a 380 s HiGHS fall-back) and at 3e-7 on a set 7 contacts off
#: (the LU detour only cost time there) ...
NEAR_CARRIED = 1e-7
#: ... by PARDISO's LDLᵀ of the bordered matrix (4.5 s at 10⁵ discs; measured on a periodic 316×316
#: cell, where CGLS stalled at 4.8e-8 and the LDLᵀ showed the same least-squares residual: a
#: wrong set), or, without MKL, when the set is small enough for SuperLU on the bordered matrix
#: (~10 s at 10⁴ active contacts, 140–500 s at 10⁵).
BORDERED_MAX_CONTACTS = 30000
#: With MKL, a set whose bordered LDLᵀ lost a pivot goes to SuperLU in the LDLᵀ's METIS order
#: (BORDERED_METIS) up to this many contacts. Measured (periodic cells, isotropic load): 4.9 s at 10⁵
#: discs (k = 117 590); 188 s and 5.1 GB peak at 10⁶ (k = 1 179 745, forces within 1.3e-7 of the
#: LDLᵀ's), too slow for the repair rounds that may call it again.
BORDERED_METIS_MAX_CONTACTS = 200_000


def _upper_with_diagonal(K: sp.spmatrix) -> sp.csr_matrix:
    """Upper triangle of the symmetric K in CSR with every diagonal entry stored (zeros explicit)."""
    C = sp.triu(K, format="coo")
    n = K.shape[0]
    A = sp.csr_matrix((np.concatenate([C.data, np.zeros(n)]),
                       (np.concatenate([C.row, np.arange(n)]), np.concatenate([C.col, np.arange(n)]))), shape=K.shape)
    A.sum_duplicates()
    A.sort_indices()
    return A


def _strain_weights(Gc: sp.csr_matrix, n_strain: int) -> np.ndarray:
    """Column weights W of G_C: 1 on the disc columns, 1/norm on the dense strain columns."""
    m = Gc.shape[1]
    w = np.ones(m)
    if n_strain:
        w[m - n_strain:] = 1.0 / np.maximum(np.sqrt(np.asarray(Gc[:, m - n_strain:].power(2).sum(axis=0)).ravel()),
                                            1e-300)
    return w


def _equilibrium_scale(problem) -> np.ndarray:
    """Scale of each equation of ``Gᵀ f = F``: f_s on the discs, max |F_ε| on the strain rows (as the certificate)."""
    scale = np.full(problem.n_dof, problem.force_scale)
    ns = problem.n_strain
    if ns:
        scale[-ns:] = max(float(np.abs(problem.F[-ns:]).max()), 1e-300)
    return scale


#: In the bordered LDLᵀ's order each contact comes after the block of this many consecutive disc positions (of
#: the METIS order) that holds its later disc, not right after that disc: fewer, larger supernodes. Measured on
#: the certified sets (same answers, no perturbed pivot): 316 × 316, factorisation 1.74 → 1.15 s (medians of 3;
#: B = 8: 1.27 s, 64: 1.37 s), 8.9 → 9.7 M entries in L; 10⁶ discs, 54.7 → 31.9 s, 116.6 → 125.3 M entries, the
#: whole exact solve 78 → 53 s.
BORDERED_CONTACT_BLOCK = 16


def _bordered_keys(Gw: sp.csr_matrix, n_strain: int, disc_order: np.ndarray | None = None) -> np.ndarray:
    """Sort keys of the unknowns of ``[[I, Gᵀ], [G, 0]]`` (U, then f): discs by METIS, each contact after its discs.

    The disc dofs are ordered by ``disc_order`` (perm[new] = old, every disc dof once) when given, else by
    METIS nested dissection of the disc graph of this set (the
    pattern of ``G_dᵀ G_d``); each contact comes after the later of its
    discs' dofs (at the end of its block of ``BORDERED_CONTACT_BLOCK`` disc
    positions), the dense strain dofs come last. A contact's pivot is then
    ``−|G_c|²`` less the couplings already eliminated, never a structural zero,
    and the factor has the fill of the disc stiffness. With strain columns the
    disc part G_d alone carries the self-stresses of the stresses the network
    holds (three of them, a rank deficit of 3), so three contacts J (one per
    direction, :func:`_pick_rows`) go last, with the strain dofs, as in the
    contact-space route.

    An order of the whole contact network's disc graph (the METIS order of the whole normal matrix, which
    an interior point has analysed anyway: :attr:`forcechain.solvers.ipm.NormalEquations.disc_order`)
    serves every set of its contacts: a separator of the whole graph separates each of its subgraphs.
    Measured on the final sets of 316 × 316 periodic cells (σ11/σ22 = 1, 10, 0.361): L of 9.0, 8.5, 5.2 M
    entries with the whole order against 9.7, 11.1, 5.1 M with the set's own METIS, and the bordered solve
    1.32, 1.02, 0.68 s against 1.78, 2.18, 1.06 s, the set's METIS (9.9 s at 10⁶ discs) saved.
    """
    k, m = Gw.shape
    md = m - n_strain
    Gd = Gw[:, :md].tocsr()
    if disc_order is not None:
        order_d = np.asarray(disc_order, dtype=np.int64)
        if order_d.shape != (md,):
            raise ValueError(f"disc_order has {order_d.size} entries for {md} disc unknowns: pass the order of "
                             f"this problem's disc unknowns (NormalEquations.disc_order), or None")
    else:
        pattern = _upper_with_diagonal((abs(Gd).T @ abs(Gd)).tocsr())
        pattern.data[:] = 1.0
        pattern.setdiag(float(pattern.shape[0]))
        ordering = PardisoFactor(pattern, mtype=2, return_ordering=True)
        order_d = ordering.perm.astype(np.int64)
        ordering.free()
    pos = np.empty(md, dtype=np.int64)
    pos[order_d] = np.arange(md)
    last = np.maximum.reduceat(pos[Gd.indices], Gd.indptr[:-1]) if Gd.nnz else np.zeros(k, dtype=np.int64)
    B = BORDERED_CONTACT_BLOCK
    after = (last // B + 1) * B - 0.5  # after the block of B disc positions that holds its later disc
    return np.concatenate([pos.astype(np.float64), np.full(n_strain, np.inf), after])


def _bordered_order(key: np.ndarray, m: int, J=()) -> np.ndarray:
    """Elimination order (perm[new] = old) from :func:`_bordered_keys`, the contacts J moved last."""
    key = key.copy()
    key[m + np.asarray(J, dtype=np.int64)] = np.inf
    return np.argsort(key, kind="stable")


def _exact_bordered_ldl(problem, idx, U0, keep: bool = False, lines=None, orders: int = 3,
                        disc_order: np.ndarray | None = None):
    """Bordered LDLᵀ (PARDISO, disc-first order) of a set with k ≤ m contacts; (f, U, message) or None.

    ``K = [[I, G_Cᵀ W], [W G_C, 0]]`` (W: unit-norm strain columns) is
    nonsingular iff rank G_C = k; a factorisation with no perturbed pivot and
    inertia (m, k) proves it. Its two right-hand sides give, as the bordered
    SuperLU solve does, the weighted least-squares forces of ``G_Cᵀ f = F``
    (exact when C carries the load; otherwise the U part is the residual
    mechanism, exact too, which :func:`repair_rounds` follows) and the
    minimum-norm dU closing C. Unlike the contact-space route, nothing is
    squared: the attainable residual is that of a backward-stable solve, not
    ε·cond(G_C), which is what decides a set at 10⁵ discs and more.

    ``keep``: return (f, U, message, base), base a :class:`_BorderedBase` holding the factor for
    nearby sets (the caller frees it), instead of freeing the factor. ``lines``: :func:`complete_lines` of
    ``idx`` if at hand. ``orders``: how many choices of J to try (at most three) before giving up.
    ``disc_order``: the order of the disc unknowns (:func:`_bordered_keys`), None for METIS on this set.
    """
    Gc = problem.G[idx].tocsr()
    k, m = Gc.shape
    ns = problem.n_strain
    w = _strain_weights(Gc, ns)
    Gw = (Gc @ sp.diags(w)).tocsr()
    K = _bordered_matrix(Gw)
    upper = _upper_with_diagonal(K)
    key = _bordered_keys(Gw, ns, disc_order)  # the order of the discs, once for every choice of J
    fac = None
    if ns and lines is None:
        lines = complete_lines(problem, idx)
    # J must leave G_d's other rows independent: another J if a pivot is lost
    for attempt in range(min(orders, 3) if ns else 1):
        try:
            J = _pick_rows(problem, idx, attempt, lines)
            fac = PardisoFactor(upper, mtype=-2, perm=_bordered_order(key, m, J)).factor()
        except PardisoError:
            fac = None
            continue
        if not fac.perturbed_pivots and fac.inertia == (m, k):
            break
        lost = fac.perturbed_pivots
        fac.free()
        fac = None
        if lost > ns:
            # more pivots lost than the three of J: a (near) self-stress that no choice of J removes. Measured at
            # 10⁶ discs: a mending round's set lost 13, 13 and 14 pivots in the three orders, 45 s each
            break
    if fac is None:
        return None  # no clean proof of rank k: the contact-space route and SuperLU decide
    ok = False
    try:
        out = _bordered_answer(problem, idx, Gc, w, U0, fac.solve, K)
        ok = out is not None
    finally:
        if not (keep and ok):
            fac.free()
    if out is None:
        return None
    force, U, what = out
    msg = f"exact solve on the active set (LDLᵀ of the bordered matrix, pardiso; inertia ({m}, {k}), so no self-stress{what})"
    if keep:
        return force, U, msg, _BorderedBase(problem, idx, fac, w)
    return force, U, msg


#: The bordered answer's iterative refinement stops after a step that cut its error by less than this, once the
#: answer is closed (both errors ≤ EXACT_RESIDUAL_MAX; before, it goes on while it gains at all). Measured
#: (periodic cells, the final sets): the first step gains 60–2 000×, the second at most 2.2× (316 × 316,
#: isotropic: 5.4e-14 → 2.5e-14 of the load), a third never (it was computed and dropped, 2.3 s at 10⁶ discs).
BORDERED_REFINE_GAIN = 4.0


def _bordered_answer(problem, idx, Gc, w, U0, solve, K):
    """The two answers of the bordered system of C (rows ``idx``, ``Gc = G[idx]``, column weights w).

    ``solve`` applies the inverse of ``K = [[I, G_Cᵀ W], [W G_C, 0]]`` (approximately: a factor, or a
    factor of a nearby set with its Schur complement), ``K`` applies the matrix itself, so that
    iterative refinement on the true residual brings both answers to what a backward-stable solve
    gives. Returns (force (N,), U, message tail) or None when C is not closed to ``EXACT_RESIDUAL_MAX``
    (a set with a self-stress, or a solve too poor to refine).
    """
    k, m = Gc.shape
    r = problem.h0[idx] - Gc @ U0
    rhs = np.zeros((m + k, 2))
    rhs[:m, 0] = w * problem.F
    rhs[m:, 1] = r
    F = problem.F
    fscale = _equilibrium_scale(problem)
    GcT = Gc.T.tocsr()

    def errors(sol):
        f, dU = sol[m:, 0], w * sol[:m, 1]
        return (float(np.max(np.abs(GcT @ f - F) / fscale, initial=0.0)),
                float(np.max(np.abs(Gc @ dU - r), initial=0.0)) / problem.gap_scale)
    sol = solve(rhs)
    best, best_err = sol, errors(sol)
    for _ in range(3):  # iterative refinement on the bordered system's true residual
        sol = sol + solve(rhs - K @ sol)
        err = errors(sol)
        if not max(err) < max(best_err):
            break
        gain = max(best_err) / max(max(err), np.finfo(float).tiny)
        best, best_err = sol, err
        if gain < BORDERED_REFINE_GAIN and max(err) <= EXACT_RESIDUAL_MAX:
            break  # closed, and at rounding: a further step would not pay
    f_err, u_err = best_err
    if not u_err <= EXACT_RESIDUAL_MAX:
        return None
    force = np.zeros(problem.n_contacts)
    force[idx] = best[m:, 0]
    U = U0 + w * best[:m, 1]
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(U))):
        return None
    what = "" if f_err <= EXACT_RESIDUAL_MAX else f"; the load is not carried by this set (least-squares residual {f_err:.2g})"
    return force, U, what


#: A set C' near a set C0 whose bordered LDLᵀ is at hand is solved through that factor and the Schur
#: complement of the border columns (one per contact of C' not in C0 and per contact of C0 not in C'),
#: while at most this many of them are new (the columns of earlier calls are kept, with their part of S,
#: and cost nothing again); beyond, C' is factorised afresh and becomes the base. Measured (one update
#: against one fresh solve of the same set, periodic cells, all columns new): 10⁵ discs (k = 117 590)
#: 0.41–0.59 for 1–16 columns, 0.72 for 64, 2.24 for 256; 10⁶ discs 7–28 s for 1–127 columns against 62 s.
UPDATE_MAX_COLUMNS = 128
#: ... and at most this many in all. The mending rounds of the 10⁶-disc set (a swap of ~60 contacts, then
#: overlaps closed cumulatively on U, 164 at the end) crossed 128 in all in a close round that closed 5
#: overlaps more than the round before: a fresh factorisation of 72 s there, against 10 s for the update.
UPDATE_MAX_BORDER = 512
#: ... and only for sets of more contacts than this: below, a fresh bordered LDLᵀ is as cheap as the update's
#: solves. Measured at 12 544 discs (k = 14 861): 1.06, 0.78, 0.79, 1.51 of a fresh solve (0.22 s) for 1, 4,
#: 16, 64 columns. The kept factor still serves :meth:`ExactSolver.independent_extension` at every size.
UPDATE_MIN_CONTACTS = 50_000
#: ... and the border columns are solved in blocks of at most this many floats ((m + k) per column: 64 columns
#: at 10⁵ discs, 15 at 10⁶, 400 MB a block).
UPDATE_BLOCK_FLOATS = 50_000_000


class _BorderedBase:
    r"""The bordered LDLᵀ of one active set C0, kept to solve nearby sets by their border columns.

    A set ``C' = (C0 \ R) ∪ A`` has the bordered matrix of C0 extended by one
    column per change: for a contact a of A, ``[W g_aᵀ; 0]`` (its row of G in the
    U block), for a contact r of R, the unit vector of its force ``e_r`` (with
    the row ``e_rᵀ`` this pins f_r = 0 and frees r's closure through its
    multiplier). With K0 the bordered matrix of C0 and B the border columns,

        [[K0, B], [Bᵀ, 0]] [z; y] = [b; c]:   S y = Bᵀ K0⁻¹ b − c,  z = K0⁻¹ (b − B y),  S = Bᵀ K0⁻¹ B,

    so a round of :func:`repair_rounds` costs one solve per new border column
    and two per answer, not a factorisation. S is kept between calls and grows
    by the new columns only. By Haynsworth's inertia additivity the bordered
    matrix of C' has inertia (m, |C'|), i.e. C' carries no self-stress, iff S
    has |A| positive and |R| negative eigenvalues; that and the closure of C'
    (refined on the true residual of C''s own bordered matrix) are checked.
    """

    def __init__(self, problem, idx, fac, w):
        self.problem, self.idx, self.fac, self.w = problem, idx, fac, w
        self.m = problem.G.shape[1]
        self.k = idx.size
        self.pos = np.full(problem.n_contacts, -1, dtype=np.int64)
        self.pos[idx] = np.arange(self.k)
        self.keys = np.zeros(0, dtype=np.int64)  # border columns: c ≥ 0 adds contact c, −1 − c removes contact c
        self.S = np.zeros((0, 0))

    def _columns(self, keys) -> sp.csc_matrix:
        """The border columns of ``keys``, in that order ((m + k) × len(keys))."""
        m, k = self.m, self.k
        j_add = np.nonzero(keys >= 0)[0]
        j_rem = np.nonzero(keys < 0)[0]
        Ga = (self.problem.G[keys[j_add]] @ sp.diags(self.w)).tocoo()
        rows = np.concatenate([Ga.col, m + self.pos[-1 - keys[j_rem]]])
        cols = np.concatenate([j_add[Ga.row], j_rem])
        data = np.concatenate([Ga.data, np.ones(j_rem.size)])
        return sp.csc_matrix((data, (rows, cols)), shape=(m + k, keys.size))

    def _update(self, keys):
        keep = np.isin(self.keys, keys)
        self.keys, self.S = self.keys[keep], self.S[np.ix_(keep, keep)]
        new = keys[~np.isin(keys, self.keys)]
        if new.size:
            Bo, Bn = self._columns(self.keys), self._columns(new)
            Son = np.zeros((self.keys.size, new.size))
            Snn = np.zeros((new.size, new.size))
            step = max(1, min(64, UPDATE_BLOCK_FLOATS // (self.m + self.k)))
            for j in range(0, new.size, step):
                X = self.fac.solve(Bn[:, j:j + step].toarray())
                Son[:, j:j + step] = (Bo.T @ X) if self.keys.size else 0.0
                Snn[:, j:j + step] = Bn.T @ X
            self.S = np.block([[self.S, Son], [Son.T, Snn]])
            self.keys = np.concatenate([self.keys, new])

    def _schur(self, keys) -> np.ndarray:
        """S for the border columns ``keys``, in that order (kept columns reused, new ones solved for)."""
        self._update(keys)
        order = np.argsort(self.keys)  # self.keys holds exactly keys now, in its own order
        sel = order[np.searchsorted(self.keys[order], keys)]
        return self.S[np.ix_(sel, sel)]

    def solve(self, idx_new, U0):
        """(force, U, message) on the set ``idx_new`` (sorted), or None (too far from C0, a self-stress, or
        not closed): the caller then factorises C' afresh."""
        idx_new = np.asarray(idx_new, dtype=np.int64)
        in_new = np.zeros(self.problem.n_contacts, dtype=bool)
        in_new[idx_new] = True
        add = idx_new[self.pos[idx_new] < 0]
        rem = self.idx[~in_new[self.idx]]
        keys = np.concatenate([add, -1 - rem])
        if keys.size > UPDATE_MAX_BORDER or np.count_nonzero(~np.isin(keys, self.keys)) > UPDATE_MAX_COLUMNS:
            return None
        S = self._schur(keys)
        na = add.size
        if keys.size:
            # the inertia of S on its Jacobi scaling (a congruence: the same inertia). An added contact's column
            # (U units) and a removed contact's (force units) differ in scale by up to 1e14: at 10⁶ discs S's
            # diagonal ran from 2.5e-7 to 4.5e7, and on S itself an eigenvalue of 1.4e-15 of the largest read as
            # singular where the scaled S had (77, 3) with its smallest |eigenvalue| 1.5e-8
            dg = np.abs(np.diag(S))
            if not np.all(dg > 0.0):
                return None
            ev = np.linalg.eigvalsh(0.5 * (S + S.T) / np.sqrt(np.outer(dg, dg)))
            scale = max(float(np.abs(ev).max()), 1e-300)
            if (np.count_nonzero(ev > 1e-14 * scale) != na
                    or np.count_nonzero(ev < -1e-14 * scale) != rem.size):
                return None  # the bordered matrix of C' is singular or has the wrong inertia: a self-stress
            S_lu = sla.lu_factor(S)
        B = self._columns(keys)
        m, k = self.m, self.k
        n_new = idx_new.size
        # positions in the extended unknowns of C''s contacts: kept ones in the C0 block, added ones in the border
        kept_pos = self.pos[idx_new]
        is_add = kept_pos < 0
        add_slot = np.searchsorted(add, idx_new[is_add])  # add is sorted (idx_new is)
        solve0 = self.fac.solve

        def solve_new(rhs):  # rhs of C''s own bordered system (m + |C'|, 2) → its solution
            b = np.zeros((m + k, rhs.shape[1]))
            b[:m] = rhs[:m]
            b[m + kept_pos[~is_add]] = rhs[m:][~is_add]
            c = np.zeros((keys.size, rhs.shape[1]))
            c[add_slot] = rhs[m:][is_add]
            if keys.size:
                y = sla.lu_solve(S_lu, B.T @ solve0(b) - c)
                z = solve0(b - B @ y)
            else:
                y, z = c, solve0(b)
            out = np.empty((m + n_new, rhs.shape[1]))
            out[:m] = z[:m]
            out[m:][~is_add] = z[m + kept_pos[~is_add]]
            out[m:][is_add] = y[add_slot]
            return out
        Gc = self.problem.G[idx_new].tocsr()
        Gw = (Gc @ sp.diags(self.w)).tocsr()
        got = _bordered_answer(self.problem, idx_new, Gc, self.w, U0, solve_new, _bordered_matrix(Gw))
        if got is None:
            return None
        force, U, what = got
        return force, U, (f"exact solve on the active set (LDLᵀ of a nearby set's bordered matrix, pardiso, bordered "
                          f"by the {na} contact(s) added and {rem.size} removed; inertia ({m}, {n_new}), so no "
                          f"self-stress{what})")

    def independent(self, candidates, rtol: float = 1e-8) -> np.ndarray:
        """The contacts of ``candidates`` (not in C0, in order of priority, at most ``UPDATE_MAX_COLUMNS``) that
        can join C0 one after another without a self-stress: greedy pivoted Cholesky of their Schur complement.

        For a contact a outside C0, ``S_aa = (W g_a)ᵀ P (W g_a)`` with P the projector on the mechanisms of
        C0: the part of its row that C0's rows do not span. Taken in order, a contact joins when what is
        left of it after those already taken is above ``rtol`` of its row's ``|W g_a|²``; the others would
        close a self-stress with them and C0.
        """
        cand = np.asarray(candidates, dtype=np.int64)
        cand = cand[self.pos[cand] < 0][:UPDATE_MAX_COLUMNS]
        if cand.size == 0:
            return cand
        S = self._schur(cand)
        row2 = np.asarray((self.problem.G[cand] @ sp.diags(self.w)).power(2).sum(axis=1)).ravel()
        taken = []
        L = np.zeros((cand.size, cand.size))
        for j in range(cand.size):
            d = S[j, j]
            if taken:
                y = sla.solve_triangular(L[:len(taken), :len(taken)], S[taken, j], lower=True)
                d -= float(y @ y)
            if not d > rtol * row2[j]:
                continue
            if taken:
                L[len(taken), :len(taken)] = y
            L[len(taken), len(taken)] = np.sqrt(d)
            taken.append(j)
        return cand[taken]

    def free(self):
        self.fac.free()


def _exact_gram(problem, idx, U0, backend, lines=None):
    """Contact-space solve of a set with k ≤ m contacts; (f, U, message) or None (caller uses SuperLU).

    ``lines``: :func:`complete_lines` of ``idx`` if at hand."""
    Gc = problem.G[idx].tocsr()
    k, m = Gc.shape
    # Column scaling W: the dense strain columns (entries O(a), norm O(√k)) are scaled to unit
    # norm so that M = G_C W G_Cᵀ is balanced. The exact solutions do not depend on W:
    # f solves G_Cᵀ f = F (consistent) and any dU with G_C dU = r will do.
    ns = problem.n_strain
    w = _strain_weights(Gc, ns)
    Gw = (Gc @ sp.diags(np.sqrt(w))).tocsr()
    gram = None
    if ns and lines is None:
        lines = complete_lines(problem, idx)
    for attempt in range(3):
        try:
            gram = _GramSolver(Gw, problem.n_strain, backend, _pick_rows(problem, idx, attempt, lines))
        except (PardisoError, np.linalg.LinAlgError, RuntimeError):
            gram = None
            continue
        if gram.cond_schur <= SCHUR_COND_MAX:
            break
        gram.free()
        gram = None
    if gram is None:
        return None
    GcT = Gc.T.tocsr()
    try:
        # forces: weighted least squares of G_Cᵀ f = F, f = M⁻¹ G_C W F (exact when C carries F)
        F = problem.F
        fscale = _equilibrium_scale(problem)
        sw = np.sqrt(w)
        f = gram.solve(Gc @ (w * F))
        f, f_err = _pcgls(lambda x: sw * (GcT @ x), lambda v: Gc @ (sw * v), gram.solve, sw * F, f, sw * fscale)
        # displacements: W-minimum-norm dU with G_C dU = r, dU = W G_Cᵀ y, M y = r
        r = problem.h0[idx] - Gc @ U0

        def M(y):
            return Gc @ (w * (GcT @ y))
        y, u_err = _pcg(M, gram.solve, r, gram.solve(r), lambda y: r - M(y), problem.gap_scale)
        dU = w * (GcT @ y)
    finally:
        gram.free()
    if u_err > EXACT_RESIDUAL_MAX:
        return None  # the Gram matrix was too ill-conditioned for its factor to converge: SuperLU decides
    # The closure G_C U = h0_C is consistent whenever M is positive definite, so its convergence shows
    # that the factor is good enough; forces that still leave a residual are then the least-squares
    # answer of an inconsistent G_Cᵀ f = F (C does not carry the load: a wrong set, which the
    # certificate rejects and repair_rounds mends), and SuperLU would only find the same answer slowly.
    carried = f_err <= EXACT_RESIDUAL_MAX
    if not carried and f_err < NEAR_CARRIED and (k <= BORDERED_MAX_CONTACTS or backend == "pardiso"):
        return None  # within reach of rounding of cond(G_C): a direct bordered solve (not squared) decides
    if not carried:
        # least squares reached when the normal residual G_C W (F − G_Cᵀ f) vanishes; if it does not,
        # the factor was too poor for CGLS (corner struts, huge force ratios): SuperLU decides
        nres = Gc @ (w * (F - GcT @ f))
        if float(np.abs(nres).max()) > 1e-9 * max(float(np.abs(Gc @ (w * F)).max()), 1e-300):
            return None
    force = np.zeros(problem.n_contacts)
    force[idx] = f
    U = U0 + dU
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(U))):
        return None
    what = "" if carried else f"; the load is not carried by this set (least-squares residual {f_err:.2g})"
    return force, U, (f"exact solve on the active set (Cholesky of G_C G_Cᵀ, {gram.fac.name}; "
                      f"positive definite, so no self-stress{what})")


def exact_on_active_set(problem, active, U0, *, permc_spec: str | None = None, backend: str = "auto"):
    """Exact (f, U) on the active set C; returns (force, U, message), force None on failure.

    The equations are ``G_Cᵀ f_C = F`` (m equations, k = |C| unknowns) and
    ``G_C U = h0_C`` (k equations, m unknowns). Both are solved through the
    contact-space Gram matrix ``M = G_C G_Cᵀ`` (k × k), positive definite
    exactly when rank G_C = k, i.e. C carries no self-stress:

    * ``f_C = M⁻¹ G_C F`` — the least-squares solution of ``G_Cᵀ f = F``,
      exact when the load is carried by C;
    * ``U = U0 + G_Cᵀ M⁻¹ r`` with ``r = h0_C − G_C U0`` — the minimum-norm
      correction closing every contact of C, so that the undetermined motions
      (rattlers, sideways slides of line discs, other mechanisms) stay where
      U0 put them.

    M is applied through one sparse Cholesky factorisation (see
    :class:`_GramSolver`: the dense strain columns are handled by a rank-3
    Woodbury update and a 3 × 3 Schur complement), used as the preconditioner
    of CGLS (forces) and CG (displacements) on the true residuals, which brings
    both answers to rounding even when cond(M) = cond(G_C)² is near 1/ε. This is
    the same solution as the bordered system ``[[I, G_Cᵀ], [G_C, 0]]`` (whose
    Schur complement is −M) in O(n) memory. When k > m the set carries a
    self-stress (by counting) and None is returned. If the factorisation
    fails, SuperLU on the bordered matrix decides, as before.

    ``backend``: ``"auto"`` (PARDISO when MKL loads, else SuperLU),
    ``"pardiso"`` or ``"superlu"``; ``permc_spec`` is SuperLU's ordering of the
    bordered matrix (None: ``BORDERED_METIS`` with PARDISO, else ``SUPERLU_ORDERING``, by whether there are
    strain columns).
    """
    with ExactSolver(problem, backend=backend, permc_spec=permc_spec, reuse=False) as exact:
        return exact(active, U0)


class ExactSolver:
    """Exact solves (:func:`exact_on_active_set`) on a sequence of nearby active sets of one problem.

    With ``reuse`` (and PARDISO), the bordered LDLᵀ of the first set solved by it
    is kept, and a later set of more than ``UPDATE_MIN_CONTACTS`` contacts that differs from it by
    at most ``UPDATE_MAX_BORDER`` contacts (at most ``UPDATE_MAX_COLUMNS`` of them not seen in earlier
    calls) is solved through that factor and the Schur complement of its changes
    (:class:`_BorderedBase`): what :func:`repair_rounds` needs, one
    factorisation for all its rounds instead of one per round. A set that is too
    far, or whose update fails its checks, is solved afresh and, if it is that
    large, becomes the base; smaller sets leave the first factor in place, which
    :meth:`independent_extension` uses at every size. Use as a context manager
    (or call :meth:`close`) to free the kept factor.

    ``quick`` (PARDISO only): a set whose bordered LDLᵀ loses a pivot in the first choice of J is given up at
    once, without the other two choices, the contact-space route or SuperLU: for a set an interior point
    offers before it has settled (:data:`forcechain.solvers.ipm.EARLY_MU`), which its next iterations
    replace if it is wrong. Measured at 10⁶ discs: such a set (372 undecided contacts) took three
    factorisations of 50 s, each with one lost pivot, and 26 s in the contact-space route, before the next
    iteration's set.

    ``disc_order``: an elimination order of the disc unknowns for every bordered LDLᵀ (perm[new] = old; the
    whole normal matrix's METIS order, :attr:`forcechain.solvers.ipm.NormalEquations.disc_order`), instead of
    METIS on each set (see :func:`_bordered_keys`).
    """

    def __init__(self, problem, *, backend: str = "auto", permc_spec: str | None = None, reuse: bool = True,
                 quick: bool = False, disc_order: np.ndarray | None = None):
        self.problem = problem
        self.quick = quick
        self.disc_order = disc_order
        self.backend = resolve_backend(backend)
        self.permc_spec = permc_spec
        self.reuse = reuse and self.backend == "pardiso"
        self._base = None
        self.updates = 0  # solves done through the kept factor

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def independent_extension(self, active, candidates) -> np.ndarray:
        """Contacts of ``candidates`` (in order of priority) that can join ``active`` without a self-stress, when
        the kept factor is that of ``active`` (:meth:`_BorderedBase.independent`); else an empty array."""
        idx = np.nonzero(np.asarray(active, dtype=bool))[0]
        if self._base is None or not np.array_equal(self._base.idx, idx):
            return np.zeros(0, dtype=np.int64)
        return self._base.independent(candidates)

    def close(self):
        if self._base is not None:
            self._base.free()
            self._base = None

    def __call__(self, active, U0):
        problem = self.problem
        active = np.asarray(active, dtype=bool)
        idx = np.nonzero(active)[0]
        U0 = np.asarray(U0, dtype=np.float64)
        if idx.size == 0:
            return None, U0, "empty active set"
        name = self.backend
        if idx.size > problem.n_dof:
            return None, U0, (f"active set carries a self-stress ({idx.size} active contacts > "
                              f"{problem.n_dof} degrees of freedom)")
        if self._base is not None and idx.size > UPDATE_MIN_CONTACTS:
            out = self._base.solve(idx, U0)
            if out is not None:
                self.updates += 1
                return out
        out = None
        # the complete lattice lines of the set, once for every route that picks J (_pick_rows)
        lines = complete_lines(problem, idx) if problem.n_strain else None
        if name == "pardiso":
            # a set too small for updates leaves the first set's factor in place (for independent_extension)
            keep = self.reuse and (self._base is None or idx.size > UPDATE_MIN_CONTACTS)
            out = _exact_bordered_ldl(problem, idx, U0, keep=keep, lines=lines, orders=1 if self.quick else 3,
                                      disc_order=self.disc_order)
            if out is not None and keep:
                self.close()
                self._base = out[3]
                out = out[:3]
            if out is None and self.quick:
                return None, U0, ("no exact solve on this set in a quick try: the bordered LDLᵀ in the first choice "
                                  "of J gave no proof of rank (a self-stress, or a J that a thorough try would change)")
        if out is None:
            out = _exact_gram(problem, idx, U0, name, lines=lines)
        if out is not None:
            return out
        if name == "pardiso" and idx.size > BORDERED_METIS_MAX_CONTACTS:
            # SuperLU's LU of the bordered matrix in the METIS order took 4.9 s at 10⁵ discs (k = 117 590, forces
            # to 4e-10 of the certified ones) but 188 s at 10⁶, and repair rounds or an interior point's later sets
            # would call it again and again: give up on this set
            return None, U0, (f"no exact solve on this set: the bordered LDLᵀ lost a pivot and the contact-space "
                              f"route did not converge ({idx.size} contacts; SuperLU is not tried above "
                              f"{BORDERED_METIS_MAX_CONTACTS})")
        return _exact_superlu(problem, idx, problem.G[idx], U0, self.permc_spec, backend=name, lines=lines)


# --------------------------------------------------------------------------- active-set repair

#: repair_rounds treats a set as not carrying the load above this equilibrium residual (relative, as the
#: certificate's), its tolerance: below it the set may certify once U is mended. Measured on a
#: periodic 316×316 cell: an interior point's set left 6e-9 and was sent down the add-contacts
#: branch at the former 1e-10, which made it worse.
CARRIED_RTOL = CERTIFICATE_TOL
#: ... and a residual above this is not rounding (exact sets leave 1e-15 to 1e-13, default campaign): a set
#: within CARRIED_RTOL with nothing else to mend goes to the add-contacts branch instead of being given up.
#: Measured on a pressure block 56×64 under σ = (0.8, 1.2, 0) (default campaign): the interior point's set
#: left 3e-9, which the stress of eq. 3, summed over the boundary, turned into 2.7e-8 (the certificate
#: failed); HiGHS's set had 2 more contacts.
EXACT_RTOL = 1e-11

#: repair_rounds gives up on a set that does not carry the load once REPAIR_STALLS rounds in a row
#: have not brought its equilibrium residual below REPAIR_PROGRESS times the round's before: the
#: contacts that close first along the residual mechanism are not the missing ones. Measured: a
#: periodic 316×316 set missing a straight chain of 18 contacts (4.8e-4 f_s) kept its residual
#: 4.796e-8 to four digits through four rounds (15 contacts added, ratios 0.99986–0.99999; eight
#: rounds cost 39 s before an earlier interior-point set certified), while a 40×40 set missing its
#: strongest contact lost 0.6–1.9 % of its residual per round until round 6 brought the contact in.
REPAIR_PROGRESS = 0.999
REPAIR_STALLS = 2
#: ... but only on sets of more contacts than this, whose rounds are expensive (also as Schur-complement updates
#: of a kept factor: measured without the rule, the update rounds of a periodic 112×112 set under σ11/σ22 = 3
#: took 12 s in vain, and at 10⁶ discs eight update rounds, 7–36 s each, did not carry the load either): below it a round costs a
#: fraction of a second and the whole budget is cheaper than a HiGHS fall-back. Measured on both sides: a
#: pressure block 56×64 under σ = (1.82, 0.18, 0) (k = 5 184, default campaign) moved its residual by
#: 0.05–0.13 % in each of rounds 1–4, round 5 (16 contacts) carried the load, and it certified in 0.7 s, where
#: the stall rule had sent it to HiGHS (25 s); a periodic 112×112 cell under σ11/σ22 = 3 (k = 14 513) spent
#: 9 s in eight vain rounds without the rule before its widened set certified in 0.6 s.
REPAIR_STALL_MIN_CONTACTS = 10_000
#: The add rounds bring in 1, 2, 4, … groups (a contact or a straight chain, see _closing_groups), starting
#: from this fraction of the set's contacts (at least 1): what a large set misses is spread over many weak
#: candidates. Measured on the 10⁶-disc interior point's set (k = 1 179 745, least-squares residual 2.4e-8):
#: its first 1, 2 groups moved the residual by < 0.1 % (the stall rule ended the rounds), 20 groups brought it
#: to 1.5e-8 and 60 to 7e-9.
REPAIR_FIRST_TAKE = 5e-5


def _residual_mechanism(problem, active, res) -> np.ndarray:
    """The mechanism of C that the least-squares residual ``res = F − G_Cᵀ f`` stands for: ``v`` with
    ``G_C v = 0`` and ``F·v > 0``.

    The exact routes weight the dense strain equations (``_strain_weights``): their least-squares forces
    make ``G_C W² res = 0``, not ``G_C res = 0``. The disc part of ``res`` is the mechanism's; its strain part
    is scaled by w² (~1/k), and taken unscaled it dominates ``G res`` with an affine rate, the same for every
    contact of a direction, whatever the set misses. So the strain part is fitted anew, as the least-squares
    solution of ``G_Cε v_ε = −G_Cd res_d`` (three unknowns), which is right whatever weights the route used.
    Measured on a periodic 112×112 set without a chain of 4 contacts: ``|G_C res| / |res|`` 0.99,
    ``|G_C v| / |v|`` 1.5e-10."""
    ns = problem.n_strain
    if not ns:
        return res
    md = problem.n_dof - ns
    Gc = problem.G[np.nonzero(active)[0]]
    Ge = Gc[:, md:].toarray()
    b = -(Gc[:, :md] @ res[:md])
    x = np.linalg.lstsq(Ge, b, rcond=None)[0]
    v = res.copy()
    v[md:] = x
    if float(problem.F @ v) < 0.0:
        v = -v
    return v


#: A straight chain of free discs is followed at most this far along its lattice line (see _closing_groups).
CHAIN_MAX_LENGTH = 1024


def _closing_groups(problem, active, force, gap, rate, res):
    """What can enter C along the residual mechanism, in the order it closes: ``(t, ptr, members)``.

    The ratio test of the primal simplex along the mechanism v (``rate = G v``) must not treat the discs
    that carry no force and no load as fixed (rattlers: v = 0 on them, as the residual is): they are free
    to move out of the way, so a contact between two of them, or from a held disc to one of them, never has
    to close. A free disc takes up force only where two held discs squeeze it along a lattice line: a
    straight chain a → r_1 → … → b of contacts of one direction closes as a whole, when its ``Σ gap``
    (which does not depend on where the free discs sit) is used up at the rate ``Σ rate``.

    Groups: each open contact between two held discs (held: a contact of C carrying force, a residual on
    the disc, or no degrees of freedom of its own: pinned and wall discs) with ``rate > 0``, and each
    such chain with ``Σ rate > 0``. Group g, by closing time ``t[g]`` ascending, has the contacts
    ``members[ptr[g]:ptr[g + 1]]``.

    Measured on sets without one straight chain of C* (2 to 5 contacts, 1e-4 to 1e-1 f_s; periodic
    112×112 under σ = (1, 1, 0) and (1.5, 0.5, 0), walls 60×60 under (1.6, 0.4, 0.2), pressure 80×80): the
    first round brought C* back in 40 of 42 cases and the second in the other 2; the former ratio test, on
    single contacts along r itself, failed in 22 of them and took 2–4 rounds in the others. On the 10⁶-disc
    interior point's set 14 of its former first 20 picks had a free disc at an end.
    """
    from ..solution import ACTIVE_RTOL
    n = problem.sample.n_discs
    ci, cj = problem.contact_i, problem.contact_j
    cd = problem.contact_dir.astype(np.int64)
    dd = np.asarray(problem.disc_dof)
    carrying = active & (force > ACTIVE_RTOL * problem.force_scale)
    held = np.zeros(n, dtype=bool)
    held[ci[carrying]] = True
    held[cj[carrying]] = True
    has = dd >= 0
    disc_res = np.zeros(dd.shape)
    disc_res[has] = res[dd[has]]
    held |= ~has.all(axis=1) | (disc_res != 0.0).any(axis=1)
    is_open = ~active
    single = np.nonzero(is_open & held[ci] & held[cj] & (rate > 0))[0]
    # chains: from a held tail over a free head, walked along the line (all walkers at once) to a held disc
    by = np.full((n, 4), -1, dtype=np.int64)
    by[ci, cd] = np.arange(problem.n_contacts)
    start = np.nonzero(is_open & held[ci] & ~held[cj])[0]
    g_sum, r_sum = gap[start].copy(), rate[start].copy()
    walker, cur = np.arange(start.size), start
    mem_w, mem_c, done = [walker], [cur], np.zeros(start.size, dtype=bool)
    for _ in range(CHAIN_MAX_LENGTH):
        nxt = by[cj[cur], cd[cur]]
        go = nxt >= 0
        walker, nxt = walker[go], nxt[go]
        if walker.size == 0:
            break
        g_sum[walker] += gap[nxt]
        r_sum[walker] += rate[nxt]
        mem_w.append(walker)
        mem_c.append(nxt)
        end = held[cj[nxt]]
        done[walker[end]] = True
        walker, cur = walker[~end], nxt[~end]
    chain = done & (r_sum > 0)
    # one group per single contact, then one per chain; each member labelled by its group
    chain_group = np.cumsum(chain) - 1 + single.size
    mw, mc = np.concatenate(mem_w), np.concatenate(mem_c)
    keep = chain[mw]
    group = np.concatenate([np.arange(single.size), chain_group[mw[keep]]])
    contact = np.concatenate([single, mc[keep]])
    t = np.concatenate([np.maximum(gap[single], 1e-13 * problem.gap_scale) / rate[single],  # ties of closed
                        np.maximum(g_sum[chain], 1e-13 * problem.gap_scale) / r_sum[chain]])  # ones: fastest first
    order = np.argsort(t, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    by_rank = np.argsort(rank[group], kind="stable")  # a chain's contacts stay in their order along the line
    ptr = np.concatenate([[0], np.cumsum(np.bincount(rank[group], minlength=order.size))])
    return t[order], ptr, contact[by_rank]


def repair_rounds(problem, active, force, U, *, rounds: int = 8, close_rounds: int = 8, backend: str = "auto",
                  exact: "ExactSolver | None" = None):
    """Mend an active set that is almost right: yields ``(active, force, U, message)`` once per round.

    A method that identifies C from an approximate optimum can misjudge the few
    contacts whose force is far below the typical one (on a free boundary: short
    chains with f ~ 1e-6 f_s, below an interior-point method's resolution) or
    whose gap is far below the typical one. The exact solve on such a set then
    leaves a residual, and this function iterates on the set, one exact solve
    (one factorisation) per round, as a primal–dual active-set method does:

    * if equilibrium fails (the load is not carried by C, ``CARRIED_RTOL``), or
      holds within the tolerance but above rounding (``EXACT_RTOL``) with
      nothing else to mend, what closes first along the mechanism left by C
      (that of the least-squares residual r, ``_residual_mechanism``, moved
      along as in the ratio test of the primal simplex) enters C: single
      contacts between held discs and straight chains of free discs, each as
      one group (``_closing_groups``), 1, 2, 4, … groups a round (from
      ``REPAIR_FIRST_TAKE`` of the set's size on a large set);
    * if C carries the load (within ``CARRIED_RTOL``) and some of its contacts
      carry no force (none below −``CARRIED_RTOL``·f_s), those leave C, no
      force changing, and any overlaps are closed on U as below;
    * otherwise contacts of C with a force ≤ 0 leave C and contacts outside C
      with a negative gap (an interpenetration) enter it;
    * if all forces are positive and only gaps are negative, the set is right
      and U is not: U is not unique on C, and the overlapping contacts are
      closed as constraints on U alone (cumulatively over the rounds), the
      forces kept (when those closed in earlier rounds close a self-stress
      with C, the present ones alone). Measured on a walls hexagon p = 40: the
      right set, solved from an interior point's U, overlapped 24 open
      contacts by up to 9e-3 h_s; five such rounds certified it.

    ``force, U`` are the exact solution on ``active`` that failed its
    certificate. ``rounds`` bounds the rounds that change C and
    ``close_rounds`` those that close overlaps on U alone (a pressure block
    56×64 needed 4 and 5). The caller certifies each yielded solution and
    stops at the first that passes; the rounds end early when a set repeats,
    when nothing is left to change, when a set carries a self-stress, or, on a
    large set, when the contacts added have stopped reducing the equilibrium
    residual (``REPAIR_STALLS``).

    ``exact``: the :class:`ExactSolver` to use (the caller's, holding the factor of the set that failed, so
    that the rounds are Schur-complement updates of it); None: one of its own, freed when the rounds end.
    """
    if exact is None:
        with ExactSolver(problem, backend=backend) as own:
            yield from repair_rounds(problem, active, force, U, rounds=rounds, close_rounds=close_rounds, exact=own)
        return
    from ..solution import ACTIVE_RTOL
    fs, hs = problem.force_scale, problem.gap_scale
    G, h0, F = problem.G, problem.h0, problem.F
    eq_scale = _equilibrium_scale(problem)
    active = np.asarray(active, dtype=bool).copy()
    seen = {active.tobytes()}
    take = max(1, int(round(REPAIR_FIRST_TAKE * active.sum())))
    closing = None  # open contacts closed as constraints on U only (see below)
    prev_worst, stalls = np.inf, 0
    closed = 0  # rounds that closed overlaps on U alone, budgeted apart from those that change C
    for r in range(rounds + close_rounds):
        if r - closed >= rounds:
            return
        gap = h0 - G @ U
        res = F - G.T @ force
        worst = float(np.max(np.abs(res) / eq_scale, initial=0.0))
        forceless_out = f"contacts without force left out; active set mended in {r + 1} round(s)"
        # mend: "add" (ratio test), "swap" (drop forces ≤ 0, add overlaps) or "close" (U only)
        if worst > CARRIED_RTOL:
            mend = "add"
        else:
            neg = active & (force <= ACTIVE_RTOL * fs)
            pen = ~active & (gap < -1e-12 * hs)
            if neg.any() and float(force[neg].min()) >= -CARRIED_RTOL * fs:
                # C carries the load (within the tolerance) and its contacts without force carry none to within
                # it either: they leave C and no force changes. Swapping them for the overlapping contacts cycles:
                # the overlaps are U's motions along C's mechanisms (rattlers, floppy groups), and a contact
                # closed there carries no force in its turn. At 10⁶ discs (residual 5e-9, 40–65 forces within
                # ±2e-9 f_s and 40–59 overlaps each round) seven swap rounds never certified; dropping them and
                # closing the overlaps on U (below) certified in seven close rounds. On a pressure block a set
                # carrying the load to 2.6e-15 with 9 such contacts had spent its whole budget on swaps too
                active = active & ~neg
                force = np.where(neg, 0.0, force)
                neg = np.zeros_like(neg)
                if not pen.any():
                    yield active, force, U, forceless_out
                    continue
            if neg.any():  # a force below −CARRIED_RTOL·f_s: the set is wrong
                mend = "swap"
            elif pen.any():
                if closed >= close_rounds:
                    return
                mend = "close"
                closed += 1
            elif worst > EXACT_RTOL:
                # within the tolerance but not rounding: a set missing weak contacts, whose residual the
                # certificate's stress test (eq. 3, a sum over the boundary) can see summed beyond it. The set
                # as it stands has been offered (it may certify); the ratio test goes on from it
                mend = "add"
            else:
                return  # nothing to mend: the failure is elsewhere
        if mend == "add":
            stalls = stalls + 1 if worst > REPAIR_PROGRESS * prev_worst else 0
            if stalls >= REPAIR_STALLS and active.sum() > REPAIR_STALL_MIN_CONTACTS:
                return  # the added contacts do not take up the load: this set is not almost right
            prev_worst = worst
            # the load is not carried. The least-squares residual r = F − G_Cᵀ f stands for a mechanism v of
            # C (G_C v = 0) along which the load does work F·v > 0: the primal simplex ratio test along it
            # names what closes first and so must take up force, the first of t = gap / (G v) over G v > 0,
            # for single contacts between held discs and for straight chains of free discs as a whole
            rate = G @ _residual_mechanism(problem, active, res)
            t_close, ptr, members = _closing_groups(problem, active, force, gap, rate, res)
            if t_close.size == 0:
                return
            pick = members[:ptr[min(take, t_close.size)]]
            take *= 2
            new = active.copy()
            new[pick] = True
        elif mend == "close":
            # the forces are right (equilibrium holds, all positive); only U overlaps open contacts. U is not
            # unique on C (its mechanisms: rattlers, sideways slides, floppy groups), and the minimum-norm
            # correction from the method's U moved a mechanism into a neighbour: close the overlapping contacts
            # too, as constraints on U alone (cumulatively, so that a mended overlap stays mended), keep f
            closing = pen if closing is None else closing | pen
            f_closing, U1, msg = exact(active | closing, U)
            if f_closing is None and (closing & ~pen).any():
                # those closed in earlier rounds now close a self-stress with C and the present overlaps: close
                # the present ones alone (a pressure hexagon of 9 rings needed it in its third round)
                closing = pen
                f_closing, U1, msg = exact(active | closing, U)
            if f_closing is None:
                return  # the overlapping contacts cannot all be closed with C (a self-stress): give up
            U = U1
            yield active, force, U, (f"{msg} for U on C and {int(closing.sum())} overlapping contact(s); "
                                     f"active set mended in {r + 1} round(s)")
            continue
        else:
            new = (active & ~neg) | pen
        key = new.tobytes()
        if key in seen:
            return
        seen.add(key)
        f1, U1, msg = exact(new, U)
        if f1 is None:
            return
        active, force, U = new, f1, U1
        yield active, force, U, f"{msg}; active set mended in {r + 1} round(s)"
