"""A rigid body in space driven by a body-frame wrench: the agent of the dynamic level (16)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from .._checks import as_float_array, check_nonnegative, check_poses, check_shape
from ..dynamic_laws import check_inertia, check_masses
from ..layout import POSE_SIZE, TWIST_SIZE, WRENCH_SIZE
from ..lie import cross, make_pose, rotation_to_quaternion
from ..scalars import empty_like_scalars, value_array
from .kinematic_agent import kinematic_state_derivative, poses_from_kinematic_state
from .scalar_types import SCALAR_TYPES

__all__ = ["RigidBodyAgent", "RigidBodyAgent_"]

_KINEMATIC = np.array([0, 1, 2, 3, 7, 8, 9])
"""Indices of ``[q_wxyz, T]`` in the 13-state (the kinematic agent's 7-state)."""
_VELOCITY = np.array([4, 5, 6, 10, 11, 12])
"""Indices of ``[omega; v]`` in the 13-state."""


@TemplateSystem.define("RigidBodyAgent_", T_list=SCALAR_TYPES)
def RigidBodyAgent_(T):
    """``RigidBodyAgent_[T]``: the rigid body (16) for the scalar type ``T``."""

    class Impl(LeafSystem_[T]):
        """Rigid body with the dynamics (16), continuous state ``[q_wxyz, omega_B, T_W, v_B]`` (13).

        .. pydrake_system::

            name: RigidBodyAgent
            input_ports:
            - wrench
            output_ports:
            - pose
            - velocity

        Equations (body frame B, world frame W, docs/conventions.md)::

            dq/dt     = q (x) [0; omega] / 2 + lambda (1 - |q|^2) q    (dR/dt = R omega^)
            J domega/dt = -omega x J omega + tau
            dT/dt     = R v
            dv/dt     = f / m - omega x v

        ``wrench`` is ``[tau; f]`` (N m, N) expressed in B; ``pose`` is ``[R.ravel(), T]`` (12,
        the layout of ``layout.pack_poses``) with ``R = R_WB`` computed from the *normalized*
        quaternion; ``velocity`` is ``[omega; v]`` (6) in B (rad/s, m/s). ``(x)`` is the Hamilton
        product. The term with ``lambda = norm_stabilization`` is the same constraint
        stabilisation as in :class:`~drake_consensus.systems.KinematicAgent`: it damps the drift
        of ``|q|`` without changing ``q / |q|`` (it is parallel to q), so the rotation trajectory
        is exactly that of (16). The ``q`` and ``T`` rows are those of the kinematic agent,
        computed by the same function (``kinematic_agent.kinematic_state_derivative``) with the
        state's ``[omega; v]`` as the twist. Outputs depend on the state only (no direct
        feedthrough).

        Scalar types: a ``TemplateSystem`` (``RigidBodyAgent_[T]``); the float system is
        ``RigidBodyAgent``.

        Args:
            inertia: ``J (3, 3)`` about the centre of mass in B, symmetric positive definite.
            mass: ``m > 0`` (kg).
            initial_pose: ``G(0) (4, 4)`` in SE(3).
            initial_velocity: ``[omega(0); v(0)] (6,)`` in B.
            norm_stabilization: ``lambda`` (1/s), non-negative; 0 disables the term.
        """

        def _construct(
            self,
            *,
            inertia,
            mass,
            initial_pose=None,
            initial_velocity=None,
            norm_stabilization: float = 1.0,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            self._lambda = check_nonnegative(norm_stabilization, "norm_stabilization")
            self._J = check_inertia(inertia, 1)[0].copy()
            self._J_inv = np.linalg.inv(self._J)
            self._m = float(check_masses(mass, 1)[0])
            G0 = np.eye(4) if initial_pose is None else check_poses(initial_pose, "initial_pose")
            check_shape(G0, (4, 4), "initial_pose")
            xi0 = np.zeros(6) if initial_velocity is None else initial_velocity
            xi0 = as_float_array(xi0, "initial_velocity")
            check_shape(xi0, (6,), "initial_velocity")
            # The constructor's keywords (validated): a converted copy is constructed with them.
            self._arguments = dict(
                inertia=self._J,
                mass=self._m,
                initial_pose=G0,
                initial_velocity=xi0,
                norm_stabilization=self._lambda,
            )
            x0 = np.concatenate([rotation_to_quaternion(G0[:3, :3]), xi0[:3], G0[:3, 3], xi0[3:]])
            self.DeclareContinuousState(BasicVector(x0) if T is float else BasicVector_[T](x0))
            self._wrench = self.DeclareVectorInputPort("wrench", WRENCH_SIZE)
            state = {self.xc_ticket()}
            self._pose = self.DeclareVectorOutputPort(
                "pose", POSE_SIZE, self._CalcPose, prerequisites_of_calc=state
            )
            self._velocity = self.DeclareVectorOutputPort(
                "velocity", TWIST_SIZE, self._CalcVelocity, prerequisites_of_calc=state
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, **other._arguments, converter=converter)

        def get_wrench_input_port(self):
            """The ``wrench`` input port (6)."""
            return self._wrench

        def get_pose_output_port(self):
            """The ``pose`` output port (12)."""
            return self._pose

        def get_velocity_output_port(self):
            """The ``velocity`` output port (6)."""
            return self._velocity

        @property
        def inertia(self) -> np.ndarray:
            return self._J.copy()

        @property
        def mass(self) -> float:
            return self._m

        def SetPoseAndVelocity(self, context, pose, velocity) -> None:
            """Write ``G (4, 4)`` and ``[omega; v] (6,)`` into this system's ``context``."""
            G = check_poses(pose, "pose")
            check_shape(G, (4, 4), "pose")
            xi = as_float_array(velocity, "velocity")
            check_shape(xi, (6,), "velocity")
            x = np.concatenate([rotation_to_quaternion(G[:3, :3]), xi[:3], G[:3, 3], xi[3:]])
            context.SetContinuousState(x)

        def GetPose(self, context) -> np.ndarray:
            """The pose ``G (4, 4)`` in this system's ``context`` (rotation from ``q / |q|``;
            float values for AutoDiffXd)."""
            x = value_array(context.get_continuous_state_vector().CopyToVector())
            row = Impl._pose_row(x)
            return make_pose(row[:9].reshape(3, 3), row[9:])

        def GetVelocity(self, context) -> np.ndarray:
            """The body velocity ``[omega; v] (6,)`` in this system's ``context``."""
            x = value_array(context.get_continuous_state_vector().CopyToVector())
            return x[_VELOCITY]

        @staticmethod
        def _pose_row(x):
            return poses_from_kinematic_state(x[_KINEMATIC][None])[0]

        def _CalcPose(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(Impl._pose_row(x))

        def _CalcVelocity(self, context, output):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector()[_VELOCITY])

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            tau_f = self._wrench.Eval(context)
            xi = x[_VELOCITY]
            kinematic = kinematic_state_derivative(
                x[_KINEMATIC][None], xi[None], self._lambda, self._pose.Eval(context)[None]
            )[0]
            omega, v = xi[:3], xi[3:]
            x_dot = empty_like_scalars(13, x, tau_f)
            x_dot[_KINEMATIC] = kinematic  # dq/dt, dT/dt
            x_dot[4:7] = self._J_inv @ (tau_f[:3] - cross(omega, self._J @ omega))
            x_dot[10:13] = tau_f[3:] / self._m - cross(omega, v)
            derivatives.get_mutable_vector().SetFromVector(x_dot)

    return Impl


RigidBodyAgent = RigidBodyAgent_[None]
"""The float rigid-body agent; see :func:`RigidBodyAgent_`."""
RigidBodyAgent.__doc__ = RigidBodyAgent_[float].__doc__
