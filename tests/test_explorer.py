"""The browser explorer: its scene logic, and the web app driven by headless Chromium."""

from __future__ import annotations

import io
import os
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from fvfviz import datasets
from fvfviz.explore import MODES, Explorer


def test_explorer_scene_modes() -> None:
    mesh = datasets.ellipsoid(nu=32, nz=17)
    ex = Explorer(mesh, window_size=(300, 200))
    assert "fvf_bump" not in mesh.point_data  # the caller's mesh is left alone
    ex.n_functions = ex.n_basis_fields = 30
    ex.compute()
    assert "residuals" in ex.status and ex.result is not None
    images = {}
    for mode in MODES:
        ex.mode, ex.time = mode, 1.0
        # Surface LIC under llvmpipe has once (in 1 of 5 full runs, late in a long pytest
        # process with many render windows) drawn a blank frame, with VTK reporting "Invalid color
        # range" from vtkLineIntegralConvolution2D; not reproduced in 15 runs alone, even under
        # load. A fresh redraw is allowed there, so the flake cannot fail CI but a LIC mode that
        # never draws still does.
        for _ in range(3 if mode == "lic" else 1):
            ex.redraw()
            images[mode] = np.asarray(ex.plotter.screenshot(return_img=True))
            if images[mode].std() > 5:
                break
        assert images[mode].std() > 5, mode
    assert not np.array_equal(images["norm"], images["streamlines"])
    ex.plotter.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


CHROMIUM = shutil.which("chromium")


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed; .ci/run installs it")
def test_explorer_in_headless_chromium(tmp_path) -> None:
    pytest.importorskip("playwright")
    import imageio.v3 as iio
    from playwright.sync_api import sync_playwright

    port = _free_port()
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    proc = subprocess.Popen([sys.executable, "-m", "fvfviz.cli", "-q", "explore", "default",
                             "--port", str(port)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env)
    try:
        line = proc.stdout.readline() if proc.stdout else ""
        assert f"http://127.0.0.1:{port}/" in line, line
        deadline = time.time() + 60
        while time.time() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.5)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=[
                "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync"])
            page = browser.new_page(viewport={"width": 1100, "height": 750})
            page.goto(f"http://127.0.0.1:{port}/", wait_until="networkidle")

            def view() -> np.ndarray:
                time.sleep(3)  # the server-rendered image arrives over the websocket
                img = iio.imread(io.BytesIO(page.screenshot()))
                return np.asarray(img[80:720, 320:1080, :3], dtype=float)  # the 3-D view

            before = view()
            page.click("#compute")
            page.wait_for_function(
                "document.querySelector('#status').innerText.includes('residuals')",
                timeout=180_000)
            after = view()
            page.fill("#field_index", "1")
            page.keyboard.press("Tab")
            other = view()
            page.click("#mode", force=True)  # the select's input is hidden behind its field
            page.get_by_role("option", name="glyphs").click()
            glyph = view()
            (tmp_path / "explorer.png").write_bytes(page.screenshot())
            browser.close()
        for img in (after, other, glyph):
            assert img.std() > 10  # not blank
        assert np.abs(after - before).mean() > 2  # the fields appeared
        assert np.abs(other - after).mean() > 1  # another field
        assert np.abs(glyph - other).mean() > 1  # another view mode
    finally:
        proc.terminate()
        proc.wait(timeout=20)
