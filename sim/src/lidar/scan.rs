//! [`Lidar`]: one configured sensor turning exact casts into noisy scans plus truth.

use super::rng::NoiseRng;
use super::{LidarConfig, LidarError};
use crate::cast::{BeamTable, CastHit, Caster};
use crate::scene::Material;
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use scanbench_types::{BeamTruth, HitKind, LaserScan, Pose2, ScanTruth};
use std::f64::consts::TAU;

/// What the noise model needs of a material, precomputed.
#[derive(Debug, Clone, Copy)]
struct Response {
    reflectivity: f64,
    base: f64,
    grazing: f64,
    /// The grazing exponent when it is a small integer (the fast path), else `None`.
    exponent_int: Option<i32>,
    exponent: f64,
}

impl Response {
    fn of(m: &Material) -> Self {
        let k = m.dropout_grazing_exponent;
        let exponent_int = (k.fract() == 0.0 && (0.0..=16.0).contains(&k)).then_some(k as i32);
        Self {
            reflectivity: m.reflectivity,
            base: m.dropout_base,
            grazing: m.dropout_grazing,
            exponent_int,
            exponent: k,
        }
    }

    /// Same value as [`Material::dropout_probability`].
    fn dropout(&self, incidence_cos: f64) -> f64 {
        let x = 1.0 - incidence_cos.clamp(0.0, 1.0);
        let g = match self.exponent_int {
            Some(k) => x.powi(k),
            None => x.powf(self.exponent),
        };
        (self.base + self.grazing * g).clamp(0.0, 1.0)
    }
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
}

/// A validated sensor with its beam table and the scene's materials.
#[derive(Debug, Clone)]
pub struct Lidar {
    cfg: LidarConfig,
    beams: BeamTable,
    responses: Vec<Response>,
    fallback: Response,
}

impl Lidar {
    /// Validates `cfg` and builds its beam table. Until [`Lidar::with_materials`], every
    /// material behaves like [`Material::neutral`].
    pub fn new(cfg: LidarConfig) -> Result<Self, LidarError> {
        cfg.validate()?;
        let beams = BeamTable::new(cfg.angle_min_rad, cfg.angle_increment_rad, cfg.beams);
        Ok(Self {
            cfg,
            beams,
            responses: Vec::new(),
            fallback: Response::of(&Material::neutral("neutral")),
        })
    }

    /// Uses `materials` (indexed by [`crate::plane::MaterialId`], e.g. `world.materials()`);
    /// ids beyond the table behave like [`Material::neutral`].
    pub fn with_materials(mut self, materials: &[Material]) -> Self {
        self.responses = materials.iter().map(Response::of).collect();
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
        self.measure(&buf.hits, rng, &mut scan.ranges, &mut scan.intensities);
        if !sensor_in_world.is_finite() {
            scan.ranges.iter_mut().for_each(|r| *r = f32::NAN);
        }
        buf.truth.beams.clear();
        buf.truth.beams.extend(buf.hits.iter().map(|h| BeamTruth {
            range_m: if h.label == HitKind::Nothing { f32::INFINITY } else { h.range_m as f32 },
            hit: h.label,
        }));
    }

    /// The noise model alone: exact `hits` to measured `ranges` (and `intensities` when the
    /// sensor has them), in beam order. See [`super::noise`] for the terms and their order.
    /// When a random term is on, one `u64` is drawn from `rng` to seed the scan's own noise
    /// stream ([`super::rng`]); with none on, `rng` is not touched.
    pub fn measure<R: Rng + ?Sized>(
        &self,
        hits: &[CastHit],
        rng: &mut R,
        ranges: &mut Vec<f32>,
        intensities: &mut Vec<f32>,
    ) {
        let c = &self.cfg;
        let noise = &c.noise;
        let mut nr = NoiseRng::from_seed(if noise.is_random() { rng.next_u64() } else { 0 });
        let q = if noise.quantise && c.quantisation_m > 0.0 { c.quantisation_m } else { 0.0 };
        let inv_q = if q > 0.0 { 1.0 / q } else { 0.0 };
        let inv_rmax2 = 1.0 / (c.range_max_m * c.range_max_m);
        ranges.clear();
        intensities.clear();
        let exact = |i: usize| {
            let h = &hits[i];
            if h.label == HitKind::Nothing { f64::INFINITY } else { h.range_m }
        };
        for i in 0..hits.len() {
            let h = &hits[i];
            let mut r = exact(i);
            if !r.is_finite() {
                ranges.push(f32::INFINITY);
                if c.intensities {
                    intensities.push(0.0);
                }
                continue;
            }
            let resp = self.responses.get(h.material as usize).unwrap_or(&self.fallback);
            if let Some(mp) = &noise.mixed_pixel {
                let left = if i > 0 { exact(i - 1) } else { f64::INFINITY };
                let right = if i + 1 < hits.len() { exact(i + 1) } else { f64::INFINITY };
                let jump = |o: f64| if o.is_finite() { (o - r).abs() } else { 0.0 };
                let (jl, jr) = (jump(left), jump(right));
                let (other, j) = if jl >= jr { (left, jl) } else { (right, jr) };
                if j > mp.min_jump_m && nr.uniform() < mp.probability {
                    r += nr.uniform() * (other - r);
                }
            }
            let mut reading = r;
            if let Some(d) = &noise.dropout {
                let p = d.scale * resp.dropout(h.incidence_cos as f64)
                    + d.dark_range_gain * (1.0 - resp.reflectivity) * r * r * inv_rmax2;
                if nr.uniform() < p {
                    let nan = d.nan_fraction > 0.0 && nr.uniform() < d.nan_fraction;
                    reading = if nan { f64::NAN } else { f64::INFINITY };
                }
            }
            if reading.is_finite() {
                if let Some(s) = &noise.range_sigma {
                    let z: f64 = nr.sample(StandardNormal);
                    reading += s.sigma_m(r) * z;
                }
                if q > 0.0 {
                    reading = round_to_integer(reading * inv_q) * q;
                }
                if reading < c.range_min_m {
                    reading = f64::NEG_INFINITY;
                } else if reading > c.range_max_m {
                    reading = f64::INFINITY;
                }
            }
            ranges.push(reading as f32);
            if c.intensities {
                let v = if reading.is_finite() {
                    1000.0 * resp.reflectivity * h.incidence_cos as f64 / (r * r).max(0.25)
                } else {
                    0.0
                };
                intensities.push(v as f32);
            }
        }
    }
}

/// Nearest integer (ties to even) by the 1.5·2⁵² trick: exact for |t| < 2⁵¹, and without the
/// libm call `f64::round` becomes on the default x86-64 target.
#[inline]
fn round_to_integer(t: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    if t.abs() < 1e15 { (t + MAGIC) - MAGIC } else { t }
}

#[cfg(test)]
mod tests;
