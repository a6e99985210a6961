"""Modules imported on first use, so that ``import promp`` and the ``promp`` command start fast.

scipy costs several times numpy's own import; most ``promp`` invocations (``--help``, ``info``,
``export`` of a stored model) never call it. ``sla = lazy_module("scipy.linalg")`` at the top of
a module stands for ``import scipy.linalg as sla``: the real import happens at the first
attribute access (``sla.cho_solve``); each attribute is then kept on the stand-in, so later
accesses cost what a module attribute costs.
"""

from __future__ import annotations

import importlib
from typing import Any


class _LazyModule:
    def __init__(self, name: str) -> None:
        self.__dict__["_name"] = name

    def __getattr__(self, attr: str) -> Any:  # only for attributes not fetched yet
        value = getattr(importlib.import_module(self._name), attr)
        self.__dict__[attr] = value  # later look-ups are plain attribute look-ups
        return value

    def __repr__(self) -> str:
        return f"<lazy module {self._name!r}>"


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
