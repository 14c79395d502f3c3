"""The real models: the documented sizes and topology, exactly the source files' geometry, and
correspondences that are real maps (the fetched ones come from the session's local server, see the
root conftest.py, and skip without ../shared); only models whose terms allow it in the package; the
fetch (download, SHA-256, cache, offline errors, a local directory) against a local HTTP server
with small synthetic models of its own, so it is tested without ../shared and without network."""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import os
import pickle
import re
import shutil
import socket
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import fvfviz
from fvfviz import _fetch, datasets
from fvfviz.core import laplacian_eigenbasis, validate_mesh
from fvfviz.core.maps import map_quality

from ._fetching import SHARED_ENV, serve_directory
from .conftest import SHARED_MESHES

ROOT = Path(__file__).resolve().parents[1]

SIZES = {"spot": (2930, 5856), "bunny": (7016, 13889), "camel-gallop-01": (4999, 10000),
         "camel-gallop-03": (5002, 10000), "cat-00": (7207, 14410), "lion-00": (5000, 9996)}


@pytest.mark.parametrize("name", sorted(SIZES))
def test_models_load_with_documented_sizes(name: str) -> None:
    m = datasets.model(name)
    assert (m.n_points, m.n_cells) == SIZES[name] and m.is_all_triangles
    assert np.isfinite(np.asarray(m.points)).all()


def test_topology_facts() -> None:
    """spot is a closed sphere (χ = 2); the bunny keeps the scan's holes (boundary loops)."""
    spot = datasets.model("spot")
    tri = validate_mesh(np.asarray(spot.points), spot.regular_faces)
    assert tri.is_closed and tri.n_components == 1 and tri.euler_characteristic == 2
    bunny = datasets.model("bunny")
    tri = validate_mesh(np.asarray(bunny.points), bunny.regular_faces)
    assert not tri.is_closed and tri.n_components == 1 and len(tri.boundary_counts) == 1
    assert bunny.extract_feature_edges(boundary_edges=True, feature_edges=False,
                                       manifold_edges=False, non_manifold_edges=False).n_cells > 20


@pytest.mark.skipif(not SHARED_MESHES.is_dir(), reason="../shared/meshes is absent")
@pytest.mark.parametrize("name, source", [("spot", "spot.obj"), ("cat-00", "cat-00.off"),
                                          ("camel-gallop-03", "camel-gallop-03.off")])
def test_geometry_is_the_source_files(name: str, source: str) -> None:
    from fvfviz.io import read_mesh

    ref = read_mesh(SHARED_MESHES / source)
    if source.endswith(".obj"):
        ref = ref.clean()
    m = datasets.model(name)
    assert np.array_equal(np.asarray(m.points), np.asarray(ref.points, np.float64))
    assert np.array_equal(m.regular_faces, ref.triangulate().regular_faces)


@pytest.mark.parametrize("pair, max_distortion, min_coverage", [
    (("camel-gallop-03", "camel-gallop-01"), 2.0, 0.7), (("lion-00", "cat-00"), 4.0, 0.3)])
def test_correspondences_are_real_maps(pair, max_distortion, min_coverage) -> None:
    """A vertex map per source point into the target, smooth enough (the Rayleigh quotients of
    pulled-back eigenfunctions stay near 1, a random map gives far more) and covering."""
    src, tgt = (datasets.model(n) for n in pair)
    p2p = datasets.correspondence(*pair)
    assert p2p.shape == (src.n_points,) and p2p.min() >= 0 and p2p.max() < tgt.n_points
    # camel-01's duplicate faces and pinch vertices: the filters' lossless fixes, user numbering
    # mapped to the core's vertices
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fvfviz.MeshFixWarning)
        s_core, t_core = fvfviz.core_mesh(src), fvfviz.core_mesh(tgt)
    s_tri, t_tri = s_core.tri, t_core.tri
    p2p = t_core.point_to_vertex[p2p[s_core.vertex_to_point]]
    lb = laplacian_eigenbasis(t_tri, 30)
    q = map_quality(s_tri, lb, p2p)
    rnd = map_quality(s_tri, lb, np.random.default_rng(0).integers(0, t_tri.n_vertices,
                                                                   s_tri.n_vertices))
    assert q.distortion < max_distortion < rnd.distortion
    assert q.coverage > min_coverage


def test_unknown_names_and_load() -> None:
    with pytest.raises(ValueError, match=r"the models are .*shipped: \['spot'\]"):
        datasets.model("dragon")
    with pytest.raises(ValueError, match="available"):
        datasets.correspondence("camel-gallop-01", "camel-gallop-03")
    assert datasets.load("spot").n_points == 2930


# --- which models ship, and the fetch ----------------------------------------------------------

def test_only_models_whose_terms_allow_it_are_in_the_package() -> None:
    """spot (CC0) ships; the research-use models are fetched: no .npz of theirs in fvfviz/data,
    each with a pinned URL (a commit in it) and a SHA-256."""
    from fvfviz.data import registry

    assert datasets.SHIPPED_MODELS == ("spot",)
    assert set(datasets.FETCHED_MODELS) == {"bunny", "camel-gallop-01", "camel-gallop-03",
                                            "cat-00", "lion-00"}
    assert set(datasets.MODELS) == set(datasets.SHIPPED_MODELS) | set(datasets.FETCHED_MODELS)
    data = Path(datasets.__file__).parent / "data"
    assert {p.stem for p in data.glob("*.npz")} == {"spot"}
    for name in datasets.FETCHED_MODELS:
        assert "fetched" in datasets.MODELS[name] and "research use" in datasets.MODELS[name]
        for src in registry.MODELS[name].sources:
            assert src.url is not None and src.url.startswith("https://raw.githubusercontent.com/")
            assert re.search(r"/[0-9a-f]{40}/", src.url), src.url
    assert "shipped (CC0)" in datasets.MODELS["spot"]


def test_sources_md_lists_every_file_with_its_checksum_and_url() -> None:
    from fvfviz.data import registry

    text = (Path(datasets.__file__).parent / "data" / "SOURCES.md").read_text(encoding="utf-8")
    for model in registry.MODELS.values():
        for src in model.sources:
            row = next((line for line in text.splitlines() if line.startswith(f"| `{src.filename}`")),
                       "")
            assert src.sha256 in row and (src.url is None or src.url in row), src.filename


@pytest.mark.skipif(not SHARED_MESHES.is_dir(), reason="../shared/meshes is absent")
def test_registered_checksums_are_the_shared_files() -> None:
    from fvfviz.data import registry

    for model in registry.MODELS.values():
        for src in model.sources:
            digest = hashlib.sha256((SHARED_MESHES / src.filename).read_bytes()).hexdigest()
            assert digest == src.sha256, src.filename


#: a small synthetic pair: an octahedron and a pyramid-capped square, with a map between them
_OCTA = """OFF
6 8 0
1 0 0
-1 0 0
0 1 0
0 -1 0
0 0 1
0 0 -1
3 0 2 4
3 2 1 4
3 1 3 4
3 3 0 4
3 2 0 5
3 1 2 5
3 3 1 5
3 0 3 5
"""
_TENT = """OFF
5 4 0
0.5 0.25 0.125
-1 0 0
0 1 0
0 -1 0
0 0 2
3 0 2 4
3 2 1 4
3 1 3 4
3 3 0 4
"""
_MAP = "4\n1\n2\n3\n0\n0\n"


@dataclasses.dataclass
class _Served:
    files: Path
    cache: Path
    url: str
    requests: collections.Counter[str]


def _register(monkeypatch, url: str, files: Path, *, sha: dict[str, str] | None = None) -> None:
    from fvfviz._fetch import Source
    from fvfviz.data.registry import Model

    def src(name: str) -> Source:
        digest = (sha or {}).get(name) or hashlib.sha256((files / name).read_bytes()).hexdigest()
        return Source(name, digest, f"{url}/{name}")

    entries = {"tiny-octa": Model("a synthetic octahedron; fetched on first use", src("octa.off"),
                                  maps={"tiny-tent": src("octa_to_tent")}),
               "tiny-tent": Model("a synthetic tent; fetched on first use", src("tent.off"))}
    for name, entry in entries.items():
        monkeypatch.setitem(datasets._REGISTRY, name, entry)
        monkeypatch.setitem(datasets.MODELS, name, entry.description)


@pytest.fixture
def served(tmp_path, monkeypatch) -> Iterator[_Served]:
    """The synthetic models registered with URLs on a local server; a fresh cache; no mirror, no
    local directory, downloads allowed (whatever the session set)."""
    files = tmp_path / "files"
    files.mkdir()
    (files / "octa.off").write_text(_OCTA)
    (files / "tent.off").write_text(_TENT)
    (files / "octa_to_tent").write_text(_MAP)
    cache = tmp_path / "cache"
    monkeypatch.setenv(_fetch.CACHE_ENV, str(cache))
    for var in (_fetch.MIRROR_ENV, _fetch.DATA_DIR_ENV, _fetch.OFFLINE_ENV):
        monkeypatch.delenv(var, raising=False)
    with serve_directory(files) as (url, requests):
        _register(monkeypatch, url, files)
        yield _Served(files, cache, url, requests)


def _cache_files(cache: Path) -> list[str]:
    return sorted(str(p.relative_to(cache)) for p in cache.rglob("*") if p.is_file())


def test_fetch_downloads_checks_caches_and_keeps_the_vertex_order(served) -> None:
    m = datasets.model("tiny-octa")
    assert np.array_equal(np.asarray(m.points), np.loadtxt(served.files / "octa.off", skiprows=2,
                                                           max_rows=6))
    assert np.array_equal(m.regular_faces, np.loadtxt(served.files / "octa.off", skiprows=8,
                                                      dtype=int)[:, 1:])
    assert np.array_equal(datasets.correspondence("tiny-octa", "tiny-tent"), [4, 1, 2, 3, 0, 0])
    assert datasets.model("tiny-tent").points[0] == pytest.approx([0.5, 0.25, 0.125])
    assert served.requests == {"octa.off": 1, "octa_to_tent": 1, "tent.off": 1}
    assert _cache_files(served.cache) == ["models/tiny-octa.npz", "models/tiny-tent.npz",
                                          "sources/octa.off", "sources/octa_to_tent",
                                          "sources/tent.off"]
    # the second time: from the cache, no request (also across a "new session": the npz only)
    datasets.model("tiny-octa")
    datasets.correspondence("tiny-octa", "tiny-tent")
    assert datasets.fetch("tiny-octa", "tiny-tent") == {
        "tiny-octa": served.cache / "models" / "tiny-octa.npz",
        "tiny-tent": served.cache / "models" / "tiny-tent.npz"}
    assert sum(served.requests.values()) == 3
    # a processed model lost (or damaged): rebuilt from the cached sources, still no request
    (served.cache / "models" / "tiny-octa.npz").write_bytes(b"not a zip")
    assert datasets.model("tiny-octa").n_points == 6
    assert sum(served.requests.values()) == 3
    with pytest.raises(ValueError, match="shipped in the package"):
        datasets.fetch("spot")


def test_a_damaged_cached_source_is_fetched_again(served) -> None:
    datasets.model("tiny-tent")
    (served.cache / "sources" / "tent.off").write_text(_TENT.replace("0.5", "0.6"))
    (served.cache / "models" / "tiny-tent.npz").unlink()
    assert datasets.model("tiny-tent").points[0] == pytest.approx([0.5, 0.25, 0.125])
    assert served.requests["tent.off"] == 2


def test_a_corrupted_download_is_refused_and_nothing_is_cached(served, monkeypatch) -> None:
    good = hashlib.sha256(_OCTA.encode()).hexdigest()
    (served.files / "octa.off").write_text(_OCTA.replace("1 0 0", "1 0 0.001", 1))  # tampered
    with pytest.raises(datasets.ModelChecksumError) as info:
        datasets.model("tiny-octa")
    msg = str(info.value)
    for part in ("'tiny-octa'", f"{served.url}/octa.off", good, str(served.cache),
                 "FVFVIZ_DATA_DIR", "discarded"):
        assert part in msg, (part, msg)
    assert isinstance(info.value, OSError) and info.value.model == "tiny-octa"
    assert _cache_files(served.cache) == []
    assert served.requests["octa.off"] == 1


def test_server_down_or_file_missing_is_a_clear_error(served, monkeypatch) -> None:
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        dead = f"http://127.0.0.1:{s.getsockname()[1]}"
    _register(monkeypatch, dead, served.files)
    with pytest.raises(datasets.ModelUnavailableError) as info:
        datasets.model("tiny-tent")
    assert not isinstance(info.value, datasets.ModelChecksumError)
    msg = str(info.value)
    for part in ("'tiny-tent'", f"{dead}/tent.off", str(served.cache), "FVFVIZ_DATA_DIR",
                 "tent.off from"):
        assert part in msg, (part, msg)
    assert info.value.urls == [f"{dead}/tent.off"] and info.value.cache == served.cache
    # the server up, the file not on it (HTTP 404)
    _register(monkeypatch, served.url, served.files)
    (served.files / "tent.off").unlink()
    with pytest.raises(datasets.ModelUnavailableError, match=r"tent.off.*(404|Not Found)"):
        datasets.model("tiny-tent")
    assert _cache_files(served.cache) == []


def test_offline_setting_never_downloads(served, monkeypatch) -> None:
    monkeypatch.setenv(_fetch.OFFLINE_ENV, "1")
    with pytest.raises(datasets.ModelUnavailableError,
                       match=r"'tiny-octa' is not available offline.*FVFVIZ_OFFLINE.*FVFVIZ_DATA_DIR"):
        datasets.model("tiny-octa")
    assert sum(served.requests.values()) == 0
    monkeypatch.delenv(_fetch.OFFLINE_ENV)
    datasets.model("tiny-octa")  # online again: fetched
    monkeypatch.setenv(_fetch.OFFLINE_ENV, "1")
    assert datasets.model("tiny-octa").n_points == 6  # offline: from the cache


def test_a_local_directory_of_the_original_files(served, monkeypatch, tmp_path) -> None:
    """$FVFVIZ_DATA_DIR: no request; the files are checked all the same."""
    local = tmp_path / "by-hand"
    shutil.copytree(served.files, local)
    monkeypatch.setenv(_fetch.DATA_DIR_ENV, str(local))
    monkeypatch.setenv(_fetch.OFFLINE_ENV, "1")
    assert datasets.model("tiny-octa").n_points == 6
    assert np.array_equal(datasets.correspondence("tiny-octa", "tiny-tent"), [4, 1, 2, 3, 0, 0])
    assert sum(served.requests.values()) == 0
    assert _cache_files(served.cache) == ["models/tiny-octa.npz"]  # sources stay where they are
    (local / "tent.off").write_text(_TENT.replace("0 0 2", "0 0 3"))
    with pytest.raises(datasets.ModelChecksumError, match=r"by-hand/tent.off \(from FVFVIZ_DATA_DIR\)"):
        datasets.model("tiny-tent")


def test_a_mirror_replaces_the_urls(served, monkeypatch) -> None:
    _register(monkeypatch, "http://127.0.0.1:9/unreachable", served.files)
    monkeypatch.setenv(_fetch.MIRROR_ENV, served.url + "/")
    assert datasets.model("tiny-tent").n_points == 5
    assert served.requests == {"tent.off": 1}


def test_a_changed_registry_checksum_rebuilds_the_cached_model(served, monkeypatch) -> None:
    """A cached model records the sources it was built from: a registry update is not hidden by
    a stale cache."""
    datasets.model("tiny-tent")
    (served.files / "tent.off").write_text(_TENT.replace("0 0 2", "0 0 3"))
    new = hashlib.sha256((served.files / "tent.off").read_bytes()).hexdigest()
    _register(monkeypatch, served.url, served.files, sha={"tent.off": new})
    assert np.asarray(datasets.model("tiny-tent").points)[4, 2] == 3.0
    assert served.requests["tent.off"] == 2


def test_the_errors_pickle_with_their_details() -> None:
    """Dask sends a worker's exception back pickled."""
    err = datasets.ModelUnavailableError("m is not available", model="m", urls=["http://x/y"],
                                         cache=Path("/c"))
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is datasets.ModelUnavailableError and str(back) == "m is not available"
    assert (back.model, back.urls, back.cache) == ("m", ["http://x/y"], Path("/c"))


def test_without_shared_the_fetched_model_tests_skip(tmp_path) -> None:
    """The root conftest's other mode: no ../shared, no network: those tests skip, spot's run."""
    env = {**os.environ, SHARED_ENV: str(tmp_path / "no-shared")}
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs",
                        "tests/test_datasets.py::test_models_load_with_documented_sizes"],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert "1 passed, 5 skipped" in p.stdout, p.stdout[-2000:]
    assert "needs fetched model 'bunny'" in p.stdout
