"""
The product rule holds in the limit: convergence under refinement (paper Fig. inset)
====================================================================================

The discrete ``D_V`` is linear but, on piecewise-linear functions, only approximately a
derivation: ``e_h = D_V(f g) - (g D_V f + f D_V g)`` is not zero. Section 4.2 shows it falls
under refinement. Here f, g are smooth functions and V a smooth tangent field on icospheres of
increasing resolution; ``‖e_h‖`` (area-weighted L2) is plotted against the mean edge length h.

Claim checked: the log-log slope of ``‖e_h‖`` against h is above 1.5 (measured ≈ 2: second
order), and the error falls at every refinement.
"""

# %%
import matplotlib

matplotlib.use("Agg")
import itertools

import matplotlib.pyplot as plt
import numpy as np

import fvfviz
from fvfviz.core import dec, hat_operator, shapes, validate_mesh

hs, errs = [], []
for level in range(1, 7):
    m = validate_mesh(*shapes.icosphere(level))
    x = m.vertices
    f, g = x[:, 0] + x[:, 2] ** 2, np.sin(2 * x[:, 1]) + x[:, 0] * x[:, 2]
    c = x[m.faces].mean(axis=1)
    V = dec.tangent_part(m, np.cross([0.3, 1.0, 0.2], c) + np.array([1.0, 0.0, 0.5]))[0]
    D = hat_operator(m, V)
    e = D @ (f * g) - (g * (D @ f) + f * (D @ g))
    errs.append(float(np.sqrt(np.sum(dec.vertex_areas(m) * e ** 2))))
    hs.append(float(np.linalg.norm(x[m.edges[:, 0]] - x[m.edges[:, 1]], axis=1).mean()))
slope = float(np.polyfit(np.log(hs), np.log(errs), 1)[0])
print("h:", np.round(hs, 4))
print("error:", np.array(errs))
print(f"log-log slope: {slope:.2f}")
assert slope > 1.5 and all(b < a for a, b in itertools.pairwise(errs))

# %%
fig, ax = plt.subplots(figsize=(4, 3))
ax.loglog(hs, errs, "o-", label=f"product-rule error (slope {slope:.2f})")
ax.loglog(hs, errs[-1] * (np.array(hs) / hs[-1]) ** 2, "k--", label="h²")
ax.set_xlabel("mean edge length h")
ax.set_ylabel("‖e_h‖")
ax.legend()
fig.tight_layout()
fig.savefig(fvfviz.figure_path("inset_product_rule.png"), dpi=100)
