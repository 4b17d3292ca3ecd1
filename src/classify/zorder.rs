//! Z-order (Morton) indices of lattice points: the order in which leaves, implicit leaves
//! and nodes are numbered.

#[inline]
pub(super) fn spread(x: u32) -> u64 {
    let mut x = x as u64;
    x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
    x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333_3333_3333;
    x = (x | (x << 1)) & 0x5555_5555_5555_5555;
    x
}

#[inline]
pub(super) fn compact(x: u64) -> u32 {
    let mut x = x & 0x5555_5555_5555_5555;
    x = (x | (x >> 1)) & 0x3333_3333_3333_3333;
    x = (x | (x >> 2)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x >> 4)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x >> 8)) & 0x0000_ffff_0000_ffff;
    x = (x | (x >> 16)) & 0x0000_0000_ffff_ffff;
    x as u32
}

/// Z-order (Morton) index of `(i, j)`: the bits of `i` at the even positions.
#[inline]
pub(crate) fn morton(i: u32, j: u32) -> u64 {
    spread(i) | (spread(j) << 1)
}

/// Inverse of [`morton`].
#[inline]
pub(crate) fn demorton(k: u64) -> (u32, u32) {
    (compact(k), compact(k >> 1))
}

#[inline]
pub(super) fn bit(mask: &[u64], k: u32) -> bool {
    mask[(k >> 6) as usize] & (1u64 << (k & 63)) != 0
}
