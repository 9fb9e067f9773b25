"""Quasi-static load paths: every rearrangement along σ(t) = (1 − t)σ_a + tσ_b, exactly (docs/theory.md, "Load
paths").

* :mod:`.trace` — :func:`load_path`, the driver (one cold solve at t = 0, then interval after interval);
* :mod:`.pivot` — :func:`~.pivot.settle`, the pivots at one breakpoint (ratio tests on forces and gaps);
* :mod:`.system` — :class:`~.system.SetSystem`, the bordered systems of the sets through one kept LDLᵀ and the
  Schur complement of their changes;
* :mod:`.result` — the frozen :class:`LoadPath`, :class:`PathEvent`, :class:`PathInterval`.
"""
from .result import LoadPath, PathEvent, PathInterval, problem_at
from .trace import load_path

__all__ = ["load_path", "LoadPath", "PathEvent", "PathInterval", "problem_at"]
