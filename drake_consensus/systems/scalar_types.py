"""The scalar types the project's continuous leaf systems are instantiated for.

``KinematicAgent_``, ``KinematicSwarm_``, ``ConsensusController_``,
``SwarmConsensusController_``, ``RigidBodyAgent_`` and ``TorqueForceController_`` are
``pydrake.systems.scalar_conversion.TemplateSystem`` s over :data:`SCALAR_TYPES`: float (the
simulation) and AutoDiffXd (Drake's ``Linearize`` / ``FirstOrderTaylorApproximation``). They do
not declare ``symbolic.Expression``: Drake would then analyse direct feedthrough symbolically
(evaluating every output on Expression inputs) each time a diagram is built, where the declared
prerequisites already give the answer, and the laws branch on values (the case of Shepperd's
method, small-angle series) that an Expression does not have.
"""

from __future__ import annotations

from pydrake.autodiffutils import AutoDiffXd

__all__ = ["SCALAR_TYPES"]

SCALAR_TYPES = (float, AutoDiffXd)
"""``T_list`` of the project's TemplateSystems: float and AutoDiffXd."""
