"""The array type the controllers and plants share."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
"""A float64 array."""
Ints = NDArray[np.int64]
"""An int64 array (layouts, address tables)."""
