"""Property-based fuzzing of promp's public entry points (hypothesis).

For generated inputs, good and bad, every entry point either raises one of the documented
exceptions (``ValueError``/``TypeError``, or their subclasses ``ConditioningError``,
``ModelFileError``, ``DemoFileError``) or returns finite values; covariances stay symmetric PSD
(smallest eigenvalue >= -1e-9 times the scale) after any chain of up to 20 operations
(condition, product, retimed, blend, then trajectory); caller arrays are never changed.

"PSD" scale: a learned or blended covariance is judged against its own largest eigenvalue.
Exact via-points collapse a conditioned covariance to round-off of the *prior*, where no
finite-precision update can make the collapsed matrix's own eigenvalue ratio meaningful, so
a conditioned weight covariance is judged against the largest eigenvalue of the covariances
that entered the chain (a trajectory covariance: that times ``max_t |psi_t|^2 + |dpsi_t|^2``).

Two hypothesis profiles are registered here (and applied per test, so other modules keep their
own settings): ``promp-normal`` (50 examples, derandomised, no deadline, no example database),
run in the normal suite, and ``promp-long`` (10^4 chains; and 500 random examples of every
entry-point test) for the dedicated run ``PROMP_FUZZ=long pytest tests/test_fuzz.py``; the long
chain test is marked ``fuzz`` and skipped without ``PROMP_FUZZ=long``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, note, settings
from hypothesis import strategies as st

import promp
from promp import (
    DMP,
    ConditioningError,
    ConvergenceWarning,
    FeedbackController,
    GaussianBasis,
    LinearPhase,
    ModelFileError,
    ProMP,
    SpeedProfilePhase,
    TrajectoryDistribution,
    ViaPoint,
    VonMisesBasis,
)
from promp.cli import main as cli_main
from promp.io.demos import read_demos

_HEALTH = [HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much]
settings.register_profile(
    "promp-normal",
    max_examples=50,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=_HEALTH,
    print_blob=True,
)
settings.register_profile(
    "promp-long",
    max_examples=10_000,
    deadline=None,
    database=None,
    suppress_health_check=_HEALTH,
    print_blob=True,
)
NORMAL = settings.get_profile("promp-normal")
LONG = settings.get_profile("promp-long")
LONG_RUN = os.environ.get("PROMP_FUZZ") == "long"
# the entry points: 50 derandomised examples (25 for EM fits and controllers) in the normal
# suite; in the long run 500 (200) random ones each, besides the 10^4 chains
ENTRY = settings(LONG, max_examples=500) if LONG_RUN else NORMAL
SMALL = settings(LONG, max_examples=200) if LONG_RUN else settings(NORMAL, max_examples=25)

DOCUMENTED = (ValueError, TypeError)  # and their subclasses
SCALES = (1e-6, 1e-3, 1.0, 1e3, 1e6)
# documented errors a *valid* chain may meet: a contradictory exact via-point, a product or
# blend that needs a full-rank covariance, a batched primitive where one is not allowed
CHAIN_ERRORS = re.compile(r"inconsistent|singular|not positive definite|batched")


# ---------------------------------------------------------------------------------- helpers
@contextlib.contextmanager
def quiet() -> Iterator[None]:
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # an overflow is a bug, not a result
        warnings.simplefilter("ignore", ConvergenceWarning)
        warnings.simplefilter("ignore", UserWarning)  # e.g. ControlNoiseWarning
        yield


def attempt(f: Callable[..., Any], *args: Any, **kw: Any) -> Any:
    """``f(*args, **kw)``, or None when it raises a documented error."""
    try:
        with quiet():
            return f(*args, **kw)
    except DOCUMENTED as exc:
        note(f"documented error: {type(exc).__name__}: {exc}")
        return None


def finite(*arrays: Any) -> None:
    for a in arrays:
        if a is not None:
            assert np.all(np.isfinite(a)), "non-finite output"


def psd(c: np.ndarray, ref: float | None = None) -> None:
    """Finite, exactly symmetric, min eig >= -1e-9 * scale (``ref`` or the largest eig)."""
    c = np.asarray(c)
    finite(c)
    assert np.array_equal(c, np.swapaxes(c, -1, -2)), "not symmetric"
    w = np.linalg.eigvalsh(c)
    top = float(np.max(w)) if ref is None else max(float(np.max(w)), ref)
    assert float(np.min(w)) >= -1e-9 * max(top, 0.0), (float(np.min(w)), top)


def traj_scale(p: ProMP, t: np.ndarray, ref: float) -> float:
    p0, p1, _ = p.features(t)
    return ref * float(np.max(np.sum(p0**2 + p1**2, axis=1)))


def check_traj(p: ProMP, t: np.ndarray, ref: float) -> TrajectoryDistribution:
    d = p.trajectory(t)
    finite(d.mean, d.cov, d.cross_cov, d.mean_dot, d.cov_dot)
    psd(d.cov, traj_scale(p, t, ref))
    return d


def unchanged(before: dict[str, np.ndarray], after: dict[str, np.ndarray]) -> None:
    for k, v in before.items():
        assert np.array_equal(v, after[k], equal_nan=True), f"caller array {k!r} was changed"


# ---------------------------------------------------------------------------------- strategies
@st.composite
def primitives(
    draw: st.DrawFn,
    *,
    n_dofs: int | None = None,
    basis: Any = None,
    phase: Any = None,
    scale: float | None = None,
) -> ProMP:
    """A valid ProMP: random PSD covariance (full rank or nearly singular), any scale."""
    if basis is None:
        k = draw(st.integers(1, 8))
        basis = VonMisesBasis(k) if draw(st.booleans()) and k > 1 else GaussianBasis(k)
    d = draw(st.integers(1, 3)) if n_dofs is None else n_dofs
    s = draw(st.sampled_from(SCALES)) if scale is None else scale
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    nw = d * basis.n_basis
    a = rng.standard_normal((nw, draw(st.integers(1, nw))))  # rank-deficient when narrow
    jitter = draw(st.sampled_from([0.0, 1e-6, 1e-2]))
    cov = s * s * (a @ a.T / a.shape[1] + jitter * np.eye(nw))
    if phase is None:
        dur = draw(st.sampled_from([1e-3, 0.5, 1.0, 2.0, 1e3]))
        if draw(st.booleans()):
            phase = LinearPhase(dur)
        else:
            speeds = rng.uniform(0.2, 2.0, 4)
            phase = SpeedProfilePhase(np.linspace(0, dur, 4), speeds)
    noise = draw(st.sampled_from([None, 0.0, 0.01, 0.1]))
    return ProMP(
        basis=basis,
        weight_mean=s * rng.standard_normal(nw),
        weight_cov=cov,
        phase=phase,
        observation_noise=None if noise is None else np.full(d, noise * s),
    )


def times_in(p: ProMP, draw: st.DrawFn, n_max: int = 25) -> np.ndarray:
    n = draw(st.integers(1, n_max))
    if p.basis.periodic and draw(st.booleans()):
        lo, hi = draw(st.sampled_from([(-2.0, 3.0), (0.0, 1.0)]))
    else:
        lo, hi = 0.0, 1.0
    return (
        np.linspace(lo * p.duration, hi * p.duration, n)
        if n > 1
        else np.array([draw(st.floats(0.0, 1.0)) * p.duration])
    )


def maybe_bad_array(shape: tuple[int, ...]) -> st.SearchStrategy[Any]:
    """Arrays, mostly of the right shape with finite values; sometimes NaN, wrong shape, text."""
    good = st.builds(
        lambda s, seed: s * np.random.default_rng(seed).standard_normal(shape),
        st.sampled_from(SCALES),
        st.integers(0, 2**32 - 1),
    )
    bad = st.one_of(
        st.builds(
            lambda seed: np.where(np.random.default_rng(seed).random(shape) < 0.3, np.nan, 1.0),
            st.integers(0, 1000),
        ),
        st.just(np.full(shape, np.inf)),
        st.builds(np.zeros, st.tuples(*(st.integers(0, 4) for _ in range(len(shape) + 1)))),
        st.just("text"),
        st.just(None),
        st.just([[1.0], [1.0, 2.0]]),
        st.just(1.0 + 1j),
    )
    return st.one_of(good, good, good, bad)


# ---------------------------------------------------------------------------------- the chain
OPS = ("condition", "condition", "product", "retimed", "blend", "trajectory")


def run_chain(data: st.DataObject) -> None:
    p = data.draw(primitives(), label="prior")
    ref = float(np.linalg.eigvalsh(p.weight_cov)[-1])
    scale = float(np.sqrt(max(ref, 1e-300)))
    n_ops = data.draw(st.integers(1, 20), label="n_ops")
    for _ in range(n_ops):
        op = data.draw(st.sampled_from(OPS), label="op")
        if op == "condition":
            vps = []
            for _ in range(data.draw(st.integers(1, 3))):
                t = data.draw(st.floats(0.0, 1.0)) * p.duration
                sel = data.draw(st.permutations(range(p.n_dofs)))[
                    : data.draw(st.integers(1, p.n_dofs))
                ]
                far = data.draw(st.sampled_from([1.0, 1.0, 1e3]))
                batch = (data.draw(st.integers(2, 3)),) if data.draw(st.integers(0, 9)) == 0 else ()
                kw: dict[str, Any] = {}
                for kind in ("position", "velocity"):
                    if data.draw(st.booleans()) or (kind == "velocity" and not kw):
                        seed = data.draw(st.integers(0, 2**32 - 1))
                        kw[kind] = (
                            far
                            * scale
                            * np.random.default_rng(seed).standard_normal(batch + (len(sel),))
                        )
                        kw[f"{kind}_std"] = scale * data.draw(
                            st.sampled_from([0.0, 0.0, 1e-6, 1e-2, 1.0, 1e3])
                        )
                vps.append(ViaPoint(float(t), dofs=list(sel), **kw))
            before = {
                f"{i}{k}": np.array(getattr(v, k))
                for i, v in enumerate(vps)
                for k in ("position", "velocity")
                if getattr(v, k) is not None
            }
            try:
                with quiet():
                    q = p.condition_on(vps)
            except ConditioningError:
                event("condition: contradictory exact via-point")
                continue
            except ValueError as exc:
                assert "batched" in str(exc), exc
                event("condition: batch mismatch")
                continue
            event("condition: ok")
            unchanged(
                before,
                {
                    f"{i}{k}": np.array(getattr(v, k))
                    for i, v in enumerate(vps)
                    for k in ("position", "velocity")
                    if getattr(v, k) is not None
                },
            )
            finite(q.weight_mean)
            psd(q.weight_cov, ref)
            p = q
        elif op == "product":
            other = data.draw(primitives(n_dofs=p.n_dofs, basis=p.basis, phase=p.phase))
            ref = max(ref, float(np.linalg.eigvalsh(other.weight_cov)[-1]))
            alpha = np.array(
                data.draw(st.lists(st.sampled_from([0.0, 0.3, 1.0, 2.0]), min_size=2, max_size=2))
            )
            assume(np.any(alpha > 0))
            a0 = alpha.copy()
            try:
                with quiet():
                    q = promp.product([p, other], alpha)
            except ValueError as exc:
                assert CHAIN_ERRORS.search(str(exc)), exc
                event("product: documented error")
                continue
            event("product: ok")
            assert np.array_equal(alpha, a0)
            finite(q.weight_mean)
            psd(q.weight_cov, ref)
            p = q
        elif op == "retimed":
            factor = data.draw(st.sampled_from([0.25, 0.5, 2.0, 4.0]))
            if not 1e-4 <= p.duration * factor <= 1e4:
                continue
            p = p.retimed(p.duration * factor)
        elif op == "blend":
            other = data.draw(
                primitives(n_dofs=p.n_dofs, scale=data.draw(st.sampled_from([scale, 1.0])))
            )
            dur = min(p.duration, other.duration)
            n = data.draw(st.integers(1, 20))
            t = np.linspace(0.0, dur, n)
            seed = data.draw(st.integers(0, 2**32 - 1))
            acts = np.random.default_rng(seed).uniform(0.0, 1.0, (n, 2))
            acts[np.random.default_rng(seed + 1).random((n, 2)) < 0.2] = 0.0
            acts[acts.sum(axis=1) == 0, 0] = 0.5
            a0 = acts.copy()
            kin = data.draw(st.sampled_from(["consistent", "per_step"]))
            try:
                with quiet():
                    b = promp.blend([p, other], t, acts, kinematics=kin)
            except ValueError as exc:
                assert CHAIN_ERRORS.search(str(exc)), exc
                event("blend: documented error")
                continue
            event("blend: ok")
            assert np.array_equal(acts, a0)
            finite(b.mean, b.cov, b.cross_cov, b.mean_dot, b.cov_dot)
            psd(b.cov)
        else:
            with quiet():
                check_traj(p, times_in(p, data.draw), ref)
    with quiet():
        check_traj(p, times_in(p, data.draw), ref)


@NORMAL
@given(st.data())
def test_chains_keep_covariances_psd(data: st.DataObject) -> None:
    run_chain(data)


@pytest.mark.fuzz
@pytest.mark.skipif(not LONG_RUN, reason="long fuzz run: set PROMP_FUZZ=long (>= 10^4 chains)")
@LONG
@given(st.data())
def test_chains_keep_covariances_psd_long(data: st.DataObject) -> None:
    run_chain(data)


# ---------------------------------------------------------------------------------- entry points
@ENTRY
@given(st.data())
def test_constructor_and_queries(data: st.DataObject) -> None:
    k = data.draw(st.integers(1, 6))
    d = data.draw(st.integers(1, 3))
    nw = k * d
    mean = data.draw(maybe_bad_array((nw,)))
    cov_kind = data.draw(st.sampled_from(["psd", "psd", "singular", "non-psd", "non-sym", "bad"]))
    rng = np.random.default_rng(data.draw(st.integers(0, 1000)))
    a = rng.standard_normal((nw, nw))
    cov: Any = {
        "psd": a @ a.T + 1e-3 * np.eye(nw),
        "singular": np.outer(a[0], a[0]),
        "non-psd": a @ a.T - 10 * nw * np.eye(nw),
        "non-sym": a,
        "bad": data.draw(maybe_bad_array((nw, nw))),
    }[cov_kind]
    before = {k: v.copy() for k, v in (("cov", cov), ("mean", mean)) if isinstance(v, np.ndarray)}
    p = attempt(
        ProMP,
        basis=GaussianBasis(k),
        weight_mean=mean,
        weight_cov=cov,
        duration=data.draw(st.sampled_from([1e-3, 1.0, 1e3])),
        observation_noise=data.draw(st.sampled_from([None, 0.0, 0.1, -0.1])),
    )
    unchanged(before, {"cov": cov, "mean": mean})
    if p is None:
        return
    ref = float(np.linalg.eigvalsh(p.weight_cov)[-1])
    t_kind = data.draw(st.sampled_from(["ok", "ok", "out", "unsorted", "nan", "2d"]))
    t = {
        "ok": np.linspace(0, p.duration, 7),
        "out": np.linspace(-1, 2, 5) * p.duration,
        "unsorted": np.array([0.5, 0.1]) * p.duration,
        "nan": np.array([0.0, np.nan]),
        "2d": np.zeros((2, 2)),
    }[t_kind]
    t0 = t.copy()
    for f in (
        p.trajectory,
        p.mean_positions,
        p.position_cov,
        p.features,
        lambda tt: p.sample(tt, 3, rng=0, with_noise=True),
        lambda tt: p.log_likelihood(np.zeros((np.size(tt), p.n_dofs)), tt),
    ):
        out = attempt(f, t)
        assert np.array_equal(t, t0, equal_nan=True)
        if out is None:
            continue
        if isinstance(out, TrajectoryDistribution):
            finite(out.mean, out.cov, out.cross_cov, out.mean_dot, out.cov_dot, out.rate_cov)
            psd(out.cov, traj_scale(p, out.t, ref))
        elif isinstance(out, tuple):
            finite(*out)
        else:
            finite(out)
    if t_kind == "ok":  # valid queries must succeed
        assert attempt(p.trajectory, t) is not None
        assert attempt(p.sample, t, 2, rng=1) is not None


@ENTRY
@given(st.data())
def test_condition_with_arbitrary_via_points(data: st.DataObject) -> None:
    p = data.draw(primitives())
    ref = float(np.linalg.eigvalsh(p.weight_cov)[-1])
    t = data.draw(
        st.one_of(
            st.floats(-0.5, 1.5).map(lambda f: f * p.duration),
            st.sampled_from([np.nan, np.inf, "0.5", None]),
        )
    )
    n_sel = data.draw(st.integers(1, p.n_dofs + 1))
    position = data.draw(maybe_bad_array((n_sel,)))
    std = data.draw(
        st.sampled_from([0.0, 1e-6, 0.1, 1e3, 1e150, 1e200, -0.1, np.nan, [0.1] * (n_sel + 1)])
    )
    dofs = data.draw(st.sampled_from([None, list(range(n_sel)), [0, 0], [p.n_dofs], ["x"], [1.5]]))
    q = attempt(p.condition, t, position=position, position_std=std, dofs=dofs)
    if q is not None:
        finite(q.weight_mean)
        psd(q.weight_cov, ref)
        with quiet():
            check_traj(q, np.linspace(0, q.duration, 9), ref)


@SMALL
@given(st.data())
def test_fit(data: st.DataObject) -> None:
    n_demos = data.draw(st.integers(1, 4))
    n_dofs = data.draw(st.integers(1, 3))
    scale = data.draw(st.sampled_from(SCALES))
    tscale = data.draw(st.sampled_from([1e-3, 1.0, 1e3]))
    seed = data.draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    kind = data.draw(st.sampled_from(["smooth", "smooth", "identical", "constant", "noise"]))
    ys: list[np.ndarray] = []
    times: list[np.ndarray] = []
    for _ in range(n_demos):
        n = data.draw(st.integers(2, 30))
        t = np.cumsum(rng.uniform(0.5, 1.5, n)) * tscale / n
        s = (t - t[0]) / (t[-1] - t[0])
        y = np.stack(
            [
                rng.normal(1, 0.2) * np.sin((j + 1) * np.pi * s) + rng.normal(0, 0.1)
                for j in range(n_dofs)
            ],
            axis=1,
        )
        if kind == "identical" and ys:
            y, t = ys[0], times[0]
        elif kind == "constant":
            y[:, 0] = 2.0
        elif kind == "noise":
            y = rng.standard_normal(y.shape)
        ys.append(y)
        times.append(t)
    demos = [scale * y for y in ys]
    basis = data.draw(
        st.sampled_from(
            [GaussianBasis(1), GaussianBasis(5), GaussianBasis(12, margin=0.1), VonMisesBasis(6)]
        )
    )
    method = data.draw(st.sampled_from(["em", "two_stage"]))
    use_dt = data.draw(st.booleans())
    before = [d.copy() for d in demos] + [t.copy() for t in times]
    kw: dict[str, Any] = {"dt": tscale / 10} if use_dt else {"times": times}
    try:
        with quiet():
            p = ProMP.fit(demos, basis, method=method, max_iter=60, **kw)
    except ValueError as exc:
        # Known limitation (reported): EM's precision-form E-step breaks down when every DoF of
        # every demo is constant (noise ~1e-18 of the data) and demos of a few steps on
        # different grids leave directions unconstrained (condition number ~1e17).
        assert method == "em" and all(np.ptp(y) == 0 for y in demos), exc
        assert re.search(r"EM: posterior precision not positive definite", str(exc)), exc
        return
    unchanged(
        {str(i): a for i, a in enumerate(before)}, {str(i): a for i, a in enumerate(demos + times)}
    )
    finite(p.weight_mean, p.observation_noise)
    assert np.all(p.observation_noise >= 0)
    psd(p.weight_cov)
    if method == "em":
        assert np.linalg.eigvalsh(p.weight_cov)[0] > 0  # the prior keeps it full rank
    with quiet():
        check_traj(p, np.linspace(0, p.duration, 11), float(np.linalg.eigvalsh(p.weight_cov)[-1]))


@ENTRY
@given(st.data())
def test_product_and_blend_with_arbitrary_activations(data: st.DataObject) -> None:
    p = data.draw(primitives())
    q = data.draw(primitives(n_dofs=p.n_dofs, basis=p.basis, phase=p.phase))
    acts = data.draw(
        st.one_of(
            maybe_bad_array((2,)),
            st.lists(st.sampled_from([0.0, 0.5, 1.0, -1.0]), min_size=2, max_size=3),
        )
    )
    r = attempt(promp.product, [p, q], acts)
    if r is not None:
        finite(r.weight_mean)
        ref = max(float(np.linalg.eigvalsh(c)[-1]) for c in (p.weight_cov, q.weight_cov))
        psd(r.weight_cov, ref)
    n = data.draw(st.integers(1, 12))
    t = np.linspace(0, p.duration, n)
    a = data.draw(
        st.one_of(
            maybe_bad_array((n, 2)),
            st.just(np.zeros((n, 2))),
            st.just(lambda tt: np.ones((len(tt), 2))),
            st.just(lambda tt: 1.0),
        )
    )
    b = attempt(
        promp.blend,
        [p, q],
        t,
        a,
        kinematics=data.draw(st.sampled_from(["consistent", "per_step", "x"])),
    )
    if b is not None:
        finite(b.mean, b.cov, b.cross_cov, b.mean_dot, b.cov_dot)
        psd(b.cov)


@SMALL
@given(st.data())
def test_controller_simulate_and_moments(data: st.DataObject) -> None:
    p = data.draw(primitives())
    if data.draw(st.booleans()):
        p = attempt(
            p.condition,
            0.5 * p.duration,
            position=np.zeros(p.n_dofs) + p.mean_positions([0.5 * p.duration])[0],
            position_std=data.draw(st.sampled_from([0.0, 0.01])),
        )
        assume(p is not None)
    n = data.draw(st.integers(1, 40))
    t = (
        np.linspace(0, p.duration, n)
        if data.draw(st.integers(0, 4))
        else np.linspace(0, p.duration, n) ** 2 / p.duration
    )
    dist = attempt(p.trajectory, t)
    assume(dist is not None)
    d2 = 2 * p.n_dofs
    reg = data.draw(st.sampled_from([None, 1e-6, -1.0, np.full(d2, 1e-4), np.eye(d2), "bad"]))
    noise = data.draw(st.sampled_from([None, None, np.eye(p.n_dofs) * 1e-3, -np.eye(p.n_dofs)]))
    ctl = attempt(
        FeedbackController.from_trajectory,
        dist,
        method=data.draw(st.sampled_from(["discrete", "continuous", "bad"])),
        regularization=reg,
        control_noise=noise,
    )
    if ctl is None:
        return
    finite(ctl.K, ctl.k, ctl.control_noise)
    psd(ctl.control_noise)
    m = attempt(promp.closed_loop_moments, ctl)
    assert m is not None
    finite(m.mean)  # the closed loop of a valid design stays finite over the grid
    init = data.draw(st.one_of(st.none(), maybe_bad_array((d2,))))
    r = attempt(
        promp.simulate,
        ctl,
        data.draw(st.integers(1, 4)),
        initial_state=init,
        rng=data.draw(st.integers(0, 100)),
    )
    if r is not None:
        finite(r.states, r.controls)
    step = data.draw(st.integers(-1, n))
    u = attempt(ctl.control, step, data.draw(maybe_bad_array((d2,))), noise=True, rng=0)
    if u is not None:
        finite(u)


@SMALL
@given(st.data())
def test_dmp(data: st.DataObject) -> None:
    n = data.draw(st.integers(2, 60))
    tscale = data.draw(st.sampled_from([1e-3, 1.0, 1e3]))
    scale = data.draw(st.sampled_from(SCALES))
    t = np.linspace(0.0, tscale, n)
    seed = data.draw(st.integers(0, 1000))
    rng = np.random.default_rng(seed)
    y = scale * np.cumsum(rng.standard_normal((n, data.draw(st.integers(1, 2)))), axis=0) / n
    if data.draw(st.booleans()):
        y[:, 0] = scale
    kw = {
        "n_basis": data.draw(st.integers(1, 30)),
        "goal_scaling": data.draw(st.booleans()),
        "final_velocity": data.draw(st.booleans()),
        "regularization": data.draw(st.sampled_from([0.0, 1e-8, 1.0])),
    }
    y0 = y.copy()
    dmp = attempt(DMP.fit, t, y, **kw)
    assert np.array_equal(y, y0)
    if dmp is None:
        return
    finite(dmp.weights, dmp.goal, dmp.goal_velocity)
    grid = np.linspace(
        0.0, tscale * data.draw(st.sampled_from([0.5, 1.0, 2.0])), data.draw(st.integers(2, 400))
    )
    sim = attempt(
        promp.simulate_dmp,
        dmp,
        grid,
        data.draw(st.integers(1, 3)),
        control_noise=data.draw(st.sampled_from([0.0, 1e-4 * scale**2, -1.0])),
        rng=0,
    )
    if sim is not None:
        finite(sim.states, sim.controls)
    g = attempt(dmp.with_goal, data.draw(maybe_bad_array((dmp.n_dofs,))))
    if g is not None:
        r = attempt(g.rollout, np.linspace(0, tscale, 200))
        if r is not None:
            finite(r)
    acc = attempt(
        dmp.acceleration,
        data.draw(st.floats(-10, 10)) * tscale,
        data.draw(maybe_bad_array((3, dmp.n_dofs))),
        np.zeros(dmp.n_dofs),
    )
    if acc is not None:
        finite(acc)


@ENTRY
@given(st.data())
def test_bases_and_phases(data: st.DataObject) -> None:
    k = data.draw(st.integers(1, 30))
    basis = attempt(
        data.draw(st.sampled_from([GaussianBasis, VonMisesBasis])),
        k,
        data.draw(st.sampled_from([None, 1e-4, 1.0, 10.0, 0.0, -1.0])),
    )
    z = data.draw(
        st.one_of(
            st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=20).map(np.array),
            maybe_bad_array((5,)),
        )
    )
    if basis is not None:
        for der in (0, 1, 2):
            v = attempt(basis, z, der)
            if v is not None:
                finite(v)
                if der == 0:
                    np.testing.assert_allclose(v.sum(axis=1), 1.0, rtol=1e-9)
    n = data.draw(st.integers(1, 6))
    times = (
        np.concatenate(
            [
                [0.0],
                np.cumsum(
                    data.draw(st.lists(st.floats(1e-3, 10.0), min_size=n - 1, max_size=n - 1))
                ),
            ]
        )
        if n > 1
        else np.zeros(1)
    )
    speeds = data.draw(
        st.one_of(st.lists(st.floats(1e-3, 1e3), min_size=n, max_size=n), maybe_bad_array((n,)))
    )
    ph = attempt(SpeedProfilePhase, times, speeds)
    if ph is not None:
        tt = np.linspace(-ph.duration, 2 * ph.duration, 13)
        z_, dz, ddz = ph.z(tt), ph.dz(tt), ph.ddz(tt)
        finite(z_, dz, ddz)
        assert np.all(dz > 0) and np.all(np.diff(z_) > 0)
        assert abs(ph.z([ph.duration])[0] - 1.0) < 1e-9
    if isinstance(speeds, list) and all(isinstance(v, float) for v in speeds):  # a phase z(t)
        est = attempt(
            SpeedProfilePhase.from_phase,
            times,
            np.cumsum(speeds),
            n_knots=data.draw(st.integers(-1, 30)),
        )
        if est is not None:
            finite(est.times, est.speeds)
            assert np.all(est.speeds > 0)


_JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**20), 10**20)
    | st.floats(allow_nan=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=10,
)


@ENTRY
@given(st.data())
def test_load_mutated_model_files(tmp_path_factory: Any, data: st.DataObject) -> None:
    tmp = tmp_path_factory.mktemp("load")
    p = data.draw(primitives())
    if data.draw(st.booleans()):
        p = p.condition(0.5 * p.duration, velocity=np.zeros(p.n_dofs), velocity_std=0.1)
    good = tmp / "good.json"
    p.save(good)
    doc = json.loads(good.read_text())
    # replace one node of the document (at any depth) by arbitrary JSON, or corrupt the bytes
    node: Any = doc
    path: list[Any] = []
    for _ in range(data.draw(st.integers(0, 4))):
        if isinstance(node, dict) and node:
            key = data.draw(st.sampled_from(sorted(node)))
        elif isinstance(node, list) and node:
            key = data.draw(st.integers(0, len(node) - 1))
        else:
            break
        path.append(key)
        node = node[key]
    value = data.draw(_JSON)
    if path:
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        parent[path[-1]] = value
    else:
        doc = value
    raw = json.dumps(doc).encode()
    if data.draw(st.integers(0, 4)) == 0:
        cut = data.draw(st.integers(0, len(raw)))
        raw = raw[:cut] + data.draw(st.binary(max_size=16))
    f = tmp / "m.json"
    f.write_bytes(raw)
    try:
        with quiet():
            q = promp.load(f)
    except ModelFileError:
        return
    assert isinstance(q, ProMP)
    finite(q.weight_mean, q.weight_cov)
    psd(q.weight_cov)
    with quiet():
        out = attempt(q.trajectory, np.linspace(0, q.duration, 5))
    if out is not None:
        finite(out.mean, out.cov)


_TOKENS = [
    "info",
    "condition",
    "sample",
    "fit",
    "MODEL",
    "DEMO",
    "-o",
    "OUT.json",
    "OUT.csv",
    "OUT.npy",
    "--at",
    "--position",
    "--velocity",
    "--via",
    "--std",
    "--dofs",
    "--velocity-std",
    "-n",
    "--steps",
    "--seed",
    "--dt",
    "--n-basis",
    "--method",
    "--time-column",
    "0",
    "1",
    "2",
    "-1",
    "0.5",
    "0.5:1,2",
    "0.5:0,0@0.1",
    "1,2",
    "x,y",
    "nan",
    "inf",
    "1e400",
    "abc",
    "",
    "--",
    "-h",
]


@pytest.fixture(scope="module")
def cli_files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("cli")
    t = np.linspace(0, 1, 20)
    demo = tmp / "demo.csv"
    demo.write_text("t,x,y\n" + "\n".join(f"{a},{np.sin(a)},{a * a}" for a in t) + "\n")
    with contextlib.redirect_stdout(io.StringIO()):
        assert (
            cli_main(["fit", str(demo), str(demo), "-o", str(tmp / "model.json"), "--n-basis", "4"])
            == 0
        )
    return tmp


@ENTRY
@given(st.lists(st.sampled_from(_TOKENS), max_size=10))
def test_cli_never_crashes(cli_files: Path, tokens: list[str]) -> None:
    tmp = cli_files
    model, demo = tmp / "model.json", tmp / "demo.csv"
    subst = {
        "MODEL": str(model),
        "DEMO": str(demo),
        "OUT.json": str(tmp / "o.json"),
        "OUT.csv": str(tmp / "o.csv"),
        "OUT.npy": str(tmp / "o.npy"),
    }
    argv = [subst.get(x, x) for x in tokens]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), quiet():
        code = cli_main(argv)
    assert code in (0, 2), (argv, code, err.getvalue())
    if code == 2:
        lines = [ln for ln in err.getvalue().splitlines() if not ln.startswith("promp: warning")]
        assert len(lines) == 1 and lines[0].startswith("promp: error: "), err.getvalue()
    assert "Traceback" not in err.getvalue()


_CELLS = st.sampled_from(["0", "1", "-2.5", "1e3", "", " ", "nan", "inf", "abc", "1,2", '"'])


@ENTRY
@given(
    st.lists(st.lists(_CELLS, min_size=1, max_size=4), min_size=0, max_size=8),
    st.sampled_from(["t,x", "x,y", "t,x,y", "", "t,t", "0,1"]),
    st.sampled_from([None, 0.1, -1.0]),
)
def test_read_demos_csv(
    tmp_path_factory: Any, rows: list[list[str]], header: str, dt: float | None
) -> None:
    f = tmp_path_factory.mktemp("csv") / "d.csv"
    f.write_text("\n".join([header] + [",".join(r) for r in rows]) + "\n", encoding="utf-8")
    r = attempt(read_demos, [f], dt=dt)
    if r is not None:
        finite(*r.demos)
        if r.times is not None:
            finite(*r.times)
            assert all(np.all(np.diff(t) > 0) for t in r.times)


@ENTRY
@given(st.data())
def test_trajectory_distribution_and_blend(data: st.DataObject) -> None:
    n = data.draw(st.integers(1, 8))
    d = data.draw(st.integers(1, 2))
    s = 2 * d
    rng = np.random.default_rng(data.draw(st.integers(0, 1000)))
    a = rng.standard_normal((n, s, s))
    kind = data.draw(st.sampled_from(["psd", "psd", "singular", "non-psd", "non-sym"]))
    cov = {
        "psd": a @ np.swapaxes(a, 1, 2) + 1e-3 * np.eye(s),
        "singular": np.zeros((n, s, s)),
        "non-psd": a @ np.swapaxes(a, 1, 2) - 100 * np.eye(s),
        "non-sym": a,
    }[kind]
    t = np.linspace(0, 1, n) if data.draw(st.integers(0, 3)) else np.linspace(1, 0, n)
    td = attempt(TrajectoryDistribution, t, rng.standard_normal((n, s)), cov)
    if td is None:
        return
    psd(td.cov)
    b = attempt(promp.blend, [td, td], td.t, np.ones((n, 2)), kinematics="per_step")
    if b is not None:
        finite(b.mean, b.cov)
        psd(b.cov)
