"""Progress for the long steps, shared by the filters (``progress_bar=``), the CLI and the
explorer: one line per step with the time since the start, and bars for the eigen-solve (in
eigenpairs) and the operator tensor (in vertices), as tqdm bars on stderr or as lines sent to a
callable (the explorer shows them in the page)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any


class Progress:
    """Step messages and progress bars; silent when ``enabled`` is False.

    Parameters
    ----------
    enabled : bool
        Report at all (``progress_bar=`` of the filters, ``not --quiet`` in the CLI).
    sink : callable, optional
        ``sink(line)`` receives every message and bar update as one line of text instead of
        stderr (e.g. ``"LB eigenpairs: 40/116 pairs"``).
    """

    def __init__(self, enabled: bool, *, sink: Callable[[str], None] | None = None) -> None:
        if not isinstance(enabled, bool):
            raise TypeError(f"progress_bar must be a bool, got {type(enabled).__name__}.")
        self.enabled = enabled
        self.sink = sink
        self.t0 = time.perf_counter()
        self._bars: dict[str, Any] = {}

    @classmethod
    def of(cls, progress_bar: bool | Callable[[str], None]) -> Progress:
        """The reporter for a filter's ``progress_bar=``: a bool (tqdm bars on stderr or
        nothing) or a callable receiving the lines.

        Parameters
        ----------
        progress_bar : bool or callable
        """
        if callable(progress_bar):
            return cls(True, sink=progress_bar)
        if not isinstance(progress_bar, bool):
            raise TypeError(f"progress_bar must be a bool or a callable taking one line of "
                            f"text, got {type(progress_bar).__name__}.")
        return cls(progress_bar)

    def __call__(self, message: str) -> None:
        """One line, ``[  12.3s] message``.

        Parameters
        ----------
        message : str
        """
        if not self.enabled:
            return
        line = f"[{time.perf_counter() - self.t0:6.1f}s] {message}"
        if self.sink is not None:
            self.sink(line)
            return
        from tqdm.auto import tqdm

        tqdm.write(line, file=sys.stderr)

    def _advance(self, desc: str, unit: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self.sink is not None:
            self.sink(f"{desc}: {done}/{total} {unit}")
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
        """The operator tensor, ``done`` of ``total`` vertices.

        Parameters
        ----------
        done, total : int
        """
        self._advance("operator tensor", "vertices", done, total)

    def pairs(self, done: int, total: int) -> None:
        """The Laplace–Beltrami eigen-solve, ``done`` of ``total`` eigenpairs converged.

        Parameters
        ----------
        done, total : int
        """
        self._advance("LB eigenpairs", "pairs", done, total)

    def basis_pairs(self, done: int, total: int) -> None:
        """The vector-field basis' eigen-solves, ``done`` of ``total`` eigenpairs converged.

        Parameters
        ----------
        done, total : int
        """
        self._advance("basis eigenpairs", "pairs", done, total)

    def callbacks(self) -> dict[str, Any]:
        """The progress keywords of :meth:`fvfviz.core.SpaceCache.get` (none when disabled)."""
        return ({"progress": self, "chunk_progress": self.chunk, "eigen_progress": self.pairs,
                 "basis_progress": self.basis_pairs} if self.enabled else {})
