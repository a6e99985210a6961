"""Forward kinematics of an MJCF model's site: :class:`promp.Kinematics` through MuJoCo.

``mj_kinematics`` gives the site's position and orientation, ``mj_comPos`` then ``mj_jacSite``
its Jacobian (the linear rows over the world-frame angular rows). MuJoCo evaluates one posture
at a time, so a batch is a loop over postures on a private ``MjData``.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from promp._validation import all_finite, check_array
from promp.sim._mujoco import import_mujoco

if TYPE_CHECKING:
    import mujoco

FloatArray = NDArray[np.float64]

__all__ = ["MujocoKinematics"]

_EPS = np.zeros((3, 3, 3))  # _EPS[j, i, k] = eps_ijk
_EPS[[2, 0, 1], [1, 2, 0], [0, 1, 2]] = 1.0
_EPS[[1, 2, 0], [2, 0, 1], [0, 1, 2]] = -1.0
_CROSS = _EPS.reshape(3, 9)  # z @ _CROSS is the matrix [z]_x of z x . (row-major, 3 x 3)


class MujocoKinematics:
    """The :class:`promp.Kinematics` protocol for a site of any MuJoCo model.

    Implements ``forward(q) -> (position, quaternion)`` and ``jacobian(q) -> (6, n_dofs)`` for
    the site named ``site`` (quaternions ``[w, x, y, z]``, MuJoCo's order), vectorised over a
    batch of postures. A plain class because it owns MuJoCo state (a private copy of the model
    and an ``MjData``); not thread-safe.

    Parameters
    ----------
    model : mujoco.MjModel
        A model with only hinge and slide joints (``nq == nv``); it is copied.
    site : str
        Name of the site (e.g. ``"ee"`` of the package's 7-DoF arm).

    Raises
    ------
    ImportError
        If MuJoCo is not installed.
    TypeError
        If ``model`` is not a ``mujoco.MjModel`` or ``site`` not a string.
    ValueError
        If the model has ball or free joints, or has no site named ``site``.

    Examples
    --------
    >>> import numpy as np
    >>> from promp.sim import MujocoKinematics, load_arm_model
    >>> kin = MujocoKinematics(load_arm_model(), "ee")
    >>> pos, quat = kin.forward(np.zeros(7))
    >>> np.round(pos, 12), quat
    (array([0.  , 0.  , 1.13]), array([1., 0., 0., 0.]))
    >>> kin.jacobian(np.zeros((5, 7))).shape
    (5, 6, 7)
    """

    def __init__(self, model: mujoco.MjModel, site: str) -> None:
        mj = import_mujoco()
        if not isinstance(model, mj.MjModel):
            raise TypeError(f"`model` must be a mujoco.MjModel, got {type(model).__name__}")
        if not isinstance(site, str):
            raise TypeError(f"`site` must be a site name (str), got {type(site).__name__}")
        if model.nq != model.nv:
            raise ValueError(
                "`model` must have only hinge and slide joints (nq == nv), "
                f"got nq={model.nq}, nv={model.nv}"
            )
        sid = mj.mj_name2id(model, mj.mjtObj.mjOBJ_SITE, site)
        if sid < 0:
            names = [mj.mj_id2name(model, mj.mjtObj.mjOBJ_SITE, i) for i in range(model.nsite)]
            raise ValueError(f"`site`: the model has no site {site!r}; its sites: {names}")
        self._mj: Any = mj
        self._model = copy.copy(model)
        self._data = mj.MjData(self._model)
        self._site = site
        self._sid = int(sid)
        self._n_dofs = int(model.nv)
        # For the position Hessian: the joints on the site's chain (their bodies are the site
        # body's ancestors; MuJoCo numbers parents first and a body's joints in the order it
        # applies them, so of two such joints the lower id moves the other), hinge or slide.
        chain, body = set(), int(model.site_bodyid[sid])
        while body > 0:
            chain.add(body)
            body = int(model.body_parentid[body])
        self._chain = np.array([int(model.jnt_bodyid[j]) in chain for j in range(model.njnt)])
        self._hinge = np.asarray(model.jnt_type) == mj.mjtJoint.mjJNT_HINGE
        ids = np.arange(model.njnt)  # one DoF per joint (hinges and slides): joint j is DoF j
        # a hinge on the chain moves the chain joints after it; a joint of another branch
        # moves nothing of the site (its Jacobian column is zero, but its axis is not)
        self._moves = (self._hinge & self._chain)[:, None] & (ids[:, None] <= ids[None, :])
        self._off_diagonal = ids[:, None] != ids[None, :]
        self._upper = ids[:, None] <= ids[None, :]
        self._chain_hinges = bool((self._hinge & self._chain).all())  # the columns: levers
        # views of the MjData buffers the sweep reads and writes (fixed for its lifetime): one
        # attribute lookup each here instead of one per posture
        d = self._data
        self._qpos, self._site_xpos, self._site_xmat = d.qpos, d.site_xpos[sid], d.site_xmat[sid]
        self._xaxis = d.xaxis

    @property
    def n_dofs(self) -> int:
        """Number of joints (``model.nv``)."""
        return self._n_dofs

    @property
    def site(self) -> str:
        """The site's name."""
        return self._site

    def _q(self, q: ArrayLike) -> FloatArray:
        if isinstance(q, np.ndarray) and q.dtype == np.float64:  # the hot path: cheap checks
            a = q
            if not all_finite(a):
                a = check_array(q, "q")  # raises, naming the bad values
        else:
            a = check_array(q, "q")
        if a.ndim < 1 or a.shape[-1] != self._n_dofs:
            raise ValueError(f"`q` must have shape (..., {self._n_dofs}), got {a.shape}")
        return a

    def forward(self, q: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Site position and orientation at joint positions ``q``.

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint positions (``qpos``).

        Returns
        -------
        position : ndarray, shape (..., 3)
            ``site_xpos`` (world frame).
        quaternion : ndarray, shape (..., 4)
            The site's orientation ``[w, x, y, z]``, sign chosen with ``w >= 0``.
        """
        a = self._q(q)
        pos, quat, _ = self._sweep(a, "pose")
        return pos.reshape(a.shape[:-1] + (3,)), quat.reshape(a.shape[:-1] + (4,))

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """Site Jacobian at joint positions ``q``.

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint positions (``qpos``).

        Returns
        -------
        ndarray, shape (..., 6, n_dofs)
            ``mj_jacSite``: the linear rows (``jacp``) over the world-frame angular rows
            (``jacr``).
        """
        a = self._q(q)
        jac = self._sweep(a, "jacobian")[2]
        return jac.reshape(a.shape[:-1] + (6, self._n_dofs))

    def forward_and_jacobian(self, q: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`forward` and :meth:`jacobian` in one pass (one ``mj_kinematics`` per posture).

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint positions (``qpos``).

        Returns
        -------
        tuple of ndarray
            ``(position (..., 3), quaternion (..., 4))`` as :meth:`forward` returns them, and
            the Jacobian ``(..., 6, n_dofs)`` of :meth:`jacobian`.
        """
        a = self._q(q)
        pos, quat, jac = self._sweep(a, "both")
        lead = a.shape[:-1]
        return pos.reshape(lead + (3,)), quat.reshape(lead + (4,)), jac.reshape(lead + (6, -1))

    def position_hessian(self, q: ArrayLike) -> FloatArray:
        """Second derivatives of the site position at joint positions ``q``.

        Closed form from the joint axes ``z`` (``mj_kinematics``) and the position Jacobian
        ``J`` (``mj_jacSite``; its column of a hinge is ``z_j x (p - o_j)``, of a slide
        ``z_j``): of two joints on the site's chain, the lower-numbered ``a`` moves the other
        ``b``, so ``d^2 p / dq_a dq_b = z_a x J_b`` for a hinge ``a`` and 0 for a slide.

        Parameters
        ----------
        q : array_like, shape (..., n_dofs)
            Joint positions (``qpos``).

        Returns
        -------
        ndarray, shape (..., 3, n_dofs, n_dofs)
            Entry ``[..., k, i, j]`` is ``d^2 p_k / dq_i dq_j``.
        """
        a = self._q(q)
        axis, jacp = self._sweep(a, "axes")  # (n, D, 3), (n, 3, D): one DoF per joint
        n, nj = axis.shape[:2]
        # skew[n, a] @ v = z_a x v: the axes' cross-product matrices, one product for all
        skew = (axis.reshape(n * nj, 3) @ _CROSS).reshape(n, nj * 3, 3)
        # z_a x J_b for every pair, kept where a moves b (a hinge, a <= b), then symmetric
        pair = np.swapaxes((skew @ jacp).reshape(n, nj, 3, nj), 1, 2)  # (n, 3, a, b)
        if self._chain_hinges:  # every a <= b moves b: the upper triangle, mirrored
            hess = np.where(self._upper, pair, np.swapaxes(pair, 2, 3))
        else:
            pair = pair * self._moves
            hess = pair + np.swapaxes(pair, 2, 3) * self._off_diagonal
        return hess.reshape(a.shape[:-1] + (3, self._n_dofs, self._n_dofs))

    def _sweep(self, a: FloatArray, what: str) -> tuple[FloatArray, ...]:
        """One ``mj_kinematics`` per posture of ``a (..., n_dofs)`` (MuJoCo is sequential),
        reading ``what``: ``"pose"``, ``"jacobian"`` or ``"both"`` (positions, quaternions with
        ``w >= 0``, Jacobians; the unread ones left empty) or ``"axes"`` (joint axes ``(n, D,
        3)`` and position Jacobians ``(n, 3, D)``), flat over the batch."""
        flat = a.reshape(-1, self._n_dofs)
        n, nj = flat.shape[0], self._chain.shape[0]
        mj, m, d, sid = self._mj, self._model, self._data, self._sid
        kinematics, com_pos, jac_site, mat2quat = (
            mj.mj_kinematics,
            mj.mj_comPos,
            mj.mj_jacSite,
            mj.mju_mat2Quat,
        )
        qpos, site_xpos, site_xmat = self._qpos, self._site_xpos, self._site_xmat
        if what == "axes":
            axis, jacp = np.empty((n, nj, 3)), np.empty((n, 3, self._n_dofs))
            for i in range(n):
                qpos[:] = flat[i]
                kinematics(m, d)
                axis[i] = self._xaxis
                com_pos(m, d)
                jac_site(m, d, jacp[i], None, sid)
            return axis, jacp
        pose, jacobian = what in ("pose", "both"), what in ("jacobian", "both")
        pos, quat, jac = np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 6, self._n_dofs))
        for i in range(n):
            qpos[:] = flat[i]
            kinematics(m, d)
            if pose:
                pos[i] = site_xpos
                qi = quat[i]
                mat2quat(qi, site_xmat)
                if qi[0] < 0.0:  # (a scalar test per posture: less than one masked pass)
                    np.negative(qi, out=qi)
            if jacobian:
                com_pos(m, d)
                jac_site(m, d, jac[i, :3], jac[i, 3:], sid)
        return pos, quat, jac

    def __repr__(self) -> str:
        return f"MujocoKinematics(site={self._site!r}, n_dofs={self._n_dofs})"
