"""Sparse symmetric factorisation back ends and their choice.

``"pardiso"`` — MKL PARDISO (:mod:`.pardiso`): METIS ordering, a symbolic analysis reused across numerical
factorisations, SPD Cholesky and indefinite LDLᵀ; ``"cholmod"`` — CHOLMOD through ``cholespy`` (SPD only,
which reorders on every factorisation; the viscous solver's optional back end); ``"superlu"`` — scipy's
SuperLU, always there (no separate symbolic phase: each factorisation reorders). ``"auto"`` takes the first
available of PARDISO, CHOLMOD (where the caller allows it) and SuperLU. Every factor has the same
interface: ``factor(data)`` on the analysed pattern, ``solve(b)``, ``factor_nnz``, ``free()``.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ...errors import InputError
from ..settings import check_backend
from .pardiso import PardisoFactor, mkl_error, pardiso_available

__all__ = ["BACKENDS", "SuperLUFactor", "CholmodFactor", "check_backend", "resolve_backend", "symmetric_factor",
           "upper_with_diagonal", "cholmod_available", "pardiso_available"]

#: Back ends of the exact solve and the interior point (``backend=``); the viscous solver also takes "cholmod".
BACKENDS = ("auto", "pardiso", "superlu")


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


class CholmodFactor:
    """CHOLMOD (``cholespy``) on an SPD matrix given by its upper triangle; each factorisation reorders.

    Measured ~100× slower than PARDISO on the interior point's matrices (it reorders with METIS on every call
    and bundles reference BLAS); kept as the viscous solver's optional back end."""

    name = "cholmod"

    def __init__(self, upper: sp.csr_matrix, mtype: int = 2):
        if mtype != 2:
            raise InputError(f"backend 'cholmod' factorises SPD matrices only (mtype 2, not {mtype}): use pardiso or "
                             "superlu")
        self.upper = upper.tocsr()
        self.n = int(upper.shape[0])
        self._fac = None

    def factor(self, data=None) -> "CholmodFactor":
        import cholespy
        if data is not None:
            self.upper.data[:] = data
        U = self.upper
        # the CSR of the upper triangle is the CSC of the lower one
        self._fac = cholespy.CholeskySolverD(self.n, U.indptr.astype(np.int32), U.indices.astype(np.int32),
                                             np.ascontiguousarray(U.data), cholespy.MatrixType.CSC)
        return self

    def solve(self, b) -> np.ndarray:
        b = np.ascontiguousarray(b, dtype=np.float64)
        x = np.zeros_like(b)
        self._fac.solve(b, x)
        return x

    @property
    def factor_nnz(self) -> int:
        return 0  # cholespy does not report it

    def free(self) -> None:
        self._fac = None


def cholmod_available() -> bool:
    try:
        import cholespy  # noqa: F401
    except ImportError:
        return False
    return True


def _available(name: str) -> bool:
    if name == "pardiso":
        try:
            return bool(pardiso_available())
        except Exception:  # noqa: BLE001 - a broken MKL install means "not available"
            return False
    if name == "cholmod":
        return cholmod_available()
    return True


def resolve_backend(backend: str = "auto", allowed=BACKENDS, what: str = "") -> str:
    """``"auto"`` → the first available of PARDISO, CHOLMOD (if allowed) and SuperLU; a named back end is
    checked (unknown, or not installed: a one-line error naming the fix)."""
    check_backend(backend, allowed, what)
    if backend == "auto":
        return next(name for name in ("pardiso", "cholmod", "superlu") if name in allowed and _available(name))
    if not _available(backend):
        others = [b for b in allowed if b not in ("auto", backend)]
        if backend == "pardiso":
            raise InputError(f"backend 'pardiso' is not available ({mkl_error()}): pip install mkl, or use "
                             + " or ".join(f"backend={b!r}" for b in others))
        raise InputError(f"backend 'cholmod' is not available (pip install cholespy, the 'fast' extra): use "
                         + " or ".join(f"backend={b!r}" for b in others if b != "pardiso"))
    return backend


def symmetric_factor(upper: sp.csr_matrix, mtype: int = 2, backend: str = "auto", threads: int | None = None,
                     single: bool = False, return_ordering: bool = False, pardiso=None):
    """Analysed (not yet factorised) symmetric solver for the pattern ``upper`` (see :class:`PardisoFactor`):
    ``backend`` "auto" (PARDISO, else SuperLU), "pardiso", "superlu" or "cholmod" (on request only);
    ``single``: in single precision (PARDISO only; the others stay in double); ``return_ordering``: PARDISO's
    METIS order kept in its ``perm`` (the others have none to give); ``pardiso``: its
    :class:`~forcechain.solvers.settings.PardisoSettings`."""
    if backend == "cholmod":  # on request only: "auto" never takes it here
        return CholmodFactor(upper, mtype) if resolve_backend(backend, ("cholmod", "superlu")) else None
    name = resolve_backend(backend)
    if name == "pardiso":
        return PardisoFactor(upper, mtype, threads, single=single, return_ordering=return_ordering, settings=pardiso)
    return SuperLUFactor(upper, mtype)


def upper_with_diagonal(K: sp.spmatrix) -> sp.csr_matrix:
    """Upper triangle of the symmetric K in CSR with every diagonal entry stored (zeros explicit)."""
    C = sp.triu(K, format="coo")
    n = K.shape[0]
    A = sp.csr_matrix((np.concatenate([C.data, np.zeros(n)]),
                       (np.concatenate([C.row, np.arange(n)]), np.concatenate([C.col, np.arange(n)]))), shape=K.shape)
    A.sum_duplicates()
    A.sort_indices()
    return A
