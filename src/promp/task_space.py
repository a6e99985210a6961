"""Task space: condition joint-space primitives on end-effector poses; their task-space moments.

A joint-space ProMP says nothing directly about where the end-effector goes; forward kinematics
``f(q)`` (a :class:`promp.Kinematics`) does. Conditioning on ``f(q_t) ~ N(y, s^2 I)`` is a
non-linear observation of the weights. :func:`condition_task` solves it by iterated
linearisation around the posterior mean (Gauss-Newton, the iterated extended Kalman filter):
at iteration ``i`` the kinematics is linearised at the current posterior mean posture ``q_i``,

    f(q) ~ f(q_i) + J(q_i) (q - q_i)   so   J(q_i) q ~ N(y - f(q_i) + J(q_i) q_i, s^2 I),

and the *prior* is conditioned on this linear-Gaussian observation of ``[q_t, qd_t]`` (one
solve, the update of :meth:`promp.ProMP.condition`). The fixed point is the maximum a posteriori
weight vector, and with exact targets the posture closest to the prior in the prior's own
metric: redundancy is resolved by the primitive's distribution, not by an IK solver. The final
covariance is the Laplace approximation at that point. Orientation errors live in the tangent
space: ``e = log(quat(q) * conj(target))``, a world-frame rotation vector, linearised with the
SO(3) left Jacobian (``de = J_l(e)^-1 J_omega dq``).

Implementation: the iterates (posterior mean postures at the via times) are computed on the
joint marginal ``N(m, C)`` of those postures, which gives the same means as conditioning the
weights (marginalisation) at a fraction of the cost; the weights are conditioned once, on the
final linearisation, by :meth:`promp.ProMP.condition_linear`. Each step is a Newton-KKT step
(the Gauss-Newton update plus the kinematics' curvature, from finite differences of the
Jacobian; Gauss-Newton where that is no descent), with a backtracking line search on the MAP
objective in which exact targets are an l1 penalty (exact, no weight to tune), and a
second-order correction that keeps full steps near the solution. Plain Gauss-Newton from the
prior mean overshoots, or crawls, where a target lies along a direction the primitive hardly
varies in and the kinematics is curved, e.g. near full stretch. None of this changes the fixed
point.

Nothing here imports the ProMP class: the functions take the primitive (anything with its
moments and linear conditioning) and return arrays; :meth:`promp.ProMP.condition_task` and
:meth:`promp.ProMP.task_trajectory` wrap them. Shapes are time first; quaternions ``[w, x, y,
z]``; a task-space covariance is ``(6, 6)`` over ``[position (3), rotation vector (3)]``.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import gaussian
from ._linalg import adopt, eigh_small, min_eig_above
from ._linalg import frozen_copy as _ro
from ._validation import (
    PlausibilityWarning,
    all_finite,
    check_array,
    check_int,
    check_scalar,
    check_times,
)
from .kinematics import (
    KinematicsEvaluation,
    check_kinematics,
    check_quaternion,
    evaluate,
    left_jacobian_inverse,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
)
from .learning import ConvergenceWarning

FloatArray = NDArray[np.float64]

__all__ = ["TaskConditioning", "TaskTrajectory", "condition_task", "task_trajectory"]

PLAUSIBLE_STD = 5.0
"""A target farther than this many standard deviations from the primitive warns."""
EXACT_TOL = 1e-6
"""An exact target (std 0) missed by more than this (m, rad) is reported as out of reach."""


class TaskConditioning(NamedTuple):
    """The result of :func:`condition_task`: the posterior and how the iteration went.

    Parameters
    ----------
    weight_mean : ndarray, shape (n_weights,)
        Posterior weight mean (the MAP point of the iteration).
    weight_cov : ndarray, shape (n_weights, n_weights)
        Posterior weight covariance, linearised at the final posture (Laplace).
    n_iter : int
        Linearise-and-condition iterations done.
    converged : bool
        Whether the linearisation posture changed by less than ``tol`` in the last iteration.
    position_error : ndarray, shape (n_via,)
        ``|f(q) - position|`` (m) of the conditioned mean posture per via-point (NaN without a
        position target).
    orientation_error : ndarray, shape (n_via,)
        Geodesic angle (rad) between the conditioned mean's orientation and the target (NaN
        without an orientation target).
    prior_distance : ndarray, shape (n_via,)
        Mahalanobis distance of each target from the primitive's task-space distribution
        (the target's std included), in standard deviations: linearised at the prior mean, or
        where that exceeds 5, the unscented estimate.
    error_history : ndarray, shape (n_iter + 1,)
        The largest task-space error (position in m and tangent orientation in rad, as one
        vector per via-point) of the linearisation posture before the first iteration and
        after each (the last is that of the returned mean, to the convergence tolerance).
    """

    weight_mean: FloatArray
    weight_cov: FloatArray
    n_iter: int
    converged: bool
    position_error: FloatArray
    orientation_error: FloatArray
    prior_distance: FloatArray
    error_history: FloatArray


@dataclass(frozen=True)
class TaskTrajectory:
    """Per-step end-effector distribution of a joint-space primitive (:func:`task_trajectory`).

    Parameters
    ----------
    t : ndarray, shape (n_steps,)
        Times (s).
    position : ndarray, shape (n_steps, 3)
        Mean end-effector position (m).
    orientation : ndarray, shape (n_steps, 4)
        Mean orientation, unit quaternions ``[w, x, y, z]``.
    cov : ndarray, shape (n_steps, 6, 6)
        Covariance of ``[position, rotation vector]``; the rotation vector is the world-frame
        tangent at ``orientation`` (``q = exp(v) * orientation``).
    method : str
        ``"linearized"`` or ``"unscented"``.
    """

    t: FloatArray
    position: FloatArray
    orientation: FloatArray
    cov: FloatArray
    method: str

    @property
    def position_cov(self) -> FloatArray:
        """Position covariance, shape (n_steps, 3, 3)."""
        return self.cov[:, :3, :3]

    @property
    def orientation_cov(self) -> FloatArray:
        """Tangent-space orientation covariance (rad^2), shape (n_steps, 3, 3)."""
        return self.cov[:, 3:, 3:]

    @property
    def position_std(self) -> FloatArray:
        """Per-axis position standard deviation (m), shape (n_steps, 3)."""
        return np.sqrt(np.maximum(np.diagonal(self.position_cov, axis1=1, axis2=2), 0.0))


def _per_via(x: ArrayLike, name: str, n: int) -> FloatArray:
    if type(x) is float or type(x) is int:  # a plain number (the defaults): no array checks
        v = float(x)
        if 0.0 <= v <= 1e150:  # (NaN fails: the checks below name what is wrong)
            return np.full(n, v)
    s = check_array(x, name, ndim=(0, 1))
    if s.ndim == 0:
        s = np.full(n, float(s))
    elif s.shape != (n,):
        raise ValueError(f"`{name}` must be a scalar or have length {n}, got shape {s.shape}")
    if np.any(s < 0):
        raise ValueError(f"`{name}` must be >= 0, got {float(s.min())!r}")
    if np.any(s > 1e150):
        raise ValueError(f"`{name}` must be <= 1e150, got {float(s.max())!r}")
    return s


def _targets(value: ArrayLike | None, name: str, n: int, width: int) -> FloatArray | None:
    if value is None:
        return None
    if width == 4:
        a = check_quaternion(value, name)
    else:
        a = check_array(value, name, ndim=(1, 2))
    if a.ndim == 1:
        a = a[None]
    if a.shape != (n, width):
        raise ValueError(
            f"`{name}` must have shape ({width},) or ({n}, {width}) (one per time), got "
            f"{np.shape(value)}"
        )
    return a


def _condition_linear(
    model: Any, t: FloatArray, matrix: FloatArray, value: FloatArray, cov: FloatArray
) -> Any:
    """Condition ``model`` on ``matrix[i] @ [q_t[i], qd_t[i]] ~ N(value[i], cov[i])``: a
    ProMP's unchecked path for the arrays made here, else its public ``condition_linear``."""
    rows = getattr(model, "_condition_linear_rows", None)
    if callable(rows):  # (its plausibility warnings are off: the task-space check judged)
        return rows(t, matrix, value, cov)
    with warnings.catch_warnings():  # the task-space check above already judged plausibility
        warnings.simplefilter("ignore", PlausibilityWarning)
        return model.condition_linear(t, matrix, value, cov)


class _Problem(NamedTuple):
    t: FloatArray
    position: FloatArray | None
    orientation: FloatArray | None
    position_var: FloatArray
    orientation_var: FloatArray
    variance: FloatArray  # (n, m) of each residual row: position rows, then orientation rows


class _Lin(NamedTuple):
    """A linearisation at postures ``q (n, D)``: ``rows @ q' ~ value`` near ``q``."""

    rows: FloatArray  # (n, m, D) Jacobian rows of the residuals (velocities are not observed)
    value: FloatArray  # (n, m) rows @ q + residual
    residual: FloatArray  # (n, m) target minus prediction (tangent for orientations)


def _evaluate_fast(
    kinematics: Any, q: FloatArray, jacobian: bool = True, quaternion: bool = True
) -> KinematicsEvaluation:
    """:func:`promp.kinematics.evaluate` with only the cheap checks (shapes, finiteness), for
    the iterations after a first, fully validated call. Without ``quaternion`` the
    quaternions are returned as the kinematics gave them, unchecked (for callers that do not
    read them: position targets)."""
    n, d = q.shape
    both = getattr(kinematics, "forward_and_jacobian", None) if jacobian else None
    if callable(both):
        pos, quat, jac = both(q)
    else:
        pos, quat = kinematics.forward(q)
        jac = kinematics.jacobian(q) if jacobian else np.zeros((n, 6, d))
    pos = np.asarray(pos, dtype=np.float64)
    quat = np.asarray(quat, dtype=np.float64)
    jac = np.asarray(jac, dtype=np.float64)
    if pos.shape != (n, 3) or quat.shape != (n, 4) or jac.shape != (n, 6, d):
        return evaluate(kinematics, q, jacobian=jacobian)  # the full checks say what is wrong
    if not (all_finite(pos) and (not jacobian or all_finite(jac))):
        return evaluate(kinematics, q, jacobian=jacobian)
    if quaternion:
        norm = np.sqrt((quat * quat).sum(axis=-1, keepdims=True))
        if not (norm > 1e-12).all():
            return evaluate(kinematics, q, jacobian=jacobian)
        quat = quat / norm
    return KinematicsEvaluation(pos, quat, jac)


def _linearise(prob: _Problem, kinematics: Any, q: FloatArray, fast: bool = False) -> _Lin:
    """The residuals' rows, values and residuals (:class:`_Lin`) at postures ``q (n, D)``."""
    ori = prob.orientation is not None
    ev = _evaluate_fast(kinematics, q, quaternion=ori) if fast else evaluate(kinematics, q)
    mats, vals, res = [], [], []
    if prob.position is not None:
        jp = ev.jacobian[:, :3]
        r = prob.position - ev.position
        if prob.orientation is None:  # (one kind of target, no joins: the usual case)
            return _Lin(jp, r + (jp @ q[:, :, None])[:, :, 0], r)
        mats.append(jp)
        vals.append(r + (jp @ q[:, :, None])[:, :, 0])
        res.append(r)
    if prob.orientation is not None:
        e = quaternion_log(
            quaternion_multiply(ev.quaternion, quaternion_conjugate(prob.orientation))
        )
        h = left_jacobian_inverse(e) @ ev.jacobian[:, 3:]
        if prob.position is None:
            return _Lin(h, np.einsum("nij,nj->ni", h, q) - e, -e)
        mats.append(h)
        vals.append(np.einsum("nij,nj->ni", h, q) - e)
        res.append(-e)
    return _Lin(np.concatenate(mats, axis=1), np.concatenate(vals, 1), np.concatenate(res, 1))


def condition_task(
    model: Any,
    t: ArrayLike,
    kinematics: Any,
    *,
    position: ArrayLike | None = None,
    orientation: ArrayLike | None = None,
    position_std: ArrayLike = 0.0,
    orientation_std: ArrayLike = 0.0,
    max_iter: int = 20,
    tol: float = 1e-6,
    via_points: Sequence[Any] = (),
) -> TaskConditioning:
    """Condition a joint-space primitive on end-effector positions and/or orientations.

    Iterated linearisation around the posterior mean (Gauss-Newton / iterated EKF): each
    iteration linearises the kinematics at the current posterior mean posture and conditions
    the *prior* on that linear-Gaussian observation, jointly over all via-points; with the
    kinematics' curvature added (Newton-KKT) and a line search on the MAP objective (exact
    targets as an l1 penalty), so targets along directions of little variance near singular
    postures converge too. See the module docstring.

    Parameters
    ----------
    model : ProMP
        An unbatched primitive (anything with ``trajectory``, ``mean_positions``,
        ``condition_on`` and ``condition_linear``).
    t : float or array_like, shape (n_via,)
        Times (s) of the task-space via-points, strictly increasing.
    kinematics : Kinematics
        Forward kinematics and Jacobian of the end-effector.
    position : array_like, shape (3,) or (n_via, 3), optional
        Desired end-effector positions (m).
    orientation : array_like, shape (4,) or (n_via, 4), optional
        Desired orientations, quaternions ``[w, x, y, z]`` (either sign; normalised, with a
        warning when the norm deviates from 1 by more than 1e-6).
    position_std : float or array_like, shape (n_via,), default 0
        Desired accuracy (m) per axis; 0 means exact.
    orientation_std : float or array_like, shape (n_via,), default 0
        Desired accuracy (rad) per tangent axis; 0 means exact.
    max_iter : int, default 20
        Most linearise-and-condition iterations.
    tol : float, default 1e-6
        Convergence: the mean posture at the via times moves by less than
        ``tol * (1 + max |q|)`` (rad or m).
    via_points : sequence of ViaPoint, optional
        Joint-space via-points conditioned on in the same posterior (linear, so conditioned
        on first; the task-space iteration then starts from that posterior).

    Returns
    -------
    TaskConditioning
        Posterior weight moments, iterations, convergence, the conditioned mean's task-space
        errors and the targets' distances from the primitive.

    Raises
    ------
    TypeError
        If ``kinematics`` does not implement :class:`promp.Kinematics`.
    ValueError
        On bad shapes, a zero quaternion, negative stds, times outside the movement, a batched
        primitive, or neither ``position`` nor ``orientation``.
    promp.ConditioningError
        When an exact target asks the end-effector to move where it cannot (a singular
        Jacobian, e.g. a planar arm asked to leave its plane).

    Warns
    -----
    PlausibilityWarning
        A target more than 5 standard deviations from the primitive's task-space distribution;
        or a conditioned mean that misses its target (by more than 1e-6 for an exact target, by
        more than 5 std otherwise): the target is out of reach.
    ConvergenceWarning
        When ``max_iter`` iterations did not converge.

    Examples
    --------
    >>> import numpy as np, promp
    >>> from promp.kinematics import PlanarArm
    >>> arm = PlanarArm([1.0, 1.0])
    >>> p = promp.ProMP(basis=promp.GaussianBasis(5), weight_mean=np.full(10, 0.6),
    ...                 weight_cov=0.1 * np.eye(10), duration=1.0)
    >>> res = condition_task(p, 0.5, arm, position=[1.1, 1.5, 0.0])
    >>> res.converged, bool(res.position_error[0] < 1e-9)
    (True, True)
    """
    kin = check_kinematics(kinematics)
    if getattr(model, "batch_shape", ()):
        raise ValueError("task-space conditioning needs an unbatched primitive")
    tt = check_times(t)
    n = tt.shape[0]
    if position is None and orientation is None:
        raise ValueError("give `position` and/or `orientation`")
    pos = _targets(position, "position", n, 3)
    ori = _targets(orientation, "orientation", n, 4)
    ps = _per_via(position_std, "position_std", n)
    os_ = _per_via(orientation_std, "orientation_std", n)
    n_iter_max = check_int(max_iter, "max_iter", low=1)
    tol_ = check_scalar(tol, "tol", low=0.0)
    var0 = np.concatenate(  # (n, m): the variance of each residual row
        [
            np.repeat(v[:, None], 3, axis=1)
            for v, g in ((ps**2, pos), (os_**2, ori))
            if g is not None
        ],
        axis=1,
    )
    prob = _Problem(tt, pos, ori, ps**2, os_**2, var0)

    base = model.condition_on(list(via_points)) if len(via_points) else model
    if getattr(base, "batch_shape", ()):
        raise ValueError("`via_points` must not be batched (one target each) in condition_task")
    # The iterates are posterior means of q at the via times: computed on the joint marginal
    # N(m, C) of those postures ((n * D)-dimensional, time-major), which gives the same means
    # as conditioning the weights (marginalisation), at a fraction of the cost. The weights
    # are conditioned once, on the final linearisation, by `condition_linear`.
    m0 = np.asarray(base.mean_positions(tt), dtype=np.float64)  # (n, D)
    d = m0.shape[-1]
    c_all = np.asarray(base.position_cov(tt), dtype=np.float64)  # (n * D, n * D)
    q_lin = m0.copy()

    # how far is each target from the primitive's task-space distribution? Linearised at the
    # prior mean; where that says > 5 std, the unscented estimate decides (the first-order
    # covariance can be far too narrow where the Jacobian nearly loses rank)
    blocks = c_all.reshape(n, d, n, d)[np.arange(n), :, np.arange(n), :]  # (n, D, D)
    lin0 = _linearise(prob, kin, q_lin)
    jq = lin0.rows
    s0 = gaussian.symmetrize(jq @ blocks @ np.swapaxes(jq, 1, 2))
    s0 = s0 + var0[:, :, None] * np.eye(var0.shape[1])
    dist = np.sqrt(np.maximum(_mahalanobis_sq(s0, lin0.residual), 0.0))
    if (dist > PLAUSIBLE_STD).any():  # (array methods: fewer layers than np.any)
        ut_pos, ut_quat, ut_cov = _unscented(kin, m0, blocks, orientation=ori is not None)
        sel, parts = [], []
        if pos is not None:
            sel += [0, 1, 2]
            parts.append(pos - ut_pos)
        if ori is not None:
            sel += [3, 4, 5]
            parts.append(quaternion_log(quaternion_multiply(ori, quaternion_conjugate(ut_quat))))
        res = np.concatenate(parts, axis=1)
        s = ut_cov[:, sel][:, :, sel] + var0[:, :, None] * np.eye(len(sel))
        dist_ut = np.sqrt(np.maximum(_mahalanobis_sq(s, res), 0.0))
        dist = np.where(dist > PLAUSIBLE_STD, dist_ut, dist)
    for i in np.flatnonzero(dist > PLAUSIBLE_STD):
        warnings.warn(
            f"the task-space target at t={tt[i]:g} is {dist[i]:.1f} std from the primitive's "
            "task-space distribution; the conditioned primitive may be "
            "implausible",
            PlausibilityWarning,
            stacklevel=3,
        )

    it_ = _map_iterations(prob, kin, m0, c_all, lin0, var0.reshape(-1) == 0, n_iter_max, tol_)
    if not (it_.consistent or it_.reachable_start):
        raise _unreachable(it_.n_iter, tt)  # never reachable, e.g. off a planar arm's plane
    if not it_.converged:
        warnings.warn(
            f"task-space conditioning did not converge in {n_iter_max} iterations (last step "
            f"{it_.step:.3g}); the target may be out of reach; raise `max_iter` or give a std > 0",
            ConvergenceWarning,
            stacklevel=3,
        )
    # the Laplace posterior: the prior conditioned on the linearisation at the final posture
    rows, value, res = it_.lin
    var = var0
    matrix = np.zeros(rows.shape[:2] + (2 * d,))  # velocities are not observed
    matrix[:, :, :d] = rows
    # An exact target out of reach leaves the arm stretched towards it, at a nearly singular
    # linearisation: conditioning on the target there would throw the mean far off. Rows
    # still missed by more than EXACT_TOL are conditioned on the pose reached instead (the
    # miss is reported below as out of reach).
    missed = (var == 0) & (np.abs(res) > EXACT_TOL)
    if missed.any():
        matrix, value = _reached_rows(matrix, np.where(missed, value - res, value), missed)
    try:
        post = _condition_linear(base, tt, matrix, value, var[..., None] * np.eye(var.shape[1]))
    except gaussian.ConditioningError:
        raise _unreachable(it_.n_iter, tt) from None

    q_lin = np.asarray(post.mean_positions(tt), dtype=np.float64)
    ev = _evaluate_fast(kin, q_lin, jacobian=False)  # (the kinematics' output is checked)
    pos_err = np.full(n, np.nan)
    ori_err = np.full(n, np.nan)
    if pos is not None:
        miss = ev.position - pos
        pos_err = np.sqrt((miss * miss).sum(axis=-1))  # (np.linalg.norm's sum, without its layers)
        _warn_missed(pos_err, ps, tt, "m")
    if ori is not None:
        ori_err = np.linalg.norm(
            quaternion_log(quaternion_multiply(ev.quaternion, quaternion_conjugate(ori))), axis=-1
        )
        _warn_missed(ori_err, os_, tt, "rad")
    return TaskConditioning(
        weight_mean=adopt(post.weight_mean),  # the posterior's frozen arrays, not copies
        weight_cov=adopt(post.weight_cov),
        n_iter=it_.n_iter,
        converged=it_.converged,
        position_error=_ro(pos_err),
        orientation_error=_ro(ori_err),
        prior_distance=_ro(dist),
        error_history=_ro(it_.history),
    )


def _reached_rows(
    matrix: FloatArray, value: FloatArray, missed: NDArray[np.bool_]
) -> tuple[FloatArray, FloatArray]:
    """The missed exact rows ``(n, m, 2D)`` of a final linearisation (values: the pose
    reached) without the directions the Jacobian has all but lost: out of reach, the arm ends
    stretched, nearly singular, where the linearised pose reached is round-off along those
    directions and would contradict the prior. Those rows become zero (``0 = 0``)."""
    matrix, value = matrix.copy(), value.copy()
    for i in np.flatnonzero(missed.any(axis=1)):  # per via-point, and only when missed
        rows = np.flatnonzero(missed[i])
        u, sv, _ = np.linalg.svd(matrix[i, rows], full_matrices=False)
        keep = sv > 1e-4 * max(float(np.max(np.abs(matrix[i]), initial=0.0)), 1e-300)
        reduced, target = u[:, keep].T @ matrix[i, rows], u[:, keep].T @ value[i, rows]
        matrix[i, rows] = 0.0
        value[i, rows] = 0.0
        matrix[i, rows[: reduced.shape[0]]] = reduced
        value[i, rows[: reduced.shape[0]]] = target
    return matrix, value


def _unreachable(it: int, tt: FloatArray) -> gaussian.ConditioningError:
    return gaussian.ConditioningError(
        "task-space conditioning: an exact target asks the end-effector to move where its "
        f"Jacobian cannot (at iteration {it}, times {np.round(tt, 6).tolist()}): the target is "
        "out of reach, off the arm's workspace (e.g. off a planar arm's plane) or at a singular "
        "posture; give `position_std`/`orientation_std` > 0"
    )


class _Iterate(NamedTuple):
    q: FloatArray  # (n, D) the last linearisation posture
    lin: _Lin  # its linearisation
    n_iter: int
    converged: bool
    consistent: bool  # whether its linearised exact targets can be met
    reachable_start: bool  # whether the prior mean's linearised exact targets can be met
    history: list[float]
    step: float


class _Merit(NamedTuple):
    """The pieces of the merit of :func:`_map_iterations` that do not change between its
    iterations (``soft``: the soft rows' precisions, None when all rows are exact)."""

    x0: FloatArray  # (n * D,) the prior mean
    whiten: FloatArray  # (n * D, r): z = (x - x0) @ whiten
    soft: FloatArray | None
    exact: NDArray[np.bool_]
    any_exact: bool

    def parts(self, q: FloatArray, r: FloatArray) -> tuple[float, float, FloatArray]:
        """Objective ``|z|^2 / 2 + sum_soft r_i^2 / (2 s_i^2)``, violation ``sum_exact |r_i|``
        and the whitened posture ``z`` at ``q (n, D)`` with residuals ``r (n, m)``."""
        z = (q.reshape(-1) - self.x0) @ self.whiten
        r = r.reshape(-1)
        obj = z @ z if self.soft is None else z @ z + (self.soft * r) @ r
        if not self.any_exact:
            return 0.5 * float(obj), 0.0, z
        return 0.5 * float(obj), float(np.abs(r if self.soft is None else r[self.exact]).sum()), z


def _map_iterations(
    prob: _Problem,
    kin: Any,
    m0: FloatArray,
    c_all: FloatArray,
    lin0: _Lin,
    exact: NDArray[np.bool_],
    n_iter_max: int,
    tol: float,
) -> _Iterate:
    """The MAP iteration of :func:`condition_task` on the postures' joint marginal ``N(m0, C)``.

    Each iteration computes the Gauss-Newton point (the prior conditioned on the linearisation
    at the current posture ``q``; or a Newton-KKT step once Gauss-Newton slows down) and steps
    towards it with a backtracking (Armijo) line search on the exact-penalty merit

        phi(q) = |q - m0|_C^2 / 2 + sum_soft r_i^2 / (2 s_i^2) + mu sum_exact |r_i|,

    the MAP objective with the exact targets as an l1 penalty: exact for ``mu`` above the
    largest multiplier, so no penalty weight has to be guessed and no residual is too small to
    matter (``mu`` only grows, from the solves' multipliers). A rejected full step is retried
    with a second-order correction (the minimum-norm move back onto the exact targets), which
    keeps full steps, and with them fast convergence, near a solution. A linearisation whose
    exact targets cannot be met (a singular Jacobian on the way) gives the least-squares step
    instead of an error; only a final one is an error. Converged: the full step is below
    ``tol * (1 + max |q|)``.

    Everything that does not depend on the iterate (the prior's whitening, the rows'
    variances, the merit's weights, the prior's scale for the solves) is computed once here.
    """
    n, d = m0.shape
    x0 = m0.reshape(-1)
    w_c, u_c = eigh_small(c_all)
    live = w_c > 1e-12 * max(float(w_c[-1]), 1e-300)
    whiten = u_c[:, live] / np.sqrt(w_c[live])
    chol_l = u_c[:, live] * np.sqrt(w_c[live])  # x = m0 + L z: the prior is N(0, I) in z
    vv = prob.variance.reshape(-1)
    any_exact, all_exact = bool(exact.any()), bool(exact.all())
    soft = None if all_exact else np.where(exact, 0.0, 1.0 / np.where(exact, 1.0, vv))
    merit = _Merit(x0, whiten, soft, exact, any_exact)
    noise = None if all_exact else vv  # the solves' observation variances (None: all zero)
    c_top = float(c_all.diagonal().max(initial=0.0))

    def err(lin: _Lin) -> float:
        res = lin.residual
        return math.sqrt(float((res * res).sum(axis=1).max()))

    q, lin = m0, lin0
    obj, viol, z = merit.parts(q, lin.residual)
    history = [err(lin)]
    mu = 0.0
    penalty = 0.0  # the augmented-Lagrangian weight that made the last Newton matrix PD
    converged = False
    consistent = True
    reachable_start = True
    q_prev = None  # the posture before the last accepted step
    it = 0
    for it in range(1, n_iter_max + 1):
        h = _block_rows(lin.rows)
        yv, r = lin.value.reshape(-1), lin.residual.reshape(-1)
        x_gn, lam, consistent = _posterior_mean(x0, c_all, h, yv, noise, c_top)
        if it == 1:
            reachable_start = consistent
        steps = [x_gn.reshape(n, d) - q]
        small = tol * (1.0 + float(np.abs(q).max()))
        if float(np.abs(steps[0]).max()) <= small:
            converged = True  # the Gauss-Newton point is q itself: the MAP point, to tol
            break
        if consistent:  # Newton-KKT: add the kinematics' curvature
            try:
                q_nt, penalty = _newton_step(
                    prob, kin, q, z, x0, chol_l, h, yv, noise, -lam, exact, all_exact, penalty
                )
                steps.insert(0, q_nt - q)
            except gaussian.ConditioningError:
                pass
        if any_exact:
            mu = max(mu, 2.0 * float(np.abs(lam if all_exact else lam[exact]).max()))
        phi = obj + mu * viol
        accepted = None
        for dq in steps:  # the Newton step if it is a descent direction, else Gauss-Newton
            dx = dq.reshape(-1)
            gp = h @ dx  # linearised change of the prediction
            slope = float(z @ (whiten.T @ dx))
            if soft is not None:
                slope -= float((soft * r) @ gp)
            if any_exact:
                miss = r - gp if all_exact else (r - gp)[exact]
                slope += mu * (float(np.abs(miss).sum()) - viol)
            if slope < 0.0:
                accepted = _line_search(prob, kin, q, dq, phi, slope, mu, merit, c_all, h)
                if accepted is not None:
                    break
        if accepted is None:
            break  # no descent: a stationary point of the merit that misses a target
        q_prev = q
        q, lin, obj, viol, z = accepted
        history.append(err(lin))
    step = np.inf if q_prev is None else float(np.abs(q - q_prev).max())
    return _Iterate(q, lin, it, converged, consistent, reachable_start, history, step)


def _line_search(
    prob: _Problem,
    kin: Any,
    q: FloatArray,
    dq: FloatArray,
    phi: float,
    slope: float,
    mu: float,
    merit: _Merit,
    c_all: FloatArray,
    h: FloatArray,
) -> tuple[FloatArray, _Lin, float, float, FloatArray] | None:
    """Backtracking (Armijo) along ``dq`` on the merit of :func:`_map_iterations`; the full
    step is retried with a second-order correction before it is shortened. Returns the
    accepted posture, its linearisation, objective, violation and whitened posture."""
    alpha = 1.0
    n, d = q.shape
    exact = merit.exact
    for k in range(40):
        q_try = q + dq if k == 0 else q + alpha * dq  # (1.0 * dq is dq)
        lin = _linearise(prob, kin, q_try, fast=True)
        obj, viol, z = merit.parts(q_try, lin.residual)
        # merits equal to round-off pass: near the solution the changes are that small
        if obj + mu * viol <= phi + 1e-4 * alpha * slope + 1e-13 * abs(phi):
            return q_try, lin, obj, viol, z
        if k == 0 and merit.any_exact:
            r = lin.residual.reshape(-1)[exact]
            corr, _, ok = _posterior_mean(np.zeros(n * d), c_all, h[exact], r, None)
            if ok:
                q_soc = q_try + corr.reshape(n, d)
                lin_soc = _linearise(prob, kin, q_soc, fast=True)
                obj, viol, z = merit.parts(q_soc, lin_soc.residual)
                if obj + mu * viol <= phi + 1e-4 * slope + 1e-13 * abs(phi):
                    return q_soc, lin_soc, obj, viol, z
        alpha *= 0.5
    return None


def _block_rows(rows: FloatArray) -> FloatArray:
    """Block-diagonal ``(n * m, n * D)`` matrix of per-time rows ``(n, m, D)``."""
    n, k, d = rows.shape
    if n == 1:
        return rows[0]
    h = np.zeros((n, k, n, d))
    h[np.arange(n), :, np.arange(n), :] = rows
    return h.reshape(n * k, n * d)


def _newton_step(
    prob: _Problem,
    kin: Any,
    q: FloatArray,
    z: FloatArray,
    x0: FloatArray,
    chol_l: FloatArray,
    h: FloatArray,
    y: FloatArray,
    var: FloatArray | None,
    kappa: FloatArray,
    exact: NDArray[np.bool_],
    all_exact: bool,
    penalty: float = 0.0,
) -> tuple[FloatArray, float]:
    """One Newton-KKT step of the MAP problem from posture ``q (n, D)`` (whitened: ``z``), in
    the prior's whitened coordinates ``x = x0 + L z`` (prior ``N(0, I)``); and the
    augmented-Lagrangian weight it needed (the next step's starting ``penalty``).

    The curvature ``B = sum_i kappa_i Hess(rho_i)`` of the residuals (``kappa`` the Lagrange
    multipliers, ``-lam`` of the Gauss-Newton solve) comes from the kinematics'
    ``position_hessian`` for position targets where it has one, else from forward differences
    of the residual Jacobian, one (batched) kinematics evaluation per whitened coordinate. The
    step is the linear-Gaussian update with prior precision ``I + B`` centred so that its
    gradient at ``z`` is the true prior's: the same solve as Gauss-Newton. Falls back to the
    Gauss-Newton point when the Hessian is not positive definite on the constraints' tangent
    space.
    """
    n, d = q.shape
    gz = h @ chol_l  # (M, r)
    r = chol_l.shape[1]
    eps = 1e-6
    hess = _position_hessian(kin, q) if prob.orientation is None else None
    if hess is not None:  # the kinematics' own second derivatives: no finite differences
        lz = chol_l.reshape(n, d, r)
        bx = (kappa.reshape(n, 1, 3) @ hess.reshape(n, 3, d * d)).reshape(n, d, d)
        bz = chol_l.T @ (bx @ lz).reshape(n * d, r)  # sum over times of L_t^T B_t L_t
        x, c = _newton_solve(x0, chol_l, h, y, var, z, gz, bz, exact, all_exact, penalty)
        return x.reshape(n, d), c
    grad0 = gz.T @ kappa
    # all r perturbed postures in one batched kinematics call
    xs = (q.reshape(1, -1) + eps * chol_l.T).reshape(r * n, d)
    if prob.orientation is None:  # position rows are the Jacobian's: no forward kinematics
        jac = np.asarray(kin.jacobian(xs), dtype=np.float64)
        if jac.shape == (r * n, 6, d) and all_finite(jac):
            rows = jac[:, :3]
        else:
            rows = evaluate(kin, xs).jacobian[:, :3]  # the full checks say what is wrong
    else:
        tiled = _Problem(
            np.tile(prob.t, r),
            None if prob.position is None else np.tile(prob.position, (r, 1)),
            np.tile(prob.orientation, (r, 1)),
            np.tile(prob.position_var, r),
            np.tile(prob.orientation_var, r),
            np.tile(prob.variance, (r, 1)),
        )
        rows = _linearise(tiled, kin, xs, fast=True).rows  # (r * n, k, D)
    k = rows.shape[1]
    g = np.einsum(
        "jnkd,ndr,nk->jr", rows.reshape(r, n, k, d), chol_l.reshape(n, d, r), kappa.reshape(n, k)
    )
    bz = (g - grad0[None, :]).T / eps  # column j: the derivative along z_j
    x, c = _newton_solve(x0, chol_l, h, y, var, z, gz, bz, exact, all_exact, penalty)
    return x.reshape(n, d), c


def _position_hessian(kin: Any, q: FloatArray) -> FloatArray | None:
    """The kinematics' optional ``position_hessian`` at ``q (n, D)``, ``(n, 3, D, D)``; None
    where it has none (or it gives no usable answer): finite differences then."""
    fn = getattr(kin, "position_hessian", None)
    if not callable(fn):
        return None
    n, d = q.shape
    hess = np.asarray(fn(q), dtype=np.float64)
    if hess.shape != (n, 3, d, d) or not all_finite(hess):
        return None
    return hess


_PENALTIES = (0.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6)


def _newton_solve(
    x0: FloatArray,
    chol_l: FloatArray,
    h: FloatArray,
    y: FloatArray,
    var: FloatArray | None,
    z: FloatArray,
    gz: FloatArray,
    bz: FloatArray,
    exact: NDArray[np.bool_],
    all_exact: bool,
    penalty: float,
) -> tuple[FloatArray, float]:
    """The Newton-KKT step of :func:`_newton_step` given the whitened curvature ``bz``, flat
    ``(n * D,)``, and the augmented-Lagrangian weight used (tried from ``penalty`` up)."""
    r = chol_l.shape[1]
    a = bz + bz.T  # I + (B + B^T) / 2
    a *= 0.5
    a.flat[:: r + 1] += 1.0
    # Only the Hessian on the exact constraints' tangent space must be positive definite: add
    # the augmented-Lagrangian term c |G_E z' - b_E|^2 / 2 (zero on the linearised constraint,
    # so the step is unchanged) until the whole matrix is.
    b = y - h @ x0
    ge = gz if all_exact else gz[exact]
    be = b if all_exact else b[exact]
    gtg = None
    failed = False
    # Any weight that makes the matrix PD gives the same step (to round-off), so the search
    # starts from the last iteration's weight: the curvature changes little between them.
    for c in _PENALTIES:
        if c < penalty:
            continue
        if c == 0.0:
            mat = a
        else:
            gtg = ge.T @ ge if gtg is None else gtg
            mat = a + c * gtg
        if failed and not min_eig_above(mat, 1e-6):  # (a Cholesky: cheaper than eigh)
            continue
        w, u = eigh_small(mat)
        failed = True
        if w[0] > 1e-6:
            grad = z if c == 0.0 else z + c * ge.T @ (ge @ z - be)
            break
    else:
        x_gn, _, _ = _posterior_mean(x0, chol_l @ chol_l.T, h, y, var)
        return x_gn, penalty
    a_inv = (u / w) @ u.T
    mu = z - a_inv @ grad
    # max diag(A^-1) <= 1 / lambda_min(A)
    z_new, _, ok = _posterior_mean(mu, a_inv, gz, b, var, 1.0 / float(w[0]))
    if not ok:
        raise gaussian.ConditioningError("inconsistent Newton step")
    return x0 + chol_l @ z_new, c


def _posterior_mean(
    m: FloatArray,
    c: FloatArray,
    h: FloatArray,
    y: FloatArray,
    var: FloatArray | None,
    c_bound: float | None = None,
) -> tuple[FloatArray, FloatArray, bool]:
    """Posterior mean of ``x ~ N(m, c)`` given ``h x ~ N(y, diag(var))`` (``var`` None: all
    zero, exact), the multipliers
    ``lam = S^+ (y - h m)`` (``mean = m + c h^T lam``), and whether the observations are
    consistent, for the small joint-space problems of the iteration (at most a few dozen
    dimensions); ``c_bound``: an upper bound of ``max diag(c)`` where the caller has one (it
    only screens for the usual case cheaply; the result does not depend on it).

    The same update as :func:`promp.gaussian.condition` (whose covariance, null-space and
    conditioning checks cost more than this whole iteration): an eigendecomposition of the
    small innovation covariance. An innovation along a direction without variance is an
    inconsistent exact observation: it is left out (the least-squares answer) and reported.
    """
    ph = c @ h.T
    s = h @ ph  # symmetric to round-off; eigh_small reads its lower triangle only
    if var is not None:
        s.flat[:: s.shape[0] + 1] += var
    w, u = eigh_small(s)
    # (ndarray methods and Python floats: these problems are so small that the calls dominate)
    w_low, w_top = float(w[0]), float(w[-1])  # (ascending)
    hm = h @ m
    z = (y - hm) @ u
    # The usual case, every direction has variance, screened against upper bounds of the
    # reference scale below (|h|_F^2 >= max_i |h_i|^2, c_bound >= max diag c): fewer calls.
    if c_bound is not None and w_low > 1e-12 * max(w_top, float(np.vdot(h, h)) * c_bound, 1e-300):
        lam = u @ (z / w)
        return m + ph @ lam, lam, True
    ref = float((h * h).sum(axis=1).max(initial=0.0)) * float(c.diagonal().max(initial=0.0))
    cut = 1e-12 * max(w_top, ref, 1e-300)
    if w_low > cut:
        lam = u @ (z / w)
        return m + ph @ lam, lam, True
    keep = w > cut
    scale = 1e-7 * (1.0 + float(np.abs(y).max()) + float(np.abs(hm).max()))
    consistent = not bool((np.abs(z[~keep]) > scale).any())
    lam = u[:, keep] @ (z[keep] / w[keep])
    return m + ph @ lam, lam, consistent


def _mahalanobis_sq(s: FloatArray, r: FloatArray) -> FloatArray:
    """``r_i^T S_i^+ r_i`` per via-point; a direction of no variance with a residual is inf."""
    if s.shape[0] == 1:  # one via-point: LAPACK directly (numpy's batched wrapper costs more)
        w, v = (a[None] for a in eigh_small(s[0]))
    else:
        w, v = np.linalg.eigh(s)
    proj = (r[:, None, :] @ v)[:, 0]  # (n, m): r in each S's eigenbasis
    live = w > 1e-12 * np.maximum(w[:, -1:], 1e-300)
    terms = np.divide(proj * proj, w, out=np.zeros_like(w), where=live)
    out = terms.sum(axis=1)
    if live.all():  # every direction has variance: the usual case
        return out
    off = np.where(live, 0.0, np.abs(proj))
    scale = 1e-9 * (1.0 + np.max(np.abs(r), axis=1))
    return np.where(off.max(axis=1) > scale, np.inf, out)


def _warn_missed(err: FloatArray, std: FloatArray, tt: FloatArray, unit: str) -> None:
    bad = np.where(std > 0, err > PLAUSIBLE_STD * std, err > EXACT_TOL)  # (no division)
    for i in np.flatnonzero(bad):
        extra = f" ({err[i] / std[i]:.1f} std)" if std[i] > 0 else ""
        warnings.warn(
            f"the conditioned mean misses the task-space target at t={tt[i]:g} by "
            f"{err[i]:.3g} {unit}{extra}: the target is out of reach (or far from the "
            "primitive)",
            PlausibilityWarning,
            stacklevel=4,
        )


def _karcher_mean(quats: FloatArray, start: FloatArray, n_iter: int = 20) -> FloatArray:
    """Intrinsic mean of quaternions ``(n, p, 4)`` (equal weights) from ``start (n, 4)``."""
    mu = start
    for _ in range(n_iter):  # a few Gauss-Newton steps; steps are vectorised
        v = quaternion_log(quaternion_multiply(quats, quaternion_conjugate(mu)[:, None]))
        vbar = v.mean(axis=1)
        mu = quaternion_multiply(quaternion_exp(vbar), mu)
        if float(np.max(np.abs(vbar))) < 1e-13:
            break
    return mu


def _unscented(
    kin: Any, m: FloatArray, c: FloatArray, orientation: bool = True
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unscented end-effector moments of ``q ~ N(m[i], c[i])`` per step: mean positions
    ``(n, 3)``, Karcher-mean quaternions ``(n, 4)``, covariances ``(n, 6, 6)`` (without
    ``orientation``: the quaternion of ``m`` and zero orientation blocks)."""
    n, d = m.shape
    w, v = np.linalg.eigh(gaussian.symmetrize(c))
    root = v * np.sqrt(np.maximum(w, 0.0))[:, None, :]  # (n, D, D), columns L e_j
    offsets = np.sqrt(d) * np.swapaxes(root, 1, 2)  # (n, D, D): row j is sqrt(D) L e_j
    sigma = np.concatenate([m[:, None] + offsets, m[:, None] - offsets], axis=1)  # (n, 2D, D)
    ev = _evaluate_fast(kin, sigma.reshape(-1, d), jacobian=False)
    pos = ev.position.reshape(n, 2 * d, 3)
    quat = ev.quaternion.reshape(n, 2 * d, 4)
    pmean = pos.mean(axis=1)
    centre = _evaluate_fast(kin, m, jacobian=False).quaternion
    if not orientation:
        dev = pos - pmean[:, None]
        cov = np.zeros((n, 6, 6))
        cov[:, :3, :3] = np.einsum("npi,npj->nij", dev, dev) / (2 * d)
        return pmean, centre, gaussian.symmetrize(cov)
    qmean = _karcher_mean(quat, centre)
    rot = quaternion_log(quaternion_multiply(quat, quaternion_conjugate(qmean)[:, None]))
    dev = np.concatenate([pos - pmean[:, None], rot], axis=2)  # (n, 2D, 6)
    cov = np.einsum("npi,npj->nij", dev, dev) / (2 * d)
    return pmean, qmean, gaussian.symmetrize(cov)


def task_trajectory(
    model: Any,
    t: ArrayLike,
    kinematics: Any,
    method: Literal["linearized", "unscented"] = "linearized",
) -> TaskTrajectory:
    """Per-step mean and covariance of the end-effector pose of a joint-space primitive.

    Parameters
    ----------
    model : ProMP
        An unbatched primitive (anything with ``trajectory``).
    t : array_like, shape (n_steps,)
        Times (s), strictly increasing.
    kinematics : Kinematics
        Forward kinematics and Jacobian of the end-effector.
    method : {"linearized", "unscented"}, default "linearized"
        ``"linearized"``: ``f(mean)`` and ``J Sigma_q J^T`` (first order). ``"unscented"``: the
        ``2 n_dofs`` sigma points ``mean +- sqrt(n_dofs) L e_j`` (``L L^T = Sigma_q``, equal
        weights) through the kinematics; the orientation mean is their intrinsic (Karcher)
        mean and the covariance is taken in its tangent space.

    Returns
    -------
    TaskTrajectory
        Mean positions ``(n_steps, 3)``, mean quaternions ``(n_steps, 4)`` and covariances
        ``(n_steps, 6, 6)`` of ``[position, rotation vector]``.

    Raises
    ------
    TypeError
        If ``kinematics`` does not implement :class:`promp.Kinematics`.
    ValueError
        For a bad ``method``, bad times or a batched primitive.

    Examples
    --------
    >>> import numpy as np, promp
    >>> from promp.kinematics import PlanarArm
    >>> p = promp.ProMP(basis=promp.GaussianBasis(4), weight_mean=np.zeros(8),
    ...                 weight_cov=0.01 * np.eye(8), duration=1.0)
    >>> tr = task_trajectory(p, np.linspace(0, 1, 3), PlanarArm([1.0, 1.0]))
    >>> tr.position[0], tr.cov.shape
    (array([2., 0., 0.]), (3, 6, 6))
    """
    kin = check_kinematics(kinematics)
    if method not in ("linearized", "unscented"):
        raise ValueError(f"`method` must be 'linearized' or 'unscented', got {method!r}")
    if getattr(model, "batch_shape", ()):
        raise ValueError("task_trajectory needs an unbatched primitive")
    tt = check_times(t)
    traj = model.trajectory(tt)
    m = np.asarray(traj.position_mean, dtype=np.float64)  # (n, D)
    c = np.asarray(traj.position_cov, dtype=np.float64)  # (n, D, D)
    n, d = m.shape
    if method == "linearized":
        ev = evaluate(kin, m)
        cov = ev.jacobian @ c @ np.swapaxes(ev.jacobian, 1, 2)
        return TaskTrajectory(
            _ro(tt), _ro(ev.position), _ro(ev.quaternion), _ro(gaussian.symmetrize(cov)), method
        )
    evaluate(kin, m, jacobian=False)  # the full checks of the kinematics' output, once
    pmean, qmean, cov = _unscented(kin, m, c)
    return TaskTrajectory(_ro(tt), _ro(pmean), _ro(qmean), _ro(cov), method)
