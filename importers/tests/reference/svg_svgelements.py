"""Reference reading of SVG files with svgelements, for the SVG importer's cross-check.

Usage: python svg_svgelements.py FILE...

Prints one JSON object: {file: {"shapes": [...]}} or {file: {"error": "..."}}. Each shape
is {"tag", "id", "bbox": [xmin, ymin, xmax, ymax], "length"} in the root viewport's
pixels at 96 dpi, y down, after every transform and viewport mapping, in document order.
Shapes of zero length are left out; moves and zero-length closes are not part of a box.
"""
import json
import sys

import svgelements as se


def shapes(path):
    svg = se.SVG.parse(path, ppi=96.0)
    out = []
    for e in svg.elements():
        if not isinstance(e, se.Shape) or isinstance(e, se.SVG):
            continue
        # reified: the element's transform applied to the segments themselves
        p = abs(e if isinstance(e, se.Path) else se.Path(e))
        if len(p) == 0:
            continue
        # lengths to ~1e-9 relative: ample for a 1e-6 comparison, and fast in pure Python
        drawn = [(s, float(s.length(error=1e-9))) for s in p if not isinstance(s, se.Move)]
        drawn = [(s, n) for s, n in drawn if n > 0.0]
        length = sum(n for _, n in drawn)
        if length == 0.0:
            continue
        # the box of the drawn segments: moves and zero-length closes paint nothing
        boxes = [s.bbox() for s, _ in drawn]
        bb = [min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes), max(b[3] for b in boxes)]
        out.append({
            "tag": type(e).__name__.lower(),
            "id": e.id,
            "bbox": [float(v) for v in bb],
            "length": length,
        })
    return out


def main():
    result = {}
    for f in sys.argv[1:]:
        try:
            result[f] = {"shapes": shapes(f)}
        except Exception as ex:  # report, never crash: the Rust side decides
            result[f] = {"error": f"{type(ex).__name__}: {ex}"}
    json.dump(result, sys.stdout)


if __name__ == "__main__":
    main()
