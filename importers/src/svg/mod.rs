//! SVG reader: an SVG 1.1 / SVG 2 file to a [`Drawing`] of exact curves in millimetres.
//!
//! # Geometry
//! Parsed with `roxmltree` and `svgtypes` and kept in `f64` throughout, never flattened:
//! path lines are [`Curve::Line`], quadratic and cubic Béziers are clamped
//! [`Curve::Nurbs`] of degree 2 and 3, elliptical arcs are exact [`Curve::Elliptic`]
//! (endpoint-to-centre conversion of SVG 1.1 F.6.5, radii scaled up as F.6.6 says),
//! `<circle>` is a circular [`Curve::Arc`], `<ellipse>` an elliptic one, `<rect>` four
//! lines and, with `rx`/`ry`, four quarter elliptic arcs; `<line>`, `<polyline>` and
//! `<polygon>` are lines. Transforms (`matrix`, `translate`, `scale`, `rotate` with a
//! centre, `skewX`, `skewY`) of nested groups compose exactly with the curves (an arc
//! under any affine map stays an exact elliptic arc). `<use>` draws groups, shapes,
//! `<symbol>` and `<svg>` with its `x`/`y` (and `width`/`height` for symbols and nested
//! viewports); `<defs>`, `<symbol>` outside a `<use>`, `display="none"` and
//! `visibility="hidden"` are not drawn; `<switch>` draws its first child.
//!
//! # Units and orientation
//! Coordinates are millimetres ([`LengthUnit::Millimetre`]). The root `viewBox` maps into
//! the root `width` × `height` (honouring `preserveAspectRatio`); physical units (mm, cm,
//! in, pt, pc) are exact, px and unitless sizes convert at [`ImportOptions::dpi`]. With no
//! size stated, user units are px at that dpi, and the report says so. Absolute lengths
//! inside the drawing (`x="5mm"`) are CSS lengths: `1in = dpi px` of user space.
//! **The y axis is flipped**: SVG's y grows downwards, CAD's upwards, so
//! `y_drawing = H - y_svg` with `H` the viewport height in mm; the drawing is not
//! mirrored and its viewport occupies `[0, W] × [0, H]`. The flip reverses the
//! orientation of every loop.
//!
//! # Regions and strokes
//! A paint of opacity 0 (`fill-opacity:0`, as KiCad writes for unfilled outlines and
//! traces, `stroke-opacity:0`, a `transparent` colour) paints nothing, and an element
//! with `opacity:0` is not drawn: only what is visible becomes geometry.
//!
//! A filled shape (fill not `none`) is a [`Region`] whose loops are its subpaths, each
//! closed implicitly by a straight segment when it does not end at its start, with the
//! element's `fill-rule` ([`FillRule::NonZero`] by default, [`FillRule::EvenOdd`]). The
//! loops are the file's own: they may self-intersect (the even-odd star) and overlap;
//! the healing builder decides faces and holes from the rule. Subpaths that cannot
//! enclose area (a lone straight segment) are left out of the region.
//!
//! Strokes follow [`ImportOptions::strokes`]:
//! - [`StrokeMode::Outline`] (the default): each stroke becomes the region it paints —
//!   width, caps, joins, miter limit and dashes honoured — as a [`Region`] with
//!   [`FillRule::NonZero`] whose loops are NURBS and lines (straight segments with butt
//!   or square caps and miter or bevel joins are exact; curved offsets are within
//!   `1e-4 × width`, round caps and joins within `5e-4 × width`). Inner-join loops
//!   between straight segments are cut off, but loops may still self-intersect (round
//!   joins whose inner offsets do not cross, joins next to curves, offsets of tight
//!   curves) and overlap where the path crosses itself or the subpaths or dashes of one
//!   element meet: only their nonzero union is meaningful. Outline is the default because
//!   a stroked PCB trace is copper area: the mesh must cover it.
//! - [`StrokeMode::Centerline`]: the centre curves are kept as plain curves (embedded
//!   edges for the builder). Subpaths that bound the shape's own fill region are there
//!   already and are not repeated.
//! - [`StrokeMode::Ignore`]: strokes are dropped; stroke-only shapes are counted skipped.
//!
//! A shape both filled and stroked gives both regions, overlapping along its boundary.
//!
//! # Metadata
//! [`Meta::kind`] is the element name (`path`, `rect`, …), or the element name followed
//! by ` stroke` for a stroke outline; [`Meta::source_id`] the element id;
//! [`Meta::name`] its id or else its `class`; [`Meta::layer`] the id of the nearest
//! enclosing `<g>` (the `inkscape:label` of an Inkscape layer); [`Meta::color`] the fill
//! colour of a region, the stroke colour of a stroke.
//!
//! # Skipped content and errors
//! Text, images, `foreignObject`, gradients, patterns, markers, clip paths, masks,
//! filters, animation, metadata and elements of other namespaces draw nothing and are
//! counted in [`ImportReport::skipped`] by element name; every element drawn (and every
//! container walked) is counted in [`ImportReport::read`], once per `<use>` instance.
//! Clipping, masking and filtering are not applied to what they modify: the geometry is
//! drawn whole and a warning says so; markers are not drawn. Bad path data is drawn up to
//! the last correct command, as SVG renderers do (SVG 2 §9.5.4), with a warning
//! (`path#outline: bad path data at byte 17: unexpected character 'x'; drawn up to the
//! error`). Malformed XML, bad lengths, transforms or `viewBox`es, non-finite coordinates
//! and cyclic `<use>` are errors naming the file and the element. Caps refuse hostile files with an error: 4 000 000 XML
//! nodes, 1 000 000 element renderings after `<use>` expansion, 4 000 000 path
//! segments, elements nested 128 deep, `<use>` chained 32 deep.
//! Compressed `.svgz` files are not read.

mod path;
pub(crate) mod stroke;
mod style;
pub(crate) mod tree;
mod units;

pub use style::{LineCap, LineJoin};

use crate::{
    Drawing, FillRule, ImportError, ImportOptions, ImportReport, LengthUnit, Meta, Region,
    StrokeMode,
};
use qdconvert_geom::{Affine2, Curve};
use std::path::Path;

/// One subpath of an SVG shape in drawing coordinates, as the file draws it (a closing
/// segment only where it says `Z`, or for closed basic shapes).
#[derive(Clone, Debug, PartialEq)]
pub struct SvgSubpath {
    /// The exact curves, in order, end to end.
    pub curves: Vec<Curve>,
    /// True for a subpath closed by `Z` (or a closed basic shape).
    pub closed: bool,
}

/// The stroke of an SVG shape.
#[derive(Clone, Debug, PartialEq)]
pub struct SvgStroke {
    /// Width in the shape's user units (the stroke is painted in user space and then
    /// mapped by the shape's transform).
    pub width: f64,
    /// Caps at the ends of open subpaths.
    pub cap: LineCap,
    /// Joins between segments.
    pub join: LineJoin,
    /// Miter limit (ratio of miter length to width, ≥ 1).
    pub miter_limit: f64,
    /// Dash lengths and offset in user units, `None` for a solid stroke.
    pub dashes: Option<(Vec<f64>, f64)>,
    /// Stroke colour, when a plain colour.
    pub color: Option<[u8; 3]>,
}

/// One drawn shape (`path`, `rect`, `circle`, `ellipse`, `line`, `polyline`, `polygon`)
/// in drawing coordinates, once per `<use>` instance, in document (painting) order.
/// Shapes with neither fill nor stroke are listed too ([`SvgShape::fill`] and
/// [`SvgShape::stroke`] say what is painted); hidden ones are not.
#[derive(Clone, Debug, PartialEq)]
pub struct SvgShape {
    /// Element name, id, name, layer and fill (or stroke) colour.
    pub meta: Meta,
    /// Subpaths in drawing coordinates.
    pub subpaths: Vec<SvgSubpath>,
    /// Fill rule when the shape is filled.
    pub fill: Option<FillRule>,
    /// Stroke, when the shape is stroked with a positive width.
    pub stroke: Option<SvgStroke>,
    /// The geometry in user space.
    pub(crate) user: Vec<path::Subpath>,
    /// User space to drawing coordinates.
    pub(crate) ctm: Affine2,
}

impl SvgShape {
    /// The map from the shape's user space to drawing coordinates.
    pub fn transform(&self) -> Affine2 {
        self.ctm
    }
}

/// The shapes of an SVG file, before regions are formed.
#[derive(Clone, Debug, PartialEq)]
pub struct SvgScene {
    /// Shapes in painting order.
    pub shapes: Vec<SvgShape>,
    /// The map from the root viewport's pixels (at the dpi, y down) to drawing
    /// coordinates: the unit scale and the y flip.
    pub viewport_to_drawing: Affine2,
    /// Elements read and skipped, warnings.
    pub report: ImportReport,
}

/// Reads the file's text, refusing what cannot be SVG text.
fn read_text(path: &Path, opts: &ImportOptions) -> Result<String, ImportError> {
    let io = |source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > opts.max_file_size {
        return Err(ImportError::invalid(
            path,
            None,
            format!(
                "file is {len} bytes, more than the limit of {} bytes",
                opts.max_file_size
            ),
        ));
    }
    let bytes = std::fs::read(path).map_err(io)?;
    if bytes.starts_with(&[0x1f, 0x8b]) {
        return Err(ImportError::invalid(
            path,
            None,
            "compressed SVG (.svgz) is not read: decompress it first",
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        ImportError::invalid(
            path,
            None,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Reads an SVG file into its painted shapes, in drawing coordinates.
pub fn read_svg_scene(path: &Path, opts: &ImportOptions) -> Result<SvgScene, ImportError> {
    let text = read_text(path, opts)?;
    parse_svg_scene(&text, path, opts)
}

/// Parses SVG text into its painted shapes; `source` names the file in errors.
pub fn parse_svg_scene(
    text: &str,
    source: &Path,
    opts: &ImportOptions,
) -> Result<SvgScene, ImportError> {
    tree::scene(text, source, opts)
}

/// Reads an SVG file into a [`Drawing`] (see the module documentation for what it holds).
pub fn read_svg(path: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    let text = read_text(path, opts)?;
    parse_svg(&text, path, opts)
}

/// Parses SVG text into a [`Drawing`]; `source` names the file in errors and in
/// [`Drawing::source`].
pub fn parse_svg(text: &str, source: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    let scene = parse_svg_scene(text, source, opts)?;
    drawing(scene, source, opts)
}

/// Forms the regions and curves of a drawing from a scene.
fn drawing(scene: SvgScene, source: &Path, opts: &ImportOptions) -> Result<Drawing, ImportError> {
    let mut d = Drawing::new(source, LengthUnit::Millimetre);
    d.report = scene.report;
    let mut dropped = 0usize;
    let mut unpainted = 0usize;
    for shape in &scene.shapes {
        let mut produced = false;
        // which subpaths bound the fill region (their centre curves are then in the drawing)
        let mut in_fill = vec![false; shape.user.len()];
        if let Some(rule) = shape.fill {
            let mut loops: Vec<Vec<Curve>> = Vec::new();
            for (k, sp) in shape.user.iter().enumerate() {
                if sp.encloses_area() {
                    let c = sp.curves(&shape.ctm, true);
                    if !c.is_empty() {
                        loops.push(c);
                        in_fill[k] = true;
                    }
                }
            }
            if !loops.is_empty() {
                add_region(&mut d, loops, rule, shape.meta.clone());
                produced = true;
            }
        }
        if let Some(st) = &shape.stroke {
            match opts.strokes {
                StrokeMode::Outline => {
                    let loops =
                        stroke::outline(shape, st, opts.limits.dashes).map_err(|e| match e {
                            stroke::StrokeError::Invalid(m) => {
                                ImportError::invalid(source, Some(entity(&shape.meta)), m)
                            }
                            stroke::StrokeError::Internal(m) => ImportError::Internal {
                                path: source.to_path_buf(),
                                reader: "SVG",
                                message: format!("{}: {m}", shape.meta.kind),
                            },
                        })?;
                    for c in loops.iter().flatten() {
                        c.validate().map_err(|e| {
                            ImportError::invalid(
                                source,
                                Some(entity(&shape.meta)),
                                format!("stroke outline overflows: {e}"),
                            )
                        })?;
                    }
                    if !loops.is_empty() {
                        let meta = Meta {
                            kind: format!("{} stroke", shape.meta.kind),
                            color: st.color,
                            ..shape.meta.clone()
                        };
                        add_region(&mut d, loops, FillRule::NonZero, meta);
                        produced = true;
                    }
                }
                StrokeMode::Centerline => {
                    let meta = Meta {
                        color: st.color,
                        ..shape.meta.clone()
                    };
                    for (k, sp) in shape.subpaths.iter().enumerate() {
                        if in_fill[k] {
                            produced = true;
                            continue;
                        }
                        for c in &sp.curves {
                            d.add_curve(c.clone(), meta.clone());
                            produced = true;
                        }
                    }
                }
                StrokeMode::Ignore => {
                    if shape.fill.is_none() {
                        dropped += 1;
                    }
                }
            }
        } else if shape.fill.is_none() {
            unpainted += 1;
        }
        if !produced {
            // counted as read by the walk; it gave nothing here
            let kind = shape.meta.kind.as_str();
            if let Some(n) = d.report.read.get_mut(kind) {
                *n -= 1;
                if *n == 0 {
                    d.report.read.remove(kind);
                }
            }
            d.report.count_skipped(kind);
        }
    }
    if dropped > 0 {
        d.report.warn(format!(
            "{dropped} stroke-only shapes dropped (strokes ignored)"
        ));
    }
    if unpainted > 0 {
        d.report.warn(format!(
            "{unpainted} shapes with neither fill nor stroke: not drawn"
        ));
    }
    if d.curves.is_empty() {
        d.report
            .warn("the drawing is empty: nothing in the file gives geometry".to_string());
    }
    Ok(d)
}

/// `path#id` or `path` for messages.
fn entity(meta: &Meta) -> String {
    match &meta.source_id {
        Some(id) => format!("{}#{id}", meta.kind),
        None => meta.kind.clone(),
    }
}

fn add_region(d: &mut Drawing, loops: Vec<Vec<Curve>>, rule: FillRule, meta: Meta) {
    let loops = loops
        .into_iter()
        .map(|l| {
            l.into_iter()
                .map(|c| d.add_curve(c, meta.clone()))
                .collect()
        })
        .collect();
    d.regions.push(Region {
        loops,
        fill_rule: rule,
        meta,
    });
}
