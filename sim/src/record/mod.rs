//! Running a [`Scenario`] into frames: people via [`Crowd`], robot motion with noisy odometry,
//! RTLS at 10 Hz and the scan through the [`FastCaster`], at the sensor's rate.
//!
//! ```
//! use scanbench_sim::{record::Simulator, scenario::Scenario};
//! let src = r#"
//! scene = "leon_home_corridor"
//! seed = 3
//! frames = 4
//! rtls = true
//! robot = { mount = "x0_3" }
//! sensor = { preset = "urg-04lx", mount = "front_laser" }
//! [[people]]
//! id = 1
//! start = "p1"
//! tagged = true
//! "#;
//! let mut sim = Simulator::new(&Scenario::from_toml_str(src, "demo").unwrap()).unwrap();
//! let frames: Vec<_> = sim.by_ref().collect::<Result<_, _>>().unwrap();
//! assert_eq!(frames.len(), 4);
//! assert!(frames[0].truth.scan.beams.iter().any(|b| b.hit.person() == Some(1)));
//! assert_eq!(frames[0].robot.scan.ranges.len(), 682);
//! ```

mod frame;

pub use frame::{Frame, RobotSide, TruthSide};

use crate::agents::{Crowd, Pallet, PalletTruth, Person, Robot, RobotDisc, Rtls, RtlsConfig};
use crate::cast::fast::FastCaster;
use crate::lidar::{Lidar, ScanBuffers};
use crate::plane::{Disc, PlanarScene};
use crate::scenario::{Resolved, Result, Scenario, ScenarioError, derive_seed};
use crate::world::World;
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Steps one scenario frame by frame; an [`Iterator`] of `Result<Frame>`.
pub struct Simulator {
    resolved: Resolved,
    crowd: Crowd,
    robot: Robot,
    rtls: Option<Rtls>,
    lidar: Lidar,
    caster: FastCaster,
    static_discs: Vec<Disc>,
    discs: Vec<Disc>,
    pallets: Vec<PalletTruth>,
    noise_rng: StdRng,
    buffers: ScanBuffers,
    dt_s: f64,
    next: u32,
}

impl Simulator {
    /// Validates `scenario` (see [`Scenario::resolve`]) and builds every model.
    pub fn new(scenario: &Scenario) -> Result<Simulator> {
        Self::from_resolved(scenario.resolve()?)
    }

    /// Builds the models of an already validated scenario.
    pub fn from_resolved(resolved: Resolved) -> Result<Simulator> {
        use crate::scenario::stream as s;
        let seed = resolved.scenario.seed;
        let world = World::new(&resolved.scene)?;
        let lidar = Lidar::new(resolved.lidar.clone())?.with_materials(world.materials());
        let height_m = resolved.lidar.height_m;
        let mut plane: PlanarScene = world.planar_at(height_m);
        let pallet_material = world.material_id("pallet_wood").unwrap_or(0);
        let mut pallets = Vec::new();
        for (i, spec) in resolved.pallets.iter().enumerate() {
            let place = format!("pallets[{i}]");
            let p: Pallet = spec
                .build()
                .map_err(ScenarioError::agent(place.clone()))?
                .with_material(pallet_material);
            plane.segments.extend(p.segments_at(height_m).map_err(ScenarioError::agent(place))?);
            pallets.push(p.truth());
        }
        pallets.sort_by_key(|p| p.id);
        let leg_material = world.material_id("cloth").unwrap_or(0);
        let people = resolved
            .people
            .iter()
            .zip(&resolved.person_seeds)
            .map(|(spec, &seed)| Person::from_spec(spec.clone(), seed))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(ScenarioError::agent("people"))?;
        let crowd = Crowd::new(people)
            .map_err(ScenarioError::agent("people"))?
            .with_leg_material(leg_material);
        let robot = Robot::new(
            resolved.robot_start,
            resolved.robot_motion.clone(),
            resolved.odometry_noise,
            derive_seed(seed, s::ROBOT),
        )
        .map_err(ScenarioError::agent("robot"))?;
        let rtls = if resolved.scenario.rtls {
            let b = resolved.scene.bounds;
            let r = Rtls::new(
                RtlsConfig::default(),
                resolved.tags.clone(),
                b.min,
                b.max,
                derive_seed(seed, s::RTLS),
            )
            .map_err(ScenarioError::agent("rtls"))?;
            Some(r)
        } else {
            None
        };
        let static_discs = std::mem::take(&mut plane.discs);
        let mut caster = FastCaster::new();
        caster.set_scene(&plane);
        let dt_s = 1.0 / resolved.lidar.rate_hz;
        Ok(Simulator {
            crowd,
            robot,
            rtls,
            lidar,
            caster,
            discs: static_discs.clone(),
            static_discs,
            pallets,
            noise_rng: StdRng::seed_from_u64(derive_seed(seed, s::LIDAR)),
            buffers: ScanBuffers::default(),
            dt_s,
            next: 0,
            resolved,
        })
    }

    /// The validated scenario.
    pub fn resolved(&self) -> &Resolved {
        &self.resolved
    }

    /// The sensor.
    pub fn lidar(&self) -> &Lidar {
        &self.lidar
    }

    /// Total number of frames.
    pub fn frame_count(&self) -> u32 {
        self.resolved.frames
    }

    /// Time between frames, seconds (one sensor period).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The next frame, or `None` after the last. Frame 0 is the initial state at t = 0; every
    /// later frame first advances robot and people by one sensor period.
    pub fn next_frame(&mut self) -> Result<Option<Frame>> {
        if self.next >= self.resolved.frames {
            return Ok(None);
        }
        let index = self.next;
        if index > 0 {
            self.robot.step(self.dt_s).map_err(ScenarioError::agent("robot"))?;
            let disc = RobotDisc {
                pose_in_world: self.robot.pose_in_world(),
                radius_m: self.resolved.robot_radius_m,
            };
            self.crowd
                .step(self.dt_s, &self.resolved.obstacles, Some(disc))
                .map_err(ScenarioError::agent("people"))?;
        }
        let stamp_s = f64::from(index) * self.dt_s;
        let robot_pose = self.robot.pose_in_world();
        let sensor_pose = robot_pose.compose(&self.resolved.sensor_in_base);
        self.discs.truncate(self.static_discs.len());
        self.discs.extend(self.crowd.planar());
        self.caster.set_discs(&self.discs);
        self.lidar.scan_into(
            &mut self.caster,
            sensor_pose,
            stamp_s,
            &mut self.noise_rng,
            &mut self.buffers,
        );
        let scan = self.buffers.scan.clone().unwrap_or_else(|| self.lidar.empty_scan(stamp_s));
        let people = self.crowd.truth();
        let rtls = match &mut self.rtls {
            Some(r) => r.poll(stamp_s, &people).map_err(ScenarioError::agent("rtls"))?,
            None => Vec::new(),
        };
        let mut odometry = self.robot.odometry();
        odometry.stamp_s = stamp_s;
        self.next += 1;
        Ok(Some(Frame {
            index,
            stamp_s,
            robot: RobotSide { scan, odometry },
            truth: TruthSide {
                robot_pose_in_world: robot_pose,
                sensor_pose_in_world: sensor_pose,
                scan: self.buffers.truth.clone(),
                people,
                pallets: self.pallets.clone(),
            },
            rtls,
        }))
    }
}

impl Iterator for Simulator {
    type Item = Result<Frame>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_frame().transpose()
    }
}

#[cfg(test)]
mod tests;
