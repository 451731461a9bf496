"""Sampled, noisy measurement of the pose bus (the paper's "additive absolute noise")."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from .. import lie
from .._checks import check_choice, check_count, check_nonnegative, check_positive
from ..instants import instant_index, opening_period
from ..layout import POSE_SIZE, pack_poses, unpack_poses

__all__ = ["NOISE_MODELS", "NoisyPoseSampler", "apply_measurement_noise", "measurement_noise"]

NOISE_MODELS = ("none", "additive", "on_manifold")
"""Rotation noise models of :class:`NoisyPoseSampler`."""


def measurement_noise(
    *, seed: int, sample: int, num_agents: int, magnitude: float, translation_magnitude: float
) -> tuple[np.ndarray, np.ndarray]:
    """The noise vectors of sample ``sample``: ``(eta (n, 3), delta (n, 3))``.

    ``eta_i = magnitude * u_i`` and ``delta_i = translation_magnitude * w_i`` with ``u_i``,
    ``w_i`` independent and uniform on the unit sphere S^2
    (:func:`drake_consensus.lie.random_unit_vectors`), drawn in that order (all ``u``, then all
    ``w``) from ``np.random.default_rng([seed, sample])``. The draw does not depend on the
    magnitudes, so changing one magnitude never changes the other noise.
    """
    rng = np.random.default_rng([seed, sample])
    u = lie.random_unit_vectors(num_agents, rng)
    w = lie.random_unit_vectors(num_agents, rng)
    return magnitude * u, translation_magnitude * w


def apply_measurement_noise(G, eta, delta, noise: str) -> np.ndarray:
    """Measured poses ``(n, 4, 4)`` of the true poses ``G (n, 4, 4)`` under a noise model.

    - ``"additive"``: ``R_meas = R + hat(eta)`` (not a rotation: the paper's model);
    - ``"on_manifold"``: ``R_meas = R exp(hat(eta))``;
    - ``"none"``: ``R_meas = R``.

    In every model ``T_meas = T + delta``.
    """
    check_choice(noise, NOISE_MODELS, "noise")
    measured = np.array(G, dtype=float, copy=True)
    if noise == "additive":
        measured[:, :3, :3] += lie.hat(eta)
    elif noise == "on_manifold":
        measured[:, :3, :3] = measured[:, :3, :3] @ lie.so3_exp(eta)
    measured[:, :3, 3] += delta
    return measured


class NoisyPoseSampler(LeafSystem):
    """Samples the pose bus at the instants ``t_k = offset + k h``, adds noise, holds the result.

    .. pydrake_system::

        name: NoisyPoseSampler
        input_ports:
        - poses
        output_ports:
        - measured_poses

    - ``poses`` (12 n): the true pose bus (:func:`drake_consensus.layout.pack_poses`).
    - ``measured_poses`` (12 n): the held measurement, same layout. It is the discrete state
      itself: constant between samples, no direct feedthrough. With additive noise its
      rotation blocks are not rotation matrices.

    The project's sample-and-hold (also noise-free, ``noise="none"``: the builders use it in
    place of Drake's ``ZeroOrderHold``). Sample ``k`` is the measurement of the poses at
    ``t_k``, with the noise of index ``k``, held on ``[t_k, t_{k+1})``. It is taken at the
    **opening** of the instant (:func:`drake_consensus.instants.opening_period`: a periodic
    discrete update ``1e-12 t_k`` before ``t_k``), so every block that reads the measurement
    at ``t_k`` (a sampled agent's update, a log sample, the integration from ``t_k`` on) sees
    sample ``k``, whatever the rounding of its own event time (docs/conventions.md,
    "Simultaneous events"). The index ``k`` comes from the event time
    (:func:`~drake_consensus.instants.instant_index`), not from a counter, and an instant
    whose sample is held already is not sampled again.

    Noise model of sample ``k``, agent ``i`` (documented precisely because published numbers
    depend on it): ``eta_i = magnitude * u_i`` with ``u_i`` uniform on the unit sphere, drawn
    independently per agent and sample. Hence ``hat(eta_i)`` has spectral norm exactly
    ``magnitude`` and Frobenius norm ``sqrt(2) * magnitude``; the paper's "random skew
    symmetric matrices whose magnitudes were equal to 0.1" is ``magnitude = 0.1``.

    - ``noise="additive"`` (the paper's): ``R_meas = R + hat(eta)``, not a rotation;
    - ``noise="on_manifold"``: ``R_meas = R exp(hat(eta))``, a rotation at geodesic distance
      exactly ``magnitude`` from ``R``;
    - ``noise="none"``: no rotation noise (with ``translation_magnitude = 0``: a plain
      sample-and-hold).

    Translation noise, independent of the rotation model: ``T_meas = T + delta_i`` with
    ``delta_i = translation_magnitude * w_i``, ``w_i`` uniform on the unit sphere.

    Randomness is counter-based and reproducible: sample ``k`` draws from
    ``np.random.default_rng([seed, k])`` (:func:`measurement_noise`: all agents' directions
    from that stream, so draws differ across agents and samples). The seed is carried by the
    system, not by the context: Drake's ``SetRandomContext`` never reaches Python systems
    (their ``SetRandomState`` overrides are not called, and it resets their state to the model
    values), so each Monte Carlo run must construct its sampler with its own ``seed``.

    Initial measurement: an initialization event takes the sample of the instant in force at
    ``Simulator.Initialize()`` (sample 0 at ``t = 0`` with ``offset = 0``), so downstream
    controllers and loggers see a measurement of the initial poses from the start, never
    zeros; the periodic event at ``t = 0`` then finds it held and does nothing. Before the
    first sample (``t < offset``) the held value is the true initial poses without noise.
    Without a simulator (a bare default context) the held measurement is the model value:
    identity poses, no sample held.

    State: discrete group 0 the measured bus (12 n), group 1 the index ``k`` of the held
    sample (-1: none).

    Args:
        num_agents: n >= 1.
        period: the sample period ``h`` > 0 (s).
        noise: one of :data:`NOISE_MODELS`.
        magnitude: ``|eta_i|`` (rad), >= 0.
        translation_magnitude: ``|delta_i|`` (m), >= 0.
        seed: non-negative integer seed of the noise.
        offset: the first sample time (s), >= 0.
    """

    def __init__(
        self,
        *,
        num_agents: int,
        period: float,
        noise: str = "additive",
        magnitude: float = 0.1,
        translation_magnitude: float = 0.0,
        seed: int = 0,
        offset: float = 0.0,
    ):
        super().__init__()
        self._n = check_count(num_agents, "num_agents")
        self._period = check_positive(period, "period")
        self._offset = check_nonnegative(offset, "offset")
        self._noise = check_choice(noise, NOISE_MODELS, "noise")
        self._magnitude = check_nonnegative(magnitude, "magnitude")
        self._translation_magnitude = check_nonnegative(
            translation_magnitude, "translation_magnitude"
        )
        self._seed = check_count(seed, "seed", minimum=0)
        self._noisy = (noise != "none" and self._magnitude > 0) or self._translation_magnitude > 0

        size = POSE_SIZE * self._n
        self._measured_index = self.DeclareDiscreteState(
            pack_poses(np.broadcast_to(np.eye(4), (self._n, 4, 4)))
        )
        self._sample_index = self.DeclareDiscreteState(BasicVector([-1.0]))
        self._poses_port = self.DeclareVectorInputPort(name="poses", size=size)
        self.DeclareInitializationDiscreteUpdateEvent(update=self._Initialize)
        event_period, event_offset = opening_period(self._period, self._offset)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=event_period, offset_sec=event_offset, update=self._Sample
        )
        self._measured_port = self.DeclareStateOutputPort("measured_poses", self._measured_index)

    @property
    def period(self) -> float:
        """The sample period ``h`` (s)."""
        return self._period

    @property
    def offset(self) -> float:
        """The time of sample 0 (s)."""
        return self._offset

    @property
    def seed(self) -> int:
        """The seed of the noise."""
        return self._seed

    def get_poses_input_port(self):
        """The ``poses`` input port (12 n)."""
        return self._poses_port

    def get_measured_poses_output_port(self):
        """The ``measured_poses`` output port (12 n)."""
        return self._measured_port

    def GetSampleIndex(self, context) -> int:
        """The index ``k`` of the held sample in this system's ``context`` (-1: none yet)."""
        return round(float(context.get_discrete_state(self._sample_index).value()[0]))

    def GetSampleCount(self, context) -> int:
        """The number of samples ``0..k`` up to the held one, ``k + 1`` (0 before the first)."""
        return self.GetSampleIndex(context) + 1

    def _measure(self, context, sample: int) -> np.ndarray:
        poses = self._poses_port.Eval(context)
        if not self._noisy or sample < 0:
            return np.array(poses, copy=True)
        eta, delta = measurement_noise(
            seed=self._seed,
            sample=sample,
            num_agents=self._n,
            magnitude=self._magnitude,
            translation_magnitude=self._translation_magnitude,
        )
        G = unpack_poses(poses, self._n)
        return pack_poses(apply_measurement_noise(G, eta, delta, self._noise))

    def _store(self, context, discrete_state, sample: int) -> None:
        discrete_state.set_value(int(self._measured_index), self._measure(context, sample))
        discrete_state.set_value(int(self._sample_index), [float(sample)])

    def _Initialize(self, context, discrete_state) -> None:
        sample = instant_index(context.get_time(), self._period, self._offset)
        self._store(context, discrete_state, max(sample, -1))

    def _Sample(self, context, discrete_state):
        sample = instant_index(context.get_time(), self._period, self._offset)
        if sample <= self.GetSampleIndex(context):
            return EventStatus.DidNothing()  # this instant's sample is held already
        self._store(context, discrete_state, sample)
        return EventStatus.Succeeded()
