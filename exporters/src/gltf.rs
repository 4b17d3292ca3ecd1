//! glTF 2.0 output: `.gltf` (JSON, buffer embedded or in a sidecar `.bin`) and `.glb`.
//!
//! One mesh with one triangle primitive per physical group of surfaces (grouped as in
//! [`obj`](crate::obj): a surface goes to its smallest-tag group; surfaces in no group form
//! a last primitive), each with its own material: a distinct, deterministic base colour
//! (golden-angle hues), double-sided, non-metallic, named after the group. All primitives
//! share one `POSITION` accessor; each has its own `u32` index accessor.
//!
//! Positions are `f32`, recentred on the centre of the bounding box, which goes into the
//! node's `translation`: coordinates far from the origin keep the relative precision f32
//! has near zero. Accessor `min`/`max` are set for positions (and indices). The binary
//! buffer is positions then indices, every view 4-byte aligned and the buffer padded to a
//! multiple of 4 bytes; in a `.glb` the JSON chunk is padded with spaces and the BIN chunk
//! with zeros. Coordinates are in model units (viewers assume metres); a mesh wider than
//! [`F32_MAX_WIDTH`] or narrower than [`F32_MIN_WIDTH`] is refused with an error, since f32
//! cannot hold it. A mesh without
//! triangles gives a scene with one empty node and no buffer. Line elements are not written.

use std::collections::BTreeMap;
use std::io::{self, Write};
use std::path::Path;

use gltf_json as json;
use json::validation::{Checked::Valid, USize64};

use crate::atomic::FileSet;
use crate::base64;
use crate::error::ExportError;
use crate::index::MeshIndex;
use crate::mesh::Mesh;
use crate::out::Out;
use crate::{Format, GltfBuffer, WriteOptions, Written};

/// Writes `mesh` as glTF: `.glb` when `format` is [`Format::Glb`], else `.gltf` with the
/// buffer as [`WriteOptions::gltf_buffer`] says. Returns the files written, main file last,
/// and the time spent syncing.
pub fn write(
    mesh: &Mesh,
    path: &Path,
    format: Format,
    opts: &WriteOptions,
) -> Result<Written, ExportError> {
    if !matches!(format, Format::Gltf | Format::Glb) {
        return Err(ExportError::BadOptions(format!(
            "the glTF writer cannot write .{}",
            format.extension()
        )));
    }
    opts.encoding_for(format)?;
    let index = MeshIndex::new(mesh, opts.coordinates)?;
    let plan = Plan::new(&index)?;
    let mut files = FileSet::new(opts.durability);
    match (format, opts.gltf_buffer) {
        (Format::Glb, _) => {
            files.write_file(path, |w| write_glb(&index, &plan, w))?;
        }
        (_, GltfBuffer::Embedded) => {
            files.write_file(path, |w| write_gltf(&index, &plan, None, w))?;
        }
        (_, GltfBuffer::Sidecar) => {
            let name = path
                .file_stem()
                .and_then(|s| s.to_str())
                .map(|s| format!("{s}.bin"))
                .ok_or_else(|| {
                    ExportError::BadOptions(format!("output path {path:?} has no UTF-8 file name"))
                })?;
            let bin = path.with_file_name(&name);
            if plan.buffer_len > 0 {
                files.write_file(&bin, |w| {
                    let mut out = Out::new(w);
                    fill_buffer(&index, &plan, &mut |b| out.bytes(b))
                        .map_err(ExportError::stream)?;
                    out.finish().map_err(ExportError::stream)
                })?;
            }
            files.write_file(path, |w| write_gltf(&index, &plan, Some(&name), w))?;
        }
    }
    files.commit()
}

/// Narrowest mesh written: its triangles a millionth of its width still differ in normal
/// f32 numbers.
pub const F32_MIN_WIDTH: f64 = 1e-30;
/// Widest mesh written (f32 holds up to 3.4e38).
pub const F32_MAX_WIDTH: f64 = 1e38;

/// What goes into the buffer.
struct Plan {
    /// Primitives: (material name, triangles).
    primitives: Vec<(String, Vec<u32>)>,
    /// Centre the positions are relative to (the node translation).
    centre: [f64; 3],
    /// Min and max of the f32 positions written.
    min: [f32; 3],
    max: [f32; 3],
    /// Bytes of positions; index data follows.
    positions_len: usize,
    /// Total buffer bytes (a multiple of 4).
    buffer_len: usize,
}

impl Plan {
    fn new(index: &MeshIndex) -> Result<Plan, ExportError> {
        let m = index.mesh;
        let tris = index.triangles_by_surface()?;
        let mut primitives = Vec::new();
        for (name, _, surfaces) in crate::obj::objects(index) {
            let list: Vec<u32> = surfaces
                .iter()
                .flat_map(|&r| tris.group(r).iter().copied())
                .collect();
            if !list.is_empty() {
                primitives.push((name, list));
            }
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for v in 0..m.nodes.len() {
            let p = index.xyz(v);
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let centre = if m.nodes.is_empty() {
            [0.0; 3]
        } else {
            [0, 1, 2].map(|k| 0.5 * lo[k] + 0.5 * hi[k])
        };
        // f32 positions hold a mesh between these widths with its detail: wider overflows,
        // narrower rounds its smaller triangles to nothing
        let width = 2.0 * (0..3).fold(0.0f64, |w, k| w.max(0.5 * hi[k] - 0.5 * lo[k]));
        if !(m.nodes.is_empty() || width == 0.0 || (F32_MIN_WIDTH..=F32_MAX_WIDTH).contains(&width))
        {
            return Err(ExportError::BadOptions(format!(
                "the mesh is {width:e} wide: glTF stores positions as 32-bit floats, which \
                 hold meshes between {F32_MIN_WIDTH:e} and {F32_MAX_WIDTH:e} wide; write .msh, \
                 .vtu or .obj, or rescale the output (--scale)"
            )));
        }
        let mut min = [f32::INFINITY; 3];
        let mut max = [f32::NEG_INFINITY; 3];
        for v in 0..m.nodes.len() {
            let p = rel(index.xyz(v), centre);
            for k in 0..3 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        if primitives.is_empty() {
            return Ok(Plan {
                primitives,
                centre,
                min,
                max,
                positions_len: 0,
                buffer_len: 0,
            });
        }
        let positions_len = 12 * m.nodes.len();
        let indices: usize = primitives.iter().map(|p| 12 * p.1.len()).sum();
        Ok(Plan {
            primitives,
            centre,
            min,
            max,
            positions_len,
            buffer_len: positions_len + indices,
        })
    }
}

#[inline]
fn rel(p: [f64; 3], c: [f64; 3]) -> [f32; 3] {
    [
        (p[0] - c[0]) as f32,
        (p[1] - c[1]) as f32,
        (p[2] - c[2]) as f32,
    ]
}

/// Streams the buffer bytes to `sink` in chunks.
fn fill_buffer(
    index: &MeshIndex,
    plan: &Plan,
    sink: &mut dyn FnMut(&[u8]) -> io::Result<()>,
) -> io::Result<()> {
    if plan.buffer_len == 0 {
        return Ok(());
    }
    let m = index.mesh;
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 16);
    for v in 0..m.nodes.len() {
        for x in rel(index.xyz(v), plan.centre) {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        if buf.len() >= 1 << 16 {
            sink(&buf)?;
            buf.clear();
        }
    }
    for (_, list) in &plan.primitives {
        for &t in list {
            for v in m.triangles[t as usize] {
                buf.extend_from_slice(&v.to_le_bytes());
            }
            if buf.len() >= 1 << 16 {
                sink(&buf)?;
                buf.clear();
            }
        }
    }
    sink(&buf)
}

/// The colour of primitive `i`: golden-angle hues at fixed saturation and value.
fn colour(i: usize) -> [f32; 4] {
    let h = (i as f64 * 137.507_764_050_037_85).rem_euclid(360.0) / 60.0;
    let (s, v) = (0.55, 0.9);
    let c = v * s;
    let x = c * (1.0 - (h.rem_euclid(2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let mm = v - c;
    [(r + mm) as f32, (g + mm) as f32, (b + mm) as f32, 1.0]
}

/// Where, in the serialised JSON, the embedded buffer's base64 data is streamed in: the
/// buffer can be hundreds of megabytes, so it is never built as one string.
const URI_SLOT: &str = "qdconvert-buffer-slot";

fn root(index: &MeshIndex, plan: &Plan, uri: Option<String>) -> json::Root {
    let m = index.mesh;
    let mut root = json::Root {
        asset: json::Asset {
            generator: Some("qdconvert".into()),
            version: "2.0".into(),
            ..Default::default()
        },
        ..Default::default()
    };
    let mut node = json::Node {
        name: Some("mesh".into()),
        translation: Some(plan.centre.map(|x| x as f32)),
        ..Default::default()
    };
    if plan.buffer_len > 0 {
        let buffer = root.push(json::Buffer {
            byte_length: USize64::from(plan.buffer_len),
            name: None,
            uri,
            extensions: None,
            extras: Default::default(),
        });
        let view = |offset: usize, len: usize, target: json::buffer::Target| json::buffer::View {
            buffer,
            byte_length: USize64::from(len),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: Some(Valid(target)),
            extensions: None,
            extras: Default::default(),
        };
        let pos_view = root.push(view(
            0,
            plan.positions_len,
            json::buffer::Target::ArrayBuffer,
        ));
        let positions = root.push(json::Accessor {
            buffer_view: Some(pos_view),
            byte_offset: Some(USize64(0)),
            count: USize64::from(m.nodes.len()),
            component_type: Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::F32,
            )),
            extensions: None,
            extras: Default::default(),
            type_: Valid(json::accessor::Type::Vec3),
            min: Some(json::Value::from(plan.min.to_vec())),
            max: Some(json::Value::from(plan.max.to_vec())),
            name: None,
            normalized: false,
            sparse: None,
        });
        let mut offset = plan.positions_len;
        let mut primitives = Vec::new();
        for (i, (name, list)) in plan.primitives.iter().enumerate() {
            let len = 12 * list.len();
            let v = root.push(view(offset, len, json::buffer::Target::ElementArrayBuffer));
            offset += len;
            let (lo, hi) = list
                .iter()
                .flat_map(|&t| m.triangles[t as usize])
                .fold((u32::MAX, 0), |(a, b), v| (a.min(v), b.max(v)));
            let indices = root.push(json::Accessor {
                buffer_view: Some(v),
                byte_offset: Some(USize64(0)),
                count: USize64::from(3 * list.len()),
                component_type: Valid(json::accessor::GenericComponentType(
                    json::accessor::ComponentType::U32,
                )),
                extensions: None,
                extras: Default::default(),
                type_: Valid(json::accessor::Type::Scalar),
                min: Some(json::Value::from(vec![lo])),
                max: Some(json::Value::from(vec![hi])),
                name: None,
                normalized: false,
                sparse: None,
            });
            let material = root.push(json::Material {
                name: Some(name.clone()),
                double_sided: true,
                pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                    base_color_factor: json::material::PbrBaseColorFactor(colour(i)),
                    metallic_factor: json::material::StrengthFactor(0.0),
                    roughness_factor: json::material::StrengthFactor(1.0),
                    ..Default::default()
                },
                ..Default::default()
            });
            let mut attributes = BTreeMap::new();
            attributes.insert(Valid(json::mesh::Semantic::Positions), positions);
            primitives.push(json::mesh::Primitive {
                attributes,
                extensions: None,
                extras: Default::default(),
                indices: Some(indices),
                material: Some(material),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: None,
            });
        }
        let mesh = root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            name: Some("mesh".into()),
            primitives,
            weights: None,
        });
        node.mesh = Some(mesh);
    }
    let node = root.push(node);
    let scene = root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes: vec![node],
    });
    root.scene = Some(scene);
    root
}

fn json_err(e: json::Error) -> ExportError {
    ExportError::Internal(format!("glTF JSON serialisation failed: {e}"))
}

fn write_gltf(
    index: &MeshIndex,
    plan: &Plan,
    sidecar: Option<&str>,
    w: &mut dyn Write,
) -> Result<(), ExportError> {
    let uri = match sidecar {
        Some(name) => Some(name.to_string()),
        None => Some(URI_SLOT.to_string()),
    };
    let text = root(index, plan, uri).to_string().map_err(json_err)?;
    let mut out = Out::new(w);
    let io = ExportError::stream;
    let mark = format!("\"uri\":\"{URI_SLOT}\"");
    match (sidecar, text.find(&mark)) {
        (None, Some(at)) => {
            out.s(&text[..at]).map_err(io)?;
            out.s("\"uri\":\"data:application/octet-stream;base64,")
                .map_err(io)?;
            let mut enc = base64::Encoder::new();
            {
                let mut emit = |b: &[u8]| out.bytes(b);
                fill_buffer(index, plan, &mut |chunk| enc.feed(chunk, &mut emit)).map_err(io)?;
                enc.finish(&mut emit).map_err(io)?;
            }
            out.byte(b'"').map_err(io)?;
            out.s(&text[at + mark.len()..]).map_err(io)?;
        }
        (None, None) if plan.buffer_len > 0 => {
            return Err(ExportError::Internal(
                "glTF: the slot for the buffer URI is missing from the JSON".into(),
            ));
        }
        _ => out.s(&text).map_err(io)?,
    }
    out.byte(b'\n').map_err(io)?;
    out.finish().map_err(io)
}

fn write_glb(index: &MeshIndex, plan: &Plan, w: &mut dyn Write) -> Result<(), ExportError> {
    let mut text = root(index, plan, None).to_vec().map_err(json_err)?;
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    let bin = plan.buffer_len; // already a multiple of 4
    let total = 12 + 8 + text.len() + if bin > 0 { 8 + bin } else { 0 };
    let total = u32::try_from(total)
        .map_err(|_| ExportError::BadOptions(format!("a .glb holds at most 4 GiB; this mesh needs {total} bytes (write .gltf with a sidecar buffer)")))?;
    let io = ExportError::stream;
    let mut out = Out::new(w);
    (|| -> io::Result<()> {
        out.bytes(b"glTF")?;
        out.u32_le(2)?;
        out.u32_le(total)?;
        out.u32_le(text.len() as u32)?;
        out.bytes(b"JSON")?;
        out.bytes(&text)?;
        if bin > 0 {
            out.u32_le(bin as u32)?;
            out.bytes(b"BIN\0")?;
            fill_buffer(index, plan, &mut |b| out.bytes(b))?;
        }
        Ok(())
    })()
    .map_err(io)?;
    out.finish().map_err(io)
}
