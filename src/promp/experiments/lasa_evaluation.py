"""Leave-one-out evaluation of the learners on the LASA handwriting dataset.

For each shape (7 demonstrations, each with its own sampling step and duration) and each fold,
a ProMP is fitted to 6 demonstrations and scored on the 7th, the *held-out* one:

* **held-out log-likelihood** -- ``log N(vec(Y) | Psi mu_w, Psi Sigma_w Psi^T + sigma^2 I)``
  (:meth:`promp.ProMP.log_likelihood`, observation noise included), in nats for the whole
  demonstration and divided by its number of time steps. Positions are in millimetres, so the
  values depend on that unit (a change of unit by a factor ``c`` shifts the per-step value by
  ``-n_dofs * log(c)``).
* **RMSE of the prediction**, in mm: ``sqrt(mean_t ||y_hat(t) - y(t)||^2)`` over all time steps,
  ``|| . ||`` the Euclidean pen-position error. Three predictions: the model's mean (the
  reference), and the mean after conditioning on the held-out demonstration's start position
  ``y(0)`` (seed eq. 8-11) with a standard deviation equal to the model's observation noise, and
  exactly (std 0).

**Time mapping.** The held-out demonstration keeps its own duration, which differs from the
model's (the mean training duration; up to a factor 3.5 for ``Multi_Models_1``). Its times are
mapped linearly onto ``[0, model.duration]``, ``t' = (t - t_0) / (t_end - t_0) * duration``, the
same normalisation :meth:`promp.ProMP.fit` applies to every training demonstration. Scores are
densities of positions at those mapped times (no Jacobian for the change of time scale: the
positions themselves are not rescaled).

The two-stage estimate from 6 demonstrations has a weight covariance of rank at most 5, far
below ``n_weights = 2 * n_basis``. Its held-out log-likelihood still exists, because the
observation noise makes the marginal covariance full rank (the log-density uses an eigen-factor
of the singular weight covariance), but it is very low: the held-out demonstration must lie
within a 5-dimensional family of trajectories, up to the small estimated noise.
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import check_array, check_int, check_scalar, check_times
from promp.basis import GaussianBasis
from promp.datasets.lasa import lasa_names, load_lasa
from promp.gaussian import ConditioningError
from promp.learning import ConvergenceWarning
from promp.primitive import ProMP

__all__ = [
    "TIME_MAPPING",
    "HeldOutScore",
    "LasaEvaluation",
    "ShapeResult",
    "lasa_leave_one_out",
    "map_times",
    "score_held_out",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

TIME_MAPPING = "linear onto [0, model.duration], as ProMP.fit maps each training demonstration"
_METHODS = ("em", "two_stage")
_LABELS = {"em": "EM", "two_stage": "two-stage"}


def _ro(a: ArrayLike, dtype: Any = np.float64) -> NDArray[Any]:
    out = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def map_times(times: ArrayLike, duration: float) -> FloatArray:
    """Map a demonstration's times linearly onto ``[0, duration]``.

    Parameters
    ----------
    times : array_like, shape (n_steps,)
        Strictly increasing times in seconds (any start, at least 2 entries).
    duration : float
        The target duration in seconds, > 0 (a model's ``duration``).

    Returns
    -------
    ndarray, shape (n_steps,)
        ``(t - t[0]) / (t[-1] - t[0]) * duration``; the end points are exact.

    Raises
    ------
    ValueError
        For fewer than 2 times, times that do not increase, or a ``duration`` that is not > 0.

    Examples
    --------
    >>> map_times([1.0, 1.5, 3.0], 4.0)
    array([0., 1., 4.])
    """
    t = check_times(times, "times")
    if t.size < 2:
        raise ValueError(f"`times` needs at least 2 entries, got {t.size}")
    d = check_scalar(duration, "duration", low=0.0, low_inclusive=False)
    out = (t - t[0]) / (t[-1] - t[0]) * d
    out[-1] = d  # exact, so the end never falls outside [0, duration] by round-off
    return out


class HeldOutScore(NamedTuple):
    """Scores of one model on one held-out demonstration (see the module docstring).

    Conditioned values are NaN when conditioning was not asked for, or when an exact
    conditioning was inconsistent with the model's support.

    Parameters
    ----------
    log_likelihood : float
        Held-out log-likelihood of the whole demonstration (nats).
    n_steps : int
        Its number of time steps.
    rmse_mean : float
        RMSE of the model's mean, in the demonstration's units (mm for LASA).
    rmse_conditioned : float
        RMSE after conditioning on the start with ``std = observation_noise``.
    rmse_conditioned_exact : float
        RMSE after conditioning on the start exactly.
    start_error_mean : float
        Euclidean error of the mean at ``t = 0``.
    start_error_conditioned : float
        The same after conditioning with ``std = observation_noise``.
    start_error_conditioned_exact : float
        The same after exact conditioning.
    """

    log_likelihood: float
    n_steps: int
    rmse_mean: float
    rmse_conditioned: float
    rmse_conditioned_exact: float
    start_error_mean: float
    start_error_conditioned: float
    start_error_conditioned_exact: float

    @property
    def log_likelihood_per_step(self) -> float:
        """The log-likelihood per time step.

        Returns
        -------
        float
            ``log_likelihood / n_steps`` (nats per time step, all DoFs together).
        """
        return self.log_likelihood / self.n_steps


def _rmse(pred: FloatArray, y: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.sum((pred - y) ** 2, axis=1))))


def score_held_out(
    model: ProMP,
    positions: ArrayLike,
    times: ArrayLike,
    *,
    condition_on_start: bool = True,
) -> HeldOutScore:
    """Score a model on one demonstration it was not fitted to.

    Parameters
    ----------
    model : promp.ProMP
        Unbatched, with a positive ``observation_noise`` (e.g. from :meth:`ProMP.fit`).
    positions : array_like, shape (n_steps, n_dofs)
        The held-out demonstration.
    times : array_like, shape (n_steps,)
        Its own times; mapped onto ``[0, model.duration]`` (:func:`map_times`).
    condition_on_start : bool, default True
        Also predict after conditioning on ``positions[0]`` at ``t = 0``, with
        ``position_std = model.observation_noise`` and exactly.

    Returns
    -------
    HeldOutScore
        The log-likelihood, RMSEs and start errors.

    Raises
    ------
    TypeError
        If ``model`` is not a ProMP or ``condition_on_start`` not a bool.
    ValueError
        For a batched model, a model without positive observation noise, or positions and
        times of mismatched shapes.

    Examples
    --------
    >>> import numpy as np, promp
    >>> t = np.linspace(0, 1, 60)
    >>> demos = [np.stack([a * np.sin(np.pi * t), a * t], axis=1) for a in (0.9, 1.0, 1.1)]
    >>> model = promp.ProMP.fit(demos, promp.GaussianBasis(6), dt=t[1])
    >>> s = score_held_out(model, 1.05 * demos[1], 2 * t)  # slower: mapped onto [0, 1]
    >>> bool(s.start_error_conditioned_exact < 1e-9 < s.rmse_mean), bool(np.isfinite(s[0]))
    (True, True)
    """
    if not isinstance(model, ProMP):
        raise TypeError(f"`model` must be a ProMP, got {type(model).__name__}")
    if model.batch_shape:
        raise ValueError(f"`model` must be unbatched, got batch shape {model.batch_shape}")
    if model.observation_noise is None or np.any(model.observation_noise <= 0):
        raise ValueError("`model` needs a positive `observation_noise` for a log-likelihood")
    if not isinstance(condition_on_start, bool):
        raise TypeError(f"`condition_on_start` must be a bool, got {condition_on_start!r}")
    tm = map_times(times, float(model.duration))  # type: ignore[arg-type]
    y = check_array(positions, "positions", shape=(tm.size, model.n_dofs))
    ll = model.log_likelihood(y, tm)
    mean = model.mean_positions(tm)
    nan = float("nan")
    cond = [nan, nan]
    start = [nan, nan]
    if condition_on_start:
        stds: tuple[ArrayLike, ...] = (model.observation_noise, 0.0)
        for j, std in enumerate(stds):
            try:
                pred = model.condition(0.0, position=y[0], position_std=std).mean_positions(tm)
            except ConditioningError:  # exact start outside a singular model's support
                continue
            cond[j] = _rmse(pred, y)
            start[j] = float(np.linalg.norm(pred[0] - y[0]))
    return HeldOutScore(
        log_likelihood=float(ll),
        n_steps=int(tm.size),
        rmse_mean=_rmse(mean, y),
        rmse_conditioned=cond[0],
        rmse_conditioned_exact=cond[1],
        start_error_mean=float(np.linalg.norm(mean[0] - y[0])),
        start_error_conditioned=start[0],
        start_error_conditioned_exact=start[1],
    )


@dataclass(frozen=True)
class ShapeResult:
    """Leave-one-out scores of one learner on one shape, one entry per held-out demonstration.

    All arrays are read-only. The properties average over the held-out demonstrations.

    Parameters
    ----------
    name : str
        The shape.
    method : str
        The learner ("em" or "two_stage"; other labels for peers in ``benchmarks/``).
    log_likelihood : ndarray, shape (n_demos,)
        Held-out log-likelihood of each demonstration (nats).
    n_steps : ndarray, shape (n_demos,)
        Time steps of each demonstration.
    rmse_mean : ndarray, shape (n_demos,)
        RMSE of the mean (mm).
    rmse_conditioned : ndarray, shape (n_demos,)
        RMSE after conditioning on the start with ``std = observation_noise`` (mm).
    rmse_conditioned_exact : ndarray, shape (n_demos,)
        RMSE after exact conditioning on the start (mm).
    start_error_mean : ndarray, shape (n_demos,)
        Error of the mean at ``t = 0`` (mm).
    start_error_conditioned : ndarray, shape (n_demos,)
        The same after conditioning with ``std = observation_noise`` (mm).
    start_error_conditioned_exact : ndarray, shape (n_demos,)
        The same after exact conditioning (mm).
    observation_noise : ndarray, shape (n_demos, n_dofs)
        The fitted noise standard deviations.
    weight_cov_rank : ndarray, shape (n_demos,)
        Numerical rank of each fitted weight covariance (eigenvalues above ``1e-10`` times the
        largest).
    converged : ndarray, shape (n_demos,)
        Whether each fit met its tolerance (always True for two-stage).
    """

    name: str
    method: str
    log_likelihood: FloatArray
    n_steps: IntArray
    rmse_mean: FloatArray
    rmse_conditioned: FloatArray
    rmse_conditioned_exact: FloatArray
    start_error_mean: FloatArray
    start_error_conditioned: FloatArray
    start_error_conditioned_exact: FloatArray
    observation_noise: FloatArray
    weight_cov_rank: IntArray
    converged: NDArray[np.bool_]

    @classmethod
    def from_scores(
        cls,
        name: str,
        method: str,
        scores: Sequence[HeldOutScore],
        models: Sequence[ProMP],
    ) -> ShapeResult:
        """Collect per-fold scores and the fitted models' noise, rank and convergence.

        Parameters
        ----------
        name : str
            The shape.
        method : str
            The learner's label.
        scores : sequence of HeldOutScore
            One score per fold.
        models : sequence of promp.ProMP
            The model fitted in each fold, in the same order.

        Returns
        -------
        ShapeResult
            The scores as read-only arrays, one entry per fold.

        Raises
        ------
        ValueError
            If ``scores`` and ``models`` are empty or of different lengths.
        """
        if len(scores) != len(models) or not scores:
            raise ValueError("`scores` and `models` must be non-empty and of equal length")
        cols = {f: [getattr(s, f) for s in scores] for f in HeldOutScore._fields}
        noise = [m.observation_noise for m in models]
        return cls(
            name=name,
            method=method,
            log_likelihood=_ro(cols["log_likelihood"]),
            n_steps=_ro(cols["n_steps"], np.intp),
            rmse_mean=_ro(cols["rmse_mean"]),
            rmse_conditioned=_ro(cols["rmse_conditioned"]),
            rmse_conditioned_exact=_ro(cols["rmse_conditioned_exact"]),
            start_error_mean=_ro(cols["start_error_mean"]),
            start_error_conditioned=_ro(cols["start_error_conditioned"]),
            start_error_conditioned_exact=_ro(cols["start_error_conditioned_exact"]),
            observation_noise=_ro(np.stack(noise)),  # type: ignore[arg-type]
            weight_cov_rank=_ro([_rank(m.weight_cov) for m in models], np.intp),
            converged=_ro(
                [bool((m.fit_info or {}).get("converged", True)) for m in models], np.bool_
            ),
        )

    @property
    def n_demos(self) -> int:
        """Number of held-out demonstrations (folds).

        Returns
        -------
        int
            The length of every per-fold array.
        """
        return int(self.log_likelihood.shape[0])

    @property
    def mean_log_likelihood(self) -> float:
        """Mean held-out log-likelihood per demonstration.

        Returns
        -------
        float
            In nats.
        """
        return float(np.mean(self.log_likelihood))

    @property
    def mean_log_likelihood_per_step(self) -> float:
        """Mean over demonstrations of ``log_likelihood / n_steps``.

        Returns
        -------
        float
            In nats per time step.
        """
        return float(np.mean(self.log_likelihood / self.n_steps))

    @property
    def mean_rmse(self) -> float:
        """Mean RMSE of the unconditioned mean.

        Returns
        -------
        float
            In mm.
        """
        return float(np.mean(self.rmse_mean))

    @property
    def mean_rmse_conditioned(self) -> float:
        """Mean RMSE after conditioning on the start with ``std = observation_noise``.

        Returns
        -------
        float
            In mm (NaN without conditioning).
        """
        return float(np.mean(self.rmse_conditioned))

    @property
    def mean_rmse_conditioned_exact(self) -> float:
        """Mean RMSE after exact conditioning on the start.

        Returns
        -------
        float
            In mm (NaN without conditioning).
        """
        return float(np.mean(self.rmse_conditioned_exact))


def _rank(cov: FloatArray) -> int:
    ev = np.linalg.eigvalsh(cov)
    return int(np.count_nonzero(ev > 1e-10 * max(float(ev[-1]), 0.0)))


def _fmt(x: float, digits: int) -> str:
    if not math.isfinite(x):
        return "n/a"
    return f"{x:.{digits}f}"


@dataclass(frozen=True)
class LasaEvaluation:
    """Results of :func:`lasa_leave_one_out`: one :class:`ShapeResult` per shape and method.

    Parameters
    ----------
    names : tuple of str
        The shapes, in evaluation order.
    methods : tuple of str
        The learners.
    n_basis : int
        Basis functions per DoF (``n_weights = 2 * n_basis``).
    basis_width : float
        The Gaussian basis variance in phase units.
    condition_on_start : bool
        Whether the conditioned predictions were computed.
    results : tuple of ShapeResult
        ``len(names) * len(methods)`` results, shape-major.
    time_mapping : str, default TIME_MAPPING
        How held-out times were mapped onto the model (:data:`TIME_MAPPING`).
    """

    names: tuple[str, ...]
    methods: tuple[str, ...]
    n_basis: int
    basis_width: float
    condition_on_start: bool
    results: tuple[ShapeResult, ...]
    time_mapping: str = TIME_MAPPING

    def result(self, name: str, method: str) -> ShapeResult:
        """The result of ``method`` on shape ``name``.

        Parameters
        ----------
        name : str
            A shape of :attr:`names`.
        method : str
            A learner of :attr:`methods`.

        Returns
        -------
        ShapeResult
            Its leave-one-out scores.

        Raises
        ------
        KeyError
            If there is no such result.
        """
        for r in self.results:
            if r.name == name and r.method == method:
                return r
        raise KeyError(f"no result for shape {name!r} and method {method!r}")

    def to_markdown(self, *, digits: int = 2) -> str:
        """A markdown table: one row per shape, then the mean and median over shapes.

        Columns per method: mean held-out log-likelihood per time step (nats), and the mean
        RMSE (mm) of the unconditioned mean and of the start-conditioned predictions (std =
        observation noise, and exact).

        Parameters
        ----------
        digits : int, default 2
            Digits after the decimal point.

        Returns
        -------
        str
            The table, one line per row.
        """
        cols = [
            ("LL/step", "mean_log_likelihood_per_step"),
            ("RMSE mean", "mean_rmse"),
            ("RMSE start σ", "mean_rmse_conditioned"),
            ("RMSE start exact", "mean_rmse_conditioned_exact"),
        ]
        if not self.condition_on_start:
            cols = cols[:2]
        head = ["shape"] + [f"{_LABELS.get(m, m)} {c}" for m in self.methods for c, _ in cols]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        table = np.array(
            [
                [getattr(self.result(n, m), a) for m in self.methods for _, a in cols]
                for n in self.names
            ]
        )
        for n, row in zip(self.names, table, strict=True):
            lines.append("| " + " | ".join([n] + [_fmt(v, digits) for v in row]) + " |")
        with warnings.catch_warnings():  # all-NaN columns (failed runs) print as n/a
            warnings.simplefilter("ignore", RuntimeWarning)
            for label, agg in (("**mean**", np.nanmean), ("**median**", np.nanmedian)):
                vals = agg(table, axis=0)
                lines.append("| " + " | ".join([label] + [_fmt(v, digits) for v in vals]) + " |")
        return "\n".join(lines)


def _progress(items: list[str], show: bool) -> Iterable[str]:
    if not show:
        return items
    try:
        from tqdm import tqdm
    except ImportError:  # the optional extra promp[progress]; quietly go without a bar
        return items
    return tqdm(
        items, desc="LASA leave-one-out", unit="shape", file=sys.stderr, leave=False, disable=None
    )


def _check_names(names: Sequence[str] | None) -> tuple[str, ...]:
    if names is None:
        return lasa_names()
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise TypeError(f"`names` must be a sequence of shape names, got {type(names).__name__}")
    if not names:
        raise ValueError("`names` must not be empty")
    return tuple(names)


def _check_methods(methods: Sequence[str]) -> tuple[str, ...]:
    if isinstance(methods, str) or not isinstance(methods, Sequence):
        raise TypeError(f"`methods` must be a sequence of str, got {type(methods).__name__}")
    out = tuple(methods)
    bad = [m for m in out if m not in _METHODS]
    if not out or bad or len(set(out)) != len(out):
        raise ValueError(f"`methods` must be distinct entries of {_METHODS}, got {out}")
    return out


def lasa_leave_one_out(
    names: Sequence[str] | None = None,
    *,
    n_basis: int = 25,
    basis_width: float | None = None,
    methods: Sequence[str] = ("em", "two_stage"),
    condition_on_start: bool = True,
    progress: bool = False,
) -> LasaEvaluation:
    """Leave-one-out over the 7 demonstrations of each LASA shape, for each learner.

    Each fold fits ``ProMP.fit(6 demos, GaussianBasis(n_basis), times=..., method=...)`` with
    the learner's defaults and scores the held-out demonstration with :func:`score_held_out`
    (held-out log-likelihood, RMSE of the mean and of start-conditioned predictions). The
    held-out times are mapped onto ``[0, model.duration]`` (:data:`TIME_MAPPING`).

    Parameters
    ----------
    names : sequence of str, optional
        LASA shapes (see :func:`promp.datasets.lasa_names`); default all 30.
    n_basis : int, default 25
        Gaussian basis functions per DoF (>= 2); 50 weights, against 6 training
        demonstrations. On LASA, between 15 and 30 the held-out RMSE of the mean
        changes by < 0.002 mm per shape and the start-conditioned RMSEs, averaged over the 30
        shapes, by < 0.07 mm; the held-out log-likelihood keeps rising over that range (the
        estimated noise falls as the basis resolves more detail), so it singles out no size.
    basis_width : float, optional
        The basis variance in phase units; default the squared centre spacing
        (:class:`promp.GaussianBasis`).
    methods : sequence of str, default ("em", "two_stage")
        Learners, distinct entries of ``("em", "two_stage")``.
    condition_on_start : bool, default True
        Also compute the start-conditioned predictions.
    progress : bool, default False
        A progress bar over shapes on stderr (needs the optional ``tqdm``).

    Returns
    -------
    LasaEvaluation
        One :class:`ShapeResult` per shape and method.

    Raises
    ------
    TypeError, ValueError
        For bad arguments or unknown shape names.
    promp.datasets.lasa.LasaNotInstalledError
        If the LASA data (``pip install "promp[lasa]"``) are not installed.

    Examples
    --------
    >>> ev = lasa_leave_one_out(["Line"], n_basis=10, methods=("em",))
    >>> r = ev.result("Line", "em")
    >>> r.n_demos, bool(np.all(np.isfinite(r.log_likelihood)))
    (7, True)
    >>> bool(r.start_error_conditioned_exact.max() < 1e-6)
    True
    """
    shapes = _check_names(names)
    k = check_int(n_basis, "n_basis", low=2)
    basis = GaussianBasis(k, width=basis_width)
    meths = _check_methods(methods)
    if not isinstance(condition_on_start, bool):
        raise TypeError(f"`condition_on_start` must be a bool, got {condition_on_start!r}")
    if not isinstance(progress, bool):
        raise TypeError(f"`progress` must be a bool, got {progress!r}")
    loaded = [load_lasa(n) for n in shapes]  # fails fast on a bad name, before any fit
    canonical = [s.name for s in loaded]
    if len(set(canonical)) != len(canonical):
        raise ValueError(f"`names` must be distinct shapes, got {list(shapes)}")
    results: list[ShapeResult] = []
    by_name = {s.name: s for s in loaded}
    for name in _progress(canonical, progress):
        shape = by_name[name]
        idx = np.arange(shape.n_demos)
        for method in meths:
            scores, models = [], []
            for held in idx:  # one fit per fold: the folds are different models
                train = idx[idx != held]
                with warnings.catch_warnings():
                    # recorded per fold in ShapeResult.converged instead of warned 7 times
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    model = ProMP.fit(
                        [shape.positions[i] for i in train],
                        basis,
                        times=[shape.times[i] for i in train],
                        method=method,
                    )
                scores.append(
                    score_held_out(
                        model,
                        shape.positions[held],
                        shape.times[held],
                        condition_on_start=condition_on_start,
                    )
                )
                models.append(model)
            results.append(ShapeResult.from_scores(shape.name, method, scores, models))
    return LasaEvaluation(
        names=tuple(canonical),
        methods=meths,
        n_basis=k,
        basis_width=float(basis.width),  # type: ignore[arg-type]
        condition_on_start=condition_on_start,
        results=tuple(results),
    )
