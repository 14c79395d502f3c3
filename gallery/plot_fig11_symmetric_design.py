"""
Symmetric and anti-symmetric design on a bilaterally symmetric shape (paper Fig. 11)
====================================================================================

With a self-map S (here a left/right reflection), ``‖D_V S - S D_V‖`` asks for a symmetric
field (``V(S p) = dS V(p)``) and ``‖D_V S + S D_V‖`` for an anti-symmetric one
(``V(S p) = -dS V(p)``). Left: a design from direction constraints on one side only; centre: the
same with the symmetry term, which carries the behaviour over to the other side; right: the
anti-symmetric version. The paper's human is not available; spot (nearly
bilateral, shipped with fvfviz) is used.

The top row shows the left flank, which carries the constraints (red dots), the bottom row
the right flank: with the symmetric term its flow lines mirror the top row's, with the
anti-symmetric term they mirror them reversed; without either the right flank is free. The
six panels share one colour range.

Claim checked: the pointwise symmetry error ``|V(S p) ∓ dS V(p)|`` (relative to ``|V|``) falls by
at least 3× when the symmetric / anti-symmetric term is added.
"""

# %%

import numpy as np
from scipy.spatial import cKDTree

import fvfviz
from fvfviz import datasets

mesh = datasets.model("spot")  # shipped with fvfviz (CC0)
mesh.points = mesh.points - np.asarray(mesh.points).mean(axis=0)
normal = [1.0, 0.0, 0.0]  # spot's bilateral plane is x = 0

centers = np.asarray(mesh.cell_centers().points)
side = centers @ normal > 0.05 * np.ptp(centers @ normal)
rng = np.random.default_rng(0)
cells = rng.choice(np.flatnonzero(side), 6, replace=False)  # constraints on one side only
normals = mesh.cell_normals
dirs = [(int(c), np.cross(normals[c], [0.0, 0.3, 1.0])) for c in cells]
refl = {"reflection": normal, "center": [0.0, 0.0, 0.0]}
kw = {"n_functions": 80, "n_basis_fields": 80, "killing": 0.05}
plain = mesh.fvf_design(directions=dirs, **kw)
sym = mesh.fvf_design(directions=dirs, symmetries=[(refl, 5.0)], **kw)
anti = mesh.fvf_design(directions=dirs, antisymmetries=[(refl, 5.0)], **kw)

# pointwise symmetry error: compare V at the mirrored face with the mirrored vector
n = np.asarray(normal) / np.linalg.norm(normal)
mirror = np.eye(3) - 2 * np.outer(n, n)
partner = cKDTree(centers).query(centers @ mirror.T)[1]


def symmetry_error(V: np.ndarray, sign: float) -> float:
    d = V[partner] - sign * V @ mirror.T
    return float(np.linalg.norm(d) / np.linalg.norm(V))


errs = {
    "plain (sym)": symmetry_error(np.asarray(plain["design"]), 1.0),
    "symmetric": symmetry_error(np.asarray(sym["design"]), 1.0),
    "plain (anti)": symmetry_error(np.asarray(plain["design"]), -1.0),
    "anti-symmetric": symmetry_error(np.asarray(anti["design"]), -1.0),
}
for k, e in errs.items():
    print(f"{k:>15}: relative symmetry error {e:.3f}")
assert errs["symmetric"] < errs["plain (sym)"] / 3
assert errs["anti-symmetric"] < errs["plain (anti)"] / 3

# %%
# Top row: spot's left flank (+x, where the constraints are, red dots); bottom row: its right
# flank (-x), where only the symmetry term can carry the design. One colour range for all six.
c = np.asarray(mesh.center)
L = mesh.length
flank = {+1: [tuple(c + L * np.array([1.6, 0.35, -0.25])), tuple(c), (0, 1, 0)],
         -1: [tuple(c + L * np.array([-1.6, 0.35, -0.25])), tuple(c), (0, 1, 0)]}
panels = []
for sgn, where in ((+1, "left flank (constrained)"), (-1, "right flank (mirror)")):
    for out, label in ((plain, "constraints only"), (sym, "+ symmetric"),
                       (anti, "+ anti-symmetric")):
        panels.append({"mesh": out, "field": "design", "title": f"{label}: {where}",
                       "points": centers[cells], "camera_position": flank[sgn], "n_seeds": 160})
fvfviz.plot_panels(panels, fvfviz.figure_path("fig11_symmetric_design.png"), rows=2,
                   share_clim=True, panel_size=(800, 640))
