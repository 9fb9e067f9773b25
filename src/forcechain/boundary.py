"""Boundary conditions as data (docs/theory.md, "Boundary conditions").

A boundary condition says which degrees of freedom exist and how the load
enters; :func:`forcechain.problem.assemble` and each solver interpret it. All
three implement the load so that eq. 3, ``σ = (a/A) Σ f_l n_l⊗n_l``, holds
exactly on every solution with ``A = N a²/(2√3)``, N the number of contacts of
the problem (documented per class as ``area``).
"""
from __future__ import annotations

from dataclasses import dataclass

from .errors import InputError


@dataclass(frozen=True)
class Periodic:
    """Periodic cell: U = (periodic fluctuations ũ_i, cell strain ε).

    Disc displacement ``u_i = ũ_i − ε·(x_i − centre)``; every bond, wrapping ones
    included, has ``δu_l = n_l·(ũ_i − ũ_j) + a n_l·ε·n_l``. The load is
    ``A(σ11, σ22, 2σ12)`` on the ε entries, zero on the discs. Disc 0 is pinned
    (ũ_0 = 0) to remove the two translations. Area: the cell area
    ``A = n a² √3/2 = N a²/(2√3)`` with N = 3n. Only for periodic cells.
    """

    name = "periodic"
    has_strain = True


@dataclass(frozen=True)
class RigidWalls:
    """Rigid rough walls: the outer ring of discs moves with the container, ``u_w = −ε·(x_w − centre)``.

    U = (fluctuations ũ of the inner discs, ε), with ``u_i = ũ_i − ε·(x_i − centre)``
    and ũ = 0 on the wall discs; contacts are the bonds touching at least one
    inner disc (a bond between two wall discs is part of the wall). The walls
    are stress controlled: the load is ``A(σ11, σ22, 2σ12)`` on ε with
    ``A = N a²/(2√3)``, N the number of those contacts.
    """

    name = "walls"
    has_strain = True


@dataclass(frozen=True)
class PressureBoundary:
    """Uniform stress on a free boundary: U = all disc displacements.

    Each perimeter disc i receives ``F_i = −Σ_{missing j} b_k(ij) n_ij`` from
    its missing outside neighbours, with ``b_k = (N/3) F_k/|C_k|`` and F_k from
    eq. 5, so that eq. 3 returns the imposed σ exactly with ``A = N a²/(2√3)``.
    The three rigid motions are removed by pinning disc A (first disc of the
    bottom row) in x and y and disc B (last disc of the bottom row) in y.
    """

    name = "pressure"
    has_strain = False


BOUNDARY_CONDITIONS = {"periodic": Periodic, "walls": RigidWalls, "pressure": PressureBoundary}


def boundary_from_name(name) -> Periodic | RigidWalls | PressureBoundary:
    """``"periodic"``, ``"walls"`` or ``"pressure"`` (or an instance, returned as is)."""
    if isinstance(name, (Periodic, RigidWalls, PressureBoundary)):
        return name
    try:
        return BOUNDARY_CONDITIONS[str(name)]()
    except KeyError:
        raise InputError(f"boundary condition {name!r} is unknown: use one of {', '.join(BOUNDARY_CONDITIONS)}") from None
