"""
Direction constraints and singularities (paper Fig. 7)
======================================================

With a basis of operators ``D_V = Σ a_i D_ψi`` (Section 3.2), prescribing a direction at a point
is a linear constraint on ``a``, solved with the Killing term in one least-squares problem
(bottom right: one direction on spot, the cow shipped with fvfviz, CC0; the black arrow is the
prescribed direction). Prescribed singularities are
a different kind of constraint: an index is a topological quantity, which a least-squares fit
in a truncated basis meets only approximately, with ± pairs of spurious singular points around
(the paper's Fig. 7 shows such pairs). ``fvf_design`` therefore imposes them, by default, with
the smoothest unit field of a *trivial connection* (Crane, Desbrun and Schröder 2010;
``method="connection"``): the field whose angle has the least Dirichlet energy among those with
exactly the prescribed indices, rotated so each +1 has its kind (the model's angle to the radial
direction on three rings). Top row: a source on the neck, a sink on the rump, a
vortex on the left flank and a saddle on the right one, on spot, seen from the left and from
the right, and the saddle close up (the faces within 0.28 of it, on the whole field's colour
range): two flow lines come in, two go out; the indices sum to χ = 2, so
these four are the field's only singular points. Bottom left and middle: the paper's least
squares in the field basis (``method="basis"``, 100 fields) with the same constraints has six
more (smaller markers: white +1, yellow -1), seen from below on either side; the titles count
those facing the camera (a ray cast; each of the six faces one of the two views). Markers by
kind (the key under the panels); the flow lines' arrowheads show the direction: out of the
source, into the sink, around the vortex.
The paper's teddy and kitten are not available.

Claims checked (``check_direction``, ``check_prescribed``; a random or a sign-flipped field fails
the first, a field with its singularities elsewhere or of the wrong kind the second,
``tests/test_gallery_claims.py``): the designed field points along the prescribed direction
(cosine > 0.99) and the Killing term carries it to the faces around the constrained one, which
are not constrained (mean cosine with the direction projected there > 0.9); every prescribed
vertex has its index (+1, or -1 for the saddle) and the singular vertices are exactly the
prescribed ones; each +1 has its kind: the field's mean cosine with the radial direction on the
faces around it is > 0.9 for the source, < -0.9 for the sink, and its mean sine > 0.9 for the
(counter-clockwise) vortex. A sanity check, not a claim: the indices sum to 2 (Poincaré–Hopf
holds for any field on spot).
"""

# %%
import warnings

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pyvista as pv

import fvfviz
from fvfviz import datasets
from fvfviz.filters import AKVFQualityWarning


def check_direction(got: np.ndarray, want: np.ndarray, near: np.ndarray,
                    want_near: np.ndarray) -> tuple[float, float]:
    """Claim: the field ``got`` (3,) at the constrained face has cosine > 0.99 with ``want``, and
    the field on the unconstrained faces nearby ``near`` (k, 3) has mean cosine > 0.9 with
    ``want_near``, the direction projected on their planes. Returns both cosines."""
    cos = float(np.dot(got, want) / (np.linalg.norm(got) * np.linalg.norm(want)))
    cos_near = float(np.mean(np.sum(near * want_near, 1) / (
        np.linalg.norm(near, axis=1) * np.linalg.norm(want_near, axis=1))))
    assert cos > 0.99, f"cosine with the prescribed direction {cos:.3f}"
    assert cos_near > 0.9, f"mean cosine on the faces nearby {cos_near:.3f}"
    return cos, cos_near


def check_prescribed(points: np.ndarray, normals: np.ndarray, faces: np.ndarray,
                     field: np.ndarray, index: np.ndarray, where: list, kinds: list) -> None:
    """Claim: the per-vertex ``index`` (n,) is the prescribed one at each vertex of ``where``
    (-1 for a saddle, else +1) and 0 elsewhere; around each +1 the per-face ``field`` (m, 3)
    has its kind: mean cosine with the radial direction from the vertex (faces ``faces``
    (m, 3) of the one-ring and its neighbours, ``normals`` (m, 3)) > 0.9 for a source, < -0.9
    for a sink, mean sine (counter-clockwise about the normal) > 0.9 for a vortex."""
    want = np.zeros(index.size, dtype=int)
    want[list(where)] = [-1 if k == "saddle" else 1 for k in kinds]
    wrong = np.flatnonzero(index != want)
    assert wrong.size == 0, f"index {index[wrong[:5]]} at vertices {wrong[:5]} (wanted {want[wrong[:5]]})"
    for v, kind in zip(where, kinds, strict=True):
        if kind == "saddle":
            continue
        ring = np.flatnonzero((faces == v).any(axis=1))
        around = np.flatnonzero(np.isin(faces, np.unique(faces[ring])).any(axis=1))
        r = points[faces[around]].mean(axis=1) - points[v]
        r -= np.einsum("ij,ij->i", r, normals[around])[:, None] * normals[around]
        r /= np.linalg.norm(r, axis=1)[:, None]
        t = field[around] / np.linalg.norm(field[around], axis=1)[:, None]
        cos = float(np.einsum("ij,ij->i", r, t).mean())
        sin = float(np.einsum("ij,ij->i", np.cross(r, t), normals[around]).mean())
        print(f"{kind:>7} at vertex {v}: index {index[v]:+d}, radial cosine {cos:+.2f}, "
              f"sine {sin:+.2f}")
        ok = {"source": cos > 0.9, "sink": cos < -0.9, "vortex": sin > 0.9,
              "clockwise vortex": sin < -0.9}[kind]
        assert ok, f"{kind} at vertex {v}: radial cosine {cos:.2f}, sine {sin:.2f}"


warnings.simplefilter("ignore", AKVFQualityWarning)
spot = datasets.model("spot")  # y up, facing +z, bilateral plane x = 0
c = np.asarray(spot.cell_centers().points)
# a face on the left flank (+x), mid-body
cell = int(np.argmin(np.linalg.norm(c - np.array([0.5, 0.15, 0.1]), axis=1)))
normal = spot.cell_normals[cell]
want = np.cross(normal, [0.0, 1.0, 0.0])
out1 = spot.fvf_design(directions=[(cell, want)], killing=1.0, n_functions=80, n_basis_fields=80)
got = out1["design"][cell]
# the unconstrained faces nearby: the direction projected on their tangent planes
near = np.flatnonzero(np.linalg.norm(c - c[cell], axis=1) < 0.05 * spot.length)
near = near[near != cell]
n_near = spot.cell_normals[near]
w_near = want - (n_near @ want)[:, None] * n_near
cos, cos_near = check_direction(np.asarray(got), want, np.asarray(out1["design"])[near], w_near)
print(f"cosine with the prescribed direction: {cos:.4f}")
print(f"mean cosine on the {near.size} unconstrained faces nearby: {cos_near:.3f}")

# four singularities: neck, rump, left flank, right flank (indices 1 + 1 + 1 - 1 = χ = 2)
pts = np.array([[0.0, 0.6, 0.1], [0.0, 0.25, 0.75], [0.45, 0.05, 0.1], [-0.45, 0.05, 0.1]])
P = np.asarray(spot.points)
where = [int(np.argmin(np.linalg.norm(P - p, axis=1))) for p in pts]
kinds = ["source", "sink", "vortex", "saddle"]
sings = list(zip(where, kinds, strict=True))
out2 = spot.fvf_design(singularities=sings).fvf_singularities("design")
assert out2.field_data["design_method"][0] == "connection"
index = np.asarray(out2["singularity_index"])
check_prescribed(P, np.asarray(out2.cell_normals), spot.regular_faces,
                 np.asarray(out2["design"]), index, where, kinds)
assert int(out2.field_data["singularity_index_total"][0]) == 2  # sanity check: any field
basis = spot.fvf_design(singularities=sings, method="basis").fvf_singularities("design")
n_basis = int(np.count_nonzero(basis["singularity_index"]))
print(f"singular vertices: {np.count_nonzero(index)} (connection), {n_basis} (basis, "
      "the paper's least squares)")
ids = np.flatnonzero(index)
b_index = np.asarray(basis["singularity_index"])
b_ids = np.flatnonzero(b_index)
spurious = np.setdiff1d(b_ids, where)


# %%
# The figure: singular points by kind (the key under the panels), each prescribed one large;
# singular points nobody asked for (only the basis method has them) small, by the sign of their
# index. The flow lines carry arrowheads; the prescribed direction is the thick black arrow (a
# colour no marker uses).
KIND_COLOURS = {"source": "#e41a1c", "sink": "#2b8cff", "vortex": "#ff9f00",
                "saddle": "#ff3fd2"}
EXTRA_COLOURS = {1: "white", -1: "#ffff33"}


def arrow(tail: np.ndarray, direction: np.ndarray, normal: np.ndarray, length: float,
          lift: float) -> pv.PolyData:
    """One straight arrow of ``length`` from ``tail`` (3,) along ``direction`` (3,): a shaft
    (a line) and a filled triangular head a quarter of the length long, in the plane of
    ``normal`` (3,), lifted by ``lift`` along it so the surface does not hide it."""
    d = direction / np.linalg.norm(direction)
    side = np.cross(normal, d)
    a = tail + lift * normal
    tip = a + length * d
    base = tip - 0.28 * length * d
    pts = np.array([a, base, tip, base + 0.16 * length * side, base - 0.16 * length * side])
    return pv.PolyData(pts, lines=np.array([2, 0, 1]), faces=np.array([3, 2, 3, 4]))


def singularity_markers(points: np.ndarray, index: np.ndarray, kinds: dict[int, str]) -> list:
    """Markers ``(points, colour, size)``: prescribed vertices (``kinds``: vertex -> kind) large
    in their kind's colour, every other vertex of nonzero ``index`` (n,) small, by its sign."""
    out = [(points[[v]], KIND_COLOURS[k], 26) for v, k in kinds.items()]
    for sign, colour in EXTRA_COLOURS.items():
        extra = [v for v in np.flatnonzero(index == sign) if v not in kinds]
        if extra:
            out.append((points[extra], colour, 22))
    return out


def patch(m: pv.PolyData, centre: np.ndarray, radius: float) -> pv.PolyData:
    """The faces of ``m`` whose centres lie within ``radius`` of ``centre`` (3,), with the
    per-face field ``design`` (pointwise, (k, 3)): a close-up that :func:`fvfviz.plot_panels`
    frames whole."""
    ids = np.flatnonzero(np.linalg.norm(np.asarray(m.cell_centers().points) - centre, axis=1)
                         < radius)
    faces = np.asarray(m.regular_faces)[ids]
    used, local = np.unique(faces, return_inverse=True)
    out = pv.PolyData.from_regular_faces(np.asarray(m.points)[used], local.reshape(faces.shape))
    out.cell_data["design"] = np.asarray(m["design"])[ids]
    return out


def facing(m: pv.PolyData, points: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """Whether each of ``points`` (k, 3), vertices of ``m``, is seen from ``eye`` (3,): nothing
    of ``m`` between them (a ray cast, stopped a little short of the point)."""
    seen = []
    for q in points:
        hit, _ = m.ray_trace(eye, q - 0.02 * (q - eye) / np.linalg.norm(q - eye))
        seen.append(len(hit) == 0)
    return np.array(seen, dtype=bool)


prescribed = dict(zip(where, kinds, strict=True))
markers = singularity_markers(P, index, prescribed)
h = float(fvfviz.core_mesh(spot).tri.mean_edge_length)
heading = arrow(c[cell], want, normal, 0.22 * spot.length, 0.5 * h)
saddle = P[where[kinds.index("saddle")]]
n_saddle = np.asarray(out2.point_normals)[where[kinds.index("saddle")]]
close = patch(out2, saddle, 0.28)
# the close-up on the colour range of the whole field (robust_clim, area-weighted, as the panels
# of the whole cow get it), so equal colours mean equal norms
clim2, _ = fvfviz.render.robust_clim(np.linalg.norm(np.asarray(out2["design"]), axis=1),
                                     weights=out2.compute_cell_sizes()["Area"])
# the basis fit seen from below on either side: between them every singular point faces one
eyes = {"left": np.array([2.4, -1.6, 0.9]), "right": np.array([-2.4, -1.6, -0.5])}
visible = {side: facing(spot, P[spurious], eye) for side, eye in eyes.items()}
seen = {side: int(v.sum()) for side, v in visible.items()}
both = visible["left"] | visible["right"]
print(f"spurious singular points facing the camera: {seen} of {spurious.size}, "
      f"{int(both.sum())} in either view")
assert both.all(), "a spurious singular point faces neither view of the basis fit: move them"
path = fvfviz.figure_path("fig07_design_constraints.png")
flow = {"field": "design", "arrowheads": True, "line_width": 2.5, "n_seeds": 90}
fvfviz.plot_panels([
    {"mesh": out2, **flow, "title": "trivial connection, left", "markers": markers,
     "camera_position": [(2.4, 1.5, 1.6), (0, 0.1, 0.2), (0, 1, 0)]},
    {"mesh": out2, **flow, "title": "trivial connection, right", "markers": markers,
     "camera_position": [(-2.9, 0.8, 0.65), (0, 0.05, 0.2), (0, 1, 0)]},
    {"mesh": close, **flow, "n_seeds": 70, "title": "the saddle, close up", "clim": clim2,
     "markers": [(saddle[None], KIND_COLOURS["saddle"], 26)],
     "camera_position": [tuple(saddle + 1.2 * n_saddle), tuple(saddle), (0, 1, 0)]},
    *({"mesh": basis, **flow,
       "title": f"least squares, {side}: {seen[side]} of the {spurious.size} extra",
       "markers": singularity_markers(P, b_index, prescribed),
       "camera_position": [tuple(eye), (0, 0.0, 0.2), (0, 1, 0)]} for side, eye in eyes.items()),
    {"mesh": out1, **flow, "title": "one prescribed direction (black arrow)",
     "lines": heading, "lines_color": "black", "lines_width": 8.0,
     "camera_position": [(3.2, 0.6, 0.4), (0, 0.1, 0.2), (0, 1, 0)]},
], path, link_views=False, rows=2)
key = [(k if k != "saddle" else "saddle (index \u22121)", col, 26)
       for k, col in KIND_COLOURS.items()]
key += [("index +1, not prescribed", EXTRA_COLOURS[1], 22),
        ("index \u22121, not prescribed", EXTRA_COLOURS[-1], 22)]
fvfviz.render.add_key(path, key, ncol=3)
