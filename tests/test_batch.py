"""fvfviz batch on Dask: results equal to the filters run directly, bad meshes reported, killed
workers recovered, resumable runs, atomic outputs.

The cluster is a real ``distributed.LocalCluster`` with two worker processes, reached by its
address (the path of an existing scheduler); the CLI test starts its own (the default path).
"""

from __future__ import annotations

import csv
import functools
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
pv = pytest.importorskip("pyvista")

import fvfviz  # noqa: E402
from fvfviz import batching  # noqa: E402
from fvfviz.datasets import vase  # noqa: E402
from fvfviz.io import read_mesh  # noqa: E402

from .conftest import SHARED_MESHES  # noqa: E402

SIZES = {"n_functions": 30, "n_basis_fields": 30}
CHAIN = [{"filter": "akvf", "n_fields": 1, **SIZES}]
#: real meshes the chain runs on: closed, with boundary (woody), with a few non-manifold edges
#: that the filters split losslessly (camel-gallop-01)
GOOD_SHARED = ("spot.obj", "homer.obj", "woody.obj", "camel-gallop-01.off")


def _worker_env() -> dict[str, str]:
    return {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    saved = dict(os.environ)  # a nanny writes its workers' variables into this process's
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      env=_worker_env()) as c:
        yield c
    os.environ.clear()
    os.environ.update(saved)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """The vase (a surface of revolution: its Killing field is known), the shared meshes, and
    three broken files."""
    d = tmp_path_factory.mktemp("inputs")
    files = {}
    v = vase(48, 25)
    v.save(d / "vase.vtp")
    files["vase"] = d / "vase.vtp"
    for name in GOOD_SHARED:
        if (SHARED_MESHES / name).is_file():
            shutil.copy(SHARED_MESHES / name, d / name)
            files[Path(name).stem] = d / name
    rng = np.random.default_rng(0)
    (d / "corrupt.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\n" + rng.bytes(2000))
    files["corrupt"] = d / "corrupt.ply"
    pv.PolyData(rng.standard_normal((200, 3))).save(d / "cloud.vtp")
    files["cloud"] = d / "cloud.vtp"
    # three triangles on one edge: a non-manifold fin
    fin = pv.PolyData.from_regular_faces(
        np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]], float),
        np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]))
    fin.save(d / "fin.vtp")
    files["fin"] = d / "fin.vtp"
    return files


def _rows(result) -> dict[str, dict]:
    return {r["name"]: r for r in result.rows}


def _killing_cos(mesh: pv.PolyData, name: str) -> float:
    """Area-weighted |cos| between a cell field and the vase's exact Killing field z × p."""
    c = mesh.cell_centers().points
    K = np.cross([0.0, 0.0, 1.0], c)
    V = np.asarray(mesh.cell_data[name])
    a = mesh.compute_cell_sizes(length=False, volume=False)["Area"]
    cos = np.abs(np.sum(K * V, 1)) / (np.linalg.norm(K, axis=1) * np.linalg.norm(V, axis=1) + 1e-300)
    return float(np.sum(a * cos) / a.sum())


@pytest.fixture(scope="module")
def first_run(cluster, inputs, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    lines: list[str] = []
    t0 = time.perf_counter()
    result = fvfviz.batch(list(inputs.values()), CHAIN, out, scheduler=cluster.scheduler_address,
                          progress=lines.append)
    return result, out, lines, time.perf_counter() - t0


def test_every_good_mesh_done_and_equal_to_the_filter(first_run, inputs):
    result, out, lines, _ = first_run
    rows = _rows(result)
    assert set(rows) == set(inputs)
    good = ["vase", *[Path(n).stem for n in GOOD_SHARED if Path(n).stem in inputs]]
    for name in good:
        row = rows[name]
        assert row["status"] == "done", row
        assert not row["skipped"]
        res = read_mesh(out / f"{name}.vtp")
        assert str(res.field_data[batching.KEY_ARRAY][0]) == row["key"]
        # the same numbers as the filter run here, on this mesh (not another mesh's output); to
        # 1e-4: the operator products are float32 (relative error ~1e-6), summed in another order
        # by one BLAS thread per worker than by two here
        with warnings.catch_warnings(record=True) as caught:  # as the worker saw them
            warnings.simplefilter("always")
            direct = fvfviz.akvf(read_mesh(inputs[name]), 1, **SIZES, cache=None)
        for w in caught:  # the summary keeps each mesh's warnings
            assert f"{w.category.__name__}: {str(w.message)[:40]}" in row["warnings"]
        assert res.n_points == direct.n_points and res.n_cells == direct.n_cells
        np.testing.assert_allclose(res.field_data["akvf_residuals"],
                                   direct.field_data["akvf_residuals"], rtol=1e-4)
        a, b = np.asarray(res.cell_data["akvf_0"]), np.asarray(direct.cell_data["akvf_0"])
        assert abs(np.sum(a * b)) / (np.linalg.norm(a) * np.linalg.norm(b)) > 0.9999
        assert float(row["residuals"]) == pytest.approx(
            float(direct.field_data["akvf_residuals"][0]), rel=1e-4)
    # against the truth: the vase's first AKVF is its rotation (a random tangent field: ~0.64)
    assert _killing_cos(read_mesh(out / "vase.vtp"), "akvf_0") > 0.98
    assert any(line.startswith("dashboard: http") for line in lines)
    assert result.n_done == len(good)


def test_every_bad_mesh_reported_with_its_reason(first_run, inputs):
    result, out, _, _ = first_run
    rows = _rows(result)
    expect = {"corrupt": "cannot read this file", "cloud": "fvf_reconstruct",
              "fin": "non-manifold"}
    for name, reason in expect.items():
        row = rows[name]
        assert row["status"] == "failed", row
        assert reason in row["error"], row["error"]
        assert not (out / f"{name}.vtp").exists()
    assert rows["fin"]["error"].startswith("step 0 (akvf)")
    assert rows["corrupt"]["error"].startswith("read:")
    with (out / "summary.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert [r["name"] for r in table] == [r["name"] for r in result.rows]
    assert tuple(table[0]) == batching.COLUMNS
    by = {r["name"]: r for r in table}
    assert by["vase"]["status"] == "done" and float(by["vase"]["seconds"]) > 0
    assert "1:akvf" not in by["vase"]["step_seconds"] and "0:akvf=" in by["vase"]["step_seconds"]
    assert int(by["vase"]["vertices"]) == read_mesh(out / "vase.vtp").n_points
    assert by["corrupt"]["status"] == "failed" and by["corrupt"]["error"]


def test_second_run_skips_everything(first_run, inputs, cluster):
    result, out, _, _ = first_run
    mtimes = {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.suffix == ".vtp"}
    again = fvfviz.batch(list(inputs.values()), CHAIN, out, scheduler=cluster.scheduler_address)
    assert again.n_skipped == len(inputs)
    assert [r["status"] for r in again.rows] == [r["status"] for r in result.rows]
    assert again.dashboard is None  # no cluster was even contacted
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.suffix == ".vtp"} == mtimes
    # asked to, only the failed ones run again (and fail again)
    retried = fvfviz.batch(list(inputs.values()), CHAIN, out,
                           scheduler=cluster.scheduler_address, retry_failed=True)
    for r in retried.rows:
        assert r["skipped"] == (r["status"] == "done"), r


def test_changed_input_or_chain_is_recomputed(cluster, inputs, tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    for name in ("vase", "fin"):
        shutil.copy(inputs[name], src / inputs[name].name)
    out = tmp_path / "out"
    fvfviz.batch(src, CHAIN, out, scheduler=cluster.scheduler_address)
    # the fin repaired in place: new content, so it runs again (and now succeeds); the vase not
    fixed = fvfviz.repair(read_mesh(src / "fin.vtp"))
    fixed.save(src / "fin.vtp")
    second = _rows(fvfviz.batch(src, CHAIN, out, scheduler=cluster.scheduler_address))
    assert second["vase"]["skipped"] and not second["fin"]["skipped"]
    # a different chain: everything runs again, and the outputs carry the new key
    chain2 = [{"filter": "akvf", "n_fields": 2, **SIZES}]
    third = _rows(fvfviz.batch(src, chain2, out, scheduler=cluster.scheduler_address))
    assert not third["vase"]["skipped"]
    res = read_mesh(out / "vase.vtp")
    assert "akvf_1" in res.cell_data
    assert str(res.field_data[batching.KEY_ARRAY][0]) == third["vase"]["key"] != \
        second["vase"]["key"]


def test_a_damaged_output_is_run_again(cluster, inputs, tmp_path):
    """Issue 29: a truncated ``vase.vtp`` stayed "done, skipped" (it read as 0 points). The row
    records each output's size and SHA-256; a truncated output, or one of the same size with a
    byte changed, runs the mesh again (with a warning naming the file); an intact one is
    skipped."""
    out = tmp_path / "out"
    vtp = out / "vase.vtp"

    def run() -> dict:
        return _rows(fvfviz.batch([inputs["vase"]], CHAIN, out,
                                  scheduler=cluster.scheduler_address))["vase"]

    first = run()
    assert (first["output_size"], first["output_sha256"]) == batching.file_digest(vtp)
    n_points = read_mesh(vtp).n_points
    good = vtp.read_bytes()
    vtp.write_bytes(good[: len(good) // 2])
    with pytest.warns(UserWarning, match=r"vase\.vtp has \d+ bytes, \d+ were written"):
        second = run()
    assert second["status"] == "done" and not second["skipped"]
    assert read_mesh(vtp).n_points == n_points
    assert _killing_cos(read_mesh(vtp), "akvf_0") > 0.98
    data = bytearray(vtp.read_bytes())
    data[len(data) // 2] ^= 0xFF
    vtp.write_bytes(bytes(data))
    with pytest.warns(UserWarning, match="SHA-256 differs"):
        third = run()
    assert not third["skipped"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert run()["skipped"]


def _kill_once(mesh, *, marker: str):
    """Kill this worker process the first time any mesh gets here (mid-run: after the read)."""
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return mesh
    os.close(fd)
    os.kill(os.getpid(), signal.SIGKILL)
    return mesh


def _kill_always(mesh, *, n_points: int):
    if mesh.n_points == n_points:
        os.kill(os.getpid(), signal.SIGKILL)
    return mesh


@pytest.fixture
def by_value():
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


def test_killed_worker_is_recovered(cluster, inputs, tmp_path, by_value):
    marker = tmp_path / "killed"
    meshes = [inputs["vase"], inputs["fin"]]
    chain = [functools.partial(_kill_once, marker=str(marker)), *CHAIN]
    result = _rows(fvfviz.batch(meshes, chain, tmp_path / "out",
                                scheduler=cluster.scheduler_address))
    assert marker.exists()  # a worker was killed ...
    assert result["vase"]["status"] == "done"  # ... and its mesh ran again elsewhere
    assert result["fin"]["status"] == "failed" and "non-manifold" in result["fin"]["error"]
    assert _killing_cos(read_mesh(tmp_path / "out" / "vase.vtp"), "akvf_0") > 0.98


def test_mesh_that_always_kills_its_worker_is_failed_alone(cluster, inputs, tmp_path, by_value):
    """After the scheduler's allowed failures (3 deaths) the mesh is failed; the others done."""
    n = read_mesh(inputs["fin"]).n_points
    chain = [functools.partial(_kill_always, n_points=n), *CHAIN]
    result = _rows(fvfviz.batch([inputs["vase"], inputs["fin"]], chain, tmp_path / "out",
                                scheduler=cluster.scheduler_address))
    if result["vase"]["status"] != "done":
        # Dask may queue the vase on the worker the fin kills, and count those deaths against it
        # too (seen once in a fresh clone): then a rerun of the failed meshes must finish it
        assert "worker died" in result["vase"]["error"], result["vase"]
        result = _rows(fvfviz.batch([inputs["vase"], inputs["fin"]], chain, tmp_path / "out",
                                    scheduler=cluster.scheduler_address, retry_failed=True))
    assert result["vase"]["status"] == "done"
    assert result["fin"]["status"] == "failed"
    assert "worker died" in result["fin"]["error"]


def test_outputs_are_atomic(inputs, tmp_path, monkeypatch):
    """A crash while writing leaves neither a partial output nor a row claiming it is done."""
    job = batching.Job(str(inputs["vase"]), "vase", "k" * 24, str(tmp_path), tuple(
        batching.parse_steps(CHAIN)), None, 1)
    real_fsync = os.fsync
    written: list[int] = []

    def crash(fd):
        written.append(os.fstat(fd).st_size)
        raise KeyboardInterrupt  # Ctrl-C in the middle of the write (the bytes are in the file)

    monkeypatch.setattr(os, "fsync", crash)
    with pytest.raises(KeyboardInterrupt):
        batching.run_job(job)
    assert written and written[0] > 0  # the crash came while the output was being written
    assert list(tmp_path.iterdir()) == []  # no vtp, no temp file, no row
    monkeypatch.setattr(os, "fsync", real_fsync)
    row = batching.run_job(job)
    assert row["status"] == "done"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["vase.json", "vase.vtp"]
    assert batching.finished_row(job, retry_failed=False)["skipped"] is True
    (tmp_path / "vase.vtp").unlink()  # an output gone: the mesh is not up to date any more
    with pytest.warns(UserWarning, match=r"vase\.vtp is missing: running vase again"):
        assert batching.finished_row(job, retry_failed=False) is None


@pytest.fixture
def full_disk(tmp_path):
    """A 64 KiB tmpfs (root only) as the output folder, holding a good vase.vtp."""
    from .test_cli import _mount_tmpfs, _umount

    disk = tmp_path / "disk"
    disk.mkdir()
    if not _mount_tmpfs(disk, "size=64k"):
        pytest.skip("mounting a tmpfs needs root")
    (disk / "vase.vtp").write_bytes(b"GOOD")
    yield disk
    _umount(disk)


def test_full_disk_fails_the_mesh_and_keeps_the_good_file(full_disk, tmp_path):
    """#29.1: a worker writing its output on a full disk records the mesh as failed with one
    line saying no space is left (VTK's file writer segfaulted the worker, rc -11), leaves no
    temporary and the existing output unchanged. In a subprocess, as a worker is one."""
    big = pv.Sphere(theta_resolution=120, phi_resolution=120)  # ~14k points: > 64 KiB of VTP
    big.point_data["x"] = big.points[:, 0]
    big.save(tmp_path / "vase.vtp")
    code = (
        "import json, sys\n"
        "from fvfviz import batching\n"
        "job = batching.Job(sys.argv[1], 'vase', 'k' * 24, sys.argv[2], tuple(batching."
        "parse_steps([{'filter': 'gradient', 'f': 'x'}])), None, 1)\n"
        "print(json.dumps(batching.run_job(job)))\n")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "vase.vtp"), str(full_disk)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])
    import json

    row = json.loads(p.stdout.strip().splitlines()[-1])
    assert row["status"] == "failed", row
    assert row["error"].startswith("write: OSError: cannot write") and "no space" in row["error"]
    assert "\n" not in row["error"]
    assert (full_disk / "vase.vtp").read_bytes() == b"GOOD"
    assert sorted(os.listdir(full_disk)) == ["vase.json", "vase.vtp"]  # the row, no temporary


def test_chain_is_checked_before_any_work(tmp_path, inputs):
    bad = [
        (["no_such_filter"], ValueError, "unknown step 'no_such_filter'"),
        ([{"filter": "akvf", "n_feilds": 2}], ValueError, "n_feilds"),
        ([{"filter": "flow", "t": 1.0}], ValueError, "'f'"),
        ([{"filter": "akvf", "inplace": True}], ValueError, "set by the batch runner"),
        # the operation's own checks of each value, as the filter makes them
        ([{"filter": "akvf", "n_fields": 0}], ValueError, "n_fields must be >= 1, got 0"),
        ([{"filter": "flow", "f": "x", "t": 1.0, "method": "rk4"}], ValueError,
         "method must be 'auto', 'trace', 'spectral' or 'hat', got 'rk4'"),
        ([{"filter": "akvf", "basis": 3}], ValueError, "basis must be a string"),
        ([{"filter": "transport"}], ValueError, "unknown step 'transport'"),
        ([{"filter": "render", "colour": "red"}], ValueError, "colour"),
        ([{"n_fields": 2}], ValueError, "needs 'filter'"),
        ([], ValueError, "no steps"),
        ([42], TypeError, "step 0"),
    ]
    for steps, exc, match in bad:
        with pytest.raises(exc, match=match):
            fvfviz.batch(inputs["vase"], steps, tmp_path / "o")
    assert not (tmp_path / "o").exists()  # refused before anything was written
    with pytest.raises(FileNotFoundError, match="no file matches"):
        fvfviz.batch(str(tmp_path / "*.obj"), CHAIN, tmp_path / "o")
    with pytest.raises(ValueError, match="no mesh files"):
        fvfviz.batch(tmp_path, CHAIN, tmp_path / "o")
    for kw, match in (({"n_workers": 0}, "n_workers"), ({"summary": "a/b.csv"}, "summary"),
                      ({"cache": 3}, "cache"), ({"progress": "yes"}, "progress"),
                      ({"allowed_failures": 0}, "allowed_failures")):
        with pytest.raises((ValueError, TypeError), match=match):
            fvfviz.batch(inputs["vase"], CHAIN, tmp_path / "o", **kw)
    assert not (tmp_path / "o").exists()


def test_spec_file_and_names(tmp_path, inputs):
    spec = tmp_path / "chain.toml"
    spec.write_text('output = "res"\ninputs = ["m/*.vtp"]\n\n[[steps]]\nfilter = "repair"\n\n'
                    '[[steps]]\nfilter = "flow"\nf = "z"\nt = 0.5\nfield = "akvf_0"\n')
    loaded = batching.load_spec(spec)
    assert [s.name for s in loaded["steps"]] == ["repair", "flow"]
    assert loaded["steps"][1].options == {"f": "z", "t": 0.5, "field": "akvf_0"}
    assert loaded["output"] == str(tmp_path / "res")
    assert loaded["inputs"] == [str(tmp_path / "m/*.vtp")]
    (tmp_path / "bad.toml").write_text("[[steps]]\nfilter = 'akvf'\nn_fields = \n")
    with pytest.raises(ValueError, match="not a valid chain file"):
        batching.load_spec(tmp_path / "bad.toml")
    (tmp_path / "extra.toml").write_text("workers = 3\n[[steps]]\nfilter = 'akvf'\n")
    with pytest.raises(ValueError, match="unknown key"):
        batching.load_spec(tmp_path / "extra.toml")
    # outputs get distinct names when stems repeat across folders and suffixes
    paths = [Path("/d/a/x.obj"), Path("/d/b/x.obj"), Path("/d/b/x.ply"), Path("/d/b/y.obj")]
    names = batching.output_names(paths)
    assert len(set(names)) == 4 and names[3] == "b__y_obj"
    assert batching.output_names([Path("/d/a.obj"), Path("/d/b.obj")]) == ["a", "b"]
    # the key follows a callable's arguments, not its address
    k1 = batching.Step("f", {}, functools.partial(_kill_always, n_points=3)).describe()
    k2 = batching.Step("f", {}, functools.partial(_kill_always, n_points=4)).describe()
    assert k1 != k2 and "0x" not in k1


def test_cli_batch_local_cluster(inputs, tmp_path):
    """The CLI on its own LocalCluster: exit 1 with the failures listed, then 0 work on a rerun.
    The flows of coordinates along the vase's first AKVF, the rotation ω ẑ × p (ω read off the
    field the filter gives here): z is invariant, and x flowed for t = 1/ω is
    x cos 1 - y sin 1 (the points turned by one radian, in the field's own sense)."""
    src = tmp_path / "in"
    src.mkdir()
    for name in ("vase", "corrupt"):
        shutil.copy(inputs[name], src / inputs[name].name)
    here = fvfviz.akvf(read_mesh(inputs["vase"]), 1, **SIZES, cache=None)
    c = here.cell_centers().points
    K = np.cross([0.0, 0.0, 1.0], c)
    a = here.compute_cell_sizes(length=False, volume=False)["Area"]
    omega = float(np.sum(a * np.sum(np.asarray(here["akvf_0"]) * K, 1)) /
                  np.sum(a * np.sum(K * K, 1)))
    spec = tmp_path / "chain.toml"
    spec.write_text(
        "[[steps]]\nfilter = 'akvf'\nn_functions = 30\nn_basis_fields = 30\n\n"
        "[[steps]]\nfilter = 'flow'\nf = 'z'\nt = 1.0\nfield = 'akvf_0'\nn_functions = 30\n\n"
        f"[[steps]]\nfilter = 'flow'\nf = 'x'\nt = {1.0 / omega!r}\nfield = 'akvf_0'\n"
        "n_functions = 30\nname = 'flow_x'\n\n"
        "[[steps]]\nfilter = 'render'\nfield = 'akvf_0'\nwindow_size = [320, 240]\n")
    cmd = [sys.executable, "-m", "fvfviz.cli", "batch", str(src), "--spec", str(spec),
           "-o", str(tmp_path / "out"), "--workers", "2"]
    env = {**os.environ, "VTK_DEFAULT_OPENGL_WINDOW": "vtkEGLRenderWindow"}
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 1, p.stderr
    assert "1 of 2 mesh(es) failed" in p.stderr and "corrupt.ply" in p.stderr
    assert "dashboard: http" in p.stderr
    assert "distributed.scheduler" not in p.stderr  # Dask's INFO logs stay out of the way
    out = read_mesh(tmp_path / "out" / "vase.vtp")
    x, y, z = np.asarray(out.points).T
    np.testing.assert_allclose(out.point_data["fvf_flow"], z, atol=0.02 * np.ptp(z))
    turned = x * np.cos(1.0) - y * np.sin(1.0)
    # RMS to 3% of the range: at N_f = N_D = 30 on this coarse vase the AKVF is 7% (L2) off an
    # exact rotation, which gives 1.8%; the other sense, x cos 1 + y sin 1, is off by 40%
    err = np.sqrt(np.mean((out.point_data["flow_x"] - turned) ** 2)) / np.ptp(x)
    assert err < 0.03, err
    png = tmp_path / "out" / "vase.png"
    import imageio.v3 as iio

    img = np.asarray(iio.imread(png))
    assert img.shape[:2] == (240, 320) and img.std() > 10
    p2 = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert p2.returncode == 1
    assert "0 of 2" not in p2.stderr and "(2 up to date" in p2.stderr


def test_cli_ctrl_c_leaves_a_consistent_folder(inputs, tmp_path):
    """SIGINT after the first mesh, to the process group as a terminal's Ctrl-C sends it: exit
    130, no Dask worker traceback (there were two, ~35 lines, then up to 85) nor shutdown
    logs, a summary with the rows so far, every finished row backed by its output (holding its
    key), no visible partial file; the rerun does the rest."""
    src = tmp_path / "in"
    src.mkdir()
    for i in range(6):
        fvfviz.datasets.sphere(4).scale([1.0 + 0.1 * i, 1.0, 1.0 - 0.05 * i]).save(
            src / f"s{i}.vtp")
    spec = tmp_path / "chain.toml"
    spec.write_text("[[steps]]\nfilter = 'akvf'\nn_functions = 80\nn_basis_fields = 80\n")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "fvfviz.cli", "batch", str(src), "--spec", str(spec),
           "-o", str(out), "--workers", "1", "--no-cache"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    deadline = time.monotonic() + 300
    while not list(out.glob("s*.json")) and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)  # the batch and its workers, as Ctrl-C in a terminal
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "interrupted" in err
    for noise in ("Traceback", "KeyboardInterrupt", "distributed.", "WARNING", "ERROR"):
        assert noise not in err, err[-3000:]
    with (out / "summary.csv").open() as fh:
        table = {r["name"]: r for r in csv.DictReader(fh)}
    assert set(table) == {f"s{i}" for i in range(6)}
    done = [n for n, r in table.items() if r["status"] == "done"]
    assert done and len(done) < 6, table
    assert {r["status"] for r in table.values()} <= {"done", "not run"}
    for name in done:
        res = read_mesh(out / f"{name}.vtp")
        assert str(res.field_data[batching.KEY_ARRAY][0]) == table[name]["key"]
    visible = {q.name for q in out.iterdir() if not q.name.startswith(".")}
    assert visible == {"summary.csv", *(f"{n}.vtp" for n in done), *(f"{n}.json" for n in done)}
    p2 = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert p2.returncode == 0, p2.stderr
    assert f"({len(done)} up to date" in p2.stderr


def test_missing_dask_names_the_extra(monkeypatch, inputs, tmp_path) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed: ImportError
    with pytest.raises(fvfviz._extras.MissingExtraError, match=r'pip install "fvfviz\[batch\]"'):
        fvfviz.batch(inputs["vase"], CHAIN, tmp_path / "o")
    assert not (tmp_path / "o").exists()
    spec = tmp_path / "chain.toml"
    spec.write_text("[[steps]]\nfilter = 'akvf'\n")
    from fvfviz import cli

    assert cli.main(["batch", str(inputs["vase"]), "--spec", str(spec), "-o",
                     str(tmp_path / "o")]) == cli.EXIT_BAD_INPUT


def _record_blas(mesh):
    """Store the BLAS pool size this step runs with, and the worker's OMP_NUM_THREADS."""
    from threadpoolctl import threadpool_info

    out = mesh.copy()
    out.field_data["blas_threads"] = [max(p["num_threads"] for p in threadpool_info()
                                          if p["user_api"] == "blas")]
    out.field_data["omp_env"] = [int(os.environ.get("OMP_NUM_THREADS", "0"))]
    out.field_data["malloc_trim"] = [int(os.environ.get("MALLOC_TRIM_THRESHOLD_", "-1"))]
    return out


def test_default_local_cluster_caps_blas_per_worker(inputs, tmp_path, by_value):
    """The default cluster: one worker per core, each mesh's BLAS capped to the cores per worker
    (here 1 of 2), set before BLAS starts (OMP_NUM_THREADS) and enforced around each mesh; glibc's
    allocator left as in a plain process."""
    cores = os.cpu_count() or 1
    before = dict(os.environ)  # (the module's cluster has already written Dask's variables)
    result = fvfviz.batch([inputs["vase"], inputs["fin"]], [_record_blas], tmp_path / "o")
    assert dict(os.environ) == before  # the run leaves this process's environment as it was
    assert result.n_done == 2
    workers = {r["worker"] for r in result.rows}
    assert all(w.startswith("tcp://") for w in workers)
    for name in ("vase", "fin"):
        res = read_mesh(tmp_path / "o" / f"{name}.vtp")
        assert int(res.field_data["blas_threads"][0]) == 1  # one worker per core
        assert int(res.field_data["omp_env"][0]) == 1
        # not Dask's 65536, which pins glibc's mmap threshold (fresh pages for every temporary)
        assert int(res.field_data["malloc_trim"][0]) == -1
    two = fvfviz.batch([inputs["vase"]], [_record_blas], tmp_path / "o2", n_workers=1)
    res = read_mesh(tmp_path / "o2" / "vase.vtp")
    assert int(res.field_data["blas_threads"][0]) == cores  # one worker: every core's BLAS
    assert two.n_done == 1


def test_inputs_inside_the_output_folder_are_not_taken(inputs, tmp_path, cluster):
    """``fvfviz batch out/ -o out/`` twice must not take its own outputs as new meshes."""
    shutil.copy(inputs["vase"], tmp_path / "vase.vtp")
    first = fvfviz.batch(tmp_path, CHAIN, tmp_path / "out", scheduler=cluster.scheduler_address)
    again = fvfviz.batch([tmp_path, tmp_path / "out"], CHAIN, tmp_path / "out",
                         scheduler=cluster.scheduler_address)
    assert [r["name"] for r in first.rows] == [r["name"] for r in again.rows] == ["vase"]
    assert again.n_skipped == 1
    with pytest.raises(ValueError, match="inside the output folder"):
        fvfviz.batch(tmp_path / "out", CHAIN, tmp_path / "out")
