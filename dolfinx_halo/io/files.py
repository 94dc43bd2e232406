"""Plain files: summary.json and its kin (strict JSON, written atomically),
one-line JSON for scripts, and CSV columns."""

import csv
import errno
import json
import os
import re

import numpy as np


def write_json(path, data, comm) -> None:
    """Write ``data`` as JSON from rank 0, atomically (temporary file + rename)."""
    if comm.rank == 0:
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            json.dump(_strict(data), f, indent=2, sort_keys=True, default=_json_default, allow_nan=False)
            f.write("\n")
        os.replace(tmp, path)
    comm.barrier()


def json_line(data) -> str:
    """``data`` as one line of strict JSON (non-finite numbers as null)."""
    return json.dumps(_strict(data), default=_json_default, allow_nan=False)


def write_csv(path, columns, comm) -> None:
    """Write a dict of equal-length columns (numbers, or words) as CSV from rank 0."""
    if comm.rank == 0:
        names = list(columns)
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(names)
            for row in zip(*(columns[n] for n in names)):
                writer.writerow([v if isinstance(v, str) else f"{v:.17g}" for v in row])
    comm.barrier()


def read_csv(path) -> dict[str, np.ndarray]:
    """Columns of a CSV written by :func:`write_csv`, as numpy arrays."""
    with open(path) as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def _strict(value):
    """Strict JSON: a non-finite number becomes null (JSON has no inf or NaN)."""
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if isinstance(value, (float, np.floating)) and not np.isfinite(value):
        return None
    return value


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def disk_full(err: BaseException) -> bool:
    """Whether ``err`` says a file could not be written for want of space (Python's OSError
    ENOSPC, or HDF5's 'errno = 28' in h5py's message)."""
    text = str(err)
    return isinstance(err, OSError) and (err.errno in (errno.ENOSPC, errno.EDQUOT) or "errno = 28" in text
                                         or "No space left on device" in text)


def unwritten_file(err: OSError) -> str | None:
    """The file an OSError could not write (its filename, or the one HDF5 names), or None."""
    if err.filename:
        return str(err.filename)
    found = re.search(r"filename = '([^']+)'", str(err))
    return found.group(1) if found else None


def as_float(x) -> float:
    """x as a float, NaN for None (a missing number in a table's column)."""
    return float("nan") if x is None else float(x)


def write_rows(path, rows) -> None:
    """Write a list of dicts (one a row, the first row's keys as the header) as CSV (the caller's
    rank writes)."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
