//! Area check: each surface's triangles tile exactly the polygon of its boundary chords.

use super::{CheckReport, CurveLines};
use crate::model::Model;
use qdconvert_exporters::Mesh;
use std::collections::BTreeMap;

/// Each surface's triangle area equals the area of the polygon its boundary curves' line
/// elements make (relative 1e-9 plus the rounding of both sums), except for a meshed
/// exterior without an air box. Records each surface's area in `report`.
pub fn check_areas(
    model: &Model,
    mesh: &Mesh,
    by_curve: &CurveLines,
    report: &mut CheckReport,
) -> Result<(), String> {
    // Both sums carry rounding of about one unit per term of their magnitude; the sums of
    // magnitudes bound it (a sliver far from the origin has terms far larger than its area).
    let mut magnitude: BTreeMap<u32, f64> = BTreeMap::new();
    for (t, &s) in mesh.triangles.iter().zip(&mesh.triangle_surface) {
        let [a, b, c] = t.map(|v| mesh.nodes[v as usize]);
        let (x, y) = ((b[0] - a[0]) * (c[1] - a[1]), (b[1] - a[1]) * (c[0] - a[0]));
        *report.surface_area.entry(s).or_default() += 0.5 * (x - y);
        *magnitude.entry(s).or_default() += 0.5 * (x.abs() + y.abs());
    }
    for s in &mesh.surfaces {
        let mut poly_area = 0.0;
        let mut poly_magnitude = 0.0;
        // a node of the surface's own boundary as the origin keeps the terms small
        let o = s
            .boundary
            .first()
            .and_then(|b| by_curve.get(&(b.unsigned_abs() as u32)))
            .and_then(|ls| ls.first())
            .map_or(mesh.nodes[0], |l| mesh.nodes[l[0] as usize]);
        for &b in &s.boundary {
            let ls = &by_curve[&(b.unsigned_abs() as u32)];
            for l in ls {
                let (p, q) = if b > 0 { (l[0], l[1]) } else { (l[1], l[0]) };
                let (p, q) = (mesh.nodes[p as usize], mesh.nodes[q as usize]);
                let (x, y) = ((p[0] - o[0]) * (q[1] - o[1]), (p[1] - o[1]) * (q[0] - o[0]));
                poly_area += 0.5 * (x - y);
                poly_magnitude += 0.5 * (x.abs() + y.abs());
            }
        }
        let area = report.surface_area.get(&s.tag).copied().unwrap_or(0.0);
        let rounding =
            8.0 * f64::EPSILON * (poly_magnitude + magnitude.get(&s.tag).copied().unwrap_or(0.0));
        let kept_faces = model.faces.iter().filter(|f| !f.attrs.remove).count() as u32;
        let has_box = mesh
            .physical_groups
            .iter()
            .any(|g| g.dim == 1 && g.name == "exterior_boundary");
        let is_exterior_without_box = s.tag > kept_faces && !has_box;
        if !is_exterior_without_box
            && (area - poly_area).abs() > 1e-9 * area.abs().max(poly_area.abs()) + rounding
        {
            return Err(format!(
                "surface {}: triangle area {area} differs from its chord polygon area {poly_area}",
                s.tag
            ));
        }
    }
    Ok(())
}
