"""
Vector-field topology and Hodge parts (beyond the paper)
========================================================

The first questions asked of a field on a surface are its **topology**, its critical points by
kind and the separatrices that split the surface into regions of like flow, and its
**Helmholtz–Hodge parts**. ``fvf_topology`` finds the critical points of a per-cell field (its
singular vertices, placed where the field's linear model vanishes, classified by the fitted
Jacobian) and traces the four separatrices of each saddle with the exact surface tracer;
``fvf_hodge`` splits a field into ``∇u + N × ∇v + h``.

Claims checked (``check_akvf_kinds``, ``check_designed``, ``check_separatrices``,
``check_hodge``; the designed field's kinds in place of the AKVF's, a sign-flipped design, a
separatrix running into a source, or a random harmonic part fail them,
``tests/test_gallery_claims.py``): the cow's first AKVF (the least non-Killing field; the cow has
no continuous symmetry, so it is not a rotation, but it still has no source or sink) has centers,
spirals and saddles only, at least two centers; a field designed with a source at the nose, a
sink at the tail, a saddle on the back and a vortex under the belly has a source, a sink and a
saddle within 0.1 diagonals of where they were asked for; on both, no unstable separatrix ends
at a source nor a stable one at a sink; on a torus the three Hodge parts of
V = ∇(xz) + N × ∇y + 0.5 dθ♯ each carry above 5% of its energy and the harmonic part is parallel
to dθ♯ (cosine > 0.9). Sanity checks, not claims: the indices sum to χ = 2 (Poincaré–Hopf holds
for any field) and the energy shares sum to 1 (the parts are orthogonal by construction).
"""

# %%
import numpy as np
import pyvista as pv
from matplotlib.colors import ListedColormap

import fvfviz
from fvfviz import datasets
from fvfviz.core.topology import KINDS
from fvfviz.render import (
    add_arrowheads,
    add_key,
    add_title,
    drawn_flow_lines,
    enable_ssaa,
    field_plotter,
    fill_view,
    halo_for,
    mathtext_style,
    title_bottom,
)

#: Marker colour of each kind (code order of fvfviz.core.topology.KINDS): saturated or dark
#: colours, all well off the light-grey surface (the spiral sink a dark navy, the sink a mid blue).
COLOURS = ["#d62728", "#2f7fe0", "#ff8c00", "#10b010", "#d01c8b", "#0b1660"]
#: Separatrix colour by ``direction`` (+1 unstable, traced forward; -1 stable, backward), and
#: (0) where a stable and an unstable one run along the same saddle-to-saddle connection.
SEPARATRIX_COLOURS = {1: "#e8112d", -1: "#1330d6", 0: "#8e2bc9"}
#: Two separatrices closer than this (diagonals) run along one connection, drawn once in purple.
SHARED_TOL = 0.02
#: The flow lines' colour (dark, over a white halo: reads on the light map).
FLOW_COLOUR = "#1c1c1c"
LEGEND = ", ".join(f"{k} {c}" for k, c in zip(KINDS, COLOURS, strict=True))
print("markers:", LEGEND)


def kinds(top):
    """(critical points, kind codes) of a topology PolyData."""
    k = int(top.n_verts)
    return np.asarray(top.points[:k]), np.asarray(top.point_data["kind"][:k])


def check_separatrices(end: np.ndarray, direction: np.ndarray) -> None:
    """Claim: no unstable separatrix (``direction`` +1) ends at a source, no stable one (-1) at a
    sink (``end``: the kind code where each separatrix ends)."""
    assert not np.any((direction == 1) & (end == KINDS.index("source"))), "unstable -> source"
    assert not np.any((direction == -1) & (end == KINDS.index("sink"))), "stable -> sink"


def check_akvf_kinds(kind: np.ndarray) -> None:
    """Claim: an AKVF's critical points are centers, saddles and spirals only, >= 2 centers."""
    allowed = {KINDS.index(k) for k in ("center", "saddle", "spiral source", "spiral sink")}
    assert set(kind.tolist()) <= allowed, f"kinds {sorted({KINDS[k] for k in kind})}"
    assert (kind == KINDS.index("center")).sum() >= 2, "fewer than two centers"


def check_designed(pts: np.ndarray, kind: np.ndarray, asked: list, diag: float) -> None:
    """Claim: the critical point nearest to each ``(point, kind)`` asked for is of that kind and
    within 0.1 ``diag``."""
    for where, want in asked:
        near = np.linalg.norm(pts - where, axis=1)
        nearest = int(np.argmin(near))
        print(f"  nearest to the {want} asked for: a {KINDS[kind[nearest]]} at "
              f"{near[nearest] / diag:.3f} diagonals")
        assert KINDS[kind[nearest]] == want and near[nearest] < 0.1 * diag, (
            f"asked for a {want}: nearest a {KINDS[kind[nearest]]} at {near[nearest] / diag:.3f}")


def check_hodge(shares: np.ndarray, harmonic: np.ndarray, dtheta: np.ndarray) -> float:
    """Claim: each Hodge part has > 5% of the energy and the harmonic part (per face) has cosine
    > 0.9 with dθ♯. Returns that cosine."""
    assert (shares > 0.05).all(), f"energy shares {shares}"
    cos = float(np.sum(harmonic * dtheta) / (np.linalg.norm(harmonic) * np.linalg.norm(dtheta)))
    assert cos > 0.9, f"cos(harmonic part, dθ) = {cos:.3f}"
    return cos


def report(top, what):
    """Print the topology; Poincaré–Hopf (a sanity check) and :func:`check_separatrices`."""
    pts, kind = kinds(top)
    counts = dict(zip(KINDS, top.field_data["kind_counts"].tolist(), strict=True))
    print(f"{what}: {sum(counts.values())} critical points {counts}, "
          f"{int(top.field_data['n_separatrices'][0])} separatrices")
    assert int(top.field_data["index_total"][0]) == 2  # sanity check: any field
    k = int(top.n_verts)
    end, direction = top.cell_data["end_kind"][k:], top.cell_data["direction"][k:]
    ends_at = {KINDS[e] if e < len(KINDS) else "other" for e in end}
    print(f"  separatrices end at: {sorted(ends_at)}")
    check_separatrices(np.asarray(end), np.asarray(direction))
    return pts, kind


#: The surface in one light grey: the figure is about the topology (|V| is not its claim, and a
#: grey ramp of it could not be told from the shading), so the markers and lines stand out.
PLAIN = ListedColormap(["#d2d2d2"])


#: The panels' title size (points; :func:`fvfviz.render.add_title`).
TITLE_POINTS = 14




def separatrices(top: pv.PolyData, direction: int) -> pv.PolyData:
    """The separatrices of ``top`` (an ``fvf_topology`` output) with ``direction`` (+1 unstable,
    -1 stable) as a PolyData of lines; empty when there are none."""
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 (unstable) or -1 (stable), got {direction!r}.")
    k = int(top.n_verts)
    sel = k + np.flatnonzero(np.asarray(top.cell_data["direction"][k:]) == direction)
    if not sel.size:
        return pv.PolyData()
    return top.extract_cells(sel).extract_surface(algorithm="dataset_surface")


def shared(lines: pv.PolyData, other: pv.PolyData, *, tol: float) -> np.ndarray:
    """Per point of ``lines``: True where a line of ``other`` passes within ``tol`` (length), i.e.
    where a separatrix of one kind runs along one of the other kind. Shape ``(lines.n_points,)``."""
    if tol <= 0:
        raise ValueError(f"tol must be a positive length, got {tol}.")
    if not lines.n_points or not other.n_points:
        return np.zeros(lines.n_points, dtype=bool)
    pts = np.asarray(lines.points)
    _, closest = other.find_closest_cell(pts, return_closest_point=True)
    return np.asarray(np.linalg.norm(pts - np.asarray(closest).reshape(-1, 3), axis=1) < tol)


def draw(p, mesh, field, top, title, camera):
    """One topology panel into the current subplot of ``p``, seen from ``camera``: the surface in
    :data:`PLAIN` grey with dark flow lines and arrowheads (:func:`fvfviz.render.field_plotter`),
    the separatrices as tubes (red unstable, blue stable; purple where a stable and an unstable
    one run along one saddle connection), the critical points as spheres coloured by kind (the
    key is shared, :data:`KEY`)."""
    pts, kind = kinds(top)
    field_plotter(mesh, field, plotter=p, n_seeds=90, cmap=PLAIN, camera_position=camera,
                  fill=False, line_color=FLOW_COLOUR, show_bar=False)
    lines = {d: separatrices(top, d) for d in (1, -1)}
    for direction in (1, -1):
        own = lines[direction]
        if own.n_points:
            own.point_data["shared"] = shared(own, lines[-direction],
                                              tol=SHARED_TOL * diag).astype(float)
            two = ListedColormap([SEPARATRIX_COLOURS[direction], SEPARATRIX_COLOURS[0]])
            p.add_mesh(own.tube(radius=0.004 * diag), scalars="shared", cmap=two, clim=(0, 1),
                       smooth_shading=True, show_scalar_bar=False)
    ball = pv.Sphere(radius=0.016 * diag)  # small enough that neighbouring points stay apart
    for c, colour in enumerate(COLOURS):
        if (kind == c).any():
            p.add_mesh(pv.PolyData(pts[kind == c]).glyph(geom=ball, scale=False, orient=False),
                       color=colour, smooth_shading=True)
    add_title(p, title, font_size=TITLE_POINTS)
    # the object under the title's bottom (the one key is under the whole figure)
    fill_view(p, np.asarray(mesh.points), fill=0.9, top=title_bottom(p, font_size=TITLE_POINTS),
              right=0.98)
    # arrowheads sized for the final camera (a source is told from a sink by the flow)
    surface, flow = drawn_flow_lines(p)
    if flow is not None and flow.n_points:
        add_arrowheads(p, surface, flow, color=FLOW_COLOUR, width=2.0,
                       halo=halo_for(FLOW_COLOUR))


# the cow's left side, and its right side seen from 40° below the horizon (the belly with the
# designed vortex, the far legs and horn): every critical point is in one of the two views
cameras = {"left": [(3.9, 1.7, -0.7), (0.0, 0.05, 0.15), (0.0, 1.0, 0.0)],
           "right, 40° below": [(-3.55, -3.15, 1.2), (0.0, 0.05, 0.15), (0.0, 1.0, 0.0)]}
spot = datasets.model("spot")
diag = float(np.linalg.norm(np.ptp(spot.points, axis=0)))
akvf = spot.fvf_akvf(1, n_functions=60, n_basis_fields=60)
top_akvf = akvf.fvf_topology("akvf_0")
_, kind = report(top_akvf, "AKVF of the cow")
check_akvf_kinds(kind)

# a source at the nose (the lowest z: spot is y-up, head towards -z), a sink at the tail's end
nose = np.asarray(spot.points[np.argmin(spot.points[:, 2])])
tail = np.asarray(spot.points[np.argmax(spot.points[:, 2])])
# and a saddle on the back with a vortex under the belly (indices 1 + 1 - 1 + 1 = χ)
mid = np.flatnonzero((np.abs(spot.points[:, 2] - 0.3) < 0.08) & (np.abs(spot.points[:, 0]) < 0.05))
back = np.asarray(spot.points[mid[np.argmax(spot.points[mid, 1])]])
belly = np.asarray(spot.points[mid[np.argmin(spot.points[mid, 1])]])
asked = [(nose, "source"), (tail, "sink"), (back, "saddle"), (belly, "vortex")]
designed = spot.fvf_design(singularities=asked, n_functions=60, n_basis_fields=60)
top_design = designed.fvf_topology("design")
pts, kind = report(top_design, "designed source, sink, saddle and vortex")
check_designed(pts, kind, asked[:3], diag)

# %%
# The two topologies (columns), seen from the cow's left side (top) and from its right side 40°
# below the horizon (bottom), with one key under the figure.
p = pv.Plotter(off_screen=True, shape=(2, 2), window_size=(1600, 1640), border=False,
               theme=pv.themes.DocumentTheme())
enable_ssaa(p)
for row, (where, camera) in enumerate(cameras.items()):
    p.subplot(row, 0)
    draw(p, akvf, "akvf_0", top_akvf, f"the AKVF: {where}", camera)
    p.subplot(row, 1)
    draw(p, designed, "design", top_design, f"designed: {where}", camera)
with mathtext_style():
    p.screenshot(str(fvfviz.figure_path("topology_cow.png")))
p.close()
#: The one key under the figure: the separatrices (lines) and the critical points' kinds.
KEY = [("unstable separatrix", SEPARATRIX_COLOURS[1], 8, "line"),
       ("stable separatrix", SEPARATRIX_COLOURS[-1], 8, "line"),
       ("saddle connection (stable = unstable)", SEPARATRIX_COLOURS[0], 8, "line"),
       *[(name, colour, 24) for name, colour in zip(KINDS, COLOURS, strict=True)]]
add_key(fvfviz.figure_path("topology_cow.png"), KEY, ncol=3)

# %%
# The Hodge parts of a field on a torus: a gradient, a rotated gradient and a dθ part, on one
# colour range of ``|V|`` (the parts' shares of the energy are compared).
torus = datasets.torus(72, 36)
p = np.asarray(torus.points)
grad = torus.fvf_gradient(p[:, 0] * p[:, 2])["gradient"]
cograd = torus.fvf_gradient(p[:, 1], rotated=True)["rotated_gradient"]
c = np.asarray(torus.cell_centers().points)
theta = np.column_stack([-c[:, 1], c[:, 0], np.zeros(len(c))]) / (c[:, :1] ** 2 + c[:, 1:2] ** 2)
torus.cell_data["V"] = grad + cograd + 0.5 * theta
parts = torus.fvf_hodge("V")
shares = parts.field_data["hodge_energy"]
print("energy shares (gradient, co-gradient, harmonic):", np.round(shares, 3))
assert abs(float(np.sum(shares)) - 1.0) < 1e-8  # sanity check: orthogonal parts
print(f"cos(harmonic part, dθ) = {check_hodge(shares, np.asarray(parts['hodge_harmonic']), theta):.3f}")

top_cam = [(0.0, -2.6, 2.6), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
fvfviz.plot_panels([
    {"mesh": parts, "field": "V", "title": r"$V = \nabla u + N \times \nabla v + h$",
     "arrowheads": True},
    {"mesh": parts, "field": "hodge_gradient", "arrowheads": True,
     "title": rf"gradient $\nabla u$: {shares[0]:.0%} of the energy"},
    {"mesh": parts, "field": "hodge_cogradient", "arrowheads": True,
     "title": rf"co-gradient $N \times \nabla v$: {shares[1]:.0%}"},
    {"mesh": parts, "field": "hodge_harmonic", "arrowheads": True,
     "title": f"harmonic $h$: {shares[2]:.0%}"},
], fvfviz.figure_path("topology_hodge.png"), camera_position=top_cam, rows=2, share_clim=True)
