"""Radial fields set from profile columns (a state moved between meshes, or the march's
settled profile as a Newton start)."""

import numpy as np


def set_fields(target, columns) -> None:
    """Set the Model ``target``'s fields named in ``columns`` ('r' and any of 'A', 'e',
    'V', on every rank) by linear interpolation in R; below the first r (a mesh
    reaching deeper) the local power laws of the two innermost values, A, e ~ r^s and
    V ~ r."""
    r = np.asarray(columns["r"])
    for name in ("A", "e", "V"):
        if name not in columns:
            continue
        u = getattr(target, name)
        x = u.function_space.tabulate_dof_coordinates()[:, 0]
        y = np.asarray(columns[name])
        values = np.interp(x, r, y)
        deeper = (x < r[0]) & (x > 0)  # a node at R = 0 keeps the innermost value
        if np.any(deeper) and r[0] > 0:
            if name == "V":
                values[deeper] = y[0] * x[deeper] / r[0]
            elif y[0] > 0 and y[1] > 0:
                values[deeper] = y[0] * (x[deeper] / r[0]) ** (np.log(y[1] / y[0]) / np.log(r[1] / r[0]))
        u.x.array[:] = values
        u.x.scatter_forward()
    target.commit()
