"""Simulated table tennis (seed Section IV-A, Fig. 5): ball flight, a racket arm and an analytical
player that generates hitting demonstrations.

Frame and units: metres and seconds in the table frame. The table top is the rectangle
``|x| <= 0.7625``, ``|y| <= 1.37`` at height ``z = 0.76``; the net stands at ``y = 0``. The robot
plays from ``y < -1.37`` (its half is ``y < 0``), the opponent's half is ``y > 0``. Positions
and velocities are ``(..., 3)``; a batch of balls is ``(n_balls, 3)``, a trajectory of a batch
``(n_balls, n_steps + 1, 3)``, time first within a ball. Joint states are
``[q_1..q_7, qd_1..qd_7]``.

Ball (:func:`simulate_ball`), a point mass of radius ``r`` simulated analytically in numpy (not as a
MuJoCo body), vectorised over balls:

* flight: ``dv/dt = g - c_d |v| v`` (quadratic air drag, ``c_d = rho C_D A / (2 m) = 0.14 1/m``
  for a 40 mm, 2.7 g ball), integrated by the explicit midpoint rule (second order) at 1 ms. With
  ``c_d = 0`` the step is exact: the flight is a parabola to rounding error;
* table: the first crossing of the plane ``z = 0.76 + r`` within a step is located on the step's
  constant-acceleration parabola; on the table the ball bounces (vertical velocity ``-e_t v_z``,
  ``e_t = 0.9``; horizontal velocity times ``k_t = 0.85``, a lumped friction factor, no spin);
* net: a ball whose centre passes ``y = 0`` lower than ``r`` above the net top (15.25 cm, 15.25 cm
  overhang on both sides) stops there;
* racket: a thin disc (radius 0.08 m, half-thickness 6 mm) given per time step by position,
  normal, velocity and angular velocity. Contact when the ball centre is within
  ``r + half-thickness`` of the disc plane, inside the disc radius, and approaching; the impact
  reflects the relative normal velocity with restitution ``e_r = 0.8`` and keeps the tangential
  relative velocity (a frictionless racket, no spin). One hit per ball.

The ball does not act on the arm (its momentum is negligible), so an episode is simulated as:
the arm runs first (:class:`RacketArm`, MuJoCo inverse dynamics through
:class:`promp.sim.ArmSimulator`), its racket trajectory is recorded, then the ball is simulated
against that trajectory.

Analytical player (:class:`AnalyticalPlayer`, in the spirit of the seed's ref. [15], Muelling et
al.): predict the ball's flight from an (estimated) initial state to the hitting plane
``y = hitting_y`` after its bounce on the robot's half; choose the outgoing velocity that reaches
the target in a fixed flight time (Newton's method on the simulated flight, drag included); the
racket normal ``n`` is the direction of the velocity change and its normal speed follows from the
impact model, ``v_r . n = (v_out . n + e_r v_in . n) / (1 + e_r)``; inverse kinematics (damped
least squares on ``mj_jacSite`` from :data:`Q_NOMINAL` with a null-space pull towards it, the
racket face may point either way) gives the joint angles; the least-norm joint velocities give
the racket velocity ``v_r`` with a normal that does not turn (spin about the normal is left free:
a frictionless impact does not feel it). The stroke joins the rest posture :data:`Q_REST` to the
hitting state and back by quintic polynomials (zero acceleration at the hit, rest at both ends).

The arm (``assets/tt_arm.xml``) is arm7's kinematic chain on a pedestal at ``(0.3, -2.05, 0.5)``
holding a racket whose blade centre is the site ``"racket"`` (z axis = blade normal).

Simplifications (beyond those above): no spin, no Magnus force, no ball-racket friction, a point
contact detected on the 1 ms grid, the net as a thin wall, the racket trajectory linearly
resampled from the control period onto the ball's 1 ms grid (positions by cubic Hermite
interpolation with the measured velocities).

References
----------
A. Paraschos, G. Neumann, J. Peters, "A probabilistic approach to robot trajectory generation",
Humanoids 2013, Section IV-A and Fig. 5-6.
K. Muelling, J. Kober, J. Peters, "A biomimetic approach to robot table tennis", Adaptive
Behavior 19(5), 2011 (the analytical player).
"""

from __future__ import annotations

import copy
import importlib.resources
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._linalg import frozen_copy
from promp._linalg import frozen_copy as _ro
from promp._validation import check_array, check_int, check_scalar
from promp.sim.arm import ArmSimulator, _import_mujoco, load_arm_model

if TYPE_CHECKING:
    import mujoco

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

__all__ = [
    "Q_NOMINAL",
    "Q_REST",
    "AnalyticalPlayer",
    "ArmRunResult",
    "BallFlight",
    "BallModel",
    "HitPrediction",
    "HittingPlan",
    "IKResult",
    "RacketArm",
    "RacketStates",
    "RacketTrajectory",
    "Table",
    "impact",
    "load_tt_arm_model",
    "predict_hit",
    "quintic",
    "racket_for_return",
    "racket_on_ball_grid",
    "simulate_ball",
    "solve_return",
]


def _vectors(x: ArrayLike, name: str, size: int = 3) -> FloatArray:
    """``(n, size)`` from ``(size,)`` or ``(n, size)``."""
    a = check_array(x, name, ndim=(1, 2))
    if a.shape[-1] != size:
        raise ValueError(f"`{name}` must have shape ({size},) or (n, {size}), got {a.shape}")
    return np.atleast_2d(a)


# ---------------------------------------------------------------------------------- the world
@dataclass(frozen=True)
class Table:
    """Table geometry (ITTF sizes, metres); the table frame is described in the module docstring.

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
        """Whether points ``(..., 2)`` (or ``(..., 3)``, z ignored) lie on the table top."""
        p = np.asarray(xy, dtype=np.float64)
        return (np.abs(p[..., 0]) <= self.width / 2) & (np.abs(p[..., 1]) <= self.length / 2)

    def on_opponent_half(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """Whether points lie on the opponent's half (``y > 0``) of the table top."""
        p = np.asarray(xy, dtype=np.float64)
        return self.on_table(p) & (p[..., 1] > 0.0)


@dataclass(frozen=True)
class BallModel:
    """Ball, bounce and racket-impact parameters (see the module docstring).

    Parameters
    ----------
    radius : ball radius (m).
    drag : ``c_d`` (1/m) of the drag acceleration ``-c_d |v| v``.
    gravity : (m/s^2), acting along ``-z``.
    table_restitution : ``e_t``, vertical.
    table_friction : ``k_t``, the fraction of the horizontal velocity kept at a bounce.
    racket_restitution : ``e_r``, along the racket normal.
    racket_radius, racket_half_thickness : the disc (m).
    dt : integration step (s).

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
        """``g - c_d |v| v`` for velocities ``(..., 3)``."""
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
    restitution ``e_r``, the tangential relative velocity kept. Shapes ``(..., 3)``; ``normal``
    is normalised here (either sign).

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


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product of two 3-vectors (numpy's is slow for single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _impact(v: FloatArray, vr: FloatArray, n: FloatArray, e: float) -> FloatArray:
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    rel = v - vr
    rn = np.sum(rel * n, axis=-1, keepdims=True)
    return v - (1.0 + e) * rn * n


# ------------------------------------------------------------------------------- ball flight
@dataclass(frozen=True, eq=False)
class RacketTrajectory:
    """A racket disc sampled on the ball's time grid, for :func:`simulate_ball`.

    Attributes
    ----------
    position, normal, velocity, angular_velocity : (n_balls, n_steps + 1, 3) in the table frame,
        at the ball's times ``k * dt``; NaN rows where the racket is absent (no contact possible).
        ``velocity`` is that of the disc centre.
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

    Attributes
    ----------
    t : (n_steps + 1,) times from the start (s).
    position, velocity : (n_balls, n_steps + 1, 3).
    hit_step : (n_balls,) step index of the racket contact, -1 without one.
    landing : (n_balls, 2) ``(x, y)`` where the ball, after the racket contact, first reaches the
        table-top plane ``z = height + radius`` (on or off the table), or its position at the net
        if it stopped there; NaN when there was no contact or no landing within the simulation.
    landing_step : (n_balls,) step of that event, -1 without one.
    net : (n_balls,) the ball stopped at the net.
    bounces : (n_balls,) number of table bounces.
    first_bounce : (n_balls, 2) ``(x, y)`` of the first bounce, NaN without one.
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
    position, velocity : (3,) or (n_balls, 3) initial states at ``t = 0``.
    n_steps : number of steps of ``model.dt``.
    model, table : defaults ``BallModel()``, ``Table()``.
    racket : RacketTrajectory with arrays ``(n_balls, n_steps + 1, 3)``, optional.

    Returns
    -------
    BallFlight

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
        hit_step=frozen_copy(hit_step, None),
        landing=_ro(landing),
        landing_step=frozen_copy(landing_step, None),
        net=frozen_copy(net, None),
        bounces=frozen_copy(bounces, None),
        first_bounce=_ro(first_bounce),
    )


# ------------------------------------------------------------------------- the ball's future
@dataclass(frozen=True, eq=False)
class HitPrediction:
    """Where and when balls cross the hitting plane after bouncing on the robot's half.

    Attributes
    ----------
    step : (n_balls,) first step on the far side of the plane (-1 if it never gets there).
    t : (n_balls,) its time ``step * dt`` (NaN if invalid).
    position, velocity : (n_balls, 3) the ball's state at that step (NaN if invalid).
    valid : (n_balls,) the ball cleared the net, bounced exactly once, on the robot's half, and
        reached the plane.
    """

    step: IntArray
    t: FloatArray
    position: FloatArray
    velocity: FloatArray
    valid: NDArray[np.bool_]


def predict_hit(
    position: ArrayLike,
    velocity: ArrayLike,
    *,
    hitting_y: float = -1.6,
    max_time: float = 2.0,
    model: BallModel | None = None,
    table: Table | None = None,
) -> HitPrediction:
    """Predict the hitting state of incoming balls by simulating their flight (no racket).

    The hitting time is on the ball's time grid (the first step with ``y <= hitting_y``), so a
    racket placed there at that step meets the ball exactly in :func:`simulate_ball`.

    Examples
    --------
    >>> hp = predict_hit([0.0, 1.6, 1.0], [0.0, -5.0, 2.5])
    >>> bool(hp.valid[0]), round(float(hp.t[0]), 3), hp.position.round(2).tolist()
    (True, 0.866, [[0.0, -1.6, 1.1]])
    """
    model = BallModel() if model is None else model
    table = Table() if table is None else table
    hy = check_scalar(hitting_y, "hitting_y")
    tmax = check_scalar(max_time, "max_time", low=0.0, low_inclusive=False)
    n = max(int(np.ceil(tmax / model.dt)), 1)
    flight = simulate_ball(position, velocity, n, model=model, table=table)
    y = flight.position[:, :, 1]
    beyond = y <= hy
    reached = beyond.any(axis=1)
    step = np.where(reached, np.argmax(beyond, axis=1), -1).astype(np.int64)
    nb = y.shape[0]
    idx = np.maximum(step, 0)
    p = flight.position[np.arange(nb), idx].copy()
    v = flight.velocity[np.arange(nb), idx].copy()
    # the bounce count at the hitting step: count bounces in the z trajectory up to there
    z = flight.position[:, :, 2]
    vz = flight.velocity[:, :, 2]
    up = (vz[:, 1:] > 0) & (vz[:, :-1] < 0) & (z[:, 1:] < table.height + 2 * model.radius)
    upto = np.arange(n)[None, :] < idx[:, None]
    n_bounce = np.sum(up & upto, axis=1)
    valid = (
        reached
        & ~flight.net
        & (n_bounce == 1)
        & (flight.first_bounce[:, 1] < 0.0)
        & table.on_table(np.nan_to_num(flight.first_bounce))
    )
    p[~valid] = np.nan
    v[~valid] = np.nan
    t = np.where(valid, step * model.dt, np.nan)
    return HitPrediction(
        step=frozen_copy(step, None),
        t=_ro(t),
        position=_ro(p),
        velocity=_ro(v),
        valid=frozen_copy(valid, None),
    )


def _free_flight(model: BallModel, p: FloatArray, v: FloatArray, n: int) -> FloatArray:
    for _ in range(n):
        p, v = _step(model, p, v, model.dt)
    return p


def solve_return(
    position: ArrayLike,
    target: ArrayLike,
    flight_time: float,
    *,
    model: BallModel | None = None,
    table: Table | None = None,
    tol: float = 1e-6,
    max_iter: int = 20,
) -> FloatArray:
    """Outgoing velocities that carry balls from ``position`` to ``target`` in ``flight_time``.

    Solves ``p(flight_time; position, v) = [target_x, target_y, table.height + radius]`` for ``v``
    by Newton's method with a finite-difference Jacobian, drag included, vectorised over balls.

    Parameters
    ----------
    position : (3,) or (n_balls, 3) hitting positions.
    target : (2,) or (n_balls, 2) landing points ``(x, y)`` on the table.
    flight_time : seconds; rounded to the ball's time grid.

    Returns
    -------
    (n_balls, 3) velocities.

    Raises
    ------
    ValueError
        If Newton's method does not converge (an unreachable target).

    Examples
    --------
    >>> v = solve_return([0.0, -1.6, 1.0], [0.0, 0.9], 0.55)
    >>> v.round(2).tolist()
    [[0.0, 5.48, 2.41]]
    """
    model = BallModel() if model is None else model
    table = Table() if table is None else table
    p0 = _vectors(position, "position")
    tgt = _vectors(target, "target", 2)
    if tgt.shape[0] != p0.shape[0]:
        tgt = np.broadcast_to(tgt, (p0.shape[0], 2))
    tf = check_scalar(flight_time, "flight_time", low=0.0, low_inclusive=False)
    it = check_int(max_iter, "max_iter", low=1)
    v, ok = _newton_return(model, table, p0, tgt, tf, check_scalar(tol, "tol", low=0.0), it)
    if not np.all(ok):
        raise ValueError(
            f"`solve_return` did not converge in {it} iterations for {int(np.sum(~ok))} "
            "ball(s): is the target reachable in `flight_time`?"
        )
    return v


def _newton_return(
    model: BallModel,
    table: Table,
    p0: FloatArray,
    tgt: FloatArray,
    flight_time: float,
    tol: float,
    max_iter: int,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Newton iterations of :func:`solve_return`; returns the velocities and a converged mask."""
    n = max(round(flight_time / model.dt), 1)
    goal = np.concatenate([tgt, np.full((tgt.shape[0], 1), table.height + model.radius)], axis=1)
    t = n * model.dt
    g = np.array([0.0, 0.0, -model.gravity])
    v = (goal - p0 - 0.5 * g * t * t) / t  # drag-free start
    nb = p0.shape[0]
    eps = 1e-4
    ok = np.zeros(nb, dtype=bool)
    for _ in range(max_iter):
        vs = np.concatenate([v[None], v[None] + eps * np.eye(3)[:, None, :]], axis=0)
        ends = _free_flight(
            model, np.broadcast_to(p0, (4, nb, 3)).reshape(-1, 3), vs.reshape(-1, 3), n
        ).reshape(4, nb, 3)
        res = ends[0] - goal
        ok = np.max(np.abs(res), axis=1) < tol
        if np.all(ok) or not np.all(np.isfinite(res)):
            break
        jac = np.stack([(ends[j + 1] - ends[0]) / eps for j in range(3)], axis=2)
        v = v - np.linalg.solve(jac, res[..., None])[..., 0]
    return v, ok & np.all(np.isfinite(v), axis=1)


def racket_for_return(
    ball_velocity: ArrayLike, outgoing_velocity: ArrayLike, restitution: float
) -> tuple[FloatArray, FloatArray]:
    """Racket normal and velocity that turn ``ball_velocity`` into ``outgoing_velocity``.

    A frictionless impact changes the ball's velocity only along the normal, so
    ``n = (v_out - v_in) / |v_out - v_in|``; the normal racket speed solving
    ``v_out . n - s = -e_r (v_in . n - s)`` is ``s = (v_out . n + e_r v_in . n) / (1 + e_r)``, and
    the racket moves along ``n`` (``v_r = s n``).

    Returns
    -------
    normal, velocity : (n_balls, 3) each.

    Examples
    --------
    >>> n, vr = racket_for_return([0.0, -4.0, 1.0], [0.0, 5.0, 1.0], 0.8)
    >>> n.round(6).tolist(), vr.round(6).tolist()
    ([[0.0, 1.0, 0.0]], [[0.0, 1.0, 0.0]])
    """
    vi = _vectors(ball_velocity, "ball_velocity")
    vo = _vectors(outgoing_velocity, "outgoing_velocity")
    e = check_scalar(restitution, "restitution", low=0.0, high=1.0)
    dv = vo - vi
    size = np.linalg.norm(dv, axis=1, keepdims=True)
    if np.any(size < 1e-9):
        raise ValueError("`outgoing_velocity` equals `ball_velocity`: no impact changes it")
    n = dv / size
    s = (np.sum(vo * n, axis=1, keepdims=True) + e * np.sum(vi * n, axis=1, keepdims=True)) / (
        1.0 + e
    )
    return n, s * n


# ----------------------------------------------------------------------------- the racket arm
def load_tt_arm_model() -> mujoco.MjModel:
    """The table-tennis arm ``tt_arm.xml``: arm7's kinematics holding a racket (site "racket").

    Examples
    --------
    >>> m = load_tt_arm_model()
    >>> m.nv, m.site("racket").id >= 0
    (7, True)
    """
    asset = importlib.resources.files("promp.sim") / "assets" / "tt_arm.xml"
    with importlib.resources.as_file(asset) as p:
        return load_arm_model(p)


@dataclass(frozen=True)
class IKResult:
    """Inverse kinematics: joint angles ``q (7,)``, the residual position error (m) and normal
    error (rad), and whether both are within tolerance."""

    q: FloatArray
    position_error: float
    normal_error: float
    converged: bool


@dataclass(frozen=True, eq=False)
class RacketStates:
    """Racket centre ``position``, face ``normal``, ``velocity`` and ``angular_velocity``, each
    ``(n_steps, 3)``, from the arm's joint states."""

    position: FloatArray
    normal: FloatArray
    velocity: FloatArray
    angular_velocity: FloatArray


@dataclass(frozen=True, eq=False)
class ArmRunResult:
    """One execution on the racket arm: ``t (n + 1,)`` from the stroke's start, joint
    ``states (n + 1, 14)``, the policy's ``accelerations (n, 7)`` (before the control noise) and
    the racket along the states."""

    t: FloatArray
    states: FloatArray
    accelerations: FloatArray
    racket: RacketStates


def racket_on_ball_grid(
    runs: list[ArmRunResult], t_start: ArrayLike, n_steps: int, *, dt: float = 0.001
) -> RacketTrajectory:
    """Resample racket trajectories of several runs onto the ball's time grid ``k * dt``.

    Run ``i`` started at ``t_start[i]`` (s after the ball's start; NaN: the racket is absent
    throughout). Positions are interpolated by cubic Hermite polynomials with the racket
    velocities, the other quantities linearly (the normal renormalised); outside a run's time
    span the racket is absent (NaN).
    """
    ts = np.atleast_1d(check_array(t_start, "t_start", ndim=(0, 1), finite=False))
    if np.any(np.isinf(ts)):
        raise ValueError("`t_start` must be finite or NaN (no racket), got inf")
    if ts.shape[0] != len(runs):
        raise ValueError(f"`t_start` must have {len(runs)} entries, got {ts.shape[0]}")
    n = check_int(n_steps, "n_steps", low=1)
    grid = dt * np.arange(n + 1)
    out = np.full((4, len(runs), n + 1, 3), np.nan)
    for i, (run, t0) in enumerate(zip(runs, ts, strict=True)):
        if np.isnan(t0):
            continue
        tr = t0 + run.t
        inside = (grid >= tr[0] - 1e-12) & (grid <= tr[-1] + 1e-12)
        tg = grid[inside]
        j = np.clip(np.searchsorted(tr, tg, side="right") - 1, 0, tr.shape[0] - 2)
        h = tr[j + 1] - tr[j]
        s = ((tg - tr[j]) / h)[:, None]
        rk = run.racket
        p0, p1 = rk.position[j], rk.position[j + 1]
        v0, v1 = rk.velocity[j], rk.velocity[j + 1]
        hh = h[:, None]
        out[0, i, inside] = (
            (2 * s**3 - 3 * s**2 + 1) * p0
            + (s**3 - 2 * s**2 + s) * hh * v0
            + (-2 * s**3 + 3 * s**2) * p1
            + (s**3 - s**2) * hh * v1
        )
        nrm = (1 - s) * rk.normal[j] + s * rk.normal[j + 1]
        out[1, i, inside] = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
        out[2, i, inside] = (1 - s) * v0 + s * v1
        out[3, i, inside] = (1 - s) * rk.angular_velocity[j] + s * rk.angular_velocity[j + 1]
    return RacketTrajectory(*out)


class RacketArm:
    """Forward and inverse kinematics of the racket on the 7-DoF arm, and its execution.

    A plain class because it owns MuJoCo data (not thread-safe). The racket centre is the site
    ``"racket"``, the face normal that site's z axis.

    Parameters
    ----------
    model : mujoco.MjModel, optional
        Default :func:`load_tt_arm_model`. It is copied.

    Examples
    --------
    >>> import numpy as np
    >>> arm = RacketArm()
    >>> pos, normal = arm.racket_pose(np.zeros(7))
    >>> pos.round(3).tolist(), normal.round(3).tolist()   # straight up, face along x
    ([[0.3, -2.05, 1.78]], [[1.0, 0.0, 0.0]])
    """

    def __init__(self, model: mujoco.MjModel | None = None) -> None:
        mj = _import_mujoco()
        if model is None:
            model = load_tt_arm_model()
        elif not isinstance(model, mj.MjModel):
            raise TypeError(f"`model` must be a mujoco.MjModel, got {type(model).__name__}")
        self._mj = mj
        self._model = copy.copy(model)
        self._data = mj.MjData(self._model)
        sid = mj.mj_name2id(self._model, mj.mjtObj.mjOBJ_SITE, "racket")
        if sid < 0:
            raise ValueError("`model` must have a site named 'racket'")
        self._site = int(sid)
        self._n = int(self._model.nv)
        self._jacp = np.zeros((3, self._n))
        self._jacr = np.zeros((3, self._n))
        rng = np.full((self._n, 2), [-np.inf, np.inf])
        for j in range(self._model.njnt):
            if self._model.jnt_limited[j]:
                rng[self._model.jnt_dofadr[j]] = self._model.jnt_range[j]
        self._range = _ro(rng)
        self._sim: ArmSimulator | None = None

    @property
    def model(self) -> mujoco.MjModel:
        """The arm's own model copy."""
        return self._model

    @property
    def n_dofs(self) -> int:
        return self._n

    @property
    def joint_range(self) -> FloatArray:
        """(n_dofs, 2) joint limits."""
        return self._range

    def _kin(self, q: FloatArray) -> None:
        d = self._data
        d.qpos[:] = q
        self._mj.mj_kinematics(self._model, d)
        self._mj.mj_comPos(self._model, d)

    def _jac(self) -> tuple[FloatArray, FloatArray]:
        self._mj.mj_jacSite(self._model, self._data, self._jacp, self._jacr, self._site)
        return self._jacp.copy(), self._jacr.copy()

    def _pose(self) -> tuple[FloatArray, FloatArray]:
        d = self._data
        return (
            np.array(d.site_xpos[self._site]),
            np.array(d.site_xmat[self._site]).reshape(3, 3)[:, 2],
        )

    def racket_pose(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Racket centre and normal, ``(n, 3)`` each, for joint angles ``(7,)`` or ``(n, 7)``."""
        qq = _vectors(q, "q", self._n)
        pos = np.empty((qq.shape[0], 3))
        nrm = np.empty((qq.shape[0], 3))
        for i, qi in enumerate(qq):  # MuJoCo is sequential
            self._kin(qi)
            pos[i], nrm[i] = self._pose()
        return pos, nrm

    def racket_states(self, states: ArrayLike) -> RacketStates:
        """Racket position, normal, velocity and angular velocity along joint states ``(n, 14)``.

        Examples
        --------
        >>> import numpy as np
        >>> arm = RacketArm()
        >>> s = arm.racket_states(np.r_[np.zeros(7), 1.0, np.zeros(6)][None])
        >>> s.velocity[0].round(6).tolist(), s.angular_velocity[0].round(6).tolist()  # about z
        ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])
        """
        y = _vectors(states, "states", 2 * self._n)
        n = y.shape[0]
        out = np.empty((4, n, 3))
        for i in range(n):  # MuJoCo is sequential
            self._kin(y[i, : self._n])
            out[0, i], out[1, i] = self._pose()
            jp, jr = self._jac()
            out[2, i] = jp @ y[i, self._n :]
            out[3, i] = jr @ y[i, self._n :]
        return RacketStates(*(_ro(a) for a in out))

    def run(
        self,
        policy: Callable[[int, FloatArray], ArrayLike],
        *,
        q0: ArrayLike,
        n_steps: int,
        dt: float,
        qd0: ArrayLike | None = None,
        control_noise: ArrayLike | None = None,
        measurement_delay: int = 0,
        rng: np.random.Generator | int | None = None,
    ) -> ArmRunResult:
        """Execute a joint-acceleration policy by inverse dynamics (:class:`ArmSimulator`).

        The commanded accelerations are shaped within each control period
        (``acceleration_profile="zoh"``) so that the arm follows the exact ZOH double integrator
        of :mod:`promp.plant` at the control instants. ``measurement_delay`` steps of lag: the
        policy sees the state measured that many control periods earlier (the seed's simulation
        reads positions with a lag of one time step).

        Parameters
        ----------
        policy : ``policy(k, y) -> u`` (see :meth:`ArmSimulator.run`).
        q0, qd0 : (7,) initial state (``qd0`` default zero).
        n_steps, dt : number and length (s) of the control periods.
        control_noise : (7, 7) ``Sigma_u`` (the acceleration noise ``N(0, Sigma_u / dt)``).
        measurement_delay : int >= 0.
        rng : seed of the control noise.

        Returns
        -------
        ArmRunResult
            The joint states and the racket along them.
        """
        delay = check_int(measurement_delay, "measurement_delay", low=0)
        if self._sim is None:
            self._sim = ArmSimulator(self._model)
        history: list[FloatArray] = []

        def delayed(k: int, y: FloatArray) -> ArrayLike:
            history.append(y)
            return policy(k, history[max(k - delay, 0)])

        run = self._sim.run(
            delayed if delay else policy,
            q0=q0,
            qd0=np.zeros(self._n) if qd0 is None else qd0,
            n_steps=n_steps,
            dt=dt,
            control_noise=control_noise,
            acceleration_profile="zoh",
            rng=rng,
        )
        return ArmRunResult(
            t=run.t,
            states=run.states,
            accelerations=run.accelerations_desired,
            racket=self.racket_states(run.states),
        )

    def inverse_kinematics(
        self,
        position: ArrayLike,
        normal: ArrayLike,
        *,
        q_init: ArrayLike,
        q_nominal: ArrayLike | None = None,
        either_face: bool = True,
        tol: float = 1e-6,
        max_iter: int = 300,
        damping: float = 0.05,
        nullspace_gain: float = 0.1,
    ) -> IKResult:
        """Joint angles placing the racket centre at ``position`` with its normal along ``normal``.

        Damped least squares on the site Jacobian (``mj_jacSite``): the task is the position
        error and the normal error ``n(q) x n*`` (rotation about the normal is free), with a
        null-space pull towards ``q_nominal`` (default ``q_init``) and clipping to the joint
        limits. ``either_face`` accepts ``-normal`` (the other face) when it is closer to the
        racket's normal at ``q_init``.

        Examples
        --------
        >>> import numpy as np
        >>> arm = RacketArm()
        >>> q0 = np.array([1.5, 0.6, 0.0, 1.2, 0.0, 0.4, 0.0])
        >>> p, n = arm.racket_pose(q0 + 0.1)
        >>> res = arm.inverse_kinematics(p[0], n[0], q_init=q0)
        >>> res.converged, bool(res.position_error < 1e-5)
        (True, True)
        """
        p_t = check_array(position, "position", shape=(3,))
        n_t = check_array(normal, "normal", shape=(3,))
        size = float(np.linalg.norm(n_t))
        if size < 1e-12:
            raise ValueError("`normal` must be non-zero")
        n_t = n_t / size
        q = check_array(q_init, "q_init", shape=(self._n,))
        q_nom = (
            q.copy() if q_nominal is None else check_array(q_nominal, "q_nominal", shape=(self._n,))
        )
        lam = check_scalar(damping, "damping", low=0.0)
        k0 = check_scalar(nullspace_gain, "nullspace_gain", low=0.0)
        lo, hi = self._range[:, 0], self._range[:, 1]
        q = np.clip(q, lo, hi)
        if either_face:
            self._kin(q)
            if float(self._pose()[1] @ n_t) < 0.0:
                n_t = -n_t
        ep = en = np.inf
        eye3, eye_n = np.eye(3), np.eye(self._n)
        lam2 = lam * lam * np.eye(6)
        for _ in range(check_int(max_iter, "max_iter", low=1)):
            self._kin(q)
            p, n = self._pose()
            e = np.concatenate([p_t - p, _cross(n, n_t)])
            ep, en = float(np.sqrt(e[:3] @ e[:3])), float(np.sqrt(e[3:] @ e[3:]))
            if ep < tol and en < tol:
                break
            jp, jr = self._jac()
            jac = np.vstack([jp, (eye3 - np.outer(n, n)) @ jr])  # spin about n is free
            # damped step; far from the target also a null-space pull towards q_nominal
            # (dropped near convergence, where the damped projector would bias the solution)
            jjt = jac @ jac.T
            if ep + en > 1e-3:
                x = np.linalg.solve(jjt + lam2, np.column_stack([e, jac]))
                dq = jac.T @ x[:, 0] + k0 * (eye_n - jac.T @ x[:, 1:]) @ (q_nom - q)
            else:
                dq = jac.T @ np.linalg.solve(jjt + 1e-3 * lam2, e)
            q = np.clip(q + dq, lo, hi)
        return IKResult(
            q=_ro(q),
            position_error=ep,
            normal_error=float(np.arcsin(min(en, 1.0))),
            converged=bool(ep < max(tol, 1e-5) and en < max(tol, 1e-5)),
        )

    def joint_velocity(
        self, q: ArrayLike, velocity: ArrayLike, angular_velocity: ArrayLike | None = None
    ) -> FloatArray:
        """Least-norm joint velocities giving the racket ``velocity`` (and ``angular_velocity``,
        default zero) at joint angles ``q``: ``J^+ [v, w]`` with the 6 x 7 site Jacobian.

        Examples
        --------
        >>> import numpy as np
        >>> arm = RacketArm()
        >>> q = np.array(Q_NOMINAL)
        >>> qd = arm.joint_velocity(q, [0.0, 1.0, 0.2])
        >>> arm.racket_states(np.r_[q, qd][None]).velocity[0].round(6).tolist()
        [0.0, 1.0, 0.2]
        """
        qq = check_array(q, "q", shape=(self._n,))
        v = check_array(velocity, "velocity", shape=(3,))
        w = (
            np.zeros(3)
            if angular_velocity is None
            else check_array(angular_velocity, "angular_velocity", shape=(3,))
        )
        self._kin(qq)
        jp, jr = self._jac()
        return np.linalg.lstsq(np.vstack([jp, jr]), np.concatenate([v, w]), rcond=None)[0]


# --------------------------------------------------------------------- the analytical player
def quintic(
    q0: ArrayLike, qd0: ArrayLike, q1: ArrayLike, qd1: ArrayLike, duration: float, t: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Quintic polynomials from ``(q0, qd0)`` to ``(q1, qd1)`` with zero end accelerations.

    Parameters
    ----------
    q0, qd0, q1, qd1 : (..., n_dofs) boundary positions and velocities (broadcast together).
    duration : seconds.
    t : (n_steps,) times in ``[0, duration]``.

    Returns
    -------
    positions, velocities : (..., n_steps, n_dofs).

    Examples
    --------
    >>> import numpy as np
    >>> q, qd = quintic([0.0], [0.0], [1.0], [2.0], 0.5, np.linspace(0, 0.5, 3))
    >>> print(q.round(4).tolist(), qd.round(4).tolist())
    [[0.0], [0.3438], [1.0]] [[0.0], [2.875], [2.0]]
    """
    a0, v0 = (
        np.asarray(check_array(q0, "q0"))[..., None, :],
        np.asarray(check_array(qd0, "qd0"))[..., None, :],
    )
    a1, v1 = (
        np.asarray(check_array(q1, "q1"))[..., None, :],
        np.asarray(check_array(qd1, "qd1"))[..., None, :],
    )
    big_t = check_scalar(duration, "duration", low=0.0, low_inclusive=False)
    s = (np.atleast_1d(check_array(t, "t", ndim=(0, 1))) / big_t)[:, None]
    # Hermite basis of degree 5 on s in [0, 1] with zero second derivatives at both ends
    h0 = 1 - 10 * s**3 + 15 * s**4 - 6 * s**5
    h1 = s - 6 * s**3 + 8 * s**4 - 3 * s**5
    h2 = -4 * s**3 + 7 * s**4 - 3 * s**5
    h3 = 10 * s**3 - 15 * s**4 + 6 * s**5
    dh0 = -30 * s**2 + 60 * s**3 - 30 * s**4
    dh1 = 1 - 18 * s**2 + 32 * s**3 - 15 * s**4
    dh2 = -12 * s**2 + 28 * s**3 - 15 * s**4
    dh3 = -dh0
    q = h0 * a0 + big_t * (h1 * v0 + h2 * v1) + h3 * a1
    qd = (dh0 * a0 + dh3 * a1) / big_t + dh1 * v0 + dh2 * v1
    return q, qd


Q_NOMINAL = (-1.904, -0.422, 1.362, -1.165, -0.283, -1.163, 0.763)
"""A hitting posture of ``tt_arm.xml`` (racket at about ``(0, -1.62, 1.05)`` facing the opponent):
the start and null-space target of the player's inverse kinematics, found once by a search over
random restarts for low joint speeds and a joint-limit margin of at least 0.5 rad."""

Q_REST = (-1.869, -0.018, 1.4, -1.524, -0.15, -1.439, 1.097)
"""The rest posture: racket at ``(0, -1.85, 0.95)``, normal ``(0, 1, 0.2)`` (inverse kinematics from
:data:`Q_NOMINAL`). Strokes start and end here at rest."""


@dataclass(frozen=True, eq=False)
class HittingPlan:
    """The analytical player's hitting solutions for a batch of balls (leading dim ``n_balls``).

    Attributes
    ----------
    t_hit : (n,) predicted hitting time after the ball's start (s), on the ball's grid.
    ball_position, ball_velocity : (n, 3) the predicted incoming ball at ``t_hit``.
    outgoing_velocity : (n, 3) the ball's velocity after the hit that reaches the target.
    racket_position, racket_normal, racket_velocity : (n, 3) the racket at ``t_hit``.
    q, qd : (n, 7) the arm's hitting state.
    valid : (n,) prediction valid and inverse kinematics converged.
    """

    t_hit: FloatArray
    ball_position: FloatArray
    ball_velocity: FloatArray
    outgoing_velocity: FloatArray
    racket_position: FloatArray
    racket_normal: FloatArray
    racket_velocity: FloatArray
    q: FloatArray
    qd: FloatArray
    valid: NDArray[np.bool_]


class AnalyticalPlayer:
    """Hitting solutions and quintic strokes for the racket arm (the demonstrator).

    Parameters
    ----------
    arm : RacketArm, optional (default: a new one on ``tt_arm.xml``).
    model, table : ball model and table (defaults).
    hitting_y : the hitting plane (m).
    flight_time : the return flight time from the hit to the landing (s).
    swing_time, return_time : the stroke's durations rest -> hit and hit -> rest (s).
    q_nominal, q_rest : (7,) postures (defaults :data:`Q_NOMINAL`, :data:`Q_REST`).

    Examples
    --------
    >>> import numpy as np
    >>> player = AnalyticalPlayer()
    >>> plan = player.plan([0.0, 1.6, 1.0], [0.0, -5.0, 2.5], [0.0, 0.95])
    >>> bool(plan.valid[0]), round(float(plan.t_hit[0]), 3)
    (True, 0.866)
    >>> t, q, qd = player.strokes(plan, dt=0.01)
    >>> q.shape, bool(np.allclose(q[0, 50], plan.q[0]))
    ((1, 101, 7), True)
    """

    def __init__(
        self,
        arm: RacketArm | None = None,
        *,
        model: BallModel | None = None,
        table: Table | None = None,
        hitting_y: float = -1.6,
        flight_time: float = 0.55,
        swing_time: float = 0.5,
        return_time: float = 0.5,
        q_nominal: ArrayLike = Q_NOMINAL,
        q_rest: ArrayLike = Q_REST,
    ) -> None:
        self.arm = RacketArm() if arm is None else arm
        if not isinstance(self.arm, RacketArm):
            raise TypeError(f"`arm` must be a RacketArm, got {type(self.arm).__name__}")
        self.model = BallModel() if model is None else model
        self.table = Table() if table is None else table
        self.hitting_y = check_scalar(hitting_y, "hitting_y")
        self.flight_time = check_scalar(flight_time, "flight_time", low=0.0, low_inclusive=False)
        self.swing_time = check_scalar(swing_time, "swing_time", low=0.0, low_inclusive=False)
        self.return_time = check_scalar(return_time, "return_time", low=0.0, low_inclusive=False)
        n = self.arm.n_dofs
        self.q_nominal = _ro(check_array(q_nominal, "q_nominal", shape=(n,)))
        self.q_rest = _ro(check_array(q_rest, "q_rest", shape=(n,)))

    @property
    def duration(self) -> float:
        """The stroke's duration ``swing_time + return_time`` (s)."""
        return self.swing_time + self.return_time

    def plan(
        self, ball_position: ArrayLike, ball_velocity: ArrayLike, target: ArrayLike
    ) -> HittingPlan:
        """Hitting solutions for balls ``(3,)``/``(n, 3)`` and targets ``(2,)``/``(n, 2)``.

        A ball that is not predicted to reach the hitting plane after one bounce on the
        robot's half, whose return cannot be solved, or whose racket pose the inverse
        kinematics does not reach, is marked invalid (``valid`` False; the states that could
        not be computed are NaN, or the nominal posture at rest).
        """
        hp = predict_hit(
            ball_position,
            ball_velocity,
            hitting_y=self.hitting_y,
            model=self.model,
            table=self.table,
        )
        nb = hp.valid.shape[0]
        tgt = np.broadcast_to(_vectors(target, "target", 2), (nb, 2))
        ok = hp.valid.copy()
        nd = self.arm.n_dofs
        v_out = np.full((nb, 3), np.nan)
        normal = np.full((nb, 3), np.nan)
        v_r = np.full((nb, 3), np.nan)
        c = np.full((nb, 3), np.nan)
        q = np.tile(self.q_nominal, (nb, 1))
        qd = np.zeros((nb, nd))
        i = np.flatnonzero(ok)
        if i.size:
            v_out[i], res_ok = _newton_return(
                self.model, self.table, hp.position[i], tgt[i], self.flight_time, 1e-6, 20
            )
            ok[i] = res_ok
            i = i[res_ok]
        if i.size:
            normal[i], v_r[i] = racket_for_return(
                hp.velocity[i], v_out[i], self.model.racket_restitution
            )
            # the ball's centre touches the face (r + half-thickness along the normal) at t_hit
            c[i] = hp.position[i] - (
                (self.model.radius + self.model.racket_half_thickness) * normal[i]
            )
        for j in i:  # IK is iterative and MuJoCo sequential
            res = self.arm.inverse_kinematics(
                c[j],
                normal[j],
                q_init=self.q_nominal,
                max_iter=500,
                damping=0.02,
                nullspace_gain=0.05,
            )
            ok[j] = res.converged
            q[j] = res.q
            qd[j] = self._joint_velocity(res.q, v_r[j])
        return HittingPlan(
            t_hit=hp.t,
            ball_position=hp.position,
            ball_velocity=hp.velocity,
            outgoing_velocity=_ro(v_out),
            racket_position=_ro(c),
            racket_normal=_ro(normal),
            racket_velocity=_ro(v_r),
            q=_ro(q),
            qd=_ro(qd),
            valid=frozen_copy(ok, None),
        )

    def _joint_velocity(self, q: FloatArray, v: FloatArray) -> FloatArray:
        # Least-norm qd with the racket velocity v and a normal that does not turn (spin about
        # the normal is free: a frictionless impact does not feel it).
        arm = self.arm
        arm._kin(q)
        jp, jr = arm._jac()
        n = arm._pose()[1]
        proj = np.eye(3) - np.outer(n, n)
        jac = np.vstack([jp, proj @ jr])
        return np.linalg.lstsq(jac, np.concatenate([v, np.zeros(3)]), rcond=None)[0]

    def strokes(self, plan: HittingPlan, *, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Joint-space strokes rest -> hitting state -> rest: ``t (n_steps,)``, ``q`` and ``qd``
        ``(n_balls, n_steps, 7)``; the hit is at ``t = swing_time`` (a grid point)."""
        h = check_scalar(dt, "dt", low=0.0, low_inclusive=False)
        n1 = round(self.swing_time / h)
        n2 = round(self.return_time / h)
        if abs(n1 * h - self.swing_time) > 1e-9 or abs(n2 * h - self.return_time) > 1e-9:
            raise ValueError(f"`dt`={h} must divide swing_time and return_time")
        zero = np.zeros_like(plan.q)
        t1 = h * np.arange(n1 + 1)
        t2 = h * np.arange(1, n2 + 1)
        qa, qda = quintic(
            np.broadcast_to(self.q_rest, plan.q.shape), zero, plan.q, plan.qd, self.swing_time, t1
        )
        qb, qdb = quintic(
            plan.q, plan.qd, np.broadcast_to(self.q_rest, plan.q.shape), zero, self.return_time, t2
        )
        t = h * np.arange(n1 + n2 + 1)
        return t, np.concatenate([qa, qb], axis=1), np.concatenate([qda, qdb], axis=1)
