"""Array types shared by the package (one definition)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["FloatArray", "IntArray"]

#: float64 array of any shape
FloatArray = NDArray[np.float64]
#: int64 array of any shape
IntArray = NDArray[np.int64]
