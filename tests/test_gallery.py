"""Every gallery script is an integration test: it runs headless as a plain script, asserts the
claim of its figure, and writes non-blank PNGs into $FVFVIZ_FIGURE_DIR."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from .images import REFERENCE, check_image

GALLERY = Path(__file__).resolve().parents[1] / "gallery"
#: gallery figures are compared at this width (block-averaged): 2400-3200 px PNGs would make the
#: references megabytes each, and a change that matters is visible at 800 px
GALLERY_WIDTH = 800
SCRIPTS = sorted(GALLERY.glob("plot_*.py"))


def test_every_paper_figure_is_reproduced() -> None:
    titles = " ".join(s.read_text().split('"""')[1] for s in SCRIPTS)
    found = set(re.findall(r"\(paper Fig\. (\d+|inset)\)", titles))
    assert found == {str(n) for n in range(1, 13)} | {"inset"}


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_gallery_script(script: Path, tmp_path: Path) -> None:
    import imageio.v3 as iio

    env = dict(os.environ, FVFVIZ_FIGURE_DIR=str(tmp_path), MPLBACKEND="Agg",
               VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow", PYVISTA_OFF_SCREEN="true")
    p = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    pngs = sorted(tmp_path.glob("*.png"))
    assert pngs, "the script wrote no PNG"
    for png in pngs:
        img = iio.imread(png)
        assert img.ndim == 3 and float(np.asarray(img, float).std()) > 5.0, f"{png.name} is blank"
        check_image(png, png.stem, max_width=GALLERY_WIDTH, reference=REFERENCE / "gallery")
