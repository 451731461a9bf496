"""The scenario schema's vocabulary: the allowed values of its string keys (kind tuples).

Kept apart from the dataclasses so that the validation (``_validation``) and the dataclasses
(``_schema``) both read them without importing each other.
"""

from ..graphs import GRAPH_FAMILIES
from ..systems.measurement import NOISE_MODELS

LEVELS = ("kinematic", "dynamic")
"""``level``: kinematic (the twists are the inputs) | dynamic (rigid bodies, Section 7)."""
FORMS = ("per_agent", "swarm")
"""``form``: one system per agent and per controller | one system for all (kinematic only)."""
PLANTS = ("rigid_body", "multibody")
"""``dynamic.plant``: the project's RigidBodyAgent | Drake's MultibodyPlant."""
ROTATION_KINDS = ("haar", "ball", "identity", "explicit")
TRANSLATION_KINDS = ("unit_cube", "zero", "explicit")
FRAMES = ("poses", "formation_coordinates")
VELOCITY_KINDS = ("zero", "gaussian", "explicit")
FORMATION_KINDS = ("none", "random", "explicit")
FAMILY_GRAPH_KINDS = tuple(GRAPH_FAMILIES)
"""The deterministic families (complete, cycle, path, star): ``graphs.GRAPH_FAMILIES``."""
FIXED_GRAPH_KINDS = ("fixed", *FAMILY_GRAPH_KINDS, "random")
"""Graph kinds that never switch (the only ones of the dynamic level)."""
SWITCHING_GRAPH_KINDS = ("switching_random", "schedule")
GRAPH_KINDS = FIXED_GRAPH_KINDS + SWITCHING_GRAPH_KINDS
NOISE_KINDS = NOISE_MODELS
"""``measurement.noise``: the measurement system's own list (``systems.measurement``)."""
STREAMS = ("graph", "initial", "formation", "noise", "velocities")
"""Order of the independent child seeds spawned from ``scenario.seed`` (never reorder)."""
