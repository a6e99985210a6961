"""Tests for promp.experiments: the reproduce command and the helpers of the experiments."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import promp
from promp.datasets import rhythmic_demos
from promp.experiments import reproduce
from promp.experiments.common import (
    Claim,
    ExperimentResult,
    away_mask,
    commanded_controls,
    dmp_controller,
    expected_effort,
    fmt,
    jsonable,
    profile_error,
    require,
    rmse,
    sigmoid_activations,
)
from promp.experiments.rhythmic import (
    NOMINAL_COEFFICIENTS,
    RhythmicDMP,
    estimate_phase,
    fourier_template,
    period_to_period_std,
    sample_with_timing,
)

MINE = ("viapoint", "targets", "rhythmic", "combination")

# The numbers each experiment must produce (finite, not None).
CORE_KEYS: dict[str, tuple[str, ...]] = {
    "viapoint": (
        "demos.via_std",
        "model.std_error_vs_demos",
        "promp_discrete.via_rms_error",
        "promp_discrete.exact_via_std",
        "promp_continuous.std_error_vs_demos",
        "promp_own_noise.std_error_vs_model",
        "dmp.via_rms_error",
        "dmp.effort_away",
        "promp_discrete.effort_away",
        "dmp.std_max_over_min",
    ),
    "targets": (
        "promp.target_error",
        "dmp.target_error",
        "promp.shape_rmse",
        "dmp.shape_rmse",
        "nearest_demo.shape_rmse",
        "promp.shape_rmse_rel_in_range",
    ),
    "rhythmic": (
        "estimated.std_ratio",
        "linear.std_ratio",
        "true_phase.std_ratio",
        "promp_closed_loop.std_ratio",
        "rhythmic_dmp.std_ratio",
        "demos.period_to_period_std",
        "phase.speed_error",
        "phase.offset_rmse",
    ),
    "combination": (
        "product.via_error",
        "product.closed_loop.std_error",
        "blend.before_to_first",
        "blend.after_to_second",
        "blend_per_step.closed_loop.std_error",
        "blend_consistent.closed_loop.std_error",
        "blend_per_step.mean_inconsistency_max",
    ),
}


def _numbers(x: Any) -> list[Any]:
    if isinstance(x, (list, tuple)):
        return [v for item in x for v in _numbers(item)]
    return [x]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path]:
    out = tmp_path_factory.mktemp("reproduce")
    code = reproduce.main(["--quick", "--out", str(out), "--seed", "0"])
    return code, out


@pytest.fixture(scope="module")
def metrics(quick_run: tuple[int, Path]) -> dict[str, Any]:
    return json.loads((quick_run[1] / "metrics.json").read_text(encoding="utf-8"))


# ----------------------------------------------------------------------------- reproduce


def test_quick_run_succeeds_and_writes_files(
    quick_run: tuple[int, Path], metrics: dict[str, Any]
) -> None:
    code, out = quick_run
    assert code == 0
    assert (out / "report.md").is_file()
    for name in MINE:
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert metrics["experiments"][name]["figures"] == [f"{name}.png"]
    assert set(metrics["experiments"]) == {n for n, _ in reproduce.EXPERIMENTS}


def test_metrics_json_layout_is_documented(
    metrics: dict[str, Any], quick_run: tuple[int, Path]
) -> None:
    assert set(metrics) == set(reproduce.TOP_LEVEL_DOCS)
    assert metrics["quick"] is True and metrics["seed"] == 0
    keys_md = (quick_run[1] / "metrics.md").read_text(encoding="utf-8")
    for key in reproduce.TOP_LEVEL_DOCS:
        assert f"`{key}`" in keys_md
    for name, exp in metrics["experiments"].items():
        assert exp["status"] in ("ok", "not available", "failed")
        if exp["status"] != "ok":
            continue
        # every metric key is documented, in metric_docs and in metrics.md
        assert set(exp["metrics"]) <= set(exp["metric_docs"]), name
        section = keys_md.split(f"`experiments.{name}.metrics`")[1]
        for key in exp["metrics"]:
            assert f"`{key}`" in section, (name, key)
        for claim in exp["claims"]:
            assert set(claim) == {"text", "measured", "held", "note", "reason"}
            assert isinstance(claim["held"], bool)
            # a claim that did not hold says why in one line; one that held has no reason
            assert not (claim["held"] and claim["reason"]), claim["text"]


def test_report_is_small_and_opens_with_the_verdicts(
    quick_run: tuple[int, Path], metrics: dict[str, Any]
) -> None:
    report = (quick_run[1] / "report.md").read_text(encoding="utf-8")
    assert len(report.encode("utf-8")) <= 40_000
    claims = [c for e in metrics["experiments"].values() for c in e.get("claims", [])]
    held = sum(c["held"] for c in claims)
    head = report.split("## Summary")[0]
    assert f"**{held} of {len(claims)} claims held.**" in head.splitlines()[2]
    for c in claims:
        if not c["held"]:
            assert c["text"] in head
            if c["reason"]:
                assert c["reason"] in head


@pytest.mark.parametrize("name", MINE)
def test_core_numbers_are_finite(metrics: dict[str, Any], name: str) -> None:
    exp = metrics["experiments"][name]
    assert exp["status"] == "ok", exp["reason"]
    for key in CORE_KEYS[name]:
        values = _numbers(exp["metrics"][key])
        assert values, key
        assert all(isinstance(v, (int, float)) and math.isfinite(v) for v in values), key
    # no metric of ours was NaN/inf (jsonable turns those into None)
    for key, value in exp["metrics"].items():
        assert None not in _numbers(value), key


def test_other_experiments_are_ok_or_not_available(metrics: dict[str, Any]) -> None:
    for name, exp in metrics["experiments"].items():
        if name in MINE:
            continue
        assert exp["status"] in ("ok", "not available"), (name, exp["reason"])
        if exp["status"] == "ok":
            nums = [
                v
                for val in exp["metrics"].values()
                for v in _numbers(val)
                if isinstance(v, (int, float)) and not isinstance(v, bool)
            ]
            assert nums and all(math.isfinite(v) for v in nums)


def test_report_has_claims_figures_and_parameters(
    quick_run: tuple[int, Path], metrics: dict[str, Any]
) -> None:
    report = (quick_run[1] / "report.md").read_text(encoding="utf-8")
    for name, title in reproduce.EXPERIMENTS:
        assert f"## {title}" in report
        exp = metrics["experiments"][name]
        if exp["status"] == "ok":
            assert f"![{name}]({name}.png)" in report
            for claim in exp["claims"]:
                assert claim["measured"].replace("|", "\\|") in report
    assert "### Parameters that matter" in report
    n = sum(len(e.get("claims", [])) for e in metrics["experiments"].values())
    held = sum(c["held"] for e in metrics["experiments"].values() for c in e.get("claims", []))
    assert f"{held} of {n} claims held." in report


def test_claims_agree_with_their_numbers(metrics: dict[str, Any]) -> None:
    """Spot-check that a claim's verdict follows from the metrics it quotes."""
    vp = metrics["experiments"]["viapoint"]
    m = vp["metrics"]
    by_text = {c["text"]: c for c in vp["claims"]}
    c = next(
        c
        for t, c in by_text.items()
        if "accuracy at the via-points" in t and "discrete design, demos'" in t
    )
    assert c["held"] == (m["dmp.via_rms_error"] > m["promp_discrete.via_rms_error"])
    tg = metrics["experiments"]["targets"]
    lost = next(c for c in tg["claims"] if "similarity" in c["text"])
    mt = tg["metrics"]
    sweep = mt["via_gain_sweep"]
    assert [r["gain"] for r in sweep] == [0.0, 0.5, 1.0]
    assert lost["held"] == all(
        r["dmp_shape_rmse_rel"] >= 0.05 and r["dmp_shape_rmse_rel"] > 2 * r["promp_shape_rmse_rel"]
        for r in sweep
    )
    # the via-point effort claim is judged at matched accuracy
    effort = next(
        c
        for c in vp["claims"]
        if "non-relevant areas, at matched accuracy" in c["text"]
        and "discrete design, demos'" in c["text"]
    )
    assert effort["held"] == (
        m["matched_accuracy.dmp_effort_away"] > m["matched_accuracy.promp_effort_away"]
    )
    # and the blending claim in the fixed windows at the default width
    cb = metrics["experiments"]["combination"]
    blend = next(c for c in cb["claims"] if c["text"].startswith("Fig 3c"))
    row = next(r for r in cb["metrics"]["blend_width_sweep"] if r["width"] == 0.025)
    assert blend["held"] == row["held"]
    assert cb["parameters"]["blend_windows"] == [[0.0, 0.4], [0.6, 1.0]]


def test_matched_accuracy_equalises_the_errors(metrics: dict[str, Any]) -> None:
    m = metrics["experiments"]["viapoint"]["metrics"]
    for p in ("matched_accuracy.", "matched_accuracy.promp_continuous."):
        assert m[p + "dmp_via_rms_error"] == pytest.approx(m[p + "promp_via_rms_error"], rel=1e-4)
        assert 25.0 < m[p + "dmp_alpha_z"] < 200.0  # stiffer than the default gain
    # the DMP's exact effort at that gain lies between the sweep's neighbours (monotone in alpha_z)
    az = m["matched_accuracy.dmp_alpha_z"]
    lo = max(a for a in (12.5, 25.0, 50.0, 100.0) if a <= az)
    hi = min(a for a in (12.5, 25.0, 50.0, 100.0) if a >= az)
    e = m["matched_accuracy.dmp_effort_away"]
    assert m[f"dmp_sweep.alpha_z{lo:g}.effort_away_exact"] <= e
    assert e <= m[f"dmp_sweep.alpha_z{hi:g}.effort_away_exact"]


def test_blend_width_sweep_has_the_verdict_per_width(metrics: dict[str, Any]) -> None:
    sweep = metrics["experiments"]["combination"]["metrics"]["blend_width_sweep"]
    assert len(sweep) >= 3
    for r in sweep:
        assert set(r) == {"width", "before_to_first", "after_to_second", "held"}
        assert r["held"] == (r["before_to_first"] <= 0.1 and r["after_to_second"] <= 0.1)
    # wider sigmoids leave more of the inactive primitive in the fixed windows
    before = [r["before_to_first"] for r in sorted(sweep, key=lambda r: r["width"])]
    assert before == sorted(before)


def test_missing_and_failing_experiments_are_reported(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    failing = types.ModuleType("promp.experiments._test_failing")

    def run(*, quick: bool, seed: int) -> ExperimentResult:
        raise RuntimeError("boom")

    failing.run = run  # type: ignore[attr-defined]
    needy = types.ModuleType("promp.experiments._test_needy")

    def run_needy(*, quick: bool, seed: int) -> ExperimentResult:
        raise ModuleNotFoundError("No module named 'mujoco'", name="mujoco")

    needy.run = run_needy  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "promp.experiments._test_failing", failing)
    monkeypatch.setitem(sys.modules, "promp.experiments._test_needy", needy)
    monkeypatch.setattr(
        reproduce,
        "EXPERIMENTS",
        (
            ("_test_missing", "Missing one"),
            ("_test_failing", "Failing one"),
            ("_test_needy", "Needs mujoco"),
        ),
    )
    code = reproduce.main(["--out", str(tmp_path)])
    assert code == 1
    doc = json.loads((tmp_path / "metrics.json").read_text(encoding="utf-8"))
    assert doc["experiments"]["_test_missing"]["status"] == "not available"
    assert doc["experiments"]["_test_missing"]["reason"] == "module not present"
    assert doc["experiments"]["_test_failing"]["status"] == "failed"
    assert "boom" in doc["experiments"]["_test_failing"]["reason"]
    assert doc["experiments"]["_test_needy"]["status"] == "not available"
    assert doc["experiments"]["_test_needy"]["reason"] == "needs mujoco"
    report = (tmp_path / "report.md").read_text(encoding="utf-8")
    assert "*not available*" in report and "*failed*: RuntimeError: boom" in report


def test_progress_without_tqdm(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm -> ImportError
    monkeypatch.setattr(reproduce, "EXPERIMENTS", (("_test_missing", "Missing one"),))
    assert reproduce.main(["--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "[1/1] _test_missing ..." in err and "[1/1] _test_missing: not available" in err


def test_bad_arguments_exit_2(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="2"):
        reproduce.main(["--out", str(tmp_path), "--only", "no_such_experiment"])
    with pytest.raises(SystemExit, match="2"):
        reproduce.main(["--seed", "x"])


# ----------------------------------------------------------------------------- common


def test_results_are_frozen() -> None:
    c = Claim("a", "b", True)
    r = ExperimentResult("x", {}, {}, [c])
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.held = False  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.name = "y"  # type: ignore[misc]


def test_require() -> None:
    assert require(0, "x") == 0
    with pytest.raises(RuntimeError, match="carry no targets"):
        require(None, "targets")


def test_jsonable() -> None:
    out = jsonable(
        {
            "a": np.arange(3),
            "b": (np.float32(0.5), np.int64(2)),
            3: np.bool_(True),
            "c": [float("inf"), np.nan],
        }
    )
    assert out == {"a": [0, 1, 2], "b": [0.5, 2], "3": True, "c": [None, None]}
    json.dumps(out, allow_nan=False)


def test_rmse_and_profile_error() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(4, 7)), rng.normal(size=(4, 7))
    assert_allclose(rmse(a, b), np.sqrt(((a - b) ** 2).sum() / a.size), rtol=1e-12)
    assert_allclose(rmse(a, b, axis=1), np.linalg.norm(a - b, axis=1) / np.sqrt(7), rtol=1e-12)
    r = np.abs(b) + 0.1
    assert_allclose(profile_error(r * 1.2, r), 0.2, rtol=1e-12)
    assert profile_error(r, r) == 0.0
    with pytest.raises(ValueError, match="all zeros"):
        profile_error([1.0, 2.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="`reference` must have shape"):
        profile_error([1.0, 2.0], [1.0])


def test_sigmoid_activations() -> None:
    t = np.linspace(-10.0, 10.0, 2001)
    a = sigmoid_activations(t, 0.5, 1e-3)  # extreme arguments: no overflow warning
    assert_allclose(a.sum(axis=1), 1.0, atol=1e-15)
    assert np.all(np.diff(a[:, 1]) >= 0)
    t2 = np.linspace(0.0, 1.0, 11)
    a2 = sigmoid_activations(t2, 0.5, 0.1)
    assert_allclose(a2[:, 1], 1.0 / (1.0 + np.exp(-(t2 - 0.5) / 0.1)), rtol=1e-12)
    assert_allclose(a2[5], [0.5, 0.5], rtol=1e-12)
    with pytest.raises(ValueError, match="`width` must be > 0"):
        sigmoid_activations(t2, 0.5, 0.0)


def test_away_mask() -> None:
    t = np.linspace(0.0, 1.0, 11)
    m = away_mask(t, [0.3, 1.0], 0.15)
    want = [i not in (2, 3, 4, 9, 10) for i in range(11)]  # within 0.15 s of 0.3 or 1.0
    assert_array_equal(m, want)
    with pytest.raises(ValueError, match="`window` must be >= 0"):
        away_mask(t, [0.3], -1.0)


def test_commanded_controls_equal_noise_free_controls() -> None:
    p = promp.ProMP(
        basis=promp.GaussianBasis(6),
        weight_mean=np.linspace(0, 1, 6),
        weight_cov=0.1 * np.eye(6),
        duration=1.0,
    )
    ctl = promp.FeedbackController.from_trajectory(
        p.trajectory(np.linspace(0, 1, 51)), control_noise=np.zeros((1, 1))
    )
    sim = promp.simulate(ctl, 7, rng=0)
    assert_allclose(commanded_controls(ctl, sim.states), sim.controls, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="`states` must have shape"):
        commanded_controls(ctl, np.zeros((2, 50, 2)))


def test_expected_effort_matches_monte_carlo() -> None:
    p = promp.ProMP(
        basis=promp.GaussianBasis(6),
        weight_mean=np.linspace(0, 1, 12),
        weight_cov=0.05 * np.eye(12),
        duration=1.0,
    )
    ctl = promp.FeedbackController.from_trajectory(
        p.trajectory(np.linspace(0, 1, 41)), control_noise=0.5 * np.eye(2)
    )
    mom = promp.closed_loop_moments(ctl)
    exact = expected_effort(ctl, mom.mean, mom.cov)
    sim = promp.simulate(ctl, 20000, rng=3)
    mc = np.sum(commanded_controls(ctl, sim.states) ** 2, axis=2).mean(axis=0)
    assert_allclose(exact, mc, rtol=0.05)
    with pytest.raises(ValueError, match="`cov` must have shape"):
        expected_effort(ctl, mom.mean, mom.cov[:-1])


def test_dmp_controller_gives_the_dmp_moments() -> None:
    t = np.linspace(0.0, 1.0, 101)
    q = np.stack([np.sin(np.pi * t) + t, 0.5 * t**2], axis=1)
    dmp = promp.DMP.fit(t, q, n_basis=15).with_goal([1.2, 0.3], goal_velocity=[0.1, 0.0])
    exact = promp.closed_loop_moments(dmp_controller(dmp, t))
    assert_allclose(exact.mean, dmp.rollout(t), rtol=1e-9, atol=1e-10)
    su = np.array([[2.0, 0.3], [0.3, 1.0]])
    moments = promp.closed_loop_moments(dmp_controller(dmp, t, control_noise=su))
    sim = promp.simulate_dmp(dmp, t, 4000, control_noise=su, rng=1)
    mc_std = sim.states.std(axis=0)
    assert_allclose(np.sqrt(np.diagonal(moments.cov, axis1=1, axis2=2))[1:], mc_std[1:], rtol=0.06)
    scalar = promp.closed_loop_moments(dmp_controller(dmp, t, control_noise=0.5))
    vector = promp.closed_loop_moments(dmp_controller(dmp, t, control_noise=[0.5, 0.5]))
    assert_allclose(scalar.cov, vector.cov, rtol=1e-12)
    with pytest.raises(ValueError, match="`control_noise` must have shape"):
        dmp_controller(dmp, t, control_noise=np.ones((3, 3)))
    with pytest.raises(ValueError, match="`control_noise` must have shape"):
        dmp_controller(dmp, t, control_noise=[1.0, 2.0, 3.0])


def test_fmt() -> None:
    assert fmt(1234.5678) == "1.23e+03"
    assert fmt(np.array([0.5, 2])) == "[0.5, 2]"
    assert fmt(False) == "no"
    assert fmt(np.int64(3)) == "3"
    assert fmt("S1") == "S1"
    assert fmt(float("nan")) == "nan"


# ----------------------------------------------------------------------------- rhythmic


def test_fourier_template() -> None:
    f = fourier_template(NOMINAL_COEFFICIENTS)
    z = np.linspace(0, 2, 9)
    want = np.sin(2 * np.pi * z) + 0.3 * np.cos(4 * np.pi * z) + 0.2 * np.sin(6 * np.pi * z)
    assert_allclose(f(z)[:, 0], want, atol=1e-12)
    with pytest.raises(ValueError, match="shape \\(n_harmonics, 2\\)"):
        fourier_template(np.ones((2, 3)))


def test_estimate_phase_recovers_the_generator() -> None:
    demos = rhythmic_demos(6, n_periods=2, coefficients=NOMINAL_COEFFICIENTS, rng=5)
    est = estimate_phase(
        demos.times, demos.positions, fourier_template(NOMINAL_COEFFICIENTS), period=1.0
    )
    one = demos.times[0] <= 1.0
    true_speed = np.stack(demos.phase_velocity)[:, one].mean(axis=0)
    assert profile_error(est.phase.dz(demos.times[0][one]), true_speed) < 0.05
    true_offsets = np.array([z[0] for z in demos.phase])
    assert_allclose(est.offsets - est.offsets.mean(), true_offsets - true_offsets.mean(), atol=0.01)
    for z_est, z_true in zip(est.phases, demos.phase, strict=True):
        assert np.all(np.diff(z_est) > 0)
        assert rmse(z_est - z_est[0], z_true - z_true[0]) < 0.02
    assert_allclose(est.phase.z([0.0, 1.0]), [0.0, 1.0], atol=1e-12)


def test_estimate_phase_validation() -> None:
    t = np.linspace(0, 1, 50)
    y = np.sin(2 * np.pi * t)[:, None]
    f = fourier_template([(0.0, 1.0)])
    with pytest.raises(ValueError, match="same length"):
        estimate_phase([t, t], [y], f, period=1.0)
    with pytest.raises(ValueError, match="`times\\[0\\]` has 49 entries"):
        estimate_phase([t[:-1]], [y], f, period=1.0)
    with pytest.raises(ValueError, match="`n_harmonics` must be >= 1"):
        estimate_phase([t], [y], f, period=1.0, n_harmonics=0)
    with pytest.raises(ValueError, match="`period` must be > 0"):
        estimate_phase([t], [y], f, period=0.0)
    t2 = np.arange(0.0, 2.0, 0.01)
    backwards = f(t2 - 0.1 * np.sin(4 * np.pi * t2))  # its phase runs backwards at times
    with pytest.raises(ValueError, match="not positive everywhere"):
        estimate_phase([t2], [backwards], f, period=1.0, n_harmonics=2)


def test_sample_with_timing_shifts_time() -> None:
    basis = promp.VonMisesBasis(8)
    mean = np.random.default_rng(0).normal(size=8)
    p = promp.ProMP(basis=basis, weight_mean=mean, weight_cov=np.zeros((8, 8)), duration=1.0)
    t = np.linspace(0.0, 2.0, 41)
    s = sample_with_timing(p, t, np.full(3, 0.1), 4, rng=np.random.default_rng(1))
    assert s.shape == (4, 41, 1)
    assert_allclose(s, np.broadcast_to(p.mean_positions(t + 0.1), s.shape), atol=1e-12)
    q = sample_with_timing(p, t, np.array([-0.05, 0.05]), 2000, rng=np.random.default_rng(2))
    assert q[:, :, 0].std(axis=0).max() > 0.01  # the timing spread makes the samples differ
    with pytest.raises(ValueError, match="`n_samples` must be >= 1"):
        sample_with_timing(p, t, np.zeros(2), 0, rng=np.random.default_rng(0))


# ----------------------------------------------------------------------------- rhythmic


def test_period_to_period_std_matches_explicit_loops() -> None:
    rng = np.random.default_rng(0)
    q = rng.normal(size=(3, 350))
    n = 100
    total = []
    for r in range(3):  # brute force: every trajectory, every time within the period
        for j in range(n):
            vals = [q[r, p * n + j] for p in range(3)]
            total.append(np.std(vals, ddof=1))
    assert period_to_period_std(q, n) == pytest.approx(np.mean(total), rel=1e-12)
    with pytest.raises(ValueError, match="at least two periods"):
        period_to_period_std(q, 200)
    with pytest.raises(ValueError, match="steps_per_period"):
        period_to_period_std(q, 0)


def test_rhythmic_dmp_reproduces_its_demonstration_without_noise() -> None:
    t = np.arange(301) * 0.01
    y = (np.sin(2 * np.pi * t) + 0.3 * np.cos(4 * np.pi * t))[:, None]
    yd = (2 * np.pi * np.cos(2 * np.pi * t) - 1.2 * np.pi * np.sin(4 * np.pi * t))[:, None]
    dmp = RhythmicDMP.fit(t, y, yd, period=1.0, n_basis=25)
    assert dmp.stiffness == pytest.approx(25.0 * 6.25) and dmp.damping == pytest.approx(25.0)
    # the forcing term is the least-squares fit of tau^2 ydd - alpha (beta (g - y) - tau yd)
    ydd = np.gradient(yd, t, axis=0)
    target = ydd - 156.25 * (y.mean() - y) + 25.0 * yd
    phi = promp.VonMisesBasis(25)(t)
    w_ref = np.linalg.lstsq(phi, target, rcond=None)[0]
    assert_allclose(dmp.forcing(t), phi @ w_ref, atol=1e-4 * np.abs(target).max())
    ctl = dmp.controller(t, initial_mean=[y[0, 0], yd[0, 0]], initial_cov=np.zeros((2, 2)))
    mom = promp.closed_loop_moments(ctl)
    assert np.max(np.abs(mom.mean[:, 0] - y[:, 0])) < 0.02
    assert np.max(mom.cov) < 1e-20  # no noise, exact start: a deterministic policy
    # with noise, the exact std is that of Monte-Carlo rollouts
    noisy = dmp.controller(
        t, initial_mean=[y[0, 0], yd[0, 0]], initial_cov=np.zeros((2, 2)), control_noise=2.0
    )
    std = np.sqrt(promp.closed_loop_moments(noisy).cov[:, 0, 0])
    mc = promp.simulate(noisy, 4000, rng=1).states[:, :, 0].std(axis=0, ddof=1)
    assert_allclose(mc[50:], std[50:], rtol=0.08)
    # periodic: after the transient every period repeats the last
    assert np.max(np.abs(mom.mean[200:, 0] - mom.mean[100:201, 0])) < 1e-2


def test_rhythmic_dmp_validation() -> None:
    t = np.arange(101) * 0.01
    y = np.sin(2 * np.pi * t)[:, None]
    with pytest.raises(ValueError, match="period"):
        RhythmicDMP.fit(t, y, y, period=0.0)
    with pytest.raises(ValueError, match="positions"):
        RhythmicDMP.fit(t, y[:-1], y[:-1], period=1.0)
    with pytest.raises(ValueError, match="velocities"):
        RhythmicDMP.fit(t, y, y[:-1], period=1.0)
    with pytest.raises(ValueError, match="ridge"):
        RhythmicDMP.fit(t, y, y, period=1.0, ridge=-1.0)
    with pytest.raises(ValueError, match="alpha_z"):
        RhythmicDMP.fit(t, y, y, period=1.0, alpha_z=0.0)
    dmp = RhythmicDMP.fit(t, y, y, period=1.0)
    with pytest.raises(ValueError, match="initial_mean"):
        dmp.controller(t, initial_mean=[0.0], initial_cov=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="control_noise"):
        dmp.controller(t, initial_mean=[0.0, 0.0], initial_cov=np.zeros((2, 2)), control_noise=-1.0)


def test_rhythmic_demos_period_to_period_variability() -> None:
    exact = rhythmic_demos(4, rng=2)
    same = rhythmic_demos(4, rng=2, per_period_variability=0.0)
    assert_array_equal(exact.positions[1], same.positions[1])
    assert period_to_period_std(np.stack(exact.positions)[:, :, 0], 100) < 1e-12
    d = rhythmic_demos(4, rng=2, per_period_variability=0.1, dt=0.0005)
    q = np.stack(d.positions)[:, :, 0]
    assert period_to_period_std(q[:, ::20], 100) > 0.01
    # smooth, and the velocities are the derivative of the positions (central differences)
    v = np.stack(d.velocities)[:, :, 0]
    fd = np.gradient(q, d.times[0], axis=1)
    assert np.max(np.abs(fd[:, 2:-2] - v[:, 2:-2])) < 1e-3 * np.max(np.abs(v))
    with pytest.raises(ValueError, match="per_period_variability"):
        rhythmic_demos(2, per_period_variability=-0.1)


def test_sweeps_and_rhythmic_keys_in_metrics(metrics: dict[str, Any]) -> None:
    rh = metrics["experiments"]["rhythmic"]
    assert rh["parameters"]["per_period_variability"] > 0
    assert rh["metrics"]["demos.period_to_period_std"] > 0
    for key in ("promp_closed_loop.std_ratio", "rhythmic_dmp.std_ratio"):
        assert math.isfinite(rh["metrics"][key])
    tt = metrics["experiments"]["table_tennis"]
    if tt["status"] == "ok":
        m = tt["metrics"]
        assert len(m["estimation_noise_sweep"]) >= 3
        for k in ("promp.hit_only_error_mean", "dmp.hit_only_error_mean"):
            assert k in m
