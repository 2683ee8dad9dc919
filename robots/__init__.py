"""Plants for the excess-degrees-of-freedom workbench: Pinocchio models and their backends.

    >>> import robots
    >>> arm = robots.load("manipulator-1")
    >>> arm.fk([0, 0, 0, 0, 0, 0])
    array([0.4, 0. ])

A :class:`Robot` maps the paper's articulatory units x (each in [-1, 1]) through an
:class:`Articulation` to joint coordinates and on to endpoint positions y = c(x); it gives values
and Jacobians from Pinocchio and CasADi and Torch versions generated from the same model.
"""

from collections.abc import Sequence

from robots import example_robots, loading
from robots.articulation import Articulation
from robots.errors import RobotError
from robots.loading import available, from_urdf
from robots.robot import Robot

__all__ = ["Articulation", "Robot", "RobotError", "available", "from_urdf", "load"]


def load(name: str, coords: str | Sequence[str] | None = None) -> Robot:
    """The registered robot ``name`` (:func:`robots.loading.load`), or with the optional extra one
    of example-robot-data's by its name ``erd:NAME`` (:mod:`robots.example_robots`)."""
    if name.startswith(example_robots.PREFIX):
        return example_robots.load(name, coords)
    return loading.load(name, coords)
