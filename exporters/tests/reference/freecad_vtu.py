# Import VTK .vtu files with FreeCAD's FEM module (run with freecadcmd).
# Input paths: env QDC_INPUTS, one per line; the JSON result {path: report} is written to
# the file named by env QDC_OUTPUT.
import json
import os

import Fem

result = {}
for path in os.environ["QDC_INPUTS"].splitlines():
    m = Fem.read(path)
    result[path] = {"nodes": m.NodeCount, "triangles": m.TriangleCount}
with open(os.environ["QDC_OUTPUT"], "w") as f:
    json.dump(result, f)
