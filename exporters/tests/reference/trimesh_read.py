"""Load glTF/GLB files with trimesh and report each primitive, as one JSON line.

Usage: python trimesh_read.py FILE.gltf|FILE.glb...  (prints {"FILE": report, ...})
For each geometry (one per glTF primitive): vertex and face counts, area (after the node
transform, which here is a translation and does not change it), material name.
"""
import json
import sys

import trimesh


def read(path):
    scene = trimesh.load(path, process=False, force="scene")
    geoms = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        g = scene.geometry[name]
        material = getattr(getattr(g.visual, "material", None), "name", None)
        geoms.append({
            "vertices": len(g.vertices),
            "faces": len(g.faces),
            "area": float(g.area),
            "material": material,
            "translation": [float(x) for x in transform[:3, 3]],
        })
    return {"geometries": geoms}


print(json.dumps({p: read(p) for p in sys.argv[1:]}))
