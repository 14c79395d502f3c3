"""Meshes that need no download: synthetic shapes with known answers and meshes shipped in
dependency wheels (PyVista's examples, pymeshlab's sample meshes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from .core import shapes

__all__ = ["default_mesh", "ellipsoid", "load", "pymeshlab_sample", "shared_meshes", "sphere", "torus",
           "vase"]


def _poly(v: NDArray[np.float64], f: NDArray[np.int64]) -> pv.PolyData:
    return pv.PolyData(v, faces=np.hstack([np.full((len(f), 1), 3), f]).ravel())


def sphere(subdivisions: int = 4, radius: float = 1.0) -> pv.PolyData:
    """Icosphere (``10·4^s + 2`` vertices): three Killing fields."""
    return _poly(*shapes.icosphere(subdivisions, radius=radius))


def torus(nu: int = 96, nv: int = 48, R: float = 1.0, r: float = 0.4) -> pv.PolyData:
    """Torus of revolution about z (genus 1): one Killing field, two harmonic fields."""
    return _poly(*shapes.torus(nu, nv, R=R, r=r))


def ellipsoid(a: float = 1.0, c: float = 0.6, nu: int = 64, nz: int = 33) -> pv.PolyData:
    """Spheroid about z: one Killing field."""
    return _poly(*shapes.ellipsoid(a, c, nu=nu, nz=nz))


def vase(nu: int = 64, nz: int = 41) -> pv.PolyData:
    """A closed surface of revolution with a varying profile: one Killing field."""
    return _poly(*shapes.vase(nu=nu, nz=nz))


def default_mesh() -> pv.PolyData:
    """The embedded default of ``fvfviz demo`` and the CLI: the vase (2626 vertices)."""
    return vase()


def load(path: str) -> pv.PolyData:
    """A mesh by file name, or the embedded :func:`default_mesh` for ``"default"`` (or ``""``)."""
    from .io import read_mesh

    return default_mesh() if path.strip() in ("", "default") else read_mesh(path)


def pymeshlab_sample(name: str = "bunny10k_textured.obj") -> Path:
    """Path of a mesh shipped in the pymeshlab wheel (``bunny.obj``, ``bunny10k_textured.obj``,
    ``cow.obj``, ``airplane.obj``, ``bone.ply``, ...)."""
    import pymeshlab

    folder = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes"
    p = folder / name
    if not p.is_file():
        have = sorted(x.name for x in folder.glob("*.*")) if folder.is_dir() else []
        raise FileNotFoundError(f"pymeshlab ships no sample mesh {name!r}; it has {have}.")
    return p


def shared_meshes() -> Path | None:
    """The folder of the project's shared real meshes, if this machine has it.

    ``$FVFVIZ_SHARED_MESHES`` if set, else ``shared/meshes`` beside the source checkout that
    fvfviz is imported from (as laid out for development and CI); ``None`` when absent (an
    installed wheel): callers fall back to synthetic shapes.
    """
    import os

    env = os.environ.get("FVFVIZ_SHARED_MESHES")
    candidates = [Path(env)] if env else []
    candidates.append(Path(__file__).resolve().parents[2] / "shared" / "meshes")
    return next((c for c in candidates if c.is_dir()), None)
