"""Meshes that need no download: synthetic shapes with known answers, and a few small real models
shipped in the package (``fvfviz/data``, origins and terms in its ``SOURCES.md``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from . import _bridge
from .core import shapes

__all__ = ["MODELS", "correspondence", "default_mesh", "ellipsoid", "load", "model",
           "shared_meshes", "sphere", "torus", "vase"]

_DATA = Path(__file__).resolve().parent / "data"

#: The real models shipped in the package, by name (see :func:`model`).
MODELS: dict[str, str] = {
    "spot": "Keenan Crane's cow, closed genus 0, near bilateral symmetry (CC0)",
    "bunny": "the Stanford bunny, decimated to 7016 vertices, with the scan's holes",
    "camel-gallop-01": "a camel in gallop, pose 1 (near-isometric to pose 3)",
    "camel-gallop-03": "the same camel, pose 3; correspondence to pose 1 shipped",
    "cat-00": "a TOSCA-style cat",
    "lion-00": "a TOSCA-style lion; correspondence to cat-00 shipped",
}
_MAPS = {("camel-gallop-03", "camel-gallop-01"), ("lion-00", "cat-00")}


def _poly(v: NDArray[np.float64], f: NDArray[np.int64]) -> pv.PolyData:
    return _bridge.polydata(v, f)


def sphere(subdivisions: int = 4, radius: float = 1.0) -> pv.PolyData:
    """Icosphere (``10·4^s + 2`` vertices): three Killing fields.

    Parameters
    ----------
    subdivisions : int, default: 4
        Icosphere level (``10·4^k + 2`` points).
    radius : float, default: 1.0
    """
    return _poly(*shapes.icosphere(subdivisions, radius=radius))


def torus(nu: int = 96, nv: int = 48, R: float = 1.0, r: float = 0.4) -> pv.PolyData:
    """Torus of revolution about z (genus 1): one Killing field, two harmonic fields.

    Parameters
    ----------
    nu, nv : int
        Points around the big and the small circle.
    R, r : float
        The two radii.
    """
    return _poly(*shapes.torus(nu, nv, R=R, r=r))


def ellipsoid(a: float = 1.0, c: float = 0.6, nu: int = 64, nz: int = 33) -> pv.PolyData:
    """Spheroid about z: one Killing field.

    Parameters
    ----------
    a, c : float
        Semi-axes (equatorial, polar).
    nu, nz : int
        Points around and along the axis.
    """
    return _poly(*shapes.ellipsoid(a, c, nu=nu, nz=nz))


def vase(nu: int = 64, nz: int = 41) -> pv.PolyData:
    """A closed surface of revolution with a varying profile: one Killing field.

    Parameters
    ----------
    nu, nz : int
        Points around and along the axis.
    """
    return _poly(*shapes.vase(nu=nu, nz=nz))


def default_mesh() -> pv.PolyData:
    """The embedded default of ``fvfviz demo`` and the CLI: the vase (2626 vertices)."""
    return vase()


def _npz(name: str) -> dict[str, NDArray]:
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; the shipped models are {sorted(MODELS)}.")
    with np.load(_DATA / f"{name}.npz") as data:
        return {k: data[k] for k in data.files}


def model(name: str) -> pv.PolyData:
    """A real model shipped in the package (no download), by name: one of :data:`MODELS`.

    The points and triangles are exactly those of the source file (vertex order kept, so
    :func:`correspondence` applies), except the decimated bunny; origins and terms are in
    ``fvfviz/data/SOURCES.md``. Some models carry the defects of their sources (the camel's
    pose 1 has non-manifold edges); the filters repair those losslessly, with a warning.

    Parameters
    ----------
    name : str
        One of :data:`MODELS`.

    Raises
    ------
    ValueError
        If ``name`` is not a shipped model.
    """
    d = _npz(name)
    return _poly(d["points"], d["faces"].astype(np.int64))


def correspondence(source: str, target: str) -> NDArray[np.int64]:
    """The shipped point-to-point map from model ``source`` to model ``target``, shape
    ``(n_source_points,)``: entry ``i`` is the target vertex matched to source vertex ``i``.

    Available: ``("camel-gallop-03", "camel-gallop-01")`` (smooth, near-isometric poses) and
    ``("lion-00", "cat-00")`` (different shapes; it reaches about half of the cat).
    Pass it to ``fvf_transport(..., correspondence=...)`` or as a coupling of
    :func:`fvfviz.joint_design`.

    Parameters
    ----------
    source, target : str
        Model names (:data:`MODELS`).
    """
    if (source, target) not in _MAPS:
        raise ValueError(f"no shipped correspondence from {source!r} to {target!r}; available: "
                         f"{sorted(_MAPS)}.")
    return _npz(source)[f"map_to_{target}"].astype(np.int64)


def load(path: str) -> pv.PolyData:
    """A mesh by file name; a shipped model by name (:data:`MODELS`, when no such file exists);
    or the embedded :func:`default_mesh` for ``"default"`` (or ``""``).

    Parameters
    ----------
    path : str
        A file, a model name, or ``"default"``.
    """
    from .io import read_mesh

    name = path.strip()
    if name in ("", "default"):
        return default_mesh()
    if name in MODELS and not Path(path).exists():
        return model(name)
    return read_mesh(path)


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
