"""The response to a point force: the Green's function of isostatic packings (docs/theory.md, "Response to a
point force").

* :mod:`.linear` — :func:`response` and :class:`LinearResponse`: Δf of ``G_Cᵀ Δf = ΔF`` on the active
  network, one factorisation for any number of loads, certified;
* :mod:`.finite` — :func:`finite_response`: the LP re-solved with the force added, the contacts that rearranged;
* :mod:`.pile` — the loaded disc (``"top"``), the floor, depths and offsets;
* :mod:`.profiles` — ensemble profiles, peaks, widths and their fits (pure functions);
* :mod:`.ensemble` — ``forcechain response``: samples of a pile, files (resumable), summary;
* :mod:`.figures`, :mod:`.report` — its figures and its report against the published anchors.
"""
from .finite import finite_response, with_point_load
from .linear import RESPONSE_TOL, LinearResponse, response
from .pile import depth_and_offset, floor_mask, resolve_disc, top_disc
from .result import Response

__all__ = ["response", "LinearResponse", "Response", "RESPONSE_TOL", "finite_response", "with_point_load",
           "top_disc", "resolve_disc", "floor_mask", "depth_and_offset"]
