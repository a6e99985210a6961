"""Planning a return: where the incoming ball can be hit, and how to send it to a target.

:func:`predict_hit` simulates the incoming flight to the hitting plane after the bounce on the
robot's half; :func:`solve_return` finds the outgoing velocity that reaches a target in a fixed
flight time (Newton's method on the simulated flight, drag included); :func:`racket_for_return`
gives the racket normal and velocity that produce it under the frictionless impact model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import check_int, check_scalar
from promp._validation import frozen_copy as _ro
from promp.sim.table_tennis._util import FloatArray, IntArray, _ro_any, _vectors
from promp.sim.table_tennis.ball import BallModel, Table, _step, simulate_ball

__all__ = [
    "HitPrediction",
    "predict_hit",
    "racket_for_return",
    "solve_return",
]


# ------------------------------------------------------------------------- the ball's future
@dataclass(frozen=True, eq=False)
class HitPrediction:
    """Where and when balls cross the hitting plane after bouncing on the robot's half.

    Parameters
    ----------
    step : ndarray of int, shape (n_balls,)
        First step on the far side of the plane (-1 if it never gets there).
    t : ndarray, shape (n_balls,)
        Its time ``step * dt`` (NaN if invalid).
    position : ndarray, shape (n_balls, 3)
        The ball's position at that step (NaN if invalid).
    velocity : ndarray, shape (n_balls, 3)
        The ball's velocity at that step (NaN if invalid).
    valid : ndarray of bool, shape (n_balls,)
        The ball cleared the net, bounced exactly once, on the robot's half, and reached the
        plane.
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

    Parameters
    ----------
    position : array_like, shape (3,) or (n_balls, 3)
        The balls' initial positions (m).
    velocity : array_like, shape (3,) or (n_balls, 3)
        Their initial velocities (m/s).
    hitting_y : float, default -1.6
        The hitting plane ``y = hitting_y`` (m).
    max_time : float, default 2.0
        How long to simulate (s), > 0.
    model : BallModel, optional
        Default ``BallModel()``.
    table : Table, optional
        Default ``Table()``.

    Returns
    -------
    HitPrediction
        The step, time and ball state at the hitting plane, and whether each is valid.

    Raises
    ------
    ValueError
        For states of the wrong shape or a ``max_time`` that is not > 0.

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
        step=_ro_any(step), t=_ro(t), position=_ro(p), velocity=_ro(v), valid=_ro_any(valid)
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
    position : array_like, shape (3,) or (n_balls, 3)
        Hitting positions (m).
    target : array_like, shape (2,) or (n_balls, 2)
        Landing points ``(x, y)`` on the table (m).
    flight_time : float
        Flight time (s), > 0; rounded to the ball's time grid.
    model : BallModel, optional
        Default ``BallModel()``.
    table : Table, optional
        Default ``Table()``.
    tol : float, default 1e-6
        Tolerance on the landing point (m).
    max_iter : int, default 20
        Newton iterations, >= 1.

    Returns
    -------
    ndarray, shape (n_balls, 3)
        The outgoing velocities (m/s).

    Raises
    ------
    ValueError
        For arrays of the wrong shape, out-of-range parameters, or if Newton's method does not
        converge (an unreachable target).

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

    Parameters
    ----------
    ball_velocity : array_like, shape (3,) or (n_balls, 3)
        Incoming ball velocities ``v_in`` (m/s).
    outgoing_velocity : array_like, shape (3,) or (n_balls, 3)
        Wanted velocities ``v_out`` after the hit (m/s).
    restitution : float
        ``e_r`` in ``[0, 1]``.

    Returns
    -------
    normal : ndarray, shape (n_balls, 3)
        The racket normals ``n``.
    velocity : ndarray, shape (n_balls, 3)
        The racket velocities ``v_r = s n``.

    Raises
    ------
    ValueError
        For arrays of the wrong shape, or an outgoing velocity equal to the incoming one.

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
