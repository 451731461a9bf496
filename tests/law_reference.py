"""The kinematic laws composed from the public (checked) functions of laws.py.

An oracle for the tests of the evaluation entry point (``laws.evaluate_law``) and of the
controllers, independent of the edge-list kernel's fast path.
"""

from __future__ import annotations

import numpy as np

from drake_consensus import laws

_ROTATION = {
    "absolute": laws.rotation_law_absolute,
    "relative": laws.rotation_law_relative,
    "feedback_linearized": laws.feedback_linearized_rotation_law,
}
_TRANSLATION = {
    "absolute": laws.translation_law_absolute,
    "relative": laws.translation_law_relative,
}


def public_law_twists(spec: laws.LawSpec, G, A) -> np.ndarray:
    """Twists ``(n, 6)`` of the built-in law ``spec`` at poses ``G`` over ``A``, gains applied."""
    if spec.kind == "first_absolute":
        xi = laws.first_law_absolute(G, A)
    elif spec.kind == "first_relative":
        xi = laws.first_law_relative(G, A)
    else:
        xi = np.zeros((len(G), 6))
        if spec.rotation != "none":
            xi += _ROTATION[spec.rotation](G[:, :3, :3], A, spec.representation)
        if spec.translation != "none":
            xi += _TRANSLATION[spec.translation](G, A)
    return xi * np.repeat([spec.rotation_gain, spec.translation_gain], 3)
