"""Seeing vector fields: surface streamlines, glyphs, LIC, and paper-style figures.

``mesh.fvf_streamlines(field)`` and ``mesh.fvf_glyphs(field)`` return PolyData that chain into
any PyVista plot; :func:`plot_field` makes the paper's figure style (norm as colour plus flow
lines for a fixed time) in one call, deterministically; :func:`animate_flow` writes the flow of a
function as a GIF.

Streamlines are traced exactly on the piecewise-constant field (:mod:`fvfviz.core.trace`), not
with VTK's tracer, which returns nothing for cell-data vectors.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import re
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyvista as pv
from numpy.typing import ArrayLike, NDArray

from . import _accessors, _bridge
from .core import dec
from .core import trace as tr
from .core._types import FloatArray
from .core.surface import Surface

__all__ = [
    "add_arrowheads",
    "add_key",
    "add_title",
    "animate_flow",
    "arrowhead_tips",
    "arrowheads",
    "drawn_flow_lines",
    "facing",
    "field_plotter",
    "figure_path",
    "glyphs",
    "halo_for",
    "lic_actor",
    "math_scale",
    "mathtext_style",
    "nice_ticks",
    "plot_field",
    "plot_panels",
    "streamlines",
    "tick_format",
    "title_bottom",
]


def _field_name(mesh: pv.PolyData, field: ArrayLike | str | None) -> str:
    if isinstance(field, str):
        return field
    active = mesh.active_vectors_name
    if field is None and active is not None and active in mesh.cell_data:
        return str(active)
    return "field"


def _tangent_field(mesh: pv.PolyData, field: ArrayLike | str | None
                   ) -> tuple[Surface, FloatArray]:
    """The validated surface of ``mesh`` and the field's per-triangle tangential part."""
    poly = _bridge.as_polydata(mesh)
    br = _bridge.bridge(poly)
    V, _ = dec.tangent_part(br.tri, br.face_vectors(_bridge.cell_vectors(poly, field)))
    return br, V


#: Face crossings after which a streamline stops (bounds the cost of very long times).
STREAMLINE_MAX_CROSSINGS = 2000


def streamlines(mesh: pv.PolyData, field: ArrayLike | str | None = None, *, n_seeds: int = 100,
                time: float | None = None, seeds: ArrayLike | None = None,
                direction: str = "both", seed: ArrayLike | None = None) -> pv.PolyData:
    """Flow lines of a per-cell field that stay on the surface, for a fixed time.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    field : str or array_like, shape (n_cells, 3), optional
        Cell vectors; default the active cell vectors.
    n_seeds : int, default: 100
        Seeds spread evenly over the surface (farthest-point sampling), unless ``seeds``.
    time : float, optional
        Flow time per direction. Default: the time a line at the median speed (over the faces
        where the field is above 1e-3 of its largest norm, where the seeds go too) needs to travel
        10% of the bounding-box diagonal.
    seeds : array_like, shape (k, 3), optional
        Seed points (snapped to the surface).
    direction : {"both", "forward", "backward"}
    seed : array_like, shape (k, 3), optional
        The same as ``seeds`` (the name used in the filter's specification); give one of them.

    Returns
    -------
    pyvista.PolyData
        Lines with point arrays ``speed`` (``|V|``), ``seed_id`` and ``time`` (signed), and field data
        ``time`` (the flow time used).

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    >>> s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    >>> lines = s.fvf_streamlines("rot", n_seeds=20, time=1.0)
    >>> lines.n_lines
    40
    """
    if seed is not None:
        if seeds is not None:
            raise TypeError("give seed points once: seeds= or seed=, not both.")
        seeds = seed
    br, V = _tangent_field(mesh, field)
    speed = np.linalg.norm(V, axis=1)
    # where the field lives: a field localized on a small piece is ~1e-18 elsewhere, which made
    # the median speed tiny (flow times of 1e17) and put every seed where nothing moves
    live = speed > 1e-3 * float(speed.max()) if speed.size and speed.max() > 0 else None
    if time is None:
        med = float(np.median(speed[live])) if live is not None else 1.0
        time = 0.1 * br.tri.bbox_diagonal / med
    if seeds is None:
        if isinstance(n_seeds, bool) or not isinstance(n_seeds, (int, np.integer)) or n_seeds < 1:
            raise ValueError(f"n_seeds must be a positive int, got {n_seeds!r}.")
        among = None if live is None or live.all() else np.flatnonzero(live)
        faces = tr.even_faces(br.tri, int(n_seeds), among=among)
        bary = None
    else:
        faces, bary = tr.seed_points(br.tri, seeds)
    fl = tr.trace(br.tri, V, faces, bary, time=float(time), direction=direction,
                  max_segments=STREAMLINE_MAX_CROSSINGS)
    if fl.truncated:
        warnings.warn(f"{fl.truncated} flow lines stopped after {STREAMLINE_MAX_CROSSINGS} face "
                      f"crossings before time {float(time):g} (a long time for this field); "
                      "give a shorter time.", UserWarning, stacklevel=2)
    lines = np.concatenate([np.r_[b - a, np.arange(a, b)]
                            for a, b in zip(fl.offsets[:-1], fl.offsets[1:], strict=True)]) \
        if fl.n_lines else np.zeros(0, dtype=np.int64)
    out = pv.PolyData(fl.points, lines=lines) if fl.n_lines else pv.PolyData()
    if fl.n_lines:
        per_point_seed = np.repeat(fl.seed_ids, np.diff(fl.offsets))
        out.point_data["speed"] = fl.speeds
        out.point_data["seed_id"] = per_point_seed
        out.point_data["time"] = fl.times
        out.set_active_scalars("speed")
    out.field_data["time"] = np.array([float(time)])
    return out


def glyphs(mesh: pv.PolyData, field: ArrayLike | str | None = None, *, n_glyphs: int = 300,
           scale: float | None = None, geom: pv.PolyData | None = None,
           shaft: float = 1.0) -> pv.PolyData:
    """Arrows at an even subset of the cells, oriented and scaled by the field.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    field : str or array_like, shape (n_cells, 3), optional
        Cell vectors; default the active cell vectors.
    n_glyphs : int, default: 300
        Number of arrows (cells chosen by farthest-point sampling).
    scale : float, optional
        Length of the longest arrow. Default: 80% of the mean spacing between glyphs.
    geom : pyvista.PolyData, optional
        Glyph geometry (default :func:`pyvista.Arrow`).
    shaft : float, default: 1.0
        Thickness of the default arrow's shaft, a factor on :data:`GLYPH_SHAFT_RADIUS` (0.05
        of the arrow's length); its head is at least twice as wide as the shaft. Not with
        ``geom``.

    Returns
    -------
    pyvista.PolyData
        The arrows, with point array ``magnitude``.

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere()
    >>> s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    >>> arrows = s.fvf_glyphs("rot", n_glyphs=50)
    >>> arrows.n_points > 0
    True
    """
    if isinstance(n_glyphs, bool) or not isinstance(n_glyphs, (int, np.integer)) or n_glyphs < 1:
        raise ValueError(f"n_glyphs must be a positive int, got {n_glyphs!r}.")
    if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float, np.number))
                              or not (np.isfinite(scale) and scale > 0)):
        raise ValueError(f"scale must be a finite number > 0 (or None for automatic), got {scale!r}.")
    if isinstance(shaft, bool) or not isinstance(shaft, (int, float, np.number)) or not (
            np.isfinite(shaft) and shaft > 0):
        raise ValueError(f"shaft must be a finite factor > 0 (1: the default arrow), got {shaft!r}.")
    if geom is not None and shaft != 1.0:
        raise ValueError("shaft sets the default arrow's shaft: give it or geom, not both.")
    br, V = _tangent_field(mesh, field)
    n = int(min(int(n_glyphs), br.tri.n_faces))
    faces = tr.even_faces(br.tri, n)
    centers = br.tri.vertices[br.tri.faces[faces]].mean(axis=1)
    vec = V[faces]
    mag = np.linalg.norm(vec, axis=1)
    area = float(dec.face_areas(br.tri).sum())
    spacing = np.sqrt(area / n)
    length = 0.8 * spacing if scale is None else float(scale)
    vmax = float(mag.max()) if mag.size and mag.max() > 0 else 1.0
    pts = pv.PolyData(centers)
    pts.point_data["vectors"] = vec
    pts.point_data["magnitude"] = mag
    if geom is None:
        radius = GLYPH_SHAFT_RADIUS * float(shaft)
        geom = pv.Arrow(shaft_radius=radius, tip_radius=max(0.1, 2.0 * radius))
    return pts.glyph(orient="vectors", scale="magnitude", factor=length / vmax, geom=geom)


#: The default glyph arrow's shaft radius over its length (:func:`pyvista.Arrow`'s).
GLYPH_SHAFT_RADIUS = 0.05


_streamlines, _glyphs = streamlines, glyphs  # for functions whose options shadow the names


def _point_vectors(br: Surface, V: FloatArray) -> FloatArray:
    """Area-weighted average of per-face vectors at each vertex (for LIC)."""
    a = dec.face_areas(br.tri)
    acc = np.zeros((br.tri.n_vertices, 3))
    for k in range(3):
        np.add.at(acc, br.tri.faces[:, k], a[:, None] * V)
    return acc / dec.vertex_areas(br.tri)[:, None] / 3.0


def lic_actor(mesh: pv.PolyData, field: ArrayLike | str | None = None, *, seed: int = 1,
              steps: int = 40, step_size: float = 0.4, cmap: str = "viridis",
              clim: Sequence[float] | None = None, log_scale: bool = False,
              print_quality: bool = False, above_color: Any = None) -> pv.Actor:
    """A surface line-integral-convolution actor (``vtkSurfaceLICMapper``) coloured by ``|V|``.

    Deterministic: the noise texture comes from ``seed``.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    field : str or array_like, shape (n_cells, 3), optional
        Default: the active cell vectors.
    seed : int, default: 1
        Seed of the noise texture.
    steps : int, default: 40
        Integration steps of the convolution.
    step_size : float, default: 0.4
        Step length, in noise-texture pixels.
    cmap : str, default: "viridis"
        Colour map of ``|V|``.
    clim : sequence of float, optional
        Colour range (default: :func:`robust_clim` of ``|V|`` at the vertices).
    log_scale : bool, default: False
        Colour ``|V|`` on a log scale (``clim`` must then be positive).
    above_color : colour, optional
        Colour of norms above ``clim`` (default: the top of the colour map).
    print_quality : bool, default: False
        The figure style of :func:`plot_field` and :func:`plot_panels` (see Notes). Off: the
        interactive style (the texture multiplied by the colour map with no bias, no
        anti-aliasing passes), which keeps the fine high-contrast streaks the explorer's
        texture check measures.

    Notes
    -----
    With ``print_quality`` the texture is VTK's enhanced LIC (a high-pass pass between two
    convolutions), contrast-stretched on the LIC alone (the lowest and highest
    :data:`LIC_STRETCH` of its range clipped, the rest stretched to [0, 1]) and anti-aliased
    once; the colour map MODULATES it: each pixel is the map's colour (lit with
    :data:`LIC_AMBIENT`, :data:`LIC_DIFFUSE`) times ``clamp(LIC_MAP_BIAS + LIC, 0, 1)``, so the
    map's colours stay saturated and the streaks read as darker lines in them. VTK's
    stretch of the final colour (``EnhanceContrast`` 2 or 3) is not used: it shows straight
    bands of another brightness across the surface (ghosting). On the darkest entries of a
    colour map the streaks are faint. The unit-speed vectors (``NormalizeVectors``) give streaks of one
    length where the field is weak too.
    """
    from vtkmodules.vtkRenderingLICOpenGL2 import vtkSurfaceLICMapper

    br, V = _tangent_field(mesh, field)
    surf = _bridge.polydata(br.tri.vertices, br.tri.faces)
    pv_vec = _point_vectors(br, V)
    surf.point_data["lic_vectors"] = pv_vec
    norm = np.linalg.norm(pv_vec, axis=1)
    surf.point_data["lic_norm"] = norm
    mapper = vtkSurfaceLICMapper()
    mapper.SetInputData(surf)
    mapper.SetInputArrayToProcess(0, 0, 0, 0, "lic_vectors")
    lic = mapper.GetLICInterface()
    lic.SetGenerateNoiseTexture(1)
    lic.SetNoiseGeneratorSeed(int(seed))
    lic.SetNormalizeVectors(1)
    lic.SetNumberOfSteps(int(steps))
    lic.SetStepSize(float(step_size))
    if print_quality:
        lic.SetEnhancedLIC(1)
        lic.SetEnhanceContrast(1)  # the LIC only: stretching the final colour too ghosts bands
        lic.SetLowLICContrastEnhancementFactor(LIC_STRETCH)
        lic.SetHighLICContrastEnhancementFactor(LIC_STRETCH)
        lic.SetAntiAlias(1)
        lic.SetColorMode(1)  # colour x clamp(bias + LIC): the map's colours stay saturated
        lic.SetMapModeBias(LIC_MAP_BIAS)
    else:
        lic.SetEnhanceContrast(1)
        lic.SetColorMode(1)
        lic.SetLICIntensity(0.8)
    if clim is None:
        (lo, hi), log_scale = robust_clim(norm, weights=dec.vertex_areas(br.tri))
    else:
        lo, hi = float(clim[0]), float(clim[1])
    lut = pv.LookupTable(cmap=cmap, scalar_range=(lo, hi))
    if log_scale:
        lut.log_scale = True
    if above_color is not None:
        lut.above_range_color = above_color
    mapper.SetLookupTable(lut)
    mapper.SetScalarModeToUsePointFieldData()
    mapper.SelectColorArray("lic_norm")
    mapper.SetScalarRange(lo, hi)
    mapper.ScalarVisibilityOn()
    actor = pv.Actor(mapper=mapper)
    if print_quality:  # a brighter base colour: the multiplied streaks darken it
        actor.prop.ambient, actor.prop.diffuse = LIC_AMBIENT, LIC_DIFFUSE
    return actor


#: Print-quality LIC (:func:`lic_actor`): the share of the LIC's intensity range cut off at each
#: end before it is stretched to [0, 1] (VTK's contrast-enhancement factors).
LIC_STRETCH = 0.25
#: Print-quality LIC: the shown colour is the map's colour times ``clamp(bias + LIC, 0, 1)``.
LIC_MAP_BIAS = 0.2
#: Print-quality LIC lighting (ambient, diffuse): the colour map's colours at about their full
#: brightness on lit faces, so the multiplied texture does not darken the whole surface.
LIC_AMBIENT, LIC_DIFFUSE = 0.4, 0.7


def field_plotter(mesh: pv.PolyData, field: ArrayLike | str | None = None, *,
                  streamlines: bool = True, n_seeds: int = 150, time: float | None = None,
                  glyphs: bool = False, n_glyphs: int = 300, lic: bool = False,
                  cmap: str = "viridis", line_color: str = "white", line_width: float = 2.0,
                  window_size: tuple[int, int] = (800, 600), camera_position: Any = "iso",
                  title: str | None = None, off_screen: bool | None = None,
                  plotter: pv.Plotter | None = None,
                  clim: tuple[float, float] | None = None, log_scale: bool | None = None,
                  bar_title: str | None = None, fill: bool = True,
                  arrowheads: bool = False, above_color: Any = None,
                  fill_top: float | None = None, show_bar: bool = True,
                  glyph_shaft: float = 1.0) -> pv.Plotter:
    """A plotter holding the paper's style of figure; see :func:`plot_field` (``clim``: the
    colour range of the field's norm, e.g. shared between panels that are compared).

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    field : str or array_like, shape (n_cells, 3), optional
        Default: the active cell vectors.
    streamlines, glyphs, lic : bool
        Layers to draw (LIC replaces the flat colour map).
    n_seeds : int, default: 150
        Flow lines (see :func:`streamlines`).
    time : float, optional
        Flow time of the lines (default: see :func:`streamlines`).
    n_glyphs : int, default: 300
        Arrows (see :func:`glyphs`).
    cmap : str, default: "viridis"
        Colour map of ``|V|``.
    line_color : str, default: "white"
        Colour of the flow lines; each is drawn over a halo two pixels wider (:func:`halo_for`:
        :data:`HALO_COLOR` under light lines, white under dark ones), so it reads on light and
        dark colour-map entries and on the white background.
    line_width : float, default: 2.0
    window_size : tuple of int, default: (800, 600)
    camera_position : str or list, default: "iso"
        A PyVista camera position.
    title : str, optional
        Text at the top of the window (``$...$`` typeset as mathtext, see :func:`plot_panels`);
        the surface is framed below it.
    off_screen : bool, optional
        Render without a window (PyVista's default when None).
    plotter : pyvista.Plotter, optional
        Draw into this plotter (e.g. a subplot) instead of a new one.
    clim : sequence of float, optional
        The colour range of the field's norm, e.g. shared between panels that are compared
        (default: :func:`robust_clim` of this field, area-weighted).
    log_scale : bool, optional
        Colour the norm on a log scale. Default (None): when :func:`robust_clim` finds that the
        range spans more than :data:`LOG_DECADES` decades (and never with an explicit ``clim``
        unless ``log_scale=True``).
    bar_title : str, optional
        Title of the colour bar (default :data:`BAR_TITLE`, ``∣V∣``).
    fill : bool, default: True
        Zoom and centre the camera so the surface fills the panel left of the colour bar
        (:func:`fill_view`), after ``camera_position``.
    arrowheads : bool, default: False
        An arrowhead (:func:`add_arrowheads`: ``line_color`` over the lines' halo, about
        ``5 * line_width + 6`` screen pixels long) at the downstream end of each flow line, so
        the flow's direction reads. Sized for the camera at the end of this call: with
        ``fill=False`` set the view before (``camera_position``).
    above_color : colour, optional
        Colour of norms above ``clim`` (e.g. a range set by a reference panel: what exceeds it
        reads as out of range, not as the top of the map); the colour bar shows it in a box
        above the bar. Default: the top of the colour map.
    fill_top : float, optional
        With ``fill``: the top of the free part of the panel (``fill_view(top=...)``); default
        just below ``title``, or the panel's top without one.
    show_bar : bool, default: True
        Draw the colour bar (without it the surface is framed in the bar's width too).
    glyph_shaft : float, default: 1.0
        With ``glyphs``: the arrows' shaft thickness factor (:func:`glyphs` ``shaft``).
    """
    mesh = _bridge.as_polydata(mesh)
    name = _field_name(mesh, field)
    values = _bridge.cell_vectors(mesh, field)
    surf = pv.PolyData(mesh.points, faces=mesh.faces)
    surf.cell_data[f"{name} norm"] = np.linalg.norm(values, axis=1)
    surf.cell_data[name] = values
    p = plotter if plotter is not None else pv.Plotter(
        off_screen=pv.OFF_SCREEN if off_screen is None else off_screen, window_size=window_size,
        theme=pv.themes.DocumentTheme())
    if plotter is None and not lic:  # VTK's surface LIC draws into a corner under SSAA
        enable_ssaa(p)
    norm = surf.cell_data[f"{name} norm"]
    log = False
    if clim is None:
        clim, log = robust_clim(norm, weights=_cell_areas(surf))
    elif log_scale:
        log = bool(clim[0] > 0)
    if log_scale is not None and log_scale is not True:
        log = False
    title_bar = _log_titled(bar_title if bar_title is not None else BAR_TITLE, log)
    if lic:
        actor = lic_actor(surf, name, cmap=cmap, clim=clim, log_scale=log, print_quality=True,
                          above_color=above_color)
        p.add_actor(actor)
        if show_bar:
            _style_bar(p.add_scalar_bar(mapper=actor.GetMapper(), **_bar_args(title_bar, p)), p)
    else:
        # the norm at the vertices (area-weighted mean of the faces'): per-face colours facet
        shown = surf.copy(deep=False)
        shown.point_data[f"{name} norm"] = _vertex_mean(surf, norm)
        p.add_mesh(shown, scalars=f"{name} norm", preference="point", cmap=cmap,
                   show_scalar_bar=False, clim=clim, log_scale=log, smooth_shading=True,
                   split_sharp_edges=True, above_color=above_color)
        if show_bar:
            _style_bar(p.add_scalar_bar(**_bar_args(title_bar, p)), p)
    lines = _streamlines(surf, name, n_seeds=n_seeds, time=time) if streamlines else None
    p._fvfviz_flow_lines = (surf, lines)  # for plot_panels' arrowheads, after its framing
    if lines is not None and lines.n_points:
        add_lines(p, lines, color=line_color, width=line_width, halo=halo_for(line_color))
    if glyphs:
        p.add_mesh(_glyphs(surf, name, n_glyphs=n_glyphs, shaft=glyph_shaft), color=GLYPH_COLOR,
                   show_scalar_bar=False, smooth_shading=True)
    if title:
        _add_title(p, title, font_size=12)
    p.camera_position = camera_position
    if fill:
        if fill_top is None:
            fill_top = title_bottom(p, font_size=12, lines=title.count("\n") + 1) if title else 1.0
        fill_view(p, surf.points, top=fill_top, right=_free_right(p))
    if arrowheads and lines is not None and lines.n_points:
        add_arrowheads(p, surf, lines, color=line_color, width=line_width,
                       halo=halo_for(line_color))
    return p


#: Default colour-bar title: ``|V|`` with U+2223 (VTK's text renderer drops an ASCII ``|``).
BAR_TITLE = "\u2223V\u2223"
#: Area-weighted percentiles of the norm that bound the default colour range.
CLIM_PERCENTILES = (2.0, 98.0)
#: A default range spanning more than this many decades is coloured on a log scale (a design
#: field concentrated around its constraint on the bunny spans 1.96).
LOG_DECADES = 1.5
#: Flow lines are drawn over a halo of this colour, two pixels wider.
HALO_COLOR = "#202020"
#: Glyph colour: a red, which no viridis entry nor the white background is close to in hue.
GLYPH_COLOR = "#e31a1c"


def halo_for(color: Any) -> str:
    """The halo under lines of ``color``: :data:`HALO_COLOR` (dark) under light lines, white
    under dark ones (relative luminance below 0.4), so a line always has a contrasting rim.

    Parameters
    ----------
    color : colour
        Any colour PyVista accepts.

    Examples
    --------
    >>> from fvfviz.render import halo_for
    >>> halo_for("white"), halo_for("black")
    ('#202020', 'white')
    """
    r, g, b = pv.Color(color).float_rgb
    return "white" if 0.2126 * r + 0.7152 * g + 0.0722 * b < 0.4 else HALO_COLOR


def robust_clim(values: ArrayLike, *, weights: ArrayLike | None = None,
                percentiles: tuple[float, float] = CLIM_PERCENTILES,
                log_decades: float = LOG_DECADES) -> tuple[tuple[float, float], bool]:
    """An outlier-robust colour range of non-negative values (norms) and whether to use a log scale.

    Parameters
    ----------
    values : array_like, shape (n,)
        E.g. ``|V|`` per cell.
    weights : array_like, shape (n,), optional
        E.g. the cells' areas: the percentiles are of the surface, not of the cell count (fine
        cells on a thin part would otherwise count more than the body).
    percentiles : tuple of float, default: (2, 98)
        The range's bounds, as weighted percentiles.
    log_decades : float, default: 1.5
        A range whose bounds differ by more than this many decades is returned for a log scale
        (its low end raised to the weighted 2nd percentile of the positive values).

    Returns
    -------
    (lo, hi), log : tuple of float, bool
        ``lo < hi`` always (a constant field gets ``(0, value)``).
    """
    v = np.asarray(values, dtype=float).ravel()
    w = np.ones_like(v) if weights is None else np.asarray(weights, dtype=float).ravel()
    if w.shape != v.shape:
        raise ValueError(f"weights must have the shape of values {v.shape}, got {w.shape}.")
    ok = np.isfinite(v) & np.isfinite(w) & (w > 0)
    v, w = v[ok], w[ok]
    hi_all = float(v.max()) if v.size else 1.0
    if not v.size or np.ptp(v) <= 1e-3 * max(abs(hi_all), 1e-300):
        return (0.0, hi_all if hi_all > 0 else 1.0), False
    lo, hi = _weighted_percentiles(v, w, percentiles)
    if not hi > lo:
        lo, hi = float(v.min()), hi_all
    pos = v > 0
    if pos.any() and hi > 0:
        lo_pos = _weighted_percentiles(v[pos], w[pos], (percentiles[0],))[0]
        if lo_pos > 0 and np.log10(hi / lo_pos) > log_decades:
            return (float(max(lo_pos, hi * 10.0 ** -6)), float(hi)), True
    return (float(lo), float(hi)), False


def _weighted_percentiles(v: FloatArray, w: FloatArray, q: Sequence[float]) -> list[float]:
    order = np.argsort(v)
    cw = np.cumsum(w[order])
    cw /= cw[-1]
    return [float(v[order][min(int(np.searchsorted(cw, qq / 100.0)), v.size - 1)]) for qq in q]


def _cell_areas(surf: pv.PolyData) -> FloatArray:
    pts = np.asarray(surf.points, float)
    f = np.asarray(surf.regular_faces)
    return 0.5 * np.linalg.norm(np.cross(pts[f[:, 1]] - pts[f[:, 0]], pts[f[:, 2]] - pts[f[:, 0]]),
                                axis=1)


def _vertex_mean(surf: pv.PolyData, values: FloatArray) -> FloatArray:
    """Area-weighted mean of per-face values at each vertex, shape (n_points,)."""
    a = _cell_areas(surf)
    f = np.asarray(surf.regular_faces)
    num = np.zeros(surf.n_points)
    den = np.zeros(surf.n_points)
    for k in range(3):
        np.add.at(num, f[:, k], a * values)
        np.add.at(den, f[:, k], a)
    return num / np.maximum(den, 1e-300)


#: VTK's SSAA pass renders at five times the pixels (√5 per side) and shrinks the result, line
#: widths and point sizes included (measured: a 10 px line drew 4 px wide, a 40 px point 18
#: px); sizes are scaled by this under SSAA so they mean screen pixels. (MSAA keeps the sizes
#: but does not anti-alias under EGL / llvmpipe.)
SSAA_SCALE = math.sqrt(5.0)


def enable_ssaa(p: pv.Plotter) -> None:
    """Supersampling anti-aliasing on ``p``, with line widths and point sizes given to
    :func:`add_lines` and the panels' markers kept in screen pixels (:data:`SSAA_SCALE`).

    Parameters
    ----------
    p : pyvista.Plotter
    """
    p.enable_anti_aliasing("ssaa")
    p._fvfviz_ssaa = True


def screen_pixels(p: pv.Plotter, size: float) -> float:
    """``size`` in screen pixels as the renderer's line width or point size of ``p`` (larger
    under :func:`enable_ssaa`).

    Parameters
    ----------
    p : pyvista.Plotter
    size : float
        Pixels on the final image.
    """
    return size * SSAA_SCALE if getattr(p, "_fvfviz_ssaa", False) else size


def add_lines(p: pv.Plotter, lines: pv.PolyData, *, color: Any = "white", width: float = 2.0,
              halo: Any = HALO_COLOR) -> None:
    """Draw ``lines`` in ``color`` over a ``halo`` two pixels wider (reads on any background),
    both offset towards the camera so the surface does not dash them.

    Parameters
    ----------
    p : pyvista.Plotter
    lines : pyvista.PolyData
        Polylines.
    color, halo : colour
        Line and halo colours (``halo=None``: no halo).
    width : float, default: 2.0
        Line width in pixels.
    """
    layers = ([(halo, width + 2.0)] if halo is not None else []) + [(color, width)]
    for k, (c, wd) in enumerate(layers):
        actor = p.add_mesh(lines.copy(deep=False), color=c, line_width=screen_pixels(p, wd),
                           show_scalar_bar=False, lighting=False)
        actor.mapper.resolve = "polygon_offset"
        # the core line in front of its halo
        actor.mapper.SetRelativeCoincidentTopologyLineOffsetParameters(0.0, -4.0 - 4.0 * k)


#: An arrowhead is ``ARROWHEAD_LENGTH * line_width + ARROWHEAD_BASE`` screen pixels long (16 px on
#: a 2 px line) and :data:`ARROWHEAD_ASPECT` of that wide (slim: a wide small head reads as
#: pointing sideways); its halo is :data:`ARROWHEAD_HALO` px wider each side, its fill the
#: line colour darkened to :data:`ARROWHEAD_SHADE` (white: light grey, black stays black).
#: Heads whose surface faces the camera at a cosine under :data:`ARROWHEAD_MIN_FACING` (at the
#: silhouette: they would hang over the background) are left out.
ARROWHEAD_LENGTH = 5.0
ARROWHEAD_BASE = 6.0
ARROWHEAD_ASPECT = 0.5
ARROWHEAD_HALO = 2.0
ARROWHEAD_SHADE = 0.8
ARROWHEAD_MIN_FACING = 0.2


def _line_cells(lines: pv.PolyData) -> list[NDArray[np.int64]]:
    """The point indices of each polyline of ``lines``, in order."""
    conn = np.asarray(lines.lines, dtype=np.int64)
    cells, k = [], 0
    while k < conn.size:
        n = int(conn[k])
        cells.append(conn[k + 1:k + 1 + n])
        k += n + 1
    return cells


def arrowhead_tips(lines: pv.PolyData) -> tuple[FloatArray, FloatArray]:
    """Where flow lines end downstream, and the direction they run there.

    Parameters
    ----------
    lines : pyvista.PolyData
        Output of :func:`streamlines`. Lines whose point array ``time`` ends at a negative time
        (traced backwards: their downstream end is their seed, where the forward line starts)
        are skipped; without ``time`` every line ends downstream.

    Returns
    -------
    tips : ndarray, shape (k, 3)
        The last point of each forward line (world coordinates).
    directions : ndarray, shape (k, 3)
        Unit vectors along each line's last segment of non-zero length, downstream (a line
        with none is skipped).
    """
    pts = np.asarray(lines.points, float)
    times = np.asarray(lines.point_data["time"], float) if "time" in lines.point_data else None
    tips, dirs = [], []
    for cell in _line_cells(lines) if lines.n_lines else []:
        if len(cell) < 2 or (times is not None and times[cell[-1]] <= 0):
            continue
        seg = pts[cell[-1]] - pts[cell[:-1]]  # from every earlier point to the end
        seg_len = np.linalg.norm(seg, axis=1)
        ok = np.flatnonzero(seg_len > 1e-12 * max(1.0, float(np.abs(pts).max())))
        if ok.size:
            j = ok[-1]  # the nearest earlier point that is not the end itself
            tips.append(pts[cell[-1]])
            dirs.append(seg[j] / seg_len[j])
    return np.reshape(tips, (-1, 3)), np.reshape(dirs, (-1, 3))


def arrowheads(mesh: pv.PolyData, tips: ArrayLike, directions: ArrayLike, *,
               length: ArrayLike, aspect: float = ARROWHEAD_ASPECT, outset: ArrayLike = 0.0,
               lift: ArrayLike = 0.0, toward: ArrayLike | None = None) -> pv.PolyData:
    """Flat triangles in the surface's tangent planes, their tips at ``tips``, pointing along
    ``directions`` (projected into the tangent plane of the face nearest each tip).

    Parameters
    ----------
    mesh : pyvista.PolyData
        The surface the tips lie on.
    tips : array_like, shape (k, 3)
        Tip positions (world coordinates).
    directions : array_like, shape (k, 3)
        Downstream directions (any length; e.g. from :func:`arrowhead_tips`).
    length : float or array_like, shape (k,)
        Tip-to-base length of each triangle, in world units.
    aspect : float, default: 0.5
        Base width over length (:data:`ARROWHEAD_ASPECT`).
    outset : float or array_like, shape (k,), default: 0
        Every edge moved outwards by this (world units): a halo behind a triangle of outset 0.
    lift : float or array_like, shape (k,), default: 0
        Offset along the face normal (world units), to the side of ``toward``.
    toward : array_like, shape (3,), optional
        A point (the camera) that decides the side of each face normal; default the normal
        as the face's vertex order gives it.

    Returns
    -------
    pyvista.PolyData
        ``k`` triangles; triangle ``i`` has points ``3i`` (the tip), ``3i+1``, ``3i+2``.
    """
    br = _bridge.bridge(_bridge.as_polydata(mesh))
    tip = np.asarray(tips, float).reshape(-1, 3)
    d = np.asarray(directions, float).reshape(-1, 3)
    if d.shape != tip.shape:
        raise ValueError(f"directions must have the shape of tips {tip.shape}, got {d.shape}.")
    if not len(tip):
        return pv.PolyData()
    faces, _ = tr.seed_points(br.tri, tip)
    n = dec.face_normals(br.tri)[faces]
    if toward is not None:
        n *= np.where(np.einsum("ij,ij->i", n, np.asarray(toward, float) - tip) < 0, -1.0, 1.0)[:, None]
    t = d - np.einsum("ij,ij->i", d, n)[:, None] * n
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    b = np.cross(n, t)
    L = np.broadcast_to(np.asarray(length, float), (len(tip),))[:, None]
    h = np.broadcast_to(np.asarray(outset, float), (len(tip),))[:, None]
    up = np.broadcast_to(np.asarray(lift, float), (len(tip),))[:, None] * n
    half = 0.5 * float(aspect) * L
    r = half * L / (half + np.hypot(L, half))  # inradius of the isosceles triangle
    centre = tip - (L - r) * t  # incenter: r above the base, on the axis
    scale = (r + h) / r
    corners = [tip, tip - L * t + half * b, tip - L * t - half * b]
    pts = np.stack([centre + scale * (c - centre) + up for c in corners], axis=1).reshape(-1, 3)
    k = len(tip)
    tris = np.c_[np.full(k, 3), 3 * np.arange(k), 3 * np.arange(k) + 1, 3 * np.arange(k) + 2]
    return pv.PolyData(pts, faces=tris.ravel())


def _world_per_pixel(p: pv.Plotter, points: FloatArray) -> FloatArray:
    """World length of one screen pixel at each of ``points`` (at its depth), shape (k,)."""
    cam = p.renderer.GetActiveCamera()
    height = max(_panel_height(p), 1.0)
    if cam.GetParallelProjection():
        return np.full(len(points), 2.0 * cam.GetParallelScale() / height)
    pos = np.array(cam.GetPosition())
    view = np.array(cam.GetDirectionOfProjection())
    depth = np.maximum((points - pos) @ view, 1e-12)
    return 2.0 * depth * math.tan(math.radians(cam.GetViewAngle()) / 2.0) / height


def facing(p: pv.Plotter, mesh: pv.PolyData, points: ArrayLike) -> FloatArray:
    """How squarely the surface faces the camera of ``p``'s current panel at ``points``: the
    absolute cosine between the normal of the face nearest each point and the direction to the
    camera (the view direction under parallel projection); 0 at the silhouette.

    Parameters
    ----------
    p : pyvista.Plotter
    mesh : pyvista.PolyData
        The surface.
    points : array_like, shape (k, 3)
        Points on it (world coordinates).

    Returns
    -------
    ndarray, shape (k,)
        In [0, 1].
    """
    pts = np.asarray(points, float).reshape(-1, 3)
    if not len(pts):
        return np.zeros(0)
    br = _bridge.bridge(_bridge.as_polydata(mesh))
    faces, _ = tr.seed_points(br.tri, pts)
    n = dec.face_normals(br.tri)[faces]
    cam = p.renderer.GetActiveCamera()
    if cam.GetParallelProjection():
        view = np.broadcast_to(-np.array(cam.GetDirectionOfProjection()), pts.shape)
    else:
        view = np.array(cam.GetPosition()) - pts
    view = view / np.maximum(np.linalg.norm(view, axis=1, keepdims=True), 1e-300)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return np.abs(np.einsum("ij,ij->i", n, view))


def add_arrowheads(p: pv.Plotter, mesh: pv.PolyData, lines: pv.PolyData, *,
                   color: Any = "white", width: float = 2.0, halo: Any = HALO_COLOR) -> None:
    """Arrowheads at the downstream end of each flow line, of a fixed size in screen pixels for
    the camera ``p`` has now (set the view first), drawn like :func:`add_lines`: ``color``
    (darkened to :data:`ARROWHEAD_SHADE`) over a ``halo`` :data:`ARROWHEAD_HALO` px wider each
    side, in front of the surface; none where the surface is seen edge-on
    (:func:`facing` under :data:`ARROWHEAD_MIN_FACING`).

    Parameters
    ----------
    p : pyvista.Plotter
    mesh : pyvista.PolyData
        The surface the lines lie on.
    lines : pyvista.PolyData
        Output of :func:`streamlines` (see :func:`arrowhead_tips`).
    color, halo : colour
        Fill and halo (``halo=None``: none).
    width : float, default: 2.0
        The lines' width in pixels; arrowheads are ``5 * width + 6`` px long.
    """
    tips, dirs = arrowhead_tips(lines)
    keep = facing(p, mesh, tips) >= ARROWHEAD_MIN_FACING if len(tips) else np.zeros(0, bool)
    tips, dirs = tips[keep], dirs[keep]
    if not len(tips):
        return
    px = _world_per_pixel(p, tips)
    length = (ARROWHEAD_LENGTH * float(width) + ARROWHEAD_BASE) * px
    cam = np.array(p.renderer.GetActiveCamera().GetPosition())
    fill = tuple(ARROWHEAD_SHADE * np.asarray(pv.Color(color).float_rgb))
    layers = ([(halo, ARROWHEAD_HALO, 1.0)] if halo is not None else []) + [(fill, 0.0, 1.5)]
    for k, (c, out, up) in enumerate(layers):
        tri = arrowheads(mesh, tips, dirs, length=length, outset=out * px, lift=up * px,
                         toward=cam)
        actor = p.add_mesh(tri, color=c, show_scalar_bar=False, lighting=False,
                           reset_camera=False)
        actor.mapper.resolve = "polygon_offset"
        actor.mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(0.0, -8.0 - 8.0 * k)


def fill_view(p: pv.Plotter, points: ArrayLike, *, fill: float = 0.92,
              right: float = 0.84, top: float = 1.0) -> None:
    """Zoom and pan the active renderer's camera so ``points`` fill ``fill`` of the viewport's
    part left of ``right`` (the colour bar's side) and below ``top`` (a title's), keeping the
    view direction.

    Parameters
    ----------
    p : pyvista.Plotter
    points : array_like, shape (n, 3)
        The object's points (a subsample is used).
    fill : float, default: 0.92
        Share of the free width or height the object's projection takes.
    right : float, default: 0.84
        The free part of the viewport ends there (fraction of its width).
    top : float, default: 1.0
        ... and there (fraction of its height from the bottom; e.g. :func:`title_bottom`).
    """
    pts = np.asarray(points, float).reshape(-1, 3)
    if len(pts) > 4000:
        pts = pts[np.linspace(0, len(pts) - 1, 4000).astype(int)]
    ren = p.renderer
    cam = ren.GetActiveCamera()
    p.reset_camera()
    x0, y0, x1, y1 = ren.GetViewport()
    w, h = p.window_size
    aspect = (x1 - x0) * w / max((y1 - y0) * h, 1)
    for _ in range(3):
        m = cam.GetCompositeProjectionTransformMatrix(aspect, -1, 1)
        M = np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])
        hp = np.c_[pts, np.ones(len(pts))] @ M.T
        ndc = hp[:, :2] / hp[:, 3:4]  # in [-1, 1] over the viewport
        lo, hi = ndc.min(axis=0), ndc.max(axis=0)
        free_w = (right * 2.0)  # ndc width of the free part: from -1 to 2*right-1
        free_h = (top * 2.0)
        cx_target, cy_target = -1.0 + free_w / 2.0, -1.0 + free_h / 2.0
        size = np.maximum(hi - lo, 1e-9)
        zoom = fill * min(free_w / size[0], free_h / size[1])
        # pan: move the focal point and position by the world offset of the centre's shift
        shift = np.array([(lo[0] + hi[0]) / 2 - cx_target, (lo[1] + hi[1]) / 2 - cy_target])
        fp, pos = np.array(cam.GetFocalPoint()), np.array(cam.GetPosition())
        dist = np.linalg.norm(pos - fp)
        up = np.array(cam.GetViewUp())
        d = (fp - pos) / dist
        rgt = np.cross(d, up)
        rgt /= np.linalg.norm(rgt)
        up = np.cross(rgt, d)
        half_h = dist * np.tan(np.radians(cam.GetViewAngle()) / 2)
        offset = shift[0] * half_h * aspect * rgt + shift[1] * half_h * up
        cam.SetFocalPoint(*(fp + offset))
        cam.SetPosition(*(pos + offset))
        cam.Zoom(float(zoom))
        ren.ResetCameraClippingRange()


def _font_file() -> str | None:
    """DejaVu Serif (shipped with matplotlib): has |, ∘, Φ and superscripts, unlike VTK's fonts."""
    try:
        import matplotlib

        path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSerif.ttf"
    except ImportError:  # pragma: no cover - matplotlib is a dependency of the figures
        return None
    return str(path) if path.is_file() else None


def _use_font(prop: Any, size: int | None = None, *, math: bool = False) -> None:
    """DejaVu Serif on ``prop``, ``size`` pixels; ``math``: the family that matplotlib's mathtext
    maps to its serif font (DejaVu Serif too)."""
    font = _font_file()
    if math:
        prop.SetFontFamilyToTimes()  # mathtext: "serif", whose first choice is DejaVu Serif
    elif font is not None:
        prop.SetFontFamily(4)  # VTK_FONT_FILE
        prop.SetFontFile(font)
    if size is not None:
        prop.SetFontSize(int(size))  # mathtext draws a size as large (cap height 20 px at 28)


#: Matplotlib's mathtext font set during renders (:func:`mathtext_style`): serif, like the titles.
MATHTEXT_FONTSET = "dejavuserif"
#: ``$...$`` spans (not ``\$``).
_MATH_SPAN = re.compile(r"(?<!\\)\$(.+?)(?<!\\)\$")
#: Plain-text stand-ins for TeX commands when matplotlib is missing.
_UNICODE_TEX = {
    "circ": "\u2218", "Phi": "\u03a6", "phi": "\u03c6", "varphi": "\u03c6", "Psi": "\u03a8",
    "psi": "\u03c8", "nabla": "\u2207", "Delta": "\u0394", "delta": "\u03b4", "lambda": "\u03bb",
    "Lambda": "\u039b", "alpha": "\u03b1", "beta": "\u03b2", "gamma": "\u03b3", "theta": "\u03b8",
    "omega": "\u03c9", "Omega": "\u03a9", "pi": "\u03c0", "sigma": "\u03c3", "mu": "\u03bc",
    "epsilon": "\u03b5", "kappa": "\u03ba", "tau": "\u03c4", "cdot": "\u00b7",
    "times": "\u00d7", "to": "\u2192", "mapsto": "\u21a6", "infty": "\u221e",
    "approx": "\u2248", "leq": "\u2264", "le": "\u2264", "geq": "\u2265", "ge": "\u2265",
    "neq": "\u2260", "pm": "\u00b1", "partial": "\u2202", "vert": "\u2223", "Vert": "\u2016",
    "|": "\u2016", "langle": "\u27e8", "rangle": "\u27e9", "sim": "\u223c", "perp": "\u22a5",
    "quad": "  ", ",": " ", ";": " ", " ": " ", "ell": "\u2113", "top": "\u22a4",
}
_SUB = dict(zip("0123456789+-=()aehijklmnoprstuvx", "\u2080\u2081\u2082\u2083\u2084\u2085\u2086\u2087"
                "\u2088\u2089\u208a\u208b\u208c\u208d\u208e\u2090\u2091\u2095\u1d62\u2c7c\u2096\u2097"
                "\u2098\u2099\u2092\u209a\u1d63\u209b\u209c\u1d64\u1d65\u2093", strict=True))
_SUP = dict(zip("0123456789+-=()intT", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078"
                "\u2079\u207a\u207b\u207c\u207d\u207e\u2071\u207f\u1d57\u1d40", strict=True))


@functools.cache
def _mathtext_available() -> bool:
    """Whether VTK can typeset ``$...$`` with matplotlib's mathtext (the ``gallery`` extra)."""
    try:
        import matplotlib.mathtext  # noqa: F401
        import vtkmodules.vtkRenderingMatplotlib  # noqa: F401  (registers the backend)
    except ImportError:
        return False
    return True


def _script(text: str, table: dict[str, str], mark: str) -> str:
    """``text`` in unicode sub- or superscripts when every character has one, else ``mark`` and
    the text (``_{ij}`` stays ``_ij`` where Unicode has no subscript)."""
    if all(ch in table for ch in text):
        return "".join(table[ch] for ch in text)
    return mark + text


def _plain_math(tex: str) -> str:
    """A mathtext span as plain unicode: commands to symbols, scripts to unicode scripts where
    Unicode has them, braces and ``\\mathrm`` dropped (``f\\circ\\Phi^t`` -> ``f∘Φᵗ``)."""
    out = re.sub(r"\\(?:mathrm|mathit|mathbf|mathcal|operatorname|text|left|right)\b", "", tex)
    out = re.sub(r"\\([A-Za-z]+|[|,; ])", lambda m: _UNICODE_TEX.get(m.group(1), m.group(1)), out)
    out = re.sub(r"_\{([^{}]*)\}|_(.)", lambda m: _script(m.group(1) or m.group(2), _SUB, "_"), out)
    out = re.sub(r"\^\{([^{}]*)\}|\^(.)", lambda m: _script(m.group(1) or m.group(2), _SUP, "^"), out)
    return out.replace("{", "").replace("}", "").replace("|", "\u2223")


def _math_bars(tex: str) -> str:
    """``|`` and ``\\|`` in a mathtext span as ``\\vert`` and ``\\Vert`` (VTK's mathtext
    splits table cells at a bare ``|``)."""
    return tex.replace("\\|", "\\Vert ").replace("|", "\\vert ")


def _typeset(text: str) -> tuple[str, bool]:
    """``text`` as VTK should get it, and whether it holds mathtext.

    With ``$...$`` and matplotlib: unchanged except ``|`` (VTK's mathtext splits table cells at
    ``|``: ``\\vert`` inside math, U+2223 outside). Without matplotlib: every span through
    :func:`_plain_math`, so the title still reads. Without ``$``: unchanged."""
    if not _MATH_SPAN.search(text):
        return text, False
    if _mathtext_available():
        parts = _MATH_SPAN.split(text)  # even: plain text, odd: math
        return "".join(f"${_math_bars(s)}$" if k % 2 else s.replace("|", "\u2223")
                       for k, s in enumerate(parts)), True
    return _MATH_SPAN.sub(lambda m: _plain_math(m.group(1)), text).replace("\\$", "$"), False


@contextlib.contextmanager
def mathtext_style() -> Iterator[None]:
    """Matplotlib's mathtext in the serif font set of the titles (:data:`MATHTEXT_FONTSET`)
    while VTK renders (its mathtext reads matplotlib's rcParams at each render); the user's
    rcParams come back afterwards. A no-op without matplotlib.

    Examples
    --------
    >>> from fvfviz.render import mathtext_style
    >>> with mathtext_style():
    ...     pass  # p.screenshot(...)
    """
    try:
        import matplotlib
    except ImportError:
        yield
        return
    with matplotlib.rc_context({"mathtext.fontset": MATHTEXT_FONTSET}):
        yield


#: Text prints legibly when the whole figure is printed this wide (inches; a page's text width):
#: titles of the panels' 14 points (:func:`plot_panels`) are then at least
#: :data:`PRINT_TITLE_POINTS`, colour-bar labels at least :data:`PRINT_LABEL_POINTS` (a 4-column
#: figure of 800 px panels: titles 51 px, labels 41 px, where the panel rule gives 28 and 22).
PRINT_WIDTH_INCHES = 7.0
PRINT_TITLE_POINTS = 8.0
PRINT_LABEL_POINTS = 6.5
#: ... but the print rule gives no text above this fraction of the panel's smaller side (a row of
#: many small panels keeps its text inside them).
PRINT_TEXT_CAP = 0.075


def _print_pixels(p: pv.Plotter, points: float) -> float:
    """Pixels that print as ``points`` when ``p``'s whole window is :data:`PRINT_WIDTH_INCHES`
    wide, at most :data:`PRINT_TEXT_CAP` of the current panel's smaller side."""
    per_point = p.window_size[0] / (72.0 * PRINT_WIDTH_INCHES)
    return min(points * per_point, PRINT_TEXT_CAP * min(_panel_width(p), _panel_height(p)))


def _title_pixels(p: pv.Plotter, font_size: int) -> int:
    """A title's font size in pixels on ``p``'s current panel: the larger of the panel rule
    (:data:`TITLE_POINTS_PER_PANEL`, 12–40 px) and the print rule (:func:`_print_pixels` of
    :data:`PRINT_TITLE_POINTS` times ``font_size / 14``)."""
    panel = int(np.clip(round(font_size * _panel_height(p) / TITLE_POINTS_PER_PANEL), 12, 40))
    return max(panel, round(_print_pixels(p, PRINT_TITLE_POINTS * font_size / 14.0)))


def title_bottom(p: pv.Plotter, *, font_size: int = 12, lines: int = 1) -> float:
    """Where a title of :func:`_add_title` ends, as a fraction of the current panel's height
    from its bottom (for ``fill_view(top=...)``: the object below its title).

    Parameters
    ----------
    p : pyvista.Plotter
    font_size : int, default: 12
        The title's size in points (as given to the title).
    lines : int, default: 1
        Its number of lines.
    """
    height = 1.3 * _title_pixels(p, font_size) * max(int(lines), 1) + 6.0
    return TITLE_TOP - height / max(_panel_height(p), 1.0)


#: A title's top edge, as a fraction of its panel's height.
TITLE_TOP = 0.985


#: VTK's mathtext draws a ``$...$`` span this much smaller than plain text of the same font
#: size (measured: the cap height of H is 54 px in ``$\mathrm{H}$``, 58 px plain, at 80 px;
#: DejaVu Serif both ways); :func:`math_scale` corrects it.
MATH_SCALE = 58.0 / 54.0


def math_scale(text: str) -> float:
    """The factor on the font size of ``text`` that gives its ``$...$`` spans the size of plain
    text (:data:`MATH_SCALE`).

    VTK draws a string with ``$`` all through mathtext, where the plain parts keep their size
    and the math spans come out smaller; one size serves the whole string, so a mixed string
    gets ``MATH_SCALE ** share``, ``share`` the math spans' share of its visible characters
    (all math: the full factor; no math: 1).

    Parameters
    ----------
    text : str
        A title as given (``$...$`` spans) or as typeset.

    Examples
    --------
    >>> from fvfviz.render import MATH_SCALE, math_scale
    >>> math_scale("plain") == 1.0 and math_scale("$|V|$") == MATH_SCALE
    True
    """
    parts = _MATH_SPAN.split(text)  # even: plain text, odd: math
    math_chars = sum(len(_plain_math(s).replace(" ", "")) for s in parts[1::2])
    plain_chars = sum(len(s.replace(" ", "")) for s in parts[0::2])
    if not math_chars:
        return 1.0
    return float(MATH_SCALE ** (math_chars / (math_chars + plain_chars)))


def _add_title(p: pv.Plotter, title: str, *, font_size: int = 12) -> Any:
    """A title in the panel's upper-left corner, its height a fixed share of the panel's
    (:data:`TITLE_POINTS_PER_PANEL`) whatever its length (a text actor: VTK's corner
    annotation shrinks a title longer than half the panel, and with a fixed size hides it);
    mathtext enlarged by :func:`math_scale`."""
    text, math = _typeset(title)
    actor = p.add_text(text, position=(0.004, TITLE_TOP), viewport=True, font_size=font_size,
                       font=TEXT_FONT)
    prop = actor.GetTextProperty()
    size = _title_pixels(p, font_size)
    size = round(size * math_scale(text)) if math else size
    _use_font(prop, size, math=math)
    wide = _text_width(p, prop, text)
    room = TITLE_WIDTH * _panel_width(p)
    if wide > room:  # a long title keeps to its panel (it would run into the next one)
        _use_font(prop, max(8, int(size * room / wide)), math=math)
    prop.SetVerticalJustificationToTop()
    return actor


#: A title takes at most this share of its panel's width (shrunk to fit, from the left edge).
TITLE_WIDTH = 0.985


def _text_width(p: pv.Plotter, prop: Any, text: str) -> float:
    """The width in pixels ``text`` takes with the text property ``prop`` on ``p``'s window
    (mathtext as it is rendered: inside :func:`mathtext_style`)."""
    from vtkmodules.vtkRenderingCore import vtkTextRenderer

    bbox = [0, 0, 0, 0]
    window = p.render_window
    dpi = int(window.GetDPI()) if window is not None else 72
    with mathtext_style():
        vtkTextRenderer().GetBoundingBox(prop, text, bbox, dpi)
    return float(bbox[1] - bbox[0])


def add_title(p: pv.Plotter, text: str, *, font_size: int = 14) -> Any:
    r"""A figure title in the upper-left corner of ``p``'s current panel, as :func:`plot_panels`
    draws them (for scripts that build their own plotter).

    Sized by the panel's height and the figure's print width (:func:`_title_pixels`,
    :data:`PRINT_WIDTH_INCHES`); ``$...$`` spans are typeset with matplotlib's mathtext (serif,
    enlarged by :func:`math_scale`; unicode text without matplotlib). Render inside
    :func:`mathtext_style` so the spans are serif like the rest, and frame the object below
    the title with ``fill_view(p, points, top=title_bottom(p, font_size=font_size))``.

    Parameters
    ----------
    p : pyvista.Plotter
        Its current subplot gets the title.
    text : str
        The title (``\n`` for more lines).
    font_size : int, default: 14
        Size in points (14 is the panels' size: 28 px on a 720 px panel).

    Returns
    -------
    vtkTextActor
        The title's actor.

    Examples
    --------
    >>> import pyvista as pv
    >>> from fvfviz.render import add_title, mathtext_style
    >>> p = pv.Plotter(off_screen=True, window_size=(400, 300))
    >>> actor = add_title(p, r"$f\circ\Phi^t$, t = 0.36")
    >>> with mathtext_style():
    ...     img = p.screenshot(return_img=True)
    >>> p.close()
    """
    if not isinstance(text, str):
        raise TypeError(f"add_title needs the title as a str, got {type(text).__name__}.")
    if isinstance(font_size, bool) or not isinstance(font_size, (int, np.integer)) or font_size < 1:
        raise ValueError(f"font_size must be a positive int (points), got {font_size!r}.")
    return _add_title(p, text, font_size=int(font_size))


def _panel_height(p: pv.Plotter) -> float:
    """The height in pixels of ``p``'s current panel (viewport)."""
    _, y0, _, y1 = p.renderer.GetViewport()
    return float((y1 - y0) * p.window_size[1])


def _panel_width(p: pv.Plotter) -> float:
    """The width in pixels of ``p``'s current panel (viewport)."""
    x0, _, x1, _ = p.renderer.GetViewport()
    return float((x1 - x0) * p.window_size[0])


#: A title of ``font_size`` points is ``font_size / TITLE_POINTS_PER_PANEL`` of its panel's
#: height (28 px for 14 points on a 720 px panel: legible at column width), 12–40 px.
TITLE_POINTS_PER_PANEL = 360.0
#: A colour bar's title is this fraction of the panel's height (26 px on a 720 px panel, 12–36
#: px), its tick labels :data:`BAR_LABEL_RATIO` of that (22 px; at least 12 px).
BAR_TITLE_HEIGHT = 26.0 / 720.0
BAR_LABEL_RATIO = 0.85


def _log_titled(title: str, log: bool) -> str:
    """A colour bar's title, marked ``(log)`` when its scale is logarithmic (panels with linear
    and log bars side by side must say which is which)."""
    return f"{title} (log)" if log else title


def _style_bar(bar: Any, p: pv.Plotter | None = None) -> None:
    """Typeset fonts (DejaVu Serif: ``|V|`` and ``∘`` render) and the title clear of the top
    label: VTK places a vertical bar's title just above its top label; a separation and a
    font size fixed in pixels keep them apart at any window size. With ``p`` (the plotter
    whose current panel holds the bar) the bar is made wide enough for its labels and title
    (:func:`_fit_bar`)."""
    title = bar.GetTitleTextProperty()
    math = bool(_MATH_SPAN.search(bar.GetTitle() or "")) and _mathtext_available()
    size = title.GetFontSize()
    # the title may be mathtext
    _use_font(title, round(size * math_scale(bar.GetTitle() or "")) if math else size, math=math)
    _use_font(bar.GetLabelTextProperty())
    bar.SetVerticalTitleSeparation(8)
    bar.UnconstrainedFontSizeOn()
    lut = bar.GetLookupTable()
    if lut is not None and hasattr(lut, "GetUseAboveRangeColor") and lut.GetUseAboveRangeColor():
        bar.DrawAboveRangeSwatchOn()  # a box above the bar, labelled "> top of the range"
        bar.SetAboveRangeAnnotation(f"> {lut.GetRange()[1]:.2g}")
        _use_font(bar.GetAnnotationTextProperty(), bar.GetLabelTextProperty().GetFontSize())
    if lut is not None:
        lo, hi = lut.GetRange()
        log = bool(lut.UsingLogScale()) if hasattr(lut, "UsingLogScale") else False
        ticks = nice_ticks(lo, hi, log=log)
        if len(ticks) >= 2:
            from vtkmodules.util.numpy_support import numpy_to_vtk

            bar.SetCustomLabels(numpy_to_vtk(np.asarray(ticks, dtype=np.float64), deep=True))
            bar.SetUseCustomLabels(True)
            bar.SetLabelFormat(tick_format(ticks))
            labels = [tick_format(ticks) % t for t in ticks]
        else:
            labels = [f"{lo:.2g}", f"{hi:.2g}"]
        if bar.GetDrawAboveRangeSwatch():
            labels.append(bar.GetAboveRangeAnnotation())
        if p is not None:
            _fit_bar(bar, p, labels)


#: Width of a digit of DejaVu Serif over its font size (0.636), rounded up: the labels' width;
#: a bar title's characters average about :data:`TITLE_CHAR_WIDTH` (measured on ``|[V1, sV2]|``).
DIGIT_WIDTH = 0.66
TITLE_CHAR_WIDTH = 0.55
#: A colour bar's colour strip is this fraction of its panel's width (30 px of 800); the bar
#: starts at :data:`BAR_LEFT` of the width, or further left so its text ends
#: :data:`BAR_MARGIN` before the panel's right edge.
BAR_STRIP_WIDTH = 0.0375
BAR_LEFT = 0.85
BAR_MARGIN = 0.012


def _bar_text_width(bar: Any, labels: Sequence[str]) -> tuple[float, float]:
    """Estimated pixel widths of ``bar``'s widest label and of its title (as typeset; spaces
    0.3 and sub- and superscripts 0.6 of a character)."""
    label_px = float(bar.GetLabelTextProperty().GetFontSize())
    title_px = float(bar.GetTitleTextProperty().GetFontSize())
    title = _MATH_SPAN.sub(lambda m: _plain_math(m.group(1)), (bar.GetTitle() or "").rstrip())
    scripts = set(_SUB.values()) | set(_SUP.values())
    ems = sum(0.3 if c == " " else 0.6 if c in scripts else 1.0 for c in title.strip())
    return (DIGIT_WIDTH * label_px * max((len(s) for s in labels), default=1),
            TITLE_CHAR_WIDTH * title_px * ems)


def _fit_bar(bar: Any, p: pv.Plotter, labels: Sequence[str]) -> None:
    """Size ``bar`` (vertical, in ``p``'s current panel) so its strip keeps
    :data:`BAR_STRIP_WIDTH` of the panel and its labels and title fit between the strip and the
    panel's right edge (less :data:`BAR_MARGIN`): larger text moves the bar left of
    :data:`BAR_LEFT`, and
    :func:`_free_right` tells :func:`fill_view` where it starts."""
    width = max(_panel_width(p), 1.0)
    strip = BAR_STRIP_WIDTH * width
    label_w, title_w = _bar_text_width(bar, labels)
    pad = 0.3 * bar.GetLabelTextProperty().GetFontSize()
    total = max(strip + pad + label_w, title_w, 0.1 * width)
    bar.SetBarRatio(strip / total)
    bar.SetPosition2(total / width, bar.GetPosition2()[1])
    bar.SetPosition(min(BAR_LEFT, 1.0 - BAR_MARGIN - total / width), bar.GetPosition()[1])


def _free_right(p: pv.Plotter) -> float:
    """Where the free part of ``p``'s current panel ends (fraction of its width): just left of
    its colour bars, or 0.98 without one (for ``fill_view(right=...)``)."""
    import vtk

    lefts = [a.GetPosition()[0] for a in _props(p)
             if isinstance(a, vtk.vtkScalarBarActor) and a.GetVisibility()]
    return min(lefts) - 0.01 if lefts else 0.98


def _props(p: pv.Plotter) -> list[Any]:
    """The props (actors, colour bars, text) of ``p``'s current panel."""
    coll = p.renderer.GetViewProps()
    return [coll.GetItemAsObject(k) for k in range(coll.GetNumberOfItems())]


#: Linear ticks are multiples of 1, 2 or 5 times a power of ten, as few as give at least
#: :data:`MIN_TICKS` inside the range; log ticks are decades, then 1-3 or 1-2-5 per decade.
MIN_TICKS = 3
MAX_TICKS = 7


def nice_ticks(lo: float, hi: float, *, log: bool = False) -> FloatArray:
    """Colour-bar ticks at round values inside ``[lo, hi]`` ("nice numbers").

    Parameters
    ----------
    lo, hi : float
        The colour range (``0 < lo`` when ``log``).
    log : bool, default: False
        Ticks for a log scale: powers of ten, or 1, 3 or 1, 2, 5 times them when the range
        holds fewer than :data:`MIN_TICKS` decades.

    Returns
    -------
    ndarray, shape (k,)
        Increasing ticks, 3 to 7 of them (the ends of the range when none fit, e.g. a
        degenerate range). A value within 1e-9 of the range's width of an end counts as inside.

    Examples
    --------
    >>> from fvfviz.render import nice_ticks
    >>> nice_ticks(0.0, 1.0).tolist(), nice_ticks(0.22, 1.0).tolist()
    ([0.0, 0.5, 1.0], [0.4, 0.6, 0.8, 1.0])
    >>> nice_ticks(1e-4, 0.3, log=True).tolist()
    [0.0001, 0.001, 0.01, 0.1]
    """
    lo, hi = float(lo), float(hi)
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo) or (log and lo <= 0):
        return np.array([lo, hi]) if np.isfinite(lo) and np.isfinite(hi) else np.zeros(0)
    if log:
        e_lo, e_hi = math.log10(lo), math.log10(hi)
        tol = 1e-9 * (e_hi - e_lo)
        for mantissas in ((1.0,), (1.0, 3.0), (1.0, 2.0, 5.0)):
            ticks = np.array([m * 10.0 ** e for e in range(math.floor(e_lo) - 1, math.ceil(e_hi) + 1)
                              for m in mantissas])
            ticks = ticks[(np.log10(ticks) >= e_lo - tol) & (np.log10(ticks) <= e_hi + tol)]
            if len(ticks) > MAX_TICKS:  # many decades: every second or third
                ticks = ticks[::-(-len(ticks) // MAX_TICKS)]
            if len(ticks) >= MIN_TICKS:
                return ticks
        return nice_ticks(lo, hi)  # less than a decade: round values at their log positions
    tol = 1e-9 * (hi - lo)
    top = 10.0 ** math.floor(math.log10(hi - lo))
    for step in (m * top * 10.0 ** e for e in (0, -1, -2) for m in (5.0, 2.0, 1.0)):
        k = np.arange(math.ceil((lo - tol) / step), math.floor((hi + tol) / step) + 1)
        if MIN_TICKS <= len(k) <= MAX_TICKS:
            return np.round(k * step, 12) + 0.0  # + 0.0: no -0
    return np.array([lo, hi])


def tick_format(ticks: ArrayLike) -> str:
    """A printf format that writes every tick exactly and briefly, one for all ticks: ``%g``
    (``0``, ``0.5``, ``0.002``, ``1e-05``) unless it writes two ticks alike, then the fewest
    significant digits that tell them apart.

    Parameters
    ----------
    ticks : array_like, shape (k,)
        E.g. from :func:`nice_ticks`.

    Examples
    --------
    >>> from fvfviz.render import tick_format
    >>> tick_format([0.0, 0.001, 0.002]), tick_format([1.0, 1.0000001])
    ('%g', '%.8g')
    """
    v = np.asarray(ticks, float)
    for p in range(6, 16):
        if len({f"{x:.{p}g}" for x in v}) == len(v):
            return "%g" if p == 6 else f"%.{p}g"
    return "%.17g"


#: Font of titles and colour bars: VTK's embedded Arial draws "[" and "]" as parentheses, which
#: turns a bracket [V1, V2] into (V1, V2); its Times draws them right.
TEXT_FONT = "times"


def _bar_args(title: str, p: pv.Plotter) -> dict[str, Any]:
    """A vertical colour bar at the right edge of its viewport, clear of the geometry, its title
    above the tick labels (:func:`_style_bar` sets a font that draws ``|`` and ``∘``).

    PyVista shares one bar, and one colour range, between all meshes of a plotter whose bars
    have the same title: panels of one figure would take each other's range. Trailing spaces,
    one per bar already in the plotter, keep each panel's bar its own."""
    size = int(np.clip(round(BAR_TITLE_HEIGHT * _panel_height(p)), 12, 36))
    label = max(12, round(BAR_LABEL_RATIO * size), round(_print_pixels(p, PRINT_LABEL_POINTS)))
    size = max(size, round(label / BAR_LABEL_RATIO))
    return {"title": _typeset(title)[0] + " " * len(p.scalar_bars), "n_labels": 3, "fmt": "%.2g",
            "vertical": True,
            "position_x": 0.85, "position_y": 0.1, "width": 0.1, "height": 0.7,
            "title_font_size": size, "label_font_size": label, "font_family": TEXT_FONT}


def plot_field(mesh: pv.PolyData, field: ArrayLike | str | None = None, *,
               screenshot: str | os.PathLike | None = None, streamlines: bool = True,
               glyphs: bool = False, lic: bool = False, **kwargs: Any) -> NDArray[np.uint8] | None:
    """The paper's figure in one call: ``|V|`` as colour plus flow lines for a fixed time.

    Parameters
    ----------
    mesh : pyvista.PolyData
    field : str or array_like, shape (n_cells, 3), optional
        Default: the active cell vectors.
    screenshot : path, optional
        Write a PNG there and return the image; otherwise show the window interactively.
    streamlines, glyphs, lic : bool
        Layers to draw (LIC replaces the flat colour map).
    **kwargs
        ``n_seeds``, ``time``, ``n_glyphs``, ``cmap``, ``window_size``, ``camera_position``,
        ``title`` (``$...$`` typeset as mathtext), ``line_color``, ``line_width``,
        ``arrowheads`` (see :func:`field_plotter`).

    Returns
    -------
    ndarray of uint8, shape (height, width, 3), or None when shown interactively.

    Notes
    -----
    Deterministic: a fixed window size, SSAA anti-aliasing (a fixed supersampling, no random
    sampling; off with ``lic``, which VTK's surface LIC does not support), a fixed theme,
    evenly spread seeds chosen without randomness, and a fixed LIC noise seed: the same call on
    the same renderer gives the same image.
    """
    p = field_plotter(mesh, field, streamlines=streamlines, glyphs=glyphs, lic=lic,
                      off_screen=True if screenshot is not None else None, **kwargs)
    if screenshot is None:
        with mathtext_style():
            p.show()
        return None
    Path(screenshot).parent.mkdir(parents=True, exist_ok=True)
    with mathtext_style():
        img = p.screenshot(str(screenshot), return_img=True)
    p.close()
    return np.asarray(img)


def animate_flow(mesh: pv.PolyData, f: ArrayLike | str, times: Sequence[float], path: str | os.PathLike,
                 *, field: ArrayLike | str | None = None, n_functions: int = 100,
                 method: str = "auto", cmap: str = "viridis",
                 window_size: tuple[int, int] = (600, 450), fps: int = 10,
                 camera_position: Any = "iso", progress: bool = True) -> Path:
    """Write the flow ``f ∘ Φ^t`` for each ``t`` in ``times`` as a GIF or MP4 (or PNG frames).

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    f : str or array_like, shape (n_points,)
        The function to flow.
    times : sequence of float
        One frame per time.
    field : str or array_like, shape (n_cells, 3), optional
        Default: the active cell vectors.
    n_functions : int, default: 100
        N_f (spectral method).
    method : {"auto", "trace", "spectral", "hat"}
        See :func:`fvfviz.flow`.
    cmap : str, default: "viridis"
    window_size : tuple of int, default: (600, 450)
    fps : int, default: 10
        Frames per second.
    camera_position : str or list, default: "iso"
    path : path
        ``.gif`` or ``.mp4`` (H.264 through imageio-ffmpeg) for an animation; any other suffix
        writes numbered PNG frames ``stem_000.png, ...`` next to it.
    progress : bool
        Show a progress bar over the frames.

    Returns
    -------
    pathlib.Path
        The GIF, or the folder of the frames.
    """
    import imageio.v3 as iio
    from tqdm.auto import tqdm

    from .filters import flow

    ts = [float(t) for t in times]
    if not ts:
        raise ValueError("times must hold at least one time.")
    if Path(path).suffix.lower() == ".mp4":  # checked before the work
        from ._extras import require

        require("imageio_ffmpeg", "video", "MP4 output")
    mesh = _bridge.as_polydata(mesh)
    out = flow(mesh, f, ts, field=field, n_functions=n_functions, method=method, name="_frame")
    vals = np.stack([out.point_data[f"_frame_{k}"] for k in range(len(ts))])
    clim = (float(np.nanmin(vals)), float(np.nanmax(vals)))
    surf = pv.PolyData(mesh.points, faces=mesh.faces)
    frames = []
    p = pv.Plotter(off_screen=True, window_size=window_size, theme=pv.themes.DocumentTheme())
    p.disable_anti_aliasing()
    surf.point_data["f"] = vals[0]
    p.add_mesh(surf, scalars="f", cmap=cmap, clim=clim, show_scalar_bar=True)
    p.camera_position = camera_position
    label = p.add_text("t = 0", font_size=12, font=TEXT_FONT)
    for k in tqdm(range(len(ts)), disable=not progress, desc="flow frames"):
        surf.point_data["f"] = vals[k]
        label.SetText(2, f"t = {ts[k]:.3g}")  # before the render: this frame's time
        p.render()  # screenshot() alone does not re-render a changed dataset
        frames.append(np.asarray(p.screenshot(return_img=True)))
    p.close()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        iio.imwrite(path, np.stack(frames), duration=1000 / fps, loop=0)
        return path
    if path.suffix.lower() == ".mp4":
        import imageio.v2 as iio2

        # H.264 needs even frame sizes
        h, w = (frames[0].shape[0] // 2) * 2, (frames[0].shape[1] // 2) * 2
        writer: Any = iio2.get_writer(path, fps=fps, codec="libx264", quality=8,
                                      macro_block_size=1)
        with writer:
            for fr in frames:
                writer.append_data(fr[:h, :w])
        return path
    for k, fr in enumerate(frames):
        iio.imwrite(path.with_name(f"{path.stem}_{k:03d}.png"), fr)
    return path.parent


_accessors.register(streamlines)
_accessors.register(glyphs)


def figure_path(name: str) -> Path:
    """Where a figure named ``name`` goes: ``$FVFVIZ_FIGURE_DIR/name`` (default ``./figures``).

    Parameters
    ----------
    name : str
        File name, e.g. ``"fig04.png"``.
    """
    folder = Path(os.environ.get("FVFVIZ_FIGURE_DIR", "figures"))
    folder.mkdir(parents=True, exist_ok=True)
    return folder / name


#: A key's marker rim in pixels (the key's flat discs need an outline on the white band).
KEY_RIM_PIXELS = 3.0
#: Sizes :func:`add_key` tries for a key wider than its figure (the last one is kept).
KEY_FIT_PASSES = 4


def add_key(path: str | os.PathLike, entries: Sequence[tuple[Any, ...]], *,
            ncol: int | None = None, font_pixels: float | None = None, dpi: int = 200) -> None:
    """Append a key (legend) under the figure at ``path``: per entry a round marker with a black
    rim, as the panels draw them, and its label. The panels stay pixel for pixel as they were.

    Parameters
    ----------
    path : path
        A PNG (e.g. from :func:`plot_panels`), rewritten in place, taller by the key's band.
    entries : sequence of (label, colour, size) or (label, colour, width, "line")
        The label (``$...$`` is mathtext), the marker's colour (``None``: the label alone) and
        its diameter in pixels (as the panel's ``markers``); with ``"line"`` a short line of
        that colour and width in pixels (for lines drawn in the panels, e.g. separatrices).
    ncol : int, optional
        Entries per row (default: all in one row).
    font_pixels : float, optional
        The labels' height in pixels; default that of the panels' 14-point titles at the print
        width (:data:`PRINT_WIDTH_INCHES`), at least 28.
    dpi : int, default: 200
        Only the PNG's recorded resolution (sizes are in pixels).

    Raises
    ------
    ImportError
        Without matplotlib (``pip install "fvfviz[gallery]"``).
    """
    try:
        import matplotlib.pyplot as plt
        from matplotlib.lines import Line2D
    except ImportError as err:  # pragma: no cover - the gallery extra has it
        raise ImportError('add_key draws the key with matplotlib: pip install "fvfviz[gallery]".'
                          ) from err
    if not entries:
        raise ValueError("add_key needs at least one (label, colour, size) entry.")
    img = plt.imread(str(path))
    h, w = img.shape[:2]
    ncol = len(entries) if ncol is None else int(ncol)
    if ncol < 1:
        raise ValueError(f"ncol must be a positive number of entries per row, got {ncol}.")
    fp = (max(28.0, PRINT_TITLE_POINTS * w / (72.0 * PRINT_WIDTH_INCHES))
          if font_pixels is None else float(font_pixels))
    band = round(fp * (34 + 44 * -(-len(entries) // ncol)) / 28.0)
    fig = plt.figure(figsize=(w / dpi, (h + band) / dpi), dpi=dpi)
    try:
        ax = fig.add_axes((0.0, band / (h + band), 1.0, h / (h + band)))
        ax.imshow(img, interpolation="none")
        ax.set_axis_off()
        pt = 72.0 / dpi  # points per pixel
        handles = [_key_handle(Line2D, entry, pt) for entry in entries]
        with mathtext_style():
            size = fp * pt
            for attempt in range(KEY_FIT_PASSES):  # smaller until it fits the figure's width
                legend = fig.legend(handles=handles, loc="lower center", ncol=ncol,
                                    frameon=False, handletextpad=0.3, columnspacing=1.6,
                                    prop={"family": "DejaVu Serif", "size": size})
                fig.canvas.draw()
                wide = legend.get_window_extent().width
                if wide <= 0.98 * w or attempt == KEY_FIT_PASSES - 1:
                    break
                legend.remove()
                size *= 0.97 * w / wide  # markers and gaps do not shrink: aim a little lower
            fig.savefig(str(path), dpi=dpi)
    finally:
        plt.close(fig)


def _key_handle(line2d: Any, entry: tuple[Any, ...], pt: float) -> Any:
    """One legend handle of :func:`add_key` (``pt``: points per pixel)."""
    if len(entry) == 4 and entry[3] == "line":
        label, colour, width, _ = entry
        return line2d([], [], color=colour, lw=float(width) * pt, label=label)
    if len(entry) != 3:
        raise ValueError(f"a key entry is (label, colour, size) or (label, colour, width, 'line'), "
                         f"got {entry!r}.")
    label, colour, size = entry
    return line2d([], [], ls="none", marker="o" if colour is not None else "none",
                  ms=float(size) * pt, mfc="none" if colour is None else colour, mec="black",
                  mew=KEY_RIM_PIXELS * pt, label=label)


def drawn_flow_lines(p: pv.Plotter) -> tuple[pv.PolyData, pv.PolyData | None]:
    """The surface and the flow lines that the last :func:`field_plotter` call on ``p`` drew
    (for arrowheads added after the camera is final: :func:`add_arrowheads`).

    Parameters
    ----------
    p : pyvista.Plotter

    Returns
    -------
    (pyvista.PolyData, pyvista.PolyData or None)
        The triangulated surface and its flow lines (None with ``streamlines=False``).

    Raises
    ------
    ValueError
        If no :func:`field_plotter` call drew on ``p``.
    """
    drawn = getattr(p, "_fvfviz_flow_lines", None)
    if drawn is None:
        raise ValueError("no field was drawn on this plotter: call field_plotter(mesh, field, "
                         "plotter=p) first.")
    return drawn


def _line_layers(spec: dict) -> list[tuple[Any, Any, float]]:
    """A panel's ``lines`` as ``(polylines, colour, width)`` layers: one PolyData in
    ``lines_color`` and ``lines_width`` (default ``line_color`` and ``line_width`` when given,
    else black and 3 px), or a list of PolyData, ``(PolyData, colour)`` or
    ``(PolyData, colour, width)`` (missing parts: those defaults). Any PyVista dataset of
    lines serves as the PolyData."""
    color = spec.get("lines_color", spec.get("line_color", "black"))
    width = float(spec.get("lines_width", spec.get("line_width", 3.0)))
    lines = spec["lines"]
    if isinstance(lines, pv.DataSet):
        return [(lines, color, width)]
    if not isinstance(lines, (list, tuple)):
        raise TypeError("a panel's lines must be a PolyData or a list of PolyData, (PolyData, "
                        f"colour) or (PolyData, colour, width) layers, got {type(lines).__name__}.")
    layers = []
    for item in lines:
        if isinstance(item, pv.DataSet):
            item = (item,)
        if (not isinstance(item, (list, tuple)) or not 1 <= len(item) <= 3
                or not isinstance(item[0], pv.DataSet)):
            raise TypeError("each layer of a panel's lines must be a PolyData, (PolyData, colour) "
                            f"or (PolyData, colour, width), got {item!r:.80}.")
        layers.append((item[0], item[1] if len(item) > 1 else color,
                       float(item[2]) if len(item) > 2 else width))
    return layers


def _share_camera(p: pv.Plotter, shifts: Sequence[float]) -> None:
    """Give every panel of ``p`` the first panel's view (linked views: one scale), panned
    sideways by ``shifts`` (fractions of a panel's width: to the middle of the panel's own free
    part, which a colour bar may narrow)."""
    import vtk

    cam0 = vtk.vtkCamera()
    cam0.DeepCopy(p.renderers[0].GetActiveCamera())  # before the first panel's own shift
    for ren, shift in zip(p.renderers, shifts, strict=True):
        cam = ren.GetActiveCamera()
        cam.DeepCopy(cam0)
        if shift:
            x0, y0, x1, y1 = ren.GetViewport()
            aspect = (x1 - x0) * p.window_size[0] / max((y1 - y0) * p.window_size[1], 1.0)
            pos, fp = np.array(cam.GetPosition()), np.array(cam.GetFocalPoint())
            d = (fp - pos) / np.linalg.norm(fp - pos)
            rgt = np.cross(d, np.array(cam.GetViewUp()))
            rgt /= np.linalg.norm(rgt)
            if cam.GetParallelProjection():
                half_h = cam.GetParallelScale()
            else:
                half_h = np.linalg.norm(fp - pos) * math.tan(math.radians(cam.GetViewAngle()) / 2)
            offset = -float(shift) * half_h * aspect * rgt  # the object `shift` ndc right
            cam.SetPosition(*(pos + offset))
            cam.SetFocalPoint(*(fp + offset))
        ren.ResetCameraClippingRange()


def _default_bars(panels: Sequence[dict], cols: int, *, shared: bool) -> list[bool]:
    """Whether each panel draws its colour bar by default: all do, except that of the field
    panels on the shared range (``shared``: :func:`plot_panels`'s ``share_clim``) only the last
    of each row shows it (one bar per range and row)."""
    uses = [shared and "field" in s_ and s_.get("clim") is None for s_ in panels]
    last = {k // cols: k for k in range(len(panels)) if uses[k]}  # the last one of each row
    return [not uses[k] or last[k // cols] == k for k in range(len(panels))]


def plot_panels(panels: Sequence[dict], path: str | os.PathLike, *,
                panel_size: tuple[int, int] = (800, 720), camera_position: Any = "iso",
                link_views: bool = True, rows: int = 1, share_clim: bool = False) -> None:
    """Several meshes side by side, written to a PNG (paper-style multi-panel figures).

    Each panel is a dict with ``mesh`` and either ``field`` (cell vectors: norm colour plus flow
    lines; options ``n_seeds``, ``time``, ``glyphs``, ``n_glyphs``, ``glyph_shaft`` (the
    arrows' shaft thickness factor, see :func:`glyphs`), ``lic``, ``arrowheads``
    (bool: an arrowhead at the downstream end of each flow line, see :func:`field_plotter`),
    ``line_color`` and ``line_width`` of the flow lines, default white and 2 px) or
    ``scalars`` (a point or cell array), plus optional ``title``, ``cmap``, ``clim``,
    ``camera_position`` (this panel's view, e.g. a ``[position, focal point, up]`` list;
    default ``camera_position``), ``points`` (an (k, 3) array drawn as red dots), ``markers``
    (a list of ``(points, colour)`` pairs) and ``lines`` (extra PolyData drawn over a light
    halo in ``lines_color`` and ``lines_width``; default ``line_color`` and ``line_width`` when
    given, else black and 3 px; or a list of layers, each a PolyData, ``(PolyData, colour)``
    or ``(PolyData, colour, width)``, e.g. rings coloured by sign), ``bar_title`` (the colour
    bar's title; default ``∣V∣`` for fields, the array's name for scalars), ``streamlines``
    (bool), ``log_scale``, ``above_color`` (the colour of norms, or scalars, above ``clim``, see
    :func:`field_plotter`), ``show_bar`` (bool, default True: draw the colour bar; with
    ``share_clim`` the default is True only on the last panel of each row on the shared
    range, so the compared panels show their one range once; a panel without a bar frames
    its surface in the freed width too).
    ``title`` and ``bar_title`` typeset ``$...$`` with matplotlib's mathtext (serif, like the
    rest; e.g. ``"$N_D = 16$"``, ``"$f\\circ\\Phi^t$"``); without matplotlib the spans are
    shown as unicode text (``f∘Φᵗ``). Non-negative
    ``scalars`` (norms, errors) get :func:`robust_clim` unless ``clim`` or
    ``robust_clim=False``; cell scalars are shown at the vertices (area-weighted mean).
    Panels fill ``rows`` rows left to right (e.g. a front and a back row). Views are linked
    only when every panel uses the shared camera.
    Anti-aliased (SSAA, unless a panel uses LIC), smooth shading.

    Parameters
    ----------
    panels : sequence of dict
        The panels, as described above.
    path : path
        The PNG to write.
    panel_size : tuple of int, default: (800, 720)
        Pixels per panel.
    camera_position : str or list, default: "iso"
        The view of panels that give none.
    link_views : bool, default: True
        Give every panel one view and scale (when every panel uses ``camera_position``): the
        first panel's, framed to fit the narrowest free part (left of the widest colour bar),
        panned sideways to the middle of each panel's own free part.
    rows : int, default: 1
        Number of rows.
    share_clim : bool, default: False
        Give every ``field`` panel without its own ``clim`` one colour range (and scale):
        :func:`robust_clim` of all their norms together, area-weighted. Panels that are
        compared must share it, or equal colours mean different norms.

    Notes
    -----
    Each panel's camera is zoomed and panned so its mesh fills the panel left of its colour bar
    (:func:`fill_view`). A marker is ``(points, colour)`` or ``(points, colour, size)`` (size in
    pixels, default 18), drawn as a shaded sphere (no outline: pick colours that differ from
    the surface's).
    """
    n = len(panels)
    if n == 0:
        raise ValueError("plot_panels needs at least one panel.")
    if not isinstance(rows, int) or not 1 <= rows <= n:
        raise ValueError(f"rows must be an integer in 1..{n} (the number of panels), got {rows!r}.")
    cols = -(-n // rows)
    p = pv.Plotter(off_screen=True, shape=(rows, cols),
                   window_size=(panel_size[0] * cols, panel_size[1] * rows),
                   theme=pv.themes.DocumentTheme(), border=False)
    if not any(spec.get("lic", False) for spec in panels):  # LIC breaks under SSAA
        enable_ssaa(p)
    shared: tuple[tuple[float, float], bool] | None = None
    if share_clim:
        norms, areas = [], []
        for spec in panels:
            if "field" in spec and spec.get("clim") is None:
                m_ = _bridge.as_polydata(spec["mesh"])
                norms.append(np.linalg.norm(_bridge.cell_vectors(m_, spec["field"]), axis=1))
                areas.append(_cell_areas(pv.PolyData(m_.points, faces=m_.faces)))
        if norms:
            shared = robust_clim(np.concatenate(norms), weights=np.concatenate(areas))
    bars = _default_bars(panels, cols, shared=shared is not None)
    tops: list[float] = []
    rights: list[float] = []
    heads: dict[int, tuple[pv.PolyData, pv.PolyData, Any, float]] = {}
    for k, spec in enumerate(panels):
        p.subplot(k // cols, k % cols)
        mesh = _bridge.as_polydata(spec["mesh"])
        cmap = spec.get("cmap", "viridis")
        camera = spec.get("camera_position", camera_position)
        if "field" in spec:
            clim, log = (spec.get("clim"), spec.get("log_scale"))
            if clim is None and shared is not None:
                clim, log = shared
            field_plotter(mesh, spec["field"], plotter=p, n_seeds=spec.get("n_seeds", 120),
                          time=spec.get("time"), glyphs=spec.get("glyphs", False), cmap=cmap,
                          n_glyphs=spec.get("n_glyphs", 300), lic=spec.get("lic", False),
                          streamlines=spec.get("streamlines", not spec.get("lic", False)),
                          line_color=spec.get("line_color", "white"),
                          line_width=float(spec.get("line_width", 2.0)),
                          camera_position=camera, clim=clim, log_scale=log,
                          bar_title=spec.get("bar_title"), fill=False, arrowheads=False,
                          above_color=spec.get("above_color"),
                          show_bar=bool(spec.get("show_bar", bars[k])),
                          glyph_shaft=float(spec.get("glyph_shaft", 1.0)))
            flow_surf, flow_lines = drawn_flow_lines(p)
            if spec.get("arrowheads", False) and flow_lines is not None and flow_lines.n_points:
                heads[k] = (flow_surf, flow_lines, spec.get("line_color", "white"),
                            float(spec.get("line_width", 2.0)))
        else:
            surf = pv.PolyData(mesh.points, faces=mesh.faces)
            arr = spec["scalars"]
            vals = np.asarray(mesh[arr] if isinstance(arr, str) else arr, dtype=float)
            label = arr if isinstance(arr, str) else spec.get("title", "value")
            if vals.shape[0] == mesh.n_points:
                weights = _vertex_mean(surf, _cell_areas(surf))
                surf.point_data[label] = vals
            else:  # shown at the vertices (area-weighted mean): per-face colours facet
                weights = _cell_areas(surf)
                surf.point_data[label] = _vertex_mean(surf, vals)
            clim, log = spec.get("clim"), bool(spec.get("log_scale", False))
            if clim is None and spec.get("robust_clim", bool(np.all(vals >= 0))):
                clim, log = robust_clim(vals, weights=weights)
            p.add_mesh(surf, scalars=label, preference="point", cmap=cmap, clim=clim,
                       log_scale=log, show_scalar_bar=False, smooth_shading=True,
                       split_sharp_edges=True, above_color=spec.get("above_color"))
            if spec.get("show_bar", True):
                _style_bar(p.add_scalar_bar(**_bar_args(
                    _log_titled(spec.get("bar_title", label), log), p)), p)
            p.camera_position = camera
        markers = [(spec["points"], "red")] if "points" in spec else []
        for marker in markers + list(spec.get("markers", ())):
            pts = np.asarray(marker[0], float).reshape(-1, 3)
            size = float(marker[2]) if len(marker) > 2 else 18.0
            if len(pts):
                actor = p.add_mesh(pv.PolyData(pts), color=marker[1],
                                   point_size=screen_pixels(p, size),
                                   render_points_as_spheres=True, specular=0.6)
                actor.mapper.resolve = "polygon_offset"
        if "lines" in spec:
            for layer, color, width in _line_layers(spec):
                add_lines(p, layer, color=color, width=width, halo="white")
        title = spec.get("title")
        tops.append(title_bottom(p, font_size=14, lines=title.count("\n") + 1) if title else 1.0)
        rights.append(_free_right(p))
        fill_view(p, mesh.points, top=tops[-1], right=rights[-1])
        if spec.get("title"):
            _add_title(p, spec["title"], font_size=14)
    if link_views and all("camera_position" not in s_ for s_ in panels):
        p.subplot(0, 0)
        fill_view(p, _bridge.as_polydata(panels[0]["mesh"]).points, top=tops[0],
                  right=min(rights))
        _share_camera(p, [r - min(rights) for r in rights])
    for k, (surf, lines, color, width) in heads.items():  # sized for the final cameras
        p.subplot(k // cols, k % cols)
        add_arrowheads(p, surf, lines, color=color, width=width, halo=halo_for(color))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with mathtext_style():
        p.screenshot(str(path))
    p.close()
