"""Files that appear complete or not at all: written as ``<name>.part``, renamed into place once complete.

Every file of a run folder goes through :func:`atomic_file`. A write that fails (a full disk, a
read-only file system, any ``OSError``, or an exception of the writer) removes its ``.part`` and
raises; files completed before it stay as they are. The ``OSError`` is raised as an
:class:`OutputError` naming the final path, so a caller can tell "this run's files could not be
written" (the run happened: ``twin run`` exits 1) from a folder refused before the run (exit 2).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


class OutputError(OSError):
    """A file of a run folder could not be written (``filename``: its final path; ``strerror``: why, e.g. no space left on device)."""


def open_for_writing(path: Path) -> BinaryIO:
    """``path`` opened for writing, binary: the one place output files are opened (the fault-injection tests replace it)."""
    return open(path, "wb")


@contextmanager
def atomic_file(path: str | Path) -> Iterator[BinaryIO]:
    """A binary file handle on ``path.part``; renamed to ``path`` once the block ends and the file is closed.

    An exception in the block (or at close, where a buffered write may fail) removes the ``.part``
    and propagates; an ``OSError`` propagates as :class:`OutputError` on ``path``.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    try:
        with open_for_writing(tmp) as fh:
            yield fh
        os.replace(tmp, path)
    except BaseException as err:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass  # a file system that refuses the write may refuse the removal too; the error below says why
        if isinstance(err, OSError) and not isinstance(err, OutputError):
            raise OutputError(err.errno, err.strerror or str(err), str(path)) from err
        raise


class PartFile:
    """A file written over a long time (a run's streamed outputs): open as ``path.part``, :meth:`commit` renames it to ``path``.

    :meth:`write` and :meth:`sync` raise :class:`OutputError` on ``path``; :meth:`discard` closes and removes the
    ``.part`` (after a failure, or a run that is not kept). Killed before either, the ``.part`` stays: complete up to
    its last :meth:`sync` (what ``twin check-run`` reads).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self.fh: BinaryIO | None = None
        with self._errors():
            self.fh = open_for_writing(self.part)

    @contextmanager
    def _errors(self) -> Iterator[None]:
        try:
            yield
        except OutputError:
            raise
        except OSError as err:
            raise OutputError(err.errno, err.strerror or str(err), str(self.path)) from err

    def write(self, data) -> int:
        assert self.fh is not None, f"{self.path}: written after commit or discard"
        with self._errors():
            return self.fh.write(data)

    def sync(self) -> None:
        """What was written so far onto the disk (a power cut keeps it)."""
        assert self.fh is not None
        with self._errors():
            self.fh.flush()
            os.fsync(self.fh.fileno())

    def commit(self) -> Path:
        """Close and rename into place."""
        assert self.fh is not None, f"{self.path}: committed twice"
        with self._errors():
            fh, self.fh = self.fh, None
            fh.close()
            os.replace(self.part, self.path)
        return self.path

    def discard(self) -> None:
        """Close (errors ignored) and remove the ``.part``."""
        fh, self.fh = self.fh, None
        try:
            if fh is not None:
                fh.close()
        except OSError:
            pass
        try:
            self.part.unlink(missing_ok=True)
        except OSError:
            pass


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_file`)."""
    with atomic_file(path) as fh:
        fh.write(data)
    return Path(path)


__all__ = ["OutputError", "PartFile", "atomic_file", "write_bytes", "open_for_writing"]
