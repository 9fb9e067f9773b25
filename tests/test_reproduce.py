"""``forcechain reproduce --scale quick`` end to end (≈ 2 min on 2 cores), then a resume."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from forcechain import published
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


@pytest.mark.slow  # the quick reproduction (≈ 45 s on 2 cores)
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


@pytest.mark.slow  # the quick reproduction (≈ 45 s on 2 cores)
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


@pytest.mark.slow  # the quick reproduction (≈ 45 s on 2 cores)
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


@pytest.mark.slow  # the quick reproduction (≈ 45 s on 2 cores)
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


def _first_section(text: str, start: str, end: str) -> str:
    i = text.index(start)
    return text[i:text.index(end, i)]


@pytest.mark.slow  # the quick reproduction (≈ 45 s on 2 cores)
def test_report_opens_with_the_published_numbers_in_words(quick):
    out, _ = quick
    html = (out / "report.html").read_text(encoding="utf-8")
    head = _first_section(html, "The paper's numbers beside ours", "</table>")
    assert html.index("The paper's numbers beside ours") < html.index("<figure")  # before any figure
    assert html.index("<figure") < html.index("Every quantity")  # the key table comes last
    for words in ("Fraction of active contacts N*/N, n → ∞", "Isotropic strain λ/α", "Packing coefficient k",
                  "amplitude C", "power β", "decay rate γ", "representative volume element",
                  "p(f → 0)", "inside ε11 ≤ α/2"):
        assert words in head, words
    for pub in (published.ACTIVE_FRACTION, published.LAMBDA_OVER_ALPHA, published.K_PACKING):
        assert str(pub) in head and pub.where in head
    assert "active_fraction_limit" not in head and "tail_amplitude" not in head  # words, not key names
    assert head.count('class="v agree"') + head.count('class="v marginal"') + head.count('class="v differ"') >= 12
    md = (out / "report.md").read_text(encoding="utf-8")
    md_head = _first_section(md, "## The paper's numbers beside ours", "## Figures")
    assert "Fraction of active contacts N*/N, n → ∞" in md_head and "active_fraction_limit" not in md_head
    assert md.index("## Figures") < md.index("## Every quantity")
    for k in ("fig1", "fig7", "figS1"):
        assert f"]({k}.png)" in md


@pytest.mark.slow  # the quick reproduction (≈ 45 s on 2 cores)
def test_report_can_be_written_again_from_summary_json(quick, tmp_path):
    out, _ = quick
    s = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    R.write_html(s, {k: out / v for k, v in s["figures"].items()}, tmp_path / "r.html")
    assert (tmp_path / "r.html").read_text(encoding="utf-8").count("data:image/png;base64,") == len(s["figures"])
    lines = R.headline_lines(s)  # what the CLI prints after a run
    assert lines[1].startswith("Fraction of active contacts N*/N") and "0.393 ± 0.003" in lines[1]


def test_comparisons_grade_by_z_and_by_ratio():
    Q = {"active_fraction_limit": {"ours": 0.40, "ours_err": 0.01, "z": 0.7},
         "lambda_over_alpha_limit": {"ours": 0.36, "ours_err": 0.006, "z": 2.5},
         "k_packing": {"ours": 0.40, "ours_err": 0.01, "z": 7.5},
         "rve_stress_window_length": {"ours": 13.0, "ours_err": 0.2, "z": None},
         "rve_disturbance_length": {"ours": 40.0, "ours_err": 1.0, "z": None},
         "rve_wall_depth": {"ours": None, "ours_err": None, "z": None, "error": "no fit"},
         "fig7_p1_over_p2_small_f": {"ours": 1.1, "ours_err": 0.1}, "fig7_p1_over_p2_large_f": {"ours": 0.2, "ours_err": 0.05}}
    rows = {c.key: c for c in R.comparisons(Q)}
    assert rows["active_fraction_limit"].grade == "agree" and rows["active_fraction_limit"].verdict == "agrees (0.7σ)"
    assert rows["lambda_over_alpha_limit"].grade == "marginal"
    assert rows["k_packing"].grade == "differ" and rows["k_packing"].paper == "0.312 ± 0.006"
    assert rows["rve_stress_window_length"].verdict == "same order (×1.30)"
    assert rows["rve_disturbance_length"].grade == "differ"
    assert rows["rve_wall_depth"].grade == "none" and rows["rve_wall_depth"].verdict == "no fit"
    assert rows["fig7_p1_over_p2_small_f"].verdict == "both hold"
    assert "tail_amplitude" not in rows  # only what the run measured


def test_plotting_paper_imports_nothing_from_reproduce():
    import ast
    import subprocess
    import sys

    import forcechain.plotting.paper as paper_mod
    tree = ast.parse(Path(paper_mod.__file__).read_text(encoding="utf-8"))
    names = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [n for n in names if "reproduce" in n], names
    code = ("import sys, forcechain.plotting.paper; "
            "sys.exit(any(m.startswith('forcechain.reproduce') for m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_only_the_cli_imports_reproduce():
    import ast

    import forcechain
    root = Path(forcechain.__file__).parent
    importers = set()
    for f in root.rglob("*.py"):
        rel = f.relative_to(root)
        if rel.parts[0] == "reproduce":
            continue
        for n in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            mods = [n.module or ""] if isinstance(n, ast.ImportFrom) else (
                [a.name for a in n.names] if isinstance(n, ast.Import) else [])
            if any("reproduce" in m for m in mods):
                importers.add(str(rel))
    assert importers == {"cli.py"}


def test_the_package_exposes_its_names():
    for name in ("SCALES", "Scale", "get_scale", "square_cell", "campaign_specs", "biaxial_loads", "run_campaigns",
                 "run_perturbations", "analyse", "reproduce", "Results", "quantities", "write_html", "write_markdown"):
        assert hasattr(R, name), name
    assert R.square_cell(40) == (40, 46)


def test_published_values_and_the_biaxial_loads():
    import ast
    assert published.BIAXIAL_RATIOS == (0.361, 0.5, 2 / 3, 1.0, math.sqrt(3), 3.0, 10.0)
    loads = R.biaxial_loads()
    assert [round(s11 / s22, 12) for s11, s22, _ in loads] == [round(r, 12) for r in published.BIAXIAL_RATIOS]
    assert all(s11 + s22 == pytest.approx(2.0) for s11, s22, _ in loads)
    for p in published.VALUES.values():
        assert p.where.startswith(("section ", "fig. ")) and p.quantity and p.claim
        assert (p.error is None) or p.error > 0
    assert [p.name for p in published.VALUES.values() if p.approximate] == ["rve_length"]
    assert str(published.RVE_LENGTH) == "~10" and str(published.TAIL_RATE) == "1.28"
    tree = ast.parse(Path(published.__file__).read_text(encoding="utf-8"))
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported <= {"numpy", "dataclasses", "__future__"}


def test_a_disturbance_survives_its_file(tmp_path):
    import numpy as np
    d = R.Disturbance(np.array([1.0, 2.5]), np.array([0.1, 0.01]), np.array([True, False]), 7, 0.25, 0.004, 0.0)
    d.save(tmp_path / "d.npz")
    back = R.Disturbance.load(tmp_path / "d.npz", group=3)
    assert (back.disc, back.seconds, back.delta_old, back.delta_new, back.group) == (7, 0.25, 0.004, 0.0, 3)
    np.testing.assert_array_equal(back.changed, d.changed)
    np.testing.assert_array_equal(back.r, d.r)


@pytest.mark.slow  # the quick reproduction (≈ 45 s on 2 cores)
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
