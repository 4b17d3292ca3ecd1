//! Local repair of the triangles the cells could not make good: Delaunay refinement
//! (Ruppert 1995, as in Shewchuk's Triangle) of a small patch of the finished mesh, across
//! the cell sides.
//!
//! The thesis meshes every cell on its own (§2.1.2); its quality bound (eq. 2.4) holds in a
//! leaf whose nodes merged (Condition 2.1.1), and its future work asks what to do where it
//! does not. The per-leaf refinement ([`crate::triangulate::refine`]) fixes most of those
//! leaves inside their own box, but an angle between a chord and a cell side (a curve
//! crossing a side at a shallow angle, a crossing a hair from a model vertex) is an input
//! angle for the leaf: no point inside the cell can remove it. On the finished mesh the cell
//! sides are only edges, so what is left is repaired here, locally:
//!
//! 1. every triangle with an angle below [`RefineOptions::min_angle`](crate::triangulate::RefineOptions)
//!    is a seed, worst first (ties by index, so the result is deterministic);
//! 2. its *patch* is the triangles sharing a node with it; after each try that does not
//!    reach the bound it grows by a ring and by the triangles beyond the outer sides the
//!    refinement needed to split (up to [`MAX_TRIES`] tries and [`MAX_PATCH`] triangles),
//!    all of one subdomain (`--partitions` interfaces stay straight)
//!    and none taken by an earlier patch of the round;
//! 3. the patch keeps its outer boundary (every node and side of it, so the mesh around
//!    stays conforming; a side with no triangle beyond it, on the mesh's boundary, may be
//!    split on its curve), its model vertices, and its line elements and surface
//!    interfaces as constraints; its free nodes (on a surface, no triangle outside the
//!    patch) are dropped, and so is a node on a curve a hair from the next node of its
//!    curve (the two line elements become one, whose chord passes within
//!    [`DROP_SAGITTA`] of its length from the dropped node), and from the third round on
//!    a node of the seed on a straight run of its curve wherever it lies along it
//!    ([`DROP_STRAIGHT`]: a narrow rectangle of a trace's strip opens);
//! 4. the kept points and constraints are triangulated (constrained Delaunay, in a frame
//!    of about unit size, so the result does not depend on the model's scale) and
//!    refined: the worst triangle below the bound gets its circumcentre (after those, the
//!    largest above the area bound of the old triangle its centroid lies in: the patch's
//!    free nodes are gone, and without this a patch on the disk at `--max-area 2e-6` made
//!    triangles above the bound and was refused, leaving a 20.3° triangle), unless that
//!    encroaches a constraint (lies in its diametral circle, or behind it as seen from the
//!    triangle, as Triangle treats it): a line element is then split at the point of its
//!    curve as far from both its ends (so every new node on a curve lies on the exact
//!    curve and halves the element whatever the parametrisation), while a triangle whose
//!    circumcentre encroaches a fixed outer side is left (and the next try grows the patch
//!    beyond that side); angles between two constraints are input angles and are left
//!    (unless the triangle is above the area bound).
//!    The surface of every new triangle comes from the constraints' sides, spread across
//!    the other edges; a contradiction refuses the patch;
//! 5. the new triangles replace the patch only when they tile it exactly (their outer
//!    sides are its outer constraints) and are better: a smallest angle larger than the
//!    patch's and no more triangles below the bound, or else a patch whose smallest angle
//!    was below [`NEAR_BOUND`] of the bound and no longer is (a 9.3° triangle in a trace's
//!    strip became two of 19.8° there, which the count alone refused). Such a patch is
//!    taken only in a round with the most tries; before, the seed waits, and a later
//!    seed's patch or its own larger one may lift it without more below the bound (on the
//!    disk at 28° and 1e-4, a 19.4° → 26.2° patch taken in the second round left a 26.4°
//!    and a 27.9° triangle that no later patch could mend; waiting, a 25.1° seed's patch
//!    of the same round took the 19.4° triangle in and reached 28.2°). Each takes the cell
//!    depth of the old triangle its centroid lies in.
//!
//! Rounds repeat this on what is left (at most [`MAX_ROUNDS`]); a round lets a seed's
//! patch grow by two more tries than the last (2, 4, then [`MAX_TRIES`]) and spend more
//! work ([`SEED_WORK`]), so every seed is tried cheaply before any gets a large patch. A
//! seed none of whose patches was better is given up, unless a patch could not grow over
//! a triangle an earlier patch of the round had taken: it is tried again in the next round,
//! when those triangles are ordinary ones (on a 5 000-trace board, a free node 3e-7 below a
//! trace's side left two 0.005° triangles whose patches could not reach around it, the
//! triangles beside it taken by a neighbouring seed's patch of the same round).
//!
//! # In parallel
//!
//! Within a round the seeds are taken in order, and a seed depends on the earlier ones
//! only through the triangles their patches took (a patch grows over none of them) and
//! through the work spent. Its tries read which triangles are taken only around its
//! largest patch (the triangles sharing a node with it), and they spend work against their
//! own span, so the seeds are tried ahead in parallel, [`SEED_BATCH`] at a time, against the
//! patches taken before the batch; then, in order, a seed's outcome is kept when no
//! triangle around its largest patch was taken in the batch and the work left had its whole
//! span; otherwise it is tried again there, against what is taken by then. The outcome of
//! every seed is thus the one the seeds one by one give, for any number of threads
//! (one thread tries one seed at a time; the unit test compares both).
//!
//! Guarantees: the mesh stays conforming and classified (the checks after it verify this),
//! every node on a model curve lies on the curve, line elements stay chains in curve order,
//! the number of triangles below [`NEAR_BOUND`] of the bound never grows, and that below
//! the bound grows only by triangles within a quarter of it; the result is that of the
//! seeds taken one by one on the deterministic mesh, so it is the same for any number of
//! threads. Bounded: at
//! most `32 + 4 n` points per patch of `n` triangles, [`MAX_ROUNDS`] rounds, and a work
//! budget for the whole mesh ([`WORK_PER_TRIANGLE`]), whose exhaustion is reported.

use crate::classify::Tags;
use crate::model::Model;
use crate::quadtree::{FastMap, FastSet};
use crate::quality::{min_angle, quality};
use crate::triangulate::refine::{circumcentre, is_face, smallest_corner};
use qdconvert_exporters::{EntityRef, Mesh};
use qdconvert_geom::P2;
use serde::{Deserialize, Serialize};
use spade::{ConstrainedDelaunayTriangulation, Point2, PositionInTriangulation, Triangulation};
use std::collections::BTreeMap;

/// Rounds of patches over the whole mesh.
pub const MAX_ROUNDS: usize = 5;

/// Tries per seed: the patch starts as the triangles around the seed and grows by a ring,
/// or toward the outer sides the last try needed to split, after each try.
pub const MAX_TRIES: usize = 6;

/// Largest patch, triangles.
pub const MAX_PATCH: usize = 600;

/// A node on a curve is dropped (its two line elements joined) when it is closer than this
/// share of the longer of the two to its neighbour on the curve, and the joined chord passes
/// within [`DROP_SAGITTA`] of its length from it.
pub const DROP_NEAR: f64 = 0.25;

/// See [`DROP_NEAR`].
pub const DROP_SAGITTA: f64 = 0.05;

/// From the third round on, a node of the seed triangle on a curve is dropped wherever it
/// lies between its two neighbours when it is within this share of their distance from the
/// chord between them (the curve runs straight there, so the joined element is the curve):
/// a rectangle of a trace's strip cut by two grid lines closer than the strip is wide
/// opens this way. The first rounds keep those nodes, so what they can mend is mended with
/// the boundary's own spacing.
pub const DROP_STRAIGHT: f64 = 1e-9;

/// Work budget of the whole repair: triangles visited by the patches' scans, per triangle
/// of the mesh (plus four million), so a drawing full of unfixable spots cannot make the
/// repair take longer than a small multiple of the meshing.
pub const WORK_PER_TRIANGLE: usize = 50;

/// Work budget of one seed (all its tries) in the last rounds, in the same units; the
/// first rounds give an eighth, a quarter, a half of it, so every seed gets a cheap try
/// before hopeless ones (two curves a hair apart) can use up the budget.
pub const SEED_WORK: usize = 200_000;

/// A patch may leave more triangles below the bound than it had when its smallest angle
/// rises from below this share of the bound to at least it (module doc, step 5): 15° at
/// the default 20°, the smallest angle the quality target asks for, where the share below
/// 20° is what it counts.
pub const NEAR_BOUND: f64 = 0.75;

/// Worst places left, listed in the report.
const WORST_LISTED: usize = 8;

/// What the repair did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RepairReport {
    /// The angle bound, degrees (0: off).
    pub min_angle: f64,
    /// Triangles below the bound before the repair.
    pub below_before: usize,
    /// Triangles below the bound after it.
    pub below_after: usize,
    /// Patches replaced.
    pub patches: usize,
    /// Seeds none of whose patches was better (the triangles there kept as they were).
    pub refused: usize,
    /// Seeds left at an input angle (between two model curves or line elements).
    pub input_angle: usize,
    /// Triangles removed.
    pub removed: usize,
    /// Triangles made.
    pub made: usize,
    /// Steiner points inserted.
    pub steiner: usize,
    /// Line elements split on their curve.
    pub curve_splits: usize,
    /// Nodes on curves dropped a hair from their neighbour.
    pub dropped_curve_nodes: usize,
    /// Rounds run.
    pub rounds: usize,
    /// True when the work budget ([`WORK_PER_TRIANGLE`]) stopped the repair early.
    #[serde(default)]
    pub budget_reached: bool,
    /// The worst triangles left below the bound: centroid x, y and smallest angle (degrees).
    pub worst_left: Vec<[f64; 3]>,
}

/// Node → triangles, compressed.
struct Incidence {
    start: Vec<u32>,
    tris: Vec<u32>,
}

impl Incidence {
    fn new(mesh: &Mesh) -> Incidence {
        let n = mesh.nodes.len();
        let mut start = vec![0u32; n + 1];
        for t in &mesh.triangles {
            for &v in t {
                start[v as usize + 1] += 1;
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut tris = vec![0u32; start[n] as usize];
        for (i, t) in mesh.triangles.iter().enumerate() {
            for &v in t {
                tris[fill[v as usize] as usize] = i as u32;
                fill[v as usize] += 1;
            }
        }
        Incidence { start, tris }
    }

    fn of(&self, v: u32) -> &[u32] {
        &self.tris[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }
}

fn pos(mesh: &Mesh, v: u32) -> P2 {
    let p = mesh.nodes[v as usize];
    P2::new(p[0], p[1])
}

fn n2(p: P2) -> f64 {
    p.dot(p)
}

fn key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The smallest angle of triangle `t` is below `theta` (cheap test: the angle opposite the
/// shortest side, by the law of cosines).
fn below(mesh: &Mesh, t: [u32; 3], cos_theta: f64) -> bool {
    below_at(t.map(|v| pos(mesh, v)), cos_theta)
}

/// [`below`] for a triangle given by its corners.
fn below_at([a, b, c]: [P2; 3], cos_theta: f64) -> bool {
    // scaled to about unit size: squares of lengths stay normal numbers at any scale
    let (u, v, w) = (b - c, c - a, a - b);
    let m = [u.x, u.y, v.x, v.y]
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    if !(m > 0.0) {
        return true;
    }
    let k = 1.0 / m;
    let (la, lb, lc) = (n2(u * k), n2(v * k), n2(w * k));
    let (s, p, q) = if la <= lb && la <= lc {
        (la, lb, lc)
    } else if lb <= lc {
        (lb, lc, la)
    } else {
        (lc, la, lb)
    };
    if !(p > 0.0 && q > 0.0) {
        return true;
    }
    (p + q - s) / (2.0 * (p * q).sqrt()) > cos_theta
}

/// The curve of each curve tag, with the edge's parameter range.
struct Curves<'a> {
    model: &'a Model,
    edge_of: FastMap<u32, usize>,
}

impl Curves<'_> {
    /// The point of the curve of `tag` between the nodes `a` (at the edge's start when it
    /// is a model vertex) and `b` (at its end when it is one) that is as far from both:
    /// found by bisection on the parameter, so it halves the line element whatever the
    /// parametrisation (a polyline's segments of very different lengths, a NURBS), where
    /// the parameter midpoint can fall a hair from one end. `None` for a tag without a
    /// model edge (the air box) or when the curve's point is not a sensible midpoint.
    fn midpoint(&self, tag: u32, pa: P2, a_vertex: bool, pb: P2, b_vertex: bool) -> Option<P2> {
        let chord = pa.mid(pb);
        let &e = self.edge_of.get(&tag)?;
        let edge = &self.model.edges[e];
        let curve = &self.model.curves[edge.curve.0 as usize];
        let (lo, hi) = (edge.t0.min(edge.t1), edge.t0.max(edge.t1));
        let ta = if a_vertex {
            edge.t0
        } else {
            curve.closest(pa).0.clamp(lo, hi)
        };
        let tb = if b_vertex {
            edge.t1
        } else {
            curve.closest(pb).0.clamp(lo, hi)
        };
        // |P(t) - a|² - |P(t) - b|²: negative at a's end, positive at b's
        let side = |t: f64| {
            let p = curve.eval(t);
            let (u, v) = (p - pa, p - pb);
            u.dot(u) - v.dot(v)
        };
        let m = if side(ta) <= 0.0 && side(tb) >= 0.0 {
            let (mut lo, mut hi) = (ta, tb);
            for _ in 0..64 {
                let mid = 0.5 * (lo + hi);
                if mid == lo || mid == hi {
                    break;
                }
                if side(mid) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            curve.eval(0.5 * (lo + hi))
        } else {
            curve.eval(0.5 * (ta + tb))
        };
        let len = pa.dist(pb);
        let ok = m.x.is_finite()
            && m.y.is_finite()
            && m.dist(chord) < 0.5 * len
            && m.dist(pa) > 0.1 * len
            && m.dist(pb) > 0.1 * len;
        ok.then_some(m)
    }
}

/// A point of a patch: a kept node of the mesh or a new one.
#[derive(Clone, Copy)]
struct Pt {
    /// Position in the model.
    p: P2,
    /// Position in the patch's frame ([`Frame`]), where it is triangulated.
    q: P2,
    /// The mesh node, `None` for a new point.
    node: Option<u32>,
    /// Classification of a new point.
    entity: EntityRef,
    /// On a model vertex (keeps the curve parameter at the edge's end).
    vertex: bool,
}

/// The frame a patch is triangulated in: its nodes' box moved to the origin and scaled by
/// a power of two to about unit size, so the triangulation sees the same numbers at any
/// scale of the model (and none below what it accepts).
struct Frame {
    o: P2,
    k: f64,
}

impl Frame {
    fn of(pts: impl Iterator<Item = P2>) -> Frame {
        let mut lo = P2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = P2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in pts {
            lo = P2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = P2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        let ext = (hi.x - lo.x).max(hi.y - lo.y);
        let k = if ext > 0.0 && ext.is_finite() {
            2f64.powi(-(ext.log2().floor() as i32))
        } else {
            1.0
        };
        Frame { o: lo, k }
    }

    fn to(&self, p: P2) -> P2 {
        (p - self.o) * self.k
    }

    fn from(&self, q: P2) -> P2 {
        self.o + q * (1.0 / self.k)
    }
}

/// A constraint segment of a patch.
#[derive(Clone, Copy)]
struct Seg {
    a: usize,
    b: usize,
    /// The line element it is (a piece of), oriented from `a` to `b` with the curve;
    /// `None` for the patch's other outer sides and surface interfaces.
    line: Option<usize>,
    /// On the patch's outer boundary.
    outer: bool,
    /// Never split: an outer side with triangles beyond it.
    fixed: bool,
    /// Surface on its left (`None`: outside the patch).
    left: Option<u32>,
    /// Surface on its right.
    right: Option<u32>,
}

/// A new triangle of a patch: patch point indices, surface, depth, subdomain.
type NewTri = ([usize; 3], u32, u8, u32);

/// A patch's replacement.
struct Replacement {
    /// Old triangles removed.
    removed: Vec<u32>,
    /// The patch's points (new ones get mesh nodes when it is applied).
    pts: Vec<Pt>,
    /// New triangles (patch point indices) with their surface, depth and subdomain.
    tris: Vec<NewTri>,
    /// Line elements changed: old line index → its nodes from start to end (patch point
    /// indices); an empty list removes the line (joined into the one before it).
    lines: Vec<(usize, Vec<usize>)>,
    steiner: usize,
    splits: usize,
    dropped: usize,
    /// Mesh nodes the patch no longer uses.
    dropped_nodes: Vec<u32>,
    /// No more triangles below the bound than the patch had (false: taken only because
    /// its smallest angle left the band below [`NEAR_BOUND`] of the bound).
    counted: bool,
}

/// Shared per-round context.
struct Ctx<'a> {
    mesh: &'a Mesh,
    inc: &'a Incidence,
    line_of: &'a FastMap<(u32, u32), usize>,
    curves: &'a Curves<'a>,
    theta: f64,
    /// The area bound of the leaves' refinement: no patch may leave a triangle above it.
    area: crate::triangulate::refine::AreaBound,
    /// The faces' own area bounds (`max_area`), model units, by surface tag.
    surface_area: &'a FastMap<u32, f64>,
    /// The seeds' nodes on straight runs of their curves may be dropped
    /// ([`DROP_STRAIGHT`]): in the rounds after the first two.
    drop_straight: bool,
}

/// Every line element of `mesh` by its two nodes ([`key`]).
fn line_index(mesh: &Mesh) -> FastMap<(u32, u32), usize> {
    mesh.lines
        .iter()
        .enumerate()
        .map(|(i, l)| (key(l[0], l[1]), i))
        .collect()
}

/// Repairs `mesh` of `model` in place (module doc). `theta` is the angle bound in degrees;
/// `area` the refinement's area bound, which every remeshed patch keeps.
pub(crate) fn repair(
    model: &Model,
    tags: &Tags,
    mesh: &mut Mesh,
    theta: f64,
    area: crate::triangulate::refine::AreaBound,
) -> RepairReport {
    let batch = if rayon::current_num_threads() > 1 {
        SEED_BATCH
    } else {
        1
    };
    let budget = WORK_PER_TRIANGLE * mesh.triangles.len() + 4_000_000;
    repair_in_batches(model, tags, mesh, theta, area, batch, budget).0
}

/// [`repair`] with the seeds of a round tried `batch_len` at a time (module doc, "In
/// parallel") and a work budget of `budget`; the result is the same for any `batch_len`.
/// Also returns how many seeds were tried again in order.
fn repair_in_batches(
    model: &Model,
    tags: &Tags,
    mesh: &mut Mesh,
    theta: f64,
    area: crate::triangulate::refine::AreaBound,
    batch_len: usize,
    budget: usize,
) -> (RepairReport, usize) {
    let mut report = RepairReport {
        min_angle: theta,
        ..RepairReport::default()
    };
    let mut retried = 0;
    if !(theta > 0.0) || mesh.triangles.is_empty() || mesh.is_quadratic() {
        return (report, retried);
    }
    let curves = Curves {
        model,
        edge_of: tags.edge_of_tag(),
    };
    let surface_area: FastMap<u32, f64> = model
        .faces
        .iter()
        .enumerate()
        .filter_map(|(f, face)| {
            let a = face.attrs.max_area?;
            let tag = tags.surface(crate::quadtree::Label::Face(f as u32));
            (tag != 0).then_some((tag, a))
        })
        .collect();
    // every triangle below the bound with its smallest angle, in triangle order (in
    // parallel; the order does not depend on the threads); a triangle whose quality is
    // above the most a triangle with an angle below the bound can have is not looked at
    let bound = Bound::new(theta);
    let scan = |mesh: &Mesh| -> Vec<(f64, u32)> {
        use rayon::prelude::*;
        (0..mesh.triangles.len())
            .into_par_iter()
            .filter_map(|i| bound.bad(mesh, i))
            .collect()
    };
    let mut bad = scan(mesh);
    report.below_before = bad.len();
    let mut dropped: Vec<u32> = Vec::new();
    // seeds given up, by their nodes (nodes keep their numbers until the end of the repair)
    let mut failed: FastSet<[u32; 3]> = FastSet::default();
    let mut work = 0usize;
    'rounds: for round in 0..MAX_ROUNDS {
        // small patches first, for every seed; larger ones in later rounds for what is left
        let tries = (2 + 2 * round).min(MAX_TRIES);
        let mut deferred = false;
        let mut seeds: Vec<(f64, u32)> = bad
            .iter()
            .copied()
            .filter(|&(_, i)| !failed.contains(&sorted3(mesh.triangles[i as usize])))
            .collect();
        if seeds.is_empty() {
            break;
        }
        report.rounds += 1;
        seeds.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let inc = Incidence::new(mesh);
        let line_of = line_index(mesh);
        let ctx = Ctx {
            mesh,
            inc: &inc,
            line_of: &line_of,
            curves: &curves,
            theta,
            area,
            surface_area: &surface_area,
            drop_straight: round >= 2,
        };
        let mut taken = vec![false; mesh.triangles.len()];
        // the batch in which each triangle was taken (0: not in the current one)
        let mut taken_in = vec![0u32; mesh.triangles.len()];
        let mut reps: Vec<Replacement> = Vec::new();
        let span = SEED_WORK >> (3 - round.min(3));
        'batches: for (b, batch) in seeds.chunks(batch_len.max(1)).enumerate() {
            let stamp = b as u32 + 1;
            // every seed of the batch tried against the patches taken before the batch
            let ahead: Vec<Option<Outcome>> = {
                use rayon::prelude::*;
                let taken = &taken;
                batch
                    .par_iter()
                    .map(|&(_, seed)| {
                        (!taken[seed as usize]).then(|| try_seed(&ctx, seed, taken, tries, span))
                    })
                    .collect()
            };
            for (&(_, seed), outcome) in batch.iter().zip(ahead) {
                if taken[seed as usize] {
                    continue;
                }
                if work > budget {
                    report.budget_reached = true;
                    if reps.is_empty() {
                        break 'rounds;
                    }
                    break 'batches;
                }
                // the outcome holds when it had the whole span of work and no patch taken
                // in this batch lies around it (those are all it read of `taken`)
                let outcome = match outcome {
                    Some(o)
                        if work + span <= budget
                            && !o.around(&ctx).any(|t| taken_in[t as usize] == stamp) =>
                    {
                        o
                    }
                    _ => {
                        retried += 1;
                        try_seed(&ctx, seed, &taken, tries, span.min(budget - work))
                    }
                };
                work += outcome.work;
                let t = mesh.triangles[seed as usize];
                if outcome.input_angle {
                    report.input_angle += 1;
                    failed.insert(sorted3(t));
                    continue;
                }
                match outcome.best {
                    // a patch that leaves more triangles below the bound waits for a round
                    // with the most tries (module doc, step 5)
                    Some((_, rep)) if !rep.counted && tries < MAX_TRIES => deferred = true,
                    Some((_, rep)) => {
                        for &t in &rep.removed {
                            taken[t as usize] = true;
                            taken_in[t as usize] = stamp;
                        }
                        reps.push(rep);
                    }
                    None if tries < MAX_TRIES || (outcome.hemmed && round + 1 < MAX_ROUNDS) => {
                        deferred = true
                    }
                    None => {
                        report.refused += 1;
                        failed.insert(sorted3(t));
                    }
                }
            }
        }
        if reps.is_empty() && !deferred {
            break;
        }
        for r in &reps {
            report.patches += 1;
            report.removed += r.removed.len();
            report.made += r.tris.len();
            report.steiner += r.steiner;
            report.curve_splits += r.splits;
            report.dropped_curve_nodes += r.dropped;
        }
        if !reps.is_empty() {
            let rewritten = apply(mesh, reps, &mut dropped);
            bad = rescan(mesh, &bad, &rewritten, &bound);
            debug_assert_eq!(bad, scan(mesh), "the rescan after a repair round");
        }
    }
    report.below_after = bad.len();
    bad.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    report.worst_left = bad
        .iter()
        .take(WORST_LISTED)
        .map(|&(ang, i)| {
            let [a, b, c] = mesh.triangles[i as usize].map(|v| pos(mesh, v));
            let g = (a + b + c) * (1.0 / 3.0);
            [g.x, g.y, ang]
        })
        .collect();
    remove_nodes(mesh, dropped);
    (report, retried)
}

/// Seeds of a round tried ahead in parallel at a time, before their outcomes are taken
/// in order (module doc, "In parallel").
const SEED_BATCH: usize = 256;

/// What one seed's patches gave.
struct Outcome {
    /// The seed's smallest angle is an input angle (nothing tried).
    input_angle: bool,
    /// The best patch remeshed, with its smallest angle.
    best: Option<(f64, Replacement)>,
    /// Work spent.
    work: usize,
    /// The largest patch tried.
    patch: Vec<u32>,
    /// A patch could not grow over a triangle of its subdomain because an earlier patch
    /// of the round had taken it: the seed is tried again in the next round, when that
    /// patch's triangles are ordinary ones.
    hemmed: bool,
}

impl Outcome {
    /// The triangles whose `taken` state the tries read: every triangle sharing a node
    /// with the largest patch (the rings [`grow`] looked at and the triangles beyond the
    /// sides [`beyond`] looked at are among them).
    fn around<'a>(&'a self, ctx: &'a Ctx) -> impl Iterator<Item = u32> + 'a {
        self.patch.iter().flat_map(move |&t| {
            ctx.mesh.triangles[t as usize]
                .into_iter()
                .flat_map(move |v| ctx.inc.of(v).iter().copied())
        })
    }
}

/// The tries of one seed (module doc, step 2): patches grown ring by ring, each remeshed,
/// until one reaches the bound, `tries` are made, the patch is too large or `span` work
/// is spent. Reads `taken` only for the triangles around its largest patch
/// ([`Outcome::around`]).
fn try_seed(ctx: &Ctx, seed: u32, taken: &[bool], tries: usize, span: usize) -> Outcome {
    let mut out = Outcome {
        input_angle: false,
        best: None,
        work: 0,
        patch: vec![seed],
        hemmed: false,
    };
    if input_angle(ctx, ctx.mesh.triangles[seed as usize]) {
        out.input_angle = true;
        return out;
    }
    let mut blocked: Vec<(u32, u32)> = Vec::new();
    for _ in 0..tries {
        // grow by a ring, and toward the outer sides the last try could not split
        let toward =
            !blocked.is_empty() && beyond(ctx, &mut out.patch, taken, &blocked, &mut out.hemmed);
        let grown = grow(ctx, &mut out.patch, taken, &mut out.hemmed) || toward;
        if !grown || out.patch.len() > MAX_PATCH || out.work > span {
            break;
        }
        blocked.clear();
        if let Some((score, rep)) = remesh(ctx, &out.patch, &mut blocked, &mut out.work, span) {
            let done = score >= ctx.theta;
            if out.best.as_ref().is_none_or(|b| score > b.0) {
                out.best = Some((score, rep));
            }
            if done {
                break;
            }
        }
    }
    out
}

/// The angle bound of the repair and the test of a triangle against it.
struct Bound {
    /// Cosine of the bound.
    cos_theta: f64,
    /// Above this quality no triangle has an angle below the bound ([`quality_ceiling`],
    /// with a margin for rounding).
    q_cut: f64,
}

impl Bound {
    fn new(theta: f64) -> Bound {
        Bound {
            cos_theta: theta.to_radians().cos(),
            q_cut: quality_ceiling(theta) * (1.0 + 1e-9),
        }
    }

    /// Triangle `i` with its smallest angle when that is below the bound; its stored
    /// quality, where the mesh has one, spares the test when it is above the ceiling.
    fn bad(&self, mesh: &Mesh, i: usize) -> Option<(f64, u32)> {
        let high = mesh.triangle_quality.len() == mesh.triangles.len()
            && mesh.triangle_quality[i] > self.q_cut;
        let t = mesh.triangles[i];
        if high || !below(mesh, t, self.cos_theta) {
            return None;
        }
        let [a, b, c] = t.map(|v| pos(mesh, v));
        Some((min_angle(a, b, c), i as u32))
    }
}

/// The largest quality Q (thesis eq. 3.1) of a triangle whose smallest angle is `theta`
/// degrees (at most 60): the isosceles one with that apex, `√3 sin θ / (2 − cos θ)`. With
/// angles α ≤ β ≤ γ, `Q = 2√3 sin α sin β sin γ / (sin²α + sin²β + sin²γ)`, which for a
/// fixed α is largest at β = γ; and that is increasing in α, so a triangle above this
/// quality has every angle above `theta`.
fn quality_ceiling(theta: f64) -> f64 {
    let t = theta.min(60.0).to_radians();
    3f64.sqrt() * t.sin() / (2.0 - t.cos())
}

/// A triangle's nodes, sorted.
fn sorted3(t: [u32; 3]) -> [u32; 3] {
    let mut s = t;
    s.sort_unstable();
    s
}

/// The triangle's smallest angle lies between two line elements (a sharp corner of the
/// drawing, or two curves meeting): no remeshing can open it.
fn input_angle(ctx: &Ctx, t: [u32; 3]) -> bool {
    let k = smallest_corner(t.map(|v| pos(ctx.mesh, v))).0;
    let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
    ctx.line_of.contains_key(&key(a, b)) && ctx.line_of.contains_key(&key(a, c))
}

/// Adds to the patch the triangles beyond its outer sides `sides` (of the seed's
/// subdomain and not taken; `hemmed` is set when one was left because it was taken).
/// False when nothing could be added.
fn beyond(
    ctx: &Ctx,
    patch: &mut Vec<u32>,
    taken: &[bool],
    sides: &[(u32, u32)],
    hemmed: &mut bool,
) -> bool {
    let part = ctx.mesh.triangle_partition[patch[0] as usize];
    let set: FastSet<u32> = patch.iter().copied().collect();
    let mut add: Vec<u32> = sides
        .iter()
        .flat_map(|&(a, b)| {
            ctx.inc
                .of(a)
                .iter()
                .copied()
                .filter(move |&t| ctx.mesh.triangles[t as usize].contains(&b))
        })
        .filter(|&t| ctx.mesh.triangle_partition[t as usize] == part && !set.contains(&t))
        .filter(|&t| {
            *hemmed |= taken[t as usize];
            !taken[t as usize]
        })
        .collect();
    add.sort_unstable();
    add.dedup();
    let grew = !add.is_empty();
    patch.extend(add);
    grew
}

/// Adds the next ring to the patch: every triangle sharing a node with it, of the seed's
/// subdomain and not taken (`hemmed` is set when one was left because it was taken).
/// False when nothing could be added.
fn grow(ctx: &Ctx, patch: &mut Vec<u32>, taken: &[bool], hemmed: &mut bool) -> bool {
    let part = ctx.mesh.triangle_partition[patch[0] as usize];
    let mut set: FastSet<u32> = patch.iter().copied().collect();
    let before = patch.len();
    let mut add = Vec::new();
    for &t in patch.iter() {
        for &v in &ctx.mesh.triangles[t as usize] {
            for &u in ctx.inc.of(v) {
                if ctx.mesh.triangle_partition[u as usize] != part {
                    continue;
                }
                if taken[u as usize] {
                    // (a patch never holds a taken triangle)
                    *hemmed = true;
                } else if set.insert(u) {
                    add.push(u);
                }
            }
        }
    }
    add.sort_unstable();
    patch.extend(add);
    patch.len() > before
}

/// Remeshes `patch`: the new triangles and their smallest angle, when they are better than
/// the patch's (module doc).
fn remesh(
    ctx: &Ctx,
    patch: &[u32],
    blocked: &mut Vec<(u32, u32)>,
    work: &mut usize,
    limit: usize,
) -> Option<(f64, Replacement)> {
    let mesh = ctx.mesh;
    let theta = ctx.theta;
    let cos_theta = theta.to_radians().cos();
    let in_patch: FastSet<u32> = patch.iter().copied().collect();
    let old: Vec<[P2; 3]> = patch
        .iter()
        .map(|&t| mesh.triangles[t as usize].map(|v| pos(mesh, v)))
        .collect();
    let old_min = old
        .iter()
        .map(|t| min_angle(t[0], t[1], t[2]))
        .fold(f64::INFINITY, f64::min);
    let old_below = patch
        .iter()
        .filter(|&&t| below(mesh, mesh.triangles[t as usize], cos_theta))
        .count();
    // directed sides of the patch's triangles, with the surface on their left
    let mut left: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for &t in patch {
        let tri = mesh.triangles[t as usize];
        for k in 0..3 {
            left.insert(
                (tri[k], tri[(k + 1) % 3]),
                mesh.triangle_surface[t as usize],
            );
        }
    }
    let mesh_uses = |a: u32, b: u32| {
        ctx.inc
            .of(a)
            .iter()
            .filter(|&&t| mesh.triangles[t as usize].contains(&b))
            .count()
    };
    // constraints: the patch's outer sides, line elements, surface interfaces; oriented
    // with their curve (else with the patch on their left), with the surfaces beside them
    struct Con {
        a: u32,
        b: u32,
        line: Option<usize>,
        outer: bool,
        fixed: bool,
        left: Option<u32>,
        right: Option<u32>,
    }
    let mut cons: Vec<Con> = Vec::new();
    for (&(a, b), &s) in &left {
        let rev = left.get(&(b, a)).copied();
        if rev.is_some() && a > b {
            continue;
        }
        let line = ctx.line_of.get(&key(a, b)).copied();
        let outer = rev.is_none();
        if !(outer || line.is_some() || rev != Some(s)) {
            continue;
        }
        let (u, v) = line.map_or((a, b), |l| (mesh.lines[l][0], mesh.lines[l][1]));
        let (lft, rgt) = if (u, v) == (a, b) {
            (Some(s), rev)
        } else {
            (rev, Some(s))
        };
        // an outer side may be split only where no triangle lies beyond it
        let fixed = outer && !(line.is_some() && mesh_uses(a, b) == 1);
        cons.push(Con {
            a: u,
            b: v,
            line,
            outer,
            fixed,
            left: lft,
            right: rgt,
        });
    }
    let mut nodes: Vec<u32> = patch
        .iter()
        .flat_map(|&t| mesh.triangles[t as usize])
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    let enclosed = |v: u32| ctx.inc.of(v).iter().all(|t| in_patch.contains(t));
    let mut on_cons: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (i, c) in cons.iter().enumerate() {
        on_cons.entry(c.a).or_default().push(i);
        on_cons.entry(c.b).or_default().push(i);
    }
    // nodes on curves a hair from their neighbour, and the seed's nodes on straight runs
    // of their curves: dropped, their two lines joined
    let seed = mesh.triangles[patch[0] as usize];
    let mut drop: FastSet<u32> = FastSet::default();
    let mut joined: Vec<(usize, usize)> = Vec::new(); // (kept constraint, removed constraint)
    let mut dead: FastSet<usize> = FastSet::default();
    for &v in &nodes {
        if mesh.node_entity[v as usize].dim != 1 || !enclosed(v) {
            continue;
        }
        let Some(cs) = on_cons.get(&v) else { continue };
        if cs.len() != 2 || cs.iter().any(|i| dead.contains(i)) {
            continue;
        }
        let (c0, c1) = (&cons[cs[0]], &cons[cs[1]]);
        let (Some(l0), Some(l1)) = (c0.line, c1.line) else {
            continue;
        };
        if mesh.line_curve[l0] != mesh.line_curve[l1]
            || c0.fixed
            || c1.fixed
            || c0.outer != c1.outer
        {
            continue;
        }
        // the two along the curve: (a, v) then (v, b)
        let (first, second) = if c0.b == v && c1.a == v {
            (cs[0], cs[1])
        } else if c1.b == v && c0.a == v {
            (cs[1], cs[0])
        } else {
            continue;
        };
        let (a, b) = (cons[first].a, cons[second].b);
        if a == b || drop.contains(&a) || drop.contains(&b) {
            continue;
        }
        let (pa, pv, pb) = (pos(mesh, a), pos(mesh, v), pos(mesh, b));
        let (da, db) = (pa.dist(pv), pv.dist(pb));
        let near = da.min(db) < DROP_NEAR * da.max(db);
        let off = crate::geometry::dist_to_segment(pv, pa, pb);
        let sag = off <= DROP_SAGITTA * pa.dist(pb);
        // a node of the seed on a straight run of its curve, wherever it lies along it
        let straight = ctx.drop_straight && seed.contains(&v) && off <= DROP_STRAIGHT * pa.dist(pb);
        if ((near && sag) || straight) && !ctx.line_of.contains_key(&key(a, b)) {
            drop.insert(v);
            dead.insert(first);
            dead.insert(second);
            joined.push((first, second));
        }
    }
    let keep = |v: u32| {
        !drop.contains(&v)
            && (!enclosed(v) || mesh.node_entity[v as usize].dim < 2 || on_cons.contains_key(&v))
    };
    let frame = Frame::of(nodes.iter().map(|&v| pos(mesh, v)));
    let mut pts: Vec<Pt> = Vec::new();
    let mut local: FastMap<u32, usize> = FastMap::default();
    for &v in &nodes {
        if keep(v) {
            local.insert(v, pts.len());
            pts.push(Pt {
                p: pos(mesh, v),
                q: frame.to(pos(mesh, v)),
                node: Some(v),
                entity: mesh.node_entity[v as usize],
                vertex: mesh.node_entity[v as usize].dim == 0,
            });
        }
    }
    let seg_of = |c: &Con, a: u32, b: u32| Seg {
        a: local[&a],
        b: local[&b],
        line: c.line,
        outer: c.outer,
        fixed: c.fixed,
        left: c.left,
        right: c.right,
    };
    let mut segs: Vec<Seg> = Vec::new();
    for (i, c) in cons.iter().enumerate() {
        if !dead.contains(&i) {
            segs.push(seg_of(c, c.a, c.b));
        }
    }
    for &(first, second) in &joined {
        segs.push(seg_of(&cons[first], cons[first].a, cons[second].b));
    }
    let cap = 32 + 4 * patch.len();
    let mut steiner = 0usize;
    let mut splits = 0usize;
    let mut unsplittable: FastSet<(usize, usize)> = FastSet::default();
    let mut skip: FastSet<[usize; 3]> = FastSet::default();
    let mut cdt = build(&pts, &segs)?;
    let mut lab = label(&cdt, &segs)?;
    // a triangle larger than the bound of the old triangle its centroid lies in (the one
    // whose cell depth it will take; infinite without area bounds) is refined like those
    // below the angle bound, after them
    let limits: Vec<f64> = patch.iter().map(|&t| area_limit(ctx, t)).collect();
    let least = limits.iter().copied().fold(f64::INFINITY, f64::min);
    // (on the model positions `pm`, as the check of the new triangles below measures them)
    let model_area = |pm: [P2; 3]| crate::geometry::tri_area(pm[0], pm[1], pm[2]).abs();
    let too_big = |pm: [P2; 3]| {
        let a = model_area(pm);
        a > least && a > limits[host(&old, (pm[0] + pm[1] + pm[2]) * (1.0 / 3.0))]
    };
    'scan: while steiner + splits < cap {
        // the triangles of the patch below the bound not set aside, worst first; each is
        // handled if it is still a triangle when its turn comes, then the patch is
        // scanned again
        *work += cdt.num_all_faces();
        if *work > limit {
            break;
        }
        let mut bad: Vec<Worst> = Vec::new();
        for f in cdt.inner_faces() {
            if lab[f.fix().index()] < 0 {
                continue;
            }
            let idx = f.vertices().map(|v| v.fix().index());
            let ps = idx.map(|i| pts[i].q);
            let pm = idx.map(|i| pts[i].p);
            let big = too_big(pm);
            if !big && !below_at(ps, cos_theta) {
                continue;
            }
            let ang = min_angle(ps[0], ps[1], ps[2]);
            let key = sorted_usize(idx);
            if (ang < theta || big) && !skip.contains(&key) {
                // below the angle bound by the angle; above the area bound only after
                // those, the largest first
                let order = if ang < theta {
                    ang
                } else {
                    theta + least / model_area(pm)
                };
                bad.push((order, key, idx, ps, big));
            }
        }
        if bad.is_empty() {
            break;
        }
        bad.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut progressed = false;
        for (_, tk, idx, ps, big) in bad {
            if steiner + splits >= cap {
                break 'scan;
            }
            if !is_face(&cdt, idx) {
                continue;
            }
            let k = smallest_corner(ps).0;
            let (ia, ib, ic) = (idx[k], idx[(k + 1) % 3], idx[(k + 2) % 3]);
            let is_seg = |u: usize, v: usize| {
                segs.iter()
                    .any(|s| (s.a == u && s.b == v) || (s.a == v && s.b == u))
            };
            if is_seg(ia, ib) && is_seg(ia, ic) && !big {
                skip.insert(tk);
                continue;
            }
            let Some(cc) = circumcentre(ps) else {
                skip.insert(tk);
                continue;
            };
            *work += segs.len();
            let enc: Vec<usize> = (0..segs.len())
                .filter(|&i| {
                    let (u, w) = (pts[segs[i].a].q, pts[segs[i].b].q);
                    (cc - u).dot(cc - w) < 0.0
                })
                .collect();
            let enc = if enc.is_empty() {
                // a circumcentre behind a constraint, seen from the triangle, encroaches
                // it too: as in Triangle, the constraint is split, not the point inserted
                // beyond it (or skipped when it lies outside the patch)
                let g = (ps[0] + ps[1] + ps[2]) * (1.0 / 3.0);
                (0..segs.len())
                    .filter(|&i| {
                        let (u, w) = (pts[segs[i].a].q, pts[segs[i].b].q);
                        crate::predicates::segments_conflict(g, cc, u, w)
                    })
                    .collect()
            } else {
                enc
            };
            if enc.is_empty() {
                let inside = match cdt.locate(Point2::new(cc.x, cc.y)) {
                    PositionInTriangulation::OnFace(f) => lab[f.index()],
                    _ => -1,
                };
                if inside < 0 {
                    skip.insert(tk);
                    continue;
                }
                pts.push(Pt {
                    p: frame.from(cc),
                    q: cc,
                    node: None,
                    entity: EntityRef { dim: 2, tag: 0 },
                    vertex: false,
                });
                if cdt.insert(Point2::new(cc.x, cc.y)).is_err() || cdt.num_vertices() != pts.len() {
                    return None;
                }
                // the new faces lie in the region of the face it fell in: no constraint changed
                lab.resize(cdt.num_all_faces(), inside);
                steiner += 1;
                progressed = true;
                continue;
            }
            // split an encroached line element on its curve; fixed sides leave the triangle
            let mut did = false;
            for i in enc {
                let s = segs[i];
                let sk = (s.a.min(s.b), s.a.max(s.b));
                if s.fixed {
                    if let (Some(a), Some(b)) = (pts[s.a].node, pts[s.b].node) {
                        blocked.push(key(a, b));
                    }
                    continue;
                }
                if unsplittable.contains(&sk) {
                    continue;
                }
                let Some(l) = s.line else { continue };
                let (pa, pb) = (pts[s.a].p, pts[s.b].p);
                let tag = mesh.line_curve[l];
                let m = if ctx.curves.edge_of.contains_key(&tag) {
                    ctx.curves
                        .midpoint(tag, pa, pts[s.a].vertex, pb, pts[s.b].vertex)
                } else {
                    Some(pa.mid(pb))
                };
                let Some(m) = m else {
                    unsplittable.insert(sk);
                    continue;
                };
                pts.push(Pt {
                    p: m,
                    q: frame.to(m),
                    node: None,
                    entity: EntityRef { dim: 1, tag },
                    vertex: false,
                });
                let mi = pts.len() - 1;
                let mut trial = segs.clone();
                trial[i] = Seg { b: mi, ..s };
                trial.push(Seg { a: mi, ..s });
                *work += 2 * cdt.num_all_faces();
                match split_in(&mut cdt, &pts, s.a, s.b, mi).and_then(|()| label(&cdt, &trial)) {
                    Some(l) => {
                        segs = trial;
                        lab = l;
                        splits += 1;
                        did = true;
                        break;
                    }
                    None => {
                        // undone by triangulating again without the point
                        pts.pop();
                        unsplittable.insert(sk);
                        *work += 8 * pts.len();
                        cdt = build(&pts, &segs)?;
                        lab = label(&cdt, &segs)?;
                    }
                }
            }
            if did {
                // the constraints changed: scan again
                continue 'scan;
            }
            skip.insert(tk);
        }
        if !progressed {
            break;
        }
    }
    // the new triangles of the patch
    let part = mesh.triangle_partition[patch[0] as usize];
    let mut tris: Vec<NewTri> = Vec::new();
    let mut new_min = f64::INFINITY;
    let mut new_below = 0usize;
    for f in cdt.inner_faces() {
        let l = lab[f.fix().index()];
        if l < 0 {
            continue;
        }
        let idx = f.vertices().map(|v| v.fix().index());
        let ps = idx.map(|i| pts[i].p);
        if !(crate::predicates::orient(ps[0], ps[1], ps[2]) > 0.0) {
            return None;
        }
        let ang = min_angle(ps[0], ps[1], ps[2]);
        new_min = new_min.min(ang);
        if ang < theta {
            new_below += 1;
        }
        // the cell depth is set below, once the patch is taken
        tris.push((idx, l as u32, 0, part));
    }
    // in an order of their own, not the triangulation's: spade's bulk loading inserts the
    // points its sweep skipped in the order of a randomly seeded hash set, so its faces
    // come out in an order that changes from run to run (the triangles themselves do not)
    canonical_order(&mut tris);
    if !better((old_min, old_below), (new_min, new_below), theta) {
        return None;
    }
    // the new triangles tile the patch exactly: their outer sides are its outer
    // constraints, and the surface changes only across constraints
    let mut sides: BTreeMap<(usize, usize), (u32, u32, u32)> = BTreeMap::new();
    for t in &tris {
        for k in 0..3 {
            let (a, b) = (t.0[k], t.0[(k + 1) % 3]);
            let e = sides.entry((a.min(b), a.max(b))).or_insert((0, t.1, t.1));
            e.0 += 1;
            e.2 = t.1;
        }
    }
    let seg_set: FastSet<(usize, usize)> =
        segs.iter().map(|s| (s.a.min(s.b), s.a.max(s.b))).collect();
    let outer_set: FastSet<(usize, usize)> = segs
        .iter()
        .filter(|s| s.outer)
        .map(|s| (s.a.min(s.b), s.a.max(s.b)))
        .collect();
    let mut outer = 0usize;
    for (e, &(n, s0, s1)) in &sides {
        match n {
            1 if outer_set.contains(e) => outer += 1,
            2 if s0 == s1 || seg_set.contains(e) => {}
            _ => return None,
        }
    }
    if outer != outer_set.len() {
        return None;
    }
    let mut used = vec![false; pts.len()];
    for t in &tris {
        for &i in &t.0 {
            used[i] = true;
        }
    }
    if used.iter().any(|u| !u) {
        return None;
    }
    // each new triangle takes the cell depth of the old triangle its centroid lies in (else
    // of the nearest)
    for t in &mut tris {
        let [a, b, c] = t.0.map(|i| pts[i].p);
        let o = host(&old, (a + b + c) * (1.0 / 3.0));
        t.2 = mesh.triangle_depth[patch[o] as usize];
        if crate::geometry::tri_area(a, b, c).abs() > area_limit(ctx, patch[o]) {
            return None;
        }
    }
    // the changed line elements: every line with a piece here, its nodes in curve order
    let mut pieces: BTreeMap<usize, Vec<(usize, usize)>> = BTreeMap::new();
    for s in &segs {
        if let Some(l) = s.line {
            pieces.entry(l).or_default().push((s.a, s.b));
        }
    }
    let mut lines: Vec<(usize, Vec<usize>)> = Vec::new();
    for (l, ps) in pieces {
        let joins = joined.iter().find(|j| cons[j.0].line == Some(l));
        if ps.len() == 1 && joins.is_none() {
            continue;
        }
        let start = joins.map_or(mesh.lines[l][0], |j| cons[j.0].a);
        let mut chain = vec![local[&start]];
        let mut rest = ps;
        while !rest.is_empty() {
            let last = *chain.last()?;
            let i = rest.iter().position(|p| p.0 == last)?;
            chain.push(rest.swap_remove(i).1);
        }
        lines.push((l, chain));
    }
    for &(_, second) in &joined {
        lines.push((cons[second].line?, Vec::new()));
    }
    Some((
        new_min,
        Replacement {
            removed: patch.to_vec(),
            pts,
            tris,
            lines,
            steiner,
            splits,
            dropped: drop.len(),
            dropped_nodes: nodes
                .iter()
                .copied()
                .filter(|v| !local.contains_key(v))
                .collect(),
            counted: new_below <= old_below,
        },
    ))
}

/// The triangle of `old` that `g` lies in (on its sides counts), else the one whose
/// centroid is nearest; the first of equals.
fn host(old: &[[P2; 3]], g: P2) -> usize {
    let d = |t: &[P2; 3]| {
        let inside = (0..3).all(|k| crate::predicates::orient(t[k], t[(k + 1) % 3], g) >= 0.0);
        if inside {
            0.0
        } else {
            ((t[0] + t[1] + t[2]) * (1.0 / 3.0)).dist(g)
        }
    };
    (0..old.len())
        .min_by(|&x, &y| d(&old[x]).total_cmp(&d(&old[y])).then(x.cmp(&y)))
        .unwrap_or(0)
}

/// The largest area a triangle replacing mesh triangle `t` may have, model units: the
/// refinement's bound at its cell depth and its face's own bound, the smaller (infinite
/// without either).
fn area_limit(ctx: &Ctx, t: u32) -> f64 {
    let own = ctx
        .surface_area
        .get(&ctx.mesh.triangle_surface[t as usize])
        .copied()
        .unwrap_or(f64::INFINITY);
    if ctx.area.active() {
        ctx.area
            .at_depth(ctx.mesh.triangle_depth[t as usize])
            .min(own)
    } else {
        own
    }
}

/// True when a patch's new triangles, with smallest angle and count below the bound
/// `new`, are better than its old ones `old` (module doc, step 5): a larger smallest angle
/// and no more triangles below `theta`, or a smallest angle lifted from below
/// [`NEAR_BOUND`] of `theta` to at least it.
fn better(old: (f64, usize), new: (f64, usize), theta: f64) -> bool {
    let near = NEAR_BOUND * theta;
    let lifted = old.0 < near && new.0 >= near;
    new.0 > old.0 && (new.1 <= old.1 || lifted)
}

/// A patch triangle to refine: its order (its smallest angle below the bound, or past the
/// bound for one only above the area bound, the largest first), sorted and face-order
/// points, positions in the patch's frame, and whether it is above the area bound.
type Worst = (f64, [usize; 3], [usize; 3], [P2; 3], bool);

/// The surface of every face of `cdt` (≥ 0), or −1 outside the patch: the surfaces beside
/// each constraint, spread across the other edges. `None` when they contradict each other
/// or a face is not reached.
fn label(cdt: &ConstrainedDelaunayTriangulation<Point2<f64>>, segs: &[Seg]) -> Option<Vec<i64>> {
    use spade::handles::FixedVertexHandle;
    let n = cdt.num_all_faces();
    let mut lab = vec![-2i64; n];
    let mut stack = Vec::new();
    let outer = cdt.outer_face().fix().index();
    lab[outer] = -1;
    for s in segs {
        let e = cdt.get_edge_from_neighbors(
            FixedVertexHandle::from_index(s.a),
            FixedVertexHandle::from_index(s.b),
        )?;
        for (f, side) in [(e.face(), s.left), (e.rev().face(), s.right)] {
            let i = f.fix().index();
            let want = side.map_or(-1, i64::from);
            if lab[i] == -2 {
                lab[i] = want;
                stack.extend(f.as_inner().map(|h| h.fix()));
            } else if lab[i] != want {
                return None;
            }
        }
    }
    while let Some(f) = stack.pop() {
        let l = lab[f.index()];
        for e in cdt.face(f).adjacent_edges() {
            if e.is_constraint_edge() {
                continue;
            }
            let g = e.rev().face();
            let i = g.fix().index();
            if lab[i] == -2 {
                lab[i] = l;
                stack.extend(g.as_inner().map(|h| h.fix()));
            } else if lab[i] != l {
                return None;
            }
        }
    }
    if lab.contains(&-2) {
        return None;
    }
    Some(lab)
}

fn sorted_usize(t: [usize; 3]) -> [usize; 3] {
    let mut s = t;
    s.sort_unstable();
    s
}

/// The constrained Delaunay triangulation of the points and segments; `None` when two
/// segments cross or a point lies on a segment it is not an end of.
fn build(pts: &[Pt], segs: &[Seg]) -> Option<ConstrainedDelaunayTriangulation<Point2<f64>>> {
    let vertices: Vec<Point2<f64>> = pts.iter().map(|p| Point2::new(p.q.x, p.q.y)).collect();
    let mut edges: Vec<[usize; 2]> = segs
        .iter()
        .filter(|s| s.a != s.b)
        .map(|s| [s.a.min(s.b), s.a.max(s.b)])
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mut conflict = false;
    let cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::try_bulk_load_cdt(
        vertices,
        edges.clone(),
        |_| conflict = true,
    )
    .ok()?;
    if conflict || cdt.num_vertices() != pts.len() || cdt.num_constraints() != edges.len() {
        return None;
    }
    Some(cdt)
}

/// Splits the constraint `a`–`b` of `cdt` at the new point `m` (the last of `pts`, off the
/// chord when it lies on a curve): `None` when a piece would cross another constraint or
/// the point does not become a vertex of its own.
fn split_in(
    cdt: &mut ConstrainedDelaunayTriangulation<Point2<f64>>,
    pts: &[Pt],
    a: usize,
    b: usize,
    m: usize,
) -> Option<()> {
    use spade::handles::FixedVertexHandle;
    let q = pts[m].q;
    let h = cdt.insert(Point2::new(q.x, q.y)).ok()?;
    if h.index() != m || cdt.num_vertices() != pts.len() {
        return None;
    }
    let (ha, hb) = (
        FixedVertexHandle::from_index(a),
        FixedVertexHandle::from_index(b),
    );
    if let Some(e) = cdt.get_edge_from_neighbors(ha, hb) {
        let u = e.fix().as_undirected();
        cdt.remove_constraint_edge(u);
    }
    if !cdt.can_add_constraint(ha, h) {
        return None;
    }
    cdt.add_constraint(ha, h);
    if !cdt.can_add_constraint(h, hb) {
        return None;
    }
    cdt.add_constraint(h, hb);
    Some(())
}

/// Applies the replacements of a round: new nodes appended, each patch's triangles in the
/// slots of its old ones (extra ones appended, slots left over filled from the end), changed
/// line elements in the place of the old ones. The nodes a patch no longer uses are added
/// to `dropped` and removed at the end of the repair ([`remove_nodes`]).
fn apply(mesh: &mut Mesh, reps: Vec<Replacement>, dropped: &mut Vec<u32>) -> Rewritten {
    let mut rewritten = Rewritten::default();
    let mut holes: Vec<usize> = Vec::new();
    let mut changed: FastMap<usize, Vec<u32>> = FastMap::default();
    for rep in &reps {
        dropped.extend_from_slice(&rep.dropped_nodes);
        // mesh nodes of the new points
        let g: Vec<u32> = rep
            .pts
            .iter()
            .map(|p| match p.node {
                Some(v) => v,
                None => {
                    let id = mesh.nodes.len() as u32;
                    mesh.nodes.push([p.p.x, p.p.y]);
                    // a Steiner point's surface is set from its first triangle below
                    let tag = if p.entity.dim == 2 { 0 } else { p.entity.tag };
                    mesh.node_entity.push(EntityRef {
                        dim: p.entity.dim,
                        tag,
                    });
                    id
                }
            })
            .collect();
        let mut slots: Vec<u32> = rep.removed.clone();
        slots.sort_unstable();
        for (k, &(idx, s, d, part)) in rep.tris.iter().enumerate() {
            let t = idx.map(|k| g[k]);
            for &v in &t {
                let e = &mut mesh.node_entity[v as usize];
                if e.dim == 2 && e.tag == 0 {
                    e.tag = s;
                }
            }
            let [a, b, c] = t.map(|v| pos(mesh, v));
            let q = quality(a, b, c);
            match slots.get(k) {
                Some(&i) => {
                    let i = i as usize;
                    rewritten.written.push(i);
                    mesh.triangles[i] = t;
                    mesh.triangle_surface[i] = s;
                    mesh.triangle_depth[i] = d;
                    mesh.triangle_partition[i] = part;
                    mesh.triangle_quality[i] = q;
                }
                None => {
                    rewritten.written.push(mesh.triangles.len());
                    mesh.triangles.push(t);
                    mesh.triangle_surface.push(s);
                    mesh.triangle_depth.push(d);
                    mesh.triangle_partition.push(part);
                    mesh.triangle_quality.push(q);
                }
            }
        }
        rewritten.removed.extend(slots.iter().map(|&i| i as usize));
        holes.extend(slots.iter().skip(rep.tris.len()).map(|&i| i as usize));
        for (l, chain) in &rep.lines {
            changed.insert(*l, chain.iter().map(|&k| g[k]).collect());
        }
    }
    // slots left over: filled with the last triangles
    let (moves, n) = fill_holes(mesh.triangles.len(), holes);
    for &(from, to) in &moves {
        mesh.triangles[to] = mesh.triangles[from];
        mesh.triangle_surface[to] = mesh.triangle_surface[from];
        mesh.triangle_depth[to] = mesh.triangle_depth[from];
        mesh.triangle_partition[to] = mesh.triangle_partition[from];
        mesh.triangle_quality[to] = mesh.triangle_quality[from];
    }
    mesh.triangles.truncate(n);
    mesh.triangle_surface.truncate(n);
    mesh.triangle_depth.truncate(n);
    mesh.triangle_partition.truncate(n);
    mesh.triangle_quality.truncate(n);
    // line elements
    if !changed.is_empty() {
        let mut lines = Vec::with_capacity(mesh.lines.len());
        let mut curve = Vec::with_capacity(mesh.lines.len());
        for (i, &l) in mesh.lines.iter().enumerate() {
            match changed.get(&i) {
                None => {
                    lines.push(l);
                    curve.push(mesh.line_curve[i]);
                }
                Some(chain) => {
                    for w in chain.windows(2) {
                        lines.push([w[0], w[1]]);
                        curve.push(mesh.line_curve[i]);
                    }
                }
            }
        }
        mesh.lines = lines;
        mesh.line_curve = curve;
    }
    rewritten.moves = moves;
    rewritten
}

/// Puts new triangles in an order of their own: each starts at its smallest point index
/// (the orientation kept), and they are sorted by their points. The order then depends on
/// the triangles alone, not on the order a triangulation listed them in.
fn canonical_order(tris: &mut [NewTri]) {
    for t in tris.iter_mut() {
        let k = (0..3).min_by_key(|&k| t.0[k]).unwrap_or(0);
        t.0.rotate_left(k);
    }
    tris.sort_unstable_by_key(|t| t.0);
}

/// Where [`apply`] changed the triangle array.
#[derive(Default)]
struct Rewritten {
    /// Slots of the removed triangles (each now holds a new triangle, a moved one, or is
    /// past the end).
    removed: Vec<usize>,
    /// Slots the new triangles were written to, before the moves.
    written: Vec<usize>,
    /// The moves (from, to) of the last triangles into the slots left open.
    moves: Vec<(usize, usize)>,
}

/// The triangles below the bound after [`apply`], from those before it (`old`, in
/// triangle order): the ones it kept, at their new places, and the new ones it made below
/// the bound, in triangle order. The same list as a scan of the whole mesh, since no
/// existing node moves, at the cost of what was rewritten.
fn rescan(mesh: &Mesh, old: &[(f64, u32)], rw: &Rewritten, bound: &Bound) -> Vec<(f64, u32)> {
    let removed: FastSet<usize> = rw.removed.iter().copied().collect();
    let moved: FastMap<usize, usize> = rw.moves.iter().copied().collect();
    let at = |i: usize| moved.get(&i).copied().unwrap_or(i);
    let mut out: Vec<(f64, u32)> = old
        .iter()
        .filter(|e| !removed.contains(&(e.1 as usize)))
        .map(|&(ang, i)| (ang, at(i as usize) as u32))
        .collect();
    out.extend(rw.written.iter().filter_map(|&w| bound.bad(mesh, at(w))));
    out.sort_unstable_by_key(|e| e.1);
    out
}

/// How to close the open slots `holes` of an array of `len` elements: the moves (from,
/// to) of the last elements that are not open into the open slots below them, and the
/// length after them.
fn fill_holes(len: usize, mut holes: Vec<usize>) -> (Vec<(usize, usize)>, usize) {
    holes.sort_unstable();
    let mut n = len;
    let mut open = vec![false; n];
    for &h in &holes {
        open[h] = true;
    }
    let mut moves = Vec::new();
    for &h in &holes {
        // the last element that is not an open slot (a filled slot holds one again)
        while n > 0 && open[n - 1] {
            n -= 1;
        }
        if h >= n {
            break;
        }
        n -= 1;
        open[h] = false;
        moves.push((n, h));
    }
    while n > 0 && open[n - 1] {
        n -= 1;
    }
    (moves, n)
}

/// Removes the nodes in `dropped` (none of them used any more; one that is would be kept),
/// keeping the order of the rest.
fn remove_nodes(mesh: &mut Mesh, mut dropped: Vec<u32>) {
    use rayon::prelude::*;
    if dropped.is_empty() {
        return;
    }
    dropped.sort_unstable();
    dropped.dedup();
    let n = mesh.nodes.len();
    // a node still used is kept (never expected; a bug must not become a dangling index)
    let mut gone = vec![false; n];
    for &v in &dropped {
        gone[v as usize] = true;
    }
    let is_gone = |v: u32| gone[v as usize];
    if mesh
        .triangles
        .par_iter()
        .any(|t| t.iter().any(|&v| is_gone(v)))
        || mesh.lines.iter().flatten().any(|&v| is_gone(v))
        || mesh.points.iter().any(|p| is_gone(p.node))
    {
        let mut still = vec![false; n];
        for &v in mesh
            .triangles
            .iter()
            .flatten()
            .chain(mesh.lines.iter().flatten())
        {
            still[v as usize] = true;
        }
        for p in &mesh.points {
            still[p.node as usize] = true;
        }
        dropped.retain(|&v| !still[v as usize]);
    }
    let mut new_id = vec![u32::MAX; n];
    let (mut next, mut d) = (0u32, 0usize);
    for (v, id) in new_id.iter_mut().enumerate() {
        if d < dropped.len() && dropped[d] as usize == v {
            d += 1;
        } else {
            *id = next;
            next += 1;
        }
    }
    let keep = |v: usize| new_id[v] != u32::MAX;
    mesh.nodes = (0..n).filter(|&v| keep(v)).map(|v| mesh.nodes[v]).collect();
    mesh.node_entity = (0..n)
        .filter(|&v| keep(v))
        .map(|v| mesh.node_entity[v])
        .collect();
    mesh.triangles
        .par_iter_mut()
        .for_each(|t| *t = t.map(|v| new_id[v as usize]));
    for l in &mut mesh.lines {
        *l = l.map(|v| new_id[v as usize]);
    }
    for p in &mut mesh.points {
        p.node = new_id[p.node as usize];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plate with 8 × 8 holes meshed at depth 7 by the plain method (no merging, no
    /// refinement, no repair): hundreds of seeds, many of them side by side.
    fn holes_plate_cells() -> (Model, Mesh) {
        let mut b = crate::model::ModelBuilder::new();
        let (outer, _) = b.polygon(&[
            P2::new(0.0, 0.0),
            P2::new(9.0, 0.0),
            P2::new(9.0, 9.0),
            P2::new(0.0, 9.0),
        ]);
        let holes = (0..64)
            .map(|k| b.circle(P2::new(1.0 + (k % 8) as f64, 1.0 + (k / 8) as f64), 0.3))
            .collect();
        b.face(outer, holes);
        let model = b.build().unwrap();
        let mut o = crate::MeshOptions::default();
        o.partition.default_face_mcp = Some(crate::model::Mcp::Depth(7));
        o.refine.repair = false;
        o.refine.min_angle = 0.0;
        o.partition.merge = crate::quadtree::MergeOptions::off();
        let mesh = crate::mesh_model(&model, &o).unwrap().mesh;
        (model, mesh)
    }

    /// Seeds tried ahead in batches give what the seeds one by one give (module doc, "In
    /// parallel"): the same mesh and report for batches of 1, 3 and 256 seeds, with the
    /// whole budget and with one small enough to cut the seeds' spans; the batches did
    /// retry seeds.
    #[test]
    fn seeds_in_batches_are_the_seeds_one_by_one() {
        let (model, cells) = holes_plate_cells();
        let tags = Tags::new(&model, false);
        let area = crate::triangulate::refine::AreaBound::model(
            &crate::triangulate::RefineOptions::default(),
            9.0,
        );
        for budget in [usize::MAX / 2, 20_000] {
            let run = |batch| {
                let mut mesh = cells.clone();
                let (r, retried) =
                    repair_in_batches(&model, &tags, &mut mesh, 20.0, area, batch, budget);
                (mesh, r, retried)
            };
            let (one, r1, retried1) = run(1);
            assert!(r1.below_before > 100 && r1.patches > 50, "{r1:?}");
            // one at a time, a seed is tried again only where the budget cuts its span,
            // which the small budget does
            assert_eq!(retried1 > 0, budget < 1_000_000, "{r1:?}");
            for batch in [3, 256] {
                let (mesh, r, retried) = run(batch);
                assert_eq!(r, r1, "batch {batch}, budget {budget}");
                assert_eq!(mesh.nodes, one.nodes, "batch {batch}, budget {budget}");
                assert_eq!(mesh.triangles, one.triangles, "batch {batch}");
                assert_eq!(mesh.lines, one.lines, "batch {batch}");
                assert_eq!(mesh.node_entity, one.node_entity, "batch {batch}");
                assert!(retried > 0, "batch {batch}: no seed was retried");
            }
        }
    }

    /// A round's context: the angle bound 20°, the default refinement's area bound for a
    /// model `extent` wide, no face bounds.
    fn ctx_for<'a>(
        mesh: &'a Mesh,
        inc: &'a Incidence,
        line_of: &'a FastMap<(u32, u32), usize>,
        curves: &'a Curves<'a>,
        surface_area: &'a FastMap<u32, f64>,
        extent: f64,
        drop_straight: bool,
    ) -> Ctx<'a> {
        Ctx {
            mesh,
            inc,
            line_of,
            curves,
            theta: 20.0,
            area: crate::triangulate::refine::AreaBound::model(
                &crate::triangulate::RefineOptions::default(),
                extent,
            ),
            surface_area,
            drop_straight,
        }
    }

    /// A seed's tries say when a patch could not grow over a triangle an earlier patch
    /// had taken (the seed is then tried again in the next round), and only then: with
    /// nothing taken, or with only triangles far from it taken, the seed is not hemmed;
    /// with the triangles around one of its nodes taken it is, and its patches hold none
    /// of them.
    #[test]
    fn a_seed_beside_a_taken_patch_is_hemmed() {
        let (model, mesh) = holes_plate_cells();
        let tags = Tags::new(&model, false);
        let inc = Incidence::new(&mesh);
        let line_of = line_index(&mesh);
        let curves = Curves {
            model: &model,
            edge_of: tags.edge_of_tag(),
        };
        let surface_area = FastMap::default();
        let ctx = ctx_for(&mesh, &inc, &line_of, &curves, &surface_area, 9.0, false);
        let bound = Bound::new(20.0);
        let mut seeds: Vec<(f64, u32)> = (0..mesh.triangles.len())
            .filter_map(|i| bound.bad(&mesh, i))
            .filter(|&(_, i)| !input_angle(&ctx, mesh.triangles[i as usize]))
            .collect();
        seeds.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let seed = seeds[0].1;
        let n = mesh.triangles.len();
        let free = try_seed(&ctx, seed, &vec![false; n], MAX_TRIES, SEED_WORK);
        assert!(!free.hemmed);
        // the triangles around one node of the seed, but the seed, taken
        let node = mesh.triangles[seed as usize][0];
        let mut taken = vec![false; n];
        for &t in inc.of(node) {
            taken[t as usize] = t != seed;
        }
        assert!(taken.iter().any(|&t| t));
        let near = try_seed(&ctx, seed, &taken, MAX_TRIES, SEED_WORK);
        assert!(near.hemmed);
        assert!(near.patch.iter().all(|&t| !taken[t as usize]));
        // taken triangles the patches never reach do not hem it
        let around: FastSet<u32> = free.around(&ctx).collect();
        let far: Vec<bool> = (0..n as u32).map(|t| !around.contains(&t)).collect();
        assert!(far.iter().any(|&t| t));
        let apart = try_seed(&ctx, seed, &far, MAX_TRIES, SEED_WORK);
        assert!(!apart.hemmed);
        assert_eq!(apart.patch, free.patch);
    }

    /// A strip 0.22 wide whose straight sides hold nodes at 0, 0.3, 0.366, 0.466 and 1
    /// (the grid lines that crossed it), each column split into two triangles: the column
    /// 0.066 wide has two 16.7° triangles. Remeshing the ring around one of them, only
    /// the rounds that may drop the seed's nodes on straight runs of its curves drop any:
    /// two of the three on the strip's sides go (their elements joined; a node beside a
    /// dropped one stays), the rest of the sides' nodes stay on the sides, and both
    /// patches reach 20° (here the refinement can also split the sides; on the boards
    /// the columns it left are what the drop opens).
    #[test]
    fn a_narrow_column_of_a_straight_strip_opens_by_dropping_its_nodes() {
        let xs = [0.0, 0.3, 0.366, 0.466, 1.0];
        let w = 0.22;
        let n = xs.len() as u32;
        let mut mesh = Mesh::default();
        for (side, &y) in [0.0, w].iter().enumerate() {
            for &x in &xs {
                mesh.nodes.push([x, y]);
                let corner = x == 0.0 || x == 1.0;
                mesh.node_entity.push(EntityRef {
                    dim: if corner { 0 } else { 1 },
                    tag: if corner { 1 } else { side as u32 + 1 },
                });
            }
        }
        // bottom nodes 0..n, top nodes n..2n; bottom curve 1, top curve 2, ends 3 and 4
        for k in 0..n - 1 {
            let (a, b, c, d) = (k, k + 1, n + k + 1, n + k);
            mesh.triangles.push([a, b, c]);
            mesh.triangles.push([a, c, d]);
            mesh.lines.push([a, b]);
            mesh.line_curve.push(1);
            mesh.lines.push([c, d]);
            mesh.line_curve.push(2);
        }
        mesh.lines.push([n - 1, 2 * n - 1]);
        mesh.line_curve.push(3);
        mesh.lines.push([n, 0]);
        mesh.line_curve.push(4);
        let t = mesh.triangles.len();
        mesh.triangle_surface = vec![1; t];
        mesh.triangle_partition = vec![0; t];
        mesh.triangle_depth = vec![5; t];
        let mut b = crate::model::ModelBuilder::new();
        let (outer, _) = b.polygon(&[
            P2::new(0.0, 0.0),
            P2::new(1.0, 0.0),
            P2::new(1.0, w),
            P2::new(0.0, w),
        ]);
        b.face(outer, vec![]);
        let model = b.build().unwrap();
        let inc = Incidence::new(&mesh);
        let line_of = line_index(&mesh);
        let curves = Curves {
            model: &model,
            edge_of: FastMap::default(),
        };
        let surface_area = FastMap::default();
        let ctx = |drop| ctx_for(&mesh, &inc, &line_of, &curves, &surface_area, 1.0, drop);
        // the seed: the narrow column's first triangle
        let seed = 2u32;
        let [p, q, r] = mesh.triangles[seed as usize].map(|v| pos(&mesh, v));
        assert!(min_angle(p, q, r) < 17.0);
        let taken = vec![false; t];
        let seed_angle = min_angle(p, q, r);
        // one ring around the seed: the three columns around the narrow one
        let mut patch = vec![seed];
        let mut hemmed = false;
        assert!(grow(&ctx(false), &mut patch, &taken, &mut hemmed));
        let remeshed = |drop_straight| {
            let (mut blocked, mut work) = (Vec::new(), 0);
            remesh(
                &ctx(drop_straight),
                &patch,
                &mut blocked,
                &mut work,
                SEED_WORK,
            )
        };
        let kept = remeshed(false);
        assert!(kept.as_ref().is_none_or(|k| k.1.dropped == 0));
        let kept = kept.map_or(seed_angle, |k| k.0);
        let (score, rep) = remeshed(true).expect("a better patch");
        assert!(
            score > seed_angle && score >= kept,
            "{score}, keeping the nodes {kept}"
        );
        // two of the seed's three nodes on the sides go: 0.3 below and 0.366 above (0.366
        // below is the next node of a joined element, kept in this remeshing)
        assert_eq!(rep.dropped, 2);
        for v in [1, n + 2] {
            assert!(rep.dropped_nodes.contains(&v), "node {v} kept");
        }
        for pt in &rep.pts {
            if pt.entity.dim == 1 {
                assert!(
                    pt.p.y == 0.0 || pt.p.y == w,
                    "a side node off the sides: {:?}",
                    pt.p
                );
            }
        }
    }

    /// A patch is better with a larger smallest angle and no more triangles below the
    /// bound, or when its smallest angle leaves the band below 0.75 of the bound, whatever
    /// the count (a 9.3° triangle in a trace's strip became two of 19.8°); never with a
    /// smaller or equal smallest angle, nor with more triangles below the bound for a gain
    /// that stays within a quarter of it or below it.
    #[test]
    fn a_patch_is_better_by_its_smallest_angle_then_its_count() {
        assert!(better((9.34, 1), (19.80, 2), 20.0));
        assert!(better((9.34, 1), (15.0, 5), 20.0));
        assert!(better((12.0, 3), (15.0, 3), 20.0));
        assert!(better((12.0, 3), (25.0, 0), 20.0));
        assert!(!better((19.5, 1), (19.6, 2), 20.0));
        assert!(!better((9.34, 1), (14.9, 2), 20.0));
        assert!(!better((15.0, 1), (19.9, 2), 20.0));
        assert!(!better((12.0, 1), (12.0, 0), 20.0));
        assert!(!better((12.0, 1), (11.0, 0), 20.0));
        assert!(!better((12.0, 1), (f64::NAN, 0), 20.0));
    }

    /// New triangles come out in the same order whatever order the triangulation listed
    /// them in, and each keeps its orientation.
    #[test]
    fn new_triangles_have_one_order_whatever_the_triangulation_gives() {
        let tris: Vec<NewTri> = vec![
            ([4, 1, 2], 7, 0, 1),
            ([0, 3, 5], 7, 0, 1),
            ([2, 5, 3], 8, 0, 1),
            ([1, 0, 5], 7, 0, 1),
        ];
        let mut a = tris.clone();
        canonical_order(&mut a);
        // the same triangles listed in another order and from other corners
        let mut b: Vec<NewTri> = vec![
            ([5, 3, 2], 8, 0, 1),
            ([5, 1, 0], 7, 0, 1),
            ([2, 4, 1], 7, 0, 1),
            ([3, 5, 0], 7, 0, 1),
        ];
        canonical_order(&mut b);
        assert_eq!(a, b);
        assert_eq!(
            a.iter().map(|t| t.0).collect::<Vec<_>>(),
            vec![[0, 3, 5], [0, 5, 1], [1, 2, 4], [2, 5, 3]]
        );
    }

    fn pt(x: f64, y: f64) -> Pt {
        let p = P2::new(x, y);
        Pt {
            p,
            q: p,
            node: None,
            entity: EntityRef { dim: 2, tag: 0 },
            vertex: false,
        }
    }

    fn seg(a: usize, b: usize, left: Option<u32>, right: Option<u32>) -> Seg {
        Seg {
            a,
            b,
            line: None,
            outer: left.is_none() || right.is_none(),
            fixed: true,
            left,
            right,
        }
    }

    /// A polyline edge whose first segment is 199 times its second: the parameter midpoint
    /// of a line element from the first segment's middle to the edge's end falls a hair
    /// from the end (and was refused, leaving an encroached element unsplit and a 14°
    /// triangle on a KiCad board); the split point is the curve's point as far from both.
    #[test]
    fn a_line_element_is_split_halfway_along_its_curve() {
        let mut b = crate::model::ModelBuilder::new();
        let (a, e, c) = (
            b.vertex(P2::new(0.0, 0.0)),
            b.vertex(P2::new(2.0, 0.0)),
            b.vertex(P2::new(1.0, 1.0)),
        );
        let poly = vec![P2::new(0.0, 0.0), P2::new(1.99, 0.0), P2::new(2.0, 0.0)];
        let e0 = b.edge(qdconvert_geom::Curve::Polyline(poly), a, e);
        let (e1, e2) = (b.line(e, c), b.line(c, a));
        let uses = [e0, e1, e2]
            .map(|edge| crate::model::Use {
                edge,
                forward: true,
            })
            .to_vec();
        b.face(crate::model::Loop { uses }, vec![]);
        let m = b.build().unwrap();
        let curves = Curves {
            model: &m,
            edge_of: [(7, 0)].into_iter().collect(),
        };
        let (pa, pb) = (P2::new(1.0, 0.0), P2::new(2.0, 0.0));
        let mid = curves.midpoint(7, pa, false, pb, true).unwrap();
        assert!((mid.x - 1.5).abs() < 1e-12 && mid.y == 0.0, "{mid:?}");
        // and from the end back, along a reversed element
        let mid = curves
            .midpoint(7, P2::new(0.0, 0.0), true, pa, false)
            .unwrap();
        assert!((mid.x - 0.5).abs() < 1e-12 && mid.y == 0.0, "{mid:?}");
        assert_eq!(curves.midpoint(8, pa, false, pb, true), None);
    }

    /// Coordinates in `[0, 10)` on a grid of `1 / steps`, from a xorshift generator.
    fn coordinates(seed: u64, steps: u64) -> impl FnMut() -> f64 {
        let mut x = seed;
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % (10 * steps)) as f64 / steps as f64
        }
    }

    #[test]
    fn the_cheap_angle_test_agrees_with_the_angle() {
        let mut r = coordinates(12345, 1000);
        let cos20 = 20f64.to_radians().cos();
        for _ in 0..10_000 {
            let t = [P2::new(r(), r()), P2::new(r(), r()), P2::new(r(), r())];
            let a = min_angle(t[0], t[1], t[2]);
            if (a - 20.0).abs() > 1e-9 {
                assert_eq!(below_at(t, cos20), a < 20.0, "{t:?}: {a}°");
            }
            // and at any scale
            let s = t.map(|p| p * 1e-250);
            if (a - 20.0).abs() > 1e-6 {
                assert_eq!(below_at(s, cos20), a < 20.0, "{s:?}: {a}°");
            }
        }
    }

    #[test]
    fn a_triangle_above_the_quality_ceiling_has_no_angle_below_the_bound() {
        let mut r = coordinates(777, 10_000);
        for theta in [10.0, 20.0, 28.0, 34.0] {
            let cut = quality_ceiling(theta);
            let mut above = 0;
            for _ in 0..100_000 {
                let (a, b, c) = (P2::new(r(), r()), P2::new(r(), r()), P2::new(r(), r()));
                let (a, c) = if (b - a).cross(c - a) < 0.0 {
                    (c, a)
                } else {
                    (a, c)
                };
                if quality(a, b, c) > cut * (1.0 + 1e-9) {
                    above += 1;
                    assert!(min_angle(a, b, c) >= theta, "{a:?} {b:?} {c:?} at {theta}°");
                }
            }
            assert!(
                above > 1000,
                "the test must see triangles above the ceiling"
            );
        }
        // the isosceles triangle with that apex is at the ceiling
        let t = 20f64.to_radians();
        let (a, b, c) = (
            P2::new(0.0, 0.0),
            P2::new(1.0, 0.0),
            P2::new(t.cos(), t.sin()),
        );
        assert!((quality(a, b, c) - quality_ceiling(20.0)).abs() < 1e-12);
        assert!((quality_ceiling(60.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_frame_maps_to_about_unit_size_and_back() {
        let pts = [P2::new(1e-57, 3e-57), P2::new(4e-57, 2e-57)];
        let f = Frame::of(pts.iter().copied());
        for p in pts {
            let q = f.to(p);
            assert!(q.x.abs() <= 2.0 && q.y.abs() <= 2.0, "{q:?}");
            assert!(f.from(q).dist(p) <= 1e-15 * 1e-57);
        }
        assert_eq!(f.k.log2().fract(), 0.0, "a power of two");
    }

    /// A square with one diagonal between two surfaces: each triangle gets the surface
    /// its constraints name, and contradictory sides are refused.
    #[test]
    fn labels_follow_the_constraints() {
        let pts = vec![pt(0.0, 0.0), pt(1.0, 0.0), pt(1.0, 1.0), pt(0.0, 1.0)];
        let mut segs = vec![
            seg(0, 1, Some(1), None),
            seg(1, 2, Some(1), None),
            seg(2, 3, Some(2), None),
            seg(3, 0, Some(2), None),
            seg(0, 2, Some(2), Some(1)),
        ];
        let cdt = build(&pts, &segs).unwrap();
        let lab = label(&cdt, &segs).unwrap();
        let mut got: Vec<(i64, usize)> = cdt
            .inner_faces()
            .map(|f| {
                let s: usize = f.vertices().iter().map(|v| v.fix().index()).sum();
                (lab[f.fix().index()], s)
            })
            .collect();
        got.sort_unstable();
        // the triangle (0, 1, 2) is surface 1, (0, 2, 3) surface 2
        assert_eq!(got, vec![(1, 3), (2, 5)]);
        segs[1].left = Some(2);
        assert!(label(&cdt, &segs).is_none());
        // an open side (no constraint) between a patch triangle and the outside is refused
        let open: Vec<Seg> = segs
            .iter()
            .copied()
            .filter(|s| (s.a, s.b) != (1, 2))
            .collect();
        let c2 = build(&pts, &open).unwrap();
        assert!(label(&c2, &open).is_none());
    }

    #[test]
    fn holes_are_filled_from_the_end_without_losing_an_element() {
        let mut x = 99u64;
        for _ in 0..2000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let len = 1 + (x % 40) as usize;
            let holes: Vec<usize> = (0..len).filter(|i| (x >> (i % 60)) & 3 == 0).collect();
            let mut v: Vec<Option<usize>> = (0..len).map(Some).collect();
            for &h in &holes {
                v[h] = None;
            }
            let (moves, n) = fill_holes(len, holes.clone());
            for (from, to) in moves {
                v[to] = v[from];
            }
            v.truncate(n);
            let mut kept: Vec<usize> = v.iter().map(|e| e.expect("an open slot left")).collect();
            kept.sort_unstable();
            let want: Vec<usize> = (0..len).filter(|i| !holes.contains(i)).collect();
            assert_eq!(kept, want, "len {len}, holes {holes:?}");
        }
    }

    #[test]
    fn crossing_segments_do_not_triangulate() {
        let pts = vec![pt(0.0, 0.0), pt(1.0, 1.0), pt(1.0, 0.0), pt(0.0, 1.0)];
        let segs = vec![seg(0, 1, Some(1), None), seg(2, 3, Some(1), None)];
        assert!(build(&pts, &segs).is_none());
    }
}
