"""fvfviz.ops: the specs, their checks, the operations against known answers, and every front
end's agreement with the specs (signatures, docs, README)."""

from __future__ import annotations

import importlib.util
import inspect
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from fvfviz import ops
from fvfviz.core import dec, shapes
from fvfviz.core.surface import Surface, surface_from_triangles
from fvfviz.ops.spec import Option

ROOT = Path(__file__).resolve().parents[1]
HAS_PYVISTA = importlib.util.find_spec("pyvista") is not None


def surface_of(v: np.ndarray, f: np.ndarray) -> Surface:
    s, _ = surface_from_triangles(v, f, np.arange(len(f)), n_cells=len(f))
    return s


@pytest.fixture(scope="module")
def sphere() -> Surface:
    return surface_of(*shapes.icosphere(3))


def centers(s: Surface) -> np.ndarray:
    return s.tri.vertices[s.tri.faces].mean(axis=1)


def rotation(s: Surface, axis: tuple[float, float, float]) -> np.ndarray:
    return dec.tangent_part(s.tri, np.cross(np.asarray(axis, float), centers(s)))[0]


# -- the specs ---------------------------------------------------------------------------------

def test_ops_import_neither_pyvista_nor_vtk() -> None:
    code = ("import sys, fvfviz.ops; bad = [m for m in sys.modules if m.split('.')[0] in "
            "('pyvista', 'vtk', 'vtkmodules')]; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


@pytest.mark.parametrize("option, value, expected", [
    (Option("n", "int", 1, "", minimum=1), np.int64(3), 3),
    (Option("x", "float", 1.0, ""), 2, 2.0),
    (Option("t", "floats", None, ""), 0.5, 0.5),
    (Option("s", "str", "a", "", choices=("a", "b")), "b", "b"),
    (Option("b", "bool", False, ""), np.True_, True),
])
def test_option_accepts_and_normalizes(option: Option, value: object, expected: object) -> None:
    out = option.check(value)
    assert out == expected and type(out) is type(expected)


def test_option_floats_and_vectors_become_arrays() -> None:
    t = Option("t", "floats", None, "").check([0, 0.5, 1])
    assert isinstance(t, np.ndarray) and t.tolist() == [0.0, 0.5, 1.0]
    n = Option("n", "vector3", None, "", optional=True).check((0, 0, 1))
    assert n.tolist() == [0.0, 0.0, 1.0]


@pytest.mark.parametrize("option, value, exc, fragment", [
    (Option("n", "int", 1, "", minimum=1), 0, ValueError, "n must be >= 1, got 0"),
    (Option("n", "int", 1, ""), 1.5, TypeError, "n must be an int"),
    (Option("n", "int", 1, ""), True, TypeError, "n must be an int"),
    (Option("x", "float", 1.0, ""), "1", TypeError, "x must be a real number"),
    (Option("x", "float", 1.0, ""), float("nan"), ValueError, "x must be finite"),
    (Option("x", "float", 1.0, "", minimum=0, minimum_exclusive=True), 0.0, ValueError, "> 0"),
    (Option("x", "float", 1.0, "", maximum=1), 2.0, ValueError, "x must be <= 1"),
    (Option("s", "str", "a", "", choices=("a", "b", "c")), "d", ValueError,
     "s must be 'a', 'b' or 'c', got 'd'"),
    (Option("s", "str", "a", ""), 3, TypeError, "s must be a string"),
    (Option("t", "floats", None, ""), [], ValueError, "non-empty"),
    (Option("t", "floats", None, ""), [1, "2"], TypeError, "t must be a real number, got str"),
    (Option("t", "floats", None, ""), None, TypeError, "t must not be None"),
    (Option("v", "vector3", None, "", optional=True), (1, 2), ValueError, "three numbers"),
])
def test_option_refuses_with_its_name(option: Option, value: object, exc: type,
                                      fragment: str) -> None:
    with pytest.raises(exc, match=re.escape(fragment)):
        option.check(value)


def test_unknown_options_are_named_with_the_known_ones() -> None:
    with pytest.raises(TypeError, match=r"unknown option.*n_feilds.*its options: n_fields"):
        ops.get("akvf").spec.check_options({"n_feilds": 2})


def test_every_spec_is_well_formed() -> None:
    names = set()
    for name, op in ops.OPERATIONS.items():
        s = op.spec
        assert s.name == name and s.summary.endswith(".") and s.label.startswith("FVF ")
        for o in s.options:  # each default passes its own check
            o.check(o.default) if o.default is not None or o.optional else None
            assert o.help, (name, o.name)
        own = [o.name for o in s.options] + [i.name for i in s.inputs]
        assert len(own) == len(set(own)), name
        assert set(s.positional) <= set(own), name
        assert s.uses_space == ("n_basis_fields" in own), name
        names |= {name, *s.aliases}
    assert len(names) == sum(1 + len(op.spec.aliases) for op in ops.OPERATIONS.values())
    assert ops.get("bracket") is ops.get("lie_bracket")
    with pytest.raises(KeyError, match="the operations: akvf"):
        ops.get("curl")


# -- operations against known answers ------------------------------------------------------------

def test_akvf_of_the_sphere_spans_the_rotations(sphere: Surface) -> None:
    out = ops.run("akvf", sphere, options={"n_fields": 4, "n_functions": 40,
                                           "n_basis_fields": 40})
    F = np.stack([sphere.face_vectors(out.cell_data[f"akvf_{k}"]).ravel() for k in range(3)])
    a = dec.face_areas(sphere.tri)
    w = np.repeat(a, 3)
    for axis in np.eye(3):
        r = rotation(sphere, axis).ravel()
        # area-weighted projection of the rotation on the three fields' span
        G = (F * w) @ F.T
        c = np.linalg.solve(G, (F * w) @ r)
        share = float(c @ G @ c) / float(r @ (w * r))
        assert share > 0.99
    res = out.field_data["akvf_residuals"]
    assert res[2] < 0.05 and res[3] > 5 * res[2]  # exactly three Killing fields
    assert out.active_vectors == "akvf_0"


def test_akvf_refuses_more_fields_than_the_basis(sphere: Surface) -> None:
    with pytest.raises(ValueError, match="n_fields=12 exceeds the basis size 10"):
        ops.run("akvf", sphere, options={"n_fields": 12, "n_functions": 20,
                                         "n_basis_fields": 10})


def test_basis_larger_than_the_mesh_warns() -> None:
    small = surface_of(*shapes.icosphere(1))  # 42 vertices
    with pytest.warns(ops.BasisSizeWarning, match="n_functions=100 is more than the mesh's 42"):
        out = ops.run("akvf", small, options={"n_basis_fields": 8})
    assert out.field_data["fvf_n_functions"][0] == 42


def test_flow_of_the_zero_field_is_the_identity(sphere: Surface) -> None:
    x = np.sin(3 * sphere.tri.vertices[:, 0])
    zero = np.zeros((sphere.n_cells, 3))
    for method in ("auto", "trace", "spectral", "hat"):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no RuntimeWarning, no accuracy warning
            out = ops.run("flow", sphere, {"f": x, "field": zero}, {"t": [0.5, 2.0],
                                                                      "method": method})
        assert np.array_equal(out.point_data["fvf_flow_1"], x)
        assert out.field_data["fvf_flow_method"] == ["identity"]


def test_flow_along_a_rotation_turns_the_function(sphere: Surface) -> None:
    """f ∘ Φ^t for the rotation about z (unit angular speed): x ∘ Φ^{π/2} = -y."""
    v = sphere.tri.vertices
    V = sphere.cell_vectors(rotation(sphere, (0.0, 0.0, 1.0)))
    for method in ("trace", "auto"):
        out = ops.run("flow", sphere, {"f": v[:, 0], "field": V},
                      {"t": np.pi / 2, "method": method, "n_functions": 30})
        # piecewise-constant field and linear interpolation on 642 vertices: a few % of the range
        err = np.sqrt(np.mean((out.point_data["fvf_flow"] + v[:, 1]) ** 2))
        assert err < 0.03, (method, err)
        wrong = np.abs(out.point_data["fvf_flow"] - v[:, 1]).max()  # the other sense
        assert wrong > 1.0
    assert out.field_data["fvf_flow_method"] == ["spectral"]  # auto: a Killing field


def test_design_refuses_fractional_ids_and_points_off_the_surface(sphere: Surface) -> None:
    with pytest.raises(ValueError, match="whole number"):
        ops.run("design", sphere, options={"directions": [(1.5, [1.0, 0, 0])],
                                           "n_functions": 20, "n_basis_fields": 20})
    with pytest.raises(ValueError, match=r"zero at \[100.0, 100.0, 100.0\] is .* from the surface"):
        ops.run("design", sphere, options={"zeros": [(100.0, 100.0, 100.0)],
                                           "n_functions": 20, "n_basis_fields": 20})


def test_singularities_of_a_zero_field_are_refused(sphere: Surface) -> None:
    with pytest.raises(ValueError, match="zero on every face"):
        ops.run("singularities", sphere, {"field": np.zeros((sphere.n_cells, 3))})


def test_singularities_of_a_rotation(sphere: Surface) -> None:
    V = sphere.cell_vectors(rotation(sphere, (0.0, 0.0, 1.0)))
    out = ops.run("singularities", sphere, {"field": V})
    pts = out.field_data["singularity_index_points"]
    assert out.field_data["singularity_index_total"][0] == 2
    assert np.allclose(np.abs(sphere.tri.vertices[pts, 2]), 1.0)  # the two poles


def test_inputs_are_checked_by_shape_and_presence(sphere: Surface) -> None:
    with pytest.raises(TypeError, match="needs the input 'f'"):
        ops.run("gradient", sphere)
    with pytest.raises(ValueError, match=r"cell vectors of shape .* It looks like point data"):
        ops.run("singularities", sphere, {"field": np.ones((sphere.n_points, 3))})
    with pytest.raises(TypeError, match="unknown input"):
        ops.run("gradient", sphere, {"f": np.zeros(sphere.n_points), "g": 1})
    with pytest.raises(TypeError, match="no field given"):
        ops.run("singularities", sphere)
    with pytest.raises(TypeError, match=r"takes 2 surface\(s\) \(mesh, target\), got 1"):
        ops.run("transport", sphere, {"correspondence": np.arange(sphere.n_points)})
    with pytest.raises(TypeError, match=r"takes fvfviz\.core\.surface\.Surface objects"):
        ops.run("akvf", [sphere.tri])


# -- the front ends agree with the specs -----------------------------------------------------------

#: the parameters every filter adds to its operation's
FILTER_EXTRAS = {"inplace", "cache", "progress_bar"}


@pytest.mark.skipif(not HAS_PYVISTA, reason="the PyVista layer is not installed")
@pytest.mark.parametrize("name", list(ops.OPERATIONS))
def test_filter_signature_and_docs_follow_the_spec(name: str) -> None:
    from fvfviz import filters

    spec = ops.get(name).spec
    func = getattr(filters, name)
    params = list(inspect.signature(func).parameters.values())
    surfaces, rest = params[:len(spec.surfaces)], params[len(spec.surfaces):]
    assert [p.name for p in surfaces] == list(spec.surfaces)
    positional = [p.name for p in rest if p.kind is p.POSITIONAL_OR_KEYWORD]
    assert positional == [*spec.positional, *[i.name for i in spec.inputs
                                               if i.name not in spec.positional
                                               and i.kind != "point_ids"]][:len(positional)]
    assert positional[:len(spec.positional)] == list(spec.positional)
    own = {p.name: p for p in rest if p.name not in FILTER_EXTRAS}
    assert set(own) == {o.name for o in spec.options} | {i.name for i in spec.inputs}
    for o in spec.options:
        default = own[o.name].default
        if default is not inspect.Parameter.empty:
            assert default == o.default or (o.kind == "object" and not default
                                            and not o.default), (name, o.name)
    doc = func.__doc__ or ""
    params_doc = doc.split("Parameters\n    ----------")[1].split("Returns\n")[0]
    for p in own:
        assert re.search(rf"\b{p}\b", params_doc), f"{name}: {p} is not documented"
    if spec.surfaces[0] == "mesh":
        from fvfviz._accessors import REGISTERED
        assert REGISTERED[f"fvf_{name}"] is func


@pytest.mark.skipif(not HAS_PYVISTA, reason="the PyVista layer is not installed")
def test_readme_table_is_generated_from_the_specs() -> None:
    from fvfviz.ops._docs import README_END, README_START, readme_table

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text[text.index(README_START):text.index(README_END) + len(README_END)]
    assert block == readme_table(), "run python -m fvfviz.ops._docs readme and paste it"
    api = (ROOT / "docs" / "api.rst").read_text(encoding="utf-8")
    assert "automodule:: fvfviz.ops" in api
    members = re.search(r"automodule:: fvfviz.filters\n   :members: (.*?)\n\n", api, re.S)
    assert members is not None
    assert set(ops.OPERATIONS) <= {m.strip() for m in members.group(1).split(",")}


def test_a_flow_across_the_mesh_many_times_warns_before_it_starts() -> None:
    """#29.8: t is in the field's own units; a unit-speed rotation of the unit sphere for
    t = 100 moves points 100 radians (about 29 diagonals; 28 at the face centres): warned, with
    the t of one diagonal. The same distance in other units (1000 V for 2e-3) is not."""
    s = surface_of(*shapes.icosphere(2))
    V = s.cell_vectors(rotation(s, (0.0, 0.0, 1.0)))
    x = s.tri.vertices[:, 0]
    with pytest.warns(ops.FlowCostWarning, match=r"about 2[89] times the mesh's diagonal .* t = 3\.[45]"):
        ops.run("flow", s, {"f": x, "field": V}, {"t": 100.0, "method": "trace"})
    with warnings.catch_warnings():
        warnings.simplefilter("error", ops.FlowCostWarning)
        ops.run("flow", s, {"f": x, "field": 1e3 * V}, {"t": 2e-3, "method": "trace"})
