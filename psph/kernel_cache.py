"""Where numba keeps psph's compiled kernels: one directory per version of psph's source.

numba checks a cached kernel against the file that defines it alone, but psph's kernels inline functions
from other modules (the pair terms, the kernels, the corrected interpolation). After an edit or an update
that changed only one of those, a kernel defined elsewhere would load its old machine code, silently. So
the cache lives under a directory named by a hash of all of psph's source, and any change compiles afresh.
A NUMBA_CACHE_DIR the user set is left alone.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
PREFIX = "numba-"
STALE_SECONDS = 3600.0  # another version's cache untouched this long is removed (a run may still be using it)


def source_hash(package: Path = PACKAGE) -> str:
    """A short hash of every Python file of the package, names and contents."""
    h = hashlib.blake2b(digest_size=8)
    for path in sorted(package.rglob("*.py")):
        h.update(path.relative_to(package).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _cache_root() -> Path:
    """Beside the package where it is writable (a checkout), else the user's cache directory."""
    local = PACKAGE / "__pycache__"
    try:
        local.mkdir(exist_ok=True)
        if os.access(local, os.W_OK):
            return local
    except OSError:
        pass
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "psph"


def _remove_stale(root: Path, keep: Path) -> None:
    now = time.time()
    for old in root.glob(PREFIX + "*"):
        try:
            if old != keep and now - old.stat().st_mtime > STALE_SECONDS:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass


def use_versioned_cache() -> None:
    """Point numba's cache at this source version's directory (before any kernel is decorated)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    root = _cache_root()
    directory = root / (PREFIX + source_hash())
    os.environ["NUMBA_CACHE_DIR"] = str(directory)  # read by numba on import, and by every rank and subprocess
    if "numba" in sys.modules:  # numba was imported first: its configuration is already read
        sys.modules["numba"].config.CACHE_DIR = str(directory)
    _remove_stale(root, directory)
