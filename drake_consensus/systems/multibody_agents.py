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

:func:`AddMultibodyAgents` adds the plant and both adapters; its handle's
:meth:`MultibodyAgents.SetInitialState` writes the initial velocities into a context (a
MultibodyPlant has default poses but no default velocities).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import BodyIndex, RotationalInertia, SpatialInertia
from pydrake.systems.framework import LeafSystem

from .._checks import as_float_array, check_poses, check_shape
from ..dynamic_laws import check_inertia, check_masses
from ..layout import POSE_SIZE, pack_poses, unpack_poses
from ..lie import quaternion_to_rotation, rotation_to_quaternion

__all__ = [
    "AddMultibodyAgents",
    "BodyWrenchToSpatialForces",
    "MultibodyAgents",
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
    eig = np.linalg.eigvalsh(J)
    slack = eig[:, 0] + eig[:, 1] - eig[:, 2]
    bad = np.flatnonzero(slack < -_TRIANGLE_TOLERANCE * eig[:, 2])
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{name}[{i}] is not the inertia of a rigid body: its principal moments "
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
        self._wrenches = self.DeclareVectorInputPort("wrenches", 6 * n)
        self._poses = self.DeclareVectorInputPort("poses", POSE_SIZE * n)
        self._forces = self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._CalcForces,
        )

    def get_wrenches_input_port(self):
        return self._wrenches

    def get_poses_input_port(self):
        return self._poses

    def get_spatial_forces_output_port(self):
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
        self._velocities = self.DeclareVectorOutputPort("velocities", 6 * n, self._CalcVelocities)

    def get_state_input_port(self):
        return self._state

    def get_poses_output_port(self):
        return self._poses

    def get_velocities_output_port(self):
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


@dataclasses.dataclass
class MultibodyAgents:
    """Handles returned by :func:`AddMultibodyAgents`."""

    plant: MultibodyPlant
    bodies: list
    wrench_converter: BodyWrenchToSpatialForces
    state_adapter: MultibodyStateToBuses
    initial_poses: np.ndarray
    initial_velocities: np.ndarray

    @property
    def num_agents(self) -> int:
        return len(self.bodies)

    def get_wrenches_input_port(self):
        """The body-frame wrench bus (6 n) input."""
        return self.wrench_converter.get_wrenches_input_port()

    def get_poses_output_port(self):
        """The pose bus (12 n) output."""
        return self.state_adapter.get_poses_output_port()

    def get_velocities_output_port(self):
        """The body-frame velocity bus (6 n) output."""
        return self.state_adapter.get_velocities_output_port()

    def SetInitialState(self, root_context, poses=None, velocities=None) -> None:
        """Write poses ``(n, 4, 4)`` and body twists ``(n, 6)`` (default: the initial ones).

        ``root_context`` is the context of the diagram that contains the plant.
        """
        n = self.num_agents
        G = self.initial_poses if poses is None else check_poses(poses, "poses")
        check_shape(G, (n, 4, 4), "poses")
        xi = (
            self.initial_velocities
            if velocities is None
            else as_float_array(velocities, "velocities")
        )
        check_shape(xi, (n, 6), "velocities")
        context = self.plant.GetMyMutableContextFromRoot(root_context)
        for i, body in enumerate(self.bodies):
            R = G[i, :3, :3]
            X = RigidTransform(RotationMatrix(R), G[i, :3, 3])
            self.plant.SetFreeBodyPose(context, body, X)
            V = SpatialVelocity(w=R @ xi[i, :3], v=R @ xi[i, 3:])
            self.plant.SetFreeBodySpatialVelocity(context, body, V)


def _rotational_inertia(J):
    return RotationalInertia(J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2])


def AddMultibodyAgents(
    *, builder, inertias, masses, initial_poses=None, initial_velocities=None, name="agent"
) -> MultibodyAgents:
    """Add a continuous MultibodyPlant with n free bodies and its bus adapters to ``builder``.

    Args:
        builder: a DiagramBuilder.
        inertias: ``(n, 3, 3)`` (or one ``(3, 3)`` for all, then ``masses`` must be ``(n,)``)
            inertia matrices about the centre of mass in the body frame (kg m^2).
        masses: ``(n,)`` (or a scalar with ``(n, 3, 3)`` inertias), kg.
        initial_poses: ``(n, 4, 4)``; default identities. They become the plant's default
            free-body poses.
        initial_velocities: ``(n, 6)`` body twists ``[omega; v]``; default zero. A
            MultibodyPlant has no default velocities: call
            ``handle.SetInitialState(root_context)`` before simulating.
        name: body names are ``f"{name}_{i}"``.

    Returns the :class:`MultibodyAgents` handle. Connect ``handle.get_wrenches_input_port()``
    to the wrench bus; the plant's poses feed the converter internally.
    """
    J_in = as_float_array(inertias, "inertias")
    m_in = as_float_array(masses, "masses")
    if J_in.ndim == 3:
        n = J_in.shape[0]
    elif m_in.ndim == 1:
        n = m_in.shape[0]
    elif initial_poses is not None:
        n = np.shape(initial_poses)[0]
    else:
        raise ValueError(
            "cannot infer the number of agents: pass inertias (n, 3, 3), masses (n,) or "
            f"initial_poses (n, 4, 4); got inertias {J_in.shape} and masses {m_in.shape}"
        )
    J = check_physical_inertia(J_in, n)
    m = check_masses(m_in, n, "masses")
    G0 = np.tile(np.eye(4), (n, 1, 1)) if initial_poses is None else initial_poses
    G0 = check_poses(G0, "initial_poses")
    check_shape(G0, (n, 4, 4), "initial_poses")
    xi0 = np.zeros((n, 6)) if initial_velocities is None else initial_velocities
    xi0 = as_float_array(xi0, "initial_velocities")
    check_shape(xi0, (n, 6), "initial_velocities")

    plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
    plant.set_name("multibody_agents")
    bodies = []
    for i in range(n):
        inertia = SpatialInertia.MakeFromCentralInertia(
            float(m[i]), np.zeros(3), _rotational_inertia(J[i])
        )
        bodies.append(plant.AddRigidBody(f"{name}_{i}", inertia))
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plant.Finalize()
    set_default = (
        getattr(plant, "SetDefaultFloatingBaseBodyPose", None) or plant.SetDefaultFreeBodyPose
    )
    for i, body in enumerate(bodies):
        # Through the quaternion, so the default pose is an exact rotation.
        R = quaternion_to_rotation(rotation_to_quaternion(G0[i, :3, :3]))
        set_default(body, RigidTransform(RotationMatrix(R), G0[i, :3, 3]))

    adapter = builder.AddSystem(MultibodyStateToBuses(plant=plant, bodies=bodies))
    adapter.set_name("multibody_state_to_buses")
    converter = builder.AddSystem(
        BodyWrenchToSpatialForces(body_indices=[b.index() for b in bodies])
    )
    converter.set_name("body_wrench_to_spatial_forces")
    builder.Connect(plant.get_state_output_port(), adapter.get_state_input_port())
    builder.Connect(adapter.get_poses_output_port(), converter.get_poses_input_port())
    builder.Connect(
        converter.get_spatial_forces_output_port(),
        plant.get_applied_spatial_force_input_port(),
    )
    return MultibodyAgents(plant, bodies, converter, adapter, G0.copy(), xi0.copy())
