"""The whole ``forcechain reproduce`` job: run, analyse, draw, write summary.json and the two reports."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .analyse import analyse
from .report import write_html, write_markdown
from .run import run_campaigns, run_perturbations
from .scales import get_scale
from .summary import build_summary, write_summary


def reproduce(scale="default", out="reproduce_out", workers=None, scheduler=None, progress=True) -> dict:
    """Run the campaigns of ``scale``, analyse, and write report.html, report.md, fig1–7.png, summary.json.

    Returns the summary dict written to ``OUT/summary.json`` (its total time then updated to include the writing).
    """
    from ..plotting import paper as figs

    sc = get_scale(scale)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    camp = run_campaigns(sc, out, workers=workers, scheduler=scheduler, progress=progress)
    t_camp = time.perf_counter() - t0
    dist = run_perturbations(camp, sc, out, workers=workers, progress=progress)
    t_pert = time.perf_counter() - t0 - t_camp
    res = analyse(camp, dist, sc, progress=progress)
    t_an = time.perf_counter() - t0 - t_camp - t_pert
    paths = figs.write_all(res, out)
    t_fig = time.perf_counter() - t0 - t_camp - t_pert - t_an
    timing = {"campaigns": t_camp, "disturbances": t_pert, "analysis": t_an, "figures": t_fig,
              "total": time.perf_counter() - t0}
    summary = build_summary(res, out=out, unfinished=camp.unfinished, timing=timing, figures=paths)
    write_summary(summary, out / "summary.json")
    write_markdown(summary, out / "report.md")
    write_html(summary, paths, out / "report.html")
    summary["timing_seconds"]["total"] = time.perf_counter() - t0
    if progress:
        print(f"forcechain reproduce: wrote {out}/report.html, report.md, summary.json and "
              f"{len(paths)} figures in {summary['timing_seconds']['total']:.0f} s", file=sys.stderr)
    return summary
