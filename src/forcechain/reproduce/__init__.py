"""``forcechain reproduce``: recompute the paper's numbers and figures 1–7, with error bars.

What runs (every ensemble through the campaign engine, so an interrupted run
resumes where it stopped; stores under ``OUT/store/``):

* ``iso-hexagon`` — hexagons with p discs per edge under rigid walls and
  under pressure, σ = (1, 1, 0): fig. 2 (N*/N against 1/p), λ/α, fig. 3's
  p(f), the depth of the wall effect;
* ``iso-periodic`` — square periodic cells under σ = (1, 1, 0): fig. 2's
  plateau, λ/α, the packing fraction Φ and k, the stress correlation length;
* ``biaxial`` — square periodic cells under the seven loads
  σ = (2r/(1+r), 2/(1+r), 0) of section 7 on the same packings: figs. 4–7;
* ``biaxial-pressure`` — the same loads on square blocks with a free boundary;
* ``perturb`` — for the disturbance-attenuation length: one disc of an
  ``iso-periodic`` packing changed (δ → 0 or α), re-solved, |Δf| against
  distance. These are not campaign tasks (their δ is not drawn from a seed);
  each result is one small ``.npz`` in ``OUT/store/perturb/``, also skipped
  when present, so they resume too.

Why periodic cells for the biaxial "square systems": they are the only
square samples without a boundary layer (docs/theory.md, "Pitfalls": walls make
fewer contacts active near the wall, a free boundary more), the strain is a
degree of freedom of the cell (no eq. 7 estimate from boundary-affected λ_k),
and the paper notes that the statistics depend on the BC only at the marginal
loads. Their pitfall — wrapping lattice lines in small cells — is avoided by
sizes of 40 discs per side and more (``quick`` goes below, and says so).

The modules, in the order of the data:

* :mod:`.scales` — :class:`Scale`, :data:`SCALES`, :func:`square_cell`, :func:`campaign_specs`;
* :mod:`.run` — :func:`run_campaigns`, :func:`run_perturbations`, :func:`read_sample`;
* :mod:`.isotropic`, :mod:`.distribution`, :mod:`.lengths`, :mod:`.biaxial` — one
  function per result of the paper, each returning its frozen type of :mod:`.results`;
* :mod:`.analyse` — :func:`analyse`: every result, as one :class:`~.results.Results`;
* :mod:`.quantities` and :mod:`.notes` — summary.json's numbers and the discussion;
* :mod:`.summary`, :mod:`.report` — summary.json, report.md, report.html
  (figures from :mod:`forcechain.plotting.paper`);
* :mod:`.job` — :func:`reproduce`, the whole job (``forcechain reproduce``).

The published values compared with are those of :mod:`forcechain.published`.
"""
from .analyse import analyse
from .distribution import (TAIL_AGREEMENT, TAIL_BOOTSTRAP, TAIL_BOOTSTRAP_MIN_SAMPLES, TAIL_BOOTSTRAP_SEED,
                           TAIL_FIXED_EXPONENT)
from .job import reproduce
from .lengths import CORRELATION_RMAX
from .notes import notes
from .quantities import quantities
from .report import comparisons, figure_texts, headline_lines, write_html, write_markdown
from .results import Results
from .run import Campaigns, Disturbance, StoredSample, read_sample, run_campaigns, run_perturbations
from .scales import SCALES, Scale, biaxial_loads, campaign_specs, get_scale, square_cell
from .summary import build_summary, write_summary

__all__ = [
    "SCALES", "Scale", "get_scale", "square_cell", "biaxial_loads", "campaign_specs",
    "Campaigns", "Disturbance", "StoredSample", "read_sample", "run_campaigns", "run_perturbations",
    "Results", "analyse", "quantities", "notes", "build_summary", "write_summary",
    "comparisons", "figure_texts", "headline_lines", "write_html", "write_markdown", "reproduce",
    "TAIL_AGREEMENT", "TAIL_FIXED_EXPONENT", "TAIL_BOOTSTRAP", "TAIL_BOOTSTRAP_SEED", "TAIL_BOOTSTRAP_MIN_SAMPLES",
    "CORRELATION_RMAX",
]
