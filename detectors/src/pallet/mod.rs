//! The EMARO thesis' pallet pipeline on S3000 scans: the scan drawn as a 250 × 250 image,
//! region proposals, a 32 × 32 patch network scoring them (Table 5.3), NMS, the box classifier
//! (Table 5.4), the Kalman + Hungarian tracker with its track management, and the pose of a
//! tracked pallet for docking. Everything here reads scans only.

mod boxes;
mod detector;
mod image;
mod pose;
mod proposals;
mod tracker;

pub use boxes::{PxBox, ScoredBox, nms};
pub use detector::{
    DetectorConfig, PalletClassifier, PalletDetector, classifier_config, classifier_input,
    crop_batch, patch_net_config, softmax_p1,
};
pub use image::{ImageConfig, ScanImage, rotate_px};
pub use pose::{PALLET_LONG_M, PALLET_SHORT_M, PalletPose, estimate_pose, shown_track_poses};
pub use proposals::{ProposalConfig, propose, window_points};
pub use tracker::{PalletTracker, StepEvents, TrackState, TrackerConfig};
