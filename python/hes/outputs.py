"""Result files written so that a failure never leaves a half-written or mixed result
(docs/robustness.md, rule 3): each file goes to a temporary file in its own folder, is written,
flushed, fsync'ed and closed with every step checked, and is then renamed over the old one. A
failure removes the temporary and raises hes._core.OutputError (`cannot write "<file>" (<reason>)`,
exit 4 from the command lines), leaving the older file as it was.

The front ends write a result's files in one order: the detail tables first (steps.csv,
steps/<run>.csv), the summary that points at them last (summary.json, certificate.json,
run.json), so a summary never sits beside a missing or older table.
"""
from __future__ import annotations

import errno
import os
import re
import uuid
from typing import Callable

from . import _core


def _output_error(path, e: BaseException) -> _core.OutputError:
    text = str(e).strip()
    code = getattr(e, "errno", None)
    if not code:  # pyarrow: "Error writing bytes to file. Detail: [errno 27] File too large"
        found = re.search(r"\[errno (\d+)\]", text)
        code = int(found.group(1)) if found else None
    reason = os.strerror(code) if code else (text.splitlines()[0][:300] if text else type(e).__name__)
    return _core.OutputError(f'cannot write "{os.fsdecode(os.fspath(path))}" ({reason})')


def fsync_path(path) -> None:
    """Flushes a written file's data to the disk (so that after a crash the renamed file is whole)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


# HES_NO_FSYNC=1 in the environment skips the fsyncs, as it does for the C++ writer (for scratch
# outputs on a slow disk; docs/robustness.md rule 3 has the measured cost).
SYNC = os.environ.get("HES_NO_FSYNC") != "1"


def write_atomic(path, write: Callable[[str], object], *, sync: bool | None = None) -> None:
    """`write(tmp)` writes the file at the path `tmp` (a temporary beside `path`, created by the
    writer with the usual permissions); it is then fsync'ed (sync=True) and renamed to `path`.
    Any failure (a full disk, a file-size limit, a read-only folder) removes the temporary and
    raises OutputError naming `path`; the older `path`, if any, is untouched."""
    path = os.fspath(path)
    tmp = _temporary(path)
    if sync is None:
        sync = SYNC
    try:
        write(tmp)
        if sync:
            fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError) and not isinstance(e, _core.OutputError):
            raise _output_error(path, e) from None
        raise


def write_text_atomic(path, text: str, *, sync: bool | None = None) -> None:
    """write_atomic for text (UTF-8)."""
    write_atomic(path, text_writer(text), sync=sync)


def fsync_folder(folder) -> None:
    """Makes the renames in `folder` durable (a crash after the run keeps the new names)."""
    try:
        fd = os.open(folder or ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _temporary(path: str) -> str:
    folder, name = os.path.split(path)
    return os.path.join(folder, f".{name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")


def write_all(items, *, stale=(), sync: bool | None = None) -> list:
    """A result of several files, all or nothing (docs/robustness.md rule 3): `items` are
    (path, write) pairs in rename order, the detail tables first and the summary that describes
    them last. Every file is first written to its temporary (`write(tmp)`, then fsync'ed); only
    when all are written are the `stale` files (older outputs this result does not write, e.g. a
    step table under --no-steps) removed and the temporaries renamed in order, and the folders
    fsync'ed. A failed write removes every temporary and raises OutputError naming the file, so
    the folder keeps its older content untouched. Returns the paths written."""
    if sync is None:
        sync = SYNC
    staged = []  # (tmp, path)
    made = []    # folders this call created, removed again on failure
    try:
        for path, write in items:
            path = os.fspath(path)
            tmp = _temporary(path)
            try:
                _make_folders(os.path.dirname(path), made)
                staged.append((tmp, path))
                write(tmp)
                if sync:
                    fsync_path(tmp)
            except BaseException as e:
                if isinstance(e, OSError) and not isinstance(e, _core.OutputError):
                    raise _output_error(path, e) from None
                raise
        # A folder in the place of an output (a folder named summary.csv) makes its rename fail:
        # found before anything is removed or renamed, so the folder keeps its older files.
        for _, path in staged:
            if os.path.isdir(path) and not os.path.islink(path):
                raise _output_error(path, IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), path))
        for path in stale:
            remove_stale(path)
        done = 0
        for tmp, path in staged:
            try:
                os.replace(tmp, path)
            except OSError as e:
                raise _output_error(path, e) from None
            done += 1
    except BaseException:
        for tmp, _ in staged:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        for folder in reversed(made):
            try:
                os.rmdir(folder)
            except OSError:
                pass
        raise
    if sync:
        for folder in dict.fromkeys(os.path.dirname(path) for _, path in staged):
            fsync_folder(folder)
    return [path for _, path in staged]


def _make_folders(folder: str, made: list) -> None:
    """os.makedirs, remembering each folder it creates (outermost first)."""
    missing = []
    while folder and not os.path.isdir(folder):
        missing.append(folder)
        folder = os.path.dirname(folder)
    for f in reversed(missing):
        os.mkdir(f)
        made.append(f)


def text_writer(text: str) -> Callable[[str], None]:
    """A `write(tmp)` for write_all / write_atomic: the text as UTF-8, written, flushed and closed
    with every step checked (a short write raises)."""
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()

    return write


def remove_stale(path) -> None:
    """Removes an older output that this run does not write (a step table beside a summary-only
    result); OutputError when it cannot be removed."""
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass
    except OSError as e:
        raise _core.OutputError(f'cannot remove the older "{os.fsdecode(os.fspath(path))}" ({e.strerror or e})') from None
