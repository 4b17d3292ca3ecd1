//! The healing tolerances, derived from the drawing itself (never one global constant).
//!
//! Five distances, all in drawing units:
//!
//! * **snap** — points closer than this are one point: curve ends merge into one vertex, a
//!   vertex this close to a curve moves onto it, coincident curves merge, a straight line
//!   passing this close outside a circle touches it. Unless the caller
//!   gives it, it is the largest of
//!   - `1e-5 ×` the drawing's extent (bounding-box diagonal), or [`FEATURE_SNAP`] (1e-3) of
//!     the smallest feature longer than that where this is less: ten times the resolution at
//!     which the model is validated (curves flattened at `1e-6` of its size), so that two
//!     curves the engine could not tell apart are always one for the healer, and still far
//!     below what CAD tools mean as a feature (the world map's 1e-6 gaps on a 27-unit
//!     extent heal; a 65 mm board snaps at 0.7 µm);
//!   - the file's stated tolerance (STEP uncertainty, IGES resolution), when it states one,
//!     at most [`MAX_REL_STATED_FILE`] (1e-3) of the extent, so that a file claiming 1e30
//!     cannot collapse the drawing;
//!   - for millimetre drawings, 1 nm (`1e-6` mm): no manufacturing process resolves less;
//!     also at most 1e-4 of the extent, so that a drawing of any size heals as its scaled
//!     copy does;
//!   - the floating-point floor, `2^-40 ×` the largest coordinate magnitude, so that
//!     coordinates far from the origin still snap what their last bits scatter.
//!
//!   Beyond the feature fraction, the snap tolerance is not capped by the smallest feature:
//!   a curve shorter than it collapses, and the report warns with that curve's name and
//!   length.
//! * **gap** — a *free* curve end (one no other curve meets) joins the nearest vertex or
//!   curve within this distance: the near-miss joins of hand-made drawings. Unless given, it
//!   is `min(1e-3 × extent, ½ × smallest feature)`, never below the snap tolerance, where the
//!   smallest feature is the shortest curve longer than the snap tolerance (a closed curve
//!   counts its diameter). Half the smallest feature keeps every join from swallowing a whole
//!   curve; closed outlines have no free ends, so nothing that is already closed moves.
//! * **coincident** — two curves between the same two vertices are one curve drawn twice
//!   when they never stray farther apart than the snap tolerance, or than the gap tolerance
//!   if that is at most [`COINCIDENT_SLOPE`] (5e-3) of their length: a circle and its
//!   Bézier approximation, a hatch boundary on the lines it was made from.
//! * **exact** — the floating-point resolution of the drawing, `2^-44 ×` (largest coordinate
//!   magnitude + extent): intersection points and vertices closer than this are one point.
//! * **point** — the model's point resolution, [`POINT`] (1e-10) `×` extent, at least
//!   *exact*: a crossing found this close to a vertex or to another crossing is at that
//!   vertex (three stroke outlines crossing at one place give crossings a few 1e-12 apart,
//!   which would otherwise become an edge the model rejects as having no length).

use super::HealError;

/// Largest coordinate magnitude a drawing may have: areas and squared lengths of the
/// drawing (and the fourth powers in quality measures) stay far from overflow.
pub const MAX_COORD: f64 = 1e60;
/// Smallest extent a drawing may have, for the same reason towards underflow.
pub const MIN_EXTENT: f64 = 1e-60;

/// Largest millimetre floor of the snap tolerance, relative to the extent.
pub const MAX_REL_STATED: f64 = 1e-4;
/// Largest tolerance a file may state, relative to the extent (the gap tolerance's share).
pub const MAX_REL_STATED_FILE: f64 = 1e-3;

/// The model's point resolution relative to the extent: a tenth of the endpoint tolerance
/// [`ModelBuilder`](crate::model::ModelBuilder) checks edges against.
pub const POINT: f64 = crate::model::ENDPOINT_TOL / 10.0;

/// Relative snap tolerance (of the extent).
pub const REL_SNAP: f64 = 1e-5;
/// Relative gap tolerance (of the extent), before the smallest-feature cap.
pub const REL_GAP: f64 = 1e-3;
/// Fraction of the smallest feature (longer than `REL_SNAP ×` extent) the snap tolerance may
/// reach: a point moved by the snap stays far inside every feature, so two curves that cross
/// at a grazing angle near a third keep their order (on generated boards of 450 traces and
/// more, 1e-5 of the extent was 2 % of a stroke's half width and merged a trace's corner
/// with the pad it crosses).
pub const FEATURE_SNAP: f64 = 1e-3;
/// Fraction of the smallest feature the gap tolerance may reach.
pub const FEATURE_GAP: f64 = 0.5;
/// Smallest snap tolerance of a millimetre drawing, mm.
pub const MM_FLOOR: f64 = 1e-6;

/// Largest sideways distance, as a fraction of their length, at which two curves between
/// the same two vertices are one curve drawn twice (a circle and its Bézier approximation;
/// a rounded corner drawn once as an arc and once as a cruder Bézier, 1:250 apart in
/// `svg/resvg_rect_rounded-rect.svg`). A lens thinner than that is no feature, and its two
/// sides, tangent where they meet, cannot be told apart by any partition depth.
pub const COINCIDENT_SLOPE: f64 = 5e-3;

/// The tolerances of one healing run.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Tolerances {
    /// Snap tolerance.
    pub snap: f64,
    /// Gap tolerance for free ends.
    pub gap: f64,
    /// Floating-point resolution.
    pub exact: f64,
    /// The model's point resolution: crossings found closer than this to each other or to a
    /// vertex are one vertex. A tenth of the model's endpoint tolerance (1e-9 of its size),
    /// so an edge whose end moves onto such a vertex still meets it; never below `exact`,
    /// never above a sixteenth of the snap tolerance.
    pub point: f64,
    /// Bounding-box diagonal.
    pub extent: f64,
    /// Smallest feature size.
    pub smallest_feature: Option<f64>,
    /// The rule in words, for the report.
    pub rule: String,
}

impl Tolerances {
    /// How far apart two curves of length `len` running between the same two vertices may
    /// stray and still be one: the snap tolerance, or up to the gap tolerance when that is
    /// no more than [`COINCIDENT_SLOPE`] of their length (a lens that thin is no feature; its
    /// sides cannot be told apart at the ends where they meet tangentially).
    pub fn coincident(&self, len: f64) -> f64 {
        self.snap.max(self.gap.min(COINCIDENT_SLOPE * len))
    }
}

/// What the tolerance rule needs to know about the drawing.
#[derive(Clone, Debug, Default)]
pub(crate) struct DrawingStats {
    /// Bounding-box diagonal.
    pub extent: f64,
    /// Largest coordinate magnitude.
    pub max_coord: f64,
    /// Size of every curve: length, or diameter for a closed curve.
    pub sizes: Vec<f64>,
    /// Drawing units per millimetre, when the coordinates are (scaled) millimetres.
    pub millimetre: Option<f64>,
    /// The file's own tolerance.
    pub stated: Option<f64>,
}

fn check(option: &'static str, v: Option<f64>) -> Result<Option<f64>, HealError> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(HealError::BadOption {
            option,
            value: format!("{x}"),
            reason: "must be a positive finite length".into(),
        }),
        _ => Ok(v),
    }
}

/// The smallest finite size above `t`: the smallest feature a tolerance `t` leaves.
fn smallest_above(sizes: &[f64], t: f64) -> Option<f64> {
    sizes
        .iter()
        .copied()
        .filter(|&l| l.is_finite() && l > t)
        .min_by(|a, b| a.total_cmp(b))
}

/// Derives the tolerances (see the module documentation); `snap` and `gap` override.
pub(crate) fn derive(
    s: &DrawingStats,
    snap: Option<f64>,
    gap: Option<f64>,
) -> Result<Tolerances, HealError> {
    let snap_opt = check("tolerance", snap)?;
    let gap_opt = check("gap", gap)?;
    let extent = if s.extent.is_finite() { s.extent } else { 0.0 };
    let max_coord = if s.max_coord.is_finite() {
        s.max_coord
    } else {
        0.0
    };
    let exact = ((max_coord + extent) * 2f64.powi(-44)).max(f64::MIN_POSITIVE);
    let float_floor = max_coord * 2f64.powi(-40);
    let stated = s.stated.filter(|t| t.is_finite() && *t > 0.0);
    let mut parts = Vec::new();
    let snap = match snap_opt {
        Some(t) => {
            parts.push(format!("snap {t:e} given"));
            t
        }
        None => {
            let mut t = REL_SNAP * extent;
            let mut why = format!("snap = {REL_SNAP:e} x extent {extent:e}");
            // a drawing of many small features (a board of 0.1 mm traces over 250 mm) snaps
            // at a fraction of its smallest feature, not of its extent
            if let Some(f) = smallest_above(&s.sizes, t) {
                if FEATURE_SNAP * f < t {
                    t = FEATURE_SNAP * f;
                    why = format!("snap = {FEATURE_SNAP:e} x smallest feature {f:e}");
                }
            }
            let cap = MAX_REL_STATED * extent;
            if let Some(st) = stated {
                let st = st.min(MAX_REL_STATED_FILE * extent);
                if st > t {
                    t = st;
                    why = if st == MAX_REL_STATED_FILE * extent {
                        format!("snap = the file's stated tolerance, clamped to {MAX_REL_STATED_FILE:e} x extent {extent:e}")
                    } else {
                        format!("snap = the file's stated tolerance {st:e}")
                    };
                }
            }
            if let Some(per_mm) = s.millimetre {
                let floor = (MM_FLOOR * per_mm).min(cap);
                if floor > t {
                    t = floor;
                    why = format!("snap = the millimetre floor {:e} mm", floor / per_mm);
                }
            }
            if float_floor > t {
                t = float_floor;
                why = format!("snap = the floating-point floor 2^-40 x |coordinate| {max_coord:e}");
            }
            if !(t > exact) {
                t = exact * 16.0;
                why = "snap = 16 x the floating-point resolution".to_string();
            }
            parts.push(why);
            t
        }
    };
    let smallest = smallest_above(&s.sizes, snap);
    let gap = match gap_opt {
        Some(g) => {
            parts.push(format!("gap {g:e} given"));
            g.max(snap)
        }
        None => {
            let by_extent = REL_GAP * extent;
            let (g, why) = match smallest {
                Some(f) if FEATURE_GAP * f < by_extent => (
                    FEATURE_GAP * f,
                    format!("gap = {FEATURE_GAP} x smallest feature {f:e}"),
                ),
                _ => (by_extent, format!("gap = {REL_GAP:e} x extent")),
            };
            if g > snap {
                parts.push(why);
                g
            } else {
                parts.push("gap = snap".to_string());
                snap
            }
        }
    };
    Ok(Tolerances {
        snap,
        gap,
        exact: exact.min(snap / 16.0),
        point: (POINT * extent).max(exact).min(snap / 16.0),
        extent,
        smallest_feature: smallest,
        rule: parts.join("; "),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(extent: f64, sizes: &[f64]) -> DrawingStats {
        DrawingStats {
            extent,
            max_coord: extent,
            sizes: sizes.to_vec(),
            millimetre: None,
            stated: None,
        }
    }

    #[test]
    fn relative_to_extent_and_features() {
        let t = derive(&stats(100.0, &[10.0, 20.0]), None, None).unwrap();
        assert!((t.snap - 1e-3).abs() < 1e-15);
        assert!((t.gap - 0.1).abs() < 1e-15); // 1e-3 x extent, below half the smallest feature
        assert_eq!(t.smallest_feature, Some(10.0));
        let t = derive(&stats(200.0, &[0.216, 5.0, 1e-7]), None, None).unwrap();
        assert!((t.gap - 0.108).abs() < 1e-12, "{t:?}"); // half the smallest feature
        assert_eq!(t.smallest_feature, Some(0.216)); // the 1e-7 curve is below snap
        assert!(t.exact < t.snap);
    }

    #[test]
    fn stated_units_floor_and_options() {
        let mut s = stats(1.0, &[0.5]);
        s.stated = Some(1e-3);
        assert_eq!(derive(&s, None, None).unwrap().snap, 1e-3);
        let mut s = stats(0.05, &[0.02]);
        s.millimetre = Some(1.0);
        assert_eq!(derive(&s, None, None).unwrap().snap, MM_FLOOR);
        // the same drawing healed in units of 2^-10 mm (`crate::frame`): the floor is 1 nm
        let mut s = stats(0.05 * 1024.0, &[0.02 * 1024.0]);
        s.millimetre = Some(1024.0);
        assert_eq!(derive(&s, None, None).unwrap().snap, MM_FLOOR * 1024.0);
        // a drawing smaller than the floor allows: the floor is held to 1e-4 of its extent
        let mut s = stats(0.001, &[0.0005]);
        s.millimetre = Some(1.0);
        assert!((derive(&s, None, None).unwrap().snap - 1e-7).abs() < 1e-20);
        // a file claiming a tolerance as large as its drawing: clamped to 1e-3 of it
        let mut s = stats(1.0, &[0.5]);
        s.stated = Some(1e30);
        assert_eq!(derive(&s, None, None).unwrap().snap, 1e-3);
        // far from the origin the floating-point floor wins
        let mut s = stats(1.0, &[0.5]);
        s.max_coord = 1e9;
        assert!(derive(&s, None, None).unwrap().snap > 1e-4); // 2^-40 x 1e9, above 1e-5 x extent
        let t = derive(&stats(1.0, &[0.5]), Some(0.01), Some(0.001)).unwrap();
        assert_eq!((t.snap, t.gap), (0.01, 0.01));
        assert!(matches!(
            derive(&stats(1.0, &[]), Some(-1.0), None),
            Err(HealError::BadOption { .. })
        ));
        assert!(matches!(
            derive(&stats(1.0, &[]), None, Some(f64::NAN)),
            Err(HealError::BadOption { .. })
        ));
    }
}
