"""The one exception type of the ``robots`` package."""


class RobotError(ValueError):
    """A robot was asked for something it cannot do.

    Raised for every user error (unknown robot or frame name, missing URDF file, unsupported joint,
    badly shaped or non-finite input), always with one sentence that names the problem.
    """
