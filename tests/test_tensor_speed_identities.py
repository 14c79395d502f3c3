"""The operator tensor's wide products through an array namespace (issue 31, item 7): the same
code path with numpy as the namespace, checked against the independent face-by-face sum; CuPy
is only asked for when wanted (not measured on a GPU here)."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

from fvfviz.core import (
    laplacian_eigenbasis,
    shapes,
    spectral_operators,
    validate_mesh,
    vector_field_basis,
)


class _Recording(types.ModuleType):
    """numpy as an array namespace that counts the calls the wide products make through it and
    hands out arrays of its own type, so a product done behind its back would be seen."""

    class Array(np.ndarray):
        pass

    def __init__(self) -> None:
        super().__init__("recording")
        self.calls = {"asarray": 0, "matmul": 0, "zeros": 0}
        self.float64 = np.float64

    def asarray(self, a):
        self.calls["asarray"] += 1
        return np.asarray(a).view(self.Array)

    def matmul(self, a, b):
        self.calls["matmul"] += 1
        assert isinstance(a, self.Array) and isinstance(b, self.Array)
        return np.matmul(a, b)

    def zeros(self, shape, dtype):
        self.calls["zeros"] += 1
        return np.zeros(shape, dtype=dtype).view(self.Array)


@pytest.mark.filterwarnings("ignore::fvfviz.core.SplitEigenspaceWarning")
@pytest.mark.parametrize("shape", ["sphere", "torus", "grid"])
def test_namespace_path_matches_face_sum(shape) -> None:
    """xp=numpy and a recording namespace give the face-by-face tensor to round-off (closed:
    the totally antisymmetric path with its two accumulators; torus: harmonic fields too; grid:
    boundary), and every chunk's wide products went through the namespace."""
    from fvfviz.core.fvf import _operator_basis_by_faces

    m = validate_mesh(*{"sphere": shapes.icosphere(3), "torus": shapes.torus(40, 20),
                        "grid": shapes.grid(20, 20)}[shape])
    lb = laplacian_eigenbasis(m, 40)
    vb = vector_field_basis(m, 30, lb=lb)
    ref = _operator_basis_by_faces(m, lb, vb.fields)
    scale = np.abs(ref).max()
    assert np.abs(spectral_operators(m, lb, vb, xp=np, chunk_vertices=97) - ref).max() \
        < 1e-13 * scale
    rec = _Recording()
    got = spectral_operators(m, lb, vb, xp=rec, chunk_vertices=97, dtype=np.float32)
    assert type(got) is np.ndarray and got.shape == ref.shape
    assert np.abs(got - ref).max() < 1e-5 * scale
    chunks = -(-m.n_vertices // 97)
    wide = 2 if m.is_closed else 1  # closed: the main product and the rotated pairs within U
    assert rec.calls["matmul"] == wide * chunks and rec.calls["zeros"] == wide


def test_namespace_errors(monkeypatch) -> None:
    """xp='cupy' without CuPy, an unknown name and a non-namespace are refused, naming the fix."""
    m = validate_mesh(*shapes.icosphere(2))
    lb = laplacian_eigenbasis(m, 12)
    vb = vector_field_basis(m, 10, lb=lb)
    monkeypatch.setitem(sys.modules, "cupy", None)  # import cupy raises ImportError
    with pytest.raises(ValueError, match="needs CuPy"):
        spectral_operators(m, lb, vb, xp="cupy")
    with pytest.raises(ValueError, match="module or 'cupy'"):
        spectral_operators(m, lb, vb, xp="torch")
    with pytest.raises(TypeError, match="array namespace"):
        spectral_operators(m, lb, vb, xp=types.ModuleType("empty"))


def test_cupy_namespace_when_present() -> None:
    """On a machine with CuPy and a GPU the same path runs there (skipped otherwise)."""
    cupy = pytest.importorskip("cupy")
    try:
        cupy.zeros(1)
    except Exception as err:  # CuPy without a usable device
        pytest.skip(f"CuPy has no device: {err}")
    m = validate_mesh(*shapes.icosphere(3))
    lb = laplacian_eigenbasis(m, 30)
    vb = vector_field_basis(m, 20, lb=lb)
    ref = spectral_operators(m, lb, vb)
    assert np.abs(spectral_operators(m, lb, vb, xp="cupy") - ref).max() < 1e-12 * np.abs(ref).max()
