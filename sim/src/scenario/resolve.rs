//! Validation: a [`Scenario`] checked against its scene and turned into the concrete inputs of
//! the agent models and the sensor.

use super::error::{Result, ScenarioError};
use super::{PersonMotion, Place, RobotMotionSpec, Scenario, derive_seed, spawn};
use crate::agents::{
    Crowd, Motion, OdometryNoise, PalletSpec, Person, PersonSpec, RobotMotion, RtlsConfig, RtlsTag,
};
use crate::lidar::LidarConfig;
use crate::plane::PlanarScene;
use crate::scene::Scene;
use crate::world::World;
use scanbench_types::{Point2, Pose2};

/// Height of the plane people avoid obstacles in (their legs, 20 cm).
pub const LEG_PLANE_HEIGHT_M: f64 = 0.20;

/// Seed streams of one scenario (see [`derive_seed`]).
pub(crate) mod stream {
    pub const PERSON: u64 = 1 << 32;
    pub const ROBOT: u64 = 2;
    pub const RTLS: u64 = 3;
    pub const LIDAR: u64 = 4;
    pub const SPAWN: u64 = 5;
}

/// A validated scenario: the scene and every model input, resolved to coordinates.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// The scenario as given.
    pub scenario: Scenario,
    /// Its scene.
    pub scene: Scene,
    /// The sensor (scan height from the mount, noise as asked).
    pub lidar: LidarConfig,
    /// Sensor frame in `base_link`.
    pub sensor_in_base: Pose2,
    /// Number of frames.
    pub frames: u32,
    /// Robot start.
    pub robot_start: Pose2,
    /// Robot motion with coordinates.
    pub robot_motion: RobotMotion,
    /// Odometry noise.
    pub odometry_noise: OdometryNoise,
    /// Robot footprint radius, metres.
    pub robot_radius_m: f64,
    /// Every person (listed ones, then the crowd's), in id order.
    pub people: Vec<PersonSpec>,
    /// Per-person model seeds, parallel to `people`.
    pub person_seeds: Vec<u64>,
    /// RTLS tags (empty when the RTLS is off).
    pub tags: Vec<RtlsTag>,
    /// Pallets.
    pub pallets: Vec<PalletSpec>,
    /// Static obstacles people avoid (walls and furniture at leg height, pallet outlines).
    pub obstacles: PlanarScene,
}

fn unknown(place: String, what: &'static str, name: &str, names: Vec<&str>) -> ScenarioError {
    ScenarioError::Unknown { place, what, name: name.to_string(), available: names.join(", ") }
}

fn point(scene: &Scene, place: &Place, at: &str) -> Result<Point2> {
    let p = match place {
        Place::Named(name) => match scene.waypoint(name) {
            Some(w) => w.position,
            None => {
                let names = scene.waypoints.iter().map(|w| w.name.as_str()).collect();
                return Err(unknown(at.to_string(), "waypoint", name, names));
            }
        },
        Place::At([x, y]) => Point2::new(*x, *y),
    };
    if !p.is_finite() {
        return Err(ScenarioError::invalid(at, "coordinates must be finite"));
    }
    if !scene.bounds.contains(p, 0.0) {
        let b = scene.bounds;
        return Err(ScenarioError::invalid(
            at,
            format!(
                "({}, {}) is outside the map ({}, {})-({}, {}) of scene `{}`",
                p.x, p.y, b.min.x, b.min.y, b.max.x, b.max.y, scene.name
            ),
        ));
    }
    Ok(p)
}

fn room_polygon(scene: &Scene, room: &str, at: &str) -> Result<Vec<Point2>> {
    match scene.room(room) {
        Some(r) => Ok(r.polygon.clone()),
        None => {
            let names = scene.rooms.iter().map(|r| r.name.as_str()).collect();
            Err(unknown(at.to_string(), "room", room, names))
        }
    }
}

fn person_motion(scene: &Scene, m: &PersonMotion, at: &str) -> Result<Motion> {
    Ok(match m {
        PersonMotion::Standing => Motion::Standing,
        PersonMotion::Waypoints { points, looped } => {
            if points.is_empty() {
                return Err(ScenarioError::invalid(format!("{at}.points"), "empty route"));
            }
            let points = points
                .iter()
                .enumerate()
                .map(|(k, p)| point(scene, p, &format!("{at}.points[{k}]")))
                .collect::<Result<_>>()?;
            Motion::Waypoints { points, looped: *looped }
        }
        PersonMotion::RandomGoals { room, min_pause_s, max_pause_s } => Motion::RandomGoals {
            room: room_polygon(scene, room, &format!("{at}.room"))?,
            min_pause_s: *min_pause_s,
            max_pause_s: *max_pause_s,
        },
    })
}

impl Scenario {
    /// Checks everything against the scene and resolves names to coordinates. Nothing is
    /// simulated; the people's start legs are checked against walls, furniture and each other.
    pub fn resolve(&self) -> Result<Resolved> {
        let scene = Scene::from_name_or_path(&self.scene)?;
        let lidar = self.sensor_config(&scene)?;
        let frames = self.frame_count(lidar.rate_hz)?;
        let (robot_start, robot_motion) = self.robot_motion(&scene)?;
        let r = &self.robot;
        if !(r.radius_m.is_finite() && (0.0..=2.0).contains(&r.radius_m)) {
            return Err(ScenarioError::invalid("robot.radius_m", "must be within 0..=2 m"));
        }
        let odometry_noise = r.odometry_noise.unwrap_or_default();
        odometry_noise.validate().map_err(ScenarioError::agent("robot.odometry_noise"))?;
        let sensor_in_base =
            scene.sensor_mount(&self.sensor.mount).map_or(Pose2::IDENTITY, |m| m.pose_in_base);

        for (i, p) in self.pallets.iter().enumerate() {
            p.build().map_err(ScenarioError::agent(format!("pallets[{i}]")))?;
            if !scene.bounds.contains(p.pose_in_world.translation(), 0.0) {
                return Err(ScenarioError::invalid(
                    format!("pallets[{i}].pose_in_world"),
                    format!("pallet centre is outside the map of scene `{}`", scene.name),
                ));
            }
        }
        let world = World::new(&scene)?;
        let mut obstacles = world.planar_at(LEG_PLANE_HEIGHT_M);
        for p in &self.pallets {
            let pallet = p.build().map_err(ScenarioError::agent("pallets"))?;
            let fp = pallet.footprint();
            obstacles.segments.extend((0..4).map(|k| crate::plane::Segment {
                a: fp[k],
                b: fp[(k + 1) % 4],
                two_sided: false,
                label: scanbench_types::HitKind::Pallet { pallet: p.id },
                material: 0,
            }));
        }

        let (people, tagged) = self.people_specs(&scene, &obstacles, robot_start)?;
        let max_tags = RtlsConfig::default().max_tags;
        if tagged.len() > max_tags {
            return Err(ScenarioError::invalid(
                "people",
                format!(
                    "{} tagged people (ids {:?}) but the KIO RTLS has only {max_tags} tags",
                    tagged.len(),
                    tagged
                ),
            ));
        }
        if !tagged.is_empty() && !self.rtls {
            return Err(ScenarioError::invalid(
                "rtls",
                format!("people {tagged:?} carry tags but `rtls` is off"),
            ));
        }
        let tags = if self.rtls {
            tagged
                .iter()
                .enumerate()
                .map(|(k, &person)| RtlsTag { tag_id: k as u32 + 1, person })
                .collect()
        } else {
            Vec::new()
        };
        let person_seeds: Vec<u64> = people
            .iter()
            .map(|p| derive_seed(self.seed, stream::PERSON + u64::from(p.id)))
            .collect();
        let built = people
            .iter()
            .zip(&person_seeds)
            .map(|(spec, &seed)| Person::from_spec(spec.clone(), seed))
            .collect::<std::result::Result<Vec<_>, _>>()
            .map_err(ScenarioError::agent("people"))?;
        let crowd = Crowd::new(built).map_err(ScenarioError::agent("people"))?;
        crowd.validate(&obstacles).map_err(ScenarioError::agent("people"))?;

        Ok(Resolved {
            scenario: self.clone(),
            scene,
            lidar,
            sensor_in_base,
            frames,
            robot_start,
            robot_motion,
            odometry_noise,
            robot_radius_m: r.radius_m,
            people,
            person_seeds,
            tags,
            pallets: self.pallets.clone(),
            obstacles,
        })
    }

    fn sensor_config(&self, scene: &Scene) -> Result<LidarConfig> {
        let mut cfg = LidarConfig::preset(&self.sensor.preset)?;
        let Some(mount) = scene.sensor_mount(&self.sensor.mount) else {
            let names = scene.sensor_mounts.iter().map(|m| m.name.as_str()).collect();
            return Err(unknown("sensor.mount".into(), "sensor mount", &self.sensor.mount, names));
        };
        cfg.height_m = mount.height_m;
        if !self.sensor.noise {
            cfg = cfg.without_noise();
        }
        cfg.validate()?;
        Ok(cfg)
    }

    fn frame_count(&self, rate_hz: f64) -> Result<u32> {
        let frames = match (self.duration_s, self.frames) {
            (Some(_), Some(_)) => {
                return Err(ScenarioError::invalid(
                    "duration_s",
                    "give either `duration_s` or `frames`, not both",
                ));
            }
            (None, None) => {
                return Err(ScenarioError::invalid("duration_s", "give `duration_s` or `frames`"));
            }
            (Some(d), None) => {
                if !(d.is_finite() && d > 0.0) {
                    return Err(ScenarioError::invalid("duration_s", format!("{d} s must be > 0")));
                }
                let n = (d * rate_hz).round();
                if n > f64::from(u32::MAX) {
                    return Err(ScenarioError::invalid("duration_s", "too long"));
                }
                n as u32
            }
            (None, Some(f)) => f,
        };
        if frames == 0 {
            return Err(ScenarioError::invalid(
                if self.frames.is_some() { "frames" } else { "duration_s" },
                "zero frames: the recording would be empty",
            ));
        }
        Ok(frames)
    }

    fn robot_motion(&self, scene: &Scene) -> Result<(Pose2, RobotMotion)> {
        let r = &self.robot;
        let start = match (&r.mount, &r.pose) {
            (Some(m), None) => match scene.robot_mount(m) {
                Some(mount) => mount.pose_in_world,
                None => {
                    let names = scene.robot_mounts.iter().map(|m| m.name.as_str()).collect();
                    return Err(unknown("robot.mount".into(), "robot mount", m, names));
                }
            },
            (None, Some(p)) => {
                if !p.is_finite() {
                    return Err(ScenarioError::invalid("robot.pose", "must be finite"));
                }
                *p
            }
            _ => {
                return Err(ScenarioError::invalid("robot", "give exactly one of `mount`, `pose`"));
            }
        };
        point(scene, &Place::At([start.x_m, start.y_m]), "robot.pose")?;
        let motion = match &r.motion {
            RobotMotionSpec::Still => RobotMotion::Still,
            RobotMotionSpec::Path { waypoints, speed_mps } => {
                if waypoints.is_empty() {
                    return Err(ScenarioError::invalid("robot.motion.waypoints", "empty path"));
                }
                let waypoints = waypoints
                    .iter()
                    .enumerate()
                    .map(|(k, p)| point(scene, p, &format!("robot.motion.waypoints[{k}]")))
                    .collect::<Result<_>>()?;
                RobotMotion::Path { waypoints, speed_mps: *speed_mps }
            }
        };
        Ok((start, motion))
    }

    /// Person specs in id order and the ids of tagged people.
    fn people_specs(
        &self,
        scene: &Scene,
        obstacles: &PlanarScene,
        robot_start: Pose2,
    ) -> Result<(Vec<PersonSpec>, Vec<u32>)> {
        let mut specs = Vec::new();
        let mut tagged = Vec::new();
        for (i, p) in self.people.iter().enumerate() {
            let at = format!("people[{i}]");
            let start = point(scene, &p.start, &format!("{at}.start"))?;
            if !p.yaw_rad.is_finite() {
                return Err(ScenarioError::invalid(format!("{at}.yaw_rad"), "must be finite"));
            }
            let motion = person_motion(scene, &p.motion, &format!("{at}.motion"))?;
            motion.validate(p.id).map_err(ScenarioError::agent(at.clone()))?;
            specs.push(PersonSpec::new(p.id, Pose2::new(start.x, start.y, p.yaw_rad), motion));
            if p.tagged {
                tagged.push(p.id);
            }
        }
        if let Some(c) = &self.crowd {
            let room = room_polygon(scene, &c.room, "crowd.room")?;
            if c.tagged > c.count {
                return Err(ScenarioError::invalid(
                    "crowd.tagged",
                    format!("{} tagged of only {} people", c.tagged, c.count),
                ));
            }
            let area = scene
                .spawn_areas
                .iter()
                .find(|a| a.room.as_deref() == Some(c.room.as_str()))
                .map_or_else(|| room.clone(), |a| a.polygon.clone());
            let taken: Vec<Point2> = specs.iter().map(|s| s.start.translation()).collect();
            let spots = spawn::free_spots(
                &area,
                obstacles,
                &taken,
                robot_start.translation(),
                c.count as usize,
                derive_seed(self.seed, stream::SPAWN),
            )
            .ok_or_else(|| {
                ScenarioError::invalid(
                    "crowd.count",
                    format!("cannot place {} people in room `{}`", c.count, c.room),
                )
            })?;
            let first_id = specs.iter().map(|s| s.id.saturating_add(1)).max().unwrap_or(1);
            for (k, spot) in spots.into_iter().enumerate() {
                let id = first_id + k as u32;
                let motion = if c.walking {
                    Motion::RandomGoals { room: room.clone(), min_pause_s: 0.5, max_pause_s: 3.0 }
                } else {
                    Motion::Standing
                };
                specs.push(PersonSpec::new(id, spot, motion));
                if (k as u32) < c.tagged {
                    tagged.push(id);
                }
            }
        }
        specs.sort_by_key(|s| s.id);
        if let Some(w) = specs.windows(2).find(|w| w[0].id == w[1].id) {
            return Err(ScenarioError::invalid(
                "people",
                format!("duplicate person id {}", w[0].id),
            ));
        }
        Ok((specs, tagged))
    }
}
