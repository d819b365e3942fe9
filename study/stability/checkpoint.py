"""Results kept as they finish: one small JSON file per result in a checkpoint folder.

`study stability region` (one file per probe trial) and `study stability chart` (one per batch
of cells) write each result as it is computed, so that a run killed at any moment (kill -9
included) keeps everything that had finished, and the same command run again reuses it and
computes only the rest. Each file is written aside and renamed into place (`os.replace`), so a
file either holds a complete result or does not exist; a leftover ``.tmp`` file is ignored.

The folder's ``request.json`` holds what the results depend on (the fingerprint); a checkpoint
is reused only for the same fingerprint, so a changed request never mixes in stale results.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REQUEST_FILE = "request.json"
_SAFE = re.compile(r"[A-Za-z0-9._+-]{1,120}")


class CheckpointError(ValueError):
    """A checkpoint folder that belongs to another request (or cannot be read)."""


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` aside, then rename: never a half-written file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


def fingerprint_hash(request: dict[str, Any]) -> str:
    """A short hash of a JSON-ready request (stable over key order)."""
    return hashlib.sha256(json.dumps(request, sort_keys=True).encode()).hexdigest()[:12]


def file_hash(path: Path) -> str:
    """SHA-256 of a file's bytes (a protocol's content, so an edited file is another request)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@dataclass(frozen=True)
class Checkpoint:
    """A folder of results keyed by name (see the module docstring).

    Attributes:
        folder: Where the result files are.
    """

    folder: Path

    @classmethod
    def open(cls, folder: Path, request: dict[str, Any]) -> Checkpoint:
        """The checkpoint in ``folder`` for ``request`` (created when missing).

        Raises:
            CheckpointError: ``folder`` holds the results of another request; the message names
                the keys that differ.
        """
        folder.mkdir(parents=True, exist_ok=True)
        ref = folder / REQUEST_FILE
        want = json.loads(json.dumps(request, sort_keys=True))
        if ref.exists():
            try:
                have = json.loads(ref.read_text())
            except ValueError as exc:
                raise CheckpointError(f"{ref}: not a checkpoint request ({exc})") from None
            if _canonical(have) != _canonical(want):  # as text: NaN equals NaN
                keys = sorted(
                    k for k in set(have) | set(want) if _canonical(have.get(k)) != _canonical(want.get(k))
                )
                raise CheckpointError(
                    f"{folder} holds the results of another request (it differs in: {', '.join(keys)})"
                )
        else:
            write_atomic(ref, json.dumps(want, indent=2, sort_keys=True))
        return cls(folder)

    def _path(self, key: str) -> Path:
        name = key if _SAFE.fullmatch(key) else hashlib.sha256(key.encode()).hexdigest()[:24]
        return self.folder / f"{name}.json"

    def put(self, key: str, value: dict[str, Any]) -> None:
        """Keep one result (atomically; NaN is written as JSON's NaN extension)."""
        write_atomic(self._path(key), json.dumps({"key": key, "value": value}))

    def get(self, key: str) -> dict[str, Any] | None:
        """The result kept under ``key`` (None: not computed yet)."""
        path = self._path(key)
        if not path.is_file():
            return None
        record = json.loads(path.read_text())
        return record["value"] if record.get("key") == key else None

    def items(self) -> dict[str, dict[str, Any]]:
        """Every kept result by key."""
        out: dict[str, dict[str, Any]] = {}
        for path in sorted(self.folder.glob("*.json")):
            if path.name == REQUEST_FILE:
                continue
            record = json.loads(path.read_text())
            out[str(record["key"])] = record["value"]
        return out

    def __len__(self) -> int:
        return sum(1 for p in self.folder.glob("*.json") if p.name != REQUEST_FILE)

    def remove(self) -> None:
        """Delete the folder (after the complete results are written)."""
        shutil.rmtree(self.folder, ignore_errors=True)


class KeptResults:
    """Results of pure functions keyed by name, kept in a `Checkpoint` in chunks as they finish.

    `map` returns the results of ``items`` in order: those kept by an earlier run from the
    checkpoint, the rest from ``imap`` (which yields (index, result) as each finishes, e.g. from
    a process pool), writing a chunk file every `flush_items` results or `flush_s` seconds, and
    the rest at the end. Without a checkpoint it is a plain map.

    Attributes:
        store: The checkpoint (None: nothing kept).
        flush_items, flush_s: When a chunk is written.
        reused: How many results came from the checkpoint so far.
    """

    def __init__(self, store: Checkpoint | None, flush_items: int = 100, flush_s: float = 1.0) -> None:
        self.store = store
        self.flush_items = flush_items
        self.flush_s = flush_s
        self.reused = 0
        self._kept: dict[str, dict[str, Any]] = {}
        self._chunks = 0
        if store is not None:
            for name, value in store.items().items():
                phase = name.rsplit("-", 2)[0]
                self._kept.setdefault(phase, {}).update(value["items"])
                self._chunks += 1

    def kept(self) -> int:
        """How many results the checkpoint held when opened."""
        return sum(len(v) for v in self._kept.values())

    def map(
        self,
        phase: str,
        imap: Callable[[list[Any]], Iterator[tuple[int, Any]]],
        items: Sequence[Any],
        keys: Sequence[str],
        encode: Callable[[Any], Any] = lambda r: r,
        decode: Callable[[Any], Any] = lambda r: r,
    ) -> list[Any]:
        """The results of ``items`` (named ``keys`` within ``phase``), reused or computed."""
        have = self._kept.setdefault(phase, {})
        results: dict[int, Any] = {}
        todo: list[int] = []
        for i, key in enumerate(keys):
            if key in have:
                results[i] = decode(have[key])
                self.reused += 1
            else:
                todo.append(i)
        pending: dict[str, Any] = {}
        last = time.perf_counter()
        for j, result in imap([items[i] for i in todo]):
            i = todo[j]
            results[i] = result
            if self.store is None:
                continue
            pending[keys[i]] = encode(result)
            if len(pending) >= self.flush_items or time.perf_counter() - last >= self.flush_s:
                self._flush(phase, pending)
                pending, last = {}, time.perf_counter()
        if pending:
            self._flush(phase, pending)
        return [results[i] for i in range(len(items))]

    def _flush(self, phase: str, pending: dict[str, Any]) -> None:
        assert self.store is not None
        self._chunks += 1
        self.store.put(f"{phase}-{self._chunks:06d}-{os.getpid()}", {"items": pending})
        self._kept.setdefault(phase, {}).update(pending)
