# Import Wavefront .obj files with FreeCAD's Mesh module (run with freecadcmd).
# Input paths: env QDC_INPUTS, one per line; the JSON result {path: report} is written to
# the file named by env QDC_OUTPUT.
import json
import os

import Mesh

result = {}
for path in os.environ["QDC_INPUTS"].splitlines():
    m = Mesh.Mesh(path)
    result[path] = {"points": m.CountPoints, "facets": m.CountFacets, "area": m.Area}
with open(os.environ["QDC_OUTPUT"], "w") as f:
    json.dump(result, f)
