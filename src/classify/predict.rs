//! The size of the mesh from the partition alone (`qdconvert inspect`).

use super::*;

/// Upper bounds on the triangles and nodes [`predict_counts`] can find, from the leaf and
/// node counts alone (no perimeter is read), so that a budget far above them needs no
/// prediction.
///
/// Why they hold: a leaf with `n` perimeter nodes and `i` interior nodes gets `n + 2i − 2`
/// triangles or fewer (a template at most 8, the convex regions `n − 2`, the constrained
/// triangulation `n + 2i − 2`). Its perimeter holds at most its four corners and four side
/// midpoints besides special nodes, and a special node lies on the perimeters of at most
/// the four leaves around a lattice node (merged ones too) or inside one leaf: so the sum
/// of `n + 2i` over the leaves is at most `8 L + 4 S` for `L` leaves (the implicit leaves
/// of uniform blocks counted) and `S` special nodes; the bounds below take twice the
/// special nodes' share. A leaf holds (counts as its own) at most one corner, two side
/// midpoints, a centre and the special nodes on its lower and left sides and inside it.
pub(crate) fn upper_counts(tree: &Tree) -> (u64, u64) {
    let leaves: u64 = tree
        .leaf_order
        .iter()
        .map(|&c| {
            let cell = &tree.cells[c as usize];
            1u64.checked_shl(2 * u32::from(cell.target - cell.depth))
                .unwrap_or(u64::MAX)
        })
        .fold(0u64, u64::saturating_add);
    let specials = tree.nodes.len() as u64;
    (
        leaves
            .saturating_mul(8)
            .saturating_add(specials.saturating_mul(8)),
        leaves
            .saturating_mul(5)
            .saturating_add(specials.saturating_mul(4)),
    )
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Mcp, ModelBuilder};
    use crate::quadtree::{MergeOptions, PartitionOptions};

    /// Circles of several radii, some a hair from grid lines, in a square: boundary leaves,
    /// merged lattice nodes, uniform blocks and interior vertices all occur.
    fn model() -> Model {
        let mut b = ModelBuilder::new();
        let (outer, _) = b.polygon(&[
            P2::new(0., 0.),
            P2::new(4., 0.),
            P2::new(4., 4.),
            P2::new(0., 4.),
        ]);
        let mut holes = Vec::new();
        for (k, r) in [0.3, 0.25001, 0.5, 0.1249999].into_iter().enumerate() {
            let c = P2::new(0.9 + k as f64 * 0.8, 1.0 + 0.5 * k as f64);
            holes.push(b.circle(c, r));
        }
        let (tri, _) = b.polygon(&[P2::new(0.3, 3.2), P2::new(3.7, 3.3), P2::new(0.31, 3.6)]);
        holes.push(tri.clone());
        b.face(outer, holes);
        b.face(tri, vec![]);
        b.build().unwrap()
    }

    #[test]
    fn the_upper_bounds_hold_the_prediction() {
        let model = model();
        for depth in [3u8, 5, 7] {
            for merge in [MergeOptions::default(), MergeOptions::off()] {
                let opts = PartitionOptions {
                    default_face_mcp: Some(Mcp::Depth(depth)),
                    merge,
                    ..Default::default()
                };
                for exterior in [false, true] {
                    let tree = Tree::build(&model, &opts, exterior).unwrap();
                    let (t, n, _) = predict_counts(&model, &tree, exterior);
                    let (tu, nu) = upper_counts(&tree);
                    assert!(t as u64 <= tu, "depth {depth}: {t} triangles, bound {tu}");
                    assert!(n as u64 <= nu, "depth {depth}: {n} nodes, bound {nu}");
                    // the bounds are meant to be loose, not useless
                    assert!(tu <= 16 * (t as u64).max(100), "{tu} against {t}");
                }
            }
        }
    }
}
