"""The command line end to end: JSON keys, the HDF5 layout, one-line errors."""
import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

import forcechain as fc
from forcechain.cli import main

JSON_KEYS = {"n_discs", "n_contacts", "n_active", "active_fraction", "strain", "stress", "lambda",
             "direction_force", "work", "certificate", "method", "solve_seconds"}


def run(args):
    return subprocess.run([sys.executable, "-m", "forcechain.cli", *args], capture_output=True, text=True, timeout=300)


def test_solve_json_and_h5(tmp_path):
    delta = np.random.default_rng(3).uniform(0, 0.02, 40 * 40)
    np.savetxt(tmp_path / "delta.txt", delta)
    out = tmp_path / "sol.h5"
    r = run(["solve", "--bc", "periodic", "--size", "40x40", "--delta", str(tmp_path / "delta.txt"),
             "--stress", "1.2,0.9,0.1", "--json", "--out", str(out), "--method", "highs-ds"])
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert JSON_KEYS <= set(d)
    assert d["certificate"]["ok"] is True and d["n_discs"] == 1600 and d["n_contacts"] == 4800
    np.testing.assert_allclose(d["stress"], [1.2, 0.9, 0.1], atol=1e-10)
    # the same answer from the Python API
    sol = fc.solve(fc.assemble(fc.periodic_cell(40, 40, delta=delta), "periodic", (1.2, 0.9, 0.1)), method="highs-ds")
    assert d["n_active"] == sol.n_active
    np.testing.assert_allclose(d["strain"], sol.strain, rtol=1e-9)
    with h5py.File(out) as h:
        for name in ("contacts/i", "contacts/j", "contacts/direction", "contacts/normal", "contacts/force",
                     "contacts/gap", "contacts/h0", "discs/x", "discs/diameter", "discs/delta", "discs/u"):
            assert name in h, name
        assert h["discs/u"].shape == h["discs/x"].shape == (1600, 2) and h["contacts/normal"].shape == (4800, 2)
        assert h.attrs["dimension"] == 2
        assert set(np.unique(h["contacts/direction"][()])) == {1, 2, 3}
        np.testing.assert_allclose(h["discs/delta"][()], delta)
        np.testing.assert_allclose(h["contacts/force"][()], sol.force, rtol=1e-8, atol=1e-12)
        for k in ("bc", "sample_kind", "dims", "alpha", "seed", "stress", "method", "forcechain_version",
                  "highspy_version", "solver_version", "certificate"):
            assert k in h.attrs, k


def test_solve_text_output_hexagon_pressure(capsys):
    assert main(["solve", "--bc", "pressure", "--hexagon", "6", "--seed", "2", "--alpha", "0.02"]) == 0
    out = capsys.readouterr().out
    assert "hexagon p=6" in out and "certificate: ok" in out


@pytest.mark.parametrize("args,match", [
    (["solve", "--stress", "1,5,0"], r"σ22 = 5 > 3·σ11 = 3"),
    (["solve", "--stress", "1,1"], "has 2 numbers, not three"),
    (["solve", "--size", "41x41"], "NY = 41 is odd"),
    (["solve", "--size", "forty"], "not of the form NXxNY"),
    (["solve", "--hexagon", "1", "--bc", "walls"], "p = 1 must be"),
    (["solve", "--hexagon", "5", "--bc", "periodic"], "needs a periodic cell"),
    (["solve", "--delta", "/no/such/file.npy"], "does not exist"),
    (["solve", "--alpha", "2"], r"outside \[0, 1\)"),
])
def test_errors_are_one_line(args, match, capsys):
    code = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("forcechain: error:")
    import re
    assert re.search(match, err[0]), err[0]


def test_wrong_delta_length_from_file(tmp_path, capsys):
    np.save(tmp_path / "d.npy", np.full(10, 0.01))
    assert main(["solve", "--size", "40x40", "--delta", str(tmp_path / "d.npy")]) == 2
    assert "has 10 values but the sample has 1600 discs" in capsys.readouterr().err


def test_traceback_flag_shows_the_trace():
    r = run(["--traceback", "solve", "--stress", "1,5,0"])
    assert r.returncode != 0 and "Traceback" in r.stderr and "UnsustainableLoadError" in r.stderr
    r = run(["solve", "--stress", "1,5,0"])
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_uncertified_exit_code(capsys):
    assert main(["solve", "--hexagon", "5", "--bc", "walls", "--tol", "1e-300", "--json"]) == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out)["certificate"]["ok"] is False
    assert "not certified" in captured.err


def test_version_and_help(capsys):
    r = run(["--version"])  # the console entry point itself, once
    assert r.returncode == 0 and r.stdout.startswith("forcechain ")
    for cmd in (["--help"], ["solve", "--help"], ["campaign", "run", "--help"], ["campaign", "status", "--help"],
                ["reproduce", "--help"], ["study", "--help"], ["response", "--help"], ["path", "--help"],
                ["export", "--help"], ["plot", "--help"]):
        with pytest.raises(SystemExit) as stop:
            main(cmd)
        assert stop.value.code == 0 and "usage:" in capsys.readouterr().out, cmd


def test_spawn_key_reproduces_a_seed_sequence_sample(tmp_path):
    ss = np.random.SeedSequence(9, spawn_key=(4, 5))
    ref = fc.hexagon(5, alpha=0.02, seed=ss)
    out = tmp_path / "s.h5"
    assert main(["solve", "--bc", "pressure", "--hexagon", "5", "--alpha", "0.02", "--seed", "9",
                 "--spawn-key", "4,5", "--out", str(out)]) == 0
    with h5py.File(out) as h:
        np.testing.assert_array_equal(h["discs/delta"][()], ref.delta)
        assert h.attrs["seed"] == 9 and list(h.attrs["seed_spawn_key"]) == [4, 5]
    assert fc.io.load_solution(out).problem.sample.spawn_key == (4, 5)
