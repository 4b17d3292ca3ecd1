//! A deterministic, seedable printed-circuit-board generator, for the board tests and the
//! board benchmark (`benches/boards.rs` includes this file).
//!
//! A board of `n` traces is laid out in horizontal lanes 1.5 mm apart. Each trace is a
//! polyline centre line of 3 to 8 segments that runs along its lane, jogging up and down at
//! 45 degrees within it (a straight run after every jog), with a width of 0.1–0.5 mm, round caps and joins, a round pad at
//! each end and vias on some of its vertices. Traces never come closer than 0.2 mm to one
//! another, so each trace with its pads and vias is one copper region. Below the lanes lies
//! a ground pour: a rectangle with round antipads cut out of it, each holding a via pad that
//! touches nothing. The board outline is four separate segments with 0.01 mm gaps at three
//! corners.
//!
//! It is written as KiCad writes a copper layer to SVG (every track segment its own stroked
//! path with round caps, pads and vias as filled circles, the zone fill as one filled path
//! with its holes as subpaths, the outline as stroked segments) and as a DXF (each trace one
//! LWPOLYLINE with a constant width, pads and vias as filled donuts, the pour as a solid
//! HATCH with circular holes, the outline as LINEs). [`Board::copper_regions`] is what a
//! correct union must find.

#![allow(dead_code)]

use std::fmt::Write as _;

/// Distance between lane centre lines (mm).
pub const LANE: f64 = 1.5;
/// Gap left between the end pads of two traces in one lane (mm).
const GAP: f64 = 0.6;
/// Gap between the outline segments at three of the board's corners (mm).
pub const OUTLINE_GAP: f64 = 0.01;
/// Width of the outline's stroke in the SVG (mm).
const OUTLINE_WIDTH: f64 = 0.1;
/// Pitch of the antipads in the pour (mm).
const ANTIPAD_PITCH: f64 = 2.5;
/// Antipad and via-pad radii in the pour (mm).
const ANTIPAD_R: f64 = 0.6;
const POUR_VIA_R: f64 = 0.3;
/// Segments of the polygon a zone fill writes for an antipad (KiCad approximates arcs).
const ANTIPAD_SIDES: usize = 32;

/// A fixed-sequence random number generator (SplitMix64): the same seed gives the same board
/// on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [a, b).
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// Uniform integer in [a, b].
    fn int(&mut self, a: usize, b: usize) -> usize {
        a + (self.next() % (b - a + 1) as u64) as usize
    }
}

/// One trace: its centre line, width, end pads and vias.
#[derive(Clone, Debug)]
pub struct Trace {
    /// Centre-line vertices (mm), left to right.
    pub points: Vec<(f64, f64)>,
    /// Copper width (mm).
    pub width: f64,
    /// Round pads and vias on the trace: centre and radius (mm).
    pub pads: Vec<((f64, f64), f64)>,
}

/// A generated board.
#[derive(Clone, Debug)]
pub struct Board {
    /// Board width and height (mm); the board is [0, width] × [0, height].
    pub width: f64,
    pub height: f64,
    /// The traces.
    pub traces: Vec<Trace>,
    /// The pour rectangle: min and max corners (mm).
    pub pour: ((f64, f64), (f64, f64)),
    /// Antipad centres in the pour; each holds a via pad of radius [`POUR_VIA_R`].
    pub antipads: Vec<(f64, f64)>,
}

impl Board {
    /// A board with `n` traces (at least one), laid out from `seed`.
    pub fn generate(n: usize, seed: u64) -> Board {
        Board::generate_with(n, seed, false)
    }

    /// As [`Board::generate`]; with `back_to_back_jogs` a jog may follow a jog (traces then
    /// zigzag in segments shorter than their width, where a trace's corner, a via and a pad
    /// meet at grazing angles).
    pub fn generate_with(n: usize, seed: u64, back_to_back_jogs: bool) -> Board {
        let n = n.max(1);
        let mut rng = Rng(seed ^ 0x5eed_b0a2_d000_0001);
        // A trace spans about 8 mm of its lane: a square board of `lanes` lanes holds
        // lanes × (lanes × LANE / 8) traces.
        let lanes = ((8.0 * n as f64 / LANE).sqrt().ceil() as usize).max(1);
        let lane_len = (n as f64 / lanes as f64 * 8.4).max(10.0);
        let margin = 2.0;
        let pour_h = (lanes as f64 * LANE * 0.1).clamp(4.0, 40.0);
        let y0 = margin + pour_h + margin;
        let mut traces = Vec::with_capacity(n);
        let mut lane = 0;
        let mut x = margin;
        let mut width_used: f64 = 0.0;
        while traces.len() < n {
            let w = (rng.range(0.1, 0.5) * 100.0).round() / 100.0;
            let yc = y0 + LANE * (lane as f64 + 0.5);
            // jog levels stay inside the lane with room for the vias
            let a = 0.35 - w / 2.0;
            let pad_r = rng.range(w / 2.0 + 0.05, 0.55);
            let segs = rng.int(3, 8);
            let mut pts = vec![(x + pad_r, yc)];
            let mut level = 0.0f64;
            let mut jogged = false;
            for s in 0..segs {
                let (px, py) = *pts.last().unwrap();
                let last = s + 1 == segs;
                // a jog is followed by a straight run (as routers draw them), so no two
                // jogs meet and the miters of a wide DXF polyline close without pockets
                let target = if jogged && !back_to_back_jogs {
                    level
                } else if last {
                    0.0
                } else {
                    [-a, 0.0, a][rng.int(0, 2)]
                };
                jogged = target != level;
                let dy = target - level;
                // a jog at 45 degrees, or a straight run
                let dx = if dy != 0.0 {
                    dy.abs()
                } else {
                    rng.range(0.5, 2.0)
                };
                pts.push((px + dx, py + dy));
                level = target;
            }
            // the trace ends on its lane's centre line: a straight run after the last jog,
            // then a jog back
            if level != 0.0 && !back_to_back_jogs {
                let (px, py) = *pts.last().unwrap();
                if jogged {
                    pts.push((px + rng.range(0.5, 2.0), py));
                }
                let (px, py) = *pts.last().unwrap();
                pts.push((px + level.abs(), py - level));
            }
            let end = *pts.last().unwrap();
            let mut pads = vec![(pts[0], pad_r), (end, pad_r)];
            for k in 1..pts.len() - 1 {
                // a via that would close a pocket of bare board with another disk of the
                // trace is left out (the draw is kept, so the rest of the board is the same)
                if rng.int(0, 3) == 0 && !closes_pocket(&pts, w, &pads, k, w / 2.0 + 0.1) {
                    pads.push((pts[k], w / 2.0 + 0.1));
                }
            }
            let right = end.0 + pad_r;
            if right > margin + lane_len && x > margin {
                // the lane is full: start the next one
                lane += 1;
                x = margin;
                continue;
            }
            width_used = width_used.max(right);
            traces.push(Trace {
                points: pts,
                width: w,
                pads,
            });
            x = right + GAP;
        }
        let width = width_used.max(margin + lane_len) + margin;
        let height = y0 + LANE * (lane as f64 + 1.0) + margin;
        let pour = ((margin, margin), (width - margin, margin + pour_h));
        let mut antipads = Vec::new();
        let nx = ((pour.1 .0 - pour.0 .0 - 1.0) / ANTIPAD_PITCH).floor() as usize;
        let ny = ((pour.1 .1 - pour.0 .1 - 1.0) / ANTIPAD_PITCH).floor() as usize;
        for j in 0..ny {
            for i in 0..nx {
                if rng.int(0, 2) == 0 {
                    antipads.push((
                        pour.0 .0 + 0.5 + ANTIPAD_PITCH * (i as f64 + 0.5),
                        pour.0 .1 + 0.5 + ANTIPAD_PITCH * (j as f64 + 0.5),
                    ));
                }
            }
        }
        Board {
            width,
            height,
            traces,
            pour,
            antipads,
        }
    }

    /// Copper regions a correct union finds: one per trace (with its pads and vias), the
    /// pour (one region with a hole per antipad) and one via pad per antipad.
    pub fn copper_regions(&self) -> usize {
        self.traces.len() + 1 + self.antipads.len()
    }

    /// Number of stroked track segments (the SVG's paths for traces).
    pub fn segments(&self) -> usize {
        self.traces.iter().map(|t| t.points.len() - 1).sum()
    }

    /// Board outline corners, counter-clockwise from the origin.
    fn corners(&self) -> [(f64, f64); 4] {
        [
            (0.0, 0.0),
            (self.width, 0.0),
            (self.width, self.height),
            (0.0, self.height),
        ]
    }

    /// The outline as four separate segments, with a gap of [`OUTLINE_GAP`] at the end of
    /// the first three.
    pub fn outline_segments(&self) -> Vec<((f64, f64), (f64, f64))> {
        let c = self.corners();
        (0..4)
            .map(|i| {
                let (a, b) = (c[i], c[(i + 1) % 4]);
                if i < 3 {
                    let l = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
                    let t = 1.0 - OUTLINE_GAP / l;
                    (a, (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t))
                } else {
                    (a, b)
                }
            })
            .collect()
    }

    /// The copper layer as KiCad's SVG export writes it (y down, as SVG has it; the board
    /// is not mirrored, only its coordinates are read in the SVG frame).
    pub fn svg(&self) -> String {
        let mut s = String::with_capacity(self.segments() * 120 + 4096);
        let _ = writeln!(
            s,
            "<?xml version=\"1.0\" standalone=\"no\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" \
             version=\"1.1\" width=\"{w}mm\" height=\"{h}mm\" viewBox=\"0 0 {w} {h}\">\n\
             <title>generated board, {n} traces</title>",
            w = f(self.width),
            h = f(self.height),
            n = self.traces.len()
        );
        // tracks: each segment its own stroked path, as KiCad writes them
        let mut width = f64::NAN;
        for t in &self.traces {
            if t.width != width {
                if !width.is_nan() {
                    s.push_str("</g>\n");
                }
                width = t.width;
                let _ = writeln!(
                    s,
                    "<g style=\"fill:none; stroke:#C83434; stroke-width:{}; stroke-opacity:1; \
                     stroke-linecap:round; stroke-linejoin:round;\">",
                    f(width)
                );
            }
            for p in t.points.windows(2) {
                let _ = writeln!(
                    s,
                    "<path d=\"M{},{}\nL{},{}\n\"/>",
                    f(p[0].0),
                    f(p[0].1),
                    f(p[1].0),
                    f(p[1].1)
                );
            }
        }
        if !width.is_nan() {
            s.push_str("</g>\n");
        }
        // pads and vias: filled circles
        s.push_str("<g style=\"fill:#C83434; fill-opacity:1.0; stroke:none;\">\n");
        for t in &self.traces {
            for &((x, y), r) in &t.pads {
                let _ = writeln!(
                    s,
                    "<circle cx=\"{}\" cy=\"{}\" r=\"{}\"/>",
                    f(x),
                    f(y),
                    f(r)
                );
            }
        }
        for &(x, y) in &self.antipads {
            let _ = writeln!(
                s,
                "<circle cx=\"{}\" cy=\"{}\" r=\"{}\"/>",
                f(x),
                f(y),
                f(POUR_VIA_R)
            );
        }
        // the zone fill: outline and antipads as subpaths of one even-odd path
        let ((x0, y0), (x1, y1)) = self.pour;
        let _ = write!(
            s,
            "<path style=\"fill-rule:evenodd;\" d=\"M{},{} L{},{} L{},{} L{},{} Z",
            f(x0),
            f(y0),
            f(x1),
            f(y0),
            f(x1),
            f(y1),
            f(x0),
            f(y1)
        );
        for &(cx, cy) in &self.antipads {
            for k in 0..ANTIPAD_SIDES {
                let a = std::f64::consts::TAU * k as f64 / ANTIPAD_SIDES as f64;
                let _ = write!(
                    s,
                    " {}{},{}",
                    if k == 0 { "M" } else { "L" },
                    f(cx + ANTIPAD_R * a.cos()),
                    f(cy + ANTIPAD_R * a.sin())
                );
            }
            s.push_str(" Z");
        }
        s.push_str("\"/>\n</g>\n");
        // the outline, stroked segments
        let _ = writeln!(
            s,
            "<g style=\"fill:none; stroke:#D0D2CD; stroke-width:{}; stroke-linecap:round;\">",
            f(OUTLINE_WIDTH)
        );
        for (a, b) in self.outline_segments() {
            let _ = writeln!(
                s,
                "<path d=\"M{},{}\nL{},{}\n\"/>",
                f(a.0),
                f(a.1),
                f(b.0),
                f(b.1)
            );
        }
        s.push_str("</g>\n</svg>\n");
        s
    }

    /// The board as a DXF (entities only, no header): each trace one LWPOLYLINE with a
    /// constant width on layer COPPER, pads and vias as filled donuts (closed two-vertex
    /// LWPOLYLINEs of bulge 1 whose width is their radius, as AutoCAD's DONUT makes them),
    /// the pour a solid HATCH with a circular hole per antipad on layer POUR, each holding
    /// a via donut, the outline four LINEs with gaps on layer EDGE.
    pub fn dxf(&self) -> String {
        let mut s = String::with_capacity(self.segments() * 80 + 4096);
        s.push_str("0\nSECTION\n2\nENTITIES\n");
        for t in &self.traces {
            let _ = write!(
                s,
                "0\nLWPOLYLINE\n8\nCOPPER\n90\n{}\n70\n0\n43\n{}\n",
                t.points.len(),
                f(t.width)
            );
            for &(x, y) in &t.points {
                let _ = write!(s, "10\n{}\n20\n{}\n", f(x), f(y));
            }
            for &((x, y), r) in &t.pads {
                donut(&mut s, "COPPER", x, y, r);
            }
        }
        let ((x0, y0), (x1, y1)) = self.pour;
        let _ = write!(
            s,
            "0\nHATCH\n8\nPOUR\n10\n0\n20\n0\n30\n0\n210\n0\n220\n0\n230\n1\n2\nSOLID\n70\n1\n71\n0\n91\n{}\n",
            1 + self.antipads.len()
        );
        let _ = write!(
            s,
            "92\n3\n72\n0\n73\n1\n93\n4\n10\n{}\n20\n{}\n10\n{}\n20\n{}\n10\n{}\n20\n{}\n10\n{}\n20\n{}\n97\n0\n",
            f(x0),
            f(y0),
            f(x1),
            f(y0),
            f(x1),
            f(y1),
            f(x0),
            f(y1)
        );
        for &(x, y) in &self.antipads {
            let _ = write!(
                s,
                "92\n0\n93\n1\n72\n2\n10\n{}\n20\n{}\n40\n{}\n50\n0\n51\n360\n73\n1\n97\n0\n",
                f(x),
                f(y),
                f(ANTIPAD_R)
            );
        }
        s.push_str("75\n0\n76\n1\n98\n0\n");
        for &(x, y) in &self.antipads {
            donut(&mut s, "POUR", x, y, POUR_VIA_R);
        }
        for (a, b) in self.outline_segments() {
            let _ = write!(
                s,
                "0\nLINE\n8\nEDGE\n10\n{}\n20\n{}\n11\n{}\n21\n{}\n",
                f(a.0),
                f(a.1),
                f(b.0),
                f(b.1)
            );
        }
        s.push_str("0\nENDSEC\n0\nEOF\n");
        s
    }
}

/// A filled disk as AutoCAD's DONUT writes it: a closed LWPOLYLINE of two half circles
/// (bulge 1) of radius r/2 whose width r fills it to the centre.
fn donut(s: &mut String, layer: &str, x: f64, y: f64, r: f64) {
    let _ = write!(
        s,
        "0\nLWPOLYLINE\n8\n{layer}\n90\n2\n70\n1\n43\n{}\n10\n{}\n20\n{}\n42\n1\n10\n{}\n20\n{}\n42\n1\n",
        f(r),
        f(x - r / 2.0),
        f(y),
        f(x + r / 2.0),
        f(y)
    );
}

/// Whether a disk of radius `r` on vertex `k` of a trace's centre line `pts` (width `w`)
/// would enclose bare board with one of the disks `pads` on a vertex two or more steps
/// away: where the two disks overlap, the path between them and the two disks form a
/// closed ring, and the disks' crossing on the path's side is bare when no segment's stroke
/// covers it (the inside of a zigzag's V between its end pad and a via on the V's other
/// end), when it lies inside that ring. Within 1e-4 of covered (the SVG's rounding) counts
/// as bare.
fn closes_pocket(pts: &[(f64, f64)], w: f64, pads: &[((f64, f64), f64)], k: usize, r: f64) -> bool {
    let c = pts[k];
    pads.iter().any(|&(q, rq)| {
        let Some(j) = pts.iter().position(|p| *p == q) else {
            return false;
        };
        if j.abs_diff(k) < 2 {
            return false;
        }
        let (dx, dy) = (q.0 - c.0, q.1 - c.1);
        let d = dx.hypot(dy);
        if d >= r + rq || d <= (r - rq).abs() {
            return false;
        }
        let a = (d * d + r * r - rq * rq) / (2.0 * d);
        let h = (r * r - a * a).max(0.0).sqrt();
        let (ux, uy) = (dx / d, dy / d);
        // the crossing on the side of the path between the two vertices
        let m = pts[j.min(k) + 1];
        let side = (ux * (m.1 - c.1) - uy * (m.0 - c.0)).signum();
        let x = (c.0 + a * ux - side * h * uy, c.1 + a * uy + side * h * ux);
        // bare board there is enclosed only inside the ring the path closes with the
        // line between the two centres
        let ring = &pts[j.min(k)..=j.max(k)];
        let mut inside = false;
        for (i, p) in ring.iter().enumerate() {
            let o = ring[(i + 1) % ring.len()];
            if (p.1 > x.1) != (o.1 > x.1) && x.0 < p.0 + (x.1 - p.1) * (o.0 - p.0) / (o.1 - p.1) {
                inside = !inside;
            }
        }
        if !inside {
            return false;
        }
        let covered = pts.windows(2).any(|s| {
            let (sx, sy) = (s[1].0 - s[0].0, s[1].1 - s[0].1);
            let t =
                (((x.0 - s[0].0) * sx + (x.1 - s[0].1) * sy) / (sx * sx + sy * sy)).clamp(0.0, 1.0);
            (x.0 - s[0].0 - t * sx).hypot(x.1 - s[0].1 - t * sy) < w / 2.0 - 1e-4
        }) || pads
            .iter()
            .any(|&(p, rp)| p != q && (x.0 - p.0).hypot(x.1 - p.1) < rp - 1e-4);
        !covered
    })
}

/// A coordinate as KiCad writes it: four decimals, trailing zeros dropped.
fn f(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}
