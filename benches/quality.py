#!/usr/bin/env python3
"""Mesh quality side by side with Triangle, on every drawing of the corpus.

    benches/quality.py [--corpus ../shared/corpus] [--only PATTERN] [--args "..."] [--json out.json]

For each DXF, DWG and SVG drawing (and STEP/IGES with --occt) of the corpus, runs qdconvert
with its default options (plus --args) into a .vtu with line elements, then gives Triangle
the same boundary — qdconvert's own line elements as the planar straight-line graph, with
the same holes — and runs it with `-pq25` (Triangle's quality mesher, minimum angle 25°).
Prints, side by side: triangles, minimum angle, and the share of triangles below 10° and
20°. Drawings qdconvert does not mesh are listed with the first line of its error.

The holes given to Triangle are exactly the parts of the boundary's convex hull that
qdconvert leaves unmeshed: a first Triangle pass without refinement marks the regions that
contain one of qdconvert's triangles (`-pA` with one region point per qdconvert surface),
and the centroid of every unmarked triangle becomes a hole point of the second pass.

The targets (issue "solver-grade quality by default"): on every drawing, qdconvert's share
below 20° at most 1 %, and its minimum angle at least min(15°, Triangle's). The last column
says whether both hold. Needs the reference venv (scripts/setup-reference-tools.sh) and a
release build (`cargo build --release`, or --no-default-features without STEP/IGES).
"""
import argparse
import glob
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile

import multiprocessing
import resource

import meshio
import numpy as np
import triangle

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def min_angles(pts, tris):
    a, b, c = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]

    def ang(p, q, r):
        u, v = q - p, r - p
        cr = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        return np.degrees(np.arctan2(cr, (u * v).sum(1)))

    return np.minimum(np.minimum(ang(a, b, c), ang(b, c, a)), ang(c, a, b))


def summary(pts, tris):
    if len(tris) == 0:
        return {"triangles": 0, "min_angle": float("nan"), "below10": float("nan"), "below20": float("nan")}
    ang = min_angles(pts, tris)
    return {
        "triangles": int(len(tris)),
        "min_angle": float(ang.min()),
        "below10": float((ang < 10).mean()),
        "below20": float((ang < 20).mean()),
    }


def triangle_same_boundary(mesh):
    """Triangle -pq25 on qdconvert's line elements, with qdconvert's holes."""
    pts = mesh.points[:, :2]
    tris = mesh.cells_dict["triangle"]
    lines = mesh.cells_dict.get("line", np.zeros((0, 2), dtype=int))
    used = np.unique(lines)
    if len(used) < 3:
        return None
    remap = -np.ones(len(pts), dtype=int)
    remap[used] = np.arange(len(used))
    vertices = pts[used]
    segments = remap[lines]
    # one region point per surface: the centroid of one of its triangles
    surf = None
    for key in ("entity_tag", "gmsh:geometrical"):
        if key in mesh.cell_data:
            blocks = [b for (t, b) in zip([c.type for c in mesh.cells], mesh.cell_data[key]) if t == "triangle"]
            surf = np.concatenate(blocks)
            break
    regions = []
    seen = set()
    for i, s in enumerate(surf if surf is not None else np.zeros(len(tris), dtype=int)):
        if int(s) in seen:
            continue
        seen.add(int(s))
        c = pts[tris[i]].mean(0)
        regions.append([c[0], c[1], 1.0, 0.0])
    # regions that hold qdconvert triangles of every surface: mark, then holes elsewhere
    first = triangle.triangulate({"vertices": vertices, "segments": segments, "regions": regions}, "pA")
    attr = first.get("triangle_attributes", np.zeros((len(first["triangles"]), 1)))[:, 0]
    ft = first["triangles"]
    holes = first["vertices"][ft[attr == 0]].mean(1) if (attr == 0).any() else None
    # a surface region missed by the marks (a region point exactly on a segment) would turn
    # into holes; qdconvert's triangle centroids are strictly inside, so that cannot happen
    spec = {"vertices": vertices, "segments": segments}
    if holes is not None and len(holes):
        spec["holes"] = holes
    out = triangle.triangulate(spec, "pq25")
    return summary(out["vertices"], out["triangles"])


def _triangle_child(path, conn):
    # Triangle can run away on some boundaries (it loops or exhausts memory near tiny
    # angles): it runs in a child process with a memory limit
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
    try:
        conn.send(triangle_same_boundary(meshio.read(path)))
    except Exception as e:  # Triangle refuses some boundaries (crossing segments)
        conn.send(f"error: {e}")


def triangle_isolated(path, timeout):
    parent, child = multiprocessing.Pipe(duplex=False)
    p = multiprocessing.Process(target=_triangle_child, args=(path, child))
    p.start()
    r = parent.recv() if parent.poll(timeout) else "timed out"
    p.kill()
    p.join()
    return r


def drawings(corpus, occt):
    exts = ["dxf", "DXF", "dwg", "svg"] + (["step", "stp", "igs", "iges"] if occt else [])
    files = []
    for sub in ("dxf", "dwg", "svg") + (("step", "iges") if occt else ()):
        for e in exts:
            files += glob.glob(os.path.join(corpus, sub, "*." + e))
    return sorted(set(files))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--corpus", default=os.path.join(ROOT, "..", "shared", "corpus"))
    ap.add_argument("--bin", default=os.environ.get("QDCONVERT_BIN"))
    ap.add_argument("--only", default="")
    ap.add_argument("--args", default="", help="extra qdconvert arguments")
    ap.add_argument("--occt", action="store_true", help="also STEP and IGES")
    ap.add_argument("--json")
    ap.add_argument("--timeout", type=float, default=300)
    a = ap.parse_args()
    binary = a.bin
    if not binary:
        target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
        binary = os.path.join(target, "release", "qdconvert")
    if not os.path.exists(binary):
        sys.exit(f"no qdconvert binary at {binary}: build it with cargo build --release, or pass --bin")
    rows = []
    tmp = tempfile.mkdtemp(prefix="qdq-")
    print(f"{'drawing':44} | {'ours tri':>8} {'min°':>6} {'<10°':>6} {'<20°':>6} | {'Triangle':>8} {'min°':>6} {'<10°':>6} {'<20°':>6} | target")
    for f in drawings(a.corpus, a.occt):
        name = os.path.relpath(f, a.corpus)
        if a.only and a.only not in name:
            continue
        out = os.path.join(tmp, "m.vtu")
        cmd = [binary, f, "-q", "--vtk-lines", "-o", out] + shlex.split(a.args)
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=a.timeout)
        except subprocess.TimeoutExpired:
            print(f"{name:44} | timed out after {a.timeout:.0f} s")
            rows.append({"drawing": name, "error": "timeout"})
            continue
        if p.returncode != 0:
            msg = (p.stderr.strip().splitlines() or ["?"])[-1][:90]
            print(f"{name:44} | not meshed: {msg}")
            rows.append({"drawing": name, "error": msg})
            continue
        mesh = meshio.read(out)
        ours = summary(mesh.points[:, :2], mesh.cells_dict["triangle"])
        tri = triangle_isolated(out, a.timeout)
        if not isinstance(tri, dict):
            tri = {"triangles": 0, "min_angle": float("nan"), "below10": float("nan"), "below20": float("nan")}
        goal = min(15.0, tri["min_angle"]) if not math.isnan(tri["min_angle"]) else 15.0
        ok = ours["below20"] <= 0.01 and ours["min_angle"] >= goal - 1e-9
        rows.append({"drawing": name, "ours": ours, "triangle": tri, "target_met": ok})
        print(
            f"{name:44} | {ours['triangles']:8d} {ours['min_angle']:6.2f} {100*ours['below10']:5.2f}% {100*ours['below20']:5.2f}%"
            f" | {tri['triangles']:8d} {tri['min_angle']:6.2f} {100*tri['below10']:5.2f}% {100*tri['below20']:5.2f}% | {'yes' if ok else 'no'}"
        )
    meshed = [r for r in rows if "ours" in r]
    if meshed:
        met = sum(r["target_met"] for r in meshed)
        angles = sorted(r["ours"]["min_angle"] for r in meshed)
        print(f"\n{len(meshed)} drawings meshed, {len(rows) - len(meshed)} not; target met on {met}; "
              f"median minimum angle {angles[len(angles)//2]:.2f}°, worst {angles[0]:.2f}°")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
