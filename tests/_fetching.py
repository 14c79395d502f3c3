"""Where the tests get the fetched models from (no network in tests, ever): the shared folder's
place, and a local HTTP server that serves a directory on 127.0.0.1 from a thread and counts the
requests per path. Standard library only (the root ``conftest.py`` imports it in core-only runs).
"""

from __future__ import annotations

import collections
import contextlib
import functools
import http.server
import os
import threading
from collections.abc import Iterator
from pathlib import Path

#: set to another folder (e.g. a nonexistent one) to run the tests as without ``../shared``
SHARED_ENV = "FVFVIZ_TEST_SHARED"


def shared_dir() -> Path:
    """The project's shared folder (``../shared`` beside the repository, or ``$FVFVIZ_TEST_SHARED``);
    it may not exist."""
    env = os.environ.get(SHARED_ENV)
    return Path(env) if env else Path(__file__).resolve().parents[2] / "shared"


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:  # no access log on stderr
        pass

    def do_GET(self) -> None:
        self.server.requests[self.path.lstrip("/")] += 1  # type: ignore[attr-defined]
        super().do_GET()


@contextlib.contextmanager
def serve_directory(directory: Path) -> Iterator[tuple[str, collections.Counter[str]]]:
    """Serve ``directory`` at ``http://127.0.0.1:<free port>``; yields the base URL and a counter
    of GET requests by file name. Stopped (and its port freed) on exit."""
    handler = functools.partial(_Quiet, directory=str(directory))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    server.daemon_threads = True
    server.requests = collections.Counter()  # type: ignore[attr-defined]
    thread = threading.Thread(target=server.serve_forever, name="fvfviz-test-http", daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}", server.requests  # type: ignore[attr-defined]
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)
