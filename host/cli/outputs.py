"""Output folders and files, checked, created and tried before a command
computes anything; one run at a time per folder (a lock); strict JSON."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import TextIO

from .errors import CliError


def _nothing_in_the_way(option: str, folder: Path) -> None:
    """No file stands where the folder, or one of its parents, belongs."""
    for where in (folder, *folder.parents):
        if where.exists():
            if not where.is_dir():
                what = "is a file, not a folder" if where == folder else f"{where} is a file, not a folder"
                raise CliError(f"{option} {folder}: {what}", "name a folder, or move the file away")
            return


def _make_writable_folder(option: str, folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"{option} {folder}: cannot create the folder: {exc.strerror}",
                       "choose a folder you can write to") from None
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise CliError(f"{option} {folder}: cannot write there: {exc.strerror}",
                       "choose a folder you can write to") from None


# The locks this process holds on its output folders: open files whose flock
# the kernel releases when the process ends, however it ends (SIGKILL too).
_FOLDER_LOCKS: dict[Path, TextIO] = {}
LOCK_NAME = ".rins.lock"


def lock_output_folder(option: str, folder: Path) -> None:
    """One run at a time per output folder: an exclusive flock on
    FOLDER/.rins.lock (holding the pid, for the message), kept until this
    process exits, when the file is removed (a SIGKILLed run leaves it behind
    unlocked: harmless).  A second run on the folder is refused at once,
    before it writes anything, instead of interleaving its files with the
    first's.  A lock taken on a file another run removed meanwhile is taken
    again on the new one (the inode check)."""
    import atexit
    import fcntl

    folder = folder.resolve()
    if folder in _FOLDER_LOCKS:
        return
    path = folder / LOCK_NAME
    while True:
        handle = open(path, "a+")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            handle.close()
            raise CliError(f"{option} {folder}: in use by another rins run (pid {holder})",
                           "wait for it to finish, or choose another folder") from None
        try:
            same = os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        handle.close()
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    _FOLDER_LOCKS[folder] = handle
    if len(_FOLDER_LOCKS) == 1:
        atexit.register(release_output_folders)


def release_output_folders() -> None:
    """Removes this process's lock files, then lets the locks go."""
    for folder, handle in list(_FOLDER_LOCKS.items()):
        try:
            os.unlink(folder / LOCK_NAME)
        except OSError:
            pass
        handle.close()
        del _FOLDER_LOCKS[folder]


def prepare_outputs(folders: dict[str, Path | None] | None = None, files: dict[str, Path | None] | None = None) -> None:
    """Output folders and files ({option: path}; None: not asked for), checked
    all first and then created (folders, and the folders of the files) and
    tried for writing -- before any computation, so a bad path costs nothing.
    Each output folder is locked for this run (lock_output_folder)."""
    wanted_folders: dict[str, Path] = {o: p for o, p in (folders or {}).items() if p is not None}
    wanted_files: dict[str, Path] = {o: p for o, p in (files or {}).items() if p is not None}
    for option, path in wanted_files.items():
        if path.is_dir():
            raise CliError(f"{option} {path}: is a folder, not a file", "name a file")
        if path.exists() and not os.access(path, os.W_OK):
            raise CliError(f"{option} {path}: the file is not writable", "choose another name")
    wanted = [*wanted_folders.items(), *((option, path.parent) for option, path in wanted_files.items())]
    for option, folder in wanted:
        _nothing_in_the_way(option, folder)
    for option, folder in wanted:
        _make_writable_folder(option, folder)
    for option, folder in wanted_folders.items():
        lock_output_folder(option, folder)


def json_text(obj) -> str:
    """Strict JSON (what jq and JSON.parse accept): a NaN or infinity -- a
    singular installation's response, a level without runs -- becomes null."""
    def clean(x):
        if isinstance(x, float):
            return x if math.isfinite(x) else None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x
    return json.dumps(clean(obj), indent=2, allow_nan=False, default=float)
