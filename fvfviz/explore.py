"""``fvfviz explore MESH``: a browser explorer for functional vector fields (trame).

Pick the number of fields and the basis sizes, compute AKVFs, switch between colour-by-norm,
streamlines, glyphs and LIC, slide the flow time t to watch a function flow along the selected
field, and load another mesh. The view is rendered on the server (offscreen VTK) and streamed to
the page, so it works headless. Binds to 127.0.0.1 unless told otherwise.
"""

from __future__ import annotations

import logging
import os
import warnings
from typing import Any

import numpy as np
import pyvista as pv

from . import _bridge, datasets
from .filters import AKVFQualityWarning, akvf, flow
from .render import glyphs as render_glyphs
from .render import lic_actor
from .render import streamlines as render_streamlines

__all__ = ["Explorer", "build_app"]

log = logging.getLogger(__name__)
MODES = ["norm", "streamlines", "glyphs", "lic", "flow"]


class Explorer:
    """The state and the scene of the explorer (independent of the web layer, for tests)."""

    def __init__(self, mesh: pv.PolyData, *, window_size: tuple[int, int] = (800, 600)) -> None:
        self.plotter = pv.Plotter(off_screen=True, window_size=list(window_size),
                                  theme=pv.themes.DocumentTheme())
        self.n_fields, self.n_functions, self.n_basis_fields = 2, 60, 60
        self.field_index, self.mode, self.time = 0, "streamlines", 0.0
        self.status = ""
        self.load(mesh)

    def load(self, mesh: pv.PolyData) -> None:
        """Show a new mesh (its previous results are dropped).

        Parameters
        ----------
        mesh : pyvista.PolyData
        """
        mesh = _bridge.as_polydata(mesh)
        _bridge.bridge(mesh)  # validate now: a clear error before any computation
        self.mesh = mesh.copy(deep=True)  # the bump array below must not land on the caller's mesh
        self.result: pv.PolyData | None = None
        p = self.mesh.points
        self.mesh.point_data["fvf_bump"] = np.exp(
            -np.sum((p - p[np.argmax(p[:, 0])]) ** 2, axis=1) / (0.05 * np.ptp(p, axis=0).max() ** 2))
        self.status = f"{self.mesh.n_points} points, {self.mesh.n_cells} cells"
        self.redraw(reset_camera=True)

    def compute(self) -> None:
        """Compute the AKVFs of the current mesh with the current sizes."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", AKVFQualityWarning)
            kw: dict[str, Any] = {}
            if os.environ.get("FVFVIZ_CACHE_DIR"):  # bases across sessions, if set
                kw["cache"] = os.environ["FVFVIZ_CACHE_DIR"]
            self.result = akvf(self.mesh, self.n_fields, n_functions=self.n_functions,
                               n_basis_fields=self.n_basis_fields, **kw)
        res = self.result.field_data["akvf_residuals"]
        self.status = "residuals " + ", ".join(f"{r:.3g}" for r in res)
        if caught:
            self.status += " (no near-Killing field: see the warning)"
        self.field_index = min(self.field_index, self.n_fields - 1)
        self.redraw()

    @property
    def field(self) -> str:
        return f"akvf_{self.field_index}"

    def redraw(self, *, reset_camera: bool = False) -> None:
        """Draw the current field in the current style.

        Parameters
        ----------
        reset_camera : bool, default: False
            Also fit the camera to the mesh.
        """
        p = self.plotter
        cam = None if reset_camera else p.camera_position
        p.clear()
        if self.result is None:  # shaded, with a hint of what to do
            p.add_mesh(self.mesh, color="lightgray", smooth_shading=True, split_sharp_edges=True)
            p.add_text("Compute finds the approximately Killing fields of this mesh",
                       font_size=10, color="dimgray")
        else:
            out, name = self.result, self.field
            if self.mode == "lic":
                actor = lic_actor(out, name)
                p.add_actor(actor)
                p.add_scalar_bar(title=f"{name} norm", mapper=actor.GetMapper())  # type: ignore[call-arg]
            elif self.mode == "flow":
                shown = flow(out, "fvf_bump", self.time, field=name, n_functions=self.n_functions)
                p.add_mesh(shown, scalars="fvf_flow", cmap="viridis", clim=(0.0, 1.0))
            else:
                norm = np.linalg.norm(out[name], axis=1)
                p.add_mesh(out, scalars=norm, cmap="viridis",
                           scalar_bar_args={"title": f"{name} norm"})
                if self.mode == "streamlines":
                    p.add_mesh(render_streamlines(out, name, n_seeds=120), color="white", line_width=2)
                elif self.mode == "glyphs":
                    p.add_mesh(render_glyphs(out, name, n_glyphs=300), color="black")
        if cam is None:
            p.camera_position = "iso"
        else:
            p.camera_position = cam


def require_trame() -> None:
    """Raise :class:`fvfviz._extras.MissingExtraError` (naming ``fvfviz[explore]``) unless the
    trame stack is installed."""
    from ._extras import require

    for module in ("trame", "trame_vuetify", "trame_vtk", "trame_pyvista"):
        require(module, "explore", "the explorer")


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
    from trame.app import get_server
    from trame.ui.vuetify3 import SinglePageWithDrawerLayout
    from trame.widgets import vuetify3 as v3
    from trame_pyvista import plotter_ui

    server = server or get_server(client_type="vue3")
    state, ctrl = server.state, server.controller
    ex = Explorer(mesh)
    state.update({"n_fields": ex.n_fields, "n_functions": ex.n_functions,
                  "n_basis_fields": ex.n_basis_fields, "mode": ex.mode, "field_index": 0,
                  "time": 0.0, "mesh_path": "", "status": ex.status, "busy": False,
                  "trame__title": "fvfviz explorer"})

    def refresh() -> None:
        state.status = ex.status
        ctrl.view_update()

    def on_compute() -> None:
        state.busy = True
        try:
            ex.n_fields = int(state.n_fields)
            ex.n_functions = int(state.n_functions)
            ex.n_basis_fields = int(state.n_basis_fields)
            ex.compute()
        except (ValueError, TypeError) as exc:
            ex.status = f"error: {exc}"
        state.busy = False
        refresh()

    def on_load() -> None:
        try:
            ex.load(datasets.load(str(state.mesh_path)))
        except (ValueError, TypeError, FileNotFoundError) as exc:
            ex.status = f"error: {exc}"
        refresh()

    @state.change("mode", "field_index", "time")
    def on_view_change(mode: str, field_index: Any, time: Any, **_: Any) -> None:
        ex.mode, ex.time = mode, float(time)
        ex.field_index = min(int(field_index), ex.n_fields - 1)
        ex.redraw()
        refresh()

    ctrl.compute = on_compute
    ctrl.load = on_load
    with SinglePageWithDrawerLayout(server) as layout:
        layout.title.set_text("fvfviz explorer")
        with layout.drawer:
            v3.VTextField(v_model=("n_fields",), label="number of fields", type="number",
                          id="n_fields")
            v3.VTextField(v_model=("n_functions",), label="N_f (eigenfunctions)",
                          type="number")
            v3.VTextField(v_model=("n_basis_fields",), label="N_D (basis fields)",
                          type="number")
            v3.VBtn("compute AKVFs", click=ctrl.compute, id="compute", loading=("busy",),
                    block=True)
            v3.VSelect(v_model=("mode",), items=("modes", MODES), label="view", id="mode")
            v3.VTextField(v_model=("field_index",), label="field index", type="number",
                          id="field_index")
            v3.VSlider(v_model=("time",), min=0.0, max=10.0, step=0.1, label="flow time t",
                       id="time", thumb_label=True)
            v3.VTextField(v_model=("mesh_path",), label="mesh file (or 'default')")
            v3.VBtn("load mesh", click=ctrl.load, block=True)
            v3.VAlert(text=("status",), density="compact", id="status")
        with layout.content:
            with v3.VContainer(fluid=True, classes="pa-0 fill-height"):
                view = plotter_ui(ex.plotter, mode="server", add_menu=False)
                ctrl.view_update = view.update
    state.modes = MODES
    return server, ex


def check_port(host: str, port: int) -> None:
    """Raise ``OSError`` with the fix when ``host:port`` cannot be served on (in use, or not an
    address of this machine); port 0 (any free port) always passes."""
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
    """Start the explorer and block; prints the address it serves on."""
    check_port(host, port)  # before the URL is printed
    server, _ = build_app(mesh)
    print(f"fvfviz explorer: http://{host}:{port}/", flush=True)
    server.start(host=host, port=port, open_browser=False, show_connection_info=False)
