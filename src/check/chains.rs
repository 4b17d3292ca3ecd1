//! Chain check: each curve's line elements run as one chain from its start to its end.

use super::CurveLines;
use qdconvert_exporters::Mesh;
use std::collections::HashMap;

/// The line elements of every curve form one chain from the curve's start point to its end
/// point. Returns them by curve for the later checks.
pub fn check_chains(mesh: &Mesh) -> Result<CurveLines, String> {
    let mut by_curve: CurveLines = HashMap::new();
    for (l, &c) in mesh.lines.iter().zip(&mesh.line_curve) {
        by_curve.entry(c).or_default().push(*l);
    }
    let point_node: HashMap<u32, u32> = mesh.points.iter().map(|p| (p.tag, p.node)).collect();
    for c in &mesh.curves {
        let Some(ls) = by_curve.get(&c.tag) else {
            return Err(format!("curve {} has no line elements", c.tag));
        };
        if ls[0][0] != point_node[&c.start] || ls[ls.len() - 1][1] != point_node[&c.end] {
            return Err(format!(
                "curve {}'s line chain does not run from its start to its end point",
                c.tag
            ));
        }
        for w in ls.windows(2) {
            if w[0][1] != w[1][0] {
                return Err(format!(
                    "curve {}'s line elements are not a chain at {:?} {:?}",
                    c.tag, w[0], w[1]
                ));
            }
        }
    }
    Ok(by_curve)
}
