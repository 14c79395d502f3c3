"""The Helmholtz–Hodge decomposition against truths that do not depend on it: orthogonality
and reconstruction (exact identities), the dimension of the harmonic part (0 on a sphere and a
disk, 1 on a cylinder, 2 on a torus: the first Betti number), and on a torus of revolution the
three parts of V = ∇a + N × ∇b + c dθ♯ recovered from their analytic sum, converging under
refinement."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz.core import dec, shapes, validate_mesh
from fvfviz.core.hodge import cr_gradient_matrix, hodge_decomposition
from fvfviz.core.mesh import TriMesh
from fvfviz.core.shapes import _periodic_quads


def cylinder(nu: int = 32, nz: int = 12) -> TriMesh:
    """An open cylinder (an annulus: genus 0, two boundary loops)."""
    u = np.linspace(0, 2 * np.pi, nu, endpoint=False)
    z = np.linspace(0.0, 1.0, nz)
    v = np.stack([np.cos(u)[None].repeat(nz, 0), np.sin(u)[None].repeat(nz, 0),
                  z[:, None].repeat(nu, 1)], -1).reshape(-1, 3)
    return validate_mesh(v, _periodic_quads(nu, nz, close_v=False))


MESHES = {
    "sphere": (lambda: validate_mesh(*shapes.icosphere(3)), 0),
    "disk": (lambda: validate_mesh(*shapes.grid(14, 14)), 0),
    "cylinder": (cylinder, 1),
    "torus": (lambda: validate_mesh(*shapes.torus(40, 20)), 2),
}


def inner(mesh: TriMesh, X: np.ndarray, Y: np.ndarray) -> float:
    return float(np.sum(dec.face_areas(mesh) * np.einsum("ij,ij->i", X, Y)))


@pytest.mark.parametrize("name", list(MESHES))
def test_parts_are_orthogonal_and_harmonic_dimension_is_the_betti_number(name: str) -> None:
    make, betti = MESHES[name]
    mesh = make()
    rng = np.random.default_rng(3)
    harmonic = []
    for _ in range(betti + 4):
        V = dec.tangent_part(mesh, rng.standard_normal((mesh.n_faces, 3)))[0]
        d = hodge_decomposition(mesh, V)
        assert np.allclose(d.gradient + d.cogradient + d.harmonic, V, atol=1e-13)
        vv = inner(mesh, V, V)
        for X, Y in ((d.gradient, d.cogradient), (d.gradient, d.harmonic),
                     (d.cogradient, d.harmonic)):
            assert abs(inner(mesh, X, Y)) < 1e-10 * vv  # L2-orthogonal to round-off
        harmonic.append((d.harmonic * np.sqrt(dec.face_areas(mesh))[:, None]).ravel())
    s = np.linalg.svd(np.array(harmonic), compute_uv=False)
    scale = np.sqrt(vv)
    assert np.sum(s > 1e-8 * scale) == betti, s / scale  # the harmonic space's dimension


def test_harmonic_part_is_divergence_and_curl_free() -> None:
    """h is orthogonal to every gradient of a hat function and every rotated gradient of a
    Crouzeix–Raviart function (interior ones on a mesh with boundary): checked by the
    matrices' adjoints, not by the solver's residual."""
    mesh = cylinder()
    V = dec.tangent_part(mesh, np.random.default_rng(4).standard_normal((mesh.n_faces, 3)))[0]
    h = hodge_decomposition(mesh, V).harmonic
    Ah = (np.repeat(dec.face_areas(mesh), 3) * h.ravel())
    div = dec.gradient_matrix(mesh).T @ Ah
    curl = cr_gradient_matrix(mesh, rotate=True).T @ Ah
    interior = np.setdiff1d(np.arange(mesh.n_edges), mesh.boundary_edges)
    scale = np.sqrt(inner(mesh, V, V))
    assert np.abs(div).max() < 1e-10 * scale and np.abs(curl[interior]).max() < 1e-10 * scale
    assert np.sqrt(inner(mesh, h, h)) > 1e-3 * scale  # and it is not zero (dim 1 here)


def _torus_truth(nu: int, nv: int) -> tuple[TriMesh, dict[str, np.ndarray]]:
    """V = ∇a + N × ∇b + c dθ♯ at the face barycenters, from the ambient gradients of a, b
    (projected on the faces) and dθ♯ = e_θ / ρ (ρ the distance to the axis)."""
    mesh = validate_mesh(*shapes.torus(nu, nv))
    x = mesh.vertices[mesh.faces].mean(axis=1)
    n = dec.face_normals(mesh)

    def tangent(g: np.ndarray) -> np.ndarray:
        return g - np.einsum("ij,ij->i", g, n)[:, None] * n

    # a = x y + z, b = cos(2 x) + y z: their ambient gradients
    grad_a = np.stack([x[:, 1], x[:, 0], np.ones(len(x))], 1)
    grad_b = np.stack([-2 * np.sin(2 * x[:, 0]), x[:, 2], x[:, 1]], 1)
    rho2 = x[:, 0] ** 2 + x[:, 1] ** 2
    dtheta = tangent(np.stack([-x[:, 1], x[:, 0], np.zeros(len(x))], 1) / rho2[:, None])
    parts = {"gradient": tangent(grad_a), "cogradient": np.cross(n, tangent(grad_b)),
             "harmonic": 0.7 * dtheta}
    return mesh, parts


def test_torus_parts_are_recovered_and_converge() -> None:
    errors = []
    for nu, nv in ((24, 12), (48, 24), (96, 48)):
        mesh, truth = _torus_truth(nu, nv)
        V = sum(truth.values())
        d = hodge_decomposition(mesh, V)
        err = {k: np.sqrt(inner(mesh, getattr(d, k) - t, getattr(d, k) - t) / inner(mesh, t, t))
               for k, t in truth.items()}
        errors.append(err)
    for k in ("gradient", "cogradient", "harmonic"):
        e = [err[k] for err in errors]
        assert e[-1] < 0.05, (k, e)  # recovered part by part
        assert e[2] < 0.6 * e[1] < 0.6 * 0.6 * e[0], (k, e)  # falling under refinement


def test_constant_shift_and_bad_input() -> None:
    mesh = validate_mesh(*shapes.icosphere(2))
    V = dec.gradient(mesh, mesh.vertices[:, 0] ** 2)
    d = hodge_decomposition(mesh, V)
    assert abs(float(d.u.mean())) < 1e-12  # the potential is fixed to mean 0
    assert np.allclose(d.gradient, V, atol=1e-10) and np.abs(d.cogradient).max() < 1e-10
    with pytest.raises(ValueError, match="shape"):
        hodge_decomposition(mesh, np.zeros((mesh.n_vertices, 3)))
