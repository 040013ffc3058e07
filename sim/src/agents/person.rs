//! A person: two legs driven by a gait, a body driven by the social force model, and a motion
//! mode that says where to go.

use super::error::{Result, check_range};
use super::gait::{BodyState, Gait, GaitParams, LegPair};
use super::motion::{Motion, Navigator};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use scanbench_types::{Point2, Pose2};

/// A person's fixed parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonParams {
    /// Gait and leg geometry.
    pub gait: GaitParams,
    /// Desired walking speed `v0`, m/s.
    pub desired_speed_mps: f64,
}

impl PersonParams {
    /// Draws a person: [`GaitParams::draw`] and a desired speed from Helbing & Molnár's
    /// N(1.34, 0.26²) m/s, clipped to 1.0-1.5 m/s.
    pub fn draw(rng: &mut StdRng) -> Self {
        let gait = GaitParams::draw(rng);
        let speed: f64 = Normal::new(1.34, 0.26).map_or(1.34, |n| n.sample(rng));
        Self { gait, desired_speed_mps: speed.clamp(1.0, 1.5) }
    }

    /// Checks every field.
    pub fn validate(&self, model: &str) -> Result<()> {
        self.gait.validate(model)?;
        check_range(model, "desired_speed_mps", self.desired_speed_mps, 0.0, 3.0, "0..=3 m/s")
    }
}

/// How to create a person.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonSpec {
    /// Person id (the `person` of the leg labels).
    pub id: u32,
    /// Start position and facing, world.
    pub start: Pose2,
    /// Motion mode.
    pub motion: Motion,
    /// Fixed parameters; drawn from the seed when `None`.
    #[serde(default)]
    pub params: Option<PersonParams>,
}

impl PersonSpec {
    /// A person with parameters drawn from the seed.
    pub fn new(id: u32, start: Pose2, motion: Motion) -> Self {
        Self { id, start, motion, params: None }
    }
}

/// Exact ground truth of one person at one instant.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PersonTruth {
    /// Person id.
    pub id: u32,
    /// Body centre, world, metres.
    pub center: Point2,
    /// Body velocity, world, m/s.
    pub velocity: Point2,
    /// Left leg centre at the scan height, world, metres.
    pub left_leg: Point2,
    /// Right leg centre at the scan height, world, metres.
    pub right_leg: Point2,
    /// Leg radius, metres.
    pub leg_radius_m: f64,
}

/// A seed for stream `stream` of a person seeded with `seed` (SplitMix64 finaliser).
pub(crate) fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One person of a [`Crowd`](super::Crowd).
#[derive(Debug)]
pub struct Person {
    pub(crate) id: u32,
    pub(crate) params: PersonParams,
    pub(crate) body: BodyState,
    pub(crate) gait: Gait,
    pub(crate) nav: Navigator,
    /// The accepted (invariant-checked) leg centres.
    pub(crate) legs: LegPair,
    /// Desired velocity of the current step, world, m/s.
    pub(crate) desired_velocity: Point2,
}

impl Person {
    /// Builds a person; `seed` draws the parameters (when the spec has none), the sway phases
    /// and the random goals.
    pub fn from_spec(spec: PersonSpec, seed: u64) -> Result<Self> {
        let model = format!("person {}", spec.id);
        if !spec.start.is_finite() {
            return Err(super::AgentError::InvalidParameter {
                model,
                name: "start",
                value: f64::NAN,
                reason: "start pose must be finite",
            });
        }
        spec.motion.validate(spec.id)?;
        let mut rng = StdRng::seed_from_u64(derive_seed(seed, 1));
        let params = spec.params.unwrap_or_else(|| PersonParams::draw(&mut rng));
        params.validate(&model)?;
        let body = BodyState {
            position: spec.start.translation(),
            heading_rad: spec.start.yaw_rad,
            velocity: Point2::default(),
        };
        let gait = Gait::new(params.gait, &body, derive_seed(seed, 2))?;
        Ok(Self {
            id: spec.id,
            params,
            body,
            legs: gait.legs(),
            gait,
            nav: Navigator::new(spec.motion, derive_seed(seed, 3)),
            desired_velocity: Point2::default(),
        })
    }

    /// Person id.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Fixed parameters.
    pub fn params(&self) -> &PersonParams {
        &self.params
    }

    /// Motion mode.
    pub fn motion(&self) -> &Motion {
        self.nav.motion()
    }

    /// Body state (centre, heading, velocity).
    pub fn body(&self) -> &BodyState {
        &self.body
    }

    /// The gait (phases, steps taken).
    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// Leg centres, world, metres.
    pub fn legs(&self) -> LegPair {
        self.legs
    }

    /// Exact ground truth now.
    pub fn truth(&self) -> PersonTruth {
        PersonTruth {
            id: self.id,
            center: self.body.position,
            velocity: self.body.velocity,
            left_leg: self.legs.left,
            right_leg: self.legs.right,
            leg_radius_m: self.params.gait.leg_radius_m,
        }
    }
}
