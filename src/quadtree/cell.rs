//! Cells of the tree and what a leaf holds: edge pieces, model vertices, refinement
//! points, and the label of its interior.

use crate::model::Side;

/// Sentinel for "no cell".
pub(crate) const NONE: u32 = u32::MAX;

/// A piece of a model edge inside one cell: the parameter interval `[ta, tb]` of edge
/// `edge`, from node `a` to node `b` (special node indices).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Piece {
    pub edge: u32,
    pub ta: f64,
    pub tb: f64,
    pub a: u32,
    pub b: u32,
    /// Bit 0: the piece lies on the vertical line through its ends (both ends and its
    /// middle share x); bit 1: on the horizontal line (they share y).
    pub line: u8,
}

/// What a leaf holds.
#[derive(Clone, Debug, Default)]
pub(crate) struct Content {
    pub pieces: Vec<Piece>,
    /// Model vertices in the closed cell.
    pub vertices: Vec<u32>,
    /// Refinement points in the closed cell.
    pub refine: Vec<u32>,
}

impl Content {
    pub(crate) fn is_empty(&self) -> bool {
        self.pieces.is_empty() && self.vertices.is_empty() && self.refine.is_empty()
    }
}

/// The label of a leaf's interior (for leaves without chords).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Label {
    Unknown,
    Exterior,
    Face(u32),
}

impl From<Side> for Label {
    fn from(s: Side) -> Label {
        match s {
            Side::Exterior => Label::Exterior,
            Side::Face(f) => Label::Face(f.0),
        }
    }
}

/// A materialised cell of the tree.
#[derive(Clone, Debug)]
pub(crate) struct Cell {
    pub ix: u32,
    pub iy: u32,
    pub parent: u32,
    /// First of four consecutive children, or NONE for a leaf.
    pub children: u32,
    pub depth: u8,
    /// For a leaf: the depth of its leaves — its own depth for an ordinary leaf, deeper for
    /// a uniform block standing for its complete subtree.
    pub target: u8,
    /// After the partition: the leaf is empty (no content, touches no special node), so it
    /// and every implicit leaf of its block are meshed from templates.
    pub empty: bool,
    pub label: Label,
    pub content: Option<Box<Content>>,
}

impl Cell {
    pub fn is_leaf(&self) -> bool {
        self.children == NONE
    }
}

/// Side directions: west, east, south, north.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dir {
    W = 0,
    E = 1,
    S = 2,
    N = 3,
}

pub(crate) const DIRS: [Dir; 4] = [Dir::W, Dir::E, Dir::S, Dir::N];
