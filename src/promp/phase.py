"""Phase variables ``z(t)`` (seed Section II-C).

A phase maps time ``t`` (seconds) monotonically onto ``z``, with ``z(0) = 0`` and
``z(duration) = 1``. Basis functions depend on ``z``, so velocities and accelerations follow by
the chain rule:

    dpsi/dt   = psi'(z) dz/dt
    d2psi/dt2 = psi''(z) (dz/dt)^2 + psi'(z) d2z/dt2

Outside ``[0, duration]`` a phase continues periodically in the sense ``z(t + T) = z(t) + 1``
(only periodic bases may be evaluated there).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._lazy import lazy_module
from ._validation import check_array, check_increasing, check_int, check_scalar

_interpolate = lazy_module("scipy.interpolate")  # imported on first use: start-up time

FloatArray = NDArray[np.float64]


def _t(t: ArrayLike) -> FloatArray:
    return np.atleast_1d(check_array(t, "t", ndim=(0, 1)))


@dataclass(frozen=True)
class LinearPhase:
    """Constant-speed phase ``z = t / duration``.

    Parameters
    ----------
    duration : float
        Duration in seconds, > 0.

    Examples
    --------
    >>> LinearPhase(2.0).z([0.0, 1.0, 2.0])
    array([0. , 0.5, 1. ])
    """

    duration: float

    def __post_init__(self) -> None:
        d = check_scalar(self.duration, "duration", low=0.0, low_inclusive=False)
        object.__setattr__(self, "duration", d)

    def z(self, t: ArrayLike) -> FloatArray:
        return _t(t) / self.duration

    def dz(self, t: ArrayLike) -> FloatArray:
        return np.full(_t(t).shape, 1.0 / self.duration)

    def ddz(self, t: ArrayLike) -> FloatArray:
        return np.zeros(_t(t).shape)

    def retimed(self, duration: float) -> LinearPhase:
        """The same phase executed over ``duration`` seconds.

        Parameters
        ----------
        duration : float
            The new duration in seconds, > 0.

        Returns
        -------
        LinearPhase
            The retimed phase.
        """
        return LinearPhase(duration)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "linear", "duration": self.duration}


@dataclass(frozen=True, eq=False)
class SpeedProfilePhase:
    """A phase with a time-varying, strictly positive speed profile.

    ``dz/dt`` is a shape-preserving (PCHIP, so it stays positive) interpolation of the given
    speed samples, normalised so that ``z(duration) = 1``. ``d2z/dt2`` is its analytic derivative.

    Parameters
    ----------
    times : array_like
        Shape ``(n,)``: strictly increasing sample times, starting at 0; the last is the
        duration.
    speeds : array_like
        Shape ``(n,)``: relative phase speeds > 0 (any scale; only the profile matters).

    Examples
    --------
    >>> import numpy as np
    >>> ph = SpeedProfilePhase([0.0, 0.5, 1.0], [1.0, 2.0, 1.0])
    >>> float(ph.z(1.0)[0]), bool(ph.dz(0.5)[0] > ph.dz(0.0)[0])
    (1.0, True)
    """

    times: FloatArray
    speeds: FloatArray
    _speed: Any = field(init=False, repr=False, compare=False)
    _integral: Any = field(init=False, repr=False, compare=False)
    _total: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = check_increasing(check_array(self.times, "times", ndim=1), "times")
        s = check_array(self.speeds, "speeds", shape=(t.shape[0],))
        if t.shape[0] < 2:
            raise ValueError(f"`times` must have at least 2 samples, got {t.shape[0]}")
        if t[0] != 0.0:
            raise ValueError(f"`times` must start at 0, got {t[0]!r}")
        if np.any(s <= 0):
            raise ValueError(f"`speeds` must be > 0, got minimum {s.min()!r}")
        spl = _interpolate.PchipInterpolator(t, s, extrapolate=False)
        integ = spl.antiderivative()
        total = float(integ(t[-1]))
        for a in (t, s):
            a.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "speeds", s)
        object.__setattr__(self, "_speed", spl)
        object.__setattr__(self, "_integral", integ)
        object.__setattr__(self, "_total", total)

    @classmethod
    def from_phase(cls, t: ArrayLike, z: ArrayLike, *, n_knots: int = 20) -> SpeedProfilePhase:
        """Estimate a speed profile from observed phase samples ``z(t)`` (monotone).

        The observed phase is smoothed by a monotone PCHIP fit on ``n_knots`` evenly spaced
        knots; its derivative there gives the speed samples.

        Parameters
        ----------
        t : array_like
            Shape ``(n,)``: strictly increasing times of the phase samples.
        z : array_like
            Shape ``(n,)``: the observed phase, strictly increasing (rescaled onto [0, 1]).
        n_knots : int, default 20
            Number of evenly spaced speed samples.

        Returns
        -------
        SpeedProfilePhase
            The estimated phase, with ``duration = t[-1] - t[0]``.

        Examples
        --------
        >>> import numpy as np
        >>> t = np.linspace(0, 2, 201)
        >>> ph = SpeedProfilePhase.from_phase(t, t / 2 + 0.05 * np.sin(np.pi * t))
        >>> round(ph.duration, 3), bool(ph.dz(0.0)[0] > ph.dz(1.0)[0])
        (2.0, True)
        """
        tt = check_increasing(check_array(t, "t", ndim=1), "t")
        if tt.shape[0] < 2:
            raise ValueError(f"`t` must have at least 2 samples, got {tt.shape[0]}")
        zz = check_array(z, "z", shape=(tt.shape[0],))
        if np.any(np.diff(zz) <= 0):
            raise ValueError("`z` must be strictly increasing")
        tt = tt - tt[0]
        zz = (zz - zz[0]) / (zz[-1] - zz[0])
        knots = np.linspace(0.0, tt[-1], max(check_int(n_knots, "n_knots", low=1), 2))
        zk = np.interp(knots, tt, zz)
        speed = _interpolate.PchipInterpolator(knots, zk).derivative()(knots)
        floor = 1e-3 * float(np.max(speed))
        return cls(knots, np.maximum(speed, floor))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SpeedProfilePhase):
            return NotImplemented
        return bool(
            np.array_equal(self.times, other.times) and np.array_equal(self.speeds, other.speeds)
        )

    def __hash__(self) -> int:
        return hash((self.times.tobytes(), self.speeds.tobytes()))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def _wrap(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        tt = _t(t)
        outside = (tt < 0.0) | (tt > self.duration)
        period, rem = np.divmod(tt, self.duration)
        # Inside [0, T] (end included) no wrapping, so dz(T) is the speed at the end.
        return np.where(outside, period, 0.0), np.where(outside, rem, tt)

    def z(self, t: ArrayLike) -> FloatArray:
        k, r = self._wrap(t)
        return k + self._integral(r) / self._total

    def dz(self, t: ArrayLike) -> FloatArray:
        _, r = self._wrap(t)
        return np.asarray(self._speed(r), dtype=float) / self._total

    def ddz(self, t: ArrayLike) -> FloatArray:
        _, r = self._wrap(t)
        return np.asarray(self._speed(r, 1), dtype=float) / self._total

    def retimed(self, duration: float) -> SpeedProfilePhase:
        """The same speed profile stretched to ``duration`` seconds.

        Parameters
        ----------
        duration : float
            The new duration in seconds, > 0.

        Returns
        -------
        SpeedProfilePhase
            The stretched phase.
        """
        d = check_scalar(duration, "duration", low=0.0, low_inclusive=False)
        return SpeedProfilePhase(self.times * (d / self.duration), self.speeds)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "speed_profile", "times": self.times, "speeds": self.speeds}


Phase = LinearPhase | SpeedProfilePhase


def phase_from_dict(d: dict[str, Any]) -> Phase:
    kind = d.get("kind")
    if kind == "linear":
        return LinearPhase(d["duration"])
    if kind == "speed_profile":
        return SpeedProfilePhase(d["times"], d["speeds"])
    raise ValueError(f"`phase.kind` must be 'linear' or 'speed_profile', got {kind!r}")


def check_phase(phase: Any, name: str = "phase") -> Phase:
    if not isinstance(phase, (LinearPhase, SpeedProfilePhase)):
        raise TypeError(
            f"`{name}` must be a LinearPhase or SpeedProfilePhase, got {type(phase).__name__}"
        )
    return phase
