# Import a Wavefront .obj with FreeCAD's Mesh module (run with freecadcmd).
# Input path: env QDC_INPUT; JSON result written to the file named by env QDC_OUTPUT.
import json
import os

import Mesh

m = Mesh.Mesh(os.environ["QDC_INPUT"])
with open(os.environ["QDC_OUTPUT"], "w") as f:
    json.dump({"points": m.CountPoints, "facets": m.CountFacets, "area": m.Area}, f)
