//! Exact power-of-two normalisation of a drawing's coordinates: the units a model is healed
//! and meshed in.
//!
//! The predicates are exact for any finite coordinates, but the quantities built on them
//! are not: squared lengths, areas and the fourth powers of the quality measure overflow
//! or underflow once coordinates pass about 1e±60. A drawing whose largest coordinate
//! magnitude lies outside `[2^-64, 2^64]`, or whose extent is below `2^-64`, is therefore
//! multiplied by `2^exp` so that its largest coordinate lies in `[1, 2)`, healed and
//! meshed there, and the mesh is multiplied back by `2^-exp`. Multiplying by a power of two
//! is exact (no mantissa changes), so the model is the drawing's own, and because every
//! tolerance of healing and meshing is relative to the drawing (or scaled here, like the
//! millimetre floor and the lengths a user states), a drawing scaled by 1e200 meshes as
//! the unit drawing does: the same faces, counts and qualities.
//!
//! Drawings inside the normal range are not touched (`exp = 0`), so their output is what
//! it always was. What stays refused: a largest coordinate above [`MAX_COORD`] or an extent
//! below [`MIN_EXTENT`] (the written mesh could not hold them as normal floating-point
//! numbers) and an extent smaller than [`crate::heal::tolerance::MIN_EXTENT`] of the
//! largest coordinate (no resolution left for the drawing's own detail).
//!
//! Guarantee: [`Frame::to_model`] and [`Frame::to_drawing`] are exact inverses on every
//! length this module passes through them (no overflow or underflow inside the accepted
//! range); areas map by `2^(2 exp)` and may leave the floating-point range in the
//! drawing's units (an area of a 1e200-wide drawing is 1e400): infinity above, NaN below,
//! which the statistics write as `null`.

use crate::attrs::AttrsFile;
use crate::certify::{Certificate, GeometricError};
use crate::engine::MeshOptions;
use crate::heal::{HealError, HealOptions, HealReport};
use crate::model::Mcp;
use crate::pipeline::ConvertError;
use crate::repair::RepairReport;
use qdconvert_geom::P2;
use qdconvert_importers::{Drawing, Entity, PointEntity};
use serde::Serialize;

/// Drawings whose largest coordinate magnitude is within `2^±NORMAL_EXP` (and whose extent
/// is at least `2^-NORMAL_EXP`) are healed and meshed in their own units.
pub const NORMAL_EXP: i32 = 64;
/// Largest coordinate magnitude accepted, drawing units.
pub const MAX_COORD: f64 = 1e290;
/// Smallest extent (bounding-box diagonal) accepted, drawing units.
pub const MIN_EXTENT: f64 = 1e-290;

/// The units a model is computed in: drawing units times `2^exp`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Frame {
    /// Model units per drawing unit, as a power of two.
    pub exp: i32,
}

/// `x × 2^e`, exact whenever the result is a normal number (two steps, so that `2^e`
/// itself never overflows).
pub fn ldexp(x: f64, e: i32) -> f64 {
    let h = e / 2;
    x * 2f64.powi(h) * 2f64.powi(e - h)
}

/// The binary exponent of a positive finite `x`: `x` lies in `[2^e, 2^(e+1))`.
fn exponent(x: f64) -> i32 {
    debug_assert!(x > 0.0 && x.is_finite());
    if x < f64::MIN_POSITIVE {
        // subnormal: bring it into the normal range first
        return exponent(x * 2f64.powi(64)) - 64;
    }
    ((x.to_bits() >> 52) & 0x7ff) as i32 - 1023
}

impl Frame {
    /// Drawing units, as read.
    pub const IDENTITY: Frame = Frame { exp: 0 };

    /// The frame `d` is healed and meshed in (see the module documentation), or why its
    /// coordinates cannot be meshed at all.
    pub fn for_drawing(d: &Drawing) -> Result<Frame, HealError> {
        let mut min = P2::new(f64::INFINITY, f64::INFINITY);
        let mut max = P2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut add = |lo: P2, hi: P2| {
            if lo.is_finite() && hi.is_finite() {
                min = P2::new(min.x.min(lo.x), min.y.min(lo.y));
                max = P2::new(max.x.max(hi.x), max.y.max(hi.y));
            }
        };
        for e in &d.curves {
            let b = e.curve.bbox();
            add(b.min, b.max);
        }
        for p in &d.points {
            add(p.at, p.at);
        }
        if !(min.x <= max.x) {
            // nothing finite: healing says what is wrong
            return Ok(Frame::IDENTITY);
        }
        let mag = [min.x, min.y, max.x, max.y]
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        // half-widths first, so that a drawing spanning nearly the whole float range does
        // not overflow its own diagonal
        let extent = 2.0 * (0.5 * (max.x - min.x)).hypot(0.5 * (max.y - min.y));
        let file = d.source.display().to_string();
        let refuse = |why: String| {
            Err(HealError::OutOfRange {
                file: file.clone(),
                what: format!("coordinates up to {mag:.3e} over an extent of {extent:.3e}: {why}"),
            })
        };
        if mag > MAX_COORD {
            return refuse(format!(
                "coordinates beyond {MAX_COORD:e} cannot be meshed and written back"
            ));
        }
        if extent > 0.0 && extent < MIN_EXTENT {
            return refuse(format!(
                "extents below {MIN_EXTENT:e} cannot be meshed and written back"
            ));
        }
        if mag == 0.0 {
            return Ok(Frame::IDENTITY);
        }
        let e = exponent(mag);
        let small = extent > 0.0 && extent < 2f64.powi(-NORMAL_EXP);
        if (-NORMAL_EXP..NORMAL_EXP).contains(&e) && !small {
            return Ok(Frame::IDENTITY);
        }
        Ok(Frame { exp: -e })
    }

    /// True when model units are drawing units.
    pub fn is_identity(self) -> bool {
        self.exp == 0
    }

    /// A length (or coordinate) in drawing units, in model units.
    pub fn to_model(self, x: f64) -> f64 {
        ldexp(x, self.exp)
    }

    /// A length (or coordinate) in model units, in drawing units.
    pub fn to_drawing(self, x: f64) -> f64 {
        ldexp(x, -self.exp)
    }

    /// An area in model units, in drawing units: infinite when it overflows, NaN when a
    /// non-zero area underflows (both are written as `null` in JSON).
    pub fn area_to_drawing(self, a: f64) -> f64 {
        let d = ldexp(ldexp(a, -self.exp), -self.exp);
        if d == 0.0 && a != 0.0 {
            f64::NAN
        } else {
            d
        }
    }

    /// An area in drawing units, in model units (the frame keeps the model's areas within
    /// f64, so this does not overflow for a bound that fits the model).
    pub fn area_to_model(self, a: f64) -> f64 {
        ldexp(ldexp(a, self.exp), self.exp)
    }

    /// A point in model units, in drawing units.
    pub fn point_to_drawing(self, p: P2) -> P2 {
        P2::new(self.to_drawing(p.x), self.to_drawing(p.y))
    }

    /// The drawing in model units (a copy; the drawing itself when this is the identity).
    pub fn drawing(self, d: &Drawing) -> std::borrow::Cow<'_, Drawing> {
        if self.is_identity() {
            return std::borrow::Cow::Borrowed(d);
        }
        let s = ldexp(1.0, self.exp);
        std::borrow::Cow::Owned(Drawing {
            source: d.source.clone(),
            unit: d.unit,
            curves: d
                .curves
                .iter()
                .map(|e| Entity {
                    curve: e.curve.scaled(s),
                    meta: e.meta.clone(),
                })
                .collect(),
            points: d
                .points
                .iter()
                .map(|p| PointEntity {
                    at: P2::new(p.at.x * s, p.at.y * s),
                    meta: p.meta.clone(),
                })
                .collect(),
            regions: d.regions.clone(),
            plane: d.plane,
            tolerance: d.tolerance.map(|t| self.to_model(t)),
            report: d.report.clone(),
        })
    }

    /// Healing options in model units: the lengths the user gave, and the frame itself
    /// (for the millimetre floor).
    pub fn heal_options(self, o: &HealOptions) -> HealOptions {
        HealOptions {
            tolerance: o.tolerance.map(|t| self.to_model(t)),
            gap: o.gap.map(|t| self.to_model(t)),
            frame: self,
            ..o.clone()
        }
    }

    /// An MCP in model units.
    pub fn mcp(self, m: Mcp) -> Mcp {
        match m {
            Mcp::Length(l) => Mcp::Length(self.to_model(l)),
            d => d,
        }
    }

    /// Mesh options in model units (the MCP lengths and the area bound the user gave).
    pub fn mesh_options(self, o: &MeshOptions) -> MeshOptions {
        let mut o = o.clone();
        if self.is_identity() {
            return o;
        }
        let p = &mut o.partition;
        for m in [
            &mut p.default_face_mcp,
            &mut p.default_edge_mcp,
            &mut p.default_vertex_mcp,
            &mut p.exterior_mcp,
        ] {
            *m = m.map(|x| self.mcp(x));
        }
        o.refine.max_area = o.refine.max_area.map(|a| self.area_to_model(a));
        o
    }

    /// The attribute file in model units (regions, sizes and points).
    pub fn attrs(self, a: &AttrsFile) -> AttrsFile {
        let mut a = a.clone();
        if self.is_identity() {
            return a;
        }
        for r in &mut a.entity {
            r.region = r.region.map(|g| g.map(|x| self.to_model(x)));
            r.mcp_size = r.mcp_size.map(|x| self.to_model(x));
            r.max_area = r.max_area.map(|x| self.area_to_model(x));
        }
        for p in &mut a.point {
            p.at = p.at.map(|x| self.to_model(x));
            p.mcp_size = p.mcp_size.map(|x| self.to_model(x));
        }
        a
    }

    /// The heal report in drawing units: tolerances, places and distances (the words of
    /// the tolerance rule keep model units, and say so).
    pub fn heal_report_to_drawing(self, r: &mut HealReport) {
        if self.is_identity() {
            return;
        }
        r.tolerance = self.to_drawing(r.tolerance);
        r.gap_tolerance = self.to_drawing(r.gap_tolerance);
        r.smallest_feature = r.smallest_feature.map(|x| self.to_drawing(x));
        for a in &mut r.actions {
            a.at = self.point_to_drawing(a.at);
            a.distance = self.to_drawing(a.distance);
        }
        r.tolerance_rule = format!(
            "{} (in the drawing's units x 2^{}, where it was healed)",
            r.tolerance_rule, self.exp
        );
    }

    /// `e`, saying that its places and lengths are in model units when they are not the
    /// drawing's.
    pub fn wrap(self, e: ConvertError) -> ConvertError {
        if self.is_identity() {
            e
        } else {
            ConvertError::InFrame {
                source: Box::new(e),
                note: self.note(),
            }
        }
    }

    /// The certificate with its places in drawing units.
    pub fn certificate_to_drawing(self, c: &Certificate) -> Certificate {
        let mut c = c.clone();
        for w in &mut c.worst {
            w.x = self.to_drawing(w.x);
            w.y = self.to_drawing(w.y);
        }
        c
    }

    /// The geometric error with its area and distance in drawing units.
    pub fn geometric_error_to_drawing(self, g: &GeometricError) -> GeometricError {
        GeometricError {
            area: self.area_to_drawing(g.area),
            hausdorff: self.to_drawing(g.hausdorff),
            ..g.clone()
        }
    }

    /// The repair report with its places in drawing units.
    pub fn repair_to_drawing(self, r: &RepairReport) -> RepairReport {
        let mut r = r.clone();
        for w in &mut r.worst_left {
            w[0] = self.to_drawing(w[0]);
            w[1] = self.to_drawing(w[1]);
        }
        r
    }

    /// A note for messages that give places or lengths in model units; empty for the
    /// identity.
    pub fn note(self) -> String {
        if self.is_identity() {
            String::new()
        } else {
            format!(
                " (places and lengths in the drawing's units x 2^{}, where it was computed)",
                self.exp
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use qdconvert_geom::Curve;
    use qdconvert_importers::{LengthUnit, Meta};

    fn square(s: f64) -> Drawing {
        let mut d = Drawing::new("sq.dxf", LengthUnit::Unitless);
        let c = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        for i in 0..4 {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            d.add_curve(
                Curve::line(P2::new(a.0 * s, a.1 * s), P2::new(b.0 * s, b.1 * s)),
                Meta::new("LINE", None),
            );
        }
        d
    }

    #[test]
    fn exponents_and_exact_round_trips() {
        assert_eq!(exponent(1.0), 0);
        assert_eq!(exponent(1.5), 0);
        assert_eq!(exponent(2.0), 1);
        assert_eq!(exponent(0.75), -1);
        assert_eq!(exponent(f64::MIN_POSITIVE / 8.0), -1025);
        let f = Frame { exp: -700 };
        for x in [1e200, 3.7e150, 1.2345678901234567e250] {
            assert_eq!(f.to_drawing(f.to_model(x)), x);
        }
        assert_eq!(ldexp(1.0, 1000), 2f64.powi(1000));
        assert!(Frame { exp: -700 }.area_to_drawing(1.0).is_infinite());
        assert!(Frame { exp: 700 }.area_to_drawing(1.0).is_nan());
        assert_eq!(Frame { exp: 700 }.area_to_drawing(0.0), 0.0);
    }

    #[test]
    fn only_drawings_outside_the_normal_range_move() {
        assert!(Frame::for_drawing(&square(1.0)).unwrap().is_identity());
        assert!(Frame::for_drawing(&square(1e18)).unwrap().is_identity());
        assert!(Frame::for_drawing(&square(1e-18)).unwrap().is_identity());
        let f = Frame::for_drawing(&square(1e200)).unwrap();
        let m = f.to_model(1e200);
        assert!((1.0..2.0).contains(&m), "{m}");
        let f = Frame::for_drawing(&square(1e-200)).unwrap();
        assert!((1.0..2.0).contains(&f.to_model(1e-200)));
        let d = square(1e-200);
        let n = f.drawing(&d);
        let b = n.bbox();
        assert!((1.0..2.0).contains(&b.max.x), "{b:?}");
    }

    #[test]
    fn beyond_the_limits_is_refused_with_the_reason() {
        let e = Frame::for_drawing(&square(1e300)).unwrap_err().to_string();
        assert!(e.contains("sq.dxf") && e.contains("beyond 1e290"), "{e}");
        let e = Frame::for_drawing(&square(1e-300)).unwrap_err().to_string();
        assert!(e.contains("below 1e-290"), "{e}");
    }
}
