"""Tests for promp.fitting: the typed FitInfo record, its model-file form (old files included)
and the demonstrations' duration distribution."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import promp
from promp import EMPrior, FitInfo, GaussianBasis, ProMP, VonMisesBasis
from promp.fitting import DURATION_LOG_STD_FLOOR, duration_distribution


def _demos(n=4, seed=0):
    rng = np.random.default_rng(seed)
    times, demos = [], []
    for _ in range(n):
        dur = rng.uniform(0.6, 1.8)
        t = rng.uniform(-2, 2) + np.linspace(0, dur, int(rng.integers(30, 60)))
        z = (t - t[0]) / dur
        demos.append(np.stack([np.sin(np.pi * z), z], axis=1) * rng.normal(1, 0.1))
        times.append(t)
    return demos, times


def test_fit_info_fields_of_an_em_fit():
    demos, times = _demos(5)
    p = ProMP.fit(demos, GaussianBasis(6), times=times)
    info = p.fit_info
    assert isinstance(info, FitInfo)
    assert info.method == "em" and info.n_demos == 5 and info.converged is True
    assert info.n_iter == len(info.log_likelihood_history) == len(info.log_posterior_history)
    assert info.log_likelihood == info.log_likelihood_history[-1]
    assert_allclose(info.noise_std, p.observation_noise, rtol=0)
    assert info.prior == EMPrior()
    spans = [t[-1] - t[0] for t in times]
    assert info.durations == tuple(spans)
    logs = np.log(spans)
    assert info.duration_log_mean == pytest.approx(np.mean(logs), rel=1e-12)
    # the ML estimate: the root mean square deviation of the log-durations (ddof=0)
    ml = math.sqrt(sum((v - np.mean(logs)) ** 2 for v in logs) / len(logs))
    assert info.duration_log_std == pytest.approx(ml, rel=1e-12)
    with pytest.raises(AttributeError):
        info.method = "x"  # type: ignore[misc]


def test_fit_info_two_stage_periodic_and_phases():
    demos, times = _demos(3)
    two = ProMP.fit(demos, GaussianBasis(5), times=times, method="two_stage").fit_info
    assert two.method == "two_stage" and two.n_iter == 0 and two.prior is None
    assert two.log_likelihood is None and two.log_likelihood_history == ()
    per = ProMP.fit(demos, VonMisesBasis(5), times=times, period=0.5).fit_info
    assert per.durations == (0.5, 0.5, 0.5)  # the period: the primitive's duration per demo
    assert per.duration_log_mean == pytest.approx(math.log(0.5))
    assert per.duration_log_std == DURATION_LOG_STD_FLOOR
    zs = [(t - t[0]) / (t[-1] - t[0]) for t in times]
    ph = ProMP.fit(demos, GaussianBasis(5), phases=zs).fit_info
    assert ph.durations == () and ph.duration_log_mean is None and ph.duration_log_std is None


def test_duration_floor_for_one_demo_or_equal_durations():
    demos, times = _demos(1)
    info = ProMP.fit(demos, GaussianBasis(5), times=times).fit_info
    assert info.duration_log_std == DURATION_LOG_STD_FLOOR
    assert info.duration_log_mean == pytest.approx(math.log(times[0][-1] - times[0][0]))
    assert duration_distribution([2.0, 2.0, 2.0]) == (pytest.approx(math.log(2.0)), 0.05)
    for bad in ([], [1.0, 0.0], [1.0, np.inf], [-1.0]):
        with pytest.raises(ValueError, match="`durations` must be finite and > 0"):
            duration_distribution(bad)


def test_str_is_the_rows():
    demos, times = _demos(3)
    info = ProMP.fit(demos, GaussianBasis(5), times=times).fit_info
    text = str(info)
    assert text.splitlines()[0] == "learner         em (EM with a prior), 3 demonstrations"
    assert f"iterations      {info.n_iter} (converged)" in text
    assert "noise std       q0 " in text
    assert "prior           strength 1, scale 0.1" in text
    assert "duration model  log-normal, median" in text
    assert [k for k, _ in info.rows(["a", "b"])][:4] == [
        "learner",
        "iterations",
        "log-likelihood",
        "noise std",
    ]
    assert dict(info.rows(["a", "b"]))["noise std"].startswith("a ")
    assert str(FitInfo()) == "learner  unknown"


def test_round_trip_through_a_model_file(tmp_path):
    demos, times = _demos(4)
    prior = EMPrior(strength=2.0, cov=np.eye(12) * 0.01, mean_strength=1.0, mean=np.zeros(12))
    p = ProMP.fit(demos, GaussianBasis(6), times=times, prior=prior)
    f = tmp_path / "m.json"
    p.save(f)
    q = promp.load(f)
    assert q.fit_info == p.fit_info and q.fit_info.prior == prior
    assert np.array_equal(q.fit_info.prior.cov, prior.cov)
    raw = json.loads(f.read_text())["model"]["fit_info"]
    assert raw["log_likelihood"] == p.fit_info.log_likelihood  # readable without promp


def test_old_model_files_load(tmp_path):
    """A file written before FitInfo: fit_info a plain dict, no durations."""
    p = ProMP(basis=GaussianBasis(3), weight_mean=np.zeros(3), weight_cov=np.eye(3), duration=1.0)
    p.save(tmp_path / "m.json")
    doc = json.loads((tmp_path / "m.json").read_text())
    doc["model"]["fit_info"] = {
        "method": "em",
        "n_demos": 5,
        "n_iter": 12,
        "converged": True,
        "log_likelihood": 3.5,
        "log_likelihood_history": [1.0, 3.5],
    }
    (tmp_path / "old.json").write_text(json.dumps(doc))
    info = promp.load(tmp_path / "old.json").fit_info
    assert info == FitInfo(
        method="em", n_demos=5, n_iter=12, converged=True, log_likelihood_history=(1.0, 3.5)
    )
    assert info.log_likelihood == 3.5 and info.durations == () and dict(info.extra) == {}
    # a recorded log-likelihood that disagrees with the history is kept, not lost
    doc["model"]["fit_info"]["log_likelihood"] = 9.0
    (tmp_path / "odd.json").write_text(json.dumps(doc))
    assert promp.load(tmp_path / "odd.json").fit_info.extra == {"log_likelihood_recorded": 9.0}


def test_constructor_accepts_the_dict_form():
    kw = dict(basis=GaussianBasis(3), weight_mean=np.zeros(3), weight_cov=np.eye(3), duration=1.0)
    p = ProMP(**kw, fit_info={"method": "two_stage", "note": "x"})
    assert p.fit_info == FitInfo(method="two_stage", extra={"note": "x"})
    with pytest.raises(TypeError, match="`fit_info` must be a FitInfo, a mapping or None"):
        ProMP(**kw, fit_info=[1, 2])  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kw", "exc", "match"),
    [
        ({"method": 3}, TypeError, r"`fit_info.method` must be a string"),
        ({"n_demos": 1.5}, TypeError, r"`fit_info.n_demos` must be an integer"),
        ({"n_iter": -1}, ValueError, r"`fit_info.n_iter` must be >= 0"),
        ({"converged": "yes"}, TypeError, r"`fit_info.converged` must be a bool"),
        ({"log_likelihood_history": "ab"}, TypeError, r"must be a sequence of numbers"),
        ({"log_posterior_history": [1.0, "x"]}, TypeError, r"log_posterior_history\[1\]"),
        ({"noise_std": [0.1, -0.1]}, ValueError, r"`fit_info.noise_std` must be >= 0"),
        ({"noise_std": [np.nan]}, ValueError, r"`fit_info.noise_std\[0\]` must be finite"),
        ({"prior": {"strength": -1.0}}, ValueError, r"`strength` must be > 0"),
        ({"prior": {"bogus": 1}}, ValueError, r"`prior`: unknown field\(s\) \['bogus'\]"),
        ({"prior": 3}, TypeError, r"`prior` must be a mapping"),
        ({"durations": [1.0, 0.0]}, ValueError, r"`fit_info.durations` must be > 0"),
        ({"duration_log_mean": np.inf}, ValueError, r"`fit_info.duration_log_mean` must be fin"),
        ({"duration_log_std": 0.0}, ValueError, r"`fit_info.duration_log_std` must be > 0"),
        ({"extra": 3}, TypeError, r"`fit_info.extra` must be a mapping"),
        ({"extra": {"n_iter": 3}}, ValueError, r"`fit_info.extra` must not hold the fields"),
    ],
)
def test_fit_info_validation(kw, exc, match):
    with pytest.raises(exc, match=match):
        FitInfo(**kw)


def test_from_dict_needs_a_mapping():
    with pytest.raises(TypeError, match="`fit_info` must be a mapping, got list"):
        FitInfo.from_dict([1])  # type: ignore[arg-type]
