//! [`Lidar`]: one configured sensor turning exact casts into noisy scans plus truth.

use super::rng::NoiseRng;
use super::ziggurat::{normal_after_first, normal_first_step};
use super::{LidarConfig, LidarError, RangeSigma};
use crate::cast::{BeamTable, CastHit, Caster};
use crate::scene::Material;
use rand::Rng;
use scanbench_types::{BeamTruth, HitKind, LaserScan, Pose2, ScanTruth};
use std::f64::consts::TAU;

/// What the noise model needs of a material, precomputed.
#[derive(Debug, Clone, Copy)]
struct Response {
    reflectivity: f64,
    /// The part of the dropout pass gathered per beam.
    surface: Surface,
    /// The grazing exponent when it is a small integer (the fast path), else `None`.
    exponent_int: Option<i32>,
    exponent: f64,
}

/// A material's dropout terms, gathered per beam in one 32-byte copy: base and grazing
/// probabilities, the grazing exponent as the bits [`powi_unrolled`] reads (0 when it is not
/// a small integer), and the dark-range coefficient `dark_range_gain · (1 - reflectivity)`
/// (0 without dropouts).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(32))]
struct Surface {
    base: f64,
    grazing: f64,
    exponent_bits: u64,
    dark: f64,
}

impl Surface {
    /// `scale` times the material's dropout probability at incidence `cos`, for an integer
    /// exponent below `2^STEPS` (the generic pass, and the AVX2 pass's last beams).
    #[inline(always)]
    fn probability<const STEPS: u32>(&self, scale: f64, cos: f64) -> f64 {
        let x = 1.0 - cos.clamp(0.0, 1.0);
        let g = self.grazing * powi_unrolled::<STEPS>(x, self.exponent_bits);
        scale * (self.base + g).clamp(0.0, 1.0)
    }
}

impl Response {
    fn of(m: &Material, dark_range_gain: f64) -> Self {
        let k = m.dropout_grazing_exponent;
        let exponent_int = (k.fract() == 0.0 && (0.0..=16.0).contains(&k)).then_some(k as i32);
        Self {
            reflectivity: m.reflectivity,
            surface: Surface {
                base: m.dropout_base,
                grazing: m.dropout_grazing,
                exponent_bits: exponent_int.unwrap_or(0) as u64,
                dark: dark_range_gain * (1.0 - m.reflectivity),
            },
            exponent_int,
            exponent: k,
        }
    }

    /// Same value as [`Material::dropout_probability`] (bit for bit: [`powi_unrolled`] has
    /// `f64::powi`'s products).
    #[inline]
    fn dropout(&self, incidence_cos: f64) -> f64 {
        let x = 1.0 - incidence_cos.clamp(0.0, 1.0);
        let sf = &self.surface;
        let g = match self.exponent_int {
            Some(_) => powi_unrolled::<5>(x, sf.exponent_bits),
            None => x.powf(self.exponent),
        };
        (sf.base + sf.grazing * g).clamp(0.0, 1.0)
    }
}

/// `x^k` for `k < 2^STEPS` with the bits of `f64::powi` (compiler-rt's `__powidf2`
/// square-and-multiply loop), without the call and without the loop's branches: the same
/// products in the same order, and a product with `1.0` (exact, whatever `r` is) where the
/// loop skips one. The squarings past `k`'s top bit never reach `r`. The choice between `x`
/// and `1.0` tests `k`'s bit moved into the sign, so in the AVX2 build it is one shift and one
/// `vblendvpd` (which reads only the sign); a mask made from the bit took six instructions.
#[inline(always)]
fn powi_unrolled<const STEPS: u32>(x: f64, k: u64) -> f64 {
    let (mut r, mut x) = (1.0f64, x);
    for bit in 0..STEPS {
        let take = ((k << (63 - bit)) as i64) < 0;
        r *= if take { x } else { 1.0 };
        x *= x;
    }
    r
}

/// Per-beam scratch of [`Lidar::measure_with`], reused from scan to scan.
#[derive(Debug, Clone, Default)]
pub struct NoiseScratch {
    /// Exact range per beam (`+inf` for no hit), then the range after mixing.
    range: Vec<f64>,
    /// The reading before quantisation and limits.
    reading: Vec<f64>,
    /// Mixed pixels: the neighbour's range where the beam sits on a depth edge, else NaN.
    other: Vec<f64>,
    /// Dropouts: the material's part of the probability, and the whole probability at the
    /// exact range times 2^53 (see [`below`]).
    p_surface: Vec<f64>,
    p_drop: Vec<f64>,
    /// The surface's dark-range coefficient, for the draw loop to redo the probability where
    /// it mixes.
    dark: Vec<f64>,
    /// Range noise: σ at the exact range.
    sigma: Vec<f64>,
    /// The surface's incidence and material terms, gathered per beam for the generic dropout
    /// pass (the AVX2 passes load them from the hits and the response table).
    cos: Vec<f64>,
    surface: Vec<Surface>,
}

/// Reusable output buffers for [`Lidar::scan_into`] (no allocation per scan once warm).
#[derive(Debug, Clone, Default)]
pub struct ScanBuffers {
    /// Exact hits of the last scan, one per beam.
    pub hits: Vec<CastHit>,
    /// The last scan.
    pub scan: Option<LaserScan>,
    /// Its truth.
    pub truth: ScanTruth,
    /// Scratch of the noise model.
    pub noise: NoiseScratch,
}

/// A validated sensor with its beam table and the scene's materials.
#[derive(Debug, Clone)]
pub struct Lidar {
    cfg: LidarConfig,
    beams: BeamTable,
    /// One per material, then [`Material::neutral`]'s for every id beyond them.
    responses: Vec<Response>,
    /// Whether every grazing exponent is a small integer (the dropout pass has no branch).
    integer_exponents: bool,
    /// With integer exponents, the bit length of the largest: the squarings
    /// [`powi_unrolled`] needs.
    exponent_steps: u32,
}

impl Lidar {
    /// Validates `cfg` and builds its beam table. Until [`Lidar::with_materials`], every
    /// material behaves like [`Material::neutral`].
    pub fn new(cfg: LidarConfig) -> Result<Self, LidarError> {
        cfg.validate()?;
        let beams = BeamTable::new(cfg.angle_min_rad, cfg.angle_increment_rad, cfg.beams);
        Ok(Self { cfg, beams, responses: Vec::new(), integer_exponents: true, exponent_steps: 0 }
            .with_materials(&[]))
    }

    /// Uses `materials` (indexed by [`crate::plane::MaterialId`], e.g. `world.materials()`);
    /// ids beyond the table behave like [`Material::neutral`].
    pub fn with_materials(mut self, materials: &[Material]) -> Self {
        let gain = self.cfg.noise.dropout.map_or(0.0, |d| d.dark_range_gain);
        self.responses = materials.iter().map(|m| Response::of(m, gain)).collect();
        self.responses.push(Response::of(&Material::neutral("neutral"), gain));
        self.integer_exponents = self.responses.iter().all(|r| r.exponent_int.is_some());
        let largest = self.responses.iter().map(|r| r.surface.exponent_bits).max().unwrap_or(0);
        self.exponent_steps = u64::BITS - largest.leading_zeros();
        self
    }

    /// The configuration.
    pub fn config(&self) -> &LidarConfig {
        &self.cfg
    }

    /// Beam directions in the sensor frame.
    pub fn beam_table(&self) -> &BeamTable {
        &self.beams
    }

    /// A scan with every header field filled and no ranges.
    pub fn empty_scan(&self, stamp_s: f64) -> LaserScan {
        let c = &self.cfg;
        LaserScan {
            stamp_s,
            frame_id: c.frame_id.clone(),
            angle_min: c.angle_min_rad as f32,
            angle_max: c.angle_max_rad() as f32,
            angle_increment: c.angle_increment_rad as f32,
            // One revolution takes 1 / rate; a beam step is angle_increment of it.
            time_increment: (c.angle_increment_rad / (TAU * c.rate_hz)) as f32,
            scan_time: (1.0 / c.rate_hz) as f32,
            range_min: c.range_min_m as f32,
            range_max: c.range_max_m as f32,
            ranges: Vec::with_capacity(c.beams),
            intensities: Vec::new(),
        }
    }

    /// Casts one scan from `sensor_in_world` through `caster` (which must hold the geometry at
    /// this sensor's `height_m`) and applies the noise model with `rng`. The same caster state,
    /// pose, stamp and rng state give a bit-identical result. A non-finite pose gives a scan of
    /// `NaN` (invalid) readings whose truth is "nothing"; the caster is not called.
    pub fn scan<C: Caster + ?Sized, R: Rng + ?Sized>(
        &self,
        caster: &mut C,
        sensor_in_world: Pose2,
        stamp_s: f64,
        rng: &mut R,
    ) -> (LaserScan, ScanTruth) {
        let mut buf = ScanBuffers::default();
        self.scan_into(caster, sensor_in_world, stamp_s, rng, &mut buf);
        (buf.scan.take().unwrap_or_else(|| self.empty_scan(stamp_s)), buf.truth)
    }

    /// [`Lidar::scan`] into reusable buffers.
    pub fn scan_into<C: Caster + ?Sized, R: Rng + ?Sized>(
        &self,
        caster: &mut C,
        sensor_in_world: Pose2,
        stamp_s: f64,
        rng: &mut R,
        buf: &mut ScanBuffers,
    ) {
        let n = self.cfg.beams;
        if sensor_in_world.is_finite() {
            caster.cast_scan(sensor_in_world, &self.beams, self.cfg.range_max_m, &mut buf.hits);
            buf.hits.resize(n, CastHit::NONE);
        } else {
            buf.hits.clear();
            buf.hits.resize(n, CastHit::NONE);
        }
        let scan = buf.scan.get_or_insert_with(|| self.empty_scan(stamp_s));
        scan.stamp_s = stamp_s;
        if scan.frame_id != self.cfg.frame_id {
            *scan = self.empty_scan(stamp_s);
        }
        // The truth is written by the noise model's first pass over the hits.
        let (hits, noise, truth) = (&buf.hits, &mut buf.noise, &mut buf.truth.beams);
        self.measure_impl::<_, true>(
            hits,
            rng,
            noise,
            &mut scan.ranges,
            &mut scan.intensities,
            truth,
        );
        if !sensor_in_world.is_finite() {
            scan.ranges.iter_mut().for_each(|r| *r = f32::NAN);
        }
    }

    /// The noise model alone: exact `hits` to measured `ranges` (and `intensities` when the
    /// sensor has them), in beam order. See [`super::noise`] for the terms and their order.
    /// When a random term is on, one `u64` is drawn from `rng` to seed the scan's own noise
    /// stream (xoshiro256++, seeded by SplitMix64); with none on, `rng` is not touched.
    pub fn measure<R: Rng + ?Sized>(
        &self,
        hits: &[CastHit],
        rng: &mut R,
        ranges: &mut Vec<f32>,
        intensities: &mut Vec<f32>,
    ) {
        self.measure_with(hits, rng, &mut NoiseScratch::default(), ranges, intensities);
    }

    /// [`Lidar::measure`] with reusable scratch (no allocation once warm).
    ///
    /// Only the draws are sequential, so the model runs in passes: what does not depend on
    /// them (exact ranges, depth edges, each beam's dropout probability and σ at its exact
    /// range) in loops over arrays, then one loop that makes the draws in beam order, then
    /// quantisation, limits and intensities over arrays again. Each beam makes the same draws
    /// in the same order as the one-beam-at-a-time model of [`super::noise`]: mixing (one draw
    /// on a depth edge, a second when it mixes), dropout (one, a second for `NaN` when
    /// `nan_fraction > 0`), Gaussian noise (when the reading survived). The draw loop runs at
    /// about 3.5 instructions a cycle (about 69 a beam, about 24 of them the two draws); it has
    /// no call on its common path and inlines the first step of `rand_distr`'s ziggurat.
    /// Generating the stream ahead, even four lanes at a time in AVX2, did not make it faster
    /// (`results/perf/raycast.md`, sessions 13 and 21).
    ///
    /// The array passes are compiled for AVX2 where the CPU has it (no FMA: every operation
    /// rounds as in the SSE2 build, so the bits are the same); with dropouts on and integer
    /// grazing exponents the first ones are written with AVX2 intrinsics (`scan/fused.rs`).
    /// The draw loop is not compiled for AVX2: there LLVM packs the generator's four state
    /// words into one vector register and unpacks them for every draw (compiled so, the model
    /// took 1.9× as long with every term off and about 1.1× with every term on).
    pub fn measure_with<R: Rng + ?Sized>(
        &self,
        hits: &[CastHit],
        rng: &mut R,
        scratch: &mut NoiseScratch,
        ranges: &mut Vec<f32>,
        intensities: &mut Vec<f32>,
    ) {
        self.measure_impl::<_, false>(hits, rng, scratch, ranges, intensities, &mut Vec::new());
    }

    /// [`Lidar::measure_with`], and with `TRUTH` each beam's exact truth written to `truth`
    /// in the same pass over the hits that reads their ranges.
    fn measure_impl<R: Rng + ?Sized, const TRUTH: bool>(
        &self,
        hits: &[CastHit],
        rng: &mut R,
        scratch: &mut NoiseScratch,
        ranges: &mut Vec<f32>,
        intensities: &mut Vec<f32>,
        truth: &mut Vec<BeamTruth>,
    ) {
        let seed = if self.cfg.noise.is_random() { rng.next_u64() } else { 0 };
        let n = hits.len();
        // Every pass writes each element it reads later: no need to clear.
        let s = scratch;
        for v in [
            &mut s.range,
            &mut s.reading,
            &mut s.other,
            &mut s.p_surface,
            &mut s.p_drop,
            &mut s.dark,
            &mut s.sigma,
        ] {
            v.resize(n, 0.0);
        }
        if TRUTH {
            const NOTHING: BeamTruth = BeamTruth { range_m: f32::INFINITY, hit: HitKind::Nothing };
            truth.resize(n, NOTHING);
        }
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the CPU supports AVX2, checked just above.
            unsafe { self.surfaces_avx2::<TRUTH>(hits, s, truth) };
        } else {
            self.surfaces::<TRUTH>(hits, s, truth);
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.surfaces::<TRUTH>(hits, s, truth);
        self.draws(seed, s);
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: as above.
            unsafe { self.readings_avx2(hits, s, ranges, intensities) };
            return;
        }
        self.readings(hits, s, ranges, intensities);
    }

    /// [`Lidar::surfaces`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn surfaces_avx2<const TRUTH: bool>(
        &self,
        hits: &[CastHit],
        s: &mut NoiseScratch,
        truth: &mut [BeamTruth],
    ) {
        if self.cfg.noise.dropout.is_some() && self.integer_exponents {
            self.surfaces_fused::<TRUTH>(hits, s, truth);
        } else {
            self.surfaces::<TRUTH>(hits, s, truth);
        }
    }

    /// [`Lidar::readings`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn readings_avx2(
        &self,
        hits: &[CastHit],
        s: &NoiseScratch,
        ranges: &mut Vec<f32>,
        intensities: &mut Vec<f32>,
    ) {
        self.readings(hits, s, ranges, intensities);
    }

    /// The first array passes: exact ranges (and with `TRUTH` each beam's truth, `truth`
    /// already sized to `hits`), depth edges, each surface's dropout probability and σ
    /// (scratch already sized to `hits`).
    #[inline(always)]
    fn surfaces<const TRUTH: bool>(
        &self,
        hits: &[CastHit],
        s: &mut NoiseScratch,
        truth: &mut [BeamTruth],
    ) {
        let noise = &self.cfg.noise;
        let n = hits.len();
        let range = &mut s.range[..n];
        let truth: &mut [BeamTruth] = if TRUTH { &mut truth[..n] } else { &mut [] };
        // The exact range of hit `i` ("nothing" reads +inf whatever the caster wrote), and its
        // truth.
        let mut exact = |i: usize, h: &CastHit| {
            let r = exact_range(h);
            if TRUTH {
                truth[i] = BeamTruth { range_m: r as f32, hit: h.label };
            }
            r
        };
        if noise.dropout.is_some() {
            // One pass over the hits: the range, and each beam's incidence and material terms
            // gathered, so that the dropout passes below have no lookup (they vectorise).
            s.cos.resize(n, 0.0);
            s.surface.resize(n, Surface::default());
            let (cos, surface) = (&mut s.cos[..n], &mut s.surface[..n]);
            let each = range.iter_mut().zip(cos).zip(surface).zip(hits).enumerate();
            for (i, (((r, c), sf), h)) in each {
                *r = exact(i, h);
                *c = h.incidence_cos as f64;
                *sf = self.response(h.material).surface;
            }
        } else {
            for (i, (r, h)) in range.iter_mut().zip(hits).enumerate() {
                *r = exact(i, h);
            }
        }
        self.depth_edges(s, n);
        let range = &s.range[..n];
        if let Some(d) = &noise.dropout {
            let p_surface = &mut s.p_surface[..n];
            let (cos, surface) = (&s.cos[..n], &s.surface[..n]);
            if self.integer_exponents {
                // As many squarings as the largest exponent needs (at most 5).
                macro_rules! pass {
                    ($steps:literal) => {
                        for ((p, &c), sf) in p_surface.iter_mut().zip(cos).zip(surface) {
                            *p = sf.probability::<$steps>(d.scale, c);
                        }
                    };
                }
                match self.exponent_steps {
                    0 => pass!(0),
                    1 => pass!(1),
                    2 => pass!(2),
                    3 => pass!(3),
                    4 => pass!(4),
                    _ => pass!(5),
                }
            } else {
                for ((p, &c), h) in p_surface.iter_mut().zip(cos).zip(hits) {
                    *p = d.scale * self.response(h.material).dropout(c);
                }
            }
            // The whole probability at the exact range (the draw loop redoes it for a beam it
            // mixes).
            let inv_rmax2 = self.inv_rmax2();
            let parts = p_surface.iter().zip(surface).zip(range);
            let out = s.p_drop[..n].iter_mut().zip(&mut s.dark[..n]);
            for ((p, dk), ((&ps, sf), &r)) in out.zip(parts) {
                *p = drop_threshold(ps, sf.dark, r, inv_rmax2);
                *dk = sf.dark;
            }
        }
        if let Some(sigma) = &noise.range_sigma {
            for (sg, &r) in s.sigma[..n].iter_mut().zip(range) {
                *sg = sigma.sigma_m(r);
            }
        }
    }

    /// Depth edges: the neighbour with the larger finite jump (the left one on a tie), from the
    /// exact ranges.
    #[inline(always)]
    fn depth_edges(&self, s: &mut NoiseScratch, n: usize) {
        let noise = &self.cfg.noise;
        let range = &s.range[..n];
        if let Some(mp) = &noise.mixed_pixel {
            let other = &mut s.other[..n];
            let edge = |left: f64, r: f64, right: f64| {
                let jump = |o: f64| if o.is_finite() { (o - r).abs() } else { 0.0 };
                let (jl, jr) = (jump(left), jump(right));
                let (o, j) = if jl >= jr { (left, jl) } else { (right, jr) };
                if r.is_finite() & (j > mp.min_jump_m) { o } else { f64::NAN }
            };
            // The first and last beams have "no return" beyond them; the loop over the others
            // has no edge cases (vectorises).
            if n >= 2 {
                let inner = other[1..n - 1].iter_mut().zip(&range[..n - 2]);
                for ((o, &left), (&r, &right)) in inner.zip(range[1..].iter().zip(&range[2..])) {
                    *o = edge(left, r, right);
                }
                other[n - 1] = edge(range[n - 2], range[n - 1], f64::INFINITY);
            }
            if n >= 1 {
                let right = range.get(1).copied().unwrap_or(f64::INFINITY);
                other[0] = edge(f64::INFINITY, range[0], right);
            }
        }
    }

    /// 1 / range_max², as the dropout probability uses it.
    #[inline(always)]
    fn inv_rmax2(&self) -> f64 {
        1.0 / (self.cfg.range_max_m * self.cfg.range_max_m)
    }

    /// The draws, in beam order: mixes `range` where it mixes and writes each `reading` before
    /// quantisation and limits. One loop per combination of terms, so no loop tests a term
    /// that is off.
    fn draws(&self, seed: u64, s: &mut NoiseScratch) {
        let noise = &self.cfg.noise;
        match (noise.mixed_pixel.is_some(), noise.dropout.is_some(), noise.range_sigma.is_some()) {
            (false, false, false) => self.draw_loop::<false, false, false>(seed, s),
            (false, false, true) => self.draw_loop::<false, false, true>(seed, s),
            (false, true, false) => self.draw_loop::<false, true, false>(seed, s),
            (false, true, true) => self.draw_loop::<false, true, true>(seed, s),
            (true, false, false) => self.draw_loop::<true, false, false>(seed, s),
            (true, false, true) => self.draw_loop::<true, false, true>(seed, s),
            (true, true, false) => self.draw_loop::<true, true, false>(seed, s),
            (true, true, true) => self.draw_loop::<true, true, true>(seed, s),
        }
    }

    /// [`Lidar::draws`] with mixed pixels, dropouts and range noise on or off (`MIX`, `DROP`,
    /// `SIGMA`: each must match the config).
    #[inline(always)]
    fn draw_loop<const MIX: bool, const DROP: bool, const SIGMA: bool>(
        &self,
        seed: u64,
        s: &mut NoiseScratch,
    ) {
        let c = &self.cfg;
        let noise = &c.noise;
        let mut nr = NoiseRng::from_seed(seed);
        let NoiseScratch { range, reading, other, p_surface, dark, p_drop, sigma: sigmas, .. } = s;
        let n = range.len();
        let (range, reading) = (&mut range[..n], &mut reading[..n]);
        let (other, p_surface) = (&other[..n], &p_surface[..n]);
        // Written only with dropouts on.
        let dark: &[f64] = if DROP { &dark[..n] } else { &[] };
        let (p_drop, sigmas) = (&p_drop[..n], &sigmas[..n]);
        let inv_rmax2 = self.inv_rmax2();
        // Scaled by 2^53 (exact), to compare with a draw's top 53 bits (see `below`).
        let mix_probability = noise.mixed_pixel.map_or(0.0, |m| m.probability) * TWO_53;
        let nan_fraction = noise.dropout.map_or(0.0, |d| d.nan_fraction);
        let sigma = noise.range_sigma.unwrap_or(RangeSigma {
            near_sigma_m: 0.0,
            near_limit_m: 0.0,
            far_sigma_m: 0.0,
            far_sigma_fraction: 0.0,
        });
        // The inner loop makes no call (so keeps the generator and its other values in
        // registers); it stops at a Gaussian draw that the ziggurat's first step declines,
        // which the outer loop finishes with rand_distr before going on.
        let mut i = 0;
        while i < n {
            let mut declined = None;
            while i < n {
                let mut r = range[i];
                if !r.is_finite() {
                    reading[i] = f64::INFINITY;
                    i += 1;
                    continue;
                }
                // The dropout probability and σ at the exact range, redone where it mixes.
                let (mut p, mut sg) = (p_drop[i], sigmas[i]);
                if MIX {
                    let o = other[i];
                    if !o.is_nan() && below(nr.next(), mix_probability) {
                        r += nr.uniform() * (o - r);
                        range[i] = r;
                        if DROP {
                            p = drop_threshold(p_surface[i], dark[i], r, inv_rmax2);
                        }
                        sg = sigma.sigma_m(r);
                    }
                }
                if DROP && below(nr.next(), p) {
                    let nan = nan_fraction > 0.0 && nr.uniform() < nan_fraction;
                    reading[i] = if nan { f64::NAN } else { f64::INFINITY };
                    i += 1;
                    continue;
                }
                let mut value = r;
                if SIGMA {
                    // rand_distr's ziggurat with its first step inlined (`super::ziggurat`).
                    let bits = nr.next();
                    match normal_first_step(bits) {
                        Some(z) => value += sg * z,
                        None => {
                            declined = Some((bits, r, sg));
                            break;
                        }
                    }
                }
                reading[i] = value;
                i += 1;
            }
            if let Some((bits, r, sg)) = declined {
                let z;
                (z, nr) = normal_after_first(bits, nr);
                reading[i] = r + sg * z;
                i += 1;
            }
        }
    }

    /// The last array pass: quantisation, REP-117 limits (non-finite readings pass through
    /// unchanged) and intensities.
    #[inline(always)]
    fn readings(
        &self,
        hits: &[CastHit],
        s: &NoiseScratch,
        ranges: &mut Vec<f32>,
        intensities: &mut Vec<f32>,
    ) {
        let c = &self.cfg;
        let n = hits.len();
        let (range, reading) = (&s.range[..n], &s.reading[..n]);
        let q = if c.noise.quantise && c.quantisation_m > 0.0 { c.quantisation_m } else { 0.0 };
        let inv_q = if q > 0.0 { 1.0 / q } else { 0.0 };
        let (range_min, range_max) = (c.range_min_m, c.range_max_m);
        ranges.clear();
        ranges.extend(reading.iter().map(|&v| {
            let v = if q > 0.0 { round_to_integer(v * inv_q) * q } else { v };
            let v = if v < range_min { f64::NEG_INFINITY } else { v };
            let v = if v > range_max { f64::INFINITY } else { v };
            v as f32
        }));
        intensities.clear();
        if c.intensities {
            // A reading the limits turned to ±inf has no intensity either.
            intensities.extend(ranges.iter().zip(range.iter()).zip(hits).map(|((&v, &r), h)| {
                let resp = self.response(h.material);
                let v = if v.is_finite() {
                    1000.0 * resp.reflectivity * h.incidence_cos as f64 / (r * r).max(0.25)
                } else {
                    0.0
                };
                v as f32
            }));
        }
    }

    /// The noise response of material `id` ([`Material::neutral`]'s beyond the table).
    #[inline]
    fn response(&self, id: crate::plane::MaterialId) -> &Response {
        // Never empty: the neutral response is last.
        let (neutral, table) = self.responses.split_last().expect("the neutral response");
        table.get(id as usize).unwrap_or(neutral)
    }
}

/// 2^53: a probability times this, compared with a draw's top 53 bits by [`below`].
const TWO_53: f64 = (1u64 << 53) as f64;

/// The whole dropout probability at range `r`, times 2^53 for [`below`]: the surface's part
/// `p_surface` plus the dark-range term.
#[inline(always)]
fn drop_threshold(p_surface: f64, dark: f64, r: f64, inv_rmax2: f64) -> f64 {
    (p_surface + dark * r * r * inv_rmax2) * TWO_53
}

/// The exact range of hit `h`: "nothing" reads `+inf` whatever the caster wrote.
#[inline(always)]
fn exact_range(h: &CastHit) -> f64 {
    if matches!(h.label, HitKind::Nothing) { f64::INFINITY } else { h.range_m }
}

/// Whether the uniform drawn as `bits` is below `p`, for `scaled = p · 2^53`, with one
/// multiplication fewer: that uniform ([`NoiseRng::uniform`]) is the integer `bits >> 11` times
/// 2^-53, and scaling both sides by a power of two is exact.
#[inline(always)]
fn below(bits: u64, scaled: f64) -> bool {
    ((bits >> 11) as f64) < scaled
}

/// Nearest integer (ties to even) by the 1.5·2⁵² trick: exact for |t| < 2⁵¹, and without the
/// libm call `f64::round` becomes on the default x86-64 target.
#[inline]
fn round_to_integer(t: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    if t.abs() < 1e15 { (t + MAGIC) - MAGIC } else { t }
}

#[cfg(target_arch = "x86_64")]
mod fused;
#[cfg(test)]
mod tests;
