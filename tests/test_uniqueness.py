"""Uniqueness reported, never assumed (docs/theory.md, "When the answer is not unique").

Equal, two-valued and continuous δ on periodic cells (the forces unique only in the last; a strain component
without conjugate stress is not unique even there), the least-norm
point of a degenerate face the same for every method, the strain's range against an independent LP over the
face (scipy's linprog, not the package's HiGHS models), the dof balance with the pinned disc counted, the
exactness flag, and the record in JSON, HDF5, the campaign row and the CLI.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import forcechain as fc
from solver_cases import face_lp_range

pytestmark = pytest.mark.filterwarnings("ignore::forcechain.SmallCellWarning")

NX, NY = 16, 18


def _two_valued(seed, n=NX * NY):
    rng = np.random.default_rng(seed)
    return np.where(rng.random(n) < 0.5, 0.0, 0.01)


@pytest.fixture(scope="module")
def equal():
    p = fc.assemble(fc.periodic_cell(NX, NY, delta=np.full(NX * NY, 0.005)), "periodic", (1.0, 1.0, 0.0))
    return p, {m: fc.solve(p, method=m, progress=False) for m in ("ipm", "highs")}


@pytest.fixture(scope="module")
def two_valued():
    # seed 3 of the two-valued draw: one self-stress on the least-norm support, ε12 free over 7.2e-4
    p = fc.assemble(fc.periodic_cell(NX, NY, delta=_two_valued(3)), "periodic", (1.5, 0.5, 0.0))
    return p, {m: fc.solve(p, method=m, progress=False) for m in ("ipm", "highs")}


def _assert_least_norm(problem, sol):
    """The forces of least norm on the face: on their support S, f_S is in the range of G_S (orthogonal to
    every self-stress of S), which a dense least-squares fit decides."""
    S = np.nonzero(sol.active)[0]
    GS = problem.G[S].toarray()
    z, *_ = np.linalg.lstsq(GS, sol.force[S], rcond=None)
    assert np.abs(GS @ z - sol.force[S]).max() < 1e-9 * problem.force_scale


def test_equal_delta_forces_are_not_unique_and_every_method_returns_the_least_norm_point(equal):
    p, sols = equal
    for m, s in sols.items():
        assert s.success and s.exact, m
        assert s.forces_unique is False, m
        iso = s.certificate.isostaticity
        # every contact carries force: the self-stresses are what the contacts exceed the degrees of freedom by
        assert s.n_active == p.n_contacts
        assert s.n_self_stresses == p.n_contacts - np.linalg.matrix_rank(p.G.toarray())
        # 3n contacts on 2n + 3 − 2 unknowns, G of full column rank: n − 1 self-stresses
        assert s.n_self_stresses == iso.dof_balance == p.n_contacts - p.n_dof == NX * NY - 1
        assert iso.self_stress_free is False
        _assert_least_norm(p, s)
        assert s.strain_unique is True
    np.testing.assert_allclose(sols["ipm"].force, sols["highs"].force, rtol=0, atol=1e-9 * p.force_scale)
    # an isotropic load on equal δ: the least-norm forces are the same in each direction
    for k in range(3):
        fk = sols["ipm"].force[p.contact_dir == k + 1]
        assert np.ptp(fk) < 1e-9 * p.force_scale


def test_two_valued_delta_forces_and_strain_are_not_unique(two_valued):
    p, sols = two_valued
    for m, s in sols.items():
        assert s.success and s.exact, m
        assert s.forces_unique is False and s.n_self_stresses >= 1, m
        _assert_least_norm(p, s)
        # σ12 = 0: ε12 is fixed by the constraints only and ranges over the face; ε11 and ε22 are unique
        assert s.strain_unique is False
        rng = np.asarray(s.strain_range)
        assert rng.shape == (3, 2)
        assert rng[0, 0] == rng[0, 1] == s.strain[0] and rng[1, 0] == rng[1, 1] == s.strain[1]
        assert rng[2, 0] <= s.strain[2] <= rng[2, 1] and rng[2, 1] - rng[2, 0] > 1e-2 * 0.01
        np.testing.assert_allclose(rng[2], face_lp_range(p, s, 2), rtol=0, atol=1e-12)
    np.testing.assert_allclose(sols["ipm"].force, sols["highs"].force, rtol=0, atol=1e-9 * p.force_scale)
    np.testing.assert_allclose(sols["ipm"].strain_range, sols["highs"].strain_range, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", ["ipm", "highs"])
def test_continuous_delta_forces_and_strain_are_unique(method):
    p = fc.assemble(fc.periodic_cell(NX, NY, seed=3), "periodic", (1.2, 0.8, 0.15))
    s = fc.solve(p, method=method, progress=False)
    assert s.success and s.exact
    assert s.forces_unique is True and s.n_self_stresses == 0
    assert s.strain_unique is True
    np.testing.assert_array_equal(np.asarray(s.strain_range), np.column_stack([s.strain, s.strain]))
    assert np.linalg.matrix_rank(p.G[s.active].toarray()) == s.n_active
    for j in range(3):
        np.testing.assert_allclose(face_lp_range(p, s, j), [s.strain[j]] * 2, rtol=0, atol=1e-12)


def test_continuous_delta_a_strain_without_conjugate_stress_ranges_over_the_face():
    """σ12 = 0 on continuous δ: the forces are unique, ε11 and ε22 too, but ε12 is fixed only by the
    constraints and ranges over an interval of the optimal face (against linprog on the whole face)."""
    p = fc.assemble(fc.periodic_cell(NX, NY, seed=3), "periodic", (1.5, 0.5, 0.0))
    s = fc.solve(p, method="ipm", progress=False)
    assert s.success and s.exact and s.forces_unique is True and s.n_self_stresses == 0
    assert s.strain_unique is False
    rng = np.asarray(s.strain_range)
    for j in range(3):
        np.testing.assert_allclose(rng[j], face_lp_range(p, s, j), rtol=0, atol=1e-12)
    assert rng[0, 0] == rng[0, 1] and rng[1, 0] == rng[1, 1] and rng[2, 1] - rng[2, 0] > 1e-2 * 0.01


@pytest.mark.parametrize("seed", [0, 1])
def test_pressure_strain_range_matches_an_independent_lp_on_the_face(seed):
    """Under the pressure BC the strain of eq. 7 depends on perimeter mechanisms: every component ranges
    over an interval of the optimal face (continuous δ, forces unique)."""
    p = fc.assemble(fc.hexagon(8, seed=seed), "pressure", (1.0, 1.0, 0.0))
    s = fc.solve(p, method="ipm", progress=False)
    assert s.success and s.exact and s.forces_unique is True
    assert s.strain_unique is False
    rng = np.asarray(s.strain_range)
    for j in range(3):
        lo, hi = face_lp_range(p, s, j)
        np.testing.assert_allclose(rng[j], [lo, hi], rtol=0, atol=1e-12)
        assert lo <= s.strain[j] <= hi
    assert (rng[:, 1] - rng[:, 0]).max() > 1e-4 * 0.01


@pytest.mark.parametrize(("seed", "role"), [(3, "line"), (4, "line"), (9, "rattler"), (14, "rattler")])
def test_the_dof_balance_counts_the_pinned_disc(seed, role):
    """Periodic 24×28 cells whose pinned disc 0 is a chain or single-contact disc, or a rattler: the pin
    fixes the translations, not the disc's own slide, so the balance is zero (isostatic: the only mechanisms
    are the rattlers' and the line discs' slides), and it equals n_self_stresses less the further mechanisms
    that a dense rank of G_C leaves (nullity − d·rattlers − local mechanisms). Counting the pinned disc as
    fixed gave −1 (line) and −2 (rattler) on these cells."""
    from forcechain.certificate import active_structure
    p = fc.assemble(fc.periodic_cell(24, 28, seed=seed), "periodic", (1.0, 1.0, 0.0))
    s = fc.solve(p, method="ipm", progress=False)
    st = active_structure(p, s.active)
    assert (st["line"][0] if role == "line" else st["total"][0] == 0)
    iso = s.certificate.isostaticity
    rank = np.linalg.matrix_rank(p.G[s.active].toarray())
    further = (p.n_dof - rank) - p.dimension * iso.n_rattlers - iso.n_mechanisms
    assert iso.dof_balance == (s.n_active - rank) - further == 0
    assert s.n_self_stresses == 0 and s.forces_unique is True


def test_the_dof_balance_identity_on_pressure_hexagons():
    """The same identity under the pressure BC (pins on discs A and B: three rigid motions), where perimeter
    mechanisms make the balance negative."""
    for seed in range(3):
        p = fc.assemble(fc.hexagon(6, seed=seed), "pressure", (1.0, 0.6, 0.0))
        s = fc.solve(p, method="highs", progress=False)
        iso = s.certificate.isostaticity
        rank = np.linalg.matrix_rank(p.G[s.active].toarray())
        further = (p.n_dof - rank) - p.dimension * iso.n_rattlers - iso.n_mechanisms
        assert further >= 0
        assert iso.dof_balance == (s.n_active - rank) - further


def test_an_iterate_certified_as_it_is_is_not_exact(monkeypatch):
    """When no exact solve or face succeeds, finish certifies the method's own (f, U): exact False, forces
    and strain uniqueness not decided, and reproduce does not count it as certified."""
    import time
    from forcechain.solvers import finish as fin
    p = fc.assemble(fc.periodic_cell(NX, NY, seed=3), "periodic", (1.0, 1.0, 0.0))
    ref = fc.solve(p, method="highs", progress=False)
    monkeypatch.setattr(fin, "examine", lambda *a, **k: None)

    class NoExact:
        quick, pardiso, proved = False, None, False

        def __call__(self, active, U0):
            return None, U0, "no exact route (test)"

    s = fin.finish(p, force=ref.force, U=ref.U, method="test", version="", what="given", t0=time.perf_counter(),
                   iterations=0, exact=NoExact())
    assert s.success and s.exact is False
    assert s.forces_unique is None and s.strain_unique is None and s.strain_range is None
    assert "not an exact solve" in s.uniqueness
    summ = s.summary()
    assert summ["exact"] is False and summ["forces_unique"] is None


def test_the_record_in_json_hdf5_and_the_campaign_row(two_valued, tmp_path):
    from forcechain.campaign.worker import ROW_COLUMNS
    from forcechain.io import load_solution, write_solution
    p, sols = two_valued
    s = sols["ipm"]
    summ = json.loads(json.dumps(s.summary()))
    for k in ("exact", "forces_unique", "n_self_stresses", "strain_unique", "strain_range", "uniqueness"):
        assert k in summ
    assert summ["forces_unique"] is False and summ["strain_unique"] is False
    assert np.allclose(summ["strain_range"], s.strain_range)
    path = write_solution(s, tmp_path / "s.h5")
    back = load_solution(path)
    assert (back.exact, back.forces_unique, back.n_self_stresses, back.strain_unique) == \
        (s.exact, s.forces_unique, s.n_self_stresses, s.strain_unique)
    np.testing.assert_array_equal(back.strain_range, s.strain_range)
    for c in ("exact", "forces_unique", "n_self_stresses", "strain_unique", "eps12_min", "eps12_max"):
        assert c in ROW_COLUMNS


def test_the_cli_warns_on_stderr_when_the_forces_are_not_unique(tmp_path, capsys):
    from forcechain.cli import main
    np.save(tmp_path / "delta.npy", np.full(NX * NY, 0.005))
    rc = main(["solve", "--size", f"{NX}x{NY}", "--delta", str(tmp_path / "delta.npy"), "--method", "ipm",
               "--no-progress", "--json"])
    out = capsys.readouterr()
    assert rc == 0
    assert json.loads(out.out)["forces_unique"] is False
    lines = [ln for ln in out.err.splitlines() if "not unique" in ln]
    assert len(lines) == 1 and lines[0].startswith("forcechain: warning: the forces are not unique")
    assert "least norm" in lines[0]
    rc = main(["solve", "--size", f"{NX}x{NY}", "--seed", "3", "--stress", "1.2,0.8,0.15", "--method", "ipm",
               "--no-progress", "--json"])
    out = capsys.readouterr()
    assert rc == 0 and "not unique" not in out.err


@pytest.mark.slow
def test_auto_falls_back_when_ipm_is_certified_but_not_exact(monkeypatch):
    import dataclasses
    import forcechain.solvers as S
    p = fc.assemble(fc.periodic_cell(24, 28, seed=1), "periodic", (1.0, 1.0, 0.0))
    assert p.n_contacts >= S.AUTO_IPM_MIN_CONTACTS
    real = S.METHODS["ipm"]

    def not_exact(problem, **kw):
        sol = real[0](problem, **kw)
        return dataclasses.replace(sol, exact=False, message="an iterate (test)")

    monkeypatch.setitem(S.METHODS, "ipm", (not_exact, real[1], real[2]))
    sol = fc.solve(p, method="auto", progress=False)
    assert sol.success and sol.exact
    assert sol.message.startswith("auto: ipm certified but not exact (an iterate (test)); fell back to highs-ds")
