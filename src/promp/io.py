"""Versioned model files (JSON, never pickle).

A model file is a JSON object ``{"format": "promp-model", "version": 1, ...}``. Arrays are
stored as ``{"dtype": "<f8", "shape": [...], "data": base64}`` of little-endian float64 bytes,
so a round trip is bit-exact. Loading checks every type, every size against the bytes actually
present (a file cannot make the loader allocate more than it contains) and refuses newer
versions; it never executes code.
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import os
from typing import Any

import numpy as np

from .primitive import ProMP

FORMAT = "promp-model"
VERSION = 1
MAX_FILE_BYTES = 1 << 30


class ModelFileError(ValueError):
    """A model file that is corrupt, hostile, or from a newer format version."""


def _encode(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        a = np.require(x, dtype="<f8", requirements="C")  # keeps 0-d arrays 0-d
        return {
            "__array__": True,
            "dtype": "<f8",
            "shape": list(a.shape),
            "data": base64.b64encode(a.tobytes()).decode("ascii"),
        }
    if isinstance(x, dict):
        return {str(k): _encode(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_encode(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return {"__float__": repr(x)}
    return x


def _decode(x: Any, where: str, budget: list[int]) -> Any:
    if isinstance(x, dict):
        if x.get("__array__") is True:
            if set(x) != {"__array__", "dtype", "shape", "data"} or x["dtype"] != "<f8":
                raise ModelFileError(f"{where}: malformed array entry")
            shape, data = x["shape"], x["data"]
            if (
                not isinstance(shape, list)
                or len(shape) > 4
                or not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s for s in shape)
            ):
                raise ModelFileError(f"{where}: array shape must be a list of <= 4 sizes >= 0")
            if not isinstance(data, str):
                raise ModelFileError(f"{where}: array data must be a base64 string")
            count = math.prod(shape)
            if count * 8 > len(data):  # base64 is 4/3 of the bytes: cheap upper bound first
                raise ModelFileError(f"{where}: shape {shape} needs more data than is present")
            try:
                raw = base64.b64decode(data.encode("ascii"), validate=True)
            except (binascii.Error, UnicodeEncodeError):
                raise ModelFileError(f"{where}: array data is not valid base64") from None
            if len(raw) != count * 8:
                raise ModelFileError(
                    f"{where}: shape {shape} needs {count * 8} bytes, file holds {len(raw)}"
                )
            budget[0] -= len(raw)
            if budget[0] < 0:
                raise ModelFileError("model file arrays exceed the size limit")
            try:
                return np.frombuffer(raw, dtype="<f8").reshape(shape).astype(np.float64)
            except ValueError as exc:  # e.g. a zero-size shape with an absurd dimension
                raise ModelFileError(f"{where}: no array of shape {shape} ({exc})") from None
        if set(x) == {"__float__"}:
            if x["__float__"] not in ("inf", "-inf", "nan"):  # what _encode writes
                raise ModelFileError(f"{where}: malformed float entry")
            return float(x["__float__"])
        return {k: _decode(v, f"{where}.{k}", budget) for k, v in x.items()}
    if isinstance(x, list):
        return [_decode(v, f"{where}[{i}]", budget) for i, v in enumerate(x)]
    return x


def save_model(model: ProMP, path: str | os.PathLike[str]) -> None:
    """Write ``model`` to ``path`` (JSON)."""
    if not isinstance(model, ProMP):
        raise TypeError(f"`model` must be a ProMP, got {type(model).__name__}")
    doc = {"format": FORMAT, "version": VERSION, "model": _encode(model.to_dict())}
    tmp = f"{os.fspath(path)}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(doc, f, allow_nan=False)
    os.replace(tmp, path)


def load(path: str | os.PathLike[str]) -> Any:
    """Read a model file written by :meth:`ProMP.save`.

    Raises
    ------
    FileNotFoundError
        No such file.
    ModelFileError
        Not a promp model, a newer format version, corrupt or hostile content.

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
    body = doc.get("model")
    if not isinstance(body, dict):
        raise ModelFileError(f"{p!r}: `model` must be an object")
    try:
        data = _decode(body, "model", [MAX_FILE_BYTES])
    except RecursionError:
        raise ModelFileError(f"{p!r}: nesting too deep") from None
    try:
        kind = data.get("kind")
        if kind in ("promp-mixture", "contextual-promp"):  # values above ProMP (issue 12)
            from .contextual import ContextualProMP
            from .mixture import ProMPMixture

            return (ProMPMixture if kind == "promp-mixture" else ContextualProMP).from_dict(data)
        basis, phase = data["basis"], data["phase"]
        if not isinstance(basis, dict) or not isinstance(phase, dict):
            raise TypeError("`basis` and `phase` must be objects")
        return ProMP.from_dict(data)
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"{p!r}: invalid model content: {exc}") from None
