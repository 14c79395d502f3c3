"""Streamlines (geometry), glyphs, LIC and figures (image regression), animations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import pyvista as pv

import fvfviz
from fvfviz import datasets
from fvfviz.core import shapes, validate_mesh
from fvfviz.core import trace as tr

from .images import check_image


@pytest.fixture(scope="module")
def sphere() -> pv.PolyData:
    s = datasets.sphere(4)
    s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    return s


def test_streamlines_are_circles_on_sphere(sphere) -> None:
    """Rotation about z: each line keeps its height and radius (closed circles after 2π)."""
    lines = sphere.fvf_streamlines("rot", n_seeds=30, time=2 * np.pi, direction="forward")
    assert lines.n_lines == 30
    pts = lines.points
    assert np.abs(np.linalg.norm(pts, axis=1) - 1).max() < 0.01  # on the (unit) surface
    offs = np.r_[0, np.cumsum([lines.get_cell(k).n_points for k in range(lines.n_lines)])]
    for k in range(lines.n_lines):
        L = pts[offs[k]:offs[k + 1]]
        r = np.hypot(L[:, 0], L[:, 1])
        # flat facets: deviations of O(h²) ≈ 0.005 at level 4, absolute (also near the poles)
        assert np.ptp(L[:, 2]) < 0.005 and np.ptp(r) < 0.005
        assert np.linalg.norm(L[0] - L[-1]) < 0.05  # closed after one turn
    assert set(lines.point_data) >= {"speed", "seed_id", "time"}


def test_streamline_time_is_respected(sphere) -> None:
    """Speed |e_z × p| = r: a line of time t has arc length t·r (polygon inscribed: ≤)."""
    lines = sphere.fvf_streamlines("rot", n_seeds=10, time=1.0, direction="forward")
    for k in range(lines.n_lines):
        L = lines.get_cell(k).points
        r = np.hypot(L[:, 0], L[:, 1]).mean()
        length = np.linalg.norm(np.diff(L, axis=0), axis=1).sum()
        assert abs(length - r) < 0.02 * max(r, 0.05)


def test_streamlines_both_directions_and_seeds(sphere) -> None:
    both = sphere.fvf_streamlines("rot", seeds=[[1.0, 0, 0], [0, 1.0, 0]], time=0.5)
    assert both.n_lines == 4
    t = both.point_data["time"]
    assert t.min() == pytest.approx(-0.5) and t.max() == pytest.approx(0.5)
    alias = sphere.fvf_streamlines("rot", seed=[[1.0, 0, 0], [0, 1.0, 0]], time=0.5)
    assert np.array_equal(alias.points, both.points)
    with pytest.raises(TypeError, match="not both"):
        sphere.fvf_streamlines("rot", seed=[[1.0, 0, 0]], seeds=[[1.0, 0, 0]])


def test_streamlines_stop_at_boundary() -> None:
    m = validate_mesh(*shapes.grid(10, 10))
    V = np.tile([1.0, 0.0, 0.0], (m.n_faces, 1))
    fl = tr.trace(m, V, [0], time=100.0, direction="forward")
    assert fl.points[-1, 0] == pytest.approx(1.0)  # ran to the right edge and stopped
    assert fl.times[-1] < 1.01


def test_glyphs(sphere) -> None:
    g = sphere.fvf_glyphs("rot", n_glyphs=40)
    single = pv.Arrow()
    assert g.n_points == 40 * single.n_points


def test_even_faces_deterministic(sphere) -> None:
    m = validate_mesh(np.asarray(sphere.points, float), sphere.regular_faces)
    assert np.array_equal(tr.even_faces(m, 50), tr.even_faces(m, 50))


def test_plot_field_deterministic_and_matches_reference(sphere, tmp_path) -> None:
    a = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "a.png", window_size=(400, 300),
                          n_seeds=40)
    b = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "b.png", window_size=(400, 300),
                          n_seeds=40)
    assert a is not None and b is not None and np.array_equal(a, b)
    assert (tmp_path / "a.png").is_file()
    assert a.std() > 10  # not blank
    check_image(tmp_path / "a.png", "sphere_rotation")


def test_plot_field_lic_and_glyphs(sphere, tmp_path) -> None:
    img = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "lic.png", lic=True,
                            glyphs=True, window_size=(400, 300), n_seeds=20)
    assert img is not None and img.std() > 10
    check_image(tmp_path / "lic.png", "sphere_rotation_lic")


def test_akvf_figure_torus(tmp_path) -> None:
    out = datasets.torus(64, 32).fvf_akvf(1)
    img = fvfviz.plot_field(out, "akvf_0", screenshot=tmp_path / "t.png", window_size=(400, 300))
    assert img is not None
    check_image(tmp_path / "t.png", "torus_akvf0")


def test_animate_flow_gif(sphere, tmp_path) -> None:
    import imageio.v3 as iio

    s = sphere.copy()
    s.point_data["x"] = s.points[:, 0]
    path = fvfviz.animate_flow(s, "x", [0.0, 0.5, 1.0], tmp_path / "flow.gif", field="rot",
                               window_size=(200, 150), progress=False)
    frames = iio.imread(path, index=None)
    assert frames.shape[0] == 3 and not np.array_equal(frames[0], frames[2])


def test_animate_flow_mp4(sphere, tmp_path) -> None:
    import imageio.v2 as iio2

    s = sphere.copy()
    s.point_data["x"] = s.points[:, 0]
    path = fvfviz.animate_flow(s, "x", [0.0, 0.5, 1.0, 1.5], tmp_path / "flow.mp4", field="rot",
                               window_size=(200, 150), progress=False)
    with iio2.get_reader(path) as reader:
        frames = [np.asarray(f, dtype=float) for f in reader]
    assert len(frames) == 4 and frames[0].shape[:2] == (150, 200)
    assert np.abs(frames[0] - frames[3]).mean() > 1  # the function moved


def test_saved_results_roundtrip_vtp(sphere, tmp_path) -> None:
    out = sphere.fvf_akvf(2)
    out.save(tmp_path / "r.vtp")
    back = pv.read(tmp_path / "r.vtp")
    for name in ("akvf_0", "akvf_1", "akvf_residuals", "fvf_n_functions"):
        assert np.array_equal(np.asarray(back[name] if name in back.array_names else
                                          back.field_data[name]), np.asarray(
            out[name] if name in out.array_names else out.field_data[name]))


def test_plot_panels_rows_own_colour_ranges_and_cameras(sphere, tmp_path) -> None:
    """Two rows of two panels; each panel keeps its own colour range (PyVista would share one
    bar between equal titles) and its own camera; a bad row count is refused."""
    import imageio.v3 as iio

    big = sphere.copy()
    big.cell_data["rot"] = 1000.0 * np.asarray(sphere.cell_data["rot"])
    panels = [{"mesh": sphere, "field": "rot"}, {"mesh": big, "field": "rot"},
              {"mesh": sphere, "scalars": sphere.points[:, 2], "title": "z",
               "camera_position": "xy"},
              {"mesh": sphere, "field": "rot", "camera_position": "yz"}]
    path = tmp_path / "panels.png"
    assert fvfviz.plot_panels(panels, path, panel_size=(200, 150), rows=2) is None
    img = iio.imread(path)
    assert img.shape[:2] == (300, 400)
    # same field up to a factor 1000: with separate ranges the two surfaces look alike (left
    # of the bars, whose labels differ: 0.8 and 800)
    a, b = (np.asarray(img[:150, k * 200:k * 200 + 150], float) for k in (0, 1))
    assert np.abs(a - b).mean() < 1.0
    with pytest.raises(ValueError, match="rows must be"):
        fvfviz.plot_panels(panels, path, rows=5)


def test_barycentric_recovers_known_weights_and_clamps_outside() -> None:
    """Points built from known weights (inside, and lifted off the plane along the normal) give
    those weights back; a point outside is clamped to the triangle (no negative weight)."""
    rng = np.random.default_rng(2)
    tri = rng.standard_normal((50, 3, 3))
    w = rng.dirichlet([1.0, 1.0, 1.0], 50)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    q = np.einsum("ki,kic->kc", w, tri) + 0.3 * n
    np.testing.assert_allclose(tr.barycentric(tri, q), w, atol=1e-9)
    out = tr.barycentric(tri[:1], 2 * tri[:1, 1] - tri[:1, 0])  # beyond corner 1
    assert (out >= 0).all() and abs(out.sum() - 1) < 1e-12 and out[0, 0] == 0


#: Real-mesh readability (#30), measured at 800x600 on each model's first AKVF.
#: Share of the object's pixels in the lowest tenth of viridis: old defaults (linear, 0..99.5%
#: clipped at 1.5x) bunny 0.18, spot 0.20, camel pose 1 0.44 (its norm sits in a leg); new
#: (area-weighted 2-98%, log past two decades) 0.12, 0.23, 0.09.
DARK_SHARE_MAX = {"camel-gallop-01": 0.2, "bunny": 0.16}
#: LIC luminance standard deviation over the object: old (multiplied, intensity 0.8) 20, 15, 9.5;
#: then (blended 0.55, contrast of LIC and colour enhanced: ghost bands) 44, 39, 37; the LIC's
#: contrast alone enhanced, blended: 16-18; now (the LIC stretched, the colour multiplied by
#: clamp(0.2 + LIC)) camel 26.5.
LIC_LUMINANCE_STD_MIN = 25.0
#: Median HSV saturation of the LIC's object pixels: the colour map's colours must show, not a
#: washed-out grey (camel: blended 0.26; multiplied 0.72).
LIC_SATURATION_MIN = 0.5


@pytest.fixture(scope="module")
def akvf_models() -> dict[str, pv.PolyData]:
    return {name: datasets.model(name).fvf_akvf(1) for name in ("camel-gallop-01", "bunny")}


@pytest.mark.filterwarnings("ignore")
@pytest.mark.parametrize("name", ["camel-gallop-01", "bunny"])
def test_real_mesh_norm_not_uniformly_dark(akvf_models, name, tmp_path) -> None:
    """A field concentrated on a thin part (the camel's leg) must not leave the body dark."""
    from .images import dark_share

    img = fvfviz.plot_field(akvf_models[name], "akvf_0", screenshot=tmp_path / "f.png",
                            window_size=(800, 600))
    assert dark_share(img) < DARK_SHARE_MAX[name]


@pytest.mark.filterwarnings("ignore")
def test_real_mesh_lic_has_contrast_and_fills_panel(akvf_models, tmp_path) -> None:
    """The LIC has contrast (luminance spread) and the colour map shows through (saturated, not
    the grey of a blended texture); the object fills the panel."""
    from .images import object_mask

    img = fvfviz.plot_field(akvf_models["camel-gallop-01"], "akvf_0", lic=True,
                            streamlines=False, screenshot=tmp_path / "l.png",
                            window_size=(800, 600))
    mask = object_mask(img)
    rgb = np.asarray(img, float)[..., :3] / 255.0
    lum = rgb.mean(axis=2) * 255.0
    assert lum[mask].std() > LIC_LUMINANCE_STD_MIN
    top, low = rgb.max(axis=2), rgb.min(axis=2)
    saturation = (top - low) / np.maximum(top, 1e-9)
    assert np.median(saturation[mask]) > LIC_SATURATION_MIN
    # framing: the object spans most of the free width or height (old 'iso' framing: 0.69)
    rows, cols = np.nonzero(mask)
    span = max(np.ptp(rows) / img.shape[0], np.ptp(cols) / (0.84 * img.shape[1]))
    assert span > 0.8


def _text_boxes(img: np.ndarray) -> list[tuple[int, int]]:
    """Row ranges of the text blocks in the colour bar's label column (dark pixels right of the
    bar's colour strip), top to bottom."""
    a = np.asarray(img, float)[..., :3]
    w = a.shape[1]
    col = a[:, int(0.87 * w):, :]
    strip = col.std(axis=2) > 25  # the coloured bar itself
    dark = (col.mean(axis=2) < 150) & ~strip
    return _runs(dark.any(axis=1))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, stop)`` of each run of True in the 1-d ``mask``, in order."""
    edges = np.diff(np.r_[0, np.asarray(mask, dtype=np.int8), 0])
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(),
                    strict=True))


@pytest.mark.parametrize("size", [(320, 240), (800, 600)])
def test_colour_bar_title_clear_of_labels(sphere, tmp_path, size) -> None:
    """The title and the top label are separate text blocks at least 6 px apart (old: 2 px at
    800x600, the title touching its top label; clipped at the right edge at 320x240); new 11 px."""
    img = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "b.png", window_size=size,
                            streamlines=False)
    boxes = _text_boxes(img)
    assert len(boxes) >= 4, boxes  # title + 3 labels
    gaps = [b[0] - a[1] for a, b in itertools.pairwise(boxes)]
    assert min(gaps) >= 6
    a = np.asarray(img, float)[..., :3]
    assert (a[:, -2:].mean(axis=2) > 240).all()  # nothing clipped at the right edge


def test_robust_clim_weights_outliers_and_log() -> None:
    """The range ignores 1% outliers, is of the area (not the cell count), and goes log only
    when it spans decades; a constant field gets (0, value)."""
    from fvfviz.render import robust_clim

    rng = np.random.default_rng(0)
    v = rng.uniform(1.0, 2.0, 1000)
    v[:10] = 1e4  # outlier cells
    (lo, hi), log = robust_clim(v)
    assert 1.0 <= lo < 1.1 and 1.9 < hi <= 2.0 and not log
    # 900 tiny cells of value 10 (a finely meshed thin part) and 100 big cells in [1, 2]: by
    # area the surface is in [1, 2]; by count, 90% of it would be at 10
    vals = np.r_[np.full(900, 10.0), np.linspace(1.0, 2.0, 100)]
    area = np.r_[np.full(900, 1e-4), np.full(100, 1.0)]
    assert robust_clim(vals, weights=area)[0][1] < 2.0
    assert robust_clim(vals)[0][1] == 10.0
    (lo, hi), log = robust_clim(np.geomspace(1e-6, 10.0, 500))
    assert log and lo > 0 and hi / lo > 1e3
    assert robust_clim(np.full(50, 3.0)) == ((0.0, 3.0), False)
    with pytest.raises(ValueError, match="weights"):
        robust_clim(v, weights=np.ones(3))


def test_typeset_mathtext_kept_or_made_unicode(monkeypatch) -> None:
    """With matplotlib a ``$...$`` span goes to VTK's mathtext (``|`` as ``\\vert``: VTK's
    mathtext splits table cells at ``|``); without it the span becomes unicode text that reads
    (no dollars left); text without ``$`` is untouched either way."""
    from fvfviz import render

    assert render._typeset("plain [V1, V2]") == ("plain [V1, V2]", False)
    assert render._typeset(r"$N_D = 16$, $|V|$") == (r"$N_D = 16$, $\vert V\vert $", True)
    monkeypatch.setattr(render, "_mathtext_available", lambda: False)
    text, math = render._typeset(r"$f\circ\Phi^t$ for $N_D = 16$, $V_1$, $\|V\|$, $x^{-1}$")
    assert not math and "$" not in text and "\\" not in text
    assert text == "f\u2218\u03a6\u1d57 for N_D = 16, V\u2081, \u2016V\u2016, x\u207b\u00b9"


def _ink_groups(img: np.ndarray, rows: slice) -> list[tuple[int, int]]:
    """(top, bottom) ink rows of each run of dark columns in ``img[rows]`` (one per glyph group)."""
    a = np.asarray(img, float)[rows, :, :3].mean(axis=2) < 128
    groups = []
    for start, stop in _runs(a.any(axis=0)):
        ink = np.nonzero(a[:, start:stop].any(axis=1))[0]
        groups.append((int(ink.min()), int(ink.max())))
    return groups


def test_title_mathtext_typesets_subscript(monkeypatch) -> None:
    """``$\\mathrm{H}_2$`` renders as two glyphs, the 2 lower and smaller (a subscript; 28 px
    title on a 720 px panel: H rows 11-29, 2 rows 21-33), in the serif family (the old titles
    gave mathtext the font-file family, which it draws sans-serif). Without matplotlib the
    title reads ``H₂``."""
    from fvfviz import render

    def title_glyphs(title: str) -> list[tuple[int, int]]:
        p = pv.Plotter(off_screen=True, window_size=(300, 720), theme=pv.themes.DocumentTheme())
        actor = render._add_title(p, title, font_size=14)
        assert actor.GetTextProperty().GetFontFamilyAsString() == "Times"  # serif (old: sans)
        with render.mathtext_style():
            img = np.asarray(p.screenshot(return_img=True))
        p.close()
        return _ink_groups(img, slice(0, 80))

    groups = title_glyphs(r"$\mathrm{H}_2$")
    assert len(groups) == 2, groups
    (h_top, h_bot), (s_top, s_bot) = groups
    assert s_bot >= h_bot + 2 and s_bot - s_top < 0.8 * (h_bot - h_top), groups
    # a bare | made VTK's mathtext fail and draw the source (13 glyphs): now |, x, |
    assert len(title_glyphs(r"$|\mathrm{x}|$")) == 3
    monkeypatch.setattr(render, "_mathtext_available", lambda: False)
    p = pv.Plotter(off_screen=True, window_size=(300, 200))
    assert render._add_title(p, r"$\mathrm{H}_2$").GetInput() == "H\u2082"
    p.close()


def test_mathtext_style_restores_rcparams() -> None:
    import matplotlib

    from fvfviz.render import MATHTEXT_FONTSET, mathtext_style

    before = matplotlib.rcParams["mathtext.fontset"]
    with mathtext_style():
        assert matplotlib.rcParams["mathtext.fontset"] == MATHTEXT_FONTSET
    assert matplotlib.rcParams["mathtext.fontset"] == before


def test_arrowheads_point_downstream_on_rotation(sphere) -> None:
    """On the rotation e_z × p each arrowhead's axis (base midpoint to tip) is tangent to the
    sphere and along +e_z × tip (a flipped sign gives -1); one per seed with direction "both"
    (backward lines end at their seed, not downstream); the halo's base is ``outset`` behind."""
    from fvfviz.render import arrowhead_tips, arrowheads

    lines = sphere.fvf_streamlines("rot", n_seeds=25, time=0.8)
    tips, dirs = arrowhead_tips(lines)
    assert len(tips) == 25
    tri = arrowheads(sphere, tips, dirs, length=0.05)
    pts = np.asarray(tri.points).reshape(-1, 3, 3)
    axis = pts[:, 0] - pts[:, 1:].mean(axis=1)
    np.testing.assert_allclose(np.linalg.norm(axis, axis=1), 0.05, rtol=1e-9)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    want = np.cross([0.0, 0.0, 1.0], tips)
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", axis, want).min() > 0.98
    radial = tips / np.linalg.norm(tips, axis=1, keepdims=True)
    assert np.abs(np.einsum("ij,ij->i", axis, radial)).max() < 0.05
    np.testing.assert_allclose(pts[:, 0], tips, atol=1e-12)
    halo = np.asarray(arrowheads(sphere, tips, dirs, length=0.05, outset=0.01).points
                      ).reshape(-1, 3, 3)
    gap = np.einsum("ij,ij->i", pts[:, 1:].mean(axis=1) - halo[:, 1:].mean(axis=1), axis)
    np.testing.assert_allclose(gap, 0.01, rtol=1e-9)


def test_plot_field_arrowheads_drawn_in_line_colour(sphere, tmp_path) -> None:
    """``arrowheads=True`` adds filled heads: more pixels of the line colour than the lines
    alone (measured 400x300: 1.37x the black pixels with the slim heads of aspect 0.5 and
    none at the silhouette; 2.5x with the old wide ones); a black line gets a white halo."""
    from fvfviz.render import halo_for

    assert halo_for("black") == "white" and halo_for("white") != "white"
    kw = {"window_size": (400, 300), "n_seeds": 30, "line_color": "black", "line_width": 2.0}
    plain = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "a.png", **kw)
    heads = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "b.png", arrowheads=True, **kw)
    assert plain is not None and heads is not None
    black = [int((np.asarray(i, float)[..., :3].max(axis=2) < 40).sum()) for i in (plain, heads)]
    assert black[1] > 1.25 * black[0], black
    check_image(tmp_path / "b.png", "sphere_rotation_arrowheads")


@pytest.mark.parametrize(("lo", "hi", "log", "want"), [
    (0.0, 1.0, False, [0.0, 0.5, 1.0]),
    (0.22, 1.0, False, [0.4, 0.6, 0.8, 1.0]),  # step 0.5 leaves two: 0.2 gives four
    (0.0, 0.0035, False, [0.0, 0.001, 0.002, 0.003]),
    (1.3, 7.9, False, [2.0, 4.0, 6.0]),
    (-1.0, 1.0, False, [-1.0, 0.0, 1.0]),
    (1e-4, 0.3, True, [1e-4, 1e-3, 1e-2, 1e-1]),  # decades
    (0.05, 3.0, True, [0.1, 0.3, 1.0, 3.0]),  # two decades: 1-3 per decade
    (0.3, 0.9, True, [0.4, 0.6, 0.8]),  # under a decade: linear round values
])
def test_nice_ticks_hand_computed(lo, hi, log, want) -> None:
    from fvfviz.render import nice_ticks, tick_format

    ticks = nice_ticks(lo, hi, log=log)
    np.testing.assert_allclose(ticks, want, rtol=1e-12, atol=1e-15)
    labels = [tick_format(ticks) % t for t in ticks]
    assert len(set(labels)) == len(labels) and all(len(s) <= 6 for s in labels), labels


def test_colour_bar_labels_round_and_large(sphere) -> None:
    """The bar's labels are the nice ticks of its range (a log bar's too) and at least 60% of
    its title's size, at the figure size and at a small window (old: 0.22, 0.61, 1 at 3 evenly
    spaced places)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy

    from fvfviz.render import nice_ticks

    for size, kw in [((800, 720), {"clim": (0.22, 1.0)}),
                     ((320, 240), {"clim": (1e-4, 0.3), "log_scale": True})]:
        p = fvfviz.render.field_plotter(sphere, "rot", streamlines=False, off_screen=True,
                                        window_size=size, **kw)
        bar = next(iter(p.scalar_bars.values()))
        assert bar.GetUseCustomLabels()
        np.testing.assert_allclose(vtk_to_numpy(bar.GetCustomLabels()),
                                   nice_ticks(*kw["clim"], log="log_scale" in kw))
        title, label = bar.GetTitleTextProperty(), bar.GetLabelTextProperty()
        assert label.GetFontSize() >= 0.6 * title.GetFontSize()
        p.close()


def test_above_color_marks_norms_above_the_range(sphere, tmp_path) -> None:
    """With ``clim`` (0.2, 0.5) on the rotation (|V| = distance from the axis, up to 1) the band
    around the equator is above the range: red, and the bar gets a "> 0.5" box; without
    ``above_color`` no pixel is that red (the map's top is yellow)."""
    def red_share(img: np.ndarray) -> float:
        a = np.asarray(img, float)[..., :3]
        return float(((a[..., 0] > 150) & (a[..., 1] < 80) & (a[..., 2] < 80)).mean())

    kw = {"window_size": (400, 300), "streamlines": False, "clim": (0.2, 0.5)}
    plain = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "a.png", **kw)
    marked = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "b.png",
                               above_color="#e31a1c", **kw)
    assert red_share(plain) == 0.0
    assert red_share(marked) > 0.1  # |V| > 0.5 is 87% of the sphere's area, seen from iso
    p = fvfviz.render.field_plotter(sphere, "rot", off_screen=True, above_color="red", **kw)
    bar = next(iter(p.scalar_bars.values()))
    assert bar.GetDrawAboveRangeSwatch() and bar.GetAboveRangeAnnotation() == "> 0.5"
    p.close()


def test_above_color_in_scalar_panels(sphere, tmp_path) -> None:
    """A scalar panel's ``above_color``: the sphere's z above ``clim`` (0, 0.5) (its top cap,
    seen from the side) is red, with a "> 0.5" box on the bar; without it, no pixel is red."""
    import imageio.v3 as iio

    def red_share(path) -> float:
        a = np.asarray(iio.imread(path), float)[..., :3]
        return float(((a[..., 0] > 150) & (a[..., 1] < 80) & (a[..., 2] < 80)).mean())

    z = np.asarray(sphere.points)[:, 2]
    for name, extra in (("plain", {}), ("marked", {"above_color": "#e31a1c"})):
        fvfviz.plot_panels([{"mesh": sphere, "scalars": z, "title": "z", "clim": (0.0, 0.5),
                             **extra}], tmp_path / f"{name}.png", panel_size=(400, 300),
                           camera_position="xz")
    assert red_share(tmp_path / "plain.png") == 0.0
    assert red_share(tmp_path / "marked.png") > 0.03  # z > 0.5: the top sixth of the height


def test_title_clear_of_the_object(sphere, tmp_path) -> None:
    """With a title the object is framed below it: its top row is under the title's bottom
    (old framing: the sphere's top at 4% of the height, under the 12 px title at 300 px)."""
    from fvfviz.render import title_bottom

    img = fvfviz.plot_field(sphere, "rot", screenshot=tmp_path / "t.png", window_size=(400, 300),
                            streamlines=False, title="A title")
    assert img is not None
    rgb = np.asarray(img, float)[..., :3]
    top, low = rgb.max(axis=2), rgb.min(axis=2)
    surface = ((top - low) > 40)[:, : int(0.8 * img.shape[1])]  # viridis, not the black title
    p = pv.Plotter(off_screen=True, window_size=(400, 300))
    limit = (1.0 - title_bottom(p, font_size=12)) * img.shape[0]
    p.close()
    rows = np.nonzero(surface.any(axis=1))[0]
    assert rows.min() >= limit - 1, (rows.min(), limit)
    assert rows.max() - rows.min() > 0.75 * img.shape[0]  # still fills the panel


def test_bar_title_mathtext_serif_and_plain_fallback(sphere, monkeypatch) -> None:
    """A ``$...$`` bar title goes to mathtext in the serif family, ``|`` as ``\\vert``; without
    matplotlib it is unicode text in the titles' font file."""
    from fvfviz import render

    def bar_of(title: str):
        p = render.field_plotter(sphere, "rot", streamlines=False, off_screen=True,
                                 window_size=(400, 300), bar_title=title)
        bar = next(iter(p.scalar_bars.values()))
        out = bar.GetTitle().rstrip(), bar.GetTitleTextProperty().GetFontFamilyAsString()
        p.close()
        return out

    assert bar_of(r"$|D_V f|$") == (r"$\vert D_V f\vert $", "Times")
    monkeypatch.setattr(render, "_mathtext_available", lambda: False)
    assert bar_of(r"$|D_V f|$") == ("\u2223D_V f\u2223", "File")


def _ink_rows(a: np.ndarray) -> tuple[int, int]:
    """First and last row holding dark ink (mean < 100) in the RGB crop ``a``."""
    rows = np.nonzero((np.asarray(a, float)[..., :3].mean(axis=2) < 100).any(axis=1))[0]
    return int(rows.min()), int(rows.max())


def test_text_prints_at_the_figure_width(sphere, tmp_path) -> None:
    """A 4-column figure printed 7 in wide: the title's capital H is at least 0.7 em of
    8 pt and the bar's digits 0.7 em of 6.5 pt (DejaVu Serif: cap and digit height 0.73 em).
    1600 px wide = 228.6 px/in: 8 pt = 25.4 px, 6.5 pt = 20.6 px. Old sizing (by the 360 px
    panel's height only): title 14 px (H 10 px), labels 12 px (digits 9 px); new: H 19, 15."""
    import imageio.v3 as iio

    from fvfviz.render import PRINT_LABEL_POINTS, PRINT_TITLE_POINTS, PRINT_WIDTH_INCHES

    panels = [{"mesh": sphere, "scalars": sphere.points[:, 2], "title": "H", "bar_title": "B"}
              for _ in range(4)]
    path = tmp_path / "four.png"
    fvfviz.plot_panels(panels, path, panel_size=(400, 360))
    img = iio.imread(path)
    per_point = img.shape[1] / (72.0 * PRINT_WIDTH_INCHES)
    top, bottom = _ink_rows(img[:40, :200])
    assert bottom - top + 1 >= 0.7 * PRINT_TITLE_POINTS * per_point, (top, bottom)
    last = img[:, 3 * 400:]
    boxes = _text_boxes(last)
    assert len(boxes) >= 4, boxes  # bar title + 3 labels (1, 0, -1)
    digits = max(b - a for a, b in boxes[1:])
    assert digits >= 0.7 * PRINT_LABEL_POINTS * per_point, boxes
    a = np.asarray(last, float)[..., :3]
    assert (a[:, -3:].mean(axis=2) > 240).all()  # the larger labels are not clipped


def test_share_clim_one_bar_per_row(sphere, tmp_path) -> None:
    """With ``share_clim`` two rows of two compared field panels show the shared bar only on
    the last panel of each row (old: on all four); the others frame their surface in the freed
    width (centre near 0.49 of the panel, not 0.42); ``show_bar=False`` drops a bar."""
    import imageio.v3 as iio

    def coloured(a: np.ndarray) -> np.ndarray:
        rgb = np.asarray(a, float)[..., :3]
        return (rgb.max(axis=2) - rgb.min(axis=2)) > 40  # viridis, not black, white or grey

    path = tmp_path / "shared.png"
    panels = [{"mesh": sphere, "field": "rot", "streamlines": False} for _ in range(4)]
    fvfviz.plot_panels(panels, path, panel_size=(200, 150), rows=2, share_clim=True)
    img = iio.imread(path)
    bar_cols, centres = [], []
    for k in range(4):
        c = coloured(img[(k // 2) * 150:(k // 2 + 1) * 150, (k % 2) * 200:(k % 2 + 1) * 200])
        crop = np.asarray(img[(k // 2) * 150:(k // 2 + 1) * 150, (k % 2) * 200:(k % 2 + 1) * 200],
                          float)[..., :3]
        bar_cols.append(int((crop[:, 172:].mean(axis=2) < 200).any(axis=0).sum()))  # labels
        centres.append(float(np.nonzero(c[:, :160].any(axis=0))[0].mean()))
    assert bar_cols[0] == bar_cols[2] == 0 and bar_cols[1] > 4 and bar_cols[3] > 4, bar_cols
    assert centres[0] > centres[1] + 8 and centres[2] > centres[3] + 8, centres
    one = [{"mesh": sphere, "scalars": sphere.points[:, 2], "show_bar": False}]
    fvfviz.plot_panels(one, path, panel_size=(200, 150))
    assert (np.asarray(iio.imread(path), float)[:, 172:, :3].mean(axis=2) > 200).all()


def test_math_title_as_large_as_plain_text() -> None:
    """A ``$...$`` title's capital H is as tall as a plain one (within 1 px at a 51 px title:
    the old sizing drew it 3 px shorter, mathtext spans being about 7% smaller); a mixed title
    is enlarged by less than an all-math one."""
    from fvfviz import render

    def cap_height(title: str) -> int:
        p = pv.Plotter(off_screen=True, window_size=(3200, 1000), theme=pv.themes.DocumentTheme())
        render._add_title(p, title, font_size=14)
        with render.mathtext_style():
            img = np.asarray(p.screenshot(return_img=True))
        p.close()
        top, bottom = _ink_rows(img[:120, :400])
        return bottom - top + 1

    plain, math = cap_height("H"), cap_height(r"$\mathrm{H}$")
    assert plain > 30 and abs(math - plain) <= 1, (plain, math)
    assert 1.0 < render.math_scale(r"$f\circ\Phi^t$, t = 0.36") < render.math_scale("$|V|$")


def test_arrowheads_skip_the_silhouette(sphere) -> None:
    """:func:`facing` on the unit sphere is |cos| between the radius and the direction to the
    camera; heads where it is under ``ARROWHEAD_MIN_FACING`` (edge-on, hanging over the
    background) are not drawn, the others are, slim (base 0.5 of the length) and darkened."""
    from fvfviz import render

    p = render.field_plotter(sphere, "rot", streamlines=False, off_screen=True,
                             window_size=(400, 300))
    lines = sphere.fvf_streamlines("rot", n_seeds=80, time=0.8)
    tips, _ = render.arrowhead_tips(lines)
    cos = render.facing(p, sphere, tips)
    to_cam = np.asarray(p.camera.position) - tips
    want = np.abs(np.einsum("ij,ij->i", tips / np.linalg.norm(tips, axis=1, keepdims=True),
                            to_cam / np.linalg.norm(to_cam, axis=1, keepdims=True)))
    np.testing.assert_allclose(cos, want, atol=0.05)  # flat facets
    kept = int((cos >= render.ARROWHEAD_MIN_FACING).sum())
    assert 0 < kept < len(tips)  # some heads are at the silhouette (or behind)
    render.add_arrowheads(p, sphere, lines, color="white")
    fill_actor = list(p.renderer.actors.values())[-1]
    tri = fill_actor.mapper.dataset
    assert tri.n_cells == kept
    np.testing.assert_allclose(fill_actor.prop.color.float_rgb, [0.8, 0.8, 0.8], atol=0.01)
    pts = np.asarray(tri.points).reshape(-1, 3, 3)
    length = np.linalg.norm(pts[:, 0] - pts[:, 1:].mean(axis=1), axis=1)
    base = np.linalg.norm(pts[:, 1] - pts[:, 2], axis=1)
    np.testing.assert_allclose(base / length, render.ARROWHEAD_ASPECT, rtol=1e-6)
    assert render.ARROWHEAD_ASPECT <= 0.55
    p.close()


def test_panel_lines_as_coloured_layers(sphere, tmp_path) -> None:
    """``lines`` as a list of ``(PolyData, colour[, width])`` layers: a red and a blue ring both
    drawn (the plain-PolyData form draws one colour); a bad layer is refused."""
    import imageio.v3 as iio

    def share(img: np.ndarray, channel: int) -> float:
        a = np.asarray(img, float)[..., :3]
        others = [c for c in range(3) if c != channel]
        return float(((a[..., channel] > 200) & (a[..., others].max(axis=2) < 70)).mean())

    up, down = (sphere.slice(normal="z", origin=(0.0, 0.0, z)) for z in (0.4, -0.4))
    path = tmp_path / "rings.png"
    base = {"mesh": sphere, "scalars": np.zeros(sphere.n_points), "cmap": "gray",
            "camera_position": "xz", "show_bar": False}
    fvfviz.plot_panels([{**base, "lines": [(up, "red"), (down, "blue", 5.0)]}], path,
                       panel_size=(300, 300))
    img = iio.imread(path)
    red, blue = share(img, 0), share(img, 2)
    assert red > 0.002 and blue > red, (red, blue)  # the blue ring is 5 px, the red 3 px
    assert np.mean(np.nonzero((np.asarray(img, float)[..., 0] > 200)
                              & (np.asarray(img, float)[..., 1] < 70))[0]) < 150  # red on top
    fvfviz.plot_panels([{**base, "lines": up}], path, panel_size=(300, 300))
    assert share(iio.imread(path), 0) == 0.0  # default: black
    with pytest.raises(TypeError, match="layer of a panel's lines"):
        fvfviz.plot_panels([{**base, "lines": [("red", up)]}], path, panel_size=(300, 300))


def test_add_title_public_matches_the_panels(sphere, tmp_path) -> None:
    """``add_title`` draws the panels' title: the same pixels as ``plot_panels`` gives a panel
    with that title (same size, serif mathtext), and refuses bad input."""
    import imageio.v3 as iio

    from fvfviz.render import add_title, enable_ssaa, mathtext_style

    title = r"Fig. $|V|$ H"
    fvfviz.plot_panels([{"mesh": sphere, "scalars": sphere.points[:, 2], "title": title}],
                       tmp_path / "a.png", panel_size=(400, 360))
    panel = np.asarray(iio.imread(tmp_path / "a.png"), float)[:30, :200, :3]
    p = pv.Plotter(off_screen=True, window_size=(400, 360), theme=pv.themes.DocumentTheme())
    enable_ssaa(p)  # as plot_panels
    add_title(p, title)
    with mathtext_style():
        own = np.asarray(p.screenshot(return_img=True), float)[:30, :200, :3]
    p.close()
    assert (panel.mean(axis=2) < 100).sum() > 50  # there is a title
    assert np.abs(panel - own).mean() < 1.0
    with pytest.raises(ValueError, match="font_size"):
        add_title(pv.Plotter(off_screen=True), "x", font_size=0)
    with pytest.raises(TypeError, match="as a str"):
        add_title(pv.Plotter(off_screen=True), 3)  # type: ignore[arg-type]


def test_glyph_shaft_factor_thickens_the_shaft(sphere) -> None:
    """``shaft=3`` makes the arrow's shaft three times as thick (its radius about the arrow's
    axis, measured at the tail's disk); the default is PyVista's arrow; bad factors and
    ``shaft`` with ``geom`` are refused."""
    def shaft_radius(**kw) -> float:
        arrows = sphere.fvf_glyphs("rot", n_glyphs=1, **kw)
        pts = np.asarray(arrows.points)
        centre = pts.mean(axis=0)
        axis = np.linalg.svd(pts - centre)[2][0]  # the arrow's long axis
        along = (pts - centre) @ axis
        length = along.max() - along.min()
        ends = (along < along.min() + 0.02 * length) | (along > along.max() - 0.02 * length)
        radial = np.linalg.norm((pts - centre) - np.outer(along, axis), axis=1)
        return float(radial[ends].max() / length)  # the tail's disk (the tip is a point)

    thin, thick = shaft_radius(), shaft_radius(shaft=3.0)
    np.testing.assert_allclose(thin, 0.05, rtol=0.05)
    np.testing.assert_allclose(thick / thin, 3.0, rtol=0.05)
    with pytest.raises(ValueError, match="shaft must be"):
        sphere.fvf_glyphs("rot", shaft=0.0)
    with pytest.raises(ValueError, match="not both"):
        sphere.fvf_glyphs("rot", shaft=2.0, geom=pv.Sphere())


def test_plot_panels_arrowheads_after_the_framing(sphere, tmp_path) -> None:
    """Panel arrowheads are drawn for the final (linked) cameras: with ``arrowheads`` a panel
    of black lines has clearly more black pixels (heads in the line colour) than without."""
    import imageio.v3 as iio

    def black(heads: bool) -> int:
        spec = {"mesh": sphere, "field": "rot", "n_seeds": 30, "line_color": "black",
                "arrowheads": heads}
        fvfviz.plot_panels([spec, spec], tmp_path / "h.png", panel_size=(400, 300),
                           share_clim=True)
        a = np.asarray(iio.imread(tmp_path / "h.png"), float)[:, :, :3]
        return int((a[:, :330].max(axis=2) < 40).sum())  # the first panel, left of a bar

    plain, heads = black(False), black(True)
    assert heads > 1.25 * plain, (plain, heads)


def test_long_title_keeps_to_its_panel() -> None:
    """A title longer than its panel is wide is shrunk to fit: the extent VTK gives the drawn
    text actor after a render stays inside its panel (VTK clips a text actor at its viewport:
    unshrunk, this one is 455 px wide in its 400 px panel and loses its last words), while a short title keeps
    the size of the sizing rule."""
    from fvfviz.render import add_title

    long = "t = $\\pi/4$: error 0.1% (spectral 0.4%), a title much longer than its panel"
    p = pv.Plotter(off_screen=True, window_size=(800, 300), shape=(1, 2))
    p.subplot(0, 0)
    a = add_title(p, long)
    p.subplot(0, 1)
    b = add_title(p, "short")
    p.render()
    boxes = []
    for actor, col in ((a, 0), (b, 1)):
        p.subplot(0, col)
        box = [0.0] * 4
        actor.GetBoundingBox(p.renderer, box)
        boxes.append(box)
    sizes = a.GetTextProperty().GetFontSize(), b.GetTextProperty().GetFontSize()
    p.close()
    assert boxes[0][1] - boxes[0][0] <= 0.985 * 400 + 1, boxes[0]
    assert boxes[0][1] - boxes[0][0] > 0.9 * 400  # shrunk to fit, not further
    assert sizes[1] > sizes[0]


def test_drawn_flow_lines_are_the_ones_drawn(sphere) -> None:
    """``drawn_flow_lines`` gives the surface and the very flow lines ``field_plotter`` drew
    (the lines follow the rotation: their points stay at their distance from the z axis), and
    a clear error before any field is drawn."""
    from fvfviz.render import drawn_flow_lines, field_plotter

    p = pv.Plotter(off_screen=True, window_size=(300, 200))
    with pytest.raises(ValueError, match="no field was drawn"):
        drawn_flow_lines(p)
    field_plotter(sphere, "rot", plotter=p, n_seeds=20)
    surf, lines = drawn_flow_lines(p)
    p.close()
    assert surf.n_cells == sphere.n_cells and lines is not None and lines.n_lines > 0
    pts = np.asarray(lines.points)
    r = np.hypot(pts[:, 0], pts[:, 1])
    first = np.asarray([pts[lines.get_cell(i).point_ids[0]] for i in range(lines.n_lines)])
    r0 = np.hypot(first[:, 0], first[:, 1])
    assert r.max() > 0.2 and np.abs(np.diff(r0)).max() > 0.01  # several circles of latitude
    for i in range(lines.n_lines):
        ids = lines.get_cell(i).point_ids
        assert np.ptp(r[ids]) < 0.05 * max(r[ids].max(), 1e-3)
