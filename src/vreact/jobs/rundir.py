"""The run directory: the one place a job's output lives, and the rules for reusing it.

A :class:`RunDir` owns

- the **config file** (``config.json`` unless named otherwise): what defines the results,
  plus the code version that started them. A directory with another config is refused
  *before anything is written*, naming every differing key with both values. A job's
  *growable* counts (an evaluation's episodes and repeats) may be raised on a resume, which
  extends the run, but never lowered. Keys that only
  say where or how fast a run goes (:data:`NOT_CONFIG`: the output path, workers, backend,
  Ray address, progress, ...) never count, so a moved or copied directory resumes;
- the **lock** (``.lock``): one writer at a time, refused with a clear error otherwise;
- the **code version**: a resume with another commit warns (the records will mix
  versions), or is refused with ``strict_version``;
- the **journal** (``episodes.jsonl`` unless named otherwise): one JSON line per finished
  task, appended and flushed as tasks finish. On reload a last line cut short (a kill in
  mid-write) is dropped with a warning and the file cut back to its last whole line; damage
  before the last line is an error, and a repeated key keeps the first.
"""

from __future__ import annotations

import contextlib
import json
import warnings
from collections.abc import Callable, Hashable, Iterable
from pathlib import Path
from typing import Any

from vreact.errors import UsageError
from vreact.jobs.util import exclusive_lock, read_json_dict, write_json
from vreact.jobs.version import code_version, config_diff, version_key

LOCK_FILE = ".lock"
# Keys that say where or how a run goes, not what it computes: never part of the identity.
NOT_CONFIG = ("code_version", "out", "workers", "backend", "ray_address", "progress")


def _is_count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


class ForeignRecordError(UsageError):
    """A journal line that parses but cannot belong to this run (raised by a ``key``)."""


class RunDir:
    """One job's output directory (see the module docstring).

    ``config``: what defines the results (plain JSON); ``job``: the command, for messages
    (``"vreact evaluate"``); ``what``: what the directory holds (``"an evaluation"``);
    ``ignore``: further keys of the saved file that are no part of the identity (e.g. a
    status the job keeps there); ``validate(saved)``: raises when a saved config is not of
    this job at all; ``owned(path)``: whether ``path`` (a directory without a config file)
    holds this job's outputs, so that it is not silently adopted; ``defaults``: the values
    of options added since a run started (a saved config without them had these);
    ``keep``: keys of :data:`NOT_CONFIG` that do change this job's results; ``growable``:
    integer keys a resume may raise (extending the run: :attr:`grown` says so after
    :meth:`check`) but not lower; ``normalize``: the saved config as this code would write
    the same one (e.g. a config written before a format change), compared instead of it.
    """

    def __init__(
        self,
        path: str | Path,
        config: dict,
        *,
        job: str,
        what: str,
        config_file: str = "config.json",
        journal: str = "episodes.jsonl",
        ignore: Iterable[str] = (),
        strict_version: bool = False,
        validate: Callable[[dict], None] | None = None,
        owned: Callable[[Path], bool] | None = None,
        defaults: dict | None = None,
        keep: Iterable[str] = (),
        growable: Iterable[str] = (),
        normalize: Callable[[dict], dict] | None = None,
    ):
        self.path = Path(path)
        self.config = config
        self.job, self.what = job, what
        self.config_path = self.path / config_file
        self.journal_path = self.path / journal
        self.ignore = tuple(k for k in NOT_CONFIG if k not in keep) + tuple(ignore)
        self.strict_version = strict_version
        self.validate, self.owned = validate, owned
        self.defaults = dict(defaults or {})
        self.growable = tuple(growable)
        self.normalize = normalize
        self.grown = False  # whether the last check found a raised growable count
        self.version = code_version()
        self.saved: dict | None = None
        self._journal = None

    # ------------------------------------------------------------------ identity
    @property
    def fresh(self) -> str:
        return f"use a new --out, or delete {self.path} to start fresh"

    def check(self) -> dict | None:
        """The saved config (None for a new directory). Raises when the directory cannot
        be resumed with this config. Reads only."""
        out = self.path
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out {out} exists and is not a directory")
        if not self.config_path.is_file():
            held = out.is_dir() and (
                self.journal_path.exists() or (self.owned is not None and self.owned(out))
            )
            if held:
                raise UsageError(
                    f"{out} is not empty but holds no {self.config_path.name}, so it cannot "
                    f"be resumed as {self.what} safely; {self.fresh}"
                )
            return None
        try:
            saved = json.loads(self.config_path.read_text())
        except ValueError as e:
            raise UsageError(f"{self.config_path} is not valid JSON ({e}); {self.fresh}") from e
        if not isinstance(saved, dict):
            raise UsageError(f"{self.config_path} does not hold a config mapping; {self.fresh}")
        if self.validate is not None:
            self.validate(saved)
        if self.normalize is not None:
            saved = self.normalize(saved)
        saved = {**{k: v for k, v in self.defaults.items() if k not in saved}, **saved}
        if self.strict_version and version_key(saved.get("code_version")) != version_key(
            self.version
        ):
            raise UsageError(
                f"{out} was made by code version {saved.get('code_version')}, this is "
                f"{self.version}; results of two code versions must not mix: {self.fresh}"
            )
        grown = self._grown(saved)
        diff = config_diff(saved, self.config, ignore=self.ignore + grown)
        if diff:
            shown = "; ".join(f"{k}: {a!r} there, {b!r} now" for k, (a, b) in diff.items())
            raise UsageError(
                f"{out} holds {self.what} with a different config, differing in "
                f"{', '.join(diff)} ({shown}); resuming would mix results: {self.fresh}"
            )
        self.saved, self.grown = saved, bool(grown)
        return saved

    def _grown(self, saved: dict) -> tuple[str, ...]:
        """The growable keys this config raises; a UsageError where it lowers one."""
        grown = []
        for k in self.growable:
            had, now = saved.get(k), self.config.get(k)
            if not (_is_count(had) and _is_count(now)) or had == now:
                continue  # equal, or not counts: the config diff judges them
            if now < had:
                raise UsageError(
                    f"{self.path} holds a run of {had} {k}; --{k} {now} would leave the "
                    f"records beyond it out of its results: use --{k} {had} (or more, to "
                    f"extend the run), or a new --out"
                )
            grown.append(k)
        return tuple(grown)

    @property
    def saved_version(self) -> Any:
        return self.saved.get("code_version") if self.saved is not None else self.version

    def versions_differ(self) -> bool:
        return self.saved is not None and version_key(self.saved_version) != version_key(
            self.version
        )

    def warn_if_mixed(self, records: str = "records") -> bool:
        """Warn (and return True) when a resume runs other code than the start did."""
        if not self.versions_differ():
            return False
        warnings.warn(
            f"{self.path} was started with code version {self.saved_version}, resumed with "
            f"{self.version}: its {records} will mix code versions",
            stacklevel=3,
        )
        return True

    # ------------------------------------------------------------------ writing
    @contextlib.contextmanager
    def open(self, extra: dict | None = None):
        """Create the directory, take its lock and write the config file if it is new
        (with ``extra`` entries) or its growable counts were raised (it names the raised
        counts from then on); yields self. Call :meth:`check` first."""
        self.path.mkdir(parents=True, exist_ok=True)
        busy = f"another `{self.job}` is writing to {self.path}; wait for it or use another --out"
        with exclusive_lock(self.path / LOCK_FILE, busy, mode="a"):
            if self.grown or (self.saved is None and not self.config_path.is_file()):
                self.save(extra)
            try:
                yield self
            finally:
                if self._journal is not None:
                    self._journal.close()
                    self._journal = None

    def save(self, extra: dict | None = None) -> None:
        """(Re)write the config file: the config, the code version and ``extra``."""
        version = self.saved_version if self.saved is not None else self.version
        write_json(self.config_path, {**self.config, "code_version": version, **(extra or {})})

    def read_saved(self) -> dict:
        """The config file as it is now (e.g. with the job's status entries)."""
        return read_json_dict(self.config_path) or {}

    # ------------------------------------------------------------------ journal
    def append(self, record: dict) -> None:
        """Append one record to the journal and flush it."""
        if self._journal is None:
            self._journal = open(self.journal_path, "ab")
        self._journal.write((json.dumps(record) + "\n").encode())
        self._journal.flush()

    def rewrite_journal(self, records: list[dict]) -> None:
        """Replace the journal by ``records`` (atomically)."""
        if self._journal is not None:
            self._journal.close()
            self._journal = None
        tmp = self.journal_path.with_name(self.journal_path.name + ".tmp")
        tmp.write_text("".join(json.dumps(r) + "\n" for r in records))
        tmp.replace(self.journal_path)

    def load_journal(self, key: Callable[[dict], Hashable]) -> list[dict]:
        """The journal's records, first of each ``key(record)`` kept, repairing a last line
        cut short (see the module docstring). ``key`` raises ``ValueError`` for a line that
        is no record (damage) and :class:`ForeignRecordError` for one of another run."""
        path = self.journal_path
        if not path.exists():
            return []
        data = path.read_bytes()
        chunks = data.split(b"\n")
        records: list[dict] = []
        seen: set = set()
        valid_end = offset = 0
        dropped = None
        for n, chunk in enumerate(chunks):
            start, offset = offset, offset + len(chunk) + 1
            if not chunk.strip():
                continue
            try:
                rec = json.loads(chunk)
                if not isinstance(rec, dict):
                    raise ValueError("not a JSON object")
                k = key(rec)
            except ForeignRecordError as e:
                raise ForeignRecordError(f"{path}: line {n + 1} {e}") from e
            except (ValueError, KeyError, TypeError, UnicodeDecodeError) as e:
                if any(c.strip() for c in chunks[n + 1 :]):
                    raise UsageError(
                        f"{path}: line {n + 1} is not a valid record ({e}) and is not the "
                        "last line, so the file is damaged (not just cut short); fix or "
                        "delete it"
                    ) from e
                dropped = n + 1
                break
            if k in seen:
                warnings.warn(f"{path}: line {n + 1} repeats {k}; keeping the first", stacklevel=3)
            else:
                seen.add(k)
                records.append(rec)
            valid_end = start + len(chunk)
        tail = data[valid_end:]
        if dropped is not None:
            warnings.warn(
                f"{path}: the last line ({dropped}) is cut short (the run was interrupted "
                "while writing it); dropped it, that task will be run again",
                stacklevel=3,
            )
        if dropped is not None or (valid_end and not tail.startswith(b"\n")) or tail.strip():
            with open(path, "r+b") as f:
                f.truncate(valid_end)
                if valid_end:
                    f.seek(valid_end)
                    f.write(b"\n")
        return records
