"""The 3-D study (``forcechain study fcc``): its scales, its per-sample quantities against the solutions, and one
tiny run end to end (campaigns, analysis, study.json, report, figures, resumption)."""
import json

import numpy as np
import pytest

from forcechain.errors import InputError
from forcechain.studies import STUDIES, run_study
from forcechain.studies import fcc as study

TINY = study.StudyScale("tiny", (3, 4), (2, 2), (12, 16), (2, 2))


def test_scales_are_valid_and_named():
    for name, sc in study.SCALES.items():
        assert sc.name == name
        assert len(sc.fcc_sizes) == len(sc.fcc_samples)
        specs = study.campaign_specs(sc)
        assert len(specs) == len(sc.fcc_sizes) + len(sc.tri_sizes)


def test_campaign_specs_load_and_pair_each_size_with_its_dimension():
    from forcechain.campaign import load_spec
    specs = study.campaign_specs(TINY)
    assert set(specs) == {"fcc-003", "fcc-004", "tri-012", "tri-016"}
    for name, d in specs.items():
        spec = load_spec(d, source=name)
        assert spec.n_tasks == 2
        assert len(spec.stress[0]) == (6 if name.startswith("fcc") else 3)


@pytest.mark.parametrize("kwargs, match", [
    ({"fcc_samples": (2,)}, "fcc_samples has 1 counts for 2 sizes"),
    ({"tri_samples": (1,)}, "every size needs ≥ 2 samples"),
    ({"fcc_sizes": (), "fcc_samples": ()}, "fcc_sizes is empty"),
])
def test_bad_scales_are_refused(kwargs, match):
    base = dict(name="x", fcc_sizes=(3, 4), fcc_samples=(2, 2), tri_sizes=(12,), tri_samples=(2,))
    with pytest.raises(InputError, match=match):
        study.StudyScale(**{**base, **kwargs})


def test_unknown_names_are_refused():
    with pytest.raises(InputError, match="scale = 'huge' is unknown: use one of quick, default, large"):
        study.get_scale("huge")
    with pytest.raises(InputError, match="study 'bcc' is unknown: use one of fcc"):
        run_study("bcc")
    assert "fcc" in STUDIES


def test_tri_cell_is_nearly_square():
    for nx in (24, 40, 96):
        a, b = study.tri_cell(nx)
        assert b % 2 == 0 and abs(b * np.sqrt(3) / 2 - a) <= np.sqrt(3) / 2


@pytest.mark.slow
def test_tiny_study_end_to_end(tmp_path):
    out = tmp_path / "study"
    res = study.run(TINY, out, workers=1, progress=False)
    saved = json.loads((out / "study.json").read_text())  # strict JSON: no NaN
    assert saved["scale"]["name"] == "tiny" and saved["study"] == "fcc"
    assert {"d2", "d3"} == set(saved["results"])
    for fig in ("fig_sizes.png", "fig_pf.png"):
        assert (out / fig).stat().st_size > 10_000
    report = (out / "report.md").read_text()
    assert "| N*/N (active contacts) |" in report and "0.393 ± 0.003" in report
    rows = saved["samples"]
    assert len(rows) == 8
    # each sample's quantities against its own solution file
    from forcechain.io import load_solution
    from forcechain.studies.fcc import run_campaigns
    frames = run_campaigns(TINY, out, workers=1, progress=False)  # resumes: nothing left to solve
    for name, df in frames.items():
        for r in df.to_dict("records"):
            mine = next(x for x in rows if x["campaign"] == name and x["sample"] == r["sample"])
            sol = load_solution(r["path"])
            p = sol.problem
            act = sol.active
            n = p.sample.n_discs
            on = np.bincount(np.concatenate([p.contact_i[act], p.contact_j[act]]), minlength=n) > 0
            assert mine["dimension"] == p.dimension
            assert mine["n"] == n and mine["L"] == pytest.approx(n ** (1.0 / p.dimension))
            assert mine["active_fraction"] == pytest.approx(act.sum() / p.n_contacts, rel=0, abs=1e-15)
            assert mine["carrying_fraction"] == pytest.approx(on.mean(), abs=1e-15)
            # in a periodic cell every particle is free: it carries force or it is a rattler
            assert mine["carrying_fraction"] + mine["rattler_fraction"] == pytest.approx(1.0, abs=1e-12)
            assert mine["coordination"] == pytest.approx(2 * act.sum() / on.sum(), rel=1e-12)
            lam = sol.lambdas / p.sample.alpha
            assert mine["lambda_over_alpha"] == pytest.approx(lam.mean(), rel=1e-12)
            tr = sol.strain[:p.dimension].sum() / p.sample.alpha
            assert mine["volumetric_strain_over_alpha"] == pytest.approx(tr, rel=1e-12)
            f = sol.force[act] / sol.force[act].mean()
            assert mine["weak_fraction"] == pytest.approx(np.mean(f < 0.1), abs=1e-15)
    # the limits are those of the per-size tables
    for key in ("d2", "d3"):
        q = saved["results"][key]["quantities"]["active_fraction"]
        means = [t["mean"] for t in q["table"]]
        assert min(means) - 1e-12 <= q["limit"] <= max(means) + 1e-12 or q["method"] == "linear"
    assert res["results"]["d3"]["n_samples"] == 4
