"""Shared check of the leaf systems' AutoDiffXd conversion (TemplateSystem): the converted system
evaluates the float system's values (to rounding: numpy's matmul of object arrays sums in another
order than its float loops), and Drake's FirstOrderTaylorApproximation (its derivatives) matches
central differences of the float system to 1e-7."""

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractValue
from pydrake.systems.framework import InputPortIndex, OutputPortIndex
from pydrake.systems.primitives import FirstOrderTaylorApproximation


def _constant(u) -> np.ndarray:
    """AutoDiffXd entries with the values of ``u`` and no derivatives."""
    return np.array([AutoDiffXd(float(v)) for v in np.ravel(u)])


def _set_inputs(system, context, inputs):
    for k, u in enumerate(inputs):
        system.get_input_port(k).FixValue(context, u)


def _evaluate(system, state, inputs, output_index):
    """(state derivative or None, output) of the float ``system``."""
    context = system.CreateDefaultContext()
    if state is not None:
        context.SetContinuousState(state)
    _set_inputs(system, context, inputs)
    xdot = system.EvalTimeDerivatives(context).CopyToVector() if state is not None else None
    y = system.get_output_port(output_index).Eval(context)
    return xdot, np.array(y, dtype=float)


def check_scalar_conversion(
    system, inputs, *, output_index=0, ports=None, state=None, h=1e-5, tol=1e-7
):
    """Assert the AutoDiffXd conversion of ``system`` (float) at the default state (or
    ``state``) and ``inputs`` (one vector per input port): the same values, and derivatives with
    respect to the state and the input ports ``ports`` (default all) equal to central
    differences. Returns the converted system."""
    ad = system.ToAutoDiffXd()
    context = system.CreateDefaultContext()
    has_state = context.num_continuous_states() > 0
    x0 = context.get_continuous_state_vector().CopyToVector() if has_state else None
    if state is not None:
        x0 = np.asarray(state, dtype=float)
    f0, y0 = _evaluate(system, x0, inputs, output_index)
    # values: AutoDiffXd inputs and state with zero derivatives give the float values exactly
    ad_context = ad.CreateDefaultContext()
    if has_state:
        ad_context.SetContinuousState(_constant(x0))
    for k, u in enumerate(inputs):
        ad.get_input_port(k).FixValue(ad_context, _constant(u))
    y_ad = ExtractValue(ad.get_output_port(output_index).Eval(ad_context)).ravel()
    scale = max(1.0, np.abs(y0).max())
    assert np.abs(y_ad - y0).max() <= 1e-14 * scale, "AutoDiffXd output values differ"
    if has_state:
        f_ad = ExtractValue(ad.EvalTimeDerivatives(ad_context).CopyToVector()).ravel()
        scale = max(1.0, np.abs(f0).max())
        assert np.abs(f_ad - f0).max() <= 1e-14 * scale, "AutoDiffXd derivatives differ"
    # derivatives: Drake's Taylor approximation (all input ports) against central differences
    context = system.CreateDefaultContext()
    if x0 is not None:
        context.SetContinuousState(x0)
    _set_inputs(system, context, inputs)
    sizes = [np.size(u) for u in inputs]
    for port in range(len(inputs)) if ports is None else ports:
        taylor = FirstOrderTaylorApproximation(
            system,
            context,
            input_port_index=InputPortIndex(port),
            output_port_index=OutputPortIndex(output_index),
        )
        fd_y = np.empty((y0.size, sizes[port]))
        fd_f = np.empty((0 if x0 is None else x0.size, sizes[port]))
        for c in range(sizes[port]):
            plus = [np.array(v, dtype=float) for v in inputs]
            minus = [np.array(v, dtype=float) for v in inputs]
            plus[port][c] += h
            minus[port][c] -= h
            fp, yp = _evaluate(system, x0, plus, output_index)
            fm, ym = _evaluate(system, x0, minus, output_index)
            fd_y[:, c] = (yp - ym) / (2 * h)
            if x0 is not None:
                fd_f[:, c] = (fp - fm) / (2 * h)
        scale = max(1.0, np.abs(fd_y).max())
        assert np.abs(taylor.D() - fd_y).max() <= tol * scale, f"D of input port {port}"
        if x0 is not None:
            assert np.abs(taylor.B() - fd_f).max() <= tol * max(1.0, np.abs(fd_f).max())
    if x0 is not None:
        taylor = FirstOrderTaylorApproximation(
            system,
            context,
            input_port_index=InputPortIndex(0),
            output_port_index=OutputPortIndex(output_index),
        )
        fd_A = np.empty((x0.size, x0.size))
        fd_C = np.empty((y0.size, x0.size))
        for c in range(x0.size):
            dx = np.zeros_like(x0)
            dx[c] = h
            fp, yp = _evaluate(system, x0 + dx, inputs, output_index)
            fm, ym = _evaluate(system, x0 - dx, inputs, output_index)
            fd_A[:, c] = (fp - fm) / (2 * h)
            fd_C[:, c] = (yp - ym) / (2 * h)
        assert np.abs(taylor.A() - fd_A).max() <= tol * max(1.0, np.abs(fd_A).max())
        assert np.abs(taylor.C() - fd_C).max() <= tol * max(1.0, np.abs(fd_C).max())
    return ad


__all__ = ["AutoDiffXd", "check_scalar_conversion"]
