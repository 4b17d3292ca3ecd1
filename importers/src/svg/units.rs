//! Lengths, viewports and the `viewBox` mapping (SVG 2 §8.2 "The viewBox attribute").
//!
//! Every absolute unit converts to user units at `dpi` pixels per inch (`1in = dpi px`,
//! `1mm = dpi/25.4 px`, …). CSS fixes 96; the option lets files drawn at 72 or 90 dpi be
//! read at their intended size. Percentages resolve against the nearest viewport: widths
//! against its width, heights against its height, other lengths against
//! `sqrt((w² + h²) / 2)`.

use qdconvert_geom::Affine2;
use svgtypes::{Align, AspectRatio, Length, LengthUnit as SvgUnit, ViewBox};

/// Font size assumed for `em` (CSS initial value, 16 px); `ex` is half of it.
const EM_PX: f64 = 16.0;

/// Which viewport dimension a percentage refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Dir {
    /// Horizontal lengths (`x`, `width`, `cx`, `rx`).
    X,
    /// Vertical lengths (`y`, `height`, `cy`, `ry`).
    Y,
    /// Other lengths (`r`, `stroke-width`, dash lengths).
    Diag,
}

/// The size of the nearest viewport, in its user units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Viewport {
    pub w: f64,
    pub h: f64,
}

impl Viewport {
    fn extent(&self, dir: Dir) -> f64 {
        match dir {
            Dir::X => self.w,
            Dir::Y => self.h,
            Dir::Diag => ((self.w * self.w + self.h * self.h) / 2.0).sqrt(),
        }
    }
}

/// Parses one length (surrounding white space allowed).
pub(crate) fn parse_length(text: &str) -> Option<Length> {
    text.trim()
        .parse::<Length>()
        .ok()
        .filter(|l| l.number.is_finite())
}

/// A length in user units.
pub(crate) fn to_user(len: Length, dir: Dir, vp: Viewport, dpi: f64) -> f64 {
    let n = len.number;
    match len.unit {
        SvgUnit::None | SvgUnit::Px => n,
        SvgUnit::In => n * dpi,
        SvgUnit::Cm => n / 2.54 * dpi,
        SvgUnit::Mm => n / 25.4 * dpi,
        SvgUnit::Pt => n / 72.0 * dpi,
        SvgUnit::Pc => n / 6.0 * dpi,
        SvgUnit::Em => n * EM_PX,
        SvgUnit::Ex => n * EM_PX / 2.0,
        SvgUnit::Percent => n / 100.0 * vp.extent(dir),
    }
}

/// How the root `width`/`height` state the drawing's size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum RootSize {
    /// In a physical unit (mm, cm, in, pt, pc): millimetres.
    Physical(f64),
    /// In px or without a unit: millimetres at the dpi.
    Pixels(f64),
    /// Absent, a percentage or font-relative: no size stated.
    Unknown,
}

/// The root `width` or `height` attribute as a size in millimetres.
pub(crate) fn root_size(len: Option<Length>, dpi: f64) -> RootSize {
    let Some(len) = len else {
        return RootSize::Unknown;
    };
    if len.number <= 0.0 {
        return RootSize::Unknown;
    }
    let n = len.number;
    match len.unit {
        SvgUnit::Mm => RootSize::Physical(n),
        SvgUnit::Cm => RootSize::Physical(n * 10.0),
        SvgUnit::In => RootSize::Physical(n * 25.4),
        SvgUnit::Pt => RootSize::Physical(n / 72.0 * 25.4),
        SvgUnit::Pc => RootSize::Physical(n / 6.0 * 25.4),
        SvgUnit::Px | SvgUnit::None => RootSize::Pixels(n / dpi * 25.4),
        SvgUnit::Em | SvgUnit::Ex | SvgUnit::Percent => RootSize::Unknown,
    }
}

impl RootSize {
    pub(crate) fn mm(self) -> Option<f64> {
        match self {
            RootSize::Physical(v) | RootSize::Pixels(v) => Some(v),
            RootSize::Unknown => None,
        }
    }
}

/// The map from a `viewBox` into a viewport of size `w × h` at the origin, honouring
/// `preserveAspectRatio` (SVG 2 §8.2, "viewBox to viewport transformation").
pub(crate) fn view_box_transform(vb: ViewBox, par: AspectRatio, w: f64, h: f64) -> Affine2 {
    let mut sx = w / vb.w;
    let mut sy = h / vb.h;
    if par.align != Align::None {
        let s = if par.slice { sx.max(sy) } else { sx.min(sy) };
        sx = s;
        sy = s;
    }
    let mut tx = -vb.x * sx;
    let mut ty = -vb.y * sy;
    let (fx, fy) = match par.align {
        Align::None | Align::XMinYMin => (0.0, 0.0),
        Align::XMidYMin => (0.5, 0.0),
        Align::XMaxYMin => (1.0, 0.0),
        Align::XMinYMid => (0.0, 0.5),
        Align::XMidYMid => (0.5, 0.5),
        Align::XMaxYMid => (1.0, 0.5),
        Align::XMinYMax => (0.0, 1.0),
        Align::XMidYMax => (0.5, 1.0),
        Align::XMaxYMax => (1.0, 1.0),
    };
    tx += fx * (w - vb.w * sx);
    ty += fy * (h - vb.h * sy);
    Affine2 {
        m: [sx, 0.0, tx, 0.0, sy, ty],
    }
}

/// The default `preserveAspectRatio`: `xMidYMid meet`.
pub(crate) fn default_aspect() -> AspectRatio {
    AspectRatio {
        defer: false,
        align: Align::XMidYMid,
        slice: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use qdconvert_geom::P2;

    #[test]
    fn absolute_units_follow_the_dpi() {
        let vp = Viewport { w: 200.0, h: 100.0 };
        let mm = Length::new(25.4, SvgUnit::Mm);
        assert_eq!(to_user(mm, Dir::X, vp, 96.0), 96.0);
        assert_eq!(to_user(mm, Dir::X, vp, 72.0), 72.0);
        assert_eq!(
            to_user(Length::new(50.0, SvgUnit::Percent), Dir::Y, vp, 96.0),
            50.0
        );
        let diag = to_user(Length::new(100.0, SvgUnit::Percent), Dir::Diag, vp, 96.0);
        assert!((diag - (25000.0f64).sqrt()).abs() < 1e-12);
        assert_eq!(
            root_size(parse_length("72pt"), 96.0),
            RootSize::Physical(25.4)
        );
        assert_eq!(root_size(parse_length("96"), 96.0), RootSize::Pixels(25.4));
        assert_eq!(root_size(parse_length("100%"), 96.0), RootSize::Unknown);
    }

    #[test]
    fn view_box_meet_centres_and_slice_fills() {
        let vb = ViewBox::new(10.0, 20.0, 100.0, 50.0);
        let m = view_box_transform(vb, default_aspect(), 200.0, 200.0);
        // scale 2, content 200 x 100 centred vertically: y offset 50
        assert_eq!(m.apply(P2::new(10.0, 20.0)), P2::new(0.0, 50.0));
        assert_eq!(m.apply(P2::new(110.0, 70.0)), P2::new(200.0, 150.0));
        let slice = AspectRatio {
            defer: false,
            align: Align::XMinYMin,
            slice: true,
        };
        let m = view_box_transform(vb, slice, 200.0, 200.0);
        assert_eq!(m.apply(P2::new(10.0, 20.0)), P2::new(0.0, 0.0));
        assert_eq!(m.apply(P2::new(110.0, 70.0)), P2::new(400.0, 200.0));
        let none = AspectRatio {
            defer: false,
            align: Align::None,
            slice: false,
        };
        let m = view_box_transform(vb, none, 200.0, 200.0);
        assert_eq!(m.apply(P2::new(110.0, 70.0)), P2::new(200.0, 200.0));
    }
}
