"""summary.json: the scale, every quantity, the counts and timings, the campaigns, the figures, provenance, notes."""
from __future__ import annotations

import json
from pathlib import Path

from .notes import notes
from .quantities import quantities
from .results import Results
from .scales import campaign_specs


def build_summary(res: Results, *, out, unfinished: dict | None = None, timing: dict | None = None,
                  figures: dict | None = None) -> dict:
    """The summary dict of one run (what summary.json holds): ``scale``, ``quantities``, ``counts`` (with
    ``unfinished``), ``solve_seconds``, ``methods``, ``timing_seconds``, ``campaigns``, ``stores``, ``figures``
    (name → file name), ``provenance`` and ``notes``."""
    from ..provenance import provenance
    out = Path(out)
    sc = res.scale
    Q = quantities(res)
    specs = campaign_specs(sc)
    return {
        "scale": sc.as_dict(),
        "quantities": Q,
        "counts": {**res.counts, "unfinished": dict(unfinished or {})},
        "solve_seconds": res.solve_seconds,
        "methods": list(res.methods),
        "timing_seconds": dict(timing or {}),
        "campaigns": dict(specs),
        "stores": {k: str(out / "store" / k) for k in specs},
        "figures": {k: str(Path(v).name) for k, v in (figures or {}).items()},
        "provenance": provenance(),
        "notes": notes(Q, sc.as_dict()),
    }


def write_summary(summary: dict, path) -> Path:
    """Write ``summary`` as JSON (NumPy numbers made plain, NaN as null through the quantities' own rules)."""
    from ..io import to_json
    Path(path).write_text(json.dumps(json.loads(to_json(summary)), indent=1, ensure_ascii=False), encoding="utf-8")
    return Path(path)
