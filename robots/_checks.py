"""Input checks shared by the articulation maps and the robot."""

from typing import Any

import numpy as np

from robots.errors import RobotError


def configuration(values: Any, dof: int, name: str) -> np.ndarray:
    """``values`` as a float array of shape (dof,) or (N, dof), all finite.

    ``name`` is the argument's symbol in messages ("x" for articulatory units, "q" for joint
    coordinates). Raises RobotError naming the problem otherwise.
    """
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as error:
        raise RobotError(f"{name} must be an array of numbers; {error}.") from None
    if array.ndim not in (1, 2) or array.shape[-1] != dof:
        raise RobotError(f"{name} must have shape ({dof},) or (N, {dof}); got {array.shape}.")
    if not np.isfinite(array).all():
        raise RobotError(f"{name} contains NaN or inf.")
    return array
