"""Versioned model files (JSON, never pickle), for every registered kind of model value.

A model file is a JSON object ``{"format": "promp-model", "version": 1, "kind": "promp",
"model": {...}}``; ``model`` is the value's ``to_dict()`` in the encoding of
:mod:`promp.io.codec`. ``kind`` names the type of value; files written before kinds existed
have none and are ProMPs. Loading checks every type, every size against the bytes actually
present, and refuses newer versions; it never executes code.

This module imports no model type. A type plugs in with :func:`register_kind`, usually at the
bottom of the module that defines it::

    register_kind("promp-mixture", ProMPMixture)

after which ``save_model(mixture, path)`` writes ``"kind": "promp-mixture"`` and
:func:`load` rebuilds it with ``ProMPMixture.from_dict``.
"""

from __future__ import annotations

import json
import os
from typing import Any, Protocol

from .codec import ModelFileError, decode, encode

FORMAT = "promp-model"
VERSION = 1
MAX_FILE_BYTES = 1 << 30
DEFAULT_KIND = "promp"
"""The kind of a file without a ``kind`` field (written before kinds existed)."""


class ModelValue(Protocol):
    """What a registered type provides: plain-data ``to_dict`` and its inverse ``from_dict``."""

    def to_dict(self) -> dict[str, Any]: ...  # noqa: D102

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Any: ...  # noqa: D102


_KINDS: dict[str, type] = {}


def register_kind(kind: str, cls: type) -> None:
    """Make ``cls`` a model-file type: saved with ``"kind": kind``, loaded by ``cls.from_dict``.

    Parameters
    ----------
    kind : str
        The name written into model files; lowercase letters, digits and ``-``.
    cls : type
        A class with a ``to_dict()`` method returning plain data (dicts, lists, numbers,
        strings, None and float64 arrays) and a classmethod ``from_dict(d)`` that rebuilds
        (and validates) the value, raising ``KeyError``, ``TypeError`` or ``ValueError`` for
        bad content.

    Raises
    ------
    TypeError
        ``cls`` lacks ``to_dict`` or ``from_dict``, or ``kind`` is not a string.
    ValueError
        ``kind`` is malformed, or already registered for another class.

    Examples
    --------
    >>> import promp
    >>> from promp.io import register_kind, registered_kinds
    >>> register_kind("promp", promp.ProMP)  # again: a no-op
    >>> "promp" in registered_kinds()
    True
    """
    if not isinstance(kind, str):
        raise TypeError(f"`kind` must be a str, got {type(kind).__name__}")
    if not kind or not all(c.islower() or c.isdigit() or c == "-" for c in kind):
        raise ValueError(f"`kind` must be lowercase letters, digits and '-', got {kind!r}")
    if not isinstance(cls, type) or not callable(getattr(cls, "from_dict", None)):
        raise TypeError(f"`cls` must be a class with to_dict() and from_dict(d), got {cls!r}")
    if not callable(getattr(cls, "to_dict", None)):
        raise TypeError(f"`cls` must be a class with to_dict() and from_dict(d), got {cls!r}")
    old = _KINDS.get(kind)
    if old is not None and old is not cls and old.__qualname__ != cls.__qualname__:
        raise ValueError(f"model kind {kind!r} is already registered for {old.__qualname__}")
    _KINDS[kind] = cls


def registered_kinds() -> dict[str, type]:
    """The registered model kinds and their classes (a copy).

    Returns
    -------
    dict
        Maps each kind to its class.

    Examples
    --------
    >>> import promp
    >>> promp.io.registered_kinds()["promp"].__name__
    'ProMP'
    """
    return dict(_KINDS)


def _kind_of(model: Any) -> str:
    for klass in type(model).__mro__:
        for kind, cls in _KINDS.items():
            if cls is klass:
                return kind
    names = " or ".join(c.__name__ for c in _KINDS.values()) or "a registered model type"
    raise TypeError(f"`model` must be a {names}, got {type(model).__name__}")


def save_model(model: Any, path: str | os.PathLike[str]) -> None:
    """Write ``model`` (of a registered kind) to ``path`` as a model file (JSON).

    The file is written next to ``path`` and renamed over it, so a crash never leaves half a
    file.

    Parameters
    ----------
    model : ProMP or another registered type
        The value to write (see :func:`register_kind`).
    path : str or os.PathLike
        Where to write.

    Raises
    ------
    TypeError
        ``model`` is not of a registered kind.

    Examples
    --------
    >>> import numpy as np, promp, tempfile, os
    >>> p = promp.ProMP(basis=promp.GaussianBasis(3), weight_mean=np.zeros(3),
    ...                 weight_cov=np.eye(3), duration=1.0)
    >>> f = os.path.join(tempfile.mkdtemp(), "m.json")
    >>> promp.io.save_model(p, f)
    >>> promp.load(f).duration
    1.0
    """
    kind = _kind_of(model)
    doc = {"format": FORMAT, "version": VERSION, "kind": kind, "model": encode(model.to_dict())}
    tmp = f"{os.fspath(path)}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(doc, f, allow_nan=False)
    os.replace(tmp, path)


def load(path: str | os.PathLike[str]) -> Any:
    """Read a model file written by :meth:`ProMP.save` (or another registered type's ``save``).

    Parameters
    ----------
    path : str or os.PathLike
        The model file.

    Returns
    -------
    ProMP or another registered type
        The value, of the file's ``kind`` (a ProMP for files without one).

    Raises
    ------
    FileNotFoundError
        No such file.
    ModelFileError
        Not a promp model, a newer format version, an unknown kind, corrupt or hostile
        content.

    Examples
    --------
    >>> import numpy as np, promp, tempfile, os
    >>> p = promp.ProMP(basis=promp.GaussianBasis(3), weight_mean=np.arange(3.0),
    ...                 weight_cov=np.eye(3), duration=2.0)
    >>> f = os.path.join(tempfile.mkdtemp(), "m.json"); p.save(f)
    >>> q = promp.load(f); bool(np.array_equal(q.weight_mean, p.weight_mean)), q.duration
    (True, 2.0)
    """
    p = os.fspath(path)
    size = os.path.getsize(p)
    if size > MAX_FILE_BYTES:
        raise ModelFileError(
            f"model file {p!r} is {size} bytes, more than the {MAX_FILE_BYTES} limit"
        )
    with open(p, "rb") as f:
        raw = f.read(size + 1)  # read(n) allocates n bytes up front: never more than the file
    try:
        doc = json.loads(raw.decode("utf-8"))
    except ValueError as exc:  # not UTF-8, not JSON, or e.g. an integer of 10^4 digits
        raise ModelFileError(f"{p!r} is not a promp model file (not JSON: {exc})") from None
    except RecursionError:
        raise ModelFileError(f"{p!r}: nesting too deep") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ModelFileError(f"{p!r} is not a promp model file (no format '{FORMAT}')")
    version = doc.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ModelFileError(f"{p!r}: `version` must be a positive integer, got {version!r}")
    if version > VERSION:
        raise ModelFileError(
            f"{p!r} has format version {version}, newer than this promp reads ({VERSION}); "
            "upgrade promp"
        )
    kind = doc.get("kind", DEFAULT_KIND)
    cls = _KINDS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise ModelFileError(
            f"{p!r}: unknown model kind {kind!r}; this promp reads {sorted(_KINDS)} (import "
            "the module that defines the kind, or upgrade promp)"
        )
    body = doc.get("model")
    if not isinstance(body, dict):
        raise ModelFileError(f"{p!r}: `model` must be an object")
    try:
        data = decode(body, "model", [MAX_FILE_BYTES])
    except RecursionError:
        raise ModelFileError(f"{p!r}: nesting too deep") from None
    try:
        return cls.from_dict(data)  # type: ignore[attr-defined]
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ModelFileError(f"{p!r}: invalid model content: {exc}") from None
