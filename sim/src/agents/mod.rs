//! The moving and movable things of a scene: walking-leg people, Euro pallets, the robot's own
//! motion and odometry, and the KIO RTLS tags people carry.
//!
//! Every model here is pure Rust over the planar types of [`crate::plane`]: static obstacles come
//! in as a [`PlanarScene`](crate::plane::PlanarScene), and the agents go out as labelled
//! [`Disc`](crate::plane::Disc)s (legs) and [`Segment`](crate::plane::Segment)s (pallets). No
//! physics engine is involved, so the models step deterministically from their seeds.
//!
//! ```
//! use scanbench_sim::agents::{Crowd, Motion, Person, PersonSpec};
//! use scanbench_sim::plane::PlanarScene;
//! use scanbench_types::{Point2, Pose2};
//!
//! let walker = PersonSpec::new(0, Pose2::new(0.0, 0.0, 0.0), Motion::Waypoints {
//!     points: vec![Point2::new(3.0, 0.0)],
//!     looped: false,
//! });
//! let mut crowd = Crowd::new(vec![Person::from_spec(walker, 7)?])?;
//! let empty = PlanarScene::default();
//! crowd.validate(&empty)?;
//! for _ in 0..100 {
//!     crowd.step(0.05, &empty, None)?;
//! }
//! let truth = crowd.truth();
//! assert!(truth[0].center.x > 2.0);
//! assert_eq!(crowd.planar().len(), 2); // two leg discs
//! # Ok::<(), scanbench_sim::agents::AgentError>(())
//! ```

mod crowd;
mod error;
mod gait;
mod geom;
mod leg_guard;
mod motion;
mod odometry;
mod pallet;
mod person;
mod robot;
mod rtls;
mod social_force;

#[cfg(test)]
mod tests;

pub use crowd::{Crowd, RobotDisc};
pub use error::{AgentError, Result};
pub use gait::{BodyState, FootPhase, Gait, GaitParams, LegPair};
pub use motion::Motion;
pub use odometry::{OdometryModel, OdometryNoise};
pub use pallet::{
    EPAL_HEIGHT_M, EPAL_LENGTH_M, EPAL_WIDTH_M, Pallet, PalletLoad, PalletSpec, PalletTruth,
};
pub use person::{Person, PersonParams, PersonSpec, PersonTruth};
pub use robot::{PathFollowerConfig, Robot, RobotMotion};
pub use rtls::{Rtls, RtlsConfig, RtlsReading, RtlsTag};
pub use social_force::SocialForceParams;
