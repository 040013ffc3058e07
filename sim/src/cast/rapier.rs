//! [`RapierCaster`]: the reference caster on rapier2d's query pipeline.
//!
//! Rapier 0.36 has no stand-alone query pipeline: [`PhysicsWorld::query_pipeline_with_filter`]
//! borrows a view over the broad-phase BVH (kept current by [`World::sync`]). The view holds the
//! filter's `&dyn Fn` predicate, so it is built per scan (a handful of references, no
//! allocation) and never shared between threads. The predicate keeps the colliders whose
//! vertical extent (from the [`ColliderInfo`](crate::world::ColliderInfo) that `user_data`
//! indexes) contains the scan height; [`cast_ray_and_get_normal`] gives the normal for the
//! incidence cosine.
//!
//! Rays are cast with `solid = false`: a beam starting inside a closed shape reports where it
//! leaves it (the first edge it crosses), like the f64 reference. Rapier computes in `f32`, so
//! ranges differ from exact by up to about 5e-5 m at grazing incidence.
//!
//! [`PhysicsWorld::query_pipeline_with_filter`]: rapier2d::prelude::PhysicsWorld::query_pipeline_with_filter
//! [`cast_ray_and_get_normal`]: rapier2d::prelude::QueryPipeline::cast_ray_and_get_normal

use super::{BeamTable, CastHit, Caster};
use crate::world::World;
use rapier2d::math::Vector as RVec;
use rapier2d::prelude::{Collider, ColliderHandle, QueryFilter, Ray};
use scanbench_types::Pose2;

/// Casts every beam through rapier's query pipeline against a [`World`] at one scan height.
pub struct RapierCaster<'w> {
    world: &'w World,
    height_m: f64,
}

impl<'w> RapierCaster<'w> {
    /// Syncs `world`'s broad phase and casts at `height_m` (the sensor's scan plane height).
    pub fn new(world: &'w mut World, height_m: f64) -> Self {
        world.sync();
        Self { world, height_m }
    }

    /// Casts on a world that is already synced; `None` if movers changed since
    /// the last [`World::sync`].
    pub fn try_from_synced(world: &'w World, height_m: f64) -> Option<Self> {
        (!world.needs_sync()).then_some(Self { world, height_m })
    }

    /// The scan height, metres.
    pub fn height_m(&self) -> f64 {
        self.height_m
    }
}

impl Caster for RapierCaster<'_> {
    fn cast_scan(
        &mut self,
        sensor_in_world: Pose2,
        beams: &BeamTable,
        max_range_m: f64,
        out: &mut Vec<CastHit>,
    ) {
        out.clear();
        if !sensor_in_world.is_finite() || max_range_m.is_nan() || max_range_m <= 0.0 {
            out.resize(beams.len(), CastHit::NONE);
            return;
        }
        let world = self.world;
        let h = self.height_m;
        let predicate = |_: ColliderHandle, co: &Collider| {
            world.collider_info(co.user_data).is_some_and(|i| i.visible_at(h))
        };
        let pipeline =
            world.physics().query_pipeline_with_filter(QueryFilter::new().predicate(&predicate));
        let origin = RVec::new(sensor_in_world.x_m as f32, sensor_in_world.y_m as f32);
        let (s, c) = sensor_in_world.yaw_rad.sin_cos();
        let max_toi = max_range_m.min(f32::MAX as f64) as f32;
        for k in 0..beams.len() {
            // Beam direction in the world frame, rotated in f64 then rounded once.
            let (bc, bs) = (beams.cos()[k], beams.sin()[k]);
            let (dx, dy) = (c * bc - s * bs, s * bc + c * bs);
            let dir = RVec::new(dx as f32, dy as f32);
            let ray = Ray::new(origin, dir);
            let hit =
                pipeline.cast_ray_and_get_normal(&ray, max_toi, false).and_then(|(hd, hit)| {
                    let info = world.collider_info(world.physics().colliders.get(hd)?.user_data)?;
                    let range_m = hit.time_of_impact as f64;
                    (range_m <= max_range_m).then(|| CastHit {
                        range_m,
                        label: info.label,
                        material: info.material,
                        incidence_cos: (dir.dot(hit.normal)).abs().min(1.0),
                    })
                });
            out.push(hit.unwrap_or(CastHit::NONE));
        }
    }
}
