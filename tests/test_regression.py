"""The solver regression record (``tests/solver_regression.py``): every method, on the solver test grid and a
few larger cases, gives the recorded status, iteration count, active set, exact-finish route and mending rounds,
and the recorded work h0·f to 1e-9. The record changes only with an intended change of behaviour."""
from __future__ import annotations

import json

import pytest

import solver_regression as R

RECORD = json.loads(R.RECORD.read_text(encoding="utf-8"))
EXACT_FIELDS = ("status", "success", "iterations", "n_active", "active_hash", "route", "mending_rounds",
                "alternative_set", "self_stress_free")


def _check(key):
    got = R.run(key, R.configure)
    want = RECORD[key]
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert {f: g[f] for f in EXACT_FIELDS} == {f: w[f] for f in EXACT_FIELDS}, key
        assert g["work"] == pytest.approx(w["work"], rel=1e-9), key


def test_the_record_covers_every_case():
    assert sorted(RECORD) == sorted(R.keys() + R.large_keys())


@pytest.mark.parametrize("key", R.keys())
def test_grid_case_is_unchanged(key):
    _check(key)


# the 10⁵-disc cell (40 s alone) runs with -m validation, which keeps the default suite under its 10 minutes
@pytest.mark.slow
@pytest.mark.parametrize("key", [pytest.param(k, marks=pytest.mark.validation) if "periodic-316" in k else k
                                 for k in R.large_keys()])
def test_large_case_is_unchanged(key):
    _check(key)
