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

from .images import LIC_STREAK_FRACTION, lic_texture


def test_explorer_scene_modes() -> None:
    mesh = datasets.ellipsoid(nu=32, nz=17)
    ex = Explorer(mesh, window_size=(300, 200))
    assert "fvf_bump" not in mesh.point_data  # the caller's mesh is left alone
    ex.set_options({"n_functions": "30", "n_basis_fields": 30.0})  # text from the page, too
    assert ex.options["n_functions"] == 30
    with pytest.raises(ValueError, match="n_fields must be >= 1"):  # the AKVF spec's own check
        ex.set_options({"n_fields": "0"})
    with pytest.raises(ValueError, match="Number Of Fields: give a whole number"):
        ex.set_options({"n_fields": "two"})
    assert ex.options["n_fields"] == 2  # a refused value changes nothing
    ex.compute()
    assert "residuals" in ex.status and ex.result is not None
    images = {}
    for mode in MODES:
        ex.mode, ex.time = mode, 1.0
        ex.redraw()
        images[mode] = np.asarray(ex.plotter.screenshot(return_img=True))
        assert images[mode].std() > 5, mode
    assert not np.array_equal(images["norm"], images["streamlines"])
    ex.plotter.close()


def test_explorer_lic_is_a_real_texture_after_other_views() -> None:
    """The LIC view is streaks over the whole surface, also after the window has drawn other
    views (Plotter.clear used to leave VTK's surface LIC blank or in rectangular tiles); the
    statistic rejects a plain colour map with flow lines."""
    ex = Explorer(datasets.vase())
    ex.compute()
    stats = {}
    for mode in ("streamlines", "lic", "norm", "glyphs", "lic"):
        ex.mode = mode
        ex.redraw()
        stats[mode] = lic_texture(ex.plotter.screenshot(return_img=True))
        if mode == "lic":
            coverage, streaks = stats[mode]
            assert coverage > 0.08 and streaks > LIC_STREAK_FRACTION, stats
    assert stats["streamlines"][1] < LIC_STREAK_FRACTION < stats["lic"][1]
    ex.plotter.close()


def test_explorer_upload_export_and_progress(tmp_path) -> None:
    """An uploaded file replaces the mesh; the exports are a PNG of the view and a .vtp with
    the fields; the compute reports its steps."""
    import imageio.v3 as iio
    import pyvista as pv

    ex = Explorer(datasets.vase(), window_size=(320, 240))
    lines: list[str] = []
    ex._report = lines.append  # type: ignore[method-assign]
    ex.set_options({"n_functions": 44, "n_basis_fields": 44})  # sizes no other test caches
    ex.compute()
    assert any("eigenpairs" in line for line in lines) and any("tensor" in line for line in lines)
    png = ex.screenshot_png()
    assert iio.imread(png).shape[:2] == (240, 320)
    for mode in ("norm", "glyphs"):  # views that colour by an array of their own
        ex.mode = mode
        ex.redraw()
        (tmp_path / "out.vtp").write_bytes(ex.export_vtp())
        exported = pv.read(tmp_path / "out.vtp")
        assert "akvf_0" in exported.cell_data
        stray = [k for k in [*exported.point_data, *exported.cell_data] if k.startswith("Data")]
        assert not stray, stray
    ell = datasets.ellipsoid(nu=24, nz=13)
    ell.save(tmp_path / "e.ply")
    ex.load_bytes("my shape.ply", (tmp_path / "e.ply").read_bytes())
    assert ex.mesh.n_points == ell.n_points and ex.result is None and "my shape.ply" in ex.status
    with pytest.raises(ValueError, match="upload one of"):
        ex.load_bytes("notes.txt", b"hello")
    ex.plotter.close()


def _needs_repair():
    """A sphere with a collapsed face and a face on an edge already shared by two (the
    filters refuse both), and the same sphere without them."""
    import pyvista as pv

    good = datasets.sphere(2)
    f = good.regular_faces
    a, b = f[0, 0], f[0, 1]
    apex = len(good.points)
    points = np.vstack([good.points, good.points[[a, b]].mean(0) * 1.01])  # a sliver: repair drops it
    faces = np.vstack([f, [[a, a, f[5, 2]], [a, b, apex]]])
    return pv.PolyData.from_regular_faces(points, faces), good


def test_explorer_upload_repairs_a_mesh_that_needs_it(tmp_path) -> None:
    """#29.9: an upload the filters refuse is repaired, the status says what was fixed (not a
    Python hint, the page has no prompt), and its fields compute; before, the upload ended in
    "remove these collapsed faces (mesh.fvf_repair())"."""
    from fvfviz import _bridge

    bad, good = _needs_repair()
    with pytest.raises(ValueError, match="fvf_repair"):  # what the filters say of it
        _bridge.bridge(bad)
    bad.save(tmp_path / "bad.vtp")
    ex = Explorer(datasets.vase(), window_size=(160, 120))
    ex.load_bytes("scan.vtp", (tmp_path / "bad.vtp").read_bytes())
    assert ex.status.startswith("scan.vtp: repaired (1 degenerate faces, "), ex.status
    assert "nonmanifold edge faces" in ex.status and "fvf_repair" not in ex.status
    assert (ex.mesh.n_points, ex.mesh.n_cells) == (good.n_points, good.n_cells)
    assert f"{good.n_points} points, {good.n_cells} cells" in ex.status
    ex.set_options({"n_fields": 1, "n_functions": 30, "n_basis_fields": 30})
    ex.compute()
    assert ex.result is not None and ex.result.n_cells == good.n_cells
    ex.load(datasets.vase())  # a good mesh is shown as it is
    assert "repaired" not in ex.status
    with pytest.raises(ValueError, match="collapsed faces"):
        ex.load(bad, repair=False)
    ex.plotter.close()


def test_explorer_says_what_it_draws() -> None:
    """#29.9: the page's status while a slow view draws names it (a LIC took 7-30 s behind a
    small spinner); in the web layer, the status says so until the image is drawn."""
    import asyncio

    pytest.importorskip("trame")
    from fvfviz.explore import build_app

    ex = Explorer(datasets.vase(), window_size=(160, 120))
    assert ex.describe_view() == "drawing the mesh"
    ex.set_options({"n_fields": 2, "n_functions": 30, "n_basis_fields": 30})
    ex.compute(redraw=False)
    ex.mode, ex.field_index = "lic", 1
    assert ex.describe_view().startswith("drawing the line integral convolution (LIC) of akvf_1")
    ex.mode, ex.time = "flow", 0.5
    assert ex.describe_view() == "drawing the flow to t = 0.5 along akvf_1"
    ex.plotter.close()

    async def drive() -> tuple[str, str, str]:
        server, web = build_app(datasets.vase())
        state = server.state
        state.ready()
        web.set_options({"n_fields": 2, "n_functions": 30, "n_basis_fields": 30})
        web.compute()
        state.mode = "lic"
        state.flush()
        during = str(state.status)
        for _ in range(600):
            await asyncio.sleep(0.1)
            if not state.drawing:
                break
        web.plotter.close()
        return during, str(state.status), web.mode

    during, after, mode = asyncio.run(drive())
    assert during.startswith("drawing the line integral convolution (LIC) of akvf_0"), during
    assert after.startswith("residuals") and mode == "lic", after


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


CHROMIUM = shutil.which("chromium")


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed; .ci/run installs it")
def test_explorer_in_headless_chromium(tmp_path) -> None:
    """Driven as a user would: compute (the page stays live and shows progress), switch field
    and view (a real LIC texture), play the flow, reset the camera, download the screenshot and
    the result, upload another mesh (one that needs repair: the status says what was fixed)."""
    pytest.importorskip("playwright")
    import imageio.v3 as iio
    import pyvista as pv
    from playwright.sync_api import sync_playwright

    port = _free_port()
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    proc = subprocess.Popen([sys.executable, "-m", "fvfviz.cli", "-q", "explore", "default",
                             "--port", str(port)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env)
    shots = {}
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
            page = browser.new_page(viewport={"width": 1100, "height": 900},
                                    accept_downloads=True)
            page.goto(f"http://127.0.0.1:{port}/", wait_until="networkidle")

            def view(name: str, changed_from: np.ndarray | None = None) -> np.ndarray:
                """The 3-D view once the server's image has arrived over the websocket: after
                3 s, or, given the previous view, once it differs from it (a loaded machine
                renders a LIC view in tens of seconds; up to 120 s)."""
                deadline = time.time() + 120
                time.sleep(3)
                while True:
                    img = iio.imread(io.BytesIO(page.screenshot()))
                    crop = np.asarray(img[80:860, 320:1080, :3], dtype=float)
                    if changed_from is None or np.abs(crop - changed_from).mean() > 1 \
                            or time.time() > deadline:
                        shots[name] = img
                        return crop
                    time.sleep(1)

            before = view("before")
            # larger bases so the compute lasts a few seconds: progress must show meanwhile
            page.fill("#n_functions", "150")
            page.fill("#n_basis_fields", "150")
            seen: set[str] = set()
            page.click("#compute")
            t0 = time.time()
            while time.time() - t0 < 180:
                status = page.inner_text("#status")
                if "residuals" in status:
                    break
                if page.locator("#progress").is_visible():
                    seen.add(page.inner_text("#progress"))
                time.sleep(0.1)
            assert "residuals" in page.inner_text("#status")
            # several different progress lines reached the page while it computed
            assert len({s for s in seen if s.strip()}) >= 2, seen
            after = view("after", before)
            page.fill("#field_index", "5")  # clamped to the 2 fields computed: shows 1
            page.keyboard.press("Tab")
            # the server's answer comes over the websocket: wait for it (a loaded machine takes
            # seconds), instead of reading the field after a fixed pause
            page.wait_for_function("document.querySelector('#field_index').value === '1'",
                                   timeout=90_000)
            other = view("other", after)
            page.click("#mode", force=True)  # the select's input is hidden behind its field
            page.get_by_role("option", name="lic").click()
            lic = view("lic", other)
            page.click("#mode", force=True)
            page.get_by_role("option", name="glyphs").click()
            glyph = view("glyphs", lic)
            with page.expect_download(timeout=120_000) as dl:
                page.click("#export_png")
            dl.value.save_as(tmp_path / "shot.png")
            with page.expect_download(timeout=120_000) as dl:
                page.click("#export_vtp")
            dl.value.save_as(tmp_path / "result.vtp")
            page.click("#play")
            time.sleep(4)
            playing = view("playing", glyph)
            page.click("#reset_camera")
            reset = view("reset")
            _needs_repair()[0].save(tmp_path / "upload.vtp")  # repaired on the way in
            page.set_input_files("input[type=file]", str(tmp_path / "upload.vtp"))
            page.wait_for_function(
                "document.querySelector('#status').innerText.includes('upload.vtp: repaired (')",
                timeout=60_000)
            uploaded = view("uploaded", reset)
            browser.close()
        for name, img in shots.items():
            iio.imwrite(tmp_path / f"explorer_{name}.png", img)
        for img in (after, other, glyph, lic, playing):
            assert img.std() > 10  # not blank
        assert np.abs(after - before).mean() > 2  # the fields appeared
        assert np.abs(other - after).mean() > 1  # another field
        assert np.abs(glyph - lic).mean() > 1  # another view mode
        coverage, streaks = lic_texture(lic)
        assert coverage > 0.05 and streaks > LIC_STREAK_FRACTION, (coverage, streaks)
        assert np.abs(playing - glyph).mean() > 1  # the flow is shown and moving
        assert np.abs(reset - playing).mean() > 0 or reset.std() > 10
        assert iio.imread(tmp_path / "shot.png").ndim == 3
        assert "akvf_0" in pv.read(tmp_path / "result.vtp").cell_data
        assert np.abs(uploaded - reset).mean() > 1  # another mesh
    finally:
        proc.terminate()
        proc.wait(timeout=20)
