"""Per-run seeds, the scenario of one run, and replaying a run alone."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable

import numpy as np

from .._checks import check_count, check_positive
from ..scenario import load_scenario
from ..simulation import simulate

_UINT32 = 1 << 32

CAMPAIGN_SEED_LIMIT = 1 << 128
"""Campaign seeds are integers in ``[0, 2^128)`` (what ``numpy.random.SeedSequence`` takes)."""


def _fmix32(x: int) -> int:
    """MurmurHash3's 32-bit finalizer: a bijection of [0, 2^32) with full avalanche."""
    x ^= x >> 16
    x = (x * 0x85EBCA6B) & 0xFFFFFFFF
    x ^= x >> 13
    x = (x * 0xC2B2AE35) & 0xFFFFFFFF
    x ^= x >> 16
    return x


def check_campaign_seed(value) -> int:
    """``value`` as a campaign seed, an integer in ``[0, 2^128)``."""
    return check_count(value, "campaign_seed", minimum=0, upper=CAMPAIGN_SEED_LIMIT)


def derive_seed(campaign_seed: int, run_index: int) -> int:
    """The scenario seed of run ``run_index`` of the campaign ``campaign_seed``, in [0, 2^32).

    ``seed = fmix32((run_index + key) mod 2^32)`` with
    ``key = numpy.random.SeedSequence(campaign_seed).generate_state(1, uint32)[0]`` and
    ``fmix32`` MurmurHash3's 32-bit finalizer. Because ``fmix32`` is a bijection, the runs of one
    campaign get pairwise **distinct** seeds (a hash such as
    ``SeedSequence([campaign_seed, k])`` would collide with probability ~1e-4 in 1000 runs);
    the key makes different campaign seeds give unrelated seed sets. Independence of the runs'
    random streams comes from their consumers, which hash the seed again (numpy's
    ``default_rng(seed)`` goes through ``SeedSequence``). 32 bits fit Drake's ``RandomGenerator``.
    Deterministic across platforms, processes and numpy versions (``SeedSequence`` is stable).
    """
    campaign_seed = check_campaign_seed(campaign_seed)
    run_index = check_count(run_index, "run_index", minimum=0, upper=_UINT32)
    key = int(np.random.SeedSequence(campaign_seed).generate_state(1, dtype=np.uint32)[0])
    return _fmix32((run_index + key) % _UINT32)


def replace_fields(scenario, **changes):
    """``dataclasses.replace(scenario, **changes)``; ValueError naming a field it lacks."""
    if not dataclasses.is_dataclass(scenario) or isinstance(scenario, type):
        raise ValueError(
            f"scenario must be a dataclass instance (e.g. drake_consensus.scenario.Scenario), "
            f"got {type(scenario).__name__}"
        )
    names = {field.name for field in dataclasses.fields(scenario)}
    for name in changes:
        if name not in names:
            raise ValueError(
                f"scenario {type(scenario).__name__} has no field {name!r}, which a Monte Carlo "
                f"campaign needs (fields: {sorted(names)})"
            )
    return dataclasses.replace(scenario, **changes)


def campaign_run_scenario(scenario, campaign_seed: int, run_index: int):
    """The scenario of run ``run_index``: ``scenario`` with ``seed=derive_seed(...)``."""
    return replace_fields(scenario, seed=derive_seed(campaign_seed, run_index))


def resolve_scenario(scenario_or_path, horizon: float | None = None):
    """A scenario dataclass as given, or loaded from a YAML path; ``horizon`` [s] overrides."""
    if isinstance(scenario_or_path, str | os.PathLike):
        scenario_or_path = load_scenario(scenario_or_path)
    if horizon is not None:
        scenario_or_path = replace_fields(
            scenario_or_path, horizon=check_positive(horizon, "horizon")
        )
    return scenario_or_path


def default_run_function(scenario):
    """The default run function: :func:`drake_consensus.simulation.simulate`."""
    return simulate(scenario)


# Store headers record the run function as ``module:qualname``; this one is recorded under its
# public home, so stores stay valid whatever the package's private module layout.
default_run_function.__module__ = "drake_consensus.montecarlo"


def qualified_name(function) -> str:
    """``module:qualname`` of a run function (recorded in the store's header)."""
    module = getattr(function, "__module__", "?")
    return f"{module}:{getattr(function, '__qualname__', repr(function))}"


def replay_run(
    scenario_or_path,
    campaign_seed: int,
    run_index: int,
    *,
    run_function: Callable | None = None,
    horizon: float | None = None,
):
    """Run ``run_index`` of the campaign alone and return the run function's result.

    Same scenario, campaign seed and horizon as the campaign give the same run (and, judged by
    the same criterion, the same :class:`RunRecord` up to ``wall_time``).
    """
    scenario = resolve_scenario(scenario_or_path, horizon)
    run_function = default_run_function if run_function is None else run_function
    return run_function(campaign_run_scenario(scenario, campaign_seed, run_index))
