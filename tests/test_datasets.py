"""The real models shipped in the package (fvfviz/data): loadable offline, the documented sizes
and topology, exactly the source files' geometry, and correspondences that are real maps."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import fvfviz
from fvfviz import datasets
from fvfviz.core import laplacian_eigenbasis, validate_mesh
from fvfviz.core.maps import map_quality

from .conftest import SHARED_MESHES

SIZES = {"spot": (2930, 5856), "bunny": (7016, 13889), "camel-gallop-01": (4999, 10000),
         "camel-gallop-03": (5002, 10000), "cat-00": (7207, 14410), "lion-00": (5000, 9996)}


@pytest.mark.parametrize("name", sorted(SIZES))
def test_models_load_with_documented_sizes(name: str) -> None:
    m = datasets.model(name)
    assert (m.n_points, m.n_cells) == SIZES[name] and m.is_all_triangles
    assert np.isfinite(np.asarray(m.points)).all()


def test_topology_facts() -> None:
    """spot is a closed sphere (χ = 2); the bunny keeps the scan's holes (boundary loops)."""
    spot = datasets.model("spot")
    tri = validate_mesh(np.asarray(spot.points), spot.regular_faces)
    assert tri.is_closed and tri.n_components == 1 and tri.euler_characteristic == 2
    bunny = datasets.model("bunny")
    tri = validate_mesh(np.asarray(bunny.points), bunny.regular_faces)
    assert not tri.is_closed and tri.n_components == 1 and len(tri.boundary_counts) == 1
    assert bunny.extract_feature_edges(boundary_edges=True, feature_edges=False,
                                       manifold_edges=False, non_manifold_edges=False).n_cells > 20


@pytest.mark.skipif(not SHARED_MESHES.is_dir(), reason="../shared/meshes is absent")
@pytest.mark.parametrize("name, source", [("spot", "spot.obj"), ("cat-00", "cat-00.off"),
                                          ("camel-gallop-03", "camel-gallop-03.off")])
def test_geometry_is_the_source_files(name: str, source: str) -> None:
    from fvfviz.io import read_mesh

    ref = read_mesh(SHARED_MESHES / source)
    if source.endswith(".obj"):
        ref = ref.clean()
    m = datasets.model(name)
    assert np.array_equal(np.asarray(m.points), np.asarray(ref.points, np.float64))
    assert np.array_equal(m.regular_faces, ref.triangulate().regular_faces)


@pytest.mark.parametrize("pair, max_distortion, min_coverage", [
    (("camel-gallop-03", "camel-gallop-01"), 2.0, 0.7), (("lion-00", "cat-00"), 4.0, 0.3)])
def test_correspondences_are_real_maps(pair, max_distortion, min_coverage) -> None:
    """A vertex map per source point into the target, smooth enough (the Rayleigh quotients of
    pulled-back eigenfunctions stay near 1, a random map gives far more) and covering."""
    src, tgt = (datasets.model(n) for n in pair)
    p2p = datasets.correspondence(*pair)
    assert p2p.shape == (src.n_points,) and p2p.min() >= 0 and p2p.max() < tgt.n_points
    # camel-01's duplicate faces and pinch vertices: the filters' lossless fixes, user numbering
    # mapped to the core's vertices
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fvfviz.MeshFixWarning)
        s_core, t_core = fvfviz.core_mesh(src), fvfviz.core_mesh(tgt)
    s_tri, t_tri = s_core.tri, t_core.tri
    p2p = t_core.point_to_vertex[p2p[s_core.vertex_to_point]]
    lb = laplacian_eigenbasis(t_tri, 30)
    q = map_quality(s_tri, lb, p2p)
    rnd = map_quality(s_tri, lb, np.random.default_rng(0).integers(0, t_tri.n_vertices,
                                                                   s_tri.n_vertices))
    assert q.distortion < max_distortion < rnd.distortion
    assert q.coverage > min_coverage


def test_unknown_names_and_load() -> None:
    with pytest.raises(ValueError, match="shipped models"):
        datasets.model("dragon")
    with pytest.raises(ValueError, match="available"):
        datasets.correspondence("camel-gallop-01", "camel-gallop-03")
    assert datasets.load("spot").n_points == 2930
