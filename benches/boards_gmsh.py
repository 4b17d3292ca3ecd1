#!/usr/bin/env python3
"""The peer of the board benchmark: Gmsh's OpenCASCADE kernel on the same generated board.

    cargo bench --no-default-features --bench boards -- --traces 100,500 --write /tmp/boards
    ~/.cache/qdconvert-venv/bin/python benches/boards_gmsh.py /tmp/boards/board100.svg ...

Reads a board SVG written by `benches/boards.rs --write` (the generator's own simple
format: one stroked `M x,y L x,y` path per track segment under a group that states
`stroke-width`, pads and vias as `<circle>`, the pour as an even-odd path of a rectangle
and polygon antipads, the outline as stroked segments) and builds it as EM users do in Gmsh:
each track segment a rectangle with a disk at each end (the round caps), each pad and via a
disk, the pour a rectangle less disk antipads, every piece fused into the copper area
(`occ.fuse`, the union a fragment-and-mesh route starts from), then a 2D mesh with
`Mesh.MeshSizeMax` set to the narrowest trace width and curvature sizing on (12 points per
2π), so that every trace is resolved across its width. Prints the times of the boolean
step and of the mesh, the faces and the triangles. One thread.
"""
import math
import re
import sys
import time

import gmsh

NUM = r"(-?[0-9.]+)"


def parse(path):
    """Track segments (x0, y0, x1, y1, width), disks (x, y, r), the pour rectangle and its
    antipads (each as the circumscribed circle of its polygon)."""
    text = open(path).read()
    segs, disks, pour, antipads = [], [], None, []
    width = None
    for m in re.finditer(r"<g style=\"([^\"]*)\">|</g>|<path ([^>]*)/>|<circle ([^>]*)/>", text):
        if m.group(1) is not None:
            w = re.search(r"stroke-width:([0-9.]+)", m.group(1))
            outline = "#D0D2CD" in m.group(1)
            width = None if outline or w is None or "fill:none" not in m.group(1) else float(w.group(1))
        elif m.group(2) is not None:
            attrs = m.group(2)
            d = re.search(r'd="([^"]*)"', attrs).group(1)
            pts = [(float(a), float(b)) for a, b in re.findall(NUM + "," + NUM, d)]
            if "evenodd" in attrs:
                rect = pts[:4]
                pour = (min(p[0] for p in rect), min(p[1] for p in rect), max(p[0] for p in rect), max(p[1] for p in rect))
                rest = pts[4:]
                for k in range(0, len(rest), 32):
                    poly = rest[k : k + 32]
                    cx = sum(p[0] for p in poly) / len(poly)
                    cy = sum(p[1] for p in poly) / len(poly)
                    antipads.append((cx, cy, math.dist(poly[0], (cx, cy))))
            elif width is not None and len(pts) == 2:
                segs.append((pts[0][0], pts[0][1], pts[1][0], pts[1][1], width))
        elif m.group(3) is not None:
            a = m.group(3)
            g = lambda k: float(re.search(k + r'="([^"]+)"', a).group(1))
            disks.append((g("cx"), g("cy"), g("r")))
    return segs, disks, pour, antipads


def mesh_board(path):
    segs, disks, pour, antipads = parse(path)
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.model.add("board")
    occ = gmsh.model.occ
    t0 = time.perf_counter()
    pieces = []
    for (x0, y0, x1, y1, w) in segs:
        length = math.hypot(x1 - x0, y1 - y0)
        r = occ.addRectangle(0, -w / 2, 0, length, w)
        occ.rotate([(2, r)], 0, 0, 0, 0, 0, 1, math.atan2(y1 - y0, x1 - x0))
        occ.translate([(2, r)], x0, y0, 0)
        pieces.append((2, r))
        pieces.append((2, occ.addDisk(x0, y0, 0, w / 2, w / 2)))
        pieces.append((2, occ.addDisk(x1, y1, 0, w / 2, w / 2)))
    for (x, y, r) in disks:
        pieces.append((2, occ.addDisk(x, y, 0, r, r)))
    if pour is not None:
        p = occ.addRectangle(pour[0], pour[1], 0, pour[2] - pour[0], pour[3] - pour[1])
        holes = [(2, occ.addDisk(x, y, 0, r, r)) for (x, y, r) in antipads]
        if holes:
            cut, _ = occ.cut([(2, p)], holes)
            pieces.extend(cut)
        else:
            pieces.append((2, p))
    copper, _ = occ.fuse(pieces[:1], pieces[1:])
    occ.synchronize()
    t1 = time.perf_counter()
    narrowest = min((s[4] for s in segs), default=0.1)
    gmsh.option.setNumber("Mesh.MeshSizeMax", narrowest)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 12)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.model.mesh.generate(2)
    t2 = time.perf_counter()
    types, tags, _ = gmsh.model.mesh.getElements(2)
    tris = sum(len(t) for ty, t in zip(types, tags) if ty == 2)
    faces = len(gmsh.model.getEntities(2))
    gmsh.finalize()
    return len(segs), faces, t1 - t0, t2 - t1, tris


def main():
    print(f"{'board':>28} {'segments':>8} {'faces':>6} {'fuse s':>8} {'mesh s':>8} {'triangles':>10}")
    for path in sys.argv[1:]:
        n, faces, tb, tm, tris = mesh_board(path)
        print(f"{path.split('/')[-1]:>28} {n:>8} {faces:>6} {tb:>8.3f} {tm:>8.3f} {tris:>10}")


if __name__ == "__main__":
    main()
