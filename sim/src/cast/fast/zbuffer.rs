//! Filling the z-buffer (with a runtime-dispatched AVX2 build of the same code) and the f64
//! final pass.

use super::beams::BeamCache;
use super::cull::{Frame, Resolve};
use super::kernel::{Depth, disc_chunk, lane_mask, reaches, segment_chunk};
use super::{CHUNK, SceneSegments};
use crate::cast::CastHit;
use scanbench_types::Pose2;
use std::mem::MaybeUninit;

/// Sentinel owner: no primitive hit this beam.
pub(super) const NO_OWNER: u32 = u32::MAX;

/// The polar z-buffer of one scan, reused from scan to scan.
#[derive(Debug, Clone, Default)]
pub(super) struct ZBuffer {
    /// Depth and owner per lane, by chunk.
    chunks: Vec<Depth>,
    /// Owners flattened, for the final pass.
    owners: Vec<u32>,
}

impl ZBuffer {
    /// Resets the buffer for `beams` with every lane at `init_m` (padding lanes at 0, so they
    /// never block chunk skipping; their zero direction never hits).
    #[inline(always)]
    pub fn reset(&mut self, beams: &BeamCache, init_m: f32) {
        self.chunks.clear();
        self.chunks
            .resize(beams.chunks(), Depth { depth: [init_m; CHUNK], owner: [NO_OWNER; CHUNK] });
        let tail = beams.len() % CHUNK;
        if let (Some(last), true) = (self.chunks.last_mut(), tail != 0) {
            last.depth[tail..].fill(0.0);
        }
    }
}

/// Every work item against the chunks it spans, front to back, skipping chunks already nearer
/// than the item's distance bound. Inlined into the caster's AVX2 or generic build (see
/// [`super::FastCaster`]).
#[inline(always)]
pub(super) fn fill(beams: &BeamCache, frame: &Frame, zb: &mut ZBuffer) {
    fill_generic(beams, frame, &mut zb.chunks[..]);
}

#[inline(always)]
fn fill_generic(beams: &BeamCache, frame: &Frame, z: &mut [Depth]) {
    let first_disc = frame.segment_count();
    for w in frame.work() {
        let range = w.first_chunk as usize..w.last_chunk as usize + 1;
        // A chunk whose beams are all nearer than the item's distance bound is skipped.
        let mut chunks = beams.dirs[range.clone()].iter().zip(&mut z[range]);
        // The primitive's lanes are loaded only once a chunk reaches its bound: front to back,
        // many items (furniture behind a wall, the other rooms) are skipped in every chunk.
        let Some((dirs, z)) = chunks.find(|(_, z)| reaches(&z.depth, w.dmin)) else {
            continue;
        };
        if w.id < first_disc {
            let seg = frame.segment_lanes(w.id);
            segment_chunk(dirs, z, &seg, w.id);
            for (dirs, z) in chunks {
                if reaches(&z.depth, w.dmin) {
                    segment_chunk(dirs, z, &seg, w.id);
                }
            }
        } else {
            let disc = frame.discs[(w.id - first_disc) as usize];
            disc_chunk(dirs, z, &disc, w.id);
            for (dirs, z) in chunks {
                if reaches(&z.depth, w.dmin) {
                    disc_chunk(dirs, z, &disc, w.id);
                }
            }
        }
    }
}

/// The final pass: each beam's winner, range and incidence recomputed in f64 from the
/// world-frame geometry. Beams come in runs with the same winner, so each run looks its
/// primitive up once, then computes its ranges and incidences four beams at a time (one
/// vector each) and writes their hits; `out` ends with one hit per beam.
#[inline(always)]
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
    zb.owners.resize(zb.chunks.len() * CHUNK, NO_OWNER);
    for (owners, chunk) in zb.owners.chunks_exact_mut(CHUNK).zip(&zb.chunks) {
        owners.copy_from_slice(&chunk.owner);
    }
    out.resize(n, CastHit::NONE);
    let job = Job { beams, frame, segments, sin_cos: pose.yaw_rad.sin_cos(), max_range_m };
    resolve_generic(&job, &zb.owners[..n], &mut out[..n]);
}

/// What [`resolve`] reads.
struct Job<'a> {
    beams: &'a BeamCache,
    frame: &'a Frame,
    segments: &'a SceneSegments,
    sin_cos: (f64, f64),
    max_range_m: f64,
}

#[inline(always)]
fn resolve_generic(job: &Job<'_>, owners: &[u32], out: &mut [CastHit]) {
    let n = owners.len();
    let max_range_m = job.max_range_m;
    let mut start = 0;
    while start < n {
        let owner = owners[start];
        let len = run_len(&owners[start..], owner);
        let run = start..start + len;
        start += len;
        let Some(winner) = job.frame.resolve(owner, job.segments, job.sin_cos) else {
            out[run].fill(CastHit::NONE);
            continue;
        };
        let (cos, sin) = (&job.beams.cos64[run.clone()], &job.beams.sin64[run.clone()]);
        let out = &mut out[run];
        // `per_beam` also flags, branch-free, any range outside (0, max] (`outside` is an
        // integer lane mask, so it vectorises). Nearly every winner is inside, so hits are
        // written unconditionally and only a rare run is patched.
        let outside = |x: f64| !(lane_mask(x > 0.0) & lane_mask(x <= max_range_m));
        let any_outside = match winner {
            Resolve::Segment { num, ex, ey, inv_len, template } => {
                let beam = |c: f64, s: f64| {
                    let den = c * ey - s * ex;
                    (num / den, (den.abs() * inv_len).min(1.0) as f32)
                };
                per_beam(cos, sin, out, template, beam, outside)
            }
            Resolve::Disc { cx, cy, r: radius, inv_r, template } => {
                let beam = |c: f64, s: f64| {
                    let proj = c * cx + s * cy;
                    let perp = (c * cy - s * cx).abs();
                    let h = ((radius - perp) * (radius + perp)).max(0.0).sqrt();
                    let near = proj - h;
                    (if near > 0.0 { near } else { proj + h }, (h * inv_r).min(1.0) as f32)
                };
                per_beam(cos, sin, out, template, beam, outside)
            }
        };
        if any_outside {
            for hit in out.iter_mut() {
                if !(hit.range_m > 0.0 && hit.range_m <= max_range_m) {
                    *hit = CastHit::NONE;
                }
            }
        }
    }
}

/// How many leading entries of `owners` equal `owner` (at least one: `owners[0]` is `owner`).
/// Tests a whole chunk at a time ([`differing`]: compares and a sign mask), and takes the
/// first differing entry from the mask, so a long run costs a few instructions per chunk
/// instead of a compare and branch per beam. (Written as an or of xors over `chunks`, LLVM
/// reduced each chunk with shuffles and found the entry with a scalar loop.)
#[inline(always)]
fn run_len(owners: &[u32], owner: u32) -> usize {
    let (chunks, rest) = owners.as_chunks::<CHUNK>();
    let mut len = 0;
    for chunk in chunks {
        let differ = differing(chunk, owner);
        if differ != 0 {
            return len + differ.trailing_zeros() as usize;
        }
        len += CHUNK;
    }
    len + rest.iter().position(|&o| o != owner).unwrap_or(rest.len())
}

/// Bit `j` set where `chunk[j] != owner`. On x86-64, SSE2 compares and sign masks.
#[inline(always)]
fn differing(chunk: &[u32; CHUNK], owner: u32) -> u32 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{
            __m128i, _mm_castsi128_ps, _mm_cmpeq_epi32, _mm_loadu_si128, _mm_movemask_ps,
            _mm_set1_epi32,
        };
        const HALF: usize = CHUNK / 2;
        // SAFETY: SSE2 is part of x86-64; each 16-byte load reads lanes `o..o + HALF` of the
        // array (`o + HALF <= CHUNK`), unaligned.
        let equal = |o: usize| unsafe {
            let x = _mm_loadu_si128(chunk.as_ptr().add(o).cast::<__m128i>());
            let eq = _mm_cmpeq_epi32(x, _mm_set1_epi32(owner as i32));
            _mm_movemask_ps(_mm_castsi128_ps(eq)) as u32
        };
        !(equal(0) | (equal(HALF) << HALF)) & ((1 << CHUNK) - 1)
    }
    #[cfg(not(target_arch = "x86_64"))]
    chunk.iter().enumerate().fold(0, |m, (j, &o)| m | (u32::from(o != owner) << j))
}

/// Lanes of [`per_beam`]'s blocks: one AVX2 vector of f64.
const LANES: usize = 4;

/// `out[j]` = `template` with range and incidence `beam(cos[j], sin[j])`, for every beam of a
/// run, in blocks of [`LANES`] (one vector each) and then one at a time; returns whether
/// `outside` flagged any range. A URG-04LX scan of the apartment has about 30 runs, 22 beams
/// on average (counted in session 16), so a plain loop, which LLVM vectorised 16 beams at a
/// time, left most of them to its scalar remainder. Each block's hits are written straight
/// from the vectors, without a round trip through scratch arrays (1.8 % faster, session 17).
#[inline(always)]
fn per_beam(
    cos: &[f64],
    sin: &[f64],
    out: &mut [CastHit],
    template: CastHit,
    beam: impl Fn(f64, f64) -> (f64, f32),
    outside: impl Fn(f64) -> u64,
) -> bool {
    let len = cos.len().min(sin.len()).min(out.len());
    let blocks = len / LANES * LANES;
    let words = HitWords::new(&template);
    let mut flags = [0u64; LANES];
    for o in (0..blocks).step_by(LANES) {
        let (c, s) = (&cos[o..o + LANES], &sin[o..o + LANES]);
        let mut rb = [0.0f64; LANES];
        let mut ib = [0.0f32; LANES];
        for j in 0..LANES {
            let (x, y) = beam(c[j], s[j]);
            rb[j] = x;
            ib[j] = y;
            flags[j] |= outside(x);
        }
        for (j, hit) in out[o..o + LANES].iter_mut().enumerate() {
            words.write(hit, rb[j], ib[j]);
        }
    }
    let mut flag = flags.iter().fold(0, |f, &x| f | x);
    for j in blocks..len {
        let (x, y) = beam(cos[j], sin[j]);
        words.write(&mut out[j], x, y);
        flag |= outside(x);
    }
    flag != 0
}

/// A run's template hit, ready to be written in three 8-byte stores: the range, the label
/// (copied as it is), the incidence with the material. Written field by field, a hit took
/// five stores (the label as two), and the final pass was bound by them: 0.96× the cast's
/// time in three (session 19), with the same instruction count.
#[derive(Clone, Copy)]
struct HitWords {
    label: MaybeUninit<u64>,
    /// The material's bytes where they go in the third word (the incidence's are zero).
    material: u64,
}

/// `bytes` at `offset` of an 8-byte word, native byte order, the rest zero.
#[inline(always)]
fn word_with(bytes: &[u8], offset: usize) -> u64 {
    let mut word = [0u8; 8];
    word[offset..offset + bytes.len()].copy_from_slice(bytes);
    u64::from_ne_bytes(word)
}

impl HitWords {
    #[inline(always)]
    fn new(template: &CastHit) -> Self {
        // SAFETY: `CastHit` is `repr(C)` with its 8-byte `label` at offset 8 (asserted next
        // to it), so the read is in bounds and aligned; read as `MaybeUninit`, any padding
        // inside `HitKind` is only copied, never looked at.
        let label = unsafe {
            std::ptr::read(
                (template as *const CastHit).cast::<u8>().add(8).cast::<MaybeUninit<u64>>(),
            )
        };
        Self { label, material: word_with(&template.material.to_ne_bytes(), 4) }
    }

    /// `*hit` = the template with `range_m` and `incidence_cos`.
    #[inline(always)]
    fn write(&self, hit: &mut CastHit, range_m: f64, incidence_cos: f32) {
        let tail = word_with(&incidence_cos.to_ne_bytes(), 0) | self.material;
        let words = [MaybeUninit::new(range_m.to_bits()), self.label, MaybeUninit::new(tail)];
        // SAFETY: `CastHit` is `repr(C)`, 24 bytes, align 8, with `range_m` at offset 0,
        // `label` at 8, `incidence_cos` at 16 and `material` at 20, then two padding bytes
        // (asserted next to it). The words hold exactly those fields' bytes in native order,
        // the label's copied from a valid hit, so `*hit` is a valid `CastHit` afterwards.
        unsafe { std::ptr::write((hit as *mut CastHit).cast::<[MaybeUninit<u64>; 3]>(), words) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scanbench_types::HitKind;

    #[test]
    fn run_lengths_match_a_beam_by_beam_count() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for len in 1..70 {
            for _ in 0..20 {
                // Runs of random lengths, owners from a small set (NO_OWNER among them).
                let mut owners = Vec::with_capacity(len);
                while owners.len() < len {
                    let owner = match next() % 4 {
                        0 => NO_OWNER,
                        k => k as u32,
                    };
                    let run = 1 + (next() % 20) as usize;
                    owners.extend(std::iter::repeat_n(owner, run.min(len - owners.len())));
                }
                for start in 0..len {
                    let owner = owners[start];
                    let expected = owners[start..].iter().take_while(|&&o| o == owner).count();
                    assert_eq!(run_len(&owners[start..], owner), expected, "{owners:?} @ {start}");
                }
            }
        }
        let chunk = [3, 3, 7, 3, NO_OWNER, 3, 3, 0];
        assert_eq!(differing(&chunk, 3), 0b1001_0100);
        assert_eq!(differing(&[5; CHUNK], 5), 0);
    }

    #[test]
    fn hit_words_write_the_template_with_range_and_incidence() {
        let labels = [
            HitKind::Nothing,
            HitKind::Wall,
            HitKind::Furniture,
            HitKind::LeftLeg { person: 7 },
            HitKind::RightLeg { person: u32::MAX },
            HitKind::Pallet { pallet: 3 },
            HitKind::Object { object: 0x1234_5678 },
        ];
        for (k, label) in labels.into_iter().enumerate() {
            for material in [0, 1, 0x00ff, 0xff00, u16::MAX] {
                let template = CastHit { range_m: 1.5, label, incidence_cos: 0.25, material };
                let words = HitWords::new(&template);
                for (range_m, incidence_cos) in [(2.0, 0.5), (f64::INFINITY, 0.0), (-0.0, 1.0)] {
                    let mut hit = CastHit::NONE;
                    words.write(&mut hit, range_m, incidence_cos);
                    let expected = CastHit { range_m, incidence_cos, ..template };
                    assert_eq!(hit, expected, "label {k}, material {material}");
                    assert_eq!(hit.range_m.to_bits(), range_m.to_bits());
                }
            }
        }
    }
}
