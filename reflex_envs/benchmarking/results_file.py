"""The benchmark's results file: one JSON line per finished cell, appended as cells finish.

A line holds one cell (episodes sharing a policy, an env id and its ``gym.make`` kwargs)::

    {"policy": "cfgd", "env": "ReflexEnvs/GraspBox-v0",
     "episodes": [{"job": {...}, "record": {...}, "trace": null}, ...]}

``job`` is the episode's :class:`EpisodeJob` (policy label, spec, env id, env kwargs, seed,
whether it traces: all its record depends on), ``record`` :meth:`EpisodeRecord.metrics` (NaN as
null), ``trace`` the episode's :class:`AngleTrace` as lists, or null. Every record a benchmark
returns passes through this form, so a record read back from the file is the very record a
fresh run gives.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import typing
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from reflex_envs.benchmarking.episodes import AngleTrace, EpisodeJob, EpisodeRecord

_TRACE_FIELDS = tuple(f.name for f in dataclasses.fields(AngleTrace))
_FLOAT_FIELDS = frozenset(k for k, v in typing.get_type_hints(EpisodeRecord).items() if v is float)


def jsonable(value: Any) -> Any:
    """``value`` with tuples as lists, numpy values as Python ones and dataclasses as dicts
    (their class name under ``"type"``); TypeError naming any other object."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray | np.generic):
        return jsonable(value.tolist())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
        return {"type": type(value).__name__, **jsonable(fields)}
    if value is None or isinstance(value, str | bool | int | float):
        return value
    raise TypeError(f"{value!r} ({type(value).__name__}) has no JSON form")


def job_key(job: EpisodeJob) -> str:
    """The key of ``job``'s episode: canonical JSON of :func:`job_json`."""
    return json.dumps(job_json(job), sort_keys=True, allow_nan=False)


def job_json(job: EpisodeJob) -> dict[str, Any]:
    """Every field of ``job``, JSON-ready; ``source`` is null for a policy object."""
    fields = {f.name: getattr(job, f.name) for f in dataclasses.fields(job)}
    fields["source"] = job.source if isinstance(job.source, str) else None
    return jsonable(fields)


def cell_line(jobs: Sequence[EpisodeJob], records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """The results-file line of one cell (``jobs`` share policy, env and env kwargs)."""
    return {
        "policy": jobs[0].policy,
        "env": jobs[0].env,
        "episodes": [
            {"job": job_json(job), "record": record.metrics(), "trace": _trace_json(record.trace)}
            for job, record in zip(jobs, records, strict=True)
        ],
    }


def line_records(line: Mapping[str, Any]) -> list[tuple[str, EpisodeRecord]]:
    """The (job key, record) pairs of one results-file line."""
    return [
        (json.dumps(e["job"], sort_keys=True), _record(e["record"], e["trace"]))
        for e in line["episodes"]
    ]


class ResultsFile:
    """Finished cells, kept in memory and, with a path, appended to a JSON-lines file."""

    def __init__(self, path: Path | None = None, resume: bool = False) -> None:
        """Open ``path`` afresh, or with ``resume`` read the cells already there and append.

        A last line cut short (an interrupted write) is dropped; ValueError names the line of
        any other that does not read as a cell.
        """
        self.path = path
        self.records: dict[str, EpisodeRecord] = {}
        self._file: IO[str] | None = None
        if path is None:
            return
        if resume and path.is_file():
            self._read(path)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text("")
        self._file = path.open("a")

    def add(self, jobs: Sequence[EpisodeJob], records: Sequence[EpisodeRecord]) -> None:
        """Record one finished cell (appended and flushed to the file at once)."""
        line = cell_line(jobs, records)
        text = json.dumps(line, allow_nan=False)
        self.records.update(line_records(json.loads(text)))
        if self._file is not None:
            self._file.write(text + "\n")
            self._file.flush()
            os.fsync(self._file.fileno())

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _read(self, path: Path) -> None:
        lines = path.read_text().split("\n")
        if lines[-1]:  # no newline after the last line: kept if whole, else dropped
            if not _parses(lines[-1]):
                lines[-1] = ""
            path.write_text("".join(f"{line}\n" for line in lines if line))
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            try:
                self.records.update(line_records(json.loads(line)))
            except (ValueError, KeyError, TypeError) as exc:
                raise ValueError(
                    f"{path} line {number} is not a benchmark results line "
                    f"({type(exc).__name__}: {exc})"
                ) from exc


def _trace_json(trace: AngleTrace | None) -> dict[str, list] | None:
    if trace is None:
        return None
    return {
        name: [_nan_to_none(v) for v in getattr(trace, name).tolist()] for name in _TRACE_FIELDS
    }


def _record(metrics: Mapping[str, Any], trace: Mapping[str, Iterable] | None) -> EpisodeRecord:
    values = {
        f.name: math.nan if metrics[f.name] is None and f.name in _FLOAT_FIELDS else metrics[f.name]
        for f in dataclasses.fields(EpisodeRecord)
        if f.name != "trace"
    }
    angle = None
    if trace is not None:
        floats = {k: np.array([math.nan if v is None else v for v in trace[k]], dtype=float)
                  for k in _TRACE_FIELDS if k != "both_contact"}  # fmt: skip
        angle = AngleTrace(**floats, both_contact=np.array(trace["both_contact"], dtype=bool))
    return EpisodeRecord(**values, trace=angle)


def _parses(text: str) -> bool:
    try:
        json.loads(text)
    except ValueError:
        return False
    return True


def _nan_to_none(value: Any) -> Any:
    return None if isinstance(value, float) and math.isnan(value) else value
