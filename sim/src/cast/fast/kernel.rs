//! The branch-free chunk kernels: one primitive against [`CHUNK`] beams of the z-buffer.
//!
//! Each lane computes its candidate and merges it through an integer lane mask (no `if`, no
//! `&&`: LLVM's SLP vectoriser gives up on selects of booleans but not on masks), so the loops
//! over `0..CHUNK` become packed SSE2 code at the default x86-64 target (`divps`, `sqrtps`, two
//! registers per chunk of 8). The kernels are `#[inline(always)]` so they can be
//! compiled again inside a `#[target_feature]` function.

use super::CHUNK;
use super::beams::ChunkDirs;
use std::sync::atomic::{Ordering, compiler_fence};

/// A segment in the sensor frame, f32, oriented so that `a × b > 0` (`b` counter-clockwise of
/// `a` as seen from the sensor).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct SegmentLanes {
    pub ax: f32,
    pub ay: f32,
    pub bx: f32,
    pub by: f32,
    /// Edge vector of the original orientation (rotated from the world frame).
    pub ex: f32,
    pub ey: f32,
    /// `a × e` of the original orientation: the hit distance is `num / (d × e)`.
    pub num: f32,
}

/// A disc in the sensor frame, f32.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct DiscLanes {
    pub cx: f32,
    pub cy: f32,
    pub r2: f32,
}

/// The z-buffer of one chunk: nearest distance so far per lane, and the primitive that set it
/// (`u32::MAX`: none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Depth {
    pub depth: [f32; CHUNK],
    pub owner: [u32; CHUNK],
}

/// All ones where `b`, else zero (a lane mask).
#[inline(always)]
fn mask(b: bool) -> u32 {
    0u32.wrapping_sub(u32::from(b))
}

/// All ones where `b`, else zero: the 64-bit lane mask of the f64 passes (culling, final pass).
#[inline(always)]
pub(super) fn lane_mask(b: bool) -> u64 {
    0u64.wrapping_sub(u64::from(b))
}

/// `a` where `m` is all ones, `b` where it is zero.
#[inline(always)]
fn select(m: u32, a: f32, b: f32) -> f32 {
    f32::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// Merges segment `seg` (primitive `id`) into one chunk.
///
/// A beam `d` hits iff it lies in the cone from `a` to `b`: `d × a <= 0 < d × b`. The corner
/// shared by two consecutive edges is `a` of one and `b` of the other, and both evaluate the
/// same expression on the same bits, so exactly one of them claims a beam through it.
#[inline(always)]
pub(super) fn segment_chunk(dirs: &ChunkDirs, z: &mut Depth, seg: &SegmentLanes, id: u32) {
    let mut new = *z;
    for j in 0..CHUNK {
        let (c, s) = (dirs.cos[j], dirs.sin[j]);
        let side_a = c * seg.ay - s * seg.ax;
        let side_b = c * seg.by - s * seg.bx;
        let den = c * seg.ey - s * seg.ex;
        let t = seg.num / den;
        let hit = mask(side_a <= 0.0) & mask(side_b > 0.0) & mask(t > 0.0) & mask(t < z.depth[j]);
        new.depth[j] = select(hit, t, z.depth[j]);
        new.owner[j] = (id & hit) | (z.owner[j] & !hit);
    }
    write_back(z, new)
}

/// Merges disc `disc` (primitive `id`) into one chunk.
///
/// Near crossing `proj - h`, or the far one `proj + h` when the sensor is inside the disc.
#[inline(always)]
pub(super) fn disc_chunk(dirs: &ChunkDirs, z: &mut Depth, disc: &DiscLanes, id: u32) {
    let mut new = *z;
    for j in 0..CHUNK {
        let (c, s) = (dirs.cos[j], dirs.sin[j]);
        let proj = c * disc.cx + s * disc.cy;
        let perp = c * disc.cy - s * disc.cx;
        let h2 = disc.r2 - perp * perp;
        let h = h2.max(0.0).sqrt();
        let near = proj - h;
        let t = select(mask(near > 0.0), near, proj + h);
        let hit = mask(h2 >= 0.0) & mask(t > 0.0) & mask(t < z.depth[j]);
        new.depth[j] = select(hit, t, z.depth[j]);
        new.owner[j] = (id & hit) | (z.owner[j] & !hit);
    }
    write_back(z, new)
}

/// Stores a chunk's merged depths and owners over the old ones.
///
/// The fence (no instruction: it only stops the compiler moving memory accesses across it)
/// keeps the stores plain. Without it LLVM 22 folds "the new value where `hit`, the loaded old
/// one elsewhere, stored back" into masked stores in the AVX2 build (`vmaskmovps`,
/// `vpmaskmovd`). Such a store is microcoded on AMD cores, and the next load of the chunk
/// cannot be forwarded from it: on a Zen 3 they held about 14 % of the cast's `perf` samples
/// (URG-04LX, apartment), and the cast takes 0.85× the time without them (session 17).
#[inline(always)]
fn write_back(z: &mut Depth, new: Depth) {
    compiler_fence(Ordering::SeqCst);
    *z = new;
}

/// Whether any depth of a chunk is at or beyond `d`. If none is, every beam of the chunk is
/// already nearer than a primitive whose distance bound is `d`, and the primitive cannot
/// change it. One compare and a `vtestps` in the AVX2 build; it replaced a largest depth per
/// chunk, kept up to date after every fill by a reduction (0.98× the cast's time, session 19).
#[inline(always)]
pub(super) fn reaches(depth: &[f32; CHUNK], d: f32) -> bool {
    depth.iter().fold(0, |m, &x| m | mask(x >= d)) != 0
}
