"""Harmonic 1-forms: dimensions 2g, closed and co-closed, the reused LB factor."""

from __future__ import annotations

import numpy as np

from fvfviz.core import (
    dec,
    eigsolve,
    harmonic,
    harmonic_forms,
    laplacian_eigenbasis,
    shapes,
    validate_mesh,
)


def test_harmonic_forms_torus(torus_mesh) -> None:
    h = harmonic_forms(torus_mesh)
    assert h.shape == (torus_mesh.n_edges, 2)
    M1 = dec.whitney_mass(torus_mesh)
    assert np.abs(dec.d1(torus_mesh) @ h).max() < 1e-10
    assert np.abs(dec.d0(torus_mesh).T @ (M1 @ h)).max() < 1e-10
    assert np.abs(h.T @ (M1 @ h) - np.eye(2)).max() < 1e-10
    K, _ = dec.hodge_laplacian_1form(torus_mesh)
    assert np.abs(K @ h).max() < 1e-9


def test_harmonic_forms_reuse_the_lb_factor(torus_mesh, monkeypatch) -> None:
    """With the LB eigen-solve's factor kept, the Poisson solve is a preconditioned CG: the same
    forms as the direct solve to 1e-9 (both co-closed to ~1e-14; the generators' entries are
    O(1)), and a CG that stops short falls back to the direct solve."""
    lb = laplacian_eigenbasis(torus_mesh, 40, keep_factor=True)
    assert lb.shifted_solve is not None
    # the kept solver is (L - σW)⁻¹
    L, W = dec.cotan_laplacian(torus_mesh), dec.hodge0(torus_mesh)
    b = np.random.default_rng(0).standard_normal((torus_mesh.n_vertices, 2))
    x = lb.shifted_solve(b)
    assert np.abs((L - eigsolve.shift(torus_mesh) * W) @ x - b).max() < 1e-10 * np.abs(b).max()
    M1 = dec.whitney_mass(torus_mesh)
    direct = harmonic_forms(torus_mesh)
    reused = harmonic_forms(torus_mesh, lb=lb)
    assert np.abs(dec.d0(torus_mesh).T @ (M1 @ reused)).max() < 1e-12
    assert np.abs(dec.d1(torus_mesh) @ reused).max() < 1e-12
    assert np.abs(reused - direct).max() < 1e-9
    monkeypatch.setattr(harmonic, "POISSON_MAXITER", 0)
    assert harmonic._solve_poisson_reusing(L, dec.d0(torus_mesh).T @ (M1 @ direct), lb) is None
    assert np.abs(harmonic_forms(torus_mesh, lb=lb) - direct).max() < 1e-9


def test_harmonic_forms_genus2_and_annulus() -> None:
    # genus 2: two tori glued is awkward to build; use a double torus from two tori sharing
    # nothing -> betti1 = 4 (two components of genus 1)
    v, f = shapes.torus(24, 12)
    m = validate_mesh(np.concatenate([v, v + 5]), np.concatenate([f, f + len(v)]))
    assert harmonic_forms(m).shape[1] == 4 == m.betti1
    # annulus (b = 2): one harmonic field, tangent to the boundary
    g, gf = shapes.grid(24, 6)
    th, r = g[:, 0] * 2 * np.pi, 1 + g[:, 1]
    keep = g[:, 0] < 1 - 1e-9
    # wrap the grid into an annulus by identifying x = 0 and x = 1 columns
    idx = np.arange(len(g))
    n_row = 25
    right = np.isclose(g[:, 0], 1.0)
    idx[right] = idx[right] - 24
    av = np.stack([r * np.cos(th), r * np.sin(th), 0 * r], 1)
    remap = -np.ones(len(g), int)
    remap[keep] = np.arange(int(keep.sum()))
    am = validate_mesh(av[keep], remap[idx[gf]])
    assert n_row == 25 and len(am.boundary_loops) == 2 and am.betti1 == 1
    assert harmonic_forms(am).shape[1] == 1

