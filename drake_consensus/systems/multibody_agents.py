"""The agents of the dynamic level as free bodies of a Drake MultibodyPlant.

An alternative plant to :class:`~drake_consensus.systems.RigidBodyAgent`: n free rigid bodies
(no gravity, no geometry, no contact), each with the spatial inertia of ``(J_i, m_i)`` about its
centre of mass, which is the body origin. Two adapters give the plant the interface of the
rigid-body agents, so it can replace them in a diagram:

* :class:`BodyWrenchToSpatialForces`: the body-frame wrench bus ``[tau_i; f_i]`` (6 n) ->
  the plant's ``applied_spatial_force`` list. Drake's ``ExternallyAppliedSpatialForce.F_Bq_W``
  is expressed in the **world** frame, so each wrench is rotated with ``R_i``:
  ``F_W = [R_i tau_i; R_i f_i]``, applied at the body origin.
* :class:`MultibodyStateToBuses`: the plant state (``[q_wxyz, p_W]`` and ``[w_W, v_W]`` per
  free body, world-frame velocities) -> the pose bus (12 n) and the **body-frame** velocity
  bus ``[omega_i; v_i] = [R_i^T w_W; R_i^T v_W]`` (6 n). This is the one place where Drake's
  world-frame spatial velocities are converted to the paper's body twists
  (docs/conventions.md).

:func:`drake_consensus.builders.AddMultibodyAgents` adds the plant and both adapters.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from ..dynamic_laws import check_inertia
from ..layout import POSE_SIZE, TWIST_SIZE, WRENCH_SIZE, pack_poses, unpack_poses
from ..lie import quaternion_to_rotation

__all__ = [
    "BodyWrenchToSpatialForces",
    "MultibodyStateToBuses",
    "check_physical_inertia",
]

_TRIANGLE_TOLERANCE = 1e-9


def check_physical_inertia(inertia, num_agents: int, name: str = "inertias") -> np.ndarray:
    """:func:`~drake_consensus.dynamic_laws.check_inertia` plus the triangle inequality.

    A rigid body's principal moments satisfy ``J_1 + J_2 >= J_3`` for every ordering; Drake's
    RotationalInertia rejects (or, in release builds, silently accepts) other matrices.
    """
    J = check_inertia(inertia, num_agents, name)
    shared = np.shape(inertia) == (3, 3)  # one matrix for all agents: named without an index
    eig = np.linalg.eigvalsh(J)
    slack = eig[:, 0] + eig[:, 1] - eig[:, 2]
    bad = np.flatnonzero(slack < -_TRIANGLE_TOLERANCE * eig[:, 2])
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name if shared else f'{name}[{i}]'} is not the inertia of a rigid body: its "
            "principal moments "
            f"{eig[i].tolist()} violate the triangle inequality J_1 + J_2 >= J_3"
        )
    return J


class BodyWrenchToSpatialForces(LeafSystem):
    """Body-frame wrenches -> the world-frame ExternallyAppliedSpatialForce list of a plant.

    .. pydrake_system::

        name: BodyWrenchToSpatialForces
        input_ports:
        - wrenches
        - poses
        output_ports:
        - spatial_forces

    ``wrenches`` is ``[tau_i; f_i]`` per agent (6 n, body frame, N m and N); ``poses`` the pose
    bus (12 n) from which ``R_i`` is read; ``spatial_forces`` a list of n
    ``ExternallyAppliedSpatialForce`` with ``F_Bq_W = [R_i tau_i; R_i f_i]`` (world frame),
    applied at the origin of body i (``p_BoBq_B = 0``). Direct feedthrough from both inputs.

    Args:
        body_indices: the plant's ``BodyIndex`` of each agent, in agent order.
    """

    def __init__(self, *, body_indices):
        super().__init__()
        self._body_indices = [BodyIndex(int(b)) for b in body_indices]
        n = len(self._body_indices)
        self._n = n
        self._wrenches = self.DeclareVectorInputPort("wrenches", WRENCH_SIZE * n)
        self._poses = self.DeclareVectorInputPort("poses", POSE_SIZE * n)
        self._forces = self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._CalcForces,
        )

    def get_wrenches_input_port(self):
        """The ``wrenches`` input port (6 n, body frames)."""
        return self._wrenches

    def get_poses_input_port(self):
        """The ``poses`` input port (12 n)."""
        return self._poses

    def get_spatial_forces_output_port(self):
        """The ``spatial_forces`` output port (a list of n ExternallyAppliedSpatialForce)."""
        return self._forces

    def _CalcForces(self, context, output):
        wrench = np.asarray(self._wrenches.Eval(context)).reshape(self._n, 2, 3)
        R = unpack_poses(self._poses.Eval(context), self._n)[:, :3, :3]
        world = np.einsum("nij,nkj->nki", R, wrench)  # R_i @ tau_i and R_i @ f_i
        forces = []
        for i, body_index in enumerate(self._body_indices):
            F = ExternallyAppliedSpatialForce()
            F.body_index = body_index
            F.p_BoBq_B = np.zeros(3)
            F.F_Bq_W = SpatialForce(tau=world[i, 0], f=world[i, 1])
            forces.append(F)
        output.set_value(forces)


class MultibodyStateToBuses(LeafSystem):
    """A MultibodyPlant state -> the pose bus and the body-frame velocity bus of its free bodies.

    .. pydrake_system::

        name: MultibodyStateToBuses
        input_ports:
        - state
        output_ports:
        - poses
        - velocities

    ``state`` is the plant's ``[q; v]`` (its ``state`` output port); ``poses`` the pose bus
    (12 n) with ``R_i`` from the normalized quaternion; ``velocities`` the body twists
    ``[R_i^T w_WBi; R_i^T v_WBio]`` (6 n). Direct feedthrough from ``state`` (which the plant
    computes from its own state, so loops through it are not algebraic).

    Args:
        plant: the finalized MultibodyPlant.
        bodies: the free bodies, in agent order.
    """

    def __init__(self, *, plant: MultibodyPlant, bodies):
        super().__init__()
        n = len(bodies)
        self._n = n
        q_start = np.array([b.floating_positions_start() for b in bodies], dtype=int)
        v_start = np.array([b.floating_velocities_start_in_v() for b in bodies], dtype=int)
        self._q_index = q_start[:, None] + np.arange(7)
        self._v_index = plant.num_positions() + v_start[:, None] + np.arange(6)
        self._state = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        self._poses = self.DeclareVectorOutputPort("poses", POSE_SIZE * n, self._CalcPoses)
        self._velocities = self.DeclareVectorOutputPort(
            "velocities", TWIST_SIZE * n, self._CalcVelocities
        )

    def get_state_input_port(self):
        """The ``state`` input port (the plant's ``[q; v]``)."""
        return self._state

    def get_poses_output_port(self):
        """The ``poses`` output port (12 n)."""
        return self._poses

    def get_velocities_output_port(self):
        """The ``velocities`` output port (6 n, body twists ``[omega_i; v_i]``)."""
        return self._velocities

    def _rotations(self, x):
        return quaternion_to_rotation(x[self._q_index[:, :4]])

    def _CalcPoses(self, context, output):
        x = np.asarray(self._state.Eval(context))
        G = np.zeros((self._n, 4, 4))
        G[:, :3, :3] = self._rotations(x)
        G[:, :3, 3] = x[self._q_index[:, 4:]]
        G[:, 3, 3] = 1.0
        output.SetFromVector(pack_poses(G))

    def _CalcVelocities(self, context, output):
        x = np.asarray(self._state.Eval(context))
        R = self._rotations(x)
        V_W = x[self._v_index].reshape(self._n, 2, 3)
        V_B = np.einsum("nji,nkj->nki", R, V_W)  # R_i^T w_W and R_i^T v_W
        output.SetFromVector(V_B.ravel())
