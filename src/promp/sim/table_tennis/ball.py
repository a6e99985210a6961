"""Ball flight against the table, the net and a racket (seed Section IV-A).

The ball (:func:`simulate_ball`) is a point mass of radius ``r`` simulated analytically in numpy
(not as a MuJoCo body), vectorised over balls:

* flight: ``dv/dt = g - c_d |v| v`` (quadratic air drag, ``c_d = rho C_D A / (2 m) = 0.14 1/m``
  for a 40 mm, 2.7 g ball), integrated by the explicit midpoint rule (second order) at 1 ms. With
  ``c_d = 0`` the step is exact: the flight is a parabola to rounding error;
* table: the first crossing of the plane ``z = 0.76 + r`` within a step is located on the step's
  constant-acceleration parabola; on the table the ball bounces (vertical velocity ``-e_t v_z``,
  ``e_t = 0.9``; horizontal velocity times ``k_t = 0.85``, a lumped friction factor, no spin);
* net: a ball whose centre passes ``y = 0`` lower than ``r`` above the net top (15.25 cm, 15.25 cm
  overhang on both sides) stops there;
* racket: a thin disc (radius 0.08 m, half-thickness 6 mm) given per time step by position,
  normal, velocity and angular velocity (:class:`RacketTrajectory`). Contact when the ball
  centre is within ``r + half-thickness`` of the disc plane, inside the disc radius, and
  approaching; the impact (:func:`impact`) reflects the relative normal velocity with
  restitution ``e_r = 0.8`` and keeps the tangential relative velocity (a frictionless racket,
  no spin). One hit per ball.

The frame and units are those of :mod:`promp.sim.table_tennis`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import check_array, check_int, check_scalar
from promp._validation import frozen_copy as _ro
from promp.sim.table_tennis._util import FloatArray, IntArray, _ro_any, _vectors

__all__ = [
    "BallFlight",
    "BallModel",
    "RacketTrajectory",
    "Table",
    "impact",
    "simulate_ball",
]


# ---------------------------------------------------------------------------------- the world
@dataclass(frozen=True)
class Table:
    """Table geometry (ITTF sizes, metres); the table frame is described in the module docstring.

    Parameters
    ----------
    length : float, default 2.74
        Along ``y`` (m).
    width : float, default 1.525
        Along ``x`` (m).
    height : float, default 0.76
        Of the table top (m).
    net_height : float, default 0.1525
        Of the net above the table top (m).
    net_overhang : float, default 0.1525
        How far the net reaches beyond each side line (m).

    Raises
    ------
    ValueError
        For a negative or non-finite size.

    Examples
    --------
    >>> Table().height, Table().on_opponent_half([[0.0, 0.5], [0.0, -0.5]]).tolist()
    (0.76, [True, False])
    """

    length: float = 2.74
    width: float = 1.525
    height: float = 0.76
    net_height: float = 0.1525
    net_overhang: float = 0.1525

    def __post_init__(self) -> None:
        for name in ("length", "width", "height", "net_height", "net_overhang"):
            object.__setattr__(self, name, check_scalar(getattr(self, name), name, low=0.0))

    def on_table(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """Whether points lie on the table top.

        Parameters
        ----------
        xy : array_like, shape (..., 2) or (..., 3)
            Points ``(x, y)`` (a third coordinate ``z`` is ignored).

        Returns
        -------
        ndarray of bool, shape (...)
            True on the table top (edges included).
        """
        p = np.asarray(xy, dtype=np.float64)
        return (np.abs(p[..., 0]) <= self.width / 2) & (np.abs(p[..., 1]) <= self.length / 2)

    def on_opponent_half(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """Whether points lie on the opponent's half (``y > 0``) of the table top.

        Parameters
        ----------
        xy : array_like, shape (..., 2) or (..., 3)
            Points ``(x, y)`` (a third coordinate ``z`` is ignored).

        Returns
        -------
        ndarray of bool, shape (...)
            True on the opponent's half.
        """
        p = np.asarray(xy, dtype=np.float64)
        return self.on_table(p) & (p[..., 1] > 0.0)


@dataclass(frozen=True)
class BallModel:
    """Ball, bounce and racket-impact parameters (see the module docstring).

    Parameters
    ----------
    radius : float, default 0.02
        Ball radius (m).
    drag : float, default 0.14
        ``c_d`` (1/m) of the drag acceleration ``-c_d |v| v``.
    gravity : float, default 9.81
        Acceleration of gravity (m/s^2), acting along ``-z``.
    table_restitution : float, default 0.9
        ``e_t``, vertical, in ``[0, 1]``.
    table_friction : float, default 0.85
        ``k_t``, the fraction of the horizontal velocity kept at a bounce, in ``[0, 1]``.
    racket_restitution : float, default 0.8
        ``e_r``, along the racket normal, in ``[0, 1]``.
    racket_radius : float, default 0.08
        Radius of the racket disc (m), > 0.
    racket_half_thickness : float, default 0.006
        Half-thickness of the disc (m).
    dt : float, default 0.001
        Integration step (s), > 0.

    Raises
    ------
    ValueError
        For a parameter out of its range.

    Examples
    --------
    >>> BallModel().drag
    0.14
    """

    radius: float = 0.02
    drag: float = 0.14
    gravity: float = 9.81
    table_restitution: float = 0.9
    table_friction: float = 0.85
    racket_restitution: float = 0.8
    racket_radius: float = 0.08
    racket_half_thickness: float = 0.006
    dt: float = 0.001

    def __post_init__(self) -> None:
        for name in ("radius", "drag", "gravity", "racket_half_thickness"):
            object.__setattr__(self, name, check_scalar(getattr(self, name), name, low=0.0))
        for name in ("table_restitution", "table_friction", "racket_restitution"):
            object.__setattr__(
                self, name, check_scalar(getattr(self, name), name, low=0.0, high=1.0)
            )
        for name in ("racket_radius", "dt"):
            object.__setattr__(
                self, name, check_scalar(getattr(self, name), name, low=0.0, low_inclusive=False)
            )

    def acceleration(self, velocity: FloatArray) -> FloatArray:
        """The ball's acceleration in flight, ``g - c_d |v| v``.

        Parameters
        ----------
        velocity : ndarray, shape (..., 3)
            Ball velocities (m/s).

        Returns
        -------
        ndarray, shape (..., 3)
            Accelerations (m/s^2).
        """
        speed = np.sqrt(np.sum(velocity * velocity, axis=-1, keepdims=True))
        out = -self.drag * speed * velocity
        out[..., 2] -= self.gravity
        return out


def _step(
    model: BallModel, p: FloatArray, v: FloatArray, h: float
) -> tuple[FloatArray, FloatArray]:
    """One explicit-midpoint step of length ``h`` (exact without drag)."""
    vm = v + 0.5 * h * model.acceleration(v)
    return p + h * vm, v + h * model.acceleration(vm)


def impact(
    ball_velocity: ArrayLike,
    racket_velocity: ArrayLike,
    normal: ArrayLike,
    restitution: float,
) -> FloatArray:
    """Ball velocity after a frictionless racket impact.

    ``v' = v_r + (v - v_r)_t - e_r (v - v_r)_n``: the relative normal velocity is reflected with
    restitution ``e_r``, the tangential relative velocity kept.

    Parameters
    ----------
    ball_velocity : array_like, shape (..., 3)
        Incoming ball velocities ``v``.
    racket_velocity : array_like, shape (..., 3)
        Racket velocities ``v_r`` at the contact point.
    normal : array_like, shape (..., 3)
        Racket normals, normalised here (either sign).
    restitution : float
        ``e_r`` in ``[0, 1]``.

    Returns
    -------
    ndarray, shape (..., 3)
        The outgoing ball velocities ``v'``.

    Examples
    --------
    >>> impact([0.0, -4.0, 1.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], 0.8).round(6).tolist()
    [0.0, 5.0, 1.0]
    """
    v = np.asarray(check_array(ball_velocity, "ball_velocity"))
    vr = np.asarray(check_array(racket_velocity, "racket_velocity"))
    n = np.asarray(check_array(normal, "normal"))
    e = check_scalar(restitution, "restitution", low=0.0, high=1.0)
    return _impact(v, vr, n, e)


def _impact(v: FloatArray, vr: FloatArray, n: FloatArray, e: float) -> FloatArray:
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    rel = v - vr
    rn = np.sum(rel * n, axis=-1, keepdims=True)
    return v - (1.0 + e) * rn * n


# ------------------------------------------------------------------------------- ball flight
@dataclass(frozen=True, eq=False)
class RacketTrajectory:
    """A racket disc sampled on the ball's time grid, for :func:`simulate_ball`.

    Arrays are in the table frame at the ball's times ``k * dt``, with NaN rows where the
    racket is absent (no contact possible); stored as read-only copies.

    Parameters
    ----------
    position : array_like, shape (n_balls, n_steps + 1, 3)
        Disc centre (m).
    normal : array_like, shape (n_balls, n_steps + 1, 3)
        Unit normal of the disc.
    velocity : array_like, shape (n_balls, n_steps + 1, 3)
        Velocity of the disc centre (m/s).
    angular_velocity : array_like, shape (n_balls, n_steps + 1, 3)
        Angular velocity of the disc (rad/s).

    Raises
    ------
    ValueError
        For arrays of different shapes or not of the form ``(n_balls, n_steps + 1, 3)``.
    """

    position: FloatArray
    normal: FloatArray
    velocity: FloatArray
    angular_velocity: FloatArray

    def __post_init__(self) -> None:
        shape = np.shape(self.position)
        for name in ("position", "normal", "velocity", "angular_velocity"):
            a = check_array(getattr(self, name), name, ndim=3, finite=False)
            if a.shape != shape or a.shape[-1] != 3:
                raise ValueError(
                    f"`{name}` must have shape (n_balls, n_steps + 1, 3) like `position`, "
                    f"got {a.shape}"
                )
            object.__setattr__(self, name, _ro(a))


@dataclass(frozen=True, eq=False)
class BallFlight:
    """The result of :func:`simulate_ball` for a batch of balls.

    Parameters
    ----------
    t : ndarray, shape (n_steps + 1,)
        Times from the start (s).
    position : ndarray, shape (n_balls, n_steps + 1, 3)
        Ball positions (m).
    velocity : ndarray, shape (n_balls, n_steps + 1, 3)
        Ball velocities (m/s).
    hit_step : ndarray of int, shape (n_balls,)
        Step index of the racket contact, -1 without one.
    landing : ndarray, shape (n_balls, 2)
        ``(x, y)`` where the ball, after the racket contact, first reaches the table-top plane
        ``z = height + radius`` (on or off the table), or its position at the net if it stopped
        there; NaN when there was no contact or no landing within the simulation.
    landing_step : ndarray of int, shape (n_balls,)
        Step of that event, -1 without one.
    net : ndarray of bool, shape (n_balls,)
        The ball stopped at the net.
    bounces : ndarray of int, shape (n_balls,)
        Number of table bounces.
    first_bounce : ndarray, shape (n_balls, 2)
        ``(x, y)`` of the first bounce, NaN without one.
    """

    t: FloatArray
    position: FloatArray
    velocity: FloatArray
    hit_step: IntArray
    landing: FloatArray
    landing_step: IntArray
    net: NDArray[np.bool_]
    bounces: IntArray
    first_bounce: FloatArray


def simulate_ball(
    position: ArrayLike,
    velocity: ArrayLike,
    n_steps: int,
    *,
    model: BallModel | None = None,
    table: Table | None = None,
    racket: RacketTrajectory | None = None,
) -> BallFlight:
    """Simulate a batch of balls with drag, table bounces, the net and optionally a racket.

    Parameters
    ----------
    position : array_like, shape (3,) or (n_balls, 3)
        Initial positions at ``t = 0`` (m).
    velocity : array_like, shape (3,) or (n_balls, 3)
        Initial velocities (m/s).
    n_steps : int
        Number of steps of ``model.dt``, >= 1.
    model : BallModel, optional
        Default ``BallModel()``.
    table : Table, optional
        Default ``Table()``.
    racket : RacketTrajectory, optional
        A racket with arrays ``(n_balls, n_steps + 1, 3)``; default none.

    Returns
    -------
    BallFlight
        The trajectories and the events (hit, bounces, net, landing) of every ball.

    Raises
    ------
    TypeError
        For a ``model``, ``table`` or ``racket`` of the wrong kind.
    ValueError
        For states of the wrong shape, a bad ``n_steps`` or a racket of the wrong shape.

    Examples
    --------
    >>> f = simulate_ball([0.0, 1.6, 1.0], [0.0, -5.0, 2.5], 700)
    >>> f.bounces.tolist(), bool(f.first_bounce[0, 1] < 0)   # bounced once on the robot's half
    ([1], True)
    """
    model = BallModel() if model is None else model
    table = Table() if table is None else table
    if not isinstance(model, BallModel):
        raise TypeError(f"`model` must be a BallModel, got {type(model).__name__}")
    if not isinstance(table, Table):
        raise TypeError(f"`table` must be a Table, got {type(table).__name__}")
    p = _vectors(position, "position")
    v = _vectors(velocity, "velocity")
    if p.shape != v.shape:
        raise ValueError(f"`position` {p.shape} and `velocity` {v.shape} must match")
    n = check_int(n_steps, "n_steps", low=1)
    nb = p.shape[0]
    if racket is not None:
        if not isinstance(racket, RacketTrajectory):
            raise TypeError(f"`racket` must be a RacketTrajectory, got {type(racket).__name__}")
        if racket.position.shape != (nb, n + 1, 3):
            raise ValueError(
                f"`racket` arrays must have shape ({nb}, {n + 1}, 3), got {racket.position.shape}"
            )
    h = model.dt
    r = model.radius
    z_plane = table.height + r
    z_net = table.height + table.net_height + r
    x_net = table.width / 2 + table.net_overhang
    reach = r + model.racket_half_thickness

    pos = np.empty((nb, n + 1, 3))
    vel = np.empty((nb, n + 1, 3))
    pos[:, 0], vel[:, 0] = p, v
    hit_step = np.full(nb, -1, dtype=np.int64)
    landing = np.full((nb, 2), np.nan)
    landing_step = np.full(nb, -1, dtype=np.int64)
    net = np.zeros(nb, dtype=bool)
    bounces = np.zeros(nb, dtype=np.int64)
    first_bounce = np.full((nb, 2), np.nan)
    for k in range(n):  # sequential in time, vectorised over balls
        a = model.acceleration(v)
        p_new, v_new = _step(model, p, v, h)
        # ---- table plane: locate the crossing on the step's parabola, bounce on the table
        cross = (p[:, 2] >= z_plane) & (p_new[:, 2] < z_plane) & ~net
        if np.any(cross):
            i = np.flatnonzero(cross)
            dz, vz, az = p[i, 2] - z_plane, v[i, 2], a[i, 2]
            # dz + vz s + az s^2 / 2 = 0, the root in [0, h] (az < 0 near the table)
            disc = np.maximum(vz * vz - 2.0 * az * dz, 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                s = np.where(np.abs(az) > 1e-12, (-vz - np.sqrt(disc)) / az, -dz / vz)
            s = np.clip(s, 0.0, h)[:, None]
            pc = p[i] + v[i] * s + 0.5 * a[i] * s * s
            vc = v[i] + a[i] * s
            pc[:, 2] = z_plane
            on = table.on_table(pc)
            after_hit = (hit_step[i] >= 0) & (landing_step[i] < 0)
            landing[i[after_hit]] = pc[after_hit, :2]
            landing_step[i[after_hit]] = k + 1
            if np.any(on):
                j = i[on]
                vb = vc[on].copy()
                vb[:, 2] *= -model.table_restitution
                vb[:, :2] *= model.table_friction
                pb = pc[on]
                rest = h - s[on]
                acc_b = model.acceleration(vb)
                p_new[j] = pb + vb * rest + 0.5 * acc_b * rest * rest
                v_new[j] = vb + acc_b * rest
                first = bounces[j] == 0
                first_bounce[j[first]] = pc[on][first, :2]
                bounces[j] += 1
        # ---- net: a thin wall at y = 0
        through = (p[:, 1] * p_new[:, 1] < 0.0) & ~net
        if np.any(through):
            i = np.flatnonzero(through)
            f = (p[i, 1] / (p[i, 1] - p_new[i, 1]))[:, None]
            pn = p[i] + f * (p_new[i] - p[i])
            blocked = (pn[:, 2] < z_net) & (pn[:, 2] > table.height) & (np.abs(pn[:, 0]) <= x_net)
            if np.any(blocked):
                j = i[blocked]
                pn = pn[blocked]
                pn[:, 1] = 0.0
                net[j] = True
                fresh = (hit_step[j] >= 0) & (landing_step[j] < 0)
                landing[j[fresh]] = pn[fresh, :2]
                landing_step[j[fresh]] = k + 1
                p_new[j] = pn
                v_new[j] = 0.0
        # ---- racket
        if racket is not None:
            c = racket.position[:, k + 1]
            nrm = racket.normal[:, k + 1]
            ok = (hit_step < 0) & ~net & np.isfinite(c[:, 0])
            if np.any(ok):
                i = np.flatnonzero(ok)
                rel = p_new[i] - c[i]
                d = np.sum(rel * nrm[i], axis=1)
                inplane = rel - d[:, None] * nrm[i]
                rho = np.sqrt(np.sum(inplane * inplane, axis=1))
                vc = racket.velocity[i, k + 1] + np.cross(
                    racket.angular_velocity[i, k + 1], inplane
                )
                approach = np.sum((v_new[i] - vc) * nrm[i], axis=1) * np.sign(d) < 0.0
                touch = (np.abs(d) <= reach) & (rho <= model.racket_radius) & approach
                if np.any(touch):
                    j = i[touch]
                    v_new[j] = _impact(v_new[j], vc[touch], nrm[j], model.racket_restitution)
                    hit_step[j] = k + 1
        p, v = p_new, v_new
        pos[:, k + 1], vel[:, k + 1] = p, v
    return BallFlight(
        t=_ro(h * np.arange(n + 1)),
        position=_ro(pos),
        velocity=_ro(vel),
        hit_step=_ro_any(hit_step),
        landing=_ro(landing),
        landing_step=_ro_any(landing_step),
        net=_ro_any(net),
        bounces=_ro_any(bounces),
        first_bounce=_ro(first_bounce),
    )
