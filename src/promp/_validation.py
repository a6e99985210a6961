"""Input validation helpers shared by every public entry point.

Each ``check_*`` function returns a cleaned, C-contiguous ``float64`` *copy* (so callers'
arrays are never mutated or aliased) or raises a ``ValueError`` / ``TypeError`` whose message
names the parameter, what was expected and what came.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._linalg import frozen_copy as frozen_copy  # re-exported: the one home is _linalg

FloatArray = NDArray[np.float64]


class PlausibilityWarning(UserWarning):
    """An input that is valid but probably not what was meant.

    Raised, for example, for a via-point many prior standard deviations from the primitive's
    mean, or a demonstration with fewer time steps than degrees of freedom (probably
    transposed). The computation goes on; the warning says what looked wrong.
    """


def _describe(x: Any) -> str:
    if isinstance(x, np.ndarray):
        return f"array of shape {x.shape} and dtype {x.dtype}"
    return f"{type(x).__name__}"


def check_array(
    x: ArrayLike,
    name: str,
    *,
    ndim: int | tuple[int, ...] | None = None,
    shape: tuple[int | None, ...] | None = None,
    finite: bool = True,
    allow_empty: bool = False,
) -> FloatArray:
    """Return ``x`` as a new float64 array after checking kind, ndim, shape and finiteness.

    ``shape`` entries that are ``None`` are free.
    """
    if type(x) is np.ndarray and x.dtype == np.float64:  # the usual case: one copy
        arr = np.array(x, copy=True, order="C")
        return _check_shape_finite(arr, name, ndim, shape, finite, allow_empty)
    if isinstance(x, (str, bytes, dict)) or x is None:
        raise TypeError(f"`{name}` must be an array of numbers, got {_describe(x)}")
    try:
        a = np.asarray(x)
        # test for complex input before casting: the cast itself would warn (ComplexWarning)
        is_complex = a.dtype.kind == "c"
        if not is_complex:
            arr = np.array(a, dtype=np.float64, copy=True, order="C")
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"`{name}` must be an array of real numbers, got {_describe(x)} ({exc})"
        ) from None
    if is_complex:
        raise TypeError(f"`{name}` must be real, got complex values")
    return _check_shape_finite(arr, name, ndim, shape, finite, allow_empty)


def all_finite(a: FloatArray) -> bool:
    """Whether every entry of ``a`` is finite: entry-wise (a sum would be one pass fewer, but
    can overflow, and warn, on finite entries), by the ufunc reduction (no method layer)."""
    return bool(np.logical_and.reduce(np.isfinite(a), None))


def _check_shape_finite(
    arr: FloatArray,
    name: str,
    ndim: int | tuple[int, ...] | None,
    shape: tuple[int | None, ...] | None,
    finite: bool,
    allow_empty: bool,
) -> FloatArray:
    """The checks of :func:`check_array` after the conversion to a float64 copy ``arr``."""
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if arr.ndim not in allowed:
            want = " or ".join(str(a) for a in allowed)
            raise ValueError(f"`{name}` must be {want}-dimensional, got shape {arr.shape}")
    if shape is not None and arr.shape != shape:  # (equal: nothing to compare entry-wise)
        if arr.ndim != len(shape) or any(
            s is not None and s != a for s, a in zip(shape, arr.shape, strict=False)
        ):
            want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"`{name}` must have shape {want}, got {arr.shape}")
    if not allow_empty and arr.size == 0:
        raise ValueError(f"`{name}` must not be empty, got shape {arr.shape}")
    if finite and not all_finite(arr):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(f"`{name}` must be finite, got {bad} NaN or inf value(s)")
    return arr


def check_scalar(
    x: Any,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    integer: bool = False,
) -> Any:
    """Check a real (or integer) scalar lies in the given range; return it as float or int."""
    if type(x) is float and not integer and low is None and high is None:  # the usual case
        if not math.isfinite(x):
            raise ValueError(f"`{name}` must be finite, got {x}")
        return x
    if isinstance(x, bool) or not isinstance(x, (numbers.Real, np.generic)):
        kind = "an integer" if integer else "a real number"
        raise TypeError(f"`{name}` must be {kind}, got {type(x).__name__}")
    if integer:
        if not isinstance(x, (numbers.Integral, np.integer)):
            raise TypeError(f"`{name}` must be an integer, got {x!r}")
        val: Any = int(x)
    else:
        val = float(x)
        if not np.isfinite(val):
            raise ValueError(f"`{name}` must be finite, got {val}")
    if low is not None and (val < low or (val == low and not low_inclusive)):
        op = ">=" if low_inclusive else ">"
        raise ValueError(f"`{name}` must be {op} {low}, got {val}")
    if high is not None and (val > high or (val == high and not high_inclusive)):
        op = "<=" if high_inclusive else "<"
        raise ValueError(f"`{name}` must be {op} {high}, got {val}")
    return val


def check_increasing(t: FloatArray, name: str) -> FloatArray:
    """Check a 1-D time array is strictly increasing."""
    # t[1:] > t[:-1] is diff(t) > 0 for finite times (a difference of doubles is 0 only when
    # they are equal), without diff's temporary and np.all's Python layer
    if t.size > 1 and not np.logical_and.reduce(t[1:] > t[:-1], None):
        i = int(np.argmin(np.diff(t)))
        raise ValueError(
            f"`{name}` must be strictly increasing, got {name}[{i}]={float(t[i])!r} "
            f">= {name}[{i + 1}]={float(t[i + 1])!r}"
        )
    return t


def check_times(t: ArrayLike, name: str = "t") -> FloatArray:
    """A 1-D, finite, strictly increasing array of times (a scalar becomes length 1)."""
    arr = check_array(t, name, ndim=(0, 1))
    arr = np.atleast_1d(arr)
    return check_increasing(arr, name)


def check_covariance(
    cov: ArrayLike, name: str, n: int, *, rtol: float = 1e-8, atol: float = 1e-12
) -> FloatArray:
    """Check a symmetric positive semi-definite ``(n, n)`` matrix; return a symmetrised copy."""
    c = check_array(cov, name, shape=(n, n))
    scale = max(float(np.max(np.abs(c))), 1.0e-300)
    if not np.allclose(c, c.T, rtol=rtol, atol=atol * scale):
        err = float(np.max(np.abs(c - c.T)))
        raise ValueError(f"`{name}` must be symmetric, got max |C - C^T| = {err:.3g}")
    c = 0.5 * (c + c.T)
    if n > 0:
        ev_min = float(np.linalg.eigvalsh(c)[0])
        if ev_min < -1e-9 * scale:
            raise ValueError(
                f"`{name}` must be positive semi-definite, got smallest eigenvalue {ev_min:.3g}"
            )
    return c


def check_std(std: ArrayLike, name: str, n: int, *, allow_zero: bool = True) -> FloatArray:
    """A scalar or length-``n`` array of standard deviations, broadcast to length ``n``."""
    s = check_array(std, name, ndim=(0, 1))
    if s.ndim == 0:
        s = np.full(n, float(s))
    elif s.shape != (n,):
        raise ValueError(f"`{name}` must be a scalar or have length {n}, got shape {s.shape}")
    if np.any(s < 0) or (not allow_zero and np.any(s == 0)):
        op = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"`{name}` must be {op}, got {float(s.min())!r}")
    return s


def check_rng(rng: Any) -> np.random.Generator:
    """``numpy.random.default_rng`` with a clear error for other kinds of seed."""
    if rng is None or isinstance(rng, (np.random.Generator, np.random.SeedSequence)):
        return np.random.default_rng(rng)
    if isinstance(rng, bool) or not isinstance(rng, (numbers.Integral, np.integer)):
        raise TypeError(
            f"`rng` must be a numpy.random.Generator, an int seed or None, got {type(rng).__name__}"
        )
    if int(rng) < 0:
        raise ValueError(f"`rng` seed must be >= 0, got {int(rng)}")
    return np.random.default_rng(int(rng))


def check_sequence(x: Any, name: str) -> list[Any]:
    """A non-empty list or tuple (or a 3-D array read as a sequence of 2-D arrays)."""
    if isinstance(x, np.ndarray):
        if x.ndim != 3:
            raise ValueError(
                f"`{name}` as an array must be 3-dimensional (n_demos, n_steps, n_dofs), "
                f"got shape {x.shape}"
            )
        return list(x)
    if isinstance(x, (str, bytes)) or not isinstance(x, Sequence):
        raise TypeError(f"`{name}` must be a sequence of arrays, got {type(x).__name__}")
    if len(x) == 0:
        raise ValueError(f"`{name}` must not be empty")
    return list(x)


def check_int(x: Any, name: str, *, low: int | None = None) -> int:
    """An integer (not bool) >= ``low``."""
    return int(check_scalar(x, name, low=low, integer=True))
