"""Flows of functions (fvfviz.core.flows, the flow operation) against truths: f ∘ Φ^t stays in
[min f, max f]; on the unit sphere the flow of ∇z has the closed form z ∘ Φ^t = tanh(t + atanh z)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fvfviz import _bridge
from fvfviz import core as fc
from fvfviz.core import dec, shapes, validate_mesh

from .conftest import real_mesh, real_mesh_names


def _sphere_grad_z_error(sub: int, t: float) -> tuple[float, float]:
    m = validate_mesh(*shapes.icosphere(sub))
    z = m.vertices[:, 2]
    exact = np.tanh(t + np.arctanh(np.clip(z, -1 + 1e-15, 1 - 1e-15)))
    val, unfinished = fc.flow_trace(m, dec.gradient(m, z), z, t)
    assert unfinished == 0
    w = dec.vertex_areas(m)
    return (float(np.sqrt((w * (val - exact) ** 2).sum() / (w * exact ** 2).sum())),
            float(np.abs(val - exact).max()))


def _poly(v, f):
    import pyvista as pv

    return pv.PolyData.from_regular_faces(np.asarray(v, float), np.asarray(f))


@pytest.mark.parametrize("t", [0.5, 1.0, 2.0, 3.0])
def test_flow_trace_sphere_closed_form(t) -> None:
    """z ∘ Φ^t = tanh(t + atanh z) for V = ∇z on the unit sphere (2.5k vertices): within 1% in
    relative L2 (measured 0.15-0.32%; the spectral default was 3.7% off at t = 2 and 13% at 3)
    and 0.1 pointwise (the poles, where the lines converge, carry the largest error)."""
    rel, worst = _sphere_grad_z_error(4, t)
    assert rel < 0.01 and worst < 0.1, (rel, worst)


def test_flow_trace_converges_under_refinement() -> None:
    """The error falls at least 2x per subdivision (h halves; measured about 3x)."""
    errs = [_sphere_grad_z_error(s, 2.0)[0] for s in (3, 4, 5)]
    assert errs[1] < errs[0] / 2 and errs[2] < errs[1] / 2, errs


def test_flow_trace_rotation_moves_values_by_the_angle(sphere4) -> None:
    """Under the rotation about z for angle θ, f ∘ Φ^θ(p) = f(R_θ p): x goes to x cos θ - y sin θ."""
    from .conftest import rotation_field

    x, y = sphere4.vertices[:, 0], sphere4.vertices[:, 1]
    V = rotation_field(sphere4, [0.0, 0.0, 1.0])
    for theta in (np.pi / 2, np.pi):
        val, _ = fc.flow_trace(sphere4, V, x, theta)
        exact = x * np.cos(theta) - y * np.sin(theta)
        assert np.sqrt(np.mean((val - exact) ** 2)) < 0.02
    back, _ = fc.flow_trace(sphere4, V, x, -np.pi / 2)  # backwards: +y
    assert np.sqrt(np.mean((back - y) ** 2)) < 0.02


@pytest.mark.parametrize("name", real_mesh_names())
def test_flow_stays_in_range_on_real_meshes(name) -> None:
    """A flow only moves values. The tangent part of a constant direction (not Killing: sinks and
    sources everywhere), f = x, t up to 3 times the shape's size: the default flow stays inside
    [min f, max f] to round-off (the spectral and hat exponentials left it by 4% to 1e8 of its
    width on cat-00), and a second run is bitwise identical."""
    mesh = real_mesh(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _bridge.MeshFixWarning)
        try:
            br = _bridge.bridge(mesh)
        except ValueError:
            br = _bridge.bridge(mesh.fvf_repair())
    m = br.tri
    size = float(np.abs(m.vertices - m.vertices.mean(0)).max())
    V = dec.tangent_part(m, np.tile([1.0, 0.3, 0.2], (m.n_faces, 1)))[0]
    f = m.vertices[:, 0]
    ts = [0.01 * size, 0.1 * size, size, 3 * size]
    vals, unfinished = fc.flow_trace(m, V, f, ts)
    assert unfinished == 0
    width = np.ptp(f)
    assert vals.max() <= f.max() + 1e-12 * width and vals.min() >= f.min() - 1e-12 * width
    assert np.ptp(vals[-1]) < width  # values moved (towards the sinks)
    again, _ = fc.flow_trace(m, V, f, ts)
    assert np.array_equal(vals, again)


def test_flow_filter_warns_for_unstable_exponentials() -> None:
    """The filter's default stays in range silently; the spectral exponential of a non-Killing
    field on a bumpy mesh leaves it and warns; times are validated."""
    import pyvista as pv

    import fvfviz

    v, f = shapes.icosphere(4)
    rng = np.random.default_rng(3)
    v = v * (1 + 0.15 * rng.random(len(v)))[:, None]
    s = pv.PolyData.from_regular_faces(v, f)
    s.cell_data["v"] = dec.tangent_part(_bridge.bridge(s).tri,
                                        np.tile([1.0, 0.3, 0.2], (s.n_cells, 1)))[0]
    s.point_data["x"] = s.points[:, 0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = s.fvf_flow("x", 2.0, field="v")
    assert np.ptp(out["fvf_flow"]) <= np.ptp(s["x"]) + 1e-12
    with pytest.warns(fvfviz.FlowAccuracyWarning, match="leaves the range"):
        s.fvf_flow("x", 5.0, field="v", method="spectral")
    with pytest.raises(ValueError, match="too large for the hat-basis"):
        s.fvf_flow("x", 1e9, field="v", method="hat")
    for bad, exc in ((True, TypeError), ("1.0", TypeError), ([1.0, "2"], TypeError),
                     (np.nan, ValueError), ([], ValueError)):
        with pytest.raises(exc):
            s.fvf_flow("x", bad, field="v")


def test_flow_auto_picks_spectral_only_where_it_is_right() -> None:
    """The default flow: a rotation of the sphere (Killing) with a smooth f uses the spectral
    exponential (exact, cost independent of t); ∇z (not Killing) uses the characteristics; an
    indicator f under the rotation would ring beyond the range with the spectral exponential
    (Gibbs), so it falls back to the characteristics and stays in range."""
    s = _poly(*shapes.icosphere(4))
    m = _bridge.bridge(s).tri
    s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    s.cell_data["grad z"] = dec.gradient(m, m.vertices[:, 2])
    x = s.points[:, 0]
    rot = s.fvf_flow(x, np.pi / 2, field="rot")
    assert rot.field_data["fvf_flow_method"][0] == "spectral"
    assert np.sqrt(np.mean((rot["fvf_flow"] + s.points[:, 1]) ** 2)) < 0.01
    assert s.fvf_flow(x, 1.0, field="grad z").field_data["fvf_flow_method"][0] == "trace"
    ind = (x > 0.3).astype(float)
    out = s.fvf_flow(ind, 1.0, field="rot")
    assert out.field_data["fvf_flow_method"][0] == "trace"
    assert out["fvf_flow"].min() >= -1e-12 and out["fvf_flow"].max() <= 1.0 + 1e-12


def test_flow_of_a_huge_field_is_the_rescaled_flow() -> None:
    """V x 1e300 for time t x 1e-300 is the flow of V for t (it overflowed to NaN); an overflowing
    product t |V| is refused."""
    s = _poly(*shapes.icosphere(3))
    s.cell_data["r"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    x = s.points[:, 0]
    for method in ("trace", "spectral"):
        ref = s.fvf_flow(x, 1.0, field="r", method=method)["fvf_flow"]
        big = s.fvf_flow(x, 1e-300, field=np.asarray(s["r"]) * 1e300, method=method)["fvf_flow"]
        assert np.allclose(big, ref, atol=1e-12)
    with pytest.raises(ValueError, match="overflows"):
        s.fvf_flow(x, 1e300, field=np.asarray(s["r"]) * 1e300)



# -- long flows (#31.5): composed steps of the vertex map, linear work, no smoothing ------------

def _rotation_setup():
    """The unit icosphere (2.5k vertices), V = ẑ × c per face (Killing: Φ^t turns the sphere by
    t about z), its bounding-box diagonal and area weights."""
    from fvfviz.core.flows import flow_trace_counted

    m = validate_mesh(*shapes.icosphere(4))
    V = dec.tangent_part(m, np.cross([0.0, 0.0, 1.0], m.vertices[m.faces].mean(axis=1)))[0]
    diagonal = float(np.linalg.norm(np.ptp(m.vertices, axis=0)))
    return m, V, diagonal / float(np.linalg.norm(V, axis=1).max()), dec.vertex_areas(m), \
        flow_trace_counted


def _rel_l2(w, a, b) -> float:
    return float(np.sqrt((w * (a - b) ** 2).sum() / (w * b ** 2).sum()))


def test_long_rotation_flow_against_the_closed_form() -> None:
    """x ∘ Φ^t = x cos t - y sin t for the rotation, at times that carry the fastest points 1, 4
    and 16 diagonals (0.6 to 9 turns). The flow lines of the per-face field drift from the
    rotation by an error that grows with the distance (the discretization, not the method:
    measured 1.2%, 2.7%, 5.0% relative L2), so the tolerance is 1.5% per diagonal's worth at one
    diagonal and growth no faster than linear after it; the composed flow is at least as close
    as tracing every line all the way (measured 3.7% at 4 diagonals), and it composed steps."""
    m, V, t_diag, w, counted = _rotation_setup()
    x, y = m.vertices[:, 0], m.vertices[:, 1]
    errs = {}
    for d in (1, 4, 16):
        t = d * t_diag
        r = counted(m, V, x, t)
        assert r.unfinished == 0
        errs[d] = _rel_l2(w, r.values, x * np.cos(t) - y * np.sin(t))
        if d == 4:
            assert r.steps[0] >= 1
            whole = counted(m, V, x, t, step_crossings=1 << 40)
            assert whole.steps[0] == 0
            assert errs[d] <= 1.05 * _rel_l2(w, whole.values, x * np.cos(t) - y * np.sin(t)), errs
    assert errs[1] < 0.015, errs
    assert errs[4] < 4 * errs[1] and errs[16] < 16 * errs[1] and errs[16] < 0.08, errs
    # the reversed rotation is off by far more than that
    t = 16 * t_diag
    assert _rel_l2(w, counted(m, V, x, t).values, x * np.cos(t) + y * np.sin(t)) > 0.5


def test_long_flow_keeps_a_sharp_band_sharp() -> None:
    """An indicator band |y| < 0.3 turned for 16 and 64 diagonals: the values are sampled once
    (the steps compose the map, not the values), so the area where they are neither ~0 nor ~1
    stays as small as after one diagonal (measured 6.4%, 5.5%, 5.0%; interpolating the values at
    every step, as before, smeared it to 20% and 44%), the values stay in [0, 1], and after 16
    diagonals the band is where the rotation puts it (|y'| < 0.3 for y' = x sin t + y cos t) on
    all but a thin rim."""
    m, V, t_diag, w, counted = _rotation_setup()
    x, y = m.vertices[:, 0], m.vertices[:, 1]
    band = (np.abs(y) < 0.3).astype(float)

    def blurred(v):
        return float((w * ((v > 0.05) & (v < 0.95))).sum() / w.sum())

    base = blurred(counted(m, V, band, t_diag).values)
    for d in (16, 64):
        t = d * t_diag
        r = counted(m, V, band, t)
        assert r.values.min() >= 0.0 and r.values.max() <= 1.0 + 1e-12
        assert blurred(r.values) <= 1.5 * base, (d, blurred(r.values), base)
        if d == 16:
            moved = (np.abs(x * np.sin(t) + y * np.cos(t)) < 0.3).astype(float)
            wrong = float((w * (np.abs(r.values - moved) > 0.5)).sum() / w.sum())
            assert wrong < 0.1, wrong


def test_long_flow_work_grows_linearly_with_a_small_constant() -> None:
    """The tracer's counted work (face crossings of the traced lines plus points located by the
    composed steps, per vertex) for 4, 16 and 64 diagonals: it grows linearly (the increment per
    diagonal from 16 to 64 no larger than from 4 to 16), and at 64 diagonals it is under a tenth
    of what tracing every line all the way costs per diagonal (measured: 3.4 against 75 crossings
    per vertex and diagonal)."""
    m, V, t_diag, _, counted = _rotation_setup()
    x = m.vertices[:, 0]
    n = m.n_vertices
    work = {}
    for d in (4, 16, 64):
        r = counted(m, V, x, d * t_diag)
        work[d] = (r.crossings + r.located) / n
    whole = counted(m, V, x, t_diag, step_crossings=1 << 40).crossings / n  # one diagonal
    assert (work[64] - work[16]) / 48 <= 1.1 * (work[16] - work[4]) / 12 + 0.5, work
    assert work[64] / 64 < 0.1 * whole, (work, whole)


def test_composed_gradient_flow_against_the_closed_form() -> None:
    """The flow of ∇z (not Killing: a source and a sink) composed of steps: z ∘ Φ^3 =
    tanh(3 + atanh z) within 0.5% relative L2 with 1-5 steps (measured 0.33% and 0.5%, the
    uncomposed trace 0.32%): the first step is traced from the vertices, so no map is interpolated
    where the lines leave the source."""
    m = validate_mesh(*shapes.icosphere(4))
    z = m.vertices[:, 2]
    w = dec.vertex_areas(m)
    from fvfviz.core.flows import flow_trace_counted

    exact = np.tanh(3.0 + np.arctanh(np.clip(z, -1 + 1e-15, 1 - 1e-15)))
    for crossings in (32, 8):
        r = flow_trace_counted(m, dec.gradient(m, z), z, 3.0, step_crossings=crossings)
        assert r.steps[0] >= 1
        assert _rel_l2(w, r.values, exact) < 0.0075, (crossings, _rel_l2(w, r.values, exact))


def test_flow_trace_refuses_bad_steps_and_shapes() -> None:
    """step_crossings must be an int >= 1 and f one value per vertex, each named."""
    m = validate_mesh(*shapes.icosphere(2))
    V = dec.gradient(m, m.vertices[:, 2])
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="step_crossings"):
            fc.flow_trace(m, V, m.vertices[:, 2], 1.0, step_crossings=bad)
    with pytest.raises(ValueError, match="one value per vertex"):
        fc.flow_trace(m, V, m.vertices[:5, 2], 1.0)
