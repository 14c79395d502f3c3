"""
Joint design on two poses coupled by a functional map (paper Fig. 12)
=====================================================================

Two poses of the camel (``camel-gallop-03`` = M1, ``camel-gallop-01`` = M2: different vertex
lists, a near-isometric pose change) each carry their own direction constraints, and the two
sets are **compatible**: both are samples of one underlying field, the rotated gradient
``N × ∇g`` of the height-along-the-body ``g`` on M2 and of its exact pull-back ``g ∘ T`` on
M1. As in the paper:

* **separate** (the baseline): the constraints are transferred so that each shape carries both
  sets (M1's own plus M2's at the corresponding faces, and vice versa; the transferred
  directions are read off the other shape's underlying field, so the transfer itself is exact),
  and each shape is solved on its own;
* **joint**: each shape keeps only its own set, and the coupling ``‖D_2 C - C D_1‖`` (C the
  functional map of the correspondence, Section 5.3) ties the two solves together.

A third design, each shape with its own set only and no coupling, shows what the coupling
adds. For evaluation, V1 is transported to M2 (Lemma 2.4, through the field's Hodge potentials:
``method="potentials"``, the method for these near-isometric poses) and the angle to V2 is
measured on every face (histogram). The same evaluation applied to the underlying field itself
(which is consistent by construction) gives the **evaluation floor**: about 26° on average, from
the transport's truncation and the pose change. Singular points are located by their discrete index
(dots: red +1, blue -1; none is prescribed in this figure, all are forced by the constraints and
the smoothness). All six panels share one colour range of ``|V|`` (log scale: the norm spans
decades between the body and the legs).

Result, and where it differs from the paper: the coupling alone brings the disagreement from
78° (uncoupled) to 35° with half the constraints per shape, but the separate designs with
exactly transferred constraints agree better still (25°, at the evaluation floor), so the
paper's gain of joint over separate design is **not reproduced** on these poses by the mean; by
the median the two are level (8.7° vs 8.5°): the joint design's mean is pulled up by regions
where it points the opposite way (the mass near 180° in the histogram). The fields concentrate
on the thin legs (rotations about a leg are nearly Killing), where most of the 42–64 singular
points per design cluster; the paper's designs have a handful.

Claims checked (``check_follows``, ``check_coupling``; a sign-flipped design, or a coupling that
changes nothing, fails them, ``tests/test_gallery_claims.py``): each design follows its own
constraints (median angle < 15°); the coupling cuts the disagreement of the uncoupled designs by
more than 40%; the separate designs agree to within 5° of the evaluation floor. A sanity check,
not a claim: on every design the indices sum to the Euler characteristic ``V - E + F``
(Poincaré–Hopf holds for any field: 2 for camel-03, 4 for camel-01, which carries a separate
closed 4-face piece).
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

# camel-01 holds 2 duplicate faces and 4 pinch vertices: every filter fixes them losslessly
warnings.simplefilter("ignore", fvfviz.MeshFixWarning)


def check_follows(V: np.ndarray, G: np.ndarray, cells: np.ndarray) -> float:
    """Claim: the design ``V`` follows its constraints, the underlying field ``G`` at ``cells``
    (per-face; median angle < 15°). Returns that median angle (degrees)."""
    follow = float(np.median(metrics.angles_deg(V[cells], G[cells])))
    assert follow < 15.0, f"median angle {follow:.1f}° to its own constraints"
    return follow


def check_coupling(mean: dict, floor: float) -> None:
    """Claims on the mean angles (degrees) between transported V1 and V2: the joint design's is
    below 0.6× the uncoupled designs'; the separate designs' within 5° of the floor."""
    assert mean["joint (coupled)"] < 0.6 * mean["own constraints, uncoupled"], mean
    assert mean["separate, transferred"] < floor + 5.0, (mean, floor)


M1 = datasets.model("camel-gallop-03")
M2 = datasets.model("camel-gallop-01")
c12 = datasets.correspondence("camel-gallop-03", "camel-gallop-01")  # each point of M1 -> M2

# the underlying field on each pose: N x grad g, g = the coordinate along the body on M2
g2 = np.asarray(M2.points[:, 2], float)
G1 = np.asarray(M1.fvf_gradient(g2[c12], rotated=True, name="G")["G"])
G2 = np.asarray(M2.fvf_gradient(g2, rotated=True, name="G")["G"])

# corresponding faces: M1 face -> the M2 face nearest to the image of its centroid, and back
x1 = np.asarray(M1.cell_centers().points)
x2 = np.asarray(M2.cell_centers().points)
img1 = np.asarray(M2.points)[c12][np.asarray(M1.regular_faces)].mean(axis=1)
face12 = cKDTree(x2).query(img1)[1]
face21 = cKDTree(img1).query(x2)[1]

rng = np.random.default_rng(1)
own1 = rng.choice(M1.n_cells, 5, replace=False)
own2 = rng.choice(M2.n_cells, 5, replace=False)
kw = {"n_functions": 80, "n_basis_fields": 80}


def directions(G: np.ndarray, cells) -> list:
    return [(int(c), G[c]) for c in cells]


KILL, COUPLING = 0.05, 0.1
own = [{"directions": directions(G1, own1), "killing": KILL},
       {"directions": directions(G2, own2), "killing": KILL}]
both1 = np.r_[own1, face21[own2]]  # M1 carries its own set and M2's, transferred
both2 = np.r_[own2, face12[own1]]
designs = {
    "own constraints, uncoupled": [m.fvf_design(**c, **kw) for m, c in zip((M1, M2), own,
                                                                        strict=True)],
    "separate, transferred": [M1.fvf_design(directions=directions(G1, both1), killing=KILL, **kw),
                              M2.fvf_design(directions=directions(G2, both2), killing=KILL, **kw)],
    "joint (coupled)": fvfviz.joint_design([M1, M2], own, [(0, 1, c12, COUPLING)], **kw),
}


def angles(V1: pv.PolyData, field: str, V2: np.ndarray) -> np.ndarray:
    """Per-face angle on M2 between V1 transported by Lemma 2.4 and V2 (degrees)."""
    T = V1.fvf_transport(M2, field, correspondence=c12, method="potentials", **kw)["transported"]
    return metrics.angles_deg(T, V2)


M1.cell_data["G"] = G1
floor = angles(M1, "G", G2)  # the underlying field itself: what transport + poses cost
ang = {k: angles(pair[0], "design", pair[1]["design"]) for k, pair in designs.items()}
mean = {k: float(np.nanmean(a)) for k, a in ang.items()}
print(f"evaluation floor (the underlying field, transported): mean {np.nanmean(floor):.1f}°")
for k, m in mean.items():
    print(f"{k:>27}: mean angle {m:5.1f}°, median {np.nanmedian(ang[k]):5.1f}°")

sings = {}
for label, outs in designs.items():
    for k, (out, G, mine) in enumerate(zip(outs, (G1, G2), (own1, own2), strict=True)):
        s = out.fvf_singularities("design")
        total = int(s.field_data["singularity_index_total"][0])
        ids = s.field_data["singularity_index_points"]
        sings[label, k] = (np.asarray(s.points)[ids], np.asarray(s["singularity_index"])[ids])
        follow = check_follows(np.asarray(out["design"]), G, mine)
        print(f"{label} M{k + 1}: {ids.size} singular vertices, indices sum to {total}; "
              f"median angle to its own constraints {follow:.1f}°")
        tri = fvfviz.core_mesh(out).tri
        chi = tri.n_vertices - len(tri.edges) + tri.n_faces  # camel-01: + a closed 4-face piece
        assert total == chi, (label, k, total, chi)  # sanity check: Poincaré–Hopf, any field
# the coupling alone carries the other shape's information: disagreement falls well below the
# uncoupled designs' (a coupling with the wrong map or sign would not do this), and the separate
# designs with exactly transferred constraints already agree to within the evaluation's own
# floor: the paper's gain over them is not reproduced here (see the text)
check_coupling(mean, float(np.nanmean(floor)))

# %%
fig, ax = plt.subplots(figsize=(6, 4))
bins = np.linspace(0, 180, 37)
for k, a in ang.items():
    ax.hist(a[~np.isnan(a)], bins=bins, histtype="step", lw=2, label=f"{k} ({mean[k]:.0f}°)")
ax.axvline(float(np.nanmean(floor)), color="k", ls="--", lw=1, label="evaluation floor")
ax.set_xlabel("angle between transported V1 and V2 (degrees)")
ax.set_ylabel("faces of M2")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(fvfviz.figure_path("fig12_angle_histogram.png"), dpi=150)


def side(mesh) -> list:
    """The camels stand y-up, facing -z: seen from their left side (+x), a little from behind."""
    c = np.asarray(mesh.center)
    return [tuple(c + 1.6 * mesh.length * np.array([0.9, 0.25, 0.45])), tuple(c), (0, 1, 0)]


# a few flow lines that circle close to a singular point reach the tracer's step bound: they are
# drawn as far as they got
warnings.filterwarnings("ignore", message=r".*flow lines stopped after", category=UserWarning)
panels = []
for k in range(2):  # top row M1, bottom row M2
    for label, outs in designs.items():
        pts, idx = sings[label, k]
        panels.append({"mesh": outs[k], "field": "design", "title": f"{label}: M{k + 1}",
                       "camera_position": side(outs[k]),
                       "markers": [(pts[idx > 0], "red"), (pts[idx < 0], "blue")]})
fvfviz.plot_panels(panels, fvfviz.figure_path("fig12_joint_design.png"), rows=2, share_clim=True)
