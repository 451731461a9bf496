"""Kinematic rigid-body agents: the pose G_i in SE(3) driven by a body twist.

Two forms of ``dG/dt = G xi^`` (docs/conventions.md, "Twists"):

- :class:`KinematicAgent` integrates it in continuous time with a quaternion state;
- :class:`SampledKinematicAgent` propagates it exactly over sample periods with a held twist,
  ``G <- G exp(xi h)``, as the paper does for its sampled-measurement experiments ("The input
  is constant between sample points. Thus, we can solve the system exactly between those
  points").
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from .. import lie
from .._checks import check_nonnegative, check_poses, check_positive, check_shape
from ..layout import POSE_SIZE, pack_poses, unpack_poses

__all__ = ["KinematicAgent", "SampledKinematicAgent"]

_TWIST_SIZE = 6


def _check_single_pose(value, name: str) -> np.ndarray:
    """A single ``(4, 4)`` element of SE(3), as float64."""
    G = check_poses(value, name)
    check_shape(G, (4, 4), name)
    return G


class KinematicAgent(LeafSystem):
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

    with ``(x)`` the Hamilton product. The second term of ``dq/dt`` is Baumgarte-type constraint
    stabilisation: it vanishes on the unit sphere, is orthogonal to the (tangent) first term,
    and makes ``|q|^2 = 1`` an exponentially attracting invariant set,
    ``d(|q|^2 - 1)/dt = -2 lambda |q|^2 (|q|^2 - 1)``, so integration errors in the norm are
    damped with rate ``2 lambda`` instead of accumulating (``lambda = norm_stabilization``,
    1/s, default 1).

    Why the rotation stays orthogonal: the state carries a quaternion, not a matrix, so no
    integration error can make ``R`` non-orthogonal; it can only change ``|q|`` (damped, see
    above) or move ``q`` along the sphere (an attitude error of the size of the integrator's
    tolerance). The output uses ``q / |q|``, whose rotation matrix is orthogonal to rounding
    error (``|R^T R - I| ~ 1e-16``) regardless of the integrator, time horizon or accuracy; the
    test suite checks ``< 1e-9`` after 1000 s under a persistent non-trivial twist.

    Args:
        initial_pose: ``(4, 4)`` element of SE(3), the default (model) pose ``G_i(0)``;
            None for the identity.
        norm_stabilization: ``lambda`` (1/s), a non-negative rate; 0 disables the term.
    """

    def __init__(self, *, initial_pose=None, norm_stabilization: float = 1.0):
        super().__init__()
        G0 = np.eye(4) if initial_pose is None else _check_single_pose(initial_pose, "initial_pose")
        self._lambda = check_nonnegative(norm_stabilization, "norm_stabilization")
        self.DeclareContinuousState(BasicVector(self._pose_to_state(G0)))
        self._twist_port = self.DeclareVectorInputPort(name="twist", size=_TWIST_SIZE)
        self._pose_port = self.DeclareVectorOutputPort(
            name="pose",
            size=POSE_SIZE,
            calc=self._CalcPose,
            prerequisites_of_calc={self.xc_ticket()},
        )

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
        context.SetContinuousState(self._pose_to_state(G))

    def GetPose(self, context) -> np.ndarray:
        """The pose ``G (4, 4)`` in this system's ``context`` (rotation from ``q / |q|``)."""
        x = context.get_continuous_state_vector().CopyToVector()
        return lie.make_pose(lie.quaternion_to_rotation(x[:4]), x[4:])

    def _CalcPose(self, context, output) -> None:
        x = context.get_continuous_state_vector().CopyToVector()
        R = lie.quaternion_to_rotation(x[:4])
        output.SetFromVector(np.concatenate([R.ravel(), x[4:]]))

    def DoCalcTimeDerivatives(self, context, derivatives) -> None:
        x = context.get_continuous_state_vector().CopyToVector()
        xi = self._twist_port.Eval(context)
        q = x[:4]
        omega, v = xi[:3], xi[3:]
        q_dot = 0.5 * lie.quaternion_multiply(q, np.array([0.0, omega[0], omega[1], omega[2]]))
        q_dot += self._lambda * (1.0 - q @ q) * q
        T_dot = lie.quaternion_to_rotation(q) @ v
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([q_dot, T_dot]))


class SampledKinematicAgent(LeafSystem):
    """A rigid body propagated exactly over sample periods with a held body twist.

    .. pydrake_system::

        name: SampledKinematicAgent
        input_ports:
        - twist
        output_ports:
        - pose

    - ``twist`` (6): the body twist ``xi = [omega; v]`` (body frame, rad/s, m/s); it is read
      only at the sample times ``t_k = offset + k h`` and held over ``[t_k, t_k + h)``.
    - ``pose`` (12): ``G_i`` packed as ``[R.ravel(), T]``; the discrete state itself (no direct
      feedthrough).

    State (discrete, 12): the packed pose. The periodic discrete update at ``t_k`` is ::

        G[k + 1] = G[k] se3_exp(xi(t_k) h)

    the exact solution of ``dG/dt = G xi^`` for a twist held constant over the period ``h``.
    Drake's discrete-time semantics apply: ``G[k]`` is the value at ``t_k`` (a log sample taken
    at ``t_k`` shows it), the update at ``t_k`` reads the pre-update context (all agents and
    controllers see ``G[k]``), and after it the output shows ``G[k + 1]`` until the next
    sample. Before the first sample (``t < offset``) the agent stays at ``initial_pose``.

    The rotation block is projected back onto SO(3) (SVD polar factor,
    :func:`drake_consensus.lie.project_to_rotation`) at every update: this changes it by
    rounding error only, but keeps the orthogonality error from accumulating over millions of
    samples.

    Feed ``twist`` from a controller that reads the poses without a sample-and-hold of the same
    period in between: a ``ZeroOrderHold`` or :class:`NoisyPoseSampler` updated at the same
    instants is read before its own update, which would add one sample of delay.

    Args:
        period: the sample period ``h`` > 0 (s).
        initial_pose: ``(4, 4)`` element of SE(3), the default (model) pose ``G[0]``; None for
            the identity.
        offset: the first sample time (s), >= 0.
    """

    def __init__(self, *, period: float, initial_pose=None, offset: float = 0.0):
        super().__init__()
        self._period = check_positive(period, "period")
        offset = check_nonnegative(offset, "offset")
        G0 = np.eye(4) if initial_pose is None else _check_single_pose(initial_pose, "initial_pose")
        self._state_index = self.DeclareDiscreteState(pack_poses(G0))
        self._twist_port = self.DeclareVectorInputPort(name="twist", size=_TWIST_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._period, offset_sec=offset, update=self._Propagate
        )
        self._pose_port = self.DeclareStateOutputPort("pose", self._state_index)

    @property
    def period(self) -> float:
        """The sample period ``h`` (s)."""
        return self._period

    def get_twist_input_port(self):
        """The ``twist`` input port (6)."""
        return self._twist_port

    def get_pose_output_port(self):
        """The ``pose`` output port (12)."""
        return self._pose_port

    def SetPose(self, context, G) -> None:
        """Set the discrete state in this system's ``context`` to the pose ``G (4, 4)``."""
        G = _check_single_pose(G, "G")
        context.SetDiscreteState(int(self._state_index), pack_poses(G))

    def GetPose(self, context) -> np.ndarray:
        """The pose ``G (4, 4)`` held in this system's ``context``."""
        return unpack_poses(context.get_discrete_state(self._state_index).value(), 1)[0]

    def _Propagate(self, context, discrete_state) -> None:
        G = unpack_poses(context.get_discrete_state(self._state_index).value(), 1)[0]
        xi = self._twist_port.Eval(context)
        G_next = G @ lie.se3_exp(xi * self._period)
        G_next[:3, :3] = lie.project_to_rotation(G_next[:3, :3])
        discrete_state.set_value(int(self._state_index), pack_poses(G_next))
