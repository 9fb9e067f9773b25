"""``forcechain reproduce --scale quick`` end to end (≈ 2 min on 2 cores), then a resume."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from forcechain import reproduce as R
from forcechain.cli import main

#: Quantities every summary.json must hold (those with a published value first).
PAPER_QUANTITIES = [
    "active_fraction_limit", "active_fraction_limit_walls", "active_fraction_limit_pressure",
    "active_fraction_limit_periodic", "lambda_over_alpha_limit", "lambda_over_alpha_limit_walls",
    "lambda_over_alpha_limit_pressure", "lambda_over_alpha_limit_periodic", "k_packing", "k_from_lambda",
    "k_from_paper_lambda", "tail_amplitude", "tail_exponent", "tail_rate", "rve_stress_window_length",
    "rve_chain_correlation_length", "rve_disturbance_length", "rve_wall_depth", "biaxial_r1_lambda_over_alpha",
]
OTHER_QUANTITIES = [
    "phi_over_phi0_mean", "p_f0", "local_pressure_integral_length", "biaxial_asymptote_margin_eps11",
    "biaxial_asymptote_margin_eps22", "biaxial_convexity_violations", "fig7_p1_over_p2_small_f",
    "fig7_p1_over_p2_large_f", "fig7_anisotropy_contrast", "mean_active_force", "disturbance_switched_contacts",
]
FILES = ["report.html", "report.md", "summary.json"] + [f"fig{i}.png" for i in range(1, 8)]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "out"
    code = main(["reproduce", "--scale", "quick", "--out", str(out), "--workers", "2", "--no-progress"])
    return out, code


def test_quick_writes_every_file(quick):
    out, code = quick
    assert code == 0
    for name in FILES:
        p = out / name
        assert p.is_file() and p.stat().st_size > 0, name
    for i in range(1, 8):
        assert (out / f"fig{i}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    html = (out / "report.html").read_text(encoding="utf-8")
    assert html.count("data:image/png;base64,") >= 7  # self-contained: figures embedded
    assert "src=\"fig" not in html


def test_quick_summary_has_every_quantity_with_paper_values(quick):
    out, _ = quick
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    Q = s["quantities"]
    for name in PAPER_QUANTITIES + OTHER_QUANTITIES:
        assert name in Q, name
        for field in ("paper", "paper_err", "ours", "ours_err", "z"):
            assert field in Q[name], (name, field)
    for name in PAPER_QUANTITIES:
        assert Q[name]["paper"] is not None, name
        assert Q[name]["ours"] is not None and math.isfinite(Q[name]["ours"]), name
    # z is the combined distance where the paper gives an error
    q = Q["active_fraction_limit"]
    assert q["z"] == pytest.approx((q["ours"] - 0.393) / math.hypot(q["ours_err"], 0.003))
    # the RVE length is "~10 a" in the paper: a ratio, no z
    assert Q["rve_wall_depth"]["z"] is None and Q["rve_wall_depth"]["paper_approximate"] is True
    for r in ("0.361", "0.5", "0.6667", "1", "1.732", "3", "10"):
        assert f"biaxial_eps11_over_alpha_r={r}" in Q and f"biaxial_active_fraction_dir1_r={r}" in Q
        assert f"biaxial_pressure_eps11_over_alpha_r={r}" in Q and f"biaxial_line_capped_r={r}" in Q
    # sizes, counts and provenance are recorded
    assert s["scale"]["name"] == "quick" and s["scale"]["hex_p"] == list(R.SCALES["quick"].hex_p)
    n_expected = sum(R.campaign_specs("quick")[k]["samples"] * n for k, n in
                     (("iso-hexagon", 2 * len(R.SCALES["quick"].hex_p)),
                      ("iso-periodic", len(R.SCALES["quick"].periodic_nx)),
                      ("biaxial", 7 * len(R.SCALES["quick"].biaxial_nx)),
                      ("biaxial-pressure", 7 * len(R.SCALES["quick"].biaxial_nx))))
    assert s["counts"]["samples"] == n_expected and s["counts"]["certified"] == n_expected
    assert s["provenance"]["forcechain_version"] and s["methods"]
    assert s["notes"], "the report must discuss the comparisons"


def test_quick_numbers_obey_exact_identities(quick):
    """Checks that hold whatever the sample size (they can fail if the pipeline is wrong)."""
    out, _ = quick
    Q = json.loads((out / "summary.json").read_text(encoding="utf-8"))["quantities"]
    # λ ≤ α/2 in every periodic cell (docs/theory.md, "Identities that hold sample by sample"), so every λ/α limit is below 1/2
    assert Q["lambda_over_alpha_limit_periodic"]["ours"] < 0.5
    # the strains lie inside both asymptotes: ε11 ≤ α/2, ε22 ≤ 2α/3 − ε11/3
    assert Q["biaxial_asymptote_margin_eps11"]["ours"] >= -1e-9
    assert Q["biaxial_asymptote_margin_eps22"]["ours"] >= -1e-9
    # k from the exact areas and k = 1 − 2λ/α describe the same cells: close at α = 0.01
    assert abs(Q["k_packing"]["ours"] - (1 - 2 * Q["lambda_over_alpha_limit_periodic"]["ours"])) < 0.05


def test_rerun_resumes_without_solving_again(quick):
    out, _ = quick
    stored = sorted((out / "store").rglob("*.h5")) + sorted((out / "store").rglob("*.npz"))
    assert stored
    before = {p: p.stat().st_mtime_ns for p in stored}
    assert main(["reproduce", "--scale", "quick", "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    after = sorted((out / "store").rglob("*.h5")) + sorted((out / "store").rglob("*.npz"))
    assert after == stored  # nothing new was solved
    assert all(p.stat().st_mtime_ns == t for p, t in before.items())  # nothing was rewritten


def test_unknown_scale_is_an_input_error():
    with pytest.raises(ValueError, match="scale 'huge' is unknown"):
        R.get_scale("huge")


def test_quick_gives_the_golden_numbers(quick):
    """Every quantity of ``reproduce --scale quick`` (ours and its error) as recorded in
    ``tests/data/reproduce_quick_golden.json``, to 1e-12 (timings and provenance aside). The record changes only
    with an intended change of behaviour, said in its commit."""
    out, _ = quick
    golden = json.loads((Path(__file__).parent / "data" / "reproduce_quick_golden.json").read_text(encoding="utf-8"))
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert s["counts"] == golden["counts"]
    assert sorted(s["quantities"]) == sorted(golden["quantities"])
    for name, want in golden["quantities"].items():
        got = s["quantities"][name]
        for field in ("ours", "ours_err"):
            if isinstance(want[field], float):
                assert got[field] == pytest.approx(want[field], rel=1e-12, abs=0), (name, field)
            else:
                assert got[field] == want[field], (name, field)
