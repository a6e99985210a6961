"""Normalised basis functions over the phase ``z`` (seed eq. 6 and 7).

Both bases are normalised exponentials, ``psi_i(z) = exp(g_i(z)) / sum_j exp(g_j(z))``, a
softmax of ``g``. Their derivatives follow in closed form from ``g'`` and ``g''``:

    psi_i'  = psi_i (g_i' - gbar'),            gbar' = sum_j psi_j g_j'
    psi_i'' = psi_i' (g_i' - gbar') + psi_i (g_i'' - sum_j (psi_j' g_j' + psi_j g_j''))

Evaluated with the log-sum-exp shift, so phases far from every centre never give 0/0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import check_array, check_int, check_scalar

FloatArray = NDArray[np.float64]


_TINY = 1e-150
"""Values below this are set to 0 by the bases' ``_values_t`` (see :func:`_flushed_softmax`)."""


def _softmax(g: FloatArray) -> FloatArray:
    g = g - g.max(axis=1, keepdims=True)
    e = np.exp(g)
    out: FloatArray = e / e.sum(axis=1, keepdims=True)
    return out


def _flushed_softmax(
    g: FloatArray, top: FloatArray | None = None, low: FloatArray | None = None
) -> FloatArray:
    """Softmax over the columns of ``g (n_basis, N)`` in place, entries below :data:`_TINY`
    set to 0.

    The layout is the transpose of :func:`_softmax`'s: every pass runs along the ``N`` phases,
    which is several times faster than along the few basis functions, and the normalising sum
    adds the rows in order (the same numbers as :func:`_softmax` to rounding). ``top`` and
    ``low``, if given, must be the columns' maxima and minima. Far from its centre a basis
    function underflows into subnormal numbers, which make ``exp``, the division and every
    later BLAS product several times slower; exponents below -700 are clipped first (their
    value, at most ``exp(-700) < _TINY``, is zeroed anyway), so no subnormal ever appears. With
    the columns' range known, the passes that could not change an entry are skipped.
    """
    if g.shape[1] == 0:
        return g
    if top is None:
        top = g.max(axis=0)
    spread = -np.inf if low is None else float(np.min(low - top))
    g -= top
    # (masked copies: np.maximum and a multiply by the mask cost several times more here)
    if spread < -700.0:
        low_mask = g < -700.0
        np.copyto(g, -700.0, where=low_mask)
    np.exp(g, out=g)
    g /= g.sum(axis=0)
    # an entry can drop below _TINY only if exp(g - top) < _TINY * n_basis (the sum)
    if spread < np.log(_TINY * g.shape[0]) + 1.0:
        np.copyto(g, 0.0, where=g < _TINY)
    return g


def _gaussian_exponent(diff: FloatArray, h: float) -> FloatArray:
    """``-0.5 diff^2 / h`` in place, as :meth:`GaussianBasis.__call__` rounds it (``-0.5 x`` is
    exact, so ``(-0.5 x) / h`` and ``x / (-2 h)`` are one rounding of the same number)."""
    np.square(diff, out=diff)
    diff /= -2.0 * h
    return diff


def _exponent_range(c: FloatArray, z: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
    """The largest and smallest Gaussian exponent over the evenly spaced centres ``c`` (at
    least two) at each phase of ``z``, exactly the reductions of the full ``(n_basis, N)``
    exponent without forming it.

    The largest is at one of the two centres around ``z`` (rounding is monotone), found by
    arithmetic on the spacing (a binary search costs five times more); rounding can shift the
    pair by one only where ``z`` is within rounding of a centre, and then that centre, the
    nearest, is still one of the two. The smallest is at the farthest centre, an end.
    """
    step = (c[-1] - c[0]) / (c.size - 1)
    j = np.clip(np.ceil((z - c[0]) / step), 1, c.size - 1).astype(np.intp)
    top = np.maximum(_gaussian_exponent(z - c[j - 1], h), _gaussian_exponent(z - c[j], h))
    low = np.minimum(_gaussian_exponent(z - c[0], h), _gaussian_exponent(z - c[-1], h))
    return top, low


def _softmax_derivatives(
    g: FloatArray, g1: FloatArray, g2: FloatArray, derivative: int
) -> FloatArray:
    psi = _softmax(g)
    d1 = g1 - np.sum(psi * g1, axis=1, keepdims=True)
    psi1 = psi * d1
    if derivative == 1:
        return psi1
    mean2 = np.sum(psi1 * g1 + psi * g2, axis=1, keepdims=True)
    return psi1 * d1 + psi * (g2 - mean2)


def _check_z(z: ArrayLike) -> FloatArray:
    return np.atleast_1d(check_array(z, "z", ndim=(0, 1)))


def _check_derivative(derivative: Any) -> int:
    d = check_int(derivative, "derivative", low=0)
    if d > 2:
        raise ValueError(f"`derivative` must be 0, 1 or 2, got {d}")
    return d


@dataclass(frozen=True)
class GaussianBasis:
    """Normalised Gaussian basis for strokes (seed eq. 6).

    Parameters
    ----------
    n_basis : int
        Number of basis functions, >= 1.
    width : float, optional
        The variance ``h`` of each Gaussian in phase units. Default: the squared centre spacing,
        so neighbouring functions overlap smoothly.
    margin : float
        Centres are spread uniformly over ``[-margin, 1 + margin]``; a positive margin reduces
        edge effects at ``z = 0`` and ``z = 1``. Default 0 (centres in ``[0, 1]``, as the seed).

    Examples
    --------
    >>> import numpy as np
    >>> b = GaussianBasis(5)
    >>> psi = b(np.linspace(0, 1, 3))
    >>> psi.shape, np.allclose(psi.sum(axis=1), 1.0)
    ((3, 5), True)
    """

    n_basis: int
    width: float | None = None
    margin: float = 0.0
    centers: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = check_int(self.n_basis, "n_basis", low=1)
        margin = check_scalar(self.margin, "margin", low=0.0)
        c = np.linspace(-margin, 1.0 + margin, n) if n > 1 else np.array([0.5])
        spacing = (1.0 + 2 * margin) / (n - 1) if n > 1 else 1.0
        width = spacing**2 if self.width is None else self.width
        width = check_scalar(width, "width", low=0.0, low_inclusive=False)
        c.setflags(write=False)
        object.__setattr__(self, "n_basis", n)
        object.__setattr__(self, "margin", float(margin))
        object.__setattr__(self, "width", float(width))
        object.__setattr__(self, "centers", c)

    periodic = False

    def __call__(self, z: ArrayLike, derivative: int = 0) -> FloatArray:
        """Basis values, or their ``derivative``-th derivative in ``z``: ``(len(z), n_basis)``."""
        z = _check_z(z)
        d = _check_derivative(derivative)
        diff = z[:, None] - self.centers[None, :]
        h = float(self.width)  # type: ignore[arg-type]
        g = -0.5 * diff**2 / h
        if d == 0:
            return _softmax(g)
        return _softmax_derivatives(g, -diff / h, np.full_like(diff, -1.0 / h), d)

    def _values_t(self, z: FloatArray) -> FloatArray:
        """Basis values at trusted phases ``z`` (1-D float64, not checked), transposed:
        ``(n_basis, len(z))``, entries below :data:`_TINY` set to 0. The fast path of batched
        evaluations (phase estimation), equal to ``self(z).T`` to rounding where not zeroed."""
        c, h = self.centers, float(self.width)  # type: ignore[arg-type]
        g = _gaussian_exponent(c[:, None] - z[None, :], h)  # (c - z)^2 = (z - c)^2 exactly
        if c.size == 1:
            return _flushed_softmax(g)
        return _flushed_softmax(g, *_exponent_range(c, z, h))

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "gaussian",
            "n_basis": self.n_basis,
            "width": self.width,
            "margin": self.margin,
        }


@dataclass(frozen=True)
class VonMisesBasis:
    """Normalised von Mises basis for rhythmic movements, periodic in ``z`` with period 1 (eq. 7).

    Parameters
    ----------
    n_basis : int
        Number of basis functions, >= 1; centres ``c_i = i / n_basis``.
    concentration : float, optional
        ``h`` in ``exp(h cos(2 pi (z - c_i)))``. Default ``(n_basis / (2 pi))**2``, which makes
        each bump about one centre spacing wide.

    Examples
    --------
    >>> import numpy as np
    >>> b = VonMisesBasis(8)
    >>> bool(np.allclose(b([0.1]), b([1.1])))
    True
    """

    n_basis: int
    concentration: float | None = None
    centers: FloatArray = field(init=False, repr=False, compare=False)

    periodic = True

    def __post_init__(self) -> None:
        n = check_int(self.n_basis, "n_basis", low=1)
        h = (n / (2 * np.pi)) ** 2 if self.concentration is None else self.concentration
        h = check_scalar(h, "concentration", low=0.0, low_inclusive=False)
        c = np.arange(n) / n
        c.setflags(write=False)
        object.__setattr__(self, "n_basis", n)
        object.__setattr__(self, "concentration", float(h))
        object.__setattr__(self, "centers", c)

    def __call__(self, z: ArrayLike, derivative: int = 0) -> FloatArray:
        """Basis values, or their ``derivative``-th derivative in ``z``: ``(len(z), n_basis)``."""
        z = _check_z(z)
        d = _check_derivative(derivative)
        ang = 2 * np.pi * (z[:, None] - self.centers[None, :])
        h = float(self.concentration)  # type: ignore[arg-type]
        cos = np.cos(ang)
        if d == 0:
            return _softmax(h * cos)
        sin = np.sin(ang)
        w = 2 * np.pi
        return _softmax_derivatives(h * cos, -w * h * sin, -w * w * h * cos, d)

    def _values_t(self, z: FloatArray) -> FloatArray:
        """Basis values at trusted phases ``z`` (1-D float64, not checked), transposed:
        ``(n_basis, len(z))``, entries below :data:`_TINY` set to 0 (see
        :meth:`GaussianBasis._values_t`)."""
        g = z[None, :] - self.centers[:, None]
        g *= 2 * np.pi
        np.cos(g, out=g)
        g *= float(self.concentration)  # type: ignore[arg-type]
        return _flushed_softmax(g)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "vonmises", "n_basis": self.n_basis, "concentration": self.concentration}


Basis = GaussianBasis | VonMisesBasis


def basis_from_dict(d: dict[str, Any]) -> Basis:
    """Rebuild a basis from :meth:`to_dict` output (used by model files)."""
    kind = d.get("kind")
    if kind == "gaussian":
        return GaussianBasis(d["n_basis"], width=d["width"], margin=d["margin"])
    if kind == "vonmises":
        return VonMisesBasis(d["n_basis"], concentration=d["concentration"])
    raise ValueError(f"`basis.kind` must be 'gaussian' or 'vonmises', got {kind!r}")


def check_basis(basis: Any, name: str = "basis") -> Basis:
    if not isinstance(basis, (GaussianBasis, VonMisesBasis)):
        raise TypeError(
            f"`{name}` must be a GaussianBasis or VonMisesBasis, got {type(basis).__name__}"
        )
    return basis
