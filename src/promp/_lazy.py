"""Modules imported on first use, so that ``import promp`` and the ``promp`` command start fast.

scipy costs several times numpy's own import; most ``promp`` invocations (``--help``, ``info``,
``export`` of a stored model) never call it. ``sla = lazy_module("scipy.linalg")`` at the top of
a module stands for ``import scipy.linalg as sla``: the real import happens at the first
attribute access (``sla.cho_solve``), and an attribute access costs one dictionary lookup more.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any


class _LazyModule:
    __slots__ = ("_name", "_module")

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attr: str) -> Any:
        module = self._module
        if module is None:
            module = importlib.import_module(self._name)
            self._module = module
        return getattr(module, attr)

    def __repr__(self) -> str:
        state = "loaded" if self._module is not None else "not loaded yet"
        return f"<lazy module {self._name!r} ({state})>"


def lazy_module(name: str) -> Any:
    """Return a stand-in for module ``name`` that imports it at its first attribute access.

    Parameters
    ----------
    name : str
        The absolute module name, e.g. ``"scipy.linalg"``.

    Returns
    -------
    object
        An object whose attributes are those of the module.

    Examples
    --------
    >>> m = lazy_module("json")
    >>> m.dumps([1])
    '[1]'
    """
    return _LazyModule(name)
