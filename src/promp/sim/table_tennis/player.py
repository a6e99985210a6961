"""The analytical player (in the spirit of the seed's ref. [15], Muelling et al.).

Predict the ball's flight from an (estimated) initial state to the hitting plane
``y = hitting_y`` after its bounce on the robot's half; choose the outgoing velocity that reaches
the target in a fixed flight time (Newton's method on the simulated flight, drag included); the
racket normal ``n`` is the direction of the velocity change and its normal speed follows from the
impact model, ``v_r . n = (v_out . n + e_r v_in . n) / (1 + e_r)``; inverse kinematics (damped
least squares on ``mj_jacSite`` from :data:`Q_NOMINAL` with a null-space pull towards it, the
racket face may point either way) gives the joint angles; the least-norm joint velocities give
the racket velocity ``v_r`` with a normal that does not turn (spin about the normal is left free:
a frictionless impact does not feel it). The stroke joins the rest posture :data:`Q_REST` to the
hitting state and back by quintic polynomials (:func:`quintic`; zero acceleration at the hit,
rest at both ends).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import check_array, check_scalar
from promp._validation import frozen_copy as _ro
from promp.sim.table_tennis._util import FloatArray, _ro_any, _vectors
from promp.sim.table_tennis.ball import BallModel, Table
from promp.sim.table_tennis.planning import _newton_return, predict_hit, racket_for_return
from promp.sim.table_tennis.racket_arm import RacketArm

__all__ = [
    "Q_NOMINAL",
    "Q_REST",
    "AnalyticalPlayer",
    "HittingPlan",
    "quintic",
]


# --------------------------------------------------------------------- the analytical player
def quintic(
    q0: ArrayLike, qd0: ArrayLike, q1: ArrayLike, qd1: ArrayLike, duration: float, t: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Quintic polynomials from ``(q0, qd0)`` to ``(q1, qd1)`` with zero end accelerations.

    Parameters
    ----------
    q0 : array_like, shape (..., n_dofs)
        Start positions.
    qd0 : array_like, shape (..., n_dofs)
        Start velocities.
    q1 : array_like, shape (..., n_dofs)
        End positions.
    qd1 : array_like, shape (..., n_dofs)
        End velocities; all four broadcast together.
    duration : float
        Duration (s), > 0.
    t : array_like, shape (n_steps,)
        Times in ``[0, duration]``.

    Returns
    -------
    positions : ndarray, shape (..., n_steps, n_dofs)
        The polynomials at ``t``.
    velocities : ndarray, shape (..., n_steps, n_dofs)
        Their derivatives.

    Raises
    ------
    ValueError
        For non-finite inputs or a ``duration`` that is not > 0.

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

    Parameters
    ----------
    t_hit : ndarray, shape (n,)
        Predicted hitting time after the ball's start (s), on the ball's grid.
    ball_position : ndarray, shape (n, 3)
        The predicted incoming ball's position at ``t_hit``.
    ball_velocity : ndarray, shape (n, 3)
        Its velocity at ``t_hit``.
    outgoing_velocity : ndarray, shape (n, 3)
        The ball's velocity after the hit that reaches the target.
    racket_position : ndarray, shape (n, 3)
        The racket centre at ``t_hit``.
    racket_normal : ndarray, shape (n, 3)
        The racket normal at ``t_hit``.
    racket_velocity : ndarray, shape (n, 3)
        The racket velocity at ``t_hit``.
    q : ndarray, shape (n, n_dofs)
        The arm's hitting joint angles.
    qd : ndarray, shape (n, n_dofs)
        The arm's hitting joint velocities.
    valid : ndarray of bool, shape (n,)
        Prediction valid and inverse kinematics converged.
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
    arm : RacketArm, optional
        Default: a new one on ``tt_arm.xml``.
    model : BallModel, optional
        Default ``BallModel()``.
    table : Table, optional
        Default ``Table()``.
    hitting_y : float, default -1.6
        The hitting plane ``y = hitting_y`` (m).
    flight_time : float, default 0.55
        The return flight time from the hit to the landing (s).
    swing_time : float, default 0.5
        The stroke's duration rest -> hit (s).
    return_time : float, default 0.5
        The stroke's duration hit -> rest (s).
    q_nominal : array_like, shape (n_dofs,), default Q_NOMINAL
        Start and null-space target of the inverse kinematics (:data:`Q_NOMINAL`).
    q_rest : array_like, shape (n_dofs,), default Q_REST
        The rest posture (:data:`Q_REST`).

    Raises
    ------
    TypeError
        If ``arm`` is not a RacketArm.
    ValueError
        For out-of-range times or postures of the wrong shape.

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
        """The stroke's duration.

        Returns
        -------
        float
            ``swing_time + return_time`` (s).
        """
        return self.swing_time + self.return_time

    def plan(
        self, ball_position: ArrayLike, ball_velocity: ArrayLike, target: ArrayLike
    ) -> HittingPlan:
        """Hitting solutions for a batch of incoming balls and their targets.

        A ball that is not predicted to reach the hitting plane after one bounce on the
        robot's half, whose return cannot be solved, or whose racket pose the inverse
        kinematics does not reach, is marked invalid (``valid`` False; the states that could
        not be computed are NaN, or the nominal posture at rest).

        Parameters
        ----------
        ball_position : array_like, shape (3,) or (n, 3)
            The balls' (estimated) initial positions (m).
        ball_velocity : array_like, shape (3,) or (n, 3)
            Their initial velocities (m/s).
        target : array_like, shape (2,) or (n, 2)
            Landing points ``(x, y)`` on the opponent's half (m).

        Returns
        -------
        HittingPlan
            The hitting time, ball, racket and arm states of every ball.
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
            qd[j] = self.arm.joint_velocity(res.q, v_r[j], spin_free=True)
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
            valid=_ro_any(ok),
        )

    def strokes(self, plan: HittingPlan, *, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Joint-space strokes rest -> hitting state -> rest, by quintic polynomials.

        Parameters
        ----------
        plan : HittingPlan
            Hitting states from :meth:`plan`.
        dt : float
            Sampling step (s), dividing ``swing_time`` and ``return_time``.

        Returns
        -------
        t : ndarray, shape (n_steps,)
            Times from the stroke's start; the hit is at ``t = swing_time`` (a grid point).
        q : ndarray, shape (n_balls, n_steps, n_dofs)
            Joint angles.
        qd : ndarray, shape (n_balls, n_steps, n_dofs)
            Joint velocities.

        Raises
        ------
        ValueError
            If ``dt`` is not > 0 or does not divide the swing and return times.
        """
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
