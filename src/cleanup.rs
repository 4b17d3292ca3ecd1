//! Clean-up by edge collapse on the finished mesh (opt-in, `--cleanup`): the thesis's vertex
//! merging (§2.1.3) applied after the fact. The merging itself is decided on the partition
//! before triangulation ([`crate::quadtree::merge`]); this pass only removes what is left.
//!
//! The partition places crossings wherever the curves cut the cell sides, so a crossing can
//! land arbitrarily close to a cell corner and leave a sliver. The thesis merges such a
//! node pair when a triangle's quality Q (eq. 3.1) is below the cut-off `q_t`. Here, for
//! every triangle with `Q < q_t` in output order, its shortest side `(u, v)` is collapsed
//! onto `v` when `u` may move:
//!
//! * a *free* node (classified on a surface, not on a model vertex or curve) may move to
//!   any neighbour; the boundary stays where the partition put it;
//! * a node *on a curve* (a crossing) may move along its line element to the next node of
//!   the same curve (another crossing, or the curve's end vertex) when that is at most a
//!   quarter of the triangle's longest side away: the chain of line elements loses one
//!   element and stays a chain from vertex to vertex, so a crossing a hair from a model
//!   vertex stops making a sliver. Model vertices never move.
//!
//! In both cases the collapse
//!
//! * keeps every remaining triangle around `u` counter-clockwise with positive area,
//! * satisfies the link condition (the nodes adjacent to both `u` and `v` are exactly the
//!   apexes of the triangles on the side `uv`), so the mesh stays a conforming manifold
//!   triangulation, and
//! * raises the minimum Q of the triangles it changes.
//!
//! The triangles on `uv` disappear and their neighbours take their place; each face's
//! triangles still tile exactly its chord polygon (for a free node the polygon is
//! unchanged, for a crossing it loses the vertex `u`). Collapses run one after another in
//! a fixed order, so the result is deterministic; unused nodes are removed at the end,
//! keeping the order of the rest. It changes no topology: a collapse that would is refused.

use crate::quality::quality;
use qdconvert_exporters::Mesh;
use qdconvert_geom::P2;

/// What a clean-up pass did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CleanupStats {
    /// Side collapses made.
    pub merged: usize,
    /// Triangles removed (two per interior collapse).
    pub removed_triangles: usize,
}

fn pos(m: &Mesh, n: u32) -> P2 {
    let p = m.nodes[n as usize];
    P2::new(p[0], p[1])
}

fn q_of(m: &Mesh, t: [u32; 3]) -> f64 {
    quality(pos(m, t[0]), pos(m, t[1]), pos(m, t[2]))
}

fn area2(m: &Mesh, t: [u32; 3]) -> f64 {
    let (a, b, c) = (pos(m, t[0]), pos(m, t[1]), pos(m, t[2]));
    (b - a).cross(c - a)
}

/// Per node, the line elements using it; line liveness.
struct Lines {
    of: Vec<Vec<u32>>,
    alive: Vec<bool>,
}

/// Merges vertices of triangles with quality below `q_t` (in `(0, 1)`), in place.
pub fn collapse_slivers(mesh: &mut Mesh, q_t: f64) -> CleanupStats {
    let mut stats = CleanupStats::default();
    let n = mesh.nodes.len();
    let mut incident: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (i, t) in mesh.triangles.iter().enumerate() {
        for &v in t {
            incident[v as usize].push(i as u32);
        }
    }
    let mut lines = Lines {
        of: vec![Vec::new(); n],
        alive: vec![true; mesh.lines.len()],
    };
    for (i, l) in mesh.lines.iter().enumerate() {
        lines.of[l[0] as usize].push(i as u32);
        lines.of[l[1] as usize].push(i as u32);
    }
    let mut alive = vec![true; mesh.triangles.len()];
    for i in 0..mesh.triangles.len() {
        if !alive[i] || mesh.triangle_quality[i] >= q_t {
            continue;
        }
        let t = mesh.triangles[i];
        // sides by length, shortest first; try each end of each as the free node
        let mut sides = [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])];
        sides.sort_by(|a, b| {
            let la = pos(mesh, a.0).dist(pos(mesh, a.1));
            let lb = pos(mesh, b.0).dist(pos(mesh, b.1));
            la.total_cmp(&lb)
        });
        let longest = {
            let (a, b) = sides[2];
            pos(mesh, a).dist(pos(mesh, b))
        };
        'sides: for &(a, b) in &sides {
            for (u, v) in [(a, b), (b, a)] {
                if try_collapse(mesh, &mut incident, &mut alive, &mut lines, u, v, longest) {
                    stats.merged += 1;
                    break 'sides;
                }
            }
        }
    }
    // compact: triangles, then nodes
    let keep: Vec<usize> = (0..mesh.triangles.len()).filter(|&i| alive[i]).collect();
    stats.removed_triangles = mesh.triangles.len() - keep.len();
    if stats.merged == 0 {
        return stats;
    }
    let keep_lines: Vec<usize> = (0..mesh.lines.len()).filter(|&i| lines.alive[i]).collect();
    mesh.lines = keep_lines.iter().map(|&i| mesh.lines[i]).collect();
    mesh.line_curve = keep_lines.iter().map(|&i| mesh.line_curve[i]).collect();
    mesh.triangles = keep.iter().map(|&i| mesh.triangles[i]).collect();
    mesh.triangle_surface = keep.iter().map(|&i| mesh.triangle_surface[i]).collect();
    mesh.triangle_depth = keep.iter().map(|&i| mesh.triangle_depth[i]).collect();
    mesh.triangle_partition = keep.iter().map(|&i| mesh.triangle_partition[i]).collect();
    let mut used = vec![false; n];
    for t in &mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    for l in &mesh.lines {
        used[l[0] as usize] = true;
        used[l[1] as usize] = true;
    }
    for p in &mesh.points {
        used[p.node as usize] = true;
    }
    let mut new_id = vec![u32::MAX; n];
    let mut next = 0u32;
    for (k, &u) in used.iter().enumerate() {
        if u {
            new_id[k] = next;
            next += 1;
        }
    }
    mesh.nodes = (0..n).filter(|&k| used[k]).map(|k| mesh.nodes[k]).collect();
    mesh.node_entity = (0..n)
        .filter(|&k| used[k])
        .map(|k| mesh.node_entity[k])
        .collect();
    for t in &mut mesh.triangles {
        *t = t.map(|v| new_id[v as usize]);
    }
    for l in &mut mesh.lines {
        *l = l.map(|v| new_id[v as usize]);
    }
    for p in &mut mesh.points {
        p.node = new_id[p.node as usize];
    }
    let qual: Vec<f64> = mesh.triangles.iter().map(|&t| q_of(mesh, t)).collect();
    mesh.triangle_quality = qual;
    stats
}

/// Collapses the side `(u, v)` onto `v` when the rules of the module allow it.
#[allow(clippy::too_many_arguments)] // the mesh, its two adjacency maps, the side
fn try_collapse(
    mesh: &mut Mesh,
    incident: &mut [Vec<u32>],
    alive: &mut [bool],
    lines: &mut Lines,
    u: u32,
    v: u32,
    longest: f64,
) -> bool {
    if u == v {
        return false;
    }
    // which nodes may move (module doc): free ones, and crossings along their own curve
    let along = match mesh.node_entity[u as usize].dim {
        2 => None,
        1 => {
            let curve = mesh.node_entity[u as usize].tag;
            let own: Vec<u32> = lines.of[u as usize]
                .iter()
                .copied()
                .filter(|&l| lines.alive[l as usize])
                .collect();
            if own.len() != 2
                || own.iter().any(|&l| mesh.line_curve[l as usize] != curve)
                || pos(mesh, u).dist(pos(mesh, v)) > 0.25 * longest
            {
                return false;
            }
            let Some(&gone) = own.iter().find(|&&l| mesh.lines[l as usize].contains(&v)) else {
                return false;
            };
            let kept = if own[0] == gone { own[1] } else { own[0] };
            if mesh.lines[kept as usize].contains(&v) {
                return false; // a closed chain of two elements: nothing would be left
            }
            Some((gone, kept))
        }
        _ => return false,
    };
    let around_u: Vec<u32> = incident[u as usize]
        .iter()
        .copied()
        .filter(|&t| alive[t as usize])
        .collect();
    let (on_side, moved): (Vec<u32>, Vec<u32>) = around_u
        .iter()
        .partition(|&&t| mesh.triangles[t as usize].contains(&v));
    if on_side.is_empty() || on_side.len() > 2 {
        return false;
    }
    // a free node's triangles are in one surface (it is inside one face); all of u's
    // triangles in one partition (a node on an interface stays: interfaces stay flat)
    let (s, part) = (
        mesh.triangle_surface[around_u[0] as usize],
        mesh.triangle_partition[around_u[0] as usize],
    );
    if around_u.iter().any(|&t| {
        (along.is_none() && mesh.triangle_surface[t as usize] != s)
            || mesh.triangle_partition[t as usize] != part
    }) {
        return false;
    }
    // link condition
    let apex = |t: u32| {
        let tri = mesh.triangles[t as usize];
        tri.into_iter()
            .find(|&x| x != u && x != v)
            .unwrap_or(u32::MAX)
    };
    let mut apexes: Vec<u32> = on_side.iter().map(|&t| apex(t)).collect();
    apexes.sort_unstable();
    let nbrs = |x: u32| {
        let mut s: Vec<u32> = incident[x as usize]
            .iter()
            .filter(|&&t| alive[t as usize])
            .flat_map(|&t| mesh.triangles[t as usize])
            .filter(|&y| y != x)
            .collect();
        s.sort_unstable();
        s.dedup();
        s
    };
    let (nu, nv) = (nbrs(u), nbrs(v));
    let common: Vec<u32> = nu
        .iter()
        .copied()
        .filter(|x| nv.binary_search(x).is_ok())
        .collect();
    if common != apexes {
        return false;
    }
    // orientation and quality
    let before = around_u
        .iter()
        .map(|&t| mesh.triangle_quality[t as usize])
        .fold(f64::INFINITY, f64::min);
    let mut after = f64::INFINITY;
    let mut new_tris = Vec::with_capacity(moved.len());
    for &t in &moved {
        let tri = mesh.triangles[t as usize].map(|x| if x == u { v } else { x });
        if !(area2(mesh, tri) > 0.0) {
            return false;
        }
        let q = q_of(mesh, tri);
        after = after.min(q);
        new_tris.push((t, tri, q));
    }
    if !(after > before) {
        return false;
    }
    for &t in &on_side {
        alive[t as usize] = false;
    }
    for (t, tri, q) in new_tris {
        mesh.triangles[t as usize] = tri;
        mesh.triangle_quality[t as usize] = q;
        incident[v as usize].push(t);
    }
    incident[u as usize].clear();
    if let Some((gone, kept)) = along {
        lines.alive[gone as usize] = false;
        let l = &mut mesh.lines[kept as usize];
        *l = l.map(|x| if x == u { v } else { x });
        lines.of[v as usize].push(kept);
        lines.of[u as usize].clear();
    }
    true
}
