"""
Joint design on two shapes coupled by a noisy functional map (paper Fig. 12)
============================================================================

M1 is spot (shipped, CC0) and M2 a posed copy: spot lowers its head by 20°, rotated about a
hinge in the neck by an angle that blends smoothly from 0 on the body to 20° on the head (a
near-isometric pose change confined to the neck, dT's singular values 0.85–1.32 on 98% of it, with
an analytic Jacobian ``J``; same vertex list). The exact correspondence is the deformation
itself, but the designs only get a **noisy** one: each vertex is mapped to a random vertex
within 3 mean edge lengths of its true image (mean displacement 2 edge lengths), independently
in each direction, as a real matcher would return. Each shape carries its own 6 direction
constraints, and the two sets are compatible: samples of one underlying field, the rotated
gradient ``G1 = N × ∇g`` on M1 (``g = z + y/2``) and its exact push-forward ``G2 = dT(G1)``
on M2. As in the paper:

* **separate** (the baseline): each shape also carries the other's constraints, transferred
  through the noisy map (the face nearest the image of the constraint's centroid; the direction
  pushed by the noisy map's differential, least-squares fitted over the vertices within 4 edge
  lengths, a careful user's smoothing), and each shape is solved on its own;
* **joint**: each shape keeps only its own set, and the coupling ``‖D_2 C - C D_1‖`` (C the
  functional map of the noisy correspondence, Section 5.3) ties the two solves together.

Two references: each shape with its own set only and no coupling (**uncoupled**: what the
coupling adds), and the separate design with **exactly** transferred constraints (what the
baseline does with a perfect map; histogram only). Evaluation uses the exact correspondence,
not the functional map the joint solve was coupled through: V1 is pushed forward by the
analytic Jacobian (``J V1`` at each face's centroid, projected on M2's face) and the angle to
V2 is measured on every face (histogram, log counts). Singular points are located by their
discrete index (dots: red +1, cyan -1; none is prescribed here, all are forced by the
constraints and the smoothness); white dots are the shape's own constraints, each with a black
curve on the surface along its direction (starting at the dot). Rows: M1 from its
left side; M2 from its left side; M2's head from the front (most singular points are on the
ears and horns). On M2, rings mark M1's singular points carried over by the exact
deformation, coloured by their index like the dots (red +1, cyan -1): where the designs agree,
each ring holds a dot of its colour. Arrowheads give the flow lines' direction (the angles in
the titles are between directed fields). The nine panels share one colour range of ``|V|``.

Result: the paper's claim is **reproduced** when the transferred constraints are noisy. Mean
(median) angle between dT(V1) and V2: uncoupled 70° (58°), separate with the noisily
transferred constraints 33° (15°; the transfer errs by 0.5–24° per constraint), joint 9.1°
(5.0°). The joint design's singular points lie 0.9 edge lengths from the other shape's
(mean nearest distance on M2), the noisy separate design's 2.9. The joint design does about
as well as a perfect transfer (separate with exact constraints: 9.8°, 6.2°), not better. The
gain depends on how badly the transfer errs: with other random draws (seeds 2, 3, 4 of the
map noise and the constraints) joint vs noisy separate is 11.5° vs 14.6°, 9.4° vs 15.8°,
18.0° vs 51.0°, and the exact transfer 7.3°, 8.1°, 15.2°. It also depends on the coupling's
weight against the Killing term's (0.1 against 0.05 here): at 0.02 the joint design's mean is
24° (still below the separate 33°), at 0.5 it is 7.8° (printed by the script); with Killing
weights 0.2 and 0.5 and the coupling at twice them, 8.2° and 9.6°, but at 0.2 against a
coupling of 0.1 only 19.5° vs 23.5°. 14–28 singular points per design, most on the ears and
horns; the paper's designs have a handful.

Claims checked (``check_follows``, ``check_coupling``, ``check_singular_points``; a
sign-flipped or random design, a coupling that changes nothing, a joint design no better than
the separate one fails them, ``tests/test_gallery_claims.py``): each design follows its own
constraints (median angle < 15°); the joint designs' mean disagreement is below 0.6× the
separate designs' (noisy transfer) and below 0.6× the uncoupled designs'; their singular points
are closer to each other than the noisy separate designs'. Sanity checks, not claims: the
analytic Jacobian matches a finite difference of the deformation; on every design the indices
sum to the Euler characteristic, 2 (Poincaré–Hopf holds for any field).
"""

# %%
import warnings

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pyvista as pv
from scipy.spatial import cKDTree

import fvfviz
from fvfviz import datasets
from fvfviz.core import metrics
from fvfviz.render import add_key

JITTER, FIT, N_OWN = 3.0, 4.0, 6  # map noise and fit radius (mean edge lengths), constraints


def smoothstep(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``3t² - 2t³`` on [0, 1] (0 below, 1 above) and its derivative."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t), 6.0 * t * (1.0 - t)


def nod_angle(p: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
    """The rotation angle at points (n, 3), ``angle`` on the head (z < -0.35, y > 0.3), 0 on
    the body and the legs, smooth in between; and its gradient (n, 3)."""
    a, da = smoothstep((0.15 - p[:, 2]) / 0.5)
    b, db = smoothstep((p[:, 1] + 0.2) / 0.5)
    grad = np.zeros_like(p)
    grad[:, 1], grad[:, 2] = angle * a * db / 0.5, -angle * da * b / 0.5
    return angle * a * b, grad


def rotation_x(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations about x by angles (n,) and their derivatives by the angle: (n, 3, 3) each."""
    c, s = np.cos(phi), np.sin(phi)
    R, dR = np.zeros((len(phi), 3, 3)), np.zeros((len(phi), 3, 3))
    R[:, 0, 0] = 1.0
    R[:, 1, 1], R[:, 1, 2], R[:, 2, 1], R[:, 2, 2] = c, -s, s, c
    dR[:, 1, 1], dR[:, 1, 2], dR[:, 2, 1], dR[:, 2, 2] = -s, -c, c, -s
    return R, dR


def nod(p: np.ndarray, *, hinge: tuple = (0.0, 0.35, -0.15),
             angle: float = -0.35) -> np.ndarray:
    """The deformation T, points (n, 3) -> (n, 3): spot lowers its head, rotated about the
    neck's hinge (the x-parallel line through ``hinge``) by an angle that blends smoothly from
    0 on the body to ``angle`` on the head."""
    c = np.asarray(hinge, float)
    R, _ = rotation_x(nod_angle(p, angle)[0])
    return c + np.einsum("nij,nj->ni", R, p - c)


def jacobian(p: np.ndarray, *, hinge: tuple = (0.0, 0.35, -0.15),
             angle: float = -0.35) -> np.ndarray:
    """The analytic differential dT of :func:`nod` at points (n, 3):
    ``R(φ) + (R'(φ) (p - c)) ∇φᵀ``, (n, 3, 3)."""
    c = np.asarray(hinge, float)
    phi, grad = nod_angle(p, angle)
    R, dR = rotation_x(phi)
    return R + np.einsum("ni,nj->nij", np.einsum("nij,nj->ni", dR, p - c), grad)


def push(J: np.ndarray, normals: np.ndarray, V: np.ndarray) -> np.ndarray:
    """The exact push-forward of per-face vectors ``V`` (m, 3) by ``J`` (m, 3, 3) at the faces'
    centroids, projected on the target faces (unit ``normals``, (m, 3))."""
    W = np.einsum("fij,fj->fi", J, V)
    return W - np.einsum("ij,ij->i", W, normals)[:, None] * normals


def jittered(images: np.ndarray, targets: np.ndarray, radius: float,
             rng: np.random.Generator) -> np.ndarray:
    """A noisy vertex map: for each exact image point (n, 3), a random target vertex within
    ``radius`` of it (the nearest one always qualifies). Returns indices (n,)."""
    near = cKDTree(targets).query_ball_point(images, radius)
    return np.array([rng.choice(b) if b else -1 for b in near], dtype=np.int64)


def transfer(src: pv.PolyData, dst: pv.PolyData, corr: np.ndarray, cell: int,
             d: np.ndarray, radius: float) -> tuple[int, np.ndarray]:
    """Transfer the constraint ``d`` at face ``cell`` of ``src`` through the vertex map ``corr``:
    the affine map that fits ``corr`` best (least squares) on the vertices within ``radius`` of
    the face's centroid gives the target face (nearest the centroid's image) and the pushed
    direction (projected on that face)."""
    sp, dp = np.asarray(src.points), np.asarray(dst.points)
    at = sp[np.asarray(src.regular_faces)[cell]].mean(axis=0)
    idx = cKDTree(sp).query_ball_point(at, radius)
    P0, Q0 = sp[idx].mean(axis=0), dp[corr[idx]].mean(axis=0)
    A = np.linalg.lstsq(sp[idx] - P0, dp[corr[idx]] - Q0, rcond=None)[0].T
    k = int(cKDTree(np.asarray(dst.cell_centers().points)).query(Q0 + A @ (at - P0))[1])
    n = np.asarray(dst.cell_normals)[k]
    w = A @ d
    return k, w - (w @ n) * n


def check_follows(V: np.ndarray, G: np.ndarray, cells: np.ndarray) -> float:
    """Claim: the design ``V`` follows its constraints, the underlying field ``G`` at ``cells``
    (per-face; median angle < 15°). Returns that median angle (degrees)."""
    follow = float(np.median(metrics.angles_deg(V[cells], G[cells])))
    assert follow < 15.0, f"median angle {follow:.1f}° to its own constraints"
    return follow


def check_singular_points(gap: dict) -> None:
    """Claim: the joint designs' singular points on M1 and M2 correspond better than the noisy
    separate designs' (``gap``: mean nearest distance between the two sets, by design)."""
    assert gap["joint (coupled)"] < gap["separate, noisy transfer"], f"singular points: {gap}"


def check_coupling(mean: dict) -> None:
    """Claims on the mean angles (degrees) between dT(V1) (the exact correspondence) and V2: the
    joint design's is below 0.6× the separate designs' (noisily transferred constraints) and
    below 0.6× the uncoupled designs'."""
    joint = mean["joint (coupled)"]
    assert joint < 0.6 * mean["separate, noisy transfer"], f"joint no better than separate: {mean}"
    assert joint < 0.6 * mean["own constraints, uncoupled"], f"the coupling changes little: {mean}"


M1 = datasets.model("spot")
v, faces = np.asarray(M1.points, float), np.asarray(M1.regular_faces)
M2 = pv.PolyData.from_regular_faces(nod(v), faces)
h = fvfviz.core_mesh(M1).tri.mean_edge_length
x1 = v[faces].mean(axis=1)
J, n2 = jacobian(x1), np.asarray(M2.cell_normals)
step = 1e-6 * np.eye(3)
fd = np.stack([(nod(x1 + e) - nod(x1 - e)) / 2e-6 for e in step], axis=2)
assert np.abs(fd - J).max() < 1e-6  # sanity check: the analytic Jacobian is T's differential

rng = np.random.default_rng(1)
c12 = jittered(nod(v), np.asarray(M2.points), JITTER * h, rng)  # noisy M1 -> M2
c21 = jittered(v, v, JITTER * h, rng)  # noisy M2 -> M1 (the exact inverse is the identity)
print(f"noisy map: mean displacement {np.linalg.norm(nod(v) - nod(v)[c12], axis=1).mean() / h:.2f} "
      f"edge lengths")

G1 = np.asarray(M1.fvf_gradient(v[:, 2] + 0.5 * v[:, 1], rotated=True, name="G")["G"])
G2 = push(J, n2, G1)  # compatible by construction: the exact push-forward
own1 = rng.choice(M1.n_cells, N_OWN, replace=False)
own2 = rng.choice(M2.n_cells, N_OWN, replace=False)
to2 = [transfer(M1, M2, c12, int(c), G1[c], FIT * h) for c in own1]
to1 = [transfer(M2, M1, c21, int(c), G2[c], FIT * h) for c in own2]
errs = [float(metrics.angles_deg(w[None], G[k][None])[0])
        for pairs, G in ((to2, G2), (to1, G1)) for k, w in pairs]
print(f"noisy transfer: direction errors {min(errs):.1f}-{max(errs):.1f}° "
      f"(mean {np.mean(errs):.1f}°)")


def directions(G: np.ndarray, cells) -> list:
    return [(int(c), G[c]) for c in cells]


kw = {"n_functions": 80, "n_basis_fields": 80}
KILL, COUPLING = 0.05, 0.1
own = [{"directions": directions(G1, own1), "killing": KILL},
       {"directions": directions(G2, own2), "killing": KILL}]
designs = {
    "own constraints, uncoupled": [m.fvf_design(**c, **kw) for m, c in zip((M1, M2), own,
                                                                        strict=True)],
    "separate, noisy transfer": [
        M1.fvf_design(directions=directions(G1, own1) + to1, killing=KILL, **kw),
        M2.fvf_design(directions=directions(G2, own2) + to2, killing=KILL, **kw)],
    "joint (coupled)": fvfviz.joint_design([M1, M2], own, [(0, 1, c12, COUPLING)], **kw),
    "separate, exact transfer": [
        M1.fvf_design(directions=directions(G1, np.r_[own1, own2]), killing=KILL, **kw),
        M2.fvf_design(directions=directions(G2, np.r_[own2, own1]), killing=KILL, **kw)],
}
ang = {label: metrics.angles_deg(push(J, n2, np.asarray(a["design"])), np.asarray(b["design"]))
       for label, (a, b) in designs.items()}
mean = {label: float(np.nanmean(a)) for label, a in ang.items()}
for label, m in mean.items():
    print(f"{label:>27}: mean angle {m:5.1f}°, median {np.nanmedian(ang[label]):5.1f}°")

sings, gap = {}, {}
for label, outs in designs.items():
    for k, (out, G, mine) in enumerate(zip(outs, (G1, G2), (own1, own2), strict=True)):
        s = out.fvf_singularities("design")
        total = int(s.field_data["singularity_index_total"][0])
        ids = s.field_data["singularity_index_points"]
        sings[label, k] = (ids, np.asarray(s["singularity_index"])[ids])
        follow = check_follows(np.asarray(out["design"]), G, mine)
        print(f"{label} M{k + 1}: {ids.size} singular vertices, indices sum to {total}; "
              f"median angle to its own constraints {follow:.1f}°")
        assert total == 2, (label, k, total)  # sanity check: Poincaré–Hopf (χ = 2), any field
    # singular points in correspondence: the same vertex ids (the exact map), distances on M2
    p1, p2 = (np.asarray(M2.points)[sings[label, k][0]] for k in (0, 1))
    if len(p1) and len(p2):
        gap[label] = 0.5 * (cKDTree(p2).query(p1)[0].mean() + cKDTree(p1).query(p2)[0].mean()) / h
        print(f"{label}: singular points of M1 and M2 {gap[label]:.1f} edge lengths apart "
              "(mean nearest)")
check_coupling(mean)
check_singular_points(gap)
# the coupling's weight against the Killing term's decides how much of the other shape's
# constraints it carries: a weaker and a stronger coupling (measured, not checked)
for weight in (0.02, 0.5):
    outs = fvfviz.joint_design([M1, M2], own, [(0, 1, c12, weight)], **kw)
    a = metrics.angles_deg(push(J, n2, np.asarray(outs[0]["design"])), np.asarray(outs[1]["design"]))
    print(f"joint, coupling weight {weight} (Killing {KILL}): mean angle {np.nanmean(a):5.1f}°, "
          f"median {np.nanmedian(a):5.1f}°")

# %%
SHORT = {"own constraints, uncoupled": "uncoupled", "separate, noisy transfer":
         "separate, noisy transfer", "joint (coupled)": "joint (coupled)",
         "separate, exact transfer": "separate, exact transfer"}
# serif like the rendered panels' text (DejaVu Serif, mathtext to match)
plt.rcParams.update({"font.size": 9, "font.family": "serif", "font.serif": ["DejaVu Serif"],
                     "mathtext.fontset": "dejavuserif"})
fig, ax = plt.subplots(figsize=(3.6, 2.7))
bins = np.linspace(0, 180, 37)
# the two separate designs: one hue, solid (noisy transfer) vs a dark, sparse dotted line (exact)
styles = {"own constraints, uncoupled": ("0.55", "-", 1.6),
          "separate, noisy transfer": ("#e8392b", "-", 1.6),
          "joint (coupled)": ("C0", "-", 1.6),
          "separate, exact transfer": ("#7a0d05", (0, (1.0, 1.6)), 2.2)}
for label, a in ang.items():
    colour, ls, lw = styles[label]
    ax.hist(a[~np.isnan(a)], bins=bins.tolist(), histtype="step", lw=lw, color=colour, ls=ls,
            label=f"{SHORT[label]} ({mean[label]:.0f}°)")
ax.set_yscale("log")
ax.set_xlim(0, 180)
ax.set_ylim(0.7, 1e5)  # room for the legend above the curves
ax.set_xticks(range(0, 181, 30))
ax.set_xlabel(r"angle between $dT(V_1)$ and $V_2$ per face (°)")
ax.set_ylabel(r"faces of $M_2$")
ax.legend(fontsize=9, frameon=False, loc="upper right", title="design (mean angle)",
          title_fontsize=9, handlelength=2.4, borderaxespad=0.2, labelspacing=0.25)
fig.tight_layout(pad=0.3)
fig.savefig(fvfviz.figure_path("fig12_angle_histogram.png"), dpi=200)


def side(mesh) -> list:
    """Spot stands y-up, facing -z: seen from its left side (+x), a little from above."""
    c = np.asarray(mesh.center)
    return [tuple(c + 1.8 * mesh.length * np.array([0.9, 0.35, 0.1])), tuple(c), (0, 1, 0)]


def head_view(mesh) -> list:
    """The lowered head (ears, horns, face) from the front, left and above."""
    c = np.asarray(mesh.center)
    return [tuple(c + 1.8 * mesh.length * np.array([0.55, 0.45, -1.0])), tuple(c), (0, 1, 0)]


def rings(mesh: pv.PolyData, ids: np.ndarray, radius: float) -> pv.PolyData:
    """Circles of ``radius`` around the vertices ``ids`` of ``mesh``: drawn in the tangent plane,
    each point moved to the nearest point of the surface and lifted by a tenth of the radius
    along that face's normal, so a ring hugs ears and horns. Polylines of 32 points each."""
    pts = np.asarray(mesh.points)[ids]
    nrm = np.asarray(mesh.point_normals)[ids]
    a = np.cross(nrm, np.where(np.abs(nrm[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
    a /= np.linalg.norm(a, axis=1)[:, None]
    b = np.cross(nrm, a)
    phi = np.linspace(0, 2 * np.pi, 33)[:-1, None, None]
    circ = (pts + radius * (np.cos(phi) * a + np.sin(phi) * b)).transpose(1, 0, 2).reshape(-1, 3)
    cell, near = mesh.find_closest_cell(circ, return_closest_point=True)
    circ = near + 0.1 * radius * np.asarray(mesh.cell_normals)[cell]
    n = len(pts)
    cells = np.hstack([np.full((n, 1), 33), np.arange(32 * n).reshape(n, 32),
                       np.arange(0, 32 * n, 32)[:, None]])
    return pv.PolyData(circ, lines=cells.ravel())


def ring_layers(mesh: pv.PolyData, ids: np.ndarray, idx: np.ndarray, radius: float,
                *, width: float = 6.0) -> list:
    """The ``lines`` layers of :func:`rings` around the vertices ``ids`` of ``mesh`` (k,) by the
    sign of their indices ``idx`` (k,): a red layer for + (``"#ff2a00"``), a cyan one for -
    (``"#00e5ff"``; the colours of :func:`dots`, both light and saturated so they read on the
    dark end of viridis too), each ``width`` pixels; a sign without vertices gets no layer."""
    ids, idx = np.asarray(ids, dtype=int), np.asarray(idx)
    if ids.shape != idx.shape:
        raise ValueError(f"ids {ids.shape} and idx {idx.shape} must have one index per vertex.")
    return [(rings(mesh, ids[sel], radius), colour, width)
            for sel, colour in ((idx > 0, "#ff2a00"), (idx < 0, "#00e5ff")) if sel.any()]


def head_part(out: pv.PolyData, on_head: np.ndarray) -> tuple[pv.PolyData, np.ndarray]:
    """The faces of ``out`` whose three vertices are on the head (``on_head``, per vertex), with
    the design field, and the index in ``out`` of each of its vertices."""
    f = np.asarray(out.regular_faces)
    keep = np.flatnonzero(on_head[f].all(axis=1))
    verts = np.unique(f[keep])
    part = pv.PolyData.from_regular_faces(np.asarray(out.points)[verts],
                                          np.searchsorted(verts, f[keep]))
    part.cell_data["design"] = np.asarray(out.cell_data["design"])[keep]
    return part, verts


# a few flow lines that circle close to a singular point reach the tracer's step bound: they are
# drawn as far as they got
warnings.filterwarnings("ignore", message=r".*flow lines stopped after", category=UserWarning)
on_head = nod_angle(v, 1.0)[0] > 0.5  # where the head turns (the nod's full angle)
shown = ("own constraints, uncoupled", "separate, noisy transfer", "joint (coupled)")
M = {1: "$M_1$", 2: "$M_2$"}


def dots(mesh: pv.PolyData, ids: np.ndarray, idx: np.ndarray, own_pts: np.ndarray) -> list:
    """Markers (``(points, colour, pixels)``): the shape's own constraints (white), its singular
    points (red ``"#ff2a00"`` +1, cyan ``"#00e5ff"`` -1), 27 px at the figure's size."""
    pts = np.asarray(mesh.points)[ids]
    return [(own_pts, "white", 27), (pts[idx > 0], "#ff2a00", 27),
            (pts[idx < 0], "#00e5ff", 27)]


def constraint_lines(mesh: pv.PolyData, cells: np.ndarray, dirs: np.ndarray,
                     length: float, *, steps: int = 16) -> pv.PolyData:
    """Short curves of ``length`` on the surface from the centroids of the faces ``cells`` (k,)
    of ``mesh`` along the constraint directions ``dirs`` (k, 3; any norm): the white dot is the
    tail, so the curve shows the direction with its sign. Each is walked in ``steps`` equal
    steps, each along the previous direction projected on the current face's tangent plane
    and moved to the nearest point of the surface; the drawn points are lifted by
    ``0.02 * length`` along their face's normal. Polylines of ``steps + 1`` points."""
    cells, dirs = np.asarray(cells, dtype=int), np.asarray(dirs, float).reshape(-1, 3)
    if cells.shape != (len(dirs),):
        raise ValueError(f"cells {cells.shape} and dirs {dirs.shape} must have one direction "
                         "per face.")
    if not len(cells):
        return pv.PolyData()
    normals = np.asarray(mesh.cell_normals)
    p, d, face = np.asarray(mesh.cell_centers().points)[cells], dirs.copy(), cells
    path = [p + 0.02 * length * normals[face]]
    for _ in range(steps):
        d = d - np.einsum("ij,ij->i", d, normals[face])[:, None] * normals[face]
        d /= np.linalg.norm(d, axis=1)[:, None]
        face, p = mesh.find_closest_cell(p + length / steps * d, return_closest_point=True)
        path.append(p + 0.02 * length * normals[face])
    pts = np.stack(path, axis=1).reshape(-1, 3)
    n, m = len(cells), steps + 1
    lines = np.hstack([np.full((n, 1), m), np.arange(m * n).reshape(n, m)])
    return pv.PolyData(pts, lines=lines.ravel())


def constraint_layers(mesh: pv.PolyData, cells: np.ndarray, dirs: np.ndarray, length: float,
                      *, width: float = 5.0) -> list:
    """The ``lines`` layer of :func:`constraint_lines` in black, ``width`` pixels; none (an
    empty list) without constraints."""
    return [(constraint_lines(mesh, cells, dirs, length), "black", width)] if len(cells) else []


ARROW = 8.0 * h  # the constraint curves' length (about 3 dots)

panels = []
for label in shown:  # top row: M1
    out = designs[label][0]
    ids, idx = sings[label, 0]
    panels.append({"mesh": out, "field": "design", "title": f"{SHORT[label]}: {M[1]}",
                   "camera_position": side(out),
                   "markers": dots(out, ids, idx, np.asarray(out.cell_centers().points)[own1]),
                   "lines": constraint_layers(out, own1, G1[own1], ARROW),
                   "arrowheads": True})
for label in shown:  # middle row: M2, with M1's singular points pushed by the exact map as rings
    out = designs[label][1]
    ids, idx = sings[label, 1]
    panels.append({"mesh": out, "field": "design", "camera_position": side(out),
                   "title": f"{M[2]}: {mean[label]:.0f}° from $dT(V_1)$; rings: {M[1]}'s",
                   "markers": dots(out, ids, idx, np.asarray(out.cell_centers().points)[own2]),
                   "lines": [*constraint_layers(out, own2, G2[own2], ARROW),
                             *ring_layers(out, *sings[label, 0], 1.9 * h)], "arrowheads": True})
for label in shown:  # bottom row: M2's head, where most singular points are
    out = designs[label][1]
    part, orig = head_part(out, on_head)
    ids, idx = sings[label, 1]
    local = {int(o): k for k, o in enumerate(orig)}
    mine = [k for k, i in enumerate(ids) if int(i) in local]
    there = [k for k, i in enumerate(sings[label, 0][0]) if int(i) in local]  # M1's, on the head
    ring_ids = np.array([local[int(i)] for i in sings[label, 0][0][there]], dtype=int)
    own_head = [c for c in own2 if on_head[np.asarray(out.regular_faces)[c]].all()]
    panels.append({"mesh": part, "field": "design", "camera_position": head_view(part),
                   "title": f"head; mean ring-dot gap {gap[label]:.1f} edges",
                   "markers": dots(out, ids[mine], idx[mine],
                                   np.asarray(out.cell_centers().points)[own_head]),
                   "lines": [*constraint_layers(out, np.array(own_head, dtype=int),
                                               G2[own_head], ARROW),
                             *ring_layers(part, ring_ids, sings[label, 0][1][there], 1.2 * h)],
                   "arrowheads": True})
fvfviz.plot_panels(panels, fvfviz.figure_path("fig12_joint_design.png"), rows=3, share_clim=True)
add_key(fvfviz.figure_path("fig12_joint_design.png"), [
    ("singular point +1", "#ff2a00", 27), ("singular point −1", "#00e5ff", 27),
    ("own constraint (black: its direction, from the dot)", "white", 27),
    ("rings on $M_2$: $M_1$'s singular points, same colours", None, 0)])
