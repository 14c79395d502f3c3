"""``fvfviz explore MESH``: a browser explorer for functional vector fields (trame).

Pick the number of fields and the basis sizes, compute AKVFs (off the event loop, with progress
in the page), switch between colour-by-norm, streamlines, glyphs and LIC, play or slide the flow
time t to watch a function flow along the selected field, upload another mesh, reset the camera,
and download a screenshot or the result as ``.vtp``. The view is rendered on the server
(offscreen VTK) and streamed to the page, so it works headless. Binds to 127.0.0.1 unless told
otherwise.
"""

from __future__ import annotations

import asyncio
import logging
import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pyvista as pv

from . import _bridge, ops
from .core import EigenSolverError
from .filters import akvf, flow
from .io import read_mesh
from .render import glyphs as render_glyphs
from .render import lic_actor
from .render import streamlines as render_streamlines

__all__ = ["Explorer", "build_app"]

log = logging.getLogger(__name__)
MODES = ["norm", "streamlines", "glyphs", "lic", "flow"]
#: File types the upload accepts (what :func:`fvfviz.io.read_mesh` reads).
UPLOAD_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".vtp", ".vtk")
#: Flow playback: time step per frame and the end of the slider.
PLAY_STEP, TIME_MAX = 0.1, 10.0
#: The controls of the compute panel: the AKVF operation's options (one control each, from its
#: spec), with the explorer's own starting values where they differ from the defaults.
CONTROLS = ops.get("akvf").spec.options
STARTING_VALUES = {"n_fields": 2, "n_functions": 60, "n_basis_fields": 60}


class Explorer:
    """The state and the scene of the explorer (independent of the web layer, for tests).

    Parameters
    ----------
    mesh : pyvista.PolyData
        The surface to show first.
    window_size : tuple of int, default: (800, 600)
    """

    def __init__(self, mesh: pv.PolyData, *, window_size: tuple[int, int] = (800, 600)) -> None:
        self.plotter = pv.Plotter(off_screen=True, window_size=list(window_size),
                                  theme=pv.themes.DocumentTheme())
        self.options: dict[str, Any] = {o.name: STARTING_VALUES.get(o.name, o.default)
                                        for o in CONTROLS}
        self.field_index, self.mode, self.time = 0, "streamlines", 0.0
        self.status = ""
        self.progress_text = ""
        self.shown: pv.PolyData | None = None
        self._props: list[Any] = []
        self.load(mesh)

    def load(self, mesh: pv.PolyData, *, repair: bool | None = None) -> None:
        """Show a new mesh (its previous results are dropped).

        A mesh the filters refuse (collapsed or duplicated faces, edges of more than two faces,
        bow-tie vertices, ...) is repaired with :func:`fvfviz.repair` and the status says what
        was fixed: the page has no Python prompt to run the repair from.

        Parameters
        ----------
        mesh : pyvista.PolyData
        repair : bool, optional
            None (default): repair only a mesh the filters refuse; True: always; False: never
            (a refused mesh raises).

        Raises
        ------
        ValueError
            If the mesh is refused and cannot be repaired (or ``repair=False``).
        """
        mesh = _bridge.as_polydata(mesh)
        fixed = ""
        if repair:
            mesh, fixed = _repaired(mesh)
        try:
            _bridge.bridge(mesh)  # validate now: a clear error before any computation
        except ValueError as exc:
            if repair is not None:
                raise
            try:
                mesh, fixed = _repaired(mesh)
                _bridge.bridge(mesh)
            except ValueError as again:
                raise ValueError(f"cannot use this mesh, even repaired: {again} (it was: "
                                 f"{exc})") from exc
        self.mesh = mesh.copy(deep=True)  # the bump array below must not land on the caller's mesh
        self.result: pv.PolyData | None = None
        p = self.mesh.points
        self.mesh.point_data["fvf_bump"] = np.exp(
            -np.sum((p - p[np.argmax(p[:, 0])]) ** 2, axis=1) / (0.05 * np.ptp(p, axis=0).max() ** 2))
        self.status = f"{self.mesh.n_points} points, {self.mesh.n_cells} cells"
        if fixed:
            self.status = f"repaired ({fixed}): {self.status}"
        self.redraw(reset_camera=True)

    def load_bytes(self, name: str, content: bytes) -> None:
        """Show a mesh uploaded as a file's bytes.

        Parameters
        ----------
        name : str
            The file's name (its suffix tells the format, one of :data:`UPLOAD_SUFFIXES`).
        content : bytes
        """
        suffix = Path(name).suffix.lower()
        if suffix not in UPLOAD_SUFFIXES:
            raise ValueError(f"cannot read {name!r}: upload one of {', '.join(UPLOAD_SUFFIXES)}.")
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"upload{suffix}"
            path.write_bytes(content)
            self.load(read_mesh(path))
        self.status = f"{name}: {self.status}"

    def compute(self, *, redraw: bool = True) -> None:
        """Compute the AKVFs of the current mesh with the current sizes; progress lines go to
        :attr:`progress_text` (safe to run in a worker thread with ``redraw=False``, then
        :meth:`redraw` in the thread that renders).

        Parameters
        ----------
        redraw : bool, default: True
            Draw the result right away.
        """
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UserWarning)
            kw: dict[str, Any] = {}
            if os.environ.get("FVFVIZ_CACHE_DIR"):  # bases across sessions, if set
                kw["cache"] = os.environ["FVFVIZ_CACHE_DIR"]
            self.result = akvf(self.mesh, **self.options, progress_bar=self._report, **kw)
        res = self.result.field_data["akvf_residuals"]
        self.status = "residuals " + ", ".join(f"{r:.3g}" for r in res)
        for w in caught:  # the warning's own words, in the page (not only the server's log)
            self.status += f". Warning: {w.message}"
        self.field_index = min(self.field_index, self.n_fields - 1)
        self.progress_text = ""
        if redraw:
            self.redraw()

    def _report(self, line: str) -> None:
        self.progress_text = line

    @property
    def n_fields(self) -> int:
        """How many fields the compute button asks for."""
        return int(self.options["n_fields"])

    def set_options(self, values: dict[str, Any]) -> None:
        """Take the compute panel's values (text from the page: numbers are parsed), checked
        by the AKVF operation's spec; a bad value raises and changes nothing.

        Parameters
        ----------
        values : dict
            Option name → value, for some of :data:`CONTROLS`.
        """
        new = dict(self.options)
        for o in CONTROLS:
            if o.name not in values:
                continue
            v = values[o.name]
            if o.kind == "int" and isinstance(v, str):
                try:
                    v = int(v.strip())
                except ValueError:
                    raise ValueError(f"{o.title}: give a whole number, got {v!r}.") from None
            elif o.kind == "int" and isinstance(v, float) and v.is_integer():
                v = int(v)
            new[o.name] = v
        ops.get("akvf").spec.check_options(new)
        self.options = new

    @property
    def field(self) -> str:
        """The name of the field shown, ``akvf_<field_index>``."""
        return f"akvf_{self.field_index}"

    def describe_view(self) -> str:
        """What :meth:`redraw` is about to draw, for the page while it draws (a LIC or a flow
        on a large mesh takes seconds to tens of seconds)."""
        if self.result is None:
            return "drawing the mesh"
        what = {"norm": "the norm of", "streamlines": "the streamlines of",
                "glyphs": "the arrows of", "lic": "the line integral convolution (LIC) of",
                "flow": f"the flow to t = {self.time:g} along"}[self.mode]
        slow = " (slow: a LIC takes seconds to tens of seconds)" if self.mode == "lic" else ""
        return f"drawing {what} {self.field}{slow}"

    def _clear(self) -> None:
        """Remove what :meth:`redraw` drew. (``Plotter.clear`` would also reset the renderer,
        after which VTK's surface LIC draws blank or in tiles.)"""
        p = self.plotter
        for prop in self._props:
            p.remove_actor(prop, render=False)
        self._props.clear()
        for title in list(p.scalar_bars.keys()):
            p.remove_scalar_bar(title, render=False)

    def redraw(self, *, reset_camera: bool = False) -> None:
        """Draw the current field in the current style.

        Parameters
        ----------
        reset_camera : bool, default: False
            Also fit the camera to the mesh.
        """
        p = self.plotter
        cam = None if reset_camera else p.camera_position
        self._clear()
        add = self._props.append
        self.shown = None
        if self.result is None:  # shaded, with a hint of what to do
            add(p.add_mesh(self.mesh, color="lightgray", smooth_shading=True,
                           split_sharp_edges=True))
            add(p.add_text("Compute finds the approximately Killing fields of this mesh",
                           font_size=10, color="dimgray"))
        else:
            out, name = self.result, self.field
            self.shown = out
            if self.mode == "lic":
                actor = lic_actor(out, name)
                add(p.add_actor(actor)[0])
                p.add_scalar_bar(title=f"{name} norm", mapper=actor.GetMapper())
            elif self.mode == "flow":
                self.shown = flow(out, "fvf_bump", self.time, field=name,
                                  n_functions=self.options["n_functions"])
                add(p.add_mesh(self.shown, scalars="fvf_flow", cmap="viridis", clim=(0.0, 1.0)))
            else:
                norm = np.linalg.norm(out[name], axis=1)
                # a shallow copy: add_mesh stores the colours as an array ("Data") on the mesh it
                # draws, which must not reach the exported result
                add(p.add_mesh(out.copy(deep=False), scalars=norm, cmap="viridis",
                               scalar_bar_args={"title": f"{name} norm"}))
                if self.mode == "streamlines":
                    add(p.add_mesh(render_streamlines(out, name, n_seeds=120), color="white",
                                   line_width=2))
                elif self.mode == "glyphs":
                    add(p.add_mesh(render_glyphs(out, name, n_glyphs=300), color="black"))
        if cam is None:
            p.camera_position = "iso"
        else:
            p.camera_position = cam

    def reset_camera(self) -> None:
        """Fit the camera to the mesh, in the isometric view."""
        self.plotter.camera_position = "iso"
        self.plotter.reset_camera()

    def screenshot_png(self) -> bytes:
        """The current view as PNG bytes."""
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "view.png"
            self.plotter.screenshot(str(path))
            return path.read_bytes()

    def export_vtp(self) -> bytes:
        """What is shown (the mesh with the fields, or the flowed function) as ``.vtp`` bytes."""
        data = self.shown if self.shown is not None else self.mesh
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "result.vtp"
            data.save(path)
            return path.read_bytes()


def _repaired(mesh: pv.PolyData) -> tuple[pv.PolyData, str]:
    """The mesh repaired by :func:`fvfviz.repair`, and what was fixed (one line)."""
    from .filters import repair

    out = repair(mesh)
    summary = out.field_data.get("fvf_repair_summary")
    return out, str(summary[0]) if summary is not None and len(summary) else "no changes"


def require_trame() -> None:
    """Raise :class:`fvfviz._extras.MissingExtraError` (naming ``fvfviz[explore]``) unless the
    trame stack is installed."""
    from ._extras import require

    for module in ("trame", "trame_vuetify", "trame_vtk", "trame_pyvista"):
        require(module, "explore", "the explorer")


def _uploaded(value: Any) -> tuple[str, bytes] | None:
    """(name, bytes) of the file a VFileInput delivered (a dict, or a list of one)."""
    if isinstance(value, list):
        value = value[0] if value else None
    if not isinstance(value, dict) or "content" not in value:
        return None
    content = value["content"]
    if isinstance(content, list):  # large files arrive in chunks
        content = b"".join(content)
    return str(value.get("name", "upload")), bytes(content)


def build_app(mesh: pv.PolyData, *, server: Any = None) -> tuple[Any, Explorer]:
    """Create the trame server and its UI around an :class:`Explorer`.

    Parameters
    ----------
    mesh : pyvista.PolyData
        The surface to explore.
    server : trame server, optional
        Default: a new one.
    """
    require_trame()
    from trame.app import asynchronous, get_server
    from trame.ui.vuetify3 import SinglePageWithDrawerLayout
    from trame.widgets import vuetify3 as v3
    from trame_pyvista import plotter_ui

    server = server or get_server(client_type="vue3")
    state, ctrl = server.state, server.controller
    ex = Explorer(mesh)
    state.update({**ex.options, "mode": ex.mode, "field_index": 0,
                  "time": 0.0, "status": ex.status, "busy": False, "progress_text": "", "drawing": "",
                  "playing": False, "upload": None, "trame__title": "fvfviz explorer"})

    def refresh() -> None:
        state.status = ex.status
        state.field_index = ex.field_index  # a clamped index shows the index used
        ctrl.view_update()

    async def compute_in_background() -> None:
        loop = asyncio.get_running_loop()
        job = loop.run_in_executor(None, lambda: ex.compute(redraw=False))
        while not job.done():  # the page stays live; progress arrives every quarter second
            await asyncio.sleep(0.25)
            with state:
                state.progress_text = ex.progress_text
        try:
            job.result()
        except (ValueError, TypeError, EigenSolverError) as exc:
            ex.status = f"error: {exc}"
        ex.redraw()
        with state:
            state.busy = False
            state.progress_text = ""
            refresh()

    def on_compute() -> None:
        if state.busy:
            return
        try:
            ex.set_options({o.name: state[o.name] for o in CONTROLS})
        except (ValueError, TypeError) as exc:
            ex.status = f"error: {exc}"
            refresh()
            return
        state.busy = True
        state.progress_text = "starting"
        asynchronous.create_task(compute_in_background())

    async def play() -> None:
        while state.playing and float(state.time) < TIME_MAX:
            with state:
                state.time = round(min(TIME_MAX, float(state.time) + PLAY_STEP), 6)
            await asyncio.sleep(0.05)
        with state:
            state.playing = False

    def on_play() -> None:
        if state.playing:
            state.playing = False
            return
        if ex.result is None:
            ex.status = "compute the fields first: the flow follows the selected field"
            refresh()
            return
        state.mode = "flow"
        if float(state.time) >= TIME_MAX:
            state.time = 0.0
        state.playing = True
        asynchronous.create_task(play())

    def on_reset_camera() -> None:
        ex.reset_camera()
        ctrl.view_update()

    @state.change("upload")
    def on_upload(upload: Any, **_: Any) -> None:
        got = _uploaded(upload)
        if got is None:
            return
        state.playing = False
        try:
            ex.load_bytes(*got)
        except (ValueError, TypeError, OSError) as exc:
            ex.status = f"error: {exc}"
        refresh()

    drawing = {"scheduled": False}

    async def draw_soon() -> None:
        """Redraw once the page shows what is being drawn (the status and a bar reach it
        first; the render then runs here, in the thread that owns the GL context); changes that
        came meanwhile are drawn together."""
        await asyncio.sleep(0.05)
        drawing["scheduled"] = False
        try:
            ex.redraw()
        finally:
            with state:
                state.drawing = ""
                refresh()  # the status again (not "drawing ...")

    @state.change("mode", "field_index", "time")
    def on_view_change(mode: str, field_index: Any, time: Any, **_: Any) -> None:
        ex.mode, ex.time = mode, float(time)
        try:
            ex.field_index = max(0, min(int(field_index), ex.n_fields - 1))
        except (ValueError, TypeError):
            pass  # a half-typed number: keep the field shown
        state.field_index = ex.field_index  # a clamped index shows the index used, at once
        if state.playing:  # the frames of the flow: drawn at once, the status stays
            ex.redraw()
            ctrl.view_update()
            return
        state.drawing = ex.describe_view()
        state.status = f"{state.drawing} ..."
        if not drawing["scheduled"]:
            drawing["scheduled"] = True
            asynchronous.create_task(draw_soon())

    @ctrl.trigger("fvf_export_png")
    def export_png() -> bytes:
        return ex.screenshot_png()

    @ctrl.trigger("fvf_export_vtp")
    def export_vtp() -> bytes:
        return ex.export_vtp()

    ctrl.compute = on_compute
    ctrl.play = on_play
    ctrl.reset_camera = on_reset_camera
    with SinglePageWithDrawerLayout(server) as layout:
        layout.title.set_text("fvfviz explorer")
        with layout.drawer:
            for o in CONTROLS:  # generated from the AKVF operation's spec
                if o.choices:
                    v3.VSelect(v_model=(o.name,), items=(f"{o.name}_choices", list(o.choices)),
                               label=o.title, hint=o.help, id=o.name)
                else:
                    v3.VTextField(v_model=(o.name,), label=o.title, hint=o.help,
                                  type="number", id=o.name)
            v3.VBtn("compute AKVFs", click=ctrl.compute, id="compute", loading=("busy",),
                    block=True)
            v3.VProgressLinear(indeterminate=True, v_show=("busy",), id="busy_bar")
            v3.VAlert(text=("progress_text",), v_show=("busy",), density="compact",
                      id="progress", type="info")
            v3.VSelect(v_model=("mode",), items=("modes", MODES), label="view", id="mode")
            v3.VTextField(v_model=("field_index",), label="field index", type="number",
                          id="field_index")
            v3.VSlider(v_model=("time",), min=0.0, max=TIME_MAX, step=PLAY_STEP,
                       label="flow time t", id="time", thumb_label=True)
            v3.VBtn(text=("playing ? 'pause' : 'play the flow'",), click=ctrl.play, id="play",
                    block=True)
            v3.VFileInput(v_model=("upload",), label="upload a mesh",
                          accept=",".join(UPLOAD_SUFFIXES), id="upload", show_size=True)
            v3.VBtn("reset camera", click=ctrl.reset_camera, id="reset_camera", block=True)
            v3.VBtn("screenshot (.png)", id="export_png", block=True,
                    click="utils.download('fvfviz.png', trigger('fvf_export_png'), "
                          "'image/png')")
            v3.VBtn("result (.vtp)", id="export_vtp", block=True,
                    click="utils.download('fvfviz_result.vtp', trigger('fvf_export_vtp'), "
                          "'application/octet-stream')")
            v3.VProgressLinear(indeterminate=True, v_show=("drawing",), id="drawing_bar",
                               color="primary")
            v3.VAlert(text=("status",), density="compact", id="status",
                      type=("drawing ? 'info' : undefined",))
        with layout.content:
            with v3.VContainer(fluid=True, classes="pa-0 fill-height"):
                view = plotter_ui(ex.plotter, mode="server", add_menu=False)
                ctrl.view_update = view.update
    state.modes = MODES
    for o in CONTROLS:
        if o.choices:
            state[f"{o.name}_choices"] = list(o.choices)
    return server, ex


def check_port(host: str, port: int) -> None:
    """Raise ``OSError`` with the fix when ``host:port`` cannot be served on (in use, or not an
    address of this machine); port 0 (any free port) always passes.

    Parameters
    ----------
    host : str
    port : int
    """
    import socket

    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as exc:
            raise OSError(f"cannot serve on {host}:{port} ({exc.strerror or exc}): choose another "
                          f"port with --port, or stop what uses it.") from None


def run(mesh: pv.PolyData, *, host: str = "127.0.0.1", port: int = 8080) -> None:
    """Start the explorer and block; prints the address it serves on.

    Parameters
    ----------
    mesh : pyvista.PolyData
    host : str, default: "127.0.0.1"
    port : int, default: 8080
    """
    check_port(host, port)  # before the URL is printed
    server, _ = build_app(mesh)
    print(f"fvfviz explorer: http://{host}:{port}/", flush=True)
    server.start(host=host, port=port, open_browser=False, show_connection_info=False)
