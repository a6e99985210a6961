"""Determinism: the same seed gives bit-identical samples, rollouts, DMP simulations and fits,
in this process (twice) and in a fresh subprocess; EM is deterministic; nothing touches the
global ``numpy.random`` state."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

import promp
from promp import DMP, FeedbackController, GaussianBasis, ProMP, ViaPoint

ROOT = Path(__file__).resolve().parents[1]


def _digest(*arrays: object) -> str:
    h = hashlib.sha256()
    for a in arrays:
        arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
        h.update(str(arr.shape).encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def _model() -> ProMP:
    rng = np.random.default_rng(0)
    nw = 2 * 8
    a = rng.standard_normal((nw, nw))
    return ProMP(
        basis=GaussianBasis(8),
        weight_mean=rng.standard_normal(nw),
        weight_cov=a @ a.T / nw + 0.01 * np.eye(nw),
        duration=1.0,
        observation_noise=[0.02, 0.05],
    )


def _demos() -> list[np.ndarray]:
    rng = np.random.default_rng(1)
    out = []
    for _ in range(6):
        t = np.linspace(0.0, 1.0, int(rng.integers(30, 50)))
        out.append(
            np.stack([rng.normal(1, 0.1) * np.sin(np.pi * t), rng.normal(0.5, 0.1) * t], axis=1)
            + 0.01 * rng.standard_normal((t.size, 2))
        )
    return out


def fingerprints() -> dict[str, str]:
    """SHA-256 of every seeded result (also run in a subprocess by the test below)."""
    p = _model()
    t = np.linspace(0.0, 1.0, 51)
    out = {
        "sample": _digest(p.sample(t, 20, rng=7)),
        "sample_with_noise": _digest(p.sample(t, 20, rng=7, with_noise=True)),
        "sample_batched": _digest(
            p.condition(0.5, position=np.zeros((3, 2)), position_std=0.1).sample(t, 5, rng=7)
        ),
        "condition": _digest(
            *(lambda q: (q.weight_mean, q.weight_cov))(
                p.condition_on(
                    [
                        ViaPoint(0.2, position=[0.1, 0.2]),
                        ViaPoint(0.8, velocity=[0.0], dofs=[1], velocity_std=0.01),
                    ]
                )
            )
        ),
    }
    ctl = FeedbackController.from_trajectory(p.trajectory(t))
    roll = promp.simulate(ctl, 40, rng=11)
    out["controller"] = _digest(ctl.K, ctl.k, ctl.control_noise)
    out["rollouts"] = _digest(roll.states, roll.controls)
    out["rollouts_given_start"] = _digest(
        promp.simulate(ctl, 5, initial_state=np.zeros(4), rng=12).states
    )
    out["control_with_noise"] = _digest(ctl.control(5, np.zeros((3, 4)), noise=True, rng=3))
    cl = promp.closed_loop_moments(ctl)
    out["closed_loop"] = _digest(cl.mean, cl.cov)
    out["blend"] = _digest(
        *(lambda d: (d.mean, d.cov, d.cross_cov))(
            promp.blend(
                [p, p.condition(0.5, position=[1.0, 0.0], position_std=0.05)],
                t,
                np.stack([1.0 - t, t], axis=1) + 1e-3,
            )
        )
    )
    dmp = DMP.fit(t, (10 * t**3 - 15 * t**4 + 6 * t**5)[:, None], n_basis=15)
    sim = promp.simulate_dmp(dmp, t, 30, control_noise=0.01, rng=5)
    out["dmp_weights"] = _digest(dmp.weights)
    out["dmp_simulation"] = _digest(sim.states, sim.controls)
    demos = _demos()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", promp.ConvergenceWarning)
        em = ProMP.fit(demos, GaussianBasis(8), dt=0.02)
        two = ProMP.fit(demos, GaussianBasis(8), dt=0.02, method="two_stage")
    assert em.fit_info is not None
    out["fit_em"] = _digest(
        em.weight_mean, em.weight_cov, em.observation_noise, em.fit_info.log_likelihood_history
    )
    out["fit_two_stage"] = _digest(two.weight_mean, two.weight_cov, two.observation_noise)
    return out


def test_same_seed_is_bit_identical_within_a_process() -> None:
    a, b = fingerprints(), fingerprints()
    assert a == b
    assert len(set(a.values())) == len(a)  # every entry hashes something different


def test_same_seed_is_bit_identical_in_a_fresh_process() -> None:
    code = (
        "import json, sys; sys.path[:0] = [sys.argv[1], sys.argv[2]]; "
        "import test_determinism as m; print(json.dumps(m.fingerprints()))"
    )
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    res = subprocess.run(
        [sys.executable, "-c", code, str(ROOT / "tests"), str(ROOT / "src")],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=True,
    )
    assert json.loads(res.stdout.strip().splitlines()[-1]) == fingerprints()


def test_int_seed_equals_generator_and_other_seeds_differ() -> None:
    p = _model()
    t = np.linspace(0.0, 1.0, 11)
    assert np.array_equal(p.sample(t, 4, rng=7), p.sample(t, 4, rng=np.random.default_rng(7)))
    assert not np.array_equal(p.sample(t, 4, rng=7), p.sample(t, 4, rng=8))
    ctl = FeedbackController.from_trajectory(p.trajectory(t))
    assert np.array_equal(
        promp.simulate(ctl, 3, rng=1).states,
        promp.simulate(ctl, 3, rng=np.random.default_rng(1)).states,
    )
    assert not np.array_equal(
        promp.simulate(ctl, 3, rng=1).states, promp.simulate(ctl, 3, rng=2).states
    )
    fine = np.linspace(0.0, 1.0, 101)
    dmp = DMP.fit(fine, fine[:, None] ** 2)
    a = promp.simulate_dmp(dmp, fine, 2, control_noise=0.1, rng=4).states
    assert np.array_equal(a, promp.simulate_dmp(dmp, fine, 2, control_noise=0.1, rng=4).states)
    assert not np.array_equal(a, promp.simulate_dmp(dmp, fine, 2, control_noise=0.1, rng=5).states)
    # a Generator passed in is advanced, as numpy does: two draws from it differ
    gen = np.random.default_rng(9)
    assert not np.array_equal(p.sample(t, 2, rng=gen), p.sample(t, 2, rng=gen))


def test_em_is_deterministic_and_ignores_the_global_state() -> None:
    demos = _demos()
    fits = []
    for seed in (1, 2):
        np.random.seed(seed)  # noqa: NPY002 - the legacy global state must play no part
        fits.append(ProMP.fit(demos, GaussianBasis(8), dt=0.02))
    a, b = fits
    assert np.array_equal(a.weight_mean, b.weight_mean)
    assert np.array_equal(a.weight_cov, b.weight_cov)
    assert np.array_equal(a.observation_noise, b.observation_noise)
    assert a.fit_info == b.fit_info
    assert a.fit_info is not None and a.fit_info.converged


def test_nothing_touches_the_global_random_state() -> None:
    np.random.seed(123)  # noqa: NPY002 - checked to be left alone
    state = np.random.get_state()  # noqa: NPY002
    p = _model()
    t = np.linspace(0.0, 1.0, 11)
    x, y = p.sample(t, 3), p.sample(t, 3)  # rng=None: fresh OS entropy each time
    assert not np.array_equal(x, y)
    ctl = FeedbackController.from_trajectory(p.trajectory(t))
    promp.simulate(ctl, 2)
    ctl.control(1, np.zeros(4), noise=True)
    fine = np.linspace(0.0, 1.0, 101)
    promp.simulate_dmp(DMP.fit(fine, fine[:, None]), fine, 2, control_noise=0.1)
    after = np.random.get_state()  # noqa: NPY002
    assert after[0] == state[0] and np.array_equal(after[1], state[1]) and after[2:] == state[2:]
