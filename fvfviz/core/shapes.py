"""Synthetic meshes with known answers (numpy only).

Every generator returns ``(vertices (n, 3) float64, faces (m, 3) int64)``, counter-clockwise with
outward normals, and is deterministic.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .mesh import unique_rows

__all__ = ["ellipsoid", "grid", "icosphere", "random_rotation", "revolution", "torus", "vase"]

Mesh = tuple[NDArray[np.float64], NDArray[np.int64]]


def icosphere(subdivisions: int = 3, *, radius: float = 1.0) -> Mesh:
    """Subdivided icosahedron projected on a sphere: ``10·4^s + 2`` vertices.

    Parameters
    ----------
    subdivisions : int, default: 3
    radius : float, default: 1.0
    """
    if subdivisions < 0:
        raise ValueError(f"subdivisions must be >= 0, got {subdivisions}.")
    t = (1.0 + 5.0 ** 0.5) / 2.0
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 dtype=np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(subdivisions):
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        e.sort(axis=1)
        uniq, _, inv, _ = unique_rows(e)
        mid = v[uniq].mean(axis=1)
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        n0 = v.shape[0]
        m = f.shape[0]
        a, b, c = (n0 + inv[:m], n0 + inv[m:2 * m], n0 + inv[2 * m:])
        f = np.concatenate([np.stack([f[:, 0], a, c], 1), np.stack([f[:, 1], b, a], 1),
                            np.stack([f[:, 2], c, b], 1), np.stack([a, b, c], 1)])
        v = np.concatenate([v, mid])
    return v * radius, f


def grid(nx: int = 10, ny: int = 10, *, size: tuple[float, float] = (1.0, 1.0)) -> Mesh:
    """A flat rectangle ``[0, sx] × [0, sy]`` in the z = 0 plane, split into right triangles.

    Parameters
    ----------
    nx, ny : int
        Points along x and y.
    size : tuple of float
    """
    xs, ys = np.linspace(0, size[0], nx + 1), np.linspace(0, size[1], ny + 1)
    X, Y = np.meshgrid(xs, ys, indexing="xy")
    v = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], axis=1)
    i = np.arange(nx)[None, :] + (nx + 1) * np.arange(ny)[:, None]
    i = i.ravel()
    f = np.concatenate([np.stack([i, i + 1, i + nx + 2], 1), np.stack([i, i + nx + 2, i + nx + 1], 1)])
    return v, f.astype(np.int64)


def _periodic_quads(nu: int, nv: int, *, close_v: bool) -> NDArray[np.int64]:
    """Triangles of a (nu × nv) parameter grid, periodic in u (and in v when ``close_v``)."""
    rows = nv if close_v else nv - 1
    u = np.arange(nu)[None, :]
    w = np.arange(rows)[:, None]
    a = w * nu + u
    b = w * nu + (u + 1) % nu
    c = ((w + 1) % nv) * nu + (u + 1) % nu
    d = ((w + 1) % nv) * nu + u
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                           np.stack([a, c, d], -1).reshape(-1, 3)]).astype(np.int64)


def torus(nu: int = 48, nv: int = 24, *, R: float = 1.0, r: float = 0.4) -> Mesh:
    """Torus of revolution about z: major radius ``R``, minor ``r``; u toroidal, v poloidal.

    Parameters
    ----------
    nu, nv : int
        Points around the big and the small circle.
    R, r : float
    """
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    w = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    U, Wg = np.meshgrid(u, w, indexing="xy")
    rho = R + r * np.cos(Wg)
    v = np.stack([rho * np.cos(U), rho * np.sin(U), r * np.sin(Wg)], -1).reshape(-1, 3)
    f = _periodic_quads(nu, nv, close_v=True)
    return v, f[:, [0, 2, 1]] if _inward(v, f) else f


def _inward(v: NDArray[np.float64], f: NDArray[np.int64]) -> bool:
    """True if the faces' signed volume is negative (normals point inwards)."""
    x0, x1, x2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", x0, np.cross(x1, x2)).sum()) < 0


def revolution(profile_r: NDArray[np.float64], profile_z: NDArray[np.float64], nu: int = 64
               ) -> Mesh:
    """Closed surface of revolution about z from a profile ``(r(t), z(t))`` with r = 0 at both ends.

    The profile's interior points become rings of ``nu`` vertices; the two end points poles.

    Parameters
    ----------
    profile_r, profile_z : ndarray, shape (k,)
        The profile curve (radius, height), from pole to pole.
    nu : int, default: 64
        Points around the axis.
    """
    r = np.asarray(profile_r, dtype=np.float64)
    z = np.asarray(profile_z, dtype=np.float64)
    if r.ndim != 1 or r.shape != z.shape or r.size < 3:
        raise ValueError("profile_r and profile_z must be 1-D arrays of the same length >= 3.")
    rr, zz = r[1:-1], z[1:-1]
    nr = rr.size
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    ring = np.stack([rr[:, None] * np.cos(u)[None], rr[:, None] * np.sin(u)[None],
                     np.repeat(zz[:, None], nu, 1)], -1).reshape(-1, 3)
    v = np.concatenate([ring, [[0.0, 0.0, z[0]], [0.0, 0.0, z[-1]]]])
    side = _periodic_quads(nu, nr, close_v=False) if nr > 1 else np.zeros((0, 3), np.int64)
    s, n = nr * nu, nu
    k = np.arange(nu)
    cap0 = np.stack([np.full(nu, s), (k + 1) % n, k], 1)
    cap1 = np.stack([np.full(nu, s + 1), (nr - 1) * nu + k, (nr - 1) * nu + (k + 1) % n], 1)
    f = np.concatenate([side, cap0, cap1]).astype(np.int64)
    return v, f[:, [0, 2, 1]] if _inward(v, f) else f


def ellipsoid(a: float = 1.0, c: float = 0.6, *, nu: int = 64, nz: int = 33) -> Mesh:
    """Spheroid x²/a² + y²/a² + z²/c² = 1 (a surface of revolution about z).

    Parameters
    ----------
    a, c : float
        Semi-axes (equatorial, polar).
    nu, nz : int
        Points around and along the axis.
    """
    t = np.linspace(0, np.pi, nz)
    return revolution(a * np.sin(t), -c * np.cos(t), nu)


def vase(*, nu: int = 64, nz: int = 41) -> Mesh:
    """A closed vase-like surface of revolution about z with a varying profile.

    Parameters
    ----------
    nu, nz : int
        Points around and along the axis.
    """
    t = np.linspace(0, np.pi, nz)
    z = -np.cos(t) * 1.2
    r = np.sin(t) * (0.55 + 0.25 * np.sin(2.5 * t + 0.3))
    return revolution(r, z, nu)


def random_rotation(seed: int) -> NDArray[np.float64]:
    """A deterministic random rotation matrix (3, 3), det = +1.

    Parameters
    ----------
    seed : int
    """
    q, rr = np.linalg.qr(np.random.default_rng(seed).standard_normal((3, 3)))
    q = q * np.sign(np.diag(rr))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q
