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
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from finemotion._strict_json import dumps
from finemotion.errors import JournalMismatchError

__all__ = ["JOURNAL_NAME", "Journal"]

JOURNAL_NAME = "rows.jsonl"
_KIND = "finemotion-study-journal"


class Journal:
    """The rows already computed for a study in a folder, and the file new rows go to.

    Args:
        folder: the output folder.
        fingerprint: the study's fingerprint.
        study: the study's name (for messages).
        restart: discard an existing journal instead of resuming it.

    Raises:
        JournalMismatchError: the folder's journal belongs to another question.
    """

    def __init__(
        self, folder: Path, fingerprint: str, study: str, *, restart: bool = False
    ) -> None:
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
        """Close the file."""
        self._file.close()
