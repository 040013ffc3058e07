//! The physical world: a scene's static shapes as rapier2d colliders, plus kinematic movers
//! (legs, pallets, boxes), and its cut at any scan height as a [`PlanarScene`].
//!
//! Each collider's `user_data` is the index of its [`ColliderInfo`] (shape, label, material and
//! vertical extent), so a query can filter by height and report what it hit. Rapier works in
//! `f32`; [`World::planar_at`] is computed from the exact `f64` geometry kept alongside.
//!
//! ```
//! use scanbench_sim::{scene::Scene, world::World};
//! use scanbench_types::{HitKind, Pose2};
//! let scene = Scene::builtin("leon_home_apartment").unwrap();
//! let mut world = World::new(&scene).unwrap();
//! let cloth = world.material_id("cloth").unwrap();
//! let leg = world.add_disc(HitKind::LeftLeg { person: 1 }, 0.06, 0.0, 0.9, cloth).unwrap();
//! world.set_mover_pose(leg, Pose2::new(2.0, 2.0, 0.0)).unwrap();
//! let plane = world.planar_at(0.20);
//! assert!(plane.discs.iter().any(|d| d.label == HitKind::LeftLeg { person: 1 }));
//! ```

use crate::plane::{Disc, MaterialId, PlanarScene, Segment};
use crate::scene::polygon::box_corners;
use crate::scene::{Geometry, Material, Scene};
use rapier2d::math::{Pose as RPose, Vector as RVec};
use rapier2d::prelude::{ColliderBuilder, PhysicsWorld, RigidBodyHandle};
use scanbench_types::{HitKind, Point2, Pose2};

mod movers;
mod types;

pub use types::{ColliderInfo, ColliderSource, MoverId, MoverPart, PartShape, WorldError};

/// A static primitive in exact geometry.
#[derive(Debug, Clone, PartialEq)]
enum Prim {
    /// Closed outline, counter-clockwise.
    Closed(Vec<Point2>),
    /// Open chain, two-sided.
    Chain(Vec<Point2>),
    Circle(Point2, f64),
    /// A lone segment as given to [`World::from_planar`].
    Seg(Point2, Point2, bool),
}

#[derive(Debug, Clone)]
struct StaticShape {
    prim: Prim,
    label: HitKind,
    material: MaterialId,
    z_min_m: f64,
    z_max_m: f64,
}

#[derive(Debug, Clone)]
struct Mover {
    label: HitKind,
    material: MaterialId,
    pose: Pose2,
    parts: Vec<MoverPart>,
    body: RigidBodyHandle,
}

/// The rapier world with exact-geometry bookkeeping.
pub struct World {
    physics: PhysicsWorld,
    materials: Vec<Material>,
    statics: Vec<StaticShape>,
    infos: Vec<ColliderInfo>,
    movers: Vec<Option<Mover>>,
    dirty: bool,
}

fn rv(p: Point2) -> RVec {
    RVec::new(p.x as f32, p.y as f32)
}

fn rpose(p: Pose2) -> RPose {
    RPose::new(RVec::new(p.x_m as f32, p.y_m as f32), p.yaw_rad as f32)
}

fn is_convex_ccw(v: &[Point2]) -> bool {
    let n = v.len();
    (0..n).all(|i| (v[(i + 1) % n] - v[i]).cross(v[(i + 2) % n] - v[(i + 1) % n]) >= 0.0)
}

/// A collider for a closed CCW outline (in whatever frame `vertices` are given).
fn closed_collider(vertices: &[Point2]) -> Option<ColliderBuilder> {
    let pts: Vec<RVec> = vertices.iter().map(|&p| rv(p)).collect();
    if is_convex_ccw(vertices) {
        ColliderBuilder::convex_hull(&pts)
    } else {
        let n = pts.len() as u32;
        let idx = (0..n).map(|i| [i, (i + 1) % n]).collect();
        Some(ColliderBuilder::polyline(pts, Some(idx)))
    }
}

fn chain_collider(points: &[Point2]) -> ColliderBuilder {
    ColliderBuilder::polyline(points.iter().map(|&p| rv(p)).collect(), None)
}

impl World {
    fn empty(materials: Vec<Material>) -> Self {
        let mut physics = PhysicsWorld::new();
        physics.gravity = RVec::ZERO;
        Self {
            physics,
            materials,
            statics: Vec::new(),
            infos: Vec::new(),
            movers: Vec::new(),
            dirty: true,
        }
    }

    /// Loads every static shape of `scene` as a static collider.
    pub fn new(scene: &Scene) -> Result<World, WorldError> {
        let mut w = Self::empty(scene.materials.clone());
        for (i, s) in scene.shapes.iter().enumerate() {
            let (prim, builder) = match &s.geometry {
                Geometry::Box { center, size_x_m, size_y_m, yaw_rad } => (
                    Prim::Closed(box_corners(*center, *size_x_m, *size_y_m, *yaw_rad).to_vec()),
                    Some(
                        ColliderBuilder::cuboid(*size_x_m as f32 / 2.0, *size_y_m as f32 / 2.0)
                            .position(rpose(Pose2::new(center.x, center.y, *yaw_rad))),
                    ),
                ),
                Geometry::Polygon { vertices } => {
                    (Prim::Closed(vertices.clone()), closed_collider(vertices))
                }
                Geometry::Polyline { points } => {
                    (Prim::Chain(points.clone()), Some(chain_collider(points)))
                }
                Geometry::Circle { center, radius_m } => (
                    Prim::Circle(*center, *radius_m),
                    Some(ColliderBuilder::ball(*radius_m as f32).translation(rv(*center))),
                ),
            };
            let builder = builder.ok_or_else(|| WorldError::InvalidGeometry {
                what: format!("shapes[{i}]"),
                field: "vertices_m".into(),
                reason: "degenerate outline".into(),
            })?;
            w.add_static(prim, builder, s.label, s.material, s.z_min_m, s.z_max_m);
        }
        w.sync();
        Ok(w)
    }

    /// A world holding exactly the primitives of `plane` (segments as segment colliders, discs
    /// as balls), visible at every height, with neutral materials for every id used. Lets the
    /// rapier caster be compared with others on arbitrary planar geometry.
    pub fn from_planar(plane: &PlanarScene) -> Result<World, WorldError> {
        let max_id = plane
            .segments
            .iter()
            .map(|s| s.material)
            .chain(plane.discs.iter().map(|d| d.material))
            .max();
        let materials = (0..=max_id.map_or(0, |m| m as usize))
            .map(|i| Material::neutral(&format!("m{i}")))
            .collect();
        let mut w = Self::empty(materials);
        for (i, s) in plane.segments.iter().enumerate() {
            if !(s.a.is_finite() && s.b.is_finite()) || s.a == s.b {
                return Err(WorldError::InvalidGeometry {
                    what: format!("segments[{i}]"),
                    field: "a, b".into(),
                    reason: "non-finite or zero-length segment".into(),
                });
            }
            let b = ColliderBuilder::segment(rv(s.a), rv(s.b));
            w.add_static(
                Prim::Seg(s.a, s.b, s.two_sided),
                b,
                s.label,
                s.material,
                f64::NEG_INFINITY,
                f64::INFINITY,
            );
        }
        for (i, d) in plane.discs.iter().enumerate() {
            if !(d.center.is_finite() && d.radius_m.is_finite() && d.radius_m > 0.0) {
                return Err(WorldError::InvalidGeometry {
                    what: format!("discs[{i}]"),
                    field: "radius_m".into(),
                    reason: "non-finite centre or radius <= 0".into(),
                });
            }
            let b = ColliderBuilder::ball(d.radius_m as f32).translation(rv(d.center));
            w.add_static(
                Prim::Circle(d.center, d.radius_m),
                b,
                d.label,
                d.material,
                f64::NEG_INFINITY,
                f64::INFINITY,
            );
        }
        w.sync();
        Ok(w)
    }

    fn add_static(
        &mut self,
        prim: Prim,
        builder: ColliderBuilder,
        label: HitKind,
        material: MaterialId,
        z_min_m: f64,
        z_max_m: f64,
    ) {
        let shape = self.statics.len();
        let info = ColliderInfo {
            source: ColliderSource::Static { shape },
            label,
            material,
            z_min_m,
            z_max_m,
        };
        let collider = builder.user_data(self.infos.len() as u128);
        self.infos.push(info);
        self.physics.insert_collider(collider, None);
        self.statics.push(StaticShape { prim, label, material, z_min_m, z_max_m });
        self.dirty = true;
    }

    /// Brings rapier's broad phase (and so its query pipeline) up to date with the movers.
    pub fn sync(&mut self) {
        if self.dirty {
            self.physics.detect_collisions(&(), &());
            self.dirty = false;
        }
    }

    /// Whether rapier's view is behind the movers (call [`World::sync`]).
    pub fn needs_sync(&self) -> bool {
        self.dirty
    }

    /// The materials, indexed by [`MaterialId`].
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The id of the material called `name`.
    pub fn material_id(&self, name: &str) -> Option<MaterialId> {
        self.materials.iter().position(|m| m.name == name).map(|i| i as MaterialId)
    }

    /// The rapier world (colliders' `user_data` index [`World::collider_info`]).
    pub fn physics(&self) -> &PhysicsWorld {
        &self.physics
    }

    /// Bookkeeping for the collider whose `user_data` is `user_data`.
    pub fn collider_info(&self, user_data: u128) -> Option<&ColliderInfo> {
        self.infos.get(usize::try_from(user_data).ok()?)
    }

    /// Every primitive whose vertical extent contains `height_m` (statics first, in scene
    /// order, then movers by id): closed outlines as counter-clockwise one-sided edges,
    /// polylines as two-sided segments, circles and disc parts as discs.
    pub fn planar_at(&self, height_m: f64) -> PlanarScene {
        let mut out = PlanarScene::default();
        self.planar_at_into(height_m, &mut out);
        out
    }

    /// [`World::planar_at`] into a reused buffer.
    pub fn planar_at_into(&self, height_m: f64, out: &mut PlanarScene) {
        out.segments.clear();
        out.discs.clear();
        let seen = |z0: f64, z1: f64| z0 <= height_m && height_m <= z1;
        for s in self.statics.iter().filter(|s| seen(s.z_min_m, s.z_max_m)) {
            match &s.prim {
                Prim::Closed(v) => push_closed(out, v.iter().copied(), s.label, s.material),
                Prim::Chain(p) => out.segments.extend(p.windows(2).map(|w| Segment {
                    a: w[0],
                    b: w[1],
                    two_sided: true,
                    label: s.label,
                    material: s.material,
                })),
                Prim::Circle(c, r) => out.discs.push(Disc {
                    center: *c,
                    radius_m: *r,
                    label: s.label,
                    material: s.material,
                }),
                Prim::Seg(a, b, two_sided) => out.segments.push(Segment {
                    a: *a,
                    b: *b,
                    two_sided: *two_sided,
                    label: s.label,
                    material: s.material,
                }),
            }
        }
        for m in self.movers.iter().flatten() {
            for part in m.parts.iter().filter(|p| seen(p.z_min_m, p.z_max_m)) {
                match &part.shape {
                    PartShape::Disc { center_in_body, radius_m } => out.discs.push(Disc {
                        center: m.pose.transform_point(*center_in_body),
                        radius_m: *radius_m,
                        label: m.label,
                        material: m.material,
                    }),
                    PartShape::Polygon { vertices_in_body } => push_closed(
                        out,
                        vertices_in_body.iter().map(|&p| m.pose.transform_point(p)),
                        m.label,
                        m.material,
                    ),
                }
            }
        }
    }
}

fn push_closed(
    out: &mut PlanarScene,
    vertices: impl Iterator<Item = Point2>,
    label: HitKind,
    material: MaterialId,
) {
    let v: Vec<Point2> = vertices.collect();
    let n = v.len();
    out.segments.extend((0..n).map(|i| Segment {
        a: v[i],
        b: v[(i + 1) % n],
        two_sided: false,
        label,
        material,
    }));
}

#[cfg(test)]
mod tests;
