"""The ParaView recipe of docs/howto/paraview.md runs in real ParaView and draws the force chains.

The script is taken from the page itself (the first ```python block after the ``paraview-recipe`` marker), so
the page and the test cannot drift apart. The render test needs ``pvbatch`` (ParaView 5.10 or later; on
Debian ``apt-get install paraview xvfb``) and ``xvfb-run``, and is skipped without them (CI has no ParaView).
"""
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import forcechain as fc
from forcechain.export import export_vtk

PAGE = Path(__file__).resolve().parents[1] / "docs" / "howto" / "paraview.md"
MARKER = "<!-- paraview-recipe"
_BLOCK = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.S | re.M)


def recipe() -> str:
    text = PAGE.read_text(encoding="utf-8")
    at = text.find(MARKER)
    assert at >= 0, f"{PAGE.name} lost its {MARKER} marker"
    m = _BLOCK.search(text, at)
    assert m, f"no ```python block after the {MARKER} marker of {PAGE.name}"
    return m.group(1)


def test_the_page_holds_the_recipe_and_the_docs_tests_do_not_run_it():
    script = recipe()
    assert script.lstrip().startswith("# doc: no-run"), "tests/test_docs.py would run it without ParaView"
    for needed in ("paraview.simple", '"tube_radius"', "By Absolute Scalar", "SaveScreenshot", "hex12_tubes.png",
                   "Background = [1.0, 1.0, 1.0]", "CameraParallelProjection"):
        assert needed in script, f"the recipe lost {needed!r}"
    compile(script, "paraview recipe", "exec")  # at least valid Python without ParaView


def _render(tmp_path) -> np.ndarray:
    sol = fc.equilibrium(fc.hexagon(12, alpha=0.01, seed=1), "pressure")
    assert sol.success
    export_vtk(sol, tmp_path / "hex12.vtp")
    (tmp_path / "hex12_tubes.py").write_text(recipe(), encoding="utf-8")
    cmd = ["xvfb-run", "-a", "pvbatch", "hex12_tubes.py"]
    png = tmp_path / "hex12_tubes.png"
    for _ in range(3):
        # pvbatch 5.11 under Xvfb sometimes aborts (SIGABRT) on a loaded machine before it renders; the same
        # script then runs on a second try (seen: 1 run in ~10): retry an abort, fail on anything else
        r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        if r.returncode not in (134, -6):
            break
    assert r.returncode == 0 and png.exists(), f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-3000:]}"
    import matplotlib.image as mpimg
    return mpimg.imread(png)[..., :3]  # floats in [0, 1]


@pytest.mark.skipif(not (shutil.which("pvbatch") and shutil.which("xvfb-run")),
                    reason="needs ParaView's pvbatch and xvfb-run (apt-get install paraview xvfb)")
def test_the_recipe_renders_opaque_discs_and_force_tubes_on_white(tmp_path):
    img = _render(tmp_path)
    h, w, _ = img.shape
    assert (w, h) == (1200, 1050)
    lo, hi = img.min(axis=2), img.max(axis=2)
    white = lo > 0.97
    grey = (hi - lo < 0.04) & (lo > 0.55) & (lo <= 0.97)       # the discs: light grey, unsaturated
    coloured = hi - lo > 0.2                                    # the tubes: viridis is saturated everywhere
    dark = coloured & (hi < 0.5)                                # weak and mean forces: dark blue to purple
    light = coloured & (img[..., 0] > 0.6) & (img[..., 1] > 0.6)  # the strongest: yellow-green
    assert white[:20, :20].all() and white[-20:, -20:].all(), "the background is white"
    assert len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 200, "not a flat picture"
    assert grey.mean() > 0.15, f"opaque grey discs cover {grey.mean():.1%} of the picture"
    assert dark.mean() > 0.02, f"dark tube pixels: {dark.mean():.2%}"
    assert light.sum() > 300, f"only {light.sum()} pixels of strong-force colour: are tubes coloured by force?"
    # the sample in the middle, fully in view: the discs reach neither the top nor the bottom edge
    rows = np.nonzero(grey.any(axis=1))[0]
    assert rows.min() > 0.03 * h and rows.max() < 0.97 * h
    # tubes over the discs, not hidden by them: inside the sample's rows, a good share of pixels is a tube
    band = slice(int(rows.min()), int(rows.max()))
    assert coloured[band, : int(0.8 * w)].mean() > 0.04
