//! Filling the z-buffer (with a runtime-dispatched AVX2 build of the same code) and the f64
//! final pass.

use super::beams::BeamCache;
use super::cull::{Frame, Resolve};
use super::kernel::{Depth, disc_chunk, segment_chunk};
use super::{CHUNK, SceneSegments};
use crate::cast::CastHit;
use scanbench_types::Pose2;

/// Sentinel owner: no primitive hit this beam.
pub(super) const NO_OWNER: u32 = u32::MAX;

/// The polar z-buffer of one scan, reused from scan to scan.
#[derive(Debug, Clone, Default)]
pub(super) struct ZBuffer {
    /// Depth and owner per lane, by chunk.
    chunks: Vec<Depth>,
    /// Largest depth per chunk.
    chunk_max: Vec<f32>,
    /// Owners flattened, for the final pass.
    owners: Vec<u32>,
}

impl ZBuffer {
    /// Resets the buffer for `beams` with every lane at `init_m` (padding lanes at 0, so they
    /// never block chunk skipping; their zero direction never hits).
    pub fn reset(&mut self, beams: &BeamCache, init_m: f32) {
        self.chunks.clear();
        self.chunks
            .resize(beams.chunks(), Depth { depth: [init_m; CHUNK], owner: [NO_OWNER; CHUNK] });
        let tail = beams.len() % CHUNK;
        if let (Some(last), true) = (self.chunks.last_mut(), tail != 0) {
            last.depth[tail..].fill(0.0);
        }
        self.chunk_max.clear();
        self.chunk_max.resize(beams.chunks(), init_m);
    }
}

/// Every work item against the chunks it spans, front to back, skipping chunks (and whole
/// items) already nearer than the item's distance bound. Uses AVX2 when the CPU has it: the
/// same source compiled for 8-lane registers; without FMA contraction the f32 arithmetic, and
/// so the result, is bit-identical to the SSE2 build.
pub(super) fn fill(beams: &BeamCache, frame: &Frame, zb: &mut ZBuffer) {
    let (z, chunk_max) = (&mut zb.chunks[..], &mut zb.chunk_max[..]);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, checked just above.
        unsafe { fill_avx2(beams, frame, z, chunk_max) };
        return;
    }
    fill_generic(beams, frame, z, chunk_max);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn fill_avx2(beams: &BeamCache, frame: &Frame, z: &mut [Depth], chunk_max: &mut [f32]) {
    fill_generic(beams, frame, z, chunk_max);
}

#[inline(always)]
fn fill_generic(beams: &BeamCache, frame: &Frame, z: &mut [Depth], chunk_max: &mut [f32]) {
    let first_disc = frame.segment_count();
    for w in frame.work() {
        let range = w.first_chunk as usize..w.last_chunk as usize + 1;
        let maxima = &mut chunk_max[range.clone()];
        // Everything it spans is already nearer: skip the whole item with one test.
        let far = maxima.iter().fold(0.0f32, |m, &x| if x > m { x } else { m });
        if far < w.dmin {
            continue;
        }
        let chunks = beams.dirs[range.clone()].iter().zip(&mut z[range]).zip(maxima);
        if w.id < first_disc {
            let seg = frame.segment_lanes(w.id);
            for ((dirs, z), m) in chunks {
                if *m >= w.dmin {
                    *m = segment_chunk(dirs, z, &seg, w.id);
                }
            }
        } else {
            let disc = frame.discs[(w.id - first_disc) as usize];
            for ((dirs, z), m) in chunks {
                if *m >= w.dmin {
                    *m = disc_chunk(dirs, z, &disc, w.id);
                }
            }
        }
    }
}

/// The final pass: each beam's winner, range and incidence recomputed in f64 from the
/// world-frame geometry. Beams come in runs with the same winner, so each run looks its
/// primitive up once; `out` ends with one hit per beam.
pub(super) fn resolve(
    beams: &BeamCache,
    frame: &Frame,
    segments: &SceneSegments,
    zb: &mut ZBuffer,
    pose: Pose2,
    max_range_m: f64,
    out: &mut Vec<CastHit>,
) {
    let n = beams.len();
    let sin_cos = pose.yaw_rad.sin_cos();
    zb.owners.clear();
    for chunk in &zb.chunks {
        zb.owners.extend_from_slice(&chunk.owner);
    }
    let owners = &zb.owners[..n];
    out.clear();
    out.resize(n, CastHit::NONE);
    let mut start = 0;
    while start < n {
        let owner = owners[start];
        let len = owners[start..].iter().position(|&o| o != owner).unwrap_or(n - start);
        let run = start..start + len;
        start += len;
        let Some(winner) = frame.resolve(owner, segments, sin_cos) else { continue };
        let hits = out[run.clone()].iter_mut();
        let dirs = beams.cos64[run.clone()].iter().zip(&beams.sin64[run]);
        match winner {
            Resolve::Segment { num, ex, ey, inv_len, template } => {
                for (hit, (&c, &s)) in hits.zip(dirs) {
                    let den = c * ey - s * ex;
                    let range_m = num / den;
                    if range_m > 0.0 && range_m <= max_range_m {
                        let incidence_cos = (den.abs() * inv_len).min(1.0) as f32;
                        *hit = CastHit { range_m, incidence_cos, ..template };
                    }
                }
            }
            Resolve::Disc { cx, cy, r, inv_r, template } => {
                for (hit, (&c, &s)) in hits.zip(dirs) {
                    let proj = c * cx + s * cy;
                    let perp = (c * cy - s * cx).abs();
                    let h = ((r - perp) * (r + perp)).max(0.0).sqrt();
                    let near = proj - h;
                    let range_m = if near > 0.0 { near } else { proj + h };
                    if range_m > 0.0 && range_m <= max_range_m {
                        let incidence_cos = (h * inv_r).min(1.0) as f32;
                        *hit = CastHit { range_m, incidence_cos, ..template };
                    }
                }
            }
        }
    }
}
