"""
Direction constraints and singularities (paper Fig. 7)
======================================================

With a basis of operators ``D_V = Σ a_i D_ψi`` (Section 3.2), prescribing a direction at a point
or a zero (a singularity) is a linear constraint on ``a``; everything is solved in one least
squares problem. Left: one direction constraint (plus a smoothness/Killing term). Right: four
prescribed singularities on a spheroid — a source, a sink, a vortex (index +1 each) and a saddle
(index -1) — each a zero plus the model field's winding on a circle around it. The paper's teddy
and kitten are not available; the Stanford bunny shipped with fvfviz (``datasets.model("bunny")``,
a decimated scan with its holes) is used for the direction, a spheroid for the singularities.

Claims checked (``check_direction``, ``check_prescribed``; a random or a sign-flipped field fails
the first, a field with its singularities elsewhere the second, ``tests/test_gallery_claims.py``):
the designed field points along the prescribed direction (cosine > 0.99) and the smoothness term
carries it to the faces around the constrained one, which are not constrained (mean cosine with
the direction transported there > 0.9); the discrete index (``fvf_singularities``: the field's
turn around each vertex's one-ring, corrected by the angle defect) summed over a disk around
each prescribed point is the prescribed index. A sanity check, not a claim: all indices sum to 2
(Poincaré–Hopf holds for any field on the spheroid, so it cannot fail). Zeros alone (the
figure's former setting) do not make singularities: their winding is 0. Poincaré–Hopf forces the
other singularities the field has (the four prescribed indices sum to 2 already, so the others
pair up into +1/-1).
"""

# %%
import warnings

import numpy as np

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


def check_prescribed(points: np.ndarray, index: np.ndarray, where: np.ndarray, kinds: list,
                     *, radius: float = 0.3) -> None:
    """Claim: the per-vertex indices ``index`` summed over the disk of ``radius`` around each
    prescribed point ``where[i]`` are the prescribed index (-1 for a saddle, else +1)."""
    for p, kind in zip(where, kinds, strict=True):
        total = int(index[np.linalg.norm(points - p, axis=1) < radius].sum())
        print(f"{kind:>7} at {p}: index {total:+d} in a disk of radius {radius}")
        assert total == (-1 if kind == "saddle" else 1), f"{kind} at {p}: index {total}"


warnings.simplefilter("ignore", AKVFQualityWarning)
bunny = datasets.model("bunny")
c = np.asarray(bunny.cell_centers().points)
# a face on the back, above the centroid (the ears, thin at 7k vertices, need more basis fields)
above = c.mean(axis=0) + np.array([0.0, 0.04, 0.0])
cell = int(np.argmin(np.linalg.norm(c - above, axis=1)))
normal = bunny.cell_normals[cell]
want = np.cross(normal, [0.0, 0.0, 1.0])
out1 = bunny.fvf_design(directions=[(cell, want)], killing=1.0, n_functions=80, n_basis_fields=80)
got = out1["design"][cell]
# the unconstrained faces nearby: the direction projected on their tangent planes
near = np.flatnonzero(np.linalg.norm(c - c[cell], axis=1) < 0.05 * bunny.length)
near = near[near != cell]
n_near = bunny.cell_normals[near]
w_near = want - (n_near @ want)[:, None] * n_near
cos, cos_near = check_direction(np.asarray(got), want, np.asarray(out1["design"])[near], w_near)
print(f"cosine with the prescribed direction: {cos:.4f}")
print(f"mean cosine on the {near.size} unconstrained faces nearby: {cos_near:.3f}")

ell = datasets.ellipsoid(1.0, 0.7)
pts = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], float)
kinds = ["source", "sink", "vortex", "saddle"]
out2 = ell.fvf_design(singularities=list(zip(list(pts), kinds, strict=True)), n_functions=80,
                      n_basis_fields=80).fvf_singularities("design")
index = np.asarray(out2["singularity_index"])
check_prescribed(np.asarray(out2.points), index, pts, kinds)
assert int(out2.field_data["singularity_index_total"][0]) == 2  # sanity check: any field
ids = np.asarray(out2.field_data["singularity_index_points"])
singular, sign = np.asarray(out2.points)[ids], index[ids]
# prescribed: the singular vertices within the disks above; forced: the others
prescribed = np.min(np.linalg.norm(singular[:, None] - pts[None], axis=2), axis=1) < 0.3
print(f"{prescribed.sum()} prescribed and {(~prescribed).sum()} forced singular vertices")

# %%
# Markers: red +1, blue -1; large for the prescribed singularities, small for those
# Poincaré–Hopf forces. Left: the constrained face (yellow). The spheroid from two sides.
markers = [(singular[prescribed & (sign > 0)], "red", 44), (singular[prescribed & (sign < 0)],
                                                            "blue", 44),
           (singular[~prescribed & (sign > 0)], "red", 22),
           (singular[~prescribed & (sign < 0)], "blue", 22)]
fvfviz.plot_panels([
    {"mesh": out1, "field": "design", "title": "one direction (yellow: its face)",
     "markers": [([c[cell]], "yellow", 36)], "camera_position": "xy"},  # y-up, facing +z
    {"mesh": out2, "field": "design", "title": "source (+x), saddle (-y): front",
     "markers": markers, "camera_position": [(3.0, -3.0, 1.8), (0, 0, 0), (0, 0, 1)]},
    {"mesh": out2, "field": "design", "title": "sink (-x), vortex (+y): back",
     "markers": markers, "camera_position": [(-3.0, 3.0, 1.8), (0, 0, 0), (0, 0, 1)]},
], fvfviz.figure_path("fig07_design_constraints.png"), link_views=False)
