"""``promp fit``'s EM options, its progress bar and its plausibility warnings, through
``promp.cli.main``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
import promp.cli
from promp.cli import main
from promp.learning import em_seconds_estimate


def _files(tmp_path: Path, n_demos: int = 4, n_steps: int = 40, seed: int = 0) -> list[str]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n_demos):
        t = np.linspace(0, rng.uniform(0.8, 1.2), n_steps)
        s = t / t[-1]
        y = np.c_[np.sin(np.pi * s) * rng.normal(1, 0.1), s * rng.normal(0.5, 0.1)]
        y += 0.01 * rng.standard_normal(y.shape)
        path = tmp_path / f"d{i}.csv"
        np.savetxt(path, np.c_[t, y], delimiter=",", header="t,x,y", comments="", fmt="%.17g")
        out.append(str(path))
    return out


def _library_fit(files: list[str], **kw: object) -> promp.ProMP:
    data = [np.loadtxt(f, delimiter=",", skiprows=1) for f in files]
    return promp.ProMP.fit(
        [d[:, 1:] for d in data], promp.GaussianBasis(8), times=[d[:, 0] for d in data], **kw
    )


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_max_iter_tol_and_prior_strength_reach_the_fit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    files = _files(tmp_path)
    out = str(tmp_path / "m.json")
    code, _, err = _run(capsys, "fit", *files, "-o", out, "--n-basis", "8", "--max-iter", "2")
    assert code == 0
    assert err.startswith("promp: warning: EM did not converge in 2 iterations")
    assert len(err.splitlines()) == 1
    assert promp.load(out).fit_info.n_iter == 2

    code, _, _ = _run(capsys, "fit", *files, "-o", out, "--n-basis", "8", "--tol", "0.01")
    ref = _library_fit(files, tol=0.01)
    m = promp.load(out)
    assert code == 0 and m.fit_info.n_iter == ref.fit_info.n_iter
    assert m.fit_info.n_iter < _library_fit(files).fit_info.n_iter

    code, _, _ = _run(capsys, "fit", *files, "-o", out, "--n-basis", "8", "--prior-strength", "4")
    ref = _library_fit(files, prior_strength=4.0)
    m = promp.load(out)
    assert code == 0 and m.fit_info.prior == promp.EMPrior(strength=4.0)
    assert_allclose(m.weight_cov, ref.weight_cov, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize(
    ("option", "value", "match"),
    [
        ("--max-iter", "0", "--max-iter"),
        ("--max-iter", "2.5", "--max-iter"),
        ("--max-iter", "many", "--max-iter"),
        ("--tol", "-1e-3", "--tol: expected a finite number >= 0"),
        ("--tol", "nan", "--tol: expected a finite number >= 0"),
        ("--tol", "x", "--tol: expected a number >= 0"),
        ("--prior-strength", "0", "--prior-strength: expected a finite number > 0"),
        ("--prior-strength", "-2", "--prior-strength: expected a finite number > 0"),
        ("--prior-strength", "inf", "--prior-strength: expected a finite number > 0"),
        ("--prior-strength", "strong", "--prior-strength: expected a number > 0"),
    ],
)
def test_bad_em_options_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, value: str, match: str
) -> None:
    files = _files(tmp_path, n_demos=2)
    code, out, err = _run(capsys, "fit", *files, "-o", str(tmp_path / "m.json"), option, value)
    assert code == 2 and out == ""
    assert err.startswith("promp: error:") and match in err and len(err.splitlines()) == 1
    assert not (tmp_path / "m.json").exists()


@pytest.mark.parametrize("option", ["--max-iter", "--tol", "--prior-strength"])
def test_em_options_need_method_em(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str
) -> None:
    files = _files(tmp_path, n_demos=2)
    argv = ["fit", *files, "-o", str(tmp_path / "m.json"), "--method", "two_stage", option, "3"]
    code, _, err = _run(capsys, *argv)
    assert code == 2
    assert err == f"promp: error: {option} is an EM setting; it needs --method em\n"


def test_progress_bar_follows_the_expected_run_time_not_the_number_of_demos(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    files = _files(tmp_path, n_demos=3)
    out = str(tmp_path / "m.json")
    # three small demos: well under a second, no progress output at all
    assert em_seconds_estimate([40] * 3, 2, 8) < promp.cli.PROGRESS_MIN_SECONDS
    code, _, err = _run(capsys, "fit", *files, "-o", out, "--n-basis", "8")
    assert code == 0 and err == ""
    # the same three demos when EM is expected to be slow: the status lines and the bar
    monkeypatch.setattr(promp.cli, "PROGRESS_MIN_SECONDS", 0.0)
    code, _, err = _run(capsys, "fit", *files, "-o", out, "--n-basis", "8")
    assert code == 0
    assert err.startswith("promp: fitting 3 demonstrations (2 DoFs, 8 gaussian basis functions")
    assert "promp: EM" in err and "promp: done in " in err
    # the case of issue 13: 8 demos x 3 DoFs x 200 steps with 500 basis functions
    assert em_seconds_estimate([200] * 8, 3, 500) > 1.0
    assert em_seconds_estimate([200] * 8, 3, 500, max_iter=1) < em_seconds_estimate(
        [200] * 8, 3, 500
    )


def test_plausibility_warnings_are_one_line_each(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    files = _files(tmp_path, n_demos=3, n_steps=12)
    out = str(tmp_path / "m.json")
    code, _, err = _run(capsys, "fit", *files, "-o", out, "--n-basis", "15", "--max-iter", "500")
    assert code == 0 and promp.load(out).n_basis == 15
    assert err == (
        "promp: warning: `n_basis`=15 is larger than the shortest demonstration's 12 samples; "
        "the weights are then fixed by the prior, not the data (use fewer basis functions)\n"
    )
    # a transposed recording: 2 rows (time steps) of 3 DoFs
    bad = tmp_path / "transposed.csv"
    np.savetxt(bad, [[0.0, 1, 2, 3], [0.1, 1, 2, 3]], delimiter=",", header="t,a,b,c", comments="")
    code, _, err = _run(capsys, "fit", str(bad), "-o", out, "--n-basis", "1")
    assert code == 0
    assert "promp: warning: `demos[0]` has 2 time steps but 3 DoFs; demos are (n_steps, " in err
    assert "is it transposed?" in err


def test_plausibility_warnings_in_python() -> None:
    t = np.linspace(0, 1, 30)
    demos = [np.c_[np.sin(t), t] * a for a in (0.9, 1.1)]
    with pytest.warns(promp.PlausibilityWarning, match=r"`n_basis`=31 is larger than the short"):
        promp.ProMP.fit(demos, promp.GaussianBasis(31), dt=t[1])
    with pytest.warns(promp.PlausibilityWarning, match=r"`demos\[1\]` has 3 time steps but 4 Do"):
        promp.ProMP.fit(
            [np.ones((10, 4)), np.ones((3, 4)), np.ones((2, 4))],
            promp.GaussianBasis(2),
            dt=0.1,
            method="two_stage",
        )
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", promp.PlausibilityWarning)
        promp.ProMP.fit(demos, promp.GaussianBasis(30), dt=t[1])  # 30 basis on 30 samples: fine
