"""Tests for promp.plotting: what each figure shows (artists, labels, legends)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from numpy.testing import assert_allclose  # noqa: E402

import promp  # noqa: E402
from promp.plotting import plot_primitive, plot_rollouts, plot_xy  # noqa: E402


def _model(n_dofs: int, names: tuple[str, ...] | None = None) -> promp.ProMP:
    gen = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 40)
    demos = [
        np.stack([a * np.sin(np.pi * t + k) for k in range(n_dofs)], axis=1)
        + 0.01 * gen.standard_normal((40, n_dofs))
        for a in gen.normal(1.0, 0.1, 6)
    ]
    return promp.ProMP.fit(demos, promp.GaussianBasis(6), times=[t] * 6, dof_names=names)


@pytest.fixture(autouse=True)
def _close() -> None:
    yield
    plt.close("all")


def _labels(fig: object) -> list[str]:
    leg = fig.axes[0].get_legend()  # type: ignore[attr-defined]
    return [t.get_text() for t in leg.get_texts()]


def test_primitive_legend_prior_samples_and_via_points() -> None:
    model = _model(2, ("x", "y"))
    cond = model.condition_on(
        [
            promp.ViaPoint(0.3, position=[0.8, 0.5], position_std=0.01),
            promp.ViaPoint(0.7, velocity=[2.0, -1.0], velocity_std=0.01, dofs=None),
        ]
    )
    fig = plot_primitive(cond, prior=model, n_samples=3, rng=0, demos=[np.zeros((5, 2))])
    labels = _labels(fig)
    for want in (
        "demonstrations",
        "prior ±2 std",
        "prior mean",
        "ProMP mean",
        "samples",
        "position via-point",
        "velocity via-point",
    ):
        assert labels.count(want) == 1, (want, labels)
    assert [ax.get_ylabel() for ax in fig.axes] == ["x", "y"]
    # the velocity segment has the desired slope and passes through the conditioned mean
    ax = fig.axes[0]
    seg = next(ln for ln in ax.get_lines() if ln.get_label() == "velocity via-point")
    (t0, t1), (q0, q1) = seg.get_data()
    assert_allclose((q1 - q0) / (t1 - t0), 2.0, rtol=1e-12)
    mean = cond.trajectory(np.array([0.7])).position_mean[0, 0]
    assert_allclose((q0 + q1) / 2, mean, rtol=1e-12)
    n_sample_lines = sum(
        ln.get_color() == "C1" for ln in ax.get_lines()
    )  # every sample is drawn, one labelled
    assert n_sample_lines == 3


def test_primitive_unnamed_dofs() -> None:
    fig = plot_primitive(_model(3), n_samples=0)
    assert [ax.get_ylabel() for ax in fig.axes] == ["q0", "q1", "q2"]
    assert "samples" not in _labels(fig)


def test_xy_path_and_ellipses() -> None:
    model = _model(2, ("east", "north"))
    cond = model.condition(0.5, position=[1.0, 0.0], position_std=0.01)
    fig = plot_xy(cond, prior=model, n_ellipses=7, n_samples=2, rng=1, demos=[np.ones((4, 2))])
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("east", "north")
    ellipses = [p for p in ax.patches if type(p).__name__ == "Ellipse"]
    assert len(ellipses) == 14  # 7 for the model, 7 for the prior
    # the ellipse at t=0.5 has the 2-sigma axes of the joint 2x2 position covariance
    d = cond.trajectory(np.linspace(0.0, 1.0, 7))
    cov = d.cov[3, :2, :2]
    e = ellipses[7 + 3]  # the prior is drawn first
    got = sorted([e.width, e.height])
    want = sorted(4 * np.sqrt(np.linalg.eigvalsh(cov)))
    assert_allclose(got, want, rtol=1e-10)
    assert_allclose(e.center, d.position_mean[3], rtol=1e-12)
    labels = _labels(fig)
    assert {"ProMP ±2 std", "prior ±2 std", "samples", "position via-point"} <= set(labels)


def test_xy_needs_two_dofs() -> None:
    with pytest.raises(ValueError, match=r"an x-y plot needs a model with 2 DoFs, got 3"):
        plot_xy(_model(3))


def test_rollouts_use_dof_names() -> None:
    model = _model(2, ("hip", "knee"))
    dist = model.trajectory(np.linspace(0.0, 1.0, 21))
    states = np.zeros((2, 21, 4))
    fig = plot_rollouts(dist, states, dof_names=model.dof_names)
    assert [ax.get_ylabel() for ax in fig.axes] == ["hip", "knee"]
    fig2 = plot_rollouts(dist, states, dofs=[1])
    assert [ax.get_ylabel() for ax in fig2.axes] == ["q1"]
