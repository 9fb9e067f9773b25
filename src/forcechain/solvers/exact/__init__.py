"""The exact solve on an active set, its routes and the mending rounds.

:class:`ExactSolver` is the entry point (routes: :mod:`.bordered` LDLᵀ and LU, :mod:`.gram` contact space;
nearby sets by :mod:`.update`); :func:`repair_rounds` mends an almost-right set; :mod:`.lines` finds the
complete lattice lines of a set and the rows J they constrain.
"""
from .lines import complete_lines, pick_rows
from .repair import repair_rounds
from .solver import ExactSolver, exact_on_active_set

__all__ = ["ExactSolver", "exact_on_active_set", "repair_rounds", "complete_lines", "pick_rows"]
