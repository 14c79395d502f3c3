"""fvfviz benchmarks: bases + operators + AKVF against the eigen-solvers a user would pick.

Each case runs in a fresh subprocess (so its peak RSS is its own) and every baseline is measured
in the same run, so the table reports ratios on this machine, not absolute claims.

    python benchmarks/run.py                 # 10k and 41k vertices, N_f = N_D = 200, 2 runs each
    python benchmarks/run.py --meshes sphere5 sphere6 sphere7 torus200k   # up to 205k vertices
    python benchmarks/run.py --real          # also the shared real meshes (if ../shared exists)
    python benchmarks/run.py --meshes sphere6 --k 100 200 300 400 --name nsweep  # an N sweep

Writes ``benchmarks/results/<name>.json``, ``.md`` and ``.csv`` (default name ``latest``).

The ``fvfviz_tensor`` case measures the operator tensor against the machine's floor: its nominal
operations (``0.75 · 2 |X| N_D N_f²``, the count before the symmetries of issue 31, so exact
savings show up as a higher effective rate), its time, a float32 ``sgemm`` of 4096² measured in
the same process just before (best of two) and again just after, and the effective rate
(nominal operations over the time); also the same ratio per second of CPU time (the tensor's
and a 4096² ``sgemm``'s, all threads), which other work on a shared machine disturbs less.

The ``fvfviz_flow`` case measures a long flow by characteristics (``flow_trace_counted``): the
rotation about z (on the round sphere of a sphere mesh's connectivity, where ``x ∘ Φ^t`` has the
closed form ``x cos t - y sin t``; on other meshes its tangent part) for times that move the
fastest points 1, 4, 16 and 64 bounding-box diagonals. It reports seconds per vertex per
diagonal travelled, the tracer's counted work (face crossings and located points per vertex) and
the error against the closed form, and, as the baseline in the same run, the trace without
composed steps at 1 and 4 diagonals (its cost grows with the distance at the full per-crossing
price). It runs on the meshes up to 164k vertices, at the first N only.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SHARED = HERE.parent.parent / "shared" / "meshes"


def bumpy_sphere(level: int):
    import numpy as np

    from fvfviz.core import shapes

    v, f = shapes.icosphere(level)
    rng = np.random.default_rng(0)
    centers = rng.standard_normal((8, 3))
    bump = sum(0.15 * np.exp(-3 * np.sum((v - c / np.linalg.norm(c)) ** 2, 1)) for c in centers)
    return v * (1 + bump)[:, None], f


def bumpy_torus(n_u: int):
    """A torus of revolution with n_u × n_u/2 vertices and a few bumps (genus 1: harmonic fields)."""
    import numpy as np

    from fvfviz.core import shapes

    v, f = shapes.torus(n_u, n_u // 2)
    rng = np.random.default_rng(1)
    centers = v[rng.choice(len(v), 6, replace=False)]
    bump = sum(0.1 * np.exp(-8 * np.sum((v - c) ** 2, 1)) for c in centers)
    return v * (1 + bump)[:, None], f


#: Synthetic meshes by name: icosphere levels 5/6/7 (10k/41k/164k vertices), a 205k and a 1M torus.
SYNTHETIC = {"sphere5": lambda: bumpy_sphere(5), "sphere6": lambda: bumpy_sphere(6),
             "sphere7": lambda: bumpy_sphere(7), "torus200k": lambda: bumpy_torus(640),
             "torus1m": lambda: bumpy_torus(1414)}
LARGE = {"sphere7", "torus200k", "torus1m"}


def load(spec: str):
    import numpy as np

    if spec in SYNTHETIC:
        return SYNTHETIC[spec]()
    from fvfviz._bridge import bridge
    from fvfviz.io import read_mesh

    mesh = read_mesh(SHARED / spec)
    try:
        tri = bridge(mesh).tri
    except ValueError:
        tri = bridge(mesh.fvf_repair()).tri
    return np.asarray(tri.vertices), np.asarray(tri.faces)


def residual(L, M, evals, evecs) -> float:
    import numpy as np

    r = L @ evecs - (M @ evecs) * evals
    return float((np.linalg.norm(r, axis=0) / np.maximum(np.linalg.norm(L @ evecs, axis=0),
                                                          1e-300))[1:].max())


def case(method: str, spec: str, k: int) -> dict:
    """Run one measurement; returns seconds, peak RSS (MiB) and a residual where meaningful."""
    import warnings

    import numpy as np
    import scipy.sparse.linalg as spla

    warnings.simplefilter("ignore")
    v, f = load(spec)
    out: dict = {"n": len(v)}
    t0 = time.perf_counter()
    if method == "fvfviz_akvf":
        import pyvista as pv

        import fvfviz  # noqa: F401  (registers the filters)
        from fvfviz.core.cache import SpaceCache

        mesh = pv.PolyData.from_regular_faces(v, f)
        cache = SpaceCache()
        t0 = time.perf_counter()
        mesh.fvf_akvf(1, n_functions=k, n_basis_fields=k, cache=cache)
        out["seconds"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        res = mesh.fvf_akvf(1, n_functions=k, n_basis_fields=k, cache=cache)
        out["second_call_seconds"] = time.perf_counter() - t1
        out["akvf_residual"] = float(res.field_data["akvf_residuals"][0])
        # operations on an existing space
        from fvfviz import core as fc
        from fvfviz.core import spectral_operator

        space = next(iter(s for s in cache._data.values() if isinstance(s, fc.FVFSpace)))
        a, b = np.eye(space.n_basis_fields)[0], np.eye(space.n_basis_fields)[1]
        t2 = time.perf_counter()
        fc.lie_bracket(space, a, b)
        out["lie_bracket_seconds"] = time.perf_counter() - t2
        V = space.field(a)
        t3 = time.perf_counter()
        fc.flow(space.lb, spectral_operator(space.mesh, space.lb, V), v[:, 0], 1.0)
        out["flow_seconds"] = time.perf_counter() - t3
        lb = space.lb
        from fvfviz.core import dec

        L, M = dec.cotan_laplacian(space.mesh), dec.hodge0(space.mesh)
        out["residual"] = residual(L, M, lb.evals, lb.evecs)
    elif method == "fvfviz_tensor":
        out |= tensor_against_floor(v, f, k)
    elif method == "fvfviz_flow":
        out |= long_flows(v, f, spec)
    elif method == "fvfviz_lb":
        from fvfviz.core import dec, laplacian_eigenbasis, validate_mesh
        m = validate_mesh(v, f)
        t0 = time.perf_counter()
        lb = laplacian_eigenbasis(m, k)
        out["seconds"] = time.perf_counter() - t0
        out["backend"] = _backend()
        out["residual"] = residual(dec.cotan_laplacian(m), dec.hodge0(m), lb.evals, lb.evecs)
    elif method == "scipy_eigsh":
        from fvfviz.core import dec, validate_mesh

        m = validate_mesh(v, f)
        L, M = dec.cotan_laplacian(m).tocsc(), dec.hodge0(m).tocsc()
        t0 = time.perf_counter()
        ev, vec = spla.eigsh(L, k=k, M=M, sigma=-0.01, which="LM")
        out["seconds"] = time.perf_counter() - t0
        out["residual"] = residual(L, M, ev, vec)
    elif method == "eigsh_cholmod":
        from fvfviz.core import dec, validate_mesh
        from fvfviz.core.lanczos import factorize_spd

        m = validate_mesh(v, f)
        L, M = dec.cotan_laplacian(m).tocsc(), dec.hodge0(m).tocsc()
        t0 = time.perf_counter()
        solve, backend = factorize_spd(L + 0.01 * M)
        if backend != "cholmod":
            raise RuntimeError("cholespy is not installed")
        op = spla.LinearOperator(L.shape, matvec=solve, dtype=float)
        ev, vec = spla.eigsh(L, k=k, M=M, sigma=-0.01, which="LM", OPinv=op)
        out["seconds"] = time.perf_counter() - t0
        out["residual"] = residual(L, M, ev, vec)
    elif method == "pyfm":
        from pyFM.mesh import TriMesh as FMMesh

        t0 = time.perf_counter()
        fm = FMMesh(v, f)
        fm.process(k=k, intrinsic=False, verbose=False)
        out["seconds"] = time.perf_counter() - t0
        out["residual"] = residual(fm.W, fm.A, fm.eigenvalues, fm.eigenvectors)
    elif method == "robust_laplacian":
        import robust_laplacian

        t0 = time.perf_counter()
        L, M = robust_laplacian.mesh_laplacian(v, f)
        ev, vec = spla.eigsh(L.tocsc(), k=k, M=M.tocsc(), sigma=-0.01, which="LM")
        out["seconds"] = time.perf_counter() - t0
        out["residual"] = residual(L, M, ev, vec)
    else:
        raise ValueError(method)
    out["peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def sgemm_gflops(n: int = 4096, repeat: int = 2, *, cpu: bool = False) -> float:
    """The float32 matrix-product rate of this machine now: ``n × n`` times ``n × n``, the best
    of ``repeat`` (after one warm-up), in GFLOP/s; with ``cpu``, per second of this process's
    CPU time (all threads) instead of wall time: less sensitive to other work on the machine."""
    import numpy as np

    clock = time.process_time if cpu else time.perf_counter
    a = np.random.default_rng(0).standard_normal((n, n)).astype(np.float32)
    b = a @ a
    best = float("inf")
    for _ in range(repeat):
        t = clock()
        np.matmul(a, a, out=b)
        best = min(best, clock() - t)
    return 2.0 * n**3 / best / 1e9


def tensor_against_floor(v, f, k: int) -> dict:
    """The operator tensor (float32 products, as the filters use) timed alone, after the bases,
    with the ``sgemm`` rate measured just before it."""
    import numpy as np

    from fvfviz.core import spectral_operators, validate_mesh
    from fvfviz.core.field_basis import vector_field_basis
    from fvfviz.core.space import build_lb

    m = validate_mesh(v, f)
    lb = build_lb(m, k, keep_factor=False)
    vb = vector_field_basis(m, k, lb=lb)
    sgemm = sgemm_gflops()
    sgemm_cpu = sgemm_gflops(cpu=True)
    t0, c0 = time.perf_counter(), time.process_time()
    spectral_operators(m, lb, vb, dtype=np.float32)
    seconds, cpu_seconds = time.perf_counter() - t0, time.process_time() - c0
    sgemm_after = sgemm_gflops()
    nominal = 0.75 * 2.0 * m.n_vertices * vb.size * lb.size**2
    return {"seconds": seconds, "n_functions": lb.size, "n_basis_fields": vb.size,
            "nominal_ops": nominal, "sgemm_gflops": sgemm, "sgemm_after_gflops": sgemm_after,
            "effective_gflops": nominal / seconds / 1e9,
            "of_sgemm": nominal / seconds / 1e9 / sgemm,
            # the same per second of CPU time (both threads), against sgemm per CPU second
            "cpu_seconds": cpu_seconds, "sgemm_gflops_per_cpu_s": sgemm_cpu,
            "of_sgemm_cpu": nominal / cpu_seconds / 1e9 / sgemm_cpu}


#: Diagonals travelled by the fastest points in the ``fvfviz_flow`` case (the baseline, traced
#: without composed steps, runs the first two).
FLOW_DIAGONALS = (1, 4, 16, 64)


def long_flows(v, f, spec: str) -> dict:
    """Seconds per vertex per diagonal of the characteristics flow, with its counted work, its
    error against the closed form (sphere meshes, made round) and the uncomposed baseline."""
    import numpy as np

    from fvfviz.core import dec, validate_mesh
    from fvfviz.core.flows import flow_trace_counted

    round_sphere = spec.startswith("sphere")
    if round_sphere:
        v = v / np.linalg.norm(v, axis=1, keepdims=True)
    m = validate_mesh(v, f)
    V = dec.tangent_part(m, np.cross([0.0, 0.0, 1.0], m.vertices[m.faces].mean(axis=1)))[0]
    speed = float(np.linalg.norm(V, axis=1).max())
    diagonal = float(np.linalg.norm(np.ptp(m.vertices, axis=0)))
    x, y = m.vertices[:, 0], m.vertices[:, 1]
    w = dec.vertex_areas(m)
    rows = []
    for label, step, travels in (("composed", None, FLOW_DIAGONALS),
                                 ("uncomposed", 1 << 40, FLOW_DIAGONALS[:2])):
        for d in travels:
            t = d * diagonal / speed
            t0 = time.perf_counter()
            r = (flow_trace_counted(m, V, x, t) if step is None
                 else flow_trace_counted(m, V, x, t, step_crossings=step))
            seconds = time.perf_counter() - t0
            row = {"method": label, "diagonals": d, "seconds": seconds,
                   "s_per_vertex_diagonal": seconds / m.n_vertices / d,
                   "crossings_per_vertex": r.crossings / m.n_vertices,
                   "located_per_vertex": r.located / m.n_vertices, "steps": int(r.steps[0]),
                   "unfinished": r.unfinished}
            if round_sphere:  # V = ẑ × p turns the unit sphere by the angle t about z
                exact = x * np.cos(t) - y * np.sin(t)
                row["rel_l2_error"] = float(np.sqrt((w * (r.values - exact) ** 2).sum()
                                                    / (w * exact ** 2).sum()))
            rows.append(row)
    composed = [r for r in rows if r["method"] == "composed"]
    return {"seconds": sum(r["seconds"] for r in composed), "flows": rows,
            "s_per_vertex_diagonal": composed[-1]["s_per_vertex_diagonal"]}


METHODS = ["fvfviz_akvf", "fvfviz_tensor", "fvfviz_flow", "fvfviz_lb", "scipy_eigsh",
           "eigsh_cholmod", "pyfm", "robust_laplacian"]


def _backend() -> str:
    import scipy.sparse as sp

    from fvfviz.core.lanczos import factorize_spd

    return factorize_spd(sp.identity(2, format="csc"))[1]


def median_of(runs: list[dict]) -> dict:
    """The run with the median time (the lower middle one of an even count; its other numbers
    come along), plus all times."""
    ok = [r for r in runs if "seconds" in r]
    if not ok:
        return runs[-1]
    ok.sort(key=lambda r: r["seconds"])
    med = dict(ok[(len(ok) - 1) // 2])
    med["all_seconds"] = [round(r["seconds"], 3) for r in ok]
    return med


def exponent(rows: list[dict], method: str) -> float | None:
    """Least-squares slope of log(time) against log(n) over the synthetic meshes."""
    import numpy as np

    pts = [(r[method]["n"], r[method]["seconds"]) for r in rows
           if r["mesh"] in SYNTHETIC and "seconds" in r[method]]
    if len(pts) < 2:
        return None
    x, y = np.log(np.array(pts, dtype=float)).T
    return float(np.polyfit(x, y, 1)[0])


def exponent_in_k(rows: list[dict], method: str) -> float | None:
    """Least-squares slope of log(time) against log(N) over one mesh's N sweep."""
    import numpy as np

    pts = [(r["k"], r[method]["seconds"]) for r in rows if "seconds" in r[method]]
    if len(pts) < 2:
        return None
    x, y = np.log(np.array(pts, dtype=float)).T
    return float(np.polyfit(x, y, 1)[0])


def run_subprocess(method: str, spec: str, k: int, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--case", method, spec, str(k)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout:.0f} s"}
    if p.returncode != 0:
        return {"error": (p.stderr.strip().splitlines() or ["failed"])[-1][:200]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def machine() -> dict:
    import numpy  # noqa: F401  (load the BLAS libraries so threadpoolctl sees them)
    import scipy.sparse.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    return {"python": platform.python_version(), "machine": platform.machine(),
            "cores": os.cpu_count(), "processor": platform.processor() or platform.machine(),
            "blas": sorted({f"{i['internal_api']}:{i['num_threads']}" for i in threadpool_info()})}


def markdown(rows: list[dict], info: dict) -> str:
    lines = [f"Machine: {info['cores']} cores, {info['machine']}, Python {info['python']}, "
             f"BLAS {', '.join(info['blas'])}. Date: {info['date']}. N_f = N_D = {info['k']}; "
             f"median of {info['repeat']} run(s) (the lower middle of an even count; "
             f"{info['large_repeat']} above 100k vertices and on the real meshes), each in its own "
             "process.", "",
             "| mesh | n | N | fvfviz AKVF (total) | 2nd call (cached) | fvfviz LB only | scipy eigsh | "
             "eigsh + CHOLMOD | pyFM spectrum | robust-laplacian + eigsh | AKVF / eigsh | "
             "LB / eigsh | peak MiB (AKVF) | LB residual (fvfviz / eigsh) | bracket, flow (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def s(x: dict, key: str = "seconds") -> str:
        if "error" in x:
            return str(x["error"])
        return f"{x[key]:.2f} s" if key in x else "-"

    def ratio(a: dict, b: dict) -> str:
        return f"{a['seconds'] / b['seconds']:.2f}" if "seconds" in a and "seconds" in b else "-"

    for r in rows:
        f, lb, e = r["fvfviz_akvf"], r["fvfviz_lb"], r["scipy_eigsh"]
        res = f"{lb.get('residual', float('nan')):.1e} / {e.get('residual', float('nan')):.1e}"
        ops = (f"{f['lie_bracket_seconds']:.2f}, {f['flow_seconds']:.2f}"
               if "flow_seconds" in f else "-")
        lines.append(f"| {r['mesh']} | {f.get('n', e.get('n', '-'))} | {r.get('k', '-')} | {s(f)} | "
                     f"{s(f, 'second_call_seconds')} | {s(lb)} | {s(e)} | {s(r['eigsh_cholmod'])} | "
                     f"{s(r['pyfm'])} | {s(r['robust_laplacian'])} | {ratio(f, e)} | "
                     f"{ratio(lb, e)} | {f.get('peak_mib', 0):.0f} | {res} | {ops} |")
    for mesh in dict.fromkeys(r["mesh"] for r in rows):
        sweep = [r for r in rows if r["mesh"] == mesh]
        in_n = [(name, exponent_in_k(sweep, key)) for name, key in
                (("fvfviz AKVF", "fvfviz_akvf"), ("scipy eigsh", "scipy_eigsh"),
                 ("eigsh + CHOLMOD", "eigsh_cholmod"))]
        in_n = [(n, e) for n, e in in_n if e is not None]
        if in_n:
            lines += ["", f"Fitted time exponent in N on {mesh}: "
                      + ", ".join(f"{n} {e:.2f}" for n, e in in_n) + "."]
    fits = [] if len({r.get("k") for r in rows}) > 1 else [  # in n: at one N only
        (name, exponent(rows, key)) for name, key in
        (("fvfviz AKVF", "fvfviz_akvf"), ("fvfviz LB", "fvfviz_lb"), ("scipy eigsh", "scipy_eigsh"))]
    fits = [(n, e) for n, e in fits if e is not None]
    if fits:
        lines += ["", "Fitted time exponent in n (synthetic meshes): "
                  + ", ".join(f"{n} {e:.2f}" for n, e in fits) + "."]
    floor = [(r["mesh"], r.get("k"), r["fvfviz_tensor"]) for r in rows
             if "effective_gflops" in r.get("fvfviz_tensor", {})]
    if floor:
        lines += ["", "Operator tensor against the floor (nominal operations 0.75·2·n·N_D·N_f², "
                  "float32 sgemm 4096² measured in the same process):", ""]
        lines += [f"- {mesh}, N = {k}: {t['nominal_ops']:.3g} nominal operations in "
                  f"{t['seconds']:.2f} s = {t['effective_gflops']:.1f} GFLOP/s against sgemm "
                  f"{t['sgemm_gflops']:.1f} GFLOP/s ({t['of_sgemm']:.2f} of the floor; sgemm "
                  f"{t.get('sgemm_after_gflops', float('nan')):.1f} just after; per CPU second, "
                  f"{t.get('of_sgemm_cpu', float('nan')):.2f} of sgemm's)"
                  for mesh, k, t in floor]
    flows = [(r["mesh"], r["fvfviz_flow"]) for r in rows if "flows" in r.get("fvfviz_flow", {})]
    if flows:
        lines += ["", "Long flows by characteristics (rotation about z; diagonals travelled by the "
                  "fastest points; the uncomposed trace is the baseline, measured in the same "
                  "process):", "",
                  "| mesh | n | method | diagonals | seconds | s / vertex / diagonal | "
                  "crossings / vertex | located / vertex | steps | rel. L2 error |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for mesh, fl in flows:
            for x in fl["flows"]:
                err = f"{x['rel_l2_error']:.4f}" if "rel_l2_error" in x else "-"
                lines.append(f"| {mesh} | {fl['n']} | {x['method']} | {x['diagonals']} | "
                             f"{x['seconds']:.2f} | {x['s_per_vertex_diagonal']:.2e} | "
                             f"{x['crossings_per_vertex']:.1f} | {x['located_per_vertex']:.1f} | "
                             f"{x['steps']} | {err} |")
    backend = next((r["fvfviz_lb"].get("backend") for r in rows if "backend" in r["fvfviz_lb"]), None)
    if backend:
        lines += ["", f"fvfviz factorization backend: {backend}."]
    return "\n".join(lines) + "\n"


def csv_table(md: str) -> str:
    """The markdown table's rows as CSV (for the Sphinx page)."""
    import csv
    import io

    buf = io.StringIO()
    writer = csv.writer(buf)
    for line in md.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            writer.writerow([c.strip() for c in line.strip("|").split("|")])
    return buf.getvalue()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", nargs=3, metavar=("METHOD", "MESH", "K"), help=argparse.SUPPRESS)
    ap.add_argument("--meshes", nargs="+", default=["sphere5", "sphere6"], choices=sorted(SYNTHETIC),
                    help="synthetic meshes (sphere5/6/7: 10k/41k/164k vertices, torus200k: 205k)")
    ap.add_argument("--k", type=int, nargs="+", default=[200],
                    help="N_f = N_D = k eigenpairs; several values give an N sweep (default 200)")
    ap.add_argument("--name", default="latest", help="results file name (default: latest)")
    ap.add_argument("--real", action="store_true", help="also the shared real meshes")
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--repeat", type=int, default=2, help="runs per case; the median is reported")
    ap.add_argument("--large-repeat", type=int, default=1,
                    help="runs per case on the meshes above 100k vertices and the real ones")
    ap.add_argument("--methods", nargs="+", default=METHODS, choices=METHODS)
    args = ap.parse_args()
    if args.case:
        method, spec, k = args.case
        print(json.dumps(case(method, spec, int(k))))
        return
    specs = list(args.meshes)
    if args.real and SHARED.is_dir():
        specs += ["spot.obj", "stanford-bunny.obj", "cat-00.off"]
    info = machine() | {"date": time.strftime("%Y-%m-%d"),
                        "k": ", ".join(map(str, args.k)), "repeat": args.repeat,
                        "large_repeat": args.large_repeat}
    rows = []
    for spec in specs:
        for k in args.k:
            row: dict = {"mesh": spec, "k": k}
            for method in METHODS:
                if method not in args.methods:
                    row[method] = {"error": "not run"}
                    continue
                if method == "fvfviz_flow" and (spec in LARGE or k != args.k[0]):
                    # the uncomposed baseline traces every vertex 4 diagonals: minutes at 1M;
                    # and a flow does not depend on N
                    row[method] = {"error": "not run (large mesh or repeated N)"}
                    continue
                runs = []
                for _ in range(args.repeat if spec in SYNTHETIC and spec not in LARGE
                               else args.large_repeat):
                    runs.append(run_subprocess(method, spec, k, args.timeout))
                    print(f"{spec:>20} {k:>4} {method:>18}: {runs[-1]}", file=sys.stderr,
                          flush=True)
                row[method] = median_of(runs)
            rows.append(row)
    outdir = HERE / "results"
    outdir.mkdir(exist_ok=True)
    (outdir / f"{args.name}.json").write_text(json.dumps({"machine": info, "rows": rows},
                                                         indent=2))
    md = markdown(rows, info)
    (outdir / f"{args.name}.md").write_text(md)
    (outdir / f"{args.name}.csv").write_text(csv_table(md))
    print(md)


if __name__ == "__main__":
    main()
