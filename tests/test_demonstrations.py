"""Tests for promp.demonstrations: the one value type for a set of demonstrations."""

from __future__ import annotations

import numpy as np
import pytest

from promp import Demonstrations
from promp.datasets import Demonstrations as DatasetsDemonstrations
from promp.demos_io import Demonstrations as FileDemonstrations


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
