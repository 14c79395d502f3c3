"""
The product rule holds in the limit: convergence under refinement (paper Fig. inset)
====================================================================================

The discrete ``D_V`` is linear but, on piecewise-linear functions, only approximately a
derivation: ``e_h = D_V(f g) - (g D_V f + f D_V g)`` is not zero. Section 4.2 shows it falls
under refinement. Here f, g are smooth functions and V a smooth tangent field on two families
of meshes refined uniformly (icospheres, levels 1–6, and tori of revolution, 12×6 to 192×96);
``‖e_h‖`` (area-weighted L2) is plotted against the mean edge length h.

Result: the error falls at every refinement on both families. The fitted log-log slopes
(legend) are 1.74 on the icospheres and 1.85 on the tori: better than first order, not second.
Step by step the tori's local slope rises to 1.98 (1.57, 1.83, 1.96, 1.98: second order in
the limit); the icospheres' stays at 1.6–1.8 (1.62, 1.81, 1.80, 1.74, 1.66), which the
icosphere's irregular refinement (its vertex valences and edge lengths do not become uniform)
may explain; h² is dashed for reference.

Claim checked (``check``; a first-order error, or one that stalls, fails it,
``tests/test_gallery_claims.py``): on each family the log-log slope of ``‖e_h‖`` against h is
above 1.5, and the error falls at every refinement.
"""

# %%
import matplotlib

matplotlib.use("Agg")
import itertools

import matplotlib.pyplot as plt
import numpy as np

import fvfviz
from fvfviz.core import dec, hat_operator, shapes, validate_mesh


def product_rule_error(m) -> tuple[float, float]:
    """(mean edge length, area-weighted L2 norm of e_h) on mesh ``m``."""
    x = m.vertices
    f, g = x[:, 0] + x[:, 2] ** 2, np.sin(2 * x[:, 1]) + x[:, 0] * x[:, 2]
    c = x[m.faces].mean(axis=1)
    V = dec.tangent_part(m, np.cross([0.3, 1.0, 0.2], c) + np.array([1.0, 0.0, 0.5]))[0]
    D = hat_operator(m, V)
    e = D @ (f * g) - (g * (D @ f) + f * (D @ g))
    h = float(np.linalg.norm(x[m.edges[:, 0]] - x[m.edges[:, 1]], axis=1).mean())
    return h, float(np.sqrt(np.sum(dec.vertex_areas(m) * e ** 2)))


def check(hs: list, errs: list) -> float:
    """Claim: ``errs`` (‖e_h‖ at mean edge lengths ``hs``, coarse to fine) falls at every
    refinement with a log-log slope above 1.5. Returns the slope."""
    slope = float(np.polyfit(np.log(hs), np.log(errs), 1)[0])
    assert slope > 1.5, f"log-log slope {slope:.2f}"
    assert all(b < a for a, b in itertools.pairwise(errs)), f"the error does not always fall: {errs}"
    return slope


families = {
    "icosphere": [validate_mesh(*shapes.icosphere(level)) for level in range(1, 7)],
    "torus": [validate_mesh(*shapes.torus(12 * 2 ** k, 6 * 2 ** k)) for k in range(5)],
}
results = {}
for name, meshes in families.items():
    hs, errs = map(list, zip(*(product_rule_error(m) for m in meshes), strict=True))
    print(f"{name}: h {np.round(hs, 4)}, error {np.array(errs)}")
    slope = check(hs, errs)
    results[name] = (np.array(hs), np.array(errs), slope)
    print(f"{name}: log-log slope {slope:.2f}")

# %%
# Drawn at print size (3.4 in, a journal column) at 200 dpi, so 9 pt stays 9 pt in print.
plt.rcParams.update({"font.size": 9, "mathtext.fontset": "dejavusans"})
fig, ax = plt.subplots(figsize=(3.4, 2.6))
for (name, (h_fam, e_fam, slope)), style in zip(results.items(), ("o-", "s-"), strict=True):
    ax.loglog(h_fam, e_fam, style, ms=4, lw=1.2, label=f"{name}: slope {slope:.2f}")
hs_all = np.concatenate([r[0] for r in results.values()])
ref_h = np.array([hs_all.min(), hs_all.max()])
anchor = min(r[1][-1] / r[0][-1] ** 2 for r in results.values())
ax.loglog(ref_h, 0.3 * anchor * ref_h ** 2, "k--", lw=1, label="$h^2$ (reference)")
ax.set_xlabel("mean edge length $h$")
ax.set_ylabel(r"product-rule error $\|e_h\|$")
ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # no overlapping minor labels
ax.set_xticks([0.02, 0.05, 0.1, 0.2, 0.5], labels=["0.02", "0.05", "0.1", "0.2", "0.5"])
ax.tick_params(labelsize=9)
ax.legend(fontsize=9, loc="lower right", frameon=False, handlelength=1.8, borderaxespad=0.2)
ax.grid(True, which="major", lw=0.3)
fig.tight_layout(pad=0.3)
fig.savefig(fvfviz.figure_path("inset_product_rule.png"), dpi=200)
