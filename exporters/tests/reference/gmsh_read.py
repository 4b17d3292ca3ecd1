"""Open a .msh with Gmsh and report what it read, as one JSON line.

Usage: python gmsh_read.py FILE.msh...  (prints {"FILE": report, ...})
Reports node count (before and after removing duplicate nodes), element counts by type,
entities with their boundaries, partitions and parents, physical groups with names and
entities, the number of elements of each type per partition, and for a partitioned file
what Gmsh recovers when it puts the parts back together (`unpartition`).
"""
import json
import sys

import gmsh

def read(path):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.open(path)

    node_tags, _, _ = gmsh.model.mesh.getNodes()
    result = {"nodes": len(node_tags), "unique_node_tags": len(set(node_tags.tolist()))}

    types, elem_tags, _ = gmsh.model.mesh.getElements()
    result["elements"] = {str(int(t)): len(e) for t, e in zip(types, elem_tags)}

    entities = []
    per_partition = {}
    for dim, tag in gmsh.model.getEntities():
        parts = [int(p) for p in gmsh.model.getPartitions(dim, tag)]
        pdim, ptag = gmsh.model.getParent(dim, tag)
        down = []
        if dim > 0:
            down = [int(b[1]) for b in gmsh.model.getBoundary([(dim, tag)], combined=False, oriented=True)]
        etypes, etags, _ = gmsh.model.mesh.getElements(dim, tag)
        counts = {str(int(t)): len(e) for t, e in zip(etypes, etags)}
        entities.append({
            "dim": dim, "tag": tag, "partitions": parts, "parent": [pdim, ptag],
            "boundary": down, "elements": counts,
            "physicals": [int(p) for p in gmsh.model.getPhysicalGroupsForEntity(dim, tag)],
        })
        if len(parts) == 1:
            key = str(parts[0])
            for t, n in counts.items():
                per_partition.setdefault(key, {}).setdefault(t, 0)
                per_partition[key][t] += n
    result["entities"] = entities
    result["elements_per_partition"] = per_partition
    result["partitions"] = gmsh.model.getNumberOfPartitions()

    groups = []
    for dim, tag in gmsh.model.getPhysicalGroups():
        ents = [int(e) for e in gmsh.model.getEntitiesForPhysicalGroup(dim, tag)]
        groups.append({"dim": dim, "tag": tag, "name": gmsh.model.getPhysicalName(dim, tag), "entities": sorted(ents)})
    result["physical_groups"] = groups

    if result["partitions"] > 0:
        # Put the parts back together: Gmsh must recover the model mesh exactly.
        gmsh.model.mesh.unpartition()
        types, elem_tags, _ = gmsh.model.mesh.getElements()
        per_entity = {}
        for dim, tag in gmsh.model.getEntities():
            etypes, etags, _ = gmsh.model.mesh.getElements(dim, tag)
            per_entity[f"{dim}:{tag}"] = sum(len(e) for e in etags)
        result["unpartitioned"] = {
            "nodes": len(gmsh.model.mesh.getNodes()[0]),
            "elements": {str(int(t)): len(e) for t, e in zip(types, elem_tags)},
            "elements_per_entity": per_entity,
            "partitions": gmsh.model.getNumberOfPartitions(),
        }

    gmsh.model.mesh.removeDuplicateNodes()
    result["nodes_after_dedup"] = len(gmsh.model.mesh.getNodes()[0])
    gmsh.finalize()
    return result


print(json.dumps({p: read(p) for p in sys.argv[1:]}))
