"""The journal of a study's rows: appended as runs finish, reused only by the same question.

``rows.jsonl`` in the output folder starts with a header line holding the fingerprint of
the study's resolved definition ([`Study.fingerprint`][finemotion.studies.Study.fingerprint]:
scenario, fixed and varied values, controllers,
seed, settle time, band, the URDF's digest, the package version). A rerun into the same
folder resumes only when the fingerprints match; anything else (another study, the same
study changed, a file without a header, a damaged line) is refused with
[`JournalMismatchError`][finemotion.JournalMismatchError], which says how to start over. A last
line cut
by an interruption is removed before appending: its run simply runs again.

A folder serves one command at a time: while a journal is open, and for the whole life of
``finemotion run``, ``campaign`` and ``reproduce``, the folder's lock file
(``.finemotion.lock``, an ``flock``, holding the holder's pid) is held, and a second command
into the same folder is refused at once with
[`FolderLockedError`][finemotion.FolderLockedError]. The lock file is removed on release; a
holder that was killed leaves at most an unlocked file, which the next command takes over.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from finemotion._strict_json import dumps
from finemotion.errors import FolderLockedError, JournalMismatchError

__all__ = ["JOURNAL_NAME", "LOCK_NAME", "Journal", "locked_folder"]

JOURNAL_NAME = "rows.jsonl"
LOCK_NAME = ".finemotion.lock"
_KIND = "finemotion-study-journal"

_held: dict[Path, tuple[int, int]] = {}
"""The folders this process holds: resolved folder -> (lock file descriptor, holds)."""
_held_guard = threading.Lock()


def _holder(path: Path) -> int | None:
    try:
        return int(path.read_text(encoding="ascii").strip())
    except (OSError, ValueError):
        return None


def _acquire(folder: Path) -> int:
    """The descriptor of ``folder``'s lock file, locked by this process, its pid written in.

    Raises:
        FolderLockedError: another process holds it.
    """
    path = folder / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise FolderLockedError(folder, _holder(path)) from None
        # The holder before us may have removed the file between our open and our lock:
        # the lock is then on a file no one else sees, so take the one at the path again.
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode("ascii"))
            return fd
        os.close(fd)


@contextlib.contextmanager
def locked_folder(folder: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold ``folder``'s lock while the block runs (re-entrant within this process).

    Raises:
        FolderLockedError: another process holds it (its pid named).
    """
    key = Path(folder).resolve()
    with _held_guard:
        fd, holds = _held.get(key) or (_acquire(key), 0)
        _held[key] = (fd, holds + 1)
    try:
        yield Path(folder)
    finally:
        with _held_guard:
            fd, holds = _held.pop(key)
            if holds > 1:
                _held[key] = (fd, holds - 1)
            else:
                with contextlib.suppress(FileNotFoundError):
                    (key / LOCK_NAME).unlink()
                os.close(fd)  # releases the lock, once the file is gone


class Journal:
    """The rows already computed for a study in a folder, and the file new rows go to.

    Args:
        folder: the output folder.
        fingerprint: the study's fingerprint.
        study: the study's name (for messages).
        restart: discard an existing journal instead of resuming it.

    Raises:
        FolderLockedError: another process writes into the folder.
        JournalMismatchError: the folder's journal belongs to another question.
    """

    def __init__(
        self, folder: Path, fingerprint: str, study: str, *, restart: bool = False
    ) -> None:
        self._lock = contextlib.ExitStack()
        self._lock.enter_context(locked_folder(folder))
        try:
            self._open(folder, fingerprint, study, restart=restart)
        except BaseException:
            self._lock.close()
            raise

    def _open(self, folder: Path, fingerprint: str, study: str, *, restart: bool) -> None:
        self.path = folder / JOURNAL_NAME
        self.fingerprint = fingerprint
        self.study = study
        self.rows: dict[tuple[int, str], dict[str, Any]] = {}
        if restart and self.path.exists():
            self.path.unlink()
        if self.path.is_file() and self.path.stat().st_size:
            self._read()
        else:
            header = {"journal": _KIND, "study": study, "fingerprint": fingerprint}
            self.path.write_text(json.dumps(header) + "\n", encoding="utf-8")
        self._file = self.path.open("a", encoding="utf-8")

    def _refuse(self, why: str, found: str | None) -> JournalMismatchError:
        return JournalMismatchError(
            f"{self.path}: {why}, so its rows do not answer study '{self.study}' as it is now "
            "defined. Run again with --restart (restart=True) to discard them, or choose "
            "another output folder (--out)",
            path=self.path,
            expected=self.fingerprint,
            found=found,
        )

    def _read(self) -> None:
        data = self.path.read_bytes()
        if not data.endswith(b"\n"):
            # A line cut by an interruption: drop it, its run runs again.
            cut = data.rfind(b"\n") + 1
            with self.path.open("r+b") as f:
                f.truncate(cut)
            data = data[:cut]
        lines = data.decode("utf-8", errors="replace").splitlines()
        try:
            header = json.loads(lines[0]) if lines else None
        except json.JSONDecodeError:
            header = None
        if not isinstance(header, dict) or header.get("journal") != _KIND:
            raise self._refuse(
                "the journal has no finemotion header (it was not written by a study)", None
            )
        found = header.get("fingerprint")
        if found != self.fingerprint:
            raise self._refuse(
                f"the journal was written by another definition (study "
                f"'{header.get('study')}', fingerprint {str(found)[:12]}, expected "
                f"{self.fingerprint[:12]})",
                found if isinstance(found, str) else None,
            )
        for number, line in enumerate(lines[1:], start=2):
            try:
                row = json.loads(line)
                key = (int(row["condition"]), str(row["controller"]))
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                raise self._refuse(f"line {number} of the journal is damaged", found) from None
            self.rows[key] = row

    def append(self, row: Mapping[str, Any]) -> None:
        """Write one row as a JSON line (``null`` for what was not measured) and flush."""
        self._file.write(dumps(dict(row)) + "\n")
        self._file.flush()

    def close(self) -> None:
        """Close the file and release the folder."""
        try:
            self._file.close()
        finally:
            self._lock.close()
