"""Issue 31.4: ``SpaceCache(directory=...)`` keeps the operator tensor too (float32, keyed like
the bases, checked on load): a second session does not assemble it and gives the same results;
a damaged file is reported and recomputed."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import fvfviz.core.space as space_mod
from fvfviz.core.cache import SpaceCache, check_operators

SIZES = {"n_functions": 30, "n_basis_fields": 20, "basis": "gradient"}




def _count_assemblies(monkeypatch: pytest.MonkeyPatch, *, fail: bool = False) -> list[int]:
    calls: list[int] = []
    real = space_mod.spectral_operators

    def counting(*a, **k):
        if fail:
            raise AssertionError("the operator tensor was assembled")
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(space_mod, "spectral_operators", counting)
    return calls


def _ops_file(directory: Path) -> Path:
    (path,) = (p for p in directory.iterdir() if p.name.startswith("ops_"))
    return path


def test_second_session_reads_the_tensor(bumpy_mesh, tmp_path, monkeypatch, recwarn) -> None:
    calls = _count_assemblies(monkeypatch)
    first = SpaceCache(directory=tmp_path).get(bumpy_mesh, **SIZES)
    assert calls == [1]
    path = _ops_file(tmp_path)
    assert path.name == f"ops_{bumpy_mesh.key}_nf30_nd20_gradient.npz"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left
    with np.load(path) as z:
        assert z["ops"].dtype == np.float32
    monkeypatch.undo()
    _count_assemblies(monkeypatch, fail=True)
    again = SpaceCache(directory=tmp_path).get(bumpy_mesh, **SIZES)
    np.testing.assert_array_equal(again.ops, first.ops)
    np.testing.assert_array_equal(again.killing_energy(), first.killing_energy())
    # the stored float32 tensor is the assembled one to float32 round-off
    monkeypatch.undo()
    exact = space_mod.spectral_operators(bumpy_mesh, first.lb, first.basis, dtype=np.float64)
    assert np.abs(first.ops - exact).max() < 1e-5 * np.abs(exact).max()
    assert not [w for w in recwarn if "ignoring the cached" in str(w.message)]
    # other sizes are another file, and the check of the good file passes
    SpaceCache(directory=tmp_path).get(bumpy_mesh, n_functions=30, n_basis_fields=18,
                                       basis="gradient")
    assert len([p for p in tmp_path.iterdir() if p.name.startswith("ops_")]) == 2
    check_operators(bumpy_mesh, first.lb, first.basis, np.asarray(first.ops))


def _rewrite(path: Path, change: Callable[[np.ndarray], np.ndarray]) -> None:
    with np.load(path) as z:
        arrays = {name: np.array(z[name]) for name in z.files}
    arrays["ops"] = change(arrays["ops"])
    with path.open("wb") as fh:
        np.savez(fh, **arrays)


def _scale_one(ops: np.ndarray) -> np.ndarray:
    ops = ops.copy()
    ops[7] *= 1.01  # one operator of twenty, 1% off
    return ops


DAMAGE: dict[str, Callable[[Path], None]] = {
    "scaled": lambda p: _rewrite(p, lambda o: 2.0 * o),
    "one operator 1% off": lambda p: _rewrite(p, _scale_one),
    "wrong shape": lambda p: _rewrite(p, lambda o: o[:, :-1, :-1]),
    "NaN": lambda p: _rewrite(p, lambda o: np.where(o == o.flat[5], np.nan, o)),
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
}


@pytest.mark.parametrize("how", list(DAMAGE))
def test_a_damaged_tensor_is_reported_and_recomputed(bumpy_mesh, tmp_path, monkeypatch,
                                                     how) -> None:
    calls = _count_assemblies(monkeypatch)
    good = SpaceCache(directory=tmp_path).get(bumpy_mesh, **SIZES)
    DAMAGE[how](_ops_file(tmp_path))
    with pytest.warns(UserWarning, match=r"ignoring the cached operator tensor .*recomputing"):
        fixed = SpaceCache(directory=tmp_path).get(bumpy_mesh, **SIZES)
    assert calls == [1, 1]
    np.testing.assert_array_equal(fixed.ops, good.ops)
    again = SpaceCache(directory=tmp_path).get(bumpy_mesh, **SIZES)  # rewritten whole
    assert calls == [1, 1]
    np.testing.assert_array_equal(again.ops, good.ops)


def test_a_tensor_of_other_bases_is_not_used(bumpy_mesh, tmp_path, monkeypatch) -> None:
    """A new LB basis file (here: one eigenvector's sign flipped, still valid eigenpairs) makes
    the stored tensor another basis' tensor: it is reported and recomputed."""
    from fvfviz.core import LBBasis

    calls = _count_assemblies(monkeypatch)
    SpaceCache(directory=tmp_path).get(bumpy_mesh, **SIZES)
    (lb_path,) = (p for p in tmp_path.iterdir() if p.name.startswith("lb_"))
    lb = LBBasis.load(lb_path)
    evecs = np.array(lb.evecs)
    evecs[:, 3] *= -1
    LBBasis(lb.evals, evecs, lb.mass, lb.mesh_key).save(lb_path)
    with pytest.warns(UserWarning, match="assembled from other bases"):
        fixed = SpaceCache(directory=tmp_path).get(bumpy_mesh, **SIZES)
    assert calls == [1, 1]
    assert np.array_equal(fixed.lb.evecs, evecs)
