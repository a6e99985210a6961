"""Model files: the JSON codec and the versioned, kind-tagged file format.

``promp.io`` imports no model type: values call down into it (``ProMP.save`` calls
:func:`save_model`, :func:`promp.load` dispatches on the file's ``kind``), and each type plugs
itself in with :func:`register_kind` (see :mod:`promp.io.model`).

Modules: :mod:`promp.io.codec` (plain data and float64 arrays to JSON and back, bit-exact and
checked), :mod:`promp.io.model` (the file: format, version, kind, size limit).
"""

from .codec import ModelFileError, decode, encode
from .model import (
    DEFAULT_KIND,
    FORMAT,
    VERSION,
    load,
    register_kind,
    registered_kinds,
    save_model,
)

__all__ = [
    "DEFAULT_KIND",
    "FORMAT",
    "VERSION",
    "ModelFileError",
    "decode",
    "encode",
    "load",
    "register_kind",
    "registered_kinds",
    "save_model",
]
