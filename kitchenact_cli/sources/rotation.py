"""A tf sample's 4x4 matrix from its translation and quaternion, without scipy.

One transform at a time in plain floats: the arithmetic of scipy's
``Rotation.from_quat(q).as_matrix()`` in the same order (normalise, then the products),
so the matrices are the same to the bit (tests compare them), at a small part of the cost
of building a ``Rotation`` per transform, and the readers start without importing scipy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt


def rigid_matrix(
    translation: Sequence[float], quaternion_xyzw: Sequence[float]
) -> npt.NDArray[np.float64]:
    """The 4x4 homogeneous matrix (float64) mapping child coordinates into the parent.

    A zero quaternion counts as the identity rotation.
    """
    tx, ty, tz = (float(v) for v in translation)
    x, y, z, w = (float(v) for v in quaternion_xyzw)
    squares = x * x + y * y + z * z + w * w
    if math.sqrt(squares) <= 1e-12:  # an unset (protobuf) field: no rotation
        return np.array([[1.0, 0.0, 0.0, tx], [0.0, 1.0, 0.0, ty], [0.0, 0.0, 1.0, tz],
                         [0.0, 0.0, 0.0, 1.0]])
    norm = math.sqrt(squares)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([
        [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw), tx],
        [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw), ty],
        [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2, tz],
        [0.0, 0.0, 0.0, 1.0],
    ])
