"""The ``promp`` command line with real-log CSV files and the new plot options (issue 13)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import promp
from promp.cli import main

REACH = sorted(
    str(p) for p in (Path(__file__).resolve().parents[1] / "examples/data/reach").glob("*.csv")
)
PNG = b"\x89PNG\r\n\x1a\n"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _logs(tmp_path: Path) -> tuple[list[str], list[np.ndarray], list[np.ndarray]]:
    """Semicolon-separated, header-less, CRLF, BOM, comments, shuffled rows with duplicates."""
    gen = np.random.default_rng(3)
    files, demos, times = [], [], []
    for i in range(4):
        t = np.linspace(0.0, 1.0, 25) + 5.0
        y = np.stack([np.sin(np.pi * (t - 5)) * gen.normal(1, 0.1), t - 5, np.cos(t)], axis=1)
        rows = np.c_[t, y, np.full(25, np.nan)][np.r_[gen.permutation(25), [0, 1]]]
        lines = ["# robot log", *(";".join(f"{v!r}" for v in r) for r in rows.tolist())]
        path = tmp_path / f"log{i}.csv"
        path.write_bytes(("\ufeff" + "\r\n".join(lines) + "\r\n").encode())
        files.append(str(path))
        demos.append(y)
        times.append(t)
    return files, demos, times


def test_fit_real_logs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    files, demos, times = _logs(tmp_path)
    out = str(tmp_path / "m.json")
    base = ["fit", *files, "-o", out, "--n-basis", "6", "--no-header", "--time-column", "0"]
    code, _, err = run(capsys, *base, "--columns", "1,2,3")
    assert code == 2 and err.count("\n") == 1
    assert "must be strictly increasing" in err and "--sort-time" in err
    code, stdout, err = run(capsys, *base, "--columns", "1,2,3", "--sort-time")
    assert code == 0, err
    assert "--sort-time: sorted 4 file(s) by time, dropped 8 duplicate row(s)" in err
    assert "wrote" in stdout
    # the same model as fitting the clean arrays in Python
    want = promp.ProMP.fit(demos, promp.GaussianBasis(6), times=times)
    got = promp.load(out)
    assert_array_equal(got.weight_mean, want.weight_mean)
    # the NaN column 4 is read only when asked for
    code, _, err = run(capsys, *base, "--columns", "1,4", "--sort-time")
    assert code == 2 and re.search(r"line \d+, column 4: nan", err)


def test_fit_delimiter_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "tab.csv"
    f.write_text("t\tx\n0\t1\n0.5\t2\n1\t1.5\n", encoding="utf-8")
    out = str(tmp_path / "m.json")
    for name in ("tab", "\\t", "\t"):
        code, _, err = run(capsys, "fit", str(f), "-o", out, "--n-basis", "2", "--delimiter", name)
        assert code == 0, err
    code, _, err = run(capsys, "fit", str(f), "-o", out, "--n-basis", "2", "--delimiter", ";")
    assert code == 2 and "no DoF columns left" not in err and err.count("\n") == 1


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (
            ["--delimiter", "|"],
            r"^promp: error: argument --delimiter: expected ',', ';' or 'tab', got '\|'",
        ),
        (
            ["--no-header", "--columns", "shoulder,elbow"],
            r"^promp: error: with `header=False` \(--no-header\) columns are addressed by index"
            r" \(0, 1, \.\.\.\), got the name 'shoulder'",
        ),
        (
            ["--no-header", "--time-column", "t"],
            r"^promp: error: with `header=False` \(--no-header\) the time column is addressed",
        ),
    ],
)
def test_fit_bad_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], match: str
) -> None:
    code, out, err = run(capsys, "fit", *REACH, "-o", str(tmp_path / "m.json"), *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and re.search(match, err), err


@pytest.fixture(scope="module")
def reach(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("reach")
    model, via = str(root / "reach.json"), str(root / "via.json")
    assert main(["fit", *REACH, "-o", model, "--n-basis", "10"]) == 0
    argv = ["condition", model, "-o", via, "--at", "2.0", "--velocity", "0,0,0"]
    assert main([*argv, "--velocity-std", "0.01"]) == 0
    return {"model": model, "via": via}


def test_plot_prior(
    reach: dict[str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "p.png"
    code, _, err = run(
        capsys, "plot", reach["via"], "--prior", reach["model"], "--demos", *REACH, "-o", str(out)
    )
    assert code == 0, err
    assert out.read_bytes()[:8] == PNG


def test_plot_xy(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gen = np.random.default_rng(5)
    t = np.linspace(0.0, 1.0, 30)
    files = []
    for i in range(4):
        y = np.c_[np.cos(np.pi * t), np.sin(np.pi * t)] * gen.normal(1.0, 0.05)
        f = tmp_path / f"xy{i}.csv"
        np.savetxt(f, np.c_[t, y], delimiter=",", header="t,x,y", comments="")
        files.append(str(f))
    model = str(tmp_path / "xy.json")
    assert main(["fit", *files, "-o", model, "--n-basis", "6"]) == 0
    out = tmp_path / "xy.png"
    code, _, err = run(capsys, "plot", model, "--xy", "--demos", *files, "-o", str(out))
    assert code == 0, err
    assert out.read_bytes()[:8] == PNG


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--prior", "nope.json"], r"^promp: error: --prior: model file not found: 'nope\.json'$"),
        (["--xy"], r"^promp: error: --xy needs a model with 2 DoFs, .* has 3 DoFs"),
    ],
)
def test_plot_bad_options(
    reach: dict[str, str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    match: str,
) -> None:
    out = tmp_path / "p.png"
    code, _, err = run(capsys, "plot", reach["via"], "-o", str(out), *argv)
    assert code == 2 and err.count("\n") == 1 and re.search(match, err.strip()), err
    assert not out.exists()


def test_plot_prior_with_other_dofs(
    reach: dict[str, str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = promp.ProMP(
        basis=promp.GaussianBasis(3), weight_mean=np.zeros(3), weight_cov=np.eye(3), duration=1.0
    )
    other.save(tmp_path / "o.json")
    code, _, err = run(
        capsys,
        "plot",
        reach["via"],
        "--prior",
        str(tmp_path / "o.json"),
        "-o",
        str(tmp_path / "p.png"),
    )
    assert code == 2 and "has 1 DoF, the model has 3 DoFs" in err
