"""Execute joint-acceleration policies on a simulated 7-DoF arm through inverse dynamics.

A ProMP feedback controller outputs desired joint accelerations ``u`` for the double-integrator
plant of :mod:`promp.plant`. On a robot these are realised by inverse dynamics: the torque
``tau = M(q) u + c(q, qd) + g(q) - (passive forces)``. :class:`ArmSimulator` does this in MuJoCo:

* the controller runs at the control period ``dt``; the physics runs at the model timestep
  ``h`` (``dt = n_substeps h``). At the start of control step ``k`` the policy sees the measured
  state ``y_k = [q, qd]`` and returns ``u_k``, which is held over the ``n_substeps`` physics steps.
* at every physics step the torque comes from ``mujoco.mj_inverse`` on a *scratch*
  ``MjData`` (``qpos``, ``qvel`` from the simulated arm, ``qacc`` the commanded acceleration),
  computed with the ``mjENBL_INVDISCRETE`` flag: MuJoCo's Euler integrator integrates joint
  damping implicitly (``M -> M + h D``), and this flag makes ``mj_inverse`` return the torque
  for which the *discrete* velocity change ``(v' - v) / h`` of one step equals ``qacc``.
  Stepping the arm with that torque in ``mjData.qfrc_applied`` therefore realises the
  commanded acceleration to rounding error (the model has no actuators).
* external pushes (:class:`Push`) are added to ``qfrc_applied`` during their window and are not
  known to the inverse dynamics: the controller sees them only through the measured state.
* the inverse dynamics ignores joint-limit constraints (it is computed on a model copy with
  constraints disabled), as a real robot's would: a desired trajectory beyond a joint limit
  is not realised, the simulated arm stops at the (soft) limit.

Over one control period MuJoCo's semi-implicit Euler (``qd' = qd + h a``, ``q' = q + h qd'``)
with ``u`` held gives ``q' = q + dt qd + h^2 n (n + 1) / 2 u``, not the ZOH
``dt^2 / 2 u`` of :func:`promp.plant.discrete_matrices`: the position gain of ``u`` is larger by a
factor ``1 + 1 / n``. Summed over a run this is exactly ``q_hold(t) = q_zoh(t) + h / 2 (qd(t) -
qd(0))``: a position offset of half a physics step of velocity (0.5 mrad at 1 rad/s for
``h = 1 ms``), not a drift. :func:`double_integrator_step_equivalent` returns the matching plant
matrices; ``acceleration_profile="zoh"`` in :meth:`ArmSimulator.run` instead shapes the
acceleration within the period (a linear ramp with mean ``u``) so that the state at the control
instants equals the exact ZOH double integrator.

MuJoCo is sequential: rollouts of a stochastic controller are a Python loop over
:meth:`ArmSimulator.run` calls (each starts from a fresh state). State vectors are
``[q_1..q_D, qd_1..qd_D]``, time first, as everywhere in promp. MuJoCo is imported lazily: this
module imports without it and raises an ``ImportError`` naming ``pip install "promp[sim]"`` when
a simulation is requested.
"""

from __future__ import annotations

import copy
import importlib.resources
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._linalg import frozen_copy as _readonly
from promp._linalg import psd_factor
from promp._validation import (
    check_array,
    check_covariance,
    check_int,
    check_rng,
    check_scalar,
    check_std,
)
from promp.sim._mujoco import import_mujoco

if TYPE_CHECKING:
    import mujoco

FloatArray = NDArray[np.float64]
Policy = Callable[[int, FloatArray], ArrayLike]


def load_arm_model(path: str | Path | None = None) -> mujoco.MjModel:
    """Load an MJCF model, by default the package's 7-DoF arm ``arm7.xml``.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        An MJCF file. ``None`` loads ``promp/sim/assets/arm7.xml``: seven hinge joints with axes
        alternating z, y, z, y, z, y, z, all with limits, small damping and armature, Euler
        integrator at a 1 ms timestep with ``invdiscrete`` enabled, and an end-effector site
        named ``"ee"``.

    Returns
    -------
    mujoco.MjModel
        A freshly compiled model (the caller owns it).

    Raises
    ------
    ImportError
        If MuJoCo is not installed.
    TypeError
        If ``path`` is not a string or path.
    FileNotFoundError
        If ``path`` does not exist.

    Examples
    --------
    >>> from promp.sim import load_arm_model
    >>> model = load_arm_model()
    >>> model.nv, model.opt.timestep
    (7, 0.001)
    """
    mujoco = import_mujoco()
    if path is None:
        asset = importlib.resources.files("promp.sim") / "assets" / "arm7.xml"
        with importlib.resources.as_file(asset) as p:
            return mujoco.MjModel.from_xml_path(str(p))
    if not isinstance(path, (str, Path)):
        raise TypeError(f"`path` must be a str or pathlib.Path, got {type(path).__name__}")
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"`path` must be an existing MJCF file, got {str(p)!r}")
    return mujoco.MjModel.from_xml_path(str(p))


def double_integrator_step_equivalent(
    dt_control: float, timestep: float, *, n_dofs: int = 1
) -> tuple[FloatArray, FloatArray]:
    """Plant matrices of ``n`` semi-implicit Euler substeps under a held acceleration.

    MuJoCo's Euler step is ``qd' = qd + h u``, ``q' = q + h qd'``. Repeated ``n = dt / h`` times
    with ``u`` held, it gives ``q' = q + dt qd + h^2 n (n + 1) / 2 u`` and ``qd' = qd + dt u``:
    the exact ZOH plant of :func:`promp.plant.discrete_matrices` except that the position gain is
    ``dt^2 / 2 (1 + 1 / n)`` instead of ``dt^2 / 2``. A controller designed on these matrices is
    exact for :meth:`ArmSimulator.run` with ``acceleration_profile="hold"``.

    Parameters
    ----------
    dt_control : float
        The control period ``dt`` (s), > 0 and an integer multiple of ``timestep``.
    timestep : float
        The physics timestep ``h`` (s), > 0.
    n_dofs : int, default 1
        Number of joints ``D``.

    Returns
    -------
    Ad : ndarray, shape (2 D, 2 D)
        The state transition of one control period.
    Bd : ndarray, shape (2 D, D)
        The input matrix: ``y' = Ad y + Bd u`` for states ``y = [q, qd]``.

    Raises
    ------
    ValueError
        If a period is not > 0, or ``dt_control`` is not a multiple of ``timestep``.

    Examples
    --------
    >>> from promp.sim import double_integrator_step_equivalent
    >>> ad, bd = double_integrator_step_equivalent(0.01, 0.001)
    >>> [round(float(b), 9) for b in bd[:, 0]]   # dt^2/2 would be 5e-05
    [5.5e-05, 0.01]
    """
    dt = check_scalar(dt_control, "dt_control", low=0.0, low_inclusive=False)
    h = check_scalar(timestep, "timestep", low=0.0, low_inclusive=False)
    n_dofs = check_int(n_dofs, "n_dofs", low=1)
    n = _n_substeps(dt, h, "dt_control")
    eye = np.eye(n_dofs)
    zero = np.zeros((n_dofs, n_dofs))
    ad = np.block([[eye, dt * eye], [zero, eye]])
    bd = np.vstack([0.5 * h * h * n * (n + 1) * eye, dt * eye])
    return ad, bd


def _n_substeps(dt: float, h: float, name: str) -> int:
    n = round(dt / h)
    if n < 1 or abs(n * h - dt) > 1e-9 * dt:
        raise ValueError(
            f"`{name}` must be a positive integer multiple of the model timestep {h!r}, got {dt!r}"
        )
    return int(n)


@dataclass(frozen=True)
class Push:
    """A generalized-force pulse added to the arm's joints during a time window.

    The force is added to ``mjData.qfrc_applied`` at every physics step whose start time ``t``
    satisfies ``t_start <= t < t_start + duration``; the inverse dynamics does not know about it.

    Parameters
    ----------
    t_start : float
        Start time (s), >= 0, measured from the start of the run.
    duration : float
        Length of the window (s), > 0. The impulse is ``qfrc * (number of physics steps in the
        window) * timestep``.
    qfrc : array_like, shape (n_dofs,)
        Joint torques (N m) of the push.

    Examples
    --------
    >>> from promp.sim import Push
    >>> push = Push(0.1, 0.02, [0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    >>> push.qfrc.shape
    (7,)
    """

    t_start: float
    duration: float
    qfrc: FloatArray = field(repr=False)

    def __post_init__(self) -> None:
        t_start = check_scalar(self.t_start, "t_start", low=0.0)
        duration = check_scalar(self.duration, "duration", low=0.0, low_inclusive=False)
        qfrc = check_array(self.qfrc, "qfrc", ndim=1)
        object.__setattr__(self, "t_start", t_start)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "qfrc", _readonly(qfrc))


@dataclass(frozen=True)
class ArmRun:
    """The record of one :meth:`ArmSimulator.run`.

    Parameters
    ----------
    t : ndarray, shape (n_steps + 1,)
        Control instants ``k dt`` (s).
    states : ndarray, shape (n_steps + 1, 2 n_dofs)
        Measured ``[q, qd]`` at the control instants (the state the policy saw; the last row is
        the final state).
    accelerations_desired : ndarray, shape (n_steps, n_dofs)
        The policy's outputs ``u_k``.
    accelerations_commanded : ndarray, shape (n_steps, n_dofs)
        What was sent to the inverse dynamics: ``u_k`` plus the control noise (equal to
        ``accelerations_desired`` without noise); its mean over the period when shaped.
    torques : ndarray, shape (n_steps, n_dofs)
        The applied joint torques averaged over each control period (N m), pushes excluded.
    dt : float
        The control period (s).
    saturated : ndarray of bool, shape (n_steps,), optional
        Whether a joint's torque was clipped at ``torque_limit`` in some physics step of each
        control period (all False without limits).
    """

    t: FloatArray
    states: FloatArray
    accelerations_desired: FloatArray
    accelerations_commanded: FloatArray
    torques: FloatArray
    dt: float
    saturated: NDArray[np.bool_] | None = None

    @property
    def n_dofs(self) -> int:
        """Number of joints."""
        return int(self.torques.shape[1])

    @property
    def q(self) -> FloatArray:
        """Joint positions, shape (n_steps + 1, n_dofs)."""
        return self.states[:, : self.n_dofs]

    @property
    def qd(self) -> FloatArray:
        """Joint velocities, shape (n_steps + 1, n_dofs)."""
        return self.states[:, self.n_dofs :]


class ArmSimulator:
    """A MuJoCo arm that executes joint-acceleration policies through inverse dynamics.

    A plain (mutable) class because it owns MuJoCo state: a private copy of the model, the
    simulated ``MjData`` and a scratch ``MjData`` for :func:`mujoco.mj_inverse`. Each
    :meth:`run` resets that state, so runs are independent and repeatable. The caller's model is
    never modified. Not thread-safe: use one simulator per thread.

    Actuation is through ``mjData.qfrc_applied`` (joint torques, no actuators, no control
    limits other than ``torque_limit``). The model must have only hinge and slide joints
    (``nq == nv``); every degree of freedom is controlled.

    Parameters
    ----------
    model : mujoco.MjModel, optional
        The arm; ``None`` loads :func:`load_arm_model`. It is copied.
    torque_limit : float or array_like, shape (n_dofs,), optional
        Symmetric torque limits (N m), > 0; torques are clipped to ``[-limit, limit]``. Clipping
        makes the realised acceleration differ from the commanded one.
    inverse_model : mujoco.MjModel, optional
        The model the inverse dynamics computes the torques with (same joints as ``model``);
        default ``model`` itself. A perturbed copy (other masses and inertias) gives the
        imperfect tracking of a real robot. It is copied.
    discrete_inverse : bool, default True
        Set ``mjENBL_INVDISCRETE`` for the inverse dynamics, so that the commanded acceleration
        is realised exactly by the discrete-time integrator. ``False`` gives MuJoCo's
        continuous-time inverse (only useful to measure the difference).

    Raises
    ------
    ImportError
        If MuJoCo is not installed.
    TypeError
        If ``model`` is not a ``mujoco.MjModel``.
    ValueError
        If the model has joints with ``nq != nv``, uses the RK4 integrator, or a torque limit
        is not > 0.

    Examples
    --------
    >>> import numpy as np
    >>> from promp.sim import ArmSimulator
    >>> sim = ArmSimulator()
    >>> run = sim.run(lambda k, y: np.zeros(7), q0=np.zeros(7), qd0=np.zeros(7),
    ...               n_steps=5, dt=0.01)
    >>> run.states.shape, bool(np.allclose(run.states[-1], 0.0, atol=1e-12))
    ((6, 14), True)
    """

    def __init__(
        self,
        model: mujoco.MjModel | None = None,
        *,
        torque_limit: float | ArrayLike | None = None,
        inverse_model: mujoco.MjModel | None = None,
        discrete_inverse: bool = True,
    ) -> None:
        mj = import_mujoco()
        if model is None:
            model = load_arm_model()
        elif not isinstance(model, mj.MjModel):
            raise TypeError(f"`model` must be a mujoco.MjModel, got {type(model).__name__}")
        if model.nq != model.nv:
            raise ValueError(
                "`model` must have only hinge and slide joints (nq == nv), "
                f"got nq={model.nq}, nv={model.nv}"
            )
        if model.nv < 1:
            raise ValueError("`model` must have at least one degree of freedom, got nv=0")
        if model.opt.integrator == mj.mjtIntegrator.mjINT_RK4:
            raise ValueError(
                "`model` must not use the RK4 integrator (discrete inverse dynamics does not "
                "support it); use Euler or implicitfast"
            )
        if not isinstance(discrete_inverse, (bool, np.bool_)):
            raise TypeError(
                f"`discrete_inverse` must be a bool, got {type(discrete_inverse).__name__}"
            )
        self._mj = mj
        self._model = copy.copy(model)
        # The inverse runs on its own copy: invdiscrete on or off as asked, and no constraints,
        # so that joint limits act only on the simulated arm (the controller does not know them).
        if inverse_model is not None and not isinstance(inverse_model, mj.MjModel):
            raise TypeError(
                f"`inverse_model` must be a mujoco.MjModel, got {type(inverse_model).__name__}"
            )
        if inverse_model is not None and (inverse_model.nv, inverse_model.nq) != (
            model.nv,
            model.nq,
        ):
            raise ValueError(
                f"`inverse_model` must have the joints of `model` (nv={model.nv}), "
                f"got nv={inverse_model.nv}"
            )
        self._inverse_model = copy.copy(model if inverse_model is None else inverse_model)
        inv_bit = int(mj.mjtEnableBit.mjENBL_INVDISCRETE)
        if discrete_inverse:
            self._inverse_model.opt.enableflags |= inv_bit
        else:
            self._inverse_model.opt.enableflags &= ~inv_bit
        self._inverse_model.opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_CONSTRAINT)
        self._data = mj.MjData(self._model)
        self._scratch = mj.MjData(self._inverse_model)
        self._n_dofs = int(model.nv)
        self._discrete_inverse = bool(discrete_inverse)
        if torque_limit is None:
            self._torque_limit: FloatArray | None = None
        else:
            lim = check_std(torque_limit, "torque_limit", self._n_dofs, allow_zero=False)
            self._torque_limit = _readonly(lim)

    @property
    def n_dofs(self) -> int:
        """Number of joints (``model.nv``)."""
        return self._n_dofs

    @property
    def timestep(self) -> float:
        """The physics timestep ``h`` (s)."""
        return float(self._model.opt.timestep)

    @property
    def discrete_inverse(self) -> bool:
        """Whether the inverse dynamics uses ``mjENBL_INVDISCRETE``."""
        return self._discrete_inverse

    @property
    def torque_limit(self) -> FloatArray | None:
        """The torque limits (N m), shape (n_dofs,), or ``None``."""
        return self._torque_limit

    @property
    def joint_range(self) -> FloatArray:
        """Joint limits, shape (n_dofs, 2); ``[-inf, inf]`` for an unlimited joint."""
        rng = np.full((self._n_dofs, 2), [-np.inf, np.inf])
        m = self._model
        for j in range(m.njnt):
            if m.jnt_limited[j]:
                rng[m.jnt_dofadr[j]] = m.jnt_range[j]
        return _readonly(rng)

    @property
    def model(self) -> mujoco.MjModel:
        """The simulator's own model copy (read it; changing it changes later runs)."""
        return self._model

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> FloatArray:
        """Joint torques that realise acceleration ``qdd`` from state ``(q, qd)`` in one step.

        Constraints (joint limits) are ignored and ``torque_limit`` is not applied.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n_dofs,)
            Joint positions, velocities and desired accelerations.

        Returns
        -------
        ndarray, shape (n_dofs,)
            ``qfrc_inverse`` (N m).

        Examples
        --------
        >>> import numpy as np
        >>> from promp.sim import ArmSimulator
        >>> sim = ArmSimulator()
        >>> tau = sim.inverse_dynamics(np.zeros(7), np.zeros(7), np.zeros(7))
        >>> bool(np.allclose(tau, 0.0, atol=1e-12))   # upright: gravity has no moment arm
        True
        """
        d = self._n_dofs
        q = check_array(q, "q", shape=(d,))
        qd = check_array(qd, "qd", shape=(d,))
        qdd = check_array(qdd, "qdd", shape=(d,))
        return self._inverse(q, qd, qdd).copy()

    def _inverse(self, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
        s = self._scratch
        s.qpos[:] = q
        s.qvel[:] = qd
        s.qacc[:] = qdd
        self._mj.mj_inverse(self._inverse_model, s)
        return np.array(s.qfrc_inverse, dtype=np.float64)

    def run(
        self,
        policy: Policy,
        *,
        q0: ArrayLike,
        qd0: ArrayLike,
        n_steps: int,
        dt: float,
        push: Push | Sequence[Push] | None = None,
        control_noise: ArrayLike | None = None,
        acceleration_profile: Literal["hold", "zoh"] = "hold",
        torque_hold: bool = False,
        rng: np.random.Generator | int | None = None,
    ) -> ArmRun:
        """Run ``policy`` on the arm for ``n_steps`` control periods.

        Parameters
        ----------
        policy : callable
            ``policy(k, y) -> u``: the control-step index ``k`` and the measured state
            ``y = [q, qd]`` (a fresh read-only array, shape (2 n_dofs,)) at the start of step
            ``k``; returns the desired joint acceleration ``u``, shape (n_dofs,).
        q0, qd0 : array_like, shape (n_dofs,)
            Initial joint positions (within the joint limits) and velocities.
        n_steps : int
            Number of control steps, >= 1.
        dt : float
            Control period (s), an integer multiple ``n`` of the model timestep.
        push : Push or sequence of Push, optional
            External joint-torque pulses, not compensated by the inverse dynamics.
        control_noise : array_like, shape (n_dofs, n_dofs), optional
            ``Sigma_u`` of the seed's control noise (Section III, after eq 18): the commanded
            acceleration is ``u_k + eps_k``, ``eps_k ~ N(0, Sigma_u / dt)``, one draw per control
            step (the convention of :mod:`promp.plant`).
        acceleration_profile : {"hold", "zoh"}, default "hold"
            ``"hold"``: the commanded acceleration is held over the ``n`` physics steps; the
            control-instant states follow :func:`double_integrator_step_equivalent`.
            ``"zoh"``: physics step ``j`` gets ``u (1 + 6 (j - (n - 1) / 2) / (n^2 - 1))``, a ramp
            with mean ``u`` for which the control-instant states follow the exact ZOH double
            integrator :func:`promp.plant.step`; needs ``n >= 2``.
        torque_hold : bool, default False
            ``False``: the inverse dynamics runs at every physics step (an inner torque loop at
            the physics rate) and the acceleration is realised exactly. ``True``: the torque is
            computed once per control step at the measured state and held, as a robot with
            torque commands at the control rate; the realised acceleration then drifts from the
            commanded one within the period. Not with ``acceleration_profile="zoh"``.
        rng : numpy.random.Generator or int or None
            Seed for the control noise.

        Returns
        -------
        ArmRun
            The states at the control instants, the policy's and the commanded accelerations
            and the torques.

        Raises
        ------
        TypeError
            If ``policy`` is not callable or ``push`` is not a :class:`Push` (or sequence of).
        ValueError
            On shapes, a ``q0`` outside the joint limits, ``n_steps < 1``, a ``dt`` that is not a
            multiple of the timestep, a push of the wrong length, or a policy output of the
            wrong shape or non-finite.

        Notes
        -----
        If the desired trajectory goes beyond a joint limit, the arm stops at the limit (MuJoCo's
        soft limit constraint, a small penetration) and the state no longer follows the plant.
        Torque limits also break the exact realisation. The inverse dynamics acts on the
        measured state, so the controller's feedback sees every deviation, pushes included.

        Examples
        --------
        >>> import numpy as np
        >>> from promp.sim import ArmSimulator, Push
        >>> sim = ArmSimulator()
        >>> push = Push(0.0, 0.01, [0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        >>> run = sim.run(lambda k, y: np.zeros(7), q0=np.zeros(7), qd0=np.zeros(7),
        ...               n_steps=3, dt=0.01, push=push)
        >>> bool(run.qd[-1, 1] > 0.0)   # the push moved joint 2; nothing compensated it
        True
        """
        d = self._n_dofs
        if not callable(policy):
            raise TypeError(
                f"`policy` must be callable as policy(k, y), got {type(policy).__name__}"
            )
        q0 = check_array(q0, "q0", shape=(d,))
        qd0 = check_array(qd0, "qd0", shape=(d,))
        jr = self.joint_range
        outside = (q0 < jr[:, 0]) | (q0 > jr[:, 1])
        if np.any(outside):
            j = int(np.flatnonzero(outside)[0])
            raise ValueError(
                f"`q0` must be within the joint limits, got q0[{j}]={q0[j]!r} outside "
                f"[{jr[j, 0]!r}, {jr[j, 1]!r}]"
            )
        n_steps = check_int(n_steps, "n_steps", low=1)
        dt = check_scalar(dt, "dt", low=0.0, low_inclusive=False)
        h = self.timestep
        n_sub = _n_substeps(dt, h, "dt")
        pushes = self._check_pushes(push)
        if acceleration_profile not in ("hold", "zoh"):
            raise ValueError(
                f"`acceleration_profile` must be 'hold' or 'zoh', got {acceleration_profile!r}"
            )
        if acceleration_profile == "zoh" and n_sub < 2:
            raise ValueError(
                "`acceleration_profile='zoh'` needs at least 2 physics steps per control step, "
                f"got dt={dt!r} with timestep {h!r}"
            )
        if not isinstance(torque_hold, (bool, np.bool_)):
            raise TypeError(f"`torque_hold` must be a bool, got {type(torque_hold).__name__}")
        if torque_hold and acceleration_profile == "zoh":
            raise ValueError(
                "`acceleration_profile='zoh'` shapes the acceleration within the control period "
                "and cannot be combined with `torque_hold=True`"
            )
        gen = check_rng(rng)
        if control_noise is None:
            noise = np.zeros((n_steps, d))
        else:
            sigma_u = check_covariance(control_noise, "control_noise", d)
            root = psd_factor(sigma_u / dt, rank_tol=0.0)
            noise = gen.standard_normal((n_steps, d)) @ root.T

        if acceleration_profile == "zoh":
            sub = np.arange(n_sub, dtype=np.float64)
            profile = 1.0 + 6.0 * (sub - 0.5 * (n_sub - 1)) / (n_sub * n_sub - 1.0)
        else:
            profile = np.ones(n_sub)

        # Push force per physics step, (n_steps * n_sub, d); windows in integer step indices so
        # that rounding of k * h never moves a boundary.
        n_phys = n_steps * n_sub
        push_frc = np.zeros((n_phys, d))
        for p in pushes:
            i0 = math.ceil(p.t_start / h - 1e-9)
            i1 = math.ceil((p.t_start + p.duration) / h - 1e-9)
            push_frc[max(i0, 0) : max(min(i1, n_phys), 0)] += p.qfrc

        mj, m, data = self._mj, self._model, self._data
        mj.mj_resetData(m, data)
        data.qpos[:] = q0
        data.qvel[:] = qd0
        mj.mj_forward(m, data)
        lim = self._torque_limit

        states = np.empty((n_steps + 1, 2 * d))
        u_des = np.empty((n_steps, d))
        torques = np.empty((n_steps, d))
        clipped = np.zeros(n_steps, dtype=bool)
        for k in range(n_steps):
            y = np.concatenate([data.qpos, data.qvel])
            states[k] = y
            y_policy = y.copy()
            y_policy.setflags(write=False)
            u = policy(k, y_policy)
            u = check_array(u, f"policy output at step {k}", shape=(d,))
            u_des[k] = u
            u_cmd = u + noise[k]
            tau_sum = np.zeros(d)
            tau = self._inverse(states[k, :d], states[k, d:], u_cmd * profile[0])
            for i in range(n_sub):
                if i > 0 and not torque_hold:
                    tau = self._inverse(data.qpos, data.qvel, u_cmd * profile[i])
                if lim is not None:
                    clipped[k] |= bool(np.any(np.abs(tau) > lim))
                    tau = np.clip(tau, -lim, lim)
                tau_sum += tau
                data.qfrc_applied[:] = tau + push_frc[k * n_sub + i]
                mj.mj_step(m, data)
            torques[k] = tau_sum / n_sub
        states[n_steps] = np.concatenate([data.qpos, data.qvel])
        data.qfrc_applied[:] = 0.0
        clipped.setflags(write=False)

        return ArmRun(
            t=_readonly(dt * np.arange(n_steps + 1)),
            states=_readonly(states),
            accelerations_desired=_readonly(u_des),
            accelerations_commanded=_readonly(u_des + noise),
            torques=_readonly(torques),
            dt=dt,
            saturated=clipped,
        )

    def _check_pushes(self, push: Any) -> list[Push]:
        if push is None:
            return []
        if isinstance(push, Push):
            pushes = [push]
        elif isinstance(push, Sequence) and not isinstance(push, (str, bytes)):
            pushes = list(push)
            for i, p in enumerate(pushes):
                if not isinstance(p, Push):
                    raise TypeError(f"`push[{i}]` must be a promp.sim.Push, got {type(p).__name__}")
        else:
            raise TypeError(
                f"`push` must be a promp.sim.Push, a sequence of them or None, "
                f"got {type(push).__name__}"
            )
        for i, p in enumerate(pushes):
            if p.qfrc.shape != (self._n_dofs,):
                raise ValueError(
                    f"`push` qfrc must have shape ({self._n_dofs},), got {p.qfrc.shape} (push {i})"
                )
        return pushes
