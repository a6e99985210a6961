"""Tests for promp.demonstrations: the one value type for a set of demonstrations."""

from __future__ import annotations

import numpy as np
import pytest

from promp import Demonstrations
from promp.datasets import Demonstrations as DatasetsDemonstrations
from promp.io.demos import Demonstrations as FileDemonstrations


def test_one_type_everywhere() -> None:
    assert DatasetsDemonstrations is Demonstrations
    assert FileDemonstrations is Demonstrations


def test_demonstrations_copies_inputs() -> None:
    t = np.linspace(0.0, 1.0, 4)
    q = np.zeros((4, 1))
    demos = Demonstrations((q,), (t,), velocities=(q,), targets=[[1.0]])
    q[0, 0] = 5.0
    t[0] = -1.0
    assert demos.positions[0][0, 0] == 0.0
    assert demos.times[0][0] == 0.0
    assert q.flags.writeable
    assert not demos.positions[0].flags.writeable
    assert not demos.velocities[0].flags.writeable
    assert demos.targets.shape == (1, 1)


def test_demonstrations_optional_parts() -> None:
    # Positions alone: the form read from files without times; every other part is None.
    q = np.zeros((4, 2))
    demos = Demonstrations((q, q[:3]))
    assert demos.n_demos == 2 and demos.n_dofs == 2 and demos.n_steps == (4, 3)
    assert demos.times is None and demos.velocities is None and demos.dof_names is None
    assert demos.paths == ()
    assert demos.demos is demos.positions
    named = Demonstrations([q], None, ["x", "y"], ["a.csv"])
    assert named.dof_names == ("x", "y") and named.paths == ("a.csv",)
    with pytest.raises(TypeError):
        Demonstrations((q,), None, None, None, (q,))  # type: ignore[misc]


def test_demonstrations_validation() -> None:
    t = np.linspace(0.0, 1.0, 4)
    q = np.zeros((4, 2))
    with pytest.raises(ValueError, match="strictly increasing"):
        Demonstrations((q,), (t[::-1],))
    with pytest.raises(ValueError, match="same number of demonstrations"):
        Demonstrations((q,), (t, t))
    with pytest.raises(ValueError, match=r"`times` must have shape \(3\)"):
        Demonstrations((q, q[:3]), (t, t))
    with pytest.raises(ValueError, match=r"`positions` must have shape \(any, 2\)"):
        Demonstrations((q, q[:, :1]))
    with pytest.raises(ValueError, match="`positions` must be 2-dimensional"):
        Demonstrations((t,))
    with pytest.raises(ValueError, match=r"`velocities` must have shape"):
        Demonstrations((q,), (t,), velocities=(q[:, :1],))
    with pytest.raises(ValueError, match="`velocities` must hold 1"):
        Demonstrations((q,), (t,), velocities=(q, q))
    with pytest.raises(ValueError, match="`controls` must hold 1"):
        Demonstrations((q,), (t,), controls=(q[:3], q[:3]))
    with pytest.raises(ValueError, match=r"`controls` must have shape \(3, 2\)"):
        Demonstrations((q,), (t,), controls=(q,))
    with pytest.raises(ValueError, match="given together"):
        Demonstrations((q,), (t,), via_times=[0.5])
    with pytest.raises(ValueError, match=r"`via_positions` must have shape \(1, 1, 2\)"):
        Demonstrations((q,), (t,), via_times=[0.5], via_positions=[[0.0, 0.0]])
    with pytest.raises(ValueError, match=r"`targets` must have shape \(1, 2\)"):
        Demonstrations((q,), (t,), targets=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="`phase` must hold 1"):
        Demonstrations((q,), (t,), phase=(t, t))
    with pytest.raises(ValueError, match=r"`phase_velocity` must have shape \(4\)"):
        Demonstrations((q,), (t,), phase_velocity=(t[:2],))
    with pytest.raises(ValueError, match="`control_noise` must be positive semi-definite"):
        Demonstrations((q,), (t,), control_noise=-np.eye(2))
    with pytest.raises(ValueError, match="`positions` must be finite"):
        Demonstrations((q + np.nan,))
    with pytest.raises(TypeError, match="`times` must be a sequence"):
        Demonstrations((q,), 5.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`times` as an array must be 2-dimensional"):
        Demonstrations((q,), t)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`positions` must not be empty"):
        Demonstrations(())
    with pytest.raises(ValueError, match="`positions` must not be empty"):
        Demonstrations((q[:0],))
    with pytest.raises(TypeError, match=r"`dof_names` must be a sequence of 2 string\(s\)"):
        Demonstrations((q,), dof_names="xy")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"`dof_names` must be 2 string\(s\)"):
        Demonstrations((q,), dof_names=("x", 1))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`dof_names` must be 2 distinct names"):
        Demonstrations((q,), dof_names=("x", "x"))
    with pytest.raises(ValueError, match=r"`paths` must be 1 string\(s\)"):
        Demonstrations((q,), paths=("a", "b"))
    # Arrays with one row per demonstration are accepted.
    stacked = Demonstrations(q[None], t[None], velocities=q[None])
    assert stacked.n_demos == 1


def _reach_like(n_demos: int = 6) -> Demonstrations:
    rng = np.random.default_rng(3)
    times, pos = [], []
    for _ in range(n_demos):
        t = np.linspace(0.0, rng.uniform(0.9, 1.3), int(rng.integers(30, 45)))
        s = t / t[-1]
        pos.append(np.c_[np.sin(np.pi * s), s**2, np.cos(s)] * rng.uniform(0.8, 1.2))
        times.append(t + rng.uniform(0.0, 5.0))  # any start, as a recorder's clock
    return Demonstrations(tuple(pos), tuple(times), ("a", "b", "c"))


def test_fits_take_a_demonstrations_value() -> None:
    import promp

    data = _reach_like()
    basis = promp.GaussianBasis(6)
    parts = promp.ProMP.fit(data.positions, basis, times=data.times, dof_names=data.dof_names)
    whole = promp.ProMP.fit(data, basis)
    assert whole.dof_names == ("a", "b", "c")
    np.testing.assert_array_equal(whole.weight_mean, parts.weight_mean)
    np.testing.assert_array_equal(whole.weight_cov, parts.weight_cov)
    # explicit arguments win over the value's own parts
    named = promp.ProMP.fit(data, basis, dt=0.03, dof_names=["x", "y", "z"])
    assert named.dof_names == ("x", "y", "z")
    assert named.duration != whole.duration
    mix = promp.ProMPMixture.fit(data, basis, 2, rng=0)
    mix_parts = promp.ProMPMixture.fit(
        data.positions, basis, 2, times=data.times, dof_names=data.dof_names, rng=0
    )
    assert mix.dof_names == ("a", "b", "c")
    np.testing.assert_array_equal(mix.weights, mix_parts.weights)
    ctx = np.arange(6.0)[:, None]
    c_whole = promp.ContextualProMP.fit(data, ctx, basis)
    c_parts = promp.ContextualProMP.fit(
        data.positions, ctx, basis, times=data.times, dof_names=data.dof_names
    )
    np.testing.assert_array_equal(
        c_whole.given([2.5]).weight_mean, c_parts.given([2.5]).weight_mean
    )
    assert c_whole.given([2.5]).dof_names == ("a", "b", "c")


def test_fit_of_demonstrations_without_times_asks_for_dt() -> None:
    import promp

    data = Demonstrations(_reach_like().positions)
    with pytest.raises(ValueError, match=r"has no times .*give `dt` or `times`"):
        promp.ProMP.fit(data, promp.GaussianBasis(5))
    assert promp.ProMP.fit(data, promp.GaussianBasis(5), dt=0.01).duration > 0
