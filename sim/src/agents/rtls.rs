//! The KIO RTLS (Eliko): tags carried by up to two people, located at 10 Hz with an error of
//! about ±30 cm on average that varies across the map (PeTra paper §2.3: "higher in some areas
//! and lower in others; however, on average, the claims of the manufacturer are correct").
//!
//! Error model: `e(p, t) = s · q(p) · (w_b · b(p) + w_n · u(t))`, where
//! - `b(p)` is a smooth random bias field (a sum of 8 plane waves with wavelengths drawn from
//!   `[min, max]_wavelength_m`, normalised to unit RMS magnitude), the multipath and anchor
//!   geometry error that stays put in one place;
//! - `u(t)` is per-tag noise, a first-order autoregressive process with correlation time
//!   `noise_correlation_s` and unit RMS magnitude;
//! - `q(p) = 1 + Σ g_j exp(-|p - c_j|² / 2ρ²)` raises the error in `bad_spot_count` areas
//!   (centres uniform over the map, gains up to `bad_spot_gain`, radius `bad_spot_radius_m`);
//! - `s` is calibrated at construction so that the mean error magnitude over the map (a 32 × 32
//!   grid, 16 fixed noise draws per cell) equals `mean_error_m`.

use super::error::{AgentError, Result, check_range};
use super::person::{PersonTruth, derive_seed};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use scanbench_types::Point2;
use std::f64::consts::{FRAC_1_SQRT_2, TAU};

/// RTLS model parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtlsConfig {
    /// Reading rate per tag, Hz.
    pub rate_hz: f64,
    /// Number of tags the system has.
    pub max_tags: usize,
    /// Mean error magnitude over the map, metres.
    pub mean_error_m: f64,
    /// Weight of the spatial bias `w_b` (the noise weight is `sqrt(1 - w_b²)`).
    pub bias_weight: f64,
    /// Shortest bias wavelength, metres.
    pub min_wavelength_m: f64,
    /// Longest bias wavelength, metres.
    pub max_wavelength_m: f64,
    /// Number of areas with a raised error.
    pub bad_spot_count: usize,
    /// Largest extra error factor of a bad area (`g_j` is drawn from `[gain/2, gain]`).
    pub bad_spot_gain: f64,
    /// Radius `ρ` of a bad area, metres.
    pub bad_spot_radius_m: f64,
    /// Correlation time of the noise, seconds.
    pub noise_correlation_s: f64,
}

impl Default for RtlsConfig {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            max_tags: 2,
            mean_error_m: 0.30,
            bias_weight: 0.8,
            min_wavelength_m: 2.0,
            max_wavelength_m: 6.0,
            bad_spot_count: 3,
            bad_spot_gain: 1.5,
            bad_spot_radius_m: 0.8,
            noise_correlation_s: 0.3,
        }
    }
}

impl RtlsConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let m = "rtls";
        check_range(m, "rate_hz", self.rate_hz, 0.1, 1000.0, "0.1..=1000 Hz")?;
        check_range(m, "mean_error_m", self.mean_error_m, 0.0, 10.0, "0..=10 m")?;
        check_range(m, "bias_weight", self.bias_weight, 0.0, 1.0, "0..=1")?;
        check_range(m, "min_wavelength_m", self.min_wavelength_m, 0.1, 100.0, "0.1..=100 m")?;
        check_range(
            m,
            "max_wavelength_m",
            self.max_wavelength_m,
            self.min_wavelength_m,
            100.0,
            "min_wavelength_m..=100 m",
        )?;
        check_range(m, "bad_spot_gain", self.bad_spot_gain, 0.0, 20.0, "0..=20")?;
        check_range(m, "bad_spot_radius_m", self.bad_spot_radius_m, 0.05, 50.0, "0.05..=50 m")?;
        check_range(m, "noise_correlation_s", self.noise_correlation_s, 0.0, 60.0, "0..=60 s")?;
        check_range(m, "bad_spot_count", self.bad_spot_count as f64, 0.0, 100.0, "0..=100")
    }
}

/// A tag and the person carrying it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RtlsTag {
    /// Tag id.
    pub tag_id: u32,
    /// Person carrying it.
    pub person: u32,
}

/// One location estimate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RtlsReading {
    /// Time of the estimate, seconds.
    pub stamp_s: f64,
    /// Tag id.
    pub tag_id: u32,
    /// Person carrying the tag.
    pub person: u32,
    /// Estimated position, world, metres.
    pub position: Point2,
}

#[derive(Debug, Clone, Copy)]
struct Wave {
    k: Point2,
    phase_rad: f64,
    amplitude: Point2,
}

#[derive(Debug, Clone, Copy)]
struct Spot {
    center: Point2,
    gain: f64,
}

/// The RTLS of one recording.
#[derive(Debug)]
pub struct Rtls {
    config: RtlsConfig,
    tags: Vec<RtlsTag>,
    waves: Vec<Wave>,
    spots: Vec<Spot>,
    scale: f64,
    noise: Vec<Point2>,
    next_index: u64,
    rng: StdRng,
}

/// A 2D draw with unit RMS magnitude (each axis N(0, 1/2)).
fn unit_rms(rng: &mut StdRng) -> Point2 {
    let (x, y): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
    Point2::new(x, y) * FRAC_1_SQRT_2
}

impl Rtls {
    /// An RTLS covering the rectangle `area_min`-`area_max` (world, metres) with `tags`.
    pub fn new(
        config: RtlsConfig,
        mut tags: Vec<RtlsTag>,
        area_min: Point2,
        area_max: Point2,
        seed: u64,
    ) -> Result<Self> {
        config.validate()?;
        if tags.len() > config.max_tags {
            return Err(AgentError::TooManyTags { count: tags.len(), max: config.max_tags });
        }
        tags.sort_by_key(|t| t.tag_id);
        if let Some(w) = tags.windows(2).find(|w| w[0].tag_id == w[1].tag_id) {
            return Err(AgentError::DuplicateId { kind: "tag", id: w[0].tag_id });
        }
        for (name, v) in [("area_min x", area_min.x), ("area_min y", area_min.y)] {
            check_range("rtls", name, v, -1e6, 1e6, "finite")?;
        }
        check_range("rtls", "area_max x", area_max.x, area_min.x + 0.1, 1e6, "> area_min x")?;
        check_range("rtls", "area_max y", area_max.y, area_min.y + 0.1, 1e6, "> area_min y")?;
        let mut rng = StdRng::seed_from_u64(derive_seed(seed, 11));
        let n_waves = 8;
        let waves = (0..n_waves)
            .map(|_| {
                let wavelength =
                    rng.random_range(config.min_wavelength_m..=config.max_wavelength_m);
                let dir = rng.random_range(0.0..TAU);
                let amp_dir = rng.random_range(0.0..TAU);
                let a = (2.0 / n_waves as f64).sqrt();
                Wave {
                    k: Point2::new(dir.cos(), dir.sin()) * (TAU / wavelength),
                    phase_rad: rng.random_range(0.0..TAU),
                    amplitude: Point2::new(amp_dir.cos(), amp_dir.sin()) * a,
                }
            })
            .collect();
        let spots = (0..config.bad_spot_count)
            .map(|_| Spot {
                center: Point2::new(
                    rng.random_range(area_min.x..=area_max.x),
                    rng.random_range(area_min.y..=area_max.y),
                ),
                gain: rng.random_range(config.bad_spot_gain / 2.0..=config.bad_spot_gain),
            })
            .collect();
        let mut rtls =
            Self { config, noise: Vec::new(), tags, waves, spots, scale: 1.0, next_index: 0, rng };
        rtls.calibrate(area_min, area_max, seed);
        rtls.noise = (0..rtls.tags.len()).map(|_| unit_rms(&mut rtls.rng)).collect();
        Ok(rtls)
    }

    fn noise_weight(&self) -> f64 {
        (1.0 - self.config.bias_weight * self.config.bias_weight).max(0.0).sqrt()
    }

    fn calibrate(&mut self, area_min: Point2, area_max: Point2, seed: u64) {
        let mut rng = StdRng::seed_from_u64(derive_seed(seed, 12));
        let cells = 32;
        let (mut sum, mut count) = (0.0, 0.0);
        for i in 0..cells {
            for j in 0..cells {
                let p = Point2::new(
                    area_min.x + (area_max.x - area_min.x) * (i as f64 + 0.5) / cells as f64,
                    area_min.y + (area_max.y - area_min.y) * (j as f64 + 0.5) / cells as f64,
                );
                for _ in 0..16 {
                    sum += self.raw_error(p, unit_rms(&mut rng)).norm();
                    count += 1.0;
                }
            }
        }
        self.scale = if sum > 0.0 { self.config.mean_error_m * count / sum } else { 0.0 };
    }

    /// Unit-RMS bias field at `p`.
    fn bias(&self, p: Point2) -> Point2 {
        self.waves
            .iter()
            .fold(Point2::default(), |acc, w| acc + w.amplitude * (w.k.dot(p) + w.phase_rad).cos())
    }

    /// Error-raising factor `q(p)` at `p` (1 away from bad areas).
    pub fn quality_factor(&self, p: Point2) -> f64 {
        let r2 = 2.0 * self.config.bad_spot_radius_m * self.config.bad_spot_radius_m;
        1.0 + self
            .spots
            .iter()
            .map(|s| s.gain * (-(p - s.center).dot(p - s.center) / r2).exp())
            .sum::<f64>()
    }

    fn raw_error(&self, p: Point2, u: Point2) -> Point2 {
        (self.bias(p) * self.config.bias_weight + u * self.noise_weight()) * self.quality_factor(p)
    }

    /// The stationary (bias) part of the error at `p`, metres.
    pub fn bias_at(&self, p: Point2) -> Point2 {
        self.bias(p) * (self.config.bias_weight * self.quality_factor(p) * self.scale)
    }

    /// The tags, in tag order.
    pub fn tags(&self) -> &[RtlsTag] {
        &self.tags
    }

    /// Checks that every tag's person is among `people`.
    pub fn check_people(&self, people: &[u32]) -> Result<()> {
        match self.tags.iter().find(|t| !people.contains(&t.person)) {
            Some(t) => Err(AgentError::UnknownPerson { tag_id: t.tag_id, person: t.person }),
            None => Ok(()),
        }
    }

    /// The readings due up to `time_s` (every `1 / rate_hz` from 0) not yet returned, using
    /// `truth` as the people's positions; tags whose person is absent from `truth` give none.
    pub fn poll(&mut self, time_s: f64, truth: &[PersonTruth]) -> Result<Vec<RtlsReading>> {
        check_range("rtls", "poll time_s", time_s, f64::MIN, f64::MAX, "must be finite")?;
        let mut out = Vec::new();
        let period_s = 1.0 / self.config.rate_hz;
        let rho = if self.config.noise_correlation_s > 0.0 {
            (-period_s / self.config.noise_correlation_s).exp()
        } else {
            0.0
        };
        let fresh = (1.0 - rho * rho).sqrt();
        while self.next_index as f64 * period_s <= time_s + 1e-9 {
            let stamp_s = self.next_index as f64 * period_s;
            for (k, tag) in self.tags.iter().enumerate() {
                let z = unit_rms(&mut self.rng);
                self.noise[k] = self.noise[k] * rho + z * fresh;
                if let Some(t) = truth.iter().find(|t| t.id == tag.person) {
                    let error = self.raw_error(t.center, self.noise[k]) * self.scale;
                    out.push(RtlsReading {
                        stamp_s,
                        tag_id: tag.tag_id,
                        person: tag.person,
                        position: t.center + error,
                    });
                }
            }
            self.next_index += 1;
        }
        Ok(out)
    }
}
