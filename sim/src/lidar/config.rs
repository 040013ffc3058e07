//! Sensor configuration and the presets of `REFERENCE.md` ("Sensors").

use super::LidarError;
use super::noise::{DropoutConfig, MixedPixelConfig, NoiseConfig, RangeSigma};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// A planar LIDAR: geometry, timing, scan-plane height and noise. Angles in the sensor frame
/// (REP-103: x forward, counter-clockwise positive).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LidarConfig {
    /// Model name (`urg-04lx`), used in messages and bench names.
    pub name: String,
    /// `frame_id` of the scans.
    #[serde(default = "default_frame_id")]
    pub frame_id: String,
    /// Angle of the first beam, radians.
    pub angle_min_rad: f64,
    /// Angle between consecutive beams, radians (> 0).
    pub angle_increment_rad: f64,
    /// Number of beams (>= 1).
    pub beams: usize,
    /// Closest valid range, metres (closer reads `-inf`).
    pub range_min_m: f64,
    /// Farthest valid range, metres (nothing within it reads `+inf`).
    pub range_max_m: f64,
    /// Scans per second.
    pub rate_hz: f64,
    /// Scan plane height above the floor, metres.
    pub height_m: f64,
    /// Range resolution of the output, metres (0 = none); applied when `noise.quantise`.
    #[serde(default)]
    pub quantisation_m: f64,
    /// Whether the sensor reports intensities.
    #[serde(default)]
    pub intensities: bool,
    /// Noise model (all off when omitted).
    #[serde(default)]
    pub noise: NoiseConfig,
}

fn default_frame_id() -> String {
    "laser".to_string()
}

const PRESETS: &[&str] = &["urg-04lx", "s3000", "utm-30lx"];

impl LidarConfig {
    /// Hokuyo URG-04LX-UG01 as on PeTra's Orbi-One: 682 beams of 2π/1024 from
    /// -340·2π/1024 ≈ -2.0862 rad (urg_node's steps 44..725 around front step 384), 0.02-5.6 m,
    /// 10 Hz, 20 cm above the floor, millimetre output. Noise: σ = 10 mm to 1 m then 1 % of the
    /// range (the datasheet's ±30 mm / ±3 % read as 3σ), material dropouts, frequent mixed
    /// pixels (a known trait of this sensor).
    pub fn urg_04lx() -> Self {
        let step = TAU / 1024.0;
        Self {
            name: "urg-04lx".to_string(),
            frame_id: default_frame_id(),
            angle_min_rad: -340.0 * step,
            angle_increment_rad: step,
            beams: 682,
            range_min_m: 0.02,
            range_max_m: 5.6,
            rate_hz: 10.0,
            height_m: 0.20,
            quantisation_m: 0.001,
            intensities: false,
            noise: NoiseConfig {
                range_sigma: Some(RangeSigma {
                    near_sigma_m: 0.010,
                    near_limit_m: 1.0,
                    far_sigma_m: 0.0,
                    far_sigma_fraction: 0.01,
                }),
                quantise: true,
                dropout: Some(DropoutConfig {
                    scale: 1.0,
                    dark_range_gain: 0.05,
                    nan_fraction: 0.0,
                }),
                mixed_pixel: Some(MixedPixelConfig { probability: 0.3, min_jump_m: 0.15 }),
            },
        }
    }

    /// SICK S3000 of the pallet work: 761 beams of 0.25° over -95°..+95°, 0.1-49 m, 60 ms scan
    /// cycle (≈16.7 Hz), output in whole centimetres. Mounted 6 cm above the floor so the plane
    /// cuts the Euro pallet's blocks (22-100 mm). Noise: σ = 10 mm (assumed; the scanner's
    /// output resolution is coarser), material dropouts, few mixed pixels.
    pub fn s3000() -> Self {
        Self {
            name: "s3000".to_string(),
            frame_id: default_frame_id(),
            angle_min_rad: -95f64.to_radians(),
            angle_increment_rad: 0.25f64.to_radians(),
            beams: 761,
            range_min_m: 0.1,
            range_max_m: 49.0,
            rate_hz: 1.0 / 0.06,
            height_m: 0.06,
            quantisation_m: 0.01,
            intensities: false,
            noise: NoiseConfig {
                range_sigma: Some(RangeSigma {
                    near_sigma_m: 0.010,
                    near_limit_m: 49.0,
                    far_sigma_m: 0.010,
                    far_sigma_fraction: 0.0,
                }),
                quantise: true,
                dropout: Some(DropoutConfig {
                    scale: 1.0,
                    dark_range_gain: 0.02,
                    nan_fraction: 0.0,
                }),
                mixed_pixel: Some(MixedPixelConfig { probability: 0.05, min_jump_m: 0.15 }),
            },
        }
    }

    /// Hokuyo UTM-30LX: 1081 beams of 0.25° over -135°..+135°, 0.1-30 m, 40 Hz, 20 cm,
    /// millimetres, with intensities. Noise: the datasheet's ±30 mm to 10 m, ±50 mm beyond, read
    /// as 3σ (σ = 10 mm, then 16.7 mm).
    pub fn utm_30lx() -> Self {
        Self {
            name: "utm-30lx".to_string(),
            frame_id: default_frame_id(),
            angle_min_rad: -135f64.to_radians(),
            angle_increment_rad: 0.25f64.to_radians(),
            beams: 1081,
            range_min_m: 0.1,
            range_max_m: 30.0,
            rate_hz: 40.0,
            height_m: 0.20,
            quantisation_m: 0.001,
            intensities: true,
            noise: NoiseConfig {
                range_sigma: Some(RangeSigma {
                    near_sigma_m: 0.010,
                    near_limit_m: 10.0,
                    far_sigma_m: 0.050 / 3.0,
                    far_sigma_fraction: 0.0,
                }),
                quantise: true,
                dropout: Some(DropoutConfig {
                    scale: 1.0,
                    dark_range_gain: 0.02,
                    nan_fraction: 0.0,
                }),
                mixed_pixel: Some(MixedPixelConfig { probability: 0.1, min_jump_m: 0.15 }),
            },
        }
    }

    /// A preset by name: `urg-04lx`, `s3000`, `utm-30lx` (underscores accepted for dashes).
    pub fn preset(name: &str) -> Result<Self, LidarError> {
        match name.to_ascii_lowercase().replace('_', "-").as_str() {
            "urg-04lx" | "urg-04lx-ug01" => Ok(Self::urg_04lx()),
            "s3000" => Ok(Self::s3000()),
            "utm-30lx" => Ok(Self::utm_30lx()),
            _ => Err(LidarError::UnknownPreset {
                name: name.to_string(),
                available: PRESETS.join(", "),
            }),
        }
    }

    /// The names [`LidarConfig::preset`] accepts.
    pub fn preset_names() -> &'static [&'static str] {
        PRESETS
    }

    /// The same sensor with every noise term switched off.
    pub fn without_noise(mut self) -> Self {
        self.noise = NoiseConfig::off();
        self
    }

    /// Angle of the last beam, radians.
    pub fn angle_max_rad(&self) -> f64 {
        self.angle_min_rad + self.angle_increment_rad * self.beams.saturating_sub(1) as f64
    }

    /// Field of view `beams · angle_increment`, radians.
    pub fn fov_rad(&self) -> f64 {
        self.angle_increment_rad * self.beams as f64
    }

    /// Parses a config from TOML; `origin` labels errors.
    pub fn from_toml_str(src: &str, origin: &str) -> Result<Self, LidarError> {
        let cfg: Self = toml::from_str(src).map_err(|e| LidarError::Toml {
            origin: origin.to_string(),
            message: e.to_string().trim().to_string(),
        })?;
        cfg.validate().map_err(|e| match e {
            LidarError::Invalid { sensor, field, reason, .. } => {
                LidarError::Invalid { origin: Some(origin.to_string()), sensor, field, reason }
            }
            other => other,
        })?;
        Ok(cfg)
    }

    /// Checks every field: FOV ≤ 360°, beams ≥ 1, 0 ≤ range_min < range_max, positive rate,
    /// everything finite, noise parameters in range.
    pub fn validate(&self) -> Result<(), LidarError> {
        let err = |field: &str, reason: String| LidarError::Invalid {
            origin: None,
            sensor: self.name.clone(),
            field: field.to_string(),
            reason,
        };
        let finite = |field: &str, v: f64| {
            if v.is_finite() { Ok(v) } else { Err(err(field, format!("{v} is not finite"))) }
        };
        finite("angle_min_rad", self.angle_min_rad)?;
        let inc = finite("angle_increment_rad", self.angle_increment_rad)?;
        if inc <= 0.0 {
            return Err(err("angle_increment_rad", format!("{inc} must be > 0")));
        }
        if self.beams == 0 {
            return Err(err("beams", "zero beams".to_string()));
        }
        let fov = self.fov_rad();
        if fov > TAU * (1.0 + 1e-9) {
            return Err(err(
                "beams",
                format!(
                    "field of view {} beams × {inc} rad = {:.3}° exceeds 360°",
                    self.beams,
                    fov * 180.0 / PI
                ),
            ));
        }
        let rmin = finite("range_min_m", self.range_min_m)?;
        let rmax = finite("range_max_m", self.range_max_m)?;
        if rmin < 0.0 {
            return Err(err("range_min_m", format!("{rmin} must be >= 0")));
        }
        if rmin >= rmax {
            return Err(err("range_min_m", format!("range_min_m {rmin} >= range_max_m {rmax}")));
        }
        let rate = finite("rate_hz", self.rate_hz)?;
        if rate <= 0.0 {
            return Err(err("rate_hz", format!("{rate} must be > 0")));
        }
        if finite("height_m", self.height_m)? < 0.0 {
            return Err(err("height_m", format!("{} is below the floor", self.height_m)));
        }
        if finite("quantisation_m", self.quantisation_m)? < 0.0 {
            return Err(err("quantisation_m", format!("{} must be >= 0", self.quantisation_m)));
        }
        self.noise.check().map_err(|(field, reason)| err(&field, reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_match_reference_sheet() {
        let urg = LidarConfig::urg_04lx();
        assert_eq!(urg.beams, 682);
        assert!((urg.angle_min_rad - -2.0862).abs() < 1e-4);
        assert!((urg.angle_max_rad() - 2.0923).abs() < 1e-4);
        assert!((urg.fov_rad().to_degrees() - 239.77).abs() < 0.05);
        let s = LidarConfig::s3000();
        assert_eq!(s.beams, 761);
        assert!((s.angle_max_rad().to_degrees() - 95.0).abs() < 1e-9);
        let u = LidarConfig::utm_30lx();
        assert_eq!(u.beams, 1081);
        assert!((u.angle_max_rad().to_degrees() - 135.0).abs() < 1e-9);
        for name in LidarConfig::preset_names() {
            LidarConfig::preset(name).unwrap().validate().unwrap();
        }
        assert_eq!(LidarConfig::preset("URG_04LX").unwrap(), urg);
        assert!(LidarConfig::preset("velodyne").is_err());
    }

    fn field_of(cfg: &LidarConfig) -> String {
        match cfg.validate() {
            Err(LidarError::Invalid { field, .. }) => field,
            other => panic!("expected an Invalid error, got {other:?}"),
        }
    }

    #[test]
    fn validation_names_the_field() {
        let mut c = LidarConfig::urg_04lx();
        c.beams = 0;
        assert_eq!(field_of(&c), "beams");
        let mut c = LidarConfig::utm_30lx();
        c.beams = 1441; // 1441 × 0.25° > 360°
        assert_eq!(field_of(&c), "beams");
        assert!(c.validate().unwrap_err().to_string().contains("exceeds 360°"));
        let mut c = LidarConfig::utm_30lx();
        c.beams = 1440; // exactly 360° is fine
        c.validate().unwrap();
        let mut c = LidarConfig::urg_04lx();
        c.range_min_m = 6.0;
        assert_eq!(field_of(&c), "range_min_m");
        let mut c = LidarConfig::urg_04lx();
        c.angle_increment_rad = f64::NAN;
        assert_eq!(field_of(&c), "angle_increment_rad");
        let mut c = LidarConfig::urg_04lx();
        c.range_max_m = f64::INFINITY;
        assert_eq!(field_of(&c), "range_max_m");
        let mut c = LidarConfig::urg_04lx();
        c.rate_hz = 0.0;
        assert_eq!(field_of(&c), "rate_hz");
        let mut c = LidarConfig::urg_04lx();
        c.noise.mixed_pixel = Some(MixedPixelConfig { probability: 1.5, min_jump_m: 0.1 });
        assert_eq!(field_of(&c), "noise.mixed_pixel.probability");
    }

    #[test]
    fn toml_roundtrip_and_unknown_field() {
        let cfg = LidarConfig::s3000();
        let src = toml::to_string(&cfg).unwrap();
        assert_eq!(LidarConfig::from_toml_str(&src, "s3000.toml").unwrap(), cfg);
        let bad = src.replace("beams = 761", "beams = 761\nbeam_count = 3");
        let e = LidarConfig::from_toml_str(&bad, "s3000.toml").unwrap_err().to_string();
        assert!(e.contains("s3000.toml") && e.contains("beam_count"), "{e}");
        let zero = src.replace("beams = 761", "beams = 0");
        let e = LidarConfig::from_toml_str(&zero, "s3000.toml").unwrap_err().to_string();
        assert!(e.contains("s3000.toml") && e.contains("`beams`"), "{e}");
    }
}
