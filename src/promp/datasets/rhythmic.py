"""Periodic demonstrations with a non-uniform phase speed (seed Fig. 3a; the rhythmic experiment).

A few Fourier harmonics of a phase ``z`` that advances at a non-uniform speed, with
per-demonstration amplitude, shape and phase variations. Positions and velocities are analytic.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import check_array, check_int, check_rng, check_scalar
from promp.datasets._arguments import check_position
from promp.demonstrations import Demonstrations

__all__ = ["rhythmic_demos"]

FloatArray = NDArray[np.float64]

_DEFAULT_COEFFICIENTS = ((0.0, 1.0), (0.3, 0.0), (0.0, 0.2))


def rhythmic_demos(
    n_demos: int = 10,
    *,
    n_periods: int = 3,
    period: float = 1.0,
    dt: float = 0.01,
    n_dofs: int = 1,
    coefficients: ArrayLike | None = None,
    offset: ArrayLike = 0.0,
    amplitude_std: float = 0.1,
    coefficient_std: float = 0.05,
    phase_std: float = 0.02,
    period_std: float = 0.0,
    speed_modulation: float = 0.3,
    speed_peak: float = 0.25,
    per_period_variability: float = 0.0,
    rng: np.random.Generator | int | None = None,
) -> Demonstrations:
    """Periodic demonstrations with variability and a non-uniform phase speed (seed Fig. 3a).

    Demonstration ``i`` is, for each DoF ``d``,

        q_i,d(t) = offset_d + s_i f_i,d(z_i(t)),
        f_i,d(z) = sum_h a_i,d,h cos(2 pi h z) + b_i,d,h sin(2 pi h z),

    a 1-periodic function of the phase ``z`` (in periods). The phase advances at a speed that
    repeats every period and peaks once per period, a fraction ``p = speed_peak`` into it:

        u = t / T_i + phi_i,   z_i(t) = u + (m / 2 pi) (sin(2 pi (u - p)) + sin(2 pi p)),
        dz/dt = (1 + m cos(2 pi (u - p))) / T_i,

    so ``z`` is 0 at ``u = 0``, grows by exactly one per period ``T_i``, and ``dz/dt`` lies
    between ``(1 - m) / T_i`` and ``(1 + m) / T_i`` with its maximum at ``u = p`` (mod 1).
    Velocities are the analytic ``dq/dt = s_i f_i'(z) dz/dt``.

    Per demonstration: the amplitude ``s_i = 1 + amplitude_std * N(0, 1)``, the Fourier
    coefficients ``base + coefficient_std * N(0, 1)`` (shape), the phase offset
    ``phi_i = phase_std * N(0, 1)`` (in periods; ``z_i(0) = 0`` only if ``phi_i = 0``) and the
    period ``T_i = period * exp(period_std * N(0, 1))``. Each lasts ``n_periods * T_i``, sampled
    every ``dt`` from 0, so with ``period_std > 0`` the durations differ.

    Period-to-period variability (``v = per_period_variability > 0``): each period ``p`` of a
    demonstration has its own coefficients ``K_i,p = (1 + v N(0, 1)) (c_i + (v / 2) N(0, 1))``
    (an amplitude and a shape change, ``c_i`` the demonstration's coefficients), attached to
    the period's centre ``z = p + 1/2`` and blended smoothly between neighbouring centres,
    ``K_i(z) = (1 - w) K_i,p + w K_i,p+1`` with ``w = (1 - cos(pi (z - p - 1/2))) / 2``, so the
    movement stays smooth while no two periods are alike. The velocities include the change
    of the coefficients. ``v = 0`` (the default) gives exactly periodic demonstrations and
    draws nothing more from ``rng``.

    Parameters
    ----------
    n_demos : int, default 10
        Number of demonstrations.
    n_periods : int, default 3
        Periods per demonstration.
    period : float, default 1.0
        Mean period ``T`` in seconds.
    dt : float, default 0.01
        Sampling step, at most ``period``.
    n_dofs : int, default 1
        Number of degrees of freedom.
    coefficients : array (n_harmonics, 2) or (n_dofs, n_harmonics, 2), optional
        Base ``(a_h, b_h)`` for harmonics ``h = 1..n_harmonics``; a 2-D array is shared by all
        DoFs. Default ``((0, 1), (0.3, 0), (0, 0.2))``: ``sin(2 pi z) + 0.3 cos(4 pi z) +
        0.2 sin(6 pi z)``.
    offset : float or array (n_dofs,), default 0.0
        Mean position.
    amplitude_std, coefficient_std, phase_std, period_std : float
        The variabilities described above (>= 0).
    speed_modulation : float, default 0.3
        ``m`` in ``[0, 1)``; 0 gives a constant phase speed.
    speed_peak : float, default 0.25
        ``p``: the fraction of each period (in ``u``) at which ``dz/dt`` is largest.
    per_period_variability : float, default 0.0
        ``v`` >= 0, the period-to-period variability described above.
    rng : numpy.random.Generator, int or None
        Seed or generator of the per-demonstration variations.

    Returns
    -------
    Demonstrations
        With ``phase`` (``z_i(t)``) and ``phase_velocity`` (``dz/dt``).

    Raises
    ------
    ValueError
        For out-of-range counts, periods, steps, variabilities, ``speed_modulation`` outside
        ``[0, 1)``, or ``coefficients`` of the wrong shape.
    TypeError
        For non-numeric inputs.

    References
    ----------
    Seed paper Sec. II-A (rhythmic movements, von Mises basis), Sec. IV-B and Fig. 3a.

    Examples
    --------
    >>> demos = rhythmic_demos(5, n_periods=2, rng=0)
    >>> demos.n_demos, demos.positions[0].shape
    (5, (201, 1))
    >>> z = demos.phase[0]
    >>> bool(np.all(np.diff(z) > 0)), round(float(z[-1] - z[0]), 6)
    (True, 2.0)
    """
    n_demos = check_int(n_demos, "n_demos", low=1)
    n_periods = check_int(n_periods, "n_periods", low=1)
    period = check_scalar(period, "period", low=0.0, low_inclusive=False)
    dt = check_scalar(dt, "dt", low=0.0, low_inclusive=False, high=period)
    n_dofs = check_int(n_dofs, "n_dofs", low=1)
    if coefficients is None:
        coefficients = _DEFAULT_COEFFICIENTS
    coef = check_array(coefficients, "coefficients", ndim=(2, 3))
    if coef.ndim == 2:
        coef = np.broadcast_to(coef, (n_dofs, *coef.shape))
    if coef.shape[0] != n_dofs or coef.shape[2] != 2:
        raise ValueError(
            f"`coefficients` must have shape (n_harmonics, 2) or ({n_dofs}, n_harmonics, 2), "
            f"got {np.shape(coefficients)}"
        )
    offset_arr = check_position(offset, "offset", n_dofs)
    amplitude_std = check_scalar(amplitude_std, "amplitude_std", low=0.0)
    coefficient_std = check_scalar(coefficient_std, "coefficient_std", low=0.0)
    phase_std = check_scalar(phase_std, "phase_std", low=0.0)
    period_std = check_scalar(period_std, "period_std", low=0.0)
    m = check_scalar(speed_modulation, "speed_modulation", low=0.0, high=1.0, high_inclusive=False)
    speed_peak = check_scalar(speed_peak, "speed_peak")
    v = check_scalar(per_period_variability, "per_period_variability", low=0.0)
    generator = check_rng(rng)

    n_harmonics = coef.shape[1]
    scale = 1.0 + amplitude_std * generator.standard_normal(n_demos)
    demo_coef = coef + coefficient_std * generator.standard_normal((n_demos, *coef.shape))
    phi = phase_std * generator.standard_normal(n_demos)
    periods = period * np.exp(period_std * generator.standard_normal(n_demos))

    # One padded grid for all demos; each is cut to its own duration afterwards.
    n_steps = np.floor(n_periods * periods / dt + 1e-9).astype(np.int64) + 1
    t: FloatArray = dt * np.arange(int(n_steps.max()), dtype=np.float64)
    u = t[None, :] / periods[:, None] + phi[:, None]  # (n_demos, n_t)
    angle = 2.0 * np.pi * (u - speed_peak)
    z = u + m / (2.0 * np.pi) * (np.sin(angle) + np.sin(2.0 * np.pi * speed_peak))
    dz = (1.0 + m * np.cos(angle)) / periods[:, None]

    h = np.arange(1, n_harmonics + 1)
    arg = 2.0 * np.pi * z[:, :, None] * h  # (n_demos, n_t, n_harmonics)
    cos, sin = np.cos(arg), np.sin(arg)
    a = demo_coef[..., 0]  # (n_demos, n_dofs, n_harmonics)
    b = demo_coef[..., 1]
    f = np.einsum("ith,idh->itd", cos, a) + np.einsum("ith,idh->itd", sin, b)
    df = (
        2.0
        * np.pi
        * (np.einsum("ith,idh->itd", -sin, a * h) + np.einsum("ith,idh->itd", cos, b * h))
    )
    if v > 0:  # coefficients per period, blended between the periods' centres
        n_sets = n_periods + 4  # centres p + 1/2 for p = -2 .. n_periods + 1 (phi may be < 0)
        amp = 1.0 + v * generator.standard_normal((n_demos, n_sets))
        k_sets = amp[:, :, None, None, None] * (
            demo_coef[:, None] + 0.5 * v * generator.standard_normal((n_demos, n_sets, *coef.shape))
        )  # (n_demos, n_sets, n_dofs, n_harmonics, 2)
        zc = z - 0.5
        j = np.floor(zc)
        frac = zc - j
        w = 0.5 * (1.0 - np.cos(np.pi * frac))
        dw = 0.5 * np.pi * np.sin(np.pi * frac)
        idx = np.clip(j.astype(np.int64) + 2, 0, n_sets - 2)
        rows = np.arange(n_demos)[:, None]
        k0, k1 = k_sets[rows, idx], k_sets[rows, idx + 1]  # (n_demos, n_t, n_dofs, n_h, 2)
        kz = (1.0 - w)[..., None, None, None] * k0 + w[..., None, None, None] * k1
        dkz = dw[..., None, None, None] * (k1 - k0)
        a, b = kz[..., 0], kz[..., 1]  # (n_demos, n_t, n_dofs, n_harmonics)
        f = np.einsum("ith,itdh->itd", cos, a) + np.einsum("ith,itdh->itd", sin, b)
        df = (
            np.einsum("ith,itdh->itd", cos, dkz[..., 0])
            + np.einsum("ith,itdh->itd", sin, dkz[..., 1])
            + 2.0
            * np.pi
            * (np.einsum("ith,itdh->itd", -sin, a * h) + np.einsum("ith,itdh->itd", cos, b * h))
        )
    positions = offset_arr + scale[:, None, None] * f
    velocities = scale[:, None, None] * df * dz[:, :, None]
    cut = [slice(0, int(n)) for n in n_steps]
    return Demonstrations(
        times=tuple(t[c] for c in cut),
        positions=tuple(p[c] for p, c in zip(positions, cut, strict=True)),
        velocities=tuple(v[c] for v, c in zip(velocities, cut, strict=True)),
        phase=tuple(zi[c] for zi, c in zip(z, cut, strict=True)),
        phase_velocity=tuple(di[c] for di, c in zip(dz, cut, strict=True)),
    )
