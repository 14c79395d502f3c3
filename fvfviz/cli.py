"""The ``fvfviz`` command line: ``fvfviz akvf MESH -o out.vtp --png fig.png`` and friends.

Every subcommand reads any mesh PyVista reads (OBJ, PLY, OFF, STL, VTP, VTK; ``default`` is the
embedded vase), prints progress to stderr, exits 0 on success and 2 with a one-line message on
bad input.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ._extras import MissingExtraError
from ._progress import Progress
from .core import EigenSolverError

EXIT_BAD_INPUT = 2
#: Exit status of ``fvfviz batch`` when some meshes failed (the others are done).
EXIT_SOME_FAILED = 1
#: Exit status after Ctrl-C (128 + SIGINT, as shells report it).
EXIT_INTERRUPTED = 130


def _load(path: str, args: argparse.Namespace | None = None) -> Any:
    from . import datasets

    mesh = datasets.load(path)
    if args is not None and getattr(args, "repair", None) is not None:
        from .filters import repair

        mesh = repair(mesh, merge_tolerance=args.repair)
    return mesh


def _add_field_outputs(p: argparse.ArgumentParser, field: str) -> None:
    p.add_argument("-o", "--output", help=f"write the mesh with {field} (.vtp)")
    p.add_argument("--png", help=f"render {field} to this PNG")
    _add_render_args(p)


def _add_mesh_arg(p: argparse.ArgumentParser, *, repair: bool = True) -> None:
    p.add_argument("mesh", help="mesh file (OBJ, PLY, OFF, STL, VTP, VTK, ...) or 'default' for "
                                "the embedded vase")
    if not repair:
        return
    p.add_argument("--repair", nargs="?", type=float, const=1e-9, default=None,
                   metavar="TOL",
                   help="repair the mesh first (fvf_repair: merge vertices closer than TOL x the "
                        "bounding-box diagonal, default 1e-9; drop degenerate and non-manifold "
                        "faces; orient)")


def _add_basis_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n-functions", type=int, default=100, metavar="N_F",
                   help="Laplace-Beltrami eigenfunctions N_f (default: 100)")
    p.add_argument("--n-basis-fields", type=int, default=100, metavar="N_D",
                   help="basis vector fields N_D (default: 100)")
    p.add_argument("--basis", choices=("gradient", "hodge"), default="gradient",
                   help="vector-field basis: gradients of LB eigenfunctions plus harmonic fields "
                        "(fast, default) or 1-form Hodge eigenfields (the paper's)")


def _add_cache_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cache-dir", metavar="DIR", default=os.environ.get("FVFVIZ_CACHE_DIR"),
                   help="keep the Laplace-Beltrami bases in DIR across runs (default: "
                        "$FVFVIZ_CACHE_DIR, else none)")


def _cache_kw(args: argparse.Namespace) -> dict[str, Any]:
    return {"cache": args.cache_dir} if getattr(args, "cache_dir", None) else {}


def _space_kw(args: argparse.Namespace) -> dict[str, Any]:
    """The filter options of ``_add_basis_args`` and ``_add_cache_arg``, plus progress bars."""
    return {"n_functions": args.n_functions, "n_basis_fields": args.n_basis_fields,
            "basis": args.basis, "progress_bar": not args.quiet, **_cache_kw(args)}


def _add_render_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seeds", type=int, default=150, help="number of flow lines (default: 150)")
    p.add_argument("--time", type=float, default=None,
                   help="flow-line time (default: 10%% of the bounding-box diagonal at median speed)")
    p.add_argument("--glyphs", action="store_true", help="draw arrows too")
    p.add_argument("--lic", action="store_true", help="line integral convolution instead of flat colour")
    p.add_argument("--window-size", type=int, nargs=2, default=(800, 600), metavar=("W", "H"))


def _render(mesh: Any, field: str, png: str, args: argparse.Namespace, progress: Progress) -> None:
    from .render import plot_field

    progress(f"rendering {field} to {png}")
    plot_field(mesh, field, screenshot=png, glyphs=args.glyphs, lic=args.lic, n_seeds=args.seeds,
               time=args.time, window_size=tuple(args.window_size))


#: the output file types each command writes: option -> allowed suffixes
_OUTPUT_SUFFIXES: dict[str, dict[str, tuple[str, ...]]] = {
    "render": {"output": (".png",)},
    "akvf": {"output": (".vtp",), "png": (".png",)},
    "flow": {"output": (".vtp",), "gif": (".gif", ".mp4")},
    **{cmd: {"output": (".vtp",), "png": (".png",)}
       for cmd in ("bracket", "design", "transport", "covariant", "gradient")},
    "symmetrize": {"output": (".vtp",)},
    "self-map": {"output": (".vtp",)},
    "singularities": {"output": (".vtp",)},
    **{cmd: {"output": (".vtp",)} for cmd in ("repair", "remesh", "reconstruct")},
}


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse bad output paths before any work (a wrong suffix, an MP4 without its extra)."""
    for option, suffixes in _OUTPUT_SUFFIXES.get(args.command, {}).items():
        path = getattr(args, option, None)
        if not path:
            continue
        flag = "-o" if option == "output" else f"--{option}"
        suffix = Path(path).suffix.lower()
        if suffix not in suffixes:
            what = {".vtp": "a .vtp file (it keeps every array)"}.get(suffixes[0],
                                                                      " or ".join(suffixes))
            raise ValueError(f"{flag} must name {what}, got {path!r}.")
        if suffix == ".mp4":
            from ._extras import require

            require("imageio_ffmpeg", "video", "MP4 output")


def _save(mesh: Any, path: str, progress: Progress) -> None:
    progress(f"writing {path}")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    mesh.save(path)


def cmd_akvf(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import akvf

    mesh = _load(args.mesh, args)
    progress(f"read {args.mesh}: {mesh.n_points} points, {mesh.n_cells} cells")
    progress(f"computing {args.n} AKVF(s) (N_f={args.n_functions}, N_D={args.n_basis_fields}, "
             f"{args.basis} basis)")
    out = akvf(mesh, args.n, method=args.method, **_space_kw(args))
    res = ", ".join(f"{r:.3g}" for r in out.field_data["akvf_residuals"])
    progress(f"residuals: {res}")
    if args.output:
        _save(out, args.output, progress)
    if args.png:  # akvf_0 to the path given, akvf_k to <stem>_k.png
        png = Path(args.png)
        for k in range(len(out.field_data["akvf_residuals"])):
            _render(out, f"akvf_{k}", str(png if k == 0 else png.with_name(
                f"{png.stem}_{k}{png.suffix}")), args, progress)


def cmd_flow(args: argparse.Namespace, progress: Progress) -> None:
    from ._bridge import coordinate_function
    from .filters import akvf, flow

    mesh = _load(args.mesh, args)
    progress(f"read {args.mesh}: {mesh.n_points} points, {mesh.n_cells} cells")
    field = args.field
    if field is None:
        progress("no --field: flowing along the first AKVF")
        mesh = akvf(mesh, 1, n_functions=args.n_functions, progress_bar=not args.quiet,
                    **_cache_kw(args))
        field = "akvf_0"
    if args.function in ("x", "y", "z"):
        mesh, fname = coordinate_function(mesh, args.function)
    else:
        fname = args.function
    times = args.time
    progress(f"flowing {fname} along {field} for t = {', '.join(map(str, times))}")
    out = flow(mesh, fname, times if len(times) > 1 else times[0], field=field,
               n_functions=args.n_functions, method=args.method, **_cache_kw(args))
    if args.output:
        _save(out, args.output, progress)
    if args.gif:
        from .render import animate_flow

        progress(f"animating to {args.gif}")
        animate_flow(mesh, fname, times, args.gif, field=field, n_functions=args.n_functions,
                     method=args.method, progress=not args.quiet)


def _write(out: Any, args: argparse.Namespace, field: str, progress: Progress) -> None:
    """-o (the mesh with every array) and --png (the new field) of a subcommand."""
    if args.output:
        _save(out, args.output, progress)
    if getattr(args, "png", None):
        _render(out, field, args.png, args, progress)


def cmd_repair(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import repair

    mesh = _load(args.mesh)
    progress(f"read {args.mesh}: {mesh.n_points} points, {mesh.n_cells} cells")
    out = repair(mesh, merge_tolerance=args.merge_tolerance, fill_holes=args.fill_holes)
    progress(f"repaired: {out.n_points} points, {out.n_cells} cells "
             f"({out.field_data['fvf_repair_summary'][0]})")
    _save(out, args.output, progress)


def cmd_remesh(args: argparse.Namespace, progress: Progress) -> None:
    from .meshing import remesh

    mesh = _load(args.mesh, args)
    progress(f"read {args.mesh}: {mesh.n_points} points, {mesh.n_cells} cells")
    out = remesh(mesh, edge_length=args.edge_length, iterations=args.iterations)
    progress(f"remeshed: {out.n_points} points, {out.n_cells} cells, mean edge length "
             f"{out.field_data['fvf_remesh_edge_length'][0]:.4g}")
    _save(out, args.output, progress)


def cmd_reconstruct(args: argparse.Namespace, progress: Progress) -> None:
    from .io import read_points
    from .meshing import reconstruct

    cloud = read_points(args.mesh)
    progress(f"read {args.mesh}: {cloud.n_points} points")
    out = reconstruct(cloud, method=args.method, depth=args.depth)
    progress(f"reconstructed: {out.n_points} points, {out.n_cells} cells")
    _save(out, args.output, progress)


def cmd_bracket(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import lie_bracket

    mesh = _load(args.mesh, args)
    progress(f"[{args.a}, {args.b}] (N_f={args.n_functions}, N_D={args.n_basis_fields})")
    out = lie_bracket(mesh, args.a, args.b, **_space_kw(args))
    _write(out, args, "lie_bracket", progress)


def cmd_covariant(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import covariant_derivative

    mesh = _load(args.mesh, args)
    progress(f"covariant derivative of {args.b} along {args.a}")
    out = covariant_derivative(mesh, args.a, args.b, **_space_kw(args))
    _write(out, args, "covariant_derivative", progress)


def cmd_symmetrize(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import symmetrize

    mesh = _load(args.mesh, args)
    progress(f"symmetrizing {args.f} under the flow of {args.field}")
    out = symmetrize(mesh, args.f, field=args.field, tol=args.tol, n_functions=args.n_functions,
                     **_cache_kw(args))
    progress(f"kernel dimension {int(out.field_data['symmetrized_kernel_dim'][0])}")
    _save(out, args.output, progress)


def cmd_self_map(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import self_map

    mesh = _load(args.mesh, args)
    kw: dict[str, Any] = ({"reflection_normal": args.reflection} if args.reflection is not None
                          else {"rotation_axis": args.rotation, "angle": args.angle})
    out = self_map(mesh, **kw, center=args.center, n_functions=args.n_functions,
                   **_cache_kw(args))
    progress(f"mean distance {out.field_data['self_map_mean_distance'][0]:.3g} edge lengths, "
             f"orthogonality error {out.field_data['self_map_orthogonality_error'][0]:.3g}")
    _save(out, args.output, progress)


def cmd_singularities(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import singularities

    mesh = _load(args.mesh, args)
    out = singularities(mesh, args.field)
    pts = out.field_data["singularity_index_points"]
    progress(f"{len(pts)} singular point(s), indices sum to "
             f"{int(out.field_data['singularity_index_total'][0])}")
    if args.output:
        _save(out, args.output, progress)


def cmd_gradient(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import gradient

    mesh = _load(args.mesh, args)
    out = gradient(mesh, args.f, rotated=args.rotated)
    _write(out, args, "rotated_gradient" if args.rotated else "gradient", progress)


def cmd_design(args: argparse.Namespace, progress: Progress) -> None:
    from .filters import design

    if not (args.direction or args.zero or args.singularity):
        raise ValueError("give at least one constraint: --direction CELL X Y Z, --zero POINT or "
                         "--singularity POINT KIND.")
    mesh = _load(args.mesh, args)
    directions = [(int(c), (float(x), float(y), float(z))) for c, x, y, z in args.direction]
    singular = [(int(v), kind) for v, kind in args.singularity]
    progress(f"designing with {len(directions)} direction(s), {len(args.zero)} zero(s), "
             f"{len(singular)} singularit{'y' if len(singular) == 1 else 'ies'}, "
             f"Killing weight {args.killing}")
    out = design(mesh, directions=directions, zeros=[int(v) for v in args.zero],
                 singularities=singular, killing=args.killing, **_space_kw(args))
    _write(out, args, "design", progress)


def cmd_transport(args: argparse.Namespace, progress: Progress) -> None:
    import numpy as np

    from .filters import transport

    source, target = _load(args.mesh, args), _load(args.target, args)
    try:
        corr = np.loadtxt(args.correspondence, dtype=np.int64, ndmin=1)
    except (OSError, ValueError) as exc:
        raise ValueError(f"--correspondence {args.correspondence!r}: {exc} (a text file, line i "
                         f"the 0-based target point of source point i).") from exc
    progress(f"transporting {args.field} from {args.mesh} to {args.target} ({args.method})")
    out = transport(source, target, args.field, correspondence=corr, method=args.method,
                    **_space_kw(args))
    _write(out, args, "transported", progress)


def cmd_render(args: argparse.Namespace, progress: Progress) -> None:
    mesh = _load(args.mesh, args)
    field = args.field or mesh.active_vectors_name
    if not field or field not in mesh.cell_data:
        raise ValueError(f"{args.mesh} has no cell vectors {field!r}; name one with --field "
                         f"(cell arrays: {sorted(mesh.cell_data.keys())}).")
    _render(mesh, field, args.output, args, progress)


def cmd_demo(args: argparse.Namespace, progress: Progress) -> None:
    import numpy as np

    from . import datasets
    from .filters import akvf, flow
    from .render import plot_field

    out_dir = Path(args.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    mesh = datasets.default_mesh()
    progress(f"embedded default mesh (vase): {mesh.n_points} points, {mesh.n_cells} cells")
    progress("computing 2 approximately Killing vector fields")
    out = akvf(mesh, 2)
    res = out.field_data["akvf_residuals"]
    progress(f"residuals: {res[0]:.3g} (the rotation about the axis), {res[1]:.3g}")
    plot_field(out, "akvf_0", screenshot=out_dir / "demo_akvf.png", n_seeds=80,
               title=f"AKVF 0 on the vase (residual {res[0]:.2g})")
    progress(f"wrote {out_dir / 'demo_akvf.png'}")
    out.point_data["bump"] = np.exp(-8 * np.sum((out.points - [0.7, 0.0, 0.2]) ** 2, axis=1))
    out = flow(out, "bump", np.pi / 2, field="akvf_0", name="bump_flowed")
    out.save(out_dir / "demo.vtp")
    progress(f"wrote {out_dir / 'demo.vtp'} (arrays: {', '.join(out.array_names)})")


def cmd_batch(args: argparse.Namespace, progress: Progress) -> int:
    from .batching import batch, load_spec

    if not args.verbose:  # Dask's scheduler and nannies log every start and stop at INFO
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "warning")
    spec = load_spec(args.spec)
    inputs = args.inputs or spec["inputs"]
    if not inputs:
        raise ValueError(f"no meshes: give them on the command line or as inputs = [...] in "
                         f"{args.spec}.")
    output = args.output_dir or spec["output"] or "batch-output"
    cache: str | bool = False if args.no_cache else (args.cache_dir or True)
    result = batch(inputs, spec["steps"], output, scheduler=args.scheduler,
                   n_workers=args.workers, threads_per_worker=args.threads_per_worker,
                   blas_threads=args.blas_threads, cache=cache, resume=not args.no_resume,
                   retry_failed=args.retry_failed, progress=not args.quiet)
    n = len(result.rows)
    progress(f"{result.n_done} of {n} mesh(es) done ({result.n_skipped} up to date from an "
             f"earlier run); summary: {result.summary}")
    if result.failed:
        print(f"fvfviz batch: {len(result.failed)} of {n} mesh(es) failed (see "
              f"{result.summary}):", file=sys.stderr)
        for row in result.failed:
            print(f"  {row['mesh']}: {row['error']}", file=sys.stderr)
        return EXIT_SOME_FAILED
    return 0


def plugin_path() -> Path:
    """The ParaView plugin file: shipped in the wheel as ``fvfviz.paraview_plugin``, or in a
    source checkout's ``filters/``."""
    import importlib.util

    spec = importlib.util.find_spec("fvfviz.paraview_plugin")
    if spec is not None and spec.origin:
        return Path(spec.origin).with_name("fvfviz_paraview.py")
    return Path(__file__).resolve().parents[1] / "filters" / "fvfviz_paraview.py"


def cmd_plugin(args: argparse.Namespace, progress: Progress) -> None:
    path = plugin_path()
    if not path.is_file():
        raise OSError(f"the ParaView plugin is missing from this install (looked at {path}).")
    print(path)


def cmd_explore(args: argparse.Namespace, progress: Progress) -> None:
    from .explore import check_port, require_trame, run

    require_trame()  # before any work
    check_port(args.host, args.port)
    mesh = _load(args.mesh, args)
    progress(f"read {args.mesh}: {mesh.n_points} points, {mesh.n_cells} cells")
    run(mesh, host=args.host, port=args.port)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fvfviz",
        description="Tangent vector fields on triangle meshes as operators (Azencot et al. 2013).")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"fvfviz {__version__}")
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress messages")
    parser.add_argument("--verbose", "-v", action="store_true", help="log library details")
    # the same two options after the subcommand (SUPPRESS: absent there, the main one counts)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--quiet", "-q", action="store_true", default=argparse.SUPPRESS,
                        help="no progress messages")
    common.add_argument("--verbose", "-v", action="store_true", default=argparse.SUPPRESS,
                        help="log library details")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name: str, **kw: Any) -> argparse.ArgumentParser:
        return sub.add_parser(name, parents=[common], **kw)

    p = add("demo", help="compute and render fields on the embedded default mesh",
                       description="AKVFs on the embedded vase; writes demo_akvf.png and demo.vtp.")
    p.add_argument("--output-dir", default="figures", help="where to write (default: figures)")
    p.set_defaults(func=cmd_demo)

    p = add("akvf", help="approximately Killing vector fields",
                       description="Compute AKVFs (cell arrays akvf_0 ...) and save/render them.")
    _add_mesh_arg(p)
    p.add_argument("-n", type=int, default=1, help="number of fields (default: 1)")
    p.add_argument("--method", choices=("fvf", "killing_energy"), default="fvf",
                   help="this paper (fvf) or the Ben-Chen et al. 2010 baseline")
    _add_basis_args(p)
    _add_cache_arg(p)
    p.add_argument("-o", "--output", help="write the mesh with the fields (.vtp)")
    p.add_argument("--png", help="render the fields to PNGs: akvf_0 to this path, akvf_k to "
                                 "<stem>_k.png")
    _add_render_args(p)
    p.set_defaults(func=cmd_akvf)

    p = add("flow", help="flow a function along a vector field",
                       description="f ∘ Φ^t = exp(t D_V) f for one or more times.")
    _add_mesh_arg(p)
    p.add_argument("--function", default="x",
                   help="point array to flow, or x, y, z for a coordinate (default: x)")
    p.add_argument("--field", help="cell vector array (default: compute the first AKVF)")
    p.add_argument("--time", type=float, nargs="+", default=[1.0], help="flow time(s)")
    p.add_argument("--method", choices=("auto", "trace", "spectral", "hat"), default="auto",
                   help="auto (default: the exponential for near-Killing fields when it stays in "
                        "range, else characteristics), trace, spectral or hat")
    p.add_argument("--n-functions", type=int, default=100, metavar="N_F")
    _add_cache_arg(p)
    p.add_argument("-o", "--output", help="write the mesh with the flowed function(s) (.vtp)")
    p.add_argument("--gif", metavar="PATH", help="write an animation over the times (.gif or .mp4)")
    p.set_defaults(func=cmd_flow)

    p = add("repair", help="repair a mesh (fvf_repair) and write it",
            description="Merge close vertices, drop degenerate and non-manifold faces, orient.")
    _add_mesh_arg(p, repair=False)
    p.add_argument("--merge-tolerance", type=float, default=1e-9, metavar="TOL",
                   help="merge vertices closer than TOL x the bounding-box diagonal")
    p.add_argument("--fill-holes", type=int, default=0, metavar="EDGES",
                   help="also fill holes of at most EDGES boundary edges (the [mesh] extra)")
    p.add_argument("-o", "--output", required=True, help="the repaired mesh (.vtp)")
    p.set_defaults(func=cmd_repair)

    p = add("remesh", help="isotropic remeshing to a target edge length (the [mesh] extra)",
            description="PyMeshLab's isotropic remeshing; the input's arrays are carried over.")
    _add_mesh_arg(p)
    p.add_argument("--edge-length", type=float, default=None, metavar="H",
                   help="target edge length in the mesh's units (default: its mean edge length)")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("-o", "--output", required=True, help="the remeshed surface (.vtp)")
    p.set_defaults(func=cmd_remesh)

    p = add("reconstruct", help="a surface through a point cloud (the [mesh] extra)",
            description="Screened Poisson or ball-pivoting reconstruction of a scan's points.")
    p.add_argument("mesh", help="a point cloud or mesh file (PLY, VTP, OBJ, ...); faces ignored")
    p.add_argument("--method", choices=("poisson", "ball_pivoting"), default="poisson")
    p.add_argument("--depth", type=int, default=8, help="Poisson octree depth (default: 8)")
    p.add_argument("-o", "--output", required=True, help="the surface (.vtp)")
    p.set_defaults(func=cmd_reconstruct)

    p = add("bracket", help="Lie bracket [A, B] of two cell vector fields",
            description="The commutator D_A D_B - D_B D_A as a field (cell array lie_bracket).")
    _add_mesh_arg(p)
    p.add_argument("a", help="cell vector array A")
    p.add_argument("b", help="cell vector array B")
    _add_basis_args(p)
    _add_cache_arg(p)
    _add_field_outputs(p, "lie_bracket")
    p.set_defaults(func=cmd_bracket)

    p = add("covariant", help="covariant derivative of cell vector field B along A",
            description="The Koszul formula (paper Eq. 7): cell array covariant_derivative.")
    _add_mesh_arg(p)
    p.add_argument("a", help="cell vector array A (the direction)")
    p.add_argument("b", help="cell vector array B (the field differentiated)")
    _add_basis_args(p)
    _add_cache_arg(p)
    _add_field_outputs(p, "covariant_derivative")
    p.set_defaults(func=cmd_covariant)

    p = add("symmetrize", help="project a point function on the kernel of a field's operator",
            description="The part of F that the field's flow leaves unchanged (paper Fig. 10): "
                        "point array symmetrized.")
    _add_mesh_arg(p)
    p.add_argument("f", help="point scalar array F")
    p.add_argument("--field", required=True, help="cell vector array (e.g. an AKVF)")
    p.add_argument("--tol", type=float, default=0.02,
                   help="relative singular-value threshold of the kernel (default: 0.02)")
    p.add_argument("--n-functions", type=int, default=100, metavar="N_F")
    _add_cache_arg(p)
    p.add_argument("-o", "--output", required=True, help="the mesh with symmetrized (.vtp)")
    p.set_defaults(func=cmd_symmetrize)

    p = add("self-map", help="a reflection or rotation as a point map, with its quality",
            description="Point array self_map: the point each point's image lands on.")
    _add_mesh_arg(p)
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--reflection", type=float, nargs=3, metavar=("NX", "NY", "NZ"),
                       help="normal of the mirror plane")
    which.add_argument("--rotation", type=float, nargs=3, metavar=("AX", "AY", "AZ"),
                       help="rotation axis")
    p.add_argument("--angle", type=float, default=3.141592653589793,
                   help="rotation angle in radians (default: pi)")
    p.add_argument("--center", type=float, nargs=3, default=None, metavar=("X", "Y", "Z"),
                   help="a point of the plane or axis (default: the centroid)")
    p.add_argument("--n-functions", type=int, default=100, metavar="N_F")
    _add_cache_arg(p)
    p.add_argument("-o", "--output", required=True, help="the mesh with self_map (.vtp)")
    p.set_defaults(func=cmd_self_map)

    p = add("singularities", help="singular points of a cell vector field and their indices",
            description="Point array singularity_index; on a closed surface the indices sum to "
                        "the Euler characteristic.")
    _add_mesh_arg(p)
    p.add_argument("--field", default=None, help="cell vector array (default: the active one)")
    p.add_argument("-o", "--output", help="the mesh with singularity_index (.vtp)")
    p.set_defaults(func=cmd_singularities)

    p = add("gradient", help="the gradient (or rotated gradient) of a point scalar",
            description="Cell array gradient (or rotated_gradient, N x grad f).")
    _add_mesh_arg(p)
    p.add_argument("f", help="point scalar array")
    p.add_argument("--rotated", action="store_true", help="N x grad f instead")
    _add_field_outputs(p, "gradient")
    p.set_defaults(func=cmd_gradient)

    p = add("design", help="design a field from constraints",
            description="One least-squares solve for directions, zeros, singularities and a "
                        "Killing term (cell array design).")
    _add_mesh_arg(p)
    p.add_argument("--direction", nargs=4, action="append", default=[],
                   metavar=("CELL", "X", "Y", "Z"), help="the field at cell CELL (repeatable)")
    p.add_argument("--zero", action="append", default=[], metavar="POINT",
                   help="the field vanishes around point POINT (repeatable)")
    p.add_argument("--singularity", nargs=2, action="append", default=[],
                   metavar=("POINT", "KIND"),
                   help="a singularity at point POINT: source, sink, vortex, 'clockwise vortex' "
                        "or saddle (repeatable)")
    p.add_argument("--killing", type=float, default=0.1,
                   help="weight of the Killing term (default: 0.1)")
    _add_basis_args(p)
    _add_cache_arg(p)
    _add_field_outputs(p, "design")
    p.set_defaults(func=cmd_design)

    p = add("transport", help="transport a field to another mesh through a correspondence",
            description="Lemma 2.4 through the functional map of a point-to-point map "
                        "(cell array transported on the target).")
    _add_mesh_arg(p)
    p.add_argument("target", help="the target mesh file (or a shipped model name)")
    p.add_argument("--field", required=True, help="cell vector array of the source to transport")
    p.add_argument("--correspondence", required=True, metavar="FILE",
                   help="text file: line i holds the 0-based target point of source point i")
    p.add_argument("--method", choices=("functional", "operator", "differential"),
                   default="functional")
    _add_basis_args(p)
    _add_cache_arg(p)
    _add_field_outputs(p, "transported")
    p.set_defaults(func=cmd_transport)

    p = add("render", help="render a cell vector field to PNG",
                       description="The paper's figure style: |V| colour plus flow lines.")
    _add_mesh_arg(p)
    p.add_argument("--field", help="cell vector array (default: the active vectors)")
    p.add_argument("-o", "--output", required=True, help="PNG to write")
    _add_render_args(p)
    p.set_defaults(func=cmd_render)

    p = add("batch", help="run one filter chain over many meshes, on Dask (the [batch] extra)",
            description="Every mesh of the inputs through the chain of a TOML file (see "
                        "fvfviz.batching): <name>.vtp (+ .png) per mesh and summary.csv in the "
                        "output folder. Meshes already done with the same file and chain are "
                        "skipped; a failing mesh is recorded and the others go on. Exit status 1 "
                        "when some failed.")
    p.add_argument("inputs", nargs="*", help="mesh files, folders or quoted globs "
                                             "(default: the chain file's inputs)")
    p.add_argument("--spec", "-s", required=True, metavar="CHAIN",
                   help="the chain: a TOML (or .json) file with [[steps]] tables")
    p.add_argument("-o", "--output-dir", help="output folder (default: the chain file's output, "
                                              "else batch-output)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786 (default: a local "
                        "cluster sized to this machine)")
    p.add_argument("--workers", type=int, help="workers of the local cluster (default: one per "
                                                "core)")
    p.add_argument("--threads-per-worker", type=int, default=1, metavar="T",
                   help="meshes at once per local worker (default: 1)")
    p.add_argument("--blas-threads", type=int, metavar="B",
                   help="BLAS threads per running mesh (default: the cores per worker thread)")
    p.add_argument("--cache-dir", metavar="DIR", default=os.environ.get("FVFVIZ_CACHE_DIR"),
                   help="bases cache shared by the workers (default: $FVFVIZ_CACHE_DIR, else "
                        "OUTPUT/.fvfviz-cache)")
    p.add_argument("--no-cache", action="store_true", help="no bases cache")
    p.add_argument("--no-resume", action="store_true", help="run every mesh again")
    p.add_argument("--retry-failed", action="store_true",
                   help="run again the meshes that failed before (default: remembered)")
    p.set_defaults(func=cmd_batch)

    p = add("plugin", help="print the path of the ParaView plugin (load it in "
                       "ParaView: Tools > Manage Plugins > Load New)")
    p.set_defaults(func=cmd_plugin)

    p = add("explore", help="interactive browser explorer (trame)",
                       description="Serve a web app: compute AKVFs, switch views, flow a function.")
    p.add_argument("mesh", nargs="?", default="default",
                   help="mesh file, or 'default' for the embedded vase (default)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="port (default: 8080)")
    p.set_defaults(func=cmd_explore)
    return parser


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str,
                      lineno: int, line: str | None = None) -> str:
    """Warnings as one line, ``fvfviz: warning (Category): message`` (no source line)."""
    return f"fvfviz: warning ({category.__name__}): {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    if not os.environ.get("VTK_DEFAULT_OPENGL_WINDOW"):  # unset or empty (VTK crashes on "")
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(name)s: %(message)s")
    progress = Progress(not args.quiet)
    saved, warnings.formatwarning = warnings.formatwarning, _one_line_warning
    try:
        check_outputs(args)
        status = args.func(args, progress)
    except (ValueError, TypeError, OSError, EigenSolverError, MissingExtraError) as exc:
        hint = " (on the command line: --repair)" if "fvf_repair" in str(exc) else ""
        print(f"fvfviz {args.command}: error: {exc}{hint}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"fvfviz {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        warnings.formatwarning = saved
    return status or 0


if __name__ == "__main__":
    raise SystemExit(main())
