//! Styling: presentation attributes, `style=""` declarations and simple `<style>` rules,
//! cascaded and inherited as CSS says, for the properties that decide geometry.
//!
//! Properties read: `fill`, `fill-rule`, `stroke`, `stroke-width`, `stroke-linecap`,
//! `stroke-linejoin`, `stroke-miterlimit`, `stroke-dasharray`, `stroke-dashoffset`,
//! `color` (for `currentColor`), `fill-opacity`, `stroke-opacity`, `opacity` (a paint
//! or an element of opacity 0 paints nothing), `visibility` and `display`; `clip-path`,
//! `mask`, `filter` and the `marker` properties are noticed so that what they would do
//! is reported as skipped. Precedence, lowest first: presentation attributes, `<style>`
//! rules by specificity then source order, the `style` attribute. Selectors supported:
//! `*`, a type, `.class`, `#id` and compounds of them (`rect.pad`), in comma lists; rules
//! with combinators, pseudo-classes or attribute selectors, and at-rules, are ignored
//! with a warning. `!important` is accepted and treated as a normal declaration.

use super::units::parse_length;
use svgtypes::{Length, Paint};

use crate::FillRule;

/// A paint (`fill` or `stroke`) as far as geometry cares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum PaintSpec {
    /// Paints nothing.
    None,
    /// A solid sRGB colour.
    Color([u8; 3]),
    /// The element's `color`.
    CurrentColor,
    /// A gradient or pattern: paints, colour unknown.
    Server,
}

/// `stroke-linecap`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineCap {
    /// Ends flush with the end point.
    Butt,
    /// A half disc of the stroke width.
    Round,
    /// A half square of the stroke width.
    Square,
}

/// `stroke-linejoin` (`miter-clip` and `arcs` are read as `miter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineJoin {
    /// Sharp corner up to the miter limit, bevel beyond it.
    Miter,
    /// Circular arc around the corner.
    Round,
    /// Straight cut across the corner.
    Bevel,
}

/// The inherited properties that decide geometry, computed for one element.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Style {
    pub fill: PaintSpec,
    pub fill_rule: FillRule,
    pub stroke: PaintSpec,
    pub stroke_width: Length,
    pub cap: LineCap,
    pub join: LineJoin,
    pub miter_limit: f64,
    pub dasharray: Option<Vec<Length>>,
    pub dashoffset: Length,
    pub color: [u8; 3],
    pub visible: bool,
    /// `fill-opacity` and `stroke-opacity`, in [0, 1]: a paint of opacity 0 paints
    /// nothing (KiCad marks unfilled outlines with `fill-opacity:0`).
    pub fill_opacity: f64,
    pub stroke_opacity: f64,
    /// A `marker-*` property names a marker.
    pub markers: bool,
}

impl Default for Style {
    /// The initial values: black fill, nonzero, no stroke, width 1, butt caps, miter
    /// joins with limit 4.
    fn default() -> Self {
        Style {
            fill: PaintSpec::Color([0, 0, 0]),
            fill_rule: FillRule::NonZero,
            stroke: PaintSpec::None,
            stroke_width: Length::new_number(1.0),
            cap: LineCap::Butt,
            join: LineJoin::Miter,
            miter_limit: 4.0,
            dasharray: None,
            dashoffset: Length::zero(),
            color: [0, 0, 0],
            visible: true,
            fill_opacity: 1.0,
            stroke_opacity: 1.0,
            markers: false,
        }
    }
}

/// The non-inherited properties of one element.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Local {
    pub display_none: bool,
    /// `opacity: 0`: the element and its content paint nothing.
    pub transparent: bool,
    pub clip_path: bool,
    pub mask: bool,
    pub filter: bool,
}

impl Style {
    /// The colour a paint shows, when it is a plain colour.
    pub(crate) fn color_of(&self, p: PaintSpec) -> Option<[u8; 3]> {
        match p {
            PaintSpec::Color(c) => Some(c),
            PaintSpec::CurrentColor => Some(self.color),
            PaintSpec::None | PaintSpec::Server => None,
        }
    }
}

/// Names of the properties read from presentation attributes.
const PROPERTIES: &[&str] = &[
    "fill",
    "fill-rule",
    "stroke",
    "stroke-width",
    "stroke-linecap",
    "stroke-linejoin",
    "stroke-miterlimit",
    "stroke-dasharray",
    "stroke-dashoffset",
    "color",
    "visibility",
    "fill-opacity",
    "stroke-opacity",
    "opacity",
    "display",
    "clip-path",
    "mask",
    "filter",
    "marker-start",
    "marker-mid",
    "marker-end",
];

/// One simple selector: an optional type and the ids and classes it requires.
#[derive(Clone, Debug, PartialEq)]
struct Compound {
    tag: Option<String>,
    ids: Vec<String>,
    classes: Vec<String>,
}

/// One style rule with one selector.
#[derive(Clone, Debug, PartialEq)]
struct Rule {
    sel: Compound,
    specificity: (usize, usize, usize),
    order: usize,
    decls: Vec<(String, String)>,
}

/// The rules of every `<style>` element of a document, in source order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Sheet {
    rules: Vec<Rule>,
}

impl Sheet {
    /// Adds the rules of one style sheet; unsupported constructs are reported in `warn`.
    pub(crate) fn add(&mut self, css: &str, warn: &mut dyn FnMut(String)) {
        let css = strip_comments(css);
        let b = css.as_bytes();
        let mut i = 0;
        while i < b.len() {
            while i < b.len() && b[i].is_ascii_whitespace() {
                i += 1;
            }
            if i >= b.len() {
                break;
            }
            if b[i] == b'@' {
                let end = skip_at_rule(b, i);
                let name: String = css[i..end]
                    .chars()
                    .take_while(|c| !c.is_whitespace() && *c != '{' && *c != ';')
                    .collect();
                warn(format!("<style>: at-rule {name} ignored"));
                i = end;
                continue;
            }
            let Some(open) = css[i..].find('{').map(|k| k + i) else {
                warn("<style>: text after the last rule ignored".to_string());
                break;
            };
            let close = matching_brace(b, open);
            let selectors = &css[i..open];
            let body = &css[(open + 1).min(close)..close];
            let decls = parse_declarations(body);
            for sel in selectors.split(',') {
                let sel = sel.trim();
                match parse_compound(sel) {
                    Some(c) => {
                        let specificity =
                            (c.ids.len(), c.classes.len(), usize::from(c.tag.is_some()));
                        let order = self.rules.len();
                        self.rules.push(Rule {
                            sel: c,
                            specificity,
                            order,
                            decls: decls.clone(),
                        });
                    }
                    None => warn(format!(
                        "<style>: selector {sel:?} not supported, rule ignored"
                    )),
                }
            }
            i = close + 1;
        }
    }

    /// True when the sheet has no rules.
    pub(crate) fn is_empty(&self) -> bool {
        self.rules.is_empty()
    }

    /// The declarations of the rules matching an element, lowest precedence first.
    fn matching<'s>(&'s self, tag: &str, id: Option<&str>, classes: &[&str]) -> Vec<&'s Rule> {
        let mut m: Vec<&Rule> = self
            .rules
            .iter()
            .filter(|r| {
                r.sel.tag.as_deref().is_none_or(|t| t == tag)
                    && r.sel.ids.iter().all(|i| Some(i.as_str()) == id)
                    && r.sel.classes.iter().all(|c| classes.contains(&c.as_str()))
            })
            .collect();
        m.sort_by_key(|r| (r.specificity, r.order));
        m
    }
}

fn strip_comments(css: &str) -> String {
    let mut out = String::with_capacity(css.len());
    let mut rest = css;
    while let Some(k) = rest.find("/*") {
        out.push_str(&rest[..k]);
        match rest[k + 2..].find("*/") {
            Some(e) => rest = &rest[k + 2 + e + 2..],
            None => {
                rest = "";
            }
        }
        out.push(' ');
    }
    out.push_str(rest);
    out
}

/// Index of the `}` closing the block opened at `open` (or the end of the text).
fn matching_brace(b: &[u8], open: usize) -> usize {
    let mut depth = 0usize;
    for (k, &c) in b.iter().enumerate().skip(open) {
        if c == b'{' {
            depth += 1;
        } else if c == b'}' {
            depth -= 1;
            if depth == 0 {
                return k;
            }
        }
    }
    b.len()
}

/// The index just past an at-rule starting at `i`: its `;` or its block.
fn skip_at_rule(b: &[u8], i: usize) -> usize {
    for k in i..b.len() {
        match b[k] {
            b';' => return k + 1,
            b'{' => return (matching_brace(b, k) + 1).min(b.len()),
            _ => {}
        }
    }
    b.len()
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '-' || c == '_' || !c.is_ascii()
}

/// A compound selector (`*`, `rect`, `.a.b`, `g#top`), or `None` for anything else.
fn parse_compound(sel: &str) -> Option<Compound> {
    if sel.is_empty() {
        return None;
    }
    let mut c = Compound {
        tag: None,
        ids: Vec::new(),
        classes: Vec::new(),
    };
    let mut chars = sel.char_indices().peekable();
    let ident = |start: usize, chars: &mut std::iter::Peekable<std::str::CharIndices>| {
        let mut end = start;
        while let Some(&(k, ch)) = chars.peek() {
            if !is_ident_char(ch) {
                break;
            }
            end = k + ch.len_utf8();
            chars.next();
        }
        sel[start..end].to_string()
    };
    match chars.peek() {
        Some(&(_, '*')) => {
            chars.next();
        }
        Some(&(k, ch)) if is_ident_char(ch) => {
            c.tag = Some(ident(k, &mut chars));
        }
        _ => {}
    }
    while let Some((k, ch)) = chars.next() {
        let name = ident(k + 1, &mut chars);
        if name.is_empty() {
            return None;
        }
        match ch {
            '.' => c.classes.push(name),
            '#' => c.ids.push(name),
            _ => return None,
        }
    }
    Some(c)
}

/// `name: value; …` pairs; names lower-cased, `!important` dropped, empty ones skipped.
pub(crate) fn parse_declarations(text: &str) -> Vec<(String, String)> {
    text.split(';')
        .filter_map(|d| {
            let (n, v) = d.split_once(':')?;
            let n = n.trim().to_ascii_lowercase();
            let mut v = v.trim();
            if let Some(s) = v.strip_suffix("!important") {
                v = s.trim_end();
            }
            (!n.is_empty() && !v.is_empty()).then(|| (n, v.to_string()))
        })
        .collect()
}

/// What an element says about its style, before cascading.
pub(crate) struct Declared<'a> {
    /// Presentation attributes, in document order.
    pub attrs: Vec<(&'a str, &'a str)>,
    /// Element name, id and classes for selector matching.
    pub tag: &'a str,
    pub id: Option<&'a str>,
    pub classes: Vec<&'a str>,
    /// The `style` attribute.
    pub style_attr: Option<&'a str>,
}

impl<'a> Declared<'a> {
    /// The presentation attributes and style of an element.
    pub(crate) fn of(node: roxmltree::Node<'a, '_>) -> Declared<'a> {
        let attrs = node
            .attributes()
            .filter(|a| a.namespace().is_none() && PROPERTIES.contains(&a.name()))
            .map(|a| (a.name(), a.value()))
            .collect();
        Declared {
            attrs,
            tag: node.tag_name().name(),
            id: node.attribute("id"),
            classes: node
                .attribute("class")
                .map(|c| c.split_whitespace().collect())
                .unwrap_or_default(),
            style_attr: node.attribute("style"),
        }
    }
}

/// Cascades an element's declarations over its parent's computed style.
/// `has_id` says whether a `url(#id)` paint names an element of the document.
pub(crate) fn cascade(
    parent: &Style,
    d: &Declared<'_>,
    sheet: &Sheet,
    has_id: &dyn Fn(&str) -> bool,
    warn: &mut dyn FnMut(String),
) -> (Style, Local) {
    let mut s = parent.clone();
    let mut l = Local::default();
    for (n, v) in &d.attrs {
        apply(&mut s, &mut l, parent, n, v, has_id, warn);
    }
    if !sheet.is_empty() {
        for r in sheet.matching(d.tag, d.id, &d.classes) {
            for (n, v) in &r.decls {
                apply(&mut s, &mut l, parent, n, v, has_id, warn);
            }
        }
    }
    if let Some(st) = d.style_attr {
        for (n, v) in parse_declarations(st) {
            apply(&mut s, &mut l, parent, &n, &v, has_id, warn);
        }
    }
    (s, l)
}

fn apply(
    s: &mut Style,
    l: &mut Local,
    parent: &Style,
    name: &str,
    value: &str,
    has_id: &dyn Fn(&str) -> bool,
    warn: &mut dyn FnMut(String),
) {
    let v = value.trim();
    if v == "inherit" {
        match name {
            "fill" => s.fill = parent.fill,
            "fill-rule" => s.fill_rule = parent.fill_rule,
            "stroke" => s.stroke = parent.stroke,
            "stroke-width" => s.stroke_width = parent.stroke_width,
            "stroke-linecap" => s.cap = parent.cap,
            "stroke-linejoin" => s.join = parent.join,
            "stroke-miterlimit" => s.miter_limit = parent.miter_limit,
            "stroke-dasharray" => s.dasharray = parent.dasharray.clone(),
            "stroke-dashoffset" => s.dashoffset = parent.dashoffset,
            "color" => s.color = parent.color,
            "visibility" => s.visible = parent.visible,
            "fill-opacity" => s.fill_opacity = parent.fill_opacity,
            "stroke-opacity" => s.stroke_opacity = parent.stroke_opacity,
            _ => {}
        }
        return;
    }
    let mut bad = || warn(format!("invalid {name} value {v:?} ignored"));
    match name {
        "fill" | "stroke" => match paint(v, has_id) {
            Some(p) => {
                if name == "fill" {
                    s.fill = p
                } else {
                    s.stroke = p
                }
            }
            None => bad(),
        },
        "fill-rule" => match v {
            "nonzero" => s.fill_rule = FillRule::NonZero,
            "evenodd" => s.fill_rule = FillRule::EvenOdd,
            _ => bad(),
        },
        "stroke-width" => match parse_length(v) {
            Some(len) if len.number >= 0.0 => s.stroke_width = len,
            _ => bad(),
        },
        "stroke-linecap" => match v {
            "butt" => s.cap = LineCap::Butt,
            "round" => s.cap = LineCap::Round,
            "square" => s.cap = LineCap::Square,
            _ => bad(),
        },
        "stroke-linejoin" => match v {
            "miter" | "miter-clip" | "arcs" => s.join = LineJoin::Miter,
            "round" => s.join = LineJoin::Round,
            "bevel" => s.join = LineJoin::Bevel,
            _ => bad(),
        },
        "stroke-miterlimit" => match v.parse::<f64>() {
            Ok(m) if m >= 1.0 && m.is_finite() => s.miter_limit = m,
            _ => bad(),
        },
        "stroke-dasharray" => {
            if v == "none" {
                s.dasharray = None;
            } else {
                let parts: Option<Vec<Length>> = v
                    .split(|c: char| c == ',' || c.is_whitespace())
                    .filter(|p| !p.is_empty())
                    .map(parse_length)
                    .collect();
                match parts {
                    Some(p) if !p.is_empty() && p.iter().all(|l| l.number >= 0.0) => {
                        s.dasharray = if p.iter().all(|l| l.number == 0.0) {
                            None
                        } else {
                            Some(p)
                        };
                    }
                    _ => bad(),
                }
            }
        }
        "stroke-dashoffset" => match parse_length(v) {
            Some(len) => s.dashoffset = len,
            None => bad(),
        },
        "color" => match v.parse::<svgtypes::Color>() {
            Ok(c) => s.color = [c.red, c.green, c.blue],
            Err(_) => bad(),
        },
        "visibility" => match v {
            "visible" => s.visible = true,
            "hidden" | "collapse" => s.visible = false,
            _ => bad(),
        },
        "fill-opacity" | "stroke-opacity" | "opacity" => match opacity(v) {
            Some(o) if name == "fill-opacity" => s.fill_opacity = o,
            Some(o) if name == "stroke-opacity" => s.stroke_opacity = o,
            Some(o) => l.transparent = o == 0.0,
            None => bad(),
        },
        "display" => l.display_none = v == "none",
        "clip-path" => l.clip_path = v != "none",
        "mask" => l.mask = v != "none",
        "filter" => l.filter = v != "none",
        "marker-start" | "marker-mid" | "marker-end" | "marker" => s.markers = v != "none",
        _ => {}
    }
}

fn paint(v: &str, has_id: &dyn Fn(&str) -> bool) -> Option<PaintSpec> {
    Some(match Paint::from_str(v).ok()? {
        Paint::None | Paint::ContextFill | Paint::ContextStroke => PaintSpec::None,
        Paint::Inherit => return None,
        Paint::CurrentColor => PaintSpec::CurrentColor,
        Paint::Color(c) if c.alpha == 0 => PaintSpec::None,
        Paint::Color(c) => PaintSpec::Color([c.red, c.green, c.blue]),
        Paint::FuncIRI(id, fallback) => {
            if has_id(id) {
                PaintSpec::Server
            } else {
                match fallback {
                    Some(svgtypes::PaintFallback::Color(c)) => {
                        PaintSpec::Color([c.red, c.green, c.blue])
                    }
                    Some(svgtypes::PaintFallback::CurrentColor) => PaintSpec::CurrentColor,
                    Some(svgtypes::PaintFallback::None) | None => PaintSpec::None,
                }
            }
        }
    })
}

/// An opacity: a number or a percentage, clamped to [0, 1].
fn opacity(v: &str) -> Option<f64> {
    let (num, scale) = match v.strip_suffix('%') {
        Some(n) => (n, 0.01),
        None => (v, 1.0),
    };
    let o = num.trim().parse::<f64>().ok()? * scale;
    o.is_finite().then(|| o.clamp(0.0, 1.0))
}

/// Resolved dash pattern: `None` for a solid stroke.
pub(crate) fn dashes(s: &Style, resolve: &dyn Fn(Length) -> f64) -> Option<(Vec<f64>, f64)> {
    let d = s.dasharray.as_ref()?;
    let mut v: Vec<f64> = d.iter().map(|&l| resolve(l)).collect();
    if v.len() % 2 == 1 {
        v.extend_from_within(..);
    }
    if v.iter().any(|x| !x.is_finite() || *x < 0.0) || v.iter().sum::<f64>() <= 0.0 {
        return None;
    }
    Some((v, resolve(s.dashoffset)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_ids(_: &str) -> bool {
        false
    }

    #[test]
    fn precedence_attribute_sheet_style() {
        let mut sheet = Sheet::default();
        let mut w = Vec::new();
        sheet.add("/* c */ * { stroke-linecap: butt; stroke-linejoin: round } .pad { fill: red } rect.pad { fill: #00ff00 } #x { stroke: blue }", &mut |m| w.push(m));
        assert!(w.is_empty(), "{w:?}");
        let d = Declared {
            attrs: vec![("fill", "black"), ("stroke-linejoin", "bevel")],
            tag: "rect",
            id: Some("x"),
            classes: vec!["pad"],
            style_attr: Some("stroke-width: 2mm !important"),
        };
        let (s, _) = cascade(&Style::default(), &d, &sheet, &no_ids, &mut |m| w.push(m));
        assert_eq!(s.fill, PaintSpec::Color([0, 255, 0]));
        assert_eq!(s.stroke, PaintSpec::Color([0, 0, 255]));
        assert_eq!(
            s.join,
            LineJoin::Round,
            "a rule beats a presentation attribute"
        );
        assert_eq!(s.stroke_width, Length::new(2.0, svgtypes::LengthUnit::Mm));
    }

    #[test]
    fn unsupported_selectors_warn() {
        let mut sheet = Sheet::default();
        let mut w = Vec::new();
        sheet.add(
            "g > rect { fill: red } @media print { rect { fill: blue } } a:hover{fill:none} path{fill:none}",
            &mut |m| w.push(m),
        );
        assert_eq!(sheet.rules.len(), 1);
        assert_eq!(w.len(), 3, "{w:?}");
    }

    #[test]
    fn inherit_invalid_and_url() {
        let parent = Style {
            fill: PaintSpec::None,
            ..Style::default()
        };
        let d = Declared {
            attrs: vec![
                ("fill", "inherit"),
                ("stroke", "url(#g) green"),
                ("stroke-width", "-1"),
            ],
            tag: "path",
            id: None,
            classes: vec![],
            style_attr: None,
        };
        let mut w = Vec::new();
        let (s, _) = cascade(&parent, &d, &Sheet::default(), &no_ids, &mut |m| w.push(m));
        assert_eq!(s.fill, PaintSpec::None);
        assert_eq!(
            s.stroke,
            PaintSpec::Color([0, 128, 0]),
            "missing gradient falls back"
        );
        assert_eq!(s.stroke_width, Length::new_number(1.0));
        assert_eq!(w.len(), 1);
        let (s, _) = cascade(&parent, &d, &Sheet::default(), &|_| true, &mut |_| {});
        assert_eq!(s.stroke, PaintSpec::Server);
    }
}
