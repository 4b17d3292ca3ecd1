"""Read a .vtu or .pvtu with VTK's XML readers and report counts and arrays, as one JSON line.

Usage: python vtk_read.py FILE.vtu|FILE.pvtu...  (prints {"FILE": report, ...})
"""
import json
import sys

import vtk
from vtk.util.numpy_support import vtk_to_numpy
import numpy as np

def arrays(data):
    out = {}
    for i in range(data.GetNumberOfArrays()):
        a = data.GetArray(i)
        v = vtk_to_numpy(a)
        out[a.GetName()] = {
            "type": a.GetDataTypeAsString(),
            "components": a.GetNumberOfComponents(),
            "values": [None if (isinstance(x, float) and np.isnan(x)) else x for x in v.ravel().tolist()],
        }
    return out


def read(path):
    reader = vtk.vtkXMLPUnstructuredGridReader() if path.endswith(".pvtu") else vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    if reader.GetErrorCode() != 0:
        raise SystemExit(f"VTK reader error code {reader.GetErrorCode()}")
    grid = reader.GetOutput()
    types = {}
    for i in range(grid.GetNumberOfCells()):
        t = grid.GetCellType(i)
        types[str(t)] = types.get(str(t), 0) + 1
    pts = grid.GetPoints()
    points = vtk_to_numpy(pts.GetData()).tolist() if pts is not None else []
    conn = []
    for i in range(grid.GetNumberOfCells()):
        ids = grid.GetCell(i).GetPointIds()
        conn.append([ids.GetId(k) for k in range(ids.GetNumberOfIds())])
    return {
        "points": points,
        "cells": conn,
        "cell_types": types,
        "cell_data": arrays(grid.GetCellData()),
        "point_data": arrays(grid.GetPointData()),
        "pieces": reader.GetNumberOfPieces() if hasattr(reader, "GetNumberOfPieces") else 1,
    }


print(json.dumps({p: read(p) for p in sys.argv[1:]}))
