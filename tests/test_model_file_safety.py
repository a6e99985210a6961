"""Loading a model file never executes code and never allocates more than the file justifies.

Complements ``tests/test_io.py`` (every hostile-file error message): here the payloads are
armed (unpickling them *would* create a marker file through ``os.system``, which the tests
show), every code-running door is replaced by a tripwire during the load, and memory is
measured with ``tracemalloc``.
"""

from __future__ import annotations

import base64
import json
import os
import pickle
import re
import shlex
import subprocess
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import promp
from promp import GaussianBasis, ModelFileError, ProMP
from promp.cli import main as cli_main
from promp.demos_io import DemoFileError, read_demos


class _Payload:
    """Unpickling this runs ``os.system("touch <marker>")``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (os.system, (f"touch {shlex.quote(str(self.marker))}",))


def _model(n_basis: int = 5, n_dofs: int = 2) -> ProMP:
    rng = np.random.default_rng(0)
    nw = n_basis * n_dofs
    a = rng.standard_normal((nw, nw))
    return ProMP(
        basis=GaussianBasis(n_basis),
        weight_mean=rng.standard_normal(nw),
        weight_cov=a @ a.T / nw + 0.1 * np.eye(nw),
        duration=1.0,
    )


def _doc(tmp: Path, model: ProMP | None = None) -> dict[str, Any]:
    f = tmp / "good.json"
    (model or _model()).save(f)
    return json.loads(f.read_text())


def _arr(shape: list[int], raw: bytes, dtype: str = "<f8") -> dict[str, Any]:
    return {
        "__array__": True,
        "dtype": dtype,
        "shape": shape,
        "data": base64.b64encode(raw).decode("ascii"),
    }


@pytest.fixture
def tripwires(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Replace every way to run code from data with a recorder that refuses."""
    calls: list[str] = []

    def trip(name: str) -> Any:
        def refuse(*args: Any, **kwargs: Any) -> Any:
            calls.append(name)
            raise AssertionError(f"{name} called while loading")

        return refuse

    for mod, names in (
        (pickle, ("loads", "load", "Unpickler")),
        (os, ("system", "popen", "execv", "execve", "spawnv")),
        (subprocess, ("Popen", "run", "call", "check_output")),
        (np, ("load",)),
    ):
        for name in names:
            monkeypatch.setattr(mod, name, trip(f"{mod.__name__}.{name}"))
    return calls


def _payloads(marker: Path) -> list[bytes]:
    return [pickle.dumps(_Payload(marker), protocol=proto) for proto in (0, 2, 5)]


@pytest.fixture
def armed(tmp_path: Path) -> tuple[Path, list[bytes]]:
    """The marker file and payloads that would create it (made before the tripwires)."""
    marker = tmp_path / "pwned"
    return marker, _payloads(marker)


def test_the_payload_is_armed(tmp_path: Path) -> None:
    # the tests below can fail: unpickling the payload does run os.system
    marker = tmp_path / "armed"
    pickle.loads(_payloads(marker)[0])  # noqa: S301 - our own payload, on purpose
    assert marker.exists()


def test_a_pickle_file_is_never_unpickled(
    tmp_path: Path, armed: tuple[Path, list[bytes]], tripwires: list[str]
) -> None:
    marker, payloads = armed
    for i, payload in enumerate(payloads):
        for name in (f"m{i}.json", f"m{i}.pkl", f"m{i}.npy"):
            f = tmp_path / name
            f.write_bytes(payload)
            with pytest.raises(ModelFileError, match="not a promp model file"):
                promp.load(f)
    assert not marker.exists() and tripwires == []


def test_pickle_smuggled_into_a_model_file_is_never_unpickled(
    tmp_path: Path, armed: tuple[Path, list[bytes]], tripwires: list[str]
) -> None:
    marker, payloads = armed
    payload = payloads[2]
    doc = _doc(tmp_path)
    hostile = []
    for key in ("weight_mean", "weight_cov", "basis", "phase", "fit_info", "observation_noise"):
        for dtype in ("|O", "<f8", "pickle"):  # an object dtype, or the bytes read as floats
            d = json.loads(json.dumps(doc))
            d["model"][key] = _arr([len(payload) // 8], payload[: len(payload) // 8 * 8], dtype)
            hostile.append(d)
        d = json.loads(json.dumps(doc))
        d["model"][key] = base64.b64encode(payload).decode()  # a bare base64 string
        hostile.append(d)
    for i, d in enumerate(hostile):
        f = tmp_path / f"h{i}.json"
        f.write_text(json.dumps(d))
        try:
            q = promp.load(f)
        except ModelFileError:
            continue
        # accepted only as inert data (a FitInfo's unknown entries): no objects
        info = q.fit_info
        assert info is None or all(isinstance(v, (str, np.ndarray)) for v in info.extra.values()), (
            type(info)
        )
    assert not marker.exists() and tripwires == []


def test_reduce_style_json_stays_inert_data(tmp_path: Path, tripwires: list[str]) -> None:
    """jsonpickle-style objects (``py/reduce``, ``py/object``) are never resolved or called."""
    marker = tmp_path / "pwned"
    cmd = f"touch {shlex.quote(str(marker))}"
    styles: list[Any] = [
        {"py/reduce": [{"py/function": "os.system"}, {"py/tuple": [cmd]}]},
        {"py/object": "os.system", "py/state": cmd},
        {"__reduce__": ["os.system", [cmd]]},
        {"__class__": "subprocess.Popen", "args": [cmd]},
        {"__array__": True, "dtype": "<f8", "shape": [1], "data": "", "__reduce__": cmd},
    ]
    doc = _doc(tmp_path)
    for i, style in enumerate(styles):
        d = json.loads(json.dumps(doc))
        d["model"]["fit_info"] = style
        f = tmp_path / f"info{i}.json"
        f.write_text(json.dumps(d))
        try:
            q = promp.load(f)
        except ModelFileError:  # the malformed __array__ entry
            continue
        assert q.fit_info is not None
        assert q.fit_info.extra == style  # plain dicts, lists and strings, as written
        for key in ("basis", "phase", "weight_mean"):
            d2 = json.loads(json.dumps(doc))
            d2["model"][key] = style
            g = tmp_path / f"{key}{i}.json"
            g.write_text(json.dumps(d2))
            with pytest.raises(ModelFileError):
                promp.load(g)
    assert not marker.exists() and tripwires == []


def test_cli_and_demonstration_files_never_unpickle(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = tmp_path / "pwned"
    model = tmp_path / "m.json"
    model.write_bytes(_payloads(marker)[2])
    assert cli_main(["info", str(model)]) == 2
    assert cli_main(["sample", str(model), "-n", "2", "-o", str(tmp_path / "s.csv")]) == 2
    npy = tmp_path / "d.npy"
    np.save(npy, np.array([_Payload(marker)], dtype=object), allow_pickle=True)
    with pytest.raises(DemoFileError, match="holds Python objects"):
        read_demos([npy], dt=0.1)
    npz = tmp_path / "d.npz"
    np.savez(npz, positions=np.array([_Payload(marker)], dtype=object))
    with pytest.raises(DemoFileError, match="holds Python objects"):
        read_demos([npz], dt=0.1)
    assert cli_main(["fit", str(npy), "--dt", "0.1", "-o", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("promp: error:") == 3 and "Traceback" not in err
    assert not marker.exists()


# ---------------------------------------------------------------------------------- memory
def _peak(f: Path) -> tuple[int, BaseException | None]:
    """tracemalloc peak (bytes) of ``promp.load(f)`` and the error it raised."""
    error: BaseException | None = None
    tracemalloc.start()
    try:
        promp.load(f)
    except ModelFileError as exc:
        error = exc
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak, error


ABSURD = [[10**9, 10**9], [10**12], [10**6] * 4, [2**62], [3, 10**18], [0, 10**30]]


@pytest.mark.parametrize("shape", ABSURD, ids=[str(s) for s in ABSURD])
@pytest.mark.parametrize("where", ["weight_mean", "weight_cov", "fit_info"])
def test_absurd_array_sizes_fail_without_allocating(
    tmp_path: Path, shape: list[int], where: str
) -> None:
    doc = _doc(tmp_path)
    entry = _arr(shape, bytes(16))
    doc["model"][where] = {"a": entry} if where == "fit_info" else entry
    f = tmp_path / "h.json"
    f.write_text(json.dumps(doc))
    _peak(tmp_path / "good.json")  # warm up: imports and caches are not the file's doing
    peak, error = _peak(f)
    assert isinstance(error, ModelFileError), error
    assert re.search(
        r"needs (more data than is present|\d+ bytes, file holds)|no array of "
        r"shape",
        str(error),
    ), error
    size = f.stat().st_size
    assert peak < 10 * size, (peak, size)


def test_a_valid_load_allocates_in_proportion_to_the_file(tmp_path: Path) -> None:
    f = tmp_path / "big.json"
    _model(n_basis=30, n_dofs=2).save(f)  # a 60 x 60 covariance: ~40 KB of JSON
    promp.load(f)
    peak, error = _peak(f)
    assert error is None
    size = f.stat().st_size
    assert size > 30_000 and peak < 10 * size, (peak, size)  # measured ~6x


def test_a_large_file_is_refused_before_reading(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import promp.io.model as pio

    f = tmp_path / "big.json"
    f.write_bytes(b" " * 4096)
    monkeypatch.setattr(pio, "MAX_FILE_BYTES", 1024)
    tracemalloc.start()
    with pytest.raises(ModelFileError, match=r"is 4096 bytes, more than the 1024 limit"):
        promp.load(f)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 4096  # never read


def test_huge_numbers_and_deep_nesting_are_model_file_errors(tmp_path: Path) -> None:
    text = json.dumps(_doc(tmp_path))
    for value, match in (("1" * 5000, "not JSON"), ("[" * 100_000 + "]" * 100_000, "deep")):
        f = tmp_path / "n.json"
        f.write_text(text.replace('"fit_info": null', f'"fit_info": {value}'))
        with pytest.raises(ModelFileError, match=match):
            promp.load(f)
