//! A static bounding-box tree (sort-tile-recursive packing) for the healing builder's
//! neighbourhood queries: endpoints near endpoints, vertices near curves, curve pieces near
//! curve pieces, faces around a point.
//!
//! Built once in O(n log n); a query visits O(log n + k) nodes for k hits. Results come back
//! sorted by item id so that callers stay deterministic whatever the packing.

use qdconvert_geom::{BBox, P2};
use rayon::prelude::*;

/// Children per node.
const FAN: usize = 16;

/// A packed tree over boxes, each with a caller's id.
#[derive(Clone, Debug, Default)]
pub(crate) struct BoxTree {
    /// Items in packing order.
    items: Vec<(BBox, u32)>,
    /// Levels from the leaves up: node box and child range `[start, end)` in the level
    /// below (in `items` for level 0).
    levels: Vec<Vec<(BBox, u32, u32)>>,
}

fn union_all(bs: impl Iterator<Item = BBox>) -> BBox {
    bs.fold(BBox::EMPTY, |a, b| a.union(b))
}

fn center_coord(b: &BBox, axis: usize) -> f64 {
    let c = b.center();
    let v = if axis == 0 { c.x } else { c.y };
    if v.is_nan() {
        0.0
    } else {
        v
    }
}

impl BoxTree {
    /// Packs the given boxes, whose ids are distinct. Empty boxes are left out (they
    /// overlap nothing).
    pub(crate) fn new(mut items: Vec<(BBox, u32)>) -> BoxTree {
        items.retain(|it| !it.0.is_empty());
        let n = items.len();
        if n == 0 {
            return BoxTree::default();
        }
        // Sort-tile-recursive: vertical slices by x, then y within each slice.
        let leaves = n.div_ceil(FAN);
        let slices = (leaves as f64).sqrt().ceil().max(1.0) as usize;
        let per_slice = slices * FAN;
        // (parallel sorts: the orders are total, ties broken by id)
        items.par_sort_unstable_by(|a, b| {
            center_coord(&a.0, 0)
                .total_cmp(&center_coord(&b.0, 0))
                .then(a.1.cmp(&b.1))
        });
        items.par_chunks_mut(per_slice).for_each(|chunk| {
            chunk.sort_unstable_by(|a, b| {
                center_coord(&a.0, 1)
                    .total_cmp(&center_coord(&b.0, 1))
                    .then(a.1.cmp(&b.1))
            });
        });
        let mut levels = Vec::new();
        let mut cur: Vec<(BBox, u32, u32)> = items
            .chunks(FAN)
            .enumerate()
            .map(|(i, ch)| {
                let s = (i * FAN) as u32;
                (union_all(ch.iter().map(|x| x.0)), s, s + ch.len() as u32)
            })
            .collect();
        loop {
            let len = cur.len();
            let up: Vec<(BBox, u32, u32)> = if len > 1 {
                cur.chunks(FAN)
                    .enumerate()
                    .map(|(i, ch)| {
                        let s = (i * FAN) as u32;
                        (union_all(ch.iter().map(|x| x.0)), s, s + ch.len() as u32)
                    })
                    .collect()
            } else {
                Vec::new()
            };
            levels.push(cur);
            if len <= 1 {
                break;
            }
            cur = up;
        }
        BoxTree { items, levels }
    }

    /// Number of items.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.items.len()
    }

    /// Ids of the items whose boxes overlap `q` (closed boxes), sorted, into `out` (cleared
    /// first).
    pub(crate) fn query(&self, q: BBox, out: &mut Vec<u32>) {
        out.clear();
        let Some(top) = self.levels.last() else {
            return;
        };
        if q.is_empty() {
            return;
        }
        // depth-first over the nodes whose boxes overlap `q`, children tested before they
        // are visited (no recursion; the stack holds at most FAN nodes a level)
        let mut stack: [(u8, u32); 8 * FAN] = [(0, 0); 8 * FAN];
        let mut len = 0usize;
        let lvl = self.levels.len() - 1;
        for (i, node) in top.iter().enumerate() {
            if node.0.overlaps(&q) {
                stack[len] = (lvl as u8, i as u32);
                len += 1;
            }
        }
        while len > 0 {
            len -= 1;
            let (l, i) = stack[len];
            let (_, s, e) = self.levels[l as usize][i as usize];
            if l == 0 {
                for it in &self.items[s as usize..e as usize] {
                    if it.0.overlaps(&q) {
                        out.push(it.1);
                    }
                }
            } else {
                let below = &self.levels[l as usize - 1];
                for c in s..e {
                    if below[c as usize].0.overlaps(&q) {
                        stack[len] = (l - 1, c);
                        len += 1;
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// Ids of the items whose boxes hold `p`, sorted.
    pub(crate) fn at(&self, p: P2, out: &mut Vec<u32>) {
        self.query(BBox { min: p, max: p }, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        // a deterministic scatter of boxes of mixed sizes
        let mut items = Vec::new();
        let mut rnd = crate::testutil::uniform(12345);
        for i in 0..1000u32 {
            let (x, y) = (rnd() * 100.0, rnd() * 100.0);
            let (w, h) = (rnd() * rnd() * 20.0, rnd() * 3.0);
            items.push((
                BBox {
                    min: P2::new(x, y),
                    max: P2::new(x + w, y + h),
                },
                i,
            ));
        }
        // empty boxes (inverted, NaN) are never reported
        let mut with_empty = items.clone();
        with_empty.push((BBox::EMPTY, 5000));
        with_empty.push((
            BBox {
                min: P2::new(60.0, 50.0),
                max: P2::new(40.0, 50.0),
            },
            5001,
        ));
        with_empty.push((
            BBox {
                min: P2::new(f64::NAN, 50.0),
                max: P2::new(60.0, 50.0),
            },
            5002,
        ));
        let t = BoxTree::new(with_empty);
        assert_eq!(t.len(), 1000);
        let mut out = Vec::new();
        for k in 0..200 {
            let (x, y) = (rnd() * 100.0, rnd() * 100.0);
            let q = BBox {
                min: P2::new(x, y),
                max: P2::new(x + k as f64 * 0.05, y + 1.0),
            };
            t.query(q, &mut out);
            let mut want: Vec<u32> = items
                .iter()
                .filter(|it| it.0.overlaps(&q))
                .map(|it| it.1)
                .collect();
            want.sort_unstable();
            assert_eq!(out, want);
        }
        t.at(P2::new(-5.0, -5.0), &mut out);
        assert!(out.is_empty());
        t.query(
            BBox {
                min: P2::new(-1.0, -1.0),
                max: P2::new(101.0, 104.0),
            },
            &mut out,
        );
        assert_eq!(out, (0..1000).collect::<Vec<u32>>());
        let empty = BoxTree::new(Vec::new());
        empty.query(
            BBox {
                min: P2::new(0.0, 0.0),
                max: P2::new(1.0, 1.0),
            },
            &mut out,
        );
        assert!(out.is_empty());
    }
}
