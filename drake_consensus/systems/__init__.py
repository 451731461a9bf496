"""Drake leaf systems of drake_consensus.

Thin adapters over the maths core; port layouts in docs/architecture.md and
:mod:`drake_consensus.layout`.

Kinematic level, per-agent form:

- :class:`KinematicAgent`, :class:`SampledKinematicAgent`: ``twist`` (6) -> ``pose`` (12).
- :class:`ConsensusController`: ``poses`` (12 n), ``adjacency`` (n * n) -> ``twist`` (6).
- :class:`SwitchingTopology`: -> ``adjacency`` (n * n), switched exactly at the schedule's times.
- :class:`NoisyPoseSampler`: ``poses`` (12 n) -> ``measured_poses`` (12 n), sampled and noisy.

Kinematic level, swarm (vectorized) form: :class:`KinematicSwarm`,
:class:`SampledKinematicSwarm`, :class:`SwarmConsensusController`; for large swarms the graph as
an edge list: :class:`SparseSwitchingTopology` (-> ``edges``, an ``EdgeList``) and
:class:`SparseSwarmConsensusController` (``poses``, ``edges`` -> ``twists``).

Campaigns: :class:`KinematicEnsemble`, R independent closed-loop runs in one system (the
ensemble path of :mod:`drake_consensus.montecarlo`).

Dynamic level: :class:`RigidBodyAgent` (``wrench`` (6) -> ``pose`` (12), ``velocity`` (6)),
:class:`TorqueForceController`, and Drake's MultibodyPlant as an alternative plant
(:class:`BodyWrenchToSpatialForces`, :class:`MultibodyStateToBuses`; assembled by
:func:`drake_consensus.builders.AddMultibodyAgents`).
"""

from .consensus_controller import ConsensusController
from .ensemble import KinematicEnsemble
from .kinematic_agent import KinematicAgent, SampledKinematicAgent
from .measurement import NOISE_MODELS, NoisyPoseSampler
from .multibody_agents import (
    BodyWrenchToSpatialForces,
    MultibodyStateToBuses,
    check_physical_inertia,
)
from .rigid_body_agent import RigidBodyAgent
from .sparse_topology import SparseSwarmConsensusController, SparseSwitchingTopology
from .swarm import KinematicSwarm, SampledKinematicSwarm, SwarmConsensusController
from .switching_topology import SwitchingTopology
from .torque_force_controller import TorqueForceController

__all__ = [
    "NOISE_MODELS",
    "BodyWrenchToSpatialForces",
    "ConsensusController",
    "KinematicAgent",
    "KinematicEnsemble",
    "KinematicSwarm",
    "MultibodyStateToBuses",
    "NoisyPoseSampler",
    "RigidBodyAgent",
    "SampledKinematicAgent",
    "SampledKinematicSwarm",
    "SparseSwarmConsensusController",
    "SparseSwitchingTopology",
    "SwarmConsensusController",
    "SwitchingTopology",
    "TorqueForceController",
    "check_physical_inertia",
]
