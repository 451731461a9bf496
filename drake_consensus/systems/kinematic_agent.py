"""Kinematic rigid-body agents: the pose G_i in SE(3) driven by a body twist.

Two forms of ``dG/dt = G xi^`` (docs/conventions.md, "Twists"):

- :class:`KinematicAgent` integrates it in continuous time with a quaternion state;
- :class:`SampledKinematicAgent` holds the twist of each sample instant and moves exactly with
  it, ``G(t) = G[k] exp(xi_k (t - t_k))``, ``G[k + 1] = G[k] exp(xi_k h)``, as the paper does
  for its sampled-measurement experiments ("The input is constant between sample points.
  Thus, we can solve the system exactly between those points"); the sampled poses are
  :func:`sampled_kinematic_poses`. It and the swarm form's ``SampledKinematicSwarm`` are one
  implementation, :class:`SampledKinematics`, with their own port names.

The quaternion kinematics live here once, batched over agents, and are shared with the
vectorized form (:class:`~drake_consensus.systems.swarm.KinematicSwarm`):
:func:`poses_from_kinematic_state` and :func:`kinematic_state_derivative`. Both are written
with elementwise operations only (no BLAS products, whose rounding depends on the batch size),
so row ``i`` of a batch of ``n`` agents is bit for bit the result for agent ``i`` alone: the
per-agent and the swarm diagrams integrate the same ODE to the last bit.

:class:`KinematicAgent` is a ``pydrake.systems.scalar_conversion.TemplateSystem``
(``KinematicAgent_[T]`` for ``T`` in float and AutoDiffXd; ``KinematicAgent`` is
``KinematicAgent_[None]``, the float system), so ``ToAutoDiffXd()`` and Drake's ``Linearize``
work on diagrams of it: the two functions above also run on object (AutoDiffXd) arrays.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, BasicVector_, LeafSystem, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .. import lie
from .._checks import check_nonnegative, check_poses, check_positive, check_shape
from ..instants import INSTANT_TOLERANCE, instant_index, instant_time
from ..layout import POSE_SIZE, TWIST_SIZE, pack_poses, unpack_poses
from ..scalars import OBJECT_DTYPE, value_array
from .scalar_types import SCALAR_TYPES

__all__ = [
    "STATE_SIZE",
    "KinematicAgent",
    "KinematicAgent_",
    "SampledKinematicAgent",
    "SampledKinematics",
    "instant_poses",
    "kinematic_state_derivative",
    "poses_from_kinematic_state",
    "sampled_kinematic_poses",
]

STATE_SIZE = 7
"""Continuous states per agent: ``[q_wxyz (4), T (3)]``."""


# -- the quaternion kinematics (numpy, batched over agents) ----------------------------------


def _quaternion_tables():
    """Gather tables of the two bilinear maps of the kinematics (``w, x, y, z = 0, 1, 2, 3``).

    Rotation: ``|q|^2 R(q / |q|)`` entry ``e`` (row-major; ``e = 9`` is ``|q|^2`` itself) is
    ``(t_0 + t_1) + (t_2 + t_3)`` with the products ``t_k = sign q_j q_l`` at column
    ``10 k + e`` of ``q.take(ROT_J) * q.take(ROT_L) * ROT_SIGN``.
    Hamilton product: ``1/2 q (x) [0, omega]`` row ``k`` is ``(t_0 + t_1) + t_2`` with
    ``t_m = sign q_j omega_l / 2`` at column ``4 m + k`` of
    ``q.take(DQ_J) * omega.take(DQ_L) * DQ_SIGN``.
    """
    w, x, y, z = range(4)
    # e: ((j, l), (j, l), sign, (j, l), (j, l)): |q|^2 R_e = (q_j q_l + q_j q_l) + sign (... + ...)
    rot_terms = [
        ((w, w), (x, x), -1, (y, y), (z, z)),  # R00 = ww + xx - yy - zz
        ((x, y), (y, x), -1, (w, z), (z, w)),  # R01 = 2 (xy - wz)
        ((x, z), (z, x), +1, (w, y), (y, w)),  # R02 = 2 (xz + wy)
        ((x, y), (y, x), +1, (w, z), (z, w)),  # R10 = 2 (xy + wz)
        ((w, w), (y, y), -1, (x, x), (z, z)),  # R11 = ww - xx + yy - zz
        ((y, z), (z, y), -1, (w, x), (x, w)),  # R12 = 2 (yz - wx)
        ((x, z), (z, x), -1, (w, y), (y, w)),  # R20 = 2 (xz - wy)
        ((y, z), (z, y), +1, (w, x), (x, w)),  # R21 = 2 (yz + wx)
        ((w, w), (z, z), -1, (x, x), (y, y)),  # R22 = ww - xx - yy + zz
        ((w, w), (x, x), +1, (y, y), (z, z)),  # |q|^2 = (ww + xx) + (yy + zz)
    ]
    slots = (0, 1, 3, 4)  # the four (j, l) pairs of a row of rot_terms
    rot_j = np.array([[t[k][0] for t in rot_terms] for k in slots]).ravel()
    rot_l = np.array([[t[k][1] for t in rot_terms] for k in slots]).ravel()
    signs = [t[2] for t in rot_terms]
    rot_sign = np.array([[1.0] * 10, [1.0] * 10, signs, signs]).ravel()
    # q (x) [0, o] = [-x o0 - y o1 - z o2, w o0 + y o2 - z o1, w o1 + z o0 - x o2,
    #                 w o2 + x o1 - y o0]; per row k three terms (sign, j, l)
    hamilton = [
        [(-1, x, 0), (-1, y, 1), (-1, z, 2)],
        [(1, w, 0), (1, y, 2), (-1, z, 1)],
        [(1, w, 1), (1, z, 0), (-1, x, 2)],
        [(1, w, 2), (1, x, 1), (-1, y, 0)],
    ]
    dq_j = np.array([[hamilton[k][m][1] for k in range(4)] for m in range(3)]).ravel()
    dq_l = np.array([[hamilton[k][m][2] for k in range(4)] for m in range(3)]).ravel()
    dq_sign = 0.5 * np.array([[hamilton[k][m][0] for k in range(4)] for m in range(3)]).ravel()
    tables = (rot_j, rot_l, rot_sign, dq_j, dq_l, dq_sign)
    for table in tables:
        table.flags.writeable = False
    return tables


_ROT_J, _ROT_L, _ROT_SIGN, _DQ_J, _DQ_L, _DQ_SIGN = _quaternion_tables()
_V_OF_ENTRY = np.array([3, 4, 5] * 3)
"""Twist column ``3 + l`` of ``v_l`` for the row-major entries ``R_kl`` (``dT/dt = R v``)."""
_V_OF_ENTRY.flags.writeable = False


def poses_from_kinematic_state(x: np.ndarray) -> np.ndarray:
    """The ``(n, 12)`` pose rows ``[R(q/|q|).ravel(), T]`` of kinematic states ``x (n, 7)``.

    The homogeneous quaternion-to-rotation map ``R(q / |q|) = (quadratic form of q) / |q|^2``;
    equal to ``lie.quaternion_to_rotation`` to rounding. Unchecked fast path (a zero quaternion
    gives NaN); row ``i`` does not depend on the other rows, bit for bit. ``x`` may be an object
    (AutoDiffXd) array.
    """
    q = x[:, :4]
    n = q.shape[0]
    t = q.take(_ROT_J, axis=1)
    t *= q.take(_ROT_L, axis=1)
    t *= _ROT_SIGN
    s = t[:, 0:10] + t[:, 10:20]
    s += t[:, 20:30] + t[:, 30:40]
    out = np.empty((n, POSE_SIZE), dtype=object if x.dtype is OBJECT_DTYPE else float)
    np.divide(s[:, :9], s[:, 9:], out=out[:, :9])
    out[:, 9:] = x[:, 4:]
    return out


def kinematic_state_derivative(
    x: np.ndarray, xi: np.ndarray, norm_stabilization: float = 1.0, poses: np.ndarray | None = None
) -> np.ndarray:
    """``dx/dt (n, 7)`` of kinematic states ``x = [q_wxyz, T] (n, 7)`` under twists ``xi (n, 6)``.

    The equations of :class:`KinematicAgent` (and of ``KinematicSwarm``), batched over agents::

        dq/dt = 1/2 q (x) [0, omega] + lambda (1 - |q|^2) q
        dT/dt = R(q / |q|) v

    (Hamilton product; the second term, ``lambda = norm_stabilization``, makes ``|q| = 1``
    attracting without changing ``R(q/|q|)``): ``dG/dt = G xi^`` of docs/conventions.md.
    ``poses`` may pass the ``(n, 12)`` rows of :func:`poses_from_kinematic_state` of ``x`` if
    they are at hand (the systems pass their cached pose output). Unchecked fast path; row ``i``
    does not depend on the other rows, bit for bit. The arrays may be object (AutoDiffXd)
    arrays.
    """
    q = x[:, :4]
    n = q.shape[0]
    if poses is None:
        poses = poses_from_kinematic_state(x)
    ad = x.dtype is OBJECT_DTYPE or xi.dtype is OBJECT_DTYPE or poses.dtype is OBJECT_DTYPE
    out = np.empty((n, STATE_SIZE), dtype=object if ad else float)
    t = q.take(_DQ_J, axis=1)
    t *= xi.take(_DQ_L, axis=1)
    t *= _DQ_SIGN
    q_dot = out[:, :4]
    np.add(t[:, 0:4], t[:, 4:8], out=q_dot)
    q_dot += t[:, 8:12]
    if norm_stabilization != 0.0:
        qq = q * q
        norm2 = (qq[:, 0] + qq[:, 1]) + (qq[:, 2] + qq[:, 3])
        q_dot += (norm_stabilization * (1.0 - norm2))[:, None] * q
    Rv = poses[:, :9] * xi.take(_V_OF_ENTRY, axis=1)  # R_kl v_l, row-major in (k, l)
    T_dot = out[:, 4:]
    np.add(Rv[:, 0::3], Rv[:, 1::3], out=T_dot)
    T_dot += Rv[:, 2::3]
    return out


def instant_poses(G: np.ndarray, xi: np.ndarray, held: int, k: int, period: float) -> np.ndarray:
    """The poses ``G[k] (n, 4, 4)`` at sample ``k`` of agents at ``G = G[held]`` holding ``xi``.

    ``G[j + 1] = G[j] se3_exp(xi h)`` with the rotation blocks projected onto SO(3) (SVD
    polar factor), ``k - held`` times (once in a simulation: every sample latches a new
    twist); ``G`` itself when ``k <= held`` or nothing is held (``held < 0``). Batched over
    agents with per-agent operations only, so row ``i`` is bit for bit agent ``i`` alone.
    """
    P = np.array(G, dtype=float, copy=True)
    if held < 0:
        return P
    for _ in range(k - held):
        P = P @ lie.se3_exp(xi * period)
        P[:, :3, :3] = lie.project_to_rotation(P[:, :3, :3])
    return P


def sampled_kinematic_poses(
    G: np.ndarray, xi: np.ndarray, held: int, t: float, period: float, offset: float = 0.0
) -> np.ndarray:
    """Poses ``(n, 4, 4)`` at time ``t`` [s] of sampled kinematic agents (exact solution).

    The agents were at ``G (n, 4, 4)`` at sample ``held`` (time ``offset + held period``) and
    hold the body twists ``xi (n, 6)`` since: with ``k`` the instant in force at ``t``
    (:func:`drake_consensus.instants.instant_index`, right-continuous, tolerant) the pose is
    ``G[k] se3_exp(xi (t - t_k))`` with ``G[k]`` of :func:`instant_poses`, exactly ``G[k]`` at
    the instant itself. ``held < 0`` (nothing held yet) or ``t`` before sample ``held``: ``G``.
    """
    if held < 0:
        return np.array(G, dtype=float, copy=True)
    k = instant_index(t, period, offset)
    if k < held:
        return np.array(G, dtype=float, copy=True)
    P = instant_poses(G, xi, held, k, period)
    s = t - instant_time(k, period, offset)
    if abs(s) > INSTANT_TOLERANCE * abs(t):
        P = P @ lie.se3_exp(xi * s)
    return P


def _check_single_pose(value, name: str) -> np.ndarray:
    """A single ``(4, 4)`` element of SE(3), as float64."""
    G = check_poses(value, name)
    check_shape(G, (4, 4), name)
    return G


@TemplateSystem.define("KinematicAgent_", T_list=SCALAR_TYPES)
def KinematicAgent_(T):
    """``KinematicAgent_[T]``: the kinematic agent for the scalar type ``T`` (Drake's
    ``TemplateSystem``; ``KinematicAgent`` is the float system ``KinematicAgent_[None]``)."""

    class Impl(LeafSystem_[T]):
        """A rigid body whose body twist is the input: ``dR/dt = R hat(omega)``, ``dT/dt = R v``.

        .. pydrake_system::

            name: KinematicAgent
            input_ports:
            - twist
            output_ports:
            - pose

        - ``twist`` (6): the body twist ``xi = [omega; v]`` of the agent, both expressed in its
          body frame F_i (rad/s, m/s).
        - ``pose`` (12): ``G_i = X_WBi`` packed as ``[R.ravel() (row-major), T]``
          (:func:`drake_consensus.layout.pack_poses`); it depends on the state only (no direct
          feedthrough), so controllers may close the loop around it.

        State (continuous, 7): ``[q_wxyz, T]``, the unit quaternion of ``R_i = R_WBi`` (Drake's
        ``Quaternion.wxyz()`` order) and the position ``T_i = p_WoBio_W`` (m). The dynamics are ::

            dq/dt = 1/2 q (x) [0, omega] + lambda (1 - |q|^2) q
            dT/dt = R(q / |q|) v

        with ``(x)`` the Hamilton product. The second term of ``dq/dt`` is Baumgarte-type
        constraint stabilisation: it vanishes on the unit sphere, is orthogonal to the (tangent)
        first term, and makes ``|q|^2 = 1`` an exponentially attracting invariant set,
        ``d(|q|^2 - 1)/dt = -2 lambda |q|^2 (|q|^2 - 1)``, so integration errors in the norm are
        damped with rate ``2 lambda`` instead of accumulating (``lambda = norm_stabilization``,
        1/s, default 1).

        Why the rotation stays orthogonal: the state carries a quaternion, not a matrix, so no
        integration error can make ``R`` non-orthogonal; it can only change ``|q|`` (damped, see
        above) or move ``q`` along the sphere (an attitude error of the size of the integrator's
        tolerance). The output uses ``q / |q|``, whose rotation matrix is orthogonal to rounding
        error (``|R^T R - I| ~ 1e-16``) regardless of the integrator, time horizon or accuracy;
        the test suite checks ``< 1e-9`` after 1000 s under a persistent non-trivial twist.

        Scalar types: a ``TemplateSystem`` (``KinematicAgent_[T]``), so ``ToAutoDiffXd()`` and
        Drake's ``Linearize`` apply; the float system is ``KinematicAgent``.

        Args:
            initial_pose: ``(4, 4)`` element of SE(3), the default (model) pose ``G_i(0)``;
                None for the identity.
            norm_stabilization: ``lambda`` (1/s), a non-negative rate; 0 disables the term.
        """

        def _construct(self, *, initial_pose=None, norm_stabilization: float = 1.0, converter=None):
            LeafSystem_[T].__init__(self, converter)
            G0 = (
                np.eye(4)
                if initial_pose is None
                else _check_single_pose(initial_pose, "initial_pose")
            )
            self._lambda = check_nonnegative(norm_stabilization, "norm_stabilization")
            # The constructor's keywords (validated): a converted copy is constructed with them.
            self._arguments = dict(initial_pose=G0, norm_stabilization=self._lambda)
            x0 = Impl._pose_to_state(G0)
            self.DeclareContinuousState(BasicVector(x0) if T is float else BasicVector_[T](x0))
            self._twist_port = self.DeclareVectorInputPort(name="twist", size=TWIST_SIZE)
            self._pose_port = self.DeclareVectorOutputPort(
                name="pose",
                size=POSE_SIZE,
                calc=self._CalcPose,
                prerequisites_of_calc={self.xc_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, **other._arguments, converter=converter)

        def get_twist_input_port(self):
            """The ``twist`` input port (6)."""
            return self._twist_port

        def get_pose_output_port(self):
            """The ``pose`` output port (12)."""
            return self._pose_port

        @staticmethod
        def _pose_to_state(G: np.ndarray) -> np.ndarray:
            return np.concatenate([lie.rotation_to_quaternion(G[:3, :3]), G[:3, 3]])

        def SetPose(self, context, G) -> None:
            """Set the state in this system's ``context`` to the pose ``G (4, 4)`` in SE(3)."""
            G = _check_single_pose(G, "G")
            context.SetContinuousState(Impl._pose_to_state(G))

        def GetPose(self, context) -> np.ndarray:
            """The pose ``G (4, 4)`` in this system's ``context`` (rotation from ``q / |q|``).

            The value of the ``pose`` output, unpacked (its float values for AutoDiffXd).
            """
            return unpack_poses(value_array(self._pose_port.Eval(context)), 1)[0]

        def _CalcPose(self, context, output) -> None:
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(poses_from_kinematic_state(x.reshape(1, STATE_SIZE))[0])

        def DoCalcTimeDerivatives(self, context, derivatives) -> None:
            x = context.get_continuous_state_vector().CopyToVector().reshape(1, STATE_SIZE)
            xi = self._twist_port.Eval(context).reshape(1, TWIST_SIZE)
            # The pose output is cached in this context (the controllers have just read it).
            pose = self._pose_port.Eval(context).reshape(1, POSE_SIZE)
            x_dot = kinematic_state_derivative(x, xi, self._lambda, pose)
            derivatives.get_mutable_vector().SetFromVector(x_dot[0])

    return Impl


KinematicAgent = KinematicAgent_[None]
"""The float kinematic agent (``KinematicAgent_[float]``); see :func:`KinematicAgent_`."""
KinematicAgent.__doc__ = KinematicAgent_[float].__doc__


class SampledKinematics(LeafSystem):
    """Exact sampled-data kinematics of ``n`` agents, each holding the twist of each sample.

    The one implementation of :class:`SampledKinematicAgent` (``n = 1``, ports ``twist``,
    ``pose``, ``held_twist``) and ``swarm.SampledKinematicSwarm`` (all agents, ports
    ``twists``, ``poses``, ``held_twists``), so both forms compute the same rows bit for bit.

    Ports, in this order: input ``names[0]`` (6 n), the body twists ``[omega_i; v_i]`` (body
    frame, rad/s, m/s), read only at the sample instants ``t_k = offset + k h``; output
    ``names[1]`` (12 n), the poses ``G_i(t)`` packed as ``[R_i.ravel(), T_i]``, the exact
    solution :func:`sampled_kinematic_poses` (depends on state and time, not on the input);
    output ``names[2]`` (6 n), the twists held since the last sample (zero before it).

    State (discrete): group 0 the poses ``G_i[k]`` at the last sample (12 n), group 1 the held
    twists ``xi_i[k]`` (6 n), group 2 the index ``k`` of that sample (-1: none yet; then the
    poses are ``initial_poses`` for all t). The periodic update at ``t_k`` stores ``G_i[k]``
    (the output at ``t_k``) and latches the twist input at ``t_k``, with the rotation blocks
    projected onto SO(3) (:func:`instant_poses`).

    Args:
        period: the sample period ``h`` > 0 (s).
        initial_poses: ``(n, 4, 4)`` poses ``G_i[0]`` in SE(3), n >= 1 (checked by the caller).
        offset: the first sample time (s), >= 0.
        names: the names of the twist input, the pose output and the held-twist output.
    """

    def __init__(self, *, period: float, initial_poses: np.ndarray, offset: float, names):
        super().__init__()
        self._period = check_positive(period, "period")
        self._offset = check_nonnegative(offset, "offset")
        twist_name, pose_name, held_name = names
        self.num_agents = n = initial_poses.shape[0]
        self._pose_index = self.DeclareDiscreteState(pack_poses(initial_poses))
        self._twist_index = self.DeclareDiscreteState(TWIST_SIZE * n)
        self._sample_index = self.DeclareDiscreteState(BasicVector([-1.0]))
        self._twist_port = self.DeclareVectorInputPort(name=twist_name, size=TWIST_SIZE * n)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._period, offset_sec=self._offset, update=self._Latch
        )
        self._pose_port = self.DeclareVectorOutputPort(
            name=pose_name,
            size=POSE_SIZE * n,
            calc=self._CalcPoses,
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket()},
        )
        self._held_twist_port = self.DeclareStateOutputPort(held_name, self._twist_index)

    @property
    def period(self) -> float:
        """The sample period ``h`` (s)."""
        return self._period

    def SetPoses(self, context, poses) -> None:
        """Hold ``poses (n, 4, 4)`` (checked: SE(3)) in ``context`` until the next sample.

        Clears the held twists and the sample index: the next sample starts from ``poses``.
        """
        G = check_poses(poses, "poses")
        if G.shape != (self.num_agents, 4, 4):
            raise ValueError(
                f"poses must have shape ({self.num_agents}, 4, 4) for this system, got {G.shape}"
            )
        context.SetDiscreteState(int(self._pose_index), pack_poses(G))
        context.SetDiscreteState(int(self._twist_index), np.zeros(TWIST_SIZE * self.num_agents))
        context.SetDiscreteState(int(self._sample_index), [-1.0])

    def GetPoses(self, context) -> np.ndarray:
        """The poses ``(n, 4, 4)`` at the time of this system's ``context`` (the pose output)."""
        return unpack_poses(self._pose_port.Eval(context), self.num_agents)

    def _held(self, context):
        n = self.num_agents
        G = unpack_poses(context.get_discrete_state(self._pose_index).value(), n)
        xi = context.get_discrete_state(self._twist_index).value().reshape(n, TWIST_SIZE)
        k = round(float(context.get_discrete_state(self._sample_index).value()[0]))
        return G, xi, k

    def _CalcPoses(self, context, output) -> None:
        G, xi, k = self._held(context)
        t = context.get_time()
        output.SetFromVector(
            pack_poses(sampled_kinematic_poses(G, xi, k, t, self._period, self._offset))
        )

    def _Latch(self, context, discrete_state) -> None:
        G, xi, held = self._held(context)
        k = instant_index(context.get_time(), self._period, self._offset)
        if k <= held:
            return  # this instant's twists are held already (the state stays as it is)
        G_k = instant_poses(G, xi, held, k, self._period)
        discrete_state.set_value(int(self._pose_index), pack_poses(G_k))
        discrete_state.set_value(int(self._twist_index), self._twist_port.Eval(context))
        discrete_state.set_value(int(self._sample_index), [float(k)])


class SampledKinematicAgent(SampledKinematics):
    """A rigid body that holds the body twist of each sample instant and moves exactly with it.

    .. pydrake_system::

        name: SampledKinematicAgent
        input_ports:
        - twist
        output_ports:
        - pose
        - held_twist

    - ``twist`` (6): the body twist ``xi = [omega; v]`` (body frame, rad/s, m/s); it is read
      only at the sample instants ``t_k = offset + k h`` and held over ``[t_k, t_{k+1})``.
    - ``pose`` (12): ``G_i(t)`` packed as ``[R.ravel(), T]``, the exact solution of
      ``dG/dt = G xi^`` with the held twist (:func:`sampled_kinematic_poses`)::

          G(t) = G[k] se3_exp(xi_k (t - t_k))   on [t_k, t_{k+1}),
          G[k + 1] = G[k] se3_exp(xi_k h)       (the paper's "solve the system exactly")

      It depends on the state and on time, not on the input (no direct feedthrough), and is
      continuous in time: at an instant ``t_k`` (up to the instant tolerance of
      :mod:`drake_consensus.instants`) it is exactly ``G[k]``, whether or not this agent's
      own update at ``t_k`` has been handled yet, so every block that reads it at ``t_k``
      (a sampler at the instant's opening, a log sample, the update itself) sees ``G[k]``.
    - ``held_twist`` (6): the twist ``xi_k`` held since the last sample (zero before it).

    State (discrete): group 0 the pose ``G[k]`` at the last sample (12), group 1 the held
    twist ``xi_k`` (6), group 2 the index ``k`` of that sample (-1: none yet; then the pose is
    ``initial_pose`` for all t). The periodic discrete update at ``t_k`` stores ``G[k]`` (the
    output at ``t_k``) and latches ``xi_k``, the ``twist`` input at ``t_k``, i.e. the law at
    ``G(t_k)`` (measured by a sampler of the same instants, which samples at the opening of
    ``t_k``) over the graph ``A(t_k)``. The rotation block is projected back onto SO(3) (SVD
    polar factor, :func:`drake_consensus.lie.project_to_rotation`) at every sample: this
    changes it by rounding error only, but keeps the orthogonality error from accumulating
    over millions of samples.

    Args:
        period: the sample period ``h`` > 0 (s).
        initial_pose: ``(4, 4)`` element of SE(3), the default (model) pose ``G[0]``; None for
            the identity.
        offset: the first sample time (s), >= 0.
    """

    def __init__(self, *, period: float, initial_pose=None, offset: float = 0.0):
        G0 = np.eye(4) if initial_pose is None else _check_single_pose(initial_pose, "initial_pose")
        super().__init__(
            period=period,
            initial_poses=G0[None],
            offset=offset,
            names=("twist", "pose", "held_twist"),
        )

    def get_twist_input_port(self):
        """The ``twist`` input port (6)."""
        return self._twist_port

    def get_pose_output_port(self):
        """The ``pose`` output port (12)."""
        return self._pose_port

    def get_held_twist_output_port(self):
        """The ``held_twist`` output port (6)."""
        return self._held_twist_port

    def SetPose(self, context, G) -> None:
        """Hold the pose ``G (4, 4)`` in this system's ``context`` until the next sample.

        Clears the held twist and the sample index: the next sample starts from ``G``.
        """
        self.SetPoses(context, _check_single_pose(G, "G")[None])

    def GetPose(self, context) -> np.ndarray:
        """The pose ``G (4, 4)`` at the time of this system's ``context`` (the ``pose`` output)."""
        return self.GetPoses(context)[0]
