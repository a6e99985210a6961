"""Bad input across the core API: every error names the parameter, and no caller array changes."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import promp
from promp import (
    GaussianBasis,
    LinearPhase,
    ProMP,
    SpeedProfilePhase,
    ViaPoint,
    VonMisesBasis,
    gaussian,
)
from promp._validation import check_array, check_covariance, check_scalar, check_sequence

T_ = 1.5


def _model(seed=0, *, n_dofs=3, n_basis=5, duration=T_, basis=None, **kw):
    rng = np.random.default_rng(seed)
    basis = GaussianBasis(n_basis) if basis is None else basis
    nw = n_dofs * basis.n_basis
    a = rng.standard_normal((nw, nw))
    return ProMP(
        basis=basis,
        weight_mean=rng.standard_normal(nw),
        weight_cov=a @ a.T / nw + 0.1 * np.eye(nw),
        duration=duration,
        observation_noise=np.full(n_dofs, 0.05),
        **kw,
    )


def _demos(n=3, steps=20, dofs=2, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.standard_normal((steps, dofs)) for _ in range(n)]


P = _model()


# ---------------------------------------------------------------------------------- fit
def test_fit_non_finite_demos_and_times():
    demos = _demos()
    demos[1][3, 0] = np.nan
    with pytest.raises(ValueError, match=r"`demos\[1\]` must be finite, got 1 NaN or inf"):
        ProMP.fit(demos, GaussianBasis(4), dt=0.1)
    demos = _demos()
    demos[0][0, 1] = np.inf
    with pytest.raises(ValueError, match=r"`demos\[0\]` must be finite"):
        ProMP.fit(demos, GaussianBasis(4), dt=0.1)
    times = [np.linspace(0, 1, 20) for _ in range(3)]
    times[2][5] = np.nan
    with pytest.raises(ValueError, match=r"`times\[2\]` must be finite"):
        ProMP.fit(_demos(), GaussianBasis(4), times=times)


def test_fit_shapes_and_counts():
    with pytest.raises(ValueError, match=r"`demos\[1\]` has 3 DoFs, expected 2 like demos\[0\]"):
        ProMP.fit([np.zeros((10, 2)), np.zeros((10, 3))], GaussianBasis(4), dt=0.1)
    times = [np.linspace(0, 1, 20), np.linspace(0, 1, 18), np.linspace(0, 1, 20)]
    with pytest.raises(ValueError, match=r"`times\[1\]` has 18 entries but `demos\[1\]` has 20"):
        ProMP.fit(_demos(), GaussianBasis(4), times=times)
    with pytest.raises(ValueError, match="`demos` must not be empty"):
        ProMP.fit([], GaussianBasis(4), dt=0.1)
    with pytest.raises(ValueError, match=r"`times` must have 3 arrays \(one per demo\), got 2"):
        ProMP.fit(_demos(), GaussianBasis(4), times=times[:2])
    with pytest.raises(ValueError, match=r"`demos\[0\]` must be 2-dimensional"):
        ProMP.fit([np.zeros(10)], GaussianBasis(4), dt=0.1)
    with pytest.raises(ValueError, match=r"`demos\[0\]` needs at least 2 steps, got 1"):
        ProMP.fit([np.zeros((1, 2))], GaussianBasis(4), dt=0.1)
    with pytest.raises(TypeError, match="`demos` must be a sequence of arrays, got str"):
        ProMP.fit("demos", GaussianBasis(4), dt=0.1)
    with pytest.raises(ValueError, match="`demos` as an array must be 3-dimensional"):
        ProMP.fit(np.zeros((10, 2)), GaussianBasis(4), dt=0.1)
    with pytest.raises(ValueError, match=r"`phases` must have 3 arrays"):
        ProMP.fit(_demos(), GaussianBasis(4), phases=[np.linspace(0, 1, 20)])
    with pytest.raises(ValueError, match=r"`phases\[0\]` has 19 entries, demo has 20"):
        ProMP.fit(_demos(1), GaussianBasis(4), phases=[np.linspace(0, 1, 19)])
    with pytest.raises(ValueError, match=r"`phases\[0\]` must lie in \[0, 1\] for a stroke"):
        ProMP.fit(_demos(1), GaussianBasis(4), phases=[np.linspace(0, 1.5, 20)])


def test_fit_non_increasing_times():
    times = [np.linspace(0, 1, 20) for _ in range(3)]
    times[1][7] = times[1][6]
    with pytest.raises(
        ValueError,
        match=r"`times\[1\]` must be strictly increasing, got "
        r"times\[1\]\[6\]",
    ):
        ProMP.fit(_demos(), GaussianBasis(4), times=times)
    with pytest.raises(ValueError, match=r"`times\[0\]` must be strictly increasing"):
        ProMP.fit(_demos(1), GaussianBasis(4), times=[np.linspace(1, 0, 20)])


def test_fit_options():
    d = _demos()
    b = GaussianBasis(4)
    with pytest.raises(ValueError, match="give exactly one of `times`"):
        ProMP.fit(d, b)
    with pytest.raises(ValueError, match="give exactly one of `times`"):
        ProMP.fit(d, b, dt=0.1, times=[np.linspace(0, 1, 20)] * 3)
    with pytest.raises(ValueError, match=r"`dt` must be > 0.0, got 0.0"):
        ProMP.fit(d, b, dt=0.0)
    with pytest.raises(ValueError, match="`method` must be 'em' or 'two_stage', got 'ml'"):
        ProMP.fit(d, b, dt=0.1, method="ml")
    with pytest.raises(TypeError, match="`basis` must be a GaussianBasis or VonMisesBasis"):
        ProMP.fit(d, "gaussian", dt=0.1)
    with pytest.raises(ValueError, match=r"`max_iter` must be >= 1, got 0"):
        ProMP.fit(d, b, dt=0.1, max_iter=0)
    with pytest.raises(ValueError, match=r"`prior_strength` must be > 0.0"):
        ProMP.fit(d, b, dt=0.1, prior_strength=0.0)
    with pytest.raises(ValueError, match=r"`prior_scale` must be > 0.0"):
        ProMP.fit(d, b, dt=0.1, prior_scale=-1.0)
    with pytest.raises(ValueError, match=r"`tol` must be >= 0.0"):
        ProMP.fit(d, b, dt=0.1, tol=-1.0)
    with pytest.raises(ValueError, match=r"`ridge` must be >= 0.0"):
        ProMP.fit(d, b, dt=0.1, ridge=-1.0, method="two_stage")
    with pytest.raises(ValueError, match=r"`period` must be > 0.0"):
        ProMP.fit(d, VonMisesBasis(4), dt=0.1, period=-1.0)


# ---------------------------------------------------------------------------------- value
def test_constructor_validation():
    b = GaussianBasis(3)
    eye = np.eye(6)
    with pytest.raises(
        ValueError,
        match=r"`weight_mean` length must be a multiple of "
        r"basis.n_basis=3, got 5",
    ):
        ProMP(basis=b, weight_mean=np.zeros(5), weight_cov=np.eye(5), duration=1.0)
    nonsym = eye.copy()
    nonsym[0, 1] = 0.5
    with pytest.raises(ValueError, match=r"`weight_cov` must be symmetric, got max \|C - C\^T\|"):
        ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=nonsym, duration=1.0)
    with pytest.raises(
        ValueError, match="`weight_cov` must be positive semi-definite, got smallest eigenvalue -1"
    ):
        ProMP(
            basis=b,
            weight_mean=np.zeros(6),
            weight_cov=np.diag([1, 1, 1, 1, 1, -1.0]),
            duration=1.0,
        )
    with pytest.raises(ValueError, match=r"`weight_cov` must have shape \(6, 6\), got \(5, 5\)"):
        ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=np.eye(5), duration=1.0)
    with pytest.raises(ValueError, match="`weight_cov` must be finite"):
        ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=eye * np.nan, duration=1.0)
    with pytest.raises(ValueError, match="`weight_mean` must be finite"):
        ProMP(basis=b, weight_mean=np.full(6, np.inf), weight_cov=eye, duration=1.0)
    with pytest.raises(ValueError, match="`weight_mean` must be 1 or 2-dimensional"):
        ProMP(basis=b, weight_mean=np.zeros((1, 1, 6)), weight_cov=eye, duration=1.0)
    with pytest.raises(ValueError, match=r"give `duration` \(seconds\) or `phase`"):
        ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=eye)
    with pytest.raises(ValueError, match="`duration`=2.0 disagrees with phase.duration=1.0"):
        ProMP(
            basis=b, weight_mean=np.zeros(6), weight_cov=eye, duration=2.0, phase=LinearPhase(1.0)
        )
    with pytest.raises(ValueError, match=r"`duration` must be > 0.0"):
        ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=eye, duration=-1.0)
    with pytest.raises(TypeError, match="`phase` must be a LinearPhase or SpeedProfilePhase"):
        ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=eye, phase=1.0)
    with pytest.raises(TypeError, match="`basis` must be a GaussianBasis or VonMisesBasis"):
        ProMP(basis=None, weight_mean=np.zeros(6), weight_cov=eye, duration=1.0)
    with pytest.raises(ValueError, match="`dof_names` must be 2 distinct names"):
        ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=eye, duration=1.0, dof_names=("a", "a"))
    with pytest.raises(ValueError, match="`dof_names` must be 2 distinct names"):
        ProMP(basis=b, weight_mean=np.zeros(6), weight_cov=eye, duration=1.0, dof_names=("a",))
    with pytest.raises(ValueError, match="`observation_noise` must be >= 0"):
        ProMP(
            basis=b,
            weight_mean=np.zeros(6),
            weight_cov=eye,
            duration=1.0,
            observation_noise=[-0.1, 0.1],
        )
    with pytest.raises(ValueError, match="`observation_noise` must be a scalar or have length 2"):
        ProMP(
            basis=b,
            weight_mean=np.zeros(6),
            weight_cov=eye,
            duration=1.0,
            observation_noise=[0.1, 0.1, 0.1],
        )
    with pytest.raises(TypeError, match="`weight_mean` must be an array of numbers, got str"):
        ProMP(basis=b, weight_mean="zeros", weight_cov=eye, duration=1.0)


# ---------------------------------------------------------------------------------- queries
def test_times_outside_the_movement_and_non_increasing():
    with pytest.raises(
        ValueError,
        match=r"`t` must lie within \[0, duration=1.5\] for a "
        r"stroke basis, got range \[0, 2\]",
    ):
        P.trajectory(np.linspace(0, 2.0, 5))
    with pytest.raises(ValueError, match=r"`t` must lie within \[0, duration=1.5\]"):
        P.trajectory([-0.1, 0.5])
    with pytest.raises(ValueError, match=r"`t` must lie within"):
        P.sample([0.0, 1.6], 2, rng=0)
    with pytest.raises(ValueError, match=r"`t` must lie within"):
        P.mean_positions([1.6])
    with pytest.raises(ValueError, match=r"`t` must lie within"):
        P.position_cov([0.0, 1.6])
    with pytest.raises(ValueError, match=r"`via_points\[0\].t` must lie within \[0, duration"):
        P.condition(1.7, position=np.zeros(3))
    with pytest.raises(ValueError, match=r"`via_points\[1\].t` must lie within"):
        P.condition_on(
            [ViaPoint(0.5, position=np.zeros(3)), ViaPoint(-0.5, velocity=[0.0], dofs=[0])]
        )
    for f in (P.trajectory, P.mean_positions, P.position_cov):
        with pytest.raises(ValueError, match=r"`t` must be strictly increasing, got t\[1\]"):
            f([0.0, 0.5, 0.5])
        with pytest.raises(ValueError, match="`t` must be finite"):
            f([0.0, np.nan])
    with pytest.raises(ValueError, match="`t` must be strictly increasing"):
        P.sample([0.5, 0.1], 3, rng=0)
    # a periodic basis may be evaluated at any time
    q = _model(basis=VonMisesBasis(4))
    assert q.trajectory([0.0, 10.0]).mean.shape == (2, 6)


def test_sample_and_log_likelihood_arguments():
    t = np.linspace(0, T_, 4)
    for bad in ("seed", 1.5, [1, 2], np.random.RandomState(0)):
        with pytest.raises(TypeError, match="`rng` must be a numpy.random.Generator, an int"):
            P.sample(t, 2, rng=bad)
    with pytest.raises(TypeError, match="`rng` must be a numpy.random.Generator"):
        P.sample(t, 2, rng=True)
    with pytest.raises(ValueError, match=r"`rng` seed must be >= 0, got -1"):
        P.sample(t, 2, rng=-1)
    with pytest.raises(ValueError, match=r"`n_samples` must be >= 1, got 0"):
        P.sample(t, 0, rng=0)
    with pytest.raises(TypeError, match="`n_samples` must be an integer"):
        P.sample(t, 2.0, rng=0)
    with pytest.raises(ValueError, match=r"`positions` must have shape \(4, 3\), got \(4, 2\)"):
        P.log_likelihood(np.zeros((4, 2)), t)
    with pytest.raises(ValueError, match="`positions` must be finite"):
        P.log_likelihood(np.full((4, 3), np.nan), t)
    with pytest.raises(ValueError, match="`t` must lie within"):
        P.log_likelihood(np.zeros((4, 3)), t + 1.0)


# ---------------------------------------------------------------------------------- conditioning
def test_condition_bad_targets_and_stds():
    with pytest.raises(ValueError, match="`position` must be finite"):
        P.condition(0.5, position=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="`velocity` must be finite"):
        P.condition(0.5, velocity=[0.0, np.inf, 0.0])
    with pytest.raises(
        ValueError,
        match=r"`via_points\[0\].position` must have 3 value\(s\) "
        r"\(one per selected DoF\), got shape \(2,\)",
    ):
        P.condition(0.5, position=[0.0, 1.0])
    with pytest.raises(ValueError, match=r"`via_points\[0\].velocity` must have 1 value"):
        P.condition(0.5, velocity=[0.0, 1.0], dofs=[2])
    with pytest.raises(ValueError, match="`position_std` must be >= 0"):
        P.condition(0.5, position=np.zeros(3), position_std=-0.1)
    with pytest.raises(ValueError, match="`velocity_std` must be >= 0"):
        P.condition(0.5, velocity=np.zeros(3), velocity_std=[0.1, -0.1, 0.1])
    with pytest.raises(
        ValueError,
        match=r"`via_points\[0\].position_std` must be a scalar or "
        r"have length 3, got shape \(2,\)",
    ):
        P.condition(0.5, position=np.zeros(3), position_std=[0.1, 0.1])
    with pytest.raises(ValueError, match="`position_std` must be finite"):
        P.condition(0.5, position=np.zeros(3), position_std=np.nan)
    with pytest.raises(ValueError, match="a via-point needs `position` and/or `velocity`"):
        P.condition(0.5)
    with pytest.raises(ValueError, match="`t` must be finite"):
        P.condition(np.nan, position=np.zeros(3))
    with pytest.raises(TypeError, match="`t` must be a real number"):
        ViaPoint("0.5", position=[1.0])
    with pytest.raises(ValueError, match="`position` must be 0 or 1 or 2-dimensional"):
        ViaPoint(0.5, position=np.zeros((1, 1, 3)))
    with pytest.raises(ValueError, match="batched targets must share one batch size"):
        P.condition(0.5, position=np.zeros((2, 3)), velocity=np.zeros((3, 3)))


def test_condition_bad_dofs_and_via_points():
    named = _model(dof_names=("a", "b", "c"))
    with pytest.raises(ValueError, match=r"`via_points\[0\].dofs`: unknown DoF name 'd'"):
        named.condition(0.5, position=[0.0], dofs=["d"])
    with pytest.raises(ValueError, match="unknown DoF name 'a'; names: None"):
        P.condition(0.5, position=[0.0], dofs=["a"])
    with pytest.raises(ValueError, match="DoF index 3 out of range for 3"):
        P.condition(0.5, position=[0.0], dofs=[3])
    with pytest.raises(ValueError, match="DoF index -4 out of range for 3"):
        P.condition(0.5, position=[0.0], dofs=[-4])
    with pytest.raises(ValueError, match=r"must name distinct DoFs, got \[0, 0\]"):
        P.condition(0.5, position=[0.0, 1.0], dofs=[0, 0])
    with pytest.raises(ValueError, match=r"must name distinct DoFs, got \[0, -3\]"):
        P.condition(0.5, position=[0.0, 1.0], dofs=[0, -3])
    with pytest.raises(ValueError, match="must name distinct DoFs"):
        P.condition(0.5, position=[0.0], dofs=[])
    with pytest.raises(TypeError, match="`via_points\\[0\\].dofs` entries must be int or str"):
        P.condition(0.5, position=[0.0], dofs=[1.0])
    with pytest.raises(TypeError, match="entries must be int or str, got bool"):
        P.condition(0.5, position=[0.0], dofs=[True])
    with pytest.raises(TypeError, match=r"`via_points\[1\]` must be a ViaPoint, got dict"):
        P.condition_on([ViaPoint(0.5, position=np.zeros(3)), {"t": 0.5}])
    with pytest.raises(ValueError, match="`via_points` must not be empty"):
        P.condition_on([])
    with pytest.raises(TypeError, match="`via_points` must be a sequence"):
        P.condition_on(5)


# ---------------------------------------------------------------------------------- products
def test_product_bad_primitives_and_activations():
    q = _model(1)
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has basis"):
        promp.product([P, _model(1, n_basis=6)])
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has basis"):
        promp.product([P, _model(1, basis=GaussianBasis(5, width=0.1))])
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has basis"):
        promp.product([P, _model(1, basis=VonMisesBasis(5))])
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has another phase/duration"):
        promp.product([P, _model(1, duration=2.0)])
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has another phase/duration"):
        promp.product([P, q.with_phase(SpeedProfilePhase([0, 0.5, T_], [1, 2, 1]))])
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has 2 DoFs, expected 3"):
        promp.product([P, _model(1, n_dofs=2)])
    with pytest.raises(ValueError, match=r"`primitives\[0\]` is batched"):
        promp.product([P.condition(0.5, position=np.zeros((2, 3)), position_std=0.1), q])
    with pytest.raises(TypeError, match=r"`primitives\[1\]` must be a ProMP, got int"):
        promp.product([P, 3])
    with pytest.raises(TypeError, match="`primitives` must be a sequence of ProMP"):
        promp.product(P)
    with pytest.raises(ValueError, match="`primitives` must not be empty"):
        promp.product([])
    with pytest.raises(ValueError, match=r"`activations` must have shape \(2\), got \(3,\)"):
        promp.product([P, q], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="`activations` must be >= 0 and not all zero"):
        promp.product([P, q], [1.0, -0.5])
    with pytest.raises(ValueError, match="`activations` must be >= 0 and not all zero"):
        promp.product([P, q], [0.0, 0.0])
    with pytest.raises(ValueError, match="`activations` must be finite"):
        promp.product([P, q], [np.nan, 1.0])
    singular = ProMP(
        basis=P.basis,
        weight_mean=P.weight_mean,
        weight_cov=np.zeros_like(P.weight_cov),
        duration=T_,
    )
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has a singular covariance"):
        promp.product([P, singular])


def test_blend_bad_activations():
    t = np.linspace(0, T_, 4)
    q = _model(1)
    with pytest.raises(ValueError, match=r"`activations` must have shape \(4, 2\)"):
        promp.blend([P, q], t, np.ones((4, 3)))
    with pytest.raises(ValueError, match="`activations` must be >= 0"):
        promp.blend([P, q], t, -np.ones((4, 2)))
    with pytest.raises(ValueError, match="`activations` must not all be zero at any step"):
        promp.blend([P, q], t, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="`t` must be finite"):
        promp.blend([P, q], [0.0, np.nan], np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"`primitives\[1\]` has 2 DoFs, expected 3"):
        promp.blend([P, _model(1, n_dofs=2)], t, np.ones((4, 2)))


def test_other_operations():
    with pytest.raises(ValueError, match=r"`duration` must be > 0.0"):
        P.retimed(0.0)
    with pytest.raises(ValueError, match="`duration` must be finite"):
        P.retimed(np.inf)


def test_validation_helpers():
    with pytest.raises(TypeError, match="`x` must be real, got complex"):
        check_array(np.array([1j]), "x")
    with pytest.raises(TypeError, match="`x` must be real, got complex"):
        check_array([1.0, 2 + 0j], "x")
    with pytest.raises(TypeError, match="`x` must be an array of real numbers"):
        check_array([[1.0], [1.0, 2.0]], "x")
    with pytest.raises(TypeError, match="`x` must be an array of real numbers"):
        check_array([object()], "x")
    with pytest.raises(ValueError, match=r"`x` must be <= 1.0, got 2.0"):
        check_scalar(2.0, "x", high=1.0)
    with pytest.raises(ValueError, match=r"`x` must be < 1.0, got 1.0"):
        check_scalar(1.0, "x", high=1.0, high_inclusive=False)
    with pytest.raises(ValueError, match=r"`c` must have shape \(2, 2\)"):
        check_covariance(np.eye(3), "c", 2)
    with pytest.raises(ValueError, match="`s` must not be empty"):
        check_sequence((), "s")
    out = check_covariance(np.array([[1.0, 1e-14], [0.0, 1.0]]), "c", 2)
    assert np.array_equal(out, out.T)  # tiny asymmetries are accepted and symmetrised


# ---------------------------------------------------------------------------------- no mutation
@pytest.mark.filterwarnings("ignore::promp.ConvergenceWarning")  # white-noise demos
def test_public_functions_leave_caller_arrays_unchanged(tmp_path):
    rng = np.random.default_rng(0)
    k, d = 5, 2
    nw = k * d
    a = rng.standard_normal((nw, nw))
    arrays = {
        "mean": rng.standard_normal(nw),
        "cov": a @ a.T / nw + 0.1 * np.eye(nw),
        "noise": np.array([0.05, 0.1]),
        "t": np.linspace(0, 1.2, 7),
        "z": np.linspace(-0.2, 1.2, 9),
        "prof_t": np.array([0.0, 0.5, 1.2]),
        "prof_s": np.array([1.0, 2.0, 0.5]),
        "pos": np.array([0.3, -0.2]),
        "pos_b": rng.standard_normal((3, 2)),
        "std": np.array([0.01, 0.02]),
        "acts": rng.uniform(0.1, 1.0, (7, 2)),
        "alpha": np.array([0.5, 2.0]),
        "demo_t0": np.linspace(2.0, 3.0, 20),
        "demo_t1": np.linspace(-1.0, 0.5, 25),
        "demo0": rng.standard_normal((20, 2)),
        "demo1": rng.standard_normal((25, 2)),
        "demo_arr": rng.standard_normal((3, 15, 2)),
        "obs": rng.standard_normal((7, 2)),
        "h": rng.standard_normal((3, nw)),
        "y": rng.standard_normal(3),
        "r": np.diag([0.1, 0.0, 0.2]),
        "means_b": rng.standard_normal((2, 7, 4)),
        "covs_b": np.broadcast_to(np.eye(4), (2, 7, 4, 4)).copy(),
        "u": rng.standard_normal((7, 2)),
        "nv": np.full(7, 0.1),
        "res": rng.standard_normal(7),
    }
    before = copy.deepcopy(arrays)
    x = arrays
    b = GaussianBasis(k)
    for bb in (b, VonMisesBasis(k)):
        for der in (0, 1, 2):
            bb(x["z"], derivative=der)
    lin = LinearPhase(1.2)
    spp = SpeedProfilePhase(x["prof_t"], x["prof_s"])
    for ph in (lin, spp):
        ph.z(x["t"]), ph.dz(x["t"]), ph.ddz(x["t"])
    SpeedProfilePhase.from_phase(x["t"], x["t"] ** 2 + x["t"])

    p = ProMP(
        basis=b,
        weight_mean=x["mean"],
        weight_cov=x["cov"],
        duration=1.2,
        observation_noise=x["noise"],
    )
    q = ProMP(basis=b, weight_mean=x["mean"][::-1], weight_cov=x["cov"], phase=spp)
    p.trajectory(x["t"])
    p.features(x["t"])
    p.mean_positions(x["t"])
    p.position_cov(x["t"])
    p.sample(x["t"], 3, rng=0, with_noise=True)
    p.log_likelihood(x["obs"], x["t"])
    c = p.condition(
        0.4,
        position=x["pos"],
        velocity=x["pos"],
        position_std=x["std"],
        velocity_std=x["std"],
        dofs=[0, 1],
    )
    c.trajectory(x["t"])
    p.condition(0.4, position=x["pos_b"], position_std=x["std"]).sample(x["t"], 2, rng=1)
    p.condition_on(
        [
            ViaPoint(0.2, position=x["pos"], position_std=x["std"]),
            ViaPoint(0.9, velocity=x["pos"][:1], dofs=[1]),
        ]
    )
    p.retimed(2.0).trajectory(x["t"])
    p.with_phase(spp).trajectory(x["t"])
    q2 = ProMP(
        basis=b,
        weight_mean=x["mean"],
        weight_cov=x["cov"],
        duration=1.2,
        observation_noise=x["noise"] * 2,
    )
    promp.product([p, q2], x["alpha"])
    promp.product([p, q2])
    promp.blend([p, q2], x["t"], x["acts"])
    promp.blend([p, q2], x["t"], x["acts"], kinematics="per_step")
    promp.blend([p.trajectory(x["t"]), q.trajectory(x["t"])], x["t"], lambda tt: x["acts"])
    ProMP.fit([x["demo0"], x["demo1"]], b, times=[x["demo_t0"], x["demo_t1"]], max_iter=30)
    ProMP.fit([x["demo0"], x["demo1"]], b, times=[x["demo_t0"], x["demo_t1"]], method="two_stage")
    ProMP.fit(x["demo_arr"], b, dt=0.1, max_iter=30)
    ProMP.fit([x["demo0"]], VonMisesBasis(k), times=[x["demo_t0"]], period=0.5)
    ProMP.fit([x["demo0"]], b, phases=[np.linspace(0, 1, 20)])
    p.save(tmp_path / "m.json")
    promp.load(tmp_path / "m.json")
    promp.TrajectoryDistribution(x["t"], x["means_b"][0], x["covs_b"][0])
    # the pure Gaussian algebra
    gaussian.condition(x["mean"], x["cov"], x["h"], x["y"], x["r"])
    gaussian.product([x["mean"], x["mean"]], [x["cov"], x["cov"]], x["alpha"])
    gaussian.batched_product(x["means_b"], x["covs_b"], x["acts"])
    gaussian.sample(x["mean"], x["cov"], 4, np.random.default_rng(0))
    gaussian.logpdf(x["mean"], x["mean"], x["cov"])
    gaussian.logpdf_woodbury(x["res"], x["nv"], x["u"])
    gaussian.psd_factor(x["cov"])
    gaussian.precision_and_shift(x["mean"], x["cov"], "p")

    for name, arr in arrays.items():
        assert np.array_equal(arr, before[name]), name
        assert arr.flags.writeable, name
    # the values hold their own copies
    x["mean"][:] = 0.0
    x["cov"][:] = 0.0
    assert not np.allclose(p.weight_mean, 0.0) and not np.allclose(p.weight_cov, 0.0)
