import warnings

import numpy as np
import pytest

import forcechain as fc


@pytest.fixture(autouse=True)
def _no_small_cell_warning():
    # small periodic cells are used on purpose in unit tests; statistics tests use large ones
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.SmallCellWarning)
        warnings.simplefilter("ignore", fc.CornerStrutWarning)
        yield


def solve_ok(sample, bc, stress=(1.0, 1.0, 0.0), method="highs-ds", **kw):
    sol = fc.solve(fc.assemble(sample, bc, stress), method=method, **kw)
    assert sol.success, sol.message
    return sol


def make_cases(periodic_side: int):
    """The five (bc, sample builder) cases of the solver tests, with their ids."""
    cases = [
        ("periodic", lambda seed: fc.periodic_cell(periodic_side, periodic_side, seed=seed)),
        ("walls", lambda seed: fc.rectangle(16, 18, seed=seed)),
        ("walls", lambda seed: fc.hexagon(9, seed=seed)),
        ("pressure", lambda seed: fc.rectangle(16, 18, seed=seed)),
        ("pressure", lambda seed: fc.hexagon(9, seed=seed)),
    ]
    ids = [f"periodic-{periodic_side}x{periodic_side}", "walls-rect", "walls-hex", "pressure-rect", "pressure-hex"]
    return cases, ids


CASES, CASE_IDS = make_cases(40)


@pytest.fixture(scope="session")
def highs_solutions():
    """HiGHS dual simplex on the solver test grid (solver_cases: five BC/shape cases × four loads, seed 7)."""
    from solver_cases import CASE_IDS as ids, CASES as cases, STRESSES as stresses
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fc.CornerStrutWarning)
        warnings.simplefilter("ignore", fc.SmallCellWarning)
        for (bc, make), cid in zip(cases, ids):
            for k, st in enumerate(stresses):
                p = fc.assemble(make(7), bc, st)
                out[cid, k] = fc.solve(p, method="highs-ds").raise_for_status()
    return out
