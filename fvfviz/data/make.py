"""Build a real model's arrays from its original files: the shipped ``.npz`` (``spot``) and the
fetched models' cached ``.npz`` (:mod:`fvfviz.datasets`) are made by the same functions.

Run as ``python -m fvfviz.data.make SOURCES_DIR [OUT_DIR]``: writes ``spot.npz`` (the shipped
models) into ``OUT_DIR`` (default: this package directory) from the original files in
``SOURCES_DIR`` (the project's shared meshes), checking their SHA-256. Each model is stored as read
by :func:`fvfviz.io.read_mesh`, vertex order kept (so the correspondences stay valid), in a
compressed ``.npz`` with ``points`` (float64, (n, 3)) and ``faces`` (int32, (m, 3)); maps are
``map_to_<target>`` int32 arrays, shape (n,). The bunny is decimated (quadric decimation to 20% of
the faces, then the largest piece); everything else keeps the source file's geometry (OBJ seam
duplicates merged). See ``SOURCES.md`` and ``registry.py``.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._fetch import sha256_of
from .registry import MODELS, Model, Process

__all__ = ["build", "main"]

#: bump when :func:`build` changes its output: cached fetched models are then rebuilt
BUILD_VERSION = 1


def _arrays(poly: Any) -> dict[str, np.ndarray]:
    tri = poly.triangulate()
    return {"points": np.asarray(tri.points, np.float64),
            "faces": np.asarray(tri.regular_faces, np.int32)}


def _map(path: Path, n_source: int, target: str) -> np.ndarray:
    m = np.loadtxt(path, dtype=np.int64, ndmin=1)
    if m.shape != (n_source,) or (m.size and m.min() < 0):
        raise ValueError(f"the map file {path} (to {target!r}) must hold one non-negative target "
                         f"vertex per source vertex ({n_source} lines), got shape {m.shape}.")
    return m.astype(np.int32)


def _mesh(path: Path, process: Process) -> dict[str, np.ndarray]:
    from fvfviz.io import read_mesh

    mesh = read_mesh(path)
    if process == "as_stored":
        return _arrays(mesh)
    if process == "merge_duplicates":
        return _arrays(mesh.clean())
    if process == "decimate":
        mesh = mesh.clean().triangulate()
        return _arrays(mesh.decimate(0.8).connectivity("largest").clean())
    raise ValueError(f"unknown process {process!r}; use 'as_stored', 'merge_duplicates' or "
                     f"'decimate'.")


def build(model: Model, mesh_path: Path, map_paths: Mapping[str, Path]) -> dict[str, np.ndarray]:
    """A model's arrays from its original files (read as they are; checksums are the caller's).

    Parameters
    ----------
    model : Model
        Its registry entry (how to process the mesh, which maps it has).
    mesh_path : Path
        Its mesh file.
    map_paths : Mapping[str, Path]
        The map file to each target of ``model.maps``, by target name.

    Returns
    -------
    dict
        ``points`` (float64, (n, 3)), ``faces`` (int32, (m, 3)), and per target
        ``map_to_<target>`` (int32, (n,), 0-based target vertices).
    """
    arrays = _mesh(Path(mesh_path), model.process)
    n = len(arrays["points"])
    for target in model.maps:
        arrays[f"map_to_{target}"] = _map(Path(map_paths[target]), n, target)
    return arrays


def main(sources: Path, out: Path, names: tuple[str, ...] | None = None) -> dict[str, str]:
    """Write ``<name>.npz`` into ``out`` for each model of ``names`` (default: the shipped ones),
    from the original files in ``sources``; returns the SHA-256 of each file used.

    Raises
    ------
    ValueError
        If a file's SHA-256 is not the registered one.
    """
    names = tuple(n for n, m in MODELS.items() if m.shipped) if names is None else names
    digests: dict[str, str] = {}
    for name in names:
        model = MODELS[name]
        for src in model.sources:
            digests[src.filename] = sha256_of(Path(sources) / src.filename)
            if digests[src.filename] != src.sha256:
                raise ValueError(f"{Path(sources) / src.filename} has SHA-256 "
                                 f"{digests[src.filename]}, not the registered {src.sha256}.")
        arrays = build(model, Path(sources) / model.mesh.filename,
                       {t: Path(sources) / s.filename for t, s in model.maps.items()})
        np.savez_compressed(Path(out) / f"{name}.npz", allow_pickle=False, **arrays)
    return digests


if __name__ == "__main__":
    out_dir = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(__file__).resolve().parent
    for filename, digest in main(Path(sys.argv[1]), out_dir).items():
        sys.stdout.write(f"{digest}  {filename}\n")
