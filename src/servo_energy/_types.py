"""Shared type aliases: scalars and numpy arrays broadcast alike everywhere."""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

FloatArray: TypeAlias = NDArray[np.float64]
BoolArray: TypeAlias = NDArray[np.bool_]
Real: TypeAlias = float | FloatArray
