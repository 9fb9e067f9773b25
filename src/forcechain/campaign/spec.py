"""Campaign specifications: a TOML file (or a dict) → a frozen :class:`CampaignSpec`.

A campaign file declares an ensemble; the campaign is *every valid
combination* of its lists::

    name = "fig2-pressure"          # required, free text (recorded in every file)
    seed = 1                        # required, 0 ≤ seed < 2**63: the campaign entropy
    samples = 32                    # required, samples per point
    alpha = 0.01                    # δ uniform in [0, alpha]; default 0.01
    bc = ["walls", "pressure"]      # required: any of periodic, walls, pressure
    periodic = ["40x40"]            # periodic cells "NXxNY" (NY even), only with bc periodic
    rectangle = ["30x30"]           # rectangular blocks "NXxNY", with walls and pressure
    hexagon = [10, 20, 40]          # hexagons with p discs per edge, with walls and pressure
    fcc = ["8x8x8"]                 # FCC spheres, NXxNYxNZ cubic cells: a cell with periodic, a block otherwise
    packing = ["run.dump"]          # packing files (LAMMPS, GSD, text; relative to this file), periodic or walls
    stress = [[1, 1, 0], [1, 0.5, 0]]   # required: imposed (σ11, σ22, σ12), compression positive; six numbers
                                        # (σ11, σ22, σ33, σ23, σ13, σ12) for 3-D samples
    stiffness = [1, 10, 100]        # elastic contacts at these levels κ = k α / P (inf: rigid); default: rigid
    method = "auto"                 # solver (forcechain.available_methods()); default auto
    tol = 1e-8                      # certificate tolerance; default 1e-8
    save_solutions = true           # keep the full HDF5 solution of each sample; default true
    description = "free text"       # optional
    [options]                       # optional: fields of the method's settings, passed to forcechain.solve
    # e.g. xi = "1/h" for method = "viscous", max_iter = 120 for "ipm"
    [options.exact]                 # a nested settings object (ExactSettings, RepairSettings, PardisoSettings)
    # e.g. update_min_contacts = 0
    [packing_options]               # optional: read_packing's cutoff, shrink, wall_types, wall_distance

Periodic cells pair with ``bc = "periodic"`` only; rectangles and hexagons with
``walls`` and ``pressure`` only; FCC sizes with all three (a periodic cell, else a block); packing files with
``periodic`` and ``walls``, one task per file (a packing has no δ to draw: ``samples`` does not apply to it).
Each geometry pairs with the stresses of its dimension. A list that no boundary condition can use, or
a boundary condition that no sample can take, is refused (it is nearly always
a typo), as are unknown keys, repeated entries and loads outside the cone of
eq. 11. Every error is one line that names the file, the key path and the
reason, e.g. ``campaign.toml: stress[2]: [1, 5, 0] cannot be carried: σ22 = 5 > 3·σ11 = 3 …``.

:meth:`CampaignSpec.to_toml` writes the canonical form (defaults filled in,
sizes as ``"NXxNY"``, stresses as floats); reading it back gives an equal spec.
"""
from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from ..certificate import CERTIFICATE_TOL
from ..errors import InputError, MarginalLoadWarning, SmallCellWarning, UnsustainableLoadError
from ..mechanics import check_sustainable, check_sustainable_fcc

#: Boundary conditions and the sample kinds each one takes.
BC_KINDS = {"periodic": ("periodic", "fcc-cell", "packing"), "walls": ("rectangle", "hexagon", "fcc-block", "packing"),
            "pressure": ("rectangle", "hexagon", "fcc-block")}
#: Keys of a campaign file, in canonical order.
KEYS = ("name", "description", "seed", "samples", "alpha", "bc", "periodic", "rectangle", "hexagon", "fcc",
        "packing", "stress", "stiffness", "method", "tol", "save_solutions", "options", "packing_options")
#: The keyword arguments of :func:`forcechain.packing_io.read_packing` a campaign may set.
PACKING_OPTIONS = ("cutoff", "shrink", "wall_types", "wall_distance", "format", "box", "periodic")
REQUIRED = ("name", "seed", "samples", "bc", "stress")
#: Fields that define what a task key computes: a store extended with --extend must agree on them.
RESULT_FIELDS = ("seed", "alpha", "method", "tol", "options", "packing_options")
SEED_MAX = 2 ** 63
DEFAULT_ALPHA = 0.01
#: Below this many discs per side a periodic cell is flagged (problem.SMALL_PERIODIC_SIDE).
_SMALL_SIDE = 30


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign (frozen). Build it with :func:`load_spec`.

    Attributes
    ----------
    name, description : str.
    seed : int — campaign entropy of every task's ``SeedSequence`` (see :mod:`.tasks`).
    samples : int — samples per point.
    alpha : float — δ uniform in [0, alpha].
    bc : tuple of str — boundary conditions.
    periodic, rectangle : tuple of (NX, NY).
    hexagon : tuple of int — discs per edge p.
    fcc : tuple of (NX, NY, NZ) — FCC cubic cells; packing : tuple of str — packing files (absolute paths).
    stress : tuple of stresses in Voigt order: (σ11, σ22, σ12) for 2-D samples, six numbers for 3-D ones.
    method : str; tol : float — passed to :func:`forcechain.solve`.
    options : tuple of (key, value) — extra solver keywords, sorted by key.
    save_solutions : bool — keep each sample's full HDF5 solution (else only its summary row).
    source : where the spec came from, used in error messages (not part of equality).
    """

    name: str
    seed: int
    samples: int
    bc: tuple
    stress: tuple
    alpha: float = DEFAULT_ALPHA
    periodic: tuple = ()
    rectangle: tuple = ()
    hexagon: tuple = ()
    fcc: tuple = ()
    packing: tuple = ()
    packing_options: tuple = ()
    method: str = "auto"
    tol: float = CERTIFICATE_TOL
    options: tuple = ()
    save_solutions: bool = True
    description: str = ""
    source: str = field(default="campaign spec", compare=False)
    #: the contact stiffness levels κ (docs/theory.md, "Elastic contacts"); () rigid only; inf among them: rigid too
    stiffness: tuple = ()

    # ------------------------------------------------------------------ forms
    def to_dict(self) -> dict:
        """Plain dict in the file's vocabulary (sizes as "NXxNY"); ``load_spec(d)`` gives the spec back."""
        return {
            "name": self.name, "description": self.description, "seed": self.seed, "samples": self.samples,
            "alpha": self.alpha, "bc": list(self.bc),
            "periodic": [f"{a}x{b}" for a, b in self.periodic],
            "rectangle": [f"{a}x{b}" for a, b in self.rectangle],
            "hexagon": list(self.hexagon), "fcc": ["x".join(str(v) for v in d) for d in self.fcc],
            "packing": list(self.packing), "packing_options": dict(self.packing_options),
            "stress": [list(s) for s in self.stress],
            "method": self.method, "tol": self.tol, "save_solutions": self.save_solutions,
            "options": options_dict(self.options),
            **({"stiffness": list(self.stiffness)} if self.stiffness else {}),
        }

    def to_toml(self) -> str:
        """Canonical TOML text (the store's ``campaign.toml``)."""
        d = self.to_dict()
        opts = d.pop("options")
        popts = d.pop("packing_options")
        lines = ["# forcechain campaign, canonical form (written by forcechain; edit the original file instead)"]
        lines += [f"{k} = {_toml_value(d[k])}" for k in KEYS if k in d]
        flat = {k: v for k, v in opts.items() if not isinstance(v, dict)}
        if flat:
            lines += ["", "[options]"] + [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in flat.items()]
        for k, sub in opts.items():
            if isinstance(sub, dict):
                lines += ["", f"[options.{k}]"] + [f"{json.dumps(k2)} = {_toml_value(v)}" for k2, v in sub.items()]
        if popts:
            lines += ["", "[packing_options]"] + [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in popts.items()]
        return "\n".join(lines) + "\n"

    def same_results_as(self, other: "CampaignSpec") -> list[str]:
        """Names of the :data:`RESULT_FIELDS` on which two specs differ (empty: a task key means the same sample)."""
        return [k for k in RESULT_FIELDS if getattr(self, k) != getattr(other, k)]

    def same_campaign_as(self, other: "CampaignSpec") -> bool:
        """Equal in everything but the description (and the source)."""
        a, b = self.to_dict(), other.to_dict()
        a.pop("description"); b.pop("description")
        return a == b

    @property
    def points(self) -> list[tuple[str, tuple, str, tuple]]:
        """Every valid (kind, dims, bc, stress), in file order: geometries, then bc, then stress."""
        geoms = ([("periodic", d, 2) for d in self.periodic] + [("rectangle", d, 2) for d in self.rectangle]
                 + [("hexagon", (p,), 2) for p in self.hexagon]
                 + [(k, d, 3) for d in self.fcc for k in ("fcc-cell", "fcc-block")]
                 + [("packing", (path,), _packing_dimension(path, dict(self.packing_options).get("format")))
                    for path in self.packing])
        return [(kind, dims, bc, s) for kind, dims, dim in geoms for bc in self.bc if kind in BC_KINDS[bc]
                and (kind != "packing" or _packing_periodic(dims[0], self.packing_options) == (bc == "periodic"))
                for s in self.stress if len(s) == 3 * (dim - 1)]

    @property
    def n_tasks(self) -> int:
        per = max(len(self.stiffness), 1)
        return per * sum(1 if kind == "packing" else self.samples for kind, *_ in self.points)


# ---------------------------------------------------------------------- loading

def load_spec(spec, *, source: str | None = None) -> CampaignSpec:
    """A :class:`CampaignSpec` from a TOML path, a dict (same keys) or a spec (returned as is).

    Raises :class:`~forcechain.errors.InputError` (one line: source, key path, reason).
    Warns :class:`~forcechain.errors.SmallCellWarning` for periodic cells below 30 per side and
    :class:`~forcechain.errors.MarginalLoadWarning` for loads on the edge of the cone.
    """
    if isinstance(spec, CampaignSpec):
        return spec
    if isinstance(spec, dict):
        return _from_dict(spec, source or "campaign spec")
    if isinstance(spec, (str, os.PathLike)):
        path = Path(spec)
        src = source or os.fspath(spec)
        if not path.is_file():
            raise InputError(f"{src}: no such campaign file: give the path of a TOML file (see docs/campaigns.md)")
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except UnicodeDecodeError:
            raise InputError(f"{src}: not a UTF-8 text file: a campaign file is TOML") from None
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{src}: not valid TOML: {exc}") from None
        return _from_dict(data, src)
    raise InputError(f"campaign spec {spec!r} is neither a file path, a dict nor a CampaignSpec")


def _from_dict(d: dict, src: str) -> CampaignSpec:
    def err(key, msg):
        return InputError(f"{src}: {key}: {msg}")

    unknown = [k for k in d if k not in KEYS]
    if unknown:
        k = unknown[0]
        hint = _close(k, KEYS)
        raise err(k, f"unknown key{hint}; the keys are {', '.join(KEYS)}")
    for k in REQUIRED:
        if k not in d:
            raise InputError(f"{src}: {k}: missing: a campaign needs {', '.join(REQUIRED)}")

    name = _string(d["name"], "name", err, nonempty=True)
    description = _string(d.get("description", ""), "description", err)
    seed = _integer(d["seed"], "seed", err, 0, SEED_MAX - 1)
    samples = _integer(d["samples"], "samples", err, 1, None)
    alpha = _number(d.get("alpha", DEFAULT_ALPHA), "alpha", err)
    if not 0.0 < alpha < 1.0:
        raise err("alpha", f"{_show(d['alpha'])} is outside (0, 1): δ is drawn uniformly in [0, alpha]; "
                           "alpha = 0 closes every gap; give e.g. 0.01")

    bc = tuple(_string(v, f"bc[{i}]", err) for i, v in enumerate(_list(d["bc"], "bc", err, example='["walls", "pressure"]')))
    for i, b in enumerate(bc):
        if b not in BC_KINDS:
            raise err(f"bc[{i}]", f"{_show(b)} is not a boundary condition: use periodic, walls or pressure")
    _no_repeats(bc, "bc", err)
    if not bc:
        raise err("bc", "is empty: give at least one of periodic, walls, pressure")

    periodic = _sizes(d.get("periodic", []), "periodic", err)
    rectangle = _sizes(d.get("rectangle", []), "rectangle", err)
    hexagon = []
    for i, v in enumerate(_list(d.get("hexagon", []), "hexagon", err, example="[10, 20]")):
        hexagon.append(_integer(v, f"hexagon[{i}]", err, 2, None, what="discs per edge p"))
    hexagon = tuple(hexagon)
    _no_repeats(hexagon, "hexagon", err)

    fcc = []
    for i, v in enumerate(_list(d.get("fcc", []), "fcc", err, example='["8x8x8"]')):
        m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*[xX×]\s*(\d+)\s*", v) if isinstance(v, str) else None
        if not m:
            raise err(f"fcc[{i}]", f'{_show(v)} is not of the form "NXxNYxNZ" (cubic cells), e.g. "8x8x8"')
        fcc.append(tuple(int(g) for g in m.groups()))
    fcc = tuple(fcc)
    _no_repeats(fcc, "fcc", err)
    base = Path(src).parent if src and Path(src).suffix == ".toml" else Path.cwd()
    packing = []
    for i, v in enumerate(_list(d.get("packing", []), "packing", err, example='["run.dump"]')):
        if not isinstance(v, str) or not v.strip():
            raise err(f"packing[{i}]", f"{_show(v)} is not a file path")
        path = Path(v) if Path(v).is_absolute() else base / v
        if not path.is_file():
            raise err(f"packing[{i}]", f"{_show(v)}: no such file (relative paths are from the campaign file's folder)")
        packing.append(os.fspath(path.resolve()))
    packing = tuple(packing)
    _no_repeats(packing, "packing", err)
    popts = d.get("packing_options", {})
    if not isinstance(popts, dict):
        raise err("packing_options", f"{_show(popts)} is not a table: give [packing_options] with key = value lines")
    for k, v in popts.items():
        if k not in PACKING_OPTIONS:
            raise err(f"packing_options.{k}", f"unknown{_close(k, PACKING_OPTIONS)}: use {', '.join(PACKING_OPTIONS)}")
        if k not in ("wall_types", "box"):
            _scalar_option(v, f"packing_options.{k}", err)
    popts = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in popts.items()))

    for i, (nx, ny) in enumerate(periodic):
        if ny % 2:
            raise err(f"periodic[{i}]", f'"{nx}x{ny}": a periodic cell needs an even NY so that the row offsets '
                                        f'match across the boundary; use "{nx}x{ny + 1}"')
    if "walls" in bc:
        for i, (nx, ny) in enumerate(rectangle):
            if min(nx, ny) < 3:
                raise err(f"rectangle[{i}]", f'"{nx}x{ny}" has no inner disc, which walls need: use at least 3x3')

    # every list must be usable and every bc must have samples
    has_block = bool(rectangle or hexagon or fcc)
    if periodic and "periodic" not in bc:
        raise err("periodic", 'periodic cells are only solved with bc "periodic": add it to bc or drop periodic')
    for key, vals in (("rectangle", rectangle), ("hexagon", hexagon)):
        if vals and not ({"walls", "pressure"} & set(bc)):
            raise err(key, f'{key}s are solved with bc "walls" or "pressure": add one to bc or drop {key}')
    if packing and not ({"periodic", "walls"} & set(bc)):
        raise err("packing", 'packing files are solved with bc "periodic" or "walls": add one to bc or drop packing')
    if "periodic" in bc and not (periodic or fcc or packing):
        raise err("bc", '"periodic" needs periodic cells: add e.g. periodic = ["40x40"]')
    for b in ("walls", "pressure"):
        if b in bc and not (has_block or (b == "walls" and packing)):
            raise err("bc", f'"{b}" needs rectangles or hexagons: add e.g. hexagon = [10] or rectangle = ["30x30"]')

    stress = []
    for i, v in enumerate(_list(d["stress"], "stress", err, example="[[1, 1, 0]]")):
        key = f"stress[{i}]"
        if not isinstance(v, (list, tuple)) or len(v) not in (3, 6):
            raise err(key, f"{_show(v)} is not three numbers: give [σ11, σ22, σ12], e.g. [1, 1, 0] (six numbers "
                           "[σ11, σ22, σ33, σ23, σ13, σ12] for 3-D samples)")
        s = tuple(_number(x, f"{key}[{j}]", err) for j, x in enumerate(v))
        s = tuple(0.0 if x == 0 else x for x in s)  # no −0.0 in keys
        lattice = (periodic or rectangle or hexagon) if len(s) == 3 else fcc
        if not lattice:  # a packing's own LP says whether it carries the load
            stress.append(s)
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", MarginalLoadWarning)
                check_sustainable(s) if len(s) == 3 else check_sustainable_fcc(s)
        except UnsustainableLoadError as exc:
            raise err(key, f"{_show(v)} {_strip_stress(str(exc))}") from None
        except MarginalLoadWarning as w:
            warnings.warn(f"{src}: {key}: {_show(v)} {_strip_stress(str(w))}", MarginalLoadWarning, stacklevel=3)
        stress.append(s)
    stress = tuple(stress)
    if not stress:
        raise err("stress", "is empty: give at least one load, e.g. [[1, 1, 0]]")
    _no_repeats(stress, "stress", err)

    stiffness = []
    for i, v in enumerate(_list(d.get("stiffness", []), "stiffness", err, example="[1, 10, 100]")):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise err(f"stiffness[{i}]", f"{_show(v)} is not a positive number: give levels κ = k α / P > 0, e.g. "
                      "[1, 10, 100] (inf: rigid contacts)")
        stiffness.append(float(v))
    stiffness = tuple(stiffness)
    _no_repeats(stiffness, "stiffness", err)
    method = _string(d.get("method", "auto"), "method", err, nonempty=True)
    _check_method(method, err)
    if method == "clarabel" and any(math.isinf(k) for k in stiffness) | (not stiffness):
        raise err("method", '"clarabel" solves elastic contacts only: give finite stiffness levels, or method "auto"')
    tol = _number(d.get("tol", CERTIFICATE_TOL), "tol", err)
    if not 0.0 < tol < 1.0:
        raise err("tol", f"{_show(d['tol'])} must be in (0, 1): the relative tolerance of the certificate, e.g. 1e-8")
    save = d.get("save_solutions", True)
    if not isinstance(save, bool):
        raise err("save_solutions", f"{_show(save)} is not true or false")
    options = d.get("options", {})
    if not isinstance(options, dict):
        raise err("options", f"{_show(options)} is not a table: give [options] with key = value lines")
    flat = {}
    for k, v in options.items():
        if k == "tol":
            raise err("options.tol", "give tol as a top-level key, not a solver option")
        if isinstance(v, dict):  # a nested settings object, e.g. [options.exact]
            for k2, v2 in v.items():
                _scalar_option(v2, f"options.{k}.{k2}", err)
            flat[k] = tuple(sorted(v.items()))
        else:
            _scalar_option(v, f"options.{k}", err)
            flat[k] = v
    options = tuple(sorted(flat.items()))
    _check_options(method, options, err)

    for nx, ny in periodic:
        if min(nx, ny) < _SMALL_SIDE:
            warnings.warn(f"{src}: periodic cell {nx}x{ny} is small: below about {_SMALL_SIDE} discs per side wrapping "
                          'lattice lines dominate the optimum (docs/theory.md, "Pitfalls"); do not use it for statistics',
                          SmallCellWarning, stacklevel=3)

    dims_given = {len(x) for x in stress}
    for key, vals, want in (("periodic", periodic, 3), ("rectangle", rectangle, 3), ("hexagon", hexagon, 3),
                            ("fcc", fcc, 6)):
        if vals and want not in dims_given:
            n = "three" if want == 3 else "six"
            raise err(key, f"{key} samples need a stress of {n} numbers: add one to stress")
    spec = CampaignSpec(name=name, seed=seed, samples=samples, bc=bc, stress=stress, alpha=alpha,
                        periodic=periodic, rectangle=rectangle, hexagon=hexagon, fcc=fcc, packing=packing,
                        packing_options=popts, method=method, tol=tol, options=options, save_solutions=save,
                        description=description, source=src, stiffness=stiffness)
    if packing and not spec.points:
        raise err("stress", "no stress matches the dimension of the packing files")
    return spec


def _packing_dimension(path, fmt=None) -> int:
    """2 or 3: a packing file's dimension (cached by :func:`forcechain.packing_io.probe`)."""
    from ..packing_io import probe
    return probe(path, fmt)[0]


def _packing_periodic(path, packing_options) -> bool:
    """Whether a packing file's box wraps (a text file's: when ``packing_options`` give a box, periodic unless
    ``periodic = false``): it then pairs with bc "periodic", else with "walls"."""
    from ..packing_io import probe
    opts = dict(packing_options)
    if "box" in opts:
        return bool(opts.get("periodic", True))
    return probe(path, opts.get("format"))[1]


# ---------------------------------------------------------------------- helpers

def _show(v) -> str:
    """A value as the user wrote it (TOML-like: [1, 5, 0], "text")."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_show(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_show(x)}" for k, x in v.items()) + "}"
    return repr(v) if not isinstance(v, float) else _num(v)


def _num(x: float) -> str:
    r = repr(float(x))
    return r[:-2] if r.endswith(".0") else r


def _scalar_option(v, where, err):
    if isinstance(v, float) and not math.isfinite(v) or not isinstance(v, (str, int, float, bool)):
        raise err(where, f"{_show(v)} is not a string, number or boolean")


def options_dict(options) -> dict:
    """The solver keywords of a spec's ``options`` (nested settings, stored as pairs, back to dicts)."""
    return {k: dict(v) if isinstance(v, tuple) else v for k, v in options}


def _check_options(method, options, err):
    """The options are fields of the method's settings (``"auto"`` with options runs the interior point)."""
    from ..errors import InputError
    from ..solvers import METHODS
    from ..solvers.settings import with_options
    if not options:
        return
    name = "ipm" if method == "auto" else method
    if name not in METHODS:  # an elastic-only method (clarabel): its settings
        from ..solvers.settings import ElasticSettings
        kind = ElasticSettings
    else:
        kind = METHODS[name][1]
    try:
        with_options(kind(), {k: v for k, v in options_dict(options).items() if k != "progress"}, name)
    except InputError as exc:
        raise err("options", str(exc)) from None


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def _strip_stress(msg: str) -> str:
    """``stress (1, 5, 0) cannot be carried: …`` → ``cannot be carried: …``."""
    return re.sub(r"^stress \([^)]*\) ", "", msg)


def _close(word: str, choices) -> str:
    import difflib
    m = difflib.get_close_matches(word, choices, n=1)
    return f" (did you mean {m[0]!r}?)" if m else ""


def _string(v, key, err, nonempty=False) -> str:
    if not isinstance(v, str):
        raise err(key, f"{_show(v)} is not a string")
    if nonempty and not v.strip():
        raise err(key, "is empty")
    return v


def _integer(v, key, err, lo, hi, what="an integer") -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise err(key, f"{_show(v)} is not an integer{'' if what == 'an integer' else f' ({what})'}")
    if v < lo or (hi is not None and v > hi):
        rng = f"≥ {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise err(key, f"{v} must be {rng}")
    return int(v)


def _number(v, key, err) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise err(key, f"{_show(v)} is not a number")
    x = float(v)
    if not math.isfinite(x):
        raise err(key, f"{_show(v)} is not finite")
    return x


def _list(v, key, err, example) -> list:
    if not isinstance(v, (list, tuple)):
        raise err(key, f"{_show(v)} is not a list: write e.g. {key} = {example}")
    return list(v)


def _sizes(v, key, err) -> tuple:
    out = []
    for i, s in enumerate(_list(v, key, err, example='["30x30"]')):
        k = f"{key}[{i}]"
        if not isinstance(s, str):
            raise err(k, f'{_show(s)} is not a size string: write "NXxNY", e.g. "30x30"')
        m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", s)
        if not m:
            raise err(k, f'{_show(s)} is not of the form "NXxNY", e.g. "30x30"')
        nx, ny = int(m.group(1)), int(m.group(2))
        if min(nx, ny) < 2:
            raise err(k, f"{_show(s)}: NX and NY must be ≥ 2")
        out.append((nx, ny))
    out = tuple(out)
    _no_repeats(out, key, err)
    return out


def _no_repeats(vals, key, err):
    seen = {}
    for i, v in enumerate(vals):
        if v in seen:
            raise err(f"{key}[{i}]", f"repeats {key}[{seen[v]}]: each entry must be distinct")
        seen[v] = i


def _check_method(method, err):
    from ..solvers import available_methods, elastic_methods
    names = list(dict.fromkeys(available_methods() + elastic_methods()))
    if method not in names:
        raise err("method", f"{_show(method)} is unknown{_close(method, names)}: use one of {', '.join(names)}")
    module = {"viscous": "viscous", "ipm": "ipm"}.get(method)
    if module and importlib.util.find_spec(f"forcechain.solvers.{module}") is None:
        raise err("method", f"{_show(method)} is not available in this installation: use auto or highs")
