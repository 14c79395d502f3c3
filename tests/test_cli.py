"""The fvfviz command line and mesh reading."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from fvfviz import datasets
from fvfviz.cli import main
from fvfviz.io import read_mesh, read_off

from .conftest import SHARED_MESHES


def test_help_lists_commands(capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("demo", "akvf", "flow", "render"):
        assert cmd in out


def test_akvf_command(tmp_path, capsys) -> None:
    mesh = tmp_path / "m.vtp"
    datasets.ellipsoid(nu=32, nz=17).save(mesh)
    rc = main(["akvf", str(mesh), "-n", "2", "-o", str(tmp_path / "o.vtp"), "--png",
               str(tmp_path / "o.png"), "--seeds", "20", "--window-size", "320", "240"])
    assert rc == 0
    out = pv.read(tmp_path / "o.vtp")
    assert "akvf_1" in out.cell_data and (tmp_path / "o.png").stat().st_size > 1000
    assert (tmp_path / "o_1.png").stat().st_size > 1000  # every field rendered
    assert "residuals" in capsys.readouterr().err


def test_flow_and_render_commands(tmp_path) -> None:
    m = datasets.sphere(2)
    m.cell_data["rot"] = np.cross([0, 0, 1.0], m.cell_centers().points)
    m.save(tmp_path / "s.vtp")
    assert main(["-q", "flow", str(tmp_path / "s.vtp"), "--field", "rot", "--time", "0.5", "1.0",
                 "-o", str(tmp_path / "f.vtp"), "--gif", str(tmp_path / "f.gif")]) == 0
    out = pv.read(tmp_path / "f.vtp")
    assert {"fvf_flow_0", "fvf_flow_1"} <= set(out.point_data.keys())
    assert (tmp_path / "f.gif").is_file()
    assert main(["-q", "render", str(tmp_path / "s.vtp"), "--field", "rot", "-o",
                 str(tmp_path / "r.png"), "--lic"]) == 0


@pytest.mark.parametrize(("argv", "fragment"), [
    (["akvf", "missing.obj"], "no such mesh file"),
    (["render", "default", "--field", "nope", "-o", "x.png"], "no cell vectors 'nope'"),
    (["akvf", "default", "-n", "0"], "n_fields must be >= 1"),
    (["akvf", "default", "-o", "out.obj"], ".vtp"),
    (["akvf", "default", "--png", "out.jpg"], ".png"),
    (["flow", "default", "--gif", "out.avi"], ".gif or .mp4"),
])
def test_bad_input_one_line_exit_2(argv, fragment, capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err[-1:]) == 1 and fragment in err[-1] and err[-1].startswith("fvfviz ")


def test_outputs_are_checked_before_any_work(tmp_path, monkeypatch) -> None:
    """A wrong -o is refused at once: the mesh is never even read."""
    import fvfviz.datasets

    def boom(*a, **k):
        raise AssertionError("the mesh was read before the arguments were checked")

    monkeypatch.setattr(fvfviz.datasets, "load", boom)
    assert main(["akvf", "default", "-o", str(tmp_path / "out.ply")]) == 2


def test_demo(tmp_path) -> None:
    assert main(["-q", "demo", "--output-dir", str(tmp_path)]) == 0
    assert (tmp_path / "demo_akvf.png").stat().st_size > 10_000
    assert "bump_flowed" in pv.read(tmp_path / "demo.vtp").point_data


def test_read_off(tmp_path) -> None:
    p = tmp_path / "t.off"
    p.write_text("OFF\n# a comment\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2 255 0 0\n")
    m = read_off(p)
    assert m.n_points == 4 and m.n_cells == 2
    bad = tmp_path / "b.off"
    bad.write_text("OFF\n4 2 0\n0 0 0\n")
    with pytest.raises(ValueError, match="malformed"):
        read_off(bad)


@pytest.mark.skipif(not SHARED_MESHES.is_dir(), reason="../shared/meshes is absent")
@pytest.mark.parametrize("name", ["camel-gallop-01.off", "spot.obj", "woody.obj"])
def test_read_shared_formats(name) -> None:
    m = read_mesh(SHARED_MESHES / name)
    assert m.n_points > 0 and m.n_cells > 0


@pytest.mark.parametrize("content, fragment", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 5\n", None),  # a face past the last vertex
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "point cloud"),  # no faces
])
def test_cli_bad_files_exit_2_with_one_line(tmp_path, capsys, content, fragment) -> None:
    """Bad files end with exit code 2 and one 'fvfviz akvf: error: ...' line, no traceback."""
    path = tmp_path / "bad.obj"
    path.write_text(content)
    rc = main(["-q", "akvf", str(path), "-o", str(tmp_path / "o.vtp")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("fvfviz akvf: error:"), err
    assert "Traceback" not in err[0]
    if fragment:
        assert fragment in err[0]


def test_cli_repair_option(tmp_path, capsys) -> None:
    """A mesh that needs a lossy repair: refused with a hint at --repair, processed with it."""
    v, f = datasets.sphere(2).points, datasets.sphere(2).regular_faces
    extra = np.array([[0.0, 0.0, 3.0]])
    faces = np.vstack([f, [[f[0, 0], f[0, 1], len(v)]]])  # a third face on edge (f0, f1)
    m = pv.PolyData.from_regular_faces(np.vstack([v, extra]), faces)
    m.save(tmp_path / "nm.vtp")
    assert main(["-q", "akvf", str(tmp_path / "nm.vtp")]) == 2
    assert "--repair" in capsys.readouterr().err
    assert main(["-q", "akvf", str(tmp_path / "nm.vtp"), "--repair", "-o",
                 str(tmp_path / "o.vtp")]) == 0


def test_ctrl_c_exits_130_with_one_line(tmp_path, capsys, monkeypatch) -> None:
    """Ctrl-C during the work: exit status 130 and one line, no traceback, no output file."""

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("fvfviz.filters.akvf", interrupted)
    out = tmp_path / "out.vtp"
    assert main(["akvf", "default", "-o", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == "fvfviz akvf: interrupted" and "Traceback" not in err
    assert not out.exists()


def test_explore_on_a_busy_port_is_one_line(capsys) -> None:
    import socket

    pytest.importorskip("trame")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["explore", "default", "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"127.0.0.1:{port}" in err[0] and "--port" in err[0]


def test_cache_dir_keeps_bases_across_runs(tmp_path, capsys) -> None:
    mesh = tmp_path / "m.vtp"
    datasets.ellipsoid(nu=32, nz=17).save(mesh)
    cache = tmp_path / "bases"
    assert main(["akvf", str(mesh), "--cache-dir", str(cache)]) == 0
    assert len(list(cache.glob("lb_*.npz"))) == 1
    capsys.readouterr()
    from fvfviz import filters

    filters._DIRECTORY_CACHES.clear()  # as in a new process
    assert main(["akvf", str(mesh), "--cache-dir", str(cache)]) == 0
    assert f"from {cache}" in capsys.readouterr().err


def _cos(V: np.ndarray, W: np.ndarray) -> float:
    return float(np.sum(V * W) / (np.linalg.norm(V) * np.linalg.norm(W)))


def test_field_subcommands_against_closed_forms(tmp_path) -> None:
    """bracket: [R_x, R_y] is a rotation about z; design: zeros at the poles plus the Killing
    term give the rotation about the axis; transport to a rotated, remeshed sphere carries the
    rotation about k to the rotation about Qk; repair drops a duplicated face."""
    from scipy.spatial import cKDTree

    from fvfviz.core import shapes

    s = datasets.sphere(3)
    c = np.asarray(s.cell_centers().points)
    s.cell_data["rx"] = np.cross([1.0, 0, 0], c)
    s.cell_data["ry"] = np.cross([0, 1.0, 0], c)
    s.save(tmp_path / "s.vtp")
    assert main(["-q", "bracket", str(tmp_path / "s.vtp"), "rx", "ry", "-o",
                 str(tmp_path / "b.vtp"), "--n-functions", "49", "--n-basis-fields", "40"]) == 0
    b = pv.read(tmp_path / "b.vtp")["lie_bracket"]
    assert abs(_cos(b, np.cross([0, 0, 1.0], c))) > 0.95

    top, bottom = int(np.argmax(s.points[:, 2])), int(np.argmin(s.points[:, 2]))
    assert main(["-q", "design", str(tmp_path / "s.vtp"), "--zero", str(top), "--zero",
                 str(bottom), "--killing", "1", "-o", str(tmp_path / "d.vtp")]) == 0
    d = pv.read(tmp_path / "d.vtp")["design"]
    assert abs(_cos(d, np.cross([0, 0, 1.0], c))) > 0.95

    Q = shapes.random_rotation(7)
    t = datasets.ellipsoid(1.0, 1.0, nu=48, nz=30)
    t.points = np.asarray(t.points) @ Q.T
    t.save(tmp_path / "t.vtp")
    np.savetxt(tmp_path / "corr.txt", cKDTree(t.points).query(np.asarray(s.points) @ Q.T)[1],
               fmt="%d")
    k = np.array([0.3, -0.4, 0.87])
    s.cell_data["rk"] = np.cross(k, c)
    s.save(tmp_path / "s.vtp")
    assert main(["-q", "transport", str(tmp_path / "s.vtp"), str(tmp_path / "t.vtp"), "--field",
                 "rk", "--correspondence", str(tmp_path / "corr.txt"), "-o",
                 str(tmp_path / "x.vtp"), "--n-functions", "60", "--n-basis-fields", "60"]) == 0
    x = pv.read(tmp_path / "x.vtp")
    want = np.cross(Q @ k, np.asarray(x.cell_centers().points))
    assert _cos(x["transported"], want) > 0.9

    faces = s.regular_faces
    dup = pv.PolyData(s.points, faces=np.hstack([np.full((len(faces) + 1, 1), 3),
                                                 np.vstack([faces, faces[:1]])]).ravel())
    dup.save(tmp_path / "dup.vtp")
    assert main(["-q", "repair", str(tmp_path / "dup.vtp"), "-o", str(tmp_path / "r.vtp")]) == 0
    assert pv.read(tmp_path / "r.vtp").n_cells == len(faces)
    assert main(["-q", "design", str(tmp_path / "s.vtp")]) == 2  # no constraint: one line


def test_meshing_subcommands(tmp_path, capsys) -> None:
    """remesh, reconstruct and repair --fill-holes: a sphere remeshed to h keeps its radius; a
    cloud of points on it becomes a closed surface; a holed sphere is closed again."""
    pytest.importorskip("pymeshlab")
    from fvfviz.core import validate_mesh

    sphere = datasets.sphere(3)
    sphere.save(tmp_path / "s.vtp")
    assert main(["-q", "remesh", str(tmp_path / "s.vtp"), "--edge-length", "0.1", "-o",
                 str(tmp_path / "r.vtp")]) == 0
    r = pv.read(tmp_path / "r.vtp")
    assert abs(r.field_data["fvf_remesh_edge_length"][0] / 0.1 - 1) < 0.15
    assert np.abs(np.linalg.norm(r.points, axis=1) - 1).max() < 0.01
    p = np.random.default_rng(1).standard_normal((2000, 3))
    pv.PolyData(p / np.linalg.norm(p, axis=1, keepdims=True)).save(tmp_path / "cloud.ply")
    assert main(["-q", "akvf", str(tmp_path / "cloud.ply")]) == 2  # no faces: the hint
    assert "fvfviz reconstruct" in capsys.readouterr().err
    assert main(["-q", "reconstruct", str(tmp_path / "cloud.ply"), "--depth", "6", "-o",
                 str(tmp_path / "c.vtp")]) == 0
    c = pv.read(tmp_path / "c.vtp")
    assert validate_mesh(np.asarray(c.points, float), c.regular_faces).is_closed
    keep = sphere.cell_centers().points[:, 2] < 0.9  # a hole around the north pole
    holed = pv.PolyData.from_regular_faces(sphere.points, sphere.regular_faces[keep]).clean()
    holed.save(tmp_path / "h.vtp")
    assert main(["-q", "repair", str(tmp_path / "h.vtp"), "--fill-holes", "100", "-o",
                 str(tmp_path / "f.vtp")]) == 0
    f = pv.read(tmp_path / "f.vtp")
    assert validate_mesh(np.asarray(f.points, float), f.regular_faces).is_closed
    assert main(["-q", "remesh", str(tmp_path / "s.vtp"), "-o", str(tmp_path / "r.ply")]) == 2


def test_field_subcommands_covariant_symmetrize_self_map_singularities_gradient(tmp_path) -> None:
    """Closed forms on a sphere: ∇_R R of the rotation R about z points to the axis; f = x + z
    symmetrized under R is z; the mirror z = 0 maps each point to its mirror image; R has two
    singular points of index +1 (sum 2 = χ); the gradient of z is the tangent part of ẑ."""
    s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    c = np.asarray(s.cell_centers().points)
    s.cell_data["R"] = np.cross([0.0, 0.0, 1.0], c)
    s.point_data["f"] = s.points[:, 0] + s.points[:, 2]
    s.point_data["z"] = s.points[:, 2]
    s.save(tmp_path / "s.vtp")
    n = c / np.linalg.norm(c, axis=1, keepdims=True)

    def tangent(w):
        return w - np.einsum("ij,ij->i", w, n)[:, None] * n

    args = ["--n-functions", "64", "--n-basis-fields", "60"]
    assert main(["-q", "covariant", str(tmp_path / "s.vtp"), "R", "R", *args, "-o",
                 str(tmp_path / "c.vtp")]) == 0
    assert _cos(pv.read(tmp_path / "c.vtp")["covariant_derivative"],
                tangent(-c * [1.0, 1.0, 0.0])) > 0.9
    assert main(["-q", "symmetrize", str(tmp_path / "s.vtp"), "f", "--field", "R",
                 "--n-functions", "49", "-o", str(tmp_path / "y.vtp")]) == 0
    g = pv.read(tmp_path / "y.vtp")["symmetrized"]
    assert np.linalg.norm(g - s.points[:, 2]) < 0.05 * np.linalg.norm(s.points[:, 2])
    assert main(["-q", "self-map", str(tmp_path / "s.vtp"), "--reflection", "0", "0", "1",
                 "--center", "0", "0", "0", "--n-functions", "36", "-o",
                 str(tmp_path / "m.vtp")]) == 0
    m = pv.read(tmp_path / "m.vtp")["self_map"]
    assert np.abs(s.points[m] - s.points * [1.0, 1.0, -1.0]).max() < 1e-6
    assert main(["-q", "singularities", str(tmp_path / "s.vtp"), "--field", "R", "-o",
                 str(tmp_path / "i.vtp")]) == 0
    i = pv.read(tmp_path / "i.vtp")
    assert int(i.field_data["singularity_index_total"][0]) == 2
    assert sorted(i["singularity_index"][i["singularity_index"] != 0]) == [1, 1]
    assert main(["-q", "gradient", str(tmp_path / "s.vtp"), "z", "-o",
                 str(tmp_path / "g.vtp")]) == 0
    assert _cos(pv.read(tmp_path / "g.vtp")["gradient"], tangent(np.tile([0.0, 0, 1], (len(c), 1)))) > 0.99
