"""
Symmetric design with one, two and three symmetry maps (paper Fig. 1)
=====================================================================

Design goals are linear constraints on the operator ``D_V``. Here a shape with three
independent symmetries — a rotation by 120° about z (S1), a reflection through a plane holding
the axis (S2, "bilateral") and the top/bottom reflection (S3, "front/back") — gets a field
designed from one direction constraint plus ``‖D_V S - S D_V‖`` terms for S1, then S1 + S2,
then S1 + S2 + S3. The paper's model is not available; a three-lobed surface of revolution,
meshed so that its vertex set is exactly invariant under the three maps, stands in for it.

Claims checked (``check`` on the tables of ``commutator`` and ``pointwise``; a random tangent
field, or a design that ignores a map, fails it, ``tests/test_gallery_claims.py``): each map
added makes the field commute with it (relative commutator < 0.05, from above 0.2 without it),
while the maps already present stay satisfied; and, independently of the operators, pointwise:
``V(S p) = dS V(p)`` to within 20% (RMS over faces, relative to the field's RMS norm; about 1%
for the rotation, 10–12% for the reflections, which flip the triangulation's quad diagonals so a
face's image is only the nearest face) for the imposed maps, while a map not imposed is broken
by more than 50% (measured: 110–150%).
"""

# %%
import numpy as np
import pyvista as pv
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import fvfviz
from fvfviz import core as fc
from fvfviz.core import shapes
from fvfviz.filters import default_cache

t = np.linspace(0, np.pi, 41)  # symmetric profile: z -> -z maps vertices to vertices
v, f = shapes.revolution(np.sin(t), -0.7 * np.cos(t), nu=60)
theta = np.arctan2(v[:, 1], v[:, 0])
v[:, :2] *= (1 + 0.25 * np.cos(3 * theta))[:, None]  # three lobes
mesh = pv.PolyData.from_regular_faces(v, f)

S1 = {"rotation": [0, 0, 1], "angle": 2 * np.pi / 3, "center": [0, 0, 0]}
S2 = {"reflection": [0, 1, 0], "center": [0, 0, 0]}
S3 = {"reflection": [0, 0, 1], "center": [0, 0, 0]}
p0 = np.array([0.5, 0.45, 0.35])  # a generic point: no symmetry fixes it
direction = [(p0, [-0.3, 0.4, 1.0])]
designs = {"S1": [S1], "S1+S2": [S1, S2], "S1+S2+S3": [S1, S2, S3]}
outs = {k: mesh.fvf_design(directions=direction, killing=0.05, symmetries=sym)
        for k, sym in designs.items()}

# %%
# Measure how well each designed field commutes with each map.
br = fvfviz.core_mesh(mesh)
space = default_cache.get(br.tri, n_functions=int(outs["S1"].field_data["fvf_n_functions"][0]),
                          n_basis_fields=int(outs["S1"].field_data["fvf_n_basis_fields"][0]),
                          basis="gradient")
maps = {name: fc.self_map(br.tri, space.lb, reflection_normal=s.get("reflection"),
                          rotation_axis=s.get("rotation"), angle=s.get("angle", np.pi),
                          center=s["center"]).fmap for name, s in (("S1", S1), ("S2", S2),
                                                                  ("S3", S3))}


k = space.product_block()  # products of truncated operators: compare the leading block


def commutator(design: str, name: str) -> float:
    a = space.coefficients(br.face_vectors(np.asarray(outs[design]["design"])))
    D, S = space.operator(a), maps[name]
    return float(np.linalg.norm((D @ S - S @ D)[:k, :k]) / np.linalg.norm((D @ S)[:k, :k]))


def check(table: dict, title: str, imposed_below: float, free_above: float) -> None:
    """Print a design x map table; the maps imposed on a design (the first k + 1) must be below
    ``imposed_below``, the others above ``free_above``."""
    print(f"{title} (rows: design, columns: map)")
    for d, row in table.items():
        print(f"{d:>10}: " + "  ".join(f"{m}={v:.3f}" for m, v in row.items()))
    for k, (d, row) in enumerate(table.items()):
        for j, (m, v) in enumerate(row.items()):
            assert v < imposed_below if j <= k else v > free_above, (d, m, v)


# imposed: satisfied; not imposed: broken by the generic direction constraint
check({d: {m: commutator(d, m) for m in maps} for d in designs}, "relative commutators",
      0.05, 0.2)


# %%
# The pointwise check, independent of the operators: a field commutes with an isometry S when
# V(S p) = dS V(p) at every point. S maps the vertex set onto itself here; a face goes to the face
# nearest to its image (exactly its image for the rotation, the other half of the same quad for
# the reflections, which flip the quads' diagonals), and dS is the 3x3 matrix of S itself.
def matrix(spec: dict) -> np.ndarray:
    if "reflection" in spec:
        n = np.asarray(spec["reflection"], float) / np.linalg.norm(spec["reflection"])
        return np.eye(3) - 2 * np.outer(n, n)
    return Rotation.from_rotvec(np.asarray(spec["rotation"], float) * spec["angle"]).as_matrix()


centers = np.asarray(mesh.cell_centers().points)
tree = cKDTree(centers)
dS = {name: matrix(s) for name, s in (("S1", S1), ("S2", S2), ("S3", S3))}
image = {name: tree.query(centers @ A.T)[1] for name, A in dS.items()}
h = float(np.sqrt(mesh.area / mesh.n_cells))
# sanity check of the construction: each face's image is within a face size of S(face)
assert all(np.linalg.norm(centers[image[m]] - centers @ dS[m].T, axis=1).max() < h for m in dS)


def pointwise(V: np.ndarray, image: np.ndarray, A: np.ndarray) -> np.ndarray:
    """|V(S p) - dS V(p)| per face (``image``: the face of S p; ``A``: the 3x3 matrix dS),
    relative to the field's RMS norm."""
    return np.linalg.norm(V[image] - V @ A.T, axis=1) / np.sqrt((V ** 2).sum(1).mean())


err = {d: {m: pointwise(np.asarray(outs[d]["design"]), image[m], dS[m]) for m in dS}
       for d in designs}
check({d: {m: float(np.sqrt((v ** 2).mean())) for m, v in row.items()} for d, row in err.items()},
      "pointwise symmetry error, RMS over faces", 0.2, 0.5)

# %%
# Top row: the view down the rotation axis (S1 turns it by 120°, S2 mirrors it left to right);
# middle row: the side view, the axis vertical (S2 mirrors it left to right, S3 top to bottom);
# all six on one ``|V|`` range (each design has unit L2 norm) and, like the bottom row, at one
# camera and scale: the side-view panels show a rigidly turned copy (field included) seen by the
# top-view camera, so ``plot_panels`` links all nine views. The red dot is the constrained
# point, the white dots its images under the maps imposed (the key): the field repeats around
# each. Bottom row (top view): per face, the pointwise error of the worst of the three maps,
# relative to the field's RMS norm, on one colour range.
def orbit(point: np.ndarray, generators: list[np.ndarray]) -> np.ndarray:
    """The images of ``point`` (3,) under the group generated by the 3x3 ``generators``,
    ``point`` itself first; shape (k, 3)."""
    found = [np.asarray(point, float)]
    for q in found:  # grows while new images appear (a finite group: it stops)
        for A in generators:
            image_q = A @ q
            if min(np.linalg.norm(image_q - x) for x in found) > 1e-9:
                found.append(image_q)
    return np.array(found)


def turned(m: pv.PolyData, R: np.ndarray) -> pv.PolyData:
    """A copy of ``m`` turned by the rotation ``R`` (3x3), its cell vectors (``design``, (m, 3),
    pointwise) turned with it."""
    out = m.copy()
    out.points = np.asarray(m.points) @ R.T
    out.cell_data["design"] = np.asarray(m["design"]) @ R.T
    return out


# the side view (from +x, z up) as the top view (from +z, x up) of the turned copy: x -> z,
# z -> x, y -> -y (a rotation, det +1); the picture is the same, not its mirror image
R_side = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
assert np.isclose(np.linalg.det(R_side), 1.0)
worst = {d: np.max([err[d][m] for m in dS], axis=0) for d in designs}
p_mark = np.asarray(mesh.points[np.argmin(np.linalg.norm(mesh.points - p0, axis=1))])
images = {d: orbit(p_mark, [dS[m] for m in ("S1", "S2", "S3")[:k + 1]])[1:]
          for k, d in enumerate(designs)}
label = {"S1": "$S_1$", "S1+S2": "$S_1 + S_2$", "S1+S2+S3": "$S_1 + S_2 + S_3$"}
views = {"top view": np.eye(3), "side view": R_side}
top_view = [(0, 0, 4.2), (0, 0, 0), (1, 0, 0)]
top = float(max(np.percentile(w, 99) for w in worst.values()))
for k in designs:
    outs[k].cell_data["symmetry error"] = worst[k]  # relative to the RMS norm, per face
path = fvfviz.figure_path("fig01_symmetries.png")
fvfviz.plot_panels(
    [{"mesh": turned(outs[k], R), "field": "design", "title": f"{label[k]}: {view}",
      "arrowheads": True,
      "markers": [([p_mark @ R.T], "red", 20), (images[k] @ R.T, "white", 16)]}
     for view, R in views.items() for k in designs]
    + [{"mesh": outs[k], "scalars": "symmetry error", "clim": (0.0, top),
        "title": label[k] + r": $\max_S\,|V(Sp) - dS\,V(p)|\,/\,$rms$\,|V|$",
        "cmap": "magma",
        "show_bar": j == len(designs) - 1,
        "bar_title": "rel. error"}
       for j, k in enumerate(designs)],
    path, rows=3, share_clim=True, camera_position=top_view, panel_size=(640, 720))
fvfviz.render.add_key(path, [("constrained point", "red", 20),
                             ("its images under the imposed maps", "white", 16)], ncol=2)
