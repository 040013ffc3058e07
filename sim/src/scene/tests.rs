use super::*;
use scanbench_types::{HitKind, Point2};

/// A valid one-shape scene; tests edit it with `replace`.
const BASE: &str = r#"name = "tiny"
bounds_m = [0.0, 0.0, 4.0, 3.0]

[[materials]]
name = "wood"
reflectivity = 0.5
dropout_base = 0.01

[[shapes]]
type = "box"
name = "crate"
kind = "furniture"
material = "wood"
z_min_m = 0.0
z_max_m = 0.5
center_m = [1.0, 1.0]
size_m = [0.4, 0.3]

[[shapes]]
type = "polygon"
name = "ell"
kind = "object"
object_id = 7
material = "wood"
z_min_m = 0.1
z_max_m = 0.3
vertices_m = [[2.0, 0.5], [2.0, 1.5], [2.5, 1.5], [2.5, 1.0], [3.0, 1.0], [3.0, 0.5]]

[[rooms]]
name = "room"
polygon_m = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]

[[waypoints]]
name = "w"
room = "room"
position_m = [3.5, 2.5]
"#;

fn load(src: &str) -> Result<Scene, SceneError> {
    Scene::from_toml_str(src, "tiny.toml")
}

/// Loads `src`, expecting an `Invalid` error; returns (place, field, message).
fn invalid(src: &str) -> (String, String, String) {
    match load(src) {
        Err(e @ SceneError::Invalid { .. }) => {
            let msg = e.to_string();
            let SceneError::Invalid { place, field, .. } = e else { unreachable!() };
            assert!(msg.starts_with("tiny.toml:"), "{msg}");
            (place, field, msg)
        }
        other => panic!("expected an Invalid error, got {other:?}"),
    }
}

#[test]
fn base_loads_and_resolves() {
    let s = load(BASE).unwrap();
    assert_eq!(s.shapes.len(), 2);
    assert_eq!(s.shapes[0].label, HitKind::Furniture);
    assert_eq!(s.shapes[1].label, HitKind::Object { object: 7 });
    // The clockwise L was normalised to counter-clockwise.
    let Geometry::Polygon { vertices } = &s.shapes[1].geometry else { panic!() };
    assert!(polygon::signed_area2(vertices) > 0.0);
    assert_eq!(polygon::signed_area2(vertices), 2.0 * 0.75);
    assert!(s.waypoint("w").is_some() && s.room("room").unwrap().contains(Point2::new(1.0, 1.0)));
}

#[test]
fn syntax_error_has_file_line_and_column() {
    let src = BASE.replace("z_max_m = 0.5", "z_max_m = = 0.5");
    let e = load(&src).unwrap_err();
    let SceneError::Toml { location: Some(lc), .. } = &e else { panic!("{e:?}") };
    assert_eq!(lc.line, 15);
    assert!(e.to_string().starts_with("tiny.toml:15:"), "{e}");
}

#[test]
fn unknown_field_is_named() {
    let src = BASE.replace("size_m = [0.4, 0.3]", "size_m = [0.4, 0.3]\ncolour = \"red\"");
    let e = load(&src).unwrap_err().to_string();
    assert!(e.starts_with("tiny.toml:") && e.contains("unknown field `colour`"), "{e}");
    let src = BASE.replace("bounds_m", "size = 3\nbounds_m");
    let e = load(&src).unwrap_err().to_string();
    assert!(e.contains("unknown field `size`"), "{e}");
    let src = BASE.replace("type = \"box\"", "type = \"blob\"");
    let e = load(&src).unwrap_err().to_string();
    assert!(e.contains("blob"), "{e}");
}

#[test]
fn nan_and_inf_are_rejected_with_the_field() {
    let (place, field, msg) =
        invalid(&BASE.replace("center_m = [1.0, 1.0]", "center_m = [nan, 1.0]"));
    assert_eq!((place.as_str(), field.as_str()), ("shapes[0] \"crate\"", "center_m"));
    assert!(msg.starts_with("tiny.toml:9:1: shapes[0] \"crate\""), "{msg}");
    let (_, field, _) = invalid(&BASE.replace("z_max_m = 0.5", "z_max_m = inf"));
    assert_eq!(field, "z_max_m");
    let (_, field, _) = invalid(&BASE.replace("reflectivity = 0.5", "reflectivity = nan"));
    assert_eq!(field, "reflectivity");
}

#[test]
fn zero_size_shapes_are_rejected() {
    let (_, field, msg) = invalid(&BASE.replace("size_m = [0.4, 0.3]", "size_m = [0.0, 0.3]"));
    assert_eq!(field, "size_m[0]");
    assert!(msg.contains("zero size"), "{msg}");
    let flat = "vertices_m = [[2.0, 0.5], [2.5, 0.5], [3.0, 0.5]]";
    let (place, field, msg) = invalid(&BASE.replace(
        "vertices_m = [[2.0, 0.5], [2.0, 1.5], [2.5, 1.5], [2.5, 1.0], [3.0, 1.0], [3.0, 0.5]]",
        flat,
    ));
    assert_eq!((place.as_str(), field.as_str()), ("shapes[1] \"ell\"", "vertices_m"));
    assert!(msg.contains("zero-size polygon"), "{msg}");
}

#[test]
fn self_intersecting_polygon_is_rejected() {
    let bow = "vertices_m = [[2.0, 0.5], [3.5, 1.5], [3.5, 0.5], [2.0, 1.0]]";
    let (place, field, msg) = invalid(&BASE.replace(
        "vertices_m = [[2.0, 0.5], [2.0, 1.5], [2.5, 1.5], [2.5, 1.0], [3.0, 1.0], [3.0, 0.5]]",
        bow,
    ));
    assert_eq!((place.as_str(), field.as_str()), ("shapes[1] \"ell\"", "vertices_m"));
    assert!(msg.contains("self-intersecting"), "{msg}");
}

#[test]
fn z_order_and_references_are_checked() {
    let (_, field, msg) = invalid(&BASE.replace("z_min_m = 0.0", "z_min_m = 0.8"));
    assert_eq!(field, "z_min_m");
    assert!(msg.ends_with("z_min_m 0.8 > z_max_m 0.5"), "{msg}");
    let (_, field, _) = invalid(&BASE.replace("z_min_m = 0.0", "z_min_m = 0.5"));
    assert_eq!(field, "z_max_m");
    let (_, field, msg) = invalid(
        &BASE.replace("material = \"wood\"\nz_min_m = 0.0", "material = \"steel\"\nz_min_m = 0.0"),
    );
    assert_eq!(field, "material");
    assert!(msg.contains("unknown material \"steel\""), "{msg}");
    let (_, field, _) = invalid(&BASE.replace("object_id = 7\n", ""));
    assert_eq!(field, "object_id");
    let (_, field, _) =
        invalid(&BASE.replace("room = \"room\"\nposition_m", "room = \"attic\"\nposition_m"));
    assert_eq!(field, "room");
}

#[test]
fn duplicates_and_out_of_bounds_are_rejected() {
    let (place, field, msg) = invalid(&BASE.replace("name = \"ell\"", "name = \"crate\""));
    assert_eq!((place.as_str(), field.as_str()), ("shapes[1] \"crate\"", "name"));
    assert!(msg.contains("duplicate"), "{msg}");
    let (_, field, _) = invalid(&BASE.replace("center_m = [1.0, 1.0]", "center_m = [9.0, 1.0]"));
    assert_eq!(field, "center_m");
    let (_, field, _) =
        invalid(&BASE.replace("position_m = [3.5, 2.5]", "position_m = [3.5, 3.5]"));
    assert_eq!(field, "position_m");
    let (_, field, _) = invalid(
        &BASE.replace("bounds_m = [0.0, 0.0, 4.0, 3.0]", "bounds_m = [0.0, 0.0, 0.0, 3.0]"),
    );
    assert_eq!(field, "bounds_m");
}

#[test]
fn missing_file_and_unknown_builtin() {
    let e = Scene::from_path(std::path::Path::new("/nonexistent/x.toml")).unwrap_err();
    assert!(matches!(e, SceneError::Io { .. }) && e.to_string().starts_with("/nonexistent/x.toml"));
    let e = Scene::builtin("moon_base").unwrap_err().to_string();
    assert!(e.contains("moon_base") && e.contains("leon_home_apartment"), "{e}");
}

#[test]
fn garbage_never_panics() {
    for src in
        ["", "[scene]", "\u{0}\u{1}", "shapes = 3", "[[shapes]]\ntype = 1", &BASE[..BASE.len() / 2]]
    {
        assert!(load(src).is_err());
    }
}

#[test]
fn builtin_scenes_load() {
    for name in Scene::builtin_names() {
        let s = Scene::builtin(name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(&s.name, name);
        assert!(!s.shapes.is_empty() && !s.rooms.is_empty() && !s.robot_mounts.is_empty());
        assert!(s.material_id("cloth").is_some(), "{name} lacks the legs' material");
    }
    let apt = Scene::builtin("leon_home_apartment").unwrap();
    assert_eq!(apt.bounds.size(), (8.0, 7.0));
    for room in ["kitchen", "living_room", "bedroom", "bathroom"] {
        assert!(apt.room(room).is_some(), "{room}");
    }
    // Inner walls are 60 cm tall; table tops are above a 20 cm plane.
    assert_eq!(apt.shape("wall_living_bedroom").unwrap().z_max_m, 0.6);
    assert!(!apt.shape("kitchen_table_top").unwrap().visible_at(0.2));
    assert!(apt.shape("kitchen_table_leg_sw").unwrap().visible_at(0.2));
}

#[test]
fn corridor_holds_the_fifteen_evaluation_points() {
    let c = Scene::builtin("leon_home_corridor").unwrap();
    let expected = [
        (1.30, 0.76),
        (2.10, 1.56),
        (2.90, 1.16),
        (3.70, 0.55),
        (6.53, 1.75),
        (7.73, 1.16),
        (8.93, 1.75),
        (9.73, 0.75),
        (12.15, 1.55),
        (14.16, 1.14),
        (15.36, 0.14),
        (16.56, 1.76),
        (16.96, 0.14),
        (17.76, 0.54),
        (18.16, 1.54),
    ];
    let corridor = c.room("corridor").unwrap();
    for (i, &(x, y)) in expected.iter().enumerate() {
        let w = c.waypoint(&format!("p{}", i + 1)).unwrap();
        assert_eq!((w.position.x, w.position.y), (x, y));
        assert!(corridor.contains(w.position));
    }
}
