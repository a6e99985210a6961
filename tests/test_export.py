"""Tests for ``promp export``: the per-step plan (and controller terms) as a CSV table."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import promp
from promp.cli import main


@pytest.fixture(scope="module")
def model_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    gen = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, 60)
    demos = [
        np.stack([a * np.sin(np.pi * t), b * t], axis=1) + 0.01 * gen.standard_normal((60, 2))
        for a, b in gen.normal(1.0, 0.1, (6, 2))
    ]
    model = promp.ProMP.fit(
        demos, promp.GaussianBasis(8), times=[t] * 6, dof_names=("shoulder", "elbow")
    )
    path = tmp_path_factory.mktemp("export") / "reach.json"
    model.save(path)
    return path


def _read(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(c) for c in r] for r in rows[1:]])


def test_export_columns_and_moments(model_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "plan.csv"
    assert main(["export", str(model_file), "--dt", "0.01", "-o", str(out)]) == 0
    header, table = _read(out)
    assert header == [
        "t",
        "shoulder",
        "shoulder_std",
        "shoulder_vel",
        "shoulder_vel_std",
        "elbow",
        "elbow_std",
        "elbow_vel",
        "elbow_vel_std",
    ]
    model = promp.load(model_file)
    t = np.arange(101) * 0.01
    assert_allclose(table[:, 0], t, rtol=0, atol=1e-15)
    dist = model.trajectory(t)
    # independent: the marginal variances are the diagonal of the per-step covariance
    var = np.diagonal(dist.cov, axis1=1, axis2=2)
    for d in range(2):
        assert_array_equal(table[:, 1 + 4 * d], dist.mean[:, d])
        assert_allclose(table[:, 2 + 4 * d] ** 2, var[:, d], rtol=1e-12, atol=1e-300)
        assert_array_equal(table[:, 3 + 4 * d], dist.mean[:, 2 + d])
        assert_allclose(table[:, 4 + 4 * d] ** 2, var[:, 2 + d], rtol=1e-12, atol=1e-300)


def test_exported_controller_reproduces_control(model_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "ctl.csv"
    assert main(["export", str(model_file), "--dt", "0.002", "-o", str(out), "--controller"]) == 0
    with open(out, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    model = promp.load(model_file)
    n = len(rows)
    assert n == 501
    ctl = promp.FeedbackController.from_trajectory(model.trajectory(np.arange(n) * 0.002))
    gen = np.random.default_rng(1)
    d = 2
    # what a robot loop in any language does: u_i = sum_j K_i_j y_j + k_i, from the table only
    for step in range(0, n, 37):
        y = gen.standard_normal(2 * d)
        row = rows[step]
        u = [
            sum(float(row[f"K_{i}_{j}"]) * y[j] for j in range(2 * d)) + float(row[f"k_{i}"])
            for i in range(d)
        ]
        assert_allclose(u, ctl.control(step, y), rtol=1e-12, atol=1e-12)


def test_unnamed_dofs_are_q(tmp_path: Path) -> None:
    model = promp.ProMP(
        basis=promp.GaussianBasis(4), weight_mean=np.zeros(4), weight_cov=np.eye(4), duration=0.5
    )
    model.save(tmp_path / "m.json")
    out = tmp_path / "p.csv"
    assert main(["export", str(tmp_path / "m.json"), "--dt", "0.2", "-o", str(out)]) == 0
    header, table = _read(out)
    assert header == ["t", "q0", "q0_std", "q0_vel", "q0_vel_std"]
    assert_allclose(table[:, 0], [0.0, 0.2, 0.4], rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--dt", "-0.002"], r"argument --dt: expected a finite number > 0, got '-0.002'"),
        (["--dt", "0"], r"argument --dt: expected a finite number > 0"),
        (["--dt", "abc"], r"argument --dt: expected a number > 0, got 'abc'"),
        (["--dt", "5"], r"--dt 5 is longer than the model's duration 1 s"),
        (["--dt", "1e-9"], r"gives 1000000001 steps over 1 s \(at most 10000000\)"),
        ([], r"the following arguments are required: --dt"),
    ],
)
def test_export_bad_input(
    model_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list, match: str
) -> None:
    out = tmp_path / "p.csv"
    assert main(["export", str(model_file), "-o", str(out), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("promp: error: ")
    assert re.search(match, err), err
    assert not out.exists()


def test_export_bad_files(
    model_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(["export", str(tmp_path / "no.json"), "--dt", "0.1", "-o", str(tmp_path / "a.csv")])
        == 2
    )
    assert "model file not found" in capsys.readouterr().err
    assert main(["export", str(model_file), "--dt", "0.1", "-o", str(tmp_path / "a.npy")]) == 2
    assert "must end in .csv" in capsys.readouterr().err
