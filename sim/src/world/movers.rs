//! Kinematic movers: legs, pallet blocks, boxes.

use super::{ColliderInfo, ColliderSource, MoverId, MoverPart, PartShape, WorldError};
use super::{Mover, World, closed_collider, rpose, rv};
use crate::plane::MaterialId;
use crate::scene::polygon::{self_intersection, signed_area2};
use rapier2d::prelude::{ColliderBuilder, RigidBodyBuilder};
use scanbench_types::{HitKind, Point2, Pose2};

impl World {
    /// Adds a kinematic mover made of `parts`, all labelled `label`, at the identity pose.
    pub fn add_mover(
        &mut self,
        label: HitKind,
        material: MaterialId,
        parts: Vec<MoverPart>,
    ) -> Result<MoverId, WorldError> {
        let id = MoverId(self.movers.len() as u32);
        let what = || format!("mover {} ({label:?})", id.0);
        let bad = |field: &str, reason: String| WorldError::InvalidGeometry {
            what: what(),
            field: field.into(),
            reason,
        };
        if parts.is_empty() {
            return Err(bad("parts", "a mover needs at least one part".into()));
        }
        let mut parts = parts;
        let mut builders = Vec::with_capacity(parts.len());
        for (k, part) in parts.iter_mut().enumerate() {
            if !(part.z_min_m.is_finite()
                && part.z_max_m.is_finite()
                && part.z_min_m <= part.z_max_m)
            {
                return Err(bad(
                    &format!("parts[{k}].z_min_m"),
                    format!("need finite z_min_m {} <= z_max_m {}", part.z_min_m, part.z_max_m),
                ));
            }
            let builder = match &mut part.shape {
                PartShape::Disc { center_in_body, radius_m } => {
                    if !(center_in_body.is_finite() && radius_m.is_finite() && *radius_m > 0.0) {
                        return Err(bad(
                            &format!("parts[{k}].radius_m"),
                            format!("need a finite centre and radius > 0, got {radius_m}"),
                        ));
                    }
                    ColliderBuilder::ball(*radius_m as f32).translation(rv(*center_in_body))
                }
                PartShape::Polygon { vertices_in_body: v } => {
                    let field = format!("parts[{k}].vertices_in_body");
                    if v.len() < 3 || v.iter().any(|p| !p.is_finite()) {
                        return Err(bad(&field, "need at least 3 finite vertices".into()));
                    }
                    let a2 = signed_area2(v);
                    if a2.abs() < 2e-8 {
                        return Err(bad(&field, "zero-size polygon".into()));
                    }
                    if self_intersection(v).is_some() {
                        return Err(bad(&field, "self-intersecting polygon".into()));
                    }
                    if a2 < 0.0 {
                        v.reverse();
                    }
                    closed_collider(v).ok_or_else(|| bad(&field, "degenerate outline".into()))?
                }
            };
            builders.push(builder);
        }
        let body = self.physics.insert_body(RigidBodyBuilder::kinematic_position_based());
        for (k, (builder, part)) in builders.into_iter().zip(&parts).enumerate() {
            let info = ColliderInfo {
                source: ColliderSource::Mover { mover: id, part: k },
                label,
                material,
                z_min_m: part.z_min_m,
                z_max_m: part.z_max_m,
            };
            let collider = builder.user_data(self.infos.len() as u128);
            self.infos.push(info);
            self.physics.insert_collider(collider, Some(body));
        }
        self.movers.push(Some(Mover { label, material, pose: Pose2::IDENTITY, parts, body }));
        self.dirty = true;
        Ok(id)
    }

    /// Adds a disc mover (a leg) of `radius_m` spanning `z_min_m..z_max_m`.
    pub fn add_disc(
        &mut self,
        label: HitKind,
        radius_m: f64,
        z_min_m: f64,
        z_max_m: f64,
        material: MaterialId,
    ) -> Result<MoverId, WorldError> {
        let shape = PartShape::Disc { center_in_body: Point2::new(0.0, 0.0), radius_m };
        self.add_mover(label, material, vec![MoverPart { shape, z_min_m, z_max_m }])
    }

    /// Adds a polygon mover (a pallet block, a box) with vertices in its body frame.
    pub fn add_polygon(
        &mut self,
        label: HitKind,
        vertices_in_body: &[Point2],
        z_min_m: f64,
        z_max_m: f64,
        material: MaterialId,
    ) -> Result<MoverId, WorldError> {
        let shape = PartShape::Polygon { vertices_in_body: vertices_in_body.to_vec() };
        self.add_mover(label, material, vec![MoverPart { shape, z_min_m, z_max_m }])
    }

    /// Moves a mover (teleports its kinematic body). Call [`World::sync`] (or build a
    /// [`crate::cast::rapier::RapierCaster`], which does) before querying rapier again.
    pub fn set_mover_pose(&mut self, id: MoverId, pose_in_world: Pose2) -> Result<(), WorldError> {
        if !pose_in_world.is_finite() {
            return Err(WorldError::InvalidGeometry {
                what: format!("mover {}", id.0),
                field: "pose_in_world".into(),
                reason: format!("{pose_in_world:?} is not finite"),
            });
        }
        let m = self
            .movers
            .get_mut(id.0 as usize)
            .and_then(Option::as_mut)
            .ok_or(WorldError::UnknownMover(id))?;
        m.pose = pose_in_world;
        if let Some(body) = self.physics.bodies.get_mut(m.body) {
            body.set_position(rpose(pose_in_world), true);
        }
        self.dirty = true;
        Ok(())
    }

    /// The current pose of a mover.
    pub fn mover_pose(&self, id: MoverId) -> Option<Pose2> {
        self.movers.get(id.0 as usize)?.as_ref().map(|m| m.pose)
    }

    /// Removes a mover and its colliders.
    pub fn remove_mover(&mut self, id: MoverId) -> Result<(), WorldError> {
        let m = self
            .movers
            .get_mut(id.0 as usize)
            .and_then(Option::take)
            .ok_or(WorldError::UnknownMover(id))?;
        self.physics.remove_body(m.body);
        self.dirty = true;
        Ok(())
    }
}
