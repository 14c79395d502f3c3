"""Progress on stderr for the long steps, shared by the filters (``progress_bar=True``) and the
CLI: one line per step with the time since the start, and tqdm bars for the eigen-solve (in
eigenpairs) and the operator tensor (in vertices)."""

from __future__ import annotations

import sys
import time
from typing import Any


class Progress:
    """Step messages and progress bars on stderr; silent when ``enabled`` is False.

    Parameters
    ----------
    enabled : bool
        Report at all (``progress_bar=`` of the filters, ``not --quiet`` in the CLI).
    """

    def __init__(self, enabled: bool) -> None:
        if not isinstance(enabled, bool):
            raise TypeError(f"progress_bar must be a bool, got {type(enabled).__name__}.")
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self._bars: dict[str, Any] = {}

    def __call__(self, message: str) -> None:
        """One line, ``[  12.3s] message``."""
        if not self.enabled:
            return
        from tqdm.auto import tqdm

        tqdm.write(f"[{time.perf_counter() - self.t0:6.1f}s] {message}", file=sys.stderr)

    def _advance(self, desc: str, unit: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        from tqdm.auto import tqdm

        bar = self._bars.get(desc)
        if bar is None:
            bar = self._bars[desc] = tqdm(total=total, desc=f"fvfviz: {desc}", unit=unit,
                                          file=sys.stderr)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()
            del self._bars[desc]

    def chunk(self, done: int, total: int) -> None:
        """The operator tensor, ``done`` of ``total`` vertices."""
        self._advance("operator tensor", "vertices", done, total)

    def pairs(self, done: int, total: int) -> None:
        """The Laplace–Beltrami eigen-solve, ``done`` of ``total`` eigenpairs converged."""
        self._advance("LB eigenpairs", "pairs", done, total)

    def callbacks(self) -> dict[str, Any]:
        """The progress keywords of :meth:`fvfviz.core.SpaceCache.get` (none when disabled)."""
        return ({"progress": self, "chunk_progress": self.chunk,
                 "eigen_progress": self.pairs} if self.enabled else {})
