//! Per-scan preparation: move the scene into the sensor frame, cull it, and order what is left.
//!
//! A first pass over all segments computes only rotation-invariant quantities (facing from the
//! cross product, exact squared distance) and the sensor's winding number (signed crossings of
//! the +x ray by one-sided edges). A non-zero winding number means the sensor is inside a closed
//! shape, where back faces are the first thing a beam meets; they are then kept too, so the
//! result is still the nearest crossing (as the reference). A branch-free compaction keeps the
//! in-range, front-facing (or two-sided), not edge-on segments; only those are rotated into the
//! sensor frame and get f32 kernel lanes, f64 resolve data, a lower bound on their distance and
//! chunk spans from the polynomial `atan2`. The work list is put in front-to-back order.

use super::CHUNK;
use super::atan::atan2_all;
use super::beams::{BeamCache, trunc_clamped};
use super::kernel::{DiscLanes, SegmentLanes, lane_mask};
use super::{SceneDiscs, SceneSegments, scratch};
use crate::cast::CastHit;
use scanbench_types::Pose2;
use std::f32::consts::{PI, TAU};

/// Buckets of the front-to-back counting sort.
const BUCKETS: usize = 64;

/// Shrinks distance lower bounds so f32 rounding never lifts one above an exact distance.
const DMIN_SHRINK: f32 = 1.0 - 1e-6;

/// What the final pass needs to recompute a winner's range in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Resolve {
    /// Sensor-frame `a × e`, edge vector `e` (from the world-frame vector) and `1 / |e|`.
    Segment { num: f64, ex: f64, ey: f64, inv_len: f64, template: CastHit },
    /// Sensor-frame centre, radius and `1 / radius`.
    Disc { cx: f64, cy: f64, r: f64, inv_r: f64, template: CastHit },
}

/// One primitive against a run of chunks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Work {
    /// Lower bound on the primitive's distance (chunks all nearer than this are skipped).
    pub dmin: f32,
    /// Primitive id: `< segments.len()` a segment, else disc `id - segments.len()`.
    pub id: u32,
    pub first_chunk: u32,
    pub last_chunk: u32,
    /// Distance bucket for the front-to-back order.
    pub bucket: u32,
}

/// Visible segments of one scan, struct of arrays (the `atan2` pass vectorises over them): the
/// first `kept.len()` entries of each (scratch, see [`scratch`]).
#[derive(Debug, Clone, Default)]
struct Visible {
    ax: Vec<f32>,
    ay: Vec<f32>,
    bx: Vec<f32>,
    by: Vec<f32>,
    ex: Vec<f32>,
    ey: Vec<f32>,
    num: Vec<f32>,
    dmin: Vec<f32>,
}

/// Scratch for one scan, reused from scan to scan.
#[derive(Debug, Clone, Default)]
pub(super) struct Frame {
    /// Per scene segment: `(a - p) × e` (rotation invariant, so world frame) and the squared
    /// distance from the sensor.
    cross: Vec<f64>,
    dist2: Vec<f64>,
    /// Per scene segment: 1 if it survives culling, else 0.
    keep: Vec<u64>,
    /// Indices of the segments that survive culling.
    kept: Vec<u32>,
    segs: Visible,
    /// Kernel lanes of the visible discs, the first `disc_count` entries (as in every `disc_`
    /// column: scratch sized to the scene's discs).
    pub discs: Vec<DiscLanes>,
    disc_count: usize,
    disc_x: Vec<f32>,
    disc_y: Vec<f32>,
    disc_r: Vec<f32>,
    disc_tangent: Vec<f32>,
    disc_dmin: Vec<f32>,
    disc_inside: Vec<bool>,
    disc_resolve: Vec<Resolve>,
    phi_a: Vec<f32>,
    phi_b: Vec<f32>,
    /// Per primitive: angular interval start, width, distance bound, beam spans (scratch: the
    /// first `kept.len() + disc_count` entries).
    lo: Vec<f32>,
    span: Vec<f32>,
    dmin: Vec<f32>,
    spans: Vec<[f32; 2]>,
    work: Vec<Work>,
    /// Indices into `work`, front to back (scratch: the first `work.len()` entries).
    order: Vec<u32>,
}

impl Frame {
    /// Number of visible segments (primitive ids below this are segments, the rest discs).
    pub fn segment_count(&self) -> u32 {
        self.kept.len() as u32
    }

    /// Kernel lanes of visible segment `id`.
    #[inline(always)]
    pub fn segment_lanes(&self, id: u32) -> SegmentLanes {
        let (v, i) = (&self.segs, id as usize);
        SegmentLanes {
            ax: v.ax[i],
            ay: v.ay[i],
            bx: v.bx[i],
            by: v.by[i],
            ex: v.ex[i],
            ey: v.ey[i],
            num: v.num[i],
        }
    }

    /// What the final pass needs for primitive `id` (`None` for no primitive), computed on
    /// demand: only winners need it. `sin_cos` is the sensor yaw's.
    #[inline(always)]
    pub fn resolve(&self, id: u32, segs: &SceneSegments, sin_cos: (f64, f64)) -> Option<Resolve> {
        let (s, c) = sin_cos;
        match self.kept.get(id as usize) {
            Some(&i) => {
                let i = i as usize;
                let (ex, ey) = (c * segs.ex[i] + s * segs.ey[i], c * segs.ey[i] - s * segs.ex[i]);
                Some(Resolve::Segment {
                    num: self.cross[i],
                    ex,
                    ey,
                    inv_len: segs.inv_len[i],
                    template: segs.template[i],
                })
            }
            None => {
                let discs = &self.disc_resolve[..self.disc_count];
                discs.get(id as usize - self.kept.len()).copied()
            }
        }
    }

    /// The work list, nearest first.
    pub fn work(&self) -> impl Iterator<Item = Work> + '_ {
        self.order[..self.work.len()].iter().map(|&i| self.work[i as usize])
    }

    /// Prepares everything for one scan from `sensor_in_world` (finite) up to `max_range_m`
    /// (positive, possibly infinite).
    #[inline(always)]
    pub fn build(
        &mut self,
        segs: &SceneSegments,
        discs: &SceneDiscs,
        sensor_in_world: Pose2,
        max_range_m: f64,
        beams: &BeamCache,
    ) {
        if self.measure_segments(segs, sensor_in_world, max_range_m) {
            // Inside a closed shape: back faces are the first surfaces after all.
            self.keep_segments(segs, max_range_m, true);
        }
        self.visible_segments(segs, sensor_in_world);
        self.cull_discs(discs, sensor_in_world, max_range_m);
        self.schedule(beams);
    }

    /// Facing and distance of every segment (no rotation needed: both are invariant), the
    /// segments to keep if the sensor is outside every closed shape, and whether it is inside
    /// one after all (non-zero winding number: signed crossings of the world +x ray from the
    /// sensor, half-open in y so a shared corner counts once). Masks only: vectorises.
    #[inline(always)]
    fn measure_segments(&mut self, segs: &SceneSegments, pose: Pose2, max_range_m: f64) -> bool {
        let n = segs.ax.len();
        let (px, py) = (pose.x_m, pose.y_m);
        // Resized, not cleared: every entry is overwritten below.
        self.cross.resize(n, 0.0);
        self.dist2.resize(n, 0.0);
        let (cross, dist2) = (&mut self.cross[..n], &mut self.dist2[..n]);
        let (ax, ay, by) = (&segs.ax[..n], &segs.ay[..n], &segs.by[..n]);
        let (ex, ey, inv_len2, one_sided) =
            (&segs.ex[..n], &segs.ey[..n], &segs.inv_len2[..n], &segs.one_sided[..n]);
        let mut winding = 0i64;
        for i in 0..n {
            let (dax, day, dby) = (ax[i] - px, ay[i] - py, by[i] - py);
            let c = dax * ey[i] - day * ex[i];
            let u = -(dax * ex[i] + day * ey[i]) * inv_len2[i];
            let u = if u > 0.0 { u } else { 0.0 };
            let u = if u < 1.0 { u } else { 1.0 };
            let (qx, qy) = (dax + u * ex[i], day + u * ey[i]);
            cross[i] = c;
            dist2[i] = qx * qx + qy * qy;
            let up =
                lane_mask(day <= 0.0) & lane_mask(dby > 0.0) & lane_mask(c > 0.0) & one_sided[i];
            let down =
                lane_mask(dby <= 0.0) & lane_mask(day > 0.0) & lane_mask(c < 0.0) & one_sided[i];
            winding += (down as i64) - (up as i64);
        }
        self.keep_segments(segs, max_range_m, false);
        winding != 0
    }

    /// Keeps segments within range, not edge-on, and front-facing (two-sided ones either way;
    /// back faces too when the sensor is inside a closed shape). Branch-free compaction.
    #[inline(always)]
    fn keep_segments(&mut self, segs: &SceneSegments, max_range_m: f64, inside: bool) {
        let n = self.cross.len();
        let max_range2 = max_range_m * max_range_m;
        let (cross, dist2, one_sided) = (&self.cross[..n], &self.dist2[..n], &segs.one_sided[..n]);
        let inside = if inside { 0 } else { u64::MAX };
        // The decisions in a pass of their own (lane masks: it vectorises), then the
        // compaction, which is serial in its count.
        self.keep.resize(n, 0);
        let keep = &mut self.keep[..n];
        for i in 0..n {
            let c = cross[i];
            // Back faces only count for two-sided segments or from inside a closed shape.
            let back_ok = lane_mask((one_sided[i] & inside) == 0);
            let facing = lane_mask(c < 0.0) | (lane_mask(c > 0.0) & back_ok);
            keep[i] = facing & lane_mask(dist2[i] <= max_range2) & 1;
        }
        // Resized, not cleared: entry k is written before it is read.
        self.kept.resize(n + 1, 0);
        let kept = &mut self.kept[..n + 1];
        let mut k = 0;
        for (i, &keep) in keep.iter().enumerate() {
            kept[k] = i as u32;
            k += keep as usize;
        }
        self.kept.truncate(k);
    }

    /// Sensor-frame lanes and distance bounds of the kept segments.
    #[inline(always)]
    fn visible_segments(&mut self, segs: &SceneSegments, pose: Pose2) {
        let (s, c) = pose.yaw_rad.sin_cos();
        let (px, py) = (pose.x_m, pose.y_m);
        let rotate = move |x: f64, y: f64| (c * x + s * y, c * y - s * x);
        let v = &mut self.segs;
        let n = self.kept.len();
        let (ax, ay) = (scratch(&mut v.ax, n, 0.0), scratch(&mut v.ay, n, 0.0));
        let (bx, by) = (scratch(&mut v.bx, n, 0.0), scratch(&mut v.by, n, 0.0));
        let (ex, ey) = (scratch(&mut v.ex, n, 0.0), scratch(&mut v.ey, n, 0.0));
        let (num, dmin) = (scratch(&mut v.num, n, 0.0), scratch(&mut v.dmin, n, 0.0));
        let ends = ax.iter_mut().zip(ay).zip(bx.iter_mut().zip(by));
        let edge = ex.iter_mut().zip(ey).zip(num.iter_mut().zip(dmin));
        for (&i, (((ax, ay), (bx, by)), ((ex, ey), (num, dmin)))) in
            self.kept.iter().zip(ends.zip(edge))
        {
            let i = i as usize;
            let mut a = rotate(segs.ax[i] - px, segs.ay[i] - py);
            let mut b = rotate(segs.bx[i] - px, segs.by[i] - py);
            let e = rotate(segs.ex[i], segs.ey[i]);
            let cross = self.cross[i];
            // Orient so that b is counter-clockwise of a (the kernel's cone test).
            if cross < 0.0 {
                std::mem::swap(&mut a, &mut b);
            }
            (*ax, *ay, *bx, *by) = (a.0 as f32, a.1 as f32, b.0 as f32, b.1 as f32);
            (*ex, *ey, *num) = (e.0 as f32, e.1 as f32, cross as f32);
            *dmin = self.dist2[i].sqrt() as f32 * DMIN_SHRINK;
        }
    }

    /// The visible discs' f32 columns (the `atan2` and distance inputs of [`Frame::schedule`]).
    #[inline(always)]
    fn disc_columns(&mut self) -> [&mut Vec<f32>; 5] {
        [
            &mut self.disc_x,
            &mut self.disc_y,
            &mut self.disc_r,
            &mut self.disc_tangent,
            &mut self.disc_dmin,
        ]
    }

    /// Sensor-frame lanes, distance bounds and resolve data of the discs within range. Written
    /// in place and compacted (a culled disc's slot is overwritten by the next kept one)
    /// rather than pushed onto eight vectors: with 8 discs, 1 k fewer instructions a scan.
    #[inline(always)]
    fn cull_discs(&mut self, discs: &SceneDiscs, pose: Pose2, max_range_m: f64) {
        let n = discs.cx.len().min(discs.cy.len()).min(discs.r.len()).min(discs.template.len());
        let lanes = DiscLanes { cx: 0.0, cy: 0.0, r2: 0.0 };
        let resolve =
            Resolve::Disc { cx: 0.0, cy: 0.0, r: 0.0, inv_r: 0.0, template: CastHit::NONE };
        // Scratch sized to the scene's discs (see `scratch`); the first `k` are kept.
        scratch(&mut self.discs, n, lanes);
        scratch(&mut self.disc_inside, n, false);
        scratch(&mut self.disc_resolve, n, resolve);
        for v in self.disc_columns() {
            scratch(v, n, 0.0);
        }
        let (s, c) = pose.yaw_rad.sin_cos();
        let mut k = 0;
        for i in 0..n {
            let (dx, dy) = (discs.cx[i] - pose.x_m, discs.cy[i] - pose.y_m);
            let (cx, cy) = (c * dx + s * dy, c * dy - s * dx);
            let r = discs.r[i];
            let dist2 = cx * cx + cy * cy;
            let dist = dist2.sqrt();
            let dmin = dist - r;
            self.discs[k] = DiscLanes { cx: cx as f32, cy: cy as f32, r2: (r * r) as f32 };
            self.disc_x[k] = cx as f32;
            self.disc_y[k] = cy as f32;
            self.disc_r[k] = r as f32;
            self.disc_tangent[k] = (dist2 - r * r).max(0.0).sqrt() as f32;
            self.disc_dmin[k] = dmin.max(0.0) as f32 * DMIN_SHRINK;
            self.disc_inside[k] = dmin <= 0.0;
            self.disc_resolve[k] =
                Resolve::Disc { cx, cy, r, inv_r: 1.0 / r, template: discs.template[i] };
            // Kept unless beyond range (or NaN).
            k += usize::from(dmin <= max_range_m);
        }
        self.disc_count = k;
    }

    /// Beam spans from the polynomial `atan2`, then the work list in front-to-back order.
    #[inline(always)]
    fn schedule(&mut self, beams: &BeamCache) {
        // Angular interval of every primitive: segments from their endpoints (b is
        // counter-clockwise of a), discs from the centre ± the half-angle they subtend.
        // Every array is scratch (see `scratch`): its entries are all overwritten, and there
        // is no capacity check or memset per scan.
        let (ns, nd) = (self.kept.len(), self.disc_count);
        let m = ns + nd;
        let (lo, span) = (scratch(&mut self.lo, m, 0.0), scratch(&mut self.span, m, 0.0));
        let (lo_s, lo_d) = lo.split_at_mut(ns);
        let (span_s, span_d) = span.split_at_mut(ns);
        let v = &self.segs;
        let phi_a = atan2_all(&v.ay[..ns], &v.ax[..ns], &mut self.phi_a);
        let phi_b = atan2_all(&v.by[..ns], &v.bx[..ns], &mut self.phi_b);
        for (((lo, span), &a), &b) in lo_s.iter_mut().zip(span_s).zip(phi_a).zip(phi_b) {
            *lo = a;
            *span = if b < a { b - a + TAU } else { b - a };
        }
        let phi_a = atan2_all(&self.disc_y[..nd], &self.disc_x[..nd], &mut self.phi_a);
        let phi_b = atan2_all(&self.disc_r[..nd], &self.disc_tangent[..nd], &mut self.phi_b);
        let halves = phi_a.iter().zip(phi_b).zip(&self.disc_inside[..nd]);
        for ((lo, span), ((&centre, &half), &inside)) in lo_d.iter_mut().zip(span_d).zip(halves) {
            (*lo, *span) = if inside { (-PI, TAU) } else { (centre - half, 2.0 * half) };
        }
        let dmin = scratch(&mut self.dmin, m, 0.0);
        let (dmin_s, dmin_d) = dmin.split_at_mut(ns);
        dmin_s.copy_from_slice(&self.segs.dmin[..ns]);
        dmin_d.copy_from_slice(&self.disc_dmin[..nd]);
        let (lo, span, dmin) = (&self.lo[..m], &self.span[..m], &self.dmin[..m]);
        let spans = beams.beam_spans(lo, span, &mut self.spans);
        let far = dmin.iter().fold(0.0f32, |m, &d| if d > m { d } else { m });
        let scale = if far > 0.0 && far.is_finite() { BUCKETS as f32 / far } else { 0.0 };
        self.work.clear();
        let work = &mut self.work;
        for (id, (&interval, &dmin)) in self.spans[..m].iter().zip(dmin).enumerate() {
            let bucket = trunc_clamped(dmin * scale, (BUCKETS - 1) as f32) as u32;
            spans.ranges(interval, |first, last| {
                let (first_chunk, last_chunk) =
                    (first as u32 / CHUNK as u32, last as u32 / CHUNK as u32);
                work.push(Work { dmin, id: id as u32, first_chunk, last_chunk, bucket });
            });
        }
        self.sort_work();
    }

    /// Orders the work list by distance bound: a counting sort on [`BUCKETS`] buckets up to
    /// the farthest bound (scene order inside a bucket). Exactness never depends on the order,
    /// only how many chunks are skipped.
    #[inline(always)]
    fn sort_work(&mut self) {
        // The two halves of the list count and place their items with separate counters, so
        // consecutive items of one bucket (common: a wall's segments) do not wait on each
        // other's counter through memory; the second half's items of a bucket go after the
        // first half's, so the order is the same as with one set of counters.
        let n = self.work.len();
        let h = n / 2;
        let (first, second) = self.work.split_at(h);
        let mut start = [[0u32; BUCKETS]; 2];
        for (a, b) in first.iter().zip(second) {
            start[0][a.bucket as usize] += 1;
            start[1][b.bucket as usize] += 1;
        }
        // An odd list's last item is the second half's extra one.
        if let Some(last) = second.get(h) {
            start[1][last.bucket as usize] += 1;
        }
        let mut total = 0;
        let [s0, s1] = &mut start;
        for (c0, c1) in s0.iter_mut().zip(s1.iter_mut()) {
            let counts = (*c0, *c1);
            (*c0, *c1) = (total, total + counts.0);
            total += counts.0 + counts.1;
        }
        scratch(&mut self.order, n, 0);
        for (i, (a, b)) in first.iter().zip(second).enumerate() {
            let slot = &mut start[0][a.bucket as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
            let slot = &mut start[1][b.bucket as usize];
            self.order[*slot as usize] = (h + i) as u32;
            *slot += 1;
        }
        if let Some(last) = second.get(h) {
            self.order[start[1][last.bucket as usize] as usize] = (2 * h) as u32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_order_is_a_stable_sort_by_bucket() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for len in 0..40 {
            // Mostly four buckets, so most hold several items; every third length uses all.
            let buckets = if len % 3 == 0 { BUCKETS as u64 } else { 4 };
            let work = (0..len)
                .map(|i| {
                    let bucket = (next() % buckets) as u32;
                    Work { dmin: 0.0, id: i, first_chunk: 0, last_chunk: 0, bucket }
                })
                .collect();
            let mut frame = Frame { work, ..Frame::default() };
            frame.sort_work();
            let mut expected: Vec<u32> = (0..len).collect();
            expected.sort_by_key(|&i| frame.work[i as usize].bucket);
            assert_eq!(frame.order, expected, "{len} items");
        }
    }
}
