"""The solver regression record: what each method does on the solver test grid, kept in
``tests/data/solver_regression.json`` and checked by ``tests/test_regression.py``.

For every case it records what a refactoring of the solver layer must not change: the status,
the iteration count, the active set (a hash of its mask), the number of active contacts, the
route the exact finish took (bordered LDLᵀ, its Schur-complement update, the contact-space
Gram route, SuperLU, or the method's own iterate), the mending rounds it needed, whether an
alternative set of the interior point was used, and the work h0·f.

Regenerate (only when a change of behaviour is intended, and say so in the commit)::

    python tests/solver_regression.py --write
"""
from __future__ import annotations

import hashlib
import json
import re
import sys
import warnings
from pathlib import Path

import numpy as np

import forcechain as fc

sys.path.insert(0, str(Path(__file__).parent))
from conftest import make_cases  # noqa: E402

RECORD = Path(__file__).parent / "data" / "solver_regression.json"

CASES, CASE_IDS = make_cases(30)
STRESSES = [(1.0, 1.0, 0.0), (1.0, 1.0, 0.3), (1.5, 0.5, 0.0), (0.6, 1.4, -0.2)]
SEED = 7

#: Solver settings varied from the defaults, by variant: the attribute names of the tuning knobs.
VARIANTS = {
    "default": {},
    "reduced": {"REDUCE_MIN_UNKNOWNS": 0},
    "reduced-readmit": {"REDUCE_MIN_UNKNOWNS": 0, "REDUCE_READMIT": 0.0},
    "single": {"REDUCE_MIN_UNKNOWNS": 0, "SINGLE_MIN_UNKNOWNS": 0},
    "early": {"EARLY_MU": 1e-6, "EARLY_UNDECIDED": 1.0, "EARLY_UNDECIDED_MAX": 10**9},
    "no-early": {"EARLY_MU": 1e-6, "EARLY_UNDECIDED": 1.0, "EARLY_UNDECIDED_MAX": 10**9, "EARLY_MAX_UNKNOWNS": 0},
}


def route(message: str) -> str:
    """The exact finish's route, read off a Solution's message."""
    if "not used" in message:
        return "iterate"
    if "LDLᵀ of a nearby set's bordered matrix" in message:
        return "ldl-update"
    if "LDLᵀ of the bordered matrix" in message:
        return "ldl"
    if "Cholesky of G_C G_Cᵀ" in message:
        return "gram"
    if "(SuperLU)" in message:
        return "superlu"
    return "none"


def record_of(sol) -> dict:
    msg = sol.message
    rounds = re.search(r"mended in (\d+) round", msg)
    return {
        "status": sol.status,
        "success": bool(sol.success),
        "iterations": int(sol.iterations),
        "n_active": int(sol.n_active),
        "active_hash": hashlib.sha256(np.packbits(sol.active).tobytes()).hexdigest()[:16],
        "route": route(msg),
        "mending_rounds": int(rounds.group(1)) if rounds else 0,
        "alternative_set": bool("failed, " in msg),
        "work": float(sol.work),
        "self_stress_free": sol.certificate.isostaticity.self_stress_free,
    }


#: Larger cases (``slow`` in the test): each exercises a path the small grid does not (the set widened by its
#: undecided contacts, the replay of earlier sets, mending rounds, reduced and single-precision normal matrices).
LARGE = {
    "periodic-112-r3": ("periodic", lambda: fc.periodic_cell(112, 112, alpha=0.01, seed=1), (1.5, 0.5, 0.0)),
    "periodic-112-r10": ("periodic", lambda: fc.periodic_cell(112, 112, alpha=0.01, seed=2),
                         (20.0 / 11.0, 2.0 / 11.0, 0.0)),
    "walls-hex40": ("walls", lambda: fc.hexagon(40, seed=1), (1.0, 1.0, 0.0)),
    "pressure-hex40": ("pressure", lambda: fc.hexagon(40, seed=13), (1.0, 1.0, 0.0)),
    "pressure-rect56": ("pressure", lambda: fc.rectangle(56, 64, seed=3), (0.8, 1.2, 0.0)),
    "periodic-316": ("periodic", lambda: fc.periodic_cell(316, 316, alpha=0.01, seed=1), (1.0, 1.0, 0.0)),
}


def problem(cid: str, k: int):
    if cid in LARGE:
        bc, make, stress = LARGE[cid]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return fc.assemble(make(), bc, stress)
    bc, make = CASES[CASE_IDS.index(cid)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fc.assemble(make(SEED), bc, STRESSES[k])


def keys() -> list[str]:
    """Every case of the record: ``method/variant/case/load``."""
    out = []
    for cid in CASE_IDS:
        for k in range(len(STRESSES)):
            out.append(f"ipm/default/{cid}/{k}")
            out.append(f"highs-ds/default/{cid}/{k}")
    for cid in ("periodic-30x30", "pressure-hex"):
        for k in range(len(STRESSES)):
            out.append(f"ipm-superlu/default/{cid}/{k}")
    for variant in ("reduced", "reduced-readmit", "single"):
        for cid in ("periodic-30x30", "walls-hex", "pressure-rect"):
            out.append(f"ipm/{variant}/{cid}/2")
    for variant in ("early", "no-early"):
        for cid in CASE_IDS:
            out.append(f"ipm/{variant}/{cid}/2")
    for cid in ("periodic-30x30", "walls-hex", "pressure-hex"):
        out.append(f"viscous/default/{cid}/0")
    for cid in ("periodic-30x30", "walls-hex"):
        out.append(f"sweep/default/{cid}/biaxial")
    for cid in CASE_IDS:
        for k in (0, 2):
            out.append(f"finish-drop-strongest/default/{cid}/{k}")
            out.append(f"finish-drop-weakest/default/{cid}/{k}")
    for cid in ("periodic-30x30", "walls-hex", "pressure-hex"):
        out.append(f"finish-superlu-drop-strongest/default/{cid}/0")
    return out


def large_keys() -> list[str]:
    """The larger cases (seconds to a minute each)."""
    return [f"ipm/default/{cid}/0" for cid in LARGE]


def run(key: str, configure) -> list[dict]:
    """Solve one case of the record with the settings of its variant; its records (one per load)."""
    method, variant, cid, load = key.split("/")
    overrides = VARIANTS[variant]
    if method == "sweep":
        bc, make = CASES[CASE_IDS.index(cid)]
        with configure(overrides) as options:
            sols = fc.solve_load_sweep(make(SEED), bc, fc.biaxial_stresses(), progress=False, **options)
        return [record_of(s) for s in sols]
    p = problem(cid, int(load))
    with configure(overrides) as options:
        if method == "ipm":
            sol = fc.solve(p, method="ipm", progress=False, **options)
        elif method == "ipm-superlu":
            sol = fc.solve(p, method="ipm", backend="superlu", progress=False, **options)
        elif method.startswith("finish-drop-"):
            sol = _finish_of_a_wrong_set(p, method.removeprefix("finish-drop-"))
        elif method.startswith("finish-superlu-drop-"):
            sol = _finish_of_a_wrong_set(p, method.removeprefix("finish-superlu-drop-"), "superlu")
        elif method == "viscous":
            sol = fc.solve(p, method="viscous", progress=False)
        else:
            sol = fc.solve(p, method=method)
    return [record_of(sol)]


def _finish_of_a_wrong_set(p, which: str, backend: str = "auto"):
    """The shared finish handed HiGHS's active set less its strongest or weakest contact: the
    exact solve from HiGHS's U leaves a residual, and the mending rounds bring the set back."""
    from forcechain.solvers.exact import ExactSolver
    from forcechain.solvers.finish import finish
    ref = fc.solve(p, method="highs-ds").raise_for_status()
    idx = np.nonzero(ref.active)[0]
    drop = idx[np.argmax(ref.force[idx])] if which == "strongest" else idx[np.argmin(ref.force[idx])]
    wrong = ref.active.copy()
    wrong[drop] = False
    f0 = np.where(wrong, ref.force, 0.0)
    with ExactSolver(p, backend=backend) as exact:
        return finish(p, force=f0, U=ref.U, method="test", version="test", what="test", t0=0.0, iterations=0,
                      active=wrong, exact=exact)


def configure(overrides):
    """The settings of a variant, as keywords of the solver (the fields of IPMSettings, lower case)."""
    import contextlib
    return contextlib.nullcontext({name.lower(): value for name, value in overrides.items()})


if __name__ == "__main__":
    if "--write" not in sys.argv:
        sys.exit("usage: python tests/solver_regression.py --write")
    out = {}
    for key in keys() + large_keys():
        out[key] = run(key, configure)
        print(key, [(r["iterations"], r["route"], r["n_active"]) for r in out[key]], flush=True)
    RECORD.parent.mkdir(exist_ok=True)
    RECORD.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n", encoding="utf-8")
