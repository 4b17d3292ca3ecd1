//! The size of the mesh from the partition alone (`qdconvert inspect`).

use super::*;

/// Triangles, nodes and line elements predicted from the partition alone (see
/// [`crate::engine::Prediction`] for what is exact and what is estimated).
pub(crate) fn predict_counts(model: &Model, tree: &Tree, exterior: bool) -> (usize, usize, usize) {
    let tags = Tags::new(model, exterior);
    let per_leaf: Vec<(u64, u64)> = tree
        .leaf_order
        .par_iter()
        .map(|&c| {
            let cell = &tree.cells[c as usize];
            if cell.empty {
                if tags.surface(cell.label) == 0 {
                    return (0, 0);
                }
                let b = plan_block(tree, c);
                return (b.tris, (b.n as u64).pow(2) + b.extras.len() as u64);
            }
            let mut perim = Vec::new();
            tree.perimeter(c, &mut perim);
            let chords = tree.chords(c);
            let interior = tree.interior_nodes(c);
            let bb = tree.cell_box(c);
            let held = perim
                .iter()
                .filter(|(_, p)| {
                    (p.x < bb.max.x || bb.max.x == 1.0) && (p.y < bb.max.y || bb.max.y == 1.0)
                })
                .count() as u64
                + interior.len() as u64;
            let n = perim.len() as u64;
            if chords.is_empty() && interior.is_empty() {
                if tags.surface(cell.label) == 0 {
                    return (0, 0);
                }
                return match template_ring(tree, c, &perim) {
                    Some(_) if n >= 6 => (template_count((n - 4) as u32) as u64, held + 1),
                    Some(_) => (template_count((n - 4) as u32) as u64, held),
                    None => (n - 2, held),
                };
            }
            if interior.is_empty() {
                if let Ok(Some(regions)) = chord_regions(tree, c, &perim, &chords, cell.label) {
                    let kept: u64 = regions
                        .iter()
                        .filter(|(_, l)| tags.surface(*l) != 0)
                        .map(|(r, _)| r.len() as u64 - 2)
                        .sum();
                    return (kept, if kept > 0 { held } else { 0 });
                }
            }
            // sample the cell: the kept share of a 4×4 grid of points
            let total = n + 2 * interior.len() as u64 - 2;
            let mut kept = 0u64;
            for a in 0..4 {
                for b in 0..4 {
                    let q = P2::new(
                        bb.min.x + (a as f64 + 0.5) * 0.25 * (bb.max.x - bb.min.x),
                        bb.min.y + (b as f64 + 0.5) * 0.25 * (bb.max.y - bb.min.y),
                    );
                    let l = if chords.is_empty() {
                        Some(cell.label)
                    } else {
                        tree.locate(&chords, q, 0.0)
                    };
                    if l.is_some_and(|l| tags.surface(l) != 0) {
                        kept += 1;
                    }
                }
            }
            ((total * kept + 8) / 16, if kept > 0 { held } else { 0 })
        })
        .collect();
    let triangles: u64 = per_leaf.iter().map(|e| e.0).sum();
    let nodes: u64 = per_leaf.iter().map(|e| e.1).sum();
    let lines = edge_chains(tree, &tags).len();
    (triangles as usize, nodes as usize, lines)
}
