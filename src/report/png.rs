//! PNG: the report's SVG rendered in-process by resvg, one pixel per SVG pixel.
//!
//! Text is set in DejaVu Sans, built into the program (crate `dejavu`), so the picture
//! does not depend on the fonts installed and is the same on every machine. The renderer
//! gets no file system access: the SVG is self-contained (its only image is a `data:` URL).

use std::sync::{Arc, OnceLock};

use resvg::tiny_skia;
use resvg::usvg;

use super::ReportError;

/// The font database: DejaVu Sans regular and bold, also answering for `sans-serif`.
fn fonts() -> Arc<usvg::fontdb::Database> {
    static FONTS: OnceLock<Arc<usvg::fontdb::Database>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = usvg::fontdb::Database::new();
            db.load_font_data(dejavu::sans::regular().to_vec());
            db.load_font_data(dejavu::sans::bold().to_vec());
            db.set_sans_serif_family("DejaVu Sans");
            Arc::new(db)
        })
        .clone()
}

/// Renders an SVG document written by [`super::svg::document`] to PNG bytes.
pub(crate) fn render(svg: &str) -> Result<Vec<u8>, ReportError> {
    let internal = |what: &str, e: String| ReportError::Render(format!("{what}: {e}"));
    let mut opt = usvg::Options {
        font_family: "DejaVu Sans".to_string(),
        fontdb: fonts(),
        ..usvg::Options::default()
    };
    // Never read files named in the document.
    opt.image_href_resolver.resolve_string = Box::new(|_, _| None);
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| internal("SVG", e.to_string()))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or_else(|| {
        internal(
            "pixmap",
            format!("cannot allocate {} × {}", size.width(), size.height()),
        )
    })?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::identity(),
        &mut pixmap.as_mut(),
    );
    pixmap
        .encode_png()
        .map_err(|e| internal("PNG encoder", e.to_string()))
}
