"""Baselines the paper compares against: the Killing energy of Ben-Chen, Butscher, Solomon and
Guibas (2010), [BCBSG10] in the paper, whose smallest eigen-1-forms are approximately Killing
fields; :func:`fvfviz.core.algebra.akvf` is compared with it in paper Fig. 9.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from . import dec, lanczos
from ._types import FloatArray
from .eigsolve import shift, smallest_eigenpairs
from .field_basis import fields_from_forms
from .mesh import TriMesh

__all__ = ["IndefiniteEnergyWarning", "killing_baseline"]


class IndefiniteEnergyWarning(UserWarning):
    """The discrete Killing energy of :func:`killing_baseline` has negative eigenvalues."""


def killing_baseline(mesh: TriMesh, n_fields: int = 1) -> tuple[FloatArray, FloatArray]:
    """AKVFs of Ben-Chen et al. 2010: smallest eigen-1-forms of the Killing energy.

    ``E = d1ᵀ ⋆2 d1 + 2 M1 d0 ⋆0⁻¹ d0ᵀ M1 - 2 K̄``, with ``K̄ = (diag(κ) M1 + M1 diag(κ))/2``
    and ``κ`` the Gaussian curvature on each edge, ``(K_i + K_j) / (A_i + A_j)`` from the
    integrated angle defects ``K`` and barycentric areas ``A`` of its two ends (the mean of the
    two pointwise curvatures ``K_i / A_i`` instead reaches 10⁶–10⁷ at the sliver vertices of
    real meshes and makes ``E`` strongly indefinite), against the Whitney mass ``M1`` (positive
    definite on any mesh, unlike the cotan ``⋆1``).

    The smooth energy is ≥ 0. Where the discrete one is not (badly shaped triangles), the
    shift-invert shift is moved below its spectrum and an :class:`IndefiniteEnergyWarning`
    says so: the negative-energy eigenforms are artifacts of the discretization.

    Parameters
    ----------
    mesh : TriMesh
    n_fields : int, default: 1
        How many fields.

    Returns
    -------
    fields : ndarray, shape (n_fields, m, 3)
        Per-face fields (Whitney sharp), unit L2 (face-area inner product).
    energies : ndarray, shape (n_fields,)
        Rayleigh quotients ``ωᵀ E ω / ωᵀ M1 ω`` of the eigen-1-forms, signed: negative where
        the discrete energy is indefinite (then with an :class:`IndefiniteEnergyWarning`), so
        the value reported is the one computed, never clamped.
    """
    M1 = dec.whitney_mass(mesh)
    D0, D1 = dec.d0(mesh), dec.d1(mesh)
    B = M1 @ D0
    area = dec.vertex_areas(mesh)
    defect = dec.angle_defects(mesh)
    e = mesh.edges
    kappa = sp.diags((defect[e[:, 0]] + defect[e[:, 1]]) / (area[e[:, 0]] + area[e[:, 1]]))
    E = D1.T @ dec.hodge2(mesh) @ D1 + 2 * (B @ sp.diags(1 / area) @ B.T) \
        - (kappa @ M1 + M1 @ kappa)
    E = (0.5 * (E + E.T)).tocsr()
    s0 = shift(mesh)  # -4π/area: the scale of the first eigenvalues
    sigma = lanczos.shift_below_spectrum(E, M1, s0)
    evals, forms = smallest_eigenpairs(E, M1, n_fields, sigma=sigma,
                                       what="Killing-energy eigenpairs")
    # the discrete curvature term can dip below 0 by round-off-sized amounts (-8e-5 on an
    # ellipsoid); well below, the energy itself is indefinite on this mesh
    if evals[0] < 1e-3 * s0:
        warnings.warn(f"the discrete Killing energy is indefinite on this mesh (smallest "
                      f"eigenvalue {evals[0]:.3g}, while 4π/area = {-s0:.3g}), from "
                      "the curvature term at badly shaped triangles: the baseline's fields are "
                      "artifacts there. Remesh the surface or use method='fvf'.",
                      IndefiniteEnergyWarning, stacklevel=2)
    fields = fields_from_forms(mesh, forms)
    a = dec.face_areas(mesh)
    norms = np.sqrt(np.einsum("r,krc,krc->k", a, fields, fields))
    return fields / norms[:, None, None], evals
