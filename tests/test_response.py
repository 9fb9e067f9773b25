"""The response to a point force (docs/theory.md, "Response to a point force"): hand-solved networks, the
certificate, superposition, the finite re-solve's limit, force balance on the floor, errors, profiles, CLI."""
import json

import numpy as np
import pytest

import forcechain as fc
from forcechain.cli import main
from forcechain.errors import InputError, UnsustainableLoadError
from forcechain.greens import LinearResponse, floor_mask, response, top_disc
from forcechain.greens.profiles import moments, peaks, power_fit, stress_grid

S3 = np.sqrt(3.0)


@pytest.fixture(scope="module")
def tiny():
    """hexagon p=2 on a floor: discs 0, 1 the floor; 3 rests on both (contacts 3: 0–3 at 60°, 8: 1–3 at 120°);
    0–3–6 is one straight 60° line (contacts 3 and 6)."""
    return fc.assemble(fc.hexagon(2, alpha=0.01, seed=1), "pile")


@pytest.fixture(scope="module")
def pile():
    """A pile whose top disc its active network carries (checked)."""
    sol = fc.solve(fc.assemble(fc.hexagon(8, alpha=0.01, seed=1), "pile"))
    assert sol.success
    return sol


def _mask(problem, idx):
    m = np.zeros(problem.n_contacts, dtype=bool)
    m[list(idx)] = True
    return m


def test_a_disc_on_two_floor_discs_by_hand(tiny):
    with LinearResponse(tiny, _mask(tiny, [3, 8]), self_stress_free=True) as op:
        down = op(3, (0.0, -1.0))
        side = op(3, (1.0, 0.0))
    # f (sin 60° + sin 60°) = 1 downward: f = 1/√3 on each, both compressed further
    np.testing.assert_allclose(down.force[[3, 8]], [1 / S3, 1 / S3], rtol=0, atol=1e-14)
    # sideways: f₁ cos 60° − f₂ cos 60° = 1 with no vertical part: ±1 (the 120° contact pushes, the 60° one pulls)
    np.testing.assert_allclose(side.force[[3, 8]], [-1.0, 1.0], rtol=0, atol=1e-14)
    assert down.residual <= 1e-14 and down.self_stress_free
    np.testing.assert_allclose(down.transmitted.sum(axis=0), [0.0, -1.0], atol=1e-14)
    np.testing.assert_allclose(down.transmitted[0], [-0.5 / S3, -0.5], atol=1e-14)  # the left floor disc


def test_a_chain_carries_a_force_along_its_line_and_no_other(tiny):
    line = -np.array([0.5, S3 / 2])
    with LinearResponse(tiny, _mask(tiny, [3, 6]), self_stress_free=True) as op:
        r = op(6, 2.0 * line)
        np.testing.assert_allclose(r.force[[3, 6]], [2.0, 2.0], atol=1e-14)
        np.testing.assert_allclose(r.transmitted[0], 2.0 * line, atol=1e-14)
        with pytest.raises(UnsustainableLoadError, match=r"disc 6 is held on one line along direction 2 .*sideways"):
            op(6, (0.0, -1.0))
        assert not op(6, (0.0, -1.0), strict=False).carried


def test_certified_and_balanced_on_the_floor(pile):
    r = response(pile, "top", (0.0, -1.0))
    assert r.carried and r.residual <= 1e-10 and r.self_stress_free
    assert r.disc == top_disc(pile.problem)
    fl = floor_mask(pile.problem)
    np.testing.assert_allclose(r.transmitted[fl].sum(axis=0), [0.0, -1.0], atol=1e-10)
    assert np.all(r.transmitted[~fl] == 0)
    assert np.all(r.force[~pile.active] == 0)
    # the response equation on the active network, recomputed here from G
    p = pile.problem
    F = np.zeros(p.n_dof)
    F[p.disc_dof[r.disc]] = (0.0, -1.0)
    assert np.max(np.abs(p.G.T @ r.force - F)) <= 1e-10


def test_superposition_and_one_factor_for_many_points(pile):
    p = pile.problem
    free = np.nonzero((p.disc_dof >= 0).all(axis=1))[0]
    with LinearResponse.from_solution(pile) as op:
        batch = op(free, (0.0, -1.0), strict=False)
        ok = free[batch.carried][:6]
        assert ok.size >= 2
        a, b = op(int(ok[0]), (0.3, -1.0)), op(int(ok[1]), (-0.7, -0.2))
        load = np.zeros(p.disc_dof.shape)
        load[ok[0]] += (0.3, -1.0)
        load[ok[1]] += (-0.7, -0.2)
        both = op.of_load(load)
        np.testing.assert_allclose(both.force, a.force + b.force, atol=1e-12)
        np.testing.assert_allclose(op(int(ok[0]), (0.3, -1.0), scale=2.5).force, 2.5 * a.force, atol=1e-12)
        for j, d in enumerate(free[:8]):
            if batch.carried[j]:
                np.testing.assert_allclose(batch.point(j).force, op(int(d), (0.0, -1.0)).force, atol=1e-10)


def test_linear_response_is_the_small_scale_limit_of_the_re_solve(pile):
    lin = response(pile, "top", (0.0, -1.0))
    assert lin.opening_scale > 1e-4
    for s in (1e-4, 1e-6):
        fin = response(pile, "top", (0.0, -1.0), finite=True, scale=s)
        assert fin.rearranged == 0 and fin.valid
        np.testing.assert_allclose(fin.force / s, lin.force, atol=1e-7 / s * 1e-4 + 1e-6)
        np.testing.assert_allclose(fin.transmitted.sum(axis=0) / s, [0.0, -1.0], atol=1e-6)
    # exact, not only to first order, up to the opening scale: the same network, forces f + s Δf
    s = 0.5 * lin.opening_scale
    fin = response(pile, "top", (0.0, -1.0), finite=True, scale=s)
    assert fin.rearranged == 0
    np.testing.assert_allclose(fin.force, s * lin.force, atol=1e-8)


def test_a_large_force_rearranges_the_network(pile):
    lin = response(pile, "top", (0.0, -1.0))
    s = 20.0 * lin.opening_scale
    fin = response(pile, "top", (0.0, -1.0), finite=True, scale=s)
    assert fin.rearranged > 0 and not fin.valid
    assert fin.after.certificate.ok
    fl = floor_mask(pile.problem)
    np.testing.assert_allclose(fin.transmitted[fl].sum(axis=0), [0.0, -s], atol=1e-7 * s)


def test_clear_errors(pile):
    p = pile.problem
    n = p.disc_dof.shape[0]
    with pytest.raises(InputError, match=rf"disc = {n} is out of range: .* has {n} discs"):
        response(pile, n, (0.0, -1.0))
    with pytest.raises(InputError, match="held by the support"):
        response(pile, int(np.argmax(floor_mask(p))), (0.0, -1.0))
    touched = np.zeros(n, dtype=bool)
    touched[p.contact_i[pile.active]] = touched[p.contact_j[pile.active]] = True
    rattlers = np.nonzero(~touched & (p.disc_dof >= 0).all(axis=1))[0]
    assert rattlers.size
    with pytest.raises(UnsustainableLoadError, match=rf"disc {rattlers[0]} is a rattler"):
        response(pile, int(rattlers[0]), (0.0, -1.0))
    with pytest.raises(InputError, match="force is zero"):
        response(pile, "top", (0.0, 0.0))
    with pytest.raises(InputError, match="scale = -1"):
        response(pile, "top", (0.0, -1.0), scale=-1)
    with pytest.raises(InputError, match="'middle' is not an index or 'top'"):
        response(pile, "middle", (0.0, -1.0))


def test_pile_and_box_are_certified_and_hold_the_vertical_stress():
    for bc in ("pile", "box"):
        sol = fc.solve(fc.assemble(fc.hexagon(6, alpha=0.01, seed=2), bc, (1.0, 2.0, 0.0)))
        assert sol.success, sol.message
    p = fc.assemble(fc.hexagon(6, alpha=0.01, seed=2), "pile", (1.0, 2.0, 0.0))
    target, held = p.eq3_reference
    assert held.tolist() == [False, True, True]
    from forcechain.certificate import stress_from_forces
    sol = fc.solve(p)
    s = stress_from_forces(p, sol.force)
    np.testing.assert_allclose(s[held], target[held], atol=1e-9)
    np.testing.assert_allclose(target[1], 2.0, rtol=1e-12)  # no extra load: the floor holds the imposed σ22

def test_profiles_transmit_the_whole_force_at_every_depth(pile):
    r = response(pile, "top", (0.0, -1.0))
    p = pile.problem
    x = p.sample.x
    fl = floor_mask(p)
    depth = int(round((x[r.disc, 1] - x[fl, 1].max()) / (S3 / 2)))
    xs, zs, grid = stress_grid(x, 1.0, p.contact_i, p.contact_j, p.normal, r.force, r.disc, depth, 20.0)
    # Σ cells Δσ_yy · (a/2) = the vertical force across each mid-row line (only the floor holds the pile)
    np.testing.assert_allclose(grid[:, :, 1].sum(axis=1) * 0.5, np.ones(depth), atol=1e-10)


def test_peaks_widths_and_fits_on_known_profiles():
    x = np.arange(-20, 20.01, 0.5)
    y = np.exp(-0.5 * ((x - 5) / 1.0) ** 2) + 0.5 * np.exp(-0.5 * ((x + 5) / 2.0) ** 2)
    idx, hw = peaks(x, y)
    np.testing.assert_allclose(x[idx], [-5.0, 5.0])
    np.testing.assert_allclose(hw, [2.0 * np.sqrt(2 * np.log(2)), np.sqrt(2 * np.log(2))], rtol=0.05)
    assert peaks(x, -np.abs(y))[0].size == 0
    tot, mu, sd = moments(x, np.exp(-0.5 * (x / 3.0) ** 2))
    assert abs(mu) < 1e-12 and sd == pytest.approx(3.0, rel=1e-3)
    b, c = power_fit([1, 2, 4, 8], 3.0 * np.array([1, 2, 4, 8]) ** 0.5)
    assert b == pytest.approx(0.5, abs=1e-12) and c == pytest.approx(3.0, rel=1e-12)


@pytest.mark.slow
def test_cli_response_writes_files_summary_figures_and_report(tmp_path, capsys):
    out = tmp_path / "resp"
    args = ["response", "--bc", "pile", "--hexagon", "6", "--seed", "3", "--alpha", "0.01", "--disc", "top",
            "--force", "0,-1", "--samples", "2", "--out", str(out), "--no-progress"]
    assert main(args) == 0
    names = sorted(f.name for f in out.iterdir())
    assert names == ["field.h5", "field.png", "floor.png", "peaks.png", "profiles.png", "report.md", "sample_000.h5",
                     "sample_001.h5", "summary.json"]
    summ = json.loads((out / "summary.json").read_text())
    assert summ["samples"] == 2 and summ["seeds"] == [3, 4]
    assert summ["floor"]["total_mean"] == pytest.approx(1.0, abs=1e-9)
    assert all(r["total"] == pytest.approx(1.0, abs=1e-9) for r in summ["depth_rows"])
    assert "| number of peaks |" in (out / "report.md").read_text()
    import h5py
    with h5py.File(out / "sample_000.h5") as h:
        assert h["response/force"].shape == h["contacts/force"].shape
        assert str(h["response"].attrs["mode"]) in ("linear", "finite")
    with h5py.File(out / "field.h5") as h:
        # the mean field's rows integrate to the whole force, depth by depth (a pile: only the floor holds it)
        np.testing.assert_allclose(h["mean"][:, :, 1].sum(axis=1) * 0.5, 1.0, atol=1e-9)
        assert h["floor_mean"][()].sum() == pytest.approx(1.0, abs=1e-9)
    assert main(args) == 0  # a second run reads the samples back
    assert json.loads((out / "summary.json").read_text())["reused_files"] == 2
    capsys.readouterr()
    assert main(["response", "--bc", "pile", "--hexagon", "6", "--force", "0,x", "--samples", "1", "--out",
                 str(tmp_path / "bad")]) == 2
    assert "--force '0,x' is not numbers" in capsys.readouterr().err


def test_top_is_the_top_row_of_free_discs_and_walls_carry_the_force():
    sol = fc.solve(fc.assemble(fc.hexagon(6, alpha=0.01, seed=2), "walls"))
    p = sol.problem
    t = top_disc(p)
    free = (p.disc_dof >= 0).all(axis=1)
    assert free[t] and p.sample.x[t, 1] == pytest.approx(p.sample.x[free, 1].max())
    assert abs(p.sample.x[t, 0] - p.sample.x[free & np.isclose(p.sample.x[:, 1], p.sample.x[t, 1]), 0].mean()) <= 0.5
    r = response(sol, "top", (0.0, -1.0), finite=True, scale=1e-3)
    # stress-controlled walls: the wall discs together take the force (the strain keeps the stress)
    np.testing.assert_allclose(r.transmitted.sum(axis=0) / 1e-3, [0.0, -1.0], atol=1e-5)


def test_pile_boundary_names():
    from forcechain.greens.ensemble import pile_boundary
    assert pile_boundary("walls").name == "walls"
    assert pile_boundary("pressure").name == pile_boundary("pile").name == "pile"
    assert pile_boundary("box").name == "box"
    with pytest.raises(InputError, match="--bc 'periodic' is not a pile's boundary"):
        pile_boundary("periodic")
    with pytest.raises(InputError, match="bc = 'pile' needs a lattice block"):
        fc.assemble(fc.make_packing([[0.0, 0.0], [1.0, 0.0]], [1.0, 1.0]), "pile")
