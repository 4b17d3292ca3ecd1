//! Node names of the partition: lattice points, special nodes and leaf-local nodes, and
//! the hash map keyed by them (see the module doc of [`crate::quadtree`], "Nodes").

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// What a special node is, in order of priority (a node that is several things is the
/// first). Grid points that are no special node are quadtree corners.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum NodeKind {
    /// A model vertex.
    Vertex(u32),
    /// A point on a model edge at parameter `t` (a crossing or an extra curve node).
    OnEdge(u32, f64),
    /// A point a leaf's quality refinement added on a cell side, on no model entity.
    Side,
}

/// A node name (see the module doc): a grid point `(i, j)` of the `2^max_depth` lattice, a
/// special node (index into [`Tree::nodes`]), or a node local to one leaf.
pub(crate) type Key = u64;

const TAG_SHIFT: u32 = 62;
const TAG_SPECIAL: u64 = 1 << TAG_SHIFT;
const TAG_LOCAL: u64 = 2 << TAG_SHIFT;
const PAYLOAD: u64 = (1 << TAG_SHIFT) - 1;

/// Key of the lattice point `(i, j)` (both at most `2^29`).
#[inline]
pub(crate) fn corner_key(i: u32, j: u32) -> Key {
    ((i as u64) << 31) | j as u64
}

/// Key of special node `n`.
#[inline]
pub(crate) fn special_key(n: u32) -> Key {
    TAG_SPECIAL | n as u64
}

/// Bits of a local node's index within its leaf.
const LOCAL_BITS: u32 = 20;

/// Most local nodes one leaf may have (a template centre, or the Steiner points of its
/// quality refinement).
pub(crate) const MAX_LOCAL: u32 = 1 << LOCAL_BITS;

/// Key of the `k`-th local node (`k <` [`MAX_LOCAL`]) of the leaf at position `leaf` in
/// the leaf order.
#[inline]
pub(crate) fn local_key(leaf: u32, k: u32) -> Key {
    debug_assert!(k < MAX_LOCAL);
    TAG_LOCAL | ((leaf as u64) << LOCAL_BITS) | k as u64
}

/// What a key names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum KeyKind {
    /// Lattice point `(i, j)`.
    Corner(u32, u32),
    /// Special node index.
    Special(u32),
    /// Local node `k` of the leaf at position `leaf`.
    Local(u32, u32),
}

/// Decodes a key.
#[inline]
pub(crate) fn key_kind(k: Key) -> KeyKind {
    match k >> TAG_SHIFT {
        0 => KeyKind::Corner((k >> 31) as u32, (k & ((1 << 31) - 1)) as u32),
        1 => KeyKind::Special((k & PAYLOAD) as u32),
        _ => KeyKind::Local(
            ((k & PAYLOAD) >> LOCAL_BITS) as u32,
            (k & (MAX_LOCAL as u64 - 1)) as u32,
        ),
    }
}

/// A small multiplicative hasher for the node and line tables (keys are exact float bits).
#[derive(Default, Clone, Copy)]
pub(crate) struct FastHasher(u64);

impl Hasher for FastHasher {
    fn finish(&self) -> u64 {
        // the product's low bits depend only on the key's low bits, which are all zero for
        // lattice keys and dyadic float bits: fold the well-mixed high bits down (the
        // table takes its bucket from the low bits)
        let h = self.0;
        (h ^ (h >> 32)).wrapping_mul(0xff51_afd7_ed55_8ccd) ^ (h >> 29)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    #[inline]
    fn write_u8(&mut self, x: u8) {
        self.write_u64(x as u64);
    }
    #[inline]
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(26) ^ x).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
}

/// A hash map with [`FastHasher`]: no per-process random state, so its order (and anything
/// that follows it) is the same on every run.
pub(crate) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FastHasher>>;
/// A hash set with [`FastHasher`] (see [`FastMap`]).
pub(crate) type FastSet<K> = std::collections::HashSet<K, BuildHasherDefault<FastHasher>>;
