"""Campaign chunks on a running Dask cluster (the ``distributed`` package).

:func:`dispatch_dask` connects to a scheduler (``tcp://HOST:PORT``, or takes a
``distributed.Client``), splits the pending runs into the same blocks as the local runner
(``_ensemble.plan_chunks``; on the single path groups of :data:`SINGLE_PATH_CHUNK` runs), so
the records are those of a local campaign, submits one task per chunk and hands the records of
every finished chunk to ``finish`` in this process, which appends them to the store.
Guarantees:

- a worker that dies mid-chunk loses no run: the scheduler reschedules its task on another
  worker (Dask's ``distributed.scheduler.allowed-failures``, default 3 deaths per task);
- no run is written twice: a task's result is received once, here, and ``finish`` is the only
  writer of the store (the runner also skips a run index it already holds);
- interrupted (Ctrl-C, a lost connection) and restarted with the same store, a campaign resumes:
  the pending runs are those the store lacks.

Workers must import the same ``drake_consensus`` (install it in the workers' environment).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Sequence

from ._ensemble import plan_chunks

CONNECT_TIMEOUT = 30.0
"""Seconds to wait for the scheduler when connecting by address."""

SINGLE_PATH_CHUNK = 10
"""Runs per Dask task on the single path (one task per run would cost a round trip per run)."""


def _distributed():
    """The ``distributed`` module, imported on first use.

    Not imported with this module on purpose: it is optional (the ``dask`` extra) and its import
    costs 0.2-0.5 s in every process that loads ``drake_consensus.montecarlo`` (each spawned
    worker, each command), while only campaigns with ``scheduler=`` use it.
    """
    try:
        return importlib.import_module("distributed")
    except ImportError as error:
        raise ValueError(
            "a campaign with scheduler= needs the 'distributed' package: pip install "
            "distributed (or pip install 'drake_consensus[dask]')"
        ) from error


def is_client(value) -> bool:
    """True if ``value`` is a ``distributed.Client`` (without importing distributed)."""
    module = sys.modules.get("distributed")
    return module is not None and isinstance(value, module.Client)


def _connect(scheduler):
    if is_client(scheduler):
        return scheduler, False
    distributed = _distributed()
    try:
        return distributed.Client(scheduler, timeout=CONNECT_TIMEOUT), True
    except OSError as error:
        raise ValueError(
            f"cannot reach the Dask scheduler at {scheduler!r} within {CONNECT_TIMEOUT:g} s "
            f"(start one with 'dask scheduler' and workers with 'dask worker ADDRESS'): {error}"
        ) from error


def dispatch_dask(
    context,
    pending: Sequence[int],
    scheduler,
    finish: Callable,
    chunk_size: int,
    run_chunk: Callable,
) -> None:
    """Run the runs ``pending`` as chunks on the cluster of ``scheduler``; ``finish`` each record.

    ``run_chunk(context, run_indices) -> list[RunRecord]`` is the task (module-level, so the
    workers unpickle it by reference). On any exception (KeyboardInterrupt included) the
    outstanding tasks are cancelled and the exception propagates; finished chunks are kept.
    """
    if not pending:
        return
    client, owned = _connect(scheduler)
    as_completed = _distributed().as_completed
    try:
        if context.path == "ensemble":
            chunks = plan_chunks(pending, chunk_size)
        else:
            chunks = plan_chunks(pending, SINGLE_PATH_CHUNK)
        # Each task carries the (small) context itself rather than a scattered copy: a task
        # rescheduled after its worker died must not depend on data that died with it.
        futures = [client.submit(run_chunk, context, chunk, pure=False) for chunk in chunks]
        try:
            for future in as_completed(futures):
                for record in future.result():
                    finish(record)
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        if owned:
            client.close()
