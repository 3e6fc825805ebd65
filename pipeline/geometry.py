"""Small geometric concepts shared by every stage: polygon areas and the like.

Arrays in, arrays out; nothing here knows of studies or files.
"""

from __future__ import annotations

import numpy as np


# -- polygons ---------------------------------------------------------------
def ring_signed_area(ring: np.ndarray) -> float:
    """Shoelace area of a closed ring ``(N, 2)``; positive when clockwise on screen."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
