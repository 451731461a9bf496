"""Monte Carlo campaigns: per-run seeds, parallel workers, a resumable store and summaries.

A *campaign* runs one scenario many times, run ``k`` with the scenario's ``seed`` replaced by
:func:`derive_seed` ``(campaign_seed, k)``, and judges every run with a :class:`SuccessCriterion`
(consensus of the formation coordinates ``G~_i`` at the horizon, as in the paper's Sec. 5.1:
"converged to consensus 909 respective 910 times" out of 1000 from Haar initial rotations).

Guarantees:

- **Replayable.** Run ``k`` depends only on the scenario and its seed, never on the number of
  workers or on the order runs finish in: :func:`replay_run` reproduces it alone, and a campaign
  run with 1 or with K workers stores the same records (sorted by ``run_index`` in summaries).
- **Resumable.** The store is an append-only JSON Lines file: a header line (format, scenario
  text and its sha256, campaign seed, horizon, criterion, run function, versions), then one
  ``"run"`` line per finished run, written with flush + fsync. Re-running with the same store
  skips the run indices already present, refuses a store written for different campaign
  parameters (ValueError naming the differences), drops a truncated last line left by a kill
  (with a warning), and never writes a run twice. A lock (``flock``) keeps two campaigns from
  appending to one store at the same time.
- **Safe to interrupt.** Ctrl-C (KeyboardInterrupt) terminates the worker pool, keeps every
  finished run and raises :class:`CampaignInterrupted` carrying the partial summary.

- **One class per run, whichever path.** By default a campaign whose scenario allows it
  (kinematic level, continuous measurement, a fixed graph per run) integrates blocks of
  :data:`CHUNK_SIZE` consecutive runs as ONE vectorized Drake system (:func:`simulate_ensemble`, the
  *ensemble* path); every accepted integrator step meets every run's own error test, so each
  run is integrated at least as accurately as alone, and the ensemble gives every run of the
  paper's four campaigns the class the single path gives it (docs/early_stop.md). Runs of law
  (10) whose success is decided stop early there (``early_stop``). ``path="single"`` runs one
  simulation per run; :func:`replay_run` always does.

Parallelism uses ``multiprocessing`` with the ``spawn`` context (pydrake objects are not
picklable and Drake's ``MonteCarloSimulation`` is serial from Python): with K workers the
calling process is one of them and K - 1 are spawned; each builds its own systems from the
pickled scenario dataclass; chunks of runs (single runs on the single path) are handed out one
at a time. With ``scheduler="tcp://HOST:PORT"``
the chunks go to the workers of a running Dask cluster instead (``pip install distributed``);
the records stream into the same store from the calling process.

A run function maps a scenario to a result with ``.times (m,)``,
``.max_geodesic_disagreement() (m,)`` (largest geodesic distance ``d(R~_i, R~_j)`` over agent
pairs, radians) and ``.translation_disagreement() (m,)`` (metres); the default is
:func:`drake_consensus.simulation.simulate`. It must be a module-level (picklable) function
when ``workers > 1``.

Modules (private; everything public is re-exported here): ``_seeds`` (per-run seeds, replay),
``_criteria`` (traces, criterion, classifier, run record), ``_statistics`` (intervals, summary),
``_store`` (the JSON Lines store), ``_ensemble`` (:func:`simulate_ensemble`: many runs in one
``Simulator``, the path choice, chunks), ``_dask`` (chunks on a Dask cluster), ``_runner``
(:func:`run_campaign`, workers, Ctrl-C). The
command line ``drake-consensus montecarlo`` is in :mod:`drake_consensus.cli`.
"""

from ._criteria import (
    FAILURE_CLASSES,
    DisagreementTrace,
    RunRecord,
    SuccessCriterion,
    classify_run,
    convergence_time,
    trace_from_result,
)
from ._ensemble import (
    CHUNK_SIZE,
    PATHS,
    EnsembleRun,
    ensemble_supported,
    make_ensemble,
    simulate_ensemble,
    stop_rule_for,
)
from ._runner import CampaignInterrupted, run_campaign
from ._seeds import campaign_run_scenario, default_run_function, derive_seed, replay_run
from ._statistics import (
    INTERVAL_METHODS,
    CampaignSummary,
    clopper_pearson_interval,
    wilson_interval,
)
from ._store import STORE_FORMAT, load_campaign

__all__ = [
    "CHUNK_SIZE",
    "FAILURE_CLASSES",
    "INTERVAL_METHODS",
    "PATHS",
    "STORE_FORMAT",
    "CampaignInterrupted",
    "CampaignSummary",
    "DisagreementTrace",
    "EnsembleRun",
    "RunRecord",
    "SuccessCriterion",
    "campaign_run_scenario",
    "classify_run",
    "clopper_pearson_interval",
    "convergence_time",
    "default_run_function",
    "derive_seed",
    "ensemble_supported",
    "load_campaign",
    "make_ensemble",
    "replay_run",
    "run_campaign",
    "simulate_ensemble",
    "stop_rule_for",
    "trace_from_result",
    "wilson_interval",
]
