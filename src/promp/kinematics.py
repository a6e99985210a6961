"""Forward kinematics for task-space operations, and the unit-quaternion algebra they need.

Conventions (said once, used everywhere in promp's task-space code):

* a quaternion is ``[w, x, y, z]`` (scalar first, MuJoCo's order), of unit norm; ``q`` and
  ``-q`` are the same rotation (the double cover), and :func:`quaternion_log` picks ``w >= 0``;
* an orientation difference is a *rotation vector* ``v`` (axis times angle, radians) in the world
  frame: ``q = exp(v) * q_ref`` (left perturbation), so it matches world-frame angular Jacobians
  such as MuJoCo's ``mj_jacSite``;
* :class:`Kinematics` maps joint positions ``q (..., n_dofs)`` to an end-effector position
  ``(..., 3)`` and quaternion ``(..., 4)``, and its Jacobian ``(..., 6, n_dofs)`` stacks the
  linear rows (d position / d q) over the angular rows (world-frame angular velocity per joint
  velocity).

:class:`PlanarArm` is a plain-numpy implementation (revolute joints about ``z`` in the ``x-y``
plane) for tests and documentation; :class:`promp.sim.MujocoKinematics` implements the protocol
for any MJCF model.
"""

from __future__ import annotations

import warnings
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._linalg import frozen_copy as _ro
from ._validation import PlausibilityWarning, check_array

FloatArray = NDArray[np.float64]

__all__ = [
    "Kinematics",
    "PlanarArm",
    "check_kinematics",
    "check_quaternion",
    "left_jacobian",
    "left_jacobian_inverse",
    "quaternion_conjugate",
    "quaternion_exp",
    "quaternion_log",
    "quaternion_multiply",
    "rotation_angle",
]

UNIT_TOL = 1e-6
"""Deviation from unit norm above which an input quaternion is normalised with a warning."""


# --------------------------------------------------------------------------- quaternions
def check_quaternion(q: ArrayLike, name: str, *, tol: float = UNIT_TOL) -> FloatArray:
    """Validate quaternions ``(..., 4)`` and return unit-norm copies.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``.
    name : str
        Parameter name used in messages.
    tol : float, default 1e-6
        A norm deviating from 1 by more than this is normalised with a warning.

    Returns
    -------
    ndarray, shape (..., 4)
        Normalised copies.

    Raises
    ------
    ValueError
        For a wrong shape, non-finite values or a (numerically) zero quaternion.

    Warns
    -----
    PlausibilityWarning
        When a norm deviates from 1 by more than ``tol`` (the input is normalised).

    Examples
    --------
    >>> check_quaternion([1.0, 0.0, 0.0, 0.0], "q")
    array([1., 0., 0., 0.])
    """
    a = check_array(q, name)
    if a.ndim < 1 or a.shape[-1] != 4:
        raise ValueError(f"`{name}` must have shape (..., 4) ([w, x, y, z]), got {a.shape}")
    # (array methods and np.linalg.norm's own sum without its layers: a hot path of the
    # task-space iteration's first evaluation)
    n = np.sqrt((a * a).sum(axis=-1))
    if (n < 1e-12).any():
        raise ValueError(f"`{name}` contains a zero quaternion (norm {float(n.min()):.3g})")
    dev = float(np.abs(n - 1.0).max())
    if dev > tol:
        warnings.warn(
            f"`{name}` is not of unit norm (deviation {dev:.3g}); normalised",
            PlausibilityWarning,
            stacklevel=3,
        )
    return a / n[..., None]


def quaternion_multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a * b`` of quaternions ``(..., 4)`` (broadcast).

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions ``[w, x, y, z]``.

    Returns
    -------
    ndarray, shape (..., 4)
        The product (the rotation ``b`` followed by ``a``).

    Examples
    --------
    >>> quaternion_multiply([0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0])
    array([0., 0., 0., 1.])
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quaternion_conjugate(q: ArrayLike) -> FloatArray:
    """Conjugate ``[w, -x, -y, -z]`` (the inverse rotation of a unit quaternion).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions.

    Returns
    -------
    ndarray, shape (..., 4)
        The conjugates.

    Examples
    --------
    >>> quaternion_conjugate([1.0, 2.0, 3.0, 4.0])
    array([ 1., -2., -3., -4.])
    """
    out = np.array(q, dtype=np.float64, copy=True)
    out[..., 1:] *= -1.0
    return out


def quaternion_log(q: ArrayLike) -> FloatArray:
    """Rotation vector ``(..., 3)`` of unit quaternions: ``angle * axis``, angle in [0, pi].

    The sign of ``q`` is chosen with ``w >= 0`` (``q`` and ``-q`` give the same vector), so this
    is the logarithm of the rotation, not of the quaternion, and it is smooth except at angle pi.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``[w, x, y, z]``.

    Returns
    -------
    ndarray, shape (..., 3)
        Rotation vectors (radians).

    Examples
    --------
    >>> import numpy as np
    >>> v = quaternion_log([np.cos(0.25), 0.0, 0.0, np.sin(0.25)])   # 0.5 rad about z
    >>> np.round(v, 12)
    array([0. , 0. , 0.5])
    """
    q = np.asarray(q, dtype=np.float64)
    q = np.where(q[..., :1] < 0.0, -q, q)
    w = q[..., 0]
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    small = s < 1e-8
    # 2 atan2(s, w) / s, and its series 2 / w (1 - s^2 / (3 w^2)) near s = 0
    safe_s = np.where(small, 1.0, s)
    ws = np.where(small, w, 1.0)
    factor = np.where(
        small, 2.0 / ws * (1.0 - s * s / (3.0 * ws * ws)), 2.0 * np.arctan2(s, w) / safe_s
    )
    return v * factor[..., None]


def quaternion_exp(v: ArrayLike) -> FloatArray:
    """Unit quaternion ``(..., 4)`` of rotation vectors ``(..., 3)``, the inverse of the log.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Rotation vectors (radians).

    Returns
    -------
    ndarray, shape (..., 4)
        ``[cos(a / 2), sin(a / 2) v / a]``, ``a = |v|``, of unit norm to round-off.

    Examples
    --------
    >>> import numpy as np
    >>> q = quaternion_exp([0.0, 0.0, np.pi])
    >>> np.round(q, 12)
    array([0., 0., 0., 1.])
    """
    v = np.asarray(v, dtype=np.float64)
    a = np.linalg.norm(v, axis=-1)
    half = 0.5 * np.sinc(a / (2.0 * np.pi))  # sin(a / 2) / a, smooth at 0
    q = np.concatenate([np.cos(0.5 * a)[..., None], v * half[..., None]], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotation_angle(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Geodesic angle (radians, in [0, pi]) between the rotations of quaternions ``a`` and ``b``.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Unit quaternions (either sign).

    Returns
    -------
    ndarray, shape (...)
        The angle of ``a * conj(b)``.

    Examples
    --------
    >>> import numpy as np
    >>> q = np.array([np.cos(0.1), np.sin(0.1), 0.0, 0.0])
    >>> float(np.round(rotation_angle(q, -q), 12))
    0.0
    >>> float(np.round(rotation_angle(q, [1, 0, 0, 0]), 12))
    0.2
    """
    d = quaternion_multiply(a, quaternion_conjugate(b))
    return np.linalg.norm(quaternion_log(d), axis=-1)


def _skew(v: FloatArray) -> FloatArray:
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def left_jacobian(v: ArrayLike) -> FloatArray:
    """Left Jacobian ``J_l(v) (..., 3, 3)`` of SO(3): ``exp(v + d) ~ exp(J_l(v) d) exp(v)``.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Rotation vectors.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``I + (1 - cos a) / a^2 [v] + (a - sin a) / a^3 [v]^2``, ``a = |v|``.

    Examples
    --------
    >>> left_jacobian([0.0, 0.0, 0.0])
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    v = np.asarray(v, dtype=np.float64)
    a = np.linalg.norm(v, axis=-1)
    small = a < 1e-4
    sa = np.where(small, 1.0, a)
    c1 = np.where(small, 0.5 - a * a / 24.0, (1.0 - np.cos(sa)) / (sa * sa))
    c2 = np.where(small, 1.0 / 6.0 - a * a / 120.0, (sa - np.sin(sa)) / (sa**3))
    k = _skew(v)
    return np.eye(3) + c1[..., None, None] * k + c2[..., None, None] * (k @ k)


def left_jacobian_inverse(v: ArrayLike) -> FloatArray:
    """Inverse of :func:`left_jacobian`: ``log(exp(d) exp(v)) ~ v + J_l(v)^-1 d``.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Rotation vectors, angle < 2 pi.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        ``I - [v] / 2 + (1 / a^2 - (1 + cos a) / (2 a sin a)) [v]^2``.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([0.3, -0.2, 0.5])
    >>> bool(np.allclose(left_jacobian_inverse(v) @ left_jacobian(v), np.eye(3)))
    True
    """
    v = np.asarray(v, dtype=np.float64)
    a = np.linalg.norm(v, axis=-1)
    small = a < 1e-4
    sa = np.where(small, 1.0, a)
    c2 = np.where(
        small,
        1.0 / 12.0 + a * a / 720.0,
        1.0 / (sa * sa) - (1.0 + np.cos(sa)) / (2.0 * sa * np.sin(sa)),
    )
    k = _skew(v)
    return np.eye(3) - 0.5 * k + c2[..., None, None] * (k @ k)


# --------------------------------------------------------------------------- kinematics
@runtime_checkable
class Kinematics(Protocol):
    """What task-space operations need of a robot: forward kinematics and its Jacobian.

    Both methods are vectorised over a batch of joint positions ``q (..., n_dofs)``.
    ``forward(q)`` returns ``(position (..., 3), quaternion (..., 4))`` of the end-effector
    (quaternions ``[w, x, y, z]``); ``jacobian(q)`` returns ``(..., 6, n_dofs)``: the linear
    rows (d position / d q) over the world-frame angular rows.

    Optionally, ``position_hessian(q)`` returns the second derivatives of the position,
    ``(..., 3, n_dofs, n_dofs)`` (entry ``[..., k, i, j]`` is ``d^2 p_k / dq_i dq_j``);
    task-space conditioning uses it for the kinematics' curvature, and finite differences of
    the Jacobian where it is missing (:class:`PlanarArm` and
    :class:`promp.sim.MujocoKinematics` have it). An optional
    ``forward_and_jacobian(q) -> (position, quaternion, jacobian)`` saves a second pass where
    both are wanted at the same postures (:class:`promp.sim.MujocoKinematics` has it).

    Parameters
    ----------
    *args, **kwargs
        Not used: a protocol is implemented, not instantiated.

    Examples
    --------
    >>> isinstance(PlanarArm([1.0, 1.0]), Kinematics)
    True
    """

    def forward(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """End-effector position and orientation.

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint positions.

        Returns
        -------
        position : ndarray, shape (..., 3)
            End-effector position.
        quaternion : ndarray, shape (..., 4)
            End-effector orientation ``[w, x, y, z]``.
        """
        ...

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Geometric Jacobian: linear rows over world-frame angular rows.

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint positions.

        Returns
        -------
        ndarray, shape (..., 6, n_dofs)
            The Jacobian.
        """
        ...


def check_kinematics(kinematics: Any, name: str = "kinematics") -> Kinematics:
    """Check that an object implements :class:`Kinematics`; return it.

    Parameters
    ----------
    kinematics : object
        Needs callable ``forward`` and ``jacobian`` methods.
    name : str, default "kinematics"
        Parameter name used in messages.

    Returns
    -------
    Kinematics
        The same object.

    Raises
    ------
    TypeError
        If a method is missing or not callable.

    Examples
    --------
    >>> arm = check_kinematics(PlanarArm([1.0]))
    >>> arm.n_dofs
    1
    """
    missing = [m for m in ("forward", "jacobian") if not callable(getattr(kinematics, m, None))]
    if missing:
        raise TypeError(
            f"`{name}` must implement the promp.Kinematics protocol (forward(q) -> (position, "
            f"quaternion), jacobian(q) -> (6, n_dofs)); {type(kinematics).__name__} has no "
            f"callable {' or '.join(missing)}"
        )
    return kinematics  # type: ignore[no-any-return]


class KinematicsEvaluation(NamedTuple):
    """Validated output of a :class:`Kinematics` at a batch of postures ``(n, n_dofs)``."""

    position: FloatArray
    """``(n, 3)`` end-effector positions."""
    quaternion: FloatArray
    """``(n, 4)`` unit quaternions."""
    jacobian: FloatArray
    """``(n, 6, n_dofs)`` Jacobians."""


def evaluate(
    kinematics: Kinematics, q: FloatArray, name: str = "kinematics", *, jacobian: bool = True
) -> KinematicsEvaluation:
    """Call ``kinematics`` on ``q (n, n_dofs)`` and check what comes back.

    One ``forward_and_jacobian`` call where the kinematics has that method (and the Jacobian is
    wanted), else ``forward`` and ``jacobian``.

    Parameters
    ----------
    kinematics : Kinematics
        The robot.
    q : ndarray, shape (n, n_dofs)
        Joint positions.
    name : str, default "kinematics"
        Parameter name used in messages.
    jacobian : bool, default True
        Also evaluate the Jacobian (an empty array otherwise).

    Returns
    -------
    KinematicsEvaluation
        Positions, unit quaternions and Jacobians.

    Raises
    ------
    ValueError
        When an output has the wrong shape, is not finite, or a quaternion is zero.

    Examples
    --------
    >>> import numpy as np
    >>> ev = evaluate(PlanarArm([1.0, 1.0]), np.zeros((1, 2)))
    >>> ev.position, ev.jacobian.shape
    (array([[2., 0., 0.]]), (1, 6, 2))
    """
    n, d = q.shape
    both = getattr(kinematics, "forward_and_jacobian", None) if jacobian else None
    if callable(both):  # one pass for both where the kinematics offers it
        fn, got = "forward_and_jacobian", both(q)
        if not isinstance(got, tuple) or len(got) != 3:
            raise ValueError(
                f"`{name}.{fn}(q)` must return (position, quaternion, jacobian), got {got!r}"
            )
        out, raw_jac = got[:2], got[2]
    else:
        fn, out = "forward", kinematics.forward(q)
        if not isinstance(out, tuple) or len(out) != 2:
            raise ValueError(f"`{name}.forward(q)` must return (position, quaternion), got {out!r}")
        raw_jac = kinematics.jacobian(q) if jacobian else None
    pos = check_array(out[0], f"{name}.{fn}(q) position", shape=(n, 3))
    quat = check_quaternion(
        check_array(out[1], f"{name}.{fn}(q) quaternion", shape=(n, 4)),
        f"{name}.{fn}(q) quaternion",
    )
    jac = (
        np.zeros((n, 6, d))
        if raw_jac is None
        else check_array(
            raw_jac, f"{name}.{'jacobian' if fn == 'forward' else fn}(q)", shape=(n, 6, d)
        )
    )
    return KinematicsEvaluation(pos, quat, jac)


class PlanarArm:
    """A planar serial arm: revolute joints about ``z``, links in the ``x-y`` plane.

    The end-effector of joint angles ``q`` is at ``sum_i l_i [cos(phi_i), sin(phi_i), 0]``,
    ``phi_i = q_1 + ... + q_i``; its orientation is the rotation by ``phi_n`` about ``z``.
    Plain numpy, vectorised over a batch of ``q``.

    Parameters
    ----------
    lengths : array_like, shape (n_dofs,)
        Link lengths (m), > 0.

    Raises
    ------
    ValueError
        If a length is not > 0.

    Examples
    --------
    >>> import numpy as np
    >>> arm = PlanarArm([1.0, 0.5])
    >>> pos, quat = arm.forward([0.0, np.pi / 2])
    >>> np.round(pos, 12), np.round(quat, 12)
    (array([1. , 0.5, 0. ]), array([0.70710678, 0.        , 0.        , 0.70710678]))
    >>> arm.jacobian([0.0, 0.0]).shape
    (6, 2)
    """

    def __init__(self, lengths: ArrayLike) -> None:
        lengths_arr = check_array(lengths, "lengths", ndim=1)
        if np.any(lengths_arr <= 0):
            raise ValueError(f"`lengths` must be > 0, got {float(lengths_arr.min())!r}")
        self._lengths = _ro(lengths_arr)

    @property
    def lengths(self) -> FloatArray:
        """Link lengths (m), shape (n_dofs,)."""
        return self._lengths

    @property
    def n_dofs(self) -> int:
        """Number of joints."""
        return int(self._lengths.shape[0])

    @property
    def reach(self) -> float:
        """The largest distance of the end-effector from the base (m)."""
        return float(self._lengths.sum())

    def _q(self, q: ArrayLike) -> FloatArray:
        a = check_array(q, "q", ndim=None)
        if a.ndim < 1 or a.shape[-1] != self.n_dofs:
            raise ValueError(f"`q` must have shape (..., {self.n_dofs}), got {a.shape}")
        return a

    def forward(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """End-effector position and quaternion.

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint angles (rad).

        Returns
        -------
        position : ndarray, shape (..., 3)
            End-effector position (m), ``z = 0``.
        quaternion : ndarray, shape (..., 4)
            ``[cos(phi / 2), 0, 0, sin(phi / 2)]`` with ``phi`` the sum of the angles.
        """
        a = self._q(q)
        phi = np.cumsum(a, axis=-1)
        x = np.cos(phi) @ self._lengths
        y = np.sin(phi) @ self._lengths
        pos = np.stack([x, y, np.zeros_like(x)], axis=-1)
        half = 0.5 * phi[..., -1]
        zero = np.zeros_like(half)
        return pos, np.stack([np.cos(half), zero, zero, np.sin(half)], axis=-1)

    def _beyond(self, a: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``sum_{i >= j} l_i cos(phi_i)`` and ``... sin(phi_i)``: the links beyond each joint."""
        phi = np.cumsum(a, axis=-1)
        sx = np.flip(np.cumsum(np.flip(self._lengths * np.cos(phi), -1), -1), -1)
        sy = np.flip(np.cumsum(np.flip(self._lengths * np.sin(phi), -1), -1), -1)
        return sx, sy

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Geometric Jacobian: linear rows over world-frame angular rows.

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (..., 6, n_dofs)
            ``d position / d q_j = sum_{i >= j} l_i [-sin(phi_i), cos(phi_i), 0]``; the angular
            rows are ``[0, 0, 1]`` for every joint.
        """
        a = self._q(q)
        sx, sy = self._beyond(a)
        jac = np.zeros(a.shape[:-1] + (6, self.n_dofs))
        jac[..., 0, :] = -sy
        jac[..., 1, :] = sx
        jac[..., 5, :] = 1.0
        return jac

    def position_hessian(self, q: ArrayLike) -> FloatArray:
        """Second derivatives of the end-effector position.

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint angles (rad).

        Returns
        -------
        ndarray, shape (..., 3, n_dofs, n_dofs)
            ``d^2 position / dq_i dq_j = -sum_{l >= max(i, j)} l_l [cos(phi_l), sin(phi_l),
            0]``.
        """
        a = self._q(q)
        sx, sy = self._beyond(a)
        d = self.n_dofs
        late = np.maximum.outer(np.arange(d), np.arange(d))  # the later joint of each pair
        hess = np.zeros(a.shape[:-1] + (3, d, d))
        hess[..., 0, :, :] = -sx[..., late]
        hess[..., 1, :, :] = -sy[..., late]
        return hess

    def __repr__(self) -> str:
        return f"PlanarArm(lengths={self._lengths.tolist()})"
