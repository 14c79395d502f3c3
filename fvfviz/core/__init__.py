"""The numerical core of fvfviz: numpy and scipy only (no pyvista, no vtk), so ParaView's own
Python can run it.

The modules, bottom-up (each imports only those above it):

- :mod:`.mesh` — the validated triangle mesh :class:`TriMesh`; :mod:`.surface` (an input's
  triangles made into one, with the maps back), :mod:`.repair`, :mod:`.shapes`.
- :mod:`.dec` — geometry and discrete exterior calculus (``d0``, ``d1``, Hodge stars, gradients).
- :mod:`.eigsolve` (with :mod:`.lanczos`) — the smallest eigenpairs of a symmetric pencil.
- :mod:`.lb_basis` — Laplace–Beltrami eigenfunctions; :mod:`.harmonic` — harmonic 1-forms;
  :mod:`.field_basis` — bases of tangent vector fields (gradient or Hodge).
- :mod:`.fvf` — the operators of a field: ``D_V`` on hat functions (:func:`hat_operator`),
  ``D^F_V`` per face (:func:`face_operator`), ``D^LB_V`` in the eigenbasis
  (:func:`spectral_operator`, and :func:`spectral_operators` for a whole basis).
- :mod:`.space` — :class:`FVFSpace`: one mesh's bases and basis operators.
- :mod:`.algebra` (Killing fields, brackets, covariant derivative, symmetrization),
  :mod:`.flows`, :mod:`.maps` (functional maps, transport, self-maps), :mod:`.field_design`,
  :mod:`.connection` (fields with exactly the prescribed singularities),
  :mod:`.singularities`, :mod:`.trace` (flow lines), :mod:`.baselines` ([BCBSG10]),
  :mod:`.hodge` (the Helmholtz–Hodge decomposition), :mod:`.topology` (critical points and
  separatrices).
- :mod:`.cache` — :class:`SpaceCache`; :mod:`.metrics` — comparisons of fields.

A new operator goes in :mod:`.fvf`, a new basis beside :mod:`.field_basis`, a new application in
a module of its own above :mod:`.space`.
"""

from . import (
    algebra,
    baselines,
    cache,
    connection,
    dec,
    eigsolve,
    field_basis,
    field_design,
    flows,
    fvf,
    harmonic,
    hodge,
    lanczos,
    lb_basis,
    maps,
    mesh,
    metrics,
    repair,
    shapes,
    singularities,
    space,
    surface,
    topology,
    trace,
)
from .algebra import (
    akvf,
    commutator_residual,
    covariant_derivative,
    lie_bracket,
    min_functions_for,
    symmetrize,
)
from .baselines import IndefiniteEnergyWarning, killing_baseline
from .cache import SpaceCache
from .connection import ConnectionDesign, connection_design
from .dec import (
    cotan_laplacian,
    d0,
    d1,
    divergence,
    face_areas,
    face_normals,
    flat,
    gradient,
    hodge0,
    hodge1,
    hodge2,
    hodge_laplacian_1form,
    vertex_areas,
    whitney_mass,
    whitney_sharp,
)
from .eigsolve import EigenSolverError, SplitEigenspaceWarning, smallest_eigenpairs
from .field_basis import VectorFieldBasis, max_basis_fields, vector_field_basis
from .field_design import default_singularity_radius, design, dirichlet_rows, joint_design
from .flows import flow, flow_hat, flow_trace
from .fvf import (
    NonTangentFieldWarning,
    as_face_field,
    face_operator,
    face_to_vertex_operator,
    hat_operator,
    spectral_operator,
    spectral_operators,
    to_spectral,
)
from .harmonic import harmonic_forms
from .hodge import HodgeDecomposition, hodge_decomposition
from .lb_basis import LBBasis, laplacian_eigenbasis
from .maps import (
    SelfMap,
    TransportResult,
    differential_transport,
    fmap_from_p2p,
    map_quality,
    pushforward_field,
    self_map,
    smooth_map_coordinates,
    transport,
)
from .mesh import MeshValidationError, TriMesh, validate_mesh
from .repair import RepairReport, repair_mesh
from .singularities import VanishingFieldWarning
from .space import FVFSpace
from .surface import Surface, surface_from_triangles

__all__ = [
    "ConnectionDesign",
    "EigenSolverError",
    "FVFSpace",
    "HodgeDecomposition",
    "IndefiniteEnergyWarning",
    "LBBasis",
    "MeshValidationError",
    "NonTangentFieldWarning",
    "RepairReport",
    "SelfMap",
    "SpaceCache",
    "SplitEigenspaceWarning",
    "Surface",
    "TransportResult",
    "TriMesh",
    "VanishingFieldWarning",
    "VectorFieldBasis",
    "akvf",
    "algebra",
    "as_face_field",
    "baselines",
    "cache",
    "commutator_residual",
    "connection",
    "connection_design",
    "cotan_laplacian",
    "covariant_derivative",
    "d0",
    "d1",
    "dec",
    "default_singularity_radius",
    "design",
    "differential_transport",
    "dirichlet_rows",
    "divergence",
    "eigsolve",
    "face_areas",
    "face_normals",
    "face_operator",
    "face_to_vertex_operator",
    "field_basis",
    "field_design",
    "flat",
    "flow",
    "flow_hat",
    "flow_trace",
    "flows",
    "fmap_from_p2p",
    "fvf",
    "gradient",
    "harmonic",
    "harmonic_forms",
    "hat_operator",
    "hodge",
    "hodge0",
    "hodge1",
    "hodge2",
    "hodge_decomposition",
    "hodge_laplacian_1form",
    "joint_design",
    "killing_baseline",
    "lanczos",
    "laplacian_eigenbasis",
    "lb_basis",
    "lie_bracket",
    "map_quality",
    "maps",
    "max_basis_fields",
    "mesh",
    "metrics",
    "min_functions_for",
    "pushforward_field",
    "repair",
    "repair_mesh",
    "self_map",
    "shapes",
    "singularities",
    "smallest_eigenpairs",
    "smooth_map_coordinates",
    "space",
    "spectral_operator",
    "spectral_operators",
    "surface",
    "surface_from_triangles",
    "symmetrize",
    "to_spectral",
    "topology",
    "trace",
    "transport",
    "validate_mesh",
    "vector_field_basis",
    "vertex_areas",
    "whitney_mass",
    "whitney_sharp",
]
