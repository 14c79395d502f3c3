"""Exact flow lines on the surface (fvfviz.core.trace, through the streamlines): fields on
small pieces, very long times."""

from __future__ import annotations

import numpy as np
import pytest

from fvfviz import _bridge
from fvfviz.core import dec, shapes


def _poly(v, f):
    import pyvista as pv

    return pv.PolyData.from_regular_faces(np.asarray(v, float), np.asarray(f))


def _two_pieces(v1, f1, v2, f2, offset):
    return _poly(np.vstack([v1, v2 + offset]), np.vstack([f1, f2 + len(v1)]))


def test_streamlines_of_a_field_on_a_small_piece() -> None:
    """A field that lives on a small piece (zero elsewhere): the default time follows the speed
    where the field is (it reached 1e17 with the median over all faces) and the seeds go there,
    so lines are drawn."""
    v, f = shapes.icosphere(3)
    mesh = _two_pieces(v, f, 0.1 * v, f, [3.0, 0.0, 0.0])
    c = np.asarray(mesh.cell_centers().points)
    V = np.where((c[:, 0] > 2)[:, None], np.cross([0.0, 0.0, 1.0], c - [3.0, 0, 0]), 1e-18)
    mesh.cell_data["v"] = dec.tangent_part(_bridge.bridge(mesh).tri, V)[0]
    lines = mesh.fvf_streamlines("v", n_seeds=20)
    assert lines.n_lines > 10
    assert lines.field_data["time"][0] < 100
    assert (lines.points[:, 0] > 2).all()


def test_streamlines_are_bounded_for_very_long_times() -> None:
    """A rotation for time 1e4: lines stop at the crossing bound with a warning instead of
    running for minutes."""
    s = _poly(*shapes.icosphere(3))
    s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    with pytest.warns(UserWarning, match="stopped after 2000 face crossings"):
        lines = s.fvf_streamlines("rot", n_seeds=5, time=1e4)
    assert lines.n_lines == 10 and lines.n_points <= 10 * 2001

