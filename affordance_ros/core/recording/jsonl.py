"""Append-only JSON Lines datasets: one header line, then one record per line.

Collected data must survive a crash: every record is written as one line, flushed and fsynced
before the writer returns, so a crash loses at most the record in flight. A torn last line
(the process died mid-write) is reported and skipped by the reader, and the writer truncates
it before appending, so a run can be resumed from the same file.

The header pins what the records mean (format name, version, the run's configuration): a
resumed run with a different configuration is refused instead of mixing two experiments.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path


class DatasetError(ValueError):
    """The file is not a dataset of the expected format, or does not match the run."""


@dataclass
class JsonlContents:
    header: dict
    records: list[dict]
    torn_tail: bool = False  # the last line was incomplete (crash mid-write) and was skipped
    valid_bytes: int = 0  # length of the file up to the last complete line
    problems: list[str] = field(default_factory=list)


def read_jsonl(path: str | Path, format_name: str) -> JsonlContents:
    """Read a dataset; raises DatasetError if the header is missing or of another format."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DatasetError(f"cannot read dataset {path}: {exc}") from exc
    lines = data.split(b"\n")
    # The part after the last newline is either empty or a torn line.
    complete, tail = lines[:-1], lines[-1]
    contents = JsonlContents(header={}, records=[], valid_bytes=len(data) - len(tail))
    if tail.strip():
        contents.torn_tail = True
        contents.problems.append(f"{path}: incomplete last line ({len(tail)} bytes) skipped")
    if not complete:
        if contents.torn_tail:
            raise DatasetError(f"{path}: header line is incomplete")
        raise DatasetError(f"{path} is empty")
    try:
        header = json.loads(complete[0])
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: header is not JSON: {exc}") from exc
    found = header.get("format") if isinstance(header, dict) else None
    if found != format_name:
        raise DatasetError(f"{path} is not a {format_name} dataset (format {found!r})")
    contents.header = header
    for k, line in enumerate(complete[1:], start=2):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{path}: line {k} is corrupt: {exc}") from exc
        contents.records.append(rec)
    return contents


class JsonlWriter:
    """Appends records to a dataset file, creating it with `header` or resuming it.

    Resuming checks that the existing header equals `header` on every key in `match_keys`
    (default: all keys) and truncates a torn last line."""

    def __init__(self, path: str | Path, header: dict, match_keys: tuple[str, ...] | None = None):
        self.path = Path(path)
        self.header = dict(header)
        self.existing: list[dict] = []
        self.problems: list[str] = []
        if self.path.exists() and self.path.stat().st_size > 0:
            contents = read_jsonl(self.path, header["format"])
            keys = match_keys if match_keys is not None else tuple(header)
            diff = [k for k in keys if contents.header.get(k) != header.get(k)]
            if diff:
                raise DatasetError(
                    f"{self.path} was written by a run with different settings ({', '.join(diff)}"
                    f"); use another output file or the same settings to resume")
            self.existing = contents.records
            self.problems = contents.problems
            if contents.torn_tail:
                with open(self.path, "r+b") as f:
                    f.truncate(contents.valid_bytes)
            self._file = open(self.path, "a", encoding="utf-8")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "w", encoding="utf-8")
            self._write_line(self.header)

    def _write_line(self, obj: dict) -> None:
        self._file.write(json.dumps(obj, separators=(",", ":")) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, record: dict) -> None:
        self._write_line(record)

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> JsonlWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def iter_records(path: str | Path, format_name: str) -> Iterator[dict]:
    yield from read_jsonl(path, format_name).records
