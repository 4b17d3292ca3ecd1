//! The report's colours: a qualitative palette for physical groups and a sequential map
//! for the quality Q.
//!
//! Both are chosen to stay distinguishable under the common colour-vision deficiencies:
//! the groups use Paul Tol's "light" scheme (made for filled areas with dark lines and text
//! on top), the quality uses matplotlib's viridis (perceptually uniform, monotone in
//! lightness, so it also reads in grey scale).

/// An sRGB colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    /// `#rrggbb`.
    pub(crate) fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// Paul Tol's "light" qualitative scheme without its grey, in the scheme's own order
/// (neighbours contrast). Group `i` gets `GROUP_PALETTE[i % 8]`.
pub(crate) const GROUP_PALETTE: [Rgb; 8] = [
    Rgb(0x77, 0xaa, 0xdd),
    Rgb(0xee, 0x88, 0x66),
    Rgb(0xee, 0xdd, 0x88),
    Rgb(0xff, 0xaa, 0xbb),
    Rgb(0x99, 0xdd, 0xff),
    Rgb(0x44, 0xbb, 0x99),
    Rgb(0xbb, 0xcc, 0x33),
    Rgb(0xaa, 0xaa, 0x00),
];

/// The scheme's pale grey: triangles on a surface the mesh does not list.
pub(crate) const UNKNOWN_SURFACE: Rgb = Rgb(0xdd, 0xdd, 0xdd);

/// Viridis sampled at 0, 0.1, …, 1 (matplotlib's table, rounded to 8 bits).
const VIRIDIS: [Rgb; 11] = [
    Rgb(0x44, 0x01, 0x54),
    Rgb(0x48, 0x24, 0x75),
    Rgb(0x41, 0x44, 0x87),
    Rgb(0x35, 0x5f, 0x8d),
    Rgb(0x2a, 0x78, 0x8e),
    Rgb(0x21, 0x91, 0x8c),
    Rgb(0x22, 0xa8, 0x84),
    Rgb(0x44, 0xbf, 0x70),
    Rgb(0x7a, 0xd1, 0x51),
    Rgb(0xbd, 0xdf, 0x26),
    Rgb(0xfd, 0xe7, 0x25),
];

/// Viridis at `t` in [0, 1] (clamped; NaN reads as 0), linear between the samples.
pub(crate) fn viridis(t: f64) -> Rgb {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * 10.0;
    let i = (x.floor() as usize).min(9);
    let f = x - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * f).round() as u8;
    Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Colour of physical-group legend entry `i`.
pub(crate) fn group_colour(i: usize) -> Rgb {
    GROUP_PALETTE[i % GROUP_PALETTE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_samples() {
        assert_eq!(viridis(0.0), VIRIDIS[0]);
        assert_eq!(viridis(1.0), VIRIDIS[10]);
        assert_eq!(viridis(0.5), VIRIDIS[5]);
        assert_eq!(viridis(f64::NAN), VIRIDIS[0]);
        assert_eq!(viridis(7.0), VIRIDIS[10]);
        assert_eq!(viridis(-1.0), VIRIDIS[0]);
    }

    #[test]
    fn viridis_gets_lighter() {
        // Monotone in lightness (Rec. 709 luma), so the map reads in grey scale too.
        let luma =
            |c: Rgb| 0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2);
        let mut last = -1.0;
        for k in 0..=100 {
            let l = luma(viridis(f64::from(k) / 100.0));
            assert!(l >= last, "lightness drops at {k}");
            last = l;
        }
    }

    #[test]
    fn palette_repeats_after_eight() {
        assert_eq!(group_colour(0), group_colour(8));
        assert_ne!(group_colour(0), group_colour(1));
        assert_eq!(Rgb(0x77, 0xaa, 0xdd).hex(), "#77aadd");
    }
}
