"""Law (10) read in the spatial frame, as a custom law: ``dG_i/dt = xi_i^ G_i``.

``xi_i = (w_i, u_i)`` is law (10)'s twist. The body twist that gives the same motion is
``omega_i = R_i^T w_i`` and ``v_i = R_i^T (w_i x T_i + u_i)``, since ``dR/dt = w^ R`` and
``dT/dt = w x T + u``. Used by docs/paper_notes.md ("the paper's 910").
"""

import numpy as np

from drake_consensus import laws, lie

_LAW_10 = laws.LawSpec(kind="first_relative")


def law10_spatial(G, edges):
    xi = laws.evaluate_law(_LAW_10, G, edges)
    R, T = G[:, :3, :3], G[:, :3, 3]
    Rt = np.swapaxes(R, -1, -2)
    w, u = xi[:, :3], xi[:, 3:]
    body = np.empty_like(xi)
    body[:, :3] = lie.matvec(Rt, w)
    body[:, 3:] = lie.matvec(Rt, lie.cross(w, T) + u)
    return body
