"""Read a mesh file with meshio and report points, cell blocks and cell data as one JSON line.

Usage: python meshio_read.py FILE...  (prints {"FILE": report, ...})
"""
import json
import sys

import meshio
import numpy as np

def plain(a):
    a = np.asarray(a)
    if a.dtype.kind == "f":
        return [None if np.isnan(x) else float(x) for x in a.ravel()]
    return a.ravel().tolist()


def read(path):
    mesh = meshio.read(path)
    return {
    "points": np.asarray(mesh.points, dtype=float).tolist(),
    "cells": [{"type": b.type, "connectivity": np.asarray(b.data).tolist()} for b in mesh.cells],
    "cell_data": {k: [plain(v) for v in blocks] for k, blocks in mesh.cell_data.items()},
    "point_data": {k: plain(v) for k, v in mesh.point_data.items()},
    "field_data": {k: np.asarray(v).tolist() for k, v in mesh.field_data.items()},
}


print(json.dumps({p: read(p) for p in sys.argv[1:]}))
