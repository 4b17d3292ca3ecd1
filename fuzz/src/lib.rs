//! Bodies of the fuzz targets (`fuzz_targets/*.rs`, run with cargo-fuzz, see the README's
//! "Fuzzing"); the project's test suite runs the same bodies over the committed seed corpora
//! and crash regressions (`tests/fuzz_seeds.rs`), so they cannot rot.
//!
//! Each body panics exactly when it finds a bug: a panic in qdconvert, an error that calls
//! itself internal (a reader's conversion that panicked, a cell that could not be
//! triangulated, a mesh the invariant checker refuses), or a healed model that fails the
//! model's validation (the healer must never hand on an invalid model). Every other error —
//! an unreadable file, a refused budget, geometry finer than the deepest cell — is a correct
//! answer to a hostile input. The budgets are small so that every input runs in well under a
//! second: an input that runs long is a libFuzzer timeout, and worth reading too.
//!
//! Targets:
//! - [`dxf`]: bytes as a DXF file, then healed and meshed when they read;
//! - [`svg`]: bytes as an SVG file, the same;
//! - [`heal_soup`]: bytes as a soup of lines, arcs and circles on a small lattice with
//!   jitters and a scale, healed (every painted region mode), the model checked;
//! - [`pipeline`]: bytes as a small soup as in [`heal_soup`] with an MCP, a merge mode and
//!   tolerance and a region mode, meshed with the invariant checker on.

use std::path::Path;

use qdconvert::heal::{HealError, RegionMode};
use qdconvert::model::Mcp;
use qdconvert::pipeline::{self, ConvertError, ConvertOptions, Sizing};
use qdconvert::quadtree::{MergeMode, MergeOptions};
use qdconvert_geom::{Curve, P2};
use qdconvert_importers::{Drawing, LengthUnit, Limits, Meta};

/// How an input ended, when it found no bug.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Meshed (or, for [`heal_soup`], healed).
    Done,
    /// Refused with an error that is a correct answer (unreadable, over a budget, ...).
    Refused,
}

/// Options of one fuzz run: the defaults with small budgets (elements, curves, crossings,
/// inserts), the invariant checker on.
fn options() -> ConvertOptions {
    let mut o = ConvertOptions::default();
    o.import.max_file_size = 1 << 20;
    o.import.limits = Limits {
        insert_entities: 20_000,
        curves: 5_000,
        svg_entity_bytes: 1 << 20,
        dashes: 5_000,
    };
    o.heal.max_crossings = 50_000;
    o.heal.max_pair_tests = 2_000_000;
    o.mesh.max_elements = Some(20_000);
    o.mesh.check = true;
    o.sizing = Sizing::Auto;
    o
}

/// Panics when `message` (an error's text) says the error is a bug, else [`Outcome::Refused`].
fn refuse_internal(message: &str) -> Outcome {
    let bug = message.contains("internal error")
        || message.contains("please report")
        || message.contains("not a valid model");
    assert!(!bug, "qdconvert bug: {message}");
    Outcome::Refused
}

/// Heals and meshes a drawing that was read; panics on a bug (module docs).
fn mesh_drawing(drawing: Drawing, opts: &ConvertOptions) -> Outcome {
    let prepared = match pipeline::prepare(drawing, opts, 0.0) {
        Ok(p) => p,
        Err(e) => return refuse_internal(&e.to_string()),
    };
    mesh_prepared(&prepared, opts)
}

/// Meshes a healed model; panics on a bug.
fn mesh_prepared(prepared: &pipeline::Prepared, opts: &ConvertOptions) -> Outcome {
    match pipeline::mesh_and_write(prepared, None, opts) {
        Ok(m) => {
            let errors = m.mesh.validate();
            assert!(errors.is_ok(), "mesh fails validation: {errors:?}");
            Outcome::Done
        }
        Err(e) => refuse_internal(&e.to_string()),
    }
}

/// Fuzz target: `data` as a DXF file (ASCII or binary), healed and meshed when it reads.
pub fn dxf(data: &[u8]) -> Outcome {
    let opts = options();
    match qdconvert_importers::dxf::parse_dxf(data.to_vec(), Path::new("fuzz.dxf"), &opts.import) {
        Ok(d) => mesh_drawing(d, &opts),
        Err(e) => refuse_internal(&e.to_string()),
    }
}

/// Fuzz target: `data` as an SVG file (UTF-8 only, as the reader requires), healed and
/// meshed when it reads.
pub fn svg(data: &[u8]) -> Outcome {
    let Ok(text) = std::str::from_utf8(data) else {
        return Outcome::Refused;
    };
    let opts = options();
    match qdconvert_importers::svg::parse_svg(text, Path::new("fuzz.svg"), &opts.import) {
        Ok(d) => mesh_drawing(d, &opts),
        Err(e) => refuse_internal(&e.to_string()),
    }
}

/// A byte reader that gives zeros once the data runs out.
struct Bytes<'a> {
    data: &'a [u8],
    at: usize,
}

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }
    fn done(&self) -> bool {
        self.at >= self.data.len()
    }
}

/// A jitter in lattice units from one byte: mostly none, else 1e-12 to 1e-2 either way.
fn jitter(b: u8) -> f64 {
    if b < 128 {
        return 0.0;
    }
    let sign = if b & 1 == 0 { 1.0 } else { -1.0 };
    sign * 10f64.powi(-2 - i32::from((b >> 1) % 11))
}

/// A soup from bytes: a header byte (the scale exponent), then records of six bytes, each a
/// line, an arc or a circle on a 16 × 16 lattice with a jitter; at most 48 records.
fn soup(b: &mut Bytes) -> Drawing {
    let exp = i32::from(b.u8() as i8) / 2; // 1e-64 .. 1e63: beyond the accepted range too
    let s = 10f64.powi(exp);
    let mut d = Drawing::new("fuzz-soup.dxf", LengthUnit::Unitless);
    let mut n = 0;
    while !b.done() && n < 48 {
        n += 1;
        let (kind, x0, y0, x1, y1, j) = (b.u8(), b.u8(), b.u8(), b.u8(), b.u8(), b.u8());
        let j = jitter(j);
        let p = |x: u8, y: u8, j: f64| {
            P2::new((f64::from(x & 15) + j) * s, (f64::from(y & 15) - j) * s)
        };
        let (curve, what) = match kind % 8 {
            0..=4 => {
                let (a, c) = (p(x0, y0, 0.0), p(x1, y1, j));
                if a == c {
                    continue;
                }
                (Curve::line(a, c), "LINE")
            }
            5 | 6 => {
                let r = (f64::from(x1 % 8) + 1.0) * 0.5 * s * (1.0 + j);
                let start = f64::from(y1) / 256.0 * std::f64::consts::TAU;
                let sweep = (f64::from(kind >> 3) + 1.0) / 32.0 * std::f64::consts::TAU;
                (Curve::arc(p(x0, y0, 0.0), r, start, sweep), "ARC")
            }
            _ => {
                let r = (f64::from(x1 % 8) + 1.0) * 0.5 * s * (1.0 + j);
                (Curve::circle(p(x0, y0, 0.0), r), "CIRCLE")
            }
        };
        let meta = Meta::new(what, Some(format!("{:X}", d.curves.len() + 1)));
        d.add_curve(curve, meta);
    }
    d
}

/// Fuzz target: `data` as a soup of curves (see [`soup`]; the first byte picks the region
/// mode), healed; a healed model must pass the model's validation, and healing must not
/// panic.
pub fn heal_soup(data: &[u8]) -> Outcome {
    let mut b = Bytes { data, at: 0 };
    let mode = b.u8();
    let d = soup(&mut b);
    let mut opts = options().heal;
    if mode & 1 == 1 {
        opts.region_mode = RegionMode::All;
    }
    match qdconvert::heal::heal(&d, &opts) {
        // the model came out of the validating builder: nothing more to check
        Ok(_) => Outcome::Done,
        Err(e @ HealError::Invalid { .. }) => panic!("healer handed on an invalid model: {e}"),
        Err(e) => refuse_internal(&e.to_string()),
    }
}

/// Fuzz target: a soup as in [`heal_soup`] meshed by the whole pipeline: the first byte
/// picks the face MCP (automatic or 0–6), the second the merge mode and tolerance
/// (0, 0.1, 0.2, 0.3; warp or the thesis's snap), the third the region mode (bit 0), the
/// local repair (bit 1 off) and refinement by area (bit 2: at most 0.1 of each cell).
pub fn pipeline(data: &[u8]) -> Outcome {
    let mut b = Bytes { data, at: 0 };
    let (mcp, merge, mode) = (b.u8(), b.u8(), b.u8());
    let d = soup(&mut b);
    let mut o = options();
    if mcp % 8 < 7 {
        o.sizing = Sizing::Explicit;
        o.mesh.partition.default_face_mcp = Some(Mcp::Depth(mcp % 8));
    }
    let tol = [0.0, 0.1, 0.2, 0.3][usize::from(merge % 4)];
    o.mesh.partition.merge = if tol == 0.0 {
        MergeOptions::off()
    } else {
        MergeOptions {
            tolerance: tol,
            mode: if merge & 4 == 0 {
                MergeMode::Warp
            } else {
                MergeMode::Snap
            },
        }
    };
    if mode & 1 == 1 {
        o.heal.region_mode = RegionMode::All;
    }
    o.mesh.refine.repair = mode & 2 == 0;
    if mode & 4 != 0 {
        o.mesh.refine.rel_area = Some(0.1);
    }
    match pipeline::prepare(d, &o, 0.0) {
        Ok(p) => mesh_prepared(&p, &o),
        Err(e) => match e.root() {
            ConvertError::Heal(HealError::Invalid { .. }) => {
                panic!("healer handed on an invalid model: {e}")
            }
            _ => refuse_internal(&e.to_string()),
        },
    }
}
