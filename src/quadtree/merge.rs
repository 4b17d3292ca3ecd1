//! Node merging on the finished partition (thesis §2.1.3, Fig. 2.18, eq. 2.3), decided once
//! per lattice node before any cell is triangulated, so every cell sharing a node sees the
//! same result.
//!
//! The partition puts a crossing wherever a curve cuts a cell side, so a crossing can land
//! a hair from a cell corner (or a model vertex a hair from a corner or a side) and leave a
//! sliver. Two ways of merging such a pair are built; both use the merge distance
//! `d_m = m_t × s` of eq. 2.3, where `m_t` is the merge tolerance of the boundary node's
//! entity (an edge's or a vertex's, [`super::inherit`]) and `s` the side of the finest cell
//! at the lattice node:
//!
//! * **Warp** ([`MergeMode::Warp`], the default): the *lattice node* (a cell corner or a
//!   hanging midpoint, shared by up to four cells) moves onto the boundary node — a crossing
//!   on one of its sides within `d_m`, or a model vertex (or extra curve node) inside one of
//!   its cells within `d_m`. Boundary nodes never move, so the mesh boundary is exactly the
//!   one of the plain method (every boundary node on its curve) and the faces keep their
//!   topology by construction; the cells around the moved node become quadrilaterals or
//!   polygons, triangulated by constrained Delaunay. This is the lattice warping of Bern,
//!   Eppstein and Gilbert's quadtree meshing and of Labelle and Shewchuk's isosurface
//!   stuffing, on the thesis's quadtree. Here `s` is the side of the smallest cell at the
//!   lattice node, so no cell is distorted by more than `m_t` of its side.
//! * **Snap** ([`MergeMode::Snap`], the thesis's rule, Fig. 2.18 (a) and (b)): the
//!   *boundary node* moves onto the lattice node — a crossing within `d_m` of a corner of
//!   its side goes to that corner, a model vertex within `d_m` of a corner goes to it.
//!   Corners never move; a corner wins over a crossing (case (c), a vertex merging into a
//!   crossing, would join two model entities and is not made). Here `s` is the length of
//!   the shared tree element (the finest side holding the crossing, the cell holding the
//!   vertex), as in eq. 2.3. The boundary moves by up to `d_m`, which is the error of
//!   Fig. 3.12.
//!
//! # How a merge is decided
//!
//! Every pair (lattice node, boundary node) within the merge distance is a candidate.
//! Candidates are taken in increasing order of their distance relative to `s` (then by
//! lattice key and node index, so the order is total and the result deterministic); a
//! candidate is accepted when neither of its nodes is merged yet and every cell around the
//! lattice node stays *valid* with all merges accepted so far: its perimeter is a simple
//! counter-clockwise polygon, every chord lies inside it without crossing or touching a
//! side (a chord may coincide with a side: in warp mode a cut-off corner becomes the side
//! between two cells, in snap mode the corner region between the chord and the lattice
//! node vanishes, and its face goes on around the node), no chord has zero length and
//! chords cross no chord, and every interior node lies strictly inside. In warp mode a
//! merge must also not lower the smallest quality of the cells it touches; the thesis's
//! snap merges are made whenever they are valid. When the refinement bounds triangle areas,
//! a warp merge may not lay a chord along a side either: a chord that became the side
//! between two cells can only be split as that side, and the registry holds no node
//! between two merged lattice nodes, so it kept its length whatever the bound (on the disk
//! at `--max-area 1e-5`, eight curve elements 4.6 times the bound's length left triangles of
//! 3.0°; refused, the smallest angle is 28.4°). A chord shorter than twice the
//! refinement's size floor of the leaf ([`crate::triangulate::refine::SIZE_FLOOR`]) may
//! still lie on a side: no split would shorten it, and refusing the merge leaves the cell
//! corner a hair beside the crossing (a line passing 3e-10 from a lattice corner kept a
//! 0.0° triangle there). Each node merges at most once, so chains
//! cannot form: no node ends farther than `d_m` from where it was. Refused candidates are
//! counted in the [`MergeReport`].
//!
//! # Short pieces and vertices near a side (warp mode)
//!
//! After the lattice nodes have moved, two more merges keep every boundary node on its
//! curve and remove the slivers the first cannot: a crossing whose piece to the next node
//! of its edge is shorter than `m_t` of the finest cell side at it merges into that node
//! (the curve passed a hair from a lattice node and crossed both lines there; the node
//! takes the crossing's place on its grid line, and the piece between them is dropped; an
//! edge keeps at least two pieces, a closed one three, so no loop degenerates); and a model
//! vertex inside a leaf within `m_t` of one of its sides becomes a node of that side, so
//! the side bends through it (Fig. 2.20's case), unless a model edge runs along the side
//! there (the side is that edge: bent, it would leave the face between behind). Both are
//! checked and accepted like the lattice merges.
//!
//! # In parallel
//!
//! The lattice merges of warp mode are judged in parallel and decided exactly as one by
//! one in the order above ([`Tree::warp_lattice`]). A candidate reads and changes only the
//! leaves around its lattice node (the cells whose perimeter holds it) and the state of its
//! boundary node (merged or not, interior to its leaf or not), so it depends on no
//! candidate but the earlier ones sharing a leaf or the node. Each candidate waits for the
//! last earlier one sharing each of them; rounds take the candidates left with nothing to
//! wait for, judge them in parallel against the merges made so far and make the accepted
//! ones in order. The uniform blocks around a round's candidates are expanded before the
//! round is judged (an expansion replaces only those blocks, which the candidates waiting
//! for them list again). On the 500-trace board, 75 845 candidates take 2 043 rounds: the
//! order puts neighbours one after the other along the curves, and a round cannot
//! decide a candidate before the one it waits for. Snap merges move boundary nodes and
//! stay one by one, as do the short pieces and vertices onto sides.
//!
//! A merged pair is one node of the output: the boundary node's key (so it is classified
//! on its vertex or curve) at the boundary node's position (warp) or the lattice node's
//! (snap). [`Tree::perimeter`] maps merged lattice nodes to it. Leaves around a merged
//! lattice node are materialised (uniform blocks are expanded) and not empty, so they are
//! triangulated from their actual perimeter.

use super::*;
use crate::geometry::{is_simple_ccw, point_in_polygon};
use crate::predicates::{orient, segments_conflict};
use serde::{Deserialize, Serialize};

/// How nodes merge on the partition (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MergeMode {
    /// No merging: the plain method (the thesis's figures without merging).
    Off,
    /// Lattice nodes move onto nearby boundary nodes; the boundary stays exact.
    Warp,
    /// Boundary nodes move onto nearby lattice nodes (thesis Fig. 2.18).
    Snap,
}

/// Options of node merging. Defaults in brackets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MergeOptions {
    /// How nodes merge [warp].
    pub mode: MergeMode,
    /// Merge tolerance m_t of every entity without its own, a fraction of the cell side in
    /// `[0, 0.5)` [0.3].
    pub tolerance: f64,
}

impl Default for MergeOptions {
    fn default() -> Self {
        MergeOptions {
            mode: MergeMode::Warp,
            tolerance: 0.3,
        }
    }
}

impl MergeOptions {
    /// The plain method: no merging.
    pub fn off() -> Self {
        MergeOptions {
            mode: MergeMode::Off,
            tolerance: 0.0,
        }
    }

    /// Checks the tolerance (thesis §2.1.3: any value in `[0, 0.5)`).
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..0.5).contains(&self.tolerance) {
            return Err(format!(
                "merge tolerance {} is outside [0, 0.5)",
                self.tolerance
            ));
        }
        Ok(())
    }
}

/// The smallest triangle quality of leaves whose current state has been triangulated
/// during merging, by cell: a table indexed by cell, NaN where no value is held (a
/// quality is never NaN: it is a number in [0, 1], or -1 for a leaf that cannot be
/// triangulated). A table rather than a map: merging a large board looks up and inserts
/// a value for millions of leaves.
#[derive(Default)]
struct QualityCache(Vec<f64>);

impl QualityCache {
    /// The value held for leaf `c`.
    fn get(&self, c: u32) -> Option<f64> {
        self.0.get(c as usize).copied().filter(|q| !q.is_nan())
    }

    /// Holds `q` for leaf `c`.
    fn insert(&mut self, c: u32, q: f64) {
        debug_assert!(!q.is_nan());
        let i = c as usize;
        if i >= self.0.len() {
            self.0.resize((i + 1).next_power_of_two(), f64::NAN);
        }
        self.0[i] = q;
    }

    /// Holds every value of `values`.
    fn extend(&mut self, values: impl IntoIterator<Item = (u32, f64)>) {
        for (c, q) in values {
            self.insert(c, q);
        }
    }

    /// Drops the values of leaves that changed without being measured.
    fn forget(&mut self, cells: &[u32]) {
        for &c in cells {
            if let Some(q) = self.0.get_mut(c as usize) {
                *q = f64::NAN;
            }
        }
    }
}

/// What merging did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MergeReport {
    /// How nodes merged.
    pub mode: Option<MergeMode>,
    /// Pairs within the merge distance.
    pub candidates: usize,
    /// Pairs merged.
    pub merged: usize,
    /// Pairs refused because a cell would have become invalid.
    pub refused: usize,
    /// Short pieces collapsed (warp mode: a crossing merged into the next node of its
    /// edge).
    pub collapsed: usize,
    /// Model vertices made nodes of a nearby cell side (warp mode).
    pub onto_sides: usize,
}

/// What judging a warp merge found (see [`Tree::judge_warp`]).
struct Verdict {
    /// Qualities of leaves measured because the cache did not hold them.
    measured: Vec<(u32, f64)>,
    /// The leaves' qualities with the merge made, when it is accepted.
    now: Option<Vec<f64>>,
}

/// The leaves of a [`Tree::leaves_around`] list.
fn live(leaves: &[u32; 4]) -> &[u32] {
    let k = leaves.iter().position(|&c| c == NONE).unwrap_or(4);
    &leaves[..k]
}

/// A candidate pair.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    /// Distance relative to the reference side.
    r: f64,
    /// Lattice node.
    i: u32,
    j: u32,
    /// Special node.
    node: u32,
}

impl Tree {
    /// Merge tolerance of special node `n`.
    fn node_mt(&self, n: usize) -> f64 {
        match self.kinds[n] {
            NodeKind::Vertex(v) => self.vertex_mt[v as usize],
            NodeKind::OnEdge(e, _) => self.edge_mt[e as usize],
            NodeKind::Side => 0.0,
        }
    }

    /// Position of lattice node `(i, j)`.
    #[inline]
    pub(crate) fn lattice_pos(&self, i: u32, j: u32) -> P2 {
        let u = cell_side(self.opts.max_depth);
        P2::new(i as f64 * u, j as f64 * u)
    }

    /// The leaves around lattice node `(i, j)`: south-west, south-east, north-west,
    /// north-east of it (`None` outside the root; a leaf may appear twice, where the node
    /// is a hanging midpoint of its side).
    pub(crate) fn around(&self, i: u32, j: u32) -> [Option<u32>; 4] {
        let h = 0.5 * cell_side(self.opts.max_depth);
        let p = self.lattice_pos(i, j);
        let qs = [(-h, -h), (h, -h), (-h, h), (h, h)].map(|(dx, dy)| {
            let q = P2::new(p.x + dx, p.y + dy);
            (q.x > 0.0 && q.x < 1.0 && q.y > 0.0 && q.y < 1.0).then_some(q)
        });
        // one descent to the smallest cell holding all four points, then one each
        let mut c = 0u32;
        loop {
            let cell = &self.cells[c as usize];
            if cell.is_leaf() {
                break;
            }
            let s = cell_side(cell.depth + 1);
            let (cx, cy) = ((2 * cell.ix + 1) as f64 * s, (2 * cell.iy + 1) as f64 * s);
            let child = |q: P2| cell.children + (q.x >= cx) as u32 + 2 * (q.y >= cy) as u32;
            let mut kids = qs.iter().flatten().map(|&q| child(q));
            let Some(first) = kids.next() else { break };
            if kids.any(|k| k != first) {
                break;
            }
            c = first;
        }
        qs.map(|q| q.map(|q| self.find_leaf_from(c, q)))
    }

    /// Side of the smallest leaf at lattice node `(i, j)` (the implicit leaves of uniform
    /// blocks counted at their depth).
    fn finest_side_at(&self, i: u32, j: u32) -> f64 {
        self.around(i, j)
            .iter()
            .flatten()
            .map(|&c| cell_side(self.cells[c as usize].target))
            .fold(f64::INFINITY, f64::min)
    }

    /// Expands uniform blocks until every leaf around lattice node `(i, j)` is an ordinary
    /// leaf; returns those leaves.
    fn materialise_around(&mut self, i: u32, j: u32) -> [Option<u32>; 4] {
        loop {
            let around = self.around(i, j);
            let block = around.iter().flatten().copied().find(|&c| {
                let cell = &self.cells[c as usize];
                cell.target > cell.depth
            });
            match block {
                Some(b) => self.expand(b),
                None => return around,
            }
        }
    }

    /// Decides the merges (module doc) and records them in [`Tree::merged`].
    pub(super) fn merge_nodes(&mut self) {
        let mode = self.opts.merge.mode;
        if mode == MergeMode::Off {
            return;
        }
        self.merge_report.mode = Some(mode);
        // the smallest quality of each leaf in its current state, kept up to date as merges
        // are accepted (a refused merge restores the leaves, so their values stand)
        let mut qc = QualityCache::default();
        let first = self.sorted_candidates(mode);
        self.merge_report.candidates = first.len();
        let mut refused = self.merge_lattice(first, mode, &mut qc);
        let mut collapse_refused = 0;
        if mode == MergeMode::Warp {
            let collapsed = self.merge_report.collapsed;
            collapse_refused = self.collapse_short_pieces(&mut qc);
            if self.merge_report.collapsed > collapsed && !refused.is_empty() {
                // a collapse can be what a refused lattice merge was waiting for: the
                // crossing beside a vertex went into it, so the lattice node may now follow;
                // refused merges and collapses are tried once more, and counted once
                refused = self.merge_lattice(refused, mode, &mut qc);
                collapse_refused = self.collapse_short_pieces(&mut qc);
            }
        }
        self.merge_report.refused += refused.len() + collapse_refused;
        if mode == MergeMode::Warp {
            self.vertices_onto_sides(&mut qc);
        }
    }

    /// The merge candidates in the order they are tried: in warp mode model vertices before
    /// crossings (a vertex is a point of the model; a crossing near it is where its own
    /// edges leave the cell, and collapses into it as a short piece), then by distance
    /// relative to the side, lattice key and node index.
    fn sorted_candidates(&self, mode: MergeMode) -> Vec<Candidate> {
        use rayon::prelude::*;
        let mut cands = self.merge_candidates(mode);
        let rank = |c: &Candidate| {
            u8::from(
                mode == MergeMode::Warp
                    && !matches!(self.kinds[c.node as usize], NodeKind::Vertex(_)),
            )
        };
        // (the key is unique: a special node lists a lattice node once)
        cands.par_sort_unstable_by(|a, b| {
            rank(a)
                .cmp(&rank(b))
                .then(a.r.total_cmp(&b.r))
                .then((a.i, a.j).cmp(&(b.i, b.j)))
                .then(a.node.cmp(&b.node))
        });
        cands
    }

    /// Tries the lattice merges `cands` in order (module doc, "How a merge is decided");
    /// returns the ones refused while both their nodes were free.
    fn merge_lattice(
        &mut self,
        cands: Vec<Candidate>,
        mode: MergeMode,
        qc: &mut QualityCache,
    ) -> Vec<Candidate> {
        if mode == MergeMode::Warp {
            return self.warp_lattice(cands, qc);
        }
        cands
            .into_iter()
            .filter(|&cd| self.try_lattice(cd, mode, qc) == Some(false))
            .collect()
    }

    /// Tries lattice merge `cd` now: `None` when one of its nodes is merged already, else
    /// whether it was made. Snap merges are made this way; in warp mode this is the rule
    /// one by one that [`Tree::warp_lattice`] reproduces in rounds (its unit test compares
    /// the two).
    fn try_lattice(
        &mut self,
        cd: Candidate,
        mode: MergeMode,
        qc: &mut QualityCache,
    ) -> Option<bool> {
        let key = corner_key(cd.i, cd.j);
        if self.merged.contains_key(&key) || self.merge_target.contains_key(&cd.node) {
            return None;
        }
        let around = self.materialise_around(cd.i, cd.j);
        let mut cells: Vec<u32> = around.iter().flatten().copied().collect();
        cells.sort_unstable();
        cells.dedup();
        let before = if mode == MergeMode::Warp {
            self.cached_min_quality(&cells, qc)
        } else {
            0.0
        };
        let old = self.nodes[cd.node as usize];
        self.merged.insert(key, cd.node);
        self.merge_target.insert(cd.node, key);
        let mut saved = Vec::new();
        if mode == MergeMode::Snap {
            self.nodes[cd.node as usize] = self.lattice_pos(cd.i, cd.j);
            // the pieces ending at the moved node: their on-a-grid-line flags change
            for &c in &cells {
                let cell = &self.cells[c as usize];
                if let Some(ct) = &cell.content {
                    if ct
                        .pieces
                        .iter()
                        .any(|pc| pc.a == cd.node || pc.b == cd.node)
                    {
                        saved.push((c, cell.content.clone()));
                        let pieces: Vec<Piece> = ct
                            .pieces
                            .iter()
                            .map(|pc| self.make_piece(pc.edge, pc.ta, pc.tb, pc.a, pc.b))
                            .collect();
                        if let Some(ct) = &mut self.cells[c as usize].content {
                            ct.pieces = pieces;
                        }
                    }
                }
            }
        }
        // warp merges must not lower the quality of the cells they touch; the thesis's
        // snap merges are made whenever they keep the cells valid (its bound, eq. 2.4,
        // is a property of the result)
        let okv = self.accepts(
            &cells,
            self.check_of(mode),
            (mode == MergeMode::Warp).then_some(before),
            qc,
        );
        if okv && mode == MergeMode::Snap {
            qc.forget(&cells);
        }
        if okv {
            self.merge_report.merged += 1;
            for c in cells {
                self.cells[c as usize].empty = false;
            }
        } else {
            self.merged.remove(&key);
            self.merge_target.remove(&cd.node);
            self.nodes[cd.node as usize] = old;
            for (c, content) in saved {
                self.cells[c as usize].content = content;
            }
        }
        Some(okv)
    }

    /// [`Tree::merge_lattice`] in warp mode, in rounds whose merges are judged in parallel
    /// and decided as one by one in order (module doc, "In parallel"). A candidate reads
    /// and changes only the leaves around its lattice node and the state of its boundary
    /// node, so it waits for the last earlier candidate sharing a leaf or the node and for
    /// no other. A round holds the candidates with nothing left to wait for; they are
    /// judged in parallel against the merges made before the round and made in order. The
    /// uniform blocks around a round's candidates are expanded before it is judged (an
    /// expansion changes no other leaf; the blocks it replaces were shared only with
    /// candidates that wait for it).
    fn warp_lattice(&mut self, cands: Vec<Candidate>, qc: &mut QualityCache) -> Vec<Candidate> {
        use rayon::prelude::*;
        let check = self.check_of(MergeMode::Warp);
        let n = cands.len();
        let mut leaves: Vec<[u32; 4]> = cands
            .par_iter()
            .map(|cd| self.leaves_around(cd.i, cd.j))
            .collect();
        self.measure_ahead(&leaves, qc);
        // who waits for whom: (earlier, later) pairs in order of the later one, then as
        // rows by the earlier one
        let mut waits = vec![0u32; n];
        let (starts, after) = {
            let mut last_leaf: FastMap<u32, u32> = FastMap::default();
            let mut last_node: FastMap<u32, u32> = FastMap::default();
            let mut pairs: Vec<(u32, u32)> = Vec::new();
            let mut first = [0u32; 5];
            for (ci, cd) in cands.iter().enumerate() {
                let ci = ci as u32;
                let mut k = 0;
                for &c in live(&leaves[ci as usize]) {
                    if let Some(p) = last_leaf.insert(c, ci) {
                        first[k] = p;
                        k += 1;
                    }
                }
                if let Some(p) = last_node.insert(cd.node, ci) {
                    first[k] = p;
                    k += 1;
                }
                let earlier = &mut first[..k];
                earlier.sort_unstable();
                let mut prev = u32::MAX;
                for &p in earlier.iter() {
                    if p != prev {
                        pairs.push((p, ci));
                        waits[ci as usize] += 1;
                        prev = p;
                    }
                }
            }
            let mut starts = vec![0u32; n + 1];
            for &(p, _) in &pairs {
                starts[p as usize + 1] += 1;
            }
            for k in 0..n {
                starts[k + 1] += starts[k];
            }
            let mut fill = starts.clone();
            let mut after = vec![0u32; pairs.len()];
            for (p, c) in pairs {
                after[fill[p as usize] as usize] = c;
                fill[p as usize] += 1;
            }
            (starts, after)
        };
        let mut refused: Vec<usize> = Vec::new();
        let mut round: Vec<u32> = (0..n as u32)
            .filter(|&ci| waits[ci as usize] == 0)
            .collect();
        while !round.is_empty() {
            // leaves replaced by an expansion since they were listed, and the uniform blocks
            // of the round's candidates expanded (as the candidate's own try would, first;
            // no other candidate of the round reads them)
            for &ci in &round {
                let cd = cands[ci as usize];
                let l = &mut leaves[ci as usize];
                if live(l).iter().any(|&c| !self.cells[c as usize].is_leaf()) {
                    *l = self.leaves_around(cd.i, cd.j);
                }
                let block = live(l).iter().any(|&c| {
                    let cell = &self.cells[c as usize];
                    cell.target > cell.depth
                });
                if block
                    && !self.merged.contains_key(&corner_key(cd.i, cd.j))
                    && !self.merge_target.contains_key(&cd.node)
                {
                    self.materialise_around(cd.i, cd.j);
                    leaves[ci as usize] = self.leaves_around(cd.i, cd.j);
                }
            }
            let verdicts: Vec<Option<Verdict>> = {
                let qc: &QualityCache = qc;
                let leaves = &leaves;
                round
                    .par_iter()
                    .map(|&ci| {
                        let cd = cands[ci as usize];
                        let cells = live(&leaves[ci as usize]);
                        if self.merged.contains_key(&corner_key(cd.i, cd.j))
                            || self.merge_target.contains_key(&cd.node)
                        {
                            None
                        } else {
                            Some(self.judge_warp(cd, cells, check, qc))
                        }
                    })
                    .collect()
            };
            for (&ci, turn) in round.iter().zip(verdicts) {
                let cd = cands[ci as usize];
                // (none: one of its nodes is merged already)
                let Some(v) = turn else { continue };
                qc.extend(v.measured);
                match v.now {
                    Some(now) => {
                        let key = corner_key(cd.i, cd.j);
                        self.merged.insert(key, cd.node);
                        self.merge_target.insert(cd.node, key);
                        self.merge_report.merged += 1;
                        for (&c, q) in live(&leaves[ci as usize]).iter().zip(now) {
                            self.cells[c as usize].empty = false;
                            qc.insert(c, q);
                        }
                    }
                    None => refused.push(ci as usize),
                }
            }
            let mut next = Vec::new();
            for &ci in &round {
                for &later in &after[starts[ci as usize] as usize..starts[ci as usize + 1] as usize]
                {
                    waits[later as usize] -= 1;
                    if waits[later as usize] == 0 {
                        next.push(later);
                    }
                }
            }
            next.sort_unstable();
            round = next;
        }
        refused.sort_unstable();
        refused.into_iter().map(|ci| cands[ci]).collect()
    }

    /// The leaves around lattice node `(i, j)` ([`Tree::around`]), each once, in
    /// increasing order, then [`NONE`].
    fn leaves_around(&self, i: u32, j: u32) -> [u32; 4] {
        let mut out = [NONE; 4];
        let mut k = 0;
        for c in self.around(i, j).into_iter().flatten() {
            if !out[..k].contains(&c) {
                out[k] = c;
                k += 1;
            }
        }
        out[..k].sort_unstable();
        out
    }

    /// Judges warp merge `cd` of the ordinary leaves `cells` against the merges recorded
    /// so far, without recording it: the test of [`Tree::accepts`] with the qualities
    /// before from the cache where it holds them.
    fn judge_warp(&self, cd: Candidate, cells: &[u32], check: Check, qc: &QualityCache) -> Verdict {
        let mut measured = Vec::new();
        let mut before = f64::INFINITY;
        for &c in cells {
            let q = match qc.get(c) {
                Some(q) => q,
                None => {
                    let q = self.leaf_quality(c);
                    measured.push((c, q));
                    q
                }
            };
            before = before.min(q);
        }
        let extra = Some((corner_key(cd.i, cd.j), cd.node));
        let now = self.judge(cells, check, extra, Some(before * (1.0 - 1e-3)));
        Verdict { measured, now }
    }

    /// Puts into the cache, measured in parallel, the qualities of the ordinary leaves
    /// around the candidates' lattice nodes (`leaves`, [`Tree::leaves_around`] of each)
    /// that it does not hold. The values are those the merges would measure when they
    /// first need them: a leaf changes only by an accepted merge around it, which puts its
    /// new value into the cache, and the uniform blocks that merges expand (left out here)
    /// do not change the leaves beside them.
    fn measure_ahead(&self, leaves: &[[u32; 4]], qc: &mut QualityCache) {
        use rayon::prelude::*;
        let cells = leaves
            .par_iter()
            .flat_map_iter(|l| live(l).iter().copied())
            .collect();
        self.measure_into(cells, qc);
    }

    /// Puts into the cache, measured in parallel, the qualities of the ordinary leaves of
    /// `cells` (repeats allowed) that it does not hold.
    fn measure_into(&self, mut cells: Vec<u32>, qc: &mut QualityCache) {
        use rayon::prelude::*;
        cells.par_sort_unstable();
        cells.dedup();
        let measured: Vec<(u32, f64)> = {
            let qc: &QualityCache = qc;
            cells
                .par_iter()
                .filter(|&&c| {
                    let cell = &self.cells[c as usize];
                    cell.target == cell.depth && qc.get(c).is_none()
                })
                .map(|&c| (c, self.leaf_quality(c)))
                .collect()
        };
        qc.extend(measured);
    }

    /// Expands uniform blocks until the leaf holding `p` is an ordinary leaf.
    pub(crate) fn materialise_at(&mut self, p: P2) -> u32 {
        self.materialise_near(0, p)
    }

    /// [`Tree::materialise_at`], the leaf sought from cell `near`
    /// ([`Tree::find_leaf_near`]: the same leaf, in fewer steps when `p` is near `near`).
    pub(crate) fn materialise_near(&mut self, near: u32, p: P2) -> u32 {
        loop {
            let c = self.find_leaf_near(near, p);
            let cell = &self.cells[c as usize];
            if cell.target > cell.depth {
                self.expand(c);
            } else {
                return c;
            }
        }
    }

    /// The nodes of side `dir` of leaf `c` in order along it, ends included, as (place
    /// along the side's grid line, position after the merges): the registry's order.
    fn side_slots(&self, c: u32, dir: Dir) -> Vec<(f64, P2)> {
        let bb = self.cell_box(c);
        let (axis, v) = match dir {
            Dir::S => (1u8, bb.min.y),
            Dir::N => (1u8, bb.max.y),
            Dir::W => (0u8, bb.min.x),
            Dir::E => (0u8, bb.max.x),
        };
        let mut slots = Vec::with_capacity(12);
        self.perimeter_slots(c, &mut slots);
        let m = slots.len();
        let mut out = Vec::new();
        for (i, s) in slots.iter().enumerate() {
            if s.axis == axis && s.line == v {
                out.push((s.along, s.pos));
                out.push((s.next_along, slots[(i + 1) % m].pos));
            }
        }
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out.dedup_by(|a, b| a.0 == b.0);
        out
    }

    /// Warp mode, last: a model vertex strictly inside a leaf whose distance to one of the
    /// leaf's sides (between two of its nodes) is within `m_t` of the leaf's side becomes a
    /// node of that side, so the side bends through it (module doc, "Vertices near a
    /// side"); both leaves sharing the side see it.
    fn vertices_onto_sides(&mut self, qc: &mut QualityCache) {
        // (r, node, axis, line coordinate, place along)
        let mut cands: Vec<(f64, u32, u8, f64, f64)> = Vec::new();
        for c in self.leaves() {
            let Some(ct) = &self.cells[c as usize].content else {
                continue;
            };
            let bb = self.cell_box(c);
            let side = bb.size().x;
            for &vid in &ct.vertices {
                let n = self.vertex_node[vid as usize];
                if self.merge_target.contains_key(&n) || self.slot_nodes.contains_key(&n) {
                    continue;
                }
                let p = self.nodes[n as usize];
                if !(p.x > bb.min.x && p.x < bb.max.x && p.y > bb.min.y && p.y < bb.max.y) {
                    continue;
                }
                let mt = self.vertex_mt[vid as usize];
                for dir in DIRS {
                    let (axis, v) = match dir {
                        Dir::S => (1u8, bb.min.y),
                        Dir::N => (1u8, bb.max.y),
                        Dir::W => (0u8, bb.min.x),
                        Dir::E => (0u8, bb.max.x),
                    };
                    if v == 0.0 || v == 1.0 {
                        continue; // the root's sides stay straight
                    }
                    let along = if axis == 0 { p.y } else { p.x };
                    let slots = self.side_slots(c, dir);
                    // a model edge running along the side there: the side is that edge and
                    // cannot bend through the vertex (the face between would be lost)
                    let carried = |lo: f64, hi: f64| {
                        ct.pieces.iter().any(|pc| {
                            self.on_side(pc, &bb) == Some(dir) && {
                                let (a, b) = (self.nodes[pc.a as usize], self.nodes[pc.b as usize]);
                                let (ta, tb) = if axis == 0 { (a.y, b.y) } else { (a.x, b.x) };
                                ta.min(tb).max(lo) < ta.max(tb).min(hi)
                            }
                        })
                    };
                    for w in slots.windows(2) {
                        if w[0].0 < along && along < w[1].0 && !carried(w[0].0, w[1].0) {
                            let d = crate::geometry::dist_to_segment(p, w[0].1, w[1].1);
                            let r = d / side;
                            if r <= mt {
                                cands.push((r, n, axis, v, along));
                            }
                        }
                    }
                }
            }
        }
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        for (_, n, axis, v, along) in cands {
            if self.slot_nodes.contains_key(&n) {
                continue;
            }
            let on_line = if axis == 0 {
                P2::new(v, along)
            } else {
                P2::new(along, v)
            };
            let h = 0.5 * cell_side(self.opts.max_depth);
            for (dx, dy) in [(-h, 0.0), (h, 0.0), (0.0, -h), (0.0, h)] {
                let q = P2::new(on_line.x + dx, on_line.y + dy);
                if q.x > 0.0 && q.x < 1.0 && q.y > 0.0 && q.y < 1.0 {
                    self.materialise_at(q);
                }
            }
            let mut leaves = self.leaves_touching(on_line);
            leaves.push(self.find_leaf(self.nodes[n as usize]));
            leaves.sort_unstable();
            leaves.dedup();
            let before = self.cached_min_quality(&leaves, qc);
            let line = self.lines.entry((axis, v.to_bits())).or_default();
            let k = line.partition_point(|e| e.0 < along);
            line.insert(k, (along, n));
            *self.slot_nodes.entry(n).or_insert(0) += 1;
            let okv = self.accepts(&leaves, self.check_of(MergeMode::Warp), Some(before), qc);
            if okv {
                self.merge_report.onto_sides += 1;
                for l in leaves {
                    self.cells[l as usize].empty = false;
                }
            } else {
                let line = self
                    .lines
                    .get_mut(&(axis, v.to_bits()))
                    .expect("just inserted");
                line.retain(|e| e.1 != n);
                self.slot_nodes.remove(&n);
                self.merge_report.refused += 1;
            }
        }
    }

    /// The leaves whose closed box holds `p` (unit frame).
    pub(crate) fn leaves_touching(&self, p: P2) -> Vec<u32> {
        self.leaves_touching_near(0, p)
    }

    /// [`Tree::leaves_touching`], the leaves sought from cell `near`
    /// ([`Tree::find_leaf_near`]).
    pub(crate) fn leaves_touching_near(&self, near: u32, p: P2) -> Vec<u32> {
        let h = 0.5 * cell_side(self.opts.max_depth);
        let mut out = vec![self.find_leaf_near(near, p)];
        for (dx, dy) in [(-h, -h), (h, -h), (-h, h), (h, h)] {
            let q = P2::new(p.x + dx, p.y + dy);
            if q.x > 0.0 && q.x < 1.0 && q.y > 0.0 && q.y < 1.0 {
                out.push(self.find_leaf_near(near, q));
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The grid line holding special node `n` in the registry, as (axis, coordinate bits),
    /// when it lies on exactly one.
    fn line_of(&self, n: u32) -> Option<(u8, u64)> {
        let p = self.nodes[n as usize];
        let mut found = None;
        for (axis, v, along) in [(0u8, p.x, p.y), (1u8, p.y, p.x)] {
            if let Some(line) = self.lines.get(&(axis, v.to_bits())) {
                let k = line.partition_point(|e| e.0 < along);
                if line[k..]
                    .iter()
                    .take_while(|e| e.0 == along)
                    .any(|e| e.1 == n)
                {
                    if found.is_some() {
                        return None; // on two lines: a lattice point
                    }
                    found = Some((axis, v.to_bits()));
                }
            }
        }
        found
    }

    /// Warp mode, after the lattice nodes have moved: a crossing whose piece to the next
    /// node of its edge (a model vertex, a warped-to node or another crossing) is shorter
    /// than `m_t` of the finest cell side at it merges into that node (module doc,
    /// "Short pieces"). Its place on its grid line is taken by that node. Returns the collapses
    /// refused.
    fn collapse_short_pieces(&mut self, qc: &mut QualityCache) -> usize {
        use rayon::prelude::*;
        let mut refused = 0;
        // (r, p, q, edge), found leaf by leaf in parallel (the sort below orders them)
        let found: Vec<Vec<(f64, u32, u32, u32)>> = self
            .leaves()
            .par_iter()
            .map(|&c| {
                let mut cands = Vec::new();
                let Some(ct) = &self.cells[c as usize].content else {
                    return cands;
                };
                // the finest side at a node of this leaf is at most the leaf's own
                let own = cell_side(self.cells[c as usize].target);
                for pc in &ct.pieces {
                    for (p, q) in [(pc.a, pc.b), (pc.b, pc.a)] {
                        if !matches!(self.kinds[p as usize], NodeKind::OnEdge(..))
                            || self.merge_target.contains_key(&p)
                        {
                            continue;
                        }
                        let mt = self.edge_mt[pc.edge as usize];
                        let (pp, pq) = (self.nodes[p as usize], self.nodes[q as usize]);
                        if pp.dist(pq) > mt * own {
                            continue;
                        }
                        let s = self
                            .leaves_touching(pp)
                            .iter()
                            .map(|&l| cell_side(self.cells[l as usize].target))
                            .fold(f64::INFINITY, f64::min);
                        let r = pp.dist(pq) / s;
                        if r <= mt {
                            cands.push((r, p, q, pc.edge));
                        }
                    }
                }
                cands
            })
            .collect();
        let mut cands: Vec<(f64, u32, u32, u32)> = found.into_iter().flatten().collect();
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        cands.dedup_by(|a, b| a.1 == b.1 && a.2 == b.2);
        // the leaves around each crossing (collapses change no leaf's extent), and the
        // qualities of those the cache does not hold, measured in parallel: the values the
        // loop would measure when it first needs them (a leaf changes only by an accepted
        // collapse around it, which puts its new value into the cache)
        let touching: Vec<Vec<u32>> = cands
            .par_iter()
            .map(|&(_, p, _, _)| self.leaves_touching(self.nodes[p as usize]))
            .collect();
        self.measure_into(
            touching
                .par_iter()
                .flat_map_iter(|t| t.iter().copied())
                .collect(),
            qc,
        );
        // distinct pieces per edge (a piece along a side is held by both leaves)
        let mut pieces: Vec<(u32, u32, u32)> = Vec::new();
        for c in self.leaves() {
            if let Some(ct) = &self.cells[c as usize].content {
                pieces.extend(
                    ct.pieces
                        .iter()
                        .map(|pc| (pc.edge, pc.a.min(pc.b), pc.a.max(pc.b))),
                );
            }
        }
        pieces.sort_unstable();
        pieces.dedup();
        let mut count = vec![0u32; self.edge_min_pieces.len()];
        for &(e, _, _) in &pieces {
            count[e as usize] += 1;
        }
        for ((_, p, q, e), leaves) in cands.into_iter().zip(touching) {
            if count[e as usize] <= self.edge_min_pieces[e as usize] {
                continue;
            }
            if self.collapsed.contains_key(&p)
                || self.collapsed.contains_key(&q)
                || self.slot_nodes.contains_key(&p)
            {
                continue;
            }
            let Some(line) = self.line_of(p) else {
                continue;
            };
            let before = self.cached_min_quality(&leaves, qc);
            let saved: Vec<(u32, Option<Box<Content>>, Label)> = leaves
                .iter()
                .map(|&l| {
                    let cell = &self.cells[l as usize];
                    (l, cell.content.clone(), cell.label)
                })
                .collect();
            // what the collapsed piece tells of each leaf's interior, read before it goes
            let told: Vec<Option<Label>> = leaves
                .iter()
                .map(|&l| self.dropped_label(l, p, q))
                .collect();
            // the parameters of p and q on the collapsed piece: every piece ending at p
            // then ends at q with q's parameter, in the leaves beside too
            let Some(at) = leaves.iter().find_map(|&l| self.piece_params(l, e, p, q)) else {
                continue;
            };
            let lost: Vec<u32> = leaves
                .iter()
                .copied()
                .filter(|&l| self.substitute(l, p, q, (e, at.0, at.1)))
                .collect();
            let slot = self
                .lines
                .get_mut(&line)
                .and_then(|v| v.iter_mut().find(|e| e.1 == p));
            if let Some(e) = slot {
                e.1 = q;
            }
            self.collapsed.insert(p, q);
            *self.slot_nodes.entry(q).or_insert(0) += 1;
            // a leaf that lost its last chord takes the label its perimeter pieces tell
            let mut labelled = true;
            for &l in &lost {
                let k = leaves.iter().position(|&x| x == l).expect("a touched leaf");
                let found = match (told[k], self.chordless_label(l)) {
                    (Some(a), Some(b)) if a != b => None,
                    (a, b) => a.or(b),
                };
                match found {
                    Some(label) => self.cells[l as usize].label = label,
                    None => labelled = false,
                }
            }
            let okv = labelled && self.accepts(&leaves, Check::MOVED_CHORDS, Some(before), qc);
            if okv {
                self.merge_report.collapsed += 1;
                count[e as usize] -= 1;
            } else {
                for (l, content, label) in saved {
                    self.cells[l as usize].content = content;
                    self.cells[l as usize].label = label;
                }
                if let Some(e) = self.lines.get_mut(&line).and_then(|v| {
                    v.iter_mut().find(|e| {
                        e.1 == q && self.nodes[p as usize].coord(1 - line.0 as usize) == e.0
                    })
                }) {
                    e.1 = p;
                }
                self.collapsed.remove(&p);
                if let Some(k) = self.slot_nodes.get_mut(&q) {
                    *k -= 1;
                    if *k == 0 {
                        self.slot_nodes.remove(&q);
                    }
                }
                refused += 1;
            }
        }
        refused
    }

    /// The parameters `(t_p, t_q)` of nodes `p` and `q` on the piece of edge `e` between
    /// them in leaf `l`, if the leaf holds it.
    fn piece_params(&self, l: u32, e: u32, p: u32, q: u32) -> Option<(f64, f64)> {
        let ct = self.cells[l as usize].content.as_ref()?;
        ct.pieces.iter().find_map(|pc| {
            if pc.edge != e {
                None
            } else if (pc.a, pc.b) == (p, q) {
                Some((pc.ta, pc.tb))
            } else if (pc.a, pc.b) == (q, p) {
                Some((pc.tb, pc.ta))
            } else {
                None
            }
        })
    }

    /// Replaces node `p` by `q` in the pieces of leaf `l`, dropping the piece between
    /// them; `at` is `(e, t_p, t_q)`, the edge and the parameters of `p` and `q` on that
    /// piece. A piece of `e` in the leaf that ends at `p` then ends at `q` with `q`'s parameter (shifted by the
    /// piece's own parameter at `p` minus `t_p`, which is a period on a closed curve
    /// whose seam lies between them), in every leaf touching `p`: a leaf beside the
    /// collapsed piece holds only the piece on `p`'s other side, which must start at `q`'s
    /// parameter, or its curve points (refinement splits, second-order nodes) go to the
    /// wrong place. True when the leaf had chords and has none left: its interior label
    /// must then be found again ([`Tree::chordless_label`]) once the registry holds the new
    /// slots.
    fn substitute(&mut self, l: u32, p: u32, q: u32, at: (u32, f64, f64)) -> bool {
        let Some(mut ct) = self.cells[l as usize].content.take() else {
            return false;
        };
        let (e, tp, tq) = at;
        // a piece of another edge ending at p keeps its parameter (p is a crossing of `e`,
        // so there is none but where two edges meet there)
        let moved = |t: f64, edge: u32| if edge == e { tq + (t - tp) } else { t };
        let bb = self.cell_box(l);
        let had_chords = ct.pieces.iter().any(|pc| self.on_side(pc, &bb).is_none());
        let mut out = Vec::with_capacity(ct.pieces.len());
        for pc in &ct.pieces {
            let (mut a, mut b, mut ta, mut tb) = (pc.a, pc.b, pc.ta, pc.tb);
            if a == p {
                a = q;
                ta = moved(ta, pc.edge);
            }
            if b == p {
                b = q;
                tb = moved(tb, pc.edge);
            }
            if a == b {
                continue;
            }
            out.push(self.make_piece(pc.edge, ta, tb, a, b));
        }
        let has_chords = out.iter().any(|pc| self.on_side(pc, &bb).is_none());
        ct.pieces = out;
        self.cells[l as usize].content = Some(ct);
        had_chords && !has_chords
    }

    /// The label of what is left of leaf `l` when its piece between `p` and `q` collapses
    /// and `q` takes `p`'s place, read on the perimeter before the collapse: when `p` and
    /// `q` are consecutive perimeter nodes, the region between the piece and the perimeter
    /// edge `p`–`q` vanishes and the leaf keeps the region on the piece's other side (on
    /// the left of `p → q` when `q` follows `p` counter-clockwise, on its right when it
    /// precedes it). `None` when the leaf holds no such piece or `p` and `q` are not
    /// consecutive.
    fn dropped_label(&self, l: u32, p: u32, q: u32) -> Option<Label> {
        let ct = self.cells[l as usize].content.as_ref()?;
        let pc = ct
            .pieces
            .iter()
            .find(|pc| (pc.a == p && pc.b == q) || (pc.a == q && pc.b == p))?;
        let mut perim = Vec::with_capacity(12);
        self.perimeter(l, &mut perim);
        let id = |k: Key| match key_kind(k) {
            KeyKind::Special(n) => Some(n),
            _ => None,
        };
        let m = perim.len();
        let sides = self.sides(pc);
        // left and right of p → q in the piece's own sides
        let (left, right) = if pc.a == p {
            (sides[0], sides[1])
        } else {
            (sides[1], sides[0])
        };
        for i in 0..m {
            let (u, v) = (id(perim[i].0), id(perim[(i + 1) % m].0));
            if u == Some(p) && v == Some(q) {
                return Some(left);
            }
            if u == Some(q) && v == Some(p) {
                return Some(right);
            }
        }
        None
    }

    /// The interior label of leaf `l` when it has no chords left after a collapse, read
    /// from the pieces now running along its perimeter: a piece on a straight side has the
    /// leaf's centre on its inner side; a piece joining two consecutive perimeter nodes has
    /// the leaf on its left when it runs with the (counter-clockwise) perimeter, on its
    /// right otherwise. `None` when no piece tells, or two disagree: the collapse is then
    /// refused rather than the label guessed.
    fn chordless_label(&self, l: u32) -> Option<Label> {
        let ct = self.cells[l as usize].content.as_ref()?;
        let bb = self.cell_box(l);
        let mut perim = Vec::with_capacity(12);
        self.perimeter(l, &mut perim);
        let special: Vec<Option<u32>> = perim
            .iter()
            .map(|&(k, _)| match key_kind(k) {
                KeyKind::Special(n) => Some(n),
                _ => None,
            })
            .collect();
        let m = special.len();
        let mut found: Option<Label> = None;
        for pc in &ct.pieces {
            let sides = self.sides(pc);
            let l = if self.on_side(pc, &bb).is_some() {
                Some(self.interior_side_label(pc, bb.center()))
            } else {
                (0..m).find_map(|i| {
                    let (u, v) = (special[i], special[(i + 1) % m]);
                    if u == Some(pc.a) && v == Some(pc.b) {
                        Some(sides[0])
                    } else if u == Some(pc.b) && v == Some(pc.a) {
                        Some(sides[1])
                    } else {
                        None
                    }
                })
            };
            match (found, l) {
                (_, None) => {}
                (None, Some(x)) => found = Some(x),
                (Some(f), Some(x)) if f != x => return None,
                _ => {}
            }
        }
        found
    }

    /// Every (lattice node, special node) pair within the merge distance, by special node
    /// (found in parallel; the order does not depend on the threads).
    fn merge_candidates(&self, mode: MergeMode) -> Vec<Candidate> {
        use rayon::prelude::*;
        const CHUNK: usize = 4096;
        let chunks: Vec<Vec<Candidate>> = (0..self.nodes.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|k| {
                let (mut out, mut perim, mut across) = (Vec::new(), Vec::new(), Vec::new());
                let end = ((k + 1) * CHUNK).min(self.nodes.len());
                for n in k * CHUNK..end {
                    self.candidates_of(n, mode, &mut out, &mut perim, &mut across);
                }
                out
            })
            .collect();
        chunks.concat()
    }

    /// The merge candidates of special node `n` (see [`Tree::merge_candidates`]), appended
    /// to `out`; `perim` and `across` are scratch space.
    fn candidates_of(
        &self,
        n: usize,
        mode: MergeMode,
        out: &mut Vec<Candidate>,
        perim: &mut Vec<(Key, P2)>,
        across: &mut Vec<u32>,
    ) {
        let md = self.opts.max_depth;
        let scale = (1u64 << md) as f64;
        let lattice = |v: f64| (v * scale) as u32;
        let mt = self.node_mt(n);
        if !(mt > 0.0) {
            return;
        }
        let p = self.nodes[n];
        let l = self.find_leaf(p);
        let bb = self.cell_box(l);
        let on_x = p.x == bb.min.x || p.x == bb.max.x;
        let on_y = p.y == bb.min.y || p.y == bb.max.y;
        // (lattice i, j, distance, shared tree element's side)
        let mut near: Vec<(u32, u32, f64, f64)> = Vec::new();
        match (on_x, on_y) {
            (true, true) => return, // a cell corner already
            (false, false) => {
                let s = bb.size().x;
                perim.clear();
                self.perimeter(l, perim);
                for &(k, q) in perim.iter() {
                    if let KeyKind::Corner(i, j) = key_kind(k) {
                        near.push((i, j, p.dist(q), s));
                    }
                }
            }
            _ => {
                let dir = if on_x {
                    if p.x == bb.min.x {
                        Dir::W
                    } else {
                        Dir::E
                    }
                } else if p.y == bb.min.y {
                    Dir::S
                } else {
                    Dir::N
                };
                let along = |b: &BBox| {
                    if on_x {
                        (b.min.y, b.max.y)
                    } else {
                        (b.min.x, b.max.x)
                    }
                };
                let t = if on_x { p.y } else { p.x };
                let mut fine = bb;
                across.clear();
                self.across_leaves(l, dir, across);
                for &x in across.iter() {
                    let xb = self.cell_box(x);
                    let (lo, hi) = along(&xb);
                    if lo <= t && t <= hi && xb.size().x < fine.size().x {
                        fine = xb;
                    }
                }
                let (lo, hi) = along(&fine);
                let s = fine.size().x;
                let at = |v: f64| {
                    if on_x {
                        (lattice(p.x), lattice(v))
                    } else {
                        (lattice(v), lattice(p.y))
                    }
                };
                let (a, b) = (at(lo), at(hi));
                near.push((a.0, a.1, t - lo, s));
                near.push((b.0, b.1, hi - t, s));
            }
        }
        for (i, j, d, shared) in near {
            let q = self.lattice_pos(i, j);
            if self.node_at(q).is_some() {
                continue; // a special node sits on it: it is no plain lattice node
            }
            // the root's corners never move, nodes on its sides only along them
            let on_root_x = q.x == 0.0 || q.x == 1.0;
            let on_root_y = q.y == 0.0 || q.y == 1.0;
            let leaves_root = (on_root_x && p.x != q.x) || (on_root_y && p.y != q.y);
            if (on_root_x && on_root_y) || leaves_root {
                continue;
            }
            let s = match mode {
                MergeMode::Warp => shared.min(self.finest_side_at(i, j)),
                _ => shared,
            };
            let r = d / s;
            if r <= mt {
                out.push(Candidate {
                    r,
                    i,
                    j,
                    node: n as u32,
                });
            }
        }
    }

    /// The smallest quality of the triangles the given leaves would get now (`-1` when one
    /// of them cannot be triangulated).
    fn leaf_quality(&self, c: u32) -> f64 {
        crate::triangulate::leaf_min_quality(self, c).unwrap_or(-1.0)
    }

    /// The smallest quality over `cells` in their current state, from the cache where a
    /// leaf's value is known.
    fn cached_min_quality(&self, cells: &[u32], qc: &mut QualityCache) -> f64 {
        cells
            .iter()
            .map(|&c| {
                qc.get(c).unwrap_or_else(|| {
                    let q = self.leaf_quality(c);
                    qc.insert(c, q);
                    q
                })
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// True when every leaf of `cells` is valid now (`check`) and, with `before`, their
    /// smallest quality now is at least `before` (less a thousandth of it: a merge that
    /// moves a node by a hair beside a sliver another merge removes does not count as
    /// lowering it); the new qualities go into the cache when the change is accepted (it
    /// is then kept), and stay out when it is not (it is then undone).
    fn accepts(
        &self,
        cells: &[u32],
        check: Check,
        before: Option<f64>,
        qc: &mut QualityCache,
    ) -> bool {
        let floor = before.map(|b| b * (1.0 - 1e-3));
        let Some(now) = self.judge(cells, check, None, floor) else {
            return false;
        };
        for (&c, q) in cells.iter().zip(now) {
            qc.insert(c, q);
        }
        true
    }

    /// The smallest quality of each leaf of `cells` (`-1` for one that cannot be
    /// triangulated), or `None` when one of them is not valid (`check`) or, with `floor`,
    /// when one's quality is below it; with the merges recorded and `extra` (a lattice key
    /// and the node it would merge with). Without `floor` nothing is measured. Every leaf
    /// is checked before any is triangulated, and triangulation stops at the first leaf
    /// below the floor: the answer is that of measuring them all.
    fn judge(
        &self,
        cells: &[u32],
        check: Check,
        extra: Option<(Key, u32)>,
        floor: Option<f64>,
    ) -> Option<Vec<f64>> {
        type Parts = (Vec<(Key, P2)>, Vec<Piece>, Vec<u32>);
        let mut parts: Vec<Parts> = Vec::with_capacity(cells.len());
        for &c in cells {
            let mut perim = Vec::with_capacity(12);
            self.perimeter_with(c, &mut perim, extra);
            let chords = self.chords(c);
            let interior = self.interior_nodes_but(c, extra.map(|e| e.1));
            let side = self.cell_box(c).size().x;
            self.check_parts(&perim, &chords, &interior, check, side)
                .ok()?;
            parts.push((perim, chords, interior));
        }
        let Some(floor) = floor else {
            return Some(Vec::new());
        };
        let mut now = Vec::with_capacity(cells.len());
        for (&c, (perim, chords, interior)) in cells.iter().zip(&parts) {
            let q = crate::triangulate::parts_min_quality(self, c, perim, chords, interior)
                .unwrap_or(-1.0);
            if q < floor {
                return None;
            }
            now.push(q);
        }
        Some(now)
    }

    /// The checks of a merge in `mode` for this partition: with an area bound (the run's or
    /// a face's own), a warp merge may not lay a chord along a side (module doc).
    fn check_of(&self, mode: MergeMode) -> Check {
        if mode == MergeMode::Warp && (self.opts.area_bounded || self.has_face_area()) {
            Check {
                chord_on_side: false,
                chords_moved: false,
            }
        } else {
            Check::of(mode)
        }
    }

    /// True when leaf `c` is still valid after a split of the quality refinement (the
    /// checks of a merge that moves chords).
    pub(crate) fn split_valid(&self, c: u32) -> bool {
        self.cell_valid(c, Check::MOVED_CHORDS)
    }

    /// True when leaf `c` is valid with the merges made so far (module doc).
    fn cell_valid(&self, c: u32, check: Check) -> bool {
        self.check_cell(c, check).is_ok()
    }

    /// [`Tree::cell_valid`] with the first reason a leaf is not valid.
    fn check_cell(&self, c: u32, check: Check) -> Result<(), &'static str> {
        let mut perim = Vec::new();
        self.perimeter(c, &mut perim);
        let side = self.cell_box(c).size().x;
        self.check_parts(
            &perim,
            &self.chords(c),
            &self.interior_nodes(c),
            check,
            side,
        )
    }

    /// [`Tree::check_cell`] of a leaf from its perimeter, chords and interior nodes as
    /// read from the tree; `side` is the leaf's side.
    fn check_parts(
        &self,
        perim: &[(Key, P2)],
        chords: &[Piece],
        interior: &[u32],
        check: Check,
        side: f64,
    ) -> Result<(), &'static str> {
        // a chord this short needs no split, so it may lie on a side whatever the check
        let unsplittable = 2.0 * crate::triangulate::refine::SIZE_FLOOR * side;
        let poly: Vec<P2> = perim.iter().map(|e| e.1).collect();
        if !is_simple_ccw(&poly) {
            return Err("perimeter not simple");
        }
        if interior
            .iter()
            .any(|&n| !point_in_polygon(self.nodes[n as usize], &poly))
        {
            return Err("interior node outside");
        }
        let m = poly.len();
        let index = |n: u32| perim.iter().position(|e| e.0 == special_key(n));
        for (ci, ch) in chords.iter().enumerate() {
            let (a, b) = (self.nodes[ch.a as usize], self.nodes[ch.b as usize]);
            if a == b {
                return Err("zero-length chord");
            }
            let mut on_perimeter = false;
            for k in 0..m {
                let (u, v) = (poly[k], poly[(k + 1) % m]);
                if (u == a && v == b) || (u == b && v == a) {
                    on_perimeter = true;
                    continue;
                }
                if segments_conflict(a, b, u, v) {
                    return Err("chord meets a side");
                }
            }
            if on_perimeter {
                if !check.chord_on_side && a.dist(b) >= unsplittable {
                    return Err("chord on a side");
                }
                continue;
            }
            // the chord leaves its end on the perimeter into the polygon
            let inside = match (index(ch.a), index(ch.b)) {
                (Some(k), _) => enters(&poly, k, b),
                (None, Some(k)) => enters(&poly, k, a),
                (None, None) => true,
            };
            if !inside {
                return Err("chord outside");
            }
            if check.chords_moved {
                for other in &chords[ci + 1..] {
                    let (c2, d2) = (self.nodes[other.a as usize], self.nodes[other.b as usize]);
                    if segments_conflict(a, b, c2, d2) {
                        return Err("chords cross");
                    }
                }
            }
        }
        Ok(())
    }
}

/// What a validity check allows and checks.
#[derive(Clone, Copy)]
struct Check {
    /// A chord may coincide with a side of the cell's polygon (a cut-off corner that
    /// became the side between two cells).
    chord_on_side: bool,
    /// Chords moved, so they must be checked against each other.
    chords_moved: bool,
}

impl Check {
    /// Lattice nodes moved: chords stay, sides move.
    const WARP: Check = Check {
        chord_on_side: true,
        chords_moved: false,
    };
    /// Crossings merged into their neighbours: chords moved too.
    const MOVED_CHORDS: Check = Check {
        chord_on_side: true,
        chords_moved: true,
    };
    /// Boundary nodes moved onto lattice nodes. A chord may come to lie on a side: it has
    /// one end at the lattice node, and the region between it and the side, cut off a
    /// corner of the cell, is of the face around the lattice node (which was on no curve),
    /// and that face goes on in the other cells at the node (each node merges once), so no
    /// face is split and none vanishes (Fig. 2.18 (a)).
    const SNAP: Check = Check {
        chord_on_side: true,
        chords_moved: true,
    };

    fn of(mode: MergeMode) -> Check {
        match mode {
            MergeMode::Snap => Check::SNAP,
            _ => Check::WARP,
        }
    }
}

/// True when the segment from vertex `k` of the counter-clockwise simple polygon `poly` to
/// `b` starts into the polygon's interior (exact).
fn enters(poly: &[P2], k: usize, b: P2) -> bool {
    let m = poly.len();
    let (prev, a, next) = (poly[(k + m - 1) % m], poly[k], poly[(k + 1) % m]);
    let left_of_next = orient(a, next, b) > 0.0;
    let left_of_prev = orient(prev, a, b) > 0.0;
    if orient(prev, a, next) >= 0.0 {
        left_of_next && left_of_prev
    } else {
        left_of_next || left_of_prev
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enters_tells_the_inside_at_convex_and_reflex_corners() {
        // an L: the corner at (1, 1) is reflex
        let l = [
            P2::new(0.0, 0.0),
            P2::new(2.0, 0.0),
            P2::new(2.0, 1.0),
            P2::new(1.0, 1.0),
            P2::new(1.0, 2.0),
            P2::new(0.0, 2.0),
        ];
        assert!(enters(&l, 0, P2::new(1.0, 0.5)), "into the convex corner");
        assert!(
            !enters(&l, 0, P2::new(-1.0, 0.5)),
            "out of the convex corner"
        );
        assert!(enters(&l, 3, P2::new(0.5, 0.5)), "into the reflex corner");
        assert!(
            enters(&l, 3, P2::new(1.5, 0.5)),
            "along the reflex corner's wide side"
        );
        assert!(
            !enters(&l, 3, P2::new(1.5, 1.5)),
            "out of the reflex corner"
        );
    }

    #[test]
    fn collapsed_pieces_keep_their_curve_parameters_in_every_leaf() {
        // the fuzz soup `pipeline/area_refinement_duplicate_node`: a circle crossing the
        // line y = 0.53125 near a cell corner, where a crossing merges into the next node of
        // its edge; the leaf beside, which holds only the piece on the crossing's other
        // side, once kept the crossing's parameter for that piece's new end
        use crate::model::Mcp;
        use qdconvert_geom::Curve;
        use qdconvert_importers::{Drawing, LengthUnit, Meta};
        let mut d = Drawing::new("soup.dxf", LengthUnit::Unitless);
        let p = P2::new;
        for (a, b) in [
            (p(2.0, 3.0), p(5.99999999, 4.00000001)),
            (p(4.0, 0.0), p(2.0, 4.0)),
            (p(2.0, 5.0), p(5.0, 0.0)),
            (p(7.0, 1.0), p(1.0, 2.0)),
            (p(2.0, 3.0), p(10.0, 10.0)),
            (p(0.0, 0.0), p(7.0, 1.0)),
        ] {
            d.add_curve(Curve::line(a, b), Meta::new("LINE", None));
        }
        d.add_curve(Curve::circle(p(2.0, 3.0), 3.0), Meta::new("CIRCLE", None));
        let healed = crate::heal::heal(&d, &Default::default()).expect("heals");
        let opts = PartitionOptions {
            default_face_mcp: Some(Mcp::Depth(3)),
            merge: MergeOptions {
                mode: MergeMode::Warp,
                tolerance: 0.3,
            },
            ..Default::default()
        };
        let t = Tree::build(&healed.model, &opts, false).expect("partitions");
        assert!(t.merge_report.collapsed > 0, "{:?}", t.merge_report);
        let mut checked = 0;
        for c in t.leaves() {
            let Some(ct) = &t.cells[c as usize].content else {
                continue;
            };
            for pc in &ct.pieces {
                let curve = &t.curves[t.edge_curve[pc.edge as usize] as usize];
                for (n, tn) in [(pc.a, pc.ta), (pc.b, pc.tb)] {
                    let off = curve.eval(tn).dist(t.nodes[n as usize]);
                    assert!(
                        off < 1e-9,
                        "leaf {c}: piece of edge {} ends at node {n} {:?}, {off:e} from its \
                         curve's point at its parameter {tn}",
                        pc.edge,
                        t.nodes[n as usize]
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }

    #[test]
    fn warp_merges_in_rounds_are_the_merges_one_by_one() {
        // a soup of crossing lines and circles: thousands of candidates, neighbours sharing
        // leaves, uniform blocks to expand; the rounds must decide every candidate as the
        // plain loop in order does
        use crate::model::Mcp;
        use qdconvert_geom::Curve;
        use qdconvert_importers::{Drawing, LengthUnit, Meta};
        let mut d = Drawing::new("soup.dxf", LengthUnit::Unitless);
        let mut u = crate::testutil::uniform(7);
        let mut p = || P2::new(100.0 * u(), 100.0 * u());
        for _ in 0..24 {
            let (a, b) = (p(), p());
            d.add_curve(Curve::line(a, b), Meta::new("LINE", None));
        }
        for _ in 0..16 {
            let c = p();
            d.add_curve(
                Curve::circle(c, 2.0 + c.x / 20.0),
                Meta::new("CIRCLE", None),
            );
        }
        let healed = crate::heal::heal(&d, &Default::default()).expect("heals");
        let opts = PartitionOptions {
            default_face_mcp: Some(Mcp::Depth(5)),
            default_edge_mcp: Some(Mcp::Depth(9)),
            merge: MergeOptions::default(),
            ..Default::default()
        };
        let mut rounds = Tree::new(&healed.model, &opts, false);
        rounds.partition().expect("partitions");
        rounds.finish_lines();
        rounds.finish_blocks();
        let mut plain = rounds.clone();
        let cands = rounds.sorted_candidates(MergeMode::Warp);
        assert!(cands.len() > 2000, "{} candidates", cands.len());
        let cells_before = rounds.cells.len();
        let refused_rounds = rounds.warp_lattice(cands.clone(), &mut QualityCache::default());
        let mut qc = QualityCache::default();
        let refused_plain: Vec<Candidate> = cands
            .into_iter()
            .filter(|&cd| plain.try_lattice(cd, MergeMode::Warp, &mut qc) == Some(false))
            .collect();
        assert!(rounds.cells.len() > cells_before, "no block was expanded");
        let key = |c: &Candidate| (c.i, c.j, c.node);
        assert_eq!(
            refused_rounds.iter().map(key).collect::<Vec<_>>(),
            refused_plain.iter().map(key).collect::<Vec<_>>()
        );
        assert!(!refused_plain.is_empty());
        let sorted = |m: &FastMap<Key, u32>| {
            let mut v: Vec<(Key, u32)> = m.iter().map(|(&k, &n)| (k, n)).collect();
            v.sort_unstable();
            v
        };
        assert_eq!(sorted(&rounds.merged), sorted(&plain.merged));
        assert!(rounds.merged.len() > 1000, "{} merged", rounds.merged.len());
        assert_eq!(rounds.merge_report, plain.merge_report);
        assert_eq!(rounds.leaves().len(), plain.leaves().len());
        for (a, b) in rounds.leaves().into_iter().zip(plain.leaves()) {
            let (ca, cb) = (&rounds.cells[a as usize], &plain.cells[b as usize]);
            assert_eq!(
                (ca.ix, ca.iy, ca.depth, ca.empty),
                (cb.ix, cb.iy, cb.depth, cb.empty)
            );
        }
    }

    #[test]
    fn options_validate_the_tolerance() {
        assert!(MergeOptions::default().validate().is_ok());
        assert!(MergeOptions::off().validate().is_ok());
        for t in [0.5, -0.1, f64::NAN] {
            let o = MergeOptions {
                mode: MergeMode::Warp,
                tolerance: t,
            };
            assert!(o.validate().is_err(), "{t}");
        }
    }
}
