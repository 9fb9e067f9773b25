"""HiGHS for the small LPs and QPs of the optimal face (:mod:`.uniqueness`, :mod:`.strain_range`, :mod:`.face`)."""
from __future__ import annotations

import os
import sys

import numpy as np
import scipy.sparse as sp

__all__ = ["silent_highs", "quiet_highs", "highs_lp", "highs_qp"]


def silent_highs():
    """A ``highspy.Highs`` with its banner (printed on construction to fd 1) silenced (the methods' HiGHS too)."""
    import highspy
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
            h.setOptionValue("output_flag", False)
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return h


def quiet_highs():
    """:func:`silent_highs` with its primal and dual feasibility tolerances at 1e-10, for the LPs on a face."""
    h = silent_highs()
    h.setOptionValue("primal_feasibility_tolerance", 1e-10)
    h.setOptionValue("dual_feasibility_tolerance", 1e-10)
    return h


def _model(cost, A, row_lo, row_hi, col_lo, col_hi):
    import highspy
    inf = highspy.kHighsInf
    A = sp.csc_matrix(A)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = A.shape[1], A.shape[0]
    lp.col_cost_ = np.asarray(cost, dtype=np.float64)
    lp.col_lower_ = np.where(np.isfinite(col_lo), col_lo, -inf)
    lp.col_upper_ = np.where(np.isfinite(col_hi), col_hi, inf)
    lp.row_lower_ = np.where(np.isfinite(row_lo), row_lo, -inf)
    lp.row_upper_ = np.where(np.isfinite(row_hi), row_hi, inf)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = A.indptr.astype(np.int32)
    lp.a_matrix_.index_ = A.indices.astype(np.int32)
    lp.a_matrix_.value_ = A.data.astype(np.float64)
    lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = A.shape[1], A.shape[0]
    return lp


def _run(h, model):
    import highspy
    h.passModel(model)
    h.run()
    status = h.getModelStatus()
    if status != highspy.HighsModelStatus.kOptimal:
        return None, h.modelStatusToString(status)
    sol = h.getSolution()
    return np.asarray(sol.col_value, dtype=np.float64), np.asarray(sol.row_dual, dtype=np.float64)


def highs_lp(cost, A, row_lo, row_hi, col_lo, col_hi):
    """min cost·x subject to row_lo ≤ A x ≤ row_hi, col_lo ≤ x ≤ col_hi by HiGHS's dual simplex:
    ``(x, row_dual)``, or ``(None, status)`` when HiGHS reports no optimum."""
    h = quiet_highs()
    h.setOptionValue("solver", "simplex")
    return _run(h, _model(cost, A, row_lo, row_hi, col_lo, col_hi))


def highs_qp(A, row_lo, row_hi, col_lo, col_hi):
    """min ½|x|² subject to row_lo ≤ A x ≤ row_hi, col_lo ≤ x ≤ col_hi by HiGHS's QP solver (an active-set
    method): ``(x, row_dual)``, or ``(None, status)``."""
    import highspy
    k = A.shape[1]
    model = highspy.HighsModel()
    model.lp_ = _model(np.zeros(k), A, row_lo, row_hi, col_lo, col_hi)
    hess = highspy.HighsHessian()
    hess.dim_ = k
    hess.format_ = highspy.HessianFormat.kTriangular
    hess.start_ = np.arange(k + 1, dtype=np.int32)
    hess.index_ = np.arange(k, dtype=np.int32)
    hess.value_ = np.ones(k)
    model.hessian_ = hess
    return _run(quiet_highs(), model)
