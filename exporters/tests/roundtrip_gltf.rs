//! glTF read back with the `gltf` crate and with trimesh (Python): one mesh, a primitive and material per physical
//! group, positions (plus the node translation) equal to ours within f32 precision,
//! accessor bounds that match the data, indices equal to our triangles, 4-byte padding.

mod common;

use std::path::Path;

use qdconvert_exporters::Mesh;

fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => u32::from(c - b'A'),
            b'a'..=b'z' => u32::from(c - b'a') + 26,
            b'0'..=b'9' => u32::from(c - b'0') + 52,
            b'+' => 62,
            b'/' => 63,
            _ => panic!("bad base64 byte {c}"),
        }
    };
    let bytes = s.trim_end_matches('=').as_bytes();
    let mut out = Vec::new();
    for chunk in bytes.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &c)| n | (val(c) << (18 - 6 * i)));
        out.push((n >> 16) as u8);
        if chunk.len() > 2 {
            out.push((n >> 8) as u8);
        }
        if chunk.len() > 3 {
            out.push(n as u8);
        }
    }
    out
}

/// Expected primitives: (material name, triangles), as `obj` groups them.
fn expected(mesh: &Mesh) -> Vec<(String, Vec<[u32; 3]>)> {
    let mut surfaces: Vec<(u32, u32)> = mesh
        .surfaces
        .iter()
        .map(|s| {
            (
                common::physicals(mesh, 2, s.tag)
                    .first()
                    .copied()
                    .unwrap_or(u32::MAX),
                s.tag,
            )
        })
        .collect();
    surfaces.sort_unstable();
    let mut out: Vec<(String, Vec<[u32; 3]>)> = Vec::new();
    for (g, s) in surfaces {
        let name = if g == u32::MAX {
            "no_physical_group".to_string()
        } else {
            mesh.physical_groups
                .iter()
                .find(|p| p.dim == 2 && p.tag == g)
                .unwrap()
                .name
                .clone()
        };
        let tris: Vec<[u32; 3]> = (0..mesh.triangles.len())
            .filter(|&t| mesh.triangle_surface[t] == s)
            .map(|t| mesh.triangles[t])
            .collect();
        match out.last_mut() {
            Some(last) if last.0 == name => last.1.extend(tris),
            _ => out.push((name, tris)),
        }
    }
    out.retain(|p| !p.1.is_empty());
    out
}

fn check(name: &str, mesh: &Mesh, suffix: &str, path: &Path) {
    let what = format!("{name}{suffix}");
    let bytes = std::fs::read(path).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes)
        .unwrap_or_else(|e| panic!("{what}: gltf crate rejects the file: {e}"));
    let buffers: Vec<Vec<u8>> = gltf
        .buffers()
        .map(|b| {
            let data = match b.source() {
                gltf::buffer::Source::Bin => gltf.blob.clone().expect("GLB BIN chunk"),
                gltf::buffer::Source::Uri(uri) => {
                    match uri.strip_prefix("data:application/octet-stream;base64,") {
                        Some(b64) => decode_base64(b64),
                        None => std::fs::read(path.with_file_name(uri)).unwrap(),
                    }
                }
            };
            assert!(
                data.len() >= b.length(),
                "{what}: buffer shorter than its byteLength"
            );
            assert_eq!(b.length() % 4, 0, "{what}: buffer not padded to 4 bytes");
            data
        })
        .collect();
    if suffix.ends_with(".glb") {
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        assert_eq!(json_len % 4, 0, "{what}: JSON chunk not padded");
        assert_eq!(bytes.len() % 4, 0, "{what}: GLB length not a multiple of 4");
        assert_eq!(
            u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize,
            bytes.len(),
            "{what}: GLB length"
        );
    }
    let want = expected(mesh);
    let node = gltf.nodes().next().expect("a node");
    let t = node.transform().decomposed().0;
    let Some(gmesh) = node.mesh() else {
        assert!(want.is_empty(), "{what}: no mesh");
        return;
    };
    assert_eq!(gltf.meshes().count(), 1, "{what}: meshes");
    let prims: Vec<_> = gmesh.primitives().collect();
    assert_eq!(prims.len(), want.len(), "{what}: primitives");
    let mut colours = Vec::new();
    for (p, (wname, wtris)) in prims.iter().zip(&want) {
        assert_eq!(p.mode(), gltf::mesh::Mode::Triangles);
        assert_eq!(
            p.material().name(),
            Some(wname.as_str()),
            "{what}: material name"
        );
        assert!(
            p.material().double_sided(),
            "{what}: material should be double-sided"
        );
        colours.push(p.material().pbr_metallic_roughness().base_color_factor());
        let reader = p.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
        let positions: Vec<[f32; 3]> = reader.read_positions().expect("positions").collect();
        assert_eq!(positions.len(), mesh.nodes.len(), "{what}: positions");
        let acc = p.get(&gltf::Semantic::Positions).unwrap();
        let (min, max) = (acc.min().unwrap(), acc.max().unwrap());
        for k in 0..3 {
            let lo = positions.iter().map(|q| q[k]).fold(f32::INFINITY, f32::min);
            let hi = positions
                .iter()
                .map(|q| q[k])
                .fold(f32::NEG_INFINITY, f32::max);
            assert_eq!(min[k].as_f64().unwrap() as f32, lo, "{what}: accessor min");
            assert_eq!(max[k].as_f64().unwrap() as f32, hi, "{what}: accessor max");
        }
        for (i, q) in positions.iter().enumerate() {
            let ours = common::xyz(mesh, suffix, i);
            for k in 0..3 {
                let got = f64::from(q[k]) + f64::from(t[k]);
                assert!(
                    (got - ours[k]).abs() <= 1e-5 * (1.0 + ours[k].abs()),
                    "{what}: node {i} at {got}, expected {}",
                    ours[k]
                );
            }
        }
        let indices: Vec<u32> = reader.read_indices().expect("indices").into_u32().collect();
        let tris: Vec<[u32; 3]> = indices.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        assert_eq!(&tris, wtris, "{what}: triangles of {wname}");
    }
    colours.dedup();
    assert_eq!(
        colours.len(),
        prims.len(),
        "{what}: each primitive should have its own colour"
    );
}

#[test]
fn gltf_crate_reads_every_gltf_and_glb_variant() {
    let dir = tempfile::tempdir().unwrap();
    let written = common::write_all(dir.path(), |s| s.ends_with(".gltf") || s.ends_with(".glb"));
    for (name, mesh, suffix, path) in &written {
        check(name, mesh, suffix, path);
        if suffix.contains("sidecar") {
            assert!(
                path.with_extension("bin").is_file(),
                "{name}{suffix}: sidecar buffer missing"
            );
        }
    }
    assert!(
        written.len() >= 16,
        "expected every case in every glTF variant, got {}",
        written.len()
    );
}

/// Our total triangle area in the variant's coordinates.
fn area(mesh: &Mesh, suffix: &str, tris: &[[u32; 3]]) -> f64 {
    tris.iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| common::xyz(mesh, suffix, v as usize));
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [
                u[1] * w[2] - u[2] * w[1],
                u[2] * w[0] - u[0] * w[2],
                u[0] * w[1] - u[1] * w[0],
            ];
            0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
        })
        .sum()
}

#[test]
fn trimesh_reads_every_gltf_and_glb_variant() {
    common::require_modules(&["trimesh", "numpy"]);
    let dir = tempfile::tempdir().unwrap();
    let written: Vec<_> =
        common::write_all(dir.path(), |s| s.ends_with(".gltf") || s.ends_with(".glb"))
            .into_iter()
            .filter(|w| !w.1.triangles.is_empty())
            .collect();
    let files: Vec<&Path> = written.iter().map(|w| w.3.as_path()).collect();
    let reports = common::run_reference_many("trimesh_read.py", &files);
    for ((name, mesh, suffix, _), r) in written.iter().zip(&reports) {
        let what = format!("{name}{suffix}");
        let want = expected(mesh);
        let geoms = r["geometries"].as_array().unwrap();
        assert_eq!(geoms.len(), want.len(), "{what}: primitives");
        for (g, (wname, wtris)) in geoms.iter().zip(&want) {
            assert_eq!(
                g["vertices"].as_u64(),
                Some(mesh.nodes.len() as u64),
                "{what}: vertices of {wname}"
            );
            assert_eq!(
                g["faces"].as_u64(),
                Some(wtris.len() as u64),
                "{what}: faces of {wname}"
            );
            assert_eq!(
                g["material"].as_str(),
                Some(wname.as_str()),
                "{what}: material"
            );
            let (got, a) = (g["area"].as_f64().unwrap(), area(mesh, suffix, wtris));
            assert!(
                (got - a).abs() <= 1e-5 * a.max(1.0),
                "{what}: area of {wname} {got}, expected {a}"
            );
        }
    }
    assert!(
        written.len() >= 16,
        "expected every case in every glTF variant, got {}",
        written.len()
    );
}
