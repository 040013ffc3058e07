//! A small PNG strip of a recording: a few frames side by side, each showing the scene's
//! outline at the scan height (grey), the scan's returns coloured by their true label (legs
//! red/orange, pallets blue, walls and furniture dark), people's true centres (green) and the
//! robot (black).

use super::load::Recording;
use image::{Rgb, RgbImage};
use scanbench_sim::scene::Scene;
use scanbench_sim::world::World;
use scanbench_types::{HitKind, Point2};
use std::path::Path;

/// Renders `frames` evenly spaced frames of `rec` into a strip of `panel_px`-wide panels.
pub fn render_strip(
    rec: &Recording,
    frames: usize,
    panel_px: u32,
    out: &Path,
) -> anyhow::Result<()> {
    let scene = Scene::from_name_or_path(&rec.meta.scenario.scene)?;
    let height_m = scene.sensor_mount(&rec.meta.scenario.sensor.mount).map_or(0.2, |m| m.height_m);
    let plane = World::new(&scene)?.planar_at(height_m);
    let (w_m, h_m) = scene.bounds.size();
    let s = f64::from(panel_px) / w_m;
    let panel_h = (h_m * s).ceil().max(1.0) as u32;
    let n = frames.clamp(1, rec.frames.len().max(1));
    let mut img = RgbImage::from_pixel(
        panel_px * n as u32 + 4 * (n as u32 - 1),
        panel_h,
        Rgb([255, 255, 255]),
    );
    for k in 0..n {
        let Some(f) = rec.frames.get(k * rec.frames.len() / n) else { break };
        let x0 = f64::from(k as u32 * (panel_px + 4));
        let px = |p: Point2| -> (f64, f64) {
            (x0 + (p.x - scene.bounds.min.x) * s, (scene.bounds.max.y - p.y) * s)
        };
        let dot = |img: &mut RgbImage, p: Point2, r: i32, c: Rgb<u8>| {
            let (x, y) = px(p);
            for dy in -r..=r {
                for dx in -r..=r {
                    let (xi, yi) = (x as i64 + i64::from(dx), y as i64 + i64::from(dy));
                    let inside = xi >= x0 as i64 && xi < (x0 as i64 + i64::from(panel_px));
                    if inside && yi >= 0 && yi < i64::from(panel_h) {
                        img.put_pixel(xi as u32, yi as u32, c);
                    }
                }
            }
        };
        for seg in &plane.segments {
            let steps = ((seg.b - seg.a).norm() * s).ceil().max(1.0) as usize;
            for i in 0..=steps {
                let t = i as f64 / steps as f64;
                dot(&mut img, seg.a + (seg.b - seg.a) * t, 0, Rgb([170, 170, 170]));
            }
        }
        for d in &plane.discs {
            dot(&mut img, d.center, 0, Rgb([170, 170, 170]));
        }
        let sensor = f.truth.sensor_pose_in_world;
        for (i, p) in f.robot.scan.points() {
            let colour = match f.truth.scan.beams.get(i).map(|b| b.hit) {
                Some(HitKind::LeftLeg { .. }) => Rgb([220, 30, 30]),
                Some(HitKind::RightLeg { .. }) => Rgb([240, 140, 20]),
                Some(HitKind::Pallet { .. }) => Rgb([30, 80, 220]),
                Some(HitKind::Object { .. }) => Rgb([150, 60, 180]),
                _ => Rgb([40, 40, 40]),
            };
            dot(&mut img, sensor.transform_point(p), 1, colour);
        }
        for person in &f.truth.people {
            dot(&mut img, person.center, 2, Rgb([20, 160, 40]));
        }
        dot(&mut img, f.truth.robot_pose_in_world.translation(), 3, Rgb([0, 0, 0]));
    }
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    img.save(out)?;
    Ok(())
}
