"""Small geometric concepts shared by every stage: polygon areas and the like.

Arrays in, arrays out; nothing here knows of studies or files.
"""

from __future__ import annotations

import numpy as np

#: The name of the world frame of every study, mesh and label file. x grows
#: along the columns, y along the rows (down the image: posterior, since
#: anterior is up) and z superior. With y posterior and z superior a
#: right-handed frame has x towards the patient's left: the transverse image
#: is seen from the feet, as radiology shows it. NRRD and DICOM call this
#: frame left-posterior-superior; NIfTI's is right-anterior-superior, the same
#: axes with x and y negated.
WORLD_SPACE = "left-posterior-superior"


# -- polygons ---------------------------------------------------------------
def ring_signed_area(ring: np.ndarray) -> float:
    """Shoelace area of a closed ring ``(N, 2)``; positive when clockwise on screen."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
