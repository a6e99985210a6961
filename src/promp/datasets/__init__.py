"""Demonstration data: the LASA handwriting dataset and synthetic generators for the experiments."""

from promp.demonstrations import Demonstrations

from .lasa import LasaShape, lasa_names, load_lasa
from .synthetic import (
    ViaPointTasks,
    rhythmic_demos,
    target_demos,
    two_via_point_tasks,
    via_point_demos,
)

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
