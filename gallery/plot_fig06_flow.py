"""
Flowing a function along a vector field (paper Fig. 6)
======================================================

The flow ``Φ^t`` of a field V acts on functions: ``f ∘ Φ^t`` (Lemma 2.5). The paper computes it as
one matrix exponential ``exp(t D_V) f`` of the ``N_f × N_f`` operator. That is exact for a Killing
field resolved by the eigenbasis (a rotation keeps every eigenspace), but for other fields the
flowed function leaves the span of the eigenbasis, and on real meshes the exponential of a
non-Killing field grows without bound (on cat-00 it leaves the range of ``f`` by 4% at
``t = 0.01``). ``method="trace"`` is semi-Lagrangian: every vertex follows its exact flow line of the per-face
field for time ``t`` and takes the interpolated value of ``f`` there, so values only move.
fvfviz's default (``method="auto"``) uses the exponential for approximately Killing fields (when
it stays in range) and the characteristics otherwise.

Rows: the rotation about z on the unit sphere (the paper's Killing case); the non-Killing field
``∇z`` at the long time t = 3, the exact flowed z and the pointwise errors
``e = |z ∘ Φ^t - tanh(t + atanh z)|`` of the two methods on one log colour range (0.01 up to the
largest error, 1.15, so none is above it; errors under 0.01 take its bottom colour); spot's AKVF
moving a bump over its rump (seen from behind and above). Since ``(f ∘ Φ^t)(p) = f(Φ^t(p))``, the
function is pulled back: the bump moves against the arrows.

Claims checked (``check_rotated``, ``check_closed_form``, ``check_moves_values``; the identity
map, a sign-flipped field or values out of range fail them, ``tests/test_gallery_claims.py``):
(1) under the rotation about z on the unit sphere, the flow of a bump is the
bump rotated by the angle t (t = π/4, π/2) within 5% in L2, for both methods (0.1-0.2% and
0.4-0.8%); (2) for the non-Killing field ``∇z``, ``z ∘ Φ^t = tanh(t + atanh z)`` in closed
form: the default is within 1% for t up to 3 (0.3% at t = 3) and stays inside ``[-1, 1]``; the
spectral exponential's error at t = 3 is measured, not checked: 13%, with values up to 2.1
(outside z's range; the flow compresses z towards the pole, beyond the eigenbasis), and
ringing bands over the whole sphere; (3) on the real model spot, along its AKVF, the flowed
bump takes only values of f (a flow moves values, it creates none) while it really moves
(relative change > 30%).
"""

# %%
import warnings

import numpy as np

import fvfviz
from fvfviz import datasets
from fvfviz.core import dec
from fvfviz.core.mesh import validate_mesh


def check_rotated(flowed: np.ndarray, expected: np.ndarray) -> float:
    """Claim: the flowed bump is the rotated bump ``expected`` within 5% (relative L2, per
    vertex). Returns the error."""
    err = float(np.linalg.norm(flowed - expected) / np.linalg.norm(expected))
    assert err < 0.05, f"the flowed function is {err:.3f} (relative L2) from the rotated bump"
    return err


def check_closed_form(flowed: np.ndarray, exact: np.ndarray, w: np.ndarray) -> float:
    """Claim: ``z ∘ Φ^t`` is within 1% (L2, vertex areas ``w``) of ``tanh(t + atanh z)`` and stays
    in ``[-1, 1]``. Returns the error."""
    err = float(np.sqrt((w * (flowed - exact) ** 2).sum() / (w * exact ** 2).sum()))
    assert err < 0.01, f"z o Phi^t is {err:.4f} (relative L2) from tanh(t + atanh z)"
    assert -1 - 1e-12 <= flowed.min() and flowed.max() <= 1 + 1e-12, "z o Phi^t leaves [-1, 1]"
    return err


def check_moves_values(flowed: np.ndarray, f: np.ndarray) -> float:
    """Claim: a flow moves values and creates none: ``f ∘ Φ^t`` takes values in the range of f
    and differs from f by more than 30% (relative L2). Returns that change."""
    moved = float(np.linalg.norm(flowed - f) / np.linalg.norm(f))
    assert f.min() - 1e-9 <= flowed.min() and flowed.max() <= f.max() + 1e-9, (
        f"f o Phi^t spans [{flowed.min():.4f}, {flowed.max():.4f}], f [{f.min():.4f}, {f.max():.4f}]")
    assert moved > 0.3, f"f o Phi^t differs from f by only {moved:.3f}"
    return moved


mesh = datasets.sphere(5)  # 10k vertices
mesh.cell_data["V"] = np.cross([0.0, 0.0, 1.0], mesh.cell_centers().points)
x = np.asarray(mesh.points)
f = np.exp(-3 * np.sum((x - [1.0, 0.0, 0.3]) ** 2, axis=1))  # a bump
mesh.point_data["f"] = f
times = [np.pi / 4, np.pi / 2]
rot_err = []
out = mesh.fvf_flow("f", times, field="V", method="trace")
spec = mesh.fvf_flow("f", times, field="V", method="spectral", n_functions=144, name="spectral")
for k, t in enumerate(times):
    c, s = np.cos(t), np.sin(t)
    Rm = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    expected = np.exp(-3 * np.sum((x @ Rm.T - [1.0, 0.0, 0.3]) ** 2, axis=1))  # f(R_t p)
    e_trace = check_rotated(np.asarray(out[f"fvf_flow_{k}"]), expected)
    e_spec = check_rotated(np.asarray(spec[f"spectral_{k}"]), expected)
    rot_err.append((e_trace, e_spec))
    print(f"rotation, t = {t:.3f}: L2 error trace {e_trace:.4f}, spectral {e_spec:.4f}")

# %%
# A field that is not Killing: V = ∇z, whose flow moves z by dz/dt = 1 - z².
grad = datasets.sphere(4)
z = np.asarray(grad.points[:, 2])
grad.point_data["z"] = z
tri = validate_mesh(np.asarray(grad.points), grad.regular_faces)
grad.cell_data["grad z"] = dec.gradient(tri, z)
w = dec.vertex_areas(tri)
errors = {}
for t in (1.0, 2.0, 3.0):
    exact = np.tanh(t + np.arctanh(np.clip(z, -1 + 1e-15, 1 - 1e-15)))
    tr = grad.fvf_flow("z", t, field="grad z", method="trace")["fvf_flow"]
    with warnings.catch_warnings():  # the spectral flow warns that it leaves the range
        warnings.simplefilter("ignore", fvfviz.FlowAccuracyWarning)
        sp = grad.fvf_flow("z", t, field="grad z", method="spectral")["fvf_flow"]
    e_sp = float(np.sqrt((w * (sp - exact) ** 2).sum() / (w * exact ** 2).sum()))  # printed only
    e_tr = check_closed_form(tr, exact, w)
    errors[t] = (e_tr, e_sp, float(sp.max()))
    print(f"grad z, t = {t}: L2 error trace {e_tr:.4f}, spectral {e_sp:.4f}; "
          f"trace range [{tr.min():.4f}, {tr.max():.4f}], spectral [{sp.min():.4f}, {sp.max():.4f}]")
# the long time, t = 3, is drawn: the exact flowed z and both methods' pointwise errors
grad.point_data["exact"] = exact
grad.point_data["trace error"] = np.abs(tr - exact)
grad.point_data["spectral error"] = np.abs(sp - exact)
# both error maps on one log range from 0.01 (smaller errors take its bottom colour) up to the
# largest error of either method rounded up, so no error is above the range (none saturates)
err_max = float(max(grad["trace error"].max(), grad["spectral error"].max()))
err_clim = (1e-2, float(np.ceil(err_max * 10) / 10))
print(f"grad z, t = 3: largest pointwise error trace {grad['trace error'].max():.4f}, "
      f"spectral {grad['spectral error'].max():.4f}; error colour range {err_clim}")

# %%
# A real model: spot (shipped, CC0) flowed along its first AKVF (only approximately Killing: spot
# has no symmetry that moves points). Whatever the field, f o Phi^t takes values of f only.
with warnings.catch_warnings():  # spot has no exact Killing field: its AKVF is approximate
    warnings.simplefilter("ignore", fvfviz.AKVFQualityWarning)
    spot = datasets.model("spot").fvf_akvf(1)
sx = np.asarray(spot.points)
speed = np.linalg.norm(spot["akvf_0"], axis=1)
top = np.asarray(spot.cell_centers().points)[np.argmax(speed)]  # where the field moves most
t1 = float(0.12 * spot.length / speed.max())  # the bump travels about its own width, then twice
# f o Phi^t(p) = f(Phi^t p): the bump moves against the field. It starts one step downstream of
# the fastest point, so it crosses the rump: left flank (t = 0), top (t1), right flank (2 t1)
path = spot.fvf_streamlines("akvf_0", seeds=top[None], time=t1, direction="forward")
centre = np.asarray(path.points)[np.argmax(np.asarray(path.point_data["time"]))]
spot.point_data["bump"] = np.exp(-((sx - centre) ** 2).sum(1) / 0.05)
spot_times = [t1, 2 * t1]
flowed = spot.fvf_flow("bump", spot_times, field="akvf_0", name="flowed")
lo, hi = float(spot["bump"].min()), float(spot["bump"].max())
for k, t in enumerate(spot_times):
    g = np.asarray(flowed[f"flowed_{k}"])
    moved = check_moves_values(g, np.asarray(spot["bump"]))
    print(f"spot, t = {t}: range [{g.min():.4f}, {g.max():.4f}] within [{lo:.4f}, {hi:.4f}]; "
          f"relative change {moved:.2f}; method {flowed.field_data['flowed_method'][0]}")
# the second row looks at the south cap, where the flow of grad z compresses z's range (at
# t = 3, z o Phi^t < 0 only within 0.1 of the south pole); spot is seen from behind and above
# (head away), so the bump's path over the rump is in view
south_cam = [(2.4, -1.1, -3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
spot_cam = [tuple(np.asarray(spot.center) + 1.7 * spot.length * np.array([-0.35, 0.75, 1.0])),
            tuple(spot.center), (0, 1, 0)]
e_tr3, e_sp3, _ = errors[3.0]
# the AKVF's norm on a linear range from 0: its bar as narrow as the bump panels' (0 to 1), so
# the four spot panels are framed alike (one camera, one zoom, the same free width)
speed_clim = (0.0, float(np.ceil(speed.max() * 10) / 10))

# %%
FLOWED = r"$f \circ \Phi^t$"
ERROR_CMAP = "magma"  # errors in another colour map than values: not read as z o Phi^t
fvfviz.plot_panels([
    {"mesh": mesh, "field": "V", "title": "$V$: rotation about $z$ (Killing)", "arrowheads": True},
    {"mesh": mesh, "scalars": "f", "title": r"$f$;  $(f \circ \Phi^t)(p) = f(\Phi^t(p))$",
     "clim": (0, 1), "bar_title": "$f$"},
    *({"mesh": out, "scalars": f"fvf_flow_{k}", "clim": (0, 1), "bar_title": FLOWED,
       "title": f"$t = {label}$: error {100 * rot_err[k][0]:.1f}% (exp {100 * rot_err[k][1]:.1f}%)"}
      for k, label in enumerate((r"\pi/4", r"\pi/2"))),
    {"mesh": grad, "field": "grad z", "title": r"$V = \nabla z$ (not Killing)", "arrowheads": True,
     "camera_position": south_cam},
    {"mesh": grad, "scalars": "exact", "title": r"exact $z \circ \Phi^t$, $t = 3$", "clim": (-1, 1),
     "bar_title": r"$z \circ \Phi^t$", "camera_position": south_cam},
    *({"mesh": grad, "scalars": f"{name} error", "clim": err_clim, "log_scale": True,
       "cmap": ERROR_CMAP, "bar_title": "$e$", "title": title, "camera_position": south_cam}
      for name, title in (("trace", f"trace: error $e$ = {100 * e_tr3:.1f}%"),
                          ("spectral", rf"$\exp(t D_V)$: error $e$ = {100 * e_sp3:.0f}%"))),
    {"mesh": spot, "field": "akvf_0", "title": "spot: AKVF (nearly Killing)", "arrowheads": True,
     "clim": speed_clim, "log_scale": False, "camera_position": spot_cam},
    {"mesh": spot, "scalars": "bump", "title": "$f$ (moves against $V$)", "clim": (0, 1), "bar_title": "$f$",
     "camera_position": spot_cam},
    *({"mesh": flowed, "scalars": f"flowed_{k}", "clim": (0, 1), "bar_title": FLOWED,
       "title": f"{FLOWED}, $t = {t:.2f}$", "camera_position": spot_cam}
      for k, t in enumerate(spot_times)),
], fvfviz.figure_path("fig06_flow.png"), camera_position=[(3, -3, 1.5), (0, 0, 0), (0, 0, 1)],
   rows=3)
