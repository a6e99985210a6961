"""Figures of primitives, demonstrations and rollouts (the optional extra ``promp[plot]``).

matplotlib is imported only when a figure is drawn (``import promp`` never imports it), with
the non-interactive ``Agg`` backend unless another one was chosen. Every function returns the
matplotlib ``Figure``; save it with ``fig.savefig(...)`` and close it with
``matplotlib.pyplot.close(fig)``.

Conventions: a trajectory is ``(n_steps, n_dofs)``; bands are the mean +/- 2 standard
deviations; DoFs are labelled with the model's ``dof_names`` (``q0``, ``q1``, ... without).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .trajectory import TrajectoryDistribution

__all__ = ["band", "plot_primitive", "plot_rollouts", "plot_xy"]


def _plt() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError('plotting needs matplotlib: pip install "promp[plot]"') from None
    return plt


def _axes(n_dofs: int, title: str | None) -> tuple[Any, Any]:
    plt = _plt()
    fig, axes = plt.subplots(n_dofs, 1, figsize=(7, 2.4 * n_dofs + 0.6), sharex=True, squeeze=False)
    if title:
        fig.suptitle(title)
    return fig, axes[:, 0]


def _names(dof_names: Sequence[str] | None, n_dofs: int) -> tuple[str, ...]:
    return tuple(dof_names) if dof_names else tuple(f"q{i}" for i in range(n_dofs))


def band(
    ax: Any,
    t: ArrayLike,
    mean: ArrayLike,
    std: ArrayLike,
    color: str,
    label: str | None = None,
    alpha: float = 0.25,
) -> None:
    """Draw a mean line and its +/- 2 std band on ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes to draw on.
    t : array_like, shape (n_steps,)
        Times in seconds.
    mean : array_like, shape (n_steps,)
        The mean at each time.
    std : array_like, shape (n_steps,)
        The standard deviation at each time.
    color : str
        A matplotlib color.
    label : str, optional
        Legend label; the band is labelled ``"<label> ±2 std"`` and the line
        ``"<label> mean"``. None: no legend entries.
    alpha : float, default 0.25
        Opacity of the band.
    """
    t, mean, std = (np.asarray(v, dtype=float) for v in (t, mean, std))
    ax.fill_between(
        t,
        mean - 2 * std,
        mean + 2 * std,
        color=color,
        alpha=alpha,
        lw=0,
        label=None if label is None else f"{label} ±2 std",
    )
    ax.plot(t, mean, color=color, lw=2, label=None if label is None else f"{label} mean")


def _demo_times(
    model: Any, demos: Sequence[ArrayLike], demo_times: Sequence[ArrayLike] | None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Demonstrations with their times mapped onto ``[0, model.duration]``."""
    out = []
    for i, y in enumerate(demos):
        y = np.asarray(y, dtype=float)
        if demo_times is not None:
            td = np.asarray(demo_times[i], dtype=float)
            td = (td - td[0]) / (td[-1] - td[0]) * model.duration
        else:
            td = np.linspace(0, model.duration, y.shape[0])
        out.append((td, y))
    return out


def plot_primitive(
    model: Any,
    *,
    t: ArrayLike | None = None,
    demos: Sequence[ArrayLike] | None = None,
    demo_times: Sequence[ArrayLike] | None = None,
    prior: Any | None = None,
    n_samples: int = 5,
    rng: np.random.Generator | int | None = None,
    title: str | None = None,
) -> Any:
    """Plot a primitive per DoF: mean +/- 2 std, samples, demonstrations and via-points.

    Position via-points are drawn as crosses; velocity via-points as a short black segment of
    the desired slope through the conditioned mean at their time.

    Parameters
    ----------
    model : ProMP
        The (unbatched) primitive to draw.
    t : array_like, shape (n_steps,), optional
        Times to evaluate it at (default: 200 steps over ``[0, model.duration]``).
    demos : sequence of array_like, each shape (n_steps_i, n_dofs), optional
        Demonstrations to overlay, time-normalised to the model's duration.
    demo_times : sequence of array_like, each shape (n_steps_i,), optional
        Their sample times (default: evenly spaced).
    prior : ProMP, optional
        A second primitive drawn in grey beneath, e.g. the unconditioned model.
    n_samples : int, default 5
        Sample trajectories to draw.
    rng : numpy.random.Generator or int, optional
        Seed or generator of the samples.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        One row of axes per DoF, labelled with the DoF names.
    """
    tt = np.linspace(0.0, model.duration, 200) if t is None else np.asarray(t, dtype=float)
    dist = model.trajectory(tt)
    names = _names(model.dof_names, model.n_dofs)
    fig, axes = _axes(model.n_dofs, title)
    samples = model.sample(tt, n_samples, rng=rng) if n_samples else None
    pdist = prior.trajectory(tt) if prior is not None else None
    shown = _demo_times(model, demos, demo_times) if demos is not None else []
    half = 0.04 * model.duration
    for d, ax in enumerate(axes):
        for i, (td, y) in enumerate(shown):
            ax.plot(
                td,
                y[:, d],
                color="0.55",
                lw=0.8,
                alpha=0.8,
                label="demonstrations" if i == 0 else None,
            )
        if pdist is not None:
            band(ax, tt, pdist.position_mean[:, d], pdist.position_std[:, d], "0.5", "prior")
        band(ax, tt, dist.position_mean[:, d], dist.position_std[:, d], "C0", "ProMP")
        for i, s in enumerate(samples if samples is not None else ()):
            ax.plot(tt, s[:, d], color="C1", lw=0.8, alpha=0.7, label="samples" if i == 0 else None)
        pos_label: str | None = "position via-point"
        vel_label: str | None = "velocity via-point"
        for vp in model.via_points:
            idx = model._dof_index(vp.dofs, "dofs")
            if d not in idx:
                continue
            j = int(np.flatnonzero(idx == d)[0])
            if vp.position is not None:
                pos = np.atleast_2d(np.asarray(vp.position, dtype=float))
                ax.plot([vp.t] * pos.shape[0], pos[:, j], "kx", ms=9, mew=2, label=pos_label)
                pos_label = None
            if vp.velocity is not None:
                vel = np.atleast_2d(np.asarray(vp.velocity, dtype=float))[:, j]
                q = model.trajectory(np.array([vp.t])).position_mean[0, d]
                for v in vel:
                    ax.plot(
                        [vp.t - half, vp.t + half],
                        [q - v * half, q + v * half],
                        color="k",
                        lw=2.5,
                        solid_capstyle="round",
                        label=vel_label,
                    )
                    vel_label = None
                ax.plot([vp.t], [q], "ko", ms=4)
        ax.set_ylabel(names[d])
    _legend(axes)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def _legend(axes: Any) -> None:
    """One legend on the first axes with the entries of all (each label once)."""
    entries: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    axes[0].legend(list(entries.values()), list(entries), loc="best", fontsize=8)


def _ellipse(ax: Any, center: np.ndarray, cov: np.ndarray, color: str, label: str | None) -> None:
    from matplotlib.patches import Ellipse

    vals, vecs = np.linalg.eigh(cov)
    vals = np.clip(vals, 0.0, None)
    angle = float(np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1])))
    width, height = 4 * np.sqrt(vals[1]), 4 * np.sqrt(vals[0])  # +/- 2 std axes
    ax.add_patch(
        Ellipse(
            (float(center[0]), float(center[1])),
            float(width),
            float(height),
            angle=angle,
            facecolor=color,
            edgecolor=color,
            alpha=0.2,
            label=label,
        )
    )


def plot_xy(
    model: Any,
    *,
    demos: Sequence[ArrayLike] | None = None,
    prior: Any | None = None,
    n_samples: int = 5,
    n_ellipses: int = 15,
    rng: np.random.Generator | int | None = None,
    title: str | None = None,
) -> Any:
    """Plot a 2-DoF primitive as a path in the plane with its uncertainty ellipses.

    For planar data such as LASA handwriting: the mean path of DoF 0 (horizontal) against DoF 1
    (vertical), ellipses of +/- 2 std of the joint 2x2 position covariance at evenly spaced
    times, samples, demonstrations and position via-points.

    Parameters
    ----------
    model : ProMP
        An unbatched primitive with exactly 2 DoFs.
    demos : sequence of array_like, each shape (n_steps_i, 2), optional
        Demonstrations to overlay.
    prior : ProMP, optional
        A second 2-DoF primitive drawn in grey beneath, e.g. the unconditioned model.
    n_samples : int, default 5
        Sample paths to draw.
    n_ellipses : int, default 15
        Uncertainty ellipses along the path.
    rng : numpy.random.Generator or int, optional
        Seed or generator of the samples.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        One axes with equal scales, labelled with the DoF names.

    Raises
    ------
    ValueError
        If the model does not have 2 DoFs.
    """
    if model.n_dofs != 2:
        raise ValueError(f"an x-y plot needs a model with 2 DoFs, got {model.n_dofs}")
    plt = _plt()
    names = _names(model.dof_names, 2)
    fig, ax = plt.subplots(figsize=(6.5, 6))
    if title:
        ax.set_title(title)
    tt = np.linspace(0.0, model.duration, 200)
    at = np.linspace(0.0, model.duration, max(int(n_ellipses), 2))
    for i, y in enumerate(demos or ()):
        y = np.asarray(y, dtype=float)
        ax.plot(y[:, 0], y[:, 1], color="0.55", lw=0.8, label="demonstrations" if i == 0 else None)
    for m, color, what in ((prior, "0.5", "prior"), (model, "C0", "ProMP")):
        if m is None:
            continue
        mean = m.trajectory(tt).position_mean
        marg = m.trajectory(at)
        for k in range(at.shape[0]):
            _ellipse(
                ax,
                marg.position_mean[k],
                marg.cov[k, :2, :2],
                color,
                f"{what} ±2 std" if k == 0 else None,
            )
        ax.plot(mean[:, 0], mean[:, 1], color=color, lw=2, label=f"{what} mean")
    if n_samples:
        for i, s in enumerate(model.sample(tt, n_samples, rng=rng)):
            ax.plot(
                s[:, 0], s[:, 1], color="C1", lw=0.8, alpha=0.7, label="samples" if i == 0 else None
            )
    label: str | None = "position via-point"
    for vp in model.via_points:
        if vp.position is None or vp.dofs is not None and len(vp.dofs) != 2:
            continue
        pos = np.atleast_2d(np.asarray(vp.position, dtype=float))
        ax.plot(pos[:, 0], pos[:, 1], "kx", ms=9, mew=2, label=label)
        label = None
    start = model.trajectory(tt[:1]).position_mean[0]
    ax.plot([start[0]], [start[1]], "o", color="C0", ms=5, label="start")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def plot_rollouts(
    dist: TrajectoryDistribution,
    states: np.ndarray,
    *,
    t: ArrayLike | None = None,
    n_show: int = 20,
    dofs: Sequence[int] | None = None,
    dof_names: Sequence[str] | None = None,
    title: str | None = None,
    extra: Sequence[tuple[np.ndarray, str, str]] = (),
) -> Any:
    """Plot closed-loop rollouts over the desired mean +/- 2 std, one row per DoF.

    Parameters
    ----------
    dist : TrajectoryDistribution
        The desired distribution (unbatched).
    states : numpy.ndarray, shape (n_rollouts, n_steps, 2 * n_dofs)
        Rollout states ``[q, qd]``.
    t : array_like, shape (n_steps,), optional
        Times of the states (default: ``dist.t``).
    n_show : int, default 20
        Rollouts to draw.
    dofs : sequence of int, optional
        The DoFs to show (default: all).
    dof_names : sequence of str, optional
        Names of all ``n_dofs`` DoFs for the axis labels (default: ``q0``, ``q1``, ...).
    title : str, optional
        Figure title.
    extra : sequence of (numpy.ndarray, str, str)
        Single trajectories ``(states (n_steps, 2 * n_dofs), color, label)`` to overlay.

    Returns
    -------
    matplotlib.figure.Figure
        One row of axes per shown DoF, labelled with the DoF names.
    """
    tt = dist.t if t is None else np.asarray(t)
    sel = list(range(dist.n_dofs)) if dofs is None else list(dofs)
    names = _names(dof_names, dist.n_dofs)
    fig, axes = _axes(len(sel), title)
    for ax, d in zip(axes, sel, strict=True):
        band(ax, dist.t, dist.position_mean[:, d], dist.position_std[:, d], "C0", "desired")
        for i, s in enumerate(states[:n_show]):
            ax.plot(
                tt,
                s[:, d],
                color="C3",
                lw=0.7,
                alpha=0.6,
                label="closed-loop rollouts" if i == 0 else None,
            )
        for s, color, label in extra:
            ax.plot(tt, s[:, d], color=color, lw=1.6, label=label)
        ax.set_ylabel(names[d])
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig
