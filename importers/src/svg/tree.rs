//! The rendering walk: from the XML tree to painted shapes in drawing coordinates.
//!
//! Containers (`svg`, `g`, `a`, `switch`), `<use>` of groups, shapes, `<symbol>` and
//! `<svg>`, nested viewports, transforms and styles are resolved here. Every element met
//! is counted once per rendering as read or skipped, by element name; anything that would
//! change the painted area but is not applied (clipping, masks, filters, markers) is
//! reported as a warning. Limits on the element count, the nesting depth, the `<use>`
//! depth and the segment count turn hostile input into errors instead of exhausted memory.

use super::path::{self, Subpath};
use super::style::{self, cascade, Declared, Local, PaintSpec, Sheet, Style};
use super::units::{
    default_aspect, parse_length, root_size, to_user, view_box_transform, Dir, RootSize, Viewport,
};
use super::{SvgScene, SvgShape, SvgStroke, SvgSubpath};
use crate::{ImportError, ImportOptions, ImportReport, Meta};
use qdconvert_geom::{Affine2, P2};
use roxmltree::{Node, NodeId};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use svgtypes::{AspectRatio, Length, TransformListParser, TransformListToken, ViewBox};

/// The SVG namespace.
const SVG_NS: &str = "http://www.w3.org/2000/svg";
/// The XLink namespace (`xlink:href`).
const XLINK_NS: &str = "http://www.w3.org/1999/xlink";
/// The Inkscape namespace (layer names).
const INKSCAPE_NS: &str = "http://www.inkscape.org/namespaces/inkscape";

/// XML nodes accepted by the parser.
pub(crate) const MAX_XML_NODES: u32 = 4_000_000;
/// Most bytes the internal entities of a document may expand into.
pub(crate) const MAX_ENTITY_BYTES: usize = 16 << 20;

/// Bytes the references to internal entities declared in `text`'s DOCTYPE expand into, with
/// nested references counted (saturating); `None` without entity declarations. Computed
/// from the text before parsing, so an entity bomb is refused before it is expanded.
fn entity_expansion(text: &str) -> Option<usize> {
    let mut decls: Vec<(&str, &str)> = Vec::new();
    let mut rest = text;
    while let Some(k) = rest.find("<!ENTITY") {
        rest = &rest[k + 8..];
        let body = rest.trim_start();
        if body.starts_with('%') {
            continue; // parameter entities: roxmltree does not expand them in content
        }
        let name_end = body.find(|c: char| c.is_whitespace()).unwrap_or(body.len());
        let name = &body[..name_end];
        let after = body[name_end..].trim_start();
        let Some(q) = after.chars().next().filter(|c| *c == '"' || *c == '\'') else {
            continue;
        };
        let value = &after[1..];
        let end = value.find(q).unwrap_or(value.len());
        decls.push((name, &value[..end]));
    }
    if decls.is_empty() {
        return None;
    }
    // references per entity in a text, in one pass over it
    let index: std::collections::HashMap<&str, usize> = decls
        .iter()
        .enumerate()
        .map(|(i, (n, _))| (*n, i))
        .collect();
    let refs = |hay: &str| {
        let mut count = vec![0usize; decls.len()];
        let mut rest = hay;
        while let Some(k) = rest.find('&') {
            rest = &rest[k + 1..];
            let near = &rest.as_bytes()[..rest.len().min(257)];
            if let Some(end) = near.iter().position(|&b| b == b';') {
                if let Some(&i) = index.get(&rest[..end]) {
                    count[i] += 1;
                }
            }
        }
        count
    };
    // expanded length of each entity, nested references resolved in declaration order
    // (a reference to a later or unknown entity counts its literal text)
    let mut len: Vec<usize> = Vec::with_capacity(decls.len());
    for (i, (_, v)) in decls.iter().enumerate() {
        let inner = refs(v);
        let mut n = v.len();
        for (j, &r) in inner.iter().enumerate().take(i) {
            n = n.saturating_add(r.saturating_mul(len[j]));
        }
        len.push(n);
    }
    let total = refs(text)
        .iter()
        .zip(&len)
        .fold(0usize, |t, (&r, &l)| t.saturating_add(r.saturating_mul(l)));
    Some(total)
}
/// Element renderings (counting every `<use>` instance) before the file is refused.
pub(crate) const MAX_RENDERED: usize = 1_000_000;
/// Path segments (after `<use>` expansion) before the file is refused.
pub(crate) const MAX_SEGMENTS: usize = 4_000_000;
/// Nesting depth of rendered elements, `<use>` targets included.
pub(crate) const MAX_DEPTH: usize = 128;
/// Chained `<use>` references.
pub(crate) const MAX_USE_DEPTH: usize = 32;

/// What is inherited down the rendering walk.
#[derive(Clone)]
struct State {
    /// User space to drawing coordinates.
    m: Affine2,
    style: Style,
    /// The nearest viewport, in user units, for percentages.
    vp: Viewport,
    /// The nearest group id (or Inkscape layer label).
    layer: Option<String>,
    depth: usize,
}

struct Walk<'a, 'input> {
    path: &'a Path,
    opts: &'a ImportOptions,
    ids: HashMap<&'a str, Node<'a, 'input>>,
    sheet: Sheet,
    shapes: Vec<SvgShape>,
    report: ImportReport,
    /// Warnings with how often each occurred, reported once each.
    warnings: BTreeMap<String, usize>,
    rendered: usize,
    segments: usize,
    use_stack: Vec<NodeId>,
}

/// `path#id`, or `path at line N` for an element without an id.
fn label(node: Node<'_, '_>) -> String {
    let name = node.tag_name().name();
    match node.attribute("id") {
        Some(id) => format!("{name}#{id}"),
        None => {
            let pos = node.document().text_pos_at(node.range().start);
            format!("{name} at line {}", pos.row)
        }
    }
}

fn is_svg(node: Node<'_, '_>) -> bool {
    matches!(node.tag_name().namespace(), None | Some(SVG_NS))
}

/// The element's name for the report: `name`, or `prefix:name` outside the SVG namespace.
fn report_name(node: Node<'_, '_>) -> String {
    let n = node.tag_name();
    match n.namespace() {
        None | Some(SVG_NS) => n.name().to_string(),
        Some(uri) => match node.lookup_prefix(uri) {
            Some(p) if !p.is_empty() => format!("{p}:{}", n.name()),
            _ => format!("{{{uri}}}{}", n.name()),
        },
    }
}

/// Elements that only describe or define and are never drawn where they stand.
const RESOURCES: &[&str] = &[
    "linearGradient",
    "radialGradient",
    "pattern",
    "clipPath",
    "mask",
    "marker",
    "filter",
    "font",
    "font-face",
    "color-profile",
    "cursor",
    "view",
    "script",
    "animate",
    "animateMotion",
    "animateTransform",
    "set",
    "mpath",
];

/// Builds the scene of an SVG document.
pub(crate) fn scene(
    text: &str,
    path: &Path,
    opts: &ImportOptions,
) -> Result<SvgScene, ImportError> {
    if !(opts.dpi.is_finite() && opts.dpi > 0.0) {
        return Err(ImportError::invalid(
            path,
            None,
            format!("dpi must be a positive number, not {}", opts.dpi),
        ));
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if let Some(n) = entity_expansion(text) {
        let max = opts.limits.svg_entity_bytes;
        if n > max {
            return Err(ImportError::invalid(
                path,
                None,
                format!(
                    "XML entities expand into about {n} bytes, more than the limit of \
                     {max} bytes (--limit svg-entity-bytes=N raises it)"
                ),
            ));
        }
    }
    let xml_opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        nodes_limit: MAX_XML_NODES,
        ..Default::default()
    };
    let doc = roxmltree::Document::parse_with_options(text, xml_opts)
        .map_err(|e| ImportError::invalid(path, None, format!("malformed XML: {e}")))?;
    let root = doc.root_element();
    if !(is_svg(root) && root.tag_name().name() == "svg") {
        return Err(ImportError::invalid(
            path,
            None,
            format!("the root element is <{}>, not <svg>", report_name(root)),
        ));
    }
    let mut w = Walk {
        path,
        opts,
        ids: HashMap::new(),
        sheet: Sheet::default(),
        shapes: Vec::new(),
        report: ImportReport::default(),
        warnings: BTreeMap::new(),
        rendered: 0,
        segments: 0,
        use_stack: Vec::new(),
    };
    // the first element of an id wins, as in browsers
    let mut duplicates = 0usize;
    for n in doc.descendants().filter(|n| n.is_element()) {
        if let Some(id) = n.attribute("id") {
            match w.ids.entry(id) {
                std::collections::hash_map::Entry::Occupied(_) => duplicates += 1,
                std::collections::hash_map::Entry::Vacant(v) => {
                    v.insert(n);
                }
            }
        }
    }
    if duplicates > 0 {
        w.warn(format!(
            "{duplicates} duplicate element ids: the first element of each id is used"
        ));
    }
    for n in doc
        .descendants()
        .filter(|n| n.is_element() && is_svg(*n) && n.tag_name().name() == "style")
    {
        if n.attribute("type")
            .is_none_or(|t| t.trim().is_empty() || t.trim() == "text/css")
        {
            let css: String = n
                .children()
                .filter(|c| c.is_text())
                .filter_map(|c| c.text())
                .collect();
            let mut msgs = Vec::new();
            w.sheet.add(&css, &mut |m| msgs.push(m));
            for m in msgs {
                w.warn(m);
            }
        }
    }
    let (root_m, vp, viewport_to_drawing) = w.root_transform(root)?;
    // SVG 2 allows a transform on the root too; it acts inside the viewBox mapping
    let root_m = root_m.then_after(&w.transform(root)?);
    let st = State {
        m: root_m,
        style: Style::default(),
        vp,
        layer: None,
        depth: 0,
    };
    w.rendered = 1;
    let (style, local) = w.cascade(root, &st.style);
    w.report.count_read("svg");
    if local.display_none || local.transparent {
        w.warn("the root <svg> has display=none or opacity 0: nothing drawn".to_string());
    } else {
        let st = State { style, ..st };
        w.note_local(root, &local);
        w.children(root, &st)?;
    }
    let mut report = w.report;
    for (msg, n) in w.warnings {
        report.warn(if n > 1 {
            format!("{msg} ({n} times)")
        } else {
            msg
        });
    }
    Ok(SvgScene {
        shapes: w.shapes,
        viewport_to_drawing,
        report,
    })
}

impl<'a, 'input> Walk<'a, 'input> {
    fn warn(&mut self, msg: String) {
        *self.warnings.entry(msg).or_default() += 1;
    }

    fn err(&self, node: Node<'_, '_>, msg: impl Into<String>) -> ImportError {
        ImportError::invalid(self.path, Some(label(node)), msg)
    }

    fn cascade(&mut self, node: Node<'a, 'input>, parent: &Style) -> (Style, Local) {
        let ids = &self.ids;
        let mut msgs = Vec::new();
        let r = cascade(
            parent,
            &Declared::of(node),
            &self.sheet,
            &|id| ids.contains_key(id),
            &mut |m| msgs.push(m),
        );
        for m in msgs {
            self.warn(m);
        }
        r
    }

    /// Warnings for what the element's non-inherited properties would do but is not done.
    fn note_local(&mut self, node: Node<'_, '_>, local: &Local) {
        let name = node.tag_name().name();
        if local.clip_path {
            self.warn(format!("clip-path not applied: <{name}> drawn unclipped"));
        }
        if local.mask {
            self.warn(format!("mask not applied: <{name}> drawn unmasked"));
        }
        if local.filter {
            self.warn(format!("filter not applied on <{name}>"));
        }
    }

    /// The root mapping: user space to millimetres with y up, the root viewport in user
    /// units, and the map from viewport pixels (y down) to the drawing.
    fn root_transform(
        &mut self,
        root: Node<'_, '_>,
    ) -> Result<(Affine2, Viewport, Affine2), ImportError> {
        let dpi = self.opts.dpi;
        let vb = self.view_box(root)?;
        let par = self.aspect(root);
        let size = |w: &mut Self, attr: &str| -> Result<RootSize, ImportError> {
            match root.attribute(attr) {
                None => Ok(RootSize::Unknown),
                Some(v) => match parse_length(v) {
                    Some(l) => Ok(root_size(Some(l), dpi)),
                    None if v.trim() == "auto" => Ok(RootSize::Unknown),
                    None => Err(w.err(root, format!("bad length in attribute {attr}: {v:?}"))),
                },
            }
        };
        let (ws, hs) = (size(self, "width")?, size(self, "height")?);
        let px = 25.4 / dpi;
        let stated = match (ws, hs) {
            (RootSize::Physical(_), RootSize::Physical(_) | RootSize::Unknown)
            | (RootSize::Unknown, RootSize::Physical(_)) => None,
            (RootSize::Unknown, RootSize::Unknown) => Some(format!(
                "no physical size (width/height) stated: user units taken as px at {dpi} dpi (1 px = {px} mm)"
            )),
            _ => Some(format!("width/height in px: converted to mm at {dpi} dpi")),
        };
        if let Some(msg) = stated {
            self.warn(msg);
        }
        let (m, vp, hmm) = match vb {
            Some(vb) => {
                let (wmm, hmm) = match (ws.mm(), hs.mm()) {
                    (Some(a), Some(b)) => (a, b),
                    (Some(a), None) => (a, a * vb.h / vb.w),
                    (None, Some(b)) => (b * vb.w / vb.h, b),
                    (None, None) => (vb.w * px, vb.h * px),
                };
                (
                    view_box_transform(vb, par, wmm, hmm),
                    Viewport { w: vb.w, h: vb.h },
                    hmm,
                )
            }
            None => {
                let (wmm, hmm) = match (ws.mm(), hs.mm()) {
                    (Some(a), Some(b)) => (a, b),
                    (a, b) => {
                        self.warn(
                            "no viewBox and no width/height: percentages resolve against 100 px, y is flipped about 0"
                                .to_string(),
                        );
                        (a.unwrap_or(100.0 * px), b.unwrap_or(0.0))
                    }
                };
                let vp = Viewport {
                    w: wmm / px,
                    h: if hmm > 0.0 { hmm / px } else { 100.0 },
                };
                (Affine2::scale(px, px), vp, hmm)
            }
        };
        let flip = Affine2 {
            m: [1.0, 0.0, 0.0, 0.0, -1.0, hmm],
        };
        let m = flip.then_after(&m);
        if !m.is_finite() || m.det() == 0.0 {
            return Err(self.err(
                root,
                "the viewBox and size give a degenerate or overflowing mapping",
            ));
        }
        Ok((m, vp, flip.then_after(&Affine2::scale(px, px))))
    }

    fn view_box(&self, node: Node<'_, '_>) -> Result<Option<ViewBox>, ImportError> {
        match node.attribute("viewBox") {
            None => Ok(None),
            Some(v) => v.parse::<ViewBox>().map(Some).map_err(|_| {
                self.err(
                    node,
                    format!(
                        "bad viewBox {v:?}: four numbers with positive width and height expected"
                    ),
                )
            }),
        }
    }

    fn aspect(&mut self, node: Node<'_, '_>) -> AspectRatio {
        match node.attribute("preserveAspectRatio") {
            None => default_aspect(),
            Some(v) => v.parse::<AspectRatio>().unwrap_or_else(|_| {
                self.warn(format!(
                    "invalid preserveAspectRatio {v:?}: xMidYMid meet used"
                ));
                default_aspect()
            }),
        }
    }

    /// A length attribute in user units; `default` when absent.
    fn len(
        &self,
        node: Node<'_, '_>,
        attr: &str,
        dir: Dir,
        vp: Viewport,
        default: f64,
    ) -> Result<f64, ImportError> {
        match node.attribute(attr) {
            None => Ok(default),
            Some(v) if v.trim() == "auto" => Ok(default),
            Some(v) => match parse_length(v) {
                Some(l) => Ok(to_user(l, dir, vp, self.opts.dpi)),
                None => Err(self.err(node, format!("bad length in attribute {attr}: {v:?}"))),
            },
        }
    }

    /// The element's `transform`, exact for rotations by multiples of 90° and skews by
    /// multiples of 45°.
    fn transform(&self, node: Node<'_, '_>) -> Result<Affine2, ImportError> {
        let Some(text) = node.attribute("transform") else {
            return Ok(Affine2::IDENTITY);
        };
        let mut m = Affine2::IDENTITY;
        for t in TransformListParser::from(text) {
            let t = t.map_err(|e| {
                self.err(node, format!("bad transform {text:?}: {}", svg_error(&e)))
            })?;
            let local = match t {
                TransformListToken::Matrix { a, b, c, d, e, f } => Affine2 {
                    m: [a, c, e, b, d, f],
                },
                TransformListToken::Translate { tx, ty } => Affine2::translate(tx, ty),
                TransformListToken::Scale { sx, sy } => Affine2::scale(sx, sy),
                TransformListToken::Rotate { angle } => {
                    let (s, c) = path::sin_cos_deg(angle);
                    Affine2 {
                        m: [c, -s, 0.0, s, c, 0.0],
                    }
                }
                TransformListToken::SkewX { angle } => Affine2 {
                    m: [1.0, path::tan_deg(angle), 0.0, 0.0, 1.0, 0.0],
                },
                TransformListToken::SkewY { angle } => Affine2 {
                    m: [1.0, 0.0, 0.0, path::tan_deg(angle), 1.0, 0.0],
                },
            };
            m = m.then_after(&local);
        }
        if !m.is_finite() {
            return Err(self.err(node, format!("transform {text:?} is not finite")));
        }
        Ok(m)
    }

    fn children(&mut self, node: Node<'a, 'input>, st: &State) -> Result<(), ImportError> {
        for c in node.children().filter(|c| c.is_element()) {
            self.visit(c, st)?;
        }
        Ok(())
    }

    fn visit(&mut self, node: Node<'a, 'input>, st: &State) -> Result<(), ImportError> {
        self.rendered += 1;
        if self.rendered > MAX_RENDERED {
            return Err(self.err(
                node,
                format!("more than {MAX_RENDERED} elements to draw (after <use> expansion): refused as too large"),
            ));
        }
        if st.depth >= MAX_DEPTH {
            return Err(self.err(node, format!("elements nested more than {MAX_DEPTH} deep")));
        }
        if !is_svg(node) {
            self.report.count_skipped(&report_name(node));
            return Ok(());
        }
        let name = node.tag_name().name();
        match name {
            "g" | "a" | "switch" | "svg" | "use" | "path" | "rect" | "circle" | "ellipse"
            | "line" | "polyline" | "polygon" => {}
            "defs" => {
                self.report.count_read(name);
                self.resources(node);
                return Ok(());
            }
            // templates: drawn where a <use> references them
            "symbol" | "style" => {
                self.report.count_read(name);
                if name == "symbol" {
                    self.resources(node);
                }
                return Ok(());
            }
            _ => {
                self.report.count_skipped(name);
                if !RESOURCES.contains(&name) && !matches!(name, "title" | "desc" | "metadata") {
                    self.warn(format!("<{name}> not converted to geometry"));
                }
                return Ok(());
            }
        }
        let (style, local) = self.cascade(node, &st.style);
        if local.display_none || local.transparent {
            self.report.count_skipped(name);
            let why = if local.display_none {
                "display=none"
            } else {
                "opacity 0"
            };
            self.warn(format!("{why}: element not drawn"));
            return Ok(());
        }
        self.note_local(node, &local);
        let m = st.m.then_after(&self.transform(node)?);
        let mut next = State {
            m,
            style,
            vp: st.vp,
            layer: st.layer.clone(),
            depth: st.depth + 1,
        };
        match name {
            "g" | "a" => {
                if name == "g" {
                    let label = (node.attribute((INKSCAPE_NS, "groupmode")) == Some("layer"))
                        .then(|| node.attribute((INKSCAPE_NS, "label")))
                        .flatten();
                    if let Some(l) = label.or(node.attribute("id")) {
                        next.layer = Some(l.to_string());
                    }
                }
                self.report.count_read(name);
                self.children(node, &next)
            }
            "switch" => {
                self.report.count_read(name);
                // the first child whose conditions hold; conditions are not evaluated, so
                // the first element child
                let mut kids = node.children().filter(|c| c.is_element());
                if let Some(first) = kids.next() {
                    self.visit(first, &next)?;
                }
                for other in kids {
                    self.report.count_skipped(other.tag_name().name());
                }
                Ok(())
            }
            "svg" => {
                self.report.count_read(name);
                self.nested_viewport(node, node, &mut next, st.vp, None)?;
                self.children(node, &next)
            }
            "use" => self.use_element(node, &mut next, st.vp),
            _ => self.shape(node, &next),
        }
    }

    /// Counts the resource elements inside `defs` or a `symbol` as skipped (graphics
    /// there are templates, counted where they are used).
    fn resources(&mut self, node: Node<'a, 'input>) {
        // an explicit stack: definitions may nest as deep as the XML does
        let mut stack = vec![node];
        while let Some(n) = stack.pop() {
            for c in n.children().filter(|c| c.is_element()) {
                let name = c.tag_name().name();
                if !is_svg(c) {
                    self.report.count_skipped(&report_name(c));
                } else if RESOURCES.contains(&name) {
                    self.report.count_skipped(name);
                } else if name == "style" {
                    self.report.count_read(name);
                } else if matches!(name, "g" | "defs" | "symbol" | "a" | "switch") {
                    stack.push(c);
                }
            }
        }
    }

    /// The viewport of a nested `<svg>` or a used `<symbol>`: translate to x/y, then map
    /// the viewBox into width × height (from `size_from`, the `<use>` when it gives them).
    fn nested_viewport(
        &mut self,
        node: Node<'_, '_>,
        element: Node<'_, '_>,
        st: &mut State,
        parent_vp: Viewport,
        size_from: Option<Node<'_, '_>>,
    ) -> Result<(), ImportError> {
        let x = self.len(element, "x", Dir::X, parent_vp, 0.0)?;
        let y = self.len(element, "y", Dir::Y, parent_vp, 0.0)?;
        let pick = |attr: &str| {
            size_from
                .filter(|u| u.attribute(attr).is_some())
                .unwrap_or(element)
        };
        let w = self.len(pick("width"), "width", Dir::X, parent_vp, parent_vp.w)?;
        let h = self.len(pick("height"), "height", Dir::Y, parent_vp, parent_vp.h)?;
        let mut m = Affine2::translate(x, y);
        let mut vp = Viewport { w, h };
        if let Some(vb) = self.view_box(element)? {
            let par = self.aspect(element);
            m = m.then_after(&view_box_transform(vb, par, w, h));
            vp = Viewport { w: vb.w, h: vb.h };
        }
        if w > 0.0 && h > 0.0 {
            self.warn(format!(
                "<{}> viewport clipping not applied",
                node.tag_name().name()
            ));
        }
        st.m = st.m.then_after(&m);
        st.vp = vp;
        Ok(())
    }

    fn use_element(
        &mut self,
        node: Node<'a, 'input>,
        st: &mut State,
        parent_vp: Viewport,
    ) -> Result<(), ImportError> {
        let href = node
            .attribute((XLINK_NS, "href"))
            .or(node.attribute("href"))
            .unwrap_or("")
            .trim();
        let Some(id) = href.strip_prefix('#') else {
            self.report.count_skipped("use");
            self.warn(format!(
                "<use> of {href:?}: only references within the file are drawn"
            ));
            return Ok(());
        };
        let Some(&target) = self.ids.get(id) else {
            self.report.count_skipped("use");
            self.warn(format!("<use> of a missing element #{id}: not drawn"));
            return Ok(());
        };
        // a target that contains this <use> comes back here with itself on the stack
        if self.use_stack.contains(&target.id()) {
            return Err(self.err(node, format!("cyclic <use> reference to #{id}")));
        }
        if self.use_stack.len() >= MAX_USE_DEPTH {
            return Err(self.err(
                node,
                format!("<use> references chained more than {MAX_USE_DEPTH} deep"),
            ));
        }
        let x = self.len(node, "x", Dir::X, parent_vp, 0.0)?;
        let y = self.len(node, "y", Dir::Y, parent_vp, 0.0)?;
        st.m = st.m.then_after(&Affine2::translate(x, y));
        self.report.count_read("use");
        self.use_stack.push(target.id());
        let r = if is_svg(target) && matches!(target.tag_name().name(), "symbol" | "svg") {
            self.rendered += 1;
            let (style, local) = self.cascade(target, &st.style);
            let tname = target.tag_name().name();
            if local.display_none || local.transparent {
                self.report.count_skipped(tname);
                Ok(())
            } else {
                self.report.count_read(tname);
                self.note_local(target, &local);
                let mut inner = State {
                    style,
                    depth: st.depth + 1,
                    ..st.clone()
                };
                // a symbol's own x/y are not used; the use's x/y are already applied
                let r = if tname == "symbol" {
                    self.symbol_viewport(target, &mut inner, parent_vp, node)
                } else {
                    self.nested_viewport(target, target, &mut inner, parent_vp, Some(node))
                };
                r.and_then(|_| self.children(target, &inner))
            }
        } else {
            self.visit(target, st)
        };
        self.use_stack.pop();
        r
    }

    fn symbol_viewport(
        &mut self,
        symbol: Node<'_, '_>,
        st: &mut State,
        parent_vp: Viewport,
        user: Node<'_, '_>,
    ) -> Result<(), ImportError> {
        let pick = |attr: &str| {
            if user.attribute(attr).is_some() {
                user
            } else {
                symbol
            }
        };
        let w = self.len(pick("width"), "width", Dir::X, parent_vp, parent_vp.w)?;
        let h = self.len(pick("height"), "height", Dir::Y, parent_vp, parent_vp.h)?;
        if let Some(vb) = self.view_box(symbol)? {
            let par = self.aspect(symbol);
            st.m = st.m.then_after(&view_box_transform(vb, par, w, h));
            st.vp = Viewport { w: vb.w, h: vb.h };
        } else {
            st.vp = Viewport { w, h };
        }
        Ok(())
    }

    /// The geometry of a basic shape or path, in user space; `None` when the element
    /// draws nothing by definition (a zero size), with the reason.
    fn geometry(
        &mut self,
        node: Node<'_, '_>,
        vp: Viewport,
    ) -> Result<Result<Vec<Subpath>, String>, ImportError> {
        let name = node.tag_name().name();
        if name == "path" {
            let (sps, error) = path::parse_path_prefix(node.attribute("d").unwrap_or(""));
            if let Some(e) = error {
                self.warn(format!(
                    "{}: bad path data at byte {}: {}; drawn up to the error, as SVG renderers do",
                    label(node),
                    e.byte,
                    e.what
                ));
            }
            return Ok(Ok(sps));
        }
        let l = |a: &str, d: Dir| self.len(node, a, d, vp, 0.0);
        Ok(Ok(match name {
            "rect" => {
                let (x, y, w, h) = (
                    l("x", Dir::X)?,
                    l("y", Dir::Y)?,
                    l("width", Dir::X)?,
                    l("height", Dir::Y)?,
                );
                if !(w > 0.0 && h > 0.0) {
                    return Ok(Err(format!(
                        "<rect> with width {w} and height {h} draws nothing"
                    )));
                }
                let rx_attr = node
                    .attribute("rx")
                    .map(|_| l("rx", Dir::X))
                    .transpose()?
                    .filter(|v| *v >= 0.0);
                let ry_attr = node
                    .attribute("ry")
                    .map(|_| l("ry", Dir::Y))
                    .transpose()?
                    .filter(|v| *v >= 0.0);
                let (rx, ry) = match (rx_attr, ry_attr) {
                    (Some(a), Some(b)) => (a, b),
                    (Some(a), None) => (a, a),
                    (None, Some(b)) => (b, b),
                    (None, None) => (0.0, 0.0),
                };
                vec![path::rect(x, y, w, h, rx.min(w / 2.0), ry.min(h / 2.0))]
            }
            "circle" => {
                let (cx, cy, r) = (l("cx", Dir::X)?, l("cy", Dir::Y)?, l("r", Dir::Diag)?);
                if r <= 0.0 {
                    return Ok(Err(format!("<circle> with radius {r} draws nothing")));
                }
                vec![path::ellipse(cx, cy, r, r, true)]
            }
            "ellipse" => {
                let (cx, cy) = (l("cx", Dir::X)?, l("cy", Dir::Y)?);
                let rx = node.attribute("rx").map(|_| l("rx", Dir::X)).transpose()?;
                let ry = node.attribute("ry").map(|_| l("ry", Dir::Y)).transpose()?;
                let (rx, ry) = match (rx, ry) {
                    (Some(a), Some(b)) => (a, b),
                    (Some(a), None) => (a, a),
                    (None, Some(b)) => (b, b),
                    (None, None) => (0.0, 0.0),
                };
                if !(rx > 0.0 && ry > 0.0) {
                    return Ok(Err(format!(
                        "<ellipse> with radii {rx}, {ry} draws nothing"
                    )));
                }
                vec![path::ellipse(cx, cy, rx, ry, false)]
            }
            "line" => {
                let a = P2::new(l("x1", Dir::X)?, l("y1", Dir::Y)?);
                let b = P2::new(l("x2", Dir::X)?, l("y2", Dir::Y)?);
                vec![path::polyline(&[a, b], false)]
            }
            "polyline" | "polygon" => {
                let text = node.attribute("points").unwrap_or("");
                let mut nums = Vec::new();
                for t in svgtypes::NumberListParser::from(text) {
                    nums.push(t.map_err(|e| {
                        self.err(node, format!("bad points list: {}", svg_error(&e)))
                    })?);
                }
                if nums.len() % 2 == 1 {
                    return Err(self.err(
                        node,
                        format!(
                            "points list has an odd number of coordinates ({})",
                            nums.len()
                        ),
                    ));
                }
                let pts: Vec<P2> = nums.chunks_exact(2).map(|c| P2::new(c[0], c[1])).collect();
                if pts.len() < 2 {
                    return Ok(Err(format!(
                        "<{name}> with {} points draws nothing",
                        pts.len()
                    )));
                }
                vec![path::polyline(&pts, name == "polygon")]
            }
            _ => Vec::new(),
        }))
    }

    fn shape(&mut self, node: Node<'a, 'input>, st: &State) -> Result<(), ImportError> {
        let m = st.m;
        let name = node.tag_name().name();
        let user = match self.geometry(node, st.vp)? {
            Ok(g) => g,
            Err(why) => {
                self.report.count_skipped(name);
                self.warn(why);
                return Ok(());
            }
        };
        let s = &st.style;
        if !s.visible {
            self.report.count_skipped(name);
            self.warn("visibility=hidden: element not drawn".to_string());
            return Ok(());
        }
        if user.is_empty() {
            self.report.count_skipped(name);
            self.warn(format!("<{name}> without segments draws nothing"));
            return Ok(());
        }
        if m.det() == 0.0 {
            self.report.count_skipped(name);
            self.warn(format!("<{name}> with a singular transform draws nothing"));
            return Ok(());
        }
        self.segments += user.iter().map(|sp| sp.segs.len() + 1).sum::<usize>();
        if self.segments > MAX_SEGMENTS {
            return Err(self.err(
                node,
                format!("more than {MAX_SEGMENTS} path segments: refused as too large"),
            ));
        }
        if s.markers && matches!(name, "path" | "line" | "polyline" | "polygon") {
            self.warn("markers not drawn".to_string());
        }
        let fill = (s.fill != PaintSpec::None && s.fill_opacity > 0.0 && name != "line")
            .then_some(s.fill_rule);
        let stroke = if s.stroke == PaintSpec::None || s.stroke_opacity == 0.0 {
            None
        } else {
            let dpi = self.opts.dpi;
            let vp = st.vp;
            let resolve = |l: Length| to_user(l, Dir::Diag, vp, dpi);
            let width = resolve(s.stroke_width);
            (width > 0.0).then(|| SvgStroke {
                width,
                cap: s.cap,
                join: s.join,
                miter_limit: s.miter_limit,
                dashes: style::dashes(s, &resolve),
                color: s.color_of(s.stroke),
            })
        };
        let mut subpaths = Vec::with_capacity(user.len());
        for sp in &user {
            let curves = sp.curves(&m, sp.closed);
            for c in &curves {
                c.validate().map_err(|e| {
                    self.err(node, format!("coordinates overflow after transforms: {e}"))
                })?;
            }
            subpaths.push(SvgSubpath {
                curves,
                closed: sp.closed,
            });
        }
        let id = node.attribute("id").map(str::to_string);
        let meta = Meta {
            kind: name.to_string(),
            source_id: id.clone(),
            layer: st.layer.clone(),
            name: id.or(node
                .attribute("class")
                .map(|c| c.trim().to_string())
                .filter(|c| !c.is_empty())),
            color: if fill.is_some() {
                s.color_of(s.fill)
            } else {
                stroke.as_ref().and_then(|t| t.color)
            },
        };
        self.report.count_read(name);
        self.shapes.push(SvgShape {
            meta,
            subpaths,
            fill,
            stroke,
            user,
            ctm: m,
        });
        Ok(())
    }
}

/// A message for an svgtypes error that never formats raw bytes (its own `Display`
/// assumes ASCII input).
fn svg_error(e: &svgtypes::Error) -> String {
    match e {
        svgtypes::Error::UnexpectedEndOfStream => "unexpected end".to_string(),
        svgtypes::Error::UnexpectedData(p)
        | svgtypes::Error::InvalidChar(_, p)
        | svgtypes::Error::InvalidString(_, p)
        | svgtypes::Error::InvalidNumber(p) => format!("unexpected data at character {p}"),
        svgtypes::Error::InvalidValue | svgtypes::Error::InvalidIdent => {
            "invalid value".to_string()
        }
    }
}
