"""Comparing per-face vector fields: area-weighted L2 norms, cosines, fits and angles."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import dec
from .mesh import TriMesh

__all__ = ["angles_deg", "cosine", "fit_residual", "inner", "l2_norm"]


def inner(mesh: TriMesh, U: ArrayLike, V: ArrayLike) -> float:
    """``Σ_r A_r ⟨U_r, V_r⟩`` (integrated).

    Parameters
    ----------
    mesh : TriMesh
    U, V : array_like, shape (m, 3)
    """
    return float(np.sum(dec.face_areas(mesh)[:, None] * np.asarray(U) * np.asarray(V)))


def l2_norm(mesh: TriMesh, V: ArrayLike) -> float:
    """``(Σ_r A_r |V_r|²)^½``.

    Parameters
    ----------
    mesh : TriMesh
    V : array_like, shape (m, 3)
    """
    return float(np.sqrt(inner(mesh, V, V)))


def cosine(mesh: TriMesh, U: ArrayLike, V: ArrayLike) -> float:
    """Area-weighted cosine between two fields (1: parallel everywhere with fixed ratio).

    Parameters
    ----------
    mesh : TriMesh
    U, V : array_like, shape (m, 3)
        Per-face fields.
    """
    return inner(mesh, U, V) / (l2_norm(mesh, U) * l2_norm(mesh, V))


def fit_residual(mesh: TriMesh, fields: ArrayLike, V: ArrayLike) -> float:
    """Relative L2 residual of the least-squares fit of ``V`` by a combination of ``fields``
    (shape (k, m, 3)): 0 when ``V`` lies in their span.

    Parameters
    ----------
    mesh : TriMesh
    fields : array_like, shape (k, m, 3)
    V : array_like, shape (m, 3)
    """
    F = np.asarray(fields, dtype=np.float64)
    w = np.sqrt(np.repeat(dec.face_areas(mesh), 3))
    A = F.reshape(F.shape[0], -1).T * w[:, None]
    b = np.asarray(V, dtype=np.float64).ravel() * w
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    return float(np.linalg.norm(A @ x - b) / np.linalg.norm(b))


def angles_deg(U: ArrayLike, V: ArrayLike) -> NDArray[np.float64]:
    """Per-face angle between two fields in degrees (NaN where either vanishes).

    Parameters
    ----------
    U, V : array_like, shape (m, 3)
    """
    u, v = np.asarray(U, float), np.asarray(V, float)
    nu, nv = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.einsum("ij,ij->i", u, v) / (nu * nv)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
