"""Collection rules for the whole repository.

With only numpy and scipy installed (as under ParaView's own Python) the core's tests and
doctests must still run: the modules that need the PyVista layer are then not collected.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

HERE = Path(__file__).parent
#: the package modules that need no pyvista: the core (fvfviz/core/) and these
PURE = {"_extras.py", "_fetch.py", "_progress.py"}
#: test modules and package modules that import pyvista (directly or through fvfviz's filters):
#: every module of the PyVista layer (all of fvfviz/ outside core/, but PURE), and these tests
NEEDS_PYVISTA = [
    *(f"fvfviz/{p.name}" for p in sorted((HERE / "fvfviz").glob("*.py")) if p.name not in PURE),
    "fvfviz/data/make.py",
    "tests/test_akvf.py",
    "tests/test_cli.py",
    "tests/test_datasets.py",
    "tests/test_design.py",
    "tests/test_explorer.py",
    "tests/test_filters.py",
    "tests/test_flows.py",
    "tests/test_frontends.py",
    "tests/test_gallery*.py",  # the gallery's scripts and their helpers' tests
    "tests/test_packaging.py",
    "tests/test_paraview.py",
    "tests/test_real_meshes.py",
    "tests/test_render*.py",
    "tests/test_singularities.py",
    "tests/test_surface.py",
    "tests/test_trace.py",
    "tests/test_transport.py",
]

collect_ignore_glob = [] if importlib.util.find_spec("pyvista") else NEEDS_PYVISTA


# --- the fetched models (fvfviz.datasets.FETCHED_MODELS) in tests: never the network -------------
# With ../shared/meshes (the models' original files): served by a local HTTP server for the whole
# session, with a fresh cache, so every test that loads a fetched model goes through the real
# download, checksum and processing path. Without it: downloads are disabled and a test that needs
# a fetched model is skipped (its ModelUnavailableError becomes a skip). FVFVIZ_TEST_SHARED set to
# another folder (e.g. a nonexistent one) simulates either case.
from collections.abc import Iterator  # noqa: E402

import pytest  # noqa: E402

from fvfviz import _fetch  # noqa: E402
from tests._fetching import SHARED_ENV, serve_directory, shared_dir  # noqa: E402

#: whether this session serves the fetched models' files (../shared/meshes exists)
MODEL_FILES = shared_dir() / "meshes"
SERVING_MODELS = MODEL_FILES.is_dir()


@pytest.fixture(scope="session", autouse=True)
def fetched_models_source(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str | None]:
    """The base URL the fetched models come from in this session (``None``: offline, skipped).

    Set in ``os.environ`` so that subprocesses (the CLI, gallery scripts, Dask workers) use it too.
    """
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(_fetch.CACHE_ENV, str(tmp_path_factory.mktemp("fvfviz-cache")))
        mp.delenv(_fetch.DATA_DIR_ENV, raising=False)
        if not SERVING_MODELS:
            mp.delenv(_fetch.MIRROR_ENV, raising=False)
            mp.setenv(_fetch.OFFLINE_ENV, "1")
            yield None
            return
        mp.delenv(_fetch.OFFLINE_ENV, raising=False)
        with serve_directory(MODEL_FILES) as (url, _requests):
            mp.setenv(_fetch.MIRROR_ENV, url)
            yield url


def _skip_if_unserved(exc: BaseException) -> None:
    if (not SERVING_MODELS and isinstance(exc, _fetch.ModelUnavailableError)
            and not isinstance(exc, _fetch.ModelChecksumError)):
        pytest.skip(f"needs fetched model {exc.model!r}: {MODEL_FILES} is absent "
                    f"(${SHARED_ENV} or ../shared) and tests never use the network")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item: pytest.Item) -> Iterator[None]:
    try:
        return (yield)
    except _fetch.ModelUnavailableError as exc:
        _skip_if_unserved(exc)
        raise


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Iterator[None]:
    try:
        return (yield)
    except _fetch.ModelUnavailableError as exc:
        _skip_if_unserved(exc)
        raise
