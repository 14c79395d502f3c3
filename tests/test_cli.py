"""The fvfviz command line and mesh reading."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import pyvista as pv

from fvfviz import cli, datasets, ops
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


# ---------------------------------------------------------------------------------------------
# the subcommands generated from the operations' specs (#27), and safe writes (#29)

#: The subcommands' small bases (a fast test).
SMALL = ["--n-functions", "30", "--n-basis-fields", "30"]
CLI_OPERATIONS = [name for name in ops.OPERATIONS if name not in cli.NOT_ON_THE_COMMAND_LINE]


def _squeezed(text: str) -> str:
    """Without whitespace (argparse wraps help lines, also at hyphens)."""
    return re.sub(r"\s+", "", text)


def _help_of(command: str, capsys) -> str:
    with pytest.raises(SystemExit) as e:
        main([command, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("name", CLI_OPERATIONS)
def test_operation_help_lists_every_option_with_its_help(name, capsys) -> None:
    """`fvfviz <op> --help` is the spec: every option's flag and help line, every input's help,
    every output; structured options without a command-line syntax are listed as Python-only."""
    spec = ops.get(name).spec
    out = _help_of(name, capsys)
    flat = _squeezed(out)
    for o in spec.options:
        if o.kind == "object" and (name, o.name) not in cli._OBJECT_ARGS:
            assert _squeezed(f"{o.name}: {o.help}") in flat, o.name  # "only in Python"
            continue
        if o.kind != "object":
            flags = cli._FLAGS.get((name, o.name), (f"--{o.name.replace('_', '-')}",))
            assert all(f in out for f in flags), (o.name, flags)
        assert o.kind == "object" or _squeezed(o.help.rstrip().removesuffix(".")) in flat, o.name
    for inp in spec.inputs:
        assert _squeezed(cli._INPUT_HELP.get((name, inp.name), inp.help)) in flat, inp.name
    for o in spec.outputs:
        assert _squeezed(o.help) in flat, o.name
    if "--window-size" in out:  # #29.11
        assert re.search(r"--window-size W H\s+width and height of the image in pixels", out)


def test_every_operation_has_a_subcommand_or_a_reason(capsys) -> None:
    """A new operation in fvfviz.ops gets its subcommand (or is listed with the reason)."""
    with pytest.raises(SystemExit):
        main(["--help"])
    top = capsys.readouterr().out
    for name in ops.OPERATIONS:
        assert (name in top) != (name in cli.NOT_ON_THE_COMMAND_LINE), name


@pytest.mark.parametrize("name", CLI_OPERATIONS)
def test_cache_and_progress_flags_match_the_filter(name) -> None:
    """--cache-dir and the progress bars go to the filters that take them (known from the spec,
    so that building the parser does not import PyVista)."""
    import inspect

    import fvfviz.filters

    params = set(inspect.signature(getattr(fvfviz.filters, name)).parameters)
    assert cli._filter_takes(ops.get(name).spec) == params & {"cache", "progress_bar"}


@pytest.mark.parametrize(("verb", "name"), [
    ("bracket", "lie_bracket"), ("lie-bracket", "lie_bracket"), ("lie_bracket", "lie_bracket"),
    ("covariant", "covariant_derivative"), ("covariant-derivative", "covariant_derivative"),
    ("self-map", "self_map"), ("self_map", "self_map"),
])
def test_old_verbs_and_hyphenated_names_are_aliases(verb, name) -> None:
    argv = {"lie_bracket": ["m", "A", "B"], "covariant_derivative": ["m", "A", "B"],
            "self_map": ["m", "--reflection", "0", "0", "1", "-o", "o.vtp"]}[name]
    args = cli.build_parser().parse_args([verb, *argv])
    assert args.operation == name and args.func is cli.cmd_operation


@pytest.fixture(scope="module", params=["bumpy", "vase"])
def meshes(request, tmp_path_factory):
    """Two meshes, each with R, the tangent part of a rotation, and W, the tangent part of a
    constant direction (outside the span of 30 basis fields: the drift of #27 showed there), a
    point function f: a bumpy icosphere, and the vase (seam duplicates: results mapped back to
    its own points); a remeshed rotated sphere as the target of a transport, and the
    correspondence file."""
    from scipy.spatial import cKDTree

    import fvfviz
    from fvfviz.core import shapes

    d = tmp_path_factory.mktemp("ops")
    if request.param == "vase":
        s = datasets.vase()
    else:
        s = datasets.sphere(2)
        p = np.asarray(s.points, dtype=np.float64)
        s.points = p * (1 + 0.1 * np.sin(3 * p[:, :1]) * np.cos(2 * p[:, 1:2]))
    c = np.asarray(s.cell_centers().points)
    n = np.asarray(s.compute_normals(cell_normals=True, point_normals=False)["Normals"])
    r = np.cross([0.0, 0.0, 1.0], c)
    s.cell_data["R"] = r - np.einsum("ij,ij->i", n, r)[:, None] * n
    w = np.array([0.3, 0.5, 0.8])
    s.cell_data["W"] = w - (n @ w)[:, None] * n
    s.point_data["f"] = s.points[:, 0] * s.points[:, 1] + s.points[:, 2]
    s.save(d / "s.vtp")
    Q = shapes.random_rotation(3)
    t = pv.Sphere(theta_resolution=14, phi_resolution=12)
    t.points = np.asarray(t.points, dtype=np.float64) @ Q.T
    t.save(d / "t.vtp")
    corr = cKDTree(t.points).query(np.asarray(s.points) @ Q.T)[1]
    np.savetxt(d / "corr.txt", corr, fmt="%d")
    # W is outside the basis' span: its projection on 30 basis fields loses > 1% of it
    space = fvfviz.filters.default_cache.get(fvfviz.core_mesh(s).tri, n_functions=30,
                                             n_basis_fields=30, basis="gradient")
    Wf = fvfviz.core_mesh(s).face_vectors(s.cell_data["W"])
    lost = np.linalg.norm(space.field(space.coefficients(Wf)) - Wf) / np.linalg.norm(Wf)
    assert lost > 0.01, lost
    return {"dir": d, "s": pv.read(d / "s.vtp"), "t": pv.read(d / "t.vtp"), "corr": corr}


def _cases(m: dict) -> dict[str, tuple[list[str], Any, list[str]]]:
    """Per operation: the subcommand's arguments after the mesh, the same call of the filter,
    and the arrays to compare."""
    import fvfviz

    s, t, corr, d = m["s"], m["t"], m["corr"], m["dir"]
    nd = {"n_functions": 30, "n_basis_fields": 30}
    return {
        "akvf": (["-n", "2", *SMALL], lambda: fvfviz.akvf(s, 2, **nd),
                 ["akvf_0", "akvf_1", "akvf_residuals"]),
        "flow": (["--function", "f", "--field", "W", "--time", "0.3", "0.6", "--method",
                  "spectral", "--n-functions", "30"],
                 lambda: fvfviz.flow(s, "f", [0.3, 0.6], field="W", method="spectral",
                                     n_functions=30), ["fvf_flow_0", "fvf_flow_1"]),
        "lie_bracket": (["R", "W", *SMALL], lambda: fvfviz.lie_bracket(s, "R", "W", **nd),
                        ["lie_bracket", "lie_bracket_residual"]),
        "covariant_derivative": (["W", "R", *SMALL, "--name", "cd"],
                                 lambda: fvfviz.covariant_derivative(s, "W", "R", name="cd", **nd),
                                 ["cd"]),
        "transport": ([str(d / "t.vtp"), "--field", "W", "--correspondence",
                       str(d / "corr.txt"), *SMALL],
                      lambda: fvfviz.transport(s, t, "W", correspondence=corr, **nd),
                      ["transported", "transported_residual"]),
        "design": (["--direction", "5", "0.1", "0.2", "0.3", "--zero", "0", "--killing", "0.5",
                    *SMALL], lambda: fvfviz.design(s, directions=[(5, (0.1, 0.2, 0.3))],
                                                   zeros=[0], killing=0.5, **nd),
                   ["design", "design_residual"]),
        "symmetrize": (["z", "--field", "W", "--tol", "0.05", "--n-functions", "30"],
                       lambda: fvfviz.symmetrize(s, np.asarray(s.points[:, 2], float), field="W",
                                                 tol=0.05, n_functions=30),
                       ["symmetrized", "symmetrized_kernel_dim"]),
        "self_map": (["--rotation", "0", "0", "1", "--angle", "1.0", "--n-functions", "30"],
                     lambda: fvfviz.self_map(s, rotation_axis=[0, 0, 1], angle=1.0,
                                             n_functions=30),
                     ["self_map", "self_map_mean_distance", "self_map_orthogonality_error"]),
        "singularities": (["--field", "W"], lambda: fvfviz.singularities(s, "W"),
                          ["singularity_index", "singularity_index_total"]),
        "gradient": (["x", "--rotated"],
                     lambda: fvfviz.gradient(s, np.asarray(s.points[:, 0], float), rotated=True),
                     ["rotated_gradient"]),
        "hodge": (["--field", "W", "--name", "hw"], lambda: fvfviz.hodge(s, "W", name="hw"),
                  ["hw_u", "hw_v", "hw_gradient", "hw_cogradient", "hw_harmonic", "hw_energy"]),
        "topology": (["--field", "R", "--end-radius", "1.5"],
                     lambda: fvfviz.topology(s, "R", end_radius=1.5),
                     ["kind", "index", "eigenvalues", "eigenvalues_imag", "critical_point",
                      "end_kind", "index_total", "kind_counts"]),  # R has no saddles
    }


def _array(mesh: pv.PolyData, name: str) -> np.ndarray:
    for data in (mesh.point_data, mesh.cell_data, mesh.field_data):
        if name in data:
            return np.asarray(data[name])
    raise AssertionError(f"{name} is not in the output ({mesh.array_names})")


def test_every_cli_operation_has_an_equivalence_case(meshes) -> None:
    assert set(_cases(meshes)) == set(CLI_OPERATIONS)


@pytest.mark.parametrize("name", CLI_OPERATIONS)
def test_cli_gives_the_filters_arrays(name, meshes, tmp_path) -> None:
    """#27: the subcommand's .vtp holds the filter's arrays to 1e-10 relative (W lies outside
    the basis' span; a coordinate name stands for the coordinate function)."""
    argv, call, names = _cases(meshes)[name]
    out = tmp_path / "o.vtp"
    assert main(["-q", name, str(meshes["dir"] / "s.vtp"), *argv, "-o", str(out)]) == 0
    got, want = pv.read(out), call()
    for key in names:
        a, b = _array(got, key), _array(want, key)
        assert a.shape == b.shape and np.isfinite(b).all(), key
        assert np.linalg.norm(a - b) <= 1e-10 * max(np.linalg.norm(b), 1e-300), key
        assert np.linalg.norm(b) > 0 or key == "singularity_index_total", key


def _bad_cases(m: dict) -> dict[str, tuple[list[str], Any]]:
    """Per operation: one bad option on the command line, and the filter given the same."""
    import fvfviz

    s, t, corr, d = m["s"], m["t"], m["corr"], m["dir"]
    return {
        "akvf": (["--n-functions", "0"], lambda: fvfviz.akvf(s, n_functions=0)),
        "flow": (["--field", "W", "--time", "nan"],
                 lambda: fvfviz.flow(s, "f", float("nan"), field="W")),
        "lie_bracket": (["R", "W", "--n-basis-fields", "0"],
                        lambda: fvfviz.lie_bracket(s, "R", "W", n_basis_fields=0)),
        "covariant_derivative": (["R", "W", "--n-functions", "-3"],
                                 lambda: fvfviz.covariant_derivative(s, "R", "W", n_functions=-3)),
        "transport": ([str(d / "t.vtp"), "--field", "W", "--correspondence", str(d / "corr.txt"),
                       "--n-functions", "0"],
                      lambda: fvfviz.transport(s, t, "W", correspondence=corr, n_functions=0)),
        "design": (["--zero", "0", "--killing", "-1"],
                   lambda: fvfviz.design(s, zeros=[0], killing=-1.0)),
        "symmetrize": (["f", "--field", "W", "--tol", "1.5"],
                       lambda: fvfviz.symmetrize(s, "f", field="W", tol=1.5)),
        "self_map": (["--rotation", "0", "0", "1", "--angle", "inf"],
                     lambda: fvfviz.self_map(s, rotation_axis=[0, 0, 1], angle=float("inf"))),
        "singularities": (["--field", "W", "--name", ""],
                          lambda: fvfviz.singularities(s, "W", name="")),
        "gradient": (["x", "--name", ""], lambda: fvfviz.gradient(s, "f", name="")),
        "hodge": (["--field", "f"], lambda: fvfviz.hodge(s, "f")),  # a point array, not a field
        "topology": (["--field", "W", "--step", "0"], lambda: fvfviz.topology(s, "W", step=0.0)),
    }


@pytest.mark.parametrize("name", CLI_OPERATIONS)
def test_cli_refuses_what_the_filter_refuses(name, meshes, tmp_path, capsys) -> None:
    """#27: one bad option per operation: exit 2 and one line holding the filter's message."""
    assert set(_bad_cases(meshes)) == set(CLI_OPERATIONS)
    argv, call = _bad_cases(meshes)[name]
    with pytest.raises((ValueError, TypeError)) as exc:
        call()
    out = tmp_path / "o.vtp"
    assert main(["-q", name, str(meshes["dir"] / "s.vtp"), *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"fvfviz {name}: error: {exc.value}"]
    assert not out.exists()


def test_design_without_constraints_is_the_operations_refusal(meshes, capsys) -> None:
    assert main(["-q", "design", str(meshes["dir"] / "s.vtp"), *SMALL]) == 2
    assert "no constraints given" in capsys.readouterr().err


def test_flow_without_field_follows_the_first_akvf(meshes, tmp_path) -> None:
    """No --field: the first AKVF (computed first) is the field; x is the coordinate."""
    import fvfviz

    out = tmp_path / "o.vtp"
    assert main(["-q", "flow", str(meshes["dir"] / "s.vtp"), "--time", "0.5", "--method",
                 "trace", "--n-functions", "30", "-o", str(out)]) == 0
    got = pv.read(out)
    want = fvfviz.flow(fvfviz.akvf(meshes["s"], 1, n_functions=30), np.asarray(
        meshes["s"].points[:, 0], float), 0.5, field="akvf_0", method="trace", n_functions=30)
    assert np.allclose(got["fvf_flow"], want["fvf_flow"], rtol=0, atol=1e-10)
    assert np.abs(got["fvf_flow"] - meshes["s"].points[:, 0]).max() > 1e-3  # it moved


def _mount_tmpfs(where: Path, options: str) -> bool:
    import shutil
    import subprocess

    if os.geteuid() != 0 or not shutil.which("mount"):
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)],
                       capture_output=True)
    return r.returncode == 0


def _umount(where: Path) -> None:
    import subprocess

    subprocess.run(["umount", str(where)], capture_output=True, check=False)


@pytest.fixture
def full_disk(tmp_path):
    """A 64 KiB tmpfs (root only) holding a good out.vtp."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if not _mount_tmpfs(disk, "size=64k"):
        pytest.skip("mounting a tmpfs needs root")
    (disk / "out.vtp").write_bytes(b"GOOD")
    yield disk
    _umount(disk)


def test_full_disk_is_one_line_and_keeps_the_good_file(full_disk, tmp_path) -> None:
    """#29.1: -o on a full disk: exit 2 (VTK's file writer segfaulted, rc -11), one line saying
    no space is left, the existing file unchanged, no temporary or truncated file left."""
    import subprocess
    import sys

    big = pv.Sphere(theta_resolution=120, phi_resolution=120)  # ~1 MB of gradient
    big.save(tmp_path / "big.vtp")
    for name in ("out.vtp", "new.vtp"):
        p = subprocess.run([sys.executable, "-m", "fvfviz.cli", "-q", "gradient",
                            str(tmp_path / "big.vtp"), "x", "-o", str(full_disk / name)],
                           capture_output=True, text=True, timeout=300)
        err = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(err) == 1, (p.returncode, p.stderr[-2000:])
        assert err[0].startswith("fvfviz gradient: error: cannot write") and "no space" in err[0]
        assert sorted(os.listdir(full_disk)) == ["out.vtp"]
        assert (full_disk / "out.vtp").read_bytes() == b"GOOD"


@pytest.fixture
def read_only_dir(tmp_path):
    """A folder holding a good out.vtp that cannot be written: a tmpfs remounted read-only
    (root, whom permissions do not stop), else a folder without write permission."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() == 0:
        if not _mount_tmpfs(ro, "size=1m"):
            pytest.skip("cannot mount a tmpfs")
        (ro / "out.vtp").write_bytes(b"GOOD")
        if not _mount_tmpfs(ro, "remount,ro"):
            import subprocess

            subprocess.run(["mount", "-o", "remount,ro", str(ro)], check=True)
        yield ro
        _umount(ro)
    else:
        (ro / "out.vtp").write_bytes(b"GOOD")
        ro.chmod(0o555)
        yield ro
        ro.chmod(0o755)


def test_read_only_output_says_read_only(read_only_dir, capsys, monkeypatch) -> None:
    """#29.7: one line that says read-only (no VTK errors; the old CLI exited 0 after 24 lines
    of them), before any work; the existing file unchanged; a PNG too. write_mesh itself says
    read-only when it gets there."""
    import fvfviz.datasets
    from fvfviz.io import write_mesh

    load = fvfviz.datasets.load

    def boom(*a, **k):
        raise AssertionError("the mesh was read before the output was checked")

    monkeypatch.setattr(fvfviz.datasets, "load", boom)
    for argv in (["-o", str(read_only_dir / "out.vtp")],
                 ["--png", str(read_only_dir / "g.png"), "--window-size", "64", "48"]):
        assert main(["-q", "gradient", "default", "x", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "read-only" in err[0] and "cannot write" in err[0], err
        assert (read_only_dir / "out.vtp").read_bytes() == b"GOOD"
        assert sorted(os.listdir(read_only_dir)) == ["out.vtp"]
    with pytest.raises(OSError, match=r"cannot write .*out\.vtp: .* read-only .*unchanged"):
        write_mesh(load("default"), read_only_dir / "out.vtp")
    assert (read_only_dir / "out.vtp").read_bytes() == b"GOOD"


def test_failed_write_leaves_no_partial_file(tmp_path, monkeypatch) -> None:
    """A write that fails midway (the disk fills after half the bytes): the old file stays, the
    temporary is removed, the error names the file."""
    import builtins
    import errno

    from fvfviz.io import write_mesh

    target = tmp_path / "out.vtp"
    target.write_bytes(b"GOOD")
    real_open = builtins.open

    class Full:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()

        def write(self, data):
            self.fh.write(data[: len(data) // 2])
            raise OSError(errno.ENOSPC, "No space left on device")

    def opener(path, mode="r", *a, **k):
        fh = real_open(path, mode, *a, **k)
        return Full(fh) if "w" in mode and str(path).endswith(".vtp") else fh

    monkeypatch.setattr(builtins, "open", opener)
    with pytest.raises(OSError, match=r"cannot write .*out\.vtp: no space left .*unchanged"):
        write_mesh(datasets.sphere(2), target)
    monkeypatch.undo()
    assert target.read_bytes() == b"GOOD" and sorted(os.listdir(tmp_path)) == ["out.vtp"]
    write_mesh(datasets.sphere(2), target)  # and a write that succeeds replaces it
    assert pv.read(target).n_points == datasets.sphere(2).n_points


@pytest.mark.parametrize("size", [["0", "0"], ["640", "0"], ["-1", "480"]])
def test_window_size_must_be_positive(size, tmp_path, capsys, monkeypatch) -> None:
    """#29.7: --window-size 0 0 is refused at once (the mesh is not even read), one line."""
    import fvfviz.datasets

    def boom(*a, **k):
        raise AssertionError("the mesh was read before the arguments were checked")

    monkeypatch.setattr(fvfviz.datasets, "load", boom)
    assert main(["gradient", "default", "x", "--png", str(tmp_path / "g.png"), "--window-size",
                 *size]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"fvfviz gradient: error: --window-size must be two positive numbers of "
                   f"pixels (W H), got {' '.join(size)}."]


def test_repair_without_the_extra_does_not_suggest_repair(tmp_path, capsys, monkeypatch) -> None:
    """#29.11: `fvfviz repair --fill-holes` without pymeshlab names the extra, not --repair."""
    import sys

    datasets.sphere(2).save(tmp_path / "s.vtp")
    monkeypatch.setitem(sys.modules, "pymeshlab", None)  # import pymeshlab: ImportError
    assert main(["-q", "repair", str(tmp_path / "s.vtp"), "--fill-holes", "10", "-o",
                 str(tmp_path / "r.vtp")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'pip install "fvfviz[mesh]"' in err[0] and "--repair" not in err[0]
