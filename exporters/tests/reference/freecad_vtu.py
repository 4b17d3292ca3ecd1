# Import a VTK .vtu with FreeCAD's FEM module (run with freecadcmd).
# Input path: env QDC_INPUT; JSON result written to the file named by env QDC_OUTPUT.
import json
import os

import Fem

m = Fem.read(os.environ["QDC_INPUT"])
with open(os.environ["QDC_OUTPUT"], "w") as f:
    json.dump({"nodes": m.NodeCount, "triangles": m.TriangleCount, "edges": m.EdgeCount}, f)
