"""Demonstration data: the LASA handwriting dataset and synthetic generators for the experiments.

One module per experiment of the seed paper (Paraschos et al. 2013, Sec. IV), each returning a
:class:`promp.Demonstrations` value (time first: positions and velocities ``(n_steps, n_dofs)``,
times ``(n_steps,)``, states ``[q_1..q_D, qd_1..qd_D]``):

- :mod:`~promp.datasets.viapoint`: :func:`via_point_demos` (Fig. 2b), a stochastic optimal
  controller through via-points;
- :mod:`~promp.datasets.targets`: :func:`target_demos` (Fig. 4a), the same controller to
  several targets with a shared shape;
- :mod:`~promp.datasets.combination`: :func:`two_via_point_tasks` (Fig. 3b), two via-point
  tasks whose product passes all four via-points;
- :mod:`~promp.datasets.rhythmic`: :func:`rhythmic_demos` (Fig. 3a), periodic movements with a
  non-uniform phase speed;
- :mod:`~promp.datasets.lasa`: the LASA handwriting shapes (:func:`load_lasa`).

The optimal controller shared by the first three lives in
:mod:`promp.datasets._optimal_control`.
"""

from promp.demonstrations import Demonstrations

from .combination import ViaPointTasks, two_via_point_tasks
from .lasa import LasaShape, lasa_names, load_lasa
from .rhythmic import rhythmic_demos
from .targets import target_demos
from .viapoint import via_point_demos

__all__ = [
    "Demonstrations",
    "LasaShape",
    "ViaPointTasks",
    "lasa_names",
    "load_lasa",
    "rhythmic_demos",
    "target_demos",
    "two_via_point_tasks",
    "via_point_demos",
]
