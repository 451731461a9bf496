"""Running a campaign: the worker context, the paths, local processes or Dask, progress, Ctrl-C.

Two paths integrate the runs. The *single* path calls the run function once per run (one Drake
``Simulator`` each). The *ensemble* path (``_ensemble.simulate_ensemble``) integrates a chunk of
runs as one vectorized system with one ``Simulator``; :func:`run_campaign` takes it by default
when the scenario allows it (kinematic level, continuous measurement, fixed graph per run) and
the run function is ``simulate`` or has a ``record_trace(scenario, trace)`` method. Chunks go to
local worker processes (``multiprocessing``, ``spawn``) or, with ``scheduler=``, to the workers
of a running Dask cluster (``distributed``); either way the finished runs stream into the same
store from this process only, so a chunk that is retried elsewhere cannot write a run twice.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import multiprocessing
import pickle
import signal
import sys
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from .._checks import check_choice, check_count
from ..guards import NonFiniteError, RunBudgetExceeded
from ..provenance import versions
from ._criteria import (
    DisagreementTrace,
    RunRecord,
    SuccessCriterion,
    run_warnings,
    trace_from_result,
)
from ._dask import dispatch_dask, is_client
from ._ensemble import (
    CHUNK_SIZE,
    PATHS,
    choose_path,
    plan_chunks,
    simulate_ensemble,
    stop_rule_for,
)
from ._seeds import (
    check_campaign_seed,
    default_run_function,
    derive_seed,
    qualified_name,
    replace_fields,
    resolve_scenario,
)
from ._statistics import INTERVAL_METHODS, CampaignSummary
from ._store import STORE_FORMAT, Store, check_header, scenario_text


@dataclasses.dataclass(frozen=True)
class _RunContext:
    scenario: Any
    campaign_seed: int
    run_function: Callable
    criterion: SuccessCriterion
    on_error: str
    path: str = "single"
    early_stop: bool = False


def _execute(context: _RunContext, run_index: int) -> RunRecord:
    seed = derive_seed(context.campaign_seed, run_index)
    scenario = dataclasses.replace(context.scenario, seed=seed)
    start = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            # "always": the same messages in every run whichever process it runs in.
            warnings.simplefilter("always", UserWarning)
            trace = trace_from_result(context.run_function(scenario))
    except Exception as error:
        # A run stopped by its guard is an outcome, not an error: "timeout" or "diverged".
        failure_class = {RunBudgetExceeded: "timeout", NonFiniteError: "diverged"}.get(
            type(error), "error"
        )
        if context.on_error == "raise" and failure_class == "error":
            error.add_note(
                f"raised in Monte Carlo run {run_index} (seed {seed}); finished runs are kept in "
                "the store; replay it with replay_run, or pass on_error='record'"
            )
            raise
        return RunRecord(
            run_index=run_index,
            seed=seed,
            success=False,
            failure_class=failure_class,
            convergence_time=None,
            final_time=None,
            initial_rotation_disagreement=None,
            final_rotation_disagreement=None,
            initial_translation_disagreement=None,
            final_translation_disagreement=None,
            wall_time=time.perf_counter() - start,
            error="".join(traceback.format_exception_only(error)).strip(),
        )
    wall_time = time.perf_counter() - start
    return RunRecord.from_trace(
        run_index, seed, trace, context.criterion, wall_time, warnings=run_warnings(caught)
    )


def _execute_chunk(context: _RunContext, chunk) -> list[RunRecord]:
    """The records of the runs ``wanted`` of a chunk ``(block, wanted)`` on the context's path.

    On the ensemble path the whole ``block`` is integrated as one ensemble (see
    ``_ensemble.CHUNK_SIZE``) and the records of ``wanted`` are returned; on the single path
    each run of ``wanted`` is simulated alone. An ensemble that raises is, with
    ``on_error="record"``, re-run on the single path, where each run records its own error;
    with ``"raise"`` the error propagates.
    """
    block, wanted = chunk
    run_indices = [int(k) for k in block]
    wanted = {int(k) for k in wanted}
    if context.path != "ensemble":
        return [_execute(context, k) for k in sorted(wanted)]
    seeds = [derive_seed(context.campaign_seed, k) for k in run_indices]
    scenarios = [dataclasses.replace(context.scenario, seed=seed) for seed in seeds]
    stop_rule = stop_rule_for(context.scenario, context.criterion) if context.early_stop else None
    quiet = tuple(getattr(context.run_function, "ignored_warnings", ()))
    start = time.perf_counter()
    try:
        runs = simulate_ensemble(scenarios, stop_rule=stop_rule, quiet_warnings=quiet)
    except Exception as error:
        if context.on_error == "raise" and not isinstance(error, RunBudgetExceeded):
            error.add_note(
                f"raised in the ensemble of Monte Carlo runs {run_indices[0]}..{run_indices[-1]}; "
                "finished runs are kept in the store; pass path='single' to run them one by one"
            )
            raise
        return [_execute(context, k) for k in sorted(wanted)]
    wall_time = (time.perf_counter() - start) / len(run_indices)  # the chunk's share per run
    record_trace = getattr(context.run_function, "record_trace", None)
    records = []
    for k, seed, scenario, run in zip(run_indices, seeds, scenarios, runs, strict=True):
        if k not in wanted:
            continue
        trace = DisagreementTrace(run.times, run.rotation, run.translation)
        if record_trace is not None:
            record_trace(scenario, trace)
        records.append(
            RunRecord.from_trace(
                k, seed, trace, context.criterion, wall_time, warnings=run.warnings
            )
        )
    return records


_WORKER_CONTEXT: _RunContext | None = None


def _init_worker(context: _RunContext) -> None:
    global _WORKER_CONTEXT
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    _WORKER_CONTEXT = context


def _worker_chunk(chunk) -> list[RunRecord]:
    assert _WORKER_CONTEXT is not None
    return _execute_chunk(_WORKER_CONTEXT, chunk)


def run_chunk(context: _RunContext, chunk) -> list[RunRecord]:
    """A Dask task: the records of one chunk ``(block, wanted)`` (module-level, so workers
    can unpickle it by reference)."""
    return _execute_chunk(context, chunk)


class CampaignInterrupted(KeyboardInterrupt):
    """Raised by :func:`run_campaign` on Ctrl-C; ``.summary`` holds the finished runs."""

    def __init__(self, summary: CampaignSummary, store):
        super().__init__(
            f"campaign interrupted after {summary.num_runs} runs"
            + (f"; run it again with store={str(store)!r} to resume" if store else "")
        )
        self.summary = summary


class _Progress:
    """A tqdm bar on stderr: runs done of the total, successes among them, rate and time left.

    ``label`` names the campaign (``reproduce`` shows one bar per campaign). The bar counts
    stored runs as done from the start; successes count every finished run of the summary.
    """

    def __init__(self, total: int, initial: int, enabled: bool, label: str = "montecarlo"):
        self.total, self.done, self.successes = total, initial, 0
        self.enabled = enabled and initial < total
        self._bar = None
        if self.enabled:
            self._bar = tqdm(
                total=total,
                initial=initial,
                unit="run",
                desc=label,
                file=sys.stderr,
                dynamic_ncols=True,
            )

    def start(self, successes: int) -> None:
        """Count the ``successes`` of the runs already in the store."""
        self.successes = successes
        if self._bar is not None:
            self._bar.set_postfix(successes=self.successes)

    def update(self, record: RunRecord) -> None:
        self.done += 1
        self.successes += record.success
        if self._bar is not None:
            self._bar.set_postfix(successes=self.successes, refresh=False)
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run_campaign(
    scenario_or_path,
    *,
    runs: int,
    workers: int = 1,
    store=None,
    campaign_seed: int | None = None,
    run_function: Callable | None = None,
    horizon: float | None = None,
    progress: bool = True,
    criterion: SuccessCriterion | None = None,
    on_error: str = "raise",
    confidence: float = 0.95,
    interval_method: str = "clopper-pearson",
    mp_context: str = "spawn",
    path: str = "auto",
    early_stop: bool | str = "auto",
    chunk_size: int | None = None,
    scheduler=None,
    progress_label: str = "montecarlo",
) -> CampaignSummary:
    """Run runs ``0 .. runs-1`` of a campaign (those not already in ``store``) and summarize them.

    Args:
        scenario_or_path: a scenario dataclass (with ``seed`` and ``horizon`` fields), or a
            YAML file path for :func:`drake_consensus.scenario.load_scenario`.
        runs: number of runs (indices ``0 .. runs-1``), >= 1.
        workers: worker processes (1: run in this process).
        store: JSON Lines file to append to and resume from (None: keep nothing on disk).
        campaign_seed: the campaign's seed; default ``scenario.seed``.
        run_function: scenario -> result (see the module docstring); default
            :func:`default_run_function` (``simulate``).
        horizon: overrides ``scenario.horizon`` (seconds).
        progress: show a progress bar on stderr (tqdm: runs done, successes, time left).
        criterion: the :class:`SuccessCriterion` (default tolerances 1e-3 rad, 1e-3 m).
        on_error: ``"raise"`` (default: a run that raises stops the campaign, finished runs are
            kept, that run is retried on resume) or ``"record"`` (store it as class "error").
        confidence, interval_method: of the summary's confidence interval.
        mp_context: multiprocessing start method, ``"spawn"`` (default) or ``"forkserver"``.
        path: ``"auto"`` (default: the ensemble path when the scenario and run function allow
            it, see the module docstring), ``"ensemble"`` (ValueError when not possible) or
            ``"single"`` (one simulation per run, as :func:`replay_run`).
        early_stop: on the ensemble path, freeze and stop runs whose success is decided
            (``drake_consensus.stopping``, docs/early_stop.md; law (10) only): True, False, or
            ``"auto"`` (default: True unless the run function records traces, which are meant
            to cover the whole horizon). The class of every run is the same either way; the
            record of a stopped run ends at its decision time (``final_time``).
        chunk_size: runs per ensemble block (default :data:`CHUNK_SIZE`): run ``k`` is
            integrated with the runs ``[b S, (b + 1) S)`` of its block ``b = k // S``, always,
            so its record does not depend on the workers, the scheduler or a resume.
        scheduler: None (local processes), or the address of a running Dask scheduler
            (``"tcp://HOST:PORT"``) or a ``distributed.Client``: chunks then run on the
            cluster's workers (``workers`` is ignored) and stream into the same store.
        progress_label: the progress bar's label (e.g. the campaign's name).

    Returns:
        The :class:`CampaignSummary` of run indices ``0 .. runs-1`` (stored and new ones).

    Raises:
        CampaignInterrupted: on KeyboardInterrupt, after terminating the workers.
    """
    runs = check_count(runs, "runs")
    workers = check_count(workers, "workers")
    chunk_size = CHUNK_SIZE if chunk_size is None else check_count(chunk_size, "chunk_size")
    if early_stop not in (True, False, "auto"):
        raise ValueError(f"early_stop must be True, False or 'auto', got {early_stop!r}")
    check_choice(path, PATHS, "path")
    if scheduler is not None and not isinstance(scheduler, str) and not is_client(scheduler):
        raise ValueError(
            "scheduler must be None, a Dask scheduler address such as 'tcp://127.0.0.1:8786' or "
            f"a distributed.Client, got {scheduler!r}"
        )
    check_choice(on_error, ("raise", "record"), "on_error")
    check_choice(mp_context, ("spawn", "forkserver"), "mp_context")
    check_choice(interval_method, INTERVAL_METHODS, "interval_method")
    criterion = SuccessCriterion() if criterion is None else criterion
    if not isinstance(criterion, SuccessCriterion):
        raise ValueError(f"criterion must be a SuccessCriterion, got {criterion!r}")
    run_function = default_run_function if run_function is None else run_function
    if not callable(run_function):
        raise ValueError(f"run_function must be callable, got {run_function!r}")

    scenario = resolve_scenario(scenario_or_path, horizon)
    if callable(getattr(scenario, "validate", None)):
        scenario.validate()  # fail before the first run, not in a worker
    replace_fields(scenario, seed=0)  # checks that the scenario has a seed field
    if campaign_seed is None:
        campaign_seed = scenario.seed
    campaign_seed = check_campaign_seed(campaign_seed)
    text = scenario_text(replace_fields(scenario, seed=0))
    effective_horizon = getattr(scenario, "horizon", None)
    header = {
        "type": "header",
        "format": STORE_FORMAT,
        "scenario_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "campaign_seed": campaign_seed,
        "horizon": None if effective_horizon is None else float(effective_horizon),
        "criterion": criterion.to_dict(),
        "run_function": qualified_name(run_function),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "versions": versions(),
        "scenario": text,
    }
    chosen, _ = choose_path(scenario, run_function, path, default_run_function)
    if early_stop == "auto":
        early_stop = not callable(getattr(run_function, "record_trace", None))
    context = _RunContext(
        scenario, campaign_seed, run_function, criterion, on_error, chosen, bool(early_stop)
    )
    if workers > 1 or scheduler is not None:
        try:
            pickle.dumps(context)
        except Exception as error:
            raise ValueError(
                "with workers > 1 the scenario and run_function must be picklable (a module-level "
                f"function, not a lambda or closure): {error}"
            ) from error

    backend = None if store is None else Store(Path(store))
    try:
        done: dict[int, RunRecord] = {}
        if backend is not None:
            stored_header, done = backend.read()
            if stored_header is None:
                backend.append(header)
            else:
                check_header(stored_header, header, backend.path)
                header = stored_header
        pending = [k for k in range(runs) if k not in done]
        if backend is not None and pending:
            backend.append(
                {
                    "type": "session",
                    "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    "versions": versions(),
                    "workers": workers,
                    "path": chosen,
                    "early_stop": bool(early_stop) and chosen == "ensemble",
                    "scheduler": None if scheduler is None else str(scheduler),
                }
            )

        def finish(record: RunRecord) -> None:
            if record.run_index in done:  # never twice (a chunk retried elsewhere)
                return
            if backend is not None:
                backend.append(record.to_json())
            done[record.run_index] = record
            bar.update(record)

        def summary() -> CampaignSummary:
            kept = tuple(record for k, record in done.items() if k < runs)
            return CampaignSummary(header, kept, confidence, interval_method)

        bar = _Progress(runs, runs - len(pending), progress, progress_label)
        bar.start(sum(record.success for k, record in done.items() if k < runs))
        try:
            if scheduler is None:
                _dispatch(context, pending, workers, mp_context, finish, chunk_size)
            else:
                dispatch_dask(context, pending, scheduler, finish, chunk_size, run_chunk)
        except KeyboardInterrupt as interrupt:
            if backend is not None:
                # The store is the record of what finished: a Ctrl-C that lands between
                # writing a run and noting it in memory must not drop it from the summary.
                done.update(backend.read()[1])
            raise CampaignInterrupted(summary(), store) from interrupt
        finally:
            bar.close()
        return summary()
    finally:
        if backend is not None:
            backend.close()


def _dispatch(context, pending: Sequence[int], workers, mp_context, finish, chunk_size) -> None:
    """Run the chunks of ``pending`` on ``workers`` processes, this one included.

    The calling process is one of the workers: it has imported everything already, so only
    ``workers - 1`` processes are spawned (each pays an interpreter start-up and the imports,
    1-3 s, against ~10 s of work per worker in a 1000-run ensemble campaign). The spawned
    workers take chunks from the front of the list (up to two at a time each, so that none
    waits for this process); this process takes them from the back and hands on the finished
    records between its own chunks.
    """
    if not pending:
        return
    if context.path == "ensemble":
        chunks = plan_chunks(pending, chunk_size)
    else:
        chunks = [([k], [k]) for k in pending]
    workers = min(workers, len(chunks))
    if workers == 1:
        for chunk in chunks:
            for record in _execute_chunk(context, chunk):
                finish(record)
        return
    pool = multiprocessing.get_context(mp_context).Pool(
        workers - 1, initializer=_init_worker, initargs=(context,)
    )
    queue = collections.deque(chunks)
    outstanding = collections.deque()
    spawned = workers - 1

    def feed() -> None:
        # Two chunks per spawned worker (one running, one queued) while there is plenty left;
        # one each towards the end, so that nobody is left with a backlog when the list runs out.
        depth = 2 * spawned if len(queue) >= 2 * workers else spawned
        while queue and len(outstanding) < depth:
            outstanding.append(pool.apply_async(_worker_chunk, (queue.popleft(),)))

    def collect(wait: bool) -> None:
        while outstanding and (wait or outstanding[0].ready()):
            for record in outstanding.popleft().get():
                finish(record)

    try:
        feed()
        while queue:
            for record in _execute_chunk(context, queue.pop()):
                finish(record)
            collect(wait=False)
            feed()
        collect(wait=True)
    except BaseException:
        pool.terminate()
        raise
    else:
        pool.close()
    finally:
        pool.join()
