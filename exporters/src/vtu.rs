//! VTK XML output: `.vtu` (UnstructuredGrid) and `.pvtu` (PUnstructuredGrid).
//!
//! A `.vtu` holds every node and triangle (`VTK_TRIANGLE`), then, when
//! [`WriteOptions::vtk_lines`] is set, the line elements along model curves (`VTK_LINE`);
//! a second-order mesh has `VTK_QUADRATIC_TRIANGLE` and `VTK_QUADRATIC_EDGE` cells (corners,
//! then mid-edge nodes), and is not written as `.pvtu` pieces.
//! Data arrays are written in appended raw binary by default (`header_type="UInt64"`,
//! little-endian) or inline ASCII on request. Coordinates are `(x, y, 0)` or mapped to 3D
//! through [`Mesh::plane`].
//!
//! Cell data, one value per cell:
//! - `entity_dim` (UInt8), `entity_tag` (Int32): the model entity (2 and the surface tag for
//!   triangles, 1 and the curve tag for lines);
//! - `physical` (Int32): the entity's smallest physical group tag, 0 when it is in none;
//! - `quality` (Float64): Q = 4√3 A / (h1² + h2² + h3²) (thesis eq. 3.1); NaN for lines,
//!   where it is not defined;
//! - `quadtree_depth` (UInt8): depth of the quadtree cell the triangle was made in; 0 for lines;
//! - `partition` (Int32): the 0-based subdomain of the triangle; for a line, the smallest
//!   partition among the triangles touching its nodes.
//!
//! Point data: `classification_dim` (UInt8) and `classification_tag` (Int32), the model
//! entity each node is classified on (0 vertex, 1 curve, 2 surface).
//!
//! In the appended data the arrays are stored in the reverse of their document order
//! (each at its declared offset), which sidesteps an offset mix-up in meshio 5.3.5's
//! raw-data reader.
//!
//! A `.pvtu` refers to one piece per partition, `<stem>_<p>.vtu` beside it (p from 0; a
//! partition without cells has no piece), each a complete `.vtu` with the triangles of
//! partition p (and, with [`WriteOptions::vtk_lines`], the lines assigned to it),
//! the nodes they use renumbered in increasing global order, and the point array
//! `global_node_id` (Int64, 0-based index into [`Mesh::nodes`]). An unpartitioned mesh
//! gives a `.pvtu` with one piece. The pieces are renamed into place before the `.pvtu`.

use std::collections::BTreeMap;
use std::io::{self, Write};
use std::path::Path;

use crate::atomic::FileSet;
use crate::error::ExportError;
use crate::index::MeshIndex;
use crate::mesh::{EntityRef, Mesh};
use crate::out::Out;
use crate::{Encoding, Format, WriteOptions, Written};

#[cfg(doc)]
use crate::mesh::Plane;

const VTK_LINE: u8 = 3;
const VTK_TRIANGLE: u8 = 5;
const VTK_QUADRATIC_EDGE: u8 = 21;
const VTK_QUADRATIC_TRIANGLE: u8 = 22;

/// Writes `mesh` as one `.vtu` file. Returns the file written and the time spent syncing.
pub fn write(mesh: &Mesh, path: &Path, opts: &WriteOptions) -> Result<Written, ExportError> {
    let index = MeshIndex::new(mesh, opts.coordinates)?;
    let binary = opts.encoding_for(Format::Vtu)? == Encoding::Binary;
    let piece = Piece::whole(&index, opts.vtk_lines);
    let mut files = FileSet::new(opts.durability);
    files.write_file(path, |w| write_piece(&index, &piece, binary, w))?;
    files.commit()
}

/// Writes `mesh` in `.vtu` form to a stream. Same content as [`write()`].
pub fn write_to(mesh: &Mesh, w: &mut dyn Write, opts: &WriteOptions) -> Result<(), ExportError> {
    let index = MeshIndex::new(mesh, opts.coordinates)?;
    let binary = opts.encoding_for(Format::Vtu)? == Encoding::Binary;
    let piece = Piece::whole(&index, opts.vtk_lines);
    write_piece(&index, &piece, binary, w)
}

/// Writes `mesh` as a `.pvtu` file at `path` and one `.vtu` piece per partition beside it.
/// Returns the files written, the pieces first and the `.pvtu` last, and the time spent
/// syncing.
pub fn write_parallel(
    mesh: &Mesh,
    path: &Path,
    opts: &WriteOptions,
) -> Result<Written, ExportError> {
    let index = MeshIndex::new(mesh, opts.coordinates)?;
    let binary = opts.encoding_for(Format::Pvtu)? == Encoding::Binary;
    if mesh.is_quadratic() {
        return Err(ExportError::BadOptions(
            "second-order elements are not written as .pvtu pieces: write a .vtu".into(),
        ));
    }
    let stem = path.file_stem().and_then(|s| s.to_str()).ok_or_else(|| {
        ExportError::BadOptions(format!("output path {path:?} has no UTF-8 file name"))
    })?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut files = FileSet::new(opts.durability);
    let mut names = Vec::new();
    let mut local = vec![u32::MAX; mesh.nodes.len()];
    for (p, (tris, lines)) in Piece::split(&index, opts.vtk_lines) {
        let name = format!("{stem}_{p}.vtu");
        let piece = Piece::part(mesh, tris, lines, local);
        files.write_file(&dir.join(&name), |w| write_piece(&index, &piece, binary, w))?;
        local = piece.release();
        names.push(name);
    }
    files.write_file(path, |w| write_pvtu(&names, w).map_err(ExportError::stream))?;
    files.commit()
}

/// A subset of the mesh written as one `.vtu`.
struct Piece {
    /// Global indices of the piece's nodes, increasing; `None`: all nodes.
    nodes: Option<Vec<u32>>,
    /// Local index of each global node (`u32::MAX`: not in the piece); only with `nodes`.
    local: Vec<u32>,
    /// Triangles; `None`: all.
    triangles: Option<Vec<u32>>,
    /// Lines written (empty unless lines were asked for).
    lines: Vec<u32>,
    /// Write `global_node_id`.
    global_ids: bool,
}

impl Piece {
    fn whole(index: &MeshIndex, lines: bool) -> Piece {
        let nl = if lines {
            index.mesh.lines.len() as u32
        } else {
            0
        };
        Piece {
            nodes: None,
            local: Vec::new(),
            triangles: None,
            lines: (0..nl).collect(),
            global_ids: false,
        }
    }

    /// Triangles and lines of each partition that has any, by partition; one empty
    /// partition 0 when the mesh has no cells.
    fn split(index: &MeshIndex, with_lines: bool) -> BTreeMap<u32, (Vec<u32>, Vec<u32>)> {
        let m = index.mesh;
        let mut parts: BTreeMap<u32, (Vec<u32>, Vec<u32>)> = BTreeMap::new();
        for (t, &p) in m.triangle_partition.iter().enumerate() {
            parts.entry(p).or_default().0.push(t as u32);
        }
        if with_lines {
            for (l, &p) in line_partitions(m).iter().enumerate() {
                parts.entry(p).or_default().1.push(l as u32);
            }
        }
        if parts.is_empty() {
            parts.insert(0, (Vec::new(), Vec::new()));
        }
        parts
    }

    /// The piece of `tris` and `lines`; `local` is a buffer of `u32::MAX` per node, which
    /// [`Piece::release`] gives back in that state.
    fn part(m: &Mesh, tris: Vec<u32>, lines: Vec<u32>, mut local: Vec<u32>) -> Piece {
        let mut used: Vec<u32> = Vec::new();
        let mut add = |v: u32, local: &mut Vec<u32>| {
            if local[v as usize] == u32::MAX {
                local[v as usize] = 0;
                used.push(v);
            }
        };
        for &t in &tris {
            for v in m.triangles[t as usize] {
                add(v, &mut local);
            }
        }
        for &l in &lines {
            for v in m.lines[l as usize] {
                add(v, &mut local);
            }
        }
        used.sort_unstable();
        for (i, &v) in used.iter().enumerate() {
            local[v as usize] = i as u32;
        }
        Piece {
            nodes: Some(used),
            local,
            triangles: Some(tris),
            lines,
            global_ids: true,
        }
    }

    /// Gives back the node buffer of [`Piece::part`], reset.
    fn release(self) -> Vec<u32> {
        let mut local = self.local;
        for &v in self.nodes.iter().flatten() {
            local[v as usize] = u32::MAX;
        }
        local
    }

    fn num_nodes(&self, m: &Mesh) -> usize {
        self.nodes.as_ref().map_or(m.nodes.len(), |n| n.len())
    }
    fn num_triangles(&self, m: &Mesh) -> usize {
        self.triangles
            .as_ref()
            .map_or(m.triangles.len(), |t| t.len())
    }
    #[inline]
    fn node(&self, i: usize) -> usize {
        self.nodes.as_ref().map_or(i, |n| n[i] as usize)
    }
    #[inline]
    fn triangle(&self, i: usize) -> usize {
        self.triangles.as_ref().map_or(i, |t| t[i] as usize)
    }
    #[inline]
    fn local(&self, v: u32) -> u32 {
        if self.nodes.is_some() {
            self.local[v as usize]
        } else {
            v
        }
    }
}

/// Partition of each line: the smallest partition among the triangles touching its nodes
/// (0 when none).
fn line_partitions(m: &Mesh) -> Vec<u32> {
    if m.num_partitions <= 1 {
        return vec![0; m.lines.len()];
    }
    let mut np = vec![u32::MAX; m.nodes.len()];
    for (t, tri) in m.triangles.iter().enumerate() {
        for &v in tri {
            np[v as usize] = np[v as usize].min(m.triangle_partition[t]);
        }
    }
    m.lines
        .iter()
        .map(|l| {
            let p = np[l[0] as usize].min(np[l[1] as usize]);
            if p == u32::MAX {
                0
            } else {
                p
            }
        })
        .collect()
}

#[derive(Clone, Copy)]
enum Kind {
    U8,
    I32,
    I64,
    F64,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::U8 => "UInt8",
            Kind::I32 => "Int32",
            Kind::I64 => "Int64",
            Kind::F64 => "Float64",
        }
    }
    fn size(self) -> usize {
        match self {
            Kind::U8 => 1,
            Kind::I32 => 4,
            Kind::I64 | Kind::F64 => 8,
        }
    }
}

/// Receives the values of one array, as ASCII or raw binary.
struct Sink<'a, 'w> {
    out: &'a mut Out<'w>,
    binary: bool,
    per_line: usize,
    count: usize,
}

impl Sink<'_, '_> {
    #[inline]
    fn sep(&mut self) -> io::Result<()> {
        if self.count > 0 {
            self.out.byte(if self.count % self.per_line == 0 {
                b'\n'
            } else {
                b' '
            })?;
        }
        self.count += 1;
        Ok(())
    }
    #[inline]
    fn u8(&mut self, v: u8) -> io::Result<()> {
        if self.binary {
            self.out.byte(v)
        } else {
            self.sep()?;
            self.out.int(v)
        }
    }
    #[inline]
    fn i32(&mut self, v: i32) -> io::Result<()> {
        if self.binary {
            self.out.i32_le(v)
        } else {
            self.sep()?;
            self.out.int(v)
        }
    }
    #[inline]
    fn i64(&mut self, v: i64) -> io::Result<()> {
        if self.binary {
            self.out.i64_le(v)
        } else {
            self.sep()?;
            self.out.int(v)
        }
    }
    #[inline]
    fn f64(&mut self, v: f64) -> io::Result<()> {
        if self.binary {
            self.out.f64_le(v)
        } else {
            self.sep()?;
            self.out.float(v)
        }
    }
}

type Fill<'a> = Box<dyn Fn(&mut Sink) -> io::Result<()> + 'a>;

/// One data array: name, type, components, number of values, and how to produce them.
struct Array<'a> {
    name: &'static str,
    kind: Kind,
    components: usize,
    values: usize,
    fill: Fill<'a>,
}

fn arrays<'a>(
    index: &'a MeshIndex,
    piece: &'a Piece,
) -> (Vec<Array<'a>>, Vec<Array<'a>>, Array<'a>, Vec<Array<'a>>) {
    let m = index.mesh;
    let nn = piece.num_nodes(m);
    let nt = piece.num_triangles(m);
    let nl = piece.lines.len();
    let nc = nt + nl;
    let line_part = if nl > 0 {
        line_partitions(m)
    } else {
        Vec::new()
    };
    let surf_phys: Vec<i32> = index
        .surfaces
        .tags
        .iter()
        .map(|&t| {
            index
                .first_physical(EntityRef { dim: 2, tag: t })
                .unwrap_or(0) as i32
        })
        .collect();
    let curve_phys: Vec<i32> = index
        .curves
        .tags
        .iter()
        .map(|&t| {
            index
                .first_physical(EntityRef { dim: 1, tag: t })
                .unwrap_or(0) as i32
        })
        .collect();

    let mut point_data: Vec<Array> = vec![
        Array {
            name: "classification_dim",
            kind: Kind::U8,
            components: 1,
            values: nn,
            fill: Box::new(move |s| {
                (0..nn).try_for_each(|i| s.u8(m.node_entity[piece.node(i)].dim))
            }),
        },
        Array {
            name: "classification_tag",
            kind: Kind::I32,
            components: 1,
            values: nn,
            fill: Box::new(move |s| {
                (0..nn).try_for_each(|i| s.i32(m.node_entity[piece.node(i)].tag as i32))
            }),
        },
    ];
    if piece.global_ids {
        point_data.push(Array {
            name: "global_node_id",
            kind: Kind::I64,
            components: 1,
            values: nn,
            fill: Box::new(move |s| (0..nn).try_for_each(|i| s.i64(piece.node(i) as i64))),
        });
    }
    let tri = move |i: usize| piece.triangle(i);
    let line = move |i: usize| piece.lines[i] as usize;
    let cell_data = vec![
        Array {
            name: "entity_dim",
            kind: Kind::U8,
            components: 1,
            values: nc,
            fill: Box::new(move |s| {
                (0..nt).try_for_each(|_| s.u8(2))?;
                (0..nl).try_for_each(|_| s.u8(1))
            }),
        },
        Array {
            name: "entity_tag",
            kind: Kind::I32,
            components: 1,
            values: nc,
            fill: Box::new(move |s| {
                (0..nt).try_for_each(|i| s.i32(m.triangle_surface[tri(i)] as i32))?;
                (0..nl).try_for_each(|i| s.i32(m.line_curve[line(i)] as i32))
            }),
        },
        Array {
            name: "physical",
            kind: Kind::I32,
            components: 1,
            values: nc,
            fill: Box::new(move |s| {
                (0..nt).try_for_each(|i| {
                    s.i32(
                        index
                            .surfaces
                            .rank(m.triangle_surface[tri(i)])
                            .map_or(0, |r| surf_phys[r]),
                    )
                })?;
                (0..nl).try_for_each(|i| {
                    s.i32(
                        index
                            .curves
                            .rank(m.line_curve[line(i)])
                            .map_or(0, |r| curve_phys[r]),
                    )
                })
            }),
        },
        Array {
            name: "quality",
            kind: Kind::F64,
            components: 1,
            values: nc,
            fill: Box::new(move |s| {
                (0..nt).try_for_each(|i| s.f64(m.triangle_quality[tri(i)]))?;
                (0..nl).try_for_each(|_| s.f64(f64::NAN))
            }),
        },
        Array {
            name: "quadtree_depth",
            kind: Kind::U8,
            components: 1,
            values: nc,
            fill: Box::new(move |s| {
                (0..nt).try_for_each(|i| s.u8(m.triangle_depth[tri(i)]))?;
                (0..nl).try_for_each(|_| s.u8(0))
            }),
        },
        Array {
            name: "partition",
            kind: Kind::I32,
            components: 1,
            values: nc,
            fill: Box::new(move |s| {
                (0..nt).try_for_each(|i| s.i32(m.triangle_partition[tri(i)] as i32))?;
                (0..nl).try_for_each(|i| s.i32(line_part[line(i)] as i32))
            }),
        },
    ];
    let points = Array {
        name: "Points",
        kind: Kind::F64,
        components: 3,
        values: 3 * nn,
        fill: Box::new(move |s| {
            (0..nn).try_for_each(|i| {
                index
                    .xyz(piece.node(i))
                    .into_iter()
                    .try_for_each(|x| s.f64(x))
            })
        }),
    };
    // second order: corners, then the mid-edge nodes in VTK's order (sides 0-1, 1-2, 2-0)
    let quadratic = m.is_quadratic();
    let (tn, ln) = if quadratic { (6, 3) } else { (3, 2) };
    let (tt, lt) = if quadratic {
        (VTK_QUADRATIC_TRIANGLE, VTK_QUADRATIC_EDGE)
    } else {
        (VTK_TRIANGLE, VTK_LINE)
    };
    let cells = vec![
        Array {
            name: "connectivity",
            kind: Kind::I64,
            components: 1,
            values: tn * nt + ln * nl,
            fill: Box::new(move |s| {
                (0..nt).try_for_each(|i| {
                    let mids: &[u32] = if quadratic {
                        &m.triangle_mid[tri(i)]
                    } else {
                        &[]
                    };
                    m.triangles[tri(i)]
                        .iter()
                        .chain(mids)
                        .try_for_each(|&v| s.i64(i64::from(piece.local(v))))
                })?;
                (0..nl).try_for_each(|i| {
                    let mids: &[u32] = if quadratic {
                        std::slice::from_ref(&m.line_mid[line(i)])
                    } else {
                        &[]
                    };
                    m.lines[line(i)]
                        .iter()
                        .chain(mids)
                        .try_for_each(|&v| s.i64(i64::from(piece.local(v))))
                })
            }),
        },
        Array {
            name: "offsets",
            kind: Kind::I64,
            components: 1,
            values: nc,
            fill: Box::new(move |s| {
                let (tn, ln) = (tn as i64, ln as i64);
                (0..nt).try_for_each(|i| s.i64(tn * (i as i64 + 1)))?;
                (0..nl).try_for_each(|i| s.i64(tn * nt as i64 + ln * (i as i64 + 1)))
            }),
        },
        Array {
            name: "types",
            kind: Kind::U8,
            components: 1,
            values: nc,
            fill: Box::new(move |s| {
                (0..nt).try_for_each(|_| s.u8(tt))?;
                (0..nl).try_for_each(|_| s.u8(lt))
            }),
        },
    ];
    (point_data, cell_data, points, cells)
}

const HEADER: &str = "<?xml version=\"1.0\"?>\n";

fn write_piece(
    index: &MeshIndex,
    piece: &Piece,
    binary: bool,
    w: &mut dyn Write,
) -> Result<(), ExportError> {
    let m = index.mesh;
    let io = ExportError::stream;
    let (point_data, cell_data, points, cells) = arrays(index, piece);
    let mut out = Out::new(w);
    // The appended data holds the arrays in reverse document order. Readers go by the
    // offsets and do not care; meshio 5.3.5, which looks arrays up by offset while it
    // rewrites the offsets, can then never mistake a rewritten one for the next.
    let sizes: Vec<usize> = point_data
        .iter()
        .chain(&cell_data)
        .chain(std::iter::once(&points))
        .chain(&cells)
        .map(|a| 8 + a.values * a.kind.size())
        .collect();
    let mut offsets = vec![0usize; sizes.len()];
    for k in (0..sizes.len().saturating_sub(1)).rev() {
        offsets[k] = offsets[k + 1] + sizes[k + 1];
    }
    let mut next = 0usize;
    let mut decl = |out: &mut Out, a: &Array, indent: &str| -> io::Result<()> {
        out.s(indent)?;
        out.s("<DataArray type=\"")?;
        out.s(a.kind.name())?;
        out.s("\" Name=\"")?;
        out.s(a.name)?;
        out.s("\"")?;
        if a.components > 1 {
            out.s(" NumberOfComponents=\"")?;
            out.int(a.components)?;
            out.s("\"")?;
        }
        if binary {
            out.s(" format=\"appended\" offset=\"")?;
            out.int(offsets[next])?;
            out.s("\"/>\n")?;
            next += 1;
        } else {
            out.s(" format=\"ascii\">\n")?;
            let per_line = if a.components > 1 { a.components } else { 12 };
            let mut s = Sink {
                out,
                binary: false,
                per_line,
                count: 0,
            };
            (a.fill)(&mut s)?;
            if a.values > 0 {
                out.byte(b'\n')?;
            }
            out.s(indent)?;
            out.s("</DataArray>\n")?;
        }
        Ok(())
    };
    (|| -> io::Result<()> {
        out.s(HEADER)?;
        out.s("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n")?;
        out.s("  <UnstructuredGrid>\n")?;
        out.s("    <Piece NumberOfPoints=\"")?;
        out.int(piece.num_nodes(m))?;
        out.s("\" NumberOfCells=\"")?;
        out.int(piece.num_triangles(m) + piece.lines.len())?;
        out.s("\">\n")?;
        out.s("      <PointData Scalars=\"classification_dim\">\n")?;
        for a in &point_data {
            decl(&mut out, a, "        ")?;
        }
        out.s("      </PointData>\n")?;
        out.s("      <CellData Scalars=\"physical\">\n")?;
        for a in &cell_data {
            decl(&mut out, a, "        ")?;
        }
        out.s("      </CellData>\n")?;
        out.s("      <Points>\n")?;
        decl(&mut out, &points, "        ")?;
        out.s("      </Points>\n")?;
        out.s("      <Cells>\n")?;
        for a in &cells {
            decl(&mut out, a, "        ")?;
        }
        out.s("      </Cells>\n")?;
        out.s("    </Piece>\n")?;
        out.s("  </UnstructuredGrid>\n")?;
        if binary {
            out.s("  <AppendedData encoding=\"raw\">\n   _")?;
            let all: Vec<&Array> =
                point_data.iter().chain(&cell_data).chain(std::iter::once(&points)).chain(&cells).collect();
            for a in all.into_iter().rev() {
                out.u64_le((a.values * a.kind.size()) as u64)?;
                let mut s = Sink { out: &mut out, binary: true, per_line: 1, count: 0 };
                (a.fill)(&mut s)?;
            }
            out.s("\n  </AppendedData>\n")?;
        }
        out.s("</VTKFile>\n")?;
        Ok(())
    })()
    .map_err(io)?;
    out.finish().map_err(io)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn write_pvtu(pieces: &[String], w: &mut dyn Write) -> io::Result<()> {
    let mut out = Out::new(w);
    out.s(HEADER)?;
    out.s("<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n")?;
    out.s("  <PUnstructuredGrid GhostLevel=\"0\">\n")?;
    out.s("    <PPointData Scalars=\"classification_dim\">\n")?;
    for (t, n) in [
        ("UInt8", "classification_dim"),
        ("Int32", "classification_tag"),
        ("Int64", "global_node_id"),
    ] {
        out.s("      <PDataArray type=\"")?;
        out.s(t)?;
        out.s("\" Name=\"")?;
        out.s(n)?;
        out.s("\"/>\n")?;
    }
    out.s("    </PPointData>\n")?;
    out.s("    <PCellData Scalars=\"physical\">\n")?;
    for (t, n) in [
        ("UInt8", "entity_dim"),
        ("Int32", "entity_tag"),
        ("Int32", "physical"),
        ("Float64", "quality"),
        ("UInt8", "quadtree_depth"),
        ("Int32", "partition"),
    ] {
        out.s("      <PDataArray type=\"")?;
        out.s(t)?;
        out.s("\" Name=\"")?;
        out.s(n)?;
        out.s("\"/>\n")?;
    }
    out.s("    </PCellData>\n")?;
    out.s("    <PPoints>\n      <PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/>\n    </PPoints>\n")?;
    for p in pieces {
        out.s("    <Piece Source=\"")?;
        out.s(&escape(p))?;
        out.s("\"/>\n")?;
    }
    out.s("  </PUnstructuredGrid>\n</VTKFile>\n")?;
    out.finish()
}
