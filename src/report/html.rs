//! HTML: one self-contained page, the pictures as inline SVG and the statistics as an
//! HTML table. No scripts, no external style sheets, fonts or images.

use std::fmt::Write as _;

use super::svg::escape;
use super::{ReportError, ReportInput};

/// The page's style sheet.
const STYLE: &str =
    "body{font-family:\"DejaVu Sans\",Verdana,Arial,sans-serif;color:#222;margin:16px}\
svg{max-width:100%;height:auto;display:block}\
h2{font-size:15px;margin:20px 0 8px 20px}\
table{border-collapse:collapse;margin-left:20px;font-size:13px}\
th,td{text-align:left;padding:3px 14px 3px 8px;vertical-align:top}\
th{border-bottom:1px solid #999}\
tbody tr:nth-child(odd){background:#f1f1f1}\
td:last-child{font-variant-numeric:tabular-nums;white-space:pre-wrap}";

/// The report as an HTML page.
pub(crate) fn document(input: &ReportInput<'_>) -> Result<String, ReportError> {
    let svg = super::svg::document(input, false)?;
    let mut out = String::with_capacity(svg.len() + 4096);
    out.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    out.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(out, "<title>{}</title>", escape(&input.title));
    let _ = writeln!(out, "<style>{STYLE}</style>\n</head>\n<body>");
    out.push_str(&svg);
    out.push_str("<h2>Statistics</h2>\n<table>\n<thead><tr><th>quantity</th><th>value</th></tr></thead>\n<tbody>\n");
    for (k, v) in &input.table {
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td></tr>",
            escape(k),
            escape_keep_lines(v)
        );
    }
    if input.table.is_empty() {
        out.push_str("<tr><td colspan=\"2\">(none given)</td></tr>\n");
    }
    out.push_str("</tbody>\n</table>\n</body>\n</html>\n");
    Ok(out)
}

/// Like [`escape`], but line breaks stay (the value cell keeps them visible).
fn escape_keep_lines(s: &str) -> String {
    s.split('\n').map(escape).collect::<Vec<_>>().join("\n")
}
