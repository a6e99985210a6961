"""Figures (matplotlib, imported lazily; the optional extra ``promp[plot]``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .trajectory import TrajectoryDistribution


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


def band(
    ax: Any,
    t: ArrayLike,
    mean: ArrayLike,
    std: ArrayLike,
    color: str,
    label: str | None = None,
    alpha: float = 0.25,
) -> None:
    """Draw a mean line and a +/- 2 std band on ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    t : array_like
        (n_steps,) times.
    mean, std : array_like
        (n_steps,) the mean and the standard deviation.
    color : str
        Matplotlib colour of the line and the band.
    label : str, optional
        Legend label (``"<label> mean"`` and ``"<label> ±2 std"``); none without it.
    alpha : float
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
    """Mean +/- 2 std per DoF, a few samples, demonstrations (time-normalised to the model's
    duration) and via-points. ``prior`` (e.g. the unconditioned model) is drawn in grey.

    Returns the matplotlib Figure.
    """
    tt = np.linspace(0.0, model.duration, 200) if t is None else np.asarray(t, dtype=float)
    dist = model.trajectory(tt)
    names = model.dof_names or tuple(f"q{i}" for i in range(model.n_dofs))
    fig, axes = _axes(model.n_dofs, title)
    samples = model.sample(tt, n_samples, rng=rng) if n_samples else None
    pdist = prior.trajectory(tt) if prior is not None else None
    for d, ax in enumerate(axes):
        if demos is not None:
            for i, y in enumerate(demos):
                y = np.asarray(y, dtype=float)
                if demo_times is not None:
                    td = np.asarray(demo_times[i], dtype=float)
                    td = (td - td[0]) / (td[-1] - td[0]) * model.duration
                else:
                    td = np.linspace(0, model.duration, y.shape[0])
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
        if samples is not None:
            for s in samples:
                ax.plot(tt, s[:, d], color="C1", lw=0.8, alpha=0.7)
        for vp in model.via_points:
            if vp.position is None:
                continue
            idx = model._dof_index(vp.dofs, "dofs")
            pos = np.atleast_2d(np.asarray(vp.position))
            if d in idx:
                j = int(np.flatnonzero(idx == d)[0])
                ax.plot([vp.t] * pos.shape[0], pos[:, j], "kx", ms=9, mew=2)
        ax.set_ylabel(names[d])
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def plot_rollouts(
    dist: TrajectoryDistribution,
    states: np.ndarray,
    *,
    t: ArrayLike | None = None,
    n_show: int = 20,
    dofs: Sequence[int] | None = None,
    title: str | None = None,
    extra: Sequence[tuple[np.ndarray, str, str]] = (),
) -> Any:
    """Closed-loop rollouts ``states (n_rollouts, n_steps, 2D)`` over the desired mean +/- 2 std.

    ``extra`` holds ``(states (n_steps, 2D), color, label)`` single trajectories to overlay.
    """
    tt = dist.t if t is None else np.asarray(t)
    sel = list(range(dist.n_dofs)) if dofs is None else list(dofs)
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
        ax.set_ylabel(f"q{d}")
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig
