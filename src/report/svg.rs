//! The report as one SVG document, written by hand.
//!
//! Layout (pixels, 1200 wide, height from the content):
//!
//! ```text
//!   title, summary line, notes (what was simplified and why)
//!   +---------------------------+  +---------------------------+
//!   | mesh by physical group    |  | mesh by quality Q         |
//!   | 560 × 560                 |  | 560 × 560                 |
//!   +---------------------------+  +---------------------------+
//!   legend (group names)           colour bar 0 … 1
//!   +---------------------------+  +---------------------------+
//!   | histogram of Q, 20 bins   |  | statistics table          |
//!   +---------------------------+  +---------------------------+
//! ```
//!
//! Without the table (the HTML report puts it in HTML) the histogram takes the full width.
//! Every number is formatted by this module from integers or with a fixed number of
//! decimals, and nothing depends on hash order, so the bytes depend on the input only.

use std::fmt::Write as _;

use super::colour::Rgb;
use super::paths;
use super::scene::{bin_colour, Scene, BINS, UNITS_PER_PX};
use super::{ReportError, ReportInput};

/// Width of the picture, pixels.
pub const WIDTH: u32 = 1200;
/// Side of each mesh view, pixels.
pub const VIEW_PX: u32 = 560;
/// Free space inside a view around the mesh, pixels.
const VIEW_MARGIN_PX: f64 = 10.0;
/// Left edge of the group view and of the histogram.
const LEFT_X: f64 = 20.0;
/// Left edge of the quality view and of the table.
const RIGHT_X: f64 = 620.0;
/// Meshes with more triangles than this are drawn without triangle edges (at 560 pixels
/// a triangle then averages under 4 pixels across: edges would only darken the fill).
pub const EDGE_LIMIT: usize = 20_000;
/// Largest path data of one view's fills, bytes; a view above it is drawn as a raster.
pub const VIEW_PATH_BUDGET: usize = 1_000_000;
/// Legend entries shown; more are summarised in the last slot.
const LEGEND_MAX: usize = 20;
/// Font stack: the PNG renderer has DejaVu Sans built in, browsers fall back.
const FONT: &str = "DejaVu Sans, Verdana, Arial, sans-serif";
/// Template qualities of the quadtree cells (thesis Fig. 3.2), marked on the histogram.
pub(crate) const TEMPLATE_QUALITIES: [(f64, &str); 3] =
    [(0.6928, "0.6928"), (0.8660, "0.8660"), (0.9897, "0.9897")];
/// Average glyph advance of DejaVu Sans relative to the font size, for truncation.
const CHAR_EM: f64 = 0.62;

/// Escapes text for XML content and attribute values. Characters XML 1.0 cannot carry
/// become U+FFFD; tabs and line breaks become spaces (SVG text is one line).
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(' '),
            c if (c as u32) < 0x20 || c == '\u{fffe}' || c == '\u{ffff}' => out.push('\u{fffd}'),
            c => out.push(c),
        }
    }
    out
}

/// `s` cut to at most `max` characters, with an ellipsis when cut.
pub(crate) fn truncate(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        return s.to_string();
    }
    let mut t: String = s.chars().take(max.saturating_sub(1)).collect();
    t.push('…');
    t
}

/// Characters of text at `size` that fit in `width` pixels (estimate).
fn chars_in(width: f64, size: f64) -> usize {
    (width / (size * CHAR_EM)).floor().max(1.0) as usize
}

/// A pixel position: integers bare, otherwise one decimal.
fn px(v: f64) -> String {
    let r = (v * 10.0).round() / 10.0;
    if r == r.trunc() {
        format!("{}", r as i64)
    } else {
        format!("{r:.1}")
    }
}

/// An integer with its digits in groups of three, separated by spaces (SI style).
pub(crate) fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

/// Text style of one `<text>` element.
struct Style {
    size: f64,
    anchor: &'static str,
    bold: bool,
    fill: &'static str,
}

const BODY: Style = Style {
    size: 12.0,
    anchor: "start",
    bold: false,
    fill: "#222",
};

fn text(out: &mut String, x: f64, y: f64, style: &Style, content: &str) {
    let _ = write!(out, "<text x=\"{}\" y=\"{}\"", px(x), px(y));
    if style.size != 12.0 {
        let _ = write!(out, " font-size=\"{}\"", px(style.size));
    }
    if style.anchor != "start" {
        let _ = write!(out, " text-anchor=\"{}\"", style.anchor);
    }
    if style.bold {
        out.push_str(" font-weight=\"bold\"");
    }
    if style.fill != "#222" {
        let _ = write!(out, " fill=\"{}\"", style.fill);
    }
    let _ = writeln!(out, ">{}</text>", escape(content));
}

/// Which colouring a mesh view shows.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Groups,
    Quality,
}

/// Draws one mesh view with its top-left corner at `(x, y)`. `edges` is the shared path
/// data of the triangle edges, when they are drawn. Appends to `notes` what was simplified.
fn view(
    out: &mut String,
    scene: &Scene<'_>,
    kind: Kind,
    (x, y): (f64, f64),
    edges: Option<&str>,
    notes: &mut Vec<String>,
) -> Result<(), ReportError> {
    let side = f64::from(VIEW_PX);
    let _ = writeln!(
        out,
        "<rect x=\"{}\" y=\"{}\" width=\"{VIEW_PX}\" height=\"{VIEW_PX}\" fill=\"#fff\" stroke=\"#bbb\"/>",
        px(x),
        px(y)
    );
    let _ = writeln!(
        out,
        "<g transform=\"translate({} {}) scale({})\">",
        px(x),
        px(y),
        1.0 / f64::from(UNITS_PER_PX)
    );
    let (class, colours): (&[u32], Vec<Rgb>) = match kind {
        Kind::Groups => (
            &scene.group_class,
            scene.legend.iter().map(|e| e.colour).collect(),
        ),
        Kind::Quality => (&scene.quality_class, (0..BINS).map(bin_colour).collect()),
    };
    // Triangles bucketed by class (counting sort: stable, so deterministic).
    let mut start = vec![0usize; colours.len() + 1];
    for &c in class {
        if let Some(s) = start.get_mut(c as usize + 1) {
            *s += 1;
        }
    }
    for i in 1..start.len() {
        start[i] += start[i - 1];
    }
    let mut order = vec![0u32; class.len()];
    let mut fill = start.clone();
    for (t, &c) in class.iter().enumerate() {
        if let Some(f) = fill.get_mut(c as usize) {
            if let Some(o) = order.get_mut(*f) {
                *o = t as u32;
            }
            *f += 1;
        }
    }
    let mut fills = String::new();
    let mut keys = Vec::new();
    let mut d = String::new();
    let mut over_budget = false;
    for (c, colour) in colours.iter().enumerate() {
        d.clear();
        let members = order[start[c]..start[c + 1]].iter();
        paths::region(
            members.map(|&t| scene.triangle(t as usize)),
            &mut keys,
            &mut d,
        );
        if d.is_empty() {
            continue;
        }
        // The stroke in the fill colour covers the anti-aliasing seam between regions.
        let _ = writeln!(
            fills,
            "<path fill=\"{c}\" stroke=\"{c}\" stroke-width=\"4\" stroke-linejoin=\"round\" d=\"{d}\"/>",
            c = colour.hex()
        );
        if fills.len() > VIEW_PATH_BUDGET {
            over_budget = true;
            break;
        }
    }
    drop(keys);
    if over_budget {
        let png = paths::raster(scene.triangles(), class, &colours, VIEW_PX)
            .ok_or_else(|| ReportError::Render("cannot encode the raster view".into()))?;
        let _ = writeln!(
            out,
            "<image width=\"{u}\" height=\"{u}\" preserveAspectRatio=\"none\" image-rendering=\"optimizeSpeed\" href=\"data:image/png;base64,{}\"/>",
            paths::base64(&png),
            u = VIEW_PX as i32 * UNITS_PER_PX
        );
        let what = match kind {
            Kind::Groups => {
                "Group view drawn as a 560 × 560 raster (lowest legend entry per pixel)"
            }
            Kind::Quality => "Quality view drawn as a 560 × 560 raster (worst Q per pixel)",
        };
        notes.push(format!(
            "{what}: its outlines would exceed {} bytes.",
            grouped(VIEW_PATH_BUDGET as u64)
        ));
    } else {
        out.push_str(&fills);
    }
    // The edges are the same in both views (same local coordinates): the group view
    // defines them, the quality view reuses them.
    match (edges, kind) {
        (Some(e), Kind::Groups) => {
            let _ = writeln!(
                out,
                "<path id=\"edges\" fill=\"none\" stroke=\"#222\" stroke-opacity=\"0.75\" stroke-width=\"5\" stroke-linejoin=\"round\" d=\"{e}\"/>"
            );
        }
        (Some(_), Kind::Quality) => out.push_str("<use href=\"#edges\"/>\n"),
        (None, _) => {}
    }
    if kind == Kind::Groups && scene.line_count() > 0 {
        let mut c = String::new();
        paths::strokes(scene.lines(), &mut c);
        let _ = writeln!(
            out,
            "<path fill=\"none\" stroke=\"#000\" stroke-width=\"18\" stroke-linecap=\"round\" stroke-linejoin=\"round\" d=\"{c}\"/>"
        );
    }
    out.push_str("</g>\n");
    if scene.triangle_count() == 0 {
        let style = Style {
            size: 18.0,
            anchor: "middle",
            bold: false,
            fill: "#777",
        };
        text(out, x + side / 2.0, y + side / 2.0, &style, "no triangles");
    }
    Ok(())
}

/// The legend of the group view below `(x, y)`; returns its height.
fn legend(out: &mut String, scene: &Scene<'_>, (x, y): (f64, f64)) -> f64 {
    let col_w = f64::from(VIEW_PX) / 2.0;
    let row_h = 20.0;
    let n = scene.legend.len();
    let shown = if n > LEGEND_MAX { LEGEND_MAX - 1 } else { n };
    let slot = |i: usize| (x + col_w * (i % 2) as f64, y + row_h * (i / 2) as f64);
    for (i, e) in scene.legend.iter().take(shown).enumerate() {
        let (sx, sy) = slot(i);
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"14\" height=\"14\" fill=\"{}\" stroke=\"#555\" stroke-width=\"0.5\"/>",
            px(sx),
            px(sy),
            e.colour.hex()
        );
        let count = format!(" ({})", grouped(e.triangles as u64));
        let room = chars_in(col_w - 28.0, BODY.size).saturating_sub(count.chars().count());
        let label = format!("{}{count}", truncate(&e.name, room.max(4)));
        text(out, sx + 20.0, sy + 11.5, &BODY, &label);
    }
    if shown < n {
        let (sx, sy) = slot(shown);
        let rest: usize = scene.legend[shown..].iter().map(|e| e.triangles).sum();
        let label = format!(
            "… {} more ({} triangles; colours repeat every 8)",
            n - shown,
            grouped(rest as u64)
        );
        text(
            out,
            sx,
            sy + 11.5,
            &BODY,
            &truncate(&label, chars_in(col_w, BODY.size)),
        );
    }
    if n == 0 {
        text(out, x, y + 11.5, &BODY, "no triangles, no legend");
        return row_h;
    }
    let slots = if shown < n { shown + 1 } else { shown };
    row_h * slots.div_ceil(2) as f64
}

/// The quality colour bar below `(x, y)`; returns its height.
fn colour_bar(out: &mut String, (x, y): (f64, f64)) -> f64 {
    let left = x + 40.0;
    let w = 480.0 / BINS as f64;
    let label = Style {
        size: 13.0,
        anchor: "start",
        bold: true,
        fill: "#222",
    };
    text(out, x + 10.0, y + 13.0, &label, "Q");
    for b in 0..BINS {
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"16\" fill=\"{}\"/>",
            px(left + w * b as f64),
            px(y),
            px(w),
            bin_colour(b).hex()
        );
    }
    let _ = writeln!(
        out,
        "<rect x=\"{}\" y=\"{}\" width=\"480\" height=\"16\" fill=\"none\" stroke=\"#555\" stroke-width=\"0.5\"/>",
        px(left),
        px(y)
    );
    let tick = Style {
        size: 11.0,
        anchor: "middle",
        bold: false,
        fill: "#222",
    };
    for k in 0..=5 {
        let tx = left + 96.0 * f64::from(k);
        let _ = writeln!(
            out,
            "<path d=\"M{} {}v4\" stroke=\"#555\"/>",
            px(tx),
            px(y + 16.0)
        );
        text(
            out,
            tx,
            y + 32.0,
            &tick,
            &format!("{:.1}", f64::from(k) / 5.0),
        );
    }
    40.0
}

/// A "nice" tick step (1, 2 or 5 × 10^k) giving at most five steps up to `max`, and the
/// axis top it gives.
fn ticks(max: u64) -> (u64, u64) {
    let max = max.max(1);
    let mut mag: u64 = 1;
    loop {
        for m in [1u64, 2, 5] {
            let step = m.saturating_mul(mag);
            if max.div_ceil(step) <= 5 {
                return (step, max.div_ceil(step).saturating_mul(step));
            }
        }
        mag = mag.saturating_mul(10);
    }
}

/// The quality histogram in the box at `(x, y)` of width `w`; returns its height.
fn histogram(out: &mut String, counts: &[u64; BINS], (x, y): (f64, f64), w: f64) -> f64 {
    let h = 320.0;
    let _ = writeln!(
        out,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#fff\" stroke=\"#bbb\"/>",
        px(x),
        px(y),
        px(w),
        px(h)
    );
    let head = Style {
        size: 15.0,
        anchor: "start",
        bold: true,
        fill: "#222",
    };
    text(out, x + 10.0, y + 20.0, &head, "Quality histogram");
    let small = Style {
        size: 11.0,
        anchor: "start",
        bold: false,
        fill: "#555",
    };
    text(
        out,
        x + 10.0,
        y + 36.0,
        &small,
        "20 bins of 0.05; dashed: quadtree template qualities (thesis Fig. 3.2)",
    );
    let (left, right) = (x + 70.0, x + w - 20.0);
    let (top, bottom) = (y + 62.0, y + h - 42.0);
    let pw = right - left;
    let total: u64 = counts.iter().sum();
    let max = counts.iter().copied().max().unwrap_or(0);
    let (step, axis_top) = ticks(max);
    let yof = |c: u64| bottom - (bottom - top) * (c as f64 / axis_top as f64);
    let tick = Style {
        size: 11.0,
        anchor: "end",
        bold: false,
        fill: "#222",
    };
    for k in 0..=axis_top / step {
        let c = k * step;
        let ty = yof(c);
        let _ = writeln!(
            out,
            "<path d=\"M{} {}H{}\" stroke=\"#e4e4e4\"/>",
            px(left),
            px(ty),
            px(right)
        );
        text(out, left - 6.0, ty + 4.0, &tick, &grouped(c));
    }
    let bw = pw / BINS as f64;
    for (b, &n) in counts.iter().enumerate() {
        if n == 0 {
            continue;
        }
        // A non-empty bin is at least 2 pixels tall, so a few bad triangles among many
        // still show; short bars carry their count.
        let top_y = yof(n).min(bottom - 2.0);
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" stroke=\"#333\" stroke-width=\"0.5\"><title>Q {:.2}–{:.2}: {} triangles</title></rect>",
            px(left + bw * b as f64 + 1.0),
            px(top_y),
            px(bw - 2.0),
            px(bottom - top_y),
            bin_colour(b).hex(),
            b as f64 / BINS as f64,
            (b + 1) as f64 / BINS as f64,
            grouped(n)
        );
        if bottom - top_y < 12.0 && n < 1000 {
            let label = Style {
                size: 9.0,
                anchor: "middle",
                bold: false,
                fill: "#222",
            };
            text(
                out,
                left + bw * (b as f64 + 0.5),
                top_y - 3.0,
                &label,
                &n.to_string(),
            );
        }
    }
    let _ = writeln!(
        out,
        "<path d=\"M{l} {t}V{b}H{r}\" fill=\"none\" stroke=\"#333\"/>",
        l = px(left),
        t = px(top),
        b = px(bottom),
        r = px(right)
    );
    let xt = Style {
        size: 11.0,
        anchor: "middle",
        bold: false,
        fill: "#222",
    };
    for k in 0..=10 {
        let tx = left + pw * f64::from(k) / 10.0;
        let _ = writeln!(
            out,
            "<path d=\"M{} {}v4\" stroke=\"#333\"/>",
            px(tx),
            px(bottom)
        );
        text(
            out,
            tx,
            bottom + 16.0,
            &xt,
            &format!("{:.1}", f64::from(k) / 10.0),
        );
    }
    text(out, left + pw / 2.0, bottom + 34.0, &xt, "Q");
    let _ = writeln!(
        out,
        "<text transform=\"translate({} {}) rotate(-90)\" font-size=\"11\" text-anchor=\"middle\">triangles</text>",
        px(x + 16.0),
        px((top + bottom) / 2.0)
    );
    let mark = Style {
        size: 10.0,
        anchor: "middle",
        bold: false,
        fill: "#222",
    };
    for (q, label) in TEMPLATE_QUALITIES {
        let mx = left + pw * q;
        let _ = writeln!(
            out,
            "<path d=\"M{} {}V{}\" stroke=\"#000\" stroke-width=\"1\" stroke-dasharray=\"4 3\"/>",
            px(mx),
            px(top - 4.0),
            px(bottom)
        );
        text(out, mx, top - 7.0, &mark, label);
    }
    if total == 0 {
        let style = Style {
            size: 14.0,
            anchor: "middle",
            bold: false,
            fill: "#777",
        };
        text(
            out,
            left + pw / 2.0,
            (top + bottom) / 2.0,
            &style,
            "no triangles",
        );
    }
    h
}

/// The statistics table at `(x, y)` of width `w`; returns its height.
fn table(out: &mut String, rows: &[(String, String)], (x, y): (f64, f64), w: f64) -> f64 {
    let head = Style {
        size: 15.0,
        anchor: "start",
        bold: true,
        fill: "#222",
    };
    text(out, x + 10.0, y + 20.0, &head, "Statistics");
    let row_h = 20.0;
    let top = y + 32.0;
    let key_w = (w * 0.4).round();
    let (key_chars, value_chars) = (
        chars_in(key_w - 16.0, BODY.size),
        chars_in(w - key_w - 16.0, BODY.size),
    );
    if rows.is_empty() {
        text(out, x + 10.0, top + 14.0, &BODY, "(none given)");
        return 32.0 + row_h;
    }
    for (i, (k, v)) in rows.iter().enumerate() {
        let ry = top + row_h * i as f64;
        if i % 2 == 0 {
            let _ = writeln!(
                out,
                "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#f1f1f1\"/>",
                px(x),
                px(ry),
                px(w),
                px(row_h)
            );
        }
        text(out, x + 8.0, ry + 14.0, &BODY, &truncate(k, key_chars));
        text(
            out,
            x + key_w + 8.0,
            ry + 14.0,
            &BODY,
            &truncate(v, value_chars),
        );
    }
    32.0 + row_h * rows.len() as f64
}

/// The whole report as an SVG document; the statistics table only if `with_table`.
pub(crate) fn document(input: &ReportInput<'_>, with_table: bool) -> Result<String, ReportError> {
    let units = f64::from(VIEW_PX) * f64::from(UNITS_PER_PX);
    let scene = Scene::new(input.mesh, units, VIEW_MARGIN_PX * f64::from(UNITS_PER_PX))?;
    let nt = scene.triangle_count();
    let mut notes: Vec<String> = Vec::new();
    let edges = if nt <= EDGE_LIMIT {
        let mut e = String::new();
        paths::strokes(
            scene
                .triangles()
                .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]]),
            &mut e,
        );
        Some(e)
    } else {
        notes.push(format!(
            "Triangle edges omitted: {} triangles, more than {}.",
            grouped(nt as u64),
            grouped(EDGE_LIMIT as u64)
        ));
        None
    };
    // Views first (they may add notes), then the header above them.
    let mut body = String::new();
    let mut views = String::new();
    let mut view_notes = Vec::new();
    let header_h_without_notes = 70.0;
    // The header's height depends on the notes, which the views produce: draw the views
    // into a group shifted afterwards.
    let view_top = 24.0;
    view(
        &mut views,
        &scene,
        Kind::Groups,
        (LEFT_X, view_top),
        edges.as_deref(),
        &mut view_notes,
    )?;
    view(
        &mut views,
        &scene,
        Kind::Quality,
        (RIGHT_X, view_top),
        edges.as_deref(),
        &mut view_notes,
    )?;
    notes.extend(view_notes);
    let head = Style {
        size: 15.0,
        anchor: "start",
        bold: true,
        fill: "#222",
    };
    text(&mut views, LEFT_X, 16.0, &head, "Mesh by physical group");
    text(
        &mut views,
        RIGHT_X,
        16.0,
        &head,
        "Mesh by quality Q = 4√3 A / (h₁² + h₂² + h₃²)",
    );
    let below = view_top + f64::from(VIEW_PX) + 16.0;
    let lh = legend(&mut views, &scene, (LEFT_X, below));
    let ch = colour_bar(&mut views, (RIGHT_X, below));
    let views_h = below + lh.max(ch);

    let notes_top = header_h_without_notes;
    let panel_top = notes_top + 18.0 * notes.len() as f64 + 10.0;
    let lower_top = panel_top + views_h + 20.0;
    let (hist_w, table_h) = if with_table {
        let th = table(
            &mut body,
            &input.table,
            (RIGHT_X, lower_top),
            f64::from(VIEW_PX),
        );
        (f64::from(VIEW_PX), th)
    } else {
        (f64::from(WIDTH) - 2.0 * LEFT_X, 0.0)
    };
    let hh = histogram(&mut body, &scene.histogram, (LEFT_X, lower_top), hist_w);
    let height = (lower_top + hh.max(table_h) + 20.0).ceil() as u32;

    let mut out = String::with_capacity(views.len() + body.len() + 4096);
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{height}\" viewBox=\"0 0 {WIDTH} {height}\" font-family=\"{FONT}\" font-size=\"12\" fill=\"#222\">"
    );
    let _ = writeln!(out, "<title>{}</title>", escape(&input.title));
    let _ = writeln!(
        out,
        "<rect width=\"{WIDTH}\" height=\"{height}\" fill=\"#fff\"/>"
    );
    let title = Style {
        size: 22.0,
        anchor: "start",
        bold: true,
        fill: "#222",
    };
    text(
        &mut out,
        LEFT_X,
        34.0,
        &title,
        &truncate(&input.title, chars_in(f64::from(WIDTH) - 40.0, 22.0)),
    );
    let summary = format!(
        "{} triangles · {} nodes · {} line elements · {} legend entries",
        grouped(nt as u64),
        grouped(scene.node_count as u64),
        grouped(scene.line_count() as u64),
        grouped(scene.legend.len() as u64)
    );
    text(&mut out, LEFT_X, 56.0, &BODY, &summary);
    let note = Style {
        size: 12.0,
        anchor: "start",
        bold: false,
        fill: "#8a3b00",
    };
    for (i, n) in notes.iter().enumerate() {
        text(
            &mut out,
            LEFT_X,
            notes_top + 6.0 + 18.0 * i as f64,
            &note,
            n,
        );
    }
    let _ = writeln!(out, "<g transform=\"translate(0 {})\">", px(panel_top));
    out.push_str(&views);
    out.push_str("</g>\n");
    out.push_str(&body);
    out.push_str("</svg>\n");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_makes_any_string_safe_xml() {
        assert_eq!(
            escape("a<b & \"c\" 'd'>"),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;"
        );
        assert_eq!(escape("x\u{1}y\nz"), "x\u{fffd}y z");
        let doc = format!("<t a=\"{0}\">{0}</t>", escape("\u{0}<&>\"'\u{ffff}é"));
        assert!(roxmltree::Document::parse(&doc).is_ok(), "{doc}");
    }

    #[test]
    fn truncate_counts_characters() {
        assert_eq!(truncate("kupfer", 6), "kupfer");
        assert_eq!(truncate("kupferplatte", 6), "kupfe…");
        assert_eq!(truncate("äöüäöü", 3), "äö…");
    }

    #[test]
    fn grouping_and_ticks() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(1000), "1 000");
        assert_eq!(grouped(1_234_567), "1 234 567");
        assert_eq!(ticks(0), (1, 1));
        assert_eq!(ticks(7), (2, 8));
        assert_eq!(ticks(10), (2, 10));
        assert_eq!(ticks(1234), (500, 1500));
        assert!(ticks(u64::MAX).1 >= u64::MAX / 2);
    }

    #[test]
    fn px_prints_integers_bare() {
        assert_eq!(px(12.0), "12");
        assert_eq!(px(12.25), "12.3");
        assert_eq!(px(-0.04), "0");
    }
}
