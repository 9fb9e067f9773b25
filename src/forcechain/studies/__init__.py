"""Studies beyond the paper: each one a function that runs its ensembles through the campaign engine
(resumable), analyses them and writes ``study.json``, ``report.md`` and its figures (``forcechain study NAME``).

``fcc`` — the 3-D model on periodic FCC cells beside the 2-D triangular lattice (:mod:`.fcc`).
"""
from __future__ import annotations

from ..errors import InputError

#: Study name → (module, the one-line description shown by ``forcechain study --help``).
STUDIES = {
    "fcc": ("forcechain.studies.fcc", "the 3-D model on periodic FCC cells beside the 2-D triangular lattice"),
}


def run_study(name: str, **kwargs):
    """Run (or resume) the study ``name`` (:data:`STUDIES`); keywords go to its ``run``."""
    import importlib
    if name not in STUDIES:
        raise InputError(f"study {name!r} is unknown: use one of {', '.join(sorted(STUDIES))}")
    return importlib.import_module(STUDIES[name][0]).run(**kwargs)


__all__ = ["STUDIES", "run_study"]
