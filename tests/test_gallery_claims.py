"""The gallery's claim checks can fail: each script's check, run on a sabotaged result (a random
tangent field, a flipped sign, the identity map, a coupling that changes nothing), must raise.

A check is loaded from its script without running the script: only the script's imports and the
named functions are executed (``load``), so the checks take everything they judge as arguments.
Where a correct input is cheap to build, it must pass. Sabotaged fields are built on small
synthetic meshes; where the measurement itself is expensive (Fig. 9's geodesic distortions,
Fig. 12's transported angles) the check is given the numbers a sabotaged result would produce.
"""

from __future__ import annotations

import ast
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial import cKDTree

GALLERY = Path(__file__).resolve().parents[1] / "gallery"


def load(stem: str, *names: str) -> SimpleNamespace:
    """The functions ``names`` of ``gallery/<stem>*.py``, executed with the script's imports
    only (none of its module-level computation runs)."""
    (path,) = GALLERY.glob(f"{stem}*.py")
    tree = ast.parse(path.read_text(), filename=str(path))
    body: list[ast.stmt] = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)
            or (isinstance(n, ast.FunctionDef) and n.name in names)]
    found = {n.name for n in body if isinstance(n, ast.FunctionDef)}
    assert found == set(names), f"{path.name} defines no {sorted(set(names) - found)}"
    namespace: dict = {"__name__": f"gallery_{stem}"}
    exec(compile(ast.Module(body=body, type_ignores=[]), str(path), "exec"), namespace)
    return SimpleNamespace(**{n: namespace[n] for n in names})


def test_every_claim_check_is_sabotaged_here() -> None:
    """Every gallery script has claim checks (functions named ``check*``), and every one of them
    is loaded by a test of this file."""
    import re

    loaded: dict[str, set[str]] = {}
    for stem, names in re.findall(r'load\("(plot_\w+)",((?:\s*"\w+",?)+)\)', Path(__file__).read_text()):
        loaded.setdefault(stem, set()).update(re.findall(r'"(\w+)"', names))
    for script in sorted(GALLERY.glob("plot_*.py")):
        checks = {n.name for n in ast.parse(script.read_text()).body
                  if isinstance(n, ast.FunctionDef) and n.name.startswith("check")}
        stem = next((s for s in loaded if script.stem.startswith(s)), None)
        assert checks, f"{script.name} has no claim check function"
        assert stem is not None and checks <= loaded[stem], (
            f"{script.name}: {sorted(checks - loaded.get(stem or '', set()))} not tested here")


def tri_of(mesh):
    import fvfviz

    return fvfviz.core_mesh(mesh).tri


def centroids(tri) -> np.ndarray:
    return tri.vertices[tri.faces].mean(axis=1)


def random_tangent(tri, seed: int = 0) -> np.ndarray:
    from fvfviz.core import dec

    return dec.tangent_part(tri, np.random.default_rng(seed).normal(size=(tri.n_faces, 3)))[0]


def rotation_about(tri, axis) -> np.ndarray:
    from fvfviz.core import dec

    return dec.tangent_part(tri, np.cross(np.asarray(axis, float), centroids(tri)))[0]


@pytest.fixture(scope="module")
def sphere():
    from fvfviz import datasets

    return datasets.sphere(3)


# Fig. 1 -------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def lobes():
    """The script's three-lobed surface (vertex set invariant under S1, S2, S3), its core mesh,
    and the face images and matrices of the three maps."""
    import pyvista as pv

    from fvfviz.core import shapes

    g = load("plot_fig01", "matrix")
    t = np.linspace(0, np.pi, 41)
    v, f = shapes.revolution(np.sin(t), -0.7 * np.cos(t), nu=60)
    theta = np.arctan2(v[:, 1], v[:, 0])
    v[:, :2] *= (1 + 0.25 * np.cos(3 * theta))[:, None]
    mesh = pv.PolyData.from_regular_faces(v, f.tolist())
    tri = tri_of(mesh)
    specs = {"S1": {"rotation": [0, 0, 1], "angle": 2 * np.pi / 3},
             "S2": {"reflection": [0, 1, 0]}, "S3": {"reflection": [0, 0, 1]}}
    c = centroids(tri)
    dS = {m: g.matrix(s) for m, s in specs.items()}
    image = {m: cKDTree(c).query(c @ A.T)[1] for m, A in dS.items()}
    return tri, image, dS


def fig01_table(fields: dict, image: dict, dS: dict) -> dict:
    g = load("plot_fig01", "pointwise")
    return {d: {m: float(np.sqrt((g.pointwise(V, image[m], dS[m]) ** 2).mean())) for m in dS}
            for d, V in fields.items()}


def test_fig01_passes_fields_with_exactly_the_imposed_symmetries(lobes) -> None:
    from fvfviz.core import dec

    tri, image, dS = lobes
    x, y, z = tri.vertices.T
    f = {"S1": (3 * x ** 2 * y - y ** 3) * (1 + z),  # r³ sin 3θ: odd under S2; (1 + z): no S3
         "S1+S2": (x ** 3 - 3 * x * y ** 2) * (1 + z),  # r³ cos 3θ: even under S2
         "S1+S2+S3": (x ** 3 - 3 * x * y ** 2) * (1 + z ** 2)}
    table = fig01_table({d: dec.gradient(tri, v) for d, v in f.items()}, image, dS)
    load("plot_fig01", "check").check(table, "gradients of invariant functions", 0.2, 0.5)


def test_fig01_fails_a_random_field(lobes) -> None:
    tri, image, dS = lobes
    V = random_tangent(tri)
    table = fig01_table({"S1": V, "S1+S2": V, "S1+S2+S3": V}, image, dS)
    with pytest.raises(AssertionError):
        load("plot_fig01", "check").check(table, "random", 0.2, 0.5)


def test_fig01_fails_a_design_that_ignores_a_map(lobes) -> None:
    """The S1-only field in every row: S2 and S3 are asked for and broken."""
    from fvfviz.core import dec

    tri, image, dS = lobes
    x, y, z = tri.vertices.T
    V = dec.gradient(tri, (3 * x ** 2 * y - y ** 3) * (1 + z))
    table = fig01_table({"S1": V, "S1+S2": V, "S1+S2+S3": V}, image, dS)
    with pytest.raises(AssertionError):
        load("plot_fig01", "check").check(table, "S1 only", 0.2, 0.5)


# Fig. 2 -------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fig02_sphere():
    from fvfviz import datasets

    tri = tri_of(datasets.sphere(4))
    x, _, z = tri.vertices.T
    return tri, x + 0.5 * z ** 2, rotation_about(tri, [0, 0, 1])


def test_fig02_closed_form(fig02_sphere) -> None:
    from fvfviz.core import hat_operator

    tri, f, V = fig02_sphere
    g = load("plot_fig02", "check_closed_form")
    y = tri.vertices[:, 1]
    g.check_closed_form(hat_operator(tri, V) @ f, y)
    with pytest.raises(AssertionError):  # the rotation the other way: D_V f = +y
        g.check_closed_form(hat_operator(tri, -V) @ f, y)
    with pytest.raises(AssertionError):
        g.check_closed_form(hat_operator(tri, random_tangent(tri)) @ f, y)


def test_fig02_vanishes_only_where_the_field_is_orthogonal(fig02_sphere) -> None:
    """At (0.6, 0, 0.8) the rotation is orthogonal to ∇f; the field turned by 90° (N × V) is not."""
    from fvfviz.core import dec, hat_operator

    tri, f, V = fig02_sphere
    g = load("plot_fig02", "check_vanishes")
    mark = int(np.argmin(np.linalg.norm(tri.vertices - [0.6, 0.0, 0.8], axis=1)))
    g.check_vanishes(hat_operator(tri, V) @ f, mark)
    turned = np.cross(dec.face_normals(tri), V)
    with pytest.raises(AssertionError):
        g.check_vanishes(hat_operator(tri, turned) @ f, mark)


# Fig. 3 -------------------------------------------------------------------------------------

def test_fig03_brackets() -> None:
    from fvfviz import datasets
    from fvfviz.core import dec

    tri = tri_of(datasets.torus(32, 16))
    c = centroids(tri)
    u = np.arctan2(c[:, 1], c[:, 0])
    w = np.arctan2(c[:, 2], np.hypot(c[:, 0], c[:, 1]) - 1.0)
    V1 = rotation_about(tri, [0, 0, 1])
    V2 = dec.tangent_part(tri, 0.4 * np.stack([-np.sin(w) * np.cos(u), -np.sin(w) * np.sin(u),
                                               np.cos(w)], 1))[0]
    closed = (-0.5 * np.sin(u))[:, None] * V2
    g = load("plot_fig03", "check_brackets", "check_order")
    g.check_brackets(tri, 1e-4 * V1, closed, closed)
    with pytest.raises(AssertionError):  # the sign of the bracket flipped
        g.check_brackets(tri, 1e-4 * V1, -closed, closed)
    with pytest.raises(AssertionError):  # a pair that does not commute
        g.check_brackets(tri, closed, closed, closed)
    with pytest.raises(AssertionError):
        g.check_brackets(tri, 1e-4 * V1, random_tangent(tri), closed)
    g.check_order(5.0e-3, 1.3e-3, 7.5e-4)  # measured
    with pytest.raises(AssertionError):  # first order
        g.check_order(4e-3, 2e-3, 1.5e-3)
    with pytest.raises(AssertionError):  # no convergence
        g.check_order(5e-3, 5e-3, 5e-3)


# Fig. 4 -------------------------------------------------------------------------------------

def test_fig04_rotations_pass_random_fields_fail(sphere) -> None:
    from fvfviz.core import shapes

    tri = tri_of(sphere)
    g = load("plot_fig04", "check")
    axes = shapes.random_rotation(3)  # any basis of the rotations
    F = np.stack([rotation_about(tri, a) for a in axes])
    res = np.array([1e-3, 1e-3, 1e-3, 1.0])
    g.check(tri, F, res, F[2])
    with pytest.raises(AssertionError):
        g.check(tri, np.stack([random_tangent(tri, k) for k in range(3)]), res, F[2])
    with pytest.raises(AssertionError):  # the bracket not the third field
        g.check(tri, F, res, F[0])
    with pytest.raises(AssertionError):  # no gap to the fourth residual
        g.check(tri, F, np.array([1e-3, 1e-3, 1e-3, 2e-3]), F[2])


# Fig. 5 -------------------------------------------------------------------------------------

def test_fig05_transport(sphere) -> None:
    from fvfviz.core import dec

    tri = tri_of(sphere)
    a = dec.face_areas(tri)
    truth = rotation_about(tri, [0.2, 0.3, 1.0])
    scale = np.linalg.norm(truth, axis=1).mean()
    near = truth + 0.1 * random_tangent(tri, 1) * scale
    far = 1.4 * truth + 0.5 * random_tangent(tri, 2) * scale
    untransported = rotation_about(tri, [0.2, 1.0, 0.3])  # another field: the identity map's
    g = load("plot_fig05", "check", "cosine_and_ratio", "relative_error")
    g.check(a, near, far, untransported, truth)
    for functional in (-near, random_tangent(tri, 3), 2.0 * near):
        with pytest.raises(AssertionError):
            g.check(a, functional, far, untransported, truth)
    with pytest.raises(AssertionError):  # the baseline as good as the functional transport
        g.check(a, near, near, untransported, truth)
    with pytest.raises(AssertionError):  # no better than leaving the field where it was
        g.check(a, near, far, truth + 0.12 * random_tangent(tri, 4) * scale, truth)


def test_fig05_truth_is_the_push_forward_and_the_identity_fails(sphere) -> None:
    """The script's truth ``push(jacobian(x), n, V)`` is the differential of ``deform`` (a finite
    difference along V); the untransported field (the identity map) fails the check."""
    import pyvista as pv

    g = load("plot_fig05", "stretch", "bend", "deform", "jacobian", "push", "check",
             "cosine_and_ratio", "relative_error")
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.6, 0.6, size=(200, 3))
    V = rng.normal(size=(200, 3))
    fd = (g.deform(x + 1e-6 * V) - g.deform(x - 1e-6 * V)) / 2e-6
    J = g.jacobian(x)
    assert np.abs(np.einsum("nij,nj->ni", J, V) - fd).max() < 1e-6
    assert np.abs(np.einsum("nij,nj->ni", np.broadcast_to(np.eye(3), J.shape), V) - fd).max() > 0.1
    tri = tri_of(sphere)
    v = 0.6 * tri.vertices  # spot's size
    target = pv.PolyData.from_regular_faces(g.deform(v), tri.faces)
    n = np.asarray(target.cell_normals, float)
    V1 = rotation_about(tri, [0.2, 0.3, 1.0])
    truth = g.push(g.jacobian(v[tri.faces].mean(axis=1)), n, V1)
    assert np.abs(np.einsum("ij,ij->i", truth, n)).max() < 1e-6  # tangent to the target
    a = np.asarray(target.compute_cell_sizes(length=False, volume=False)["Area"])
    far = 1.4 * truth + 0.5 * random_tangent(tri, 2) * np.linalg.norm(truth, axis=1).mean()
    identity = V1 - np.einsum("ij,ij->i", V1, n)[:, None] * n  # not transported at all
    g.check(a, truth, far, identity, truth)
    with pytest.raises(AssertionError):
        g.check(a, identity, far, identity, truth)


# Fig. 6 -------------------------------------------------------------------------------------

def test_fig06_flow_checks(sphere) -> None:
    from fvfviz.core import dec

    g = load("plot_fig06", "check_rotated", "check_closed_form", "check_moves_values")
    x = np.asarray(sphere.points)

    def bump(p):
        return np.exp(-3 * np.sum((p - [1.0, 0.0, 0.3]) ** 2, axis=1))

    def rotated(t):
        c, s = np.cos(t), np.sin(t)
        return bump(x @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T)

    f, t = bump(x), np.pi / 2
    g.check_rotated(rotated(t), rotated(t))
    for wrong in (f, rotated(-t)):  # the identity map; the rotation the other way
        with pytest.raises(AssertionError):
            g.check_rotated(wrong, rotated(t))
    g.check_moves_values(rotated(t), f)
    with pytest.raises(AssertionError):  # the identity map moves nothing
        g.check_moves_values(f, f)
    with pytest.raises(AssertionError):  # values out of f's range
        g.check_moves_values(1.1 * rotated(t), f)

    tri = tri_of(sphere)
    z = tri.vertices[:, 2]
    w = dec.vertex_areas(tri)
    zc = np.clip(z, -1 + 1e-15, 1 - 1e-15)
    g.check_closed_form(np.tanh(1.0 + np.arctanh(zc)), np.tanh(1.0 + np.arctanh(zc)), w)
    for wrong in (z, np.tanh(-1.0 + np.arctanh(zc))):  # the identity; the flow of -∇z
        with pytest.raises(AssertionError):
            g.check_closed_form(wrong, np.tanh(1.0 + np.arctanh(zc)), w)


# Fig. 7 -------------------------------------------------------------------------------------

def test_fig07_direction() -> None:
    g = load("plot_fig07", "check_direction")
    rng = np.random.default_rng(0)
    want = np.array([0.3, -0.2, 1.0])
    near = want + 0.1 * rng.normal(size=(20, 3))
    g.check_direction(want, want, near, np.tile(want, (20, 1)))
    with pytest.raises(AssertionError):  # sign-flipped field
        g.check_direction(-want, want, -near, np.tile(want, (20, 1)))
    with pytest.raises(AssertionError):  # right at the constraint, random around it
        g.check_direction(want, want, rng.normal(size=(20, 3)), np.tile(want, (20, 1)))


def test_fig07_prescribed_singularities(sphere) -> None:
    """∇x has its source at -x and its sink at +x (and no other singular vertex): it passes.
    Sabotaged: -∇x (the sign flipped: the kinds swap), the rotation about x (the same indices
    at the same vertices, but vortices), the rotation about z (its singularities at the poles)
    and a random tangent field fail."""
    from fvfviz.core import dec

    g = load("plot_fig07", "check_prescribed")
    tri = tri_of(sphere)
    x = tri.vertices
    where = [int(np.argmin(x[:, 0])), int(np.argmax(x[:, 0]))]
    kinds = ["source", "sink"]
    rng = np.random.default_rng(0)
    grad = dec.gradient(tri, x[:, 0])
    fields = (("gradient", grad, True), ("flipped", -grad, False),
              ("rotation about x", rotation_about(tri, [1, 0, 0]), False),
              ("rotation about z", rotation_about(tri, [0, 0, 1]), False),
              ("random", dec.tangent_part(tri, rng.normal(size=(tri.n_faces, 3)))[0], False))
    for name, V, ok in fields:
        m = sphere.copy()
        m.cell_data["V"] = V
        s = m.fvf_singularities("V")
        args = (x, dec.face_normals(tri), tri.faces, np.asarray(V),
                np.asarray(s["singularity_index"]), where, kinds)
        if ok:
            g.check_prescribed(*args)
        else:
            with pytest.raises(AssertionError):
                g.check_prescribed(*args)
            print(name, "fails the claim")


# Fig. 8 -------------------------------------------------------------------------------------

def test_fig08_errors_must_halve() -> None:
    g = load("plot_fig08", "check_errors")
    g.check_errors([0.6, 0.4, 0.3, 0.25, 0.2])
    with pytest.raises(AssertionError):
        g.check_errors([0.6, 0.58, 0.55, 0.5, 0.45])


def test_fig08_pole_index(sphere) -> None:
    """The script's analytic field has index 2 at the pole; the rotation about it has 1."""
    from fvfviz.core import dec, shapes

    g = load("plot_fig08", "check_pole_index")
    m = sphere.copy()
    m.points = m.points @ shapes.random_rotation(1).T
    tri = tri_of(m)
    c = centroids(tri)
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    x, z = c[:, 0], c[:, 2]
    V = dec.tangent_part(tri, np.stack([1 / (1 - z), 0 * z, x / (1 - z) ** 2], axis=1))[0]
    m.cell_data["V"] = V / np.linalg.norm(V, axis=1, keepdims=True)
    m.cell_data["R"] = rotation_about(tri, [0, 0, 1])
    pole = np.array([0.0, 0.0, 1.0])
    s = m.fvf_singularities("V", name="index")
    g.check_pole_index(np.asarray(s.points), np.asarray(s["index"]), pole)
    s = m.fvf_singularities("R", name="index")
    with pytest.raises(AssertionError):
        g.check_pole_index(np.asarray(s.points), np.asarray(s["index"]), pole)


# Fig. 9 -------------------------------------------------------------------------------------

def fig09_rows() -> dict:
    """The table the script measures (mean edge lengths)."""
    return {"vase": {"fvf": 0.20, "base": 0.06, "control": 1.51, "cos": 0.999,
                     "indefinite": False, "floor": 0.064, "cos_exact": (0.9984, 0.9999)},
            "spot": {"fvf": 1.81, "base": 2.28, "control": 3.77, "cos": 0.922, "indefinite": False},
            "spheroid": {"fvf": 0.39, "base": 0.27, "control": 3.93, "cos": 0.999,
                         "indefinite": False},
            "spot, jittered": {"fvf": 2.41, "base": 0.43, "control": 2.97, "cos": 0.002,
                               "indefinite": True}}


@pytest.mark.parametrize("sabotage", ["control as the AKVF", "random baseline",
                                      "vase not the rotation", "warning not raised",
                                      "artifact agrees", "distortions differ"])
def test_fig09(sabotage: str) -> None:
    g = load("plot_fig09", "check")
    g.check(fig09_rows())
    rows = fig09_rows()
    if sabotage == "control as the AKVF":
        rows["spot"]["fvf"] = rows["spot"]["control"]
    elif sabotage == "random baseline":  # a sound energy, an unrelated field
        rows["spheroid"]["cos"] = 0.02
    elif sabotage == "vase not the rotation":
        rows["vase"]["cos_exact"] = (0.4, 0.9999)
    elif sabotage == "warning not raised":
        rows["spot, jittered"]["indefinite"] = False
    elif sabotage == "artifact agrees":  # an indefinite energy whose field is the FVF one
        rows["spot, jittered"]["cos"] = 0.95
    else:  # a sound baseline that distorts far more than the FVF AKVF
        rows["spot"]["base"] = 6.0
    with pytest.raises(AssertionError):
        g.check(rows)


# Fig. 10 ------------------------------------------------------------------------------------

def test_fig10_symmetrize() -> None:
    """Ring-invariant truth on a grid of rings x angles; f is not invariant."""
    g = load("plot_fig10", "check")
    height, angle = np.meshgrid(np.linspace(0, 1, 30), np.linspace(0, 2 * np.pi, 40, endpoint=False),
                                indexing="ij")
    truth = (0.2 + height ** 2).ravel()
    f = truth + (np.cos(angle) * np.sin(3 * height)).ravel()
    sym = truth + 0.01 * np.sin(7 * height).ravel()

    def flow(v):  # a rotation by 5 angle steps moves every ring's values
        return v.reshape(height.shape)[:, np.r_[5:40, 0:5]].ravel()

    g.check(sym, f, truth, flow(sym), flow(f))
    with pytest.raises(AssertionError):  # the identity in place of the symmetrization
        g.check(f, f, truth, flow(f), flow(f))
    with pytest.raises(AssertionError):  # symmetric to the eye, but the flow moves it
        g.check(sym, f, truth, sym + 0.1 * np.cos(angle).ravel(), flow(f))


# Fig. 11 ------------------------------------------------------------------------------------

def test_fig11_symmetrized_random_field_opposing_the_constraints_fails(sphere) -> None:
    """The issue's counter-example: a random field, symmetrized, with the constraints it opposes
    (cosine -1) passes the symmetry errors and must fail the constraints."""
    g = load("plot_fig11", "check", "symmetry_error")
    tri = tri_of(sphere)
    c = centroids(tri)
    mirror = np.diag([-1.0, 1.0, 1.0])
    partner = cKDTree(c).query(c @ mirror.T)[1]
    P = random_tangent(tri)
    sym = 0.5 * (P + P[partner] @ mirror.T)
    anti = 0.5 * (P - P[partner] @ mirror.T)
    cells = np.flatnonzero(c[:, 0] > 0.3)[:6]
    assert g.symmetry_error(sym, partner, mirror, 1.0) < 1e-9  # the mirror is exact here
    # the symmetry errors pass, the constraints fail
    with pytest.raises(AssertionError, match="does not follow the constraints"):
        g.check(P, sym, anti, partner, mirror, cells, -sym[cells])
    with pytest.raises(AssertionError):  # the plain design as the symmetric one
        g.check(P, P, anti, partner, mirror, cells, P[cells])
    # a sign flip: the symmetric field given as the anti-symmetric one fails the symmetry error
    # (the message is the errors' dict, not the constraints' message)
    with pytest.raises(AssertionError, match=r"^\{'plain"):
        g.check(P, sym, sym, partner, mirror, cells, sym[cells])


# Fig. 12 ------------------------------------------------------------------------------------

def test_fig12_follows(sphere) -> None:
    g = load("plot_fig12", "check_follows")
    tri = tri_of(sphere)
    G = rotation_about(tri, [0.3, 0.1, 1.0])
    cells = np.arange(0, tri.n_faces, 97)
    g.check_follows(G + 0.05 * random_tangent(tri), G, cells)
    for wrong in (-G, random_tangent(tri, 4)):
        with pytest.raises(AssertionError):
            g.check_follows(wrong, G, cells)


def test_fig12_coupling() -> None:
    """The script's measured mean angles (degrees) between dT(V1), by the exact map, and V2."""
    g = load("plot_fig12", "check_coupling")
    measured = {"own constraints, uncoupled": 70.5, "separate, noisy transfer": 32.8,
                "joint (coupled)": 9.1, "separate, exact transfer": 9.8}
    g.check_coupling(measured)
    with pytest.raises(AssertionError):  # a coupling that changes nothing
        g.check_coupling(dict(measured, **{"joint (coupled)": 70.5}))
    with pytest.raises(AssertionError):  # joint no better than separate with noisy constraints
        g.check_coupling(dict(measured, **{"joint (coupled)": 30.0}))
    with pytest.raises(AssertionError):  # a coupling with the wrong sign or map: joint disagrees
        g.check_coupling(dict(measured, **{"joint (coupled)": 120.0}))


def test_fig12_singular_points() -> None:
    g = load("plot_fig12", "check_singular_points")
    gap = {"own constraints, uncoupled": 4.2, "separate, noisy transfer": 2.9,
           "joint (coupled)": 0.9}
    g.check_singular_points(gap)
    with pytest.raises(AssertionError):  # the joint design's singular points no more consistent
        g.check_singular_points(dict(gap, **{"joint (coupled)": 4.2}))


def test_fig12_push_forward_is_the_deformations_differential() -> None:
    """The evaluation's truth: ``push(jacobian(x), n, V)`` is the differential of ``nod`` (a
    finite difference along V), tangent to the deformed surface; a flipped or identity
    Jacobian is not."""
    g = load("plot_fig12", "nod", "jacobian", "nod_angle", "rotation_x", "smoothstep", "push")
    rng = np.random.default_rng(0)
    x = rng.uniform([-0.4, -0.2, -0.6], [0.4, 0.9, 0.3], size=(200, 3))
    V = rng.normal(size=(200, 3))
    fd = (g.nod(x + 1e-6 * V) - g.nod(x - 1e-6 * V)) / 2e-6
    J = g.jacobian(x)
    assert np.abs(np.einsum("nij,nj->ni", J, V) - fd).max() < 1e-6
    moved = np.linalg.norm(g.nod(x) - x, axis=1)
    assert moved.max() > 0.1 and moved.min() < 1e-12  # the head moves, the body stays
    n = np.cross(fd, rng.normal(size=(200, 3)))
    n /= np.linalg.norm(n, axis=1)[:, None]
    W = g.push(J, n, V)
    assert np.abs(np.einsum("ij,ij->i", W, n)).max() < 1e-12
    for wrong in (-J, np.broadcast_to(np.eye(3), J.shape)):
        assert np.abs(np.einsum("nij,nj->ni", wrong, V) - fd).max() > 1e-2


# inset --------------------------------------------------------------------------------------

def test_inset_slope() -> None:
    g = load("plot_inset", "check")
    hs = [0.4, 0.2, 0.1, 0.05, 0.025]
    g.check(hs, [h ** 2 for h in hs])
    with pytest.raises(AssertionError):  # first order
        g.check(hs, list(hs))
    with pytest.raises(AssertionError):  # second order, then a stall
        g.check(hs, [0.16, 0.04, 0.01, 0.0025, 0.0026])


# topology -----------------------------------------------------------------------------------

def test_topology_checks() -> None:
    from fvfviz import datasets
    from fvfviz.core.topology import KINDS

    g = load("plot_topology", "check_separatrices", "check_akvf_kinds", "check_designed",
             "check_hodge")
    k = {name: KINDS.index(name) for name in KINDS}
    g.check_separatrices(np.array([k["sink"], k["source"]]), np.array([1, -1]))
    with pytest.raises(AssertionError):  # an unstable separatrix running into a source
        g.check_separatrices(np.array([k["source"]]), np.array([1]))

    akvf = np.array([k["center"], k["center"], k["saddle"], k["saddle"]])
    g.check_akvf_kinds(akvf)
    with pytest.raises(AssertionError):  # the designed field's kinds (a source, a sink)
        g.check_akvf_kinds(np.array([k["source"], k["sink"], k["saddle"], k["center"]]))

    pts = np.eye(3)
    asked = [(pts[0], "source"), (pts[1], "sink"), (pts[2], "saddle")]
    g.check_designed(pts, np.array([k["source"], k["sink"], k["saddle"]]), asked, 10.0)
    with pytest.raises(AssertionError):  # the sign flipped: source and sink swap
        g.check_designed(pts, np.array([k["sink"], k["source"], k["saddle"]]), asked, 10.0)

    torus = datasets.torus(24, 12)
    c = np.asarray(torus.cell_centers().points)
    theta = np.column_stack([-c[:, 1], c[:, 0], np.zeros(len(c))]) / (c[:, :1] ** 2
                                                                      + c[:, 1:2] ** 2)
    shares = np.array([0.4, 0.3, 0.3])
    g.check_hodge(shares, theta, theta)
    with pytest.raises(AssertionError):
        g.check_hodge(shares, random_tangent(tri_of(torus)), theta)
    with pytest.raises(AssertionError):  # one part missing
        g.check_hodge(np.array([0.7, 0.3, 0.0]), theta, theta)
