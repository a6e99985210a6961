"""Tests for promp.kinematics (quaternion algebra, the protocol, the planar arm) and
promp.sim.MujocoKinematics: against scipy's Rotation, explicit loops and finite differences."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

import promp
from promp.kinematics import (
    Kinematics,
    PlanarArm,
    check_kinematics,
    check_quaternion,
    evaluate,
    left_jacobian,
    left_jacobian_inverse,
    quaternion_conjugate,
    quaternion_exp,
    quaternion_log,
    quaternion_multiply,
    rotation_angle,
)


def _scipy(q):
    """scipy Rotation of [w, x, y, z] quaternions (scipy stores [x, y, z, w])."""
    q = np.asarray(q)
    return Rotation.from_quat(np.concatenate([q[..., 1:], q[..., :1]], axis=-1))


def _random_quats(rng, n):
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


# --------------------------------------------------------------------------- quaternions
def test_multiply_matches_rotation_composition():
    rng = np.random.default_rng(0)
    a, b = _random_quats(rng, 50), _random_quats(rng, 50)
    ab = quaternion_multiply(a, b)
    assert_allclose(_scipy(ab).as_matrix(), (_scipy(a) * _scipy(b)).as_matrix(), atol=1e-12)
    assert_allclose(
        quaternion_multiply(a, quaternion_conjugate(a)), np.tile([1, 0, 0, 0], (50, 1)), atol=1e-14
    )


def test_log_exp_match_rotation_vectors_and_double_cover():
    rng = np.random.default_rng(1)
    q = _random_quats(rng, 200)
    v = quaternion_log(q)
    assert_allclose(v, _scipy(q).as_rotvec(), atol=1e-12)
    assert_allclose(quaternion_log(-q), v, atol=1e-12)  # q and -q: the same rotation
    assert np.all(np.linalg.norm(v, axis=1) <= np.pi + 1e-12)
    back = quaternion_exp(v)
    assert_allclose(np.abs(np.sum(back * q, axis=1)), 1.0, atol=1e-12)
    assert_allclose(np.linalg.norm(back, axis=1), 1.0, atol=1e-15)
    tiny = np.array([[1e-12, -2e-11, 3e-10], [0.0, 0.0, 0.0]])
    assert_allclose(quaternion_log(quaternion_exp(tiny)), tiny, atol=1e-20, rtol=1e-10)


def test_rotation_angle_is_geodesic():
    rng = np.random.default_rng(2)
    a, b = _random_quats(rng, 30), _random_quats(rng, 30)
    ref = (_scipy(a) * _scipy(b).inv()).magnitude()
    assert_allclose(rotation_angle(a, b), ref, atol=1e-12)
    assert_allclose(rotation_angle(a, -a), 0.0, atol=1e-12)


def test_left_jacobian_against_finite_differences():
    rng = np.random.default_rng(3)
    for v in [rng.standard_normal(3), 1e-6 * rng.standard_normal(3), 2.5 * np.array([0, 0.6, 0.8])]:
        eps = 1e-7
        num = np.empty((3, 3))
        base = quaternion_exp(v)
        for j in range(3):
            d = np.zeros(3)
            d[j] = eps
            # exp(v + d) exp(-v) ~ exp(J_l(v) d)
            num[:, j] = (
                quaternion_log(
                    quaternion_multiply(quaternion_exp(v + d), quaternion_conjugate(base))
                )
                / eps
            )
        assert_allclose(left_jacobian(v), num, atol=2e-6)
        assert_allclose(left_jacobian_inverse(v) @ left_jacobian(v), np.eye(3), atol=1e-10)


def test_check_quaternion_normalises_warns_and_rejects_zero():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = check_quaternion([1.0 + 1e-8, 0.0, 0.0, 0.0], "q")  # within 1e-6: silent
    assert_allclose(out, [1, 0, 0, 0], atol=1e-15)
    with pytest.warns(promp.PlausibilityWarning, match="`q` is not of unit norm"):
        out = check_quaternion([2.0, 0.0, 0.0, 0.0], "q")
    assert_allclose(out, [1, 0, 0, 0])
    with pytest.raises(ValueError, match="`q` contains a zero quaternion"):
        check_quaternion([0.0, 0.0, 0.0, 0.0], "q")
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 4\)"):
        check_quaternion([1.0, 0.0, 0.0], "q")
    with pytest.raises(ValueError, match="`q` must be finite"):
        check_quaternion([np.nan, 0.0, 0.0, 0.0], "q")


# --------------------------------------------------------------------------- planar arm
def _planar_loop(lengths, q):
    x = y = phi = 0.0
    for length, qi in zip(lengths, q, strict=True):
        phi += qi
        x += length * np.cos(phi)
        y += length * np.sin(phi)
    return np.array([x, y, 0.0]), phi


def _numeric_jacobian(kin, q, eps=1e-6):
    p0, q0 = kin.forward(q)
    jac = np.empty((6, q.shape[0]))
    for j in range(q.shape[0]):
        dq = np.zeros_like(q)
        dq[j] = eps
        p1, q1 = kin.forward(q + dq)
        jac[:3, j] = (p1 - p0) / eps
        jac[3:, j] = quaternion_log(quaternion_multiply(q1, quaternion_conjugate(q0))) / eps
    return jac


def test_planar_arm_forward_and_jacobian():
    arm = PlanarArm([1.0, 0.7, 0.4])
    rng = np.random.default_rng(4)
    qs = rng.uniform(-2, 2, (20, 3))
    pos, quat = arm.forward(qs)
    assert pos.shape == (20, 3) and quat.shape == (20, 4)
    for q, p, r in zip(qs, pos, quat, strict=True):
        ref, phi = _planar_loop(arm.lengths, q)
        assert_allclose(p, ref, atol=1e-14)
        assert_allclose(quaternion_log(r), [0, 0, np.angle(np.exp(1j * phi))], atol=1e-12)
    jac = arm.jacobian(qs)
    for q, j in zip(qs[:5], jac[:5], strict=True):
        assert_allclose(j, _numeric_jacobian(arm, q), atol=2e-6)
    assert arm.jacobian(qs.reshape(4, 5, 3)).shape == (4, 5, 6, 3)
    assert arm.n_dofs == 3 and arm.reach == pytest.approx(2.1)
    assert isinstance(arm, Kinematics)


def _numeric_position_hessian(kin, q, eps=1e-6):
    d = q.shape[-1]
    hess = np.zeros((3, d, d))
    for j in range(d):
        dq = np.zeros(d)
        dq[j] = eps
        hess[:, :, j] = (kin.jacobian(q + dq)[:3] - kin.jacobian(q - dq)[:3]) / (2 * eps)
    return hess


def test_planar_arm_position_hessian_against_finite_differences():
    arm = PlanarArm([1.0, 0.7, 0.4])
    qs = np.random.default_rng(6).uniform(-2, 2, (5, 3))
    hess = arm.position_hessian(qs)
    assert hess.shape == (5, 3, 3, 3)
    for q, h in zip(qs, hess, strict=True):
        assert_allclose(h, _numeric_position_hessian(arm, q), atol=1e-8)
    assert arm.position_hessian(qs.reshape(5, 1, 3)).shape == (5, 1, 3, 3, 3)


def test_planar_arm_bad_input():
    with pytest.raises(ValueError, match="`lengths` must be > 0"):
        PlanarArm([1.0, 0.0])
    with pytest.raises(ValueError, match="`lengths` must be 1-dimensional"):
        PlanarArm([[1.0]])
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 2\)"):
        PlanarArm([1.0, 1.0]).forward([0.0, 0.0, 0.0])


# --------------------------------------------------------------------------- protocol
class _NoJacobian:
    def forward(self, q):
        return np.zeros(3), np.array([1.0, 0, 0, 0])


class _BadShapes:
    def forward(self, q):
        return np.zeros((len(q), 2)), np.tile([1.0, 0, 0, 0], (len(q), 1))

    def jacobian(self, q):
        return np.zeros((len(q), 6, 2))


class _ZeroQuaternion:
    def forward(self, q):
        return np.zeros((len(q), 3)), np.zeros((len(q), 4))

    def jacobian(self, q):
        return np.zeros((len(q), 6, 2))


def test_check_kinematics_and_evaluate_errors():
    with pytest.raises(TypeError, match="Kinematics protocol.*no callable jacobian"):
        check_kinematics(_NoJacobian())
    with pytest.raises(TypeError, match="no callable forward or jacobian"):
        check_kinematics(object())
    with pytest.raises(ValueError, match=r"position` must have shape \(1, 3\)"):
        evaluate(_BadShapes(), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="zero quaternion"):
        evaluate(_ZeroQuaternion(), np.zeros((1, 2)))


# --------------------------------------------------------------------------- MuJoCo
def test_mujoco_kinematics_matches_mujoco_and_finite_differences():
    mujoco = pytest.importorskip("mujoco")
    from promp.sim import MujocoKinematics, load_arm_model

    model = load_arm_model()
    kin = MujocoKinematics(model, "ee")
    assert kin.n_dofs == 7 and kin.site == "ee" and isinstance(kin, Kinematics)
    rng = np.random.default_rng(5)
    qs = rng.uniform(-1.5, 1.5, (6, 7))
    pos, quat = kin.forward(qs)
    data = mujoco.MjData(model)
    for q, p, r in zip(qs, pos, quat, strict=True):  # an independent mj_forward per posture
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        assert_allclose(p, data.site("ee").xpos, atol=1e-14)
        assert_allclose(_scipy(r).as_matrix(), data.site("ee").xmat.reshape(3, 3), atol=1e-12)
    jac = kin.jacobian(qs)
    for q, j in zip(qs[:3], jac[:3], strict=True):
        assert_allclose(j, _numeric_jacobian(kin, q), atol=3e-6)
    assert kin.forward(qs.reshape(2, 3, 7))[0].shape == (2, 3, 3)
    hess = kin.position_hessian(qs)
    assert hess.shape == (6, 3, 7, 7)
    for q, h in zip(qs, hess, strict=True):
        assert_allclose(h, _numeric_position_hessian(kin, q), atol=1e-8)
    assert kin.position_hessian(qs[0]).shape == (3, 7, 7)


def test_mujoco_kinematics_bad_input():
    pytest.importorskip("mujoco")
    from promp.sim import MujocoKinematics, load_arm_model

    model = load_arm_model()
    with pytest.raises(ValueError, match="`site`: the model has no site 'hand'"):
        MujocoKinematics(model, "hand")
    with pytest.raises(TypeError, match="`model` must be a mujoco.MjModel"):
        MujocoKinematics("arm7.xml", "ee")
    with pytest.raises(TypeError, match="`site` must be a site name"):
        MujocoKinematics(model, 0)
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 7\)"):
        MujocoKinematics(model, "ee").jacobian(np.zeros(6))


_BRANCHED = """
<mujoco>
  <worldbody>
    <body name="other">
      <joint name="o1" type="hinge" axis="0 0 1"/>
      <geom size="0.05" pos="0.3 0 0"/>
      <body pos="0.3 0 0"><joint name="o2" type="slide" axis="1 0 0"/><geom size="0.05"/></body>
    </body>
    <body name="arm" pos="0 0.2 0">
      <joint name="a1" type="hinge" axis="0 0 1"/>
      <geom size="0.05" pos="0.4 0 0"/>
      <body pos="0.4 0 0">
        <joint name="a2" type="slide" axis="0 1 0"/>
        <joint name="a3" type="hinge" axis="0 1 0"/>
        <geom size="0.05" pos="0.3 0 0"/>
        <site name="tip" pos="0.3 0 0.1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_mujoco_position_hessian_of_a_branched_model():
    # joints of another branch numbered before the site's chain move nothing of it (a hinge
    # there must not enter the Hessian), and slides on the chain bend nothing
    mujoco = pytest.importorskip("mujoco")
    from promp.sim import MujocoKinematics

    kin = MujocoKinematics(mujoco.MjModel.from_xml_string(_BRANCHED), "tip")
    qs = np.random.default_rng(5).uniform(-1.0, 1.0, (4, 5))
    hess = kin.position_hessian(qs)
    for q, h in zip(qs, hess, strict=True):
        assert_allclose(h, _numeric_position_hessian(kin, q), atol=1e-8)
        assert np.all(h[:, :2, :] == 0.0) and np.all(h[:, :, :2] == 0.0)
