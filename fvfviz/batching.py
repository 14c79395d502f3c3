"""One filter chain over many meshes, on Dask's distributed scheduler (the ``[batch]`` extra).

``fvfviz.batch(inputs, steps, output_dir)`` and ``fvfviz batch`` run a chain such as
repair → akvf → render on every mesh of a folder, a glob or a list, and write

- per mesh, ``<name>.vtp`` (the chain's last mesh, every array kept), ``<name>.png`` when the
  chain renders, and ``<name>.json``: the mesh's row of the summary with its *content key*;
- one ``summary.csv``: mesh, vertices, faces, AKVF residuals, timings per step, status
  (``done`` or ``failed``), whether the row was taken from an earlier run, warnings, error.

The content key is a hash of the input file's bytes, of the chain (step names and options, or
the source of a Python callable) and of the fvfviz version. A mesh whose ``<name>.json`` holds
its current key, with its outputs as recorded there (size and SHA-256: a truncated or altered
output runs the mesh again, with a warning), is skipped (a failure is remembered too, until the
file or the chain changes or ``retry_failed=True``). Every file is written under a temporary
name and renamed into place, the ``.json`` last, so a crash or Ctrl-C never leaves a file that
looks finished. A mesh that fails is recorded with its error and the others go on; a mesh whose
worker dies (killed, out of memory) is run again on another worker, up to ``allowed_failures``
times.

By default a ``distributed.LocalCluster`` is started, sized to the machine (one worker per core,
one thread each, BLAS capped to the cores per worker); ``scheduler="tcp://host:8786"`` uses an
existing cluster instead, with no other change. Workers share the on-disk cache of bases
(``cache=``, default ``<output_dir>/.fvfviz-cache``).

A declarative chain is a TOML (or JSON) file::

    output = "results"            # optional: the output folder
    inputs = ["scans/*.ply"]      # optional: what to run on

    [[steps]]
    filter = "repair"

    [[steps]]
    filter = "akvf"
    n_fields = 3

    [[steps]]
    filter = "render"             # <name>.png
    field = "akvf_0"

A step's keys are the filter's keyword arguments (``fvfviz.filters``; ``render`` takes those of
:func:`fvfviz.render.plot_field`). For ``flow``, ``f = "x"`` (``"y"``, ``"z"``) flows a coordinate.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import glob
import hashlib
import inspect
import json
import logging
import os
import sys
import time
import traceback
import uuid
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pyvista as pv

from . import __version__
from ._bridge import coordinate_function
from ._extras import require
from .core.cache import atomic_path

__all__ = ["BatchResult", "Step", "batch", "collect_inputs", "load_spec", "parse_steps"]

log = logging.getLogger(__name__)

#: file types taken from a folder (and from a glob)
MESH_SUFFIXES = (".obj", ".ply", ".off", ".stl", ".vtp", ".vtk", ".vtu")
#: the columns of the summary table, in order
COLUMNS = ("mesh", "name", "status", "skipped", "vertices", "faces", "residuals", "seconds",
           "step_seconds", "output", "png", "warnings", "error", "worker", "key", "output_size",
           "output_sha256", "png_size", "png_sha256")
#: the output columns of a row, each with ``<column>_size`` and ``<column>_sha256`` beside it
OUTPUT_COLUMNS = ("output", "png")
#: the field-data array of each output holding its content key
KEY_ARRAY = "fvfviz_batch_key"
#: environment of the workers of the default LocalCluster (BLAS sizes its pool on start-up)
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


# --------------------------------------------------------------------------- the chain

@dataclass(frozen=True)
class Step:
    """One step of a chain: a filter of :mod:`fvfviz.filters` by name with its options,
    ``render`` (a PNG), or a Python callable ``mesh -> mesh``.

    Parameters
    ----------
    name : str
        ``"akvf"``, ``"flow"``, ``"repair"``, ... (the accessor ``fvf_<name>``), ``"render"``, or
        the callable's name.
    options : mapping
        Keyword arguments of the filter.
    func : callable, optional
        For a Python step: called as ``func(mesh)`` and must return a ``pyvista.PolyData``.
    """

    name: str
    options: Mapping[str, Any] = field(default_factory=dict)
    func: Callable[[pv.PolyData], pv.PolyData] | None = None

    def describe(self) -> str:
        """A stable text of the step for the content key (the source of a callable, when
        Python can find it, else its qualified name)."""
        if self.func is not None:
            f: Any = self.func
            bound = ""
            while isinstance(f, functools.partial):  # its arguments, then the function's source
                bound += repr((f.args, sorted(f.keywords.items())))
                f = f.func
            try:
                body = inspect.getsource(f)
            except (OSError, TypeError):
                body = ""
            who = f"{getattr(f, '__module__', '')}.{getattr(f, '__qualname__', type(f).__name__)}"
            return f"callable {who}{bound}\n{body}"
        return json.dumps({"filter": self.name, **self.options}, sort_keys=True,
                          default=_plain)


def _plain(obj: Any) -> Any:
    """Options as JSON for the content key: arrays in full (their repr elides the middle)."""
    return obj.tolist() if hasattr(obj, "tolist") else repr(obj)


def _filters() -> dict[str, Callable[..., Any]]:
    """The chain's named steps: every registered accessor ``fvf_<name>`` by ``<name>``."""
    from . import filters, meshing, render  # noqa: F401  (importing them registers the accessors)
    from ._accessors import REGISTERED
    from .ops import OPERATIONS

    steps = {name.removeprefix("fvf_"): func for name, func in REGISTERED.items()}
    # operations on several surfaces (transport, joint design) and sample need a second
    # dataset; streamlines and glyphs return lines and arrows, not the mesh
    unusable = [n for n, op in OPERATIONS.items() if op.spec.surfaces != ("mesh",)]
    for name in (*unusable, "sample", "streamlines", "glyphs"):
        steps.pop(name, None)
    return steps


def _render_options() -> set[str]:
    from .render import field_plotter, plot_field

    names = set(inspect.signature(plot_field).parameters) | set(
        inspect.signature(field_plotter).parameters)
    return names - {"mesh", "screenshot", "kwargs", "off_screen", "plotter"}


def _check_step(step: Step, filters: Mapping[str, Callable[..., Any]]) -> Step:
    if step.func is not None:
        if not callable(step.func):
            raise TypeError(f"step {step.name!r}: func must be callable.")
        return step
    opts = dict(step.options)
    if step.name == "render":
        unknown = sorted(set(opts) - _render_options())
        if unknown:
            raise ValueError(f"step 'render': unknown option(s) {unknown}; it takes "
                             f"{sorted(_render_options())}.")
        return step
    if step.name not in filters:
        raise ValueError(f"unknown step {step.name!r}: use one of {sorted([*filters, 'render'])} "
                         f"or a Python callable mesh -> mesh.")
    sig = inspect.signature(filters[step.name])
    for fixed in ("inplace", "progress_bar"):
        if fixed in opts:
            raise ValueError(f"step {step.name!r}: {fixed} is set by the batch runner, drop it.")
    try:
        sig.bind(None, **opts)
    except TypeError as exc:
        raise ValueError(f"step {step.name!r}: {exc} (its options are "
                         f"{list(sig.parameters)[1:]}).") from None
    from .ops import OPERATIONS

    if step.name in OPERATIONS:  # the operation's own checks of each value, before any work
        spec = OPERATIONS[step.name].spec
        try:
            spec.check_options({k: v for k, v in opts.items()
                                if k in {o.name for o in spec.options}})
        except (TypeError, ValueError) as exc:
            raise ValueError(f"step {step.name!r}: {exc}") from None
    return step


def parse_steps(steps: Iterable[Any]) -> list[Step]:
    """Validate a chain before any work.

    Parameters
    ----------
    steps : iterable
        Each a :class:`Step`, a filter name (``"repair"``), a mapping ``{"filter": name,
        **options}``, a pair ``(name, options)`` or a callable ``mesh -> mesh``.

    Returns
    -------
    list of Step

    Raises
    ------
    ValueError
        For an empty chain, an unknown step or option, or a missing required option.
    TypeError
        For a step of another type.
    """
    if isinstance(steps, (str, Mapping)):
        steps = [steps]
    filters = _filters()
    out: list[Step] = []
    for i, s in enumerate(steps):
        if isinstance(s, Step):
            step = s
        elif isinstance(s, str):
            step = Step(s)
        elif isinstance(s, Mapping):
            opts = dict(s)
            name = opts.pop("filter", None)
            if not isinstance(name, str):
                raise ValueError(f"step {i}: a mapping needs 'filter' = a step name, got {s!r}.")
            step = Step(name, opts)
        elif isinstance(s, tuple) and len(s) == 2 and isinstance(s[0], str) \
                and isinstance(s[1], Mapping):
            step = Step(s[0], dict(s[1]))
        elif callable(s):
            inner = s.func if isinstance(s, functools.partial) else s
            step = Step(getattr(inner, "__name__", "callable"), {}, s)
        else:
            raise TypeError(f"step {i}: expected a filter name, a mapping, a (name, options) "
                            f"pair or a callable, got {type(s).__name__}.")
        out.append(_check_step(step, filters))
    if not out:
        raise ValueError("the chain has no steps.")
    return out


def load_spec(path: str | os.PathLike) -> dict[str, Any]:
    """Read a chain file (TOML, or JSON for ``.json``): ``steps`` (required), ``inputs`` and
    ``output`` (optional).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    dict
        ``{"steps": list of Step, "inputs": list of str or None, "output": str or None}``;
        relative ``inputs`` and ``output`` are taken from the file's folder.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no such chain file: {p}")
    try:
        if p.suffix.lower() == ".json":
            data = json.loads(p.read_text())
        else:
            try:
                import tomllib
            except ModuleNotFoundError:  # Python 3.10
                tomllib = require("tomli", "batch", "a TOML chain file")
            data = tomllib.loads(p.read_text())
    except ValueError as exc:  # JSONDecodeError and TOMLDecodeError are ValueErrors
        raise ValueError(f"{p}: not a valid chain file ({exc}).") from None
    if not isinstance(data, dict) or "steps" not in data:
        raise ValueError(f"{p}: a chain file needs a list of [[steps]] tables.")
    unknown = sorted(set(data) - {"steps", "inputs", "output"})
    if unknown:
        raise ValueError(f"{p}: unknown key(s) {unknown}; a chain file holds steps, inputs, output.")
    inputs = data.get("inputs")
    if isinstance(inputs, str):
        inputs = [inputs]
    here = p.resolve().parent
    return {"steps": parse_steps(data["steps"]),
            "inputs": [str(here / i) for i in inputs] if inputs is not None else None,
            "output": str(here / data["output"]) if data.get("output") else None}


# --------------------------------------------------------------------------- the inputs

def collect_inputs(inputs: str | os.PathLike | Iterable[str | os.PathLike]) -> list[Path]:
    """The mesh files of folders (their files with a mesh suffix, :data:`MESH_SUFFIXES`),
    globs (``"scans/**/*.ply"``) and files, in the order given (folders and globs sorted),
    each once.

    Parameters
    ----------
    inputs : path, glob or iterable of them

    Returns
    -------
    list of Path
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    found: list[Path] = []
    for item in inputs:
        text = os.fspath(item)
        p = Path(text)
        if p.is_dir():
            found += sorted(q for q in p.iterdir() if q.suffix.lower() in MESH_SUFFIXES
                            and q.is_file())
        elif p.is_file():
            found.append(p)
        elif glob.has_magic(text):
            hits = sorted(Path(h) for h in glob.glob(text, recursive=True) if Path(h).is_file())
            if not hits:
                raise FileNotFoundError(f"no file matches {text!r}.")
            found += hits
        else:
            raise FileNotFoundError(f"no such mesh file or folder: {text}")
    unique = list(dict.fromkeys(q.resolve() for q in found))
    if not unique:
        raise ValueError(f"no mesh files in {[os.fspath(i) for i in inputs]} (looked for "
                         f"{', '.join(MESH_SUFFIXES)}).")
    return unique


def output_names(paths: Sequence[Path]) -> list[str]:
    """One output name per input: its stem, or its path from the inputs' common folder (with
    ``/`` as ``__``) where stems repeat, and its suffix too where that still repeats."""
    stems = [p.stem for p in paths]
    if len(set(stems)) == len(stems):
        return stems
    root = Path(os.path.commonpath([str(p.parent) for p in paths]))
    names = ["__".join(p.relative_to(root).with_suffix("").parts) for p in paths]
    if len(set(names)) < len(names):
        names = ["__".join(p.relative_to(root).parts).replace(".", "_") for p in paths]
    return names


def content_key(path: Path, steps: Sequence[Step]) -> str:
    """SHA-256 of the input's bytes, the chain and the fvfviz version (hex, 24 digits)."""
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    h.update(f"\0fvfviz {__version__}\0".encode())
    for s in steps:
        h.update(s.describe().encode())
        h.update(b"\0")
    return h.hexdigest()[:24]


# --------------------------------------------------------------------------- one mesh

@dataclass(frozen=True)
class Job:
    """What a worker needs for one mesh (picklable)."""

    path: str
    name: str
    key: str
    output_dir: str
    steps: tuple[Step, ...]
    cache: str | None
    blas_threads: int | None


def _flow_function(mesh: pv.PolyData, opts: dict[str, Any]) -> tuple[pv.PolyData, dict[str, Any]]:
    """``f = "x"`` (``y``, ``z``) of a flow step: that coordinate as a point array (unless the
    mesh has a point array of that name)."""
    f = opts.get("f")
    if isinstance(f, str) and f in ("x", "y", "z") and f not in mesh.point_data:
        mesh, name = coordinate_function(mesh, f)
        opts = {**opts, "f": name}
    return mesh, opts


def _run_step(mesh: pv.PolyData, step: Step, job: Job, png: Path) -> pv.PolyData:
    if step.func is not None:
        out = step.func(mesh)
        if not isinstance(out, pv.PolyData):
            raise TypeError(f"step {step.name!r} returned {type(out).__name__}, not a "
                            f"pyvista.PolyData.")
        return out
    if step.name == "render":
        from .render import plot_field

        with atomic_path(png) as tmp:
            plot_field(mesh, screenshot=tmp, **step.options)
        return mesh
    func = _filters()[step.name]
    opts = dict(step.options)
    params = inspect.signature(func).parameters
    if "cache" in params and "cache" not in opts and job.cache is not None:
        opts["cache"] = job.cache
    if "progress_bar" in params:
        opts["progress_bar"] = False
    if step.name == "flow":
        mesh, opts = _flow_function(mesh, opts)
    return func(mesh, **opts)


def _blas_limit(threads: int | None) -> contextlib.AbstractContextManager[Any]:
    if threads is None:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=threads, user_api="blas")


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def run_job(job: Job) -> dict[str, Any]:
    """Run the chain on one mesh and write its outputs; never raises for a bad mesh.

    Parameters
    ----------
    job : Job

    Returns
    -------
    dict
        The mesh's summary row (:data:`COLUMNS`); ``status`` is ``"done"`` or ``"failed"``.
    """
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    from .io import read_mesh, write_mesh

    out_dir = Path(job.output_dir)
    vtp, png, side = (out_dir / f"{job.name}{s}" for s in (".vtp", ".png", ".json"))
    row: dict[str, Any] = {"mesh": job.path, "name": job.name, "key": job.key, "skipped": False,
                           "worker": _worker_name(), "output": "", "png": "", "error": ""}
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    stage = "read"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _blas_limit(job.blas_threads):
                t0 = time.perf_counter()
                mesh = read_mesh(job.path)
                timings["read"] = time.perf_counter() - t0
                row["vertices"], row["faces"] = mesh.n_points, mesh.n_cells
                for i, step in enumerate(job.steps):
                    stage = f"step {i} ({step.name})"
                    t0 = time.perf_counter()
                    mesh = _run_step(mesh, step, job, png)
                    timings[f"{i}:{step.name}"] = time.perf_counter() - t0
                stage = "write"
                row["vertices"], row["faces"] = mesh.n_points, mesh.n_cells
                res = mesh.field_data.get("akvf_residuals")
                row["residuals"] = "" if res is None else " ".join(f"{r:.6g}" for r in np.ravel(res))
                mesh = mesh.copy(deep=False)
                mesh.field_data[KEY_ARRAY] = [job.key]
                write_mesh(mesh, vtp)  # in memory, then Python's write: a full disk is an error
            row["output"] = vtp.name
            row["png"] = png.name if any(s.name == "render" and s.func is None
                                         for s in job.steps) else ""
            for col in OUTPUT_COLUMNS:
                if row[col]:
                    row[f"{col}_size"], row[f"{col}_sha256"] = file_digest(out_dir / row[col])
            row["status"] = "done"
        except Exception as exc:
            row["status"] = "failed"
            row["error"] = f"{stage}: {type(exc).__name__}: {exc}"
            log.debug("%s failed:\n%s", job.path, traceback.format_exc())
        row["warnings"] = " | ".join(dict.fromkeys(
            f"{w.category.__name__}: {w.message}" for w in caught))
    row["seconds"] = round(time.perf_counter() - t_all, 3)
    row["step_seconds"] = " ".join(f"{k}={v:.3f}" for k, v in timings.items())
    write_row(side, row)
    return row


def write_row(path: Path, row: Mapping[str, Any]) -> None:
    """The mesh's summary row as ``<name>.json``, written atomically (last, after its outputs)."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(dict(row), indent=1, default=str))


def file_digest(path: Path) -> tuple[int, str]:
    """The size in bytes and the SHA-256 (hex) of a file.

    Parameters
    ----------
    path : Path
    """
    h = hashlib.sha256()
    size = 0
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
            size += len(chunk)
    return size, h.hexdigest()


def _output_mismatch(out_dir: Path, row: Mapping[str, Any]) -> str:
    """Why the outputs a row names are not the files it recorded (missing, another size or
    SHA-256, no record), or ``""`` when they are."""
    for col in OUTPUT_COLUMNS:
        name = row.get(col)
        if not name:
            continue
        path = out_dir / str(name)
        size, sha = row.get(f"{col}_size"), row.get(f"{col}_sha256")
        try:
            actual = path.stat().st_size
        except OSError:
            return f"{path} is missing"
        if not isinstance(size, int) or not isinstance(sha, str):
            return f"the row of {path} records no size and SHA-256 (an older fvfviz wrote it)"
        if actual != size:
            return f"{path} has {actual} bytes, {size} were written"
        try:
            got = file_digest(path)[1]
        except OSError as exc:
            return f"{path} cannot be read ({exc.strerror or exc})"
        if got != sha:
            return f"{path} is not the file written (its SHA-256 differs)"
    return ""


def row_on_disk(job: Job, *, warn: bool = False) -> dict[str, Any] | None:
    """The row ``<name>.json`` holds for this very job (same content key), if its outputs are
    the files it recorded (same size and SHA-256); None otherwise (with ``warn``, a warning
    says which output differs).

    Parameters
    ----------
    job : Job
    warn : bool, default: False
    """
    side = Path(job.output_dir) / f"{job.name}.json"
    try:
        row = json.loads(side.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(row, dict) or row.get("key") != job.key \
            or row.get("status") not in ("done", "failed"):
        return None
    why = _output_mismatch(Path(job.output_dir), row)
    if why:
        if warn:
            warnings.warn(f"{why}: running {job.name} again.", stacklevel=3)
        return None
    return row


def finished_row(job: Job, *, retry_failed: bool) -> dict[str, Any] | None:
    """The row of an earlier run of this very job if it need not run again (marked
    ``skipped``): done with its outputs present, or failed (unless ``retry_failed``)."""
    row = row_on_disk(job, warn=True)
    if row is None or (retry_failed and row["status"] == "failed"):
        return None
    return {**row, "skipped": True}


# --------------------------------------------------------------------------- the run

@dataclass
class BatchResult:
    """The outcome of :func:`batch`.

    Attributes
    ----------
    rows : list of dict
        One per input mesh, in input order (:data:`COLUMNS`).
    summary : Path
        The summary table written.
    dashboard : str or None
        The Dask dashboard's address.
    """

    rows: list[dict[str, Any]]
    summary: Path
    dashboard: str | None = None

    @property
    def failed(self) -> list[dict[str, Any]]:
        """The rows of meshes that failed."""
        return [r for r in self.rows if r["status"] == "failed"]

    @property
    def n_done(self) -> int:
        """Meshes whose outputs are there (computed now or before)."""
        return sum(r["status"] == "done" for r in self.rows)

    @property
    def n_skipped(self) -> int:
        """Meshes taken from an earlier run."""
        return sum(bool(r["skipped"]) for r in self.rows)


def write_summary(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """The summary table (CSV, columns :data:`COLUMNS`), written atomically."""
    with atomic_path(path) as tmp:
        with tmp.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({c: r.get(c, "") for c in COLUMNS})


def _killed_row(job: Job, exc: BaseException) -> dict[str, Any]:
    row = {"mesh": job.path, "name": job.name, "key": job.key, "status": "failed",
           "skipped": False, "error": f"the worker died while running it ({type(exc).__name__}: "
                                      f"{exc}); out of memory?", "output": "", "png": ""}
    write_row(Path(job.output_dir) / f"{job.name}.json", row)
    return row


@contextlib.contextmanager
def _own_environ() -> Iterator[None]:
    """The process's environment as it was, after the run: a nanny writes its workers'
    variables (OMP_NUM_THREADS, ...) into its own process's ``os.environ`` before spawning them.
    During the run, an inherited MALLOC_TRIM_THRESHOLD_ (from an earlier Dask cluster in this
    process) is removed, so the workers do not inherit it either."""
    saved = dict(os.environ)
    os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


@contextlib.contextmanager
def _sigint_for_this_thread_only() -> Iterator[None]:
    """SIGINT blocked in the threads started in the block (a LocalCluster's event loop, the
    threads it starts and restarts worker processes from) and so in those processes: a Ctrl-C
    (sent by the terminal to every process of the group) is the main process's to handle, which
    then closes the workers. Without it each worker printed its KeyboardInterrupt traceback
    (~35 lines for two). This thread's mask is put back at the end of the block; a SIGINT that
    came during the block is then delivered here. A no-op off the main thread or without
    ``pthread_sigmask``.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(signal, "pthread_sigmask"):
        yield
        return
    from multiprocessing import resource_tracker

    # started now: starting it later (at the first worker's spawn) unblocks SIGINT in the
    # spawning thread (CPython's bpo-33613 mask dance), and every worker would get it again
    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def _client(scheduler: str | Any | None, n_workers: int | None, threads_per_worker: int,
            blas_threads: int | None, allowed_failures: int) -> Iterator[tuple[Any, int | None]]:
    """A Dask client on the given scheduler (an address or a ``distributed`` cluster), or on a
    LocalCluster sized to the machine; yields ``(client, BLAS threads per task)``."""
    import dask
    from distributed import Client, LocalCluster

    # Dask starts workers with MALLOC_TRIM_THRESHOLD_=65536, which also fixes glibc's mmap
    # threshold: every large temporary is then fresh pages (the AKVF ran 30% slower in a worker)
    environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
               if k != "MALLOC_TRIM_THRESHOLD_"}
    with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures,
                          "distributed.nanny.pre-spawn-environ": environ}), _own_environ():
        if scheduler is not None:
            with Client(scheduler) as client:
                yield client, blas_threads
            return
        cores = os.cpu_count() or 1
        workers = n_workers or max(1, cores // threads_per_worker)
        blas = blas_threads or max(1, cores // (workers * threads_per_worker))
        env = {v: str(blas) for v in _THREAD_VARS}
        env["VTK_DEFAULT_OPENGL_WINDOW"] = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW") or \
            "vtkEGLRenderWindow"
        with _sigint_for_this_thread_only():
            cluster = LocalCluster(n_workers=workers, threads_per_worker=threads_per_worker,
                                   processes=True, dashboard_address=":0", env=env)
        dask_log = logging.getLogger("distributed")
        level = dask_log.level
        try:
            with cluster, Client(cluster) as client:
                try:
                    yield client, blas
                except KeyboardInterrupt:  # the summary says "interrupted": the closing is noise
                    _quiet_workers(client)
                    dask_log.setLevel(logging.CRITICAL)  # a nanny's "still alive, killing"
                    raise
        finally:
            dask_log.setLevel(level)


def batch(inputs: str | os.PathLike | Iterable[str | os.PathLike], steps: Iterable[Any],
          output_dir: str | os.PathLike, *, scheduler: str | Any | None = None,
          n_workers: int | None = None, threads_per_worker: int = 1,
          blas_threads: int | None = None, cache: str | os.PathLike | bool = True,
          resume: bool = True, retry_failed: bool = False, allowed_failures: int = 3,
          summary: str = "summary.csv", progress: bool | Callable[[str], None] = False
          ) -> BatchResult:
    """Run one filter chain on many meshes with Dask (see the module's documentation).

    Parameters
    ----------
    inputs : path, glob or iterable of them
        Mesh files, folders (their mesh files) and globs.
    steps : iterable
        The chain (see :func:`parse_steps`), checked before any work.
    output_dir : path
        Where the per-mesh outputs and the summary go (created).
    scheduler : str or distributed cluster, optional
        An existing scheduler's address (``"tcp://host:8786"``) or cluster object; default: a
        ``LocalCluster`` started for the run and closed after it.
    n_workers : int, optional
        Workers of the LocalCluster (default: one per ``threads_per_worker`` cores).
    threads_per_worker : int, default: 1
        Meshes run at once per worker of the LocalCluster. With more than one, the BLAS limit
        and the recorded warnings are shared by the meshes running in the same process.
    blas_threads : int, optional
        BLAS threads per running mesh; default: the cores per worker thread with the
        LocalCluster, left to the workers with an existing scheduler.
    cache : path or bool, default: True
        The on-disk bases cache the workers share: True for ``<output_dir>/.fvfviz-cache``, a
        directory, or False for none.
    resume : bool, default: True
        Skip meshes whose outputs hold their current content key.
    retry_failed : bool, default: False
        Run again the meshes that failed before with the same content key.
    allowed_failures : int, default: 3
        Worker deaths a mesh may cause before it is recorded as failed, with the LocalCluster
        (an existing scheduler applies its own ``distributed.scheduler.allowed-failures``).
    summary : str, default: "summary.csv"
        File name of the summary table in ``output_dir``.
    progress : bool or callable, default: False
        A bar over meshes on stderr (True) or a callable receiving one line per finished mesh.

    Returns
    -------
    BatchResult
    """
    report = _reporter(progress)
    chain = tuple(parse_steps(steps))
    paths = collect_inputs(inputs)
    for module in ("distributed", "threadpoolctl"):
        require(module, "batch", "fvfviz batch")
    for name, value in (("threads_per_worker", threads_per_worker),
                        ("allowed_failures", allowed_failures)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}.")
    for name, opt in (("n_workers", n_workers), ("blas_threads", blas_threads)):
        if opt is not None and (isinstance(opt, bool) or not isinstance(opt, int) or opt < 1):
            raise ValueError(f"{name} must be a positive integer or None, got {opt!r}.")
    if not isinstance(summary, str) or Path(summary).name != summary or \
            not summary.endswith(".csv"):
        raise ValueError(f"summary must be a file name ending in .csv, got {summary!r}.")
    out = Path(output_dir)
    if cache is True:
        cache_dir: str | None = str((out / ".fvfviz-cache").resolve())
    elif cache is False or cache is None:
        cache_dir = None
    elif isinstance(cache, (str, os.PathLike)):
        cache_dir = str(Path(cache).expanduser().resolve())
    else:
        raise TypeError(f"cache must be a directory or a bool, got {type(cache).__name__}.")
    outside = [p for p in paths if out.resolve() not in p.parents]
    if len(outside) < len(paths):
        log.info("ignoring %d input(s) inside the output folder %s", len(paths) - len(outside), out)
        paths = outside
        if not paths:
            raise ValueError(f"every input is inside the output folder {out}: give another -o.")
    out.mkdir(parents=True, exist_ok=True)
    names = output_names(paths)
    rows: list[dict[str, Any] | None] = [None] * len(paths)
    jobs = [Job(str(p), n, content_key(p, chain), str(out.resolve()), chain, cache_dir, None)
            for p, n in zip(paths, names, strict=True)]
    todo = []
    for i, job in enumerate(jobs):
        prev = finished_row(job, retry_failed=retry_failed) if resume else None
        if prev is not None:
            rows[i] = prev
        else:
            todo.append(i)

    def table(pending: str, *, from_disk: bool) -> list[dict[str, Any]]:
        return [r if r is not None else (row_on_disk(j) if from_disk else None) or {
            "mesh": j.path, "name": j.name, "key": j.key, "status": pending, "skipped": False}
            for r, j in zip(rows, jobs, strict=True)]

    report.start(len(todo))
    dashboard = None
    try:
        if todo:
            with _client(scheduler, n_workers, threads_per_worker, blas_threads,
                         allowed_failures) as (client, blas):
                dashboard = client.dashboard_link
                report(f"dashboard: {dashboard}" if dashboard else "dashboard: not available")
                report(f"{len(todo)} mesh(es) to run, {len(paths) - len(todo)} up to date")
                _run(client, [replace(jobs[i], blas_threads=blas) for i in todo], todo, rows,
                     report, lambda: write_summary(out / summary, table("pending", from_disk=False)))
    finally:  # after an interrupt, what the workers finished is on disk even if not reported
        done = table("not run", from_disk=True)
        write_summary(out / summary, done)
        report.close()
    return BatchResult(done, out / summary, dashboard)


#: seconds between rewrites of the summary table while a run goes on
SUMMARY_EVERY = 10.0


def _run(client: Any, jobs: list[Job], slots: list[int], rows: list[dict[str, Any] | None],
         report: _Reporter, flush: Callable[[], None]) -> None:
    from distributed import as_completed

    last = time.monotonic()

    futures = {client.submit(run_job, job, pure=False,
                             key=f"fvfviz-{job.name}-{uuid.uuid4().hex[:12]}"):
               (slot, job) for slot, job in zip(slots, jobs, strict=True)}
    try:
        for fut in as_completed(futures):
            slot, job = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # KilledWorker after allowed_failures deaths, and the like
                row = _killed_row(job, exc)
            rows[slot] = row
            report.mesh(row)
            if time.monotonic() - last > SUMMARY_EVERY:  # the table follows a long run
                flush()
                last = time.monotonic()
    except BaseException:
        client.cancel(list(futures))
        raise


def _silence_dask_logs() -> None:
    """Dask's log records off in this process (a worker's, after an interrupt)."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)


def _quiet_workers(client: Any) -> None:
    """After Ctrl-C: the workers' Dask logs off (their shutdown's cancelled tasks and lost
    heartbeats, with tracebacks, are noise once the summary says "interrupted"); at most 2 s."""
    with contextlib.suppress(Exception):
        client.sync(client._run, _silence_dask_logs, callback_timeout=2)


class _Reporter:
    """The run's progress: a tqdm bar over meshes, lines to a callable, or nothing."""

    def __init__(self, enabled: bool, sink: Callable[[str], None] | None) -> None:
        self.enabled, self.sink = enabled, sink
        self.bar: Any = None

    def start(self, total: int) -> None:
        """A bar over ``total`` meshes (with no callable given)."""
        if self.enabled and self.sink is None and total:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, unit="mesh", desc="fvfviz batch", file=sys.stderr)

    def __call__(self, line: str) -> None:
        if not self.enabled:
            return
        if self.sink is not None:
            self.sink(line)
        else:
            from tqdm.auto import tqdm

            tqdm.write(f"fvfviz batch: {line}", file=sys.stderr)

    def mesh(self, row: Mapping[str, Any]) -> None:
        what = row["status"] if not row.get("error") else f"{row['status']}: {row['error']}"
        if self.bar is not None:
            self.bar.update(1)
            if row["status"] != "done":
                self(f"{row['name']} {what}")
        else:
            self(f"{row['name']} {what} ({row.get('seconds', '?')} s)")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _reporter(progress: bool | Callable[[str], None]) -> _Reporter:
    if callable(progress):
        return _Reporter(True, progress)
    if not isinstance(progress, bool):
        raise TypeError(f"progress must be a bool or a callable, got {type(progress).__name__}.")
    return _Reporter(progress, None)
