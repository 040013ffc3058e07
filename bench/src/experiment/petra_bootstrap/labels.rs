//! Training pairs for the CNNs: occupancy maps and label maps from the three labellers, held
//! sparsely (maps are about 1 % occupied) and expanded into dense batches by [`SparseMaps`].

use super::data::{FrameData, RecordingData};
use crate::label::{BootstrapConfig, KioConfig, bootstrap_labels, exact_labels, kio_labels};
use scanbench_detectors::nn::{Dataset, SampleShape, TrainError};
use scanbench_detectors::petra::{GridMap, OccupancyConfig, PersonEstimate};

/// One training pair: the occupied cells of the input and of the label, row-major indices.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SparsePair {
    /// Occupied input cells.
    pub input: Vec<u32>,
    /// Label cells.
    pub target: Vec<u32>,
}

/// A dataset of sparse pairs on `size_px`² maps.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SparseMaps {
    size_px: usize,
    pairs: Vec<SparsePair>,
}

impl SparseMaps {
    /// An empty dataset of `size_px`² maps.
    pub fn new(size_px: usize) -> Self {
        Self { size_px, pairs: Vec::new() }
    }
    /// Adds a pair from dense maps of this dataset's size.
    pub fn push(&mut self, input: &GridMap, target: &GridMap) -> anyhow::Result<()> {
        anyhow::ensure!(
            input.size_px == self.size_px && target.size_px == self.size_px,
            "pair of {}² / {}² maps in a {}² dataset",
            input.size_px,
            target.size_px,
            self.size_px
        );
        self.pairs.push(SparsePair { input: nonzero(input), target: nonzero(target) });
        Ok(())
    }
    /// The pairs.
    pub fn pairs(&self) -> &[SparsePair] {
        &self.pairs
    }
    /// Mean share of label pixels per map (how much of each map the labeller marks).
    pub fn label_fraction(&self) -> f64 {
        if self.pairs.is_empty() {
            return 0.0;
        }
        let cells = (self.size_px * self.size_px * self.pairs.len()) as f64;
        self.pairs.iter().map(|p| p.target.len()).sum::<usize>() as f64 / cells
    }
    /// Dense input map of pair `index`.
    pub fn input_map(&self, index: usize) -> GridMap {
        self.dense(&self.pairs[index].input)
    }
    /// Dense label map of pair `index`.
    pub fn target_map(&self, index: usize) -> GridMap {
        self.dense(&self.pairs[index].target)
    }
    fn dense(&self, cells: &[u32]) -> GridMap {
        let mut map = GridMap::zeros(self.size_px);
        for &c in cells {
            map.cells[c as usize] = 1.0;
        }
        map
    }
}

fn nonzero(map: &GridMap) -> Vec<u32> {
    (0..map.cells.len()).filter(|&i| map.cells[i] != 0.0).map(|i| i as u32).collect()
}

impl Dataset for SparseMaps {
    fn len(&self) -> usize {
        self.pairs.len()
    }
    fn input_shape(&self) -> SampleShape {
        [self.size_px, self.size_px, 1]
    }
    fn target_shape(&self) -> SampleShape {
        [self.size_px, self.size_px, 1]
    }
    fn write_sample(
        &self,
        index: usize,
        input: &mut [f32],
        target: &mut [f32],
    ) -> Result<(), TrainError> {
        let pair = self.pairs.get(index).ok_or_else(|| TrainError::InvalidConfig {
            field: "sample index",
            reason: format!("{index} out of {} samples", self.pairs.len()),
        })?;
        input.fill(0.0);
        target.fill(0.0);
        for &c in &pair.input {
            input[c as usize] = 1.0;
        }
        for &c in &pair.target {
            target[c as usize] = 1.0;
        }
        Ok(())
    }
}

/// Where the frames of a labelled set came from, to label the same scans another way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameRef {
    /// Recording index.
    pub recording: usize,
    /// Frame index within the kept frames.
    pub frame: usize,
}

/// KIO labels of every frame with more than 5 label pixels left (PeTra's rule), and which
/// frames those were.
pub fn kio_set(
    recordings: &[RecordingData],
    geo: &OccupancyConfig,
    cfg: &KioConfig,
) -> anyhow::Result<(SparseMaps, Vec<FrameRef>)> {
    let mut set = SparseMaps::new(geo.size_px);
    let mut refs = Vec::new();
    for (ri, rec) in recordings.iter().enumerate() {
        for (fi, f) in rec.frames.iter().enumerate() {
            let tags = &f.tags_in_laser[..f.tags_in_laser.len().min(cfg.max_tags)];
            if let Some(label) = kio_labels(&f.robot.scan, tags, geo, cfg)? {
                set.push(&geo.rasterise(&f.robot.scan)?, &label)?;
                refs.push(FrameRef { recording: ri, frame: fi });
            }
        }
    }
    Ok((set, refs))
}

/// Exact labels (beams that hit a leg) of the frames `refs`.
pub fn exact_set(
    recordings: &[RecordingData],
    refs: &[FrameRef],
    geo: &OccupancyConfig,
) -> anyhow::Result<SparseMaps> {
    let mut set = SparseMaps::new(geo.size_px);
    for r in refs {
        let f: &FrameData = &recordings[r.recording].frames[r.frame];
        let label = exact_labels(&f.robot.scan, &f.truth.scan, geo)?;
        set.push(&geo.rasterise(&f.robot.scan)?, &label)?;
    }
    Ok(set)
}

/// Bootstrap labels from the people a detector found in each frame (laser frame); frames where
/// it found nobody are dropped, as PeTra does.
pub fn bootstrap_set(
    recordings: &[RecordingData],
    detections: &[Vec<Vec<PersonEstimate>>],
    geo: &OccupancyConfig,
    cfg: &BootstrapConfig,
) -> anyhow::Result<SparseMaps> {
    let mut set = SparseMaps::new(geo.size_px);
    for (rec, dets) in recordings.iter().zip(detections) {
        for (f, people) in rec.frames.iter().zip(dets) {
            if let Some(label) = bootstrap_labels(&f.robot.scan, people, geo, cfg)? {
                set.push(&geo.rasterise(&f.robot.scan)?, &label)?;
            }
        }
    }
    Ok(set)
}
