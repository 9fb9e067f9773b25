"""The layering of ARCHITECTURE.md, checked on the source: every import of a forcechain module (at the top of a
module or inside a function) goes to a component the table allows, and no module imports the package root."""
import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "forcechain"

_CORE = {"errors", "version", "provenance", "published", "mechanics", "lines", "boundary", "lattice", "packing",
         "packing_io", "problem", "certificate", "solution", "elastic"}
_SOLVERS = {"solvers", "solvers.settings", "solvers.linalg", "solvers.exact", "solvers.finish", "solvers.highs",
            "solvers.ipm", "solvers.viscous", "solvers.sweep", "solvers.elastic", "solvers.path", "solvers.sensitivity"}
_METHOD = {"errors", "version", "certificate", "solution", "solvers.settings", "solvers.linalg", "solvers.exact",
           "solvers.finish"}

#: component → the components it may import (its own modules aside).
ALLOWED = {
    "errors": set(), "version": set(), "provenance": set(), "published": set(),
    "mechanics": {"errors"}, "lines": {"errors"}, "boundary": {"errors"}, "packing": {"errors"},
    "packing_io": {"errors", "packing", "lattice", "mechanics"},
    "lattice": {"errors", "mechanics"},
    "problem": {"errors", "mechanics", "lattice", "boundary"},
    "certificate": {"errors", "mechanics"},
    "solution": {"errors", "mechanics", "certificate", "elastic"},
    "elastic": {"errors", "mechanics", "certificate"},
    "solvers.settings": {"errors", "certificate"},
    "solvers.linalg": {"errors", "solvers.settings"},
    "solvers.exact": {"errors", "lines", "solution", "certificate", "solvers.settings", "solvers.linalg"},
    "solvers.finish": {"certificate", "solution", "solvers.settings", "solvers.exact"},
    "solvers.highs": _METHOD, "solvers.ipm": _METHOD, "solvers.viscous": _METHOD,
    "solvers.elastic": _METHOD | {"elastic", "problem", "solvers.ipm"},
    "solvers.sweep": _METHOD | {"problem", "published", "solvers", "solvers.highs", "solvers.ipm", "solvers.path"},
    "solvers.path": _METHOD | {"mechanics", "problem", "solvers"},
    "solvers.sensitivity": _METHOD | {"mechanics"},
    "solvers": {"errors", "certificate", "solvers.settings", "solvers.highs", "solvers.ipm", "solvers.viscous",
                "solvers.elastic", "solvers.sensitivity"},
    "io": _CORE,
    "analysis": _CORE | {"io"} | _SOLVERS,
    "campaign": _CORE | {"io", "analysis"} | _SOLVERS,
    "export": _CORE | {"io", "analysis"},
    "plotting": _CORE | {"io", "analysis"},
    "reproduce": _CORE | {"io", "analysis", "campaign", "plotting", "export"} | _SOLVERS,
    "studies": _CORE | {"io", "analysis", "campaign", "plotting"} | _SOLVERS,
    "greens": _CORE | {"io", "analysis"} | _SOLVERS,
}


_SOLVER_PARTS = {p.stem for p in (SRC / "solvers").glob("*.py")} | {p.name for p in (SRC / "solvers").iterdir()
                                                                  if p.is_dir()}


def _component(name: str) -> str:
    """The component of a module (or of a name imported from a package): ``solvers.<part>`` inside the solver
    layer, the top-level module or package elsewhere, "" for the package root."""
    parts = name.split(".")[1:]
    if not parts:
        return ""
    if parts[0] == "solvers" and len(parts) > 1 and parts[1] in _SOLVER_PARTS:
        return f"solvers.{parts[1]}"
    return parts[0]


def _imports(path: Path):
    """(module name, [absolute forcechain names imported]) of one source file."""
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    package = parts[:-1] if parts[-1] != "__init__" else parts[:-1]
    if parts[-1] == "__init__":
        parts = parts[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("forcechain"):
                continue
            if node.module is None or target == "forcechain":  # from .. import x: x is a module, or the root's name
                out += [f"{target}.{a.name}" for a in node.names]
            else:
                out.append(target)
        elif isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.startswith("forcechain")]
    return ".".join(parts), out


def test_every_import_follows_the_table():
    bad = []
    seen = set()
    for path in sorted(SRC.rglob("*.py")):
        name, targets = _imports(path)
        own = _component(name)
        seen.add(own)
        if own in ("", "cli", "__main__"):
            continue
        allowed = ALLOWED[own]
        for t in targets:
            c = _component(t)
            if c != own and c not in allowed:
                bad.append(f"{name} imports {t} ({c} is not in what {own} may import)")
    assert not bad, "\n".join(bad)
    assert seen - {"", "cli", "__main__"} <= set(ALLOWED), f"components missing from the table: {seen - set(ALLOWED)}"


def test_no_module_imports_the_package_root():
    """Nothing imports ``forcechain`` itself (its __init__ only re-exports): ``__version__`` comes from
    ``forcechain.version``."""
    modules = {p.stem for p in SRC.glob("*.py")} | {p.name for p in SRC.iterdir() if p.is_dir()}
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        if path == SRC / "__init__.py":
            continue
        name, targets = _imports(path)
        for t in targets:
            if t == "forcechain" or (t.count(".") == 1 and t.split(".")[1] not in modules):
                bad.append(f"{name} imports {t}")
    assert not bad, "\n".join(bad)
