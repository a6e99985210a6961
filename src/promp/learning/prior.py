"""The priors of EM (:class:`EMPrior`), validated and frozen, and their form for given data.

The weight covariance has an inverse-Wishart-type prior
``p(Sigma) ~ |Sigma|^{-nu0/2} exp(-nu0/2 tr(S0 Sigma^-1))`` (``nu0`` pseudo-demonstrations with
covariance ``S0``), the mean an optional normal prior (``kappa0`` pseudo-demonstrations at
``mu0``), each DoF's noise variance an inverse-gamma prior (``alpha0``, ``beta0``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validation import check_array, check_covariance, check_scalar, frozen_copy
from .statistics import DemoStatistics, data_scale

FloatArray = NDArray[np.float64]

DEFAULT_PRIOR_SCALE = 0.1
"""``EMPrior.scale`` when neither ``scale`` nor ``cov`` is given."""


@dataclass(frozen=True, eq=False)
class EMPrior:
    """The conjugate priors of :func:`promp.learning.fit_em` (MAP estimation), validated and frozen.

    Parameters
    ----------
    strength : float, default 1.0
        ``nu0 > 0``, the number of pseudo-demonstrations of the weight-covariance prior
        ``p(Sigma) ~ |Sigma|^{-nu0/2} exp(-nu0/2 tr(S0 Sigma^-1))``.
    scale : float, optional
        ``> 0``; the default ``S0 = diag((scale * s_d)^2) (x) I_K``, ``s_d`` the positional
        spread of DoF ``d`` in the data. Default 0.1 when ``cov`` is not given; give one of
        ``scale`` and ``cov``, not both.
    cov : array_like, shape (n_weights, n_weights), optional
        An explicit symmetric positive semi-definite ``S0`` in the weight order (DoF by DoF).
    mean_strength : float, default 0.0
        ``kappa0 >= 0``, pseudo-demonstrations of a normal prior on the mean (0: none).
    mean : array_like, shape (n_weights,), optional
        ``mu0``, the prior mean (default zeros); needs ``mean_strength > 0``.
    noise_strength : float, default 1.0
        ``alpha0 > 0`` of the inverse-gamma prior on each DoF's noise variance.
    noise_floor : float, default 1e-3
        ``> 0``; the noise prior's scale is ``beta0 = alpha0 * (noise_floor * s_d)^2``, which
        keeps the estimated noise of noise-free data away from zero.

    Raises
    ------
    ValueError
        A field out of its range, non-finite, of the wrong shape, ``cov`` not symmetric PSD,
        ``scale`` and ``cov`` both given, or ``mean`` without ``mean_strength``.
    TypeError
        A field of the wrong kind (e.g. a string).

    Examples
    --------
    >>> import promp
    >>> prior = promp.EMPrior(strength=2.0)
    >>> prior.strength, prior.scale, prior.cov is None
    (2.0, 0.1, True)
    """

    strength: float = 1.0
    scale: float | None = None
    cov: FloatArray | None = None
    mean_strength: float = 0.0
    mean: FloatArray | None = None
    noise_strength: float = 1.0
    noise_floor: float = 1e-3

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("strength", check_scalar(self.strength, "strength", low=0.0, low_inclusive=False))
        put("mean_strength", check_scalar(self.mean_strength, "mean_strength", low=0.0))
        put(
            "noise_strength",
            check_scalar(self.noise_strength, "noise_strength", low=0.0, low_inclusive=False),
        )
        put(
            "noise_floor",
            check_scalar(self.noise_floor, "noise_floor", low=0.0, low_inclusive=False),
        )
        if self.cov is not None:
            if self.scale is not None:
                raise ValueError("give `scale` or `cov`, not both (`cov` sets S0 itself)")
            c = check_array(self.cov, "cov", ndim=2)
            if c.shape[0] != c.shape[1] or c.shape[0] == 0:
                raise ValueError(f"`cov` must be a non-empty square matrix, got shape {c.shape}")
            put("cov", frozen_copy(check_covariance(c, "cov", c.shape[0])))
        else:
            scale = DEFAULT_PRIOR_SCALE if self.scale is None else self.scale
            put("scale", check_scalar(scale, "scale", low=0.0, low_inclusive=False))
        if self.mean is not None:
            if self.mean_strength == 0:
                raise ValueError(
                    "`mean` has no effect with `mean_strength`=0; give `mean_strength` > 0"
                )
            m = check_array(self.mean, "mean", ndim=1, allow_empty=False)
            if self.cov is not None and m.shape[0] != self.cov.shape[0]:
                raise ValueError(
                    f"`mean` must have {self.cov.shape[0]} entries like `cov`, got {m.shape[0]}"
                )
            put("mean", frozen_copy(m))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EMPrior):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in fields(EMPrior))

    __hash__ = None  # type: ignore[assignment]

    def check_size(self, n_weights: int) -> None:
        """Check ``cov`` and ``mean`` fit a primitive of ``n_weights`` weights.

        Parameters
        ----------
        n_weights : int
            ``n_dofs * n_basis`` of the primitive being fitted.

        Raises
        ------
        ValueError
            ``cov`` or ``mean`` of another size.
        """
        if self.cov is not None and self.cov.shape[0] != n_weights:
            raise ValueError(
                f"`prior.cov` must have shape ({n_weights}, {n_weights}) (n_dofs * n_basis), "
                f"got {self.cov.shape}"
            )
        if self.mean is not None and self.mean.shape[0] != n_weights:
            raise ValueError(
                f"`prior.mean` must have {n_weights} entries (n_dofs * n_basis), "
                f"got {self.mean.shape[0]}"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain data (floats, arrays or None) describing the prior.

        Returns
        -------
        dict
            One entry per field; :meth:`from_dict` inverts it.
        """
        return {f.name: getattr(self, f.name) for f in fields(EMPrior)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> EMPrior:
        """Inverse of :meth:`to_dict` (unknown keys are an error).

        Parameters
        ----------
        d : mapping
            As written by :meth:`to_dict`.

        Returns
        -------
        EMPrior
            The validated prior.

        Raises
        ------
        TypeError
            ``d`` not a mapping.
        ValueError
            Unknown keys, or a field out of range.
        """
        if not isinstance(d, Mapping):
            raise TypeError(f"`prior` must be a mapping, got {type(d).__name__}")
        known = {f.name for f in fields(EMPrior)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"`prior`: unknown field(s) {unknown}")
        return cls(**dict(d))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return a is not None and b is not None and np.array_equal(a, b)
    return bool(a == b)


@dataclass(frozen=True)
class ResolvedPrior:
    """An :class:`EMPrior` made concrete for one data set (in the statistics' coordinates).

    Parameters
    ----------
    nu0, kappa0, alpha0 : float
        Strengths of the covariance, mean and noise priors.
    s0 : ndarray, shape (n_weights, n_weights), or None
        ``S0`` when it is not diagonal.
    s0_diag : ndarray, shape (n_weights,), or None
        The diagonal of ``S0`` when it is diagonal (the default), else None.
    mu0 : ndarray, shape (n_weights,)
        The prior mean relative to ``stats.offset``.
    beta0 : ndarray, shape (n_dofs,)
        Scale of each DoF's inverse-gamma noise prior.
    """

    nu0: float
    kappa0: float
    alpha0: float
    s0: FloatArray | None
    s0_diag: FloatArray | None
    mu0: FloatArray
    beta0: FloatArray

    def s0_dense(self) -> FloatArray:
        """``S0`` as a dense matrix.

        Returns
        -------
        ndarray, shape (n_weights, n_weights)
            The prior scale matrix.
        """
        return np.diag(self.s0_diag) if self.s0 is None else self.s0  # type: ignore[arg-type]


def resolve_prior(prior: EMPrior, stats: DemoStatistics) -> ResolvedPrior:
    """The prior's matrices for ``stats``: ``S0`` from the data's spread unless given.

    Parameters
    ----------
    prior : EMPrior
        The prior.
    stats : DemoStatistics
        The data, for the default scale and the size.

    Returns
    -------
    ResolvedPrior
        Its concrete form.

    Raises
    ------
    ValueError
        ``prior.cov`` or ``prior.mean`` of the wrong size.
    """
    k, d = stats.n_basis, stats.n_dofs
    prior.check_size(k * d)
    scale = data_scale(stats)
    if prior.cov is None:
        s0, s0_diag = None, np.repeat((float(prior.scale) * scale) ** 2, k)  # type: ignore[arg-type]
    else:
        s0, s0_diag = np.asarray(prior.cov), None
    mean = np.zeros(k * d) if prior.mean is None else np.asarray(prior.mean)
    alpha0 = float(prior.noise_strength)
    return ResolvedPrior(
        nu0=float(prior.strength),
        kappa0=float(prior.mean_strength),
        alpha0=alpha0,
        s0=s0,
        s0_diag=s0_diag,
        mu0=mean - stats.offset,
        beta0=alpha0 * (float(prior.noise_floor) * scale) ** 2,
    )
