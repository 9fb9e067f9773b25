"""Which normal matrix the interior point factorises at each iteration.

Below ``reduce_min_unknowns`` unknowns: always the whole ``Gᵀ D G`` (:class:`NormalEquations`, analysed
once). From there on, once a fraction ``reduce_min_drop`` of the contacts is open (f/s < ``reduce_open``), a
reduced matrix whose open contacts keep only their disc blocks (M ⪰ Gᵀ D G, :meth:`NormalEquations.reduced`,
a new analysis), rebuilt each time as many more have opened or a dropped contact has closed up to
f/s > ``reduce_readmit``; the conjugate gradients it preconditions solve the exact Gᵀ D G. A whole matrix
analysed in single precision (``single_min_unknowns``) is analysed again in double precision once
μ < ``single_mu`` (or when no reduced matrix follows), and at once when its single-precision factor loses a pivot
(:meth:`NormalMatrices.recover`): once the weights D spread over more than ~1/ε of single precision the rounding of
that factor can leave a pivot ≤ 0, which no regularisation small enough for the step can mend.
"""
from __future__ import annotations

import warnings

import numpy as np

from ..linalg import NormalEquations, PardisoError

__all__ = ["NormalMatrices"]


class NormalMatrices:
    """The whole normal matrix ``ne`` and the one in use (``current``: ne, a reduced or a double-precision copy)."""

    def __init__(self, ne: NormalEquations, settings, dimension: int = 2):
        self.ne = ne
        self.settings = settings
        self.current = ne
        self.reduce_on = ne.m >= settings.reduce_from(dimension)

    def for_iteration(self, it: int, f, s, mu: float):
        """The matrix to factorise at iteration ``it`` (iterate f, s; duality measure μ)."""
        st, ne, mat = self.settings, self.ne, self.current
        if self.reduce_on:
            open_ = f < st.reduce_open * s
            if mat.kept is None:
                rebuild = open_.mean() >= st.reduce_min_drop
            else:
                rebuild = (open_.mean() - 1.0 + mat.kept.mean() >= st.reduce_min_drop
                           or bool(np.any(~mat.kept & (f > st.reduce_readmit * s))))
            if rebuild:
                if mat is not ne:
                    mat.free()  # before the new analysis: at 10⁶ discs each factor holds gigabytes
                mat = ne
                try:
                    mat = ne.reduced(~open_, getattr(ne.factor, "threads", None))
                except (PardisoError, RuntimeError) as exc:  # the whole matrix still serves
                    self.reduce_on = False
                    warnings.warn(f"interior point: no reduced normal matrix at iteration {it} ({exc}); "
                                  "the whole one is used", RuntimeWarning, stacklevel=3)
        if mat is ne and ne.single and (mu < st.single_mu or not self.reduce_on):
            mat = ne.double(getattr(ne.factor, "threads", None))  # late iterations need a double factor
        self.current = mat
        return mat

    def recover(self):
        """After the matrix in use failed to factorise: the whole matrix with a double-precision factor if the one
        that failed was single (a new analysis of the same pattern, kept for the iterations that follow until a
        reduced matrix replaces it), else None (nothing better to offer)."""
        mat = self.current
        if not mat.single:
            return None
        self.current = self.ne.double(getattr(self.ne.factor, "threads", None))
        return self.current

    def free(self) -> None:
        """Free the matrix in use unless it is the whole one (whose owner frees it)."""
        if self.current is not self.ne:
            self.current.free()
