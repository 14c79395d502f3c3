"""Reading meshes (every format PyVista reads, plus OFF, read here: no meshio needed) and
writing outputs safely (a temporary beside the file, renamed into place)."""

from __future__ import annotations

import contextlib
import errno
import logging
import os
import shutil
import threading
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyvista as pv

from .core.cache import atomic_path

__all__ = ["check_writable", "output_file", "quiet_vtk", "read_mesh", "read_off", "read_points",
           "write_error", "write_mesh"]


def read_off(path: str | os.PathLike) -> pv.PolyData:
    """Read an ASCII OFF file: polygons of any size; colours after the indices and comments are
    ignored.

    Parameters
    ----------
    path : str or path-like
    """
    lines = [ln.split("#", 1)[0].split() for ln in Path(path).read_text().splitlines()]
    lines = [ln for ln in lines if ln]
    if not lines or not lines[0][0].upper().endswith("OFF"):
        raise ValueError(f"{path}: not an OFF file (no 'OFF' header).")
    try:
        head = lines[0][1:] if len(lines[0]) > 1 else lines[1]
        start = 1 if len(lines[0]) > 1 else 2
        nv, nf = int(head[0]), int(head[1])
        verts = np.array([ln[:3] for ln in lines[start:start + nv]], dtype=np.float64)
        cells: list[int] = []
        for ln in lines[start + nv:start + nv + nf]:
            k = int(ln[0])
            cells.extend([k, *map(int, ln[1:1 + k])])
        if verts.shape != (nv, 3) or len(lines) < start + nv + nf:
            raise ValueError("fewer vertex or face lines than the header announces")
    except (IndexError, ValueError) as exc:
        raise ValueError(f"{path}: malformed OFF file ({exc}).") from exc
    return pv.PolyData(verts, faces=np.asarray(cells, dtype=np.int64))


class _DropVtkRecords(logging.Filter):
    """Drops the log records PyVista makes of VTK's messages (its observer logs them on the
    root logger)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.pathname.replace("\\", "/").endswith("pyvista/core/utilities/"
                                                                 "observers.py")


_DROP_VTK = _DropVtkRecords()
_quiet_lock = threading.Lock()
_quiet_depth = 0
_saved_verbosity: Any = None

#: what PyVista's and VTK's warnings say when a reader failed on a damaged file
_READER_FAILED = ("returned failure", "raised an error while reading")


@contextlib.contextmanager
def quiet_vtk() -> Iterator[None]:
    """Keep VTK's messages off the terminal for the block: ``vtkLogger``'s lines on stderr
    (a damaged file gave 20-26 of them before fvfviz's one-line error) and PyVista's log
    records of VTK's output window. Python warnings are left alone (the reader's failure is
    told by one).
    """
    global _quiet_depth, _saved_verbosity
    with _quiet_lock:  # reads in several threads: the first in saves, the last out restores
        if _quiet_depth == 0:
            _saved_verbosity = pv.vtk_verbosity(None)
            pv.vtk_verbosity("off")
            logging.getLogger().addFilter(_DROP_VTK)
        _quiet_depth += 1
    try:
        yield
    finally:
        with _quiet_lock:
            _quiet_depth -= 1
            if _quiet_depth == 0:
                logging.getLogger().removeFilter(_DROP_VTK)
                pv.vtk_verbosity(_saved_verbosity)


#: Serializes :func:`_read` (see there).
_read_lock = threading.RLock()


def _read(path: str | os.PathLike) -> pv.PolyData:
    """Any file PyVista reads (and OFF) as PolyData, cells or not; VTK's messages are kept
    quiet (:func:`quiet_vtk`), a damaged file is one :class:`ValueError`."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no such mesh file: {p}")
    if p.suffix.lower() == ".off":
        return read_off(p)
    # one read at a time: warnings.catch_warnings and VTK's reader observers are process-wide
    # (concurrent reads from threads crashed in VTK's reader: a segmentation fault)
    with _read_lock, warnings.catch_warnings(record=True) as caught, quiet_vtk():
        warnings.simplefilter("always")
        try:
            data = pv.read(p)
        except Exception as exc:  # PyVista raises several types for unknown/broken files
            raise ValueError(f"{p}: cannot read this file as a mesh ({exc}).") from exc
    failed = [w for w in caught if any(s in str(w.message) for s in _READER_FAILED)]
    if failed and data.n_points == 0:  # VTK's readers report a broken file only as a warning
        raise ValueError(f"{p}: cannot read this file as a mesh (the {p.suffix.upper()[1:]} "
                         f"reader failed: a damaged or truncated file?).")
    for w in caught:
        if w not in failed:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if isinstance(data, pv.MultiBlock):
        data = data.combine().extract_surface(algorithm=None)
    if not isinstance(data, pv.PolyData):
        data = data.extract_surface(algorithm=None)
    return data


def read_mesh(path: str | os.PathLike) -> pv.PolyData:
    """Read a surface mesh as PolyData: OBJ, PLY, STL, VTP, VTK, OFF (and, with the
    ``[mesh]`` extra, what meshio reads).

    The result is returned as stored (seam duplicates and polygons are handled by the filters).

    Parameters
    ----------
    path : str or path-like

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If the format is unknown or the file holds no surface.
    """
    data = _read(path)
    if data.n_cells == 0:
        hint = (" It is a point cloud: make a surface with fvf_reconstruct (fvfviz reconstruct)."
                if data.n_points else "")
        raise ValueError(f"{path}: the file holds no cells.{hint}")
    return data


def read_points(path: str | os.PathLike) -> pv.PolyData:
    """Read the points of a scan (a point cloud, or a mesh whose faces are then ignored) with
    their point arrays (e.g. ``Normals``).

    Parameters
    ----------
    path : str or path-like

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If the format is unknown or the file holds no points.
    """
    data = _read(path)
    if data.n_points == 0:
        raise ValueError(f"{path}: the file holds no points.")
    cloud = pv.PolyData(np.asarray(data.points, dtype=np.float64))
    for name, arr in data.point_data.items():
        cloud.point_data[name] = arr
    return cloud


def write_error(path: Path, exc: OSError) -> str:
    """One line saying why ``path`` could not be written (full disk, read-only folder, ...).

    Parameters
    ----------
    path : pathlib.Path
        The file that could not be written.
    exc : OSError
        The error the write raised (its ``errno`` tells the cause).
    """
    folder = path.parent if str(path.parent) else Path(".")
    kept = " (the existing file is unchanged)" if path.exists() else ""
    code = exc.errno
    if code in (errno.ENOSPC, errno.EDQUOT):
        with contextlib.suppress(OSError):
            free = shutil.disk_usage(folder).free
            return (f"cannot write {path}: no space left on the device ({free // 1024} KiB free "
                    f"in {folder}){kept}.")
        return f"cannot write {path}: no space left on the device{kept}."
    if code == errno.EROFS:
        return f"cannot write {path}: {folder} is on a read-only file system{kept}."
    if code in (errno.EACCES, errno.EPERM):
        return f"cannot write {path}: {folder} is read-only for this user (permission denied){kept}."
    return f"cannot write {path}: {exc.strerror or exc}{kept}."


def check_writable(path: str | os.PathLike) -> None:
    """Refuse, before any work, a file that cannot be written: its nearest existing folder is on
    a read-only file system, or not writable by this user.

    Parameters
    ----------
    path : str or path-like

    Raises
    ------
    OSError
        One line saying so (see :func:`write_error`).
    """
    target = Path(path)
    folder = target.absolute().parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if os.statvfs(folder).f_flag & os.ST_RDONLY:
        raise OSError(write_error(target, OSError(errno.EROFS, os.strerror(errno.EROFS))))
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OSError(write_error(target, OSError(errno.EACCES, os.strerror(errno.EACCES))))


@contextlib.contextmanager
def output_file(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` for a writer; renamed to ``path`` when the block ends
    without error, removed otherwise, so a failed write (a full disk, an interrupt) never leaves
    a truncated file nor clobbers an existing good one.

    Parameters
    ----------
    path : str or path-like
        The file to write (its folder is created if needed).

    Raises
    ------
    OSError
        One line naming the file and the cause (no space left, read-only, ...), for a failure
        of the folder, the temporary, the block's writer or the rename.
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(target) as tmp:
            yield tmp
    except OSError as exc:
        raise OSError(write_error(target, exc)) from exc


def _vtp_bytes(mesh: pv.PolyData) -> bytes:
    """The .vtp file of ``mesh``, as ``mesh.save`` writes it (binary, zlib), made in memory."""
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    writer = vtkXMLPolyDataWriter()
    writer.SetInputData(mesh)
    writer.SetDataModeToBinary()
    writer.SetCompressorTypeToZLib()
    writer.WriteToOutputStringOn()
    if writer.Write() != 1:
        raise OSError("VTK's XML writer failed to serialize the mesh.")
    text = writer.GetOutputString()
    return text if isinstance(text, bytes) else text.encode("utf-8")


def write_mesh(mesh: pv.PolyData, path: str | os.PathLike) -> Path:
    """Write ``mesh`` to a .vtp file through a temporary beside it and a rename.

    The file is serialized in memory (VTK's file writer crashes the process on a full disk) and
    written by Python, so a full disk or a read-only folder is an :class:`OSError` and the file
    of that name, if any, is left as it was.

    Parameters
    ----------
    mesh : pyvista.PolyData
    path : str or path-like
        A ``.vtp`` file.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        If ``path`` does not end in ``.vtp``.
    TypeError
        If ``mesh`` is not PolyData.
    OSError
        One line naming the file and the cause (see :func:`output_file`).
    """
    target = Path(path)
    if target.suffix.lower() != ".vtp":
        raise ValueError(f"write_mesh writes .vtp files (every array kept), got {target}.")
    if not isinstance(mesh, pv.PolyData):
        raise TypeError(f"write_mesh writes PolyData, got {type(mesh).__name__}.")
    data = _vtp_bytes(mesh)
    with output_file(target) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    return target
