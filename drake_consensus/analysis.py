"""Linearization of the closed loop with Drake: spectra, rates and the stability of equilibria.

Drake's ``Linearize`` and ``FirstOrderTaylorApproximation`` (``pydrake.systems.primitives``)
differentiate a diagram by converting it to AutoDiffXd; the project's continuous leaf systems
are ``TemplateSystem`` s for that (``KinematicAgent_``, ``ConsensusController_``, ...). This
module builds the closed loop of a scenario on a **fixed graph** with the adjacency as a
``ConstantVectorSource`` (the same agents and controllers as :func:`drake_consensus.build.
build_diagram`, from the ``Add*`` blocks of :mod:`drake_consensus.builders`), linearizes it at a
chosen state and reports the spectrum of the disagreement dynamics.

Coordinates (docs/conventions.md). Drake's ``A`` is in the agents' state coordinates
(``[q_wxyz, T]`` per kinematic agent, ``[q, omega, T, v]`` per rigid body). It is mapped by the
chain rule to the **body tangent coordinates** of the perturbation ``G_i -> G_i exp(delta_i^)``,
``delta_i = [phi_i; rho_i]`` (rotation on top, body frame F_i; rad, m), followed on the dynamic
level by the body velocities ``[omega_i; v_i]``: with ``E`` the derivative of the state with
respect to these coordinates (``dq = q (x) [0, phi] / 2``, ``dT = R rho``) and ``E^+`` its left
inverse that annihilates the quaternion's normal direction (``phi = 2 Q(q)^T dq``,
``rho = R^T dT``), the tangent matrix is ``A_t = E^+ A E`` (``6 n x 6 n`` or ``12 n x 12 n``).
At an equilibrium this is exactly the linearization on SE(3)^n; away from one it is the
first-order Taylor approximation in these coordinates (and ``f0``, the drift there, is reported).

Disagreement dynamics. The *consensus directions* are the common perturbations: ``delta_i =
delta`` for all i (in formation mode a common ``delta~`` of the formation coordinates ``G~_i =
G_i G_i*^-1``, i.e. ``delta_i = Ad(G_i*^-1) delta~``), with zero velocities on the dynamic level.
Those of them that ``A_t`` maps to zero (the tangent of the set of consensus equilibria, to
:data:`KERNEL_TOLERANCE`; at a consensus point of laws (9)-(14) all six, for law (18) only the
translations) are projected out:
with ``Q`` an orthonormal basis of their orthogonal complement, the disagreement matrix is
``Q^T A_t Q``, whose eigenvalues are those of ``A_t`` without the consensus zeros. Components the
law does not drive (``translation: none`` or ``rotation: none``) are left out: they are constant.

Rate and verdict: ``rate = -max Re lambda`` over the disagreement spectrum (1/s; the asymptotic
exponential rate of the disagreement near a stable equilibrium), and the verdict is
``"stable"`` if ``max Re lambda < -tol``, ``"unstable"`` if ``> tol`` and ``"marginal"`` otherwise,
with ``tol = VERDICT_TOLERANCE * max(1, max |lambda|)`` (:data:`VERDICT_TOLERANCE` = 1e-6: the
eigenvalues of an exact zero, such as a continuum of equilibria, come out at ~1e-12 here).

Drake cannot linearize discrete or abstract state (``Linearize`` on abstract state ends the
process, it is not an exception): :func:`check_linearizable` looks at every block first and
raises a ``ValueError`` naming it, e.g. a switching topology or a sampled measurement.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import (
    ConstantVectorSource,
    FirstOrderTaylorApproximation,
    Linearize,
)

from ._checks import check_choice, check_pose_stack
from .build import add_rigid_body_loop, build_diagram
from .builders import (
    AddConsensusControllers,
    AddKinematicAgents,
    AddKinematicSwarm,
    AddPoseBus,
    AddSwarmConsensusController,
)
from .layout import pack_adjacency
from .lie import quaternion_to_rotation, se3_log, so3_exp, so3_log
from .montecarlo import make_ensemble
from .scenario import FIXED_GRAPH_KINDS, Realization, Scenario, realize
from .simulation import simulate

__all__ = [
    "EQUILIBRIUM_CLASSES",
    "EQUILIBRIUM_TOLERANCE",
    "KERNEL_TOLERANCE",
    "LINEARIZATION_POINTS",
    "VERDICTS",
    "VERDICT_TOLERANCE",
    "ClosedLoop",
    "Linearization",
    "build_closed_loop",
    "check_linearizable",
    "classify_end_states",
    "consensus_angle_sweep",
    "consensus_point_of",
    "consensus_poses",
    "disagreement_spectrum",
    "end_states",
    "linearize_closed_loop",
    "linearize_scenario",
    "measure_mode_rate",
    "slowest_modes",
    "tangent_coordinates",
    "verdict_of",
]

LINEARIZATION_POINTS = ("initial", "final", "consensus")
"""Where :func:`linearize_scenario` linearizes: the initial state, the state at the horizon of a
simulation, or a consensus point (:func:`consensus_poses`)."""
VERDICTS = ("stable", "unstable", "marginal")
VERDICT_TOLERANCE = 1e-6
"""Relative tolerance of the verdict: ``|max Re lambda| <= 1e-6 max(1, max |lambda|)``: marginal."""
KERNEL_TOLERANCE = 1e-6
"""A consensus direction ``c`` is projected out when ``|A_t c| <= 1e-6 max(1, max |A_t|)`` (exactly
zero at a consensus point; of the size of the remaining disagreement near one)."""
EQUILIBRIUM_TOLERANCE = 1e-9
"""``max |dx/dt|`` of the closed loop's state at the point below which it counts as an
equilibrium and Drake's ``Linearize`` is used (else ``FirstOrderTaylorApproximation``)."""

_HINTS = {
    "SwitchingTopology": "linearize needs a fixed graph (graph.kind one of "
    f"{list(FIXED_GRAPH_KINDS)}); the analysis then passes the adjacency as a constant",
    "SparseSwitchingTopology": "linearize needs a fixed graph",
    "NoisyPoseSampler": "linearize needs continuous, noise-free measurements "
    "(measurement.sampling_period: 0, measurement.noise: none)",
    "ZeroOrderHold": "linearize needs continuous measurements (measurement.sampling_period: 0)",
    "SampledKinematicAgent": "linearize needs continuous-time agents "
    "(measurement.exact_sampled_agents: false)",
    "SampledKinematicSwarm": "linearize needs continuous-time agents "
    "(measurement.exact_sampled_agents: false)",
}


# -- checks -----------------------------------------------------------------------------------


def _class_name(system) -> str:
    """The class name without the TemplateSystem suffix (``KinematicAgent_[float]`` ->
    ``KinematicAgent``)."""
    name = type(system).__name__
    for marker in ("_\U0001d4e3", "_["):
        if marker in name:
            return name.split(marker)[0]
    return name


def _leaves(system, prefix=""):
    """``(path, leaf)`` of every leaf system of ``system`` (diagrams are walked)."""
    name = system.get_name() or _class_name(system)
    path = f"{prefix}/{name}" if prefix else name
    if hasattr(system, "GetSystems"):
        for child in system.GetSystems():
            yield from _leaves(child, path if prefix else "")
    else:
        yield path, system


def check_linearizable(system, *, skip=()) -> None:
    """Raise ValueError naming the first block of ``system`` Drake cannot linearize.

    Every leaf system is checked for discrete and abstract state (``Linearize`` needs
    continuous state only, and on abstract state it ends the process instead of raising). The
    message names the block (``"topology (SwitchingTopology) has abstract state: ..."``) and
    what the scenario needs instead. Leaves in ``skip`` are not checked.
    """
    for path, leaf in _leaves(system):
        if any(leaf is s for s in skip):
            continue
        context = leaf.CreateDefaultContext()
        kinds = []
        if context.num_discrete_state_groups() > 0:
            kinds.append("discrete")
        if context.num_abstract_states() > 0:
            kinds.append("abstract")
        if kinds:
            cls = _class_name(leaf)
            hint = _HINTS.get(cls, "Drake's Linearize needs continuous state only")
            raise ValueError(f"{path} ({cls}) has {' and '.join(kinds)} state: {hint}")


def _check_convertible(diagram) -> None:
    """Raise ValueError naming the first leaf that does not convert to AutoDiffXd."""
    for path, leaf in _leaves(diagram):
        try:
            leaf.ToAutoDiffXd()
        except RuntimeError as error:
            raise ValueError(
                f"{path} ({_class_name(leaf)}) does not convert to AutoDiffXd, so Drake cannot "
                f"linearize the diagram: {error}"
            ) from None


# -- the closed loop of a fixed graph ---------------------------------------------------------


@dataclasses.dataclass
class ClosedLoop:
    """The linearizable closed loop of a scenario (no topology, measurement or loggers).

    Attributes:
        diagram: the Drake diagram (no input or output ports).
        level: ``"kinematic"`` or ``"dynamic"``.
        agents: the agent systems (per-agent form) or ``[swarm]`` (swarm form).
        adjacency: the fixed ``(n, n)`` adjacency (a ``ConstantVectorSource``).
        formation: ``(n, 4, 4)`` desired poses or None.
        law: the kinematic ``LawSpec`` or the dynamic ``DynamicLawSpec``.
    """

    diagram: object
    level: str
    agents: list
    adjacency: np.ndarray
    formation: np.ndarray | None
    law: object

    @property
    def num_agents(self) -> int:
        return self.adjacency.shape[0]

    @property
    def tangent_size(self) -> int:
        """Tangent coordinates per agent: 6 (kinematic) or 12 (dynamic)."""
        return 6 if self.level == "kinematic" else 12

    def set_state(self, context, poses, velocities=None) -> None:
        """Write ``poses (n, 4, 4)`` (and body ``velocities (n, 6)``) into the root ``context``."""
        G = check_pose_stack(poses, "poses")
        n = self.num_agents
        if G.shape != (n, 4, 4):
            raise ValueError(f"poses must have shape ({n}, 4, 4), got {G.shape}")
        if self.level == "kinematic":
            if hasattr(self.agents[0], "SetPoses"):  # the swarm form
                swarm = self.agents[0]
                swarm.SetPoses(swarm.GetMyMutableContextFromRoot(context), G)
            else:
                for agent, Gi in zip(self.agents, G, strict=True):
                    agent.SetPose(agent.GetMyMutableContextFromRoot(context), Gi)
            return
        xi = np.zeros((n, 6)) if velocities is None else np.asarray(velocities, dtype=float)
        if xi.shape != (n, 6):
            raise ValueError(f"velocities must have shape ({n}, 6), got {xi.shape}")
        for agent, Gi, xii in zip(self.agents, G, xi, strict=True):
            agent.SetPoseAndVelocity(agent.GetMyMutableContextFromRoot(context), Gi, xii)

    def state_indices(self) -> np.ndarray:
        """``(n, k)``: the root continuous-state index of each agent's state entries (k = 7 or
        13, in the agent's own order)."""
        context = self.diagram.CreateDefaultContext()
        size = context.num_continuous_states()
        context.SetContinuousState(np.arange(size, dtype=float))
        k = 7 if self.level == "kinematic" else 13
        rows = []
        for agent in self.agents:
            x = agent.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
            rows.append(np.rint(x).astype(int))
        return np.concatenate(rows).reshape(self.num_agents, k)


def build_closed_loop(scenario: Scenario, realization: Realization | None = None) -> ClosedLoop:
    """The closed loop of ``scenario`` on its fixed graph, ready for Drake's ``Linearize``.

    The scenario's own diagram is checked first (:func:`check_linearizable`, its topology block
    excepted when the graph is fixed): a switching graph, a sampled or noisy measurement are
    ValueErrors naming the block. The loop is then assembled from the same ``Add*`` blocks as
    :func:`~drake_consensus.build.build_diagram` in the scenario's form (per-agent or swarm on the
    kinematic level; on the dynamic level always ``RigidBodyAgent`` s, whose dynamics (16) are
    those of the MultibodyPlant form), with ``A(0)`` as a ``ConstantVectorSource``.
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a scenario.Scenario, got {type(scenario).__name__}")
    built = build_diagram(scenario, realization=realization)
    realization = built.realization
    fixed = scenario.graph.kind in FIXED_GRAPH_KINDS
    skip = [built.handles["topology"]] if fixed and "topology" in built.handles else []
    check_linearizable(built.diagram, skip=skip)
    A = realization.initial_adjacency
    n = scenario.num_agents
    builder = DiagramBuilder()
    G0 = realization.initial_poses
    if scenario.level == "kinematic":
        law = scenario.law
        adjacency = builder.AddSystem(ConstantVectorSource(pack_adjacency(A)))
        adjacency.set_name("adjacency")
        if scenario.form == "swarm":
            plant = AddKinematicSwarm(builder=builder, initial_poses=G0, name="swarm")
            AddSwarmConsensusController(
                builder=builder,
                law=law,
                num_agents=n,
                formation=realization.formation,
                poses_port=plant.GetOutputPort("poses"),
                adjacency_port=adjacency.get_output_port(0),
                plant=plant,
                name="controller",
            )
            agents = [plant]
        else:
            agents = AddKinematicAgents(builder=builder, initial_poses=G0)
            bus = AddPoseBus(builder=builder, agents=agents)
            AddConsensusControllers(
                builder=builder,
                law=law,
                num_agents=n,
                formation=realization.formation,
                poses_port=bus.get_output_port(0),
                adjacency_port=adjacency.get_output_port(0),
                agents=agents,
            )
    else:
        law = scenario.dynamic.law
        agents = add_rigid_body_loop(builder, scenario, realization)["agents"]
    diagram = builder.Build()
    diagram.set_name(f"{scenario.name}_closed_loop")
    return ClosedLoop(diagram, scenario.level, agents, A, realization.formation, law)


# -- tangent coordinates ----------------------------------------------------------------------


def _hamilton_columns(q) -> np.ndarray:
    """``Q(q) (4, 3)`` with ``q (x) [0, w] = Q(q) w`` (Hamilton product, ``[w, x, y, z]``)."""
    w, x, y, z = q
    return np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])


def _tangent_maps(loop: ClosedLoop, context):
    """``(E, E_plus)``: state <- tangent and tangent <- state at the state of ``context``."""
    indices = loop.state_indices()
    x = context.get_continuous_state_vector().CopyToVector()
    n, k = indices.shape
    m = loop.tangent_size
    E = np.zeros((x.size, n * m))
    E_plus = np.zeros((n * m, x.size))
    for i in range(n):
        idx = indices[i]
        if k == 7:
            iq, iT, ivel = idx[:4], idx[4:7], None
        else:
            iq, iT, ivel = idx[:4], idx[7:10], np.concatenate([idx[4:7], idx[10:13]])
        q = x[iq]
        q = q / np.linalg.norm(q)
        R = quaternion_to_rotation(q)
        Q = _hamilton_columns(q)
        c = i * m
        E[np.ix_(iq, range(c, c + 3))] = 0.5 * Q
        E[np.ix_(iT, range(c + 3, c + 6))] = R
        E_plus[np.ix_(range(c, c + 3), iq)] = 2.0 * Q.T
        E_plus[np.ix_(range(c + 3, c + 6), iT)] = R.T
        if ivel is not None:
            E[np.ix_(ivel, range(c + 6, c + 12))] = np.eye(6)
            E_plus[np.ix_(range(c + 6, c + 12), ivel)] = np.eye(6)
    return E, E_plus


def _adjoint_inverse(G) -> np.ndarray:
    """``Ad(G^-1) (6, 6)`` on body twists ``[omega; v]``: ``[[R^T, 0], [-R^T p^, R^T]]``."""
    R, p = G[:3, :3], G[:3, 3]
    p_hat = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3] = R.T
    out[3:, 3:] = R.T
    out[3:, :3] = -R.T @ p_hat
    return out


def _consensus_directions(n: int, m: int, formation) -> np.ndarray:
    """``(n m, 6)``: the common perturbations (of ``G~`` with a formation), zero velocities."""
    C = np.zeros((n * m, 6))
    for i in range(n):
        block = np.eye(6) if formation is None else _adjoint_inverse(formation[i])
        C[i * m : i * m + 6] = block
    return C


def _driven_components(law) -> list:
    """Tangent components (0..5 of ``[phi; rho]``) the law moves; velocities always."""
    rotation = getattr(law, "rotation", "relative")
    translation = getattr(law, "translation", "relative")
    if getattr(law, "kind", "second") in ("first_absolute", "first_relative", "custom"):
        return [0, 1, 2, 3, 4, 5]
    parts = []
    if rotation != "none":
        parts += [0, 1, 2]
    if translation != "none":
        parts += [3, 4, 5]
    return parts


# -- the result -------------------------------------------------------------------------------


def verdict_of(max_real_part: float, scale: float = 1.0) -> str:
    """``"stable"`` / ``"unstable"`` / ``"marginal"`` of a largest real part (module docstring)."""
    tol = VERDICT_TOLERANCE * max(1.0, float(scale))
    if max_real_part < -tol:
        return "stable"
    if max_real_part > tol:
        return "unstable"
    return "marginal"


@dataclasses.dataclass
class Linearization:
    """The linearized closed loop at one state, in body tangent coordinates (module docstring).

    Attributes:
        A: the tangent matrix ``A_t (N, N)`` (N = 6 n kinematic, 12 n dynamic; 1/s).
        f0: the drift ``E^+ f(x0)`` at the point, ``(N,)`` (zero at an equilibrium).
        eigenvalues: the disagreement spectrum (complex, decreasing real part).
        rate: ``-max Re lambda`` (1/s).
        verdict: ``"stable"``, ``"unstable"`` or ``"marginal"``.
        method: ``"Linearize"`` (at an equilibrium) or ``"FirstOrderTaylorApproximation"``.
        consensus_basis: ``(N, c)`` orthonormal consensus directions projected out.
        basis: ``(N, N - c')`` orthonormal basis of the disagreement coordinates (of the driven
            components); the disagreement matrix is ``basis.T @ A @ basis``.
        poses: ``(n, 4, 4)`` the point; velocities ``(n, 6)`` on the dynamic level, else None.
    """

    A: np.ndarray
    f0: np.ndarray
    eigenvalues: np.ndarray
    rate: float
    verdict: str
    method: str
    consensus_basis: np.ndarray
    basis: np.ndarray
    poses: np.ndarray
    velocities: np.ndarray | None = None

    @property
    def at_equilibrium(self) -> bool:
        return self.method == "Linearize"

    @property
    def disagreement_matrix(self) -> np.ndarray:
        """``basis^T A basis``: the disagreement dynamics."""
        return self.basis.T @ self.A @ self.basis

    def slowest_mode(self):
        """``(lambda, left, right)``: the eigenvalue with the largest real part and its left and
        right eigenvectors in tangent coordinates (``left @ right = 1``; the projection of a
        tangent disagreement ``delta`` on the mode is ``left @ delta``)."""
        M = self.disagreement_matrix
        values, right = np.linalg.eig(M)
        k = int(np.argmax(values.real))
        left_all = np.linalg.inv(right)
        r = self.basis @ right[:, k]
        left = left_all[k] @ self.basis.T
        return values[k], left, r

    def to_json(self) -> dict:
        """``{"eigenvalues": [[re, im], ...], "rate": r, "verdict": "..."}`` (the CLI's --json)."""
        return {
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "rate": float(self.rate),
            "verdict": self.verdict,
        }


def disagreement_spectrum(A_t, consensus, driven=None):
    """``(eigenvalues, consensus_basis, basis)`` of a tangent matrix (module docstring).

    ``consensus`` ``(N, c)`` spans the consensus directions; those ``A_t`` maps to zero (to
    :data:`KERNEL_TOLERANCE`) are projected out. ``driven``: a boolean mask ``(N,)`` of the
    coordinates kept (the others are constant), default all.
    """
    A_t = np.asarray(A_t, dtype=float)
    N = A_t.shape[0]
    keep = np.ones(N, dtype=bool) if driven is None else np.asarray(driven, dtype=bool)
    scale = max(1.0, float(np.abs(A_t).max()))
    C = np.asarray(consensus, dtype=float)[keep]
    norms = np.linalg.norm(C, axis=0)
    C = C[:, norms > 0]
    sub = A_t[np.ix_(keep, keep)]
    if C.shape[1]:
        C, _ = np.linalg.qr(C)
        _, s, Vt = np.linalg.svd(sub @ C)
        null = np.concatenate([s, np.zeros(C.shape[1] - s.size)]) <= KERNEL_TOLERANCE * scale
        C0 = C @ Vt[null[: Vt.shape[0]]].T if null.any() else np.zeros((keep.sum(), 0))
    else:
        C0 = np.zeros((keep.sum(), 0))
    # orthonormal complement of C0 in the kept coordinates
    if C0.shape[1]:
        U, _, _ = np.linalg.svd(C0, full_matrices=True)
        Q = U[:, C0.shape[1] :]
    else:
        Q = np.eye(int(keep.sum()))
    eig = np.linalg.eigvals(Q.T @ sub @ Q)
    eig = eig[np.lexsort((eig.imag, -eig.real))]
    basis = np.zeros((N, Q.shape[1]))
    basis[keep] = Q
    consensus_basis = np.zeros((N, C0.shape[1]))
    consensus_basis[keep] = C0
    return eig, consensus_basis, basis


def linearize_closed_loop(loop: ClosedLoop, poses, velocities=None) -> Linearization:
    """Linearize ``loop`` at ``poses (n, 4, 4)`` (and ``velocities (n, 6)``) with Drake.

    At an equilibrium (``max |f0| <= EQUILIBRIUM_TOLERANCE``) Drake's ``Linearize``, elsewhere
    ``FirstOrderTaylorApproximation`` (its ``A`` and the drift ``f0`` are reported). The loop's
    blocks are checked first (:func:`check_linearizable`); a block that does not convert to
    AutoDiffXd is a ValueError naming it.
    """
    check_linearizable(loop.diagram)
    context = loop.diagram.CreateDefaultContext()
    loop.set_state(context, poses, velocities)
    f = loop.diagram.EvalTimeDerivatives(context).CopyToVector()
    E, E_plus = _tangent_maps(loop, context)
    f0 = E_plus @ f
    selection = dict(
        input_port_index=InputPortSelection.kNoInput,
        output_port_index=OutputPortSelection.kNoOutput,
    )
    try:
        if np.abs(f).max(initial=0.0) <= EQUILIBRIUM_TOLERANCE:
            linear = Linearize(
                loop.diagram,
                context,
                equilibrium_check_tolerance=EQUILIBRIUM_TOLERANCE,
                **selection,
            )
            method = "Linearize"
        else:
            linear = FirstOrderTaylorApproximation(loop.diagram, context, **selection)
            method = "FirstOrderTaylorApproximation"
    except RuntimeError:
        _check_convertible(loop.diagram)  # names the block that does not convert, if one
        raise
    A_t = E_plus @ linear.A() @ E
    n, m = loop.num_agents, loop.tangent_size
    C = _consensus_directions(n, m, loop.formation)
    driven = np.zeros(n * m, dtype=bool)
    for i in range(n):
        driven[i * m + np.array(_driven_components(loop.law), dtype=int)] = True
        driven[i * m + 6 : i * m + m] = True
    eig, consensus_basis, basis = disagreement_spectrum(A_t, C, driven)
    max_re = float(eig.real.max()) if eig.size else 0.0
    scale = float(np.abs(eig).max()) if eig.size else 1.0
    return Linearization(
        A=A_t,
        f0=f0,
        eigenvalues=eig,
        rate=-max_re,
        verdict=verdict_of(max_re, scale),
        method=method,
        consensus_basis=consensus_basis,
        basis=basis,
        poses=check_pose_stack(poses, "poses").copy(),
        velocities=None if velocities is None else np.asarray(velocities, dtype=float).copy(),
    )


# -- points -----------------------------------------------------------------------------------


def consensus_poses(
    realization: Realization, angle: float | None = None, *, identity_rotation: bool = False
):
    """A consensus point: every agent at agent 1's (index 0) initial formation coordinate
    ``G~_0(0)``.

    Returns the poses ``G_i = G~_c G_i*`` (``G_i = G~_c`` without formation). With ``angle``
    (rad, in [0, pi]) the common rotation is replaced by the rotation of that angle about the
    axis of ``R~_0(0)`` (the z axis if it is the identity), keeping ``T~_0(0)``. With
    ``identity_rotation`` the common rotation is ``I`` (what :func:`linearize_scenario` uses for
    the torque law (18), which steers every rotation to ``I``, its only rotational equilibrium).
    """
    G_t = realization.formation_coordinates()[0].copy()
    R_c, T_c = G_t[:3, :3], G_t[:3, 3]
    if angle is not None:
        angle = float(angle)
        if not (0.0 <= angle <= np.pi):
            raise ValueError(f"angle must be in [0, pi] (rad), got {angle!r}")
        x = so3_log(R_c)
        norm = np.linalg.norm(x)
        axis = x / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
        R_c = so3_exp(angle * axis)
    if identity_rotation:
        R_c = np.eye(3)
    G_c = np.eye(4)
    G_c[:3, :3], G_c[:3, 3] = R_c, T_c
    n = realization.num_agents
    G = np.repeat(G_c[None], n, axis=0)
    if realization.formation is not None:
        G = G @ realization.formation
    return G


def linearize_scenario(
    scenario: Scenario,
    at: str = "consensus",
    *,
    angle: float | None = None,
    realization: Realization | None = None,
    result=None,
) -> Linearization:
    """Linearize the closed loop of ``scenario`` (fixed graph) at ``at`` (module docstring).

    Args:
        scenario: a kinematic or dynamic scenario with a fixed graph and continuous
            measurements (else a ValueError naming the block, :func:`build_closed_loop`).
        at: ``"initial"`` (the realization's initial state), ``"final"`` (the state at the
            horizon: ``result`` or a simulation of the scenario) or ``"consensus"``
            (:func:`consensus_poses`, zero velocities).
        angle: for ``"consensus"``, the angle of the common rotation (rad), see
            :func:`consensus_poses`.
        realization: reuse a realization (default :func:`~drake_consensus.scenario.realize`).
        result: for ``"final"``, a :class:`~drake_consensus.results.SimulationResult` of the
            scenario to take the last sample of (else it is simulated).
    """
    check_choice(at, LINEARIZATION_POINTS, "at")
    if angle is not None and at != "consensus":
        raise ValueError(f"angle is for at='consensus' only, got at={at!r} with angle={angle!r}")
    if realization is None:
        realization = realize(scenario, warn=False)
    loop = build_closed_loop(scenario, realization)
    velocities = None
    if at == "initial":
        poses = realization.initial_poses
        if scenario.level == "dynamic":
            velocities = realization.initial_velocities
    elif at == "final":
        if result is None:
            result = simulate(scenario)
        poses = result.poses[-1]
        if scenario.level == "dynamic":
            velocities = result.velocities[-1]
    else:
        law_18 = scenario.level == "dynamic" and scenario.dynamic.law.rotation == "absolute"
        poses = consensus_poses(realization, angle, identity_rotation=law_18)
        if scenario.level == "dynamic":
            velocities = np.zeros((scenario.num_agents, 6))
    return linearize_closed_loop(loop, poses, velocities)


# -- measured rates -----------------------------------------------------------------------------


def consensus_point_of(poses, formation=None) -> np.ndarray:
    """The consensus point next to ``poses (n, 4, 4)``: every agent at agent 1's ``G~_0``.

    ``G_i = G~_0 G_i*`` (``G_i = G_0`` without formation). For the relative laws every consensus
    point has the same linearization, so this is where a run's asymptotic rate is read.
    """
    G = check_pose_stack(poses, "poses")
    G_t0 = G[0] if formation is None else G[0] @ np.linalg.inv(formation[0])
    out = np.repeat(G_t0[None], G.shape[0], axis=0)
    return out if formation is None else out @ formation


def tangent_coordinates(poses, center) -> np.ndarray:
    """``delta (..., 6 n)`` with ``G_i = center_i exp(delta_i^)`` (body frame; rad, m).

    ``poses (..., n, 4, 4)`` (e.g. a time series) and ``center (n, 4, 4)``; ``delta_i =
    se3_log(center_i^-1 G_i) = [phi_i; rho_i]``, the coordinates of :class:`Linearization`.
    """
    G = np.asarray(poses, dtype=float)
    C = check_pose_stack(center, "center")
    inverse = np.linalg.inv(C)
    delta = se3_log(inverse @ G, check=False)
    return delta.reshape(*delta.shape[:-2], -1)


def slowest_modes(lin: Linearization, tolerance: float = 1e-6):
    """``(values, left)``: the disagreement eigenvalues whose real part is the largest (to
    ``tolerance max(1, |max Re|)``; a Laplacian eigenvalue of the rotation law is three of them)
    and their left eigenvectors ``(m, N)`` in tangent coordinates, rows of ``V^-1`` (so that
    ``left @ delta(t) = exp(values t) left @ delta(0)`` for the linear system, exactly)."""
    M = lin.disagreement_matrix
    values, right = np.linalg.eig(M)
    top = values.real.max()
    group = values.real >= top - tolerance * max(1.0, abs(top))
    left = np.linalg.inv(right)[group] @ lin.basis.T
    return values[group], left


def measure_mode_rate(lin: Linearization, times, poses, *, upper=1e-4, lower=1e-10):
    """The measured asymptotic rate (1/s) of the slowest modes of ``lin`` along a trajectory.

    ``times (m,)``, ``poses (m, n, 4, 4)`` (a simulation near the equilibrium ``lin.poses``): the
    amplitude ``a(t) = |W delta(t)|``, with ``W`` the left eigenvectors of :func:`slowest_modes`
    and ``delta`` the :func:`tangent_coordinates` about ``lin.poses``, decays as
    ``exp(-rate t)`` where the linearization holds; the rate is the least-squares slope of
    ``-log a`` over the samples with ``lower < a < upper``. Projecting on the slowest modes
    removes the faster ones, which a fit of the max disagreement mixes in. Returns
    ``(rate, amplitude)``; ValueError if fewer than 3 samples are in the window.
    """
    _, W = slowest_modes(lin)
    delta = tangent_coordinates(poses, lin.poses)
    amplitude = np.linalg.norm(delta @ W.T, axis=-1)
    t = np.asarray(times, dtype=float)
    window = (amplitude > lower) & (amplitude < upper)
    if window.sum() < 3:
        raise ValueError(
            f"measure_mode_rate: {int(window.sum())} samples with the slowest-mode amplitude in "
            f"({lower:g}, {upper:g}); expected >= 3 (a longer horizon or a wider window)"
        )
    slope = np.polyfit(t[window], np.log(amplitude[window]), 1)[0]
    return float(-slope), amplitude


# -- where stalled runs rest --------------------------------------------------------------------

EQUILIBRIUM_CLASSES = ("stable", "saddle")
"""How :func:`classify_end_states` labels the end state of a run that did not reach consensus:
``"stable"`` (no eigenvalue of the linearization with a positive real part beyond the verdict's
tolerance: the run rests at a stable, or marginally stable, non-consensus equilibrium) or
``"saddle"`` (an unstable direction: a longer horizon, or any perturbation, would leave it)."""


def end_states(scenario: Scenario, seeds) -> np.ndarray:
    """The poses ``(R, n, 4, 4)`` at the horizon of the runs of ``scenario`` with ``seeds``.

    The runs (``scenario`` with its seed replaced; kinematic level, fixed graphs) are integrated
    together as one :class:`~drake_consensus.systems.KinematicEnsemble` with the scenario's
    integrator (every run meets its own error test, docs/early_stop.md), no early stop.
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        return np.zeros((0, scenario.num_agents, 4, 4))
    realizations = [realize(dataclasses.replace(scenario, seed=s), warn=False) for s in seeds]
    ensemble = make_ensemble(
        scenario.law, realizations, horizon=scenario.horizon, log_period=scenario.horizon
    )
    simulator = Simulator(ensemble)
    ApplySimulatorConfig(scenario.integrator.to_simulator_config(), simulator)
    simulator.AdvanceTo(scenario.horizon)
    return ensemble.GetPoses(simulator.get_context())


def classify_end_states(scenario: Scenario, seeds, poses=None) -> list[dict]:
    """Linearize the closed loop at the end state of each run (``seeds``) and classify it.

    ``poses (R, n, 4, 4)``: the end states if known, else :func:`end_states`. Returns one dict
    per run: ``seed``, ``equilibrium`` (:data:`EQUILIBRIUM_CLASSES`), ``verdict``,
    ``max_real_part`` (1/s, of the disagreement spectrum) and ``residual`` (``max |f0|``: how
    close the end state is to an equilibrium).
    """
    seeds = [int(s) for s in seeds]
    poses = end_states(scenario, seeds) if poses is None else np.asarray(poses, dtype=float)
    out = []
    for seed, G in zip(seeds, poses, strict=True):
        run = dataclasses.replace(scenario, seed=seed)
        lin = linearize_closed_loop(build_closed_loop(run, realize(run, warn=False)), G)
        max_re = -lin.rate
        out.append(
            dict(
                seed=seed,
                equilibrium="saddle" if lin.verdict == "unstable" else "stable",
                verdict=lin.verdict,
                max_real_part=max_re,
                residual=float(np.abs(lin.f0).max()),
            )
        )
    return out


# -- sweeps -------------------------------------------------------------------------------------


def consensus_angle_sweep(
    scenario: Scenario, angles, *, realization=None, loop: ClosedLoop | None = None
) -> np.ndarray:
    """``max Re lambda`` (1/s) of the disagreement spectrum at the consensus points of
    ``scenario`` whose common rotation has each angle of ``angles`` (rad;
    :func:`consensus_poses`: about the axis of agent 1's (index 0) initial ``R~_0``). The closed
    loop is built once (or ``loop``, :func:`build_closed_loop` of the scenario and
    ``realization``, is reused)."""
    if realization is None:
        realization = realize(scenario, warn=False)
    if loop is None:
        loop = build_closed_loop(scenario, realization)
    out = []
    for angle in np.asarray(angles, dtype=float).ravel():
        lin = linearize_closed_loop(loop, consensus_poses(realization, float(angle)))
        out.append(-lin.rate)
    return np.array(out)
