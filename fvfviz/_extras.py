"""Optional dependencies: one clear line naming the extra to install when one is missing."""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["MissingExtraError", "require"]


class MissingExtraError(ImportError):
    """An optional dependency of the feature asked for is not installed."""


def require(module: str, extra: str, feature: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming ``pip install "fvfviz[extra]"``.

    Examples
    --------
    >>> require("numpy", "core", "anything").__name__
    'numpy'
    >>> require("no_such_module_xyz", "explore", "fvfviz explore")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    fvfviz._extras.MissingExtraError: fvfviz explore needs ...: pip install "fvfviz[explore]"
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        top = module.split(".")[0]
        raise MissingExtraError(f"{feature} needs {top}, which is not installed: "
                                f'pip install "fvfviz[{extra}]"') from exc
