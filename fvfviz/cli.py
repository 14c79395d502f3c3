"""The ``fvfviz`` command line: ``fvfviz akvf MESH -o out.vtp --png fig.png`` and friends.

The subcommands of the operations (``akvf``, ``flow``, ``lie_bracket``, ...) are generated from
their specs in :data:`fvfviz.ops.OPERATIONS`: one flag per option with the spec's type, default,
choices and help, the inputs as array names (a point scalar may also be ``x``, ``y`` or ``z``), and
they run the PyVista filter of the same name. Every subcommand reads any mesh PyVista reads (OBJ,
PLY, OFF, STL, VTP, VTK; ``default`` is the embedded vase), prints progress to stderr, writes its
files through a temporary beside them and a rename, exits 0 on success and 2 with a one-line
message on bad input or a failed write.
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import sys
import textwrap
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from . import ops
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


def _add_mesh_arg(p: argparse.ArgumentParser, *, repair: bool = True, name: str = "mesh",
                  what: str = "mesh file") -> None:
    p.add_argument(name, help=f"{what} (OBJ, PLY, OFF, STL, VTP, VTK, ...), a shipped model's "
                              "name, or 'default' for the embedded vase")
    if not repair or name != "mesh":
        return
    p.add_argument("--repair", nargs="?", type=float, const=1e-9, default=None,
                   metavar="TOL",
                   help="repair the mesh first (fvf_repair: merge vertices closer than TOL x the "
                        "bounding-box diagonal, default 1e-9; drop degenerate and non-manifold "
                        "faces; orient)")


def _add_cache_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cache-dir", metavar="DIR", default=os.environ.get("FVFVIZ_CACHE_DIR"),
                   help="keep the Laplace-Beltrami bases in DIR across runs (default: "
                        "$FVFVIZ_CACHE_DIR, else none)")


def _cache_kw(args: argparse.Namespace) -> dict[str, Any]:
    return {"cache": args.cache_dir} if getattr(args, "cache_dir", None) else {}


def _add_render_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seeds", type=int, default=150, help="number of flow lines (default: 150)")
    p.add_argument("--time", type=float, default=None,
                   help="flow-line time (default: 10%% of the bounding-box diagonal at median speed)")
    p.add_argument("--glyphs", action="store_true", help="draw arrows too")
    p.add_argument("--lic", action="store_true", help="line integral convolution instead of flat colour")
    p.add_argument("--window-size", type=int, nargs=2, default=(800, 600), metavar=("W", "H"),
                   help="width and height of the image in pixels (default: 800 600)")


def _save(mesh: Any, path: str, progress: Progress) -> None:
    """Write ``mesh`` to the .vtp ``path`` through a temporary and a rename."""
    from .io import write_mesh

    progress(f"writing {path}")
    write_mesh(mesh, path)


def _render(mesh: Any, field: str, png: str, args: argparse.Namespace, progress: Progress) -> None:
    """Render the cell vectors ``field`` to ``png`` through a temporary and a rename."""
    from .io import output_file
    from .render import plot_field

    progress(f"rendering {field} to {png}")
    with output_file(png) as tmp:
        plot_field(mesh, field, screenshot=tmp, glyphs=args.glyphs, lic=args.lic,
                   n_seeds=args.seeds, time=args.time, window_size=tuple(args.window_size))


#: The file types of the output options: option -> allowed suffixes (``-o`` of ``render`` is a
#: PNG, every other ``-o`` a .vtp).
_OUTPUT_SUFFIXES: dict[str, tuple[str, ...]] = {
    "output": (".vtp",), "png": (".png",), "gif": (".gif", ".mp4")}


def check_arguments(args: argparse.Namespace) -> None:
    """Refuse bad output paths and window sizes before any work (a wrong suffix, an MP4
    without its extra, a read-only folder, a zero-pixel image)."""
    for option, suffixes in _OUTPUT_SUFFIXES.items():
        path = getattr(args, option, None)
        if not path:
            continue
        if option == "output" and args.command == "render":
            suffixes = (".png",)
        flag = "-o" if option == "output" else f"--{option}"
        suffix = Path(path).suffix.lower()
        if suffix not in suffixes:
            what = {".vtp": "a .vtp file (it keeps every array)"}.get(suffixes[0],
                                                                      " or ".join(suffixes))
            raise ValueError(f"{flag} must name {what}, got {path!r}.")
        if suffix == ".mp4":
            from ._extras import require

            require("imageio_ffmpeg", "video", "MP4 output")
        from .io import check_writable

        check_writable(path)
    size = getattr(args, "window_size", None)
    if size is not None and min(size) < 1:
        raise ValueError(f"--window-size must be two positive numbers of pixels (W H), got "
                         f"{' '.join(map(str, size))}.")


# --------------------------------------------------------------------------------------------
# the subcommands of the operations, generated from their specs

#: Operations without a subcommand, and why.
NOT_ON_THE_COMMAND_LINE: dict[str, str] = {
    "joint_design": "its per-mesh constraints and couplings are Python objects: use "
                    "fvfviz.joint_design, or the ParaView filter FVF Joint Design",
}
#: Options whose flags are not ``--<name>`` (older spellings kept working).
_FLAGS: dict[tuple[str, str], tuple[str, ...]] = {
    ("akvf", "n_fields"): ("-n", "--n-fields"),
    ("flow", "t"): ("--time", "-t"),
    ("self_map", "reflection_normal"): ("--reflection-normal", "--reflection"),
    ("self_map", "rotation_axis"): ("--rotation-axis", "--rotation"),
}
#: The command line's defaults where the operation has none.
_DEFAULTS: dict[tuple[str, str], Any] = {("flow", "t"): [1.0]}
#: Inputs given by a flag (not positionally): the flag and its default.
_INPUT_FLAGS: dict[tuple[str, str], tuple[str, str]] = {("flow", "f"): ("--function", "x")}
#: Inputs whose default differs on the command line.
_INPUT_HELP: dict[tuple[str, str], str] = {
    ("flow", "field"): "The field to flow along (a cell array; default: the first AKVF, "
                       "computed first).",
}
#: What a subcommand writes besides -o: "png" renders its new field(s), "gif" animates a flow.
_IMAGES: dict[str, str] = {op: "png" for op in (
    "akvf", "lie_bracket", "covariant_derivative", "transport", "design", "gradient")}
_IMAGES["flow"] = "gif"
#: Subcommands whose result is seen only in the file: -o is required.
_OUTPUT_REQUIRED = frozenset({"symmetrize", "self_map"})


def _integer(text: str, what: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{what} must be an integer id, got {text!r}.") from None


def _real(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{what} must be a number, got {text!r}.") from None


def _add_directions(p: argparse.ArgumentParser, dest: str) -> None:
    p.add_argument("--direction", dest=dest, nargs=4, action="append", default=[],
                   metavar=("CELL", "X", "Y", "Z"),
                   help="the field at cell CELL is (X, Y, Z), projected on the cell (repeatable)")


def _directions(values: list[list[str]]) -> list[tuple[int, tuple[float, ...]]]:
    return [(_integer(c, "--direction CELL"), tuple(_real(x, "--direction X Y Z") for x in xyz))
            for c, *xyz in values]


def _add_zeros(p: argparse.ArgumentParser, dest: str) -> None:
    p.add_argument("--zero", dest=dest, action="append", default=[], metavar="POINT",
                   help="the field vanishes around point POINT (repeatable)")


def _zeros(values: list[str]) -> list[int]:
    return [_integer(v, "--zero POINT") for v in values]


def _add_singularities(p: argparse.ArgumentParser, dest: str) -> None:
    p.add_argument("--singularity", dest=dest, nargs=2, action="append", default=[],
                   metavar=("POINT", "KIND"),
                   help="a singularity at point POINT: source, sink, vortex, 'clockwise vortex' "
                        "or saddle (repeatable)")


def _singularities(values: list[list[str]]) -> list[tuple[int, str]]:
    return [(_integer(v, "--singularity POINT"), kind) for v, kind in values]


#: Structured options with a command-line syntax: (add the flag, the flag's value -> the option).
_OBJECT_ARGS: dict[tuple[str, str], tuple[Callable[[argparse.ArgumentParser, str], None],
                                          Callable[[Any], Any]]] = {
    ("design", "directions"): (_add_directions, _directions),
    ("design", "zeros"): (_add_zeros, _zeros),
    ("design", "singularities"): (_add_singularities, _singularities),
}


def _help(text: str, default: Any = None) -> str:
    """A spec's help line for argparse (``%`` escaped), with the default."""
    text = text.rstrip()
    if default is not None and default is not False:
        shown = " ".join(map(str, default)) if isinstance(default, (list, tuple)) else default
        stop = "." if text.endswith(".") else ""
        text = f"{text.removesuffix('.')} (default: {shown}){stop}"
    return text.replace("%", "%%")


def _exposed(spec: ops.Spec, option: ops.Option) -> bool:
    """Whether the option has a flag (structured options only with a command-line syntax)."""
    return option.kind != "object" or (spec.name, option.name) in _OBJECT_ARGS


def _add_option(p: argparse.ArgumentParser, spec: ops.Spec, o: ops.Option) -> None:
    dest, key = f"option_{o.name}", (spec.name, o.name)
    if o.kind == "object":
        _OBJECT_ARGS[key][0](p, dest)
        return
    flags = _FLAGS.get(key, (f"--{o.name.replace('_', '-')}",))
    default = _DEFAULTS.get(key, o.default)
    kw: dict[str, Any] = {"dest": dest, "default": default, "help": _help(o.help, default)}
    if o.kind == "bool":
        kw["action"] = argparse.BooleanOptionalAction if default else "store_true"
    elif o.kind in ("int", "float", "str"):
        kw["type"] = {"int": int, "float": float, "str": str}[o.kind]
        if o.choices:
            kw["choices"] = o.choices
        else:
            kw["metavar"] = o.name.upper()
    elif o.kind == "vector3":
        kw.update(type=float, nargs=3, metavar=("X", "Y", "Z"))
    else:  # floats
        kw.update(type=float, nargs="+", metavar=o.name.upper())
    p.add_argument(*flags, **kw)


def _option_value(spec: ops.Spec, o: ops.Option, value: Any) -> Any:
    """An option's flag value as the filter takes it (one number of a ``floats`` a number)."""
    if o.kind == "object":
        return _OBJECT_ARGS[(spec.name, o.name)][1](value)
    if o.kind == "floats" and isinstance(value, list) and len(value) == 1:
        return value[0]
    return value


def _add_input(p: argparse.ArgumentParser, spec: ops.Spec, inp: ops.Input) -> None:
    dest, key = f"input_{inp.name}", (spec.name, inp.name)
    text = _INPUT_HELP.get(key, inp.help)
    if inp.kind == "point_ids":
        p.add_argument(f"--{inp.name.replace('_', '-')}", dest=dest, required=inp.required,
                       metavar="FILE", help=f"{text} A text file: line i holds the 0-based point "
                                            "of point i.")
    elif inp.kind == "point_scalars":
        text = f"{text} A point array, or x, y or z for a coordinate."
        if key in _INPUT_FLAGS:
            flag, default = _INPUT_FLAGS[key]
            p.add_argument(flag, dest=dest, default=default, metavar=inp.name.upper(),
                           help=_help(text, default))
        else:
            p.add_argument(dest, metavar=inp.name.upper(), help=_help(text))
    elif inp.name == "field" or not inp.required:
        p.add_argument(f"--{inp.name}", dest=dest, required=inp.required, metavar="ARRAY",
                       help=_help(f"{text} A cell array name."))
    else:
        p.add_argument(dest, metavar=inp.name.upper(), help=_help(f"{text} A cell array name."))


def _epilog(spec: ops.Spec) -> str:
    """What the subcommand writes, and the options only the Python API takes."""
    def item(name: str, text: str) -> str:
        return textwrap.fill(f"{name}: {text}", width=96, initial_indent="  ",
                             subsequent_indent="    ")

    default = next((o.default for o in spec.options if o.name == "name"), None)
    named = str(default) if default is not None else "NAME"
    lines = ["outputs (arrays of the -o file):",
             *(item(f"{o.name.replace('{name}', named)} ({o.where} data)", o.help)
               for o in spec.outputs)]
    hidden = [o for o in spec.options if not _exposed(spec, o)]
    if hidden:
        lines += [f"only in Python (fvfviz.{spec.name}):", *(item(o.name, o.help) for o in hidden)]
    return "\n".join(lines)


def _filter_takes(spec: ops.Spec) -> set[str]:
    """Which of ``cache`` and ``progress_bar`` the operation's filter takes: a cache when it uses
    the LB eigenbasis (an ``n_functions`` option), progress bars when it builds a whole FVF space
    (known from the spec, so that building the parser does not import PyVista)."""
    takes = {"cache"} if any(o.name == "n_functions" for o in spec.options) else set()
    return takes | ({"progress_bar"} if spec.uses_space else set())


def add_operation(sub: Any, common: argparse.ArgumentParser, spec: ops.Spec) -> None:
    """The subcommand of one operation, from its spec: ``spec.name`` (also hyphenated, and its
    older verbs), a positional per surface, the inputs, a flag per option, and -o (plus --png
    or --gif, and --cache-dir where the filter takes a cache)."""
    aliases = list(dict.fromkeys(a for a in (spec.name.replace("_", "-"), *spec.aliases)
                                 if a != spec.name))
    p = sub.add_parser(spec.name, aliases=aliases, parents=[common], help=spec.summary,
                       description=textwrap.fill(spec.summary, width=96), epilog=_epilog(spec),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    for k, surface in enumerate(spec.surfaces):
        _add_mesh_arg(p, name=surface, what="mesh file" if k == 0 else f"the {surface} mesh file")
    for inp in spec.inputs:
        _add_input(p, spec, inp)
    for o in spec.options:
        if _exposed(spec, o):
            _add_option(p, spec, o)
    if "cache" in _filter_takes(spec):
        _add_cache_arg(p)
    p.add_argument("-o", "--output", required=spec.name in _OUTPUT_REQUIRED,
                   help="write the new point and line set (.vtp)" if spec.makes_geometry
                   else "write the mesh with the outputs (.vtp)")
    image = _IMAGES.get(spec.name)
    if image == "png":
        p.add_argument("--png", help="render the new field to this PNG (several fields: the "
                                     "first to this path, field k to <stem>_k.png)")
        _add_render_args(p)
    elif image == "gif":
        p.add_argument("--gif", metavar="PATH", help="write an animation over the times "
                                                     "(.gif or .mp4)")
    p.set_defaults(func=cmd_operation, operation=spec.name)


def _point_scalar(mesh: Any, name: str) -> tuple[Any, str]:
    """A point array's name; ``x``, ``y``, ``z`` (when the mesh has no array of that name) become
    the coordinate's point array ``coord_<axis>`` on a copy."""
    if name in ("x", "y", "z") and name not in mesh.point_data:
        from ._bridge import coordinate_function

        return coordinate_function(mesh, name)
    return mesh, name


def _point_ids(path: str, flag: str) -> Any:
    import numpy as np

    try:
        return np.loadtxt(path, dtype=np.int64, ndmin=1)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{flag} {path!r}: {exc} (a text file, line i the 0-based target point "
                         f"of source point i).") from exc


def _new_fields(spec: ops.Spec, out: Any) -> list[str]:
    """The cell vectors the operation added (``akvf_{k}`` in order of k; else the active ones)."""
    names: list[str] = []
    for o in spec.outputs:
        if o.where != "cell":
            continue
        if "{k}" in o.name:
            rx = re.compile(re.escape(o.name).replace(re.escape("{k}"), r"(\d+)"))
            found = [(int(m[1]), k) for k in out.cell_data if (m := rx.fullmatch(k))]
            names += [k for _, k in sorted(found)]
        elif out.active_vectors_name:
            names.append(out.active_vectors_name)
    return list(dict.fromkeys(names))


def _shown(values: Any) -> str:
    import numpy as np

    arr = np.asarray(values).ravel()
    text = [f"{v:.3g}" if isinstance(v, (float, np.floating)) else str(v) for v in arr[:8]]
    return ", ".join(text) + (f", ... ({arr.size} values)" if arr.size > 8 else "")


def _report(spec: ops.Spec, out: Any, options: dict[str, Any], progress: Progress) -> None:
    """The field-data outputs (residuals, kernel dimension, method used, ...) on stderr."""
    for o in spec.outputs:
        key = o.name.replace("{name}", str(options.get("name")))
        if o.where == "field" and key in out.field_data:
            progress(f"{key}: {_shown(out.field_data[key])}")


def cmd_operation(args: argparse.Namespace, progress: Progress) -> None:
    """Run the filter of ``args.operation`` with the flags' values; write -o, --png, --gif."""
    from . import filters

    spec = ops.get(args.operation).spec
    func = getattr(filters, spec.name)
    takes = _filter_takes(spec)
    meshes = []
    for surface in spec.surfaces:
        meshes.append(_load(getattr(args, surface), args))
        progress(f"read {getattr(args, surface)}: {meshes[-1].n_points} points, "
                 f"{meshes[-1].n_cells} cells")
    options = {o.name: _option_value(spec, o, getattr(args, f"option_{o.name}"))
               for o in spec.options if _exposed(spec, o)}
    extra: dict[str, Any] = _cache_kw(args) if "cache" in takes else {}
    if "progress_bar" in takes:
        extra["progress_bar"] = not args.quiet
    inputs: dict[str, Any] = {}
    for inp in spec.inputs:
        value = getattr(args, f"input_{inp.name}")
        if value is not None and inp.kind == "point_ids":
            value = _point_ids(value, f"--{inp.name.replace('_', '-')}")
        elif value is not None and inp.kind == "point_scalars":
            meshes[inp.surface], value = _point_scalar(meshes[inp.surface], value)
        inputs[inp.name] = value
    if spec.name == "flow" and inputs["field"] is None:
        progress("no --field: flowing along the first AKVF")
        meshes[0] = filters.akvf(meshes[0], 1, n_functions=options["n_functions"],
                                 progress_bar=not args.quiet, **_cache_kw(args))
        inputs["field"] = "akvf_0"
    shown = ", ".join(f"{k}={v}" for k, v in options.items() if v not in (None, [], ()))
    progress(f"{spec.name}: {shown}")
    out = func(*meshes, **inputs, **options, **extra)
    _report(spec, out, options, progress)
    if args.output:
        _save(out, args.output, progress)
    if getattr(args, "png", None):
        png = Path(args.png)
        for k, field in enumerate(_new_fields(spec, out)):
            _render(out, field, str(png if k == 0 else png.with_name(
                f"{png.stem}_{k}{png.suffix}")), args, progress)
    if getattr(args, "gif", None):
        from .io import output_file
        from .render import animate_flow

        progress(f"animating to {args.gif}")
        times = args.option_t if isinstance(args.option_t, list) else [args.option_t]
        with output_file(args.gif) as tmp:
            animate_flow(meshes[0], inputs["f"], times, tmp, field=inputs["field"],
                         n_functions=options["n_functions"], method=options["method"],
                         progress=not args.quiet)


# --------------------------------------------------------------------------------------------
# the other subcommands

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
    from .io import output_file, write_mesh
    from .render import plot_field

    out_dir = Path(args.output_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    mesh = datasets.default_mesh()
    progress(f"embedded default mesh (vase): {mesh.n_points} points, {mesh.n_cells} cells")
    progress("computing 2 approximately Killing vector fields")
    out = akvf(mesh, 2)
    res = out.field_data["akvf_residuals"]
    progress(f"residuals: {res[0]:.3g} (the rotation about the axis), {res[1]:.3g}")
    with output_file(out_dir / "demo_akvf.png") as tmp:
        plot_field(out, "akvf_0", screenshot=tmp, n_seeds=80, arrowheads=True,
                   title=f"AKVF 0 on the vase (residual {res[0]:.2g})")
    progress(f"wrote {out_dir / 'demo_akvf.png'}")
    out.point_data["bump"] = np.exp(-8 * np.sum((out.points - [0.7, 0.0, 0.2]) ** 2, axis=1))
    out = flow(out, "bump", np.pi / 2, field="akvf_0", name="bump_flowed")
    write_mesh(out, out_dir / "demo.vtp")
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

    for spec in (op.spec for name, op in ops.OPERATIONS.items()
                 if name not in NOT_ON_THE_COMMAND_LINE):
        add_operation(sub, common, spec)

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
        check_arguments(args)
        status = args.func(args, progress)
    except (ValueError, TypeError, OSError, EigenSolverError, MissingExtraError) as exc:
        # the hint only where --repair exists (not to someone running fvfviz repair)
        hint = (" (on the command line: --repair)"
                if "fvf_repair" in str(exc) and "repair" in vars(args) else "")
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
