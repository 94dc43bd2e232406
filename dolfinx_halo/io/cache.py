"""A user cache of intermediate states that scenes reuse (demo_merge's small
square): ``$DOLFINX_HALO_CACHE`` if set, else ``$XDG_CACHE_HOME/dolfinx_halo``,
else ``~/.cache/dolfinx_halo``; ``DOLFINX_HALO_CACHE=off`` bypasses it (every
state computed again, nothing stored). Entries are keyed by everything that
defines them, so a stale entry is never read."""

import hashlib
import json
import os
import shutil

ENV = "DOLFINX_HALO_CACHE"


def cache_dir():
    """The cache folder, or None when the cache is off."""
    given = os.environ.get(ENV)
    if given is not None:
        return None if given.strip().lower() in ("off", "0", "no", "") else given
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "dolfinx_halo")


def entry(prefix, key_data):
    """Path of the entry for ``key_data`` (JSON-able), or None when the cache is off."""
    folder = cache_dir()
    if folder is None:
        return None
    key = hashlib.sha1(json.dumps(key_data, sort_keys=True).encode()).hexdigest()[:16]
    return os.path.join(folder, f"{prefix}_{key}.h5")


def store(path, source):
    """Copy ``source`` into the cache entry ``path`` atomically (rank 0 calls this)."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"  # one a process: test workers may store the same entry at once
    shutil.copyfile(source, tmp)
    os.replace(tmp, path)
