"""Speed-up of ``fvfviz batch`` from one worker to two on this machine.

The same chain (AKVF with N_f = N_D = 100, bases computed, no cache) over the same meshes
(bumpy icospheres of about 10k vertices, each with its own bumps), run three ways, each on a
fresh LocalCluster whose start-up is included in the time:

- one worker with all the cores' BLAS threads (what one process would do);
- ``n`` workers with one BLAS thread each (the default on an ``n``-core machine);
- the plain loop in this process (no Dask), as the reference.

    python benchmarks/batch.py                 # 8 meshes
    python benchmarks/batch.py --meshes 12 --level 5

Writes ``benchmarks/results/batch.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def bumpy(level: int, seed: int):
    import numpy as np
    import pyvista as pv

    from fvfviz.core import shapes

    v, f = shapes.icosphere(level)
    rng = np.random.default_rng(seed)
    centers = rng.standard_normal((8, 3))
    bump = sum(0.15 * np.exp(-3 * np.sum((v - c / np.linalg.norm(c)) ** 2, 1)) for c in centers)
    return pv.PolyData.from_regular_faces(v * (1 + bump)[:, None], f)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", type=int, default=8)
    ap.add_argument("--level", type=int, default=5)
    ap.add_argument("--n", type=int, default=100, help="N_f = N_D")
    args = ap.parse_args()

    import fvfviz
    from fvfviz.batching import batch

    cores = os.cpu_count() or 1
    chain = [{"filter": "akvf", "n_fields": 1, "n_functions": args.n, "n_basis_fields": args.n,
              "cache": None}]
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        inputs = []
        for i in range(args.meshes):
            p = d / "in" / f"m{i:02d}.vtp"
            p.parent.mkdir(exist_ok=True)
            bumpy(args.level, i).save(p)
            inputs.append(p)
        n_vertices = fvfviz.io.read_mesh(inputs[0]).n_points
        times: dict[str, float] = {}
        busy: dict[str, float] = {}  # the meshes' own seconds, summed (no start-up, no imports)

        from threadpoolctl import threadpool_limits

        t0 = time.perf_counter()
        with threadpool_limits(cores, user_api="blas"):
            for p in inputs:
                fvfviz.akvf(fvfviz.io.read_mesh(p), 1, n_functions=args.n,
                            n_basis_fields=args.n, cache=None)
        times["loop in one process"] = time.perf_counter() - t0
        for label, workers, blas in (("1 worker", 1, cores), (f"{cores} workers", cores, 1)):
            t0 = time.perf_counter()
            res = batch(inputs, chain, d / label.replace(" ", "_"), n_workers=workers,
                        blas_threads=blas, cache=False)
            times[label] = time.perf_counter() - t0
            assert res.n_done == len(inputs), res.failed
            busy[label] = sum(float(r["seconds"]) for r in res.rows)
    one, many = times["1 worker"], times[f"{cores} workers"]
    record = {"machine": f"{cores} cores, {platform.machine()}, Python "
                         f"{platform.python_version()}", "date": time.strftime("%Y-%m-%d"),
              "meshes": args.meshes, "vertices": n_vertices, "N": args.n, "seconds": times,
              "mesh_seconds": busy, "speedup": one / many}
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    (out / "batch.json").write_text(json.dumps(record, indent=1))
    lines = [f"Machine: {record['machine']}. Date: {record['date']}. {args.meshes} bumpy "
             f"icospheres of {n_vertices} vertices, AKVF with N_f = N_D = {args.n}, no cache.",
             "", "| run | wall time | the meshes' own time, summed |", "|---|---|---|"]
    lines += [f"| {k} | {v:.1f} s | {busy[k]:.1f} s |" if k in busy else f"| {k} | {v:.1f} s | – |"
              for k, v in times.items()]
    lines += ["", f"Speed-up from 1 worker ({cores} BLAS threads) to {cores} workers (1 each): "
                  f"{record['speedup']:.2f}x."]
    (out / "batch.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
