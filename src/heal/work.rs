//! The working state shared by the healing stages: curves with their end vertices, vertices
//! with the curves they are held on, and the report being written.

use super::curves::{move_ends, EndMove};
use super::index::BoxTree;
use super::report::{ActionKind, Cause, HealReport};
use super::tolerance::Tolerances;
use qdconvert_geom::{BBox, Curve, P2};

/// What a curve contributes to the face structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Role {
    /// It bounds faces.
    Boundary,
    /// It is kept only as an embedded edge of the face it lies in (layer not chosen for faces).
    Embedded,
}

/// A curve being healed.
#[derive(Clone, Debug)]
pub(crate) struct WCurve {
    /// The curve as it is now (ends moved onto its vertices).
    pub curve: Curve,
    /// Index in the drawing, `None` for a bridge made by the healer.
    pub entity: Option<usize>,
    /// `Meta::label` of the source entity.
    pub label: String,
    /// Source layer.
    pub layer: Option<String>,
    /// Source name.
    pub name: Option<String>,
    /// Start and end vertex.
    pub v: [usize; 2],
    /// False once dropped.
    pub alive: bool,
    /// When the curve duplicates another one: that curve and whether they run the same way.
    pub dup: Option<(usize, bool)>,
    /// Length before healing.
    pub length: f64,
    /// Face role.
    pub role: Role,
}

impl WCurve {
    /// Alive and not a duplicate.
    pub fn live(&self) -> bool {
        self.alive && self.dup.is_none()
    }
}

/// A vertex being healed.
#[derive(Clone, Debug)]
pub(crate) struct WVertex {
    /// Position now.
    pub pos: P2,
    /// Position when the vertex was made (for the drift bound).
    pub home: P2,
    /// Curves whose interior the vertex lies on, with parameters (at most two).
    pub hosts: Vec<(usize, f64)>,
    /// How far the vertex may drift from home while following its hosts.
    pub reach: f64,
    /// Isolated drawing points at this vertex.
    pub points: Vec<usize>,
    /// False once merged into another vertex.
    pub alive: bool,
    /// A curve end no other curve met, and no gap join reached.
    pub free_end: bool,
}

impl WVertex {
    /// A vertex at `pos`.
    pub fn new(pos: P2) -> WVertex {
        WVertex {
            pos,
            home: pos,
            hosts: Vec::new(),
            reach: 0.0,
            points: Vec::new(),
            alive: true,
            free_end: false,
        }
    }
}

/// The healing state.
#[derive(Debug)]
pub(crate) struct Work {
    /// Tolerances.
    pub tol: Tolerances,
    /// Curves.
    pub curves: Vec<WCurve>,
    /// Vertices.
    pub verts: Vec<WVertex>,
    /// For each vertex, the curve ends at it: `(curve, 0 start | 1 end)`.
    pub inc: Vec<Vec<(usize, usize)>>,
    /// The report.
    pub report: HealReport,
    /// Holds to report once the relaxation has placed their vertices.
    pub pending: Vec<(usize, ActionKind, Cause, Vec<String>)>,
}

impl Work {
    /// A box tree over the live vertices, each a point box tagged with its index.
    pub fn vertex_tree(&self) -> BoxTree {
        BoxTree::new(
            self.verts
                .iter()
                .enumerate()
                .filter(|(_, x)| x.alive)
                .map(|(i, x)| {
                    (
                        BBox {
                            min: x.pos,
                            max: x.pos,
                        },
                        i as u32,
                    )
                })
                .collect(),
        )
    }

    /// Moves the ends of curve `ci` onto its vertices' current positions, exactly.
    pub fn fit_ends(&mut self, ci: usize) {
        let c = &self.curves[ci];
        let (ns, ne) = (self.verts[c.v[0]].pos, self.verts[c.v[1]].pos);
        let (k, how) = move_ends(&c.curve, ns, ne, self.tol.exact);
        if how == EndMove::Replaced {
            let label = c.label.clone();
            self.report.warn(format!(
                "{label}: moving its ends by up to the snap tolerance left no exact curve of its kind; it is kept as a polyline through its points"
            ));
        }
        self.curves[ci].curve = k;
    }

    /// Rebuilds the incidence lists from the live curves.
    pub fn rebuild_incidence(&mut self) {
        let mut inc = vec![Vec::new(); self.verts.len()];
        for (i, c) in self.curves.iter().enumerate() {
            if c.alive {
                inc[c.v[0]].push((i, 0));
                inc[c.v[1]].push((i, 1));
            }
        }
        self.inc = inc;
    }

    /// Labels of the curves with an end at vertex `v`.
    pub fn labels_at(&self, v: usize) -> Vec<String> {
        self.inc
            .get(v)
            .map(|l| {
                l.iter()
                    .map(|&(c, _)| self.curves[c].label.clone())
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// Union–find over indices, for loop detection and components.
#[derive(Clone, Debug)]
pub(crate) struct Dsu {
    parent: Vec<usize>,
}

impl Dsu {
    /// `n` singletons.
    pub fn new(n: usize) -> Dsu {
        Dsu {
            parent: (0..n).collect(),
        }
    }
    /// Grows to `n` elements.
    pub fn grow(&mut self, n: usize) {
        while self.parent.len() < n {
            let k = self.parent.len();
            self.parent.push(k);
        }
    }
    /// Representative of `i`.
    pub fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }
    /// Joins the sets of `a` and `b`; false when they were already one.
    pub fn union(&mut self, a: usize, b: usize) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return false;
        }
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        self.parent[hi] = lo;
        true
    }
}
