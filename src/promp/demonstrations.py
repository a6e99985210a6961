"""The one value type for a set of demonstrations, read from files or generated.

A demonstration is time first: positions ``(n_steps_i, n_dofs)``, times ``(n_steps_i,)``. The
demonstrations of one set share their DoFs but may differ in length. Besides positions (the
only required part) a set may carry what produced it: sample times, DoF names and the files
it was read from (:func:`promp.demos_io.read_demos`), or the velocities, commanded controls,
control noise, via-points, targets and phases of a generator (:mod:`promp.datasets`).

This module sits at the bottom of the house: it imports only numpy and the validation helpers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import KW_ONLY, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from promp._validation import (
    check_array,
    check_covariance,
    check_increasing,
    check_sequence,
    frozen_copy,
)

__all__ = ["Demonstrations"]

FloatArray = NDArray[np.float64]


def _as_sequence(x: Any, name: str, item_ndim: int) -> list[Any]:
    """A non-empty sequence of arrays, or an array with one more dimension (one row a demo)."""
    if isinstance(x, np.ndarray):
        if x.ndim != item_ndim + 1:
            raise ValueError(
                f"`{name}` as an array must be {item_ndim + 1}-dimensional (one row per "
                f"demonstration), got shape {x.shape}"
            )
        return list(x)
    return check_sequence(x, name)


def _per_demo(
    value: Any, name: str, item_ndim: int, shapes: Sequence[tuple[int, ...]]
) -> tuple[FloatArray, ...]:
    """One array per demonstration, each of the given shape, as read-only float64 copies."""
    arrays = _as_sequence(value, name, item_ndim)
    if len(arrays) != len(shapes):
        raise ValueError(f"`{name}` must hold {len(shapes)} demonstrations, got {len(arrays)}")
    return tuple(
        frozen_copy(check_array(a, name, shape=s, allow_empty=True))
        for a, s in zip(arrays, shapes, strict=True)
    )


def _names(value: Any, name: str, n: int) -> tuple[str, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise TypeError(f"`{name}` must be a sequence of {n} string(s), got {type(value).__name__}")
    items = tuple(value)
    if len(items) != n or not all(isinstance(s, str) for s in items):
        raise ValueError(f"`{name}` must be {n} string(s), got {items!r}")
    return items


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """A set of demonstrations, possibly of different durations, and what made them.

    Only ``positions`` is required; every other part is optional (None when absent). All arrays
    are stored as read-only float64 copies; the caller's arrays are never kept or changed.
    ``positions``, ``times``, ``dof_names`` and ``paths`` may be given by position, every other
    part by keyword only.

    Parameters
    ----------
    positions : tuple of ndarray
        One array per demonstration, each of shape ``(n_steps_i, n_dofs)``: joint positions,
        time first. A 3-D array ``(n_demos, n_steps, n_dofs)`` is read as one row per
        demonstration.
    times : tuple of ndarray or None
        One array per demonstration, each of shape ``(n_steps_i,)``: sample times in seconds,
        strictly increasing. None when the source has no times (files without a time column).
    dof_names : tuple of str or None
        ``n_dofs`` distinct DoF names (a CSV header, an NPZ's ``dof_names``).
    paths : tuple of str
        The ``n_demos`` files the demonstrations were read from, in order; empty (the
        default) when they were not read from files.
    velocities : tuple of ndarray or None
        One array per demonstration, each of shape ``(n_steps_i, n_dofs)``: joint velocities.
    controls : tuple of ndarray or None
        One array per demonstration, each of shape ``(n_steps_i - 1, n_dofs)``: the commanded
        accelerations (without the control noise); row ``k`` is held on ``[t_k, t_{k+1})``.
    control_noise : ndarray or None
        Shape ``(n_dofs, n_dofs)``: ``Sigma_u``, the control noise was
        ``eps ~ N(0, Sigma_u / dt)`` on the acceleration.
    via_times : ndarray or None
        Shape ``(n_via,)``: via-point times; given together with ``via_positions``.
    via_positions : ndarray or None
        Shape ``(n_demos, n_via, n_dofs)``: each demonstration's via-point positions.
    targets : ndarray or None
        Shape ``(n_demos, n_dofs)``: each demonstration's final target position.
    phase : tuple of ndarray or None
        One array per demonstration, each of shape ``(n_steps_i,)``: for rhythmic movements
        the phase ``z(t)`` in periods; positions are 1-periodic in ``z``.
    phase_velocity : tuple of ndarray or None
        One array per demonstration, each of shape ``(n_steps_i,)``: ``dz/dt`` in periods per
        second.

    Raises
    ------
    ValueError
        For arrays of the wrong shape, non-finite values, times that do not increase, parts
        that hold a different number of demonstrations than ``positions``, ``via_times``
        without ``via_positions`` (or the reverse), a ``control_noise`` that is not symmetric
        positive semi-definite, or names of the wrong number.
    TypeError
        For parts of the wrong kind (a number where a sequence of arrays belongs).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> demos = Demonstrations((np.sin(t)[:, None],), (t,), velocities=(np.cos(t)[:, None],))
    >>> demos.n_demos, demos.n_dofs, demos.n_steps
    (1, 1, (5,))
    >>> demos.positions[0].flags.writeable
    False
    """

    positions: tuple[FloatArray, ...]
    times: tuple[FloatArray, ...] | None = None
    dof_names: tuple[str, ...] | None = None
    paths: tuple[str, ...] = ()
    _: KW_ONLY
    velocities: tuple[FloatArray, ...] | None = None
    controls: tuple[FloatArray, ...] | None = None
    control_noise: FloatArray | None = None
    via_times: FloatArray | None = None
    via_positions: FloatArray | None = None
    targets: FloatArray | None = None
    phase: tuple[FloatArray, ...] | None = None
    phase_velocity: tuple[FloatArray, ...] | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        raw = _as_sequence(self.positions, "positions", 2)
        first = check_array(raw[0], "positions", ndim=2)
        d = first.shape[1]
        pos = tuple(
            frozen_copy(check_array(p, "positions", shape=(None, d))) for p in [first, *raw[1:]]
        )
        n = len(pos)
        lengths = [p.shape[0] for p in pos]
        set_(self, "positions", pos)
        if self.times is not None:
            ts = _as_sequence(self.times, "times", 1)
            if len(ts) != n:
                raise ValueError(
                    f"`times` and `positions` must hold the same number of demonstrations, "
                    f"got {len(ts)} and {n}"
                )
            times = tuple(
                frozen_copy(check_increasing(check_array(t, "times", shape=(m,)), "times"))
                for t, m in zip(ts, lengths, strict=True)
            )
            set_(self, "times", times)
        if self.dof_names is not None:
            names = _names(self.dof_names, "dof_names", d)
            if len(set(names)) != d:
                raise ValueError(f"`dof_names` must be {d} distinct names, got {names!r}")
            set_(self, "dof_names", names)
        no_paths = isinstance(self.paths, (list, tuple)) and len(self.paths) == 0
        set_(self, "paths", () if no_paths else _names(self.paths, "paths", n))
        step_shapes = [(m, d) for m in lengths]
        if self.velocities is not None:
            set_(self, "velocities", _per_demo(self.velocities, "velocities", 2, step_shapes))
        if self.controls is not None:
            ctrl_shapes = [(m - 1, d) for m in lengths]
            set_(self, "controls", _per_demo(self.controls, "controls", 2, ctrl_shapes))
        for name in ("phase", "phase_velocity"):
            value = getattr(self, name)
            if value is not None:
                set_(self, name, _per_demo(value, name, 1, [(m,) for m in lengths]))
        if self.control_noise is not None:
            cov = check_covariance(self.control_noise, "control_noise", d)
            set_(self, "control_noise", frozen_copy(cov))
        if (self.via_times is None) != (self.via_positions is None):
            raise ValueError("`via_times` and `via_positions` must be given together")
        if self.via_times is not None and self.via_positions is not None:
            vt = check_array(self.via_times, "via_times", ndim=1, allow_empty=True)
            vp = check_array(
                self.via_positions, "via_positions", shape=(n, vt.size, d), allow_empty=True
            )
            set_(self, "via_times", frozen_copy(vt))
            set_(self, "via_positions", frozen_copy(vp))
        if self.targets is not None:
            tg = check_array(self.targets, "targets", shape=(n, d))
            set_(self, "targets", frozen_copy(tg))

    @property
    def n_demos(self) -> int:
        """Number of demonstrations.

        Returns
        -------
        int
            The length of :attr:`positions`.
        """
        return len(self.positions)

    @property
    def n_dofs(self) -> int:
        """Number of degrees of freedom.

        Returns
        -------
        int
            The number of columns of every position array.
        """
        return int(self.positions[0].shape[1])

    @property
    def n_steps(self) -> tuple[int, ...]:
        """Number of time steps of each demonstration.

        Returns
        -------
        tuple of int
            ``n_steps_i`` for each demonstration, in order.
        """
        return tuple(int(p.shape[0]) for p in self.positions)

    @property
    def demos(self) -> tuple[FloatArray, ...]:
        """The positions, under the name the file reader used (an alias of :attr:`positions`).

        Returns
        -------
        tuple of ndarray
            The same arrays as :attr:`positions`.
        """
        return self.positions
