"""`promp predict` and `promp fit --components` through `promp.cli.main`."""

from __future__ import annotations

import csv
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
from promp.cli import main


def _write(path: str, t: np.ndarray, y: np.ndarray, names: tuple[str, ...]) -> str:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", *names])
        for ti, row in zip(t, y, strict=True):
            w.writerow([repr(float(ti)), *(repr(float(v)) for v in row)])
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("predict")
    rng = np.random.default_rng(0)
    paths = []
    for i, dur in enumerate(rng.uniform(0.8, 1.25, 8)):
        t = np.linspace(0, dur, 50)
        z = t / dur
        a = rng.normal(1, 0.1)
        sign = 1 if i % 2 else -1  # two patterns, for the mixture
        y = np.c_[sign * a * np.sin(np.pi * z), a * z] + rng.normal(0, 0.005, (50, 2))
        paths.append(_write(os.fspath(d / f"demo{i}.csv"), t, y, ("hx", "ry")))
    model = os.fspath(d / "m.json")
    assert main(["fit", *paths, "-o", model, "--n-basis", "8"]) == 0
    return d, paths, model


def _read(path: str) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        header = next(csv.reader(f))
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


def test_predict_completes_the_unobserved_dof(files, capsys):
    d, _, model = files
    T, a = 1.1, 1.05
    t = np.linspace(0, 0.5 * T, 20)
    obs = _write(os.fspath(d / "obs.csv"), t, np.c_[a * np.sin(np.pi * t / T)], ("hx",))
    out = os.fspath(d / "completion.csv")
    capsys.readouterr()
    assert main(["predict", model, obs, "-o", out, "--steps", "30"]) == 0
    err = capsys.readouterr().err
    assert "estimated duration" in err
    header, table = _read(out)
    assert header == ["t", "hx_mean", "hx_std", "ry_mean", "ry_std"]
    assert table.shape == (30, 5)
    # the same numbers as the library
    p = promp.load(model)
    est = p.estimate_phase(np.c_[a * np.sin(np.pi * t / T)], t, dofs=["hx"])
    assert f"{est.duration:.4g} s" in err
    q = p.condition_on_observation(
        np.c_[a * np.sin(np.pi * t / T)], t, dofs=["hx"], duration=est.duration
    )
    traj = q.trajectory(np.linspace(0, est.duration, 30))
    assert_allclose(table[:, 3], traj.position_mean[:, 1], rtol=1e-9, atol=1e-12)
    assert_allclose(table[:, 4], traj.position_std[:, 1], rtol=1e-9, atol=1e-12)
    # a known duration
    assert main(["predict", model, obs, "-o", out, "--duration", "1.1"]) == 0
    assert "duration 1.1 s (given)" in capsys.readouterr().err


def test_fit_components_and_predict_with_a_mixture(files, capsys):
    d, paths, _ = files
    mix_path = os.fspath(d / "mix.json")
    assert main(["fit", *paths, "-o", mix_path, "--n-basis", "8", "--components", "2"]) == 0
    assert "mixture of 2" in capsys.readouterr().out
    mix = promp.load(mix_path)
    assert isinstance(mix, promp.ProMPMixture) and mix.n_components == 2
    t = np.linspace(0, 0.4, 15)
    obs = _write(os.fspath(d / "obs2.csv"), t, np.c_[np.sin(np.pi * t), t], ("hx", "ry"))
    out = os.fspath(d / "mix_completion.csv")
    assert main(["predict", mix_path, obs, "-o", out]) == 0
    assert "component weights" in capsys.readouterr().err
    _, table = _read(out)
    assert table.shape == (100, 5) and np.all(table[:, [2, 4]] >= 0)
    # commands that need one ProMP refuse a mixture in one line
    assert main(["sample", mix_path, "-n", "2", "-o", os.fspath(d / "s.csv")]) == 2
    assert "holds a ProMPMixture" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--components", "20"], "exceeds the 8 demonstrations"),
        (["--components", "2", "--method", "two_stage"], "needs --method em"),
        (["--components", "0"], "expected an integer >= 1"),
    ],
)
def test_fit_components_bad_input(files, capsys, args, message):
    d, paths, _ = files
    assert main(["fit", *paths, "-o", os.fspath(d / "x.json"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_predict_bad_input(files, capsys):
    d, _, model = files
    t = np.linspace(0, 0.3, 10)
    out = os.fspath(d / "o.csv")
    cases = [
        (_write(os.fspath(d / "b1.csv"), t, np.c_[t], ("zz",)), [], "column 'zz' is no DoF"),
        (_write(os.fspath(d / "b2.csv"), t - 1.0, np.c_[t], ("hx",)), [], "`t` must be >= 0"),
        (
            _write(os.fspath(d / "b3.csv"), t * 10, np.c_[t], ("hx",)),
            [],
            "longer than every candidate",
        ),
        (_write(os.fspath(d / "b4.csv"), t, np.c_[t], ("hx",)), ["--dofs", "q9"], "unknown DoF"),
        (os.fspath(d / "b1.csv"), ["-o", os.fspath(d / "o.npy")], "must end in .csv"),
        ("missing.csv", [], "missing.csv"),
    ]
    for obs, extra, message in cases:
        argv = ["predict", model, obs, "-o", out, *extra]
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, (argv, err)
    assert main(["predict", os.fspath(d / "none.json"), obs, "-o", out]) == 2
    assert "model file not found" in capsys.readouterr().err
