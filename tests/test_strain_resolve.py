"""The strain's range by re-solves with the load moved along the gradient (LP sensitivity; docs/theory.md, "When
the answer is not unique"): the same ranges as the LPs on a region of discs where both run (each forced by
``FaceSettings.range_method``), ranges above ``FaceSettings.range_max_discs`` against scipy's linprog on the
whole face, the load of the moved problem, and the one-line errors of the new settings."""
from __future__ import annotations

import json

import numpy as np
import pytest

import forcechain as fc
from forcechain.solution import strain_gradient
from forcechain.solvers import FaceSettings
from forcechain.solvers.sensitivity import face_load, perturbed_problem
from solver_cases import face_lp_range

pytestmark = pytest.mark.filterwarnings("ignore::forcechain.SmallCellWarning")

ALPHA = 0.01  # the samples' default disorder


def _both(problem, method="ipm"):
    return {rm: fc.solve(problem, method=method, progress=False, face={"range_method": rm})
            for rm in ("region", "resolve")}


@pytest.fixture(scope="module")
def periodic_30x34():
    # continuous δ, seed 4: forces unique, ε11 and ε22 unique, ε12 free over 5.3e-3 α under σ12 = 0
    return fc.assemble(fc.periodic_cell(30, 34, seed=4), "periodic", (1.5, 0.5, 0.0))


@pytest.mark.parametrize("method", ["ipm", "highs"])
def test_resolves_give_the_region_lps_ranges_on_a_periodic_cell(periodic_30x34, method):
    p = periodic_30x34
    sols = _both(p, method)
    for rm, s in sols.items():
        assert s.success and s.exact and s.forces_unique is True, rm
        assert s.strain_unique is False and s.strain_pending is None, rm
        rng = np.asarray(s.strain_range)
        assert rng[0, 0] == rng[0, 1] == s.strain[0] and rng[1, 0] == rng[1, 1] == s.strain[1], rm
        assert rng[2, 0] <= s.strain[2] <= rng[2, 1] and rng[2, 1] - rng[2, 0] > 1e-3 * ALPHA, rm
    assert "re-solve" in sols["resolve"].uniqueness and "LP(s)" in sols["region"].uniqueness
    np.testing.assert_allclose(sols["resolve"].strain_range, sols["region"].strain_range, rtol=0, atol=1e-9 * ALPHA)


def test_resolves_give_the_region_lps_ranges_under_the_pressure_bc():
    """Strain of eq. 7 (its gradient loads every particle): all three components range on a hexagon p = 12."""
    p = fc.assemble(fc.hexagon(12, seed=0), "pressure", (1.0, 1.0, 0.0))
    sols = _both(p)
    for rm, s in sols.items():
        assert s.success and s.strain_unique is False, rm
        assert np.all(np.diff(s.strain_range, axis=1) > 1e-3 * ALPHA), rm
    np.testing.assert_allclose(sols["resolve"].strain_range, sols["region"].strain_range, rtol=0, atol=1e-9 * ALPHA)


@pytest.fixture(scope="module")
def periodic_50x58():
    # 2 900 discs, above FaceSettings.range_max_discs: continuous δ, seed 1, ε12 free under σ12 = 0
    p = fc.assemble(fc.periodic_cell(50, 58, seed=1), "periodic", (1.5, 0.5, 0.0))
    return p, fc.solve(p, progress=False)


def test_above_range_max_discs_the_range_comes_from_resolves_and_matches_linprog_on_the_face(periodic_50x58):
    p, s = periodic_50x58
    assert p.disc_dof.shape[0] > FaceSettings().range_max_discs
    assert s.success and s.exact and s.forces_unique is True
    assert s.strain_unique is False and s.strain_range is not None
    assert "re-solve" in s.uniqueness and "range_max_discs" in s.uniqueness
    rng = np.asarray(s.strain_range)
    assert np.all(rng[:, 0] <= s.strain) and np.all(s.strain <= rng[:, 1])
    assert rng[0, 0] == rng[0, 1] and rng[1, 0] == rng[1, 1] and rng[2, 1] - rng[2, 0] > 1e-3 * ALPHA
    np.testing.assert_allclose(rng[2], face_lp_range(p, s, 2), rtol=0, atol=1e-9 * ALPHA)


def test_the_cli_shows_the_range_above_range_max_discs(periodic_50x58, capsys):
    from forcechain.cli import main
    p, s = periodic_50x58
    rc = main(["solve", "--size", "50x58", "--seed", "1", "--stress", "1.5,0.5,0", "--no-progress", "--json"])
    out = capsys.readouterr()
    assert rc == 0
    got = json.loads(out.out)
    assert got["strain_unique"] is False
    np.testing.assert_allclose(got["strain_range"], s.strain_range, rtol=0, atol=1e-12 * ALPHA)
    lines = [ln for ln in out.err.splitlines() if "not unique" in ln]
    assert len(lines) == 1 and f"ε12 ∈ [{s.strain_range[2][0]:.6g}, {s.strain_range[2][1]:.6g}]" in lines[0]


def test_above_resolve_max_discs_the_range_is_none_and_the_note_names_the_field(periodic_30x34):
    s = fc.solve(periodic_30x34, method="ipm", progress=False,
                 face={"range_method": "resolve", "resolve_max_discs": 1000})
    assert s.success and s.strain_unique is False and s.strain_range is None and s.strain_pending is None
    assert "FaceSettings.resolve_max_discs = 1000" in s.uniqueness


def test_the_pending_note_is_split_at_its_marker_when_both_parts_hold_semicolons(periodic_30x34):
    """The face code's note is "<forces>; <strain range pending (…)>"; the re-solves keep the forces part whole
    and the reason the region LPs were not used, whatever "; " either part holds."""
    import dataclasses

    from forcechain.solvers.exact.uniqueness import PENDING
    from forcechain.solvers.sensitivity import strain_by_resolves

    s = fc.solve(periodic_30x34, method="ipm", progress=False, face={"range_method": "region"})
    forces = "forces unique (one; two)"
    why = "the region LPs not used: over FaceSettings.range_max_discs; and more"
    fake = dataclasses.replace(s, uniqueness=f"{forces}; {PENDING} (ε12 outside the row space, {why})",
                               strain_pending=np.array([False, False, True]))
    out = strain_by_resolves(periodic_30x34, fake, resolve=None, settings=FaceSettings(resolve_max_discs=10))
    head, _, strain_note = out.uniqueness.partition("; strain not unique (")
    assert head == forces and strain_note.startswith("ε12 outside the row space of the active set")
    assert why in strain_note and PENDING not in out.uniqueness and out.strain_range is None


def test_the_face_load_has_the_optimal_face_of_the_load_and_moves_as_an_extra_load(periodic_30x34):
    """F̃ = G_Bᵀ (f_s on B): (f̃, U*) is an optimal pair of it at rounding (the same face), and a moved load is an
    extra load on the particles, eq. 3 then checked against F_ε / V on a periodic cell and not under pressure."""
    from forcechain.certificate import certify
    p = periodic_30x34
    s = fc.solve(p, method="ipm", progress=False, face={"range_method": "region"})
    Ft, ft = face_load(p, s.active)
    np.testing.assert_array_equal(ft[s.active], p.force_scale)
    assert not ft[~s.active].any()
    q = perturbed_problem(p, Ft)
    assert q.G is p.G and q.h0 is p.h0 and np.array_equal(q.stress, p.stress)
    free = p.disc_dof >= 0
    np.testing.assert_array_equal(q.extra_load[free], (Ft - p.F)[p.disc_dof[free]])
    cert = certify(q, ft, s.U, s.active)
    assert cert.ok and cert.worst < 1e-12
    assert q.eq3_reference[1].all()
    h = fc.assemble(fc.hexagon(6, seed=0), "pressure", (1.0, 1.0, 0.0))
    g = strain_gradient(h)[:, 0]
    r = perturbed_problem(h, h.F + 0.5 * g)
    hf = h.disc_dof >= 0
    np.testing.assert_allclose(r.extra_load[hf], 0.5 * g[h.disc_dof[hf]], rtol=0, atol=1e-15 * np.abs(h.F).max())
    assert not r.extra_load[~hf].any() and not r.eq3_reference[1].any()


def test_two_valued_delta_forces_not_unique_resolves_give_the_region_lps_ranges():
    """The least-norm forces' support carries a self-stress: the face of B is still the optimal face."""
    rng = np.random.default_rng(3)
    p = fc.assemble(fc.periodic_cell(16, 18, delta=np.where(rng.random(16 * 18) < 0.5, 0.0, 0.01)), "periodic",
                    (1.5, 0.5, 0.0))
    sols = _both(p)
    for rm, s in sols.items():
        assert s.success and s.forces_unique is False and s.strain_unique is False, rm
    np.testing.assert_allclose(sols["resolve"].strain_range, sols["region"].strain_range, rtol=0, atol=1e-9 * ALPHA)


def test_examine_off_leaves_the_face_undecided(periodic_30x34):
    s = fc.solve(periodic_30x34, method="ipm", progress=False, face={"examine": False})
    assert s.success and s.exact
    assert s.forces_unique is None and s.strain_unique is None and s.strain_range is None
    assert "FaceSettings.examine" in s.uniqueness


@pytest.mark.parametrize(("field", "value", "match"), [
    ("range_method", "lp", "range_method = 'lp' is unknown: use one of 'auto', 'region', 'resolve'"),
    ("resolve_max_discs", -1, "resolve_max_discs = -1 must be an integer ≥ 0"),
    ("resolve_step", 0.0, r"resolve_step = 0.0 must lie in \(0, 0.01\], e.g. 0.0001"),
    ("resolve_step", 0.5, r"resolve_step = 0.5 must lie in \(0, 0.01\]"),
    ("resolve_rounds", 0, "resolve_rounds = 0 must be an integer ≥ 1"),
    ("examine", "no", "examine = 'no' must be True or False"),
])
def test_bad_face_settings_get_one_line_errors(field, value, match):
    with pytest.raises(fc.InputError, match=match):
        FaceSettings(**{field: value})
