"""Drake leaf systems of drake_consensus (per-agent form).

Thin adapters over the maths core; port layouts in docs/architecture.md and
:mod:`drake_consensus.layout`.

- :class:`KinematicAgent`, :class:`SampledKinematicAgent`: ``twist`` (6) -> ``pose`` (12).
- :class:`ConsensusController`: ``poses`` (12 n), ``adjacency`` (n * n) -> ``twist`` (6).
- :class:`SwitchingTopology`: -> ``adjacency`` (n * n), switched exactly at the schedule's times.
- :class:`NoisyPoseSampler`: ``poses`` (12 n) -> ``measured_poses`` (12 n), sampled and noisy.
"""

from .consensus_controller import ConsensusController
from .kinematic_agent import KinematicAgent, SampledKinematicAgent
from .measurement import NOISE_MODELS, NoisyPoseSampler
from .switching_topology import SwitchingTopology

__all__ = [
    "NOISE_MODELS",
    "ConsensusController",
    "KinematicAgent",
    "NoisyPoseSampler",
    "SampledKinematicAgent",
    "SwitchingTopology",
]
