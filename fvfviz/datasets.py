"""Meshes to work on: synthetic shapes with known answers, and a few real models.

The real models (:data:`MODELS`) are of two kinds. :data:`SHIPPED_MODELS` (``spot``, CC0) are in
the package (``fvfviz/data``). :data:`FETCHED_MODELS` carry research-use terms that do not allow
redistribution in a wheel: their original files are downloaded on first use (or taken from
``$FVFVIZ_DATA_DIR``, a local directory of the original files), checked by SHA-256 and processed
into a cache (``$FVFVIZ_DATA_CACHE``, default ``~/.cache/fvfviz``), the same way the shipped ones
were made (``fvfviz/data/make.py``). Offline, a model not yet in the cache raises
:class:`ModelUnavailableError`, whose message says how to provide its files by hand. Origins,
URLs, checksums and terms: ``fvfviz/data/SOURCES.md``.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pyvista as pv
from numpy.typing import NDArray

from . import _bridge
from ._fetch import ModelChecksumError, ModelUnavailableError, cache_dir, fetch_sources
from .core import shapes
from .core.cache import atomic_path
from .data import registry

__all__ = ["FETCHED_MODELS", "MODELS", "SHIPPED_MODELS", "ModelChecksumError",
           "ModelUnavailableError", "cache_dir", "correspondence", "default_mesh", "ellipsoid",
           "fetch", "load", "model", "shared_meshes", "sphere", "torus", "vase"]

_DATA = Path(__file__).resolve().parent / "data"
#: the registry entries (tests add synthetic models here, with :data:`MODELS`)
_REGISTRY: dict[str, registry.Model] = dict(registry.MODELS)

#: The real models, by name, each with one line saying what it is and whether it is shipped or
#: fetched on first use (see :func:`model`).
MODELS: dict[str, str] = {name: m.description for name, m in _REGISTRY.items()}
#: The models shipped in the package (terms that allow redistribution).
SHIPPED_MODELS: tuple[str, ...] = tuple(n for n, m in _REGISTRY.items() if m.shipped)
#: The models fetched on first use into the cache (research-use terms).
FETCHED_MODELS: tuple[str, ...] = tuple(n for n, m in _REGISTRY.items() if not m.shipped)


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


def _entry(name: str) -> registry.Model:
    if name not in MODELS or name not in _REGISTRY:
        raise ValueError(f"unknown model {name!r}; the models are {sorted(MODELS)} "
                         f"(shipped: {list(SHIPPED_MODELS)}; the others are fetched on first use).")
    return _REGISTRY[name]


def _stamp(entry: registry.Model) -> NDArray[np.str_]:
    """What a cached ``.npz`` was built from: the build version and each source's checksum."""
    from .data.make import BUILD_VERSION

    return np.array([f"build {BUILD_VERSION}", *(f"{s.filename} {s.sha256}" for s in entry.sources)])


def _read_npz(path: Path) -> dict[str, NDArray]:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _cached(path: Path, stamp: NDArray[np.str_]) -> dict[str, NDArray] | None:
    """The cached arrays if ``path`` holds a complete build of the current sources, else None."""
    if not path.is_file():
        return None
    try:
        arrays = _read_npz(path)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None  # damaged: rebuilt
    if not np.array_equal(arrays.pop("_sources", np.array([])), stamp):
        return None  # built from other sources or by another build version
    return arrays


def _save_atomically(path: Path, arrays: dict[str, NDArray]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, allow_pickle=False, **arrays)


def _fetched(name: str, entry: registry.Model) -> dict[str, NDArray]:
    cache = cache_dir()
    path = cache / "models" / f"{name}.npz"
    stamp = _stamp(entry)
    arrays = _cached(path, stamp)
    if arrays is not None:
        return arrays
    from .data.make import build

    mesh_path, *map_paths = fetch_sources(name, entry.sources, cache=cache)
    targets = sorted(entry.maps)
    arrays = build(entry, mesh_path, dict(zip(targets, map_paths, strict=True)))
    _save_atomically(path, {**arrays, "_sources": stamp})
    return arrays


def _npz(name: str) -> dict[str, NDArray]:
    entry = _entry(name)
    if entry.shipped:
        return _read_npz(_DATA / f"{name}.npz")
    return _fetched(name, entry)


def fetch(*names: str) -> dict[str, Path]:
    """Download (or take from ``$FVFVIZ_DATA_DIR``), check and process fetched models into the
    cache now, e.g. before going offline.

    Parameters
    ----------
    *names : str
        Models of :data:`FETCHED_MODELS`; none: all of them.

    Returns
    -------
    dict
        The cached ``.npz`` of each model, by name.

    Raises
    ------
    ModelUnavailableError
        If a model's files can be neither found locally nor downloaded.
    ModelChecksumError
        If a file is not the registered original (SHA-256).
    """
    out: dict[str, Path] = {}
    for name in names or FETCHED_MODELS:
        entry = _entry(name)
        if entry.shipped:
            raise ValueError(f"model {name!r} is shipped in the package: nothing to fetch; the "
                             f"fetched models are {list(FETCHED_MODELS)}.")
        _fetched(name, entry)
        out[name] = cache_dir() / "models" / f"{name}.npz"
    return out


def model(name: str) -> pv.PolyData:
    """A real model by name: one of :data:`MODELS`.

    :data:`SHIPPED_MODELS` load from the package; :data:`FETCHED_MODELS` are downloaded on first
    use (or taken from ``$FVFVIZ_DATA_DIR``), checked by SHA-256 and kept in the cache
    (:func:`cache_dir`). The points and triangles are exactly those of the source file (vertex
    order kept, so :func:`correspondence` applies; OBJ seam duplicates merged), except the
    decimated bunny; origins, URLs and terms are in ``fvfviz/data/SOURCES.md``. Some models carry
    the defects of their sources (the camel's pose 1 has non-manifold edges); the filters repair
    those losslessly, with a warning.

    Parameters
    ----------
    name : str
        One of :data:`MODELS`.

    Raises
    ------
    ValueError
        If ``name`` is not a model.
    ModelUnavailableError
        If a fetched model is not in the cache and cannot be downloaded (offline): the message
        names the URL, the cache directory and how to provide the files by hand.
    ModelChecksumError
        If a fetched model's file is not the registered original (nothing kept in the cache).
    """
    d = _npz(name)
    return _poly(d["points"], d["faces"].astype(np.int64))


def _maps() -> list[tuple[str, str]]:
    return sorted((s, t) for s, m in _REGISTRY.items() if s in MODELS for t in m.maps)


def correspondence(source: str, target: str) -> NDArray[np.int64]:
    """The point-to-point map from model ``source`` to model ``target``, shape
    ``(n_source_points,)``: entry ``i`` is the target vertex matched to source vertex ``i``.

    Available: ``("camel-gallop-03", "camel-gallop-01")`` (smooth, near-isometric poses) and
    ``("lion-00", "cat-00")`` (different shapes; it reaches about half of the cat); both are
    fetched with their source model (see :func:`model`).
    Pass it to ``fvf_transport(..., correspondence=...)`` or as a coupling of
    :func:`fvfviz.joint_design`.

    Parameters
    ----------
    source, target : str
        Model names (:data:`MODELS`).

    Raises
    ------
    ValueError
        If there is no such map.
    ModelUnavailableError, ModelChecksumError
        As :func:`model`.
    """
    if (source, target) not in _maps():
        raise ValueError(f"no correspondence from {source!r} to {target!r}; available: "
                         f"{_maps()}.")
    return _npz(source)[f"map_to_{target}"].astype(np.int64)


def load(path: str) -> pv.PolyData:
    """A mesh by file name; a real model by name (:data:`MODELS`, when no such file exists);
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
