//! PeTra's bootstrapping refit, end to end, in simulation (Álvarez-Aparicio et al.):
//!
//! 1. simulate `petra_v1` with KIO RTLS tags and label it with the `kio` labeller;
//! 2. train CNN_KIO on it (80/20 split);
//! 3. run PeTra with CNN_KIO over `petra_v2` and label it with the `bootstrap` labeller;
//! 4. refit CNN_bootstrapping on those labels;
//! 5. train CNN_exact on exact labels of the same scans as CNN_KIO (the upper bound the paper
//!    could not have), and run the geometric baseline;
//! 6. evaluate everything on `corridor_eval` (PeTra protocol, AP, tracking), with the published
//!    PeTra models as reference rows when `../shared/petra_models` is there;
//! 7. write tables, plots and a report.

mod ablation;
mod data;
mod evaluate;
mod labels;
mod preset;
pub(crate) mod report;
mod run;
mod train;

#[cfg(test)]
mod tests;

pub use ablation::{AblationRow, run_ablation};
pub use data::{FrameData, FrameTruth, RecordingData, RobotView, TagSample, TruthPerson, simulate};
pub use evaluate::{CnnDetector, Detected, EvalConfig, EvalOutcome, PeopleDetector, evaluate};
pub use labels::{FrameRef, SparseMaps, SparsePair, bootstrap_set, exact_set, kio_set};
pub use preset::{Preset, PresetConfig, Schedule, SetSize};
pub use report::{KpiRow, kpi_table, paper_rows};
pub use run::{Options, SeedResult, cnn_detector, run};
pub use train::{PixelScores, TrainedCnn, pixel_scores, train_cnn, train_config};
