"""What :meth:`promp.ProMP.fit` does around the learners: demo preparation and the fit's record.

:func:`prepare_demos` validates the demonstrations, maps each onto the phase ``z`` by its own
time span (or a period, or explicit phases), groups the demos that share a phase grid and
warns (:class:`promp.PlausibilityWarning`) about inputs that are valid but probably not meant.

``FitInfo`` is a frozen value kept on the fitted primitive (``ProMP.fit_info``) and in its
model file. Besides the learner's report (method, iterations, convergence, likelihood history,
noise estimate, prior) it holds the demonstrations' duration distribution: each demo's duration
in seconds and the maximum-likelihood log-normal fit to them, the prior of a phase-speed
estimate.
"""

from __future__ import annotations

import math
import numbers
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import (
    PlausibilityWarning,
    check_array,
    check_scalar,
    check_sequence,
    check_times,
)
from .basis import Basis
from .demonstrations import Demonstrations
from .learning import EMPrior, FitResult

FloatArray = NDArray[np.float64]

DURATION_LOG_STD_FLOOR = 0.05
"""Lower bound of ``FitInfo.duration_log_std``: about 5 % relative spread of the durations.

One demonstration, or demonstrations of equal duration, have a maximum-likelihood log-std of 0,
which as a prior would rule out any other speed; the floor keeps the distribution usable."""

_LEARNERS = {"em": "EM with a prior", "two_stage": "two-stage estimate"}


def duration_distribution(durations: ArrayLike) -> tuple[float, float]:
    """Maximum-likelihood log-normal fit to positive durations, with a floor on the spread.

    Parameters
    ----------
    durations : array_like, shape (n_demos,)
        Durations in seconds, each > 0.

    Returns
    -------
    log_mean : float
        Mean of ``log(durations)``.
    log_std : float
        Standard deviation (ddof=0, the ML estimate) of ``log(durations)``, at least
        :data:`DURATION_LOG_STD_FLOOR`.

    Raises
    ------
    ValueError
        No durations, or a duration that is not finite and > 0.

    Examples
    --------
    >>> from promp.fitting import duration_distribution
    >>> m, s = duration_distribution([1.0, 1.0])
    >>> float(m), float(s)
    (0.0, 0.05)
    """
    d = np.asarray(durations, dtype=float).reshape(-1)
    if d.size == 0 or not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise ValueError(f"`durations` must be finite and > 0 (at least one), got {d.tolist()}")
    logs = np.log(d)
    return float(logs.mean()), max(float(logs.std()), DURATION_LOG_STD_FLOOR)


def _real(x: Any, name: str, *, finite: bool = True) -> float:
    if isinstance(x, bool) or not isinstance(x, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"`fit_info.{name}` must be a real number, got {type(x).__name__}")
    v = float(x)
    if finite and not math.isfinite(v):
        raise ValueError(f"`fit_info.{name}` must be finite, got {v}")
    return v


def _count(x: Any, name: str) -> int:
    if isinstance(x, bool) or not isinstance(x, (numbers.Integral, np.integer)):
        raise TypeError(f"`fit_info.{name}` must be an integer, got {type(x).__name__}")
    if int(x) < 0:
        raise ValueError(f"`fit_info.{name}` must be >= 0, got {int(x)}")
    return int(x)


def _reals(x: Any, name: str, *, finite: bool) -> tuple[float, ...]:
    if isinstance(x, np.ndarray):
        x = x.reshape(-1).tolist()
    if isinstance(x, (str, bytes)) or not isinstance(x, Sequence):
        raise TypeError(f"`fit_info.{name}` must be a sequence of numbers, got {type(x).__name__}")
    return tuple(_real(v, f"{name}[{i}]", finite=finite) for i, v in enumerate(x))


@dataclass(frozen=True)
class FitInfo:
    """How a primitive was learned: the record of :meth:`promp.ProMP.fit`.

    Every field is optional (``None`` or empty) so that model files written by other versions,
    with fewer entries, still load. Entries of a file's ``fit_info`` that are none of these
    fields are kept, inert, in ``extra``.

    Parameters
    ----------
    method : str, optional
        The learner: ``"em"`` or ``"two_stage"``.
    n_demos : int, optional
        Number of demonstrations.
    n_iter : int, optional
        EM iterations run (0 for the two-stage estimate).
    converged : bool, optional
        Whether EM met its tolerance (always true for the two-stage estimate).
    log_likelihood_history : tuple of float
        Marginal log-likelihood of the data at each EM iteration's parameters.
    log_posterior_history : tuple of float
        The objective EM increases (log-likelihood plus log-prior), per iteration.
    noise_std : tuple of float, optional
        Estimated observation-noise standard deviation per DoF.
    prior : EMPrior, optional
        The prior EM used (``None`` for the two-stage estimate).
    durations : tuple of float
        Each demonstration's duration in seconds (its time span; the period for a periodic fit
        with ``period``); empty when the demos were given as explicit phases.
    duration_log_mean : float, optional
        Mean of the log-durations (the log-normal's ``mu``; ``exp`` of it is the median).
    duration_log_std : float, optional
        ML standard deviation of the log-durations, at least
        :data:`promp.fitting.DURATION_LOG_STD_FLOOR`.
    extra : mapping
        Other entries found in a model file, as plain data.

    Raises
    ------
    TypeError, ValueError
        A field of the wrong kind or out of range (the message names it).

    Examples
    --------
    >>> import numpy as np, promp
    >>> t = np.linspace(0, 1, 40)
    >>> demos = [np.sin(np.pi * t)[:, None] * a for a in (0.9, 1.0, 1.1)]
    >>> info = promp.ProMP.fit(demos, promp.GaussianBasis(5), dt=t[1]).fit_info
    >>> info.method, info.n_demos, info.converged, info.durations
    ('em', 3, True, (1.0, 1.0, 1.0))
    >>> print(info)  # doctest: +ELLIPSIS
    learner         em (EM with a prior), 3 demonstrations
    iterations      ... (converged)
    ...
    """

    method: str | None = None
    n_demos: int | None = None
    n_iter: int | None = None
    converged: bool | None = None
    log_likelihood_history: tuple[float, ...] = ()
    log_posterior_history: tuple[float, ...] = ()
    noise_std: tuple[float, ...] | None = None
    prior: EMPrior | None = None
    durations: tuple[float, ...] = ()
    duration_log_mean: float | None = None
    duration_log_std: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        if self.method is not None and not isinstance(self.method, str):
            raise TypeError(f"`fit_info.method` must be a string, got {type(self.method).__name__}")
        for name in ("n_demos", "n_iter"):
            if getattr(self, name) is not None:
                put(name, _count(getattr(self, name), name))
        if self.converged is not None:
            if not isinstance(self.converged, (bool, np.bool_)):
                raise TypeError(
                    f"`fit_info.converged` must be a bool, got {type(self.converged).__name__}"
                )
            put("converged", bool(self.converged))
        for name in ("log_likelihood_history", "log_posterior_history"):
            put(name, _reals(getattr(self, name), name, finite=False))
        if self.noise_std is not None:
            noise = _reals(self.noise_std, "noise_std", finite=True)
            if any(v < 0 for v in noise):
                raise ValueError(f"`fit_info.noise_std` must be >= 0, got {list(noise)}")
            put("noise_std", noise)
        if self.prior is not None and not isinstance(self.prior, EMPrior):
            put("prior", EMPrior.from_dict(self.prior))
        durations = _reals(self.durations, "durations", finite=True)
        if any(v <= 0 for v in durations):
            raise ValueError(f"`fit_info.durations` must be > 0, got {list(durations)}")
        put("durations", durations)
        for name in ("duration_log_mean", "duration_log_std"):
            if getattr(self, name) is not None:
                put(name, _real(getattr(self, name), name))
        if self.duration_log_std is not None and self.duration_log_std <= 0:
            raise ValueError(
                f"`fit_info.duration_log_std` must be > 0, got {self.duration_log_std}"
            )
        if not isinstance(self.extra, Mapping):
            raise TypeError(f"`fit_info.extra` must be a mapping, got {type(self.extra).__name__}")
        clash = sorted(set(self.extra) & (_DATA_FIELDS | {"log_likelihood"}))
        if clash:
            raise ValueError(f"`fit_info.extra` must not hold the fields {clash}")
        put("extra", MappingProxyType({str(k): v for k, v in self.extra.items()}))

    @property
    def log_likelihood(self) -> float | None:
        """The last entry of ``log_likelihood_history`` (None when empty).

        Returns
        -------
        float or None
            The marginal log-likelihood of the data under the returned parameters when EM
            converged.
        """
        return self.log_likelihood_history[-1] if self.log_likelihood_history else None

    @classmethod
    def from_durations(cls, durations: ArrayLike, **kwargs: Any) -> FitInfo:
        """A record whose duration fields are computed from ``durations``.

        Parameters
        ----------
        durations : array_like, shape (n_demos,)
            Each demonstration's duration in seconds, > 0.
        **kwargs
            The other fields.

        Returns
        -------
        FitInfo
            With ``durations``, ``duration_log_mean`` and ``duration_log_std`` filled in.

        Examples
        --------
        >>> from promp import FitInfo
        >>> info = FitInfo.from_durations([1.0, 2.0], method="em")
        >>> round(info.duration_log_mean, 4), round(info.duration_log_std, 4)
        (0.3466, 0.3466)
        """
        mu, sd = duration_distribution(durations)
        d = tuple(float(v) for v in np.asarray(durations, dtype=float).reshape(-1))
        return cls(durations=d, duration_log_mean=mu, duration_log_std=sd, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the model file (arrays, lists and builtins).

        Returns
        -------
        dict
            Every field (``prior`` as its own dict, tuples as lists), the derived
            ``log_likelihood``, and the entries of ``extra``.
        """
        out: dict[str, Any] = dict(self.extra)
        for f in fields(FitInfo):
            if f.name == "extra":
                continue
            v = getattr(self, f.name)
            if isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, EMPrior):
                v = v.to_dict()
            out[f.name] = v
        out["log_likelihood"] = self.log_likelihood
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FitInfo:
        """Read the ``fit_info`` of a model file, of this or an earlier version.

        Parameters
        ----------
        d : mapping
            As written by :meth:`to_dict`, or the untyped dict of earlier versions (``method``,
            ``n_demos``, ``n_iter``, ``converged``, ``log_likelihood``,
            ``log_likelihood_history``). Unknown entries go to ``extra``.

        Returns
        -------
        FitInfo
            The validated record.

        Raises
        ------
        TypeError
            ``d`` not a mapping, or a known entry of the wrong kind.
        ValueError
            A known entry out of range.
        """
        if not isinstance(d, Mapping):
            raise TypeError(f"`fit_info` must be a mapping, got {type(d).__name__}")
        known = {k: v for k, v in d.items() if k in _DATA_FIELDS}
        extra = {k: v for k, v in d.items() if k not in _DATA_FIELDS and k != "log_likelihood"}
        info = cls(**known, extra=extra)
        # `log_likelihood` is derived from the history; kept only if it says something else
        ll = d.get("log_likelihood", info.log_likelihood)
        if not _same_number(ll, info.log_likelihood):
            info = replace(info, extra={**extra, "log_likelihood_recorded": ll})
        return info

    def rows(self, dof_names: Sequence[str] | None = None) -> list[tuple[str, str]]:
        """The record as ``(label, text)`` rows, as ``promp info`` prints them.

        Parameters
        ----------
        dof_names : sequence of str, optional
            Names for the noise entries (default ``q0``, ``q1``, ...).

        Returns
        -------
        list of tuple of str
            One ``(label, text)`` pair per line.
        """
        rows: list[tuple[str, str]] = []
        learner = "unknown" if self.method is None else self.method
        if self.method in _LEARNERS:
            learner += f" ({_LEARNERS[self.method]})"
        if self.n_demos is not None:
            learner += f", {self.n_demos} demonstration{'s' if self.n_demos != 1 else ''}"
        rows.append(("learner", learner))
        if self.n_iter is not None:
            conv = self.converged
            rows.append(
                (
                    "iterations",
                    f"{self.n_iter}"
                    + ("" if conv is None else " (converged)" if conv else " (not converged)"),
                )
            )
        if self.log_likelihood is not None:
            rows.append(("log-likelihood", f"{self.log_likelihood:.6g}"))
        if self.noise_std is not None:
            names = list(dof_names or ()) or [f"q{i}" for i in range(len(self.noise_std))]
            if len(names) != len(self.noise_std):
                names = [f"q{i}" for i in range(len(self.noise_std))]
            rows.append(
                (
                    "noise std",
                    ", ".join(f"{n} {s:.4g}" for n, s in zip(names, self.noise_std, strict=True)),
                )
            )
        if self.prior is not None:
            p = self.prior
            text = f"strength {p.strength:g}, " + (
                "explicit covariance" if p.cov is not None else f"scale {p.scale:g}"
            )
            if p.mean_strength > 0:
                text += f", mean strength {p.mean_strength:g}"
            text += f", noise strength {p.noise_strength:g}, noise floor {p.noise_floor:g}"
            rows.append(("prior", text))
        if self.durations:
            rows.append(
                (
                    "durations",
                    f"{min(self.durations):.4g} .. {max(self.durations):.4g} s",
                )
            )
        if self.duration_log_mean is not None and self.duration_log_std is not None:
            rows.append(
                (
                    "duration model",
                    f"log-normal, median {math.exp(self.duration_log_mean):.4g} s, "
                    f"log-std {self.duration_log_std:.3g}",
                )
            )
        for k, v in self.extra.items():
            text = " ".join(repr(v).split())
            rows.append((k, text if len(text) <= 60 else text[:57] + "..."))
        return rows

    def __str__(self) -> str:
        rows = self.rows()
        width = max(len(k) for k, _ in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


_DATA_FIELDS = frozenset(f.name for f in fields(FitInfo)) - {"extra"}


def _same_number(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return False
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def check_fit_info(info: Any) -> FitInfo | None:
    """``ProMP.fit_info`` from what was given: a FitInfo, a mapping (a model file's), or None.

    Parameters
    ----------
    info : FitInfo or mapping or None
        The record, or its dict form.

    Returns
    -------
    FitInfo or None
        The record.

    Raises
    ------
    TypeError
        Anything else.
    """
    if info is None or isinstance(info, FitInfo):
        return info
    if isinstance(info, Mapping):
        return FitInfo.from_dict(info)
    raise TypeError(f"`fit_info` must be a FitInfo, a mapping or None, got {type(info).__name__}")


def resolve_prior(
    prior: EMPrior | None,
    prior_strength: float | None,
    prior_scale: float | None,
    method: str,
    n_weights: int,
) -> EMPrior | None:
    """The prior of :meth:`promp.ProMP.fit`: ``prior``, or one built from the two shortcuts.

    Parameters
    ----------
    prior : EMPrior or None
        The full prior.
    prior_strength, prior_scale : float or None
        Shortcuts for ``EMPrior(strength=..., scale=...)``; not together with ``prior``.
    method : str
        ``"em"`` or ``"two_stage"`` (which takes no prior).
    n_weights : int
        The primitive's weights, the size ``prior.cov`` and ``prior.mean`` must have.

    Returns
    -------
    EMPrior or None
        The prior EM uses (None for the two-stage estimate).

    Raises
    ------
    ValueError
        ``prior`` together with a shortcut, any prior with ``method="two_stage"``, shortcuts out
        of range, or a ``prior`` of another size.
    TypeError
        ``prior`` not an EMPrior.
    """
    pairs = (("prior_strength", prior_strength), ("prior_scale", prior_scale))
    given = [name for name, value in pairs if value is not None]
    if prior is not None and not isinstance(prior, EMPrior):
        raise TypeError(f"`prior` must be a promp.EMPrior, got {type(prior).__name__}")
    if method != "em":
        if prior is not None or given:
            what = "`prior`" if prior is not None else f"`{given[0]}`"
            raise ValueError(f"{what} is a setting of method='em', not {method!r}")
        return None
    if prior is not None:
        if given:
            raise ValueError(f"give `prior` or `{given[0]}`, not both (EMPrior holds it)")
        prior.check_size(n_weights)
        return prior
    strength = 1.0 if prior_strength is None else prior_strength
    scale = None if prior_scale is None else prior_scale
    strength = check_scalar(strength, "prior_strength", low=0.0, low_inclusive=False)
    if scale is not None:
        scale = check_scalar(scale, "prior_scale", low=0.0, low_inclusive=False)
    return EMPrior(strength=strength, scale=scale)


@dataclass(frozen=True)
class PreparedDemos:
    """Validated demonstrations on their phase grids.

    Parameters
    ----------
    positions : tuple of ndarray
        ``(n_steps_i, n_dofs)`` float64 copies of the demos.
    grid_phases : tuple of ndarray
        The distinct phase grids ``z``.
    group : ndarray of int, shape (n_demos,)
        The grid of each demo.
    duration : float
        The nominal duration: the mean demo duration (the period for a periodic fit, 1.0 for
        explicit phases).
    durations : ndarray, shape (n_demos,), or None
        Each demo's duration in seconds (the period for a periodic fit); None for explicit
        phases.
    """

    positions: tuple[FloatArray, ...]
    grid_phases: tuple[FloatArray, ...]
    group: NDArray[np.intp]
    duration: float
    durations: FloatArray | None

    @property
    def n_demos(self) -> int:
        """Number of demonstrations."""
        return len(self.positions)

    @property
    def n_dofs(self) -> int:
        """Degrees of freedom."""
        return int(self.positions[0].shape[1])


def unpack_demonstrations(
    demos: Any,
    times: Sequence[ArrayLike] | None,
    dt: float | None,
    phases: Sequence[ArrayLike] | None,
    dof_names: Sequence[str] | None,
) -> tuple[Any, Sequence[ArrayLike] | None, Sequence[str] | None]:
    """The fits' ``demos``: a :class:`promp.Demonstrations` (e.g. from
    :func:`promp.read_demos`) gives its positions, and its times and DoF names where the caller
    gave none; any other value passes through unchanged.

    Parameters
    ----------
    demos : Demonstrations or sequence of array_like or array_like
        What the caller passed as ``demos``.
    times : sequence of array_like or None
        The caller's ``times``.
    dt : float or None
        The caller's ``dt``.
    phases : sequence of array_like or None
        The caller's ``phases`` (None for the fits without explicit phases).
    dof_names : sequence of str or None
        The caller's ``dof_names``.

    Returns
    -------
    tuple
        ``(demos, times, dof_names)`` to validate as usual.

    Raises
    ------
    ValueError
        A Demonstrations without times, and neither ``times`` nor ``dt`` (nor ``phases``)
        given.
    """
    if not isinstance(demos, Demonstrations):
        return demos, times, dof_names
    if times is None and dt is None and phases is None:
        if demos.times is None:
            raise ValueError(
                "`demos` (a Demonstrations) has no times (its files have no time column); give "
                "`dt` or `times`"
            )
        times = demos.times
    return demos.positions, times, demos.dof_names if dof_names is None else dof_names


def prepare_demos(
    demos: Sequence[ArrayLike],
    basis: Basis,
    *,
    times: Sequence[ArrayLike] | None = None,
    dt: float | None = None,
    phases: Sequence[ArrayLike] | None = None,
    period: float | None = None,
) -> PreparedDemos:
    """Validate demonstrations and map them onto phase grids, as :meth:`promp.ProMP.fit` does.

    Parameters
    ----------
    demos : sequence of array_like
        ``(n_steps_i, n_dofs)`` arrays, or one ``(n_demos, n_steps, n_dofs)`` array.
    basis : GaussianBasis or VonMisesBasis
        The basis (a periodic one allows ``period`` and phases beyond 1).
    times : sequence of array_like, optional
        One strictly increasing time array per demo (any start).
    dt : float, optional
        A common sampling period in seconds (instead of ``times``).
    phases : sequence of array_like, optional
        Explicit phases per demo; overrides ``times`` and ``dt``.
    period : float, optional
        For a periodic basis: the phase is ``(t - t_0) / period``.

    Returns
    -------
    PreparedDemos
        The demos, their distinct phase grids and durations.

    Raises
    ------
    ValueError, TypeError
        Empty or non-finite demos, mismatched DoFs or lengths, non-increasing times, neither
        or both of ``times`` and ``dt``, phases outside [0, 1] for a stroke basis.

    Warns
    -----
    PlausibilityWarning
        A demo with fewer time steps than DoFs (probably transposed), or more basis functions
        than the shortest demo has samples.
    """
    ys = [
        check_array(y, f"demos[{i}]", ndim=2) for i, y in enumerate(check_sequence(demos, "demos"))
    ]
    n_dofs = ys[0].shape[1]
    for i, y in enumerate(ys):
        if y.shape[1] != n_dofs:
            raise ValueError(f"`demos[{i}]` has {y.shape[1]} DoFs, expected {n_dofs} like demos[0]")
    n = len(ys)
    durations: FloatArray | None
    if phases is not None:
        zs = [
            check_times(z, f"phases[{i}]") for i, z in enumerate(check_sequence(phases, "phases"))
        ]
        if len(zs) != n:
            raise ValueError(f"`phases` must have {n} arrays (one per demo), got {len(zs)}")
        durations, duration = None, 1.0
    else:
        if (times is None) == (dt is None):
            raise ValueError("give exactly one of `times` (one array per demo) or `dt`")
        if dt is not None:
            step = check_scalar(dt, "dt", low=0.0, low_inclusive=False)
            ts = [np.arange(y.shape[0]) * step for y in ys]
        else:
            tl = check_sequence(times, "times")
            if len(tl) != n:
                raise ValueError(f"`times` must have {n} arrays (one per demo), got {len(tl)}")
            ts = [check_times(t, f"times[{i}]") for i, t in enumerate(tl)]
        for i, (t, y) in enumerate(zip(ts, ys, strict=True)):
            if t.shape[0] != y.shape[0]:
                raise ValueError(
                    f"`times[{i}]` has {t.shape[0]} entries but `demos[{i}]` has {y.shape[0]} steps"
                )
            if t.shape[0] < 2:
                raise ValueError(f"`demos[{i}]` needs at least 2 steps, got {t.shape[0]}")
        spans = np.array([t[-1] - t[0] for t in ts])
        if period is not None:
            per = check_scalar(period, "period", low=0.0, low_inclusive=False)
            if not basis.periodic:
                raise ValueError("`period` needs a periodic basis (VonMisesBasis)")
            zs = [(t - t[0]) / per for t in ts]
            durations, duration = np.full(n, per), float(per)
        else:
            zs = [(t - t[0]) / (t[-1] - t[0]) for t in ts]
            durations, duration = spans, float(np.mean(spans))
    for i, (z, y) in enumerate(zip(zs, ys, strict=True)):
        if z.shape[0] != y.shape[0]:
            raise ValueError(f"`phases[{i}]` has {z.shape[0]} entries, demo has {y.shape[0]}")
    if not basis.periodic:
        for i, z in enumerate(zs):
            if z[0] < -1e-9 or z[-1] > 1 + 1e-9:
                raise ValueError(f"`phases[{i}]` must lie in [0, 1] for a stroke basis")
    _warn_implausible(ys, basis.n_basis)
    # group demos that share a phase grid: they share P^T P
    keys: dict[bytes, int] = {}
    group = np.empty(n, dtype=np.intp)
    grid_phases: list[FloatArray] = []
    for i, z in enumerate(zs):
        # grids equal up to round-off (same length, other dt) share one basis matrix
        key = np.round(z, 12).tobytes()
        if key not in keys:
            keys[key] = len(grid_phases)
            grid_phases.append(z)
        group[i] = keys[key]
    return PreparedDemos(tuple(ys), tuple(grid_phases), group, duration, durations)


def _warn_implausible(ys: Sequence[FloatArray], n_basis: int) -> None:
    n_dofs = ys[0].shape[1]
    short = [i for i, y in enumerate(ys) if y.shape[0] < n_dofs]
    if short:
        i = short[0]
        warnings.warn(
            f"`demos[{i}]` has {ys[i].shape[0]} time steps but {n_dofs} DoFs"
            + (f" ({len(short)} demos like it)" if len(short) > 1 else "")
            + "; demos are (n_steps, n_dofs): is it transposed?",
            PlausibilityWarning,
            stacklevel=4,
        )
    shortest = min(y.shape[0] for y in ys)
    if n_basis > shortest:
        warnings.warn(
            f"`n_basis`={n_basis} is larger than the shortest demonstration's {shortest} "
            "samples; the weights are then fixed by the prior, not the data (use fewer basis "
            "functions)",
            PlausibilityWarning,
            stacklevel=4,
        )


def fit_info_from(result: FitResult, prepared: PreparedDemos, prior: EMPrior | None) -> FitInfo:
    """The :class:`FitInfo` of a learner's result on prepared demos.

    Parameters
    ----------
    result : FitResult
        What the learner returned.
    prepared : PreparedDemos
        The demos it learned from.
    prior : EMPrior or None
        The prior EM used.

    Returns
    -------
    FitInfo
        The record, with the demos' duration distribution when their durations are known.
    """
    kw: dict[str, Any] = dict(
        method=result.method,
        n_demos=prepared.n_demos,
        n_iter=result.n_iter,
        converged=result.converged,
        log_likelihood_history=tuple(result.log_likelihood.tolist()),
        log_posterior_history=tuple(result.log_posterior.tolist()),
        noise_std=tuple(np.sqrt(result.noise_var).tolist()),
        prior=prior,
    )
    if prepared.durations is None:
        return FitInfo(**kw)
    return FitInfo.from_durations(prepared.durations, **kw)
