//! The fast whole-scan caster: a polar z-buffer filled primitive by primitive.
//!
//! # Design
//!
//! A per-beam query structure (rapier's BVH, parry's `Bvh`) pays a tree walk for every beam and
//! meets the same primitives again and again: about 110 µs for a 682-beam scan of the apartment.
//! A scan is a fan of rays from one point, so it is cheaper to turn the loop inside out: visit
//! each primitive once, find the few beams it spans, and keep the nearest distance per beam in a
//! z-buffer indexed by beam. With ~50 of ~200 edges visible and each touching ~15 beams, this is
//! an order of magnitude less work, and the work is regular enough to vectorise. In order of
//! effect (see `shared/REFERENCE.md`, "Casting a whole scan at once"):
//!
//! 1. **Cull once per scan** (`fast::cull`): back faces of closed CCW shapes, edge-on edges and
//!    everything beyond range; beams outside an edge's angular span are never visited, so the
//!    field of view culls too. If the sensor is inside a closed shape (winding number ≠ 0), back
//!    faces are kept, since they are then the first surfaces hit.
//! 2. **Sensor frame, fixed beam table** (`fast::beams`): per scan only the vertices are rotated;
//!    beam directions come from a per-configuration f32 table cached across scans.
//! 3. **Sign-test hit decisions** (`fast::kernel`): a beam hits an edge iff it lies in the cone of
//!    the two endpoints, decided by the signs of two cross products. Consecutive edges compute the
//!    same expression on the same bits at their shared corner, so no beam slips between them and
//!    the angular interval of an edge is only a hint.
//! 4. **Branch-free chunks** of [`CHUNK`] beams: integer lane masks only, so LLVM vectorises the
//!    kernels at the default target (checked in the generated code: `divps`/`sqrtps`; written
//!    with `bool` selects, the same loop stayed scalar). `fast::zbuffer` runs the same source
//!    compiled for AVX2 when the CPU has it: one runtime check per scan, everything below it inlined (no FMA, so bit-identical results).
//! 5. **Polynomial `atan2`** (`fast::atan`) for the interval hints, padded by 50× its error.
//! 6. **Front to back** with chunk skipping: primitives ordered (a counting sort) by a lower
//!    bound of their distance; a chunk whose beams are all nearer than that bound is skipped
//!    (exact either way: a skipped chunk could not have changed).
//! 7. **Exact ranges**: the z-buffer decides the winner in f32; its range and incidence are then
//!    recomputed in f64 from the world-frame edge vector (discs from the perpendicular offset),
//!    once per run of beams with the same winner, so reported ranges carry f64 accuracy, not
//!    f32's grazing-incidence error (tested: within 1e-13 m of the reference).
//!
//! Results follow [`ReferenceCaster`](super::reference::ReferenceCaster)'s semantics; the only
//! differences are genuine ties (two surfaces within f32 resolution of each other, or a beam
//! through a silhouette corner or tangent to a disc), where either answer is exact.
//!
//! Legs move every frame: [`FastCaster::set_discs`] replaces only the discs, and
//! [`FastCaster::set_scene`] skips the segment preprocessing when the segments are unchanged.
//! All scratch buffers are reused; a scan allocates nothing once the buffers have grown.
//!
//! ```
//! use scanbench_sim::cast::{BeamTable, Caster, fast::FastCaster};
//! use scanbench_sim::plane::{Disc, PlanarScene};
//! use scanbench_types::{HitKind, Point2, Pose2};
//! let leg = Disc { center: Point2::new(2.0, 0.0), radius_m: 0.25, label: HitKind::Wall, material: 0 };
//! let mut caster = FastCaster::new();
//! caster.set_scene(&PlanarScene { segments: vec![], discs: vec![leg] });
//! let beams = BeamTable::new(-0.1, 0.1, 3);
//! let mut hits = Vec::new();
//! caster.cast_scan(Pose2::IDENTITY, &beams, 5.0, &mut hits);
//! assert!((hits[1].range_m - 1.75).abs() < 1e-12);
//! ```

mod atan;
mod beams;
mod cull;
mod kernel;
mod zbuffer;

use super::{BeamTable, CastHit, Caster};
use crate::plane::{Disc, PlanarScene, Segment};
use beams::BeamCache;
use cull::Frame;
use scanbench_types::Pose2;
use zbuffer::ZBuffer;

/// Beams per kernel chunk.
pub const CHUNK: usize = 8;

/// Valid segments of the scene, world frame, struct of arrays.
#[derive(Debug, Clone, Default)]
struct SceneSegments {
    ax: Vec<f64>,
    ay: Vec<f64>,
    bx: Vec<f64>,
    by: Vec<f64>,
    ex: Vec<f64>,
    ey: Vec<f64>,
    inv_len: Vec<f64>,
    inv_len2: Vec<f64>,
    /// All ones for a one-sided segment (edge of a closed shape), zero for two-sided.
    one_sided: Vec<u64>,
    template: Vec<CastHit>,
}

/// Valid discs of the scene, world frame, struct of arrays.
#[derive(Debug, Clone, Default)]
struct SceneDiscs {
    cx: Vec<f64>,
    cy: Vec<f64>,
    r: Vec<f64>,
    template: Vec<CastHit>,
}

/// The fast whole-scan caster; see the [module docs](self).
#[derive(Debug, Clone, Default)]
pub struct FastCaster {
    /// The scene's segments as last given, to skip preprocessing when they do not change.
    given_segments: Vec<Segment>,
    segments: SceneSegments,
    discs: SceneDiscs,
    beams: BeamCache,
    frame: Frame,
    zbuffer: ZBuffer,
}

/// The first `n` entries of `v`, which grows to hold them but never shrinks: per-scan scratch
/// whose entries are all written before they are read. Resizing to each scan's count instead
/// refilled the entries a shorter scan had dropped (about 16 `memset` calls a scan).
#[inline(always)]
fn scratch<T: Copy>(v: &mut Vec<T>, n: usize, fill: T) -> &mut [T] {
    if v.len() < n {
        v.resize(n, fill);
    }
    &mut v[..n]
}

fn template(label: scanbench_types::HitKind, material: crate::plane::MaterialId) -> CastHit {
    CastHit { range_m: f64::INFINITY, label, material, incidence_cos: 0.0 }
}

impl FastCaster {
    /// A caster over an empty scene.
    pub fn new() -> Self {
        Self::default()
    }

    /// A caster over `scene`.
    pub fn with_scene(scene: &PlanarScene) -> Self {
        let mut caster = Self::new();
        caster.set_scene(scene);
        caster
    }

    /// Replaces the scene. Zero-length and non-finite segments and discs without a positive
    /// finite radius are dropped (they can never be hit). Cheap when only the discs changed.
    pub fn set_scene(&mut self, scene: &PlanarScene) {
        if scene.segments != self.given_segments {
            self.given_segments.clone_from(&scene.segments);
            self.load_segments();
        }
        self.set_discs(&scene.discs);
    }

    /// Replaces only the discs (legs move every frame; the segments stay).
    pub fn set_discs(&mut self, discs: &[Disc]) {
        let d = &mut self.discs;
        d.cx.clear();
        d.cy.clear();
        d.r.clear();
        d.template.clear();
        for disc in discs {
            let valid = disc.center.is_finite() && disc.radius_m > 0.0 && disc.radius_m.is_finite();
            if valid {
                d.cx.push(disc.center.x);
                d.cy.push(disc.center.y);
                d.r.push(disc.radius_m);
                d.template.push(template(disc.label, disc.material));
            }
        }
    }

    fn load_segments(&mut self) {
        let s = &mut self.segments;
        *s = SceneSegments::default();
        for seg in &self.given_segments {
            let e = seg.b - seg.a;
            let len2 = e.dot(e);
            if !(seg.a.is_finite() && seg.b.is_finite() && len2 > 0.0 && len2.is_finite()) {
                continue;
            }
            s.ax.push(seg.a.x);
            s.ay.push(seg.a.y);
            s.bx.push(seg.b.x);
            s.by.push(seg.b.y);
            s.ex.push(e.x);
            s.ey.push(e.y);
            s.inv_len.push(1.0 / len2.sqrt());
            s.inv_len2.push(1.0 / len2);
            s.one_sided.push(if seg.two_sided { 0 } else { u64::MAX });
            s.template.push(template(seg.label, seg.material));
        }
    }
}

impl Caster for FastCaster {
    fn cast_scan(
        &mut self,
        sensor_in_world: Pose2,
        beams: &BeamTable,
        max_range_m: f64,
        out: &mut Vec<CastHit>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { self.cast_avx2(sensor_in_world, beams, max_range_m, out) };
            return;
        }
        self.cast_generic(sensor_in_world, beams, max_range_m, out);
    }
}

impl FastCaster {
    /// The whole scan compiled for AVX2: the same source as [`FastCaster::cast_generic`],
    /// everything below it inlined. Without FMA contraction (Rust never contracts) every f32
    /// and f64 operation rounds as in the SSE2 build, so the results are bit-identical.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn cast_avx2(
        &mut self,
        sensor_in_world: Pose2,
        beams: &BeamTable,
        max_range_m: f64,
        out: &mut Vec<CastHit>,
    ) {
        self.cast_generic(sensor_in_world, beams, max_range_m, out);
    }

    #[inline(always)]
    fn cast_generic(
        &mut self,
        sensor_in_world: Pose2,
        beams: &BeamTable,
        max_range_m: f64,
        out: &mut Vec<CastHit>,
    ) {
        self.beams.prepare(beams);
        if sensor_in_world.is_finite() && max_range_m > 0.0 {
            // Slack so a surface at max range is not lost to f32 rounding (grazing f32 ranges
            // can be off by 1e-5 relative); the f64 final pass applies the exact limit.
            let init_m = (max_range_m as f32) * (1.0 + 1e-4);
            self.zbuffer.reset(&self.beams, init_m);
            self.frame.build(
                &self.segments,
                &self.discs,
                sensor_in_world,
                max_range_m,
                &self.beams,
            );
            zbuffer::fill(&self.beams, &self.frame, &mut self.zbuffer);
            zbuffer::resolve(
                &self.beams,
                &self.frame,
                &self.segments,
                &mut self.zbuffer,
                sensor_in_world,
                max_range_m,
                out,
            );
        } else {
            out.clear();
        }
        out.resize(beams.len(), CastHit::NONE);
    }
}
