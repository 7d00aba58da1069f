"""The array type every dp_* module annotates with: float64 numpy arrays of any shape."""

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
