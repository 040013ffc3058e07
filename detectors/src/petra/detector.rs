//! The PeTra detector: scan → occupancy map → leg-probability model → post-processing → people,
//! in the laser frame and, given the laser's pose in odom, in the odom frame.

use super::error::{PetraError, Result};
use super::grid::GridMap;
use super::pairing::PeopleFrame;
use super::postprocess::{PostprocessConfig, people_from_probabilities};
use super::raster::OccupancyConfig;
use crate::nn::{Network, Nhwc};
use scanbench_types::{LaserScan, Pose2};
use serde::{Deserialize, Serialize};

/// The seam between PeTra and its network: a map of leg logits (pre-sigmoid) for a model input
/// of the same size.
pub trait LegProbabilityModel {
    /// Leg logits for `input` (what [`OccupancyConfig::model_input`] makes of a scan).
    fn leg_logits(&mut self, input: &GridMap) -> Result<GridMap>;
}

/// Any [`Network`] (the U-Net) as a leg-probability model: the map goes in as a `[1, H, W, 1]`
/// batch and the first channel of the output must come back at the same size.
#[derive(Debug, Clone)]
pub struct NetworkModel<N>(pub N);

impl<N: Network> LegProbabilityModel for NetworkModel<N> {
    fn leg_logits(&mut self, input: &GridMap) -> Result<GridMap> {
        let x: Nhwc = input.to_nhwc();
        let y = self.0.forward(&x);
        GridMap::from_nhwc(&y, input.size_px)
    }
}

/// The U-Net directly, with its shape errors reported instead of panicking.
impl LegProbabilityModel for crate::nn::UNet {
    fn leg_logits(&mut self, input: &GridMap) -> Result<GridMap> {
        let y = self.try_forward(&input.to_nhwc()).map_err(|e| PetraError::Model(e.to_string()))?;
        GridMap::from_nhwc(&y, input.size_px)
    }
}

/// Everything the detector needs to know.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PetraConfig {
    /// Map geometry and rasteriser quirks.
    pub occupancy: OccupancyConfig,
    /// Threshold mode, centroid mode, pairing distances and quirks.
    pub postprocess: PostprocessConfig,
}

impl PetraConfig {
    /// The published PeTra with every quirk.
    pub const fn original() -> Self {
        Self {
            occupancy: OccupancyConfig::petra_compatible(),
            postprocess: PostprocessConfig::original(),
        }
    }
    /// The corrected default.
    pub const fn corrected() -> Self {
        Self { occupancy: OccupancyConfig::petra(), postprocess: PostprocessConfig::corrected() }
    }
    /// Checks both parts.
    pub fn validate(&self) -> Result<()> {
        self.occupancy.validate()?;
        self.postprocess.validate()
    }
}

/// One scan's result.
#[derive(Debug, Clone, PartialEq)]
pub struct PetraOutput {
    /// Stamp of the scan, seconds.
    pub stamp_s: f64,
    /// Legs and people in the laser frame.
    pub in_laser: PeopleFrame,
    /// The same in the odom frame, when the laser's pose in odom was given.
    pub in_odom: Option<PeopleFrame>,
    /// The leg probabilities (sigmoid of the model's logits).
    pub probabilities: GridMap,
}

/// PeTra, generic over its leg-probability model.
#[derive(Debug, Clone)]
pub struct PetraDetector<M> {
    config: PetraConfig,
    model: M,
    occupancy: GridMap,
}

impl<M: LegProbabilityModel> PetraDetector<M> {
    /// A detector; errors on an invalid configuration.
    pub fn new(config: PetraConfig, model: M) -> Result<Self> {
        config.validate()?;
        let occupancy = GridMap::zeros(config.occupancy.size_px);
        Ok(Self { config, model, occupancy })
    }

    /// The configuration.
    pub fn config(&self) -> &PetraConfig {
        &self.config
    }

    /// The model, e.g. to inspect or swap weights.
    pub fn model_mut(&mut self) -> &mut M {
        &mut self.model
    }

    /// Runs the whole pipeline on one scan. `laser_in_odom` (the laser's pose in the odom frame
    /// at the scan's time) adds the odom-frame output.
    pub fn detect(
        &mut self,
        scan: &LaserScan,
        laser_in_odom: Option<&Pose2>,
    ) -> Result<PetraOutput> {
        if let Some(pose) = laser_in_odom
            && !pose.is_finite()
        {
            return Err(PetraError::BadScan {
                stamp_s: scan.stamp_s,
                reason: format!("laser pose in odom not finite: {pose:?}"),
            });
        }
        let geo = &self.config.occupancy;
        geo.rasterise_into(scan, &mut self.occupancy)?;
        let input = geo.model_input(&self.occupancy);
        let logits = self.model.leg_logits(&input)?;
        let n = geo.size_px;
        if logits.size_px != n || logits.cells.len() != n * n {
            return Err(PetraError::MapSize {
                what: "model output",
                expected: n,
                expected_len: n * n,
                got: logits.cells.len(),
            });
        }
        let probabilities = sigmoid_map(&logits);
        let in_laser = people_from_probabilities(&probabilities, geo, &self.config.postprocess)?;
        let in_odom = laser_in_odom.map(|pose| in_laser.transformed(pose));
        Ok(PetraOutput { stamp_s: scan.stamp_s, in_laser, in_odom, probabilities })
    }
}

/// Element-wise logistic sigmoid (NaN stays NaN, so post-processing can reject it).
pub fn sigmoid_map(logits: &GridMap) -> GridMap {
    let cells = logits.cells.iter().map(|&z| 1.0 / (1.0 + (-z).exp())).collect();
    GridMap { size_px: logits.size_px, cells }
}
