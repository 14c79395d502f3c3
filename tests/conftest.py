"""Shared fixtures: small synthetic meshes with known answers, and the shared real meshes."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz.core import TriMesh, shapes, validate_mesh

from ._fetching import shared_dir

#: ``../shared`` beside the repository (``$FVFVIZ_TEST_SHARED`` overrides it; it may be absent)
SHARED = shared_dir()
SHARED_MESHES = SHARED / "meshes"
#: the shared files the fetched models are (bit for bit): tests run them once, as models
SHIPPED_SOURCES = ("camel-gallop-01.off", "camel-gallop-03.off", "cat-00.off", "lion-00.off")
#: the shared meshes that are not shipped (empty without ../shared)
SHARED_NAMES = sorted(p.name for p in SHARED_MESHES.glob("*") if p.suffix in (".obj", ".off")
                      and p.name not in SHIPPED_SOURCES) if SHARED_MESHES.is_dir() else []


def real_mesh_names() -> list[str]:
    """Every real mesh a test can use: the models (``model:<name>``; the fetched ones skip without
    ``../shared``), then the shared meshes that are not models."""
    from fvfviz.datasets import MODELS

    return [f"model:{n}" for n in MODELS] + SHARED_NAMES


def real_mesh(name: str):
    """A name of :func:`real_mesh_names` as PyVista reads it (the PyVista layer is imported
    here, so core-only test runs never reach it)."""
    from fvfviz import datasets
    from fvfviz.io import read_mesh

    if name.startswith("model:"):
        return datasets.model(name.removeprefix("model:"))
    return read_mesh(SHARED_MESHES / name)


@pytest.fixture(scope="session")
def sphere3() -> TriMesh:
    return validate_mesh(*shapes.icosphere(3))


@pytest.fixture(scope="session")
def sphere4() -> TriMesh:
    return validate_mesh(*shapes.icosphere(4))


@pytest.fixture(scope="session")
def torus_mesh() -> TriMesh:
    return validate_mesh(*shapes.torus(48, 24))


@pytest.fixture(scope="session")
def bumpy_mesh() -> TriMesh:
    """A sphere with a smooth random bump: no symmetry, non-uniform triangles."""
    v, f = shapes.icosphere(3)
    rng = np.random.default_rng(1)
    c = rng.standard_normal((4, 3))
    bump = sum(0.1 * np.exp(-2.0 * np.sum((v - ci / np.linalg.norm(ci)) ** 2, 1)) for ci in c)
    return validate_mesh(v * (1 + bump)[:, None], f)


@pytest.fixture(scope="session")
def disk_mesh() -> TriMesh:
    """A flat square with boundary, slightly jittered (obtuse triangles included)."""
    v, f = shapes.grid(16, 16)
    rng = np.random.default_rng(2)
    inner = (v[:, 0] > 0) & (v[:, 0] < 1) & (v[:, 1] > 0) & (v[:, 1] < 1)
    v = v.copy()
    v[inner, :2] += rng.uniform(-0.02, 0.02, (int(inner.sum()), 2))
    return validate_mesh(v, f)


def rotation_field(mesh: TriMesh, axis: np.ndarray) -> np.ndarray:
    """The Killing field axis × p at face barycenters, projected on the faces."""
    from fvfviz.core import dec

    c = mesh.vertices[mesh.faces].mean(axis=1)
    V = np.cross(np.asarray(axis, float), c)
    return dec.tangent_part(mesh, V)[0]


def random_tangent_field(mesh: TriMesh, seed: int = 0) -> np.ndarray:
    from fvfviz.core import dec

    V = np.random.default_rng(seed).standard_normal((mesh.n_faces, 3))
    return dec.tangent_part(mesh, V)[0]


# headless rendering through EGL (no X server warning)
import os  # noqa: E402

if not os.environ.get("VTK_DEFAULT_OPENGL_WINDOW"):  # unset or empty (VTK crashes on "")
    os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"
