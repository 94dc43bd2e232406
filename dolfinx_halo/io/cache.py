"""A user cache of intermediate states that scenes reuse (demo_merge's small
square): ``$DOLFINX_HALO_CACHE`` if set, else ``$XDG_CACHE_HOME/dolfinx_halo``,
else ``~/.cache/dolfinx_halo``; ``DOLFINX_HALO_CACHE=off`` bypasses it (every
state computed again, nothing stored). Entries are keyed by everything that
defines them, so a stale entry is never read. The package ships the entries of
demo_merge's default and --quick families (SHIPPED, :func:`shipped`), so that a
first run reads them as the second does (tests/test_shipped_states.py computes one
again and holds it against the shipped file, and checks that every one is still current)."""

import hashlib
import json
import os
import shutil

ENV = "DOLFINX_HALO_CACHE"
#: the entries shipped with the package (read where the user cache has none)
SHIPPED = os.path.join(os.path.dirname(__file__), "shipped")


def cache_dir() -> str | None:
    """The cache folder, or None when the cache is off."""
    given = os.environ.get(ENV)
    if given is not None:
        return None if given.strip().lower() in ("off", "0", "no", "") else given
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "dolfinx_halo")


def _name(prefix, key_data):
    key = hashlib.sha1(json.dumps(key_data, sort_keys=True).encode()).hexdigest()[:16]
    return f"{prefix}_{key}.h5"


def entry(prefix, key_data) -> str | None:
    """Path of the entry for ``key_data`` (JSON-able), or None when the cache is off."""
    folder = cache_dir()
    return None if folder is None else os.path.join(folder, _name(prefix, key_data))


def shipped(prefix, key_data, even_off: bool = False) -> str | None:
    """Path of the package's own entry for ``key_data``, or None (none shipped, or the cache
    off, unless ``even_off``)."""
    path = os.path.join(SHIPPED, _name(prefix, key_data))
    return path if os.path.exists(path) and (even_off or cache_dir() is not None) else None


def store(path, source) -> None:
    """Copy ``source`` into the cache entry ``path`` atomically (rank 0 calls this)."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"  # one a process: test workers may store the same entry at once
    shutil.copyfile(source, tmp)
    os.replace(tmp, path)
