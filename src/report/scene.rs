//! What the pictures show, computed once from the mesh: the fitted view transform, the
//! colour class of every triangle in each view, the legend and the histogram.

use std::collections::{BTreeMap, HashMap};

use qdconvert_exporters::Mesh;

use super::colour::{group_colour, viridis, Rgb, UNKNOWN_SURFACE};
use super::ReportError;

/// Number of histogram bins (and quality colour classes): width 0.05 over [0, 1].
pub(crate) const BINS: usize = 20;

/// View units per pixel: view coordinates are integers in tenths of a pixel.
pub(crate) const UNITS_PER_PX: i32 = 10;

/// Bin of a quality value: `⌊20 Q⌋` clamped to 0..=19 (Q = 1 falls in the last bin, NaN in
/// the first: a triangle whose quality cannot be computed is as bad as it gets).
pub(crate) fn bin_of(q: f64) -> usize {
    if q.is_nan() {
        return 0;
    }
    ((q * BINS as f64).floor().max(0.0) as usize).min(BINS - 1)
}

/// Colour of quality bin `b`: viridis at the bin's centre.
pub(crate) fn bin_colour(b: usize) -> Rgb {
    viridis((b as f64 + 0.5) / BINS as f64)
}

/// A legend entry of the physical-group view: what a colour class stands for.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum GroupKey {
    /// The surface's first physical group (dimension 2), by tag.
    Physical(u32),
    /// A surface without physical groups, by tag.
    Surface(u32),
    /// A triangle on a surface tag that `Mesh::surfaces` does not list.
    UnknownSurface,
}

/// One legend entry.
#[derive(Clone, Debug)]
pub(crate) struct LegendEntry {
    /// Text shown.
    pub name: String,
    /// Fill colour.
    pub colour: Rgb,
    /// Triangles in this class.
    pub triangles: usize,
}

/// Maps model coordinates to view units, aspect ratio kept, y up, content centred.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Fit {
    /// Half of the bounding box minimum (halves cannot overflow when subtracted).
    half_min: [f64; 2],
    /// Half of the bounding box maximum.
    half_max: [f64; 2],
    /// View units per half model unit.
    scale: f64,
    /// Offsets that centre the content in the view.
    offset: [f64; 2],
}

impl Fit {
    /// Fits the box `[min, max]` into a square view of `size` units with `margin` units on
    /// every side. A box of zero width or height is centred; one that is a point sits in
    /// the middle.
    pub(crate) fn new(min: [f64; 2], max: [f64; 2], size: f64, margin: f64) -> Fit {
        let half_min = [min[0] * 0.5, min[1] * 0.5];
        let half_max = [max[0] * 0.5, max[1] * 0.5];
        let ext = [half_max[0] - half_min[0], half_max[1] - half_min[1]];
        let room = (size - 2.0 * margin).max(1.0);
        let longest = ext[0].max(ext[1]);
        let scale = if longest > 0.0 && longest.is_finite() {
            room / longest
        } else {
            0.0
        };
        let offset = [(size - ext[0] * scale) * 0.5, (size - ext[1] * scale) * 0.5];
        Fit {
            half_min,
            half_max,
            scale,
            offset,
        }
    }

    /// View coordinates (units, y down) of a model point, rounded to the unit and clamped to
    /// the 15-bit range the path builder packs.
    pub(crate) fn apply(&self, p: [f64; 2]) -> (i32, i32) {
        let x = self.offset[0] + (p[0] * 0.5 - self.half_min[0]) * self.scale;
        let y = self.offset[1] + (self.half_max[1] - p[1] * 0.5) * self.scale;
        // `as` saturates and maps NaN to 0; the clamp keeps the packing valid.
        let r = |v: f64| (v.round() as i32).clamp(0, super::paths::MAX_COORD);
        (r(x), r(y))
    }
}

/// Everything the drawing needs, checked and precomputed.
pub(crate) struct Scene<'a> {
    /// The mesh (checked: every element's nodes exist).
    mesh: &'a Mesh,
    /// View coordinates of every node, packed (see [`super::paths::pack`]).
    points: Vec<u32>,
    /// Legend class of each triangle in the group view.
    pub group_class: Vec<u32>,
    /// The legend, in class order.
    pub legend: Vec<LegendEntry>,
    /// Quality bin of each triangle.
    pub quality_class: Vec<u32>,
    /// Triangles per quality bin.
    pub histogram: [u64; BINS],
    /// Node count of the mesh.
    pub node_count: usize,
}

/// Checks what the drawing relies on: per-triangle vectors as long as the triangle list,
/// node indices in range, coordinates of used nodes finite. Orientation and degeneracy are
/// not checked: a report is where bad triangles should show, not fail.
fn check(mesh: &Mesh) -> Result<(), ReportError> {
    let bad = |m: String| Err(ReportError::InconsistentMesh(m));
    let nt = mesh.triangles.len();
    for (name, len) in [
        ("triangle_surface", mesh.triangle_surface.len()),
        ("triangle_quality", mesh.triangle_quality.len()),
    ] {
        if len != nt {
            return bad(format!("{nt} triangles but {len} entries in {name}"));
        }
    }
    if mesh.line_curve.len() != mesh.lines.len() {
        return bad(format!(
            "{} lines but {} entries in line_curve",
            mesh.lines.len(),
            mesh.line_curve.len()
        ));
    }
    let n = mesh.nodes.len();
    let node_ok = |v: u32| {
        mesh.nodes
            .get(v as usize)
            .is_some_and(|p| p[0].is_finite() && p[1].is_finite())
    };
    for (i, t) in mesh.triangles.iter().enumerate() {
        if let Some(&v) = t.iter().find(|&&v| !node_ok(v)) {
            return bad(node_problem("triangle", i, v, n, mesh));
        }
    }
    for (i, l) in mesh.lines.iter().enumerate() {
        if let Some(&v) = l.iter().find(|&&v| !node_ok(v)) {
            return bad(node_problem("line", i, v, n, mesh));
        }
    }
    Ok(())
}

fn node_problem(what: &str, i: usize, v: u32, n: usize, mesh: &Mesh) -> String {
    match mesh.nodes.get(v as usize) {
        None => format!("{what} {i} uses node {v}, but there are {n} nodes"),
        Some(p) => format!("{what} {i} uses node {v} at non-finite {p:?}"),
    }
}

/// Bounding box of the nodes that elements use, or `None` when there are no elements.
fn used_bbox(mesh: &Mesh) -> Option<([f64; 2], [f64; 2])> {
    let mut min = [f64::INFINITY; 2];
    let mut max = [f64::NEG_INFINITY; 2];
    let used = mesh
        .triangles
        .iter()
        .flat_map(|t| t.iter())
        .chain(mesh.lines.iter().flat_map(|l| l.iter()));
    let mut any = false;
    for &v in used {
        let p = mesh.nodes[v as usize];
        any = true;
        for k in 0..2 {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    }
    any.then_some((min, max))
}

/// The legend and each triangle's class in the group view. Surface → its first physical
/// group; surfaces without one are their own class; classes are ordered physical groups by
/// tag, then bare surfaces by tag, then unknown surfaces, and coloured in that order.
fn groups(mesh: &Mesh) -> (Vec<u32>, Vec<LegendEntry>) {
    let mut key_of_surface: HashMap<u32, GroupKey> = HashMap::new();
    for s in &mesh.surfaces {
        key_of_surface
            .entry(s.tag)
            .or_insert_with(|| match s.physicals.first() {
                Some(&g) => GroupKey::Physical(g),
                None => GroupKey::Surface(s.tag),
            });
    }
    let key = |s: u32| {
        key_of_surface
            .get(&s)
            .cloned()
            .unwrap_or(GroupKey::UnknownSurface)
    };
    let mut counts: BTreeMap<GroupKey, usize> = BTreeMap::new();
    for &s in &mesh.triangle_surface {
        *counts.entry(key(s)).or_insert(0) += 1;
    }
    let class_of: BTreeMap<GroupKey, u32> = counts
        .keys()
        .enumerate()
        .map(|(i, k)| (k.clone(), i as u32))
        .collect();
    let mut names: HashMap<u32, &str> = HashMap::new();
    for g in mesh.physical_groups.iter().filter(|g| g.dim == 2) {
        names.entry(g.tag).or_insert(&g.name);
    }
    let legend = counts
        .iter()
        .enumerate()
        .map(|(i, (k, &n))| {
            let (name, colour) = match k {
                GroupKey::Physical(g) => (
                    match names.get(g) {
                        Some(name) => (*name).to_string(),
                        None => format!("physical group {g}"),
                    },
                    group_colour(i),
                ),
                GroupKey::Surface(s) => (format!("surface {s} (no group)"), group_colour(i)),
                GroupKey::UnknownSurface => ("unknown surface".to_string(), UNKNOWN_SURFACE),
            };
            LegendEntry {
                name,
                colour,
                triangles: n,
            }
        })
        .collect();
    // Surface → class once, then per triangle a lookup.
    let mut class_of_surface: HashMap<u32, u32> = HashMap::new();
    let class = mesh
        .triangle_surface
        .iter()
        .map(|&s| {
            *class_of_surface
                .entry(s)
                .or_insert_with(|| class_of.get(&key(s)).copied().unwrap_or(0))
        })
        .collect();
    (class, legend)
}

impl<'a> Scene<'a> {
    /// Checks the mesh and prepares both views for a square of `size` units with `margin`
    /// units left free on every side.
    pub(crate) fn new(mesh: &'a Mesh, size: f64, margin: f64) -> Result<Scene<'a>, ReportError> {
        check(mesh)?;
        let fit = match used_bbox(mesh) {
            Some((min, max)) => Fit::new(min, max, size, margin),
            None => Fit::new([0.0; 2], [0.0; 2], size, margin),
        };
        let points: Vec<u32> = mesh
            .nodes
            .iter()
            .map(|&p| {
                let (x, y) = fit.apply(p);
                super::paths::pack(x, y)
            })
            .collect();
        let (group_class, legend) = groups(mesh);
        let mut histogram = [0u64; BINS];
        let quality_class = mesh
            .triangle_quality
            .iter()
            .map(|&q| {
                let b = bin_of(q);
                histogram[b] += 1;
                b as u32
            })
            .collect();
        Ok(Scene {
            mesh,
            points,
            group_class,
            legend,
            quality_class,
            histogram,
            node_count: mesh.nodes.len(),
        })
    }
}

impl Scene<'_> {
    /// Number of triangles.
    pub(crate) fn triangle_count(&self) -> usize {
        self.mesh.triangles.len()
    }

    /// Number of line elements.
    pub(crate) fn line_count(&self) -> usize {
        self.mesh.lines.len()
    }

    /// Triangle `t` as packed view points (`t` in range: callers iterate the mesh's).
    pub(crate) fn triangle(&self, t: usize) -> [u32; 3] {
        match self.mesh.triangles.get(t) {
            Some(tri) => tri.map(|v| self.point(v)),
            None => [0; 3],
        }
    }

    /// Every triangle as packed view points, in mesh order.
    pub(crate) fn triangles(&self) -> impl Iterator<Item = [u32; 3]> + '_ {
        self.mesh.triangles.iter().map(|t| t.map(|v| self.point(v)))
    }

    /// Every line element as packed view points, in mesh order.
    pub(crate) fn lines(&self) -> impl Iterator<Item = [u32; 2]> + '_ {
        self.mesh.lines.iter().map(|l| l.map(|v| self.point(v)))
    }

    /// Packed view point of node `v` (checked in range by [`Scene::new`]).
    fn point(&self, v: u32) -> u32 {
        self.points.get(v as usize).copied().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_follow_the_thesis_histograms() {
        assert_eq!(bin_of(0.0), 0);
        assert_eq!(bin_of(0.049), 0);
        assert_eq!(bin_of(0.05), 1);
        assert_eq!(bin_of(0.85), 17);
        assert_eq!(bin_of(0.6928), 13);
        assert_eq!(bin_of(0.8660), 17);
        assert_eq!(bin_of(0.9897), 19);
        assert_eq!(bin_of(1.0), 19);
        assert_eq!(bin_of(1.5), 19);
        assert_eq!(bin_of(-0.2), 0);
        assert_eq!(bin_of(f64::NAN), 0);
    }

    #[test]
    fn fit_keeps_aspect_and_puts_y_up() {
        // A 2 × 1 box in a 100-unit view with 10 free: x spans 10..90, y is centred.
        let f = Fit::new([0.0, 0.0], [2.0, 1.0], 100.0, 10.0);
        assert_eq!(f.apply([0.0, 0.0]), (10, 70));
        assert_eq!(f.apply([2.0, 1.0]), (90, 30));
        assert_eq!(f.apply([1.0, 0.5]), (50, 50));
    }

    #[test]
    fn fit_survives_degenerate_and_huge_boxes() {
        let f = Fit::new([3.0, 3.0], [3.0, 3.0], 100.0, 10.0);
        assert_eq!(f.apply([3.0, 3.0]), (50, 50));
        let f = Fit::new([-1e308, -1e308], [1e308, 1e308], 100.0, 10.0);
        assert_eq!(f.apply([-1e308, -1e308]), (10, 90));
        assert_eq!(f.apply([1e308, 1e308]), (90, 10));
        let f = Fit::new([0.0, 5.0], [0.0, 7.0], 100.0, 0.0);
        assert_eq!(f.apply([0.0, 5.0]), (50, 100));
    }
}
