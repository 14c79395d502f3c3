"""
The product rule holds in the limit: convergence under refinement (paper Fig. inset)
====================================================================================

The discrete ``D_V`` is linear but, on piecewise-linear functions, only approximately a
derivation: ``e_h = D_V(f g) - (g D_V f + f D_V g)`` is not zero. Section 4.2 shows it falls
under refinement. Here f, g are smooth functions and V a smooth tangent field on three families
of meshes refined uniformly (icospheres, levels 1–6; tori of revolution, 12×6 to 192×96; the
vase, 16×11 to 256×161 vertices). Left: ``‖e_h‖`` (area-weighted L2) against the mean edge
length h. Right: the paper's quantity, ``‖e_h‖₂ / n`` (the plain vector 2-norm over the number
of vertices n, which the paper calls h), against n.

Result: the error falls at every refinement on every family. The fitted log-log slopes (left
legend) are 1.74 (icospheres), 1.85 (tori) and 1.82 (vase): better than first order, not
second. Step by step the tori's and the vase's local slopes rise to 1.99 and 1.93 (second
order in the limit); the icospheres' stays at 1.6–1.8 (1.62, 1.81, 1.80, 1.74, 1.66), which the
icosphere's irregular refinement (its vertex valences and edge lengths do not become uniform)
may explain; h² is dashed for reference. In the paper's quantity the graphs are straight lines
too (slopes −1.37, −1.42, −1.28 against n), as the paper's inset shows; a straight log-log
line is algebraic convergence (a power of n), not the "exponential convergence" its text says.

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


def product_rule_error(m) -> tuple[float, float, int, float]:
    """Product-rule error on mesh ``m``: (mean edge length h, area-weighted L2 norm of e_h,
    number of vertices n, the paper's ``‖e_h‖₂ / n``: the plain vector 2-norm over n)."""
    x = m.vertices
    f, g = x[:, 0] + x[:, 2] ** 2, np.sin(2 * x[:, 1]) + x[:, 0] * x[:, 2]
    c = x[m.faces].mean(axis=1)
    V = dec.tangent_part(m, np.cross([0.3, 1.0, 0.2], c) + np.array([1.0, 0.0, 0.5]))[0]
    D = hat_operator(m, V)
    e = D @ (f * g) - (g * (D @ f) + f * (D @ g))
    h = float(np.linalg.norm(x[m.edges[:, 0]] - x[m.edges[:, 1]], axis=1).mean())
    n = len(x)
    return h, float(np.sqrt(np.sum(dec.vertex_areas(m) * e ** 2))), n, float(np.linalg.norm(e)) / n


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
    "vase": [validate_mesh(*shapes.vase(nu=16 * 2 ** k, nz=10 * 2 ** k + 1)) for k in range(5)],
}
results = {}
for name, meshes in families.items():
    hs, errs, ns, paper = map(np.array, zip(*(product_rule_error(m) for m in meshes), strict=True))
    print(f"{name}: h {np.round(hs, 4)}, error {errs}")
    slope = check(list(hs), list(errs))
    local = np.diff(np.log(errs)) / np.diff(np.log(hs))
    paper_slope = float(np.polyfit(np.log(ns), np.log(paper), 1)[0])
    results[name] = (hs, errs, slope, ns, paper, paper_slope)
    print(f"{name}: log-log slope {slope:.2f} (local {np.round(local, 2)}); the paper's "
          f"||e_h||_2 / n against n: slope {paper_slope:.2f}")

# %%
# Drawn at print size (6.8 in, a journal's text width) at 200 dpi, so 9 pt stays 9 pt in print.
# Left: the error in the area-weighted L2 norm against the mean edge length; right: the paper's
# quantity, the vector 2-norm over the number of vertices n, against n.
plt.rcParams.update({"font.size": 9, "mathtext.fontset": "dejavusans"})
fig, (ax, bx) = plt.subplots(1, 2, figsize=(6.8, 2.6))
styles = ("o-", "s-", "^-")
for (name, r), style in zip(results.items(), styles, strict=True):
    ax.loglog(r[0], r[1], style, ms=4, lw=1.2, label=f"{name}: slope {r[2]:.2f}")
    bx.loglog(r[3], r[4], style, ms=4, lw=1.2, label=f"{name}: slope {r[5]:.2f}".replace("-", "\u2212"))
hs_all = np.concatenate([r[0] for r in results.values()])
ref_h = np.array([hs_all.min(), hs_all.max()])
anchor = min(r[1][-1] / r[0][-1] ** 2 for r in results.values())
ax.loglog(ref_h, 0.3 * anchor * ref_h ** 2, "k--", lw=1, label="$h^2$ (reference)")
ax.set_xlabel("mean edge length $h$")
ax.set_ylabel(r"$\|e_h\|_{L^2}$")
ax.set_title("area-weighted $L^2$ norm", fontsize=9)
ax.set_ylim(top=20.0)  # room for the legend above the data
ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # no overlapping minor labels
ax.set_xticks([0.02, 0.05, 0.1, 0.2, 0.5], labels=["0.02", "0.05", "0.1", "0.2", "0.5"])
bx.set_xlabel("number of vertices $n$")
bx.set_ylabel(r"$\|e_h\|_2\,/\,n$")
bx.set_title("the paper's quantity", fontsize=9)
for axis in (ax, bx):
    axis.tick_params(labelsize=9)
    axis.legend(fontsize=9, loc="upper left" if axis is ax else "lower left", frameon=False,
                handlelength=1.8, borderaxespad=0.2)
    axis.grid(True, which="major", lw=0.3)
fig.tight_layout(pad=0.3, w_pad=1.5)
fig.savefig(fvfviz.figure_path("inset_product_rule.png"), dpi=200)
