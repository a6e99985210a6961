"""The lazy MuJoCo import shared by the simulators of :mod:`promp.sim` (private to the package).

``promp.sim`` imports without MuJoCo; a simulator that needs it calls :func:`import_mujoco`,
which raises an ``ImportError`` saying how to install it.
"""

from __future__ import annotations

from typing import Any

INSTALL_HINT = 'promp.sim needs MuJoCo; install it with: pip install "promp[sim]"'


def import_mujoco() -> Any:
    """Import and return the ``mujoco`` module, or raise an ImportError saying how to get it.

    Returns
    -------
    module
        The ``mujoco`` module.

    Raises
    ------
    ImportError
        If MuJoCo is not installed (the message names ``pip install "promp[sim]"``).
    """
    try:
        import mujoco
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    return mujoco
