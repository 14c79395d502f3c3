"""Loaded by Python at start-up when this folder is on PYTHONPATH.

Debian's ParaView 5.11 decorators (``paraview/detail/pythonalgorithm.py``) call
``inspect.getargspec``, which Python 3.11 removed; restore it as ``getfullargspec``.
"""

import inspect

if not hasattr(inspect, "getargspec"):
    inspect.getargspec = inspect.getfullargspec  # type: ignore[attr-defined]
