"""
Reconstructing a field from its operator with more basis operators (paper Fig. 8)
=================================================================================

A field is represented by its coefficients on the basis operators; with more basis fields N_D
the reconstruction improves. The test field is a unit direction field with an index-2
singularity (the normalized gradient of the stereographic coordinate x/(1-z) on the sphere,
whose only singularity is a dipole at the north pole): its jump from unit norm to zero at the
singularity is hard to represent exactly, as the paper notes.

Claims checked against the analytic field (``check_errors``, ``check_pole_index``; errors that do
not halve, or a field with index +1 at the pole, fail them, ``tests/test_gallery_claims.py``):
the relative L2 reconstruction error falls as N_D grows (at least halved from the smallest size
to the largest), and every reconstruction has the index-2 singularity at the pole (the indices
within 0.35 of it sum to +2). That index is already 2 at N_D = 6 (measured: two +1 vertices next
to the pole at every N_D, as for the analytic field itself), so "given enough operators" is
tested by the error only, not by the index. Sanity checks, not claims: the errors fall at every
step (the bases are nested) and every reconstruction's indices sum to 2 (Poincaré–Hopf holds for
any field on the sphere).
"""

# %%

import matplotlib

matplotlib.use("Agg")
import itertools

import matplotlib.pyplot as plt
import numpy as np

import fvfviz
from fvfviz import core as fc
from fvfviz import datasets
from fvfviz.core import dec, metrics, shapes


def check_errors(errors: list) -> None:
    """Claim: the reconstruction error at the largest N_D is at most half the smallest's."""
    assert errors[-1] < 0.5 * errors[0], f"relative errors {errors}: not halved"


def check_pole_index(points: np.ndarray, index: np.ndarray, pole: np.ndarray) -> int:
    """Claim: the per-vertex indices within 0.35 of ``pole`` sum to +2. Returns that sum."""
    total = int(index[np.linalg.norm(points - pole, axis=1) < 0.35].sum())
    assert total == 2, f"index {total} within 0.35 of the pole, not 2"
    return total


mesh = datasets.sphere(4)
mesh.points = mesh.points @ shapes.random_rotation(1).T  # no mesh vertex exactly at the pole
tri = fvfviz.core_mesh(mesh).tri
c = tri.vertices[tri.faces].mean(axis=1)
c /= np.linalg.norm(c, axis=1, keepdims=True)
x, z = c[:, 0], c[:, 2]
g = np.stack([1 / (1 - z), 0 * z, x / (1 - z) ** 2], axis=1)  # R³ gradient of x / (1 - z)
V = dec.tangent_part(tri, g)[0]
V /= np.linalg.norm(V, axis=1, keepdims=True)
mesh.cell_data["V"] = V

# basis sizes that end at eigenspaces (the gradients and rotated gradients of the spherical
# harmonics of degree <= 1, 2, 3, 5, 8), so each truncated basis is fixed by the shape alone and
# not by which vectors of a degenerate eigenspace a solver returns
sizes = [6, 16, 30, 70, 160]
space = fc.FVFSpace.build(tri, n_functions=196, n_basis_fields=max(sizes))  # l <= 13: ends at a gap
errors = []
for nd in sizes:
    sub = fc.FVFSpace.from_bases(tri, space.lb, space.basis.truncate(nd))
    rec = sub.field(sub.coefficients(V))
    errors.append(metrics.l2_norm(tri, rec - V) / metrics.l2_norm(tri, V))
    mesh.cell_data[f"N_D = {nd}"] = rec
print("N_D:", sizes)
print("relative error:", np.round(errors, 4))
assert all(b < a for a, b in itertools.pairwise(errors))  # nested bases: a sanity check
check_errors(errors)

# the singularity, a truth of the analytic field: index +2 at the pole, nothing elsewhere
pole = np.array([0.0, 0.0, 1.0])
index_near = {}
for nd in sizes:
    s = mesh.fvf_singularities(f"N_D = {nd}", name="index")
    index_near[nd] = check_pole_index(np.asarray(s.points), np.asarray(s["index"]), pole)
    assert int(s.field_data["index_total"][0]) == 2  # sanity check: Poincaré–Hopf, any field
print("index within 0.35 of the pole:", index_near)

# %%
# The error plot, at the width of one column (3.3 in) and 200 dpi, 9 pt text.
with plt.rc_context({"font.size": 9, "font.family": "DejaVu Serif", "mathtext.fontset": "dejavuserif"}):
    fig, ax = plt.subplots(figsize=(3.3, 2.3))
    ax.plot(sizes, errors, "o-", color="#1f4e9c", ms=5, lw=1.5)
    ax.set_xscale("log")
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.minorticks_off()
    ax.set_xlabel("$N_D$ (basis operators)")
    ax.set_ylabel(r"$\Vert V_{N_D} - V\Vert \,/\, \Vert V\Vert$")
    ax.set_ylim(0, 0.55)
    ax.grid(True, lw=0.3)
    fig.tight_layout(pad=0.3)
    fig.savefig(fvfviz.figure_path("fig08_reconstruction_error.png"), dpi=200)
    plt.close(fig)

# %%
# The field and three reconstructions from above the north pole, on one colour range (the norm;
# V has norm 1). The lines (black over a white halo) follow the direction ``V / |V|``, for one time
# on every panel. The index-2 singular point is one marker (the two +1 vertices the index lands
# on, next to the pole, merged at their mean); any other singular vertex is drawn small by sign.
cam = [(0.0, 0.0, 4.0), (0, 0, 0), (0, 1, 0)]  # look at the north pole
POLE_COLOUR, PLUS_COLOUR, MINUS_COLOUR = "#e41a1c", "white", "#ffff33"


def singular_markers(mesh, name: str) -> list:
    """Markers ``(points, colour, size)`` for the cell field ``name`` of ``mesh``: the singular
    vertices within 0.35 of the pole as one large marker at their mean (on the sphere), the
    others small, white for index +1 and yellow for -1."""
    s = mesh.fvf_singularities(name, name="index")
    ids = np.asarray(s.field_data["index_points"])
    idx = np.asarray(s["index"])[ids]
    pts = np.asarray(s.points)[ids]
    near = np.linalg.norm(pts - pole, axis=1) < 0.35
    centre = pts[near].mean(axis=0)
    out = [(centre[None] / np.linalg.norm(centre), POLE_COLOUR, 30)]
    for sign, colour in ((1, PLUS_COLOUR), (-1, MINUS_COLOUR)):
        if np.any(~near & (idx == sign)):
            out.append((pts[~near & (idx == sign)], colour, 15))
    return out


def direction_lines(mesh, name: str):
    """Flow lines of the unit direction ``V / |V|`` of the cell field ``name``, for one time on
    every panel: the index is a property of the direction, and the lines of the field itself
    shrink to dots where the reconstructions are weak, around the pole."""
    V = np.asarray(mesh[name])
    unit = V / np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-12)
    return fvfviz.streamlines(mesh, unit, n_seeds=140, time=0.3)


shown = [6, 30, 160]
err = dict(zip(sizes, errors, strict=True))
names = ["V"] + [f"N_D = {n}" for n in shown]
marks = {name: singular_markers(mesh, name) for name in names}
path = fvfviz.figure_path("fig08_reconstruction.png")
fvfviz.plot_panels([{"mesh": mesh, "field": name, "streamlines": False, "markers": marks[name],
                     "lines": direction_lines(mesh, name), "lines_width": 3.0,
                     "title": "$V$ (index 2 at the pole)" if name == "V" else
                     f"${name}$: error {err[int(name.split()[-1])]:.2f}"} for name in names],
                   path, camera_position=cam, share_clim=True, rows=2)
key = [("index +2 at the pole (its two adjacent +1 vertices, merged)", POLE_COLOUR, 30)]
others = {m[1] for name in names for m in marks[name][1:]}
if others:
    key += [(label, colour, 15) for label, colour in
            (("other index +1", PLUS_COLOUR), ("other index \u22121", MINUS_COLOUR))
            if colour in others]
else:
    key[0] = (key[0][0] + "; no other singular vertex", POLE_COLOUR, 30)
fvfviz.render.add_key(path, key)
