"""The documentation builds, every ```python block of docs/ and README.md runs, and pointers into it resolve.

Blocks of one page run in order in one namespace (a later block may use an
earlier one's names), in a fresh temporary directory. A block whose first line
starts with ``# doc: no-run`` is skipped (it needs ParaView, a cluster or hours).

The code, its error messages and the docs cite the model as ``docs/theory.md, "Section name"``: every such
pointer must name a heading of docs/theory.md, so that a message resolves in a fresh clone.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
NO_RUN = "# doc: no-run"
_BLOCK = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


def python_blocks(path: Path) -> list[str]:
    return _BLOCK.findall(path.read_text(encoding="utf-8"))


def runnable(block: str) -> bool:
    first = block.lstrip().splitlines()[0] if block.strip() else ""
    return not first.startswith(NO_RUN)


PAGES = sorted(p for p in [ROOT / "README.md", *DOCS.rglob("*.md")]
               if p.exists() and any(runnable(b) for b in python_blocks(p)))


def test_block_extraction_finds_the_quick_start():
    blocks = python_blocks(DOCS / "quickstart.md")
    assert len(blocks) >= 2 and all(runnable(b) for b in blocks)
    assert "fc.solve(problem)" in blocks[0]
    assert not runnable(f"{NO_RUN}\nraise SystemExit(1)\n")
    names = {p.name for p in PAGES}
    assert {"README.md", "quickstart.md", "solve.md", "plotting.md", "paraview.md"} <= names


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_examples_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace = {"__name__": f"doc:{page.name}"}
    for k, block in enumerate(python_blocks(page)):
        if not runnable(block):
            continue
        code = compile(block, f"{page.relative_to(ROOT)} [python block {k + 1}]", "exec")
        exec(code, namespace)  # noqa: S102 - the documentation's own examples
    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")


def test_docs_build_strict(tmp_path):
    if not os.environ.get("CI"):  # in CI the docs extra (part of 'all') must be installed: no skip there
        pytest.importorskip("mkdocs", reason="pip install -e '.[docs]'")
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-4000:]
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    for name in ("export_vtk", "plot_force_network", "assemble", "Solution"):
        assert name in api, f"API reference lacks {name}"
    assert (site / "howto" / "paraview" / "index.html").exists()
    changelog = (site / "changelog" / "index.html").read_text(encoding="utf-8")
    assert "0.2.0" in changelog and "0.1.0" in changelog, "the changelog page shows the root CHANGELOG.md"


# --------------------------------------------------------------------------- pointers into the docs

THEORY = DOCS / "theory.md"
#: Where pointers are looked for (the files a user or an error message sends a reader from).
POINTER_SOURCES = ("src", "docs", "README.md", "ARCHITECTURE.md", "benchmarks")
#: The files that must point nowhere outside the repository.
REPOSITORY_FILES = ("src", "tests", "docs", "benchmarks", "README.md", "ARCHITECTURE.md", "CHANGELOG.md")
#: ``docs/theory.md, "Section"``; the quotes may be escaped (inside a string) and a comment may wrap after the comma.
_POINTER = re.compile(r'docs/theory\.md,(?:\s|#)*\\?"([^"\\\n]+)\\?"')
_HEADING = re.compile(r"^#{2,3}[ \t]+(.+?)[ \t]*$", re.M)
# spelt in two pieces so that this file does not match itself
_OLD_POINTER = "THEORY.md" + " §"
_OLD_POINTER_RE = re.compile(r"THEORY\.md(?:\s|#)*" + "§")  # also wrapped across a (comment) line
_OUTSIDE = "../" + "shared"
_TEXT_SUFFIXES = {".py", ".md", ".txt", ".toml", ".yml", ".yaml", ".cfg", ".json", ".cff", ".html"}


def _text_files(roots):
    for name in roots:
        path = ROOT / name
        files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else []
        for f in files:
            if f.suffix in _TEXT_SUFFIXES and "__pycache__" not in f.parts:
                yield f, f.read_text(encoding="utf-8", errors="replace")


def theory_sections() -> set[str]:
    return {m.group(1) for m in _HEADING.finditer(THEORY.read_text(encoding="utf-8"))}


def test_theory_has_the_sections_the_code_cites():
    expected = {"Geometry and disorder", "Equilibrium as a pair of dual linear programs", "Signs and units",
                "Boundary conditions", "Which loads can be carried", "The certificate",
                "Identities that hold sample by sample", "Pitfalls", "The paper's method: viscous dynamics",
                "Beyond the paper", "Any contact network", "The FCC model", "Elastic contacts", "Load paths",
                "When the answer is not unique", "Response to a point force"}
    sections = theory_sections()
    assert expected <= sections, f"docs/theory.md lacks {sorted(expected - sections)}"
    assert not [s for s in sections if "(" in s], "section names carry no parenthetical: put it in the text"


def test_every_pointer_into_theory_names_one_of_its_sections():
    sections = theory_sections()
    found, bad = 0, []
    for path, text in _text_files(POINTER_SOURCES):
        for m in _POINTER.finditer(text):
            found += 1
            if m.group(1) not in sections:
                line = text.count("\n", 0, m.start()) + 1
                bad.append(f"{path.relative_to(ROOT)}:{line}: {m.group(0)!r}")
    assert found >= 15, f"only {found} pointers found: has the pointer format changed?"
    assert not bad, "pointers to sections docs/theory.md does not have:\n" + "\n".join(bad)
    assert _POINTER.search('see docs/theory.md, \\"Pitfalls\\"').group(1) == "Pitfalls"   # inside a string
    assert _POINTER.search('docs/theory.md,\n    # "Boundary conditions"').group(1) == "Boundary conditions"


#: The settings whose measurements docs/benchmarks.md keeps ("Design decisions"), cited as
#: ``docs/benchmarks.md, "ipm.proximal"``: every ``group.field`` entry must name a field of the group's settings
#: class, and these fields (the tuned ones) must have an entry.
SETTINGS = {
    "ipm": "proximal after_fail_iterations history_mu history_sets early_mu early_undecided early_undecided_max "
           "early_mending_iterations early_max_unknowns settle_mu large_settle_mu widen_max_undecided "
           "reduce_min_unknowns reduce_min_drop reduce_open reduce_readmit reduced_cg_iterations reduced_cg_tol "
           "single_min_unknowns single_mu regularization correctors reduce_min_unknowns_3d single_min_unknowns_3d",
    "sweep": "warm_mu warm_max_change",
    "exact": "schur_cond_max exact_residual_max near_carried bordered_max_contacts bordered_metis_max_contacts "
             "bordered_contact_block bordered_refine_gain update_max_columns update_max_border update_min_contacts "
             "update_block_floats",
    "repair": "carried_rtol exact_rtol progress stalls stall_min_contacts first_take chain_max_length",
    "pardiso": "parallel_min_unknowns two_level_min_unknowns pad_rhs",
    "face": "closed_rtol least_norm_max_contacts range_max_discs range_unique_rtol range_method resolve_max_discs "
            "resolve_step resolve_rounds examine",
}
_BENCH_POINTER = re.compile(r'docs/benchmarks\.md,(?:\s|#)*\\?"([^"\\\n]+)\\?"')


def _settings_classes():
    from forcechain.solvers import settings as S
    return {"ipm": S.IPMSettings, "sweep": S.SweepSettings, "exact": S.ExactSettings, "repair": S.RepairSettings,
            "pardiso": S.PardisoSettings, "viscous": S.ViscousSettings, "face": S.FaceSettings}


def test_benchmarks_page_has_an_entry_per_setting_and_pointers_into_it_resolve():
    import dataclasses
    text = (DOCS / "benchmarks.md").read_text(encoding="utf-8")
    headings = {m.group(1) for m in _HEADING.finditer(text)}
    wanted = {f"{group}.{name}" for group, names in SETTINGS.items() for name in names.split()}
    assert wanted <= headings, f"docs/benchmarks.md lacks entries {sorted(wanted - headings)}"
    classes = _settings_classes()
    fields = {f"{g}.{f.name}" for g, cls in classes.items() for f in dataclasses.fields(cls)}
    for g, names in SETTINGS.items():
        assert {f"{g}.{n}" for n in names.split()} <= fields, f"SETTINGS names a field {g} does not have"
    stale = sorted(h for h in headings if h.split(".")[0] in classes and "." in h and h not in fields
                   and not h.endswith(("superlu_ordering", "disc_order")))
    assert not stale, f"docs/benchmarks.md has entries for settings that do not exist: {stale}"
    bad = [f"{p.relative_to(ROOT)}: {m.group(0)!r}" for p, t in _text_files(POINTER_SOURCES)
           for m in _BENCH_POINTER.finditer(t) if m.group(1) not in headings]
    assert not bad, "pointers to entries docs/benchmarks.md does not have:\n" + "\n".join(bad)


def test_nothing_points_outside_the_repository():
    bad = [f"{p.relative_to(ROOT)}:{t.count(chr(10), 0, t.index(_OUTSIDE)) + 1}"
           for p, t in _text_files(REPOSITORY_FILES) if _OUTSIDE in t]
    assert not bad, f"{_OUTSIDE} is not part of the repository (cite docs/theory.md): " + ", ".join(bad)


def test_no_numbered_pointers_to_a_theory_file_that_is_not_in_the_repository():
    """Every cite of the model is ``docs/theory.md, "Section name"``, not the former numbered sections of a
    file outside the repository. Passes once every branch has moved to the new format."""
    bad = [f"{p.relative_to(ROOT)}:{t.count(chr(10), 0, m.start()) + 1}"
           for p, t in _text_files(REPOSITORY_FILES) for m in [_OLD_POINTER_RE.search(t)] if m]
    assert not bad, f"numbered pointers ({_OLD_POINTER}N) left; cite docs/theory.md, \"Section name\": " + ", ".join(bad)


def test_citation_cff_cites_package_and_paper():
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    from forcechain import __version__
    assert cff["version"] == __version__.split("+")[0]
    (paper,) = [r for r in cff["references"] if r["year"] == 1997]
    assert [a["family-names"] for a in paper["authors"]] == ["Ouaguenouni", "Roux"]
    assert paper["collection-title"] == "Powders & Grains 97" and paper["publisher"]["name"] == "Balkema"
    assert [e["family-names"] for e in paper["editors"]] == ["Behringer", "Jenkins"]
