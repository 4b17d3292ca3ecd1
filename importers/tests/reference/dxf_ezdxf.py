"""Reference facts about DXF files, read with ezdxf, for the DXF reader's cross-checks.

    dxf_ezdxf.py counts FILE...    model-space entity counts per type, INSERTs exploded
    dxf_ezdxf.py geometry FILE     exploded LINE/ARC/CIRCLE/LWPOLYLINE geometry in WCS

Both print one JSON object on stdout.

counts: {path: {"ok": true, "insunits": n, "counts": {TYPE: n}} | {"ok": false, "error": msg}}.
Every model-space entity is counted by its dxftype(); an INSERT also counts, once per
row/column copy, every entity of its block (recursively, at most 32 levels deep, a block
that contains itself is not entered), and its attached ATTRIBs once. This is the same
explosion the Rust reader does, counted by source type (ezdxf's virtual_entities() would
turn arcs under a non-uniform scale into ellipses, which is geometry, not a count).

geometry: {"insunits": n, "lines": [[x0, y0, x1, y1]], "circles": [[cx, cy, r]],
"arcs": [[cx, cy, r, xs, ys, xe, ye]], "polylines": [[[x, y], ...]],
"ellipses": [[xs, ys, xm, ym, xe, ye]] (start, middle and end point),
"splines": [[[x, y], ...]] (17 points along the curve),
"hatches": [{"handle": h, "paths": [[[x, y], ...]]}] (exact points along each boundary path
of the model-space HATCHes, in WCS: polyline vertices and bulge midpoints, points along each
edge from ezdxf's construction tools)}, from the model space with INSERTs
exploded recursively by virtual_entities() (for MINSERTs by multi_insert()). Splines are
sampled only when ezdxf can evaluate them (it cannot evaluate the compact periodic layout).
"""

import json
import math
import sys

import ezdxf
from ezdxf import recover
from ezdxf.entities.boundary_paths import BoundaryPathType
from ezdxf.math import Vec2, Vec3

MAX_DEPTH = 32


def load(path):
    """ezdxf.readfile (needed for binary DXF), then the recover loader for damaged files."""
    try:
        return ezdxf.readfile(path)
    except Exception as first:  # noqa: BLE001 - any failure falls back to recover
        try:
            doc, _auditor = recover.readfile(path)
            return doc
        except Exception as second:  # noqa: BLE001
            raise RuntimeError(f"readfile: {first}; recover: {second}") from second


def count_into(doc, entities, counts, stack):
    for e in entities:
        t = e.dxftype()
        counts[t] = counts.get(t, 0) + 1
        # An invisible INSERT shows nothing: its block is not entered (as in the reader).
        if t != "INSERT" or e.dxf.get("invisible", 0):
            continue
        attribs = len(getattr(e, "attribs", []))
        if attribs:
            counts["ATTRIB"] = counts.get("ATTRIB", 0) + attribs
        name = e.dxf.name
        if name.upper() in stack or len(stack) >= MAX_DEPTH:
            continue
        block = doc.blocks.get(name)
        if block is None or block.block_record.is_xref:
            continue
        copies = max(e.dxf.get("row_count", 1), 1) * max(e.dxf.get("column_count", 1), 1)
        for _ in range(copies):
            count_into(doc, block, counts, stack + [name.upper()])


def counts(paths):
    out = {}
    for p in paths:
        try:
            doc = load(p)
            c = {}
            count_into(doc, doc.modelspace(), c, [])
            out[p] = {"ok": True, "insunits": doc.header.get("$INSUNITS", 0), "counts": c}
        except Exception as e:  # noqa: BLE001 - reported to the Rust test
            out[p] = {"ok": False, "error": f"{type(e).__name__}: {e}"}
    return out


def explode(entity, sink, depth):
    if depth >= MAX_DEPTH:
        return
    parts = [entity]
    if entity.mcount > 1:
        parts = list(entity.multi_insert())
    for part in parts:
        for v in part.virtual_entities():
            if v.dxftype() == "INSERT":
                explode(v, sink, depth + 1)
            else:
                sink.append(v)


def boundary_points(bp):
    """Exact points on a hatch boundary path, in its OCS: polyline vertices and bulge-arc
    midpoints; for edge paths, points along each edge from ezdxf's construction tools."""
    if bp.type == BoundaryPathType.POLYLINE:
        v = [Vec2(x, y) for x, y, *_ in bp.vertices]
        bulges = [b[2] if len(b) > 2 else 0.0 for b in bp.vertices]
        out = []
        for i, p in enumerate(v):
            out.append(p)
            q = v[(i + 1) % len(v)]
            if bulges[i] and p != q:
                d = q - p
                # The arc's midpoint: the sagitta (bulge x half chord) right of the chord.
                out.append(p.lerp(q) + Vec2(d.y, -d.x) * (bulges[i] / 2.0))
        return [(p.x, p.y) for p in out]
    out = []
    for e in bp.edges:
        name = e.type.name
        if name == "LINE":
            pts = [e.start, e.end, Vec2(e.start).lerp(Vec2(e.end))]
        elif name == "ARC":
            ct = e.construction_tool()
            sweep = (ct.end_angle - ct.start_angle) % 360.0 or 360.0
            pts = list(ct.vertices([ct.start_angle + sweep * k / 8.0 for k in range(9)]))
        elif name == "ELLIPSE":
            ct = e.construction_tool()
            s, f = ct.start_param, ct.end_param
            sweep = (f - s) % math.tau or math.tau
            pts = list(ct.vertices([s + sweep * k / 8.0 for k in range(9)]))
        else:  # SPLINE
            pts = list(e.construction_tool().approximate(16))
        out.extend((p[0], p[1]) for p in pts)
    return out


def geometry(path):
    doc = load(path)
    flat = []
    for e in doc.modelspace():
        if e.dxftype() == "INSERT":
            explode(e, flat, 0)
        else:
            flat.append(e)
    out = {
        "insunits": doc.header.get("$INSUNITS", 0),
        "lines": [],
        "circles": [],
        "arcs": [],
        "polylines": [],
        "ellipses": [],
        "splines": [],
    }
    out["hatches"] = []
    for h in doc.modelspace().query("HATCH"):
        ocs, z = h.ocs(), h.dxf.elevation.z
        paths = []
        for bp in h.paths:
            pts = [ocs.to_wcs(Vec3(x, y, z)) for x, y in boundary_points(bp)]
            paths.append([[v.x, v.y] for v in pts])
        out["hatches"].append({"handle": h.dxf.handle, "paths": paths})
    for e in flat:
        t = e.dxftype()
        if t == "LINE":
            s, f = e.dxf.start, e.dxf.end
            out["lines"].append([s.x, s.y, f.x, f.y])
        elif t == "CIRCLE":
            c = e.ocs().to_wcs(e.dxf.center)
            out["circles"].append([c.x, c.y, e.dxf.radius])
        elif t == "ARC":
            c = e.ocs().to_wcs(e.dxf.center)
            s, f = e.start_point, e.end_point
            out["arcs"].append([c.x, c.y, e.dxf.radius, s.x, s.y, f.x, f.y])
        elif t == "LWPOLYLINE":
            out["polylines"].append([[v.x, v.y] for v in e.vertices_in_wcs()])
        elif t == "ELLIPSE":
            ct = e.construction_tool()
            s, f = ct.start_param, ct.end_param
            sweep = (f - s) % math.tau or math.tau
            pts = list(ct.vertices([s, s + sweep / 2, s + sweep]))
            out["ellipses"].append([c for v in pts for c in (v.x, v.y)])
        elif t == "SPLINE":
            try:
                pts = list(e.construction_tool().approximate(16))
            except Exception:  # noqa: BLE001 - a layout ezdxf cannot evaluate
                continue
            out["splines"].append([[v.x, v.y] for v in pts])
    return out


def main(argv):
    if len(argv) < 3 or argv[1] not in ("counts", "geometry"):
        print(__doc__, file=sys.stderr)
        return 2
    if argv[1] == "counts":
        result = counts(argv[2:])
    else:
        result = geometry(argv[2])
    json.dump(result, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
