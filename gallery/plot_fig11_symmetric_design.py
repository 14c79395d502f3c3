"""
Symmetric and anti-symmetric design on a bilaterally symmetric shape (paper Fig. 11)
====================================================================================

With a self-map S (here a left/right reflection), ``‖D_V S - S D_V‖`` asks for a symmetric
field (``V(S p) = dS V(p)``) and ``‖D_V S + S D_V‖`` for an anti-symmetric one
(``V(S p) = -dS V(p)``). Direction constraints on spot's left flank only (magenta dots, the
constraint direction diagonal on the flank); the paper's human is not available, spot (nearly
bilateral, shipped with fvfviz) is used.

Each row is one design, its left flank (constrained) beside its right flank (white dots: the
mirror images of the constraints), so the two panels of a row are mirror views. Top: the
constraints alone leave the right flank free (a weak, different flow). Middle: with the
symmetric term the right flank's arrows are the mirror image of the left's (down and to the
left becomes down and to the right). Bottom: with the anti-symmetric term they are mirrored and
reversed (up and to the left). Red arrows (glyphs) give the direction, thin lines the flow; all
six panels share one colour range of ``|V|``. Relative symmetry error of the plain design 1.64
(symmetric) and 1.15 (anti-symmetric); with the terms 0.010 and 0.007 (all four in the right-flank
titles).

Claims checked (``check``; a symmetrized random field, or one opposing the constraints, fails
it, ``tests/test_gallery_claims.py``): the pointwise symmetry error ``|V(S p) ∓ dS V(p)|``
(relative to ``|V|``) falls by at least 3× when the symmetric / anti-symmetric term is added,
and all three designs still follow the direction constraints (mean cosine at the constrained
faces > 0.9): symmetry bought by ignoring the constraints does not count.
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
dirs = [(int(c), np.cross(normals[c], [0.0, 1.0, 1.0])) for c in cells]
refl = {"reflection": normal, "center": [0.0, 0.0, 0.0]}
kw = {"n_functions": 80, "n_basis_fields": 80, "killing": 0.05}
plain = mesh.fvf_design(directions=dirs, **kw)
sym = mesh.fvf_design(directions=dirs, symmetries=[(refl, 5.0)], **kw)
anti = mesh.fvf_design(directions=dirs, antisymmetries=[(refl, 5.0)], **kw)

# pointwise symmetry error: compare V at the mirrored face with the mirrored vector
n = np.asarray(normal) / np.linalg.norm(normal)
mirror = np.eye(3) - 2 * np.outer(n, n)
partner = cKDTree(centers).query(centers @ mirror.T)[1]


def symmetry_error(V: np.ndarray, partner: np.ndarray, mirror: np.ndarray, sign: float) -> float:
    """Relative L2 norm of ``V(S p) - sign dS V(p)`` (per face; ``partner``: the face of S p)."""
    d = V[partner] - sign * V @ mirror.T
    return float(np.linalg.norm(d) / np.linalg.norm(V))


def check(plain: np.ndarray, sym: np.ndarray, anti: np.ndarray, partner: np.ndarray,
          mirror: np.ndarray, cells: np.ndarray, dirs: np.ndarray) -> dict:
    """Claim (per-face fields): the symmetric / anti-symmetric designs cut the symmetry error of
    the plain design by 3×, and all three follow the constraints ``dirs`` (k, 3) at ``cells``
    (mean cosine > 0.9). Returns the symmetry errors and the cosines."""
    errs = {"plain (sym)": symmetry_error(plain, partner, mirror, 1.0),
            "symmetric": symmetry_error(sym, partner, mirror, 1.0),
            "plain (anti)": symmetry_error(plain, partner, mirror, -1.0),
            "anti-symmetric": symmetry_error(anti, partner, mirror, -1.0)}
    for k, V in (("plain", plain), ("symmetric", sym), ("anti-symmetric", anti)):
        W = V[cells]
        errs[f"{k}: cos"] = float(np.mean(np.sum(W * dirs, 1) / (
            np.linalg.norm(W, axis=1) * np.linalg.norm(dirs, axis=1))))
    assert errs["symmetric"] < errs["plain (sym)"] / 3, errs
    assert errs["anti-symmetric"] < errs["plain (anti)"] / 3, errs
    assert min(errs[f"{k}: cos"] for k in ("plain", "symmetric", "anti-symmetric")) > 0.9, (
        f"a design does not follow the constraints: {errs}")
    return errs


errs = check(np.asarray(plain["design"]), np.asarray(sym["design"]), np.asarray(anti["design"]),
             partner, mirror, cells, np.array([d for _, d in dirs]))
for k, e in errs.items():
    print(f"{k:>20}: {'mean cosine with the constraints' if 'cos' in k else 'relative symmetry error'} "
          f"{e:.3f}")

# %%
# One row per design: its left flank (+x, the constraints, magenta) and its right flank (-x, the
# constraints' mirror images, white), where only a symmetry term can carry the design. One
# colour range for all six; the red arrows tell the anti-symmetric design (mirrored and
# reversed) from the symmetric one.
c = np.asarray(mesh.center)
L = mesh.length
flank = {+1: [tuple(c + L * np.array([1.6, 0.35, -0.25])), tuple(c), (0, 1, 0)],
         -1: [tuple(c + L * np.array([-1.6, 0.35, -0.25])), tuple(c), (0, 1, 0)]}
mirrored = centers[partner[cells]]  # where the mirror images of the constraints sit
right_title = {"plain": (f"right: free (error {errs['plain (sym)']:.3f}, "
                         f"anti {errs['plain (anti)']:.3f})"),
               "symmetric": f"right: mirrored (error {errs['symmetric']:.3f})",
               "anti-symmetric": f"right: mirrored, reversed ({errs['anti-symmetric']:.3f})"}
panels = []
for out, label in ((plain, "plain"), (sym, "symmetric"), (anti, "anti-symmetric")):
    for sgn, title, marks in (
            (+1, f"{'no symmetry term' if label == 'plain' else label}: left flank",
             [(centers[cells], "magenta", 24)]),
            (-1, right_title[label], [(mirrored, "white", 24)])):
        panels.append({"mesh": out, "field": "design", "title": title, "markers": marks,
                       "camera_position": flank[sgn], "glyphs": True, "n_glyphs": 70,
                       "n_seeds": 50, "line_width": 1.5})
fvfviz.plot_panels(panels, fvfviz.figure_path("fig11_symmetric_design.png"), rows=3,
                   share_clim=True, panel_size=(720, 640))
