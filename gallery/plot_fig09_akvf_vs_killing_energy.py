"""
AKVFs: operator commutation vs the Killing energy of Ben-Chen et al. 2010 (paper Fig. 9)
========================================================================================

An isometric flow keeps geodesic distances. Pairs of vertices are flowed for a fixed time
along the first AKVF; the error is the mean change of their geodesic distance, in units of the
mean edge length, as in the paper's table. Two AKVFs are compared on the same meshes: this
paper's (``mesh.fvf_akvf()``: the field whose operator best commutes with the Laplacian) and
the baseline [BCBSG10] (``method="killing_energy"``: the smallest eigen-1-form of the discrete
Killing energy). Geodesic distances are exact polyhedral distances (the MMP algorithm of
``pygeodesic``), interpolated barycentrically where a flowed vertex ends inside a face; flow
lines are traced exactly through the piecewise-constant field (:mod:`fvfviz.core.trace`).

Shapes, all shipped or synthetic: ``spot`` (CC0, approximate bilateral symmetry only); a
spheroid with smooth bumps (semi-axes 1 and 0.6, radius modulated by ±6% and ±4%: an
approximate rotational symmetry); spot with its vertices moved in their tangent planes by 0.25
mean edge lengths (same surface, badly shaped triangles, as in a noisy remesh or a scan); and a
vase with an exact rotational symmetry, where the exact Killing field is known: its error is the
**noise floor** of the measurement (tracing on a piecewise-flat surface, distance
interpolation), below which differences mean nothing.

Result, next to the paper's table (FVF 0.2 / 0.96 / 2.47, [BCBSG10] 0.23 / 1.15 / 4.5 edge
lengths on its three models, which are not named): on the vase both methods find the rotation
(cosine 0.998 and 0.9999 with the exact field), the baseline at the noise floor (0.06) and this
method at about three times it (0.20, its field is resolved in a truncated basis). On spot the
FVF AKVF distorts less (1.8 vs 2.3), on the bumpy spheroid a little more (0.39 vs 0.27, the
fields agree to cosine 0.999): similar, as the paper says, with errors of the paper's order.
On the jittered spot the baseline's discrete energy is indefinite (the badly shaped triangles;
fvfviz warns), its "AKVF" is an artifact unrelated to the FVF one (cosine 0.00): its norm sits
in a speck on the rump, 6 decades above the rest (bottom right, seen from behind the rump, log
colours), so its flow leaves most measured vertices in place and its distortion, 0.43, says
nothing; the FVF AKVF on the same
mesh stays close to spot's (2.4). Spot has no exact symmetry, so none of its AKVFs is
isometric: the non-Killing control scores only 1.2–2.1× worse on the two spots (10× on the
spheroid).

Claims checked (``check``; an "AKVF" that is the non-Killing control, or a random field as the
baseline, fails it, ``tests/test_gallery_claims.py``) against truths that do not depend on either
method: on the vase both AKVFs are
the exact rotation (L2 cosine > 0.99) and score within 5 noise floors; on every shape a field
that is not Killing (the tangent part of a constant direction, same L2 norm and time) scores
worse than this paper's AKVF (by more than 10%); where the baseline's energy is sound, the two
AKVFs agree as fields (cosine > 0.9) and in distortion (within 50%, plus the floor), as the
paper reports ("similar results"); where it is indefinite (the jittered spot) the warning is
raised and the baseline's field is unrelated (cosine < 0.5).
"""

# %%
import warnings

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pygeodesic.geodesic as geodesic
import pyvista as pv

import fvfviz
from fvfviz import datasets
from fvfviz.core import IndefiniteEnergyWarning
from fvfviz.core import trace as tr
from fvfviz.render import robust_clim

N_PAIRS = 12


def cosine(mesh, V: np.ndarray, W: np.ndarray) -> float:
    """L2 cosine of two per-face fields (face-area weights)."""
    a = np.asarray(mesh.compute_cell_sizes(length=False, volume=False)["Area"])
    vw, vv, ww = (float((a * np.einsum("ij,ij->i", p, q)).sum()) for p, q in
                  ((V, W), (V, V), (W, W)))
    return vw / np.sqrt(vv * ww)


class Distortion:
    """Mean |d(after) - d(before)| / mean edge length over fixed pairs of vertices of a mesh."""

    def __init__(self, mesh) -> None:
        self.tri = fvfviz.core_mesh(mesh).tri
        v, f = self.tri.vertices, self.tri.faces
        self.h = self.tri.mean_edge_length
        seeds = f[tr.even_faces(self.tri, 2 * N_PAIRS), 0]  # evenly spread vertices
        self.pairs = seeds.reshape(-1, 2)
        exact = geodesic.PyGeodesicAlgorithmExact(v, f.astype(np.int32))
        self.before = np.array([exact.geodesicDistance(int(a), int(b))[0] for a, b in self.pairs])

    def distance(self, fa: int, wa: np.ndarray, fb: int, wb: np.ndarray) -> float:
        """Exact distance between two points inside faces: each becomes a vertex of its face
        (split in three), then one MMP propagation from the first stops at the second. In one
        (flat) face the distance is the straight segment."""
        v, f = self.tri.vertices, self.tri.faces
        wa, wb = (np.clip(w, 1e-6, None) / np.clip(w, 1e-6, None).sum() for w in (wa, wb))
        pa, pb = wa @ v[f[fa]], wb @ v[f[fb]]
        if fa == fb:
            return float(np.linalg.norm(pa - pb))
        n = len(v)
        keep = np.ones(len(f), bool)
        keep[[fa, fb]] = False
        new = [f[keep]]
        for face, c in ((fa, n), (fb, n + 1)):
            i, j, k = f[face]
            new.append(np.array([[i, j, c], [j, k, c], [k, i, c]]))
        solver = geodesic.PyGeodesicAlgorithmExact(np.vstack([v, pa, pb]),
                                                   np.vstack(new).astype(np.int32))
        return float(solver.geodesicDistance(n, n + 1)[0])

    def time(self, V: np.ndarray) -> float:
        """The flow time: a median point travels a tenth of the bounding-box diagonal."""
        return 0.1 * self.tri.bbox_diagonal / float(np.median(np.linalg.norm(V, axis=1)))

    def __call__(self, V: np.ndarray, t: float) -> float:
        moved = tr.advect_vertices(self.tri, V, [t])[0]
        errs = [abs(self.distance(moved.faces[a], moved.bary[a], moved.faces[b], moved.bary[b])
                    - d0) for (a, b), d0 in zip(self.pairs, self.before, strict=True)]
        return float(np.mean(errs)) / self.h

    def lines(self, mesh, field: str, t: float):
        starts = self.tri.vertices[self.pairs.ravel()]
        return mesh.fvf_streamlines(field, seeds=starts, time=t, direction="forward")


def akvfs(mesh):
    """This paper's AKVF, the baseline's, and whether the baseline's energy was indefinite."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IndefiniteEnergyWarning)
        warnings.simplefilter("ignore", fvfviz.AKVFQualityWarning)  # residuals: in the table
        ours, base = mesh.fvf_akvf(1), mesh.fvf_akvf(1, method="killing_energy")
    return ours, base, any(w.category is IndefiniteEnergyWarning for w in caught)


# a few flow lines that circle close to a singular point reach the tracer's step bound: they are
# drawn as far as they got
warnings.filterwarnings("ignore", message=r".*flow lines stopped after", category=UserWarning)


def bumpy_spheroid() -> pv.PolyData:
    """The spheroid (semi-axes 1, 0.6) with smooth bumps ``r (1 + 0.06 cos 3θ (1 - z²/0.36)
    + 0.04 sin(2θ + 3z))``: its rotational symmetry only approximate."""
    m = datasets.ellipsoid(1.0, 0.6, nu=64, nz=33)
    p = np.asarray(m.points, float).copy()
    th = np.arctan2(p[:, 1], p[:, 0])
    p[:, :2] *= (1 + 0.06 * np.cos(3 * th) * (1 - p[:, 2] ** 2 / 0.36)
                 + 0.04 * np.sin(2 * th + 3 * p[:, 2]))[:, None]
    return pv.PolyData.from_regular_faces(p, np.asarray(m.regular_faces))


def jittered(mesh: pv.PolyData, amount: float = 0.25) -> pv.PolyData:
    """``mesh`` with each vertex moved in its tangent plane by a Gaussian of ``amount`` mean
    edge lengths (fixed seed): the same surface, badly shaped triangles (a noisy remesh)."""
    v = np.asarray(mesh.points, float)
    n = np.asarray(mesh.point_normals, float)
    d = np.random.default_rng(0).normal(size=v.shape)
    d -= np.einsum("ij,ij->i", d, n)[:, None] * n
    h = fvfviz.core_mesh(mesh).tri.mean_edge_length
    return pv.PolyData.from_regular_faces(v + amount * h * d, np.asarray(mesh.regular_faces))


def unit_rms_norm(mesh, V: np.ndarray) -> np.ndarray:
    """``|V|`` per face (n_faces,) divided by the field's root mean square over the surface
    (face-area weights): fields of any scale compared on one colour range."""
    a = np.asarray(mesh.compute_cell_sizes(length=False, volume=False)["Area"])
    norm = np.linalg.norm(V, axis=1)
    return norm / np.sqrt(float((a * norm ** 2).sum() / a.sum()))


BAR = "\u2223V\u2223"  # of the field scaled to RMS 1 (a U+2223 bar: VTK drops an ASCII one)
START, END = "white", "#e41a1c"
SHORT = {"spot, jittered": "jittered"}  # the right column's titles: short, off the figure's edge


models = {"vase": datasets.vase(), "spot": datasets.model("spot"), "spheroid": bumpy_spheroid(),
          "spot, jittered": jittered(datasets.model("spot"))}
rows: dict[str, dict] = {}
panels: dict[str, list[dict]] = {"fvf": [], "base": []}
for name, mesh in models.items():
    ours, base, indefinite = akvfs(mesh)
    measure = Distortion(mesh)
    Vo, Vb = np.asarray(ours["akvf_0"]), np.asarray(base["akvf_0"])
    t = measure.time(Vo)
    # a non-Killing control with the same L2 norm: the tangent part of a constant direction
    n = mesh.cell_normals
    c = np.array([0.3, 0.5, 0.8])
    ctrl = c - np.einsum("ij,j->i", n, c)[:, None] * n
    a = np.asarray(mesh.compute_cell_sizes(length=False, volume=False)["Area"])
    ctrl *= np.sqrt((a * (Vo ** 2).sum(1)).sum() / (a * (ctrl ** 2).sum(1)).sum())
    row = {"fvf": measure(Vo, t), "base": measure(Vb, measure.time(Vb)),
           "control": measure(ctrl, measure.time(ctrl)), "cos": abs(cosine(mesh, Vo, Vb)),
           "indefinite": indefinite, "residual": float(ours.field_data["akvf_residuals"][0])}
    if name == "vase":  # the exact Killing field: rotation about the axis (z)
        p = np.asarray(mesh.cell_centers().points)
        R = np.cross([0.0, 0.0, 1.0], p)
        row["floor"] = measure(R, measure.time(R))
        row["cos_exact"] = (abs(cosine(mesh, Vo, R)), abs(cosine(mesh, Vb, R)))
    rows[name] = row
    for key, out in (("fvf", ours), ("base", base)):
        tt = measure.time(np.asarray(out["akvf_0"]))
        out.cell_data["speed"] = unit_rms_norm(out, np.asarray(out["akvf_0"]))
        lines = measure.lines(out, "akvf_0", tt)
        ends = np.array([lines.get_cell(k).points[[0, -1]] for k in range(lines.n_lines)])
        panels[key].append({"mesh": out, "scalars": "speed", "bar_title": BAR,
                            "title": f"{SHORT.get(name, name)}, "
                                     f"{'FVF' if key == 'fvf' else '[BCBSG10]'}: "
                                     f"{row[key]:.2f}",
                            "lines": lines, "lines_width": 4.0,
                            "markers": [(ends[:, 0], START, 13), (ends[:, 1], END, 15)]})

floor = rows["vase"]["floor"]
print(f"noise floor (the exact Killing field of the vase): {floor:.3f} mean edge lengths")
print(f"vase: cos(FVF, exact) {rows['vase']['cos_exact'][0]:.4f}, "
      f"cos([BCBSG10], exact) {rows['vase']['cos_exact'][1]:.4f}")
print(f"{'model':>14} | {'FVF':>5} | {'[BCBSG10]':>9} | {'non-Killing':>11} | cos(FVF, base) | "
      "FVF residual")
for name, r in rows.items():
    note = "  (baseline: indefinite energy)" if r["indefinite"] else ""
    print(f"{name:>14} | {r['fvf']:5.2f} | {r['base']:9.2f} | {r['control']:11.2f} | "
          f"{r['cos']:14.3f} | {r['residual']:.3f}{note}")
print("paper (its three models): FVF 0.2 / 0.96 / 2.47, [BCBSG10] 0.23 / 1.15 / 4.5")


def check(rows: dict) -> None:
    """Claims, per model (``rows[name]``: distortions ``fvf``, ``base``, ``control`` in mean edge
    lengths, ``cos`` = |cos(FVF, baseline)|, ``indefinite``; the vase also ``floor`` and
    ``cos_exact``): on the vase both AKVFs are the rotation within 5 noise floors; everywhere
    the non-Killing control distorts > 10% more than the FVF AKVF; a sound baseline agrees with
    the FVF AKVF (cos > 0.9, distortion within 50% + floor), an indefinite one is unrelated."""
    floor = rows["vase"]["floor"]
    assert min(rows["vase"]["cos_exact"]) > 0.99, f"vase: cos with the rotation {rows['vase']}"
    assert max(rows["vase"]["fvf"], rows["vase"]["base"]) < 5 * floor, f"vase: {rows['vase']}"
    for name, r in rows.items():
        # a non-Killing field of the same norm distorts more than this paper's AKVF everywhere
        assert r["control"] > 1.1 * r["fvf"], f"{name}: the control distorts as little: {r}"
        if r["indefinite"]:  # badly shaped triangles: the baseline's field is an artifact
            assert r["cos"] < 0.5, f"{name}: {r}"
        else:  # where the baseline is sound, the two agree in field and in distortion
            assert r["cos"] > 0.9, f"{name}: the two AKVFs differ: {r}"
            assert abs(r["fvf"] - r["base"]) <= 0.5 * max(r["fvf"], r["base"]) + floor, (
                f"{name}: distortions differ: {r}")
    assert rows["spot, jittered"]["indefinite"] and not rows["spot"]["indefinite"]


check(rows)

# %%
# Top row: this paper's AKVFs; bottom row: the baseline's, with the same seeds and time rule.
# The measured flow lines are the figure's content: each starts at a white dot (a vertex of a
# measured pair) and ends at a red dot (where the flow for the panel's time carried it); the
# colour is the field's norm divided by its root mean square (one range per column: the two
# AKVFs of a model are compared on one scale); the number in the title is the distortion (mean
# edge lengths).
def view(mesh, direction, up) -> list:
    """A camera looking at the mesh's centre from ``direction``, with ``up`` up on the screen (the
    vase tilted a little: it fills its narrow panel better than upright)."""
    c = np.asarray(mesh.center)
    eye = c + 1.7 * mesh.length * np.asarray(direction, float) / np.linalg.norm(direction)
    return [tuple(eye), tuple(c), tuple(up)]


# spot from a rear quarter (flank and rump): narrower than in profile, it fills the tall panel
cams = {"vase": ([1, -1, 1.6], [-0.3, -0.3, 1]), "spot": ([0.6, 0.3, 1], [0, 1, 0]),
        "spheroid": ([1, -0.7, 0.5], [0, 0, 1]), "spot, jittered": ([0.6, 0.3, 1], [0, 1, 0])}
for col, name in enumerate(models):
    pair = (panels["fvf"][col], panels["base"][col])
    speeds = np.concatenate([np.asarray(spec["mesh"]["speed"]) for spec in pair])
    areas = np.concatenate([np.asarray(spec["mesh"].compute_cell_sizes(
        length=False, volume=False)["Area"]) for spec in pair])
    clim, log = robust_clim(speeds, weights=areas)  # one range per column: the pair compared
    if log:  # below a thousandth of the RMS a field moves nothing in the flow time: dark
        clim = (max(clim[0], 1e-3), clim[1])
    for spec in pair:
        spec.update(camera_position=view(models[name], *cams[name]), clim=clim, log_scale=log)
# the jittered baseline's norm sits in a speck on the rump, hidden from the flank: that panel
# looks at it, from the outside of the surface where the norm is largest (and a little above)
art = panels["base"][-1]["mesh"]
peak = np.asarray(art.cell_centers().points)[int(np.argmax(art["speed"]))]
panels["base"][-1]["camera_position"] = view(
    art, peak - np.asarray(art.center) + 0.3 * art.length * np.array([0.0, 1.0, 0.0]), [0, 1, 0])
PANEL = (640, 800)  # pixels per panel: 4 columns
path = fvfviz.figure_path("fig09_akvf_distortion.png")
fvfviz.plot_panels(panels["fvf"] + panels["base"], path, rows=2, link_views=False,
                   panel_size=PANEL)
# the key in the titles' size (their print rule: PRINT_TITLE_POINTS at the print width), in two
# columns so it fits the width without shrinking
title_pixels = (fvfviz.render.PRINT_TITLE_POINTS * 4 * PANEL[0]
                / (72.0 * fvfviz.render.PRINT_WIDTH_INCHES))
fvfviz.render.add_key(path, [
    ("start of a measured flow line", START, 14), ("its end", END, 16),
    ("top row: FVF, bottom row: [BCBSG10]", None, 0),
    ("titles: distortion (mean edge lengths)", None, 0),
    ("colour: \u2223V\u2223 of the field scaled to RMS 1", None, 0)],
    ncol=2, font_pixels=title_pixels)
