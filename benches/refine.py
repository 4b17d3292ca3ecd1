#!/usr/bin/env python3
"""Delaunay refinement by area and angle, side by side with Triangle and Gmsh.

    benches/refine.py [--bin PATH] [--areas 1e-3,1e-4,1e-5] [--angle 28] [--no-gmsh]

The thesis's disk in a box (the unit square with a disk of radius 0.3 at its centre, both
faces meshed) is meshed by qdconvert with `--min-angle ANGLE --max-area A`, written as MSH
2.2; Triangle gets qdconvert's own line elements as the boundary (the same planar
straight-line graph) and runs with `-pq<ANGLE>a<A>`. Printed side by side: triangles,
smallest angle, the share below the angle bound, the largest triangle over the bound, and
the meshing time (ours: partition + triangulation with refinement + repair +
classification, from `--stats`; Triangle: its call) as triangles per second, one thread.
Gmsh (Frontal-Delaunay, `Mesh.Algorithm` 6, one thread) meshes the same line elements with
a uniform size tuned until its count is within 20 % of ours (it has no angle or area bound
to ask for; its smallest angle and largest triangle are what it gives), timed over
`generate(2)`. Needs the reference venv (scripts/setup-reference-tools.sh) and a release
build.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import meshio
import numpy as np
import triangle

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from peers import gmsh_mesh  # noqa: E402


def dxf(size=1.0, r=0.3):
    out = ["0", "SECTION", "2", "ENTITIES"]
    c = [(0, 0), (size, 0), (size, size), (0, size)]
    for i in range(4):
        a, b = c[i], c[(i + 1) % 4]
        out += ["0", "LINE", "8", "0", "10", repr(a[0]), "20", repr(a[1]), "11", repr(b[0]), "21", repr(b[1])]
    out += ["0", "CIRCLE", "8", "0", "10", repr(size / 2), "20", repr(size / 2), "40", repr(r * size)]
    out += ["0", "ENDSEC", "0", "EOF"]
    return "\n".join(out) + "\n"


def min_angles(p, t):
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]

    def corner(u, v, w):
        x, y = v - u, w - u
        cos = (x * y).sum(1) / np.linalg.norm(x, axis=1) / np.linalg.norm(y, axis=1)
        return np.degrees(np.arccos(np.clip(cos, -1, 1)))

    return np.minimum(np.minimum(corner(a, b, c), corner(b, c, a)), corner(c, a, b))


def areas(p, t):
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    return 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.environ.get("QDCONVERT_BIN"))
    ap.add_argument("--areas", default="1e-3,1e-4,1e-5")
    ap.add_argument("--angle", type=float, default=28.0)
    ap.add_argument("--no-gmsh", action="store_true", help="leave Gmsh out")
    a = ap.parse_args()
    binary = a.bin
    if not binary:
        target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
        binary = os.path.join(target, "release", "qdconvert")
    if not os.path.exists(binary):
        sys.exit(f"no qdconvert binary at {binary}: build it with cargo build --release, or pass --bin")
    theta = a.angle
    print(f"{'max area':>9} | {'ours tri':>8} {'min°':>6} {'<bound':>7} {'big/A':>6} {'tri/s':>8} | "
          f"{'Triangle':>8} {'min°':>6} {'<bound':>7} {'big/A':>6} {'tri/s':>8} | ratio | "
          f"{'Gmsh':>8} {'min°':>6} {'<bound':>7} {'big/A':>6} {'tri/s':>8} | ratio")
    with tempfile.TemporaryDirectory() as d:
        src = os.path.join(d, "disk.dxf")
        with open(src, "w") as f:
            f.write(dxf())
        for s in a.areas.split(","):
            A = float(s)
            out, st = os.path.join(d, "disk.msh"), os.path.join(d, "disk.json")
            subprocess.run([binary, src, "--min-angle", str(theta), "--max-area", repr(A),
                            "--msh-version", "2.2", "-o", out, "--stats", st, "-q", "--threads", "1"],
                           check=True, capture_output=True)
            stats = json.load(open(st))
            m = meshio.read(out)
            p, t = m.points[:, :2], m.cells_dict["triangle"]
            tm = stats["times"]
            ours_s = tm["partition"] + tm.get("merge", 0.0) + tm["triangulate"] + tm["repair"] + tm["classify"]
            lines = m.cells_dict["line"]
            used = np.unique(lines)
            index = {v: i for i, v in enumerate(used)}
            pslg = {"vertices": p[used], "segments": np.array([[index[x], index[y]] for x, y in lines])}
            # Triangle's switches take plain decimals ("a1e-05" would read as a1)
            sw = f"pq{theta:g}a{A:.12f}Q"
            t0 = time.perf_counter()
            T = triangle.triangulate(pslg, sw)
            tri_s = time.perf_counter() - t0
            oa, ta = min_angles(p, t), min_angles(T["vertices"], T["triangles"])
            ob, tb = areas(p, t).max() / A, areas(T["vertices"], T["triangles"]).max() / A
            ours_rate, tri_rate = len(t) / ours_s, len(T["triangles"]) / tri_s
            row = (f"{A:>9.0e} | {len(t):>8} {oa.min():>6.2f} {100 * (oa < theta).mean():>6.2f}% {ob:>6.3f} {ours_rate / 1e6:>7.2f}M | "
                   f"{len(T['triangles']):>8} {ta.min():>6.2f} {100 * (ta < theta).mean():>6.2f}% {tb:>6.3f} {tri_rate / 1e6:>7.2f}M | {ours_rate / tri_rate:5.2f}")
            if not a.no_gmsh:
                gn, gs, gp, gt = gmsh_mesh(pslg["vertices"], pslg["segments"], "all", len(t), 1.0, algorithm=6)
                ga = min_angles(gp, gt)
                gb = areas(gp, gt).max() / A
                g_rate = gn / gs
                row += (f" | {gn:>8} {ga.min():>6.2f} {100 * (ga < theta).mean():>6.2f}% {gb:>6.3f} {g_rate / 1e6:>7.2f}M"
                        f" | {ours_rate / g_rate:5.2f}")
            print(row, flush=True)


if __name__ == "__main__":
    main()
