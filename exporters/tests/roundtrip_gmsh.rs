//! Every `.msh` variant of every test mesh, opened by Gmsh (Python module `gmsh`).
//!
//! Checked against the mesh written: node count and no duplicate nodes (Gmsh's
//! `removeDuplicateNodes` keeps them all), element counts by type, the model entities with
//! their signed boundaries and physical tags, the physical groups with names and entities,
//! and for partitioned meshes the number of partitions, the parents of the partition
//! entities and the elements in each partition.

mod common;

use std::collections::{BTreeMap, BTreeSet};

use qdconvert_exporters::Mesh;
use serde_json::Value;

fn count(v: &Value, key: &str) -> usize {
    v.get(key).and_then(Value::as_u64).unwrap_or(0) as usize
}

/// Copies of each element MSH 2.2 holds: one per physical group (at least one).
fn copies(mesh: &Mesh, dim: u8, tag: u32, physical_only: bool) -> usize {
    match common::physicals(mesh, dim, tag).len() {
        0 if physical_only => 0,
        n => n.max(1),
    }
}

fn check(name: &str, mesh: &Mesh, suffix: &str, r: &Value) {
    let what = format!("{name}{suffix}");
    let v22 = suffix.contains("v22");
    let physical_only = !suffix.contains("saveall") && !mesh.physical_groups.is_empty();
    let partitioned = mesh.num_partitions > 1;
    let n = mesh.nodes.len();
    assert_eq!(count(r, "nodes"), n, "{what}: node count");
    assert_eq!(
        count(r, "unique_node_tags"),
        n,
        "{what}: node tags not unique"
    );
    assert_eq!(
        count(r, "nodes_after_dedup"),
        n,
        "{what}: Gmsh found duplicate nodes"
    );

    // Element counts by type.
    let (mut points, mut lines, mut tris) = (0, 0, 0);
    let factor = |dim, tag| {
        if v22 {
            copies(mesh, dim, tag, physical_only)
        } else {
            usize::from(!physical_only || !common::physicals(mesh, dim, tag).is_empty())
        }
    };
    for p in &mesh.points {
        points += factor(0, p.tag);
    }
    for &c in &mesh.line_curve {
        lines += factor(1, c);
    }
    for &s in &mesh.triangle_surface {
        tris += factor(2, s);
    }
    let el = &r["elements"];
    assert_eq!(count(el, "2"), tris, "{what}: triangles");
    if v22 && partitioned {
        // Reading a partitioned MSH 2.2 file, Gmsh rebuilds the partition boundaries and
        // adds elements on them; ours must all be there (and exactly ours once unpartitioned,
        // checked below).
        assert!(
            count(el, "1") >= lines,
            "{what}: lines {} < {lines}",
            count(el, "1")
        );
        assert!(
            count(el, "15") >= points,
            "{what}: points {} < {points}",
            count(el, "15")
        );
    } else {
        assert_eq!(count(el, "1"), lines, "{what}: lines");
        assert_eq!(count(el, "15"), points, "{what}: points");
    }
    if partitioned {
        // Gmsh puts the parts back together into exactly our model mesh.
        let u = &r["unpartitioned"];
        assert_eq!(
            count(u, "partitions"),
            0,
            "{what}: still partitioned after unpartition"
        );
        assert_eq!(count(u, "nodes"), n, "{what}: nodes after unpartition");
        let ue = &u["elements"];
        assert_eq!(
            (count(ue, "15"), count(ue, "1"), count(ue, "2")),
            (points, lines, tris),
            "{what}: elements after unpartition"
        );
        let per = &u["elements_per_entity"];
        for s in &mesh.surfaces {
            let want = mesh
                .triangle_surface
                .iter()
                .filter(|&&t| t == s.tag)
                .count()
                * factor(2, s.tag);
            assert_eq!(
                count(per, &format!("2:{}", s.tag)),
                want,
                "{what}: triangles of surface {} after unpartition",
                s.tag
            );
        }
        for c in &mesh.curves {
            let want = mesh.line_curve.iter().filter(|&&t| t == c.tag).count() * factor(1, c.tag);
            assert_eq!(
                count(per, &format!("1:{}", c.tag)),
                want,
                "{what}: lines of curve {} after unpartition",
                c.tag
            );
        }
    }

    // Model entities (those not made by partitioning).
    let entities = r["entities"].as_array().expect("entities");
    let model: Vec<&Value> = entities
        .iter()
        .filter(|e| e["partitions"].as_array().is_some_and(|p| p.is_empty()))
        .collect();
    let model_set: BTreeSet<(u64, u64)> = model
        .iter()
        .map(|e| (e["dim"].as_u64().unwrap(), e["tag"].as_u64().unwrap()))
        .collect();
    let ours: BTreeSet<(u64, u64)> = if v22 {
        // 2.2 has no $Entities: Gmsh makes one per elementary tag that has elements.
        let mut s = BTreeSet::new();
        for p in &mesh.points {
            if factor(0, p.tag) > 0 {
                s.insert((0, u64::from(p.tag)));
            }
        }
        for &c in &mesh.line_curve {
            if factor(1, c) > 0 {
                s.insert((1, u64::from(c)));
            }
        }
        for &t in &mesh.triangle_surface {
            if factor(2, t) > 0 {
                s.insert((2, u64::from(t)));
            }
        }
        s
    } else {
        mesh.points
            .iter()
            .map(|p| (0, u64::from(p.tag)))
            .chain(mesh.curves.iter().map(|c| (1, u64::from(c.tag))))
            .chain(mesh.surfaces.iter().map(|s| (2, u64::from(s.tag))))
            .collect()
    };
    if !(v22 && partitioned) {
        assert_eq!(model_set, ours, "{what}: model entities");
    }
    if !v22 {
        for e in &model {
            let (dim, tag) = (
                e["dim"].as_u64().unwrap() as u8,
                e["tag"].as_u64().unwrap() as u32,
            );
            let got: Vec<i64> = e["boundary"]
                .as_array()
                .unwrap()
                .iter()
                .map(|b| b.as_i64().unwrap())
                .collect();
            match dim {
                2 => {
                    let want = &mesh
                        .surfaces
                        .iter()
                        .find(|s| s.tag == tag)
                        .unwrap()
                        .boundary;
                    assert_eq!(&got, want, "{what}: boundary of surface {tag}");
                }
                1 => {
                    let c = mesh.curves.iter().find(|c| c.tag == tag).unwrap();
                    let got: Vec<u64> = got.iter().map(|b| b.unsigned_abs()).collect();
                    assert_eq!(
                        got,
                        vec![u64::from(c.start), u64::from(c.end)],
                        "{what}: ends of curve {tag}"
                    );
                }
                _ => {}
            }
            let phys: Vec<u32> = e["physicals"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p.as_u64().unwrap() as u32)
                .collect();
            let mut phys = phys;
            phys.sort_unstable();
            assert_eq!(
                phys,
                common::physicals(mesh, dim, tag),
                "{what}: physical tags of ({dim}, {tag})"
            );
        }
    }

    // Physical groups: names, and the model entities in them.
    let groups = r["physical_groups"].as_array().expect("physical groups");
    let got: BTreeMap<(u64, u64), (String, BTreeSet<u64>)> = groups
        .iter()
        .map(|g| {
            let ents = g["entities"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| e.as_u64().unwrap())
                .collect();
            (
                (g["dim"].as_u64().unwrap(), g["tag"].as_u64().unwrap()),
                (g["name"].as_str().unwrap().to_string(), ents),
            )
        })
        .collect();
    let want: BTreeMap<(u64, u64), String> = mesh
        .physical_groups
        .iter()
        .map(|g| ((u64::from(g.dim), u64::from(g.tag)), g.name.clone()))
        .collect();
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "{what}: physical groups"
    );
    for (k, (gname, ents)) in &got {
        assert_eq!(gname, &want[k], "{what}: name of physical group {k:?}");
        let members: BTreeSet<u64> = match k.0 {
            0 => mesh
                .points
                .iter()
                .filter(|p| p.physicals.contains(&(k.1 as u32)))
                .map(|p| u64::from(p.tag))
                .collect(),
            1 => mesh
                .curves
                .iter()
                .filter(|c| c.physicals.contains(&(k.1 as u32)))
                .map(|c| u64::from(c.tag))
                .collect(),
            _ => mesh
                .surfaces
                .iter()
                .filter(|s| s.physicals.contains(&(k.1 as u32)))
                .map(|s| u64::from(s.tag))
                .collect(),
        };
        let model_members: BTreeSet<u64> = ents
            .iter()
            .copied()
            .filter(|t| model_set.contains(&(k.0, *t)))
            .collect();
        if !(v22 && partitioned) {
            assert_eq!(
                model_members, members,
                "{what}: model entities of physical group {k:?}"
            );
        }
    }

    // Partitions.
    if partitioned {
        assert_eq!(
            r["partitions"].as_u64(),
            Some(u64::from(mesh.num_partitions)),
            "{what}: partitions"
        );
        for e in entities
            .iter()
            .filter(|e| !e["partitions"].as_array().unwrap().is_empty())
        {
            let parent = e["parent"].as_array().unwrap();
            let (pd, pt) = (parent[0].as_i64().unwrap(), parent[1].as_i64().unwrap());
            if !v22 {
                assert!(
                    pd >= e["dim"].as_i64().unwrap() && model_set.contains(&(pd as u64, pt as u64)),
                    "{what}: partition entity {e} has no model parent"
                );
            }
        }
        let per = &r["elements_per_partition"];
        for p in 0..mesh.num_partitions {
            let want = mesh.triangle_partition.iter().filter(|&&q| q == p).count();
            let got = per.get((p + 1).to_string()).map_or(0, |c| count(c, "2"));
            assert_eq!(got, want, "{what}: triangles in partition {}", p + 1);
        }
    }
}

#[test]
fn gmsh_reads_every_msh_variant() {
    common::require_modules(&["gmsh"]);
    let dir = tempfile::tempdir().unwrap();
    let written = common::write_all(dir.path(), |s| s.ends_with(".msh"));
    let files: Vec<&std::path::Path> = written.iter().map(|w| w.3.as_path()).collect();
    let reports = common::run_reference_many("gmsh_read.py", &files);
    for ((name, mesh, suffix, _), r) in written.iter().zip(&reports) {
        check(name, mesh, suffix, r);
    }
    assert!(
        written.len() >= 20,
        "expected every case in every .msh variant, got {}",
        written.len()
    );
}
