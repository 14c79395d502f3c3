"""#29.7: no noise from VTK: a damaged mesh file is fvfviz's one-line error alone (VTK printed
20-26 lines before it), and a headless render prints no "bad X server connection"."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pv = pytest.importorskip("pyvista")


def _env(**extra: str) -> dict[str, str]:
    """This process's environment without a display nor a chosen render window."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW")}
    return {**env, **extra}


@pytest.fixture(scope="module")
def damaged(tmp_path_factory) -> dict[str, Path]:
    """A sphere's .vtp cut in half, one with bytes overwritten inside its XML, a PLY whose
    binary body is short."""
    d = tmp_path_factory.mktemp("damaged")
    pv.Sphere().save(d / "good.vtp")
    data = (d / "good.vtp").read_bytes()
    (d / "half.vtp").write_bytes(data[: len(data) // 2])
    (d / "garbled.vtp").write_bytes(data[:300] + b"x" * 50 + data[350:])
    (d / "short.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 9\n"
                                  b"property float x\nend_header\n\x00\x01")
    return {p.stem: p for p in d.iterdir()}


@pytest.mark.parametrize("name", ["half", "garbled"])
def test_damaged_vtp_is_one_line(damaged, name) -> None:
    """`fvfviz akvf damaged.vtp`: exit 2 and one line on stderr that says the reader failed
    (before: 27 lines, VTK's coloured ERR lines and their log copies, and an error that said
    the file holds no cells)."""
    p = subprocess.run([sys.executable, "-m", "fvfviz.cli", "akvf", str(damaged[name]), "-o",
                        str(damaged[name].with_name("out.vtp"))],
                       capture_output=True, text=True, timeout=120, env=_env())
    err = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(err) == 1, (p.returncode, p.stderr[-3000:])
    assert err[0] == (f"fvfviz akvf: error: {damaged[name]}: cannot read this file as a mesh "
                      f"(the VTP reader failed: a damaged or truncated file?).")
    assert not damaged[name].with_name("out.vtp").exists()


def test_read_mesh_of_a_damaged_file_logs_nothing(damaged, caplog, capfd) -> None:
    """In the library: one ValueError; no VTK line on the process's stderr (vtkLogger writes
    there from C++) nor a log record; the logging filter is gone after the read."""
    import logging

    from fvfviz.io import read_mesh

    with caplog.at_level(logging.DEBUG), pytest.raises(ValueError, match="damaged or trunc"):
        read_mesh(damaged["half"])
    assert caplog.records == []
    assert capfd.readouterr().err == ""
    assert logging.getLogger().filters == []
    with caplog.at_level(logging.WARNING):
        logging.getLogger().error("still logged")
    assert [r.getMessage() for r in caplog.records] == ["still logged"]
    assert read_mesh(damaged["good"]).n_points == pv.Sphere().n_points


def test_quiet_reads_from_threads_restore_vtk_verbosity(damaged) -> None:
    """Reads in several threads at once (serialized by read_mesh: VTK's readers and
    warnings.catch_warnings are process-wide, and concurrent reads once crashed VTK): each gets
    its own answer, and VTK's verbosity is back as it was after them all."""
    from concurrent.futures import ThreadPoolExecutor

    from fvfviz.io import read_mesh

    before = pv.vtk_verbosity(None)

    def read(i: int) -> int:
        try:
            read_mesh(damaged["half" if i % 2 else "good"])
        except ValueError:
            return 0
        return 1

    with ThreadPoolExecutor(4) as pool:
        assert sum(pool.map(read, range(16))) == 8
    assert pv.vtk_verbosity(None) == before


def test_damaged_ply_is_a_value_error(damaged, capfd) -> None:
    from fvfviz.io import read_mesh

    with pytest.raises(ValueError, match=r"short\.ply"):
        read_mesh(damaged["short"])
    assert "ERR|" not in capfd.readouterr().err


RENDER = """
import sys
import fvfviz
mesh = fvfviz.datasets.sphere(2)
mesh.point_data["x"] = mesh.points[:, 0]
mesh = fvfviz.gradient(mesh, "x")
fvfviz.plot_field(mesh, field="gradient", screenshot=sys.argv[1], window_size=(96, 64))
"""


def test_headless_library_render_has_no_x_server_warning(tmp_path) -> None:
    """A library user's render with no DISPLAY and no VTK_DEFAULT_OPENGL_WINDOW: a PNG and a
    quiet stderr (before: VTK's "bad X server connection. DISPLAY=" on every render)."""
    png = tmp_path / "g.png"
    p = subprocess.run([sys.executable, "-c", RENDER, str(png)], capture_output=True,
                       text=True, timeout=300, env=_env(), cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "bad X server" not in p.stderr and "WARN|" not in p.stderr, p.stderr[-3000:]
    import imageio.v3 as iio

    img = iio.imread(png)
    assert img.shape[:2] == (64, 96) and img.std() > 5


@pytest.mark.parametrize(("extra", "want"), [
    ({}, "vtkEGLRenderWindow"),
    ({"VTK_DEFAULT_OPENGL_WINDOW": ""}, "vtkEGLRenderWindow"),  # VTK crashes on ""
    ({"VTK_DEFAULT_OPENGL_WINDOW": "vtkOSOpenGLRenderWindow"}, "vtkOSOpenGLRenderWindow"),
    ({"DISPLAY": ":0"}, None),  # a display: VTK's own choice
])
def test_import_defaults_egl_only_without_a_display(extra, want) -> None:
    code = "import os, fvfviz; print(os.environ.get('VTK_DEFAULT_OPENGL_WINDOW'))"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60, env=_env(**extra))
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == str(want)
