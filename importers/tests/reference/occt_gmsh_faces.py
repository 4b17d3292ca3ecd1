"""Gmsh's OCC import of a STEP or IGES file, face by face, as JSON on standard output.

usage: python occt_gmsh_faces.py FILE

Prints {"surfaces": [...], "curves": N} where each surface has its gmsh tag, type
("Plane", "BSpline surface", ...), area, centre of mass, the number of distinct boundary
curves and the number of curve loops (outer + holes). Used by importers/tests/occt_gmsh.rs
to compare the STEP/IGES reader with Gmsh's import of the same faces.
"""

import json
import sys

import gmsh


def main():
    path = sys.argv[1]
    gmsh.initialize(["-noenv"])
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("reference")
        gmsh.model.occ.importShapes(path)
        gmsh.model.occ.synchronize()
        surfaces = []
        for dim, tag in gmsh.model.getEntities(2):
            loops, loop_curves = gmsh.model.occ.getCurveLoops(tag)
            curves = set()
            for lc in loop_curves:
                for c in lc:
                    curves.add(abs(int(c)))
            surfaces.append(
                {
                    "tag": int(tag),
                    "type": gmsh.model.getType(dim, tag),
                    "area": gmsh.model.occ.getMass(dim, tag),
                    "center": list(gmsh.model.occ.getCenterOfMass(dim, tag)),
                    "curves": len(curves),
                    "loops": len(loops),
                }
            )
        print(
            json.dumps(
                {
                    "surfaces": surfaces,
                    "curves": len(gmsh.model.getEntities(1)),
                }
            )
        )
    finally:
        gmsh.finalize()


if __name__ == "__main__":
    main()
