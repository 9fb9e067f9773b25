"""Boundary conditions as data (docs/theory.md, "Boundary conditions").

A boundary condition says which degrees of freedom exist and how the load
enters; :func:`forcechain.problem.assemble` and each solver interpret it. The
first three implement the load so that eq. 3, ``σ = (a/A) Σ f_l n_l⊗n_l``, holds
exactly on every solution with ``A = N a²/(2√3)``, N the number of contacts of
the problem (documented per class as ``area``); on a rigid floor (:class:`PileBoundary`)
the floor's reactions leave only the components of eq. 3 with a vertical index fixed.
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


@dataclass(frozen=True)
class PileBoundary:
    """A pile on a rigid rough floor: U = the displacements of the particles that are neither floor nor wall.

    The floor is the bottom row of the lattice block (the bottom layer in 3-D): its particles are fixed. The
    top surface (the particles whose missing lattice neighbours all lie above) is free and loaded as a free
    boundary under the imposed stress (:class:`PressureBoundary`'s ``−Σ_missing b_k n_k``). The sides are
    free under the same loads (``walls=False``, name ``"pile"``) or rigid rough walls fixed with the floor
    (``walls=True``, name ``"box"``: every other perimeter particle is fixed). Contacts are the bonds touching
    at least one free particle (a bond between two fixed ones is part of the support); nothing is pinned.
    Area ``A = N a²/(2√3)`` as for the other BCs. Eq. 3 holds for the components with a vertical index
    (σ22 and σ12 in 2-D) on the pile, where the floor's reactions have no moment about the floor's line; with
    side walls it is not an identity (docs/theory.md, "Boundary conditions").
    """

    walls: bool = False
    has_strain = False

    @property
    def name(self) -> str:
        return "box" if self.walls else "pile"


BOUNDARY_CONDITIONS = {"periodic": Periodic, "walls": RigidWalls, "pressure": PressureBoundary,
                       "pile": PileBoundary, "box": lambda: PileBoundary(walls=True)}


def boundary_from_name(name) -> Periodic | RigidWalls | PressureBoundary | PileBoundary:
    """``"periodic"``, ``"walls"``, ``"pressure"``, ``"pile"`` or ``"box"`` (or an instance, returned as is)."""
    if isinstance(name, (Periodic, RigidWalls, PressureBoundary, PileBoundary)):
        return name
    try:
        return BOUNDARY_CONDITIONS[str(name)]()
    except KeyError:
        raise InputError(f"boundary condition {name!r} is unknown: use one of {', '.join(BOUNDARY_CONDITIONS)}") from None
