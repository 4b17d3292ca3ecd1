//! Line elements: the chain of nodes along each kept model edge, in parameter order, read
//! from the edge pieces of the leaves.

use super::*;

/// Consecutive node pairs `(edge, a, b)` along every kept edge (special node indices), in
/// edge order then parameter order.
pub(crate) fn edge_chains(tree: &Tree, tags: &Tags) -> Vec<(u32, u32, u32)> {
    let mut anchors: Vec<(u32, f64, u32)> = Vec::new();
    for &c in &tree.leaf_order {
        if let Some(ct) = &tree.cells[c as usize].content {
            for pc in &ct.pieces {
                if tags.edge_tag[pc.edge as usize] != 0 {
                    anchors.push((pc.edge, pc.ta, pc.a));
                    anchors.push((pc.edge, pc.tb, pc.b));
                }
            }
        }
    }
    anchors.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then(x.2.cmp(&y.2)));
    anchors.dedup_by(|x, y| x.0 == y.0 && x.2 == y.2 && x.1 == y.1);
    anchors
        .windows(2)
        .filter(|w| w[0].0 == w[1].0 && w[0].2 != w[1].2)
        .map(|w| (w[0].0, w[0].2, w[1].2))
        .collect()
}
