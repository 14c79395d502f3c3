"""Issue 29: a well-formed but wrong cache file (eigenvectors scaled, columns reversed, eigenvalues
perturbed) was used silently (AKVF residual 0.66 instead of 0.012). Each is now reported with a
warning and recomputed: the result equals the one from the undamaged file."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import fvfviz.core.cache as cache_mod
import fvfviz.core.space as space_mod
from fvfviz.core import shapes, validate_mesh
from fvfviz.core.cache import SpaceCache

Arrays = dict[str, np.ndarray]


def _scale(z: Arrays) -> Arrays:
    return {**z, "evecs": 2.0 * z["evecs"]}


def _reverse_columns(z: Arrays) -> Arrays:
    return {**z, "evecs": z["evecs"][:, ::-1]}


def _reverse_both(z: Arrays) -> Arrays:  # still eigenpairs, but descending
    return {**z, "evals": z["evals"][::-1], "evecs": z["evecs"][:, ::-1]}


def _perturb_evals(z: Arrays) -> Arrays:  # still ascending, 1% off
    return {**z, "evals": z["evals"] * 1.01}


def _swap_two_columns(z: Arrays) -> Arrays:  # eigenvalues ascending, one pair of vectors swapped
    v = z["evecs"].copy()
    k = v.shape[1]
    v[:, [k - 1, k - 3]] = v[:, [k - 3, k - 1]]
    return {**z, "evecs": v}


CORRUPTIONS: dict[str, Callable[[Arrays], Arrays]] = {
    "scaled x2": _scale, "columns reversed": _reverse_columns,
    "pairs reversed": _reverse_both, "eigenvalues +1%": _perturb_evals,
    "last columns swapped": _swap_two_columns}


def _rewrite(path: Path, corrupt: Callable[[Arrays], Arrays]) -> None:
    """Rewrite the ``.npz`` at ``path`` with ``corrupt`` applied: well-formed, right mesh key."""
    with np.load(path) as z:
        arrays = {name: np.array(z[name]) for name in z.files}
    with path.open("wb") as fh:
        np.savez(fh, **corrupt(arrays))




def _count_solves(monkeypatch: pytest.MonkeyPatch, name: str) -> list[int]:
    solves: list[int] = []
    # the LB solve of a space is core.space.build_lb's (the one LB construction path)
    module = space_mod if name == "laplacian_eigenbasis" else cache_mod
    real = getattr(module, name)

    def counting(mesh, k, **kw):
        solves.append(k)
        return real(mesh, k, **kw)

    monkeypatch.setattr(module, name, counting)
    return solves


@pytest.mark.parametrize("how", list(CORRUPTIONS))
def test_a_wrong_lb_file_is_reported_and_recomputed(bumpy_mesh, tmp_path, monkeypatch, how) -> None:
    solves = _count_solves(monkeypatch, "laplacian_eigenbasis")
    good = SpaceCache(directory=tmp_path).lb(bumpy_mesh, 24)
    (path,) = tmp_path.iterdir()
    _rewrite(path, CORRUPTIONS[how])
    with pytest.warns(UserWarning, match=r"ignoring the cached basis .*recomputing"):
        fixed = SpaceCache(directory=tmp_path).lb(bumpy_mesh, 24)
    assert solves == [24, 24]
    np.testing.assert_allclose(fixed.evals, good.evals, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fixed.evecs, good.evecs, atol=1e-8)
    # the file was rewritten whole: the next session reads it without a solve or a warning
    again = SpaceCache(directory=tmp_path).lb(bumpy_mesh, 24)
    assert solves == [24, 24]
    np.testing.assert_array_equal(again.evecs, good.evecs)


def test_a_good_lb_file_passes_the_checks(bumpy_mesh, tmp_path, monkeypatch, recwarn) -> None:
    """The checks accept what the solver wrote (no warning, no second solve), also on a mesh
    with several pieces (a zero eigenvalue each) and on the sphere (degenerate eigenspaces)."""
    v, f = shapes.icosphere(3)
    two = validate_mesh(np.vstack([v, 0.5 * v + [3.0, 0.0, 0.0]]), np.vstack([f, f + len(v)]))
    for mesh in (bumpy_mesh, validate_mesh(v, f), two):
        solves = _count_solves(monkeypatch, "laplacian_eigenbasis")
        first = SpaceCache(directory=tmp_path).lb(mesh, 30)
        again = SpaceCache(directory=tmp_path).lb(mesh, 30)
        assert solves == [30]
        np.testing.assert_array_equal(again.evals, first.evals)
        monkeypatch.undo()
    assert not [w for w in recwarn if "ignoring the cached" in str(w.message)]


@pytest.mark.parametrize("how", ["scaled x2", "columns reversed", "eigenvalues +1%"])
def test_a_wrong_dirichlet_file_is_reported_and_recomputed(tmp_path, monkeypatch, how) -> None:
    mesh = validate_mesh(*shapes.grid(20, 20))
    solves = _count_solves(monkeypatch, "dirichlet_eigenpairs")
    good = SpaceCache(directory=tmp_path).dirichlet(mesh, 20)
    (path,) = (p for p in tmp_path.iterdir() if p.name.startswith("dirichlet_"))
    _rewrite(path, CORRUPTIONS[how])
    with pytest.warns(UserWarning, match=r"ignoring the cached dirichlet eigenpairs"):
        fixed = SpaceCache(directory=tmp_path).dirichlet(mesh, 20)
    assert solves == [20, 20]
    np.testing.assert_allclose(fixed[0], good[0], rtol=1e-10)
    np.testing.assert_allclose(fixed[1], good[1], atol=1e-8)


def test_a_wrong_mass_is_reported(bumpy_mesh, tmp_path) -> None:
    SpaceCache(directory=tmp_path).lb(bumpy_mesh, 10)
    (path,) = tmp_path.iterdir()
    _rewrite(path, lambda z: {**z, "mass": z["mass"] * 1.5})
    with pytest.warns(UserWarning, match="mass matrix is not this mesh's"):
        SpaceCache(directory=tmp_path).lb(bumpy_mesh, 10)


# -- bases on disk across sessions (moved from the old test_eigen.py) ------------------------

def test_bases_on_disk(tmp_path, monkeypatch) -> None:
    """A SpaceCache with a directory keeps the LB basis across caches (a new session reads it,
    bit for bit, without solving); another mesh or N_f is another file; a damaged file is
    reported and recomputed; writes are atomic (no temporary file is left behind)."""
    import fvfviz.core.space as space_mod

    solves: list[int] = []
    real = space_mod.laplacian_eigenbasis

    def counting(mesh, n, **kw):
        solves.append(n)
        return real(mesh, n, **kw)

    monkeypatch.setattr(space_mod, "laplacian_eigenbasis", counting)
    m = validate_mesh(*shapes.icosphere(3))
    first = SpaceCache(directory=tmp_path).lb(m, 25)
    again = SpaceCache(directory=tmp_path).lb(m, 25)  # a new session: read from disk
    assert solves == [25]
    np.testing.assert_array_equal(again.evecs, first.evecs)
    np.testing.assert_array_equal(again.evals, first.evals)
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == [f"lb_{m.key}_nf25.npz"]  # nothing temporary left
    SpaceCache(directory=tmp_path).lb(m, 16)
    m2 = validate_mesh(m.vertices * 1.5, m.faces)
    SpaceCache(directory=tmp_path).lb(m2, 25)
    assert solves == [25, 16, 25] and len(list(tmp_path.iterdir())) == 3
    (tmp_path / files[0]).write_bytes(b"not an npz file")
    with pytest.warns(UserWarning, match="ignoring the cached basis"):
        fixed = SpaceCache(directory=tmp_path).lb(m, 25)
    np.testing.assert_array_equal(fixed.evecs, first.evecs)
    assert solves == [25, 16, 25, 25]
    SpaceCache(directory=tmp_path).lb(m, 25)  # rewritten whole: read again without a solve
    assert solves == [25, 16, 25, 25]
    with pytest.raises(ValueError, match="cache directory"):
        SpaceCache(directory=tmp_path / files[0] / "sub")  # a file is in the way


def test_bases_on_a_full_disk_still_compute(tmp_path, monkeypatch) -> None:
    import errno

    import fvfviz.core.cache as cache_mod

    def full(self, fh):  # the disk fills up in the middle of the write
        fh.write(b"PK\x03\x04 partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(cache_mod.LBBasis, "save", full)
    m = validate_mesh(*shapes.icosphere(3))
    with pytest.warns(UserWarning, match="could not keep the basis"):
        lb = SpaceCache(directory=tmp_path).lb(m, 9)
    assert lb.size == 9 and not list(tmp_path.iterdir())


def test_second_session_on_a_boundary_mesh_skips_every_eigen_solve(tmp_path, monkeypatch) -> None:
    """A mesh with boundary needs Dirichlet eigenpairs for its basis besides the LB ones: both
    are kept on disk, so a new session builds the same space without any eigen-solve (the
    solvers are made to fail); a damaged Dirichlet file is reported and recomputed; the basis
    solve reports its progress."""
    import fvfviz.core.cache as cache_mod
    import fvfviz.core.field_basis as fb
    import fvfviz.core.space as space_mod

    m = validate_mesh(*shapes.grid(20, 20))
    seen: list[tuple[int, int]] = []
    first = SpaceCache(directory=tmp_path).get(m, n_functions=40, n_basis_fields=30,
                                               basis="gradient",
                                               basis_progress=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1][0] == seen[-1][1]  # the Dirichlet solve reported to the end
    assert any(p.name.startswith("dirichlet_") for p in tmp_path.iterdir())

    def no_solve(*a, **k):
        raise AssertionError("an eigen-solve in the second session")

    monkeypatch.setattr(space_mod, "laplacian_eigenbasis", no_solve)
    monkeypatch.setattr(cache_mod, "dirichlet_eigenpairs", no_solve)
    monkeypatch.setattr(fb, "smallest_eigenpairs", no_solve)
    again = SpaceCache(directory=tmp_path).get(m, n_functions=40, n_basis_fields=30,
                                               basis="gradient")
    np.testing.assert_array_equal(again.ops, first.ops)
    monkeypatch.undo()
    dfile = next(p for p in tmp_path.iterdir() if p.name.startswith("dirichlet_"))
    dfile.write_bytes(b"damaged")
    with pytest.warns(UserWarning, match="ignoring the cached dirichlet"):
        fixed = SpaceCache(directory=tmp_path).get(m, n_functions=40, n_basis_fields=30,
                                                   basis="gradient")
    np.testing.assert_allclose(fixed.ops, first.ops, atol=1e-8 * np.abs(first.ops).max())


def test_cache_computes_a_key_once_under_threads() -> None:
    """Two threads asking for the same space: it is computed once (the other thread waits),
    and both get the same object (the cache had no per-key lock: both computed it)."""
    import threading

    from fvfviz.core.cache import SpaceCache

    cache = SpaceCache()
    m = validate_mesh(*shapes.icosphere(3))
    got: list[object] = []

    def ask() -> None:
        got.append(cache.get(m, n_functions=40, n_basis_fields=40, basis="gradient"))

    threads = [threading.Thread(target=ask) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got[0] is got[1]
    assert cache.builds == 2  # one LB basis and one space

