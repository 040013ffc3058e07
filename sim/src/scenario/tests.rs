use super::recipe::{Overrides, Recipe};
use super::*;

const HEAD: &str = r#"
scene = "leon_home_apartment"
seed = 5
robot = { mount = "kitchen" }
sensor = { preset = "urg-04lx", mount = "front_laser" }
"#;

fn err_of(body: &str) -> String {
    let src = format!("{HEAD}{body}");
    match Scenario::from_toml_str(&src, "t.toml").and_then(|s| s.resolve()) {
        Ok(_) => panic!("scenario should be rejected:\n{src}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn valid_scenario_resolves() {
    let s = Scenario::from_toml_str(
        &format!(
            "{HEAD}duration_s = 2.0\nrtls = true\n[[people]]\nid = 4\nstart = \"kitchen_counter\"\ntagged = true\nmotion = {{ mode = \"waypoints\", points = [\"kitchen_fridge\", [6.0, 1.0]] }}\n[crowd]\ncount = 1\nroom = \"kitchen\"\nwalking = true\n"
        ),
        "t.toml",
    )
    .unwrap();
    let r = s.resolve().unwrap();
    assert_eq!(r.frames, 20); // 2 s at 10 Hz
    assert_eq!(r.people.len(), 2);
    assert_eq!(r.people[1].id, 5, "crowd ids follow the listed people");
    assert_eq!(r.tags.len(), 1);
    assert_eq!(r.tags[0].person, 4);
    assert!((r.lidar.height_m - 0.2).abs() < 1e-12);
}

#[test]
fn person_inside_a_wall_is_rejected() {
    // wall_south is the box 0..8 × 0..0.1.
    let e = err_of("frames = 3\n[[people]]\nid = 1\nstart = [4.0, 0.05]\n");
    assert!(e.starts_with("people: person 1:") && e.contains("intersects an obstacle"), "{e}");
}

#[test]
fn waypoint_outside_the_map_is_rejected() {
    let e = err_of(
        "frames = 3\n[[people]]\nid = 1\nstart = \"kitchen_counter\"\nmotion = { mode = \"waypoints\", points = [[6.0, 1.0], [9.5, 1.0]] }\n",
    );
    assert!(e.starts_with("people[0].motion.points[1]: (9.5, 1) is outside the map"), "{e}");
}

#[test]
fn too_many_tags_and_tags_without_rtls_are_rejected() {
    let e = err_of("frames = 3\nrtls = true\n[crowd]\ncount = 3\nroom = \"kitchen\"\ntagged = 3\n");
    assert!(e.contains("3 tagged people") && e.contains("only 2 tags"), "{e}");
    let e = err_of("frames = 3\n[[people]]\nid = 1\nstart = \"kitchen_counter\"\ntagged = true\n");
    assert!(e.starts_with("rtls:"), "{e}");
}

#[test]
fn zero_or_missing_duration_is_rejected() {
    assert!(err_of("duration_s = 0.0\n").starts_with("duration_s:"));
    assert!(err_of("duration_s = -1.0\n").starts_with("duration_s:"));
    assert!(err_of("frames = 0\n").starts_with("frames: zero frames"));
    assert!(err_of("").starts_with("duration_s:"));
    assert!(err_of("frames = 2\nduration_s = 1.0\n").contains("not both"));
}

#[test]
fn unknown_names_are_reported_with_their_place() {
    let e = err_of("frames = 2\n[crowd]\ncount = 1\nroom = \"garage\"\n");
    assert!(e.starts_with("crowd.room: unknown room `garage`") && e.contains("kitchen"), "{e}");
    let e = err_of("frames = 2\n[[people]]\nid = 1\nstart = \"nowhere\"\n");
    assert!(e.starts_with("people[0].start: unknown waypoint `nowhere`"), "{e}");
    let src = HEAD.replace("mount = \"kitchen\"", "mount = \"roof\"") + "frames = 2\n";
    let e = Scenario::from_toml_str(&src, "t").unwrap().resolve().unwrap_err().to_string();
    assert!(e.starts_with("robot.mount: unknown robot mount `roof`"), "{e}");
    let src = HEAD.replace("leon_home_apartment", "moon_base") + "frames = 2\n";
    assert!(Scenario::from_toml_str(&src, "t").unwrap().resolve().is_err());
    let e = Scenario::from_toml_str(&format!("{HEAD}frames = 2\ncolour = 1\n"), "t.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.toml") && e.contains("colour"), "{e}");
}

#[test]
fn derived_seeds_differ_per_stream() {
    let a: Vec<u64> = (0..100).map(|i| derive_seed(7, i)).collect();
    let mut b = a.clone();
    b.sort_unstable();
    b.dedup();
    assert_eq!(b.len(), 100);
    assert_ne!(derive_seed(7, 0), derive_seed(8, 0));
}

#[test]
fn petra_recipes_have_the_paper_sizes() {
    for (name, recordings, total) in [("petra_v1", 81, 57_827u64), ("petra_v2", 42, 16_408)] {
        let r = Recipe::builtin(name).unwrap();
        let all = r.expand(1, Overrides::default()).unwrap();
        assert_eq!(all.len(), recordings);
        let frames: u64 = all.iter().map(|s| u64::from(s.frames.unwrap())).sum();
        assert_eq!(frames, total, "{name}");
        let rooms: std::collections::BTreeSet<_> =
            all.iter().map(|s| s.crowd.as_ref().unwrap().room.clone()).collect();
        assert_eq!(rooms.len(), 3);
        for s in &all {
            let c = s.crowd.as_ref().unwrap();
            assert_eq!(c.tagged > 0, name == "petra_v1");
        }
        for s in &all[..4] {
            s.resolve().unwrap_or_else(|e| panic!("{}: {e}", s.name));
        }
    }
}

#[test]
fn corridor_recipe_places_42_people_and_resolves() {
    let r = Recipe::builtin("corridor_eval").unwrap();
    let all = r.expand(3, Overrides::default()).unwrap();
    assert_eq!(all.len(), 25);
    assert_eq!(all.iter().map(|s| s.people.len()).sum::<usize>(), 42);
    assert!(all[17..].iter().all(|s| s.people.is_empty()));
    for s in &all {
        s.resolve().unwrap_or_else(|e| panic!("{}: {e}", s.name));
    }
}

#[test]
fn pallet_recipes_resolve() {
    let tracks = Recipe::builtin("pallet_tracks").unwrap().expand(2, Overrides::default()).unwrap();
    assert_eq!(tracks.iter().map(|s| s.pallets.len()).collect::<Vec<_>>(), [1, 1, 1, 2, 2, 2]);
    for s in &tracks {
        s.resolve().unwrap_or_else(|e| panic!("{}: {e}", s.name));
    }
    let ov = Overrides { recordings: Some(6), frames_per_recording: None };
    let scans = Recipe::builtin("pallet_scans").unwrap().expand(2, ov).unwrap();
    assert_eq!(scans.len(), 6);
    for s in &scans {
        s.resolve().unwrap_or_else(|e| panic!("{}: {e}", s.name));
    }
}

#[test]
fn expansion_is_deterministic_and_prefix_stable() {
    let r = Recipe::builtin("petra_v1").unwrap();
    let full = r.expand(9, Overrides::default()).unwrap();
    let few = r.expand(9, Overrides { recordings: Some(3), frames_per_recording: None }).unwrap();
    assert_eq!(&full[..3], &few[..]);
    assert_eq!(full, r.expand(9, Overrides::default()).unwrap());
    assert_ne!(full[0].seed, r.expand(10, Overrides::default()).unwrap()[0].seed);
    let tiny =
        r.expand(9, Overrides { recordings: Some(2), frames_per_recording: Some(5) }).unwrap();
    assert!(tiny.iter().all(|s| s.frames == Some(5)));
    assert!(Recipe::builtin("petra_v9").is_err());
}

#[test]
fn crowded_rooms_are_placed_by_retrying_the_whole_placement() {
    // This recording (4 people in the bedroom) could not be placed with one greedy pass.
    let recipe = Recipe::builtin("petra_v2").unwrap();
    let overrides = Overrides { recordings: Some(18), frames_per_recording: Some(2) };
    let scenario = recipe.scenario(derive_seed(2, 2), 4, overrides).unwrap();
    let resolved = scenario.resolve().unwrap();
    assert_eq!(resolved.people.len(), scenario.crowd.as_ref().unwrap().count as usize);
    for (i, a) in resolved.people.iter().enumerate() {
        for b in &resolved.people[i + 1..] {
            assert!(a.start.translation().dist(b.start.translation()) > spawn::PERSON_SPACING_M);
        }
    }
}
