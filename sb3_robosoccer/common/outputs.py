"""Output folders written as a unit, under a lock.

Every command that writes results or runs (``robosoccer eval``, ``compare-baseline``,
``render``, ``curves``, ``scaling``, ``bench``, ``reproduce``, ``sweep``, ``train``) writes
its folder through one :class:`OutputFolder`:

- **A lock.** While the command runs it holds ``OUT/.robosoccer.lock`` (a
  :mod:`filelock` lock, released by the system if the process dies). A second command
  into the same folder fails at once with :class:`FolderBusyError`, which names the
  folder and the holder's PID, and writes nothing.
- **Staged results, committed together.** Results go to ``OUT/.robosoccer.staging/``
  first; :meth:`OutputFolder.commit` moves them into place together with the manifest
  ``OUT/manifest.json`` (the command, its arguments, its files), with Ctrl-C deferred.
  Before it moves anything it writes the plan of the move (``commit.json`` in the
  staging folder), so a commit cut off by SIGKILL is finished by the next command that
  takes the lock; staged files without a plan (a run that was interrupted) are dropped.
  So the folder holds a complete set, or what it held before.
- **Replace with force.** A folder that holds results (of any command, as its manifest
  says, or the files this command writes) is not written into unless ``force``; then
  the earlier set is removed whole, and nothing else: files that are no command's
  results are kept.
- **Long, resumable commands** (``train``, ``sweep``, ``reproduce``) write their runs in
  place as they go (checkpoints a rerun continues from) and record an unfinished
  manifest (``"complete": false``) when they start; the commit marks it complete.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import filelock

from sb3_robosoccer.common.fileio import atomic_path, check_folder
from sb3_robosoccer.version import __version__

__all__ = [
    "LOCK_FILE",
    "MANIFEST",
    "FolderBusyError",
    "OutputFolder",
    "ResultsExistError",
    "deferred_sigint",
    "read_manifest",
]

#: The lock file of a folder.
LOCK_FILE = ".robosoccer.lock"
#: The manifest: the command, its arguments and its files (JSON).
MANIFEST = "manifest.json"
#: Where results wait for their commit; ``holder.json`` says who holds the lock.
STAGING = ".robosoccer.staging"


class FolderBusyError(RuntimeError):
    """Another command holds the folder's lock."""


class ResultsExistError(ValueError):
    """The output folder already holds results and ``force`` was not given."""


def read_manifest(folder: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The manifest of ``folder``, or ``None`` (none, or not one of ours)."""
    try:
        data = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get("command"), str):
        return None
    if not isinstance(data.get("files"), list):
        return None
    return data


@contextlib.contextmanager
def sigint_handled_by(handler: Callable[[int, Any], None]) -> Iterator[None]:
    """Ctrl-C (SIGINT) goes to ``handler`` while the body runs, then to what it went to
    before; off the main thread, where signals are not ours to touch, nothing changes."""
    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def deferred_sigint() -> Iterator[None]:
    """Hold a Ctrl-C (SIGINT) back until the body is done, then raise it."""
    caught: list[int] = []
    with sigint_handled_by(lambda signum, frame: caught.append(signum)):
        yield
    if caught:
        raise KeyboardInterrupt


def _remove(path: Path) -> bool:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
        return True
    try:
        path.unlink()
    except FileNotFoundError:
        return False
    return True


def _plain(value: Any) -> Any:
    """A command argument as JSON: paths and enums as text, containers element-wise."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    enum_value = getattr(value, "value", None)
    if isinstance(enum_value, str):
        return enum_value
    name = getattr(value, "name", None)  # a DomainConfig: its name
    return name if isinstance(name, str) and not isinstance(value, os.PathLike) else str(value)


class OutputFolder:
    """A command's output folder: locked while the command runs, written as a unit.

    Use as a context manager; stage each result with :meth:`stage`, then :meth:`commit`::

        with OutputFolder(out, "eval", args, files=["episodes.csv"], force=force) as folder:
            write_csv(episodes, folder.stage("episodes.csv"))
            folder.commit()

    Leaving the block without a commit (an error, Ctrl-C) drops what was staged.

    :param path: the folder
    :param command: the command that writes it (``"eval"``), recorded in the manifest
    :param args: the command's arguments, recorded in the manifest
    :param files: the names this run writes (files or folders directly in ``path``); if
        one is there already and ``force`` is false, the folder is refused
    :param known: further names the command writes in other runs (``trajectories.csv``
        of ``eval --trajectories``): part of an earlier set that ``force`` removes,
        also in a folder without a manifest
    :param force: replace the earlier results instead of refusing
    :param in_place: names the command writes directly into the folder as it runs (the
        checkpoints of a run), not staged; they are part of its set
    :param accumulate: a rerun of the same command adds to its earlier set: the files it
        writes replace theirs, the others stay (``bench``'s sections); never refuses
        the command's own files
    :param manifest: write the manifest; ``False`` for a single file beside other things
        (``render``), which also never refuses
    :param hint: what the refusal of another command's results suggests
    :param say: called with a line for the user (what ``force`` removed)
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        command: str,
        args: Mapping[str, Any] | None = None,
        *,
        files: Iterable[str] = (),
        known: Iterable[str] = (),
        force: bool = False,
        in_place: Iterable[str] = (),
        accumulate: bool = False,
        manifest: bool = True,
        hint: str = "pass --force to replace them, or choose another --out",
        say: Callable[[str], None] | None = None,
    ) -> None:
        self.path = Path(path)
        self.command = command
        self.args = _plain(dict(args or {}))
        self.files = list(dict.fromkeys(files))
        self.known = [n for n in dict.fromkeys(known) if n not in self.files]
        self.force = force
        self.in_place = list(dict.fromkeys(in_place))
        self.accumulate = accumulate
        self.manifest = manifest
        self.hint = hint
        self.say = say or (lambda line: None)
        self.staging = self.path / STAGING
        self.removed: list[str] = []
        self.committed = False
        self._lock: filelock.BaseFileLock | None = None
        self._made_folder = False
        self._made_lock = False
        self._earlier: dict[str, Any] | None = None
        self._cleared = False

    # -- the lock ---------------------------------------------------------------------------
    def __enter__(self) -> OutputFolder:
        check_folder(self.path)
        self._made_folder = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        lock_path = self.path / LOCK_FILE
        self._made_lock = not lock_path.exists()
        lock = filelock.FileLock(str(lock_path), timeout=0)
        try:
            lock.acquire()
        except filelock.Timeout:
            holder = self._holder()
            raise FolderBusyError(f"{self.path}: in use by {holder}; wait for it to end") from None
        self._lock = lock
        try:
            self._recover()
            self.staging.mkdir()
            (self.staging / "files").mkdir()
            holder = {"pid": os.getpid(), "command": self.command}
            (self.staging / "holder.json").write_text(json.dumps(holder) + "\n", encoding="utf-8")
            self._earlier = read_manifest(self.path)
            self._check()
        except BaseException:
            self._release()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self._release()

    def _holder(self) -> str:
        try:
            data = json.loads((self.staging / "holder.json").read_text(encoding="utf-8"))
            return f"PID {int(data['pid'])} (robosoccer {data['command']})"
        except (OSError, ValueError, KeyError, TypeError):
            return "another process"

    def _release(self) -> None:
        if self._lock is None:
            return
        try:
            if self.staging.exists():
                shutil.rmtree(self.staging, ignore_errors=True)
        finally:
            nothing = not self.committed and not self._cleared
            if (
                nothing and self._made_folder and not any(p.name != LOCK_FILE for p in self.path.iterdir())
            ):  # a folder this run made and wrote nothing into: gone again
                (self.path / LOCK_FILE).unlink(missing_ok=True)
                self._lock.release()
                with contextlib.suppress(OSError):
                    self.path.rmdir()
            else:
                if self._made_lock and read_manifest(self.path) is None:
                    (self.path / LOCK_FILE).unlink(missing_ok=True)
                self._lock.release()
            self._lock = None

    # -- what is there ------------------------------------------------------------------------
    def _recover(self) -> None:
        """Finish a commit that was cut off (its plan is there), or drop a stale staging."""
        if not self.staging.exists():
            return
        plan_path = self.staging / "commit.json"
        try:
            plan = json.loads(plan_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            plan = None
        if isinstance(plan, dict):
            self._apply(plan)
        shutil.rmtree(self.staging, ignore_errors=True)

    def _earlier_set(self) -> list[str]:
        """The names of the earlier results present now: the manifest's and ``known``'s."""
        names = list(self._earlier["files"]) if self._earlier else []
        names += [*self.files, *self.known, *self.in_place]
        return [n for n in dict.fromkeys(names) if self._safe(n) and (self.path / n).exists()]

    @staticmethod
    def _safe(name: Any) -> bool:
        """A plain name in the folder (never ``..``, a path, or our own files)."""
        return (
            isinstance(name, str)
            and name not in ("", ".", "..", LOCK_FILE, MANIFEST, STAGING)
            and "/" not in name
            and "\\" not in name
        )

    def _check(self) -> None:
        if not self.manifest or self.force:
            return
        earlier = self._earlier
        if earlier is not None and earlier["command"] != self.command:
            shown = ", ".join(n for n in earlier["files"] if self._safe(n)) or "its manifest"
            by = f"robosoccer {earlier['command']}"
            raise ResultsExistError(f"{self.path}: already holds results of {by} ({shown}); {self.hint}")
        if self.accumulate:
            return
        existing = [n for n in self.files if (self.path / n).exists()]
        if existing:
            raise ResultsExistError(
                f"{self.path}: already holds results ({', '.join(existing)}); pass --force to overwrite"
            )

    def user_entries(self) -> list[str]:
        """The folder's entries other than the lock, the staging and the manifest, sorted."""
        return sorted(p.name for p in self.path.iterdir() if p.name not in (LOCK_FILE, STAGING, MANIFEST))

    # -- writing ------------------------------------------------------------------------------
    def stage(self, name: str) -> Path:
        """Where to write the result ``name`` (a file or folder directly in the folder)."""
        if not self._safe(name):
            raise ValueError(f"{name!r}: not a plain file name")
        if name not in self.files:
            self.files.append(name)
        return self.staging / "files" / name

    @property
    def staged(self) -> Path:
        """The staging folder itself (for writers that take a folder)."""
        return self.staging / "files"

    def _say_removed(self, names: Sequence[str]) -> None:
        if names:
            by = f" (robosoccer {self._earlier['command']})" if self._earlier else ""
            self.say(f"--force: removed the earlier results{by} from {self.path}: {', '.join(names)}")

    def start(self) -> None:
        """For a command that writes in place: with ``force``, remove the earlier set now;
        then record an unfinished manifest (so a later ``force`` knows what to remove)."""
        if self.force and not self._cleared:
            names = [n for n in self._earlier_set() if n != STAGING]
            with deferred_sigint():
                for name in names:
                    _remove(self.path / name)
            self.removed += names
            self._say_removed(names)
            self._earlier = None
        self._cleared = True
        if self.manifest:
            self._write_manifest(self._manifest(complete=False))

    def _manifest(self, complete: bool, staged: Sequence[str] = ()) -> dict[str, Any]:
        names = [*self.in_place, *self.files]
        if self.accumulate and self._earlier and self._earlier["command"] == self.command:
            names = [*self._earlier["files"], *names]
        present = {p.name for p in self.path.iterdir()} | set(staged)
        listed = [n for n in dict.fromkeys(names) if self._safe(n) and (not complete or n in present)]
        return {
            "command": self.command,
            "args": self.args,
            "files": listed,
            "complete": complete,
            "version": __version__,
        }

    def _write_manifest(self, data: Mapping[str, Any]) -> None:
        with atomic_path(self.path / MANIFEST) as tmp:
            tmp.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")

    def commit(self, in_place: Iterable[str] = ()) -> list[Path]:
        """Move the staged results into place together with the manifest (Ctrl-C waits).

        With ``force`` the earlier set goes: its files that this run does not write are
        removed (and said so). Without it, an ``accumulate`` command's earlier files stay.

        :param in_place: further names this run wrote in place (known only now)
        :return: the paths of this run's results
        """
        self.in_place = list(dict.fromkeys([*self.in_place, *in_place]))
        staged = sorted(p.name for p in self.staged.iterdir())
        self.files = list(dict.fromkeys([*self.files, *staged]))
        stale: list[str] = []
        if self.force and not self._cleared:
            stale = [n for n in self._earlier_set() if n not in staged and n not in self.in_place]
        plan = {
            "remove": stale,
            "move": staged,
            "manifest": self._manifest(complete=True, staged=staged) if self.manifest else None,
        }
        with deferred_sigint():
            with atomic_path(self.staging / "commit.json") as tmp:
                tmp.write_text(json.dumps(plan) + "\n", encoding="utf-8")
            self._apply(plan)
            shutil.rmtree(self.staging, ignore_errors=True)
            self.committed = True
        self.removed += stale
        self._say_removed(stale)
        return [self.path / n for n in self.files if (self.path / n).exists()]

    def _apply(self, plan: Mapping[str, Any]) -> None:
        """Carry out a commit's plan; safe to repeat (what was done already is skipped)."""
        for name in plan.get("remove", []):
            if self._safe(name):
                _remove(self.path / name)
        for name in plan.get("move", []):
            source = self.staging / "files" / name
            if not self._safe(name) or not source.exists():
                continue  # moved already
            target = self.path / name
            if target.exists() and (source.is_dir() or target.is_dir()):
                _remove(target)  # a rename replaces a file, not a folder
            os.replace(source, target)
        if plan.get("manifest"):
            self._write_manifest(plan["manifest"])
