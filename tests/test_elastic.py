"""Elastic contacts (docs/theory.md, "Elastic contacts"): the QP pair of ``assemble(..., stiffness=κ)``.

Every check is a hand-solved case, an identity, the agreement of two independent solvers (the interior point and
clarabel, or the rigid LP in the limit κ → ∞), an invariance, or an error message; nothing is a stored number.
"""
import dataclasses
import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

import forcechain as fc
from forcechain.elastic import certify_elastic, dual_value, primal_value, residual_gap
from forcechain.errors import InputError
from forcechain.solvers.elastic import clarabel_available, solve_stiffness_sweep

needs_clarabel = pytest.mark.skipif(not clarabel_available(), reason="clarabel (forcechain[elastic]) not installed")


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.SmallCellWarning)
        warnings.simplefilter("ignore", fc.CornerStrutWarning)
        yield


@pytest.fixture(scope="module")
def cell():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fc.periodic_cell(30, 30, alpha=0.01, seed=1)


# --------------------------------------------------------------------------- hand-solved cases

def _chains(gaps, vertical_gap=0.03):
    """One inner disc per gap, each on a horizontal chain wall–disc–wall of unit branches, its two contacts of
    gap g, plus a wall above and below at ``vertical_gap + g`` (open, they only hold the disc sideways); chains 5
    apart. Under bc walls and σ = (1, 0, 0) each chain's two forces are equal and Σ_chains 2 f = V σ11."""
    x, d, wall = [], [], []
    for c, g in enumerate(gaps):
        y = 5.0 * c
        x += [(0.0, y), (2.0, y), (1.0, y + 1.0 + vertical_gap), (1.0, y - 1.0 - vertical_gap), (1.0, y)]
        d += [1.0, 1.0, 1.0, 1.0, 1.0 - 2.0 * g]
        wall += [True, True, True, True, False]
    box = (2.0, 5.0 * len(gaps))
    return fc.make_packing(np.array(x), np.array(d), box=box, periodic=False, wall=np.array(wall), cutoff=0.2)


def _chain_forces(sol):
    p = sol.problem
    horizontal = np.abs(p.normal[:, 0]) > 0.5
    return sol.force[horizontal], sol.force[~horizontal]


@pytest.mark.parametrize("kappa", [0.3, 3.0])
def test_one_disc_between_two_walls_by_hand(kappa):
    """Wall–disc–wall (three discs, two contacts of gap g): statically determined, f = V σ11 / 2 for every κ,
    and the container strain closes the gap plus the deflection: ε11 = g + f/k (unit branches)."""
    g = 0.01
    pk = _chains([g])
    p = fc.assemble(pk, "walls", (1.0, 0.0, 0.0), stiffness=kappa)
    a = p.length_scale
    assert p.contact_stiffness == pytest.approx(kappa * 0.5 * a / (2.0 * np.mean(p.h0)), rel=1e-14)
    sol = fc.solve(p, method="ipm").raise_for_status()
    f_h, f_v = _chain_forces(sol)
    S = p.area * 1.0
    np.testing.assert_allclose(f_h, S / 2.0, rtol=1e-9)
    np.testing.assert_allclose(f_v, 0.0, atol=1e-9 * p.force_scale)
    assert sol.strain[0] == pytest.approx(g + (S / 2.0) / p.contact_stiffness, rel=1e-8)
    assert sol.mean_overlap == pytest.approx((S / 2.0) / p.contact_stiffness / p.disorder_length, rel=1e-8)


@pytest.mark.parametrize("kappa,shared", [(5.0, True), (500.0, False)])
def test_two_chains_in_parallel_by_hand(kappa, shared):
    """Two chains of gaps g1 < g2 in parallel: rigid, the first carries everything; elastic, minimising
    2 g1 a + 2 g2 b + (a² + b²)/k with a + b = S/2 gives a − b = k (g2 − g1) while b ≥ 0 (both carry), else
    a = S/2, b = 0."""
    g1, g2 = 0.01, 0.02
    pk = _chains([g1, g2])
    p = fc.assemble(pk, "walls", (1.0, 0.0, 0.0), stiffness=kappa)
    k, S = p.contact_stiffness, p.area
    assert (k * (g2 - g1) < S / 2.0) is shared
    a = S / 4.0 + k * (g2 - g1) / 2.0 if shared else S / 2.0
    b = S / 2.0 - a
    sol = fc.solve(p).raise_for_status()
    f_h, _ = _chain_forces(sol)
    np.testing.assert_allclose(np.sort(f_h), np.sort([a, a, b, b]), rtol=1e-9, atol=1e-9 * p.force_scale)
    assert sol.strain[0] == pytest.approx(g1 + a / k, rel=1e-8)
    assert sol.n_active == (4 if shared else 2)
    rigid = fc.solve(fc.assemble(pk, "walls", (1.0, 0.0, 0.0)), method="highs").raise_for_status()
    np.testing.assert_allclose(np.sort(_chain_forces(rigid)[0]), [0, 0, S / 2, S / 2], atol=1e-9 * p.force_scale)


# --------------------------------------------------------------------------- the rigid limit and identities

def test_infinite_stiffness_is_exactly_the_rigid_problem(cell):
    p0 = fc.assemble(cell, "periodic")
    for kappa in (None, math.inf):
        p = fc.assemble(cell, "periodic", stiffness=kappa)
        assert not p.elastic and p.stiffness == math.inf and p.contact_stiffness == math.inf
        assert (p.G != p0.G).nnz == 0 and np.array_equal(p.h0, p0.h0) and np.array_equal(p.F, p0.F)
    a = fc.solve(p0, method="highs")
    b = fc.solve(fc.assemble(cell, "periodic", stiffness=math.inf), method="highs")
    assert np.array_equal(a.force, b.force) and a.summary()["stiffness"] is None and b.mean_overlap == 0.0


def test_stiff_contacts_converge_to_the_rigid_answer(cell):
    """κ → ∞: the forces tend to the LP's (error falling with κ), the active set becomes the LP's, and the strain
    exceeds the LP's by the deflection, O(1/κ)."""
    rigid = fc.solve(fc.assemble(cell, "periodic"), method="highs").raise_for_status()
    fs = rigid.problem.force_scale
    errs = []
    for kappa in (1e4, 1e6, 1e8):
        sol = fc.solve(fc.assemble(cell, "periodic", stiffness=kappa)).raise_for_status()
        errs.append(float(np.abs(sol.force - rigid.force).max()) / fs)
        d_eps = float(np.abs(sol.strain - rigid.strain).max()) / cell.alpha
        assert d_eps < 10.0 / kappa
    assert errs[0] > errs[1] and errs[2] < 1e-6
    assert np.array_equal(sol.active, rigid.active)


def test_active_fraction_grows_as_the_contacts_soften(cell):
    """On one packing N*/N does not decrease as κ falls (from the stiff end down to every contact closed)."""
    p = fc.assemble(cell, "periodic")
    kappas = [1e3, 100.0, 30.0, 10.0, 3.0, 1.0, 0.1]
    fr = [s.raise_for_status().active_fraction for s in solve_stiffness_sweep(p, kappas)]
    assert all(b >= a for a, b in zip(fr, fr[1:])), fr
    assert fr[0] < 0.45 and fr[-1] == 1.0


def test_certificate_identities(cell):
    """At a certified optimum: Q1 = Q2 (zero duality gap), s = h0 − G U + f/k is zero where f > 0 and ≥ 0 where
    f = 0, the contact law, eq. 3; and the certificate catches a perturbed answer."""
    p = fc.assemble(cell, "periodic", (1.2, 0.9, 0.05), stiffness=10.0)
    sol = fc.solve(p, method="ipm").raise_for_status()
    fs, hs = p.force_scale, p.gap_scale
    assert primal_value(p, sol.force) == pytest.approx(dual_value(p, sol.U), rel=1e-9)
    s = residual_gap(p, sol.force, sol.U)
    assert np.abs(s[sol.active]).max() < 1e-8 * hs and s.min() > -1e-8 * hs
    np.testing.assert_allclose(sol.force, p.contact_stiffness * np.maximum(p.G @ sol.U - p.h0, 0), atol=1e-8 * fs)
    np.testing.assert_allclose(sol.stress, p.stress, atol=1e-9)
    c = sol.certificate
    assert c.ok and c.stationarity <= 1e-8 and c.as_dict()["stationarity"] == c.stationarity
    bad = certify_elastic(p, sol.force * (1 + 1e-5), sol.U, sol.active)
    assert not bad.ok and bad.equilibrium > 1e-7
    bad = certify_elastic(p, sol.force, sol.U * (1 + 1e-4), sol.active)
    assert not bad.ok and bad.stationarity > 1e-8
    # the rigid certificate of the same point fails: the gaps of the contacts in force are the overlaps
    assert not fc.certify(p, sol.force, sol.U, sol.active).ok


def test_soft_end_is_the_linear_solution(cell):
    """Below the κ at which the first contact opens every contact is closed and the QP is linear:
    f = f_u + κ g exactly, so that (f(κ1) − f_u)/κ1 = (f(κ2) − f_u)/κ2 (f_u the uniform field of the load)."""
    p = fc.assemble(cell, "periodic")
    f_u = np.full(p.n_contacts, p.force_scale)  # isotropic load: b_k = F_k on every direction
    sols = [fc.solve(fc.assemble(cell, "periodic", stiffness=k)).raise_for_status() for k in (0.01, 0.1)]
    assert all(s.n_active == p.n_contacts for s in sols)
    g1, g2 = ((s.force - f_u) / k for s, k in zip(sols, (0.01, 0.1)))
    np.testing.assert_allclose(g1, g2, rtol=1e-6, atol=1e-8 * p.force_scale)


# --------------------------------------------------------------------------- ipm against the reference

def _case(kind):
    if kind == "periodic":
        return fc.periodic_cell(30, 30, alpha=0.01, seed=4), "periodic", None
    if kind == "walls-hexagon":
        return fc.hexagon(8, alpha=0.01, seed=4), "walls", None
    if kind == "pressure-hexagon":
        return fc.hexagon(8, alpha=0.01, seed=4), "pressure", None
    if kind == "pressure-rectangle":
        return fc.rectangle(12, 12, alpha=0.01, seed=4), "pressure", (1.0, 0.8, 0.0)
    if kind == "fcc-cell":
        return fc.fcc_cell(6, 6, 6, alpha=0.01, seed=4), "periodic", None
    if kind == "fcc-block":
        return fc.fcc_block(4, 4, 4, alpha=0.01, seed=4), "walls", None
    if kind == "packing":
        s = fc.periodic_cell(30, 30, alpha=0.01, seed=4)
        return fc.make_packing(s.x, s.diameters, box=s.box), "periodic", None
    raise ValueError(kind)


@needs_clarabel
@pytest.mark.parametrize("kind", ["periodic", "walls-hexagon", "pressure-hexagon", "pressure-rectangle",
                                  "fcc-cell", "fcc-block", "packing"])
@pytest.mark.parametrize("kappa", [0.5, 20.0])
def test_ipm_agrees_with_the_reference(kind, kappa):
    sample, bc, stress = _case(kind)
    p = fc.assemble(sample, bc, stress, stiffness=kappa)
    a = fc.solve(p, method="ipm").raise_for_status()
    b = fc.solve(p, method="clarabel").raise_for_status()
    assert a.method == "ipm" and b.method == "clarabel"
    np.testing.assert_allclose(a.force, b.force, atol=1e-8 * p.force_scale)
    differ = a.active != b.active  # only contacts at the edge of closing (f and s both ≈ 0) may be read differently
    assert np.all(np.maximum(a.force, b.force)[differ] < 1e-7 * p.force_scale)
    if p.n_strain:
        np.testing.assert_allclose(a.strain, b.strain, atol=1e-8 * max(np.abs(b.strain).max(), 1e-300))


def test_stiffness_sweep_agrees_with_separate_solves(cell):
    p = fc.assemble(cell, "periodic", (1.0, 0.9, 0.0))
    kappas = [0.3, 3.0, 30.0]
    for sw, k in zip(solve_stiffness_sweep(p, kappas), kappas):
        one = fc.solve(fc.assemble(cell, "periodic", (1.0, 0.9, 0.0), stiffness=k)).raise_for_status()
        assert sw.success and sw.problem.stiffness == k
        np.testing.assert_allclose(sw.force, one.force, atol=1e-8 * p.force_scale)


# --------------------------------------------------------------------------- errors

@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), -math.inf])
def test_bad_stiffness_is_a_one_line_error(cell, bad):
    with pytest.raises(InputError, match=r"^stiffness = .* must be positive .*give κ > 0") as e:
        fc.assemble(cell, "periodic", stiffness=bad)
    assert "\n" not in str(e.value)


def test_stiffness_errors_name_the_fix(cell):
    with pytest.raises(InputError, match=r"stiffness = 'soft' is not a number"):
        fc.assemble(cell, "periodic", stiffness="soft")
    with pytest.raises(InputError, match=r"needs a compressive mean stress P > 0"):
        fc.assemble(cell, "periodic", (1.0, -1.0, 0.0), stiffness=1.0)
    p = fc.assemble(cell, "periodic", stiffness=1.0)
    with pytest.raises(InputError, match=r"method 'highs-ds' solves rigid contacts only.*use method 'auto', 'ipm'"):
        fc.solve(p, method="highs-ds")
    with pytest.raises(InputError, match=r"method 'clarabel' solves elastic contacts only"):
        fc.solve(fc.assemble(cell, "periodic"), method="clarabel")
    with pytest.raises(InputError, match=r"settings of type IPMSettings are not for an elastic problem"):
        fc.solve(p, settings=fc.IPMSettings())
    with pytest.raises(InputError, match=r"does not take these options \['nonsense'\]"):
        fc.solve(p, nonsense=1)
    with pytest.raises(InputError, match=r"stiffness = inf in a stiffness sweep"):
        solve_stiffness_sweep(fc.assemble(cell, "periodic"), [1.0, math.inf])


# --------------------------------------------------------------------------- CLI, HDF5, campaign

def test_cli_json_keys_and_hdf5_round_trip(tmp_path):
    out = tmp_path / "el.h5"
    r = subprocess.run([sys.executable, "-m", "forcechain.cli", "solve", "--size", "30x30", "--stiffness", "5",
                        "--json", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["stiffness"] == 5.0 and d["success"] is True
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = fc.assemble(fc.periodic_cell(30, 30, alpha=0.01, seed=0), "periodic", stiffness=5.0)
    sol = fc.solve(p)
    assert d["n_active"] == sol.n_active
    assert d["coordination"] == pytest.approx(sol.coordination, rel=1e-12)
    a = sol.active
    assert d["mean_overlap"] == pytest.approx(np.mean(sol.force[a]) / p.contact_stiffness / (0.01 * 1.0), rel=1e-6)
    back = fc.io.load_solution(out)
    assert back.problem.stiffness == 5.0 and back.success and back.certificate.stationarity <= 1e-8
    np.testing.assert_allclose(back.force, sol.force, atol=1e-8 * p.force_scale)
    r = subprocess.run([sys.executable, "-m", "forcechain.cli", "solve", "--size", "30x30", "--stiffness", "-2"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "stiffness = -2.0 must be positive" in r.stderr and r.stderr.count("\n") == 1


def test_campaign_stiffness_key():
    from forcechain.campaign.spec import load_spec
    from forcechain.campaign.tasks import expand_tasks
    base = {"name": "el", "seed": 1, "samples": 2, "bc": ["periodic"], "periodic": ["30x30"], "stress": [[1, 1, 0]]}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rigid = expand_tasks(base)
        spec = load_spec({**base, "stiffness": [1.0, 10.0, math.inf]})
        tasks = expand_tasks(spec)
    assert spec.n_tasks == len(tasks) == 6
    assert [t.key for t in tasks if t.stiffness == math.inf] == [t.key for t in rigid]
    assert {t.point for t in tasks} == {"periodic-30x30/periodic/1,1,0/k1", "periodic-30x30/periodic/1,1,0/k10",
                                        "periodic-30x30/periodic/1,1,0"}
    by_sample = {}
    for t in tasks:  # the same samples at every κ
        by_sample.setdefault(t.sample, set()).add(t.spawn_key)
    assert all(len(v) == 1 for v in by_sample.values())
    assert load_spec(spec.to_dict()) == spec
    for bad, match in (([0], r"stiffness\[0\]: 0 is not a positive number"), (["a"], r"stiffness\[0\]"),
                       ([1, 1], r"stiffness")):
        with pytest.raises(InputError, match=match):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                load_spec({**base, "stiffness": bad})
