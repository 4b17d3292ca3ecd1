#!/usr/bin/env python3
"""Side-by-side benchmark: qdconvert's engine, Triangle and Gmsh on the same inputs, in one run.

    benches/peers.py [--cases disk5,disk7,disk9,holes6,holes8] [--threads 1,2]

Runs `cargo bench --bench engine` (which also writes each case's boundary chords as a
Triangle .poly file), then meshes the same planar straight-line graph with Triangle
(`-pq30a<area>`, the max area tuned until the triangle count is within 20 % of ours) and with
Gmsh (Delaunay, one thread, mesh size tuned the same way), and prints triangles per second,
minimum and mean quality Q (thesis eq. 3.1) side by side, with our speed as a ratio of each
peer's. Needs the reference venv (scripts/setup-reference-tools.sh): triangle, gmsh, numpy.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import triangle
import gmsh


def read_poly(path):
    with open(path) as f:
        lines = [l.split() for l in f if l.strip() and not l.startswith("#")]
    n = int(lines[0][0])
    pts = np.array([[float(x) for x in l[1:3]] for l in lines[1 : n + 1]])
    m = int(lines[n + 1][0])
    segs = np.array([[int(l[1]) - 1, int(l[2]) - 1] for l in lines[n + 2 : n + 2 + m]])
    return pts, segs


def quality(pts, tris):
    a, b, c = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
    area = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    h = ((b - a) ** 2).sum(1) + ((c - b) ** 2).sum(1) + ((a - c) ** 2).sum(1)
    q = 4 * math.sqrt(3) * area / h
    return float(q.min()), float(q.mean())


def loops_of(pts, segs):
    """Chains the segments into closed loops (each vertex has degree 2 in these cases)."""
    nxt = {}
    for a, b in segs:
        nxt.setdefault(int(a), []).append(int(b))
        nxt.setdefault(int(b), []).append(int(a))
    seen = set()
    loops = []
    for s in sorted(nxt):
        if s in seen:
            continue
        loop = [s]
        seen.add(s)
        prev, cur = None, s
        while True:
            cand = [v for v in nxt[cur] if v != prev and (v not in seen or v == s)]
            if not cand:
                break
            v = cand[0]
            if v == s:
                break
            loop.append(v)
            seen.add(v)
            prev, cur = cur, v
        loops.append(loop)
    return loops


def signed_area(pts, loop):
    p = pts[loop]
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def hole_points(pts, segs, regions):
    """For even-odd cases (the plate), a point inside each hole loop."""
    if regions != "evenodd":
        return None
    loops = loops_of(pts, segs)
    areas = [abs(signed_area(pts, l)) for l in loops]
    outer = int(np.argmax(areas))
    holes = []
    for i, l in enumerate(loops):
        if i != outer:
            holes.append(pts[l].mean(0))
    return np.array(holes) if holes else None


def fixed(x):
    """Triangle reads the area switch as plain decimal digits: no exponent."""
    return ("%.24f" % x).rstrip("0")


def run_triangle(pts, segs, regions, target, area):
    geom = {"vertices": pts, "segments": segs}
    h = hole_points(pts, segs, regions)
    if h is not None:
        geom["holes"] = h
    amax = area / target * 1.6
    best = None
    for _ in range(8):
        t0 = time.perf_counter()
        out = triangle.triangulate(geom, "pq30a%sQ" % fixed(amax))
        dt = time.perf_counter() - t0
        n = len(out["triangles"])
        best = (n, dt, out)
        if abs(n - target) <= 0.2 * target:
            break
        amax *= n / target
    n, _, out = best
    # time again, best of 3 at the chosen size
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        out = triangle.triangulate(geom, "pq30a%sQ" % fixed(amax))
        times.append(time.perf_counter() - t0)
    qmin, qmean = quality(out["vertices"], out["triangles"])
    return n, min(times), qmin, qmean


def run_gmsh(pts, segs, regions, target, area):
    n, dt, xy, tri_idx = gmsh_mesh(pts, segs, regions, target, area)
    qmin, qmean = quality(xy, tri_idx)
    return n, dt, qmin, qmean


def gmsh_mesh(pts, segs, regions, target, area, algorithm=5):
    """Gmsh (`Mesh.Algorithm`: 5 Delaunay, 6 Frontal-Delaunay), one thread, on the loops of
    the segments, its uniform mesh size tuned until the triangle count is within 20 % of
    `target`; returns (triangles, seconds of `generate(2)`, node xy, triangles as rows)."""
    loops = loops_of(pts, segs)
    areas = [abs(signed_area(pts, l)) for l in loops]
    order = np.argsort(areas)[::-1]
    h = math.sqrt(4 * area / (math.sqrt(3) * target))
    best = None
    for _ in range(6):
        gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.option.setNumber("Mesh.Algorithm", algorithm)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 0)
        gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
        gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
        gmsh.model.add("m")
        geo = gmsh.model.geo
        ptag = {}
        for i, p in enumerate(pts):
            ptag[i] = geo.addPoint(float(p[0]), float(p[1]), 0.0, h)
        ctags = []
        for l in loops:
            lines = [geo.addLine(ptag[l[k]], ptag[l[(k + 1) % len(l)]]) for k in range(len(l))]
            ctags.append(geo.addCurveLoop(lines))
        outer = int(order[0])
        inner = [ctags[int(i)] for i in order[1:]]
        geo.addPlaneSurface([ctags[outer]] + inner)
        if regions == "all":
            for i in order[1:]:
                geo.addPlaneSurface([ctags[int(i)]])
        geo.synchronize()
        t0 = time.perf_counter()
        gmsh.model.mesh.generate(2)
        dt = time.perf_counter() - t0
        types, tags, nodes = gmsh.model.mesh.getElements(2)
        tri = np.concatenate([np.array(nn).reshape(-1, 3) for t, nn in zip(types, nodes) if t == 2])
        ntags, coords, _ = gmsh.model.mesh.getNodes()
        index = {int(t): i for i, t in enumerate(ntags)}
        xy = np.array(coords).reshape(-1, 3)[:, :2]
        tri_idx = np.vectorize(lambda t: index[int(t)])(tri)
        n = len(tri)
        gmsh.finalize()
        best = (n, dt, xy, tri_idx)
        if abs(n - target) <= 0.2 * target:
            break
        h *= math.sqrt(n / target)
    return best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="disk5,disk7,disk9,holes6,holes8")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--no-gmsh-above", type=int, default=3_000_000, help="skip Gmsh above this many triangles")
    args = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as d:
        cmd = ["cargo", "bench", "--no-default-features", "--bench", "engine", "--",
               "--cases", args.cases, "--threads", args.threads, "--poly", d]
        print("$", " ".join(cmd), flush=True)
        subprocess.run(cmd, cwd=root, check=True)
        ours = {}
        with open(os.path.join(d, "ours.jsonl")) as f:
            for line in f:
                r = json.loads(line)
                ours[r["case"]] = r
        print()
        print("%-8s %10s %12s %7s %7s | %10s %12s %7s %7s %6s | %10s %12s %7s %7s %6s" % (
            "case", "ours tri", "ours tri/s", "Q min", "Q mean",
            "Triangle", "tri/s", "Q min", "Q mean", "ratio",
            "Gmsh", "tri/s", "Q min", "Q mean", "ratio"))
        for case in args.cases.split(","):
            o = ours[case]
            pts, segs = read_poly(os.path.join(d, case + ".poly"))
            regions = "all" if case.startswith("disk") else "evenodd"
            ours_rate = o["triangles"] / o["seconds"]
            tn, tt, tqmin, tqmean = run_triangle(pts, segs, regions, o["triangles"], o["area"])
            t_rate = tn / tt
            row = "%-8s %10d %12.0f %7.4f %7.4f | %10d %12.0f %7.4f %7.4f %6.2f" % (
                case, o["triangles"], ours_rate, o["q_min"], o["q_mean"],
                tn, t_rate, tqmin, tqmean, ours_rate / t_rate)
            if o["triangles"] <= args.no_gmsh_above:
                gn, gt, gqmin, gqmean = run_gmsh(pts, segs, regions, o["triangles"], o["area"])
                g_rate = gn / gt
                row += " | %10d %12.0f %7.4f %7.4f %6.2f" % (gn, g_rate, gqmin, gqmean, ours_rate / g_rate)
            else:
                row += " | %10s" % "skipped"
            print(row, flush=True)


if __name__ == "__main__":
    sys.exit(main())
