"""Files fetched on demand into a local cache, checked by SHA-256 (standard library only).

The research-use models of :mod:`fvfviz.datasets` are not shipped in the package; their original
files are downloaded on first use (or taken from a local directory) and kept in a cache. Settings,
read at each call (environment variables):

``FVFVIZ_DATA_DIR``
    A local directory holding the original files under their registry names (see
    ``fvfviz/data/SOURCES.md``): used instead of downloading, checked by SHA-256 all the same.
``FVFVIZ_DATA_CACHE``
    The cache directory (default: ``$XDG_CACHE_HOME/fvfviz``, ``~/.cache/fvfviz``, or
    ``%LOCALAPPDATA%\\fvfviz\\Cache`` on Windows).
``FVFVIZ_DATA_MIRROR``
    A base URL serving the files under their registry names (``<mirror>/<filename>``), used
    instead of each file's original URL (a local mirror; the tests' local server).
``FVFVIZ_OFFLINE``
    ``1`` (or ``true``/``yes``): never download; a file not in the data directory or the cache
    raises :class:`ModelUnavailableError`.

No pyvista import here: the root ``conftest.py`` and core-only environments use it.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import sys
import tempfile
import urllib.error
import urllib.request
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CACHE_ENV", "DATA_DIR_ENV", "MIRROR_ENV", "OFFLINE_ENV", "ModelChecksumError",
           "ModelUnavailableError", "Source", "cache_dir", "fetch_sources", "sha256_of"]

DATA_DIR_ENV = "FVFVIZ_DATA_DIR"
CACHE_ENV = "FVFVIZ_DATA_CACHE"
MIRROR_ENV = "FVFVIZ_DATA_MIRROR"
OFFLINE_ENV = "FVFVIZ_OFFLINE"
#: seconds a download may stall before it counts as unreachable
TIMEOUT = 60.0
_CHUNK = 1 << 20


@dataclass(frozen=True)
class Source:
    """One original file of a model.

    Attributes
    ----------
    filename : str
        Its name in the cache, in ``$FVFVIZ_DATA_DIR`` and on a mirror (a plain file name).
    sha256 : str
        The SHA-256 of its bytes (64 lowercase hex digits).
    url : str or None
        Where it is downloaded from; ``None`` for a file that is never fetched (a shipped model's
        source, rebuilt by ``fvfviz/data/make.py`` only).
    """

    filename: str
    sha256: str
    url: str | None = None

    def __post_init__(self) -> None:
        if Path(self.filename).name != self.filename or self.filename in ("", ".", ".."):
            raise ValueError(f"Source.filename must be a plain file name, got {self.filename!r}.")
        if len(self.sha256) != 64 or set(self.sha256) - set("0123456789abcdef"):
            raise ValueError(f"Source.sha256 of {self.filename!r} must be 64 lowercase hex digits, "
                             f"got {self.sha256!r}.")


class ModelUnavailableError(OSError):
    """A model's original files could be neither found locally nor downloaded (offline, server
    down, file missing on the server, downloads disabled).

    The message names the model, the URL(s), the cache directory and how to provide the files by
    hand (``$FVFVIZ_DATA_DIR``). Attributes: ``model`` (str), ``urls`` (list of str), ``cache``
    (:class:`~pathlib.Path`).
    """

    def __init__(self, message: str, *, model: str = "", urls: Sequence[str] = (),
                 cache: Path | None = None) -> None:
        super().__init__(message)  # one argument: pickles (Dask) as cls(message) + __dict__
        self.model = model
        self.urls = list(urls)
        self.cache = Path() if cache is None else cache

    def __str__(self) -> str:  # OSError's own str() would show the args tuple
        return str(self.args[0])


class ModelChecksumError(ModelUnavailableError):
    """A model's file (downloaded or in ``$FVFVIZ_DATA_DIR``) does not have the registered SHA-256:
    nothing of it is kept in the cache."""


def _truthy(value: str | None) -> bool:
    return (value or "").strip().lower() in ("1", "true", "yes", "on")


def cache_dir() -> Path:
    """The cache directory of fetched files: ``$FVFVIZ_DATA_CACHE`` if set, else the platform's
    user cache (``$XDG_CACHE_HOME/fvfviz`` or ``~/.cache/fvfviz``; ``%LOCALAPPDATA%\\fvfviz\\Cache``
    on Windows). Not created here."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    if sys.platform == "win32" and os.environ.get("LOCALAPPDATA"):
        return Path(os.environ["LOCALAPPDATA"]) / "fvfviz" / "Cache"
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "fvfviz"


def sha256_of(path: Path) -> str:
    """The SHA-256 of a file's bytes, as 64 lowercase hex digits."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(_CHUNK), b""):
            h.update(chunk)
    return h.hexdigest()


def _url(src: Source) -> str | None:
    mirror = os.environ.get(MIRROR_ENV)
    if mirror:
        return f"{mirror.rstrip('/')}/{src.filename}"
    return src.url


def _manual_hint(model: str, sources: Sequence[Source]) -> str:
    files = "; ".join(f"{s.filename} from {s.url}" for s in sources)
    return (f"To provide model {model!r} by hand, download its original files ({files}), put them "
            f"under these names in one directory and set {DATA_DIR_ENV} to that directory "
            f"(origins and terms: fvfviz/data/SOURCES.md).")


@contextlib.contextmanager
def _temporary_beside(target: Path) -> Iterator[Path]:
    """A temporary file in ``target``'s directory, removed unless the caller moved it."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
    finally:
        tmp.unlink(missing_ok=True)


def _reason(exc: BaseException) -> str:
    """A short reason for a failed download: ``HTTP 404 Not Found``, the socket error, ..."""
    if isinstance(exc, urllib.error.HTTPError):
        return f"HTTP {exc.code} {exc.reason}"
    return str(getattr(exc, "reason", None) or exc)


def _download(url: str, dest: Path) -> None:
    with urllib.request.urlopen(url, timeout=TIMEOUT) as response, open(dest, "wb") as out:
        for chunk in iter(lambda: response.read(_CHUNK), b""):
            out.write(chunk)


def _fetch_one(src: Source, *, model: str, sources: Sequence[Source], cache: Path) -> Path:
    local = os.environ.get(DATA_DIR_ENV)
    if local:
        path = Path(local).expanduser() / src.filename
        if path.is_file():
            digest = sha256_of(path)
            if digest != src.sha256:
                raise ModelChecksumError(
                    f"model {model!r}: {path} (from {DATA_DIR_ENV}) has SHA-256 {digest}, not the "
                    f"registered {src.sha256}: it is not the original {src.filename}. Replace it "
                    f"with the file from {src.url}, or unset {DATA_DIR_ENV} to download it into "
                    f"the cache directory {cache}.", model=model, urls=[str(src.url)], cache=cache)
            return path
    cached = cache / "sources" / src.filename
    if cached.is_file():
        if sha256_of(cached) == src.sha256:
            return cached
        cached.unlink(missing_ok=True)  # stale or damaged: fetched again below
    url = _url(src)
    where = f"not in {DATA_DIR_ENV}={local}" if local else f"{DATA_DIR_ENV} is not set"
    if url is None:
        raise ModelUnavailableError(
            f"model {model!r}: {src.filename} has no download URL and is not in the cache "
            f"directory {cache} ({where}). {_manual_hint(model, sources)}",
            model=model, urls=[], cache=cache)
    if _truthy(os.environ.get(OFFLINE_ENV)):
        raise ModelUnavailableError(
            f"model {model!r} is not available offline: {src.filename} is not in the cache "
            f"directory {cache} ({where}), and downloads from {url} are disabled by "
            f"{OFFLINE_ENV}. {_manual_hint(model, sources)}", model=model, urls=[url], cache=cache)
    with _temporary_beside(cached) as tmp:
        try:
            _download(url, tmp)
        except (OSError, ValueError) as exc:  # URLError, HTTPError, timeouts, bad URL
            reason = _reason(exc)
            raise ModelUnavailableError(
                f"model {model!r} is not available: downloading {src.filename} from {url} failed "
                f"({reason}); the cache directory is {cache} ({where}). Retry when online, or "
                f"provide the files by hand. {_manual_hint(model, sources)}",
                model=model, urls=[url], cache=cache) from exc
        digest = sha256_of(tmp)
        if digest != src.sha256:
            raise ModelChecksumError(
                f"model {model!r}: the file downloaded from {url} has SHA-256 {digest}, not the "
                f"registered {src.sha256} of {src.filename}; it was discarded (nothing kept in the "
                f"cache directory {cache}). The server may have changed the file or the download "
                f"was damaged. {_manual_hint(model, sources)}", model=model, urls=[url],
                cache=cache)
        os.replace(tmp, cached)
    return cached


def fetch_sources(model: str, sources: Sequence[Source], *, cache: Path | None = None) -> list[Path]:
    """Local paths of a model's original files, each with its registered SHA-256.

    Per file, in order: ``$FVFVIZ_DATA_DIR/<filename>`` (if the variable is set and the file
    exists; a wrong checksum there is an error), the cache (``<cache>/sources/<filename>``; a
    wrong checksum there is fetched again), else a download from ``$FVFVIZ_DATA_MIRROR`` or the
    file's URL into a temporary file, moved into the cache only once its checksum is right.

    Parameters
    ----------
    model : str
        The model's name (for the messages).
    sources : sequence of Source
        Its files.
    cache : Path, optional
        The cache directory; default :func:`cache_dir`.

    Returns
    -------
    list of Path
        One path per source, in order.

    Raises
    ------
    ModelChecksumError
        A file does not have its registered SHA-256 (nothing of it kept in the cache).
    ModelUnavailableError
        A file is neither local nor downloadable (offline, server down, ``FVFVIZ_OFFLINE``).
    """
    cache = cache_dir() if cache is None else Path(cache)
    return [_fetch_one(s, model=model, sources=sources, cache=cache) for s in sources]
