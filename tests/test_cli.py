"""Tests for the ``promp`` command line, driven through ``promp.cli.main``."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import types
import warnings
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import promp
from promp.cli import main

SRC = Path(__file__).resolve().parents[1] / "src"
PNG = b"\x89PNG\r\n\x1a\n"


def make_demos(n_demos: int = 5, *, seed: int = 0) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Two-DoF demos of different durations and lengths."""
    gen = np.random.default_rng(seed)
    demos, times = [], []
    for _ in range(n_demos):
        dur = gen.uniform(0.8, 1.2)
        t = np.linspace(0.0, dur, int(gen.integers(30, 50)))
        s = t / dur
        x = gen.normal(1.0, 0.1) * np.sin(np.pi * s) + 0.01 * gen.standard_normal(t.size)
        y = gen.normal(0.5, 0.1) * s + 0.01 * gen.standard_normal(t.size)
        demos.append(np.stack([x, y], axis=1))
        times.append(t)
    return demos, times


def write_csv(path: Path, header: list[str], data: np.ndarray) -> Path:
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return path


@pytest.fixture(scope="module")
def shared(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Demo CSV files and one EM model fitted from them by the CLI (read-only for tests)."""
    root = tmp_path_factory.mktemp("shared")
    demos, times = make_demos()
    files = [
        str(write_csv(root / f"demo{i}.csv", ["t", "x", "y"], np.c_[t, y]))
        for i, (t, y) in enumerate(zip(times, demos, strict=True))
    ]
    model = str(root / "model.json")
    assert main(["fit", *files, "-o", model, "--n-basis", "8"]) == 0
    return {"files": files, "demos": demos, "times": times, "model": model}


@pytest.fixture
def demo_files(shared: dict) -> tuple[list[str], list[np.ndarray], list[np.ndarray]]:
    return shared["files"], shared["demos"], shared["times"]


@pytest.fixture
def model_file(shared: dict) -> str:
    return str(shared["model"])


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


# --------------------------------------------------------------------------- fit
def test_fit_csv_time_column_matches_library(model_file: str, demo_files: tuple) -> None:
    _, demos, times = demo_files
    m = promp.load(model_file)
    ref = promp.ProMP.fit(demos, promp.GaussianBasis(8), times=times)
    assert m.dof_names == ("x", "y")
    assert m.fit_info is not None and m.fit_info.method == "em"
    assert m.fit_info.n_iter == ref.fit_info.n_iter
    assert_allclose(m.duration, np.mean([t[-1] - t[0] for t in times]), rtol=1e-12)
    assert_allclose(m.weight_mean, ref.weight_mean, rtol=1e-10, atol=1e-12)
    assert_allclose(m.weight_cov, ref.weight_cov, rtol=1e-8, atol=1e-14)
    assert_allclose(m.observation_noise, ref.observation_noise, rtol=1e-8)  # type: ignore[arg-type]


def test_fit_explicit_time_column_dt_and_columns(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demos, times = make_demos(4, seed=1)
    stamped = [
        str(write_csv(tmp_path / f"s{i}.csv", ["a", "stamp", "b"], np.c_[y[:, 0], t, y[:, 1]]))
        for i, (t, y) in enumerate(zip(times, demos, strict=True))
    ]
    plain = [str(write_csv(tmp_path / f"p{i}.csv", ["a", "b"], y)) for i, y in enumerate(demos)]
    m1, m2, m3 = (str(tmp_path / f"m{i}.json") for i in range(3))
    code, out, err = run(
        capsys,
        "fit",
        *stamped,
        "-o",
        m1,
        "--time-column",
        "stamp",
        "--n-basis",
        "6",
        "--method",
        "two_stage",
    )
    assert code == 0 and err == ""
    assert out == (
        f"wrote {m1}: 4 demonstrations, 2 DoFs (a, b), duration "
        f"{np.mean([t[-1] for t in times]):.4g} s, two_stage\n"
    )
    ref = promp.ProMP.fit(demos, promp.GaussianBasis(6), times=times, method="two_stage")
    assert_allclose(promp.load(m1).weight_mean, ref.weight_mean, rtol=1e-10, atol=1e-12)
    # --dt: each demo spans (n - 1) dt
    assert (
        main(["fit", *plain, "-o", m2, "--dt", "0.02", "--n-basis", "6", "--method", "two_stage"])
        == 0
    )
    assert_allclose(
        promp.load(m2).duration, np.mean([0.02 * (len(y) - 1) for y in demos]), rtol=1e-12
    )
    # --columns: a subset, here one DoF
    assert (
        main(
            [
                "fit",
                *stamped,
                "-o",
                m3,
                "--time-column",
                "stamp",
                "--columns",
                "b",
                "--n-basis",
                "6",
                "--method",
                "two_stage",
            ]
        )
        == 0
    )
    m = promp.load(m3)
    ref_b = promp.ProMP.fit(
        [y[:, 1:] for y in demos], promp.GaussianBasis(6), times=times, method="two_stage"
    )
    assert m.dof_names == ("b",) and m.n_dofs == 1
    assert m.fit_info is not None and m.fit_info.method == "two_stage"
    assert_allclose(m.weight_mean, ref_b.weight_mean, rtol=1e-10, atol=1e-12)
    capsys.readouterr()


def test_fit_npy_and_npz(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    demos, times = make_demos(3, seed=2)
    npy, npz = [], []
    for i, (t, y) in enumerate(zip(times, demos, strict=True)):
        np.save(tmp_path / f"d{i}.npy", y)
        np.savez(tmp_path / f"d{i}.npz", positions=y, t=t)
        npy.append(str(tmp_path / f"d{i}.npy"))
        npz.append(str(tmp_path / f"d{i}.npz"))
    a, b = str(tmp_path / "a.json"), str(tmp_path / "b.json")
    assert (
        main(["fit", *npy, "-o", a, "--dt", "0.01", "--n-basis", "5", "--method", "two_stage"]) == 0
    )
    ma = promp.load(a)
    ref = promp.ProMP.fit(demos, promp.GaussianBasis(5), dt=0.01, method="two_stage")
    assert ma.dof_names is None
    assert_allclose(ma.weight_mean, ref.weight_mean, rtol=1e-10, atol=1e-12)
    assert (
        main(
            ["fit", *npz, "-o", b, "--n-basis", "5", "--basis", "vonmises", "--method", "two_stage"]
        )
        == 0
    )
    mb = promp.load(b)
    ref_b = promp.ProMP.fit(demos, promp.VonMisesBasis(5), times=times, method="two_stage")
    assert isinstance(mb.basis, promp.VonMisesBasis)
    assert_allclose(mb.weight_mean, ref_b.weight_mean, rtol=1e-10, atol=1e-12)
    capsys.readouterr()


def test_fit_many_demos_reports_progress(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demos, _ = make_demos(12, seed=3)
    files = [str(write_csv(tmp_path / f"d{i}.csv", ["x", "y"], y)) for i, y in enumerate(demos)]
    code, out, err = run(
        capsys,
        "fit",
        *files,
        "-o",
        str(tmp_path / "m.json"),
        "--dt",
        "0.02",
        "--n-basis",
        "5",
        "--method",
        "two_stage",
    )
    assert code == 0
    assert err.startswith(
        "promp: fitting 12 demonstrations (2 DoFs, 5 gaussian basis "
        "functions, two_stage) ...\npromp: done in "
    )
    assert "12 demonstrations" in out


def test_warnings_become_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    demo_files: tuple,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = promp.ProMP.fit.__func__  # type: ignore[attr-defined]

    def noisy(cls: type, *args: object, **kwargs: object) -> promp.ProMP:
        warnings.warn("EM stopped\n  after 3 iterations", promp.ConvergenceWarning, stacklevel=2)
        return real(cls, *args, **kwargs)

    monkeypatch.setattr(promp.ProMP, "fit", classmethod(noisy))
    code, _, err = run(
        capsys,
        "fit",
        *demo_files[0],
        "-o",
        str(tmp_path / "m.json"),
        "--n-basis",
        "5",
        "--method",
        "two_stage",
    )
    assert code == 0
    assert err == "promp: warning: EM stopped after 3 iterations\n"


# --------------------------------------------------------------------------- info
def test_info(model_file: str, capsys: pytest.CaptureFixture[str], demo_files: tuple) -> None:
    code, out, err = run(capsys, "info", model_file)
    assert code == 0 and err == ""
    m = promp.load(model_file)
    assert m.fit_info is not None
    assert "2: x, y" in out
    assert "gaussian, 8 functions per DoF" in out
    assert f"{m.duration:.6g} s" in out
    assert "em (EM with a prior), 5 demonstrations" in out
    assert f"iterations      {m.fit_info.n_iter} (converged)" in out
    assert "noise std" in out and "log-likelihood" in out


def test_info_without_fit_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = str(tmp_path / "plain.json")
    promp.ProMP(
        basis=promp.GaussianBasis(3), weight_mean=np.zeros(6), weight_cov=np.eye(6), duration=2.0
    ).save(f)
    code, out, _ = run(capsys, "info", f)
    assert code == 0
    assert "2: q0, q1 (unnamed)" in out and "unknown (no fit information" in out
    assert "2 s (linear phase)" in out


# --------------------------------------------------------------------------- condition
def test_condition_at_position_and_velocity(
    tmp_path: Path, model_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "c.json")
    code, stdout, _ = run(
        capsys,
        "condition",
        model_file,
        "-o",
        out,
        "--at",
        "0.4",
        "--position",
        "-0.25,0.3",
        "--velocity",
        "0.5,0.1",
    )
    assert code == 0 and "conditioned on 1 via-point(s)" in stdout
    c = promp.load(out)
    d = c.trajectory([0.4])
    assert_allclose(d.position_mean[0], [-0.25, 0.3], atol=1e-7)
    assert_allclose(d.velocity_mean[0], [0.5, 0.1], atol=1e-6)
    assert_allclose(d.position_std[0], 0.0, atol=1e-4)
    assert c.dof_names == ("x", "y")
    # with a std: the same as the library's conditioning, computed independently here
    out2 = str(tmp_path / "c2.json")
    assert (
        main(
            [
                "condition",
                model_file,
                "-o",
                out2,
                "--at",
                "0.4",
                "--position",
                "0.9,0.2",
                "--std",
                "0.05,0.02",
                "--dofs",
                "y,0",
            ]
        )
        == 0
    )
    ref = promp.load(model_file).condition(
        0.4, position=[0.9, 0.2], position_std=[0.05, 0.02], dofs=[1, 0]
    )
    assert_allclose(promp.load(out2).weight_mean, ref.weight_mean, rtol=1e-10, atol=1e-12)
    assert_allclose(promp.load(out2).weight_cov, ref.weight_cov, rtol=1e-8, atol=1e-14)


def test_condition_several_via_points(
    tmp_path: Path, model_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "v.json")
    code, _, _ = run(
        capsys,
        "condition",
        model_file,
        "-o",
        out,
        "--via",
        "0.2:0.5,0.1",
        "--via",
        "0.7:-0.4,0.35",
        "--via",
        "0.5:0.8,0.3@0.01",
    )
    assert code == 0
    c = promp.load(out)
    d = c.trajectory([0.2, 0.7])
    assert_allclose(d.position_mean, [[0.5, 0.1], [-0.4, 0.35]], atol=1e-7)
    base = promp.load(model_file)
    ref = base.condition_on(
        [
            promp.ViaPoint(0.2, position=[0.5, 0.1]),
            promp.ViaPoint(0.7, position=[-0.4, 0.35]),
            promp.ViaPoint(0.5, position=[0.8, 0.3], position_std=0.01),
        ]
    )
    assert_allclose(c.weight_mean, ref.weight_mean, rtol=1e-9, atol=1e-10)
    recorded = c.via_points  # kept in the model file
    assert [v.t for v in recorded] == [0.2, 0.7, 0.5]
    assert float(np.max(recorded[2].position_std)) == 0.01
    # conditioning again keeps the earlier via-points and adds the new one (--dofs by name)
    out2 = str(tmp_path / "v2.json")
    assert main(["condition", out, "-o", out2, "--via", "0.9:0.6", "--dofs", "y"]) == 0
    c2 = promp.load(out2)
    assert_allclose(c2.trajectory([0.9]).position_mean[0, 1], 0.6, atol=1e-7)
    assert_allclose(c2.trajectory([0.2]).position_mean[0], [0.5, 0.1], atol=1e-6)
    code, info, _ = run(capsys, "info", out2)
    assert code == 0
    assert "via-point 3     t=0.9, position [0.6] std 0.0, dofs ['y']" in info
    assert "via-point 0     t=0.2, position [0.5, 0.1] std 0.0" in info


# --------------------------------------------------------------------------- sample
def test_sample_csv_npy_shapes_and_seed(
    tmp_path: Path, model_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    csv1, csv2, csv3, npy = (str(tmp_path / n) for n in ("a.csv", "b.csv", "c.csv", "s.npy"))
    args = ["-n", "4", "--steps", "7", "--seed", "3"]
    assert main(["sample", model_file, "-o", csv1, *args]) == 0
    assert main(["sample", model_file, "-o", csv2, *args]) == 0
    assert main(["sample", model_file, "-o", npy, *args]) == 0
    assert main(["sample", model_file, "-o", csv3, "-n", "4", "--steps", "7", "--seed", "4"]) == 0
    out = capsys.readouterr().out
    assert "4 samples x 7 steps x 2 DoFs" in out
    assert Path(csv1).read_bytes() == Path(csv2).read_bytes()
    assert Path(csv1).read_bytes() != Path(csv3).read_bytes()
    lines = Path(csv1).read_text().splitlines()
    assert lines[0] == "sample,t,x,y" and len(lines) == 1 + 4 * 7
    table = np.loadtxt(csv1, delimiter=",", skiprows=1)
    arr = np.load(npy, allow_pickle=False)
    m = promp.load(model_file)
    t = np.linspace(0.0, m.duration, 7)
    assert arr.shape == (4, 7, 2)
    assert_array_equal(table[:, 0], np.repeat(np.arange(4), 7))
    assert_allclose(table[:, 1], np.tile(t, 4), rtol=1e-11, atol=1e-12)
    assert_allclose(table[:, 2:], arr.reshape(28, 2), rtol=1e-10, atol=1e-12)
    assert_allclose(arr, m.sample(t, 4, rng=3), rtol=1e-14, atol=0)


def test_sample_statistics(
    tmp_path: Path, model_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    npy = str(tmp_path / "s.npy")
    assert (
        main(["sample", model_file, "-n", "4000", "-o", npy, "--steps", "5", "--seed", "11"]) == 0
    )
    s = np.load(npy)
    d = promp.load(model_file).trajectory(np.linspace(0, promp.load(model_file).duration, 5))
    se = d.position_std / np.sqrt(4000)
    assert np.all(np.abs(s.mean(axis=0) - d.position_mean) < 5 * se + 1e-12)
    assert_allclose(s.std(axis=0), d.position_std, rtol=0.08, atol=1e-9)
    capsys.readouterr()


# --------------------------------------------------------------------------- plot
def test_plot_writes_png(
    tmp_path: Path, model_file: str, demo_files: tuple, capsys: pytest.CaptureFixture[str]
) -> None:
    cond = str(tmp_path / "c.json")
    assert main(["condition", model_file, "-o", cond, "--via", "0.5:0.9,0.3@0.01"]) == 0
    capsys.readouterr()
    fig = tmp_path / "f.png"
    code, out, err = run(
        capsys, "plot", cond, "--demos", *demo_files[0], "-o", str(fig), "--n-samples", "3"
    )
    assert code == 0 and err == "" and out == f"wrote {fig}\n"
    assert fig.read_bytes()[:8] == PNG and fig.stat().st_size > 10_000
    fig2 = tmp_path / "g.png"
    assert main(["plot", model_file, "-o", str(fig2), "--n-samples", "0"]) == 0
    assert fig2.read_bytes()[:8] == PNG


# --------------------------------------------------------------------------- help, version
@pytest.mark.parametrize("cmd", [[], ["fit"], ["info"], ["condition"], ["sample"], ["plot"]])
def test_help_has_examples(cmd: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, *cmd, "--help")
    assert code == 0
    assert "example" in out and "promp " in out


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out == f"promp {promp.__version__}\n"


def test_version_subprocess() -> None:
    env = dict(os.environ, PYTHONPATH=str(SRC))
    res = subprocess.run(
        [sys.executable, "-m", "promp.cli", "--version"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == f"promp {promp.__version__}"


def test_main_reads_sys_argv(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sys, "argv", ["promp", "--version"])
    assert main() == 0
    assert capsys.readouterr().out.startswith("promp ")


# --------------------------------------------------------------------------- reproduce
def test_reproduce_missing(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "promp.experiments.reproduce", None)
    code, _, err = run(capsys, "reproduce", "--fast")
    assert code == 2
    assert err == (
        "promp: error: 'promp reproduce' is not available: this installation has no "
        "promp.experiments.reproduce module yet\n"
    )


def test_reproduce_dispatch(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[list[str]] = []
    fake = types.ModuleType("promp.experiments.reproduce")

    def fake_main(argv: list[str]) -> int:
        seen.append(argv)
        return 0 if argv == ["--fast", "fig3"] else 1

    fake.main = fake_main  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "promp.experiments.reproduce", fake)
    assert main(["reproduce", "--fast", "fig3"]) == 0
    assert main(["reproduce"]) == 1
    assert seen == [["--fast", "fig3"], []]


# --------------------------------------------------------------------------- bad input
def _newer_model(tmp_path: Path, model: str) -> str:
    doc = json.loads(Path(model).read_text())
    doc["version"] = 99
    p = tmp_path / "newer.json"
    p.write_text(json.dumps(doc))
    return str(p)


def _text(tmp_path: Path, name: str, text: str) -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def _bytes(tmp_path: Path, name: str, data: bytes) -> str:
    p = tmp_path / name
    p.write_bytes(data)
    return str(p)


def _npy(tmp_path: Path, name: str, arr: np.ndarray) -> str:
    np.save(tmp_path / name, arr, allow_pickle=True)
    return str(tmp_path / name)


# each case: (argv builder (tmp_path, model file, demo files) -> argv, stderr pattern)
BAD = {
    "fit missing file": (
        lambda p, m, d: ["fit", str(p / "nope.csv"), "-o", str(p / "o.json")],
        r"nope\.csv: demonstration file not found",
    ),
    "fit unreadable csv": (
        lambda p, m, d: [
            "fit",
            _bytes(p, "b.csv", b"\xff\xfe\x00garbage"),
            "-o",
            str(p / "o.json"),
        ],
        r"b\.csv: not a UTF-8 text CSV file",
    ),
    "fit broken csv quote": (
        lambda p, m, d: ["fit", _text(p, "q.csv", 't,x\n0,"1\n'), "-o", str(p / "o.json")],
        r"q\.csv: unreadable CSV",
    ),
    "fit text cell": (
        lambda p, m, d: ["fit", _text(p, "t.csv", "t,x\n0,1\n1,oops\n"), "-o", str(p / "o.json")],
        r"t\.csv: line 3, column 'x': text 'oops', expected a number",
    ),
    "fit empty cell": (
        lambda p, m, d: ["fit", _text(p, "e.csv", "t,x,y\n0,1,2\n1,,2\n"), "-o", str(p / "o.json")],
        r"e\.csv: line 3, column 'x': an empty cell",
    ),
    "fit nan": (
        lambda p, m, d: ["fit", _text(p, "n.csv", "t,x\n0,1\n1,NaN\n"), "-o", str(p / "o.json")],
        r"n\.csv: line 3, column 'x': nan",
    ),
    "fit mismatched columns": (
        lambda p, m, d: [
            "fit",
            d[0],
            _text(p, "z.csv", "t,x,z\n0,1,2\n1,2,3\n"),
            "-o",
            str(p / "o.json"),
        ],
        r"z\.csv: columns do not match .*demo0\.csv: missing \['y'\]",
    ),
    "fit one row": (
        lambda p, m, d: ["fit", _text(p, "r.csv", "t,x\n0,1\n"), "-o", str(p / "o.json")],
        r"r\.csv: needs at least 2 rows",
    ),
    "fit no header": (
        lambda p, m, d: ["fit", _text(p, "h.csv", "0,1\n1,2\n"), "-o", str(p / "o.json")],
        r"need a header row",
    ),
    "fit no times": (
        lambda p, m, d: ["fit", _npy(p, "a.npy", np.zeros((4, 2))), "-o", str(p / "o.json")],
        r"a\.npy: no sample times .* give --time-column NAME or --dt DT",
    ),
    "fit pickle": (
        lambda p, m, d: [
            "fit",
            _npy(p, "o.npy", np.array([{}], dtype=object)),
            "--dt",
            "0.1",
            "-o",
            str(p / "o.json"),
        ],
        r"o\.npy: holds Python objects \(pickled data\), which promp never loads",
    ),
    "fit wrong dofs across files": (
        lambda p, m, d: ["fit", d[0], _npy(p, "w.npy", np.zeros((5, 3))), "-o", str(p / "o.json")],
        r"w\.npy: has 3 DoF columns, expected 2",
    ),
    "fit unknown column": (
        lambda p, m, d: ["fit", *d, "--columns", "x,q", "-o", str(p / "o.json")],
        r"demo0\.csv: no column 'q' \(columns: \['t', 'x', 'y'\]\)",
    ),
    "fit bad extension": (
        lambda p, m, d: ["fit", _text(p, "d.txt", "x\n1\n"), "-o", str(p / "o.json")],
        r"unknown file type '\.txt'",
    ),
    "fit n-basis 0": (
        lambda p, m, d: ["fit", *d, "--n-basis", "0", "-o", str(p / "o.json")],
        r"argument --n-basis: expected an integer >= 1, got 0 \(see 'promp fit "
        r"--help'\)",
    ),
    "fit dt negative": (
        lambda p, m, d: ["fit", *d, "--dt=-1", "-o", str(p / "o.json")],
        r"argument --dt: expected a finite number > 0, got '-1'",
    ),
    "fit dt and time column": (
        lambda p, m, d: ["fit", *d, "--dt", "1", "--time-column", "t", "-o", str(p / "o.json")],
        r"argument --time-column: not allowed with argument --dt",
    ),
    "fit no output dir": (
        lambda p, m, d: ["fit", *d, "-o", str(p / "no" / "o.json")],
        r"cannot write .*o\.json': directory .* does not exist",
    ),
    "fit missing -o": (
        lambda p, m, d: ["fit", *d],
        r"the following arguments are required: -o/--output",
    ),
    "info missing model": (
        lambda p, m, d: ["info", str(p / "nope.json")],
        r"model file not found: '.*nope\.json'",
    ),
    "info directory": (lambda p, m, d: ["info", str(p)], r"is a directory, not a model file"),
    "info newer version": (
        lambda p, m, d: ["info", _newer_model(p, m)],
        r"newer\.json' has format version 99, newer than this promp reads",
    ),
    "info not json": (
        lambda p, m, d: ["info", _text(p, "x.json", "{nope")],
        r"x\.json' is not a promp model file \(not JSON",
    ),
    "condition wrong dofs": (
        lambda p, m, d: [
            "condition",
            m,
            "-o",
            str(p / "c.json"),
            "--at",
            "0.5",
            "--position",
            "1,2,3",
        ],
        r"--position: got 3 value\(s\), expected 2 \(one per DoF; the "
        r"model has 2 DoFs \(x, y\)\)",
    ),
    "condition via wrong dofs": (
        lambda p, m, d: [
            "condition",
            m,
            "-o",
            str(p / "c.json"),
            "--via",
            "0.5:1",
            "--dofs",
            "x,y",
        ],
        r"--via 0\.5:1: got 1 value\(s\), expected 2",
    ),
    "condition std count": (
        lambda p, m, d: [
            "condition",
            m,
            "-o",
            str(p / "c.json"),
            "--at",
            "0.5",
            "--position",
            "1,2",
            "--std",
            "1,2,3",
        ],
        r"--std: got 3 value\(s\), expected one value or 2",
    ),
    "condition negative std": (
        lambda p, m, d: [
            "condition",
            m,
            "-o",
            str(p / "c.json"),
            "--at",
            "0.5",
            "--position",
            "1,2",
            "--std",
            "-0.1",
        ],
        r"--std must be >= 0, got -0\.1",
    ),
    "condition via negative std": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json"), "--via", "0.5:1,2@-1"],
        r"--via: the std after '@' must be >= 0",
    ),
    "condition bad via": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json"), "--via", "0.5=1,2"],
        r"--via: expected T:V,V,\.\.\. or T:V,V,\.\.\.@STD",
    ),
    "condition via text": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json"), "--via", "0.5:1,b"],
        r"--via: 'b' is not a number",
    ),
    "condition position text": (
        lambda p, m, d: [
            "condition",
            m,
            "-o",
            str(p / "c.json"),
            "--at",
            "0.5",
            "--position",
            "1,,2",
        ],
        r"--position: expected comma-separated numbers",
    ),
    "condition nan": (
        lambda p, m, d: [
            "condition",
            m,
            "-o",
            str(p / "c.json"),
            "--at",
            "0.5",
            "--position",
            "1,nan",
        ],
        r"--position: values must be finite, got 'nan'",
    ),
    "condition no --at": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json"), "--position", "1,2"],
        r"--position/--velocity need --at T",
    ),
    "condition --at alone": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json"), "--at", "0.5"],
        r"--at needs --position and/or --velocity",
    ),
    "condition nothing": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json")],
        r"nothing to condition on",
    ),
    "condition out of range": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json"), "--at", "7", "--position", "1,2"],
        r"must lie within \[0, duration=",
    ),
    "condition unknown dof": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json"), "--via", "0.5:1", "--dofs", "z"],
        r"--dofs: unknown DoF 'z'; use names x, y or indices 0\.\.1",
    ),
    "condition dof index": (
        lambda p, m, d: ["condition", m, "-o", str(p / "c.json"), "--via", "0.5:1", "--dofs", "2"],
        r"--dofs: index 2 out of range for 2 DoFs",
    ),
    "condition dof twice": (
        lambda p, m, d: [
            "condition",
            m,
            "-o",
            str(p / "c.json"),
            "--via",
            "0.5:1,2",
            "--dofs",
            "x,0",
        ],
        r"--dofs: names a DoF twice",
    ),
    "condition contradiction": (
        lambda p, m, d: [
            "condition",
            m,
            "-o",
            str(p / "c.json"),
            "--via",
            "0.5:0,0",
            "--via",
            "0.5:1,1",
        ],
        r"exact observations are inconsistent",
    ),
    "sample bad extension": (
        lambda p, m, d: ["sample", m, "-n", "2", "-o", str(p / "s.txt")],
        r"output '.*s\.txt' must end in \.csv or \.npy",
    ),
    "sample steps": (
        lambda p, m, d: ["sample", m, "-n", "2", "-o", str(p / "s.csv"), "--steps", "1"],
        r"--steps must be >= 2, got 1",
    ),
    "sample n": (
        lambda p, m, d: ["sample", m, "-n", "x", "-o", str(p / "s.csv")],
        r"argument -n/--n-samples: expected an integer >= 1, got 'x'",
    ),
    "sample seed": (
        lambda p, m, d: ["sample", m, "-n", "2", "-o", str(p / "s.csv"), "--seed=-3"],
        r"argument --seed: expected an integer >= 0",
    ),
    "plot wrong dofs": (
        lambda p, m, d: ["plot", m, "--demos", d[0], "--columns", "x", "-o", str(p / "f.png")],
        r"demonstrations have 1 DoF columns, the model has 2 DoFs \(x, y\)",
    ),
    "plot demo nan": (
        lambda p, m, d: [
            "plot",
            m,
            "--demos",
            _text(p, "n.csv", "t,x,y\n0,1,2\n1,inf,2\n"),
            "-o",
            str(p / "f.png"),
        ],
        r"n\.csv: line 3, column 'x'",
    ),
    "plot bad format": (
        lambda p, m, d: ["plot", m, "-o", str(p / "f.nope"), "--n-samples", "0"],
        r"[Ff]ormat 'nope' is not supported",
    ),
    "plot negative samples": (
        lambda p, m, d: ["plot", m, "-o", str(p / "f.png"), "--n-samples=-1"],
        r"--n-samples must be >= 0, got -1",
    ),
    "no command": (lambda p, m, d: [], r"choose a command: fit, info, condition"),
    "unknown command": (lambda p, m, d: ["frobnicate"], r"invalid choice: 'frobnicate'"),
    "unknown option": (lambda p, m, d: ["info", m, "--frob"], r"unrecognized arguments: --frob"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_exit_2_one_line(
    case: str,
    tmp_path: Path,
    model_file: str,
    demo_files: tuple,
    capsys: pytest.CaptureFixture[str],
) -> None:
    build, pattern = BAD[case]
    capsys.readouterr()
    code, out, err = run(capsys, *build(tmp_path, model_file, demo_files[0]))
    assert code == 2
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("promp: error: "), err
    assert re.search(pattern, err), err
    assert "Traceback" not in err


def test_negative_values_need_no_equals(
    tmp_path: Path, model_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = str(tmp_path / "n.json")
    assert (
        main(
            [
                "condition",
                model_file,
                "-o",
                out,
                "--at",
                "0.3",
                "--position",
                "-0.5,-.2",
                "--via",
                "0.6:-1,0.4",
            ]
        )
        == 0
    )
    d = promp.load(out).trajectory([0.3, 0.6])
    assert_allclose(d.position_mean, [[-0.5, -0.2], [-1.0, 0.4]], atol=1e-7)
    capsys.readouterr()


def test_batched_model_rejected_by_sample_and_plot(
    tmp_path: Path, model_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    batched = promp.load(model_file).condition(
        0.5, position=[[0.1, 0.2], [0.3, 0.4]], position_std=0.01
    )
    f = str(tmp_path / "batched.json")
    batched.save(f)
    code, out, _ = run(capsys, "info", f)
    assert code == 0 and "batched: 2 targets" in out
    for argv in (
        ["sample", f, "-n", "2", "-o", str(tmp_path / "s.npy")],
        ["plot", f, "-o", str(tmp_path / "f.png")],
    ):
        code, _, err = run(capsys, *argv)
        assert code == 2
        assert re.fullmatch(
            r"promp: error: '.*batched\.json' holds a batched model \(2 "
            r"targets\); (sample|plot) needs a single primitive\n",
            err,
        ), err


def test_output_is_directory_and_empty_column_name(
    tmp_path: Path, model_file: str, demo_files: tuple, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "d.json").mkdir()
    code, _, err = run(
        capsys, "condition", model_file, "-o", str(tmp_path / "d.json"), "--via", "0.5:1,2"
    )
    assert code == 2 and re.fullmatch(
        r"promp: error: cannot write '.*d\.json': it is a "
        r"directory\n",
        err,
    ), err
    code, _, err = run(
        capsys, "fit", *demo_files[0], "--columns", "x,", "-o", str(tmp_path / "m.json")
    )
    assert code == 2 and "--columns: expected comma-separated names A,B,..., got 'x,'" in err


def test_plot_matches_demo_columns_to_model_names(
    tmp_path: Path,
    model_file: str,
    demo_files: tuple,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Demonstration columns in another order are reordered to the model's DoFs."""
    _, demos, times = demo_files
    swapped = [
        str(write_csv(tmp_path / f"s{i}.csv", ["y", "t", "x"], np.c_[y[:, 1], t, y[:, 0]]))
        for i, (t, y) in enumerate(zip(times, demos, strict=True))
    ]
    seen: dict = {}
    import matplotlib.pyplot as plt

    import promp.plotting

    def fake_plot(model: promp.ProMP, **kwargs: object) -> object:
        seen.update(kwargs, model=model)
        return plt.figure(figsize=(1, 1))

    monkeypatch.setattr(promp.plotting, "plot_primitive", fake_plot)
    cond = str(tmp_path / "c.json")
    assert main(["condition", model_file, "-o", cond, "--via", "0.5:0.9,0.3@0.01"]) == 0
    assert main(["plot", cond, "--demos", *swapped, "-o", str(tmp_path / "f.png")]) == 0
    for got, want in zip(seen["demos"], demos, strict=True):  # type: ignore[call-overload]
        assert_array_equal(got, want)
    for got, want in zip(seen["demo_times"], times, strict=True):  # type: ignore[call-overload]
        assert_array_equal(got, want)
    vps = seen["model"].via_points
    assert len(vps) == 1 and vps[0].t == 0.5
    assert_array_equal(vps[0].position, [0.9, 0.3])
    capsys.readouterr()


def test_keyboard_interrupt(
    monkeypatch: pytest.MonkeyPatch, model_file: str, capsys: pytest.CaptureFixture[str]
) -> None:
    import promp.cli

    def stop(path: str) -> promp.ProMP:
        raise KeyboardInterrupt

    monkeypatch.setattr(promp.cli, "load", stop)
    code, _, err = run(capsys, "info", model_file)
    assert code == 130 and err == "promp: interrupted\n"
