"""What every experiment returns, and the small measurements they share.

An experiment is a function ``run(*, quick: bool, seed: int) -> ExperimentResult``. Its result
carries JSON-able ``metrics`` (documented one by one in ``metric_docs``), matplotlib
``figures``, the seed paper's ``claims`` set beside the measured numbers, optional ``tables``
for the report and the ``parameters`` that matter.

Shapes follow promp's convention, time first: rollouts are ``(n_rollouts, n_steps, 2D)`` with
states ``[q_1..q_D, qd_1..qd_D]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import check_array, check_scalar, check_times
from promp.control import FeedbackController
from promp.dmp import DMP

FloatArray = NDArray[np.float64]
T = TypeVar("T")


@dataclass(frozen=True)
class Claim:
    """One claim of the seed paper beside what we measured.

    Parameters
    ----------
    text : str
        The claim, quoted (or closely paraphrased) from the seed paper, with its location.
    measured : str
        The measured number(s), as text.
    held : bool
        Whether the claim held under the stated criterion.
    note : str
        The criterion, and the reason when it did not hold.
    reason : str
        One line: why the claim did not hold (empty when it held); the report opens with it.

    Examples
    --------
    >>> Claim("DMPs reach the goal (Fig 4c)", "error 0.002", True, "criterion < 0.02").held
    True
    """

    text: str
    measured: str
    held: bool
    note: str = ""
    reason: str = ""


@dataclass(frozen=True)
class Table:
    """A small table for the report: a title, column names and rows of cells.

    Examples
    --------
    >>> Table("t", ("a", "b"), ((1, 2.5),)).columns
    ('a', 'b')
    """

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]


@dataclass(frozen=True)
class ExperimentResult:
    """What one experiment returns.

    Attributes
    ----------
    name : short identifier (also the PNG's file name).
    metrics : flat ``{key: number or list of numbers}``, JSON-able.
    figures : ``{name: matplotlib Figure}``.
    claims : the seed's claims with the measured numbers.
    metric_docs : ``{key: what the number means}`` for every key of ``metrics``.
    tables : tables for the report.
    parameters : the parameters that matter, JSON-able.
    summary : one paragraph for the report (what was done, how to read it).

    Examples
    --------
    >>> r = ExperimentResult("demo", {"x": 1.0}, {}, [])
    >>> r.name, r.metrics["x"], r.tables
    ('demo', 1.0, ())
    """

    name: str
    metrics: dict[str, Any]
    figures: dict[str, Any]
    claims: list[Claim]
    metric_docs: dict[str, str] = field(default_factory=dict)
    tables: tuple[Table, ...] = ()
    parameters: dict[str, Any] = field(default_factory=dict)
    summary: str = ""


def require(x: T | None, what: str) -> T:
    """``x``, or a RuntimeError naming ``what`` when a generator left it out (None).

    Examples
    --------
    >>> require(3, "n")
    3
    """
    if x is None:
        raise RuntimeError(f"the demonstrations carry no {what}")
    return x


def jsonable(x: Any) -> Any:
    """``x`` with numpy scalars and arrays turned into builtins (lists, floats, ints).

    Non-finite floats become ``None`` so that the JSON file stays standard.

    Examples
    --------
    >>> jsonable({"a": np.arange(2), "b": np.float64(0.5), "c": float("nan")})
    {'a': [0, 1], 'b': 0.5, 'c': None}
    """
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def rmse(a: ArrayLike, b: ArrayLike, axis: int | None = None) -> Any:
    """Root-mean-square difference of two arrays (over ``axis``, default all).

    Examples
    --------
    >>> float(rmse([0.0, 0.0], [3.0, 4.0]))
    3.5355339059327378
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return np.sqrt(np.mean(d * d, axis=axis))


def profile_error(estimate: ArrayLike, reference: ArrayLike) -> float:
    """Normalised mean absolute error of a profile: ``mean |e - r| / mean |r|``.

    Used for per-step std (and mean-speed) profiles: 0 is a perfect match, 0.1 means the
    profile is off by 10% of its average size. Robust where ``r`` passes near 0 (a per-step
    relative error would divide by it).

    Examples
    --------
    >>> round(profile_error([1.1, 2.2], [1.0, 2.0]), 12)
    0.1
    """
    e = check_array(estimate, "estimate")
    r = check_array(reference, "reference", shape=e.shape)
    scale = float(np.mean(np.abs(r)))
    if scale <= 0:
        raise ValueError("`reference` must not be all zeros")
    return float(np.mean(np.abs(e - r)) / scale)


def sigmoid_activations(t: ArrayLike, t_switch: float, width: float) -> FloatArray:
    """Activations ``(n_steps, 2)`` switching from the first to the second primitive.

    ``alpha_2 = 1 / (1 + exp(-(t - t_switch) / width))``, ``alpha_1 = 1 - alpha_2``; between
    ``t_switch - 4.4 width`` and ``t_switch + 4.4 width`` ``alpha_2`` goes from 1% to 99%.
    Evaluated stably (no overflow for ``|t - t_switch| >> width``).

    Examples
    --------
    >>> sigmoid_activations([0.0, 0.5, 1.0], 0.5, 0.05).round(4)
    array([[1. , 0. ],
           [0.5, 0.5],
           [0. , 1. ]])
    """
    tt = np.atleast_1d(check_array(t, "t", ndim=(0, 1)))
    ts = check_scalar(t_switch, "t_switch")
    w = check_scalar(width, "width", low=0.0, low_inclusive=False)
    x = (tt - ts) / w
    a2 = np.where(
        x >= 0, 1.0 / (1.0 + np.exp(-np.abs(x))), np.exp(-np.abs(x)) / (1.0 + np.exp(-np.abs(x)))
    )
    return np.stack([1.0 - a2, a2], axis=1)


def away_mask(t: ArrayLike, times: ArrayLike, window: float) -> NDArray[np.bool_]:
    """True at the times farther than ``window`` seconds from every one of ``times``.

    Examples
    --------
    >>> away_mask([0.0, 0.1, 0.2, 0.3], [0.1], 0.05).tolist()
    [True, False, True, True]
    """
    tt = np.atleast_1d(check_array(t, "t", ndim=(0, 1)))
    w = check_scalar(window, "window", low=0.0)
    centres = np.atleast_1d(check_array(np.asarray(times, dtype=float), "times", ndim=(0, 1)))
    return np.all(np.abs(tt[:, None] - centres[None, :]) > w, axis=1)


def commanded_controls(controller: FeedbackController, states: ArrayLike) -> FloatArray:
    """The noise-free part ``u_t = K_t y_t + k_t`` of the controls along rollouts.

    Parameters
    ----------
    controller : the controller that produced the rollouts.
    states : ``(n_rollouts, n_steps, 2D)`` closed-loop states.

    Returns
    -------
    (n_rollouts, n_steps - 1, D) the commanded accelerations (what the controller asks for,
    before the control noise), comparable with a DMP's ``DMPSimulation.controls``.

    Examples
    --------
    >>> import promp
    >>> p = promp.ProMP(basis=promp.GaussianBasis(5), weight_mean=np.zeros(5),
    ...                 weight_cov=np.eye(5), duration=1.0)
    >>> ctl = FeedbackController.from_trajectory(p.trajectory(np.linspace(0, 1, 51)))
    >>> commanded_controls(ctl, np.zeros((3, 51, 2))).shape
    (3, 50, 1)
    """
    y = check_array(states, "states", ndim=3)
    n, d = controller.n_steps, controller.n_dofs
    if y.shape[1:] != (n, 2 * d):
        raise ValueError(f"`states` must have shape (n_rollouts, {n}, {2 * d}), got {y.shape}")
    return np.einsum("tij,rtj->rti", controller.K[:-1], y[:, :-1]) + controller.k[None, :-1]


def expected_effort(controller: FeedbackController, mean: ArrayLike, cov: ArrayLike) -> FloatArray:
    """Exact expected squared commanded control per step, ``E |K_t y_t + k_t|^2``.

    ``= |K_t mu_t + k_t|^2 + tr(K_t Sigma_t K_t^T)`` for ``y_t ~ N(mu_t, Sigma_t)`` (e.g. the
    exact moments of :func:`promp.closed_loop_moments`).

    Parameters
    ----------
    controller : the controller.
    mean : (n_steps, 2D) state means; cov : (n_steps, 2D, 2D) state covariances.

    Returns
    -------
    (n_steps - 1,) the expected ``|u|^2`` (summed over DoFs) of the applied steps.

    Examples
    --------
    >>> import promp
    >>> t = np.linspace(0, 1, 101)
    >>> dmp = promp.DMP.fit(t, np.sin(np.pi * t)[:, None], n_basis=10)
    >>> ctl = dmp_controller(dmp, t)
    >>> m = promp.closed_loop_moments(ctl)
    >>> u = promp.simulate_dmp(dmp, t, 1).controls[0, :, 0]
    >>> bool(np.allclose(expected_effort(ctl, m.mean, m.cov), u**2))
    True
    """
    n = controller.n_steps
    s = 2 * controller.n_dofs
    mu = check_array(mean, "mean", shape=(n, s))
    sig = check_array(cov, "cov", shape=(n, s, s))
    k_mat = controller.K[:-1]
    u_mean = np.einsum("tij,tj->ti", k_mat, mu[:-1]) + controller.k[:-1]
    spread = np.einsum("tij,tjk,tik->t", k_mat, sig[:-1], k_mat)
    return np.sum(u_mean**2, axis=1) + spread


def dmp_controller(dmp: DMP, t: ArrayLike, *, control_noise: ArrayLike = 0.0) -> FeedbackController:
    """The DMP's policy written as a time-varying linear feedback law (for exact moments).

    The DMP's acceleration ``K_p (g_m(t) - q) + K_d (gd - qd) + f(t)`` is affine in the state,
    so it is a :class:`~promp.control.FeedbackController` with ``K_t = [-K_p I, -K_d I]`` and
    ``k_t = K_p g_m(t) + K_d gd + f(t)``; :func:`promp.closed_loop_moments` then gives the
    exact mean and covariance of :func:`promp.simulate_dmp`'s rollouts under the same control
    noise, free of Monte Carlo error.

    Parameters
    ----------
    dmp : DMP
    t : (n_steps,) uniform grid, the DMP's time.
    control_noise : scalar variance or (D, D) ``Sigma_u`` (as in :func:`promp.simulate_dmp`).

    Returns
    -------
    FeedbackController
        ``method="dmp"``; initial state ``[start, start_velocity]`` with zero covariance.

    Examples
    --------
    >>> import promp
    >>> t = np.linspace(0, 1, 101)
    >>> dmp = promp.DMP.fit(t, np.sin(np.pi * t)[:, None], n_basis=10)
    >>> m = promp.closed_loop_moments(dmp_controller(dmp, t))
    >>> bool(np.allclose(m.mean, dmp.rollout(t)))
    True
    """
    tt = check_times(t, "t")
    d = dmp.n_dofs
    noise = check_array(control_noise, "control_noise", ndim=(0, 1, 2))
    if np.ndim(control_noise) == 0 or noise.size == 1:
        su = float(noise.reshape(-1)[0]) * np.eye(d)
    elif noise.ndim == 1:
        su = np.diag(check_array(noise, "control_noise", shape=(d,)))
    else:
        su = check_array(noise, "control_noise", shape=(d, d))
    eye = np.eye(d)
    gain = np.concatenate([-dmp.stiffness * eye, -dmp.damping * eye], axis=1)
    goal_m = dmp.goal + np.outer(tt - dmp.duration, dmp.goal_velocity)
    ff = dmp.stiffness * goal_m + dmp.damping * dmp.goal_velocity + dmp.forcing(tt)
    n = tt.shape[0]
    y0 = np.concatenate([dmp.start, dmp.start_velocity])
    return FeedbackController(
        t=tt,
        K=np.broadcast_to(gain, (n, d, 2 * d)).copy(),
        k=ff,
        control_noise=np.broadcast_to(su, (n, d, d)).copy(),
        initial_mean=y0,
        initial_cov=np.zeros((2 * d, 2 * d)),
        method="dmp",
    )


def fmt(x: Any, digits: int = 3) -> str:
    """A number (or a list of numbers) as short text for tables and claims.

    Examples
    --------
    >>> fmt(0.000123456), fmt([1.5, [2.25, "a"]]), fmt(None), fmt(True)
    ('0.000123', '[1.5, [2.25, a]]', 'n/a', 'yes')
    """
    if x is None:
        return "n/a"
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if not isinstance(x, (float, np.floating)):
        return str(x)
    v = float(x)
    if not math.isfinite(v):
        return str(v)
    return f"{v:.{digits}g}"


def new_figure(nrows: int, ncols: int, *, figsize: tuple[float, float]) -> tuple[Any, Any]:
    """A matplotlib Figure and its axes grid, without pyplot's global state.

    Figures made this way are freed with the object (no ``plt.close`` needed) and render with
    the Agg backend on ``fig.savefig``.
    """
    try:
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError('the experiments need matplotlib: pip install "promp[plot]"') from None
    fig = Figure(figsize=figsize, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes
