"""
Flowing a function along a vector field (paper Fig. 6)
======================================================

The flow ``Φ^t`` of a field V acts on functions as ``f ∘ Φ^t = exp(t D_V) f`` (Lemma 2.5): no
integration of trajectories, one matrix exponential of the N_f × N_f operator.

Claim checked: under the rotation about z on the unit sphere, the flow of f is f rotated by the
angle t (t = π/4, π/2): < 5% L2 error against the rotated function's projection on the N_f = 144
eigenfunctions (the flow itself), < 5% against the rotated function (flow plus truncation).
"""

# %%
import numpy as np

import fvfviz
import fvfviz._bridge
import fvfviz.core.cache
from fvfviz import datasets

mesh = datasets.sphere(5)  # 10k vertices: the flow error is O(h²) per unit time
mesh.cell_data["V"] = np.cross([0.0, 0.0, 1.0], mesh.cell_centers().points)
x = np.asarray(mesh.points)
f = np.exp(-3 * np.sum((x - [1.0, 0.0, 0.3]) ** 2, axis=1))  # a bump
mesh.point_data["f"] = f
times = [np.pi / 4, np.pi / 2]
out = mesh.fvf_flow("f", times, field="V", n_functions=144)  # 144: complete up to l = 11
lb = fvfviz.core.cache.default_cache.lb(fvfviz._bridge.bridge(mesh).tri, 144)
for k, t in enumerate(times):
    c, s = np.cos(t), np.sin(t)
    Rm = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    expected = np.exp(-3 * np.sum((x @ Rm.T - [1.0, 0.0, 0.3]) ** 2, axis=1))  # f(R_t p)
    projected = lb.reconstruct(lb.project(expected))
    got = out[f"fvf_flow_{k}"]
    e_flow = np.linalg.norm(got - projected) / np.linalg.norm(projected)
    e_all = np.linalg.norm(got - expected) / np.linalg.norm(expected)
    print(f"t = {t:.3f}: error vs projected {e_flow:.4f}, vs exact {e_all:.4f}")
    assert e_flow < 0.05 and e_all < 0.05

# %%
fvfviz.plot_panels([
    {"mesh": mesh, "field": "V", "title": "V"},
    {"mesh": mesh, "scalars": "f", "title": "f"},
    {"mesh": out, "scalars": "fvf_flow_0", "title": "t = pi/4", "clim": (0, 1)},
    {"mesh": out, "scalars": "fvf_flow_1", "title": "t = pi/2", "clim": (0, 1)},
], fvfviz.figure_path("fig06_flow.png"), camera_position=[(3, -3, 1.5), (0, 0, 0), (0, 0, 1)])
