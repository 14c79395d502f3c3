"""The Laplace–Beltrami eigenbasis object: saving, loading, its factor."""

from __future__ import annotations

import numpy as np

from fvfviz.core import (
    LBBasis,
    VectorFieldBasis,
    laplacian_eigenbasis,
    vector_field_basis,
)
from fvfviz.core.cache import SpaceCache


def test_save_load_roundtrip(tmp_path, sphere3) -> None:
    lb = laplacian_eigenbasis(sphere3, 5)
    lb.save(tmp_path / "lb.npz")
    lb2 = LBBasis.load(tmp_path / "lb.npz")
    assert np.array_equal(lb.evecs, lb2.evecs) and lb2.mesh_key == sphere3.key
    vb = vector_field_basis(sphere3, 4, lb=lb)
    vb.save(tmp_path / "vb.npz")
    vb2 = VectorFieldBasis.load(tmp_path / "vb.npz")
    assert np.array_equal(vb.fields, vb2.fields) and vb2.kind == "gradient"


def test_factor_is_dropped(torus_mesh) -> None:
    """The factor is kept only when asked for, survives truncation, and is neither saved nor
    held by the cache or by a space (it is freed once the harmonic fields are built)."""
    assert laplacian_eigenbasis(torus_mesh, 12).shifted_solve is None
    lb = laplacian_eigenbasis(torus_mesh, 12, keep_factor=True)
    assert lb.truncate(5).shifted_solve is lb.shifted_solve
    bare = lb.without_factor()
    assert bare.shifted_solve is None and bare.without_factor() is bare
    assert np.array_equal(bare.evecs, lb.evecs) and bare.mesh_key == lb.mesh_key
    cache = SpaceCache()
    space = cache.get(torus_mesh, n_functions=12, n_basis_fields=10, basis="gradient")
    assert space.lb.shifted_solve is None
    assert cache.lb(torus_mesh, 12).shifted_solve is None

