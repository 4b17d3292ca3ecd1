# Areas of the planar faces of a STEP file, by FreeCAD's own B-rep (run with freecadcmd).
# Input: env QDC_INPUT (a STEP path); the JSON result {"planar": [areas, largest first],
# "faces": N} is written to the file named by env QDC_OUTPUT.
import json
import os

import Part

shape = Part.read(os.environ["QDC_INPUT"])
planar = []
for face in shape.Faces:
    surface = face.Surface
    if isinstance(surface, Part.Plane):
        planar.append(face.Area)
planar.sort(reverse=True)
with open(os.environ["QDC_OUTPUT"], "w") as f:
    json.dump({"planar": planar, "faces": len(shape.Faces)}, f)
