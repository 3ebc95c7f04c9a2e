"""One run at a time in an output directory.

The holder keeps an exclusive flock on `OUT/.psph.lock`, which the kernel releases when the process ends,
however it ends: so a lock whose file still names a holder but is not held was left by a process that died
(kill -9, a node crash) and is reclaimed, with a message. The file is emptied on a clean release, never
deleted (deleting it would let two later runs lock two different files).

The lock is as good as the file system's flock: on a local disk, and on NFS and Lustre mounted with flock
support, it holds across processes and nodes; where the file system has no flock, a run warns and goes on
unlocked. On NFSv3 a lock of a crashed node lasts until the server's lock recovery.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

LOCK_NAME = ".psph.lock"


class OutputBusy(Exception):
    """Another live run holds the output directory."""


class OutputLock:
    def __init__(self, out: Path):
        self.path = Path(out) / LOCK_NAME
        self._fh = None
        self.reclaimed: dict | None = None   # the dead holder's record, when a stale lock was taken over
        self.unsupported = ""   # why the file system could not lock, if it could not

    def acquire(self) -> "OutputLock":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read(fh)
            fh.close()
            raise OutputBusy(busy_message(self.path.parent, _describe(holder))) from None
        except OSError as exc:   # a file system without flock (Lustre without -o flock, NFS with nolock)
            fh.close()
            self.unsupported = f"cannot lock {self.path.parent} ({exc.strerror}): a second run into it would not be stopped"
            return self
        self.reclaimed = _read(fh)
        fh.seek(0)
        fh.truncate()
        json.dump({"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%d %H:%M:%S"),
                   "command": " ".join(sys.argv)}, fh)
        fh.flush()
        self._fh = fh
        return self

    def release(self) -> None:
        if self._fh is None:
            return
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.close()   # closing drops the flock
        self._fh = None

    def stale_message(self) -> str:
        if not self.reclaimed:
            return ""
        return (f"reclaimed the lock of {self.path.parent} left by a run that no longer runs "
                f"({_describe(self.reclaimed)})")


def _read(fh) -> dict:
    try:
        fh.seek(0)
        text = fh.read().strip()
        return json.loads(text) if text else {}
    except (OSError, ValueError):
        return {"pid": "?"}


def _describe(holder: dict) -> str:
    if not holder:
        return "holder unknown"
    return f"pid {holder.get('pid', '?')} on {holder.get('host', '?')}, started {holder.get('started', '?')}"


def holder_of(out: Path) -> str:
    """Who holds the lock of an output directory now ('' if nobody does), without taking it."""
    path = Path(out) / LOCK_NAME
    if not path.is_file():
        return ""
    try:
        fh = open(path, "r")
    except OSError:
        return ""
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _describe(_read(fh))
        except OSError:   # no flock here: nobody can be said to hold it
            return ""
        fcntl.flock(fh, fcntl.LOCK_UN)
    return ""


def busy_message(out, holder: str) -> str:
    return f"output directory {out} is in use by a running psph ({holder}); wait for it to end, or use another --out"
