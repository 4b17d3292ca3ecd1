//! Compact SVG path data for a mesh view.
//!
//! View coordinates are integers (tenths of a pixel, see [`super::scene::UNITS_PER_PX`]),
//! packed two to a `u32` so that edges sort as plain integers.
//!
//! **Filled regions.** All triangles of one colour become one `<path>` whose loops are the
//! boundary of their union: every triangle contributes its three directed edges, and an
//! edge cancels against the same edge run the other way. What remains is a 1-cycle (at
//! every point as many edges leave as arrive), chained here into closed loops. Its winding
//! number is, at every point, the sum of the triangles' windings, so with the nonzero fill
//! rule the path paints exactly the triangles — for any mesh, conforming or not, and
//! whatever orientation its triangles have. Cancelling after rounding to the view grid
//! also merges nodes that coincide on screen and drops edges that vanish. The union is
//! drawn with anti-aliasing only on its outline, so there are no seams between triangles of
//! one colour, and a region costs its outline rather than its triangle count.
//!
//! **Strokes.** Triangle edges and model curves are deduplicated and chained into
//! polylines (walks starting at odd-degree points first), so each shared edge is drawn once.
//!
//! Both use relative commands (`l`, `h`, `v`), drop points between collinear segments and
//! omit separators a parser does not need: a 45°–45°–90° quadtree cell of 50 units is
//! `M120 340h50v-50z`.
//!
//! **Raster fallback.** A view whose path data would exceed its budget (a million
//! triangles whose colours all differ from their neighbours') is instead drawn as an image
//! of the view's pixels: each pixel takes the smallest class of the triangles that cover
//! its centre or have a vertex in it, so in the quality view the worst triangle of a pixel
//! shows, however small.

use std::fmt::Write as _;

use super::colour::Rgb;

/// Largest view coordinate a packed point holds (15 bits per axis).
pub(crate) const MAX_COORD: i32 = (1 << 15) - 1;

/// Packs view coordinates in `0..=MAX_COORD` into one integer: `x` high, `y` low.
pub(crate) fn pack(x: i32, y: i32) -> u32 {
    ((x.clamp(0, MAX_COORD) as u32) << 15) | y.clamp(0, MAX_COORD) as u32
}

/// Inverse of [`pack`].
pub(crate) fn unpack(p: u32) -> (i32, i32) {
    ((p >> 15) as i32 & MAX_COORD, p as i32 & MAX_COORD)
}

/// Appends an integer, with a space before it only where the previous character would run
/// into it.
fn num(out: &mut String, v: i32) {
    if v >= 0 && out.as_bytes().last().is_some_and(|b| b.is_ascii_digit()) {
        out.push(' ');
    }
    let _ = write!(out, "{v}");
}

/// Removes points between two collinear segments pointing the same way (the direction
/// does not change there). `closed` treats the list as a loop.
fn simplify(points: &mut Vec<u32>, closed: bool) {
    let keep = |a: u32, b: u32, c: u32| {
        let (a, b, c) = (unpack(a), unpack(b), unpack(c));
        let (ux, uy) = (i64::from(b.0 - a.0), i64::from(b.1 - a.1));
        let (vx, vy) = (i64::from(c.0 - b.0), i64::from(c.1 - b.1));
        let straight = ux * vy - uy * vx == 0 && ux * vx + uy * vy > 0;
        !straight
    };
    points.dedup();
    if closed {
        while points.len() > 1 && points.first() == points.last() {
            points.pop();
        }
    }
    if points.len() < 3 {
        return;
    }
    let mut out: Vec<u32> = Vec::with_capacity(points.len());
    out.push(points[0]);
    for i in 1..points.len() - 1 {
        if keep(*out.last().unwrap_or(&points[0]), points[i], points[i + 1]) {
            out.push(points[i]);
        }
    }
    out.push(points[points.len() - 1]);
    if closed {
        // The seam: the last point between its predecessor and the first, and the first
        // between the last and the second.
        while out.len() >= 3 && !keep(out[out.len() - 2], out[out.len() - 1], out[0]) {
            out.pop();
        }
        while out.len() >= 3 && !keep(out[out.len() - 1], out[0], out[1]) {
            out.remove(0);
        }
    }
    *points = out;
}

/// Appends one subpath: `M` to the first point, relative segments to the others, `z` if
/// closed.
fn subpath(out: &mut String, points: &[u32], closed: bool) {
    let Some(&first) = points.first() else {
        return;
    };
    let (mut x, mut y) = unpack(first);
    out.push('M');
    num(out, x);
    num(out, y);
    let mut last_cmd = 'M';
    for &p in &points[1..] {
        let (nx, ny) = unpack(p);
        let (dx, dy) = (nx - x, ny - y);
        let cmd = if dy == 0 {
            'h'
        } else if dx == 0 {
            'v'
        } else {
            'l'
        };
        if cmd != last_cmd {
            out.push(cmd);
            last_cmd = cmd;
        }
        match cmd {
            'h' => num(out, dx),
            'v' => num(out, dy),
            _ => {
                num(out, dx);
                num(out, dy);
            }
        }
        (x, y) = (nx, ny);
    }
    if closed {
        out.push('z');
    }
}

/// Half-edges grouped by their start point (compressed rows), with a cursor per point for
/// the next half-edge not yet walked.
struct Walker {
    /// `(from, to, edge id)`, sorted.
    half: Vec<(u32, u32, u32)>,
    /// Distinct start points, sorted.
    starts: Vec<u32>,
    /// `half[first[i]..first[i + 1]]` leave `starts[i]`.
    first: Vec<usize>,
    /// Next half-edge to try per start point.
    cursor: Vec<usize>,
    /// Per edge id: walked already.
    used: Vec<bool>,
}

impl Walker {
    fn new(mut half: Vec<(u32, u32, u32)>, edges: usize) -> Walker {
        half.sort_unstable();
        let mut starts = Vec::new();
        let mut first = Vec::new();
        for (i, h) in half.iter().enumerate() {
            if starts.last() != Some(&h.0) {
                starts.push(h.0);
                first.push(i);
            }
        }
        first.push(half.len());
        let cursor = first[..first.len() - 1].to_vec();
        Walker {
            half,
            starts,
            first,
            cursor,
            used: vec![false; edges],
        }
    }

    /// Takes an unwalked half-edge leaving `p`, returning its end.
    fn step(&mut self, p: u32) -> Option<u32> {
        let i = self.starts.binary_search(&p).ok()?;
        let end = self.first[i + 1];
        while self.cursor[i] < end {
            let (_, to, id) = self.half[self.cursor[i]];
            self.cursor[i] += 1;
            if let Some(u) = self.used.get_mut(id as usize) {
                if !*u {
                    *u = true;
                    return Some(to);
                }
            }
        }
        None
    }

    /// Number of half-edges leaving the start point with index `i`.
    fn degree(&self, i: usize) -> usize {
        self.first[i + 1] - self.first[i]
    }
}

/// Edge keys gathered before a cancelling pass (3 per triangle; 24 MB of scratch).
const CHUNK_KEYS: usize = 3 << 20;

/// Sorts directed edge keys and cancels opposite pairs in place: what remains is, per
/// undirected edge, |forward − backward| keys in the direction of the majority.
fn cancel(keys: &mut Vec<u64>) {
    keys.sort_unstable();
    let mut w = 0;
    let mut i = 0;
    while i < keys.len() {
        let edge = keys[i] >> 1;
        let mut net: i64 = 0;
        while i < keys.len() && keys[i] >> 1 == edge {
            net += if keys[i] & 1 == 0 { 1 } else { -1 };
            i += 1;
        }
        let key = (edge << 1) | u64::from(net < 0);
        // |net| ≤ the run's length, so writing stays behind reading.
        for _ in 0..net.unsigned_abs() {
            keys[w] = key;
            w += 1;
        }
    }
    keys.truncate(w);
}

/// Path data of the union of `triangles` (packed view points), for the nonzero fill rule.
/// `keys` is scratch space, reused between calls.
pub(crate) fn region(
    triangles: impl Iterator<Item = [u32; 3]>,
    keys: &mut Vec<u64>,
    out: &mut String,
) {
    // Key: undirected edge (low point, high point) and one bit for the direction.
    // Cancelling is adding chains, so it can be done chunk by chunk: each chunk's
    // remainder joins the pool, and the pool is cancelled again at the end. That bounds
    // the scratch memory by the chunk for meshes in a spatially coherent order (the
    // quadtree's), with the same result for any order.
    let mut pool: Vec<u64> = Vec::new();
    keys.clear();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a == b {
                continue;
            }
            let key = if a < b {
                ((u64::from(a) << 30) | u64::from(b)) << 1
            } else {
                (((u64::from(b) << 30) | u64::from(a)) << 1) | 1
            };
            keys.push(key);
        }
        if keys.len() >= CHUNK_KEYS {
            cancel(keys);
            pool.extend_from_slice(keys);
            keys.clear();
        }
    }
    cancel(keys);
    if !pool.is_empty() {
        pool.extend_from_slice(keys);
        cancel(&mut pool);
        std::mem::swap(keys, &mut pool);
    }
    drop(pool);
    let half: Vec<(u32, u32, u32)> = keys
        .iter()
        .enumerate()
        .map(|(id, &key)| {
            let edge = key >> 1;
            let lo = ((edge >> 30) & 0x3fff_ffff) as u32;
            let hi = (edge & 0x3fff_ffff) as u32;
            let (from, to) = if key & 1 == 0 { (lo, hi) } else { (hi, lo) };
            (from, to, id as u32)
        })
        .collect();
    let count = half.len();
    let mut w = Walker::new(half, count);
    let mut points: Vec<u32> = Vec::new();
    for s in 0..w.starts.len() {
        let start = w.starts[s];
        while let Some(mut p) = w.step(start) {
            points.clear();
            points.push(start);
            while p != start {
                points.push(p);
                match w.step(p) {
                    Some(q) => p = q,
                    // Cannot happen for a cycle; `z` closes what there is.
                    None => break,
                }
            }
            simplify(&mut points, true);
            if points.len() >= 3 {
                subpath(out, &points, true);
            }
        }
    }
}

/// Path data of the given segments (packed view points) drawn once each, chained into
/// polylines.
pub(crate) fn strokes(segments: impl Iterator<Item = [u32; 2]>, out: &mut String) {
    let mut edges: Vec<(u32, u32)> = segments
        .filter(|s| s[0] != s[1])
        .map(|s| (s[0].min(s[1]), s[0].max(s[1])))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let mut half = Vec::with_capacity(2 * edges.len());
    for (id, &(a, b)) in edges.iter().enumerate() {
        half.push((a, b, id as u32));
        half.push((b, a, id as u32));
    }
    let mut w = Walker::new(half, edges.len());
    let mut points: Vec<u32> = Vec::new();
    // Odd-degree points first: a walk from there does not end in the middle of a chain.
    let odd: Vec<usize> = (0..w.starts.len())
        .filter(|&i| w.degree(i) % 2 == 1)
        .collect();
    let order = odd.into_iter().chain(0..w.starts.len());
    for s in order {
        let start = w.starts[s];
        while let Some(mut p) = w.step(start) {
            points.clear();
            points.push(start);
            loop {
                points.push(p);
                match w.step(p) {
                    Some(q) => p = q,
                    None => break,
                }
            }
            simplify(&mut points, false);
            subpath(out, &points, false);
        }
    }
}

/// A square raster of `size` pixels of the triangles, each pixel coloured by the smallest
/// class among the triangles covering its centre or having a vertex in it; pixels no
/// triangle touches are transparent. Returns PNG bytes, or `None` if the encoder fails.
pub(crate) fn raster(
    triangles: impl Iterator<Item = [u32; 3]>,
    class: &[u32],
    colours: &[Rgb],
    size: u32,
) -> Option<Vec<u8>> {
    let n = size as usize;
    let upp = i64::from(super::scene::UNITS_PER_PX);
    let mut grid = vec![u32::MAX; n * n];
    let last = i64::from(size) - 1;
    for (t, &c) in triangles.zip(class) {
        let v = t.map(|p| {
            let (x, y) = unpack(p);
            (i64::from(x), i64::from(y))
        });
        let mut mark = |i: i64, j: i64| {
            let k = (j.clamp(0, last) * i64::from(size) + i.clamp(0, last)) as usize;
            if let Some(g) = grid.get_mut(k) {
                *g = (*g).min(c);
            }
        };
        for &(x, y) in &v {
            mark(x / upp, y / upp);
        }
        let (x0, x1) = (v.iter().map(|p| p.0).min(), v.iter().map(|p| p.0).max());
        let (y0, y1) = (v.iter().map(|p| p.1).min(), v.iter().map(|p| p.1).max());
        let (Some(x0), Some(x1), Some(y0), Some(y1)) = (x0, x1, y0, y1) else {
            continue;
        };
        let edge = |a: (i64, i64), b: (i64, i64), p: (i64, i64)| {
            (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)
        };
        // Pixel (i, j) has its centre at ((i + ½) upp, (j + ½) upp).
        for j in (y0 / upp).max(0)..=(y1 / upp).min(last) {
            for i in (x0 / upp).max(0)..=(x1 / upp).min(last) {
                let p = (i * upp + upp / 2, j * upp + upp / 2);
                let e = [
                    edge(v[0], v[1], p),
                    edge(v[1], v[2], p),
                    edge(v[2], v[0], p),
                ];
                if e.iter().all(|&d| d >= 0) || e.iter().all(|&d| d <= 0) {
                    mark(i, j);
                }
            }
        }
    }
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size, size)?;
    for (px, &c) in pixmap.pixels_mut().iter_mut().zip(&grid) {
        if let Some(col) = colours.get(c as usize) {
            if let Some(v) =
                resvg::tiny_skia::PremultipliedColorU8::from_rgba(col.0, col.1, col.2, 255)
            {
                *px = v;
            }
        }
    }
    pixmap.encode_png().ok()
}

/// Standard base64 (RFC 4648, with padding), for `data:` URLs.
pub(crate) fn base64(data: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        let sym = |s: u32| char::from(ALPHABET[(s & 63) as usize]);
        out.push(sym(n >> 18));
        out.push(sym(n >> 12));
        out.push(if chunk.len() > 1 { sym(n >> 6) } else { '=' });
        out.push(if chunk.len() > 2 { sym(n) } else { '=' });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: i32, y: i32) -> u32 {
        pack(x, y)
    }

    #[test]
    fn pack_round_trips_and_clamps() {
        assert_eq!(unpack(p(12, 34)), (12, 34));
        assert_eq!(unpack(p(MAX_COORD, 0)), (MAX_COORD, 0));
        assert_eq!(unpack(p(-5, 1 << 20)), (0, MAX_COORD));
    }

    #[test]
    fn two_triangles_make_one_square() {
        // The square (0,0)-(10,10) in view coordinates (y down), cut along a diagonal.
        let t = [
            [p(0, 10), p(10, 10), p(10, 0)],
            [p(0, 10), p(10, 0), p(0, 0)],
        ];
        let mut keys = Vec::new();
        let mut d = String::new();
        region(t.into_iter(), &mut keys, &mut d);
        assert_eq!(d, "M0 0v10h10v-10z");
    }

    #[test]
    fn a_hole_stays_a_hole() {
        // A 3 × 3 block of unit squares (two triangles each) without the middle one.
        let mut t = Vec::new();
        for j in 0..3 {
            for i in 0..3 {
                if (i, j) == (1, 1) {
                    continue;
                }
                let (a, b, c, e) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
                t.push([a, b, c]);
                t.push([a, c, e]);
            }
        }
        let mut d = String::new();
        region(t.into_iter(), &mut Vec::new(), &mut d);
        assert_eq!(d.matches('M').count(), 2, "{d}");
        assert_eq!(d.matches('z').count(), 2, "{d}");
        // Outer loop and hole run opposite ways, so nonzero leaves the hole empty: check
        // by the signed areas of the two loops.
        let loops = parse(&d);
        let areas: Vec<i64> = loops.iter().map(|l| area2(l)).collect();
        assert_eq!(
            areas.iter().map(|a| a.abs()).collect::<Vec<_>>(),
            vec![18, 2]
        );
        assert!(areas[0].signum() == -areas[1].signum());
    }

    #[test]
    fn overlap_and_opposite_orientation_keep_their_winding() {
        // The same triangle twice, once each way: nothing to paint.
        let t = [[p(0, 0), p(10, 0), p(0, 10)], [p(0, 0), p(0, 10), p(10, 0)]];
        let mut d = String::new();
        region(t.into_iter(), &mut Vec::new(), &mut d);
        assert_eq!(d, "");
        // A triangle that rounds to a point or a segment paints nothing either.
        let t = [[p(5, 5), p(5, 5), p(5, 5)], [p(0, 0), p(5, 5), p(10, 10)]];
        let mut d = String::new();
        region(t.into_iter(), &mut Vec::new(), &mut d);
        assert_eq!(d, "");
    }

    #[test]
    fn chunked_cancelling_gives_the_same_outline_in_any_order() {
        // 2.1 million triangles (more than one chunk) tiling a 1050 × 1000 rectangle.
        let (nx, ny) = (1050, 1000);
        let tris: Vec<[u32; 3]> = (0..ny)
            .flat_map(|j| {
                (0..nx).flat_map(move |i| {
                    let (a, b, c, e) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
                    [[a, b, c], [a, c, e]]
                })
            })
            .collect();
        assert!(3 * tris.len() > CHUNK_KEYS);
        let mut keys = Vec::new();
        let mut d = String::new();
        region(tris.iter().copied(), &mut keys, &mut d);
        assert_eq!(d, "M0 0h1050v1000h-1050z");
        // Every other triangle first: each chunk leaves a checkerboard of edges behind.
        let mut d2 = String::new();
        let odd_even = tris.iter().step_by(2).chain(tris.iter().skip(1).step_by(2));
        region(odd_even.copied(), &mut keys, &mut d2);
        assert_eq!(d2, d);
    }

    #[test]
    fn cancel_keeps_the_net_multiplicity() {
        let k = |e: u64, back: bool| (e << 1) | u64::from(back);
        let mut keys = vec![
            k(5, false),
            k(5, true),
            k(5, false),
            k(7, true),
            k(7, true),
            k(9, false),
            k(9, true),
        ];
        cancel(&mut keys);
        assert_eq!(keys, vec![k(5, false), k(7, true), k(7, true)]);
    }

    #[test]
    fn strokes_draw_shared_edges_once_in_chains() {
        // Two triangles of a square: five distinct edges, one chain.
        let segs = [
            [p(0, 10), p(10, 10)],
            [p(10, 10), p(10, 0)],
            [p(10, 0), p(0, 10)],
            [p(0, 10), p(10, 0)],
            [p(10, 0), p(0, 0)],
            [p(0, 0), p(0, 10)],
        ];
        let mut d = String::new();
        strokes(segs.into_iter(), &mut d);
        assert_eq!(d.matches('M').count(), 1, "{d}");
        let pts = parse(&d);
        let segments: usize = pts.iter().map(|l| l.len() - 1).sum();
        assert_eq!(segments, 5, "{d}");
    }

    #[test]
    fn collinear_points_are_dropped() {
        let mut pts = vec![p(0, 0), p(5, 0), p(10, 0), p(10, 10), p(0, 10), p(0, 5)];
        simplify(&mut pts, true);
        assert_eq!(pts, vec![p(0, 0), p(10, 0), p(10, 10), p(0, 10)]);
        // A spike (direction reverses) is kept.
        let mut pts = vec![p(0, 0), p(10, 0), p(5, 0)];
        simplify(&mut pts, false);
        assert_eq!(pts.len(), 3);
    }

    #[test]
    fn numbers_are_separated_only_where_needed() {
        let mut d = String::new();
        subpath(
            &mut d,
            &[p(1, 2), p(4, 2), p(4, 0), p(7, 5), p(5, 8)],
            false,
        );
        assert_eq!(d, "M1 2h3v-2l3 5-2 3");
    }

    #[test]
    fn raster_takes_the_smallest_class() {
        let colours = [Rgb(255, 0, 0), Rgb(0, 0, 255)];
        // Two triangles covering the 2 × 2-pixel view: blue (1) everywhere, red (0) only
        // as a sliver with a vertex in pixel (1, 1).
        let big = [p(0, 0), p(0, 20), p(20, 0)];
        let big2 = [p(20, 0), p(0, 20), p(20, 20)];
        let sliver = [p(15, 15), p(16, 15), p(15, 16)];
        let png = raster([big, big2, sliver].into_iter(), &[1, 1, 0], &colours, 2).expect("png");
        let pm = resvg::tiny_skia::Pixmap::decode_png(&png).expect("decodes");
        let px: Vec<(u8, u8, u8)> = pm
            .pixels()
            .iter()
            .map(|c| (c.red(), c.green(), c.blue()))
            .collect();
        assert_eq!(px, vec![(0, 0, 255), (0, 0, 255), (0, 0, 255), (255, 0, 0)]);
    }

    #[test]
    fn base64_matches_rfc4648() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    /// Parses path data written by [`subpath`] back into point lists (test helper).
    fn parse(d: &str) -> Vec<Vec<(i64, i64)>> {
        let mut loops: Vec<Vec<(i64, i64)>> = Vec::new();
        let mut cmd = ' ';
        let mut nums: Vec<i64> = Vec::new();
        let mut cur = (0i64, 0i64);
        let flush = |cmd: char,
                     nums: &mut Vec<i64>,
                     loops: &mut Vec<Vec<(i64, i64)>>,
                     cur: &mut (i64, i64)| {
            match cmd {
                'M' => {
                    *cur = (nums[0], nums[1]);
                    loops.push(vec![*cur]);
                }
                'h' => {
                    for &v in nums.iter() {
                        cur.0 += v;
                        loops.last_mut().unwrap().push(*cur);
                    }
                }
                'v' => {
                    for &v in nums.iter() {
                        cur.1 += v;
                        loops.last_mut().unwrap().push(*cur);
                    }
                }
                'l' => {
                    for c in nums.chunks(2) {
                        cur.0 += c[0];
                        cur.1 += c[1];
                        loops.last_mut().unwrap().push(*cur);
                    }
                }
                _ => {}
            }
            nums.clear();
        };
        let mut tok = String::new();
        for ch in d.chars().chain(std::iter::once(' ')) {
            if ch.is_ascii_digit() {
                tok.push(ch);
                continue;
            }
            if !tok.is_empty() && tok != "-" {
                nums.push(tok.parse().unwrap());
            }
            tok.clear();
            match ch {
                '-' => tok.push('-'),
                ' ' => {}
                c => {
                    flush(cmd, &mut nums, &mut loops, &mut cur);
                    cmd = c;
                }
            }
        }
        flush(cmd, &mut nums, &mut loops, &mut cur);
        loops
    }

    fn area2(l: &[(i64, i64)]) -> i64 {
        (0..l.len())
            .map(|i| {
                let (a, b) = (l[i], l[(i + 1) % l.len()]);
                a.0 * b.1 - a.1 * b.0
            })
            .sum()
    }
}
