"""The bad-input table: one declarative case per hard or hostile input to promp's public API.

Each :class:`Case` performs one call. Either it must raise ``raises`` with a message matching
``match`` (a ``ValueError``/``TypeError`` naming the parameter, or a subclass:
``ConditioningError``, ``ModelFileError``, ``DemoFileError``), or the input has a documented,
correct result, which ``check`` asserts against independent numbers (finite, PSD, an exact
via-point, a scaled copy of the unit-scale fit, ...).

``tests/test_bad_input_table.py`` runs every case; ``tools/gen_bad_input_doc.py`` renders
``docs/bad_input.md`` from this list (and the test checks that the file is up to date). More
bad input is covered, message by message, in ``tests/test_validation_api.py`` (the core API and
the no-mutation test), ``tests/test_io.py`` (hostile model files), ``tests/test_demos_io.py``
(CSV/NPY files) and ``tests/test_cli.py`` (the command line); this table is the overview.
"""

from __future__ import annotations

import base64
import contextlib
import functools
import io
import json
import os
import pickle
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.testing import assert_allclose

import promp
from promp import (
    DMP,
    ConditioningError,
    ConvergenceWarning,
    FeedbackController,
    GaussianBasis,
    ModelFileError,
    ProMP,
    TrajectoryDistribution,
    ViaPoint,
    VonMisesBasis,
)
from promp.cli import main as cli_main
from promp.io.demos import DemoFileError, read_demos

# ------------------------------------------------------------------------------- the table


@dataclass(frozen=True)
class Case:
    """One row of the table.

    ``call(tmp)`` performs the call (``tmp``: an empty directory for files). ``raises`` and
    ``match``: the expected exception and a regex for its message; or ``check(value)``: asserts
    the documented result ``result`` of a call that succeeds.
    """

    id: str
    area: str
    input: str
    call: Callable[[Path], Any]
    raises: type[BaseException] | None = None
    match: str | None = None
    check: Callable[[Any], None] | None = None
    result: str = ""


@dataclass(frozen=True)
class Outcome:
    error: BaseException | None
    value: Any


def run_case(case: Case, tmp: Path) -> Outcome:
    """Run one case: an overflow or invalid-value ``RuntimeWarning`` counts as an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        warnings.simplefilter("ignore", ConvergenceWarning)
        try:
            value = case.call(tmp)
        except Exception as exc:  # noqa: BLE001 - the test compares it with the case
            return Outcome(exc, None)
    return Outcome(None, value)


# ------------------------------------------------------------------------------- fixtures
T_ = 1.5
K_ = 6


def _model(
    seed: int = 0,
    *,
    n_dofs: int = 2,
    n_basis: int = K_,
    duration: float = T_,
    scale: float = 1.0,
    basis: Any = None,
    **kw: Any,
) -> ProMP:
    rng = np.random.default_rng(seed)
    basis = GaussianBasis(n_basis) if basis is None else basis
    nw = n_dofs * basis.n_basis
    a = rng.standard_normal((nw, nw))
    return ProMP(
        basis=basis,
        weight_mean=scale * rng.standard_normal(nw),
        weight_cov=scale**2 * (a @ a.T / nw + 0.1 * np.eye(nw)),
        duration=duration,
        observation_noise=np.full(n_dofs, 0.05 * scale),
        **kw,
    )


P = _model()
Q = _model(1)
TT = np.linspace(0.0, T_, 31)
TD = np.linspace(0.0, 1.0, 40)
DEMO = np.stack([np.sin(np.pi * TD), 0.5 * TD], axis=1)


def _demos(n: int = 3, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [DEMO * rng.normal(1.0, 0.1) + 0.01 * rng.standard_normal(DEMO.shape) for _ in range(n)]


@functools.cache
def _unit_fit() -> ProMP:
    return ProMP.fit(_demos(), GaussianBasis(10), dt=TD[1])


def _batched() -> ProMP:
    return P.condition(0.5, position=np.zeros((3, 2)), position_std=0.1)


def _singular() -> ProMP:
    """A primitive with a zero weight covariance (one demonstration, two-stage estimate)."""
    return ProMP(
        basis=P.basis,
        weight_mean=P.weight_mean,
        weight_cov=np.zeros_like(P.weight_cov),
        duration=T_,
    )


def _step_covs(n: int, c: np.ndarray) -> np.ndarray:
    return np.broadcast_to(np.asarray(c, dtype=float), (n,) + np.shape(c)).copy()


def _psd(c: np.ndarray, ref: float | None = None) -> None:
    """Finite, symmetric, and PSD up to round-off: min eig >= -1e-9 * (ref or max eig)."""
    c = np.asarray(c)
    assert np.all(np.isfinite(c))
    assert_allclose(c, np.swapaxes(c, -1, -2), rtol=0, atol=1e-12 * max(np.abs(c).max(), 1e-300))
    w = np.linalg.eigvalsh(c)
    top = float(w.max()) if ref is None else ref
    assert w.min() >= -1e-9 * top, (w.min(), top)


def _min_eig(c: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(c)[0])


def _ctl(dist: TrajectoryDistribution | None = None) -> FeedbackController:
    return FeedbackController.from_trajectory(P.trajectory(TT) if dist is None else dist)


# --- files
def _model_doc(tmp: Path) -> dict[str, Any]:
    f = tmp / "good.json"
    P.save(f)
    return json.loads(f.read_text())


def _write(tmp: Path, content: Any, name: str = "bad.json") -> Path:
    f = tmp / name
    if isinstance(content, bytes):
        f.write_bytes(content)
    elif isinstance(content, str):
        f.write_text(content)
    else:
        f.write_text(json.dumps(content))
    return f


def _with(doc: dict[str, Any], key: str, value: Any) -> dict[str, Any]:
    doc = json.loads(json.dumps(doc))
    doc["model"][key] = value
    return doc


def _arr(shape: list[int], raw: bytes) -> dict[str, Any]:
    return {
        "__array__": True,
        "dtype": "<f8",
        "shape": shape,
        "data": base64.b64encode(raw).decode("ascii"),
    }


class _Payload:
    """Unpickling this would run ``os.system`` (it never is)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (os.system, (f"touch {self.marker}",))


def _npy_header(shape: tuple[int, ...]) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    return buf.getvalue()


def _truncated(tmp: Path) -> Path:
    P.save(tmp / "m.json")
    raw = (tmp / "m.json").read_bytes()
    return _write(tmp, raw[: len(raw) // 2])


def _cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli_main(list(argv))
    return code, out.getvalue(), err.getvalue()


def _one_error_line(res: tuple[int, str, str]) -> None:
    code, out, err = res
    assert code == 2 and out == "", res
    assert err.startswith("promp: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err


# ------------------------------------------------------------------------------- checks
def _check_int_lists(p: ProMP) -> None:
    ref = ProMP.fit([DEMO.copy(), 2 * DEMO], GaussianBasis(5), dt=0.5)
    assert np.array_equal(p.weight_mean, ref.weight_mean)
    assert np.array_equal(p.weight_cov, ref.weight_cov)


def _check_scalar_t(d: TrajectoryDistribution) -> None:
    ref = P.trajectory([0.5])
    assert d.mean.shape == (1, 4) and d.cov.shape == (1, 4, 4)
    assert np.array_equal(d.mean, ref.mean) and np.array_equal(d.cov, ref.cov)


def _check_one_demo_em(p: ProMP) -> None:
    assert _min_eig(p.weight_cov) > 0  # the prior keeps it full rank
    _psd(p.weight_cov)
    rms = np.sqrt(np.mean((p.mean_positions(TD) - DEMO) ** 2))
    assert rms < 0.01, rms  # measured 1.5e-3
    q = p.condition(0.5, position=[1.2, 0.3])
    assert_allclose(q.mean_positions([0.5]), [[1.2, 0.3]], rtol=0, atol=1e-9)


def _check_one_demo_two_stage(p: ProMP) -> None:
    assert np.all(p.weight_cov == 0.0)
    s = p.sample(TD, 3, rng=0)
    assert_allclose(s, np.broadcast_to(p.mean_positions(TD), s.shape), rtol=0, atol=1e-12)


def _check_identical_em(p: ProMP) -> None:
    assert _min_eig(p.weight_cov) > 0
    one = ProMP.fit([DEMO], GaussianBasis(10), dt=TD[1])
    assert_allclose(p.weight_mean, one.weight_mean, rtol=0, atol=1e-6)  # EM tolerance
    std = p.trajectory(TD).position_std
    assert std.max() < 0.02, std.max()  # no spread in the data: small, prior-set variance


def _check_identical_two_stage(p: ProMP) -> None:
    assert np.abs(p.weight_cov).max() <= 1e-25
    assert_allclose(p.mean_positions(TD), DEMO, rtol=0, atol=0.01)


def _check_fewer_em(p: ProMP) -> None:
    assert p.n_weights == 30
    w = np.linalg.eigvalsh(p.weight_cov)
    assert w[0] > 0 and w[-1] / w[0] < 1e8, w[[0, -1]]  # full rank (measured cond 1.6e3)


def _check_fewer_two_stage(p: ProMP) -> None:
    w = np.linalg.eigvalsh(p.weight_cov)
    assert int(np.sum(w > 1e-10 * w[-1])) == 2  # rank n_demos - 1
    _psd(p.weight_cov)
    assert_allclose(
        p.condition(0.5, position=[1.0, 0.25], position_std=0.01).mean_positions([0.5]),
        [[1.0, 0.25]],
        atol=0.05,
    )


def _check_constant_dof(p: ProMP) -> None:
    _psd(p.weight_cov)
    assert _min_eig(p.weight_cov) > 0
    d = p.trajectory(TD)
    assert_allclose(d.position_mean[:, 0], 2.0, rtol=0, atol=1e-9)
    assert d.position_std[:, 0].max() < 1e-5
    assert d.position_std[:, 1].max() > 1e-3  # the other DoF keeps its spread


def _check_all_zero(p: ProMP) -> None:
    _psd(p.weight_cov)
    assert_allclose(p.weight_mean, 0.0, rtol=0, atol=1e-12)
    assert np.all(np.isfinite(p.trajectory(TD).cov))


def _check_scaled_fit(s: float) -> Callable[[ProMP], None]:
    def check(p: ProMP) -> None:
        u = _unit_fit()
        _psd(p.weight_cov)
        assert_allclose(p.weight_mean, s * u.weight_mean, rtol=1e-5, atol=1e-5 * s)
        # EM's stopping rule sees a units-dependent log-posterior: a few % (1e-4 at tol=1e-12)
        assert_allclose(
            p.weight_cov, s**2 * u.weight_cov, rtol=0, atol=0.05 * s**2 * np.abs(u.weight_cov).max()
        )
        assert_allclose(p.observation_noise, s * u.observation_noise, rtol=0.05)

    return check


def _check_time_scaled(s: float) -> Callable[[ProMP], None]:
    def check(p: ProMP) -> None:
        u = _unit_fit()
        assert_allclose(p.duration, s * u.duration, rtol=1e-12)
        assert_allclose(p.weight_mean, u.weight_mean, rtol=1e-9, atol=1e-12)
        d, du = p.trajectory(TD * s), u.trajectory(TD)
        assert_allclose(d.position_mean, du.position_mean, rtol=1e-9, atol=1e-12)
        assert_allclose(d.velocity_mean * s, du.velocity_mean, rtol=1e-9, atol=1e-9)
        ctl = FeedbackController.from_trajectory(p.trajectory(np.linspace(0, p.duration, 51)))
        assert np.all(np.isfinite(ctl.K)) and np.all(np.isfinite(ctl.k))

    return check


def _check_scaled_exact(s: float) -> Callable[[ProMP], None]:
    def check(q: ProMP) -> None:
        assert_allclose(q.mean_positions([0.5]), [[s, -s]], rtol=1e-9)
        _psd(q.weight_cov, ref=s * s * 10)
        assert q.trajectory([0.5]).position_std.max() <= 1e-6 * s

    return check


def _check_periodic(p: ProMP) -> None:
    a, b = p.trajectory([0.2, 0.7]), p.trajectory([0.2 + 3 * T_, 0.7 + 3 * T_])
    assert_allclose(b.mean, a.mean, rtol=0, atol=1e-9)
    assert_allclose(b.cov, a.cov, rtol=0, atol=1e-9)


def _check_exact(q: ProMP) -> None:
    d = q.trajectory([0.5])
    assert_allclose(d.position_mean, [[0.3, -0.2]], rtol=0, atol=1e-9)
    assert d.position_std.max() < 1e-6
    _psd(q.weight_cov, ref=float(np.linalg.eigvalsh(P.weight_cov)[-1]))


def _check_loose_and_exact(q: ProMP) -> None:
    exact_only = P.condition(0.2, position=[0.3, -0.2])
    assert_allclose(q.mean_positions([0.2]), [[0.3, -0.2]], rtol=0, atol=1e-9)
    # a std of 1e6 carries almost no information: the result is the exact-only posterior
    assert_allclose(q.weight_mean, exact_only.weight_mean, rtol=0, atol=1e-6)
    assert_allclose(q.weight_cov, exact_only.weight_cov, rtol=0, atol=1e-6)


def _check_repeated(q: ProMP) -> None:
    once = P.condition(0.5, position=[0.3, -0.2])
    assert_allclose(q.weight_mean, once.weight_mean, rtol=0, atol=1e-9)
    assert_allclose(q.weight_cov, once.weight_cov, rtol=0, atol=1e-9)


def _check_collapsed_soft(q: ProMP) -> None:
    # the first, exact value holds: there is no variance left at t=0.5 to move
    assert_allclose(q.mean_positions([0.5]), [[0.3, -0.2]], rtol=0, atol=1e-6)
    assert np.all(np.isfinite(q.weight_cov))


def _near_exact() -> tuple[ProMP, np.ndarray]:
    q = P.condition(0.5, position=[0.3, -0.2])
    y = q.mean_positions([0.5 + 1e-5])[0] + 1e-6
    return q.condition(0.5 + 1e-5, position=y), y


def _check_near_exact(res: tuple[ProMP, np.ndarray]) -> None:
    r, y = res
    assert_allclose(r.mean_positions([0.5, 0.5 + 1e-5]), [[0.3, -0.2], y], rtol=0, atol=1e-9)
    _psd(r.weight_cov)  # its own scale: the update is projected onto the PSD cone


def _overdetermined() -> tuple[ProMP, np.ndarray, np.ndarray]:
    times = np.linspace(0.0, T_, 25)  # 25 exact points x 2 DoFs > 12 weights
    target = P.sample(times, 1, rng=3)[0]  # a trajectory of the distribution: consistent
    q = P.condition_on([ViaPoint(float(t), position=y) for t, y in zip(times, target, strict=True)])
    return q, times, target


def _check_overdetermined(res: tuple[ProMP, np.ndarray, np.ndarray]) -> None:
    q, times, target = res
    assert_allclose(q.mean_positions(times), target, rtol=0, atol=1e-6)
    _psd(q.weight_cov, ref=float(np.linalg.eigvalsh(P.weight_cov)[-1]))
    assert q.trajectory(TT).position_std.max() < 1e-5


def _rank_one() -> tuple[ProMP, np.ndarray]:
    """A prior of rank one over two DoFs: both positions move together along ``v``."""
    v = np.random.default_rng(5).standard_normal(2 * K_)
    return ProMP(
        basis=GaussianBasis(K_),
        weight_mean=np.zeros(2 * K_),
        weight_cov=np.outer(v, v),
        duration=T_,
    ), v


def _tiny_noise_off_support() -> ProMP:
    p, _ = _rank_one()
    return p.condition(0.5, position=[1.0, -1.0], position_std=1e-9)


def _check_least_squares(q: ProMP) -> None:
    p, v = _rank_one()
    h = np.kron(np.eye(2), p.features([0.5])[0])  # (2, 12): positions at t = 0.5
    hv = h @ v
    a = hv @ np.array([1.0, -1.0]) / (hv @ hv)  # the least-squares coefficient along v
    assert_allclose(q.weight_mean, a * v, rtol=1e-6, atol=1e-9)
    _psd(q.weight_cov, ref=float(v @ v))


def _check_far_exact(q: ProMP) -> None:
    assert_allclose(q.mean_positions([0.5]), [[1e6, -1e6]], rtol=1e-12)
    _psd(q.weight_cov, ref=float(np.linalg.eigvalsh(P.weight_cov)[-1]))
    assert np.all(np.isfinite(q.trajectory(TT).mean))


def _check_far_soft(q: ProMP) -> None:
    prior = P.trajectory([0.5])
    post = q.trajectory([0.5])
    m0, m1 = prior.position_mean[0], post.position_mean[0]
    # pulled toward the target by the Kalman gain var / (var + std^2), not onto it
    var = np.diagonal(prior.position_cov[0])
    gain = post.position_mean[0] - m0
    assert np.all(np.sign(gain) == np.sign(np.array([1e6, -1e6]) - m0))
    assert np.all(np.abs(m1) < 1e6) and np.all(np.abs(gain) > 0.5 * var / (var + 1.0) * 1e6)
    assert np.all(post.position_std <= prior.position_std + 1e-12)
    _psd(q.weight_cov, ref=float(np.linalg.eigvalsh(P.weight_cov)[-1]))


def _check_batched_far(q: ProMP) -> None:
    assert q.batch_shape == (2,)
    for i, y in enumerate(([1e6, -1e6], [-1e6, 1e6])):
        assert_allclose(q.unbatched(i).mean_positions([0.5]), [y], rtol=1e-12)


def _check_zero_activation(q: ProMP) -> None:
    assert_allclose(q.weight_mean, P.weight_mean, rtol=0, atol=1e-9)
    assert_allclose(q.weight_cov, P.weight_cov, rtol=1e-9, atol=1e-12)


def _check_singular_blend(out: Any) -> None:
    ref = _singular().trajectory(TT)
    assert np.abs(out.mean - ref.mean).max() < 1e-9
    assert np.abs(out.cov).max() < 1e-9


def _check_one_active(d: TrajectoryDistribution) -> None:
    ref = P.trajectory(TT)
    assert_allclose(d.mean, ref.mean, rtol=0, atol=1e-9)
    assert_allclose(d.cov, ref.cov, rtol=1e-7, atol=1e-12)


def _check_zero_cov(p: ProMP) -> None:
    d = p.trajectory(TT)
    assert np.all(d.position_std == 0.0)
    s = p.sample(TT, 2, rng=0)
    assert_allclose(s[0], p.mean_positions(TT), rtol=0, atol=1e-12)


def _check_symmetrised(p: ProMP) -> None:
    assert np.array_equal(p.weight_cov, p.weight_cov.T)


def _check_ctl_finite(res: tuple[FeedbackController, promp.Rollouts]) -> None:
    ctl, roll = res
    assert np.all(np.isfinite(ctl.K)) and np.all(np.isfinite(ctl.k))
    assert np.all(np.isfinite(roll.states))


def _check_ctl_deterministic(res: tuple[FeedbackController, promp.Rollouts]) -> None:
    ctl, roll = res
    _check_ctl_finite(res)
    assert np.all(ctl.control_noise == 0.0)
    assert roll.states.std(axis=0).max() < 1e-12
    assert_allclose(
        roll.states[:, :, :2], np.broadcast_to(P.mean_positions(TT), (5, 31, 2)), rtol=0, atol=0.01
    )


def _check_ctl_exact(res: tuple[FeedbackController, promp.ClosedLoopMoments]) -> None:
    ctl, m = res
    assert np.all(np.isfinite(ctl.K)) and np.all(np.isfinite(ctl.k))
    i = 50  # t = 0.75 = the via-point
    assert_allclose(m.mean[i, :2], [0.3, -0.2], rtol=0, atol=0.01)
    assert np.sqrt(np.diagonal(m.cov[i])[:2]).max() < 0.05


def _check_dmp_constant(states: np.ndarray) -> None:
    assert_allclose(states[:, 0], 2.0, rtol=0, atol=1e-9)
    assert_allclose(states[:, 1], 0.0, rtol=0, atol=1e-9)


def _check_dmp_scaled(states: np.ndarray) -> None:
    t = np.linspace(0.0, 1.0, 101)
    q = (10 * t**3 - 15 * t**4 + 6 * t**5)[:, None]
    ref = DMP.fit(t, q).rollout(t)
    assert_allclose(states, 1e6 * ref, rtol=1e-6, atol=1e-6)


def _check_inert_fit_info(p: ProMP) -> None:
    info = p.fit_info
    assert info is not None and info.extra == {
        "py/reduce": [{"py/function": "os.system"}, {"py/tuple": ["touch x"]}]
    }


# ------------------------------------------------------------------------------- helpers
def _fit(demos: Any, **kw: Any) -> ProMP:
    kw.setdefault("dt", TD[1])
    return ProMP.fit(demos, kw.pop("basis", GaussianBasis(10)), **kw)


def _nan_demo() -> list[np.ndarray]:
    d = _demos()
    d[1][3, 0] = np.nan
    return d


def _times_inf() -> ProMP:
    t = TD.copy()
    t[-1] = np.inf
    return ProMP.fit([DEMO], GaussianBasis(5), times=[t])


def _times_repeat() -> ProMP:
    t = [TD.copy(), TD.copy()]
    t[1][7] = t[1][6]
    return ProMP.fit(_demos(2), GaussianBasis(5), times=t)


def _const_demos() -> list[np.ndarray]:
    return [np.stack([np.full(TD.size, 2.0), d[:, 1]], axis=1) for d in _demos()]


def _exact_then(std: float, value: list[float]) -> ProMP:
    return P.condition(0.5, position=[0.3, -0.2]).condition(0.5, position=value, position_std=std)


def _dmp() -> DMP:
    t = np.linspace(0.0, 1.0, 101)
    return DMP.fit(t, (10 * t**3 - 15 * t**4 + 6 * t**5)[:, None])


def _cli_model(tmp: Path) -> str:
    f = tmp / "m.json"
    _unit_fit().save(f)
    return str(f)


# partial observations (issue 12): the first third of P's mean, 10 samples
TO = np.linspace(0.0, 0.5, 10)
YO = P.mean_positions(TO)
TLONG = np.linspace(0.0, 15.0, 10)  # lasts 15 s: every candidate of P is at most 3.6 s


def _with_nan(y: np.ndarray) -> np.ndarray:
    out = y.copy()
    out[3, 0] = np.nan
    return out


def _check_recognize_cannot_cover(post: np.ndarray) -> None:
    assert post.shape == (2,) and post[0] == 0.0 and post[1] == 1.0, post


@functools.cache
def _contextual() -> Any:
    ctx = np.array([[0.0], [1.0], [2.0]])
    return promp.ContextualProMP.fit(_demos(), ctx, GaussianBasis(5), dt=TD[1], rng=0)


# ------------------------------------------------------------------------------- cases
SHAPES = "Shapes and dtypes"
NONFINITE = "NaN and inf"
EMPTY = "Empty input"
DEGENERATE = "Degenerate demonstrations"
SCALES = "Huge and tiny scales"
TIMES = "Times"
STDS = "Standard deviations"
VIAS = "Contradictory and extreme via-points"
ACTS = "Activations"
COVS = "Covariances"
FILES = "Model files"
DEMOFILES = "Demonstration files and the command line"
CONTROL = "Controller and simulation"
DMPS = "DMP baseline"
PARTIAL = "Partial observations, recognition, mixtures and contexts"

CASES: list[Case] = [
    # ---------------------------------------------------------------- shapes and dtypes
    Case(
        "fit-int-lists",
        SHAPES,
        "`ProMP.fit` demos as nested Python lists of ints",
        lambda _: ProMP.fit([DEMO.tolist(), (2 * DEMO).tolist()], GaussianBasis(5), dt=0.5),
        check=_check_int_lists,
        result="accepted: converted to float64, the same fit as from float arrays (bit-exact)",
    ),
    Case(
        "mean-0d",
        SHAPES,
        "`weight_mean` a 0-d scalar",
        lambda _: ProMP(
            basis=GaussianBasis(1), weight_mean=1.0, weight_cov=np.eye(1), duration=1.0
        ),
        ValueError,
        r"`weight_mean` must be 1 or 2-dimensional, got shape \(\)",
    ),
    Case(
        "mean-3d",
        SHAPES,
        "`weight_mean` of shape (1, 1, 3)",
        lambda _: ProMP(
            basis=GaussianBasis(3),
            weight_mean=np.zeros((1, 1, 3)),
            weight_cov=np.eye(3),
            duration=1.0,
        ),
        ValueError,
        r"`weight_mean` must be 1 or 2-dimensional, got shape \(1, 1, 3\)",
    ),
    Case(
        "mean-text",
        SHAPES,
        "`weight_mean` a string",
        lambda _: ProMP(
            basis=GaussianBasis(3), weight_mean="zeros", weight_cov=np.eye(3), duration=1.0
        ),
        TypeError,
        r"`weight_mean` must be an array of numbers, got str",
    ),
    Case(
        "mean-complex",
        SHAPES,
        "`weight_mean` complex",
        lambda _: ProMP(
            basis=GaussianBasis(3), weight_mean=np.zeros(3) + 1j, weight_cov=np.eye(3), duration=1.0
        ),
        TypeError,
        r"`weight_mean` must be real, got complex",
    ),
    Case(
        "demos-ragged",
        SHAPES,
        "a ragged demonstration (rows of different length)",
        lambda _: ProMP.fit([[[0.0], [1.0, 2.0]]], GaussianBasis(3), dt=0.1),
        TypeError,
        r"`demos\[0\]` must be an array of real numbers",
    ),
    Case(
        "demos-generator",
        SHAPES,
        "`demos` a generator",
        lambda _: ProMP.fit((d for d in _demos()), GaussianBasis(3), dt=0.1),
        TypeError,
        r"`demos` must be a sequence of arrays, got generator",
    ),
    Case(
        "demo-1d",
        SHAPES,
        "a 1-D demonstration (no DoF axis)",
        lambda _: ProMP.fit([DEMO[:, 0]], GaussianBasis(3), dt=0.1),
        ValueError,
        r"`demos\[0\]` must be 2-dimensional, got shape \(40,\)",
    ),
    Case(
        "t-2d",
        SHAPES,
        "`ProMP.trajectory` times of shape (2, 2)",
        lambda _: P.trajectory(np.zeros((2, 2))),
        ValueError,
        r"`t` must be 0 or 1-dimensional, got shape \(2, 2\)",
    ),
    Case(
        "t-scalar",
        SHAPES,
        "`ProMP.trajectory(0.5)`, a scalar time",
        lambda _: P.trajectory(0.5),
        check=_check_scalar_t,
        result="one step: `mean (1, 2D)`, `cov (1, 2D, 2D)`, equal to `trajectory([0.5])`",
    ),
    Case(
        "n-samples-float",
        SHAPES,
        "`n_samples=2.0`",
        lambda _: P.sample(TT, 2.0, rng=0),
        TypeError,
        r"`n_samples` must be an integer",
    ),
    Case(
        "rng-text",
        SHAPES,
        '`rng="seed"`',
        lambda _: P.sample(TT, 2, rng="seed"),
        TypeError,
        r"`rng` must be a numpy.random.Generator, an int seed or None, got str",
    ),
    Case(
        "via-3d",
        SHAPES,
        "via-point `position` of shape (1, 1, 2)",
        lambda _: P.condition(0.5, position=np.zeros((1, 1, 2))),
        ValueError,
        r"`position` must be 0 or 1 or 2-dimensional",
    ),
    Case(
        "via-wrong-length",
        SHAPES,
        "3 target values for a 2-DoF primitive",
        lambda _: P.condition(0.5, position=[0.0, 1.0, 2.0]),
        ValueError,
        r"`via_points\[0\]\.position` must have 2 value\(s\) \(one per selected "
        r"DoF\), got shape \(3,\)",
    ),
    Case(
        "unbatched-out-of-range",
        SHAPES,
        "`unbatched(5)` of a batch of 3",
        lambda _: _batched().unbatched(5),
        ValueError,
        r"`index` must be in \[-3, 3\) for a batch of 3, got 5",
    ),
    Case(
        "unbatched-float",
        SHAPES,
        "`unbatched(1.0)`",
        lambda _: _batched().unbatched(1.0),
        TypeError,
        r"`index` must be an integer",
    ),
    Case(
        "via-points-junk",
        SHAPES,
        "`ProMP(..., via_points=[1, 2])`",
        lambda _: ProMP(
            basis=GaussianBasis(3),
            weight_mean=np.zeros(3),
            weight_cov=np.eye(3),
            duration=1.0,
            via_points=[1, 2],
        ),
        TypeError,
        r"`via_points` must be a sequence of ViaPoint, got \[1, 2\]",
    ),
    Case(
        "dof-names-int",
        SHAPES,
        "`dof_names=5`",
        lambda _: ProMP(
            basis=GaussianBasis(3),
            weight_mean=np.zeros(3),
            weight_cov=np.eye(3),
            duration=1.0,
            dof_names=5,
        ),
        TypeError,
        r"`dof_names` must be a sequence of names, got 5",
    ),
    # ---------------------------------------------------------------- NaN and inf
    Case(
        "demo-nan",
        NONFINITE,
        "a NaN in the second demonstration",
        lambda _: _fit(_nan_demo()),
        ValueError,
        r"`demos\[1\]` must be finite, got 1 NaN or inf value\(s\)",
    ),
    Case(
        "times-inf",
        NONFINITE,
        "an inf in a demonstration's times",
        lambda _: _times_inf(),
        ValueError,
        r"`times\[0\]` must be finite",
    ),
    Case(
        "cov-nan",
        NONFINITE,
        "a NaN `weight_cov`",
        lambda _: ProMP(
            basis=GaussianBasis(3),
            weight_mean=np.zeros(3),
            weight_cov=np.full((3, 3), np.nan),
            duration=1.0,
        ),
        ValueError,
        r"`weight_cov` must be finite, got 9 NaN or inf value\(s\)",
    ),
    Case(
        "via-inf",
        NONFINITE,
        "an inf via-point position",
        lambda _: P.condition(0.5, position=[0.0, np.inf]),
        ValueError,
        r"`position` must be finite",
    ),
    Case(
        "std-nan",
        NONFINITE,
        "`position_std=nan`",
        lambda _: P.condition(0.5, position=[0.0, 0.0], position_std=np.nan),
        ValueError,
        r"`position_std` must be finite",
    ),
    Case(
        "t-nan",
        NONFINITE,
        "a NaN time in `ProMP.sample`",
        lambda _: P.sample([0.0, np.nan], 2, rng=0),
        ValueError,
        r"`t` must be finite",
    ),
    Case(
        "activations-nan",
        NONFINITE,
        "NaN blend activations",
        lambda _: promp.blend([P, Q], TT, np.full((31, 2), np.nan)),
        ValueError,
        r"`activations` must be finite",
    ),
    Case(
        "state-nan",
        NONFINITE,
        "a NaN state in `FeedbackController.control`",
        lambda _: _ctl().control(3, [np.nan, 0.0, 0.0, 0.0]),
        ValueError,
        r"`state` must be finite",
    ),
    Case(
        "initial-state-inf",
        NONFINITE,
        "an inf `initial_state` in `simulate`",
        lambda _: promp.simulate(_ctl(), 2, initial_state=[np.inf, 0.0, 0.0, 0.0]),
        ValueError,
        r"`initial_state` must be finite",
    ),
    Case(
        "td-mean-nan",
        NONFINITE,
        "a NaN mean in `TrajectoryDistribution`",
        lambda _: TrajectoryDistribution(TT[:3], np.full((3, 2), np.nan), _step_covs(3, np.eye(2))),
        ValueError,
        r"`mean` must be finite",
    ),
    Case(
        "dmp-nan",
        NONFINITE,
        "NaN positions in `DMP.fit`",
        lambda _: DMP.fit(TD, np.full((40, 1), np.nan)),
        ValueError,
        r"`positions` must be finite, got 40 NaN or inf value\(s\)",
    ),
    # ---------------------------------------------------------------- empty
    Case(
        "demos-empty",
        EMPTY,
        "`ProMP.fit([])`",
        lambda _: _fit([]),
        ValueError,
        r"`demos` must not be empty",
    ),
    Case(
        "demo-no-dofs",
        EMPTY,
        "a demonstration of shape (5, 0)",
        lambda _: _fit([np.zeros((5, 0))]),
        ValueError,
        r"`demos\[0\]` must not be empty, got shape \(5, 0\)",
    ),
    Case(
        "demo-one-step",
        EMPTY,
        "a demonstration with one time step",
        lambda _: _fit([np.zeros((1, 2))]),
        ValueError,
        r"`demos\[0\]` needs at least 2 steps, got 1",
    ),
    Case(
        "t-empty",
        EMPTY,
        "`ProMP.trajectory([])`",
        lambda _: P.trajectory([]),
        ValueError,
        r"`t` must not be empty, got shape \(0,\)",
    ),
    Case(
        "mean-empty",
        EMPTY,
        "`weight_mean=[]`",
        lambda _: ProMP(
            basis=GaussianBasis(1), weight_mean=[], weight_cov=np.zeros((0, 0)), duration=1.0
        ),
        ValueError,
        r"`weight_mean` must not be empty",
    ),
    Case(
        "via-points-empty",
        EMPTY,
        "`condition_on([])`",
        lambda _: P.condition_on([]),
        ValueError,
        r"`via_points` must not be empty",
    ),
    Case(
        "via-point-no-target",
        EMPTY,
        "a via-point with neither position nor velocity",
        lambda _: P.condition(0.5),
        ValueError,
        r"a via-point needs `position` and/or `velocity`",
    ),
    Case(
        "product-empty",
        EMPTY,
        "`promp.product([])`",
        lambda _: promp.product([]),
        ValueError,
        r"`primitives` must not be empty",
    ),
    Case(
        "blend-empty",
        EMPTY,
        "`promp.blend([], t, a)`",
        lambda _: promp.blend([], TT, np.ones((31, 0))),
        ValueError,
        r"`primitives` must not be empty",
    ),
    Case(
        "read-demos-empty",
        EMPTY,
        "`read_demos([])`",
        lambda _: read_demos([]),
        ValueError,
        r"`paths` must name at least one demonstration file",
    ),
    # ---------------------------------------------------------------- degenerate demos
    Case(
        "one-demo-em",
        DEGENERATE,
        "one demonstration, EM (2 DoFs, 10 basis functions)",
        lambda _: _fit([DEMO]),
        check=_check_one_demo_em,
        result="a full-rank `weight_cov` (the Normal-inverse-Wishart prior; min eigenvalue "
        "> 0); the mean reproduces the demo (RMS 1.5e-3); conditioning works",
    ),
    Case(
        "one-demo-two-stage",
        DEGENERATE,
        'one demonstration, `method="two_stage"`',
        lambda _: _fit([DEMO], method="two_stage"),
        check=_check_one_demo_two_stage,
        result="`weight_cov` exactly zero (no spread to estimate); samples equal the mean",
    ),
    Case(
        "identical-demos-em",
        DEGENERATE,
        "five identical demonstrations, EM",
        lambda _: _fit([DEMO] * 5),
        check=_check_identical_em,
        result="full-rank `weight_cov`, small (position std < 0.02, set by the prior); the "
        "mean equals the one-demo mean",
    ),
    Case(
        "identical-demos-two-stage",
        DEGENERATE,
        "five identical demonstrations, two-stage",
        lambda _: _fit([DEMO] * 5, method="two_stage"),
        check=_check_identical_two_stage,
        result="`weight_cov` zero (<= 1e-25); the mean reproduces the demo",
    ),
    Case(
        "fewer-demos-em",
        DEGENERATE,
        "3 demonstrations for 30 weights, EM",
        lambda _: _fit(_demos(), basis=GaussianBasis(15)),
        check=_check_fewer_em,
        result="full-rank `weight_cov` (condition number ~1.6e3) although a sample "
        "covariance would have rank 2",
    ),
    Case(
        "fewer-demos-two-stage",
        DEGENERATE,
        "3 demonstrations for 30 weights, two-stage",
        lambda _: _fit(_demos(), basis=GaussianBasis(15), method="two_stage"),
        check=_check_fewer_two_stage,
        result="`weight_cov` PSD of rank 2 (= n_demos - 1); conditioning and sampling work "
        "(products and blends need full rank: use EM)",
    ),
    Case(
        "constant-dof",
        DEGENERATE,
        "DoF 0 constant (2.0) in every demonstration, EM",
        lambda _: _fit(_const_demos()),
        check=_check_constant_dof,
        result="finite, full rank; DoF 0's mean is 2.0 (to 1e-9) with std < 1e-5 (a prior "
        "floor relative to the DoF's magnitude); DoF 1 keeps its spread",
    ),
    Case(
        "all-zero-demos",
        DEGENERATE,
        "three all-zero demonstrations, EM",
        lambda _: _fit([np.zeros_like(DEMO)] * 3),
        check=_check_all_zero,
        result="finite, PSD, zero mean",
    ),
    Case(
        "product-singular",
        DEGENERATE,
        "`product` with a zero-covariance primitive (e.g. a one-demo two-stage fit)",
        lambda _: promp.product([P, _singular()]),
        ValueError,
        r"`primitives\[1\]` has a singular covariance, so its information form "
        r"does not exist",
    ),
    Case(
        "product-singular-inactive",
        DEGENERATE,
        "the same product with activation 0 for the singular primitive",
        lambda _: promp.product([P, _singular()], [1.0, 0.0]),
        check=_check_zero_activation,
        result="the singular factor is ignored: the result equals the active primitive",
    ),
    # ---------------------------------------------------------------- scales
    Case(
        "positions-1e6",
        SCALES,
        "demonstrations in units 1e6 times larger, EM",
        lambda _: _fit([1e6 * d for d in _demos()]),
        check=_check_scaled_fit(1e6),
        result="the unit-scale fit, scaled: mean to 1e-5, noise to 5 %, covariance to a few % "
        "(EM's relative stopping rule; 1e-4 with `tol=1e-12`)",
    ),
    Case(
        "positions-1e-6",
        SCALES,
        "demonstrations in units 1e6 times smaller, EM",
        lambda _: _fit([1e-6 * d for d in _demos()]),
        check=_check_scaled_fit(1e-6),
        result="the unit-scale fit, scaled (as above: the prior's floors are relative, never "
        "absolute)",
    ),
    Case(
        "time-1e6",
        SCALES,
        "demonstrations sampled at `dt` 1e6 times larger",
        lambda _: _fit(_demos(), dt=TD[1] * 1e6),
        check=_check_time_scaled(1e6),
        result="the same weights; duration, positions and velocities scale exactly (1e-9); "
        "the controller's gains are finite",
    ),
    Case(
        "time-1e-6",
        SCALES,
        "demonstrations sampled at `dt` 1e6 times smaller",
        lambda _: _fit(_demos(), dt=TD[1] * 1e-6),
        check=_check_time_scaled(1e-6),
        result="as above (gains ~1e14, finite)",
    ),
    Case(
        "exact-at-1e6",
        SCALES,
        "an exact via-point on a primitive of scale 1e6",
        lambda _: _model(scale=1e6).condition(0.5, position=[1e6, -1e6]),
        check=_check_scaled_exact(1e6),
        result="passes through the target (relative 1e-9); PSD up to round-off of the prior",
    ),
    Case(
        "exact-at-1e-6",
        SCALES,
        "an exact via-point on a primitive of scale 1e-6",
        lambda _: _model(scale=1e-6).condition(0.5, position=[1e-6, -1e-6]),
        check=_check_scaled_exact(1e-6),
        result="as above",
    ),
    # ---------------------------------------------------------------- times
    Case(
        "t-beyond-duration",
        TIMES,
        "`trajectory` up to 2.0 s of a 1.5 s stroke",
        lambda _: P.trajectory(np.linspace(0.0, 2.0, 5)),
        ValueError,
        r"`t` must lie within \[0, duration=1\.5\] for a stroke basis, got range "
        r"\[0, 2\]",
    ),
    Case(
        "t-negative",
        TIMES,
        "a negative time in `mean_positions`",
        lambda _: P.mean_positions([-0.1, 0.5]),
        ValueError,
        r"`t` must lie within",
    ),
    Case(
        "t-non-increasing",
        TIMES,
        "`trajectory([0, 0.5, 0.5])`",
        lambda _: P.trajectory([0.0, 0.5, 0.5]),
        ValueError,
        r"`t` must be strictly increasing, got t\[1\]",
    ),
    Case(
        "fit-times-non-increasing",
        TIMES,
        "a repeated time stamp in a demonstration",
        lambda _: _times_repeat(),
        ValueError,
        r"`times\[1\]` must be strictly increasing, got times\[1\]\[6\]",
    ),
    Case(
        "via-t-out-of-range",
        TIMES,
        "a via-point at t = 1.7 s of a 1.5 s stroke",
        lambda _: P.condition(1.7, position=[0.0, 0.0]),
        ValueError,
        r"`via_points\[0\]\.t` must lie within \[0, duration=1\.5\]",
    ),
    Case(
        "periodic-any-t",
        TIMES,
        "a rhythmic (von Mises) primitive at t + 3 periods",
        lambda _: _model(basis=VonMisesBasis(6)),
        check=_check_periodic,
        result="allowed: the distribution repeats with the period (mean and covariance equal "
        "to 1e-9)",
    ),
    Case(
        "td-t-decreasing",
        TIMES,
        "`TrajectoryDistribution` with decreasing times",
        lambda _: TrajectoryDistribution([1.0, 0.0], np.zeros((2, 2)), _step_covs(2, np.eye(2))),
        ValueError,
        r"`t` must be strictly increasing",
    ),
    Case(
        "ctl-non-uniform",
        TIMES,
        "a controller on a non-uniform time grid",
        lambda _: _ctl(P.trajectory(TT**2 / T_)),
        ValueError,
        r"the controller needs a uniform time grid",
    ),
    Case(
        "ctl-two-steps",
        TIMES,
        "a controller on 2 time steps",
        lambda _: _ctl(P.trajectory([0.0, 1.0])),
        ValueError,
        r"the controller needs at least 3 time steps, got 2",
    ),
    Case(
        "dmp-non-uniform",
        TIMES,
        "`simulate_dmp` on a non-uniform grid",
        lambda _: promp.simulate_dmp(_dmp(), np.linspace(0, 1, 21) ** 2, 1),
        ValueError,
        r"`t` must be uniformly spaced",
    ),
    # ---------------------------------------------------------------- stds
    Case(
        "std-negative",
        STDS,
        "`position_std=-0.1`",
        lambda _: P.condition(0.5, position=[0.0, 0.0], position_std=-0.1),
        ValueError,
        r"`position_std` must be >= 0, got np\.float64\(-0\.1\)",
    ),
    Case(
        "velocity-std-negative",
        STDS,
        "a negative entry in `velocity_std`",
        lambda _: P.condition(0.5, velocity=[0.0, 0.0], velocity_std=[0.1, -0.1]),
        ValueError,
        r"`velocity_std` must be >= 0",
    ),
    Case(
        "std-zero",
        STDS,
        "`position_std=0` (the default)",
        lambda _: P.condition(0.5, position=[0.3, -0.2]),
        check=_check_exact,
        result="an exact via-point: the mean passes through it (1e-9), its std is < 1e-6",
    ),
    Case(
        "std-huge",
        STDS,
        "`position_std=1e300` (its square overflows)",
        lambda _: P.condition(0.5, position=[0.0, 0.0], position_std=1e300),
        ValueError,
        r"`position_std` must be <= 1e150",
    ),
    Case(
        "std-loose-and-exact",
        STDS,
        "an exact via-point and one with std 1e6 together",
        lambda _: P.condition_on(
            [
                ViaPoint(0.2, position=[0.3, -0.2]),
                ViaPoint(0.8, position=[5.0, 5.0], position_std=1e6),
            ]
        ),
        check=_check_loose_and_exact,
        result="the exact one holds (1e-9); the loose one changes nothing (1e-6)",
    ),
    Case(
        "noise-negative",
        STDS,
        "`observation_noise=[-0.1, 0.1]`",
        lambda _: ProMP(
            basis=GaussianBasis(3),
            weight_mean=np.zeros(6),
            weight_cov=np.eye(6),
            duration=1.0,
            observation_noise=[-0.1, 0.1],
        ),
        ValueError,
        r"`observation_noise` must be >= 0",
    ),
    Case(
        "loglik-zero-noise",
        STDS,
        "`log_likelihood` of a primitive without noise",
        lambda _: ProMP(
            basis=GaussianBasis(3), weight_mean=np.zeros(3), weight_cov=np.eye(3), duration=1.0
        ).log_likelihood(np.zeros((3, 1)), [0.0, 0.5, 1.0]),
        ValueError,
        r"log_likelihood needs a positive `observation_noise`",
    ),
    # ---------------------------------------------------------------- via-points
    Case(
        "exact-contradiction",
        VIAS,
        "two different exact positions at the same time",
        lambda _: P.condition_on(
            [ViaPoint(0.5, position=[0.0, 0.0]), ViaPoint(0.5, position=[1.0, 0.0])]
        ),
        ConditioningError,
        r"`via_points`: exact observations are inconsistent",
    ),
    Case(
        "exact-repeated",
        VIAS,
        "the same exact position twice at the same time",
        lambda _: P.condition_on(
            [ViaPoint(0.5, position=[0.3, -0.2]), ViaPoint(0.5, position=[0.3, -0.2])]
        ),
        check=_check_repeated,
        result="consistent: the same as conditioning once (1e-9)",
    ),
    Case(
        "exact-where-variance-is-zero",
        VIAS,
        "another exact value where an earlier exact via-point left zero variance",
        lambda _: _exact_then(0.0, [0.4, -0.2]),
        ConditioningError,
        r"ask for a value where the distribution has zero variance",
    ),
    Case(
        "soft-where-variance-is-zero",
        VIAS,
        "the same with `position_std=0.1`",
        lambda _: _exact_then(0.1, [0.4, -0.2]),
        check=_check_collapsed_soft,
        result="allowed: nothing can move, the earlier exact value holds (1e-6)",
    ),
    Case(
        "exact-near-earlier-exact",
        VIAS,
        "an exact via-point 1e-5 s after an earlier exact one (the variance left there is "
        "~1e-10 of the prior's)",
        lambda _: _near_exact(),
        check=_check_near_exact,
        result="both hold (1e-9); few digits survive such an update, so it is projected onto "
        "the PSD cone: PSD to its own scale",
    ),
    Case(
        "overdetermined-exact",
        VIAS,
        "50 consistent exact positions (25 times x 2 DoFs) for 12 weights",
        lambda _: _overdetermined(),
        check=_check_overdetermined,
        result="passes through all of them (1e-6); the covariance collapses to round-off "
        "(PSD to 1e-9 of the prior)",
    ),
    Case(
        "soft-off-support",
        VIAS,
        "targets off a rank-1 prior's support with `position_std=1e-9` (noise ~1e-9 of the "
        "prior std)",
        lambda _: _tiny_noise_off_support(),
        check=_check_least_squares,
        result="no `ConditioningError` (only exact via-points can contradict): the "
        "least-squares compromise along the prior's one direction (1e-6)",
    ),
    Case(
        "far-outside-exact",
        VIAS,
        "an exact target 1e6 (~1e7 prior stds) away",
        lambda _: P.condition(0.5, position=[1e6, -1e6]),
        check=_check_far_exact,
        result="hits it (relative 1e-12); finite; PSD up to round-off of the prior",
    ),
    Case(
        "far-outside-soft",
        VIAS,
        "the same target with `position_std=1`",
        lambda _: P.condition(0.5, position=[1e6, -1e6], position_std=1.0),
        check=_check_far_soft,
        result="pulled toward it by the gain var/(var + 1); variances shrink; PSD",
    ),
    Case(
        "far-outside-batched",
        VIAS,
        "a batch of two exact targets at +-1e6",
        lambda _: P.condition(0.5, position=[[1e6, -1e6], [-1e6, 1e6]]),
        check=_check_batched_far,
        result="each member hits its target (relative 1e-12)",
    ),
    Case(
        "dof-unknown-name",
        VIAS,
        'a via-point for DoF `"z"` of a primitive without names',
        lambda _: P.condition(0.5, position=[0.0], dofs=["z"]),
        ValueError,
        r"`via_points\[0\]\.dofs`: unknown DoF name 'z'; names: None",
    ),
    # ---------------------------------------------------------------- activations
    Case(
        "blend-all-zero",
        ACTS,
        "blend activations all zero",
        lambda _: promp.blend([P, Q], TT, np.zeros((31, 2))),
        ValueError,
        r"`activations` must not all be zero at any step; all zero at "
        r"t=np\.float64\(0\.0\) \(31 step\(s\)\)",
    ),
    Case(
        "blend-zero-one-step",
        ACTS,
        "blend activations zero at one step",
        lambda _: promp.blend([P, Q], TT, np.vstack([np.ones((30, 2)), np.zeros((1, 2))])),
        ValueError,
        r"must not all be zero at any step; all zero at t=np\.float64\(1\.5\) "
        r"\(1 step\(s\)\)",
    ),
    Case(
        "blend-negative",
        ACTS,
        "a negative blend activation",
        lambda _: promp.blend([P, Q], TT, -np.ones((31, 2))),
        ValueError,
        r"`activations` must be >= 0, got minimum",
    ),
    Case(
        "blend-one-active",
        ACTS,
        "blend activations (1, 0) throughout",
        lambda _: promp.blend([P, Q], TT, np.c_[np.ones(31), np.zeros(31)]),
        check=_check_one_active,
        result="the active primitive's distribution (1e-7)",
    ),
    Case(
        "blend-callable-shape",
        ACTS,
        "activations from a callable returning a scalar",
        lambda _: promp.blend([P, Q], TT, lambda t: 1.0),
        ValueError,
        r"`activations\(t\)` must have shape \(31, 2\), got \(\)",
    ),
    Case(
        "blend-singular-active",
        ACTS,
        "blending an active zero-covariance primitive",
        lambda _: promp.blend([P, _singular()], TT, np.ones((31, 2)), kinematics="per_step"),
        check=_check_singular_blend,
        result="the exact limit: the zero-covariance primitive's mean, zero covariance (1e-9)",
    ),
    Case(
        "product-all-zero",
        ACTS,
        "product activations (0, 0)",
        lambda _: promp.product([P, Q], [0.0, 0.0]),
        ValueError,
        r"`activations` must be >= 0 and not all zero",
    ),
    # ---------------------------------------------------------------- covariances
    Case(
        "cov-non-symmetric",
        COVS,
        "a non-symmetric `weight_cov`",
        lambda _: ProMP(
            basis=GaussianBasis(2),
            weight_mean=np.zeros(2),
            weight_cov=[[1.0, 0.5], [0.0, 1.0]],
            duration=1.0,
        ),
        ValueError,
        r"`weight_cov` must be symmetric, got max \|C - C\^T\| = 0\.5",
    ),
    Case(
        "cov-non-psd",
        COVS,
        "`weight_cov` with eigenvalue -1",
        lambda _: ProMP(
            basis=GaussianBasis(2),
            weight_mean=np.zeros(2),
            weight_cov=np.diag([1.0, -1.0]),
            duration=1.0,
        ),
        ValueError,
        r"`weight_cov` must be positive semi-definite, got smallest eigenvalue -1",
    ),
    Case(
        "cov-round-off-asymmetry",
        COVS,
        "`weight_cov` asymmetric by 1e-14",
        lambda _: ProMP(
            basis=GaussianBasis(2),
            weight_mean=np.zeros(2),
            weight_cov=[[1.0, 1e-14], [0.0, 1.0]],
            duration=1.0,
        ),
        check=_check_symmetrised,
        result="accepted and symmetrised exactly",
    ),
    Case(
        "cov-zero",
        COVS,
        "`weight_cov` all zero (PSD, singular)",
        lambda _: ProMP(
            basis=GaussianBasis(3), weight_mean=np.ones(3), weight_cov=np.zeros((3, 3)), duration=T_
        ),
        check=_check_zero_cov,
        result="accepted: zero std everywhere, samples equal the mean",
    ),
    Case(
        "td-cov-non-psd",
        COVS,
        "`TrajectoryDistribution` step covariances -I",
        lambda _: TrajectoryDistribution(TT[:3], np.zeros((3, 2)), _step_covs(3, -np.eye(2))),
        ValueError,
        r"`cov` must be positive semi-definite at every step, got smallest "
        r"eigenvalue -1 at step 0",
    ),
    Case(
        "td-cov-non-symmetric",
        COVS,
        "`TrajectoryDistribution` non-symmetric step covariance",
        lambda _: TrajectoryDistribution(
            TT[:3], np.zeros((3, 2)), _step_covs(3, [[1.0, 0.9], [0.0, 1.0]])
        ),
        ValueError,
        r"`cov` must be symmetric at every step, got max \|C - C\^T\| = 0\.9",
    ),
    Case(
        "control-noise-non-psd",
        COVS,
        "`control_noise=-I` for the controller",
        lambda _: FeedbackController.from_trajectory(P.trajectory(TT), control_noise=-np.eye(2)),
        ValueError,
        r"`control_noise` must be positive semi-definite",
    ),
    Case(
        "initial-cov-non-symmetric",
        COVS,
        "a non-symmetric `initial_cov`",
        lambda _: promp.closed_loop_moments(_ctl(), initial_cov=np.triu(np.ones((4, 4)))),
        ValueError,
        r"`initial_cov` must be symmetric",
    ),
    Case(
        "regularization-non-psd",
        COVS,
        "a (2D, 2D) `regularization` with eigenvalue -1",
        lambda _: FeedbackController.from_trajectory(P.trajectory(TT), regularization=-np.eye(4)),
        ValueError,
        r"`regularization` must be positive semi-definite",
    ),
    Case(
        "dmp-noise-non-psd",
        COVS,
        "a DMP `control_noise` matrix with eigenvalue -1",
        lambda _: promp.simulate_dmp(
            _dmp(), np.linspace(0, 1, 11), 2, control_noise=-np.eye(1), rng=0
        ),
        ValueError,
        r"`control_noise` must be positive semi-definite",
    ),
    # ---------------------------------------------------------------- model files
    Case(
        "file-missing",
        FILES,
        "`promp.load` of a missing file",
        lambda tmp: promp.load(tmp / "nope.json"),
        FileNotFoundError,
        r"nope\.json",
    ),
    Case(
        "file-truncated",
        FILES,
        "a model file cut in half",
        lambda tmp: promp.load(_truncated(tmp)),
        ModelFileError,
        r"is not a promp model file \(not JSON",
    ),
    Case(
        "file-not-json",
        FILES,
        "a text file that is not JSON",
        lambda tmp: promp.load(_write(tmp, "hello")),
        ModelFileError,
        r"is not a promp model file \(not JSON",
    ),
    Case(
        "file-newer-version",
        FILES,
        '`"version": 99`',
        lambda tmp: promp.load(_write(tmp, {**_model_doc(tmp), "version": 99})),
        ModelFileError,
        r"has format version 99, newer than this promp reads \(1\); upgrade",
    ),
    Case(
        "file-pickle",
        FILES,
        "a pickle whose `__reduce__` calls `os.system`",
        lambda tmp: promp.load(_write(tmp, pickle.dumps(_Payload(tmp / "pwned")), "m.pkl")),
        ModelFileError,
        r"is not a promp model file \(not JSON",
    ),
    Case(
        "file-reduce-style",
        FILES,
        'JSON `{"py/reduce": [{"py/function": "os.system"}, ...]}` as `fit_info`',
        lambda tmp: promp.load(
            _write(
                tmp,
                _with(
                    _model_doc(tmp),
                    "fit_info",
                    {"py/reduce": [{"py/function": "os.system"}, {"py/tuple": ["touch x"]}]},
                ),
            )
        ),
        check=_check_inert_fit_info,
        result="kept as inert data (dicts and strings); nothing is resolved or called",
    ),
    Case(
        "file-wrong-type",
        FILES,
        "`weight_mean` a string in the file",
        lambda tmp: promp.load(_write(tmp, _with(_model_doc(tmp), "weight_mean", "a string"))),
        ModelFileError,
        r"invalid model content: `weight_mean` must be an array of numbers",
    ),
    Case(
        "file-absurd-shape",
        FILES,
        "an array claiming shape [10^9, 10^9] with 16 bytes",
        lambda tmp: promp.load(
            _write(tmp, _with(_model_doc(tmp), "weight_mean", _arr([10**9, 10**9], bytes(16))))
        ),
        ModelFileError,
        r"shape \[1000000000, 1000000000\] needs more data than is present",
    ),
    Case(
        "file-absurd-empty-shape",
        FILES,
        "an empty array of shape [0, 10^30] in `fit_info`",
        lambda tmp: promp.load(
            _write(tmp, _with(_model_doc(tmp), "fit_info", {"a": _arr([0, 10**30], b"")}))
        ),
        ModelFileError,
        r"no array of shape \[0, 10+\]",
    ),
    Case(
        "file-non-psd",
        FILES,
        "a model file whose `weight_cov` is -I",
        lambda tmp: promp.load(
            _write(
                tmp, _with(_model_doc(tmp), "weight_cov", _arr([12, 12], (-np.eye(12)).tobytes()))
            )
        ),
        ModelFileError,
        r"`weight_cov` must be positive semi-definite",
    ),
    # ---------------------------------------------------------------- demo files, CLI
    Case(
        "csv-missing-cell",
        DEMOFILES,
        "a CSV demonstration with an empty cell",
        lambda tmp: read_demos([_write(tmp, "t,x,y\n0,1,2\n1,,2\n", "d.csv")]),
        DemoFileError,
        r"d\.csv: line 3, column 'x': an empty cell, expected a number",
    ),
    Case(
        "csv-text",
        DEMOFILES,
        "a CSV demonstration with text in a cell",
        lambda tmp: read_demos([_write(tmp, "t,x\n0,1\n1,abc\n", "d.csv")]),
        DemoFileError,
        r"d\.csv: line 3, column 'x': text 'abc', expected a number",
    ),
    Case(
        "npy-pickle",
        DEMOFILES,
        "an `.npy` demonstration holding Python objects",
        lambda tmp: (
            np.save(
                tmp / "d.npy", np.array([_Payload(tmp / "pwned")], dtype=object), allow_pickle=True
            ),
            read_demos([tmp / "d.npy"], dt=0.1),
        ),
        DemoFileError,
        r"holds Python objects \(pickled data\), which promp never loads",
    ),
    Case(
        "npy-absurd-header",
        DEMOFILES,
        "an `.npy` header claiming shape (10^9, 10^9)",
        lambda tmp: read_demos(
            [_write(tmp, _npy_header((10**9, 10**9)) + bytes(16), "d.npy")], dt=0.1
        ),
        DemoFileError,
        r"its array header claims shape \(1000000000, 1000000000\) "
        r"\(8000000000000000000 bytes\), more than the file holds",
    ),
    Case(
        "cli-fit-text-cell",
        DEMOFILES,
        "`promp fit` on a CSV with text in a cell",
        lambda tmp: _cli(
            "fit", str(_write(tmp, "t,x\n0,1\n1,oops\n", "d.csv")), "-o", str(tmp / "o.json")
        ),
        check=_one_error_line,
        result="exit code 2 and one `promp: error:` line naming the file, line and column",
    ),
    Case(
        "cli-info-pickle",
        DEMOFILES,
        "`promp info` on a pickle",
        lambda tmp: _cli("info", str(_write(tmp, pickle.dumps(_Payload(tmp / "pwned")), "m.json"))),
        check=_one_error_line,
        result="exit code 2, one `promp: error:` line; never unpickled",
    ),
    Case(
        "cli-fit-absurd-npy",
        DEMOFILES,
        "`promp fit` on an `.npy` claiming (10^9, 10^9)",
        lambda tmp: _cli(
            "fit",
            str(_write(tmp, _npy_header((10**9, 10**9)) + bytes(16), "d.npy")),
            "--dt",
            "0.1",
            "-o",
            str(tmp / "o.json"),
        ),
        check=_one_error_line,
        result="exit code 2, one `promp: error:` line (no allocation, no MemoryError)",
    ),
    Case(
        "cli-condition-contradiction",
        DEMOFILES,
        "`promp condition` with contradictory exact via-points",
        lambda tmp: _cli(
            "condition",
            _cli_model(tmp),
            "-o",
            str(tmp / "c.json"),
            "--via",
            "0.5:0,0",
            "--via",
            "0.5:1,1",
        ),
        check=_one_error_line,
        result="exit code 2, one `promp: error:` line",
    ),
    # ---------------------------------------------------------------- controller
    Case(
        "ctl-zero-cov",
        CONTROL,
        "a controller for a zero-covariance distribution without observation noise",
        lambda _: (
            c := FeedbackController.from_trajectory(_singular().trajectory(TT)),
            promp.simulate(c, 5, rng=0),
        ),
        check=_check_ctl_deterministic,
        result="finite gains, zero control noise: identical rollouts that follow the mean "
        "(within 2.2e-3, the grid's bias)",
    ),
    Case(
        "ctl-zero-cov-regularized",
        CONTROL,
        "the same with `regularization=1e-6`",
        lambda _: (
            c := FeedbackController.from_trajectory(
                _singular().trajectory(TT), regularization=1e-6
            ),
            promp.simulate(c, 5, rng=0),
        ),
        check=_check_ctl_finite,
        result="finite gains and rollouts",
    ),
    Case(
        "ctl-exact-via",
        CONTROL,
        "a controller for an exactly conditioned primitive",
        lambda _: (
            c := _ctl(P.condition(0.75, position=[0.3, -0.2]).trajectory(np.linspace(0, T_, 101))),
            promp.closed_loop_moments(c),
        ),
        check=_check_ctl_exact,
        result="finite gains; the closed loop passes the via-point (mean 1e-2, std < 0.05)",
    ),
    Case(
        "ctl-batched",
        CONTROL,
        "a controller for a batched distribution",
        lambda _: _ctl(_batched().trajectory(TT)),
        ValueError,
        r"`dist` is batched; derive one controller per member",
    ),
    Case(
        "ctl-step-out-of-range",
        CONTROL,
        "`control(31, state)` with 31 steps",
        lambda _: _ctl().control(31, np.zeros(4)),
        ValueError,
        r"`step` must be < n_steps=31, got 31",
    ),
    Case(
        "simulate-zero-rollouts",
        CONTROL,
        "`simulate(ctl, 0)`",
        lambda _: promp.simulate(_ctl(), 0),
        ValueError,
        r"`n_rollouts` must be >= 1, got 0",
    ),
    Case(
        "simulate-not-controller",
        CONTROL,
        "`simulate` of a ProMP",
        lambda _: promp.simulate(P, 2),
        TypeError,
        r"`controller` must be a FeedbackController, got ProMP",
    ),
    # ---------------------------------------------------------------- DMP
    Case(
        "dmp-coarse-grid",
        DMPS,
        "`simulate_dmp` of a 1 s DMP at dt = 0.1 s",
        lambda _: promp.simulate_dmp(_dmp(), np.linspace(0, 2, 21), 1),
        ValueError,
        r"`t` step 0\.1 s is too coarse for this DMP .* the sampled loop is "
        r"unstable \(spectral radius 1\.703 > 1\); use a finer grid",
    ),
    Case(
        "dmp-goal-scaling-constant",
        DMPS,
        "`goal_scaling=True` on a constant demonstration",
        lambda _: DMP.fit(TD, np.ones((40, 1)), goal_scaling=True),
        ValueError,
        r"`goal_scaling=True` needs goal != start in every DoF",
    ),
    Case(
        "dmp-constant",
        DMPS,
        "a constant demonstration (fixed amplitude, the default)",
        lambda _: DMP.fit(TD, np.full((40, 1), 2.0)).rollout(TD),
        check=_check_dmp_constant,
        result="an ordinary case: the rollout stays at 2.0 (1e-9)",
    ),
    Case(
        "dmp-singular",
        DMPS,
        "more basis functions than steps, `regularization=0`",
        lambda _: DMP.fit(TD[:5], DEMO[:5], n_basis=50, regularization=0.0),
        ValueError,
        r"the forcing-term least-squares system is singular: increase "
        r"`regularization`",
    ),
    Case(
        "dmp-1e6",
        DMPS,
        "a DMP fitted to positions of scale 1e6",
        lambda _: (
            lambda t: DMP.fit(t, 1e6 * (10 * t**3 - 15 * t**4 + 6 * t**5)[:, None]).rollout(t)
        )(np.linspace(0.0, 1.0, 101)),
        check=_check_dmp_scaled,
        result="the unit-scale rollout, scaled (relative 1e-6)",
    ),
    # ---------------------------------------------------------------- partial observations
    Case(
        "phase-beyond-support",
        PARTIAL,
        "`estimate_phase` of an observation lasting 15 s (candidates up to 3.6 s)",
        lambda _: P.estimate_phase(P.mean_positions(np.linspace(0, T_, 10)), TLONG),
        promp.PhaseSupportError,
        r"the observation lasts 15 s, longer than every candidate duration \(at most "
        r"3\.598 s\); give longer `durations`",
    ),
    Case(
        "phase-empty",
        PARTIAL,
        "`estimate_phase` of an empty observation",
        lambda _: P.estimate_phase(np.zeros((0, 2)), np.zeros(0)),
        ValueError,
        r"`t` must not be empty, got shape \(0,\)",
    ),
    Case(
        "phase-t-decreasing",
        PARTIAL,
        "`estimate_phase` with decreasing `t`",
        lambda _: P.estimate_phase(YO, TO[::-1]),
        ValueError,
        r"`t` must be strictly increasing, got t\[0\]=0\.5 >= t\[1\]=0\.444",
    ),
    Case(
        "phase-t-negative",
        PARTIAL,
        "`estimate_phase` with `t[0] = -0.1`",
        lambda _: P.estimate_phase(YO, TO - 0.1),
        ValueError,
        r"`t` must be >= 0 \(seconds since the movement's onset\), got t\[0\]=-0\.1",
    ),
    Case(
        "phase-unknown-dof-name",
        PARTIAL,
        "`estimate_phase(..., dofs=['nope'])` on a primitive without DoF names",
        lambda _: P.estimate_phase(YO[:, :1], TO, dofs=["nope"]),
        ValueError,
        r"`dofs`: unknown DoF name 'nope'; names: None",
    ),
    Case(
        "phase-dof-out-of-range",
        PARTIAL,
        "`estimate_phase(..., dofs=[5])` on a 2-DoF primitive",
        lambda _: P.estimate_phase(YO[:, :1], TO, dofs=[5]),
        ValueError,
        r"`dofs`: DoF index 5 out of range for 2",
    ),
    Case(
        "phase-positions-nan",
        PARTIAL,
        "`estimate_phase` of positions with a NaN",
        lambda _: P.estimate_phase(_with_nan(YO), TO),
        ValueError,
        r"`positions` must be finite, got 1 NaN or inf value\(s\)",
    ),
    Case(
        "phase-positions-shape",
        PARTIAL,
        "`estimate_phase` of one column for two DoFs",
        lambda _: P.estimate_phase(YO[:, :1], TO),
        ValueError,
        r"`positions` must have shape \(10, 2\), got \(10, 1\)",
    ),
    Case(
        "phase-durations-decreasing",
        PARTIAL,
        "`estimate_phase(..., durations=[1.0, 0.5])`",
        lambda _: P.estimate_phase(YO, TO, durations=[1.0, 0.5]),
        ValueError,
        r"`durations` must be strictly increasing, got durations\[0\]=1\.0 >= "
        r"durations\[1\]=0\.5",
    ),
    Case(
        "phase-batched",
        PARTIAL,
        "`estimate_phase` of a batched primitive",
        lambda _: _batched().estimate_phase(YO, TO),
        ValueError,
        r"estimate_phase needs an unbatched primitive",
    ),
    Case(
        "observe-beyond-support",
        PARTIAL,
        "`condition_on_observation` of an observation lasting 15 s",
        lambda _: P.condition_on_observation(P.mean_positions(np.linspace(0, T_, 10)), TLONG),
        promp.PhaseSupportError,
        r"the observation lasts 15 s, longer than every candidate duration",
    ),
    Case(
        "observe-duration-too-short",
        PARTIAL,
        "`condition_on_observation(..., duration=0.1)` of 0.5 s observed",
        lambda _: P.condition_on_observation(YO, TO, duration=0.1),
        ValueError,
        r"`t` must lie within \[0, duration=0\.1\] for a stroke basis, got range \[0, 0\.5\]",
    ),
    Case(
        "observe-duration-negative",
        PARTIAL,
        "`condition_on_observation(..., duration=-1)`",
        lambda _: P.condition_on_observation(YO, TO, duration=-1.0),
        ValueError,
        r"`duration` must be > 0\.0, got -1\.0",
    ),
    Case(
        "recognize-none-covers",
        PARTIAL,
        "`recognize` of an observation no model's durations cover",
        lambda _: promp.recognize([P, Q], P.mean_positions(np.linspace(0, T_, 10)), TLONG),
        ValueError,
        r"no model can cover the observation: it lasts longer than every model's candidate "
        r"durations",
    ),
    Case(
        "recognize-one-cannot-cover",
        PARTIAL,
        "`recognize` where one of two models is too short for the observation",
        lambda _: promp.recognize(
            [P.retimed(0.2), P], P.mean_positions(np.linspace(0, 1.0, 10)), np.linspace(0, 1, 10)
        ),
        check=_check_recognize_cannot_cover,
        result="that model gets probability exactly 0, the other 1",
    ),
    Case(
        "recognize-no-models",
        PARTIAL,
        "`recognize([], ...)`",
        lambda _: promp.recognize([], YO, TO),
        ValueError,
        r"`models` must be a non-empty sequence of primitives",
    ),
    Case(
        "recognize-not-a-model",
        PARTIAL,
        "`recognize([object()], ...)`",
        lambda _: promp.recognize([object()], YO, TO),
        TypeError,
        r"`models\[0\]` must be a ProMP or ProMPMixture, got object",
    ),
    Case(
        "recognize-prior-zero",
        PARTIAL,
        "`recognize(..., prior=[0, 0])`",
        lambda _: promp.recognize([P, Q], YO, TO, prior=[0, 0]),
        ValueError,
        r"`prior` must be >= 0 and not all 0, got \[0\. 0\.\]",
    ),
    Case(
        "recognize-prior-shape",
        PARTIAL,
        "`recognize(..., prior=[1.0])` for two models",
        lambda _: promp.recognize([P, Q], YO, TO, prior=[1.0]),
        ValueError,
        r"`prior` must have shape \(2\), got \(1,\)",
    ),
    Case(
        "demo-loglik-one-sample",
        PARTIAL,
        "`demo_log_likelihood` of a single sample",
        lambda _: P.demo_log_likelihood(YO[:1], TO[:1]),
        ValueError,
        r"`times` must have at least 2 samples, got 1",
    ),
    Case(
        "demo-loglik-decreasing",
        PARTIAL,
        "`demo_log_likelihood` with decreasing `times`",
        lambda _: P.demo_log_likelihood(YO, TO[::-1] + 3.0),
        ValueError,
        r"`times` must be strictly increasing, got times\[1\]=3\.444\d* >= times\[2\]=3\.388",
    ),
    Case(
        "mixture-more-components-than-demos",
        PARTIAL,
        "`ProMPMixture.fit` of 3 demos into 4 components",
        lambda _: promp.ProMPMixture.fit(_demos(), GaussianBasis(5), 4, dt=TD[1], rng=0),
        ValueError,
        r"`n_components` must be <= the number of demos \(3\), got 4",
    ),
    Case(
        "mixture-zero-components",
        PARTIAL,
        "`ProMPMixture.fit(..., 0)`",
        lambda _: promp.ProMPMixture.fit(_demos(), GaussianBasis(5), 0, dt=TD[1], rng=0),
        ValueError,
        r"`n_components` must be >= 1, got 0",
    ),
    Case(
        "mixture-collapse",
        PARTIAL,
        "`ProMPMixture.fit` of 3 identical demos into 2 components (an empty cluster)",
        lambda _: promp.ProMPMixture.fit([DEMO] * 3, GaussianBasis(5), 2, dt=TD[1], rng=0),
        ValueError,
        r"`n_components`=2: only 1 distinct demonstrations to seed components from",
    ),
    Case(
        "mixture-no-demos",
        PARTIAL,
        "`ProMPMixture.fit([], ...)`",
        lambda _: promp.ProMPMixture.fit([], GaussianBasis(5), 2, dt=TD[1], rng=0),
        ValueError,
        r"`demos` must not be empty",
    ),
    Case(
        "contextual-rows",
        PARTIAL,
        "`ContextualProMP.fit` with 2 contexts for 3 demos",
        lambda _: promp.ContextualProMP.fit(
            _demos(), np.zeros((2, 1)), GaussianBasis(5), dt=TD[1], rng=0
        ),
        ValueError,
        r"`contexts` must have 3 rows \(one per demo\), got 2",
    ),
    Case(
        "contextual-nan",
        PARTIAL,
        "`ContextualProMP.fit` with a NaN context",
        lambda _: promp.ContextualProMP.fit(
            _demos(), np.array([[0.0], [np.nan], [2.0]]), GaussianBasis(5), dt=TD[1], rng=0
        ),
        ValueError,
        r"`contexts` must be finite, got 1 NaN or inf value\(s\)",
    ),
    Case(
        "contextual-too-many-components",
        PARTIAL,
        "`ContextualProMP.fit(..., n_components=4)` of 3 demos",
        lambda _: promp.ContextualProMP.fit(
            _demos(), np.arange(3.0)[:, None], GaussianBasis(5), n_components=4, dt=TD[1], rng=0
        ),
        ValueError,
        r"`n_components` must be <= the number of demos \(3\), got 4",
    ),
    Case(
        "given-wrong-size",
        PARTIAL,
        "`ContextualProMP.given([1.5, 2.0])` for one context dimension",
        lambda _: _contextual().given([1.5, 2.0]),
        ValueError,
        r"`context` must have 1 value\(s\), got 2",
    ),
    Case(
        "given-nan",
        PARTIAL,
        "`ContextualProMP.given([nan])`",
        lambda _: _contextual().given([np.nan]),
        ValueError,
        r"`context` must be finite, got 1 NaN or inf value\(s\)",
    ),
    Case(
        "given-collapse-not-bool",
        PARTIAL,
        "`ContextualProMP.given(1.0, collapse='no')`",
        lambda _: _contextual().given([1.0], collapse="no"),
        TypeError,
        r"`collapse` must be a bool, got str",
    ),
]
