//! Checks a parsed [`SceneFile`] and resolves it into a [`Scene`].

use super::Scene;
use super::error::{LineCol, SceneError};
use super::polygon::{self, signed_area2};
use super::spec::{KindSpec, RegionSpec, SceneFile, ShapeSpec};
use super::types::{
    Bounds, Geometry, Material, Region, RobotMount, SceneShape, SensorMount, Waypoint,
};
use crate::lidar::LidarConfig;
use crate::plane::MaterialId;
use scanbench_types::{HitKind, Point2, Pose2};
use std::collections::BTreeSet;
use toml::Spanned;

/// Slack for "inside the bounds" checks, metres.
const BOUNDS_TOLERANCE_M: f64 = 1e-6;
/// Smallest polygon area accepted, m².
const MIN_AREA_M2: f64 = 1e-8;

type Result<T> = std::result::Result<T, SceneError>;

/// Builds errors for one table entry.
struct Ctx<'a> {
    origin: &'a str,
    location: Option<LineCol>,
    place: String,
}

impl Ctx<'_> {
    fn err(&self, field: &str, reason: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            origin: self.origin.to_string(),
            location: self.location,
            place: self.place.clone(),
            field: field.to_string(),
            reason: reason.into(),
        }
    }

    fn finite(&self, field: &str, v: f64) -> Result<f64> {
        if v.is_finite() { Ok(v) } else { Err(self.err(field, format!("{v} is not finite"))) }
    }

    fn positive(&self, field: &str, v: f64) -> Result<f64> {
        let v = self.finite(field, v)?;
        if v > 0.0 { Ok(v) } else { Err(self.err(field, format!("{v} must be > 0 (zero size)"))) }
    }

    fn unit(&self, field: &str, v: f64) -> Result<f64> {
        let v = self.finite(field, v)?;
        if (0.0..=1.0).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(field, format!("{v} is outside 0..1")))
        }
    }

    fn point(&self, field: &str, p: [f64; 2]) -> Result<Point2> {
        let q = Point2::new(p[0], p[1]);
        if q.is_finite() {
            Ok(q)
        } else {
            Err(self.err(field, format!("[{}, {}] is not finite", p[0], p[1])))
        }
    }

    fn points(&self, field: &str, ps: &[[f64; 2]]) -> Result<Vec<Point2>> {
        ps.iter().enumerate().map(|(i, &p)| self.point(&format!("{field}[{i}]"), p)).collect()
    }

    fn inside(&self, field: &str, bounds: &Bounds, ps: &[Point2]) -> Result<()> {
        match ps.iter().position(|&p| !bounds.contains(p, BOUNDS_TOLERANCE_M)) {
            None => Ok(()),
            Some(i) => Err(self.err(
                field,
                format!(
                    "point ({}, {}) lies outside the scene bounds [{}, {}, {}, {}]",
                    ps[i].x, ps[i].y, bounds.min.x, bounds.min.y, bounds.max.x, bounds.max.y
                ),
            )),
        }
    }

    /// A simple polygon of non-zero area, returned counter-clockwise.
    fn polygon(&self, field: &str, ps: &[[f64; 2]]) -> Result<Vec<Point2>> {
        let mut v = self.points(field, ps)?;
        if v.len() < 3 {
            return Err(
                self.err(field, format!("a polygon needs at least 3 vertices, got {}", v.len()))
            );
        }
        self.distinct_neighbours(field, &v, true)?;
        let area2 = signed_area2(&v);
        if area2.abs() < 2.0 * MIN_AREA_M2 {
            return Err(
                self.err(field, format!("zero-size polygon (area {} m²)", area2.abs() / 2.0))
            );
        }
        if let Some((i, j)) = polygon::self_intersection(&v) {
            return Err(
                self.err(field, format!("self-intersecting polygon: edge {i} touches edge {j}"))
            );
        }
        if area2 < 0.0 {
            v.reverse();
        }
        Ok(v)
    }

    fn distinct_neighbours(&self, field: &str, v: &[Point2], closed: bool) -> Result<()> {
        let n = v.len();
        let pairs = if closed { n } else { n - 1 };
        for i in 0..pairs {
            let j = (i + 1) % n;
            if v[i].dist(v[j]) < 1e-9 {
                return Err(
                    self.err(field, format!("vertices {i} and {j} coincide (zero-length edge)"))
                );
            }
        }
        Ok(())
    }
}

fn place(table: &str, i: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{table}[{i}] \"{n}\""),
        None => format!("{table}[{i}]"),
    }
}

fn ctx<'a, T>(
    origin: &'a str,
    src: &str,
    table: &str,
    i: usize,
    name: Option<&str>,
    s: &Spanned<T>,
) -> Ctx<'a> {
    Ctx { origin, location: Some(LineCol::at(src, s.span().start)), place: place(table, i, name) }
}

/// Records a name, failing on a duplicate.
fn unique(c: &Ctx<'_>, seen: &mut BTreeSet<String>, name: &str) -> Result<()> {
    if name.is_empty() {
        return Err(c.err("name", "must not be empty"));
    }
    if !seen.insert(name.to_string()) {
        return Err(c.err("name", format!("duplicate name \"{name}\"")));
    }
    Ok(())
}

/// Validates `file` (parsed from `src`, labelled `origin` in errors).
pub(crate) fn validate(file: SceneFile, origin: &str, src: &str) -> Result<Scene> {
    let header = Ctx { origin, location: None, place: "top level".to_string() };
    if file.name.is_empty() {
        return Err(header.err("name", "must not be empty"));
    }
    let b = file.bounds_m;
    for (k, v) in b.iter().enumerate() {
        header.finite(&format!("bounds_m[{k}]"), *v)?;
    }
    if b[0] >= b[2] || b[1] >= b[3] {
        return Err(
            header.err("bounds_m", "need x_min < x_max and y_min < y_max (zero-size scene)")
        );
    }
    let bounds = Bounds { min: Point2::new(b[0], b[1]), max: Point2::new(b[2], b[3]) };

    let materials = materials(&file, origin, src)?;
    let shapes = shapes(&file, origin, src, &bounds, &materials)?;
    let rooms = regions(&file.rooms, "rooms", origin, src, &bounds, None)?;
    let room_names: BTreeSet<String> = rooms.iter().map(|r| r.name.clone()).collect();
    let spawn_areas =
        regions(&file.spawn_areas, "spawn_areas", origin, src, &bounds, Some(&room_names))?;

    let mut seen = BTreeSet::new();
    let mut waypoints = Vec::new();
    for (i, s) in file.waypoints.iter().enumerate() {
        let w = s.get_ref();
        let c = ctx(origin, src, "waypoints", i, Some(&w.name), s);
        unique(&c, &mut seen, &w.name)?;
        let position = c.point("position_m", w.position_m)?;
        c.inside("position_m", &bounds, &[position])?;
        if let Some(room) = &w.room {
            let r = rooms
                .iter()
                .find(|r| &r.name == room)
                .ok_or_else(|| c.err("room", format!("unknown room \"{room}\"")))?;
            if !r.contains(position) {
                return Err(c.err("position_m", format!("lies outside its room \"{room}\"")));
            }
        }
        waypoints.push(Waypoint { name: w.name.clone(), room: w.room.clone(), position });
    }

    let mut seen = BTreeSet::new();
    let mut robot_mounts = Vec::new();
    for (i, s) in file.robot_mounts.iter().enumerate() {
        let m = s.get_ref();
        let c = ctx(origin, src, "robot_mounts", i, Some(&m.name), s);
        unique(&c, &mut seen, &m.name)?;
        let p = c.point("position_m", m.position_m)?;
        c.inside("position_m", &bounds, &[p])?;
        let yaw = c.finite("yaw_rad", m.yaw_rad)?;
        robot_mounts
            .push(RobotMount { name: m.name.clone(), pose_in_world: Pose2::new(p.x, p.y, yaw) });
    }

    let mut seen = BTreeSet::new();
    let mut sensor_mounts = Vec::new();
    for (i, s) in file.sensor_mounts.iter().enumerate() {
        let m = s.get_ref();
        let c = ctx(origin, src, "sensor_mounts", i, Some(&m.name), s);
        unique(&c, &mut seen, &m.name)?;
        let p = c.point("position_m", m.position_m)?;
        let yaw = c.finite("yaw_rad", m.yaw_rad)?;
        let height_m = c.finite("height_m", m.height_m)?;
        if height_m < 0.0 {
            return Err(c.err("height_m", format!("{height_m} is below the floor")));
        }
        if let Some(sensor) = &m.sensor
            && LidarConfig::preset(sensor).is_err()
        {
            return Err(c.err(
                "sensor",
                format!(
                    "unknown sensor preset \"{sensor}\" (known: {})",
                    LidarConfig::preset_names().join(", ")
                ),
            ));
        }
        sensor_mounts.push(SensorMount {
            name: m.name.clone(),
            sensor: m.sensor.clone(),
            pose_in_base: Pose2::new(p.x, p.y, yaw),
            height_m,
        });
    }

    Ok(Scene {
        name: file.name,
        description: file.description,
        origin: origin.to_string(),
        bounds,
        materials,
        shapes,
        rooms,
        spawn_areas,
        waypoints,
        robot_mounts,
        sensor_mounts,
    })
}

fn materials(file: &SceneFile, origin: &str, src: &str) -> Result<Vec<Material>> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for (i, s) in file.materials.iter().enumerate() {
        let m = s.get_ref();
        let c = ctx(origin, src, "materials", i, Some(&m.name), s);
        unique(&c, &mut seen, &m.name)?;
        if out.len() > MaterialId::MAX as usize {
            return Err(c.err("name", "too many materials"));
        }
        out.push(Material {
            name: m.name.clone(),
            reflectivity: c.unit("reflectivity", m.reflectivity)?,
            dropout_base: c.unit("dropout_base", m.dropout_base)?,
            dropout_grazing: c.unit("dropout_grazing", m.dropout_grazing)?,
            dropout_grazing_exponent: c
                .positive("dropout_grazing_exponent", m.dropout_grazing_exponent)?,
        });
    }
    Ok(out)
}

fn shapes(
    file: &SceneFile,
    origin: &str,
    src: &str,
    bounds: &Bounds,
    materials: &[Material],
) -> Result<Vec<SceneShape>> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for (i, s) in file.shapes.iter().enumerate() {
        let spec = s.get_ref();
        let common = spec.common();
        let c = ctx(origin, src, "shapes", i, common.name, s);
        if let Some(name) = common.name {
            unique(&c, &mut seen, name)?;
        }
        let label = match (common.kind, common.object_id) {
            (KindSpec::Wall, None) => HitKind::Wall,
            (KindSpec::Furniture, None) => HitKind::Furniture,
            (KindSpec::Object, Some(object)) => HitKind::Object { object },
            (KindSpec::Object, None) => {
                return Err(c.err("object_id", "kind = \"object\" needs an object_id"));
            }
            (_, Some(_)) => {
                return Err(c.err("object_id", "only kind = \"object\" takes an object_id"));
            }
        };
        let material =
            materials.iter().position(|m| m.name == common.material).ok_or_else(|| {
                c.err("material", format!("unknown material \"{}\"", common.material))
            })?;
        let z_min_m = c.finite("z_min_m", common.z_min_m)?;
        let z_max_m = c.finite("z_max_m", common.z_max_m)?;
        if z_min_m < 0.0 {
            return Err(c.err("z_min_m", format!("{z_min_m} is below the floor")));
        }
        if z_min_m > z_max_m {
            return Err(c.err("z_min_m", format!("z_min_m {z_min_m} > z_max_m {z_max_m}")));
        }
        if z_min_m == z_max_m {
            return Err(c.err("z_max_m", format!("zero height (z_min_m = z_max_m = {z_min_m})")));
        }
        let (geometry, field) = geometry(&c, spec)?;
        c.inside(field, bounds, &geometry.outline())?;
        if let Geometry::Circle { center, radius_m } = &geometry {
            let r = Point2::new(*radius_m, *radius_m);
            c.inside("radius_m", bounds, &[*center - r, *center + r])?;
        }
        out.push(SceneShape {
            name: common.name.map(str::to_string),
            label,
            material: material as MaterialId,
            z_min_m,
            z_max_m,
            geometry,
        });
    }
    Ok(out)
}

/// The resolved geometry and the name of the field that holds its points.
fn geometry(c: &Ctx<'_>, spec: &ShapeSpec) -> Result<(Geometry, &'static str)> {
    Ok(match spec {
        ShapeSpec::Box(b) => {
            let center = c.point("center_m", b.center_m)?;
            let size_x_m = c.positive("size_m[0]", b.size_m[0])?;
            let size_y_m = c.positive("size_m[1]", b.size_m[1])?;
            let yaw_rad = c.finite("yaw_rad", b.yaw_rad)?;
            (Geometry::Box { center, size_x_m, size_y_m, yaw_rad }, "center_m")
        }
        ShapeSpec::Polygon(p) => {
            (Geometry::Polygon { vertices: c.polygon("vertices_m", &p.vertices_m)? }, "vertices_m")
        }
        ShapeSpec::Polyline(p) => {
            let points = c.points("points_m", &p.points_m)?;
            if points.len() < 2 {
                return Err(c.err(
                    "points_m",
                    format!("a polyline needs at least 2 points, got {}", points.len()),
                ));
            }
            c.distinct_neighbours("points_m", &points, false)?;
            (Geometry::Polyline { points }, "points_m")
        }
        ShapeSpec::Circle(ci) => {
            let center = c.point("center_m", ci.center_m)?;
            let radius_m = c.positive("radius_m", ci.radius_m)?;
            (Geometry::Circle { center, radius_m }, "center_m")
        }
    })
}

fn regions(
    specs: &[Spanned<RegionSpec>],
    table: &str,
    origin: &str,
    src: &str,
    bounds: &Bounds,
    rooms: Option<&BTreeSet<String>>,
) -> Result<Vec<Region>> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for (i, s) in specs.iter().enumerate() {
        let r = s.get_ref();
        let c = ctx(origin, src, table, i, Some(&r.name), s);
        unique(&c, &mut seen, &r.name)?;
        let polygon = c.polygon("polygon_m", &r.polygon_m)?;
        c.inside("polygon_m", bounds, &polygon)?;
        match (&r.room, rooms) {
            (Some(room), Some(known)) if !known.contains(room) => {
                return Err(c.err("room", format!("unknown room \"{room}\"")));
            }
            (Some(_), None) => return Err(c.err("room", "a room cannot lie in a room")),
            _ => {}
        }
        out.push(Region { name: r.name.clone(), room: r.room.clone(), polygon });
    }
    Ok(out)
}
