"""Tests for promp.io: bit-exact round trips and hostile model files."""

from __future__ import annotations

import base64
import json
import os
import pathlib
import pickle

import numpy as np
import pytest

import promp
from promp import GaussianBasis, ModelFileError, ProMP, SpeedProfilePhase, VonMisesBasis


def _model(seed=0, *, basis=None, n_dofs=2, **kw):
    rng = np.random.default_rng(seed)
    basis = GaussianBasis(5, margin=0.05) if basis is None else basis
    nw = n_dofs * basis.n_basis
    a = rng.standard_normal((nw, nw))
    kw.setdefault("duration", 1.3)
    return ProMP(
        basis=basis,
        weight_mean=rng.standard_normal(nw),
        weight_cov=a @ a.T / nw + 1e-3 * np.eye(nw),
        **kw,
    )


def _assert_same(p: ProMP, q: ProMP) -> None:
    assert q.basis == p.basis and type(q.basis) is type(p.basis)
    assert np.array_equal(q.weight_mean, p.weight_mean)
    assert np.array_equal(q.weight_cov, p.weight_cov)
    assert q.weight_mean.dtype == np.float64 and q.weight_mean.shape == p.weight_mean.shape
    assert q.duration == p.duration
    assert type(q.phase) is type(p.phase)
    for k, v in p.phase.to_dict().items():
        assert np.array_equal(np.asarray(q.phase.to_dict()[k]), np.asarray(v))
    if p.observation_noise is None:
        assert q.observation_noise is None
    else:
        assert np.array_equal(q.observation_noise, p.observation_noise)
    assert q.dof_names == p.dof_names
    assert q.fit_info == p.fit_info
    assert len(q.via_points) == len(p.via_points)
    for a, b in zip(p.via_points, q.via_points, strict=True):
        assert a.t == b.t and a.dofs == b.dofs
        for name in ("position", "velocity", "position_std", "velocity_std"):
            va, vb = getattr(a, name), getattr(b, name)
            assert (va is None and vb is None) or np.array_equal(va, vb), name
    t = np.linspace(0, p.duration, 7)
    assert np.array_equal(q.trajectory(t).cov, p.trajectory(t).cov)


def _fitted():
    rng = np.random.default_rng(3)
    t = np.linspace(0, 1, 40)
    demos = [
        np.stack([np.sin(3 * t) * a, t * a], axis=1) + 0.01 * rng.standard_normal((40, 2))
        for a in (0.8, 1.0, 1.2, 0.9)
    ]
    return ProMP.fit(demos, GaussianBasis(6), dt=t[1], dof_names=["shoulder", "elbow"])


CASES = {
    "plain": lambda: _model(0),
    "noise_and_names": lambda: _model(1, observation_noise=[0.1, 0.02], dof_names=("a", "b")),
    "fitted": _fitted,
    "conditioned": lambda: _fitted().condition(0.5, position=[0.3, 0.2], position_std=0.0),
    "batched": lambda: _model(2).condition(
        0.6, position=np.arange(8.0).reshape(4, 2) / 8, position_std=0.01
    ),
    "speed_profile": lambda: _model(
        3, duration=None, phase=SpeedProfilePhase([0, 0.3, 1.1], [1.0, 2.5, 0.7])
    ),
    "von_mises": lambda: _model(4, basis=VonMisesBasis(6, concentration=2.5), n_dofs=3),
    "retimed": lambda: _model(5).retimed(2.7),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_round_trip_is_bit_exact(case, tmp_path):
    p = CASES[case]()
    f = tmp_path / "model.json"
    p.save(str(f))
    q = promp.load(f)  # a pathlib.Path is fine too
    _assert_same(p, q)
    # and again: the file of the loaded model is the same file
    g = tmp_path / "again.json"
    q.save(g)
    assert f.read_bytes() == g.read_bytes()
    assert not list(tmp_path.glob("*.tmp"))


def test_round_trip_fit_info_with_non_finite_and_arrays(tmp_path):
    p = _model(
        6,
        fit_info={
            "ll": float("-inf"),
            "hist": [1.5, float("nan")],
            "n": 3,
            "arr": np.arange(3.0),
            "note": "x",
        },
    )
    f = tmp_path / "m.json"
    p.save(f)
    q = promp.load(f)
    extra = q.fit_info.extra  # entries that are no FitInfo field are kept as plain data
    assert extra["ll"] == float("-inf") and extra["n"] == 3
    assert np.isnan(extra["hist"][1]) and extra["hist"][0] == 1.5
    assert np.array_equal(extra["arr"], np.arange(3.0))
    assert extra["note"] == "x"
    json.loads(f.read_text())  # strict JSON (no NaN/Infinity literals written)
    assert "NaN" not in f.read_text() and "Infinity" not in f.read_text()


def test_file_is_versioned_json(tmp_path):
    f = tmp_path / "m.json"
    _model(7).save(f)
    doc = json.loads(f.read_text())
    assert doc["format"] == "promp-model" and doc["version"] == 1
    assert doc["model"]["weight_mean"]["dtype"] == "<f8"


def test_save_rejects_non_primitive(tmp_path):
    from promp.io import save_model

    with pytest.raises(TypeError, match=r"`model` must be a ProMP.*, got dict"):
        save_model({"a": 1}, tmp_path / "x.json")


# ---------------------------------------------------------------------------------- hostile
def _doc(tmp_path) -> dict:
    f = tmp_path / "good.json"
    _model(8).save(f)
    return json.loads(f.read_text())


def _write(tmp_path, content, name="bad.json") -> pathlib.Path:
    f = tmp_path / name
    if isinstance(content, bytes):
        f.write_bytes(content)
    elif isinstance(content, str):
        f.write_text(content)
    else:
        f.write_text(json.dumps(content))
    return f


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        promp.load(tmp_path / "nope.json")


@pytest.mark.parametrize(
    "content, match",
    [
        ("hello", "not a promp model file \\(not JSON"),
        (b"\xff\xfe\x00\x01garbage", "not a promp model file \\(not JSON"),
        ("", "not JSON"),
        ("[1, 2]", "no format 'promp-model'"),
        ('{"format": "other", "version": 1, "model": {}}', "no format 'promp-model'"),
        ('{"format": "promp-model", "version": 2, "model": {}}', "format version 2, newer"),
        ('{"format": "promp-model", "version": "1", "model": {}}', "`version` must be a positive"),
        ('{"format": "promp-model", "version": true, "model": {}}', "`version` must be a positive"),
        ('{"format": "promp-model", "version": 0, "model": {}}', "`version` must be a positive"),
        ('{"format": "promp-model", "version": 1, "model": [1]}', "`model` must be an object"),
        ('{"format": "promp-model", "version": 1, "model": {}}', "invalid model content"),
    ],
)
def test_hostile_headers(tmp_path, content, match):
    with pytest.raises(ModelFileError, match=match):
        promp.load(_write(tmp_path, content))


def _with(doc, key, value):
    doc = json.loads(json.dumps(doc))
    doc["model"][key] = value
    return doc


def _arr(shape, data, dtype="<f8"):
    return {"__array__": True, "dtype": dtype, "shape": shape, "data": data}


def test_array_shape_larger_than_data(tmp_path):
    doc = _doc(tmp_path)
    good = doc["model"]["weight_mean"]
    for shape in ([11], [10**12], [4, 10**9]):
        f = _write(tmp_path, _with(doc, "weight_mean", _arr(shape, good["data"])))
        with pytest.raises(ModelFileError, match=r"needs (more data than is present|\d+ bytes)"):
            promp.load(f)
    short = base64.b64encode(np.zeros(9).tobytes()).decode()
    with pytest.raises(ModelFileError, match=r"needs 80 bytes, file holds 72"):
        promp.load(_write(tmp_path, _with(doc, "weight_mean", _arr([10], short))))


@pytest.mark.parametrize(
    "entry, match",
    [
        (_arr([10], "!!!not base64!!!" * 8), "not valid base64"),
        (_arr([10], "é" * 120), "not valid base64"),
        (_arr([10], 12345), "array data must be a base64 string"),
        (_arr([-1], ""), "array shape must be a list"),
        (_arr([1.5], ""), "array shape must be a list"),
        (_arr("10", ""), "array shape must be a list"),
        (_arr([1, 1, 1, 1, 10], ""), "array shape must be a list"),
        (_arr([10], "", dtype="|O"), "malformed array entry"),
        (
            {"__array__": True, "dtype": "<f8", "shape": [1], "data": "", "extra": 1},
            "malformed array entry",
        ),
    ],
)
def test_malformed_arrays(tmp_path, entry, match):
    f = _write(tmp_path, _with(_doc(tmp_path), "weight_mean", entry))
    with pytest.raises(ModelFileError, match=match):
        promp.load(f)


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("weight_mean", "a string", r"invalid model content: `weight_mean` must be an array"),
        ("weight_mean", [1.0, "x"], r"invalid model content: `weight_mean` must be an array"),
        ("weight_mean", {"a": 1}, r"invalid model content: `weight_mean` must be an array"),
        ("weight_mean", None, r"invalid model content: `weight_mean` must be an array"),
        ("weight_cov", [[1.0, 2.0], [3.0, 4.0]], r"invalid model content: `weight_cov` must have"),
        ("basis", "gaussian", "invalid model content: `basis` and `phase` must be objects"),
        ("basis", {"kind": "rbf"}, "invalid model content: `basis.kind` must be"),
        (
            "basis",
            {"kind": "gaussian", "n_basis": "5", "width": 0.1, "margin": 0.0},
            "invalid model content: `n_basis` must be an integer",
        ),
        ("basis", {"kind": "gaussian"}, "invalid model content: 'n_basis'"),
        ("phase", {"kind": "linear", "duration": -1.0}, "invalid model content: `duration` must"),
        (
            "phase",
            {"kind": "speed_profile", "times": "x", "speeds": [1]},
            "invalid model content: `times` must be an array",
        ),
        ("observation_noise", [-1.0, 0.1], "invalid model content: `observation_noise` must be"),
        ("dof_names", 7, "invalid model content"),
    ],
)
def test_wrong_types_and_values(tmp_path, key, value, match):
    f = _write(tmp_path, _with(_doc(tmp_path), key, value))
    with pytest.raises(ModelFileError, match=match):
        promp.load(f)


def test_non_psd_and_non_finite_content(tmp_path):
    doc = _doc(tmp_path)
    n = len(doc["model"]["weight_cov"]["shape"]) and doc["model"]["weight_cov"]["shape"][0]
    bad = -np.eye(n)
    f = _write(
        tmp_path,
        _with(
            doc, "weight_cov", _arr([n, n], base64.b64encode(bad.astype("<f8").tobytes()).decode())
        ),
    )
    with pytest.raises(ModelFileError, match="`weight_cov` must be positive semi-definite"):
        promp.load(f)
    nan = np.full(n, np.nan)
    f = _write(
        tmp_path,
        _with(
            doc, "weight_mean", _arr([n], base64.b64encode(nan.astype("<f8").tobytes()).decode())
        ),
    )
    with pytest.raises(ModelFileError, match="`weight_mean` must be finite"):
        promp.load(f)
    text = json.dumps(_with(doc, "observation_noise", [0.1, 0.2])).replace("0.1", "NaN")
    with pytest.raises(ModelFileError, match="`observation_noise` must be finite"):
        promp.load(_write(tmp_path, text))


def test_malformed_float_entry(tmp_path):
    doc = _doc(tmp_path)
    for value in (["inf"], "not a float", "1e400", 3):
        f = _write(tmp_path, _with(doc, "fit_info", {"ll": {"__float__": value}}))
        with pytest.raises(ModelFileError, match="malformed float entry"):
            promp.load(f)


class _Boom:
    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def test_pickle_is_rejected_and_never_unpickled(tmp_path):
    marker = tmp_path / "pwned"
    payload = pickle.dumps(_Boom(str(marker)))
    for proto_payload in (payload, pickle.dumps(_Boom(str(marker)), protocol=0)):
        with pytest.raises(ModelFileError, match="not JSON"):
            promp.load(_write(tmp_path, proto_payload, "model.pkl"))
    # a pickle smuggled in as array bytes with an object dtype
    data = base64.b64encode(payload).decode()
    doc = _with(_doc(tmp_path), "weight_mean", _arr([1], data, dtype="|O"))
    with pytest.raises(ModelFileError, match="malformed array entry"):
        promp.load(_write(tmp_path, doc))
    # an .npy file with an object array (np.load would need allow_pickle)
    npy = tmp_path / "m.npy"
    np.save(npy, np.array([_Boom(str(marker))], dtype=object), allow_pickle=True)
    with pytest.raises(ModelFileError, match="not JSON"):
        promp.load(npy)
    assert not marker.exists()


@pytest.mark.parametrize("depth", [600, 5000, 200_000])
def test_deep_nesting(tmp_path, depth):
    doc = _doc(tmp_path)
    text = json.dumps(doc)
    nested = "[" * depth + "]" * depth
    # nesting inside the model body (decoded) and at the top level
    inner = text.replace('"fit_info": null', '"fit_info": ' + nested)
    with pytest.raises(ModelFileError, match="nesting too deep"):
        promp.load(_write(tmp_path, inner))
    deep_dict = '{"a": ' * depth + "1" + "}" * depth
    inner = text.replace('"fit_info": null', '"fit_info": ' + deep_dict)
    with pytest.raises(ModelFileError, match="nesting too deep"):
        promp.load(_write(tmp_path, inner))


def test_moderate_nesting_in_fit_info_is_kept(tmp_path):
    nested: list = []
    for _ in range(50):
        nested = [nested]
    p = _model(9, fit_info={"deep": nested})
    f = tmp_path / "m.json"
    p.save(f)
    assert promp.load(f).fit_info.extra == {"deep": nested}


def test_load_does_not_follow_a_directory(tmp_path):
    d = tmp_path / "dir.json"
    os.mkdir(d)
    with pytest.raises(OSError):
        promp.load(d)


# ---------------------------------------------------------------------------------- kinds
class _Toy:
    """A stand-in for another value type (a mixture, a contextual ProMP) plugging into io."""

    def __init__(self, a):
        self.a = np.asarray(a, dtype=float)

    def to_dict(self):
        return {"a": self.a}

    @classmethod
    def from_dict(cls, d):
        if "a" not in d:
            raise KeyError("a")
        return cls(d["a"])


def test_registered_kind_round_trips_and_is_named_in_the_file(tmp_path):
    from promp.io import register_kind, registered_kinds, save_model

    register_kind("toy-kind", _Toy)
    try:
        f = tmp_path / "toy.json"
        save_model(_Toy([1.5, -2.0]), f)
        assert json.loads(f.read_text())["kind"] == "toy-kind"
        got = promp.load(f)
        assert isinstance(got, _Toy) and np.array_equal(got.a, [1.5, -2.0])
        with pytest.raises(ModelFileError, match="holds a _Toy, not a ProMP"):
            ProMP.load(f)
        assert registered_kinds()["toy-kind"] is _Toy
    finally:
        from promp.io import model as io_model

        io_model._KINDS.pop("toy-kind", None)


def test_promp_files_say_their_kind_and_old_files_without_kind_load(tmp_path):
    p = _model(3)
    f = tmp_path / "m.json"
    p.save(f)
    doc = json.loads(f.read_text())
    assert doc["kind"] == "promp"
    del doc["kind"]  # a file written before kinds existed
    f.write_text(json.dumps(doc))
    _assert_same(p, promp.load(f))
    _assert_same(p, ProMP.load(f))


@pytest.mark.parametrize("kind", ["no-such-kind", 3, None])
def test_unknown_kind_is_a_model_file_error(tmp_path, kind):
    doc = _doc(tmp_path)
    doc["kind"] = kind
    f = _write(tmp_path, json.dumps(doc))
    with pytest.raises(ModelFileError, match="unknown model kind"):
        promp.load(f)


def test_register_kind_validates():
    from promp.io import register_kind

    with pytest.raises(TypeError, match="`kind` must be a str"):
        register_kind(3, _Toy)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="`kind` must be lowercase"):
        register_kind("Bad Kind", _Toy)
    with pytest.raises(TypeError, match="`cls` must be a class with to_dict"):
        register_kind("toy-kind", object)
    with pytest.raises(TypeError, match="`cls` must be a class with to_dict"):
        register_kind("toy-kind", _Toy([1.0]))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="already registered for ProMP"):
        register_kind("promp", _Toy)
