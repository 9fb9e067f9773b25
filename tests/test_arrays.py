"""One view of a solution (forcechain.io.solution_arrays) and the file round trip of load_solution."""
from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

import forcechain as fc
from forcechain.io import SolutionArrays, load_solution, read_h5, solution_arrays, write_solution

from conftest import solve_ok

FIELDS = [f.name for f in dataclasses.fields(SolutionArrays)]


@pytest.fixture(scope="module", params=["periodic", "pressure-hexagon"])
def solved(request, tmp_path_factory):
    if request.param == "periodic":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fc.SmallCellWarning)
            sol = solve_ok(fc.periodic_cell(8, 10, alpha=0.02, seed=3), "periodic", (1.0, 2.0, 0.0))
    else:
        sol = solve_ok(fc.hexagon(5, alpha=0.02, seed=4, spacing=2.0), "pressure", (1.0, 1.5, 0.1))
    return sol, write_solution(sol, tmp_path_factory.mktemp("arrays") / "s.h5")


def _assert_same(a: SolutionArrays, b: SolutionArrays):
    for name in FIELDS:
        u, v = getattr(a, name), getattr(b, name)
        if isinstance(u, np.ndarray) or isinstance(v, np.ndarray):
            assert u is not None and v is not None, name
            np.testing.assert_array_equal(np.asarray(u), np.asarray(v), err_msg=name)
        else:
            assert u == v, name


def test_solution_file_dict_and_path_give_equal_arrays(solved):
    sol, path = solved
    from_sol = solution_arrays(sol)
    assert from_sol.has_contacts and from_sol.n_discs == sol.problem.sample.n_discs
    _assert_same(from_sol, solution_arrays(read_h5(path)))
    _assert_same(from_sol, solution_arrays(path))
    _assert_same(from_sol, solution_arrays(str(path)))
    assert from_sol.active.dtype == bool and from_sol.bc == sol.problem.bc.name


def test_a_sample_gives_its_geometry_only():
    s = fc.periodic_cell(6, 4, alpha=0.01, seed=1)
    a = solution_arrays(s)
    assert not a.has_contacts and a.force is None and a.bc is None
    np.testing.assert_array_equal(a.box, s.box)
    assert a.alpha == 0.01 and a.kind == "periodic" and a.dims == (6, 4)


def test_other_inputs_are_named_in_the_error():
    with pytest.raises(fc.InputError, match="cannot read an object of type list"):
        solution_arrays([1, 2])
    with pytest.raises(fc.InputError, match="cannot plot an object of type int"):
        solution_arrays(3, action="plot")


def test_load_solution_rebuilds_the_sample_with_its_draw(solved):
    sol, path = solved
    back = load_solution(path)
    s0, s1 = sol.problem.sample, back.problem.sample
    assert (s1.alpha, s1.seed, s1.spawn_key) == (s0.alpha, s0.seed, s0.spawn_key)
    np.testing.assert_array_equal(s1.delta, s0.delta)
    assert back.certificate.ok
    with pytest.raises(dataclasses.FrozenInstanceError):
        s1.alpha = 0.5  # still frozen
