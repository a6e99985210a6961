"""Encoding of plain data (dicts, lists, numbers, float64 arrays) for JSON model files.

Arrays are stored as ``{"__array__": true, "dtype": "<f8", "shape": [...], "data": base64}`` of
little-endian float64 bytes, so a round trip is bit-exact; non-finite floats as
``{"__float__": "inf"}``. Decoding checks every entry's type and every size against the bytes
actually present (a file cannot make the loader allocate more than it contains).
"""

from __future__ import annotations

import base64
import binascii
import math
from typing import Any

import numpy as np


class ModelFileError(ValueError):
    """A model file that is corrupt, hostile, or from a newer format version."""


def encode(x: Any) -> Any:
    """JSON-ready form of plain data: arrays as base64 of little-endian float64, bit-exact."""
    if isinstance(x, np.ndarray):
        a = np.require(x, dtype="<f8", requirements="C")  # keeps 0-d arrays 0-d
        return {
            "__array__": True,
            "dtype": "<f8",
            "shape": list(a.shape),
            "data": base64.b64encode(a.tobytes()).decode("ascii"),
        }
    if isinstance(x, dict):
        return {str(k): encode(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [encode(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return {"__float__": repr(x)}
    return x


def decode(x: Any, where: str, budget: list[int]) -> Any:
    """Inverse of :func:`encode`, checking every array entry; ``budget[0]`` bytes may be decoded.

    ``where`` names the entry in messages. Raises :class:`ModelFileError` for malformed
    entries, sizes the data cannot hold, or arrays beyond the budget.
    """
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
            if x["__float__"] not in ("inf", "-inf", "nan"):  # what encode writes
                raise ModelFileError(f"{where}: malformed float entry")
            return float(x["__float__"])
        return {k: decode(v, f"{where}.{k}", budget) for k, v in x.items()}
    if isinstance(x, list):
        return [decode(v, f"{where}[{i}]", budget) for i, v in enumerate(x)]
    return x
