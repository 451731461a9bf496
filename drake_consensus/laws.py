"""Kinematic consensus laws (9)-(14), the feedback-linearized law and the formation maps.

Every law is a pure function of all agents' data at one instant and returns the body twists
``xi (n, 6) = [omega_i; v_i]`` (docs/conventions.md: expressed in F_i, ``dG_i/dt = G_i xi_i^``).
The graph ``A`` is a dense ``(n, n)`` adjacency matrix (rows are receivers, ``a_ij > 0`` iff
agent i uses information from j, self-loops required) or an
:class:`~drake_consensus.edges.EdgeList`.

The laws (paper, Section 4):

* (9)  ``xi_i = sum_j a_ij ((G_j - G_i) + (G_i^-1 - G_j^-1))``  -- :func:`first_law_absolute`
* (10) ``xi_i = sum_j a_ij (G_ij - G_ij^-1)``, ``G_ij = G_i^-1 G_j`` -- :func:`first_law_relative`
* (11) ``omega_i = sum_j a_ij (y_j - y_i)``, ``y_i = f(R_i)``   -- :func:`rotation_law_absolute`
* (12) ``omega_i = sum_j a_ij y_ij``, ``y_ij = f(R_i^T R_j)``   -- :func:`rotation_law_relative`
* (13) ``v_i = sum_j a_ij (T_j - T_i)`` (world differences used as a body velocity: the
  paper's counterexample, Section 6.2)                         -- :func:`translation_law_absolute`
* (14) ``v_i = sum_j a_ij T_ij = sum_j a_ij R_i^T (T_j - T_i)`` -- :func:`translation_law_relative`
* feedback linearization (the remark after the convergence proof for (11), Section 6.1):
  ``omega_i = L_{y_i}^-1 sum_j a_ij (y_j - y_i)`` -- :func:`feedback_linearized_rotation_law`.

The 4x4 sums of (9) and (10) lie in se(3): their rotation blocks are ``(R_j - R_j^T) - (R_i -
R_i^T)`` and ``R_ij - R_ij^T``, so their angular parts are the laws (11) and (12) with the
``"sin"`` representation ``y = (R - R^T)^vee = 2 sin(theta) u`` (the proofs of the results
for the first laws, Section 5). Their translation parts are
``sum_j a_ij ((I + R_j^T) T_j - (I + R_i^T) T_i)`` and ``sum_j a_ij (R_i^T + R_j^T)(T_j - T_i)``.

Formation (Section 3.2): ``G~_i = G_i G_i*^-1`` (:func:`to_formation_coordinates`) obeys
``dG~_i/dt = G~_i xi~_i`` with ``xi~_i = G_i* xi_i G_i*^-1``; consensus in the ``G~_i`` is the
formation ``G_i^-1 G_j = G_i*^-1 G_j*``. A consensus law evaluated on the ``G~`` gives ``xi~``,
mapped back by :func:`twist_from_formation_twist`.

:class:`LawSpec` names a law (it is the scenario's ``law:`` block; ``kind="custom"`` names a
researcher's own law ``f(G, edges) -> twists``, :mod:`~drake_consensus.custom_laws`, and
:func:`register_law` registers one by name) and :func:`evaluate_law` is the single unchecked
evaluation entry point of built-in and custom laws alike; :func:`evaluate_law_packed` is the
same on the packed pose bus, read in place (what the leaf systems call). The kernel touches only the
agents in the edge list and uses the structure the :class:`~drake_consensus.edges.EdgeList`
derives once (agent set, edge positions, reduction slices), so its cost per evaluation is a
fixed number of vectorized operations over the edges.
"""

# No ``from __future__ import annotations``: pydrake's yaml_load_typed reads the dataclass field
# types and does not resolve string annotations (it would treat ``"str"`` as a nested schema).
import dataclasses

import numpy as np

from ._checks import (
    as_float_array,
    check_choice,
    check_pose_stack,
    check_poses,
    check_positive,
    check_rotation_stack,
    check_trailing_shape,
)
from .custom_laws import register_law, resolve_law_function
from .edges import EdgeList
from .graphs import check_adjacency
from .layout import POSE_SIZE
from .lie import cross, matvec, project_to_rotation
from .representations import REPRESENTATIONS, Representation, get_representation
from .scalars import (
    OBJECT_DTYPE,
    as_scalar_array,
    empty_like_scalars,
    is_object_array,
    solve3,
    value_array,
    zeros_like_scalars,
)

__all__ = [
    "LAW_KINDS",
    "ROTATION_LAWS",
    "TRANSLATION_LAWS",
    "LawSpec",
    "check_formation",
    "check_law_fields",
    "evaluate_law",
    "evaluate_law_packed",
    "feedback_linearized_rotation_law",
    "first_law_absolute",
    "first_law_relative",
    "formation_twist_from_twist",
    "from_formation_coordinates",
    "register_law",
    "rotation_law_absolute",
    "rotation_law_relative",
    "to_formation_coordinates",
    "translation_law_absolute",
    "translation_law_relative",
    "twist_from_formation_twist",
]

LAW_KINDS = ("first_absolute", "first_relative", "second", "custom")
"""``LawSpec.kind``: law (9), law (10), the second laws (11)-(14) chosen part by part, or a
custom law (``LawSpec.function``, see :mod:`drake_consensus.custom_laws`)."""
ROTATION_LAWS = ("absolute", "relative", "feedback_linearized", "none")
"""``LawSpec.rotation`` for ``kind="second"``: (11), (12), feedback-linearized (11), omega = 0."""
TRANSLATION_LAWS = ("absolute", "relative", "none")
"""``LawSpec.translation`` for ``kind="second"``: (13), (14), v = 0."""

_PROJECTION_TOLERANCE = 1e-9
"""Measured rotations with ``max |R^T R - I| > this`` are projected to SO(3) (second laws)."""

_EQUATION = {
    "first_absolute": "(9)",
    "first_relative": "(10)",
    "absolute": "(11)",
    "relative": "(12)",
    "feedback_linearized": "(11) feedback-linearized",
}
_TRANSLATION_EQUATION = {"absolute": "(13)", "relative": "(14)"}


# ----------------------------------------------------------------------------------------------
# LawSpec
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass
class LawSpec:
    """Which kinematic law to use, with its gains (the scenario's ``law:`` block).

    Loadable with ``pydrake.common.yaml.yaml_load_typed(schema=LawSpec, ...)``. The fields are
    not checked on construction (yaml_load_typed sets them after constructing the defaults):
    call :meth:`validate`.

    Attributes:
        kind: ``"first_absolute"`` (9), ``"first_relative"`` (10), ``"second"`` (11)-(14) or
            ``"custom"`` (the law ``function`` names).
        rotation: for ``"second"``: ``"absolute"`` (11), ``"relative"`` (12),
            ``"feedback_linearized"`` (remark in Section 6.1) or ``"none"`` (omega = 0).
        translation: for ``"second"``: ``"absolute"`` (13), ``"relative"`` (14) or ``"none"``.
        representation: a ``representations.REPRESENTATIONS`` name, used by the second
            rotation laws (the first laws always use ``(R - R^T)^vee``).
        rotation_gain: positive factor on omega (1/s).
        translation_gain: positive factor on v (1/s). Both gains multiply the consensus
            twist of every kind; in formation mode they multiply the formation twist
            ``xi~`` before it is mapped back, so that ``G~`` follows the gained consensus law.
        function: for ``"custom"`` only (empty otherwise): the law ``f(G, edges) -> twists``
            as ``"package.module:function"``, ``"path/to/file.py:function"`` or a name given
            to :func:`register_law` (:mod:`drake_consensus.custom_laws`). It sees the poses
            (in formation coordinates when a formation is set) as the built-in laws do, and
            the gains and formation map apply to its twists as to theirs.
    """

    kind: str = "first_absolute"
    rotation: str = "relative"
    translation: str = "relative"
    representation: str = "axis_angle"
    rotation_gain: float = 1.0
    translation_gain: float = 1.0
    function: str = ""

    def validate(self, path: str = "LawSpec") -> "LawSpec":
        """Raise ValueError naming the first bad field; return ``self``.

        Messages start with the field's key path ``f"{path}.{field}"`` (a scenario passes
        ``path="law"``).
        """
        check_choice(self.kind, LAW_KINDS, f"{path}.kind")
        check_law_fields(self, path, rotations=ROTATION_LAWS, translations=TRANSLATION_LAWS)
        if self.kind == "custom":
            resolve_law_function(self.function, key=f"{path}.function")
        elif self.function != "":
            raise ValueError(
                f"{path}.function is {self.function!r}, but {path}.kind is {self.kind!r}: a "
                f"function is used with {path}.kind 'custom' only (leave it empty)"
            )
        return self

    def describe(self) -> str:
        """A short label: ``"law (9)"``, ``"laws (12)+(14), axis_angle"``,
        ``"custom law mymodule:my_law"``; gains if not 1."""
        if self.kind in ("first_absolute", "first_relative"):
            text = f"law {_EQUATION[self.kind]}"
        elif self.kind == "custom":
            text = f"custom law {self.function}"
        else:
            parts = []
            if self.rotation != "none":
                parts.append(_EQUATION.get(self.rotation, repr(self.rotation)))
            if self.translation != "none":
                parts.append(_TRANSLATION_EQUATION.get(self.translation, repr(self.translation)))
            if not parts:
                text = "no law (zero twist)"
            else:
                text = ("laws " if len(parts) > 1 else "law ") + "+".join(parts)
            if self.rotation != "none":
                text += f", {self.representation}"
        gains = []
        if self.rotation_gain != 1.0:
            gains.append(f"rotation gain {self.rotation_gain:g}")
        if self.translation_gain != 1.0:
            gains.append(f"translation gain {self.translation_gain:g}")
        return ", ".join([text, *gains])


def check_law_fields(spec, path: str, *, rotations, translations) -> None:
    """Validate the fields a kinematic :class:`LawSpec` and a ``dynamic_laws.DynamicLawSpec``
    share: ``rotation`` in ``rotations``, ``translation`` in ``translations``,
    ``representation`` a ``REPRESENTATIONS`` name, positive ``rotation_gain`` and
    ``translation_gain``. Messages start with ``f"{path}.{field}"``.
    """
    check_choice(spec.rotation, rotations, f"{path}.rotation")
    check_choice(spec.translation, translations, f"{path}.translation")
    get_representation(spec.representation, key=f"{path}.representation")
    check_positive(spec.rotation_gain, f"{path}.rotation_gain")
    check_positive(spec.translation_gain, f"{path}.translation_gain")


# ----------------------------------------------------------------------------------------------
# Small batched helpers
# ----------------------------------------------------------------------------------------------


def _transpose(R):
    return np.swapaxes(R, -1, -2)


def _tmatvec(R, p):
    """``R^T @ p`` for batches ``(..., 3, 3)``, ``(..., 3)``."""
    return matvec(_transpose(R), p)


def _vee_skew2(M):
    """``(M - M^T)^vee`` (= ``2 sin(theta) u`` for a rotation) of ``M (m, 3, 3)``: ``(m, 3)``.

    Equal to ``2 * lie.vee(M)`` bit for bit (scaling by 0.5 and 2 is exact), without its
    validation and stacking.
    """
    out = np.empty((M.shape[0], 3), dtype=object if M.dtype is OBJECT_DTYPE else float)
    np.subtract(M[:, 2, 1], M[:, 1, 2], out=out[:, 0])
    np.subtract(M[:, 0, 2], M[:, 2, 0], out=out[:, 1])
    np.subtract(M[:, 1, 0], M[:, 0, 1], out=out[:, 2])
    return out


def _nearest_rotations(R):
    """``R`` itself where ``max |R^T R - I| <= 1e-9``, else its projection to SO(3).

    An object (AutoDiffXd) ``R`` is checked on its values and must be rotations (the projection
    is not differentiated).
    """
    if is_object_array(R):
        values = value_array(R)
        error = np.abs(_transpose(values) @ values - np.eye(3)).max(axis=(-1, -2))
        if np.any(error > _PROJECTION_TOLERANCE):
            raise ValueError(
                f"rotations with |R^T R - I| = {error.max():.3g} > {_PROJECTION_TOLERANCE:g}: "
                "the second laws project them to SO(3), which is not differentiated; linearize "
                "at exact rotations"
            )
        return R
    error = np.abs(_transpose(R) @ R - np.eye(3)).max(axis=(-1, -2))
    bad = error > _PROJECTION_TOLERANCE
    if np.any(bad):
        R = R.copy()
        R[bad] = project_to_rotation(R[bad])
    return R


def _representation_vectors(rep: Representation, R):
    """``y = f(R)`` of exact rotations; ``"sin"`` is ``(R - R^T)^vee`` by definition (fast path)."""
    if rep is REPRESENTATIONS["sin"]:
        return _vee_skew2(R)
    return rep.from_rotation(R, check=False)


def _formation_coordinates(R, T, R_star, T_star):
    """``G~ = G G*^-1`` as ``(R~, T~)``: ``R~ = R R*^T``, ``T~ = T - R~ T*``; no validation.

    The one implementation of the map: the law kernel, :func:`to_formation_coordinates` and
    the dynamic level (``dynamic_laws.formation_coordinates``) use it.
    """
    R_t = R @ _transpose(R_star)
    return R_t, T - matvec(R_t, T_star)


def _from_formation_twist(omega_t, v_t, R_star, T_star):
    """``xi = G*^-1 xi~ G*``: ``omega = R*^T omega~``, ``v = R*^T (omega~ x T* + v~)``."""
    return np.concatenate(
        [_tmatvec(R_star, omega_t), _tmatvec(R_star, cross(omega_t, T_star) + v_t)], axis=-1
    )


def _to_formation_twist(omega, v, R_star, T_star):
    """``xi~ = G* xi G*^-1``: ``omega~ = R* omega``, ``v~ = R* v - omega~ x T*``."""
    omega_t = matvec(R_star, omega)
    return np.concatenate([omega_t, matvec(R_star, v) - cross(omega_t, T_star)], axis=-1)


# ----------------------------------------------------------------------------------------------
# The kernel: all laws over an edge list, touching only the agents in it
# ----------------------------------------------------------------------------------------------


def _law_twists(
    kind: str,
    rotation: str,
    translation: str,
    rep: Representation | None,
    R,
    T,
    edges: EdgeList,
    G_star=None,
    rotation_gain: float = 1.0,
    translation_gain: float = 1.0,
) -> np.ndarray:
    """Twists ``(n, 6)`` of a law; rows of non-receivers are zero. No validation.

    Gains scale the consensus twist (``xi~`` in formation mode, before it is mapped back).
    """
    n = edges.num_agents
    m = edges.num_edges
    if m == 0:
        return np.zeros((n, 6))
    if edges.covers_all_agents:
        # Every agent appears: no compaction, edges index the agents directly.
        r, s = edges.receivers, edges.senders
        R_c, T_c = R[:n], T[:n]
        if G_star is not None:
            G_star = np.asarray(G_star, dtype=float)
            Rs, Ts = G_star[:n, :3, :3], G_star[:n, :3, 3]
    else:
        agents = edges.agents()
        r, s = edges.positions  # positions of receivers / senders in `agents`
        R_c = R.take(agents, axis=0)
        T_c = T.take(agents, axis=0)
        if G_star is not None:
            G_star = np.asarray(G_star, dtype=float)
            G_star = G_star.take(agents, axis=0)
            Rs, Ts = G_star[:, :3, :3], G_star[:, :3, 3]
    if G_star is not None:
        R_c, T_c = _formation_coordinates(R_c, T_c, Rs, Ts)  # G~ = G G*^-1

    y_c = None
    if kind == "first_absolute":
        # G - G^-1 per agent: rotation block R - R^T, translation T + R^T T
        ad = R_c.dtype is OBJECT_DTYPE or T_c.dtype is OBJECT_DTYPE
        phi = np.empty((R_c.shape[0], 6), dtype=object if ad else float)
        phi[:, :3] = _vee_skew2(R_c)
        np.add(T_c, _tmatvec(R_c, T_c), out=phi[:, 3:])
        values = phi.take(s, axis=0)
        values -= phi.take(r, axis=0)
    elif kind == "first_relative":
        values = empty_like_scalars((m, 6), R_c, T_c)
        R_i, R_j = R_c.take(r, axis=0), R_c.take(s, axis=0)
        dT = T_c.take(s, axis=0) - T_c.take(r, axis=0)
        # G_ij - G_ij^-1 with G_ij^-1 := G_j^-1 G_i
        values[:, :3] = _vee_skew2(_transpose(R_i) @ R_j)
        values[:, 3:] = _tmatvec(R_i, dT) + _tmatvec(R_j, dT)
    elif kind == "second":
        values = zeros_like_scalars((m, 6), R_c, T_c)
        if rotation != "none" or translation == "relative":
            R_c = _nearest_rotations(R_c)
        if rotation in ("absolute", "feedback_linearized"):
            y_c = _representation_vectors(rep, R_c)
            values[:, :3] = y_c.take(s, axis=0) - y_c.take(r, axis=0)
        elif rotation == "relative":
            R_ij = _transpose(R_c.take(r, axis=0)) @ R_c.take(s, axis=0)
            values[:, :3] = _representation_vectors(rep, R_ij)
        elif rotation != "none":
            check_choice(rotation, ROTATION_LAWS, "LawSpec.rotation")
        if translation == "absolute":
            values[:, 3:] = T_c.take(s, axis=0) - T_c.take(r, axis=0)
        elif translation == "relative":
            dT = T_c.take(s, axis=0) - T_c.take(r, axis=0)
            values[:, 3:] = _tmatvec(R_c.take(r, axis=0), dT)
        elif translation != "none":
            check_choice(translation, TRANSLATION_LAWS, "LawSpec.translation")
    else:
        check_choice(kind, LAW_KINDS, "LawSpec.kind")

    values *= edges.weights[:, None]
    xi = edges.sum_by_receiver(values)

    receivers = None
    if rotation == "feedback_linearized" and kind == "second":
        receivers, first = edges.first_edges
        y_i = y_c[r[first]]
        try:
            L = rep.jacobian(y_i)
        except ValueError as error:
            radius = np.linalg.norm(y_i, axis=-1)
            k = int(np.argmax(radius))
            where = " (in formation coordinates G~ = G G*^-1)" if G_star is not None else ""
            raise ValueError(
                f"feedback-linearized law: agent {int(receivers[k])} has |y_i| = "
                f"{radius[k]:.6g}{where}, outside the open image ball of the {rep.name!r} "
                f"representation, where L_y is not invertible: {error}"
            ) from None
        if is_object_array(xi) or is_object_array(L):
            xi[receivers, :3] = solve3(L, xi[receivers, :3])
        else:
            xi[receivers, :3] = np.linalg.solve(L, xi[receivers, :3, None])[..., 0]
    if rotation_gain != 1.0:
        xi[:, :3] *= rotation_gain
    if translation_gain != 1.0:
        xi[:, 3:] *= translation_gain
    if G_star is not None:
        if receivers is None:
            receivers, first = edges.first_edges
        k = r[first]
        xi[receivers] = _from_formation_twist(xi[receivers, :3], xi[receivers, 3:], Rs[k], Ts[k])
    return xi


def evaluate_law(spec: LawSpec, G, edges: EdgeList, G_star=None) -> np.ndarray:
    """Twists ``(n, 6)`` of the law ``spec`` at poses ``G (n, 4, 4)`` over ``edges``.

    The unchecked fast path of the leaf systems: ``spec`` is not validated (call
    :meth:`LawSpec.validate` once, when building) except that unknown names raise. Only the
    agents that appear in ``edges`` are read, so the edges into one agent
    (``edges.neighbourhood(i)``) cost O(deg_i) and give row i of the law over all edges, bit
    for bit; rows of agents without edges are zero. A custom law (``kind="custom"``) is called
    as ``f(G, edges)`` (:mod:`~drake_consensus.custom_laws`); a wrong shape, a non-finite row
    of a receiver or an exception inside it is a ValueError naming the reference and the
    agents.

    ``G`` may hold measured, noisy matrices that are not in SE(3): laws (9), (10) use them as
    they are (with ``G^-1 := [[R^T, -R^T T], [0, 1]]``) and return the skew part of the rotation
    block; the second laws first project rotations that are not rotations to 1e-9.

    ``G`` may also be an object array of AutoDiffXd scalars (the leaf systems' AutoDiffXd
    instantiations): every law then returns object twists with their derivatives (rotations
    must be exact there, and a custom law must itself accept object arrays).

    With ``G_star (n, 4, 4)`` (the desired poses G_i*), the law is evaluated on the formation
    coordinates ``G~_i = G_i G_i*^-1``, its gains applied to ``xi~`` and the result mapped back
    with ``xi_i = G_i*^-1 xi~_i G_i*``.
    """
    if not isinstance(edges, EdgeList):
        edges = EdgeList.from_adjacency(edges, check=False)
    G = as_scalar_array(G)
    return _evaluate(spec, G[:, :3, :3], G[:, :3, 3], edges, G_star)


def evaluate_law_packed(spec: LawSpec, poses, edges: EdgeList, G_star=None) -> np.ndarray:
    """:func:`evaluate_law` on packed poses: the pose bus ``(12 n,)`` or its rows ``(n, 12)``.

    ``poses`` holds ``[R_i.ravel() (row-major), T_i]`` per agent (``layout.pack_poses``, the
    layout of the pose ports), read in place without unpacking to ``(n, 4, 4)``; the leaf
    systems' fast path. Same semantics and the same unchecked contract as :func:`evaluate_law`.
    """
    rows = as_scalar_array(poses).reshape(-1, POSE_SIZE)
    return _evaluate(spec, rows[:, :9].reshape(-1, 3, 3), rows[:, 9:], edges, G_star)


def _evaluate(spec: LawSpec, R, T, edges: EdgeList, G_star) -> np.ndarray:
    """The law ``spec`` at rotations ``R (n, 3, 3)`` and translations ``T (n, 3)``."""
    if spec.kind == "custom":
        return _custom_law_twists(spec, R, T, edges, G_star)
    rep = get_representation(spec.representation) if spec.kind == "second" else None
    return _law_twists(
        spec.kind,
        spec.rotation,
        spec.translation,
        rep,
        R,
        T,
        edges,
        G_star,
        float(spec.rotation_gain),
        float(spec.translation_gain),
    )


def _agents_text(agents) -> str:
    """``"agent 3"``, ``"agents [0, 4]"`` or ``"12 agents ([0, 1, 2, ...])"``."""
    agents = [int(a) for a in agents]
    if len(agents) == 1:
        return f"agent {agents[0]}"
    if len(agents) <= 8:
        return f"agents {agents}"
    return f"{len(agents)} agents ({str(agents[:3])[:-1]}, ...])"


def _custom_law_twists(spec: LawSpec, R, T, edges: EdgeList, G_star) -> np.ndarray:
    """Twists ``(n, 6)`` of the custom law ``spec.function``: gains, formation and zero rows of
    non-receivers as for the built-in laws; its output checked."""
    reference = spec.function
    function = resolve_law_function(reference, key="LawSpec.function")
    n = edges.num_agents
    if G_star is not None:
        G_star = np.asarray(G_star, dtype=float)
        Rs, Ts = G_star[:, :3, :3], G_star[:, :3, 3]
        R, T = _formation_coordinates(R, T, Rs, Ts)  # G~ = G G*^-1
    G = zeros_like_scalars((n, 4, 4), R, T)
    G[:, :3, :3] = R
    G[:, :3, 3] = T
    G[:, 3, 3] = 1.0
    receivers, _ = edges.first_edges
    expected = f"body twists [omega; v] of shape (n, 6) = ({n}, 6)"
    try:
        out = function(G, edges)
    except Exception as error:
        raise ValueError(
            f"custom law {reference!r} raised {type(error).__name__} when evaluated for "
            f"{_agents_text(receivers)}: {error} (expected f(G, edges) -> {expected})"
        ) from error
    try:
        # a copy: the rows of non-receivers are zeroed below (AutoDiffXd twists stay objects)
        xi = np.array(out, dtype=object if is_object_array(G) else float)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"custom law {reference!r} returned {type(out).__name__} for "
            f"{_agents_text(receivers)}, expected {expected}"
        ) from error
    if xi.shape != (n, 6):
        raise ValueError(
            f"custom law {reference!r} returned shape {xi.shape} for {_agents_text(receivers)}, "
            f"expected {expected}"
        )
    finite = np.isfinite(value_array(xi[receivers])).all(axis=1)
    if not finite.all():
        bad = receivers[~finite]
        raise ValueError(
            f"custom law {reference!r} returned non-finite twists for {_agents_text(bad)}: "
            f"row {int(bad[0])} is {xi[bad[0]].tolist()}, expected finite {expected}"
        )
    used = np.zeros(n, dtype=bool)
    used[receivers] = True
    xi[~used] = 0.0
    if spec.rotation_gain != 1.0:
        xi[:, :3] *= float(spec.rotation_gain)
    if spec.translation_gain != 1.0:
        xi[:, 3:] *= float(spec.translation_gain)
    if G_star is not None:
        xi[receivers] = _from_formation_twist(
            xi[receivers, :3], xi[receivers, 3:], Rs[receivers], Ts[receivers]
        )
    return xi


# ----------------------------------------------------------------------------------------------
# Public (checked) laws
# ----------------------------------------------------------------------------------------------


def _edges_for(A, num_agents: int, what: str, check: bool) -> EdgeList:
    """An EdgeList of ``A`` (dense or EdgeList) for ``num_agents`` agents."""
    if isinstance(A, EdgeList):
        if A.num_agents != num_agents:
            raise ValueError(
                f"A is an EdgeList of {A.num_agents} agents, but {what} holds {num_agents} agents"
            )
        return A
    if check:
        A = check_adjacency(A)
        if A.shape[0] != num_agents:
            raise ValueError(
                f"A has shape {A.shape}, but {what} holds {num_agents} agents: expected "
                f"({num_agents}, {num_agents})"
            )
    return EdgeList.from_adjacency(A, check=False)


def _poses(G, check: bool, name: str = "G") -> np.ndarray:
    """Checked poses, or (``check=False``) float64 / AutoDiffXd object arrays as they are."""
    return check_pose_stack(G, name) if check else as_scalar_array(G)


def _rotations(R, check: bool, name: str = "R") -> np.ndarray:
    return check_rotation_stack(R, name) if check else as_scalar_array(R)


def _pose_law(kind, rotation, translation, G, A, check):
    G = _poses(G, check)
    edges = _edges_for(A, G.shape[0], f"G (shape {G.shape})", check)
    return _law_twists(kind, rotation, translation, None, G[:, :3, :3], G[:, :3, 3], edges)


def _rotation_law(rotation, R, A, representation, check):
    rep = get_representation(representation)
    R = _rotations(R, check)
    edges = _edges_for(A, R.shape[0], f"R (shape {R.shape})", check)
    return _law_twists("second", rotation, "none", rep, R, np.zeros((R.shape[0], 3)), edges)


def first_law_absolute(G, A, *, check: bool = True) -> np.ndarray:
    """Law (9): ``xi_i = sum_j a_ij ((G_j - G_i) + (G_i^-1 - G_j^-1))``, twists ``(n, 6)``.

    ``omega_i = sum_j a_ij (y_j - y_i)`` with ``y = (R - R^T)^vee`` and
    ``v_i = sum_j a_ij ((I + R_j^T) T_j - (I + R_i^T) T_i)``.
    ``G``: poses ``(n, 4, 4)``; ``A``: ``(n, n)`` adjacency or EdgeList.
    """
    return _pose_law("first_absolute", "none", "none", G, A, check)


def first_law_relative(G, A, *, check: bool = True) -> np.ndarray:
    """Law (10): ``xi_i = sum_j a_ij (G_ij - G_ij^-1)``, ``G_ij = G_i^-1 G_j``; twists ``(n, 6)``.

    ``omega_i = sum_j a_ij (R_ij - R_ij^T)^vee`` and
    ``v_i = sum_j a_ij (R_i^T + R_j^T)(T_j - T_i)``. Uses relative poses only.
    """
    return _pose_law("first_relative", "none", "none", G, A, check)


def rotation_law_absolute(R, A, representation="axis_angle", *, check: bool = True) -> np.ndarray:
    """Law (11): ``omega_i = sum_j a_ij (y_j - y_i)``, ``y_i = f(R_i)``; ``v_i = 0``. ``(n, 6)``.

    ``R``: absolute rotations ``R_i = R_WBi`` ``(n, 3, 3)``; ``representation``: a
    ``REPRESENTATIONS`` name or a Representation.
    """
    return _rotation_law("absolute", R, A, representation, check)


def rotation_law_relative(R, A, representation="axis_angle", *, check: bool = True) -> np.ndarray:
    """Law (12): ``omega_i = sum_j a_ij f(R_i^T R_j)``; ``v_i = 0``. Twists ``(n, 6)``."""
    return _rotation_law("relative", R, A, representation, check)


def feedback_linearized_rotation_law(
    R, A, representation="axis_angle", *, check: bool = True
) -> np.ndarray:
    """``omega_i = L_{y_i}^-1 sum_j a_ij (y_j - y_i)`` (remark in Section 6.1); ``v_i = 0``.

    ``L_y`` is ``Representation.jacobian`` (``dy/dt = L_y omega``), so the closed loop is
    ``dy_i/dt = sum_j a_ij (y_j - y_i)``. Raises ValueError naming the agent whose ``y_i`` lies
    outside the open image ball, where ``L_y`` is not invertible.
    """
    return _rotation_law("feedback_linearized", R, A, representation, check)


def translation_law_absolute(G, A, *, check: bool = True) -> np.ndarray:
    """Law (13): ``v_i = sum_j a_ij (T_j - T_i)`` (world-frame differences used as the body
    velocity; the paper's counterexample shows it need not converge); ``omega_i = 0``.
    """
    return _pose_law("second", "none", "absolute", G, A, check)


def translation_law_relative(G, A, *, check: bool = True) -> np.ndarray:
    """Law (14): ``v_i = sum_j a_ij T_ij = sum_j a_ij R_i^T (T_j - T_i)``; ``omega_i = 0``.

    The closed loop is ``dT/dt = -(L kron I) T`` whatever the rotations.
    """
    return _pose_law("second", "none", "relative", G, A, check)


# ----------------------------------------------------------------------------------------------
# Formation maps
# ----------------------------------------------------------------------------------------------


def check_formation(formation, num_agents: int, name: str = "formation") -> np.ndarray | None:
    """The desired poses ``G_i* (n, 4, 4)`` in SE(3) as a read-only copy (None stays None).

    What every controller with a ``formation`` argument keeps (kinematic and dynamic level).
    """
    if formation is None:
        return None
    G_star = check_poses(formation, name)
    if G_star.shape != (num_agents, 4, 4):
        raise ValueError(
            f"{name} must have shape (num_agents, 4, 4) = ({num_agents}, 4, 4) (one desired "
            f"pose per agent), got shape {G_star.shape}"
        )
    G_star = G_star.copy()
    G_star.setflags(write=False)
    return G_star


def _pose_pair(G, G_star, name: str, check: bool):
    if check:
        G = check_poses(G, name)
        G_star = check_poses(G_star, "G_star")
    else:
        G, G_star = as_scalar_array(G), as_scalar_array(G_star)
    if G.shape != G_star.shape:
        raise ValueError(
            f"{name} and G_star must have the same shape (one desired pose per agent), got "
            f"{G.shape} and {G_star.shape}"
        )
    return G, G_star


def to_formation_coordinates(G, G_star, *, check: bool = True) -> np.ndarray:
    """Formation coordinates ``G~_i = G_i G_i*^-1`` of poses ``G`` and desired poses ``G_star``.

    ``G``, ``G_star``: ``(..., 4, 4)`` of one shape; ``R~ = R R*^T`` and ``T~ = T - R~ T*``.
    With ``check=False`` nothing is validated (``G`` may hold measured, noisy matrices).
    """
    G, G_star = _pose_pair(G, G_star, "G", check)
    R_t, T_t = _formation_coordinates(
        G[..., :3, :3], G[..., :3, 3], G_star[..., :3, :3], G_star[..., :3, 3]
    )
    G_t = zeros_like_scalars(G.shape, G, G_star)
    G_t[..., :3, :3] = R_t
    G_t[..., :3, 3] = T_t
    G_t[..., 3, 3] = 1.0
    return G_t


def from_formation_coordinates(G_tilde, G_star, *, check: bool = True) -> np.ndarray:
    """Poses ``G_i = G~_i G_i*`` from formation coordinates ``G~`` (the inverse map)."""
    G_tilde, G_star = _pose_pair(G_tilde, G_star, "G_tilde", check)
    return G_tilde @ G_star


def _twist_pair(xi, G_star, name: str, check: bool):
    if check:
        xi = as_float_array(xi, name)
        check_trailing_shape(xi, (6,), name)
        G_star = check_poses(G_star, "G_star")
        if xi.shape[:-1] != G_star.shape[:-2]:
            raise ValueError(
                f"{name} (shape {xi.shape}) and G_star (shape {G_star.shape}) must have the same "
                "leading (agent) shape"
            )
    else:
        xi, G_star = as_scalar_array(xi), as_scalar_array(G_star)
    return xi, G_star[..., :3, :3], G_star[..., :3, 3]


def twist_from_formation_twist(xi_tilde, G_star, *, check: bool = True) -> np.ndarray:
    """Body twists ``xi_i = G_i*^-1 xi~_i G_i*`` from formation twists ``xi~ (..., 6)``.

    As 6-vectors: ``omega = R*^T omega~`` and ``v = R*^T (hat(omega~) T* + v~)``.
    """
    xi_tilde, Rs, Ts = _twist_pair(xi_tilde, G_star, "xi_tilde", check)
    return _from_formation_twist(xi_tilde[..., :3], xi_tilde[..., 3:], Rs, Ts)


def formation_twist_from_twist(xi, G_star, *, check: bool = True) -> np.ndarray:
    """Formation twists ``xi~_i = G_i* xi_i G_i*^-1`` of body twists ``xi (..., 6)``.

    As 6-vectors: ``omega~ = R* omega`` and ``v~ = R* v - hat(omega~) T*``.
    """
    xi, Rs, Ts = _twist_pair(xi, G_star, "xi", check)
    return _to_formation_twist(xi[..., :3], xi[..., 3:], Rs, Ts)
