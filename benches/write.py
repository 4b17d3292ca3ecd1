#!/usr/bin/env python3
"""Writing a large mesh, side by side with meshio, in one run.

    benches/write.py [--triangles 10000000]

Runs the exporters' `write_speed` example (an n x n grid of squares, two triangles each,
two surfaces, boundary curves, one partition) and then meshio 5.3 writing the same grid
(same points and triangles, built with numpy, the boundary lines and physical/geometrical
tags as cell data) in the formats both have: Gmsh 4.1 ASCII and binary, Gmsh 2.2 ASCII,
VTU (binary, uncompressed) and OBJ. Prints seconds and megabytes for both and our speed as
a ratio of meshio's (its time over ours). Needs the reference venv
(scripts/setup-reference-tools.sh) and cargo.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

import meshio
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def grid(triangles):
    n = max(1, int(np.ceil(np.sqrt(triangles / 2.0))))
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1))
    pts = np.column_stack([i.ravel() * 1e-3, j.ravel() * 1e-3, np.zeros(i.size)])
    ii, jj = np.meshgrid(np.arange(n), np.arange(n))
    a = (jj * (n + 1) + ii).ravel()
    b, c, d = a + 1, a + n + 2, a + n + 1
    tris = np.empty((2 * a.size, 3), dtype=np.int64)
    tris[0::2] = np.column_stack([a, b, c])
    tris[1::2] = np.column_stack([a, c, d])
    surf = np.repeat(1 + (ii.ravel() >= n // 2), 2).astype(np.int32)
    k = np.arange(n)
    lines = np.concatenate([
        np.column_stack([k, k + 1]),
        np.column_stack([k * (n + 1) + n, (k + 1) * (n + 1) + n]),
        np.column_stack([n * (n + 1) + k + 1, n * (n + 1) + k]),
        np.column_stack([(k + 1) * (n + 1), k * (n + 1)]),
    ])
    curve = np.repeat(np.arange(1, 5, dtype=np.int32), n)
    # the entity each node is classified on, which meshio's 4.1 writer needs: the sides'
    # nodes on their curves, the others on their surface
    dim_tags = np.column_stack([np.full(len(pts), 2), 1 + (i.ravel() >= n // 2)])
    for c in range(4):
        dim_tags[lines[c * n:(c + 1) * n, 0]] = (1, c + 1)
    return meshio.Mesh(
        pts,
        [("line", lines), ("triangle", tris)],
        point_data={"gmsh:dim_tags": dim_tags},
        cell_data={
            "gmsh:physical": [curve, surf],
            "gmsh:geometrical": [curve, surf],
        },
    )


def ours(triangles, out):
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "qdconvert-exporters",
           "--example", "write_speed", "--", str(triangles), out, "1"]
    text = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    res = {}
    for line in text.splitlines():
        m = re.match(r"\s*(\S+): +([0-9.]+)(ms|s|µs)\s+([0-9.]+) MB", line)
        if m:
            t = float(m.group(2)) * {"s": 1.0, "ms": 1e-3, "µs": 1e-6}[m.group(3)]
            res[m.group(1)] = (t, float(m.group(4)))
    return text.splitlines()[0], res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--triangles", type=int, default=10_000_000)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        head, mine = ours(a.triangles, d)
        print(head)
        mesh = grid(a.triangles)
        rows = [
            ("mesh.msh", "gmsh 4.1 ASCII", dict(file_format="gmsh", binary=False)),
            ("mesh.bin.msh", "gmsh 4.1 binary", dict(file_format="gmsh", binary=True)),
            ("mesh.v22.msh", "gmsh 2.2 ASCII", dict(file_format="gmsh22", binary=False)),
            ("mesh.vtu", "vtu binary", dict(file_format="vtu", binary=True, compression=None)),
            ("mesh.obj", "obj", dict(file_format="obj")),
        ]
        print(f"{'format':18} | {'ours s':>8} {'MB':>8} | {'meshio s':>8} {'MB':>8} | ratio")
        for ours_name, label, kw in rows:
            path = os.path.join(d, "meshio_" + ours_name)
            t0 = time.perf_counter()
            if kw["file_format"] == "obj":
                meshio.Mesh(mesh.points, [mesh.cells[1]]).write(path, file_format="obj")
            else:
                mesh.write(path, **kw)
            t = time.perf_counter() - t0
            mb = os.path.getsize(path) / 1e6
            os.remove(path)
            ot, omb = mine.get(ours_name, (float("nan"), float("nan")))
            print(f"{label:18} | {ot:8.2f} {omb:8.1f} | {t:8.2f} {mb:8.1f} | {t / ot:5.1f}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
