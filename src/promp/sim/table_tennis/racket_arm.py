"""The racket arm: arm7's kinematic chain holding a racket, its kinematics and its execution.

The arm (``assets/tt_arm.xml``) stands on a pedestal at ``(0.3, -2.05, 0.5)`` and holds a racket
whose blade centre is the site ``"racket"`` (z axis = blade normal). :class:`RacketArm` gives the
racket's pose and velocity along joint states, inverse kinematics (damped least squares on
``mj_jacSite`` with a null-space pull, either face) and least-norm joint velocities, and runs
joint-acceleration policies by inverse dynamics through :class:`promp.sim.ArmSimulator`.
:func:`racket_on_ball_grid` resamples the recorded racket onto the ball's 1 ms grid (positions
by cubic Hermite interpolation with the measured velocities, the rest linearly).
"""

from __future__ import annotations

import copy
import importlib.resources
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import check_array, check_int, check_scalar
from promp._validation import frozen_copy as _ro
from promp.sim._mujoco import import_mujoco
from promp.sim.arm import ArmSimulator, load_arm_model
from promp.sim.table_tennis._util import FloatArray, _vectors
from promp.sim.table_tennis.ball import RacketTrajectory

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "ArmRunResult",
    "IKResult",
    "RacketArm",
    "RacketStates",
    "load_tt_arm_model",
    "racket_on_ball_grid",
]


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product of two 3-vectors (numpy's is slow for single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


# ----------------------------------------------------------------------------- the racket arm
def load_tt_arm_model() -> mujoco.MjModel:
    """The table-tennis arm ``tt_arm.xml``: arm7's kinematics holding a racket (site "racket").

    Returns
    -------
    mujoco.MjModel
        A freshly compiled model (the caller owns it).

    Raises
    ------
    ImportError
        If MuJoCo is not installed.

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
    """The result of :meth:`RacketArm.inverse_kinematics`.

    Parameters
    ----------
    q : ndarray, shape (n_dofs,)
        Joint angles (rad).
    position_error : float
        Residual distance of the racket centre from the target (m).
    normal_error : float
        Residual angle of the racket normal from the target normal (rad).
    converged : bool
        Both errors are within tolerance.
    """

    q: FloatArray
    position_error: float
    normal_error: float
    converged: bool


@dataclass(frozen=True, eq=False)
class RacketStates:
    """The racket along the arm's joint states (the result of :meth:`RacketArm.racket_states`).

    Parameters
    ----------
    position : ndarray, shape (n_steps, 3)
        Racket centre (m).
    normal : ndarray, shape (n_steps, 3)
        Face normal (unit).
    velocity : ndarray, shape (n_steps, 3)
        Velocity of the centre (m/s).
    angular_velocity : ndarray, shape (n_steps, 3)
        Angular velocity of the racket (rad/s).
    """

    position: FloatArray
    normal: FloatArray
    velocity: FloatArray
    angular_velocity: FloatArray


@dataclass(frozen=True, eq=False)
class ArmRunResult:
    """One execution on the racket arm (the result of :meth:`RacketArm.run`).

    Parameters
    ----------
    t : ndarray, shape (n_steps + 1,)
        Control instants from the stroke's start (s).
    states : ndarray, shape (n_steps + 1, 2 n_dofs)
        Joint states ``[q, qd]`` at the control instants.
    accelerations : ndarray, shape (n_steps, n_dofs)
        The policy's outputs (before the control noise).
    racket : RacketStates
        The racket along ``states``.
    torques : ndarray, shape (n_steps, n_dofs), optional
        Applied joint torques (after the limits), mean over each control period.
    saturated : ndarray of bool, shape (n_steps,), optional
        Whether a joint's torque was clipped at its limit within each control period.
    """

    t: FloatArray
    states: FloatArray
    accelerations: FloatArray
    racket: RacketStates
    torques: FloatArray | None = None
    saturated: NDArray[np.bool_] | None = None


def perturbed_model(
    model: mujoco.MjModel,
    relative_error: float,
    *,
    rng: np.random.Generator | int | None = None,
) -> mujoco.MjModel:
    """A copy of ``model`` whose links' masses and inertias are off by ``relative_error``.

    Every body with mass gets the factor ``1 + s_b * relative_error`` on its mass and its
    principal inertia, with a sign ``s_b = +-1`` drawn per body from ``rng``: the model an
    inverse-dynamics controller of a real robot computes its torques with. The caller's model is
    not changed.

    Parameters
    ----------
    model : mujoco.MjModel
        The true model.
    relative_error : float
        In ``[0, 1)``; 0 returns an unperturbed copy.
    rng : numpy.random.Generator or int or None
        Draws the signs (fixed for the returned model).

    Returns
    -------
    mujoco.MjModel
        The perturbed copy.

    Examples
    --------
    >>> m = load_tt_arm_model()
    >>> p = perturbed_model(m, 0.1, rng=0)
    >>> ratio = p.body_mass[1:] / m.body_mass[1:]
    >>> bool(np.allclose(np.abs(ratio - 1.0), 0.1))
    True
    """
    mj = import_mujoco()
    if not isinstance(model, mj.MjModel):
        raise TypeError(f"`model` must be a mujoco.MjModel, got {type(model).__name__}")
    e = check_scalar(relative_error, "relative_error", low=0.0, high=1.0, high_inclusive=False)
    gen = np.random.default_rng(rng)
    out = copy.copy(model)
    sign = gen.choice([-1.0, 1.0], size=out.nbody)
    factor = np.where(out.body_mass > 0, 1.0 + e * sign, 1.0)
    out.body_mass[:] = out.body_mass * factor
    out.body_inertia[:] = out.body_inertia * factor[:, None]
    return out


def racket_on_ball_grid(
    runs: list[ArmRunResult], t_start: ArrayLike, n_steps: int, *, dt: float = 0.001
) -> RacketTrajectory:
    """Resample racket trajectories of several runs onto the ball's time grid ``k * dt``.

    Run ``i`` started at ``t_start[i]`` (s after the ball's start; NaN: the racket is absent
    throughout). Positions are interpolated by cubic Hermite polynomials with the racket
    velocities, the other quantities linearly (the normal renormalised); outside a run's time
    span the racket is absent (NaN).

    Parameters
    ----------
    runs : list of ArmRunResult
        The arm's runs, one per ball.
    t_start : array_like, shape (n_balls,)
        Start of each run (s after the ball's start), NaN for no racket.
    n_steps : int
        Steps of the ball's grid, >= 1.
    dt : float, default 0.001
        The ball's time step (s).

    Returns
    -------
    RacketTrajectory
        Arrays ``(n_balls, n_steps + 1, 3)`` for :func:`simulate_ball`.

    Raises
    ------
    ValueError
        For an infinite ``t_start``, one of the wrong length, or a bad ``n_steps``.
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
        mj = import_mujoco()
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
        """The arm's own model copy.

        Returns
        -------
        mujoco.MjModel
            Not shared with the caller's model.
        """
        return self._model

    @property
    def n_dofs(self) -> int:
        """Number of joints.

        Returns
        -------
        int
            The model's ``nv``.
        """
        return self._n

    @property
    def joint_range(self) -> FloatArray:
        """Joint limits.

        Returns
        -------
        ndarray, shape (n_dofs, 2)
            Lower and upper limit of each joint (rad; infinite for unlimited joints).
        """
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
        """Racket centre and normal for joint angles (forward kinematics).

        Parameters
        ----------
        q : array_like, shape (n_dofs,) or (n, n_dofs)
            Joint angles (rad).

        Returns
        -------
        position : ndarray, shape (n, 3)
            Racket centres (m).
        normal : ndarray, shape (n, 3)
            Face normals.
        """
        qq = _vectors(q, "q", self._n)
        pos = np.empty((qq.shape[0], 3))
        nrm = np.empty((qq.shape[0], 3))
        for i, qi in enumerate(qq):  # MuJoCo is sequential
            self._kin(qi)
            pos[i], nrm[i] = self._pose()
        return pos, nrm

    def racket_states(self, states: ArrayLike) -> RacketStates:
        """Racket position, normal, velocity and angular velocity along joint states.

        Parameters
        ----------
        states : array_like, shape (2 n_dofs,) or (n, 2 n_dofs)
            Joint states ``[q, qd]``.

        Returns
        -------
        RacketStates
            Arrays ``(n, 3)``.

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
        simulator: ArmSimulator | None = None,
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
        policy : callable
            ``policy(k, y) -> u`` (see :meth:`ArmSimulator.run`).
        q0 : array_like, shape (n_dofs,)
            Initial joint angles (rad).
        n_steps : int
            Number of control periods.
        dt : float
            Length of a control period (s).
        qd0 : array_like, shape (n_dofs,), optional
            Initial joint velocities; default zero.
        control_noise : array_like, shape (n_dofs, n_dofs), optional
            ``Sigma_u`` of the acceleration noise ``N(0, Sigma_u / dt)``; default none.
        measurement_delay : int, default 0
            Lag (control periods, >= 0) of the state the policy sees.
        simulator : ArmSimulator, optional
            The plant to run on (e.g. :meth:`plant`: torque limits, a perturbed
            inverse-dynamics model); default the arm's own exact one.
        rng : numpy.random.Generator, int or None
            Seed or generator of the control noise.

        Returns
        -------
        ArmRunResult
            The joint states and the racket along them.
        """
        delay = check_int(measurement_delay, "measurement_delay", low=0)
        if simulator is not None and not isinstance(simulator, ArmSimulator):
            raise TypeError(
                f"`simulator` must be a promp.sim.ArmSimulator, got {type(simulator).__name__}"
            )
        if simulator is not None and simulator.n_dofs != self._n:
            raise ValueError(
                f"`simulator` must have {self._n} degrees of freedom, got {simulator.n_dofs}"
            )
        if self._sim is None:
            self._sim = ArmSimulator(self._model)
        sim = self._sim if simulator is None else simulator
        history: list[FloatArray] = []

        def delayed(k: int, y: FloatArray) -> ArrayLike:
            history.append(y)
            return policy(k, history[max(k - delay, 0)])

        run = sim.run(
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
            torques=run.torques,
            saturated=run.saturated,
        )

    def plant(
        self,
        *,
        torque_limit: float | ArrayLike | None = None,
        id_model_error: float = 0.0,
        rng: np.random.Generator | int | None = None,
    ) -> ArmSimulator:
        """An imperfect arm to track on: torque limits and a perturbed inverse-dynamics model.

        The simulated arm is this arm's model; the torques are computed from
        :func:`perturbed_model` ``(model, id_model_error)`` and clipped at ``torque_limit``
        (pass the result as ``simulator=`` to :meth:`run`; the sensor lag is ``run``'s
        ``measurement_delay``).

        Parameters
        ----------
        torque_limit : float or array_like, optional
            Symmetric per-joint limits (N m), > 0; ``None``: no limits.
        id_model_error : float
            Relative mass/inertia error of the inverse-dynamics model, in ``[0, 1)``.
        rng : numpy.random.Generator or int or None
            Draws the signs of the model error.

        Returns
        -------
        ArmSimulator
            The plant.

        Examples
        --------
        >>> import numpy as np
        >>> arm = RacketArm()
        >>> sim = arm.plant(torque_limit=50.0, id_model_error=0.1, rng=0)
        >>> sim.torque_limit.tolist() == [50.0] * 7
        True
        """
        return ArmSimulator(
            self._model,
            torque_limit=torque_limit,
            inverse_model=perturbed_model(self._model, id_model_error, rng=rng),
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

        Parameters
        ----------
        position : array_like, shape (3,)
            Target racket centre (m).
        normal : array_like, shape (3,)
            Target face normal (non-zero; normalised here).
        q_init : array_like, shape (n_dofs,)
            Start of the iteration (rad).
        q_nominal : array_like, shape (n_dofs,), optional
            Target of the null-space pull; default ``q_init``.
        either_face : bool, default True
            Accept the other face (``-normal``) when it is closer at ``q_init``.
        tol : float, default 1e-6
            Tolerance on both errors.
        max_iter : int, default 300
            Iterations, >= 1.
        damping : float, default 0.05
            Damping ``lambda >= 0`` of the least-squares step.
        nullspace_gain : float, default 0.1
            Gain (>= 0) of the pull towards ``q_nominal``.

        Returns
        -------
        IKResult
            The joint angles, the residual errors and whether they are within tolerance.

        Raises
        ------
        ValueError
            For arrays of the wrong shape, a zero ``normal`` or out-of-range parameters.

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
        self,
        q: ArrayLike,
        velocity: ArrayLike,
        angular_velocity: ArrayLike | None = None,
        *,
        spin_free: bool = False,
    ) -> FloatArray:
        """Least-norm joint velocities giving the racket a velocity and an angular velocity.

        ``J^+ [v, w]`` with the 6 x 7 site Jacobian at joint angles ``q``. With ``spin_free``
        the rotation about the racket normal ``n`` is left free: the angular rows and ``w`` are
        projected by ``I - n n'``, so only the normal's turning rate is prescribed (a
        frictionless impact does not feel the spin about the normal).

        Parameters
        ----------
        q : array_like, shape (n_dofs,)
            Joint angles (rad).
        velocity : array_like, shape (3,)
            Racket centre velocity (m/s) in the table frame.
        angular_velocity : array_like, shape (3,), optional
            Racket angular velocity (rad/s); default zero.
        spin_free : bool, default False
            Leave the spin about the normal free.

        Returns
        -------
        ndarray, shape (n_dofs,)
            The least-norm joint velocities (rad/s).

        Raises
        ------
        ValueError
            For arrays of the wrong shape or non-finite values.
        TypeError
            If ``spin_free`` is not a bool.

        Examples
        --------
        >>> import numpy as np
        >>> from promp.sim.table_tennis import Q_NOMINAL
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
        if not isinstance(spin_free, (bool, np.bool_)):
            raise TypeError(f"`spin_free` must be a bool, got {type(spin_free).__name__}")
        self._kin(qq)
        jp, jr = self._jac()
        if spin_free:
            n = self._pose()[1]
            proj = np.eye(3) - np.outer(n, n)
            jr = proj @ jr
            w = proj @ w
        return np.linalg.lstsq(np.vstack([jp, jr]), np.concatenate([v, w]), rcond=None)[0]
