"""
Symmetrizing a function with the kernel of an AKVF (paper Fig. 10)
==================================================================

A function is invariant under the flow of V exactly when ``D_V f = 0``; for an (approximate)
Killing field the numerical kernel of ``D_V`` spans the functions that respect the symmetry.
Projecting an indicator function on it symmetrizes it (Section 5.2).

Claims checked (``check``; the identity in place of the symmetrization, or a function that the
flow moves, fails it, ``tests/test_gallery_claims.py``), against a truth that does not use the
AKVF: the vase is a surface of revolution, so the symmetric part of f is its average over the
circles about the axis (each ring of the mesh is such a circle, evenly sampled; right panel).
sym(f) is within 25% of it in relative L2 (measured 0.18: sym(f) lies in the span of the first
100 Laplace–Beltrami eigenfunctions, so it blurs the ring average's sharp edge, and the numerical
kernel, ``‖D v‖ ≤ 0.02 σ_max``, keeps 12 vectors), at least 4× closer than f itself (1.48; a
random field's kernel would not give ring-invariant functions). And under the flow (t = 2)
sym(f) changes by less than 5%, at least 20 times less than the original.

The panels: the AKVF (arrowheads: its direction of rotation), the indicator f (its own colour
range, 0 to 1), sym(f) and the ring average on one colour range.
"""

# %%
import numpy as np

import fvfviz
from fvfviz import datasets
from fvfviz.core import shapes


def check(sym: np.ndarray, f: np.ndarray, truth: np.ndarray, sym_moved: np.ndarray,
          f_moved: np.ndarray) -> tuple[float, float, float, float]:
    """Claim (per-vertex functions, shape (n_points,); ``truth`` the ring average of ``f``,
    ``*_moved`` after the flow): sym(f) is within 25% of the truth (relative L2) and at least 4×
    closer than f; under the flow it changes by < 5%, at least 20× less than f.
    Returns (change of sym, change of f, error of sym, error of f)."""
    change_sym = float(np.linalg.norm(sym_moved - sym) / np.linalg.norm(sym))
    change_f = float(np.linalg.norm(f_moved - f) / np.linalg.norm(f))
    err_sym = float(np.linalg.norm(sym - truth) / np.linalg.norm(truth))
    err_f = float(np.linalg.norm(f - truth) / np.linalg.norm(truth))
    assert change_sym < 0.05 and change_f > 20 * change_sym, (
        f"change under the flow: sym(f) {change_sym:.4f}, f {change_f:.4f}")
    assert err_sym < 0.25 and err_f > 4 * err_sym, (
        f"error to the ring average: sym(f) {err_sym:.3f}, f {err_f:.3f}")
    return change_sym, change_f, err_sym, err_f


mesh = datasets.vase()
mesh.points = mesh.points @ shapes.random_rotation(8).T
out = mesh.fvf_akvf(1)
axis_pt = np.asarray(out.points)
f = (np.linalg.norm(axis_pt - axis_pt[np.argmax(axis_pt[:, 0])], axis=1) < 0.5).astype(float)
out.point_data["f"] = f
sym = out.fvf_symmetrize("f", field="akvf_0")
print("kernel dimension:", int(sym.field_data["symmetrized_kernel_dim"][0]))
moved_sym = sym.fvf_flow("symmetrized", 2.0, field="akvf_0")["fvf_flow"]
moved_f = sym.fvf_flow("f", 2.0, field="akvf_0")["fvf_flow"]
s = np.asarray(sym["symmetrized"])

# the truth, without the AKVF: f averaged over each ring of the surface of revolution (axis:
# the rotated z axis; each ring of the mesh is a circle about it, evenly sampled)
axis = shapes.random_rotation(8) @ np.array([0.0, 0.0, 1.0])
height = np.round(np.asarray(mesh.points) @ axis, 9)
rings, ring_of = np.unique(height, return_inverse=True)
ring_mean = (np.bincount(ring_of, weights=f) / np.bincount(ring_of))[ring_of]
sym.point_data["ring average"] = ring_mean
change_sym, change_f, err_sym, err_f = check(s, f, ring_mean, np.asarray(moved_sym),
                                             np.asarray(moved_f))
print(f"relative change under the flow: symmetrized {change_sym:.4f}, original {change_f:.3f}")
print(f"{rings.size} rings; relative error to the ring average: sym(f) {err_sym:.3f}, "
      f"f {err_f:.3f}")

# %%
# The vase upright (its axis up, seen from the side where f is), in tall panels it fills.
# sym(f) and the ring average share one colour range; f, an indicator, has its own (0 to 1).
side = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
top = axis_pt[np.argmax(axis_pt[:, 0])] - np.asarray(mesh.center)
side = side if np.dot(side, top) > 0 else -side
upright = [tuple(np.asarray(mesh.center) + 3.0 * mesh.length * side), tuple(mesh.center),
           tuple(axis)]
lo, hi = min(s.min(), ring_mean.min()), max(s.max(), ring_mean.max())
shared = (0.05 * np.floor(lo / 0.05), 0.05 * np.ceil(hi / 0.05))  # round ends, nothing clipped
fvfviz.plot_panels([
    {"mesh": out, "field": "akvf_0", "title": "AKVF $V$", "line_color": "black",
     "line_width": 3.0, "n_seeds": 60, "arrowheads": True},
    {"mesh": sym, "scalars": "f", "title": "$f$", "bar_title": "$f$", "clim": (0.0, 1.0)},
    {"mesh": sym, "scalars": "symmetrized",
     "title": rf"$\mathrm{{sym}}(f)$, rel. error {err_sym:.2f}",
     "bar_title": r"$\mathrm{sym}(f)$", "clim": shared},
    {"mesh": sym, "scalars": "ring average", "title": "truth: ring average",
     "bar_title": "truth", "clim": shared},
], fvfviz.figure_path("fig10_symmetrize.png"), camera_position=upright, panel_size=(560, 1100))
