"""A planar robot's kinematics compiled by Numba, for solvers' inner loops.

:class:`robots.kinematics.Planar` (every rotation about z, as the paper's arms) evaluates the
compiled model with NumPy over a batch; a solver that iterates on one posture at a time pays
NumPy's call overhead (about a microsecond a call) many times per iteration. :func:`fk_jacobian`
is the same closed form for one posture, ``x -> y, dy/dx`` with the articulation's chain rule,
written over the flat arrays of :class:`Kinematics` and compiled by Numba (``nopython``, cached
on disk), so that a whole Newton loop can run in compiled code (:mod:`methods.newton`).

The geometry is read from the Pinocchio model through :func:`robots.kinematics.compile_model`
and never typed by hand; tests hold :func:`fk_jacobian` to Pinocchio.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from robots.articulation import DERIVATIVE_CLIP, Articulation
from robots.kinematics import Planar


class Kinematics(NamedTuple):
    """A planar program and its articulation as arrays (``n`` joint steps, ``e`` endpoints).

    Attributes:
        parent: (n,) parent step of each joint step, -1 for the world.
        translation: (n, 3) placement translation in the parent's frame, workspace units.
        turn_cos: (n,) cosine of the placement's rotation about z.
        turn_sin: (n,) its sine.
        revolute: (n,) True for a revolute joint, False for a prismatic one.
        sign: (n,) a revolute joint's axis is ``sign * z``.
        axis: (n, 3) a prismatic joint's unit axis in its own frame.
        q_index: (n,) index of the joint's coordinate in q.
        endpoint_parent: (e,) the joint step each endpoint frame hangs from, -1 for the world.
        endpoint_translation: (e, 3) the frame's origin in that step's frame.
        coords: (c,) the world axes measured per endpoint (0: x, 1: y, 2: z).
        asin: (dof,) True where the unit is asin-coded, ``q = offset + scale * asin(x)``.
        sine_coded: (dof,) True where it is so with ``scale`` +-1 and ``offset`` 0 and turns a
            revolute joint (the paper's joints): then ``sin q = scale x`` and
            ``cos q = sqrt(1 - x^2)``, without a trigonometric call.
        scale: (dof,) the articulation's scales.
        offset: (dof,) the articulation's offsets.
    """

    parent: np.ndarray
    translation: np.ndarray
    turn_cos: np.ndarray
    turn_sin: np.ndarray
    revolute: np.ndarray
    sign: np.ndarray
    axis: np.ndarray
    q_index: np.ndarray
    endpoint_parent: np.ndarray
    endpoint_translation: np.ndarray
    coords: np.ndarray
    asin: np.ndarray
    sine_coded: np.ndarray
    scale: np.ndarray
    offset: np.ndarray


def kinematics(model: Planar, articulation: Articulation) -> Kinematics:
    """The arrays of ``model`` and ``articulation`` that :func:`fk_jacobian` reads."""
    joints, endpoints = model.program.joints, model.program.endpoints
    turning = {j.q_index for j in joints if j.motion == "revolute"}  # the units that turn a joint
    return Kinematics(
        parent=np.array([j.parent for j in joints], dtype=np.int64),
        translation=np.array([j.translation for j in joints], dtype=float).reshape(-1, 3),
        turn_cos=np.cos(model.turn),
        turn_sin=np.sin(model.turn),
        revolute=np.array([j.motion == "revolute" for j in joints], dtype=bool),
        sign=np.array(model.axis_sign, dtype=float),
        axis=np.array([j.axis for j in joints], dtype=float).reshape(-1, 3),
        q_index=np.array([j.q_index for j in joints], dtype=np.int64),
        endpoint_parent=np.array([e.parent for e in endpoints], dtype=np.int64),
        endpoint_translation=np.array([e.translation for e in endpoints], dtype=float).reshape(-1, 3),
        coords=np.array(model.program.coords, dtype=np.int64),
        asin=np.array([kind == "asin" for kind in articulation.kinds], dtype=bool),
        sine_coded=np.array(
            [
                i in turning and kind == "asin" and abs(scale) == 1.0 and offset == 0.0
                for i, (kind, scale, offset) in enumerate(
                    zip(articulation.kinds, articulation.scale, articulation.offset)
                )
            ]
        ),
        scale=np.array(articulation.scale, dtype=float),
        offset=np.array(articulation.offset, dtype=float),
    )


@numba.njit(cache=True, error_model="numpy")
def scratch(k: Kinematics) -> tuple[np.ndarray, np.ndarray]:
    """The work arrays of :func:`fk_jacobian` for ``k``: per joint step its pose (n, 8), per
    unit ``q`` and ``dq/dx`` (2, dof); allocated once by a caller that evaluates many postures."""
    return np.empty((k.parent.shape[0], 8)), np.empty((2, k.scale.shape[0]))


@numba.njit(cache=True, error_model="numpy", inline="always")
def fk_jacobian(
    k: Kinematics, x: np.ndarray, y: np.ndarray, J: np.ndarray, poses: np.ndarray, units: np.ndarray
) -> None:
    """``y = c(x)`` into ``y`` (target_dim,) and ``dy/dx`` into ``J`` (target_dim, dof) at the
    posture ``x`` (dof,), articulatory units within [-1, 1]; ``poses`` and ``units`` are work
    arrays (:func:`scratch`).

    A joint step's world frame is a rotation about z, held as its cosine and sine, and an origin
    ``p``: the parent's rotation turned by the placement's (plus ``sign q`` for a revolute joint)
    at ``p_parent + R_parent t`` (plus ``q`` times the world axis for a prismatic one), the turns
    composed by the angle-addition formulas. A revolute joint's column of ``dy/dq`` is
    ``sign z x (p_endpoint - p_joint)``, a prismatic one's its world axis; ``dq/dx`` is ``scale``
    (linear units) or ``scale / sqrt(1 - x^2)`` (asin units, x clipped to
    :data:`robots.articulation.DERIVATIVE_CLIP`).
    """
    (
        parent,
        translation,
        turn_cos,
        turn_sin,
        revolute,
        sign,
        axis,
        q_index,
        endpoint_parent,
        endpoint_translation,
        coords,
        asin,
        sine_coded,
        scale,
        offset,
    ) = k
    q, dq = units[0], units[1]
    for i in range(x.shape[0]):
        if asin[i]:
            if not sine_coded[i]:  # (a sine-coded unit's q is not read)
                q[i] = offset[i] + scale[i] * np.arcsin(min(max(x[i], -1.0), 1.0))
            xc = min(max(x[i], -DERIVATIVE_CLIP), DERIVATIVE_CLIP)
            dq[i] = scale[i] * (1.0 / np.sqrt(1.0 - xc * xc))
        else:
            q[i] = offset[i] + scale[i] * x[i]
            dq[i] = scale[i]
    # poses[j]: cos and sin of the rotation, the origin (3) after the motion, the column point (3):
    # a revolute joint's origin, a prismatic joint's world axis.
    for j in range(parent.shape[0]):
        p = parent[j]
        if p >= 0:
            c, s = poses[p, 0], poses[p, 1]
            px, py, pz = poses[p, 2], poses[p, 3], poses[p, 4]
        else:
            c, s, px, py, pz = 1.0, 0.0, 0.0, 0.0, 0.0
        tx, ty, tz = translation[j, 0], translation[j, 1], translation[j, 2]
        px, py, pz = px + c * tx - s * ty, py + s * tx + c * ty, pz + tz
        c, s = c * turn_cos[j] - s * turn_sin[j], s * turn_cos[j] + c * turn_sin[j]
        i = q_index[j]
        if revolute[j]:
            poses[j, 5], poses[j, 6], poses[j, 7] = px, py, pz
            if sine_coded[i]:
                xi = min(max(x[i], -1.0), 1.0)
                cq, sq = np.sqrt((1.0 - xi) * (1.0 + xi)), scale[i] * xi  # (1 - x)(1 + x): no cancellation
            else:
                cq, sq = np.cos(q[i]), np.sin(q[i])
            sq *= sign[j]
            c, s = c * cq - s * sq, s * cq + c * sq
        else:
            ax, ay, az = axis[j, 0], axis[j, 1], axis[j, 2]
            dx, dy = c * ax - s * ay, s * ax + c * ay
            poses[j, 5], poses[j, 6], poses[j, 7] = dx, dy, az
            px, py, pz = px + q[i] * dx, py + q[i] * dy, pz + q[i] * az
        poses[j, 0], poses[j, 1] = c, s
        poses[j, 2], poses[j, 3], poses[j, 4] = px, py, pz
    J[:, :] = 0.0
    width = coords.shape[0]
    for e in range(endpoint_parent.shape[0]):
        p = endpoint_parent[e]
        tx, ty, tz = endpoint_translation[e, 0], endpoint_translation[e, 1], endpoint_translation[e, 2]
        if p >= 0:
            c, s = poses[p, 0], poses[p, 1]
            ex, ey, ez = poses[p, 2] + c * tx - s * ty, poses[p, 3] + s * tx + c * ty, poses[p, 4] + tz
        else:
            ex, ey, ez = tx, ty, tz
        for r in range(width):
            axis = coords[r]
            y[e * width + r] = ex if axis == 0 else (ey if axis == 1 else ez)
        j = p
        while j >= 0:
            if revolute[j]:
                dx, dy, dz = -sign[j] * (ey - poses[j, 6]), sign[j] * (ex - poses[j, 5]), 0.0
            else:
                dx, dy, dz = poses[j, 5], poses[j, 6], poses[j, 7]
            qi = q_index[j]
            for r in range(width):
                axis = coords[r]
                J[e * width + r, qi] = (dx if axis == 0 else (dy if axis == 1 else dz)) * dq[qi]
            j = parent[j]
