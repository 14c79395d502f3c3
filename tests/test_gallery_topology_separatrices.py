"""The cow's topology panels colour each separatrix by its kind: ``separatrices`` (in
``gallery/plot_topology.py``) returns the unstable (+1) or the stable (-1) lines of an
``fvf_topology`` output, never the other kind nor the critical points."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from .test_gallery_claims import load


def _topology() -> pv.PolyData:
    """Two critical points (verts) and three separatrices (lines): +1 along x at y = 0 and y = 2,
    -1 along x at y = 1, laid out as ``fvf_topology`` lays them (verts first)."""
    pts = np.array([[0, 0, 0], [5, 5, 0],
                    [0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0], [1, 2, 0]], float)
    top = pv.PolyData(pts, verts=[1, 0, 1, 1], lines=[2, 2, 3, 2, 4, 5, 2, 6, 7])
    top.cell_data["direction"] = np.array([0, 0, 1, -1, 1])
    return top


def test_separatrices_by_direction() -> None:
    g = load("plot_topology", "separatrices")
    top = _topology()
    unstable, stable = g.separatrices(top, 1), g.separatrices(top, -1)
    assert unstable.n_lines == 2 and stable.n_lines == 1
    assert unstable.n_verts == 0 and stable.n_verts == 0  # no critical point among them
    assert sorted(set(np.asarray(unstable.points)[:, 1].tolist())) == [0.0, 2.0]
    assert set(np.asarray(stable.points)[:, 1].tolist()) == {1.0}


def test_separatrices_none_of_a_kind_and_bad_direction() -> None:
    g = load("plot_topology", "separatrices")
    top = _topology()
    top.cell_data["direction"] = np.array([0, 0, 1, 1, 1])
    assert g.separatrices(top, -1).n_points == 0
    with pytest.raises(ValueError, match="direction must be"):
        g.separatrices(top, 0)


def test_shared_marks_only_where_the_other_kind_runs_alongside() -> None:
    """A stable line along an unstable one (0.01 apart, mid-segment: the distance is to the
    lines, not their points) is shared; the part that turns away (1 apart) is not."""
    g = load("plot_topology", "shared")
    unstable = pv.PolyData(np.array([[0, 0, 0], [4, 0, 0]], float), lines=[2, 0, 1])
    stable = pv.PolyData(np.array([[1, 0.01, 0], [2, 0.01, 0], [3, 1.0, 0]], float),
                         lines=[3, 0, 1, 2])
    assert g.shared(stable, unstable, tol=0.05).tolist() == [True, True, False]
    assert g.shared(stable, unstable, tol=0.005).tolist() == [False, False, False]
    assert not g.shared(stable, pv.PolyData(), tol=0.05).any()
    with pytest.raises(ValueError, match="tol must be"):
        g.shared(stable, unstable, tol=0.0)
