"""Read a mesh file with meshio and report points, cell blocks and cell data as one JSON line.

Usage: python meshio_read.py FILE
"""
import json
import sys

import meshio
import numpy as np

mesh = meshio.read(sys.argv[1])


def plain(a):
    a = np.asarray(a)
    if a.dtype.kind == "f":
        return [None if np.isnan(x) else float(x) for x in a.ravel()]
    return a.ravel().tolist()


print(json.dumps({
    "points": np.asarray(mesh.points, dtype=float).tolist(),
    "cells": [{"type": b.type, "connectivity": np.asarray(b.data).tolist()} for b in mesh.cells],
    "cell_data": {k: [plain(v) for v in blocks] for k, blocks in mesh.cell_data.items()},
    "point_data": {k: plain(v) for k, v in mesh.point_data.items()},
    "field_data": {k: np.asarray(v).tolist() for k, v in mesh.field_data.items()},
}))
