"""Region warnings: where a realization leaves the assumptions of the paper's propositions.

A valid scenario may start outside the region (or on a graph) for which the paper proves
convergence; :func:`region_warnings` says why, citing the proposition by its number in the
paper. The paper numbers its definitions, propositions, remarks, the lemma and the theorem with
one shared counter (Automatica's document class declares them all on the ``thm`` counter), in
order of appearance:

=========================  ==========================================================
Proposition 8              law (9): fixed strongly connected graph, R_i in B_{pi/2}(I)
Proposition 9              law (10): fixed quasi-strongly connected graph, q < pi/4
Proposition 11             law (11): q < r, uniformly strongly connected graph
Proposition 14             law (12): q < r/2, iff uniformly quasi-strongly connected
Theorem 16                 the change of coordinates of the relative law
Proposition 20             exponential rate of law (12)
Proposition 23             law (14): uniformly quasi-strongly connected graph
Proposition 24             torque law (18): strongly connected graph, ball B_{q,6}, q < pi
Proposition 26             torque law (19): quasi-strongly connected graph, r1 < r/2, gain
Proposition 27             force law (20): translation consensus
=========================  ==========================================================

Custom laws (``law.kind: custom``) are not the paper's: no proposition, no warning.
"""

import math

import numpy as np

from .. import dynamic_laws, graphs
from ..lie import so3_angle, so3_log
from ..representations import get_representation
from ._kinds import FIXED_GRAPH_KINDS


class ScenarioWarning(UserWarning):
    """A scenario is valid but leaves the region where a proposition of the paper applies."""


def region_warnings(s, realization) -> list[str]:
    """Human-readable reasons why the paper's guarantees may not apply to this realization.

    ``s`` is the (validated) ``Scenario``, ``realization`` its ``Realization``.
    """
    if s.level == "dynamic":
        return _dynamic_warnings(s, realization)
    return _kinematic_warnings(s, realization)


def connectivity_warning(A: np.ndarray, needs: str, reference: str) -> str | None:
    """The warning when the graph ``A`` is not ``needs`` connected, else None.

    ``needs`` is ``"strongly"`` or ``"quasi-strongly"``; ``reference`` names the proposition and
    the law (``"Proposition 24 (torque law (18))"``). The message says what the graph is.
    """
    qsc = graphs.is_quasi_strongly_connected(A)
    if graphs.is_strongly_connected(A) if needs == "strongly" else qsc:
        return None
    kind = "quasi-strongly connected" if qsc else "not quasi-strongly connected"
    return (
        f"{reference} needs a {needs} connected graph, this one is {kind}: convergence is not "
        "guaranteed by the paper"
    )


# -- kinematic level ----------------------------------------------------------------------------


def _kinematic_law(law):
    """``(reference, graph need, radius, relative, region text)`` of the proposition for
    ``law``, or None (custom laws, no rotation law and no relative translation law).

    ``radius`` (or None) bounds the initial rotations ``max_i d(I, R~_i)``; ``relative`` laws
    are invariant under a common rotation.
    """
    if law.kind == "first_absolute":
        return "Proposition 8 (law (9))", "strongly", math.pi / 2, False, "B_{pi/2}(I)"
    if law.kind == "first_relative":
        return "Proposition 9 (law (10))", "quasi-strongly", math.pi / 4, True, "q < pi/4"
    if law.kind != "second":
        return None
    if law.rotation in ("absolute", "feedback_linearized"):
        r = get_representation(law.representation).injectivity_radius
        reference = f"Proposition 11 (law (11), representation {law.representation!r})"
        return reference, "strongly", r, False, f"q < r = {r:.4g}"
    if law.rotation == "relative":
        r = get_representation(law.representation).injectivity_radius
        reference = f"Proposition 14 (law (12), representation {law.representation!r})"
        return reference, "quasi-strongly", r / 2, True, f"q < r/2 = {r / 2:.4g}"
    if law.translation == "relative":
        return "Proposition 23 (law (14))", "quasi-strongly", None, False, ""
    return None


def _kinematic_warnings(s, realization) -> list[str]:
    """Initial rotations outside the proposition's ball; a fixed graph that is not
    quasi-strongly connected; the absolute translation law (13).

    Only a graph without a centre (not quasi-strongly connected) warns: there no law can reach
    consensus (Proposition 14 is an "if and only if"), while the paper's own experiments run
    the laws whose propositions ask for strong connectivity on quasi-strongly connected graphs.
    """
    messages = []
    assumptions = _kinematic_law(s.law)
    if assumptions is not None:
        reference, needs, radius, relative, region = assumptions
        if radius is not None:
            R = realization.formation_coordinates()[:, :3, :3]
            q = float(np.max(so3_angle(R, check=False)))
            inside = q < radius
            if not inside and relative:
                # relative laws are invariant under a common rotation Q: try Q = R~_k
                pairwise = so3_angle(np.swapaxes(R, -1, -2)[:, None] @ R[None, :], check=False)
                inside = bool(np.min(pairwise.max(axis=1)) < radius)
            if not inside:
                messages.append(
                    f"initial rotations (of G~ = G G*^-1) reach {q:.4g} rad from the identity: "
                    f"{reference} needs {region}; convergence is not guaranteed"
                )
        A = realization.initial_adjacency
        if s.graph.kind in FIXED_GRAPH_KINDS and not graphs.is_quasi_strongly_connected(A):
            messages.append(connectivity_warning(A, needs, reference))
    if s.law.kind == "second" and s.law.translation == "absolute":
        messages.append(
            "law (13) (translation: absolute) does not guarantee translation consensus in general "
            "(see the paper's counterexample in Section 'Translations')"
        )
    return messages


# -- dynamic level ------------------------------------------------------------------------------


def _dynamic_warnings(s, realization) -> list[str]:
    """Why Proposition 24 ((18)), 26 ((19)) or 27 ((20)) may not apply to this realization.

    Evaluated on the formation coordinates (``R~_i``, ``omega~_i = R_i* omega_i``; the poses
    and velocities themselves without a formation), with the balls read as norm balls:

    * (18): Proposition 24 needs a strongly connected graph and
      ``max_i |(x_i, omega-bar_i)| < pi``;
    * (19): Proposition 26 needs a quasi-strongly connected graph, ``r1 = max_i |x_i| < r/2``
      (``r`` the injectivity radius of the representation; the law is invariant under a common
      rotation, so the smallest ``r1`` over re-centrings ``R_k^T R_i`` counts) and a gain above
      the sufficient bound ``k_i > q / (r/2 - r1)``, ``q = max_i |omega-bar'_i|``. The proof's
      ``k >= q r2 / (r2 - r1)`` is not sufficient for r2 < 1 (docs/paper_notes.md).

    The force law (20) converges for every initial condition on a quasi-strongly connected graph
    (Proposition 27).
    """
    messages = []
    law = s.dynamic.law
    A = realization.initial_adjacency
    G = realization.initial_poses
    xi = realization.initial_velocities
    omega, v = xi[:, :3], xi[:, 3:]
    if realization.formation is not None:
        G, omega, v = dynamic_laws.formation_coordinates(G, omega, v, realization.formation)
    R = G[:, :3, :3]
    if law.rotation == "absolute":
        reference = "Proposition 24 (torque law (18))"
        messages.append(connectivity_warning(A, "strongly", reference))
        x = so3_log(R, check=False)
        w_bar = dynamic_laws.omega_bar(R, omega, A)
        radius = float(np.sqrt((x**2).sum(axis=1) + (w_bar**2).sum(axis=1)).max())
        if radius >= math.pi:
            messages.append(
                f"initial max_i |(x_i, omega-bar_i)| = {radius:.4g} >= pi: {reference} needs "
                "the ball B_{q,6}, q < pi"
            )
    elif law.rotation == "relative":
        reference = f"Proposition 26 (torque law (19), representation {law.representation!r})"
        messages.append(connectivity_warning(A, "quasi-strongly", reference))
        half = get_representation(law.representation).injectivity_radius / 2
        centred = np.swapaxes(R, -1, -2)[:, None] @ R[None, :]  # [k, i] = R_k^T R_i
        r1 = min(
            float(so3_angle(R, check=False).max()),
            float(so3_angle(centred, check=False).max(axis=1).min()),
        )
        q = float(
            np.linalg.norm(
                dynamic_laws.omega_bar_relative(R, omega, A, law.representation), axis=1
            ).max()
        )
        if r1 >= half:
            messages.append(
                f"initial rotations reach r1 = {r1:.4g} rad (after the best common rotation): "
                f"{reference} needs r1 < r/2 = {half:.4g}"
            )
        elif law.rotation_gain <= q / (half - r1):
            messages.append(
                f"dynamic.law.rotation_gain = {law.rotation_gain:g} is not above the sufficient "
                f"bound q / (r/2 - r1) = {q / (half - r1):.4g} of {reference} (q = max_i "
                f"|omega-bar'_i(0)| = {q:.4g}, r1 = {r1:.4g}, r/2 = {half:.4g}): the invariance "
                "of the ball, hence convergence, is not guaranteed"
            )
    if law.translation == "force":
        messages.append(
            connectivity_warning(A, "quasi-strongly", "Proposition 27 (force law (20))")
        )
    return [message for message in messages if message is not None]
