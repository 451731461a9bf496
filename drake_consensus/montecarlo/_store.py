"""The campaign store: an append-only JSON Lines file with a header line, read and checked."""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from ._criteria import RunRecord
from ._statistics import CampaignSummary

try:
    import fcntl
except ImportError:  # not POSIX: stores are not locked
    fcntl = None

STORE_FORMAT = "drake_consensus.montecarlo/1"
"""Format tag in the store's header line; bumped when the record layout changes."""

MATCHED_KEYS = (
    "format",
    "scenario_sha256",
    "campaign_seed",
    "horizon",
    "criterion",
    "run_function",
)
"""Header entries that must agree for a campaign to resume from a store."""


class Store:
    """An append-only JSON Lines store held under an exclusive lock while a campaign runs."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(path, "a+b")  # closed in close()
        try:
            if fcntl is not None:
                fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            self._file.close()
            raise ValueError(
                f"store {str(path)!r} is in use by another running campaign (it is locked); "
                "wait for it to finish or choose another store"
            ) from error

    def read(self) -> tuple[dict | None, dict[int, RunRecord]]:
        self._file.seek(0)
        data = self._file.read()
        header, records, good_length = parse_store(data, self.path, repair=True)
        if good_length < len(data):
            self._file.truncate(good_length)
            self._file.flush()
            os.fsync(self._file.fileno())
        return header, records

    def append(self, entry: dict[str, Any]) -> None:
        self._file.write((json.dumps(entry, allow_nan=False) + "\n").encode())
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def parse_store(data: bytes, path, repair: bool) -> tuple[dict | None, dict[int, RunRecord], int]:
    """Header, records by run index, and the length of the well-formed prefix of ``data``."""
    lines = data.split(b"\n")
    offsets = np.cumsum([0] + [len(line) + 1 for line in lines]).tolist()
    good_length = len(data)
    entries = []
    for number, line in enumerate(lines):
        last = number == len(lines) - 1 or (number == len(lines) - 2 and lines[-1] == b"")
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
            if not isinstance(entry, dict):
                raise ValueError("not an object")
            complete = number < len(lines) - 1  # ends with a newline
        except ValueError:
            entry, complete = None, False
        if entry is None or not complete:
            if not last:
                raise ValueError(
                    f"store {str(path)!r} is corrupt: line {number + 1} is not a JSON object "
                    f"({line[:80]!r}); only a truncated last line is repaired"
                )
            action = "removed" if repair else "ignored"
            warnings.warn(
                f"store {str(path)!r}: {action} a truncated last line ({len(line)} bytes, left "
                "by an interrupted write); that run will be done again",
                stacklevel=3,
            )
            good_length = offsets[number]
            break
        entries.append((number + 1, entry))
    if not entries:
        return None, {}, good_length
    number, header = entries[0]
    if header.get("type") != "header" or header.get("format") != STORE_FORMAT:
        raise ValueError(
            f"{str(path)!r} is not a Monte Carlo store: its first line is not a "
            f"{STORE_FORMAT!r} header"
        )
    records: dict[int, RunRecord] = {}
    for number, entry in entries[1:]:
        if entry.get("type") != "run":
            continue
        index = entry.get("run_index")
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise ValueError(
                f"store {str(path)!r} is corrupt: line {number} has run_index {index!r}, "
                "expected an integer >= 0"
            )
        record = RunRecord.from_json(entry)
        if record.run_index in records:
            raise ValueError(
                f"store {str(path)!r} is corrupt: run {record.run_index} appears twice "
                f"(second time on line {number})"
            )
        records[record.run_index] = record
    return header, records, good_length


def load_campaign(
    store, *, confidence: float = 0.95, interval_method: str = "clopper-pearson"
) -> CampaignSummary:
    """The summary of every run in ``store`` (read-only; a truncated last line is ignored)."""
    path = Path(store)
    if not path.is_file():
        raise ValueError(f"store {str(path)!r} does not exist (expected a campaign's .jsonl file)")
    header, records, _ = parse_store(path.read_bytes(), path, repair=False)
    if header is None:
        raise ValueError(f"store {str(path)!r} is empty: it has no header line")
    return CampaignSummary(header, tuple(records.values()), confidence, interval_method)


def check_header(stored: dict, expected: dict, path) -> None:
    """Raise ValueError listing the :data:`MATCHED_KEYS` in which two headers differ."""
    differences = [
        f"{key}: store has {stored.get(key)!r}, this campaign {expected[key]!r}"
        for key in MATCHED_KEYS
        if stored.get(key) != expected[key]
    ]
    if differences:
        raise ValueError(
            f"store {str(path)!r} was written for a different campaign, refusing to mix runs ("
            + "; ".join(differences)
            + "); use a new store or the original parameters"
        )


def scenario_text(scenario) -> str:
    """Canonical text of ``scenario``: pydrake's ``yaml_dump_typed`` YAML (loadable again).

    Its sha256 identifies the campaign in the store's header. Raises ``ValueError`` for a
    dataclass that ``yaml_dump_typed`` cannot write (e.g. one whose annotations are strings,
    from ``from __future__ import annotations``).
    """
    try:
        return yaml_dump_typed(scenario)
    except Exception as error:
        raise ValueError(
            f"scenario {type(scenario).__name__} cannot be written as YAML by yaml_dump_typed "
            f"(expected a dataclass with real field types, e.g. a Scenario): {error!r}"
        ) from error
