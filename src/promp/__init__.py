"""promp: Probabilistic Movement Primitives (Paraschos, Neumann, Peters, Humanoids 2013).

The public names load lazily (PEP 562): ``import promp`` imports only this file, and
``promp.ProMP`` imports the module that defines it on first use, so that the ``promp`` command
starts fast. ``__all__`` and ``dir(promp)`` list every name; ``from promp import *`` and
``promp.NAME`` behave as with eager imports. To export a name, add one line to ``_EXPORTS``.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> the module (relative to promp) that defines it
_EXPORTS: dict[str, str] = {
    "DMP": ".dmp",
    "DMPController": ".dmp",
    "DMPSimulation": ".dmp",
    "Demonstrations": ".demonstrations",
    "ClosedLoopMoments": ".control",
    "ControllerRunner": ".control",
    "ControlNoiseWarning": ".control",
    "GainWarning": ".control",
    "ReachabilityWarning": ".control",
    "FeedbackController": ".control",
    "Rollouts": ".control",
    "closed_loop_moments": ".control",
    "simulate": ".control",
    "simulate_dmp": ".dmp",
    "ConditioningError": ".gaussian",
    "ConvergenceWarning": ".learning",
    "GaussianBasis": ".basis",
    "LinearPhase": ".phase",
    "ModelFileError": ".io",
    "PlausibilityWarning": "._validation",
    "ProMP": ".primitive",
    "SpeedProfilePhase": ".phase",
    "TrajectoryDistribution": ".trajectory",
    "ViaPoint": ".primitive",
    "VonMisesBasis": ".basis",
    "blend": ".trajectory",
    "load": ".io",
    "product": ".primitive",
    "read_demos": ".io.demos",
    "EMPrior": ".learning",
    "FitInfo": ".fitting",
    "Kinematics": ".kinematics",
    "PlanarArm": ".kinematics",
    "OrientationProMP": ".orientation",
    "OrientationTrajectory": ".orientation",
    "TaskConditioning": ".task_space",
    "TaskTrajectory": ".task_space",
    "ProMPMixture": ".mixture",
    "ContextualProMP": ".contextual",
    "PhaseEstimate": ".phase_estimation",
    "PhaseSupportError": ".phase_estimation",
    "recognize": ".phase_estimation",
}

# modules that register a model-file kind with promp.io (imported before `promp.load` runs)
_MODEL_KINDS: tuple[str, ...] = (".primitive", ".orientation", ".mixture", ".contextual")

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str) -> Any:
    module_name = _EXPORTS.get(name)
    if module_name is None:
        try:  # a submodule, e.g. promp.gaussian, as eager imports used to provide
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if name == "load":  # model files load once their value types have registered their kind
        for kind_module in _MODEL_KINDS:
            importlib.import_module(kind_module, __name__)
    value = getattr(importlib.import_module(module_name, __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
