"""#27: a batch step gives the PyVista filter's arrays, for every operation that is a batch step,
on two meshes (a bumpy icosphere whose field W lies outside the basis' span, and the seamed
vase), to 1e-10 relative; and a bad option is refused with the filter's own message. (The CLI's
and the plugin's equivalence tests are in test_cli.py and test_paraview.py.)

Both sides run with one BLAS thread (the batch's workers are capped to one per core): the
operator tensor's float32 products summed in another order differ by ~1e-7."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("distributed")

import pyvista as pv
from threadpoolctl import threadpool_limits

import fvfviz
from fvfviz import datasets, ops
from fvfviz.batching import _filters
from fvfviz.core import dec, shapes

SIZES = {"n_functions": 30, "n_basis_fields": 30}

#: The chain: each operation that is a batch step once, reading arrays the mesh holds (W: the
#: tangent part of a constant direction, outside the basis' span; R: a rotation; f: a function).
CHAIN: list[dict[str, Any]] = [
    {"filter": "akvf", "n_fields": 2, **SIZES},
    {"filter": "flow", "f": "f", "t": [0.3, 0.6], "field": "W", "method": "spectral",
     "n_functions": 30},
    {"filter": "lie_bracket", "a": "R", "b": "W", **SIZES},
    {"filter": "covariant_derivative", "a": "W", "b": "R", "name": "cd", **SIZES},
    {"filter": "design", "directions": [[5, [0.1, 0.2, 0.3]]], "zeros": [0], "killing": 0.5,
     **SIZES},
    {"filter": "symmetrize", "f": "f", "field": "W", "tol": 0.05, "n_functions": 30},
    {"filter": "self_map", "rotation_axis": [0.0, 0.0, 1.0], "angle": 1.0, "n_functions": 30},
    {"filter": "singularities", "field": "W"},
    {"filter": "gradient", "f": "f", "rotated": True},
    {"filter": "hodge", "field": "W"},
]


def _with_fields(mesh: pv.PolyData) -> pv.PolyData:
    mesh = mesh.copy()
    core = fvfviz.core_mesh(mesh)
    n = dec.face_normals(core.tri)
    d = np.array([0.3, -0.5, 0.8])
    mesh.cell_data["W"] = core.cell_vectors(d - (n @ d)[:, None] * n)
    c = core.tri.vertices[core.tri.faces].mean(axis=1)
    mesh.cell_data["R"] = core.cell_vectors(dec.tangent_part(core.tri, np.cross([0, 0, 1.0], c))[0])
    mesh.point_data["f"] = np.sin(2 * mesh.points[:, 0]) + mesh.points[:, 2]
    return mesh


@pytest.fixture(scope="module")
def meshes(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("frontends")
    v, f = shapes.icosphere(3)
    rng = np.random.default_rng(5)
    bumpy = fvfviz.filters._bridge.polydata(v * (1 + 0.05 * rng.standard_normal(len(v)))[:, None],
                                            f)
    paths = {}
    for name, mesh in (("bumpy", bumpy), ("vase", datasets.vase())):
        paths[name] = d / f"{name}.vtp"
        _with_fields(mesh).save(paths[name])
    return paths


def test_the_chain_covers_every_batch_operation() -> None:
    steps = set(_filters())
    batchable = {n for n, op in ops.OPERATIONS.items() if op.spec.surfaces == ("mesh",)}
    assert batchable <= steps
    # an operation that makes a new point and line set ends a chain: checked on its own below
    arrays = {n for n in batchable if not ops.get(n).spec.makes_geometry}
    assert {s["filter"] for s in CHAIN} == arrays
    assert batchable - arrays == {"topology"}


def test_batch_topology_step_gives_the_filters_point_and_line_set(meshes, tmp_path) -> None:
    step = {"filter": "topology", "field": "R"}
    res = fvfviz.batch([meshes["bumpy"]], [step], tmp_path / "out", n_workers=1, cache=False)
    assert res.n_done == 1, res.failed
    got = pv.read(tmp_path / "out" / "bumpy.vtp")
    ref = fvfviz.topology(pv.read(meshes["bumpy"]), "R")
    assert got.n_points == ref.n_points > 0 and got.n_cells == ref.n_cells
    assert np.allclose(got.points, ref.points, rtol=0, atol=1e-12 * ref.length)
    for key in ref.point_data:
        assert np.array_equal(np.asarray(got.point_data[key]), np.asarray(ref.point_data[key]))


def test_batch_steps_give_the_filters_arrays(meshes, tmp_path) -> None:
    res = fvfviz.batch(list(meshes.values()), CHAIN, tmp_path / "out", n_workers=1,
                       blas_threads=1, cache=False)
    assert res.n_done == len(meshes), res.failed
    for name, path in meshes.items():
        got = pv.read(tmp_path / "out" / f"{name}.vtp")
        mesh = pv.read(path)
        with threadpool_limits(1):
            for step in CHAIN:
                opts = {k: v for k, v in step.items() if k != "filter"}
                mesh = getattr(fvfviz, step["filter"])(mesh, **opts)
        compared = 0
        for data, ref in ((got.point_data, mesh.point_data), (got.cell_data, mesh.cell_data),
                          (got.field_data, mesh.field_data)):
            for key in ref:
                b = np.asarray(ref[key])
                a = np.asarray(data[key])
                if b.dtype.kind in "US":
                    assert a.tolist() == b.tolist(), (name, key)
                    continue
                assert a.shape == b.shape, (name, key)
                scale = max(float(np.linalg.norm(b)), 1e-300)
                assert np.linalg.norm(a - b) <= 1e-10 * scale, (name, key)
                compared += 1
        assert compared >= 25, compared


def test_batch_refuses_what_the_filter_refuses(meshes, tmp_path) -> None:
    bad = [({"filter": "akvf", "n_fields": 0}, lambda m: fvfviz.akvf(m, 0)),
           ({"filter": "symmetrize", "f": "f", "tol": 1.5},
            lambda m: fvfviz.symmetrize(m, "f", tol=1.5)),
           ({"filter": "hodge", "name": ""}, lambda m: fvfviz.hodge(m, name=""))]
    mesh = pv.read(meshes["vase"])
    for step, call in bad:
        with pytest.raises((ValueError, TypeError)) as exc:
            call(mesh)
        with pytest.raises(ValueError) as batch_exc:
            fvfviz.batch([meshes["vase"]], [step], tmp_path / "o")
        assert str(exc.value) in str(batch_exc.value)
    assert not (tmp_path / "o").exists()  # refused before any work
