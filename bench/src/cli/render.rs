//! `scanbench render`: draws a scene at the sensor's scan height, the robot, its beams and hits
//! coloured by their ground-truth label, to a PNG.
//!
//! ```text
//! scanbench render --scene leon_home_apartment [--sensor urg-04lx] [--mount NAME] [--out apt.png]
//! ```
//!
//! Shapes the scan plane cuts are dark, shapes above or below it light; rooms are tinted and
//! named, waypoints are crosses, robot mounts small circles with a heading tick.

use super::scan::{Setup, SetupArgs};
use crate::font::{FONT, ensure_font};
use anyhow::Context as _;
use plotters::prelude::*;
use scanbench_sim::scene::{Geometry, Scene};
use scanbench_types::{HitKind, Point2, Pose2};
use std::path::PathBuf;

/// Arguments of `scanbench render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Scene, robot, sensor and noise.
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Output PNG (default: `<scene>.png`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Resolution, pixels per metre (default: fit about 1600 × 1100 pixels).
    #[arg(long)]
    pub px_per_m: Option<f64>,
    /// Draw the scene only, without a scan.
    #[arg(long)]
    pub no_scan: bool,
}

/// World → pixel mapping.
struct View {
    x_min: f64,
    y_max: f64,
    s: f64,
    left: i32,
    top: i32,
}

impl View {
    fn px(&self, p: Point2) -> (i32, i32) {
        (
            self.left + ((p.x - self.x_min) * self.s).round() as i32,
            self.top + ((self.y_max - p.y) * self.s).round() as i32,
        )
    }
}

/// Colour of a hit label.
fn label_colour(hit: &HitKind) -> RGBColor {
    match hit {
        HitKind::Nothing => RGBColor(160, 160, 160),
        HitKind::Wall => RGBColor(30, 90, 200),
        HitKind::Furniture => RGBColor(230, 120, 0),
        HitKind::LeftLeg { .. } => RGBColor(220, 20, 60),
        HitKind::RightLeg { .. } => RGBColor(0, 160, 70),
        HitKind::Pallet { .. } => RGBColor(140, 80, 20),
        HitKind::Object { .. } => RGBColor(150, 40, 180),
    }
}

const ROOM_TINTS: [RGBColor; 5] = [
    RGBColor(236, 244, 255),
    RGBColor(255, 246, 232),
    RGBColor(238, 250, 238),
    RGBColor(250, 238, 250),
    RGBColor(245, 245, 230),
];

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn draw_scene(area: &Area<'_>, v: &View, scene: &Scene, height_m: f64) -> anyhow::Result<()> {
    let small = (FONT, (v.s * 0.12).clamp(14.0, 18.0)).into_font().color(&RGBColor(120, 120, 120));
    for (i, room) in scene.rooms.iter().enumerate() {
        let pts: Vec<_> = room.polygon.iter().map(|&p| v.px(p)).collect();
        area.draw(&Polygon::new(pts, ROOM_TINTS[i % ROOM_TINTS.len()].filled()))?;
    }
    for sa in &scene.spawn_areas {
        let mut pts: Vec<_> = sa.polygon.iter().map(|&p| v.px(p)).collect();
        pts.push(pts[0]);
        area.draw(&PathElement::new(pts, RGBColor(150, 200, 150).stroke_width(1)))?;
    }
    // Out-of-plane shapes first (light), then the ones the scan plane cuts (dark) on top.
    for visible in [false, true] {
        let (fill, edge) = if visible {
            (RGBColor(70, 70, 70), RGBColor(20, 20, 20))
        } else {
            (RGBColor(215, 215, 215), RGBColor(170, 170, 170))
        };
        for shape in scene.shapes.iter().filter(|s| s.visible_at(height_m) == visible) {
            match &shape.geometry {
                Geometry::Circle { center, radius_m } => {
                    let r = ((radius_m * v.s).round() as i32).max(1);
                    area.draw(&Circle::new(v.px(*center), r, fill.filled()))?;
                    area.draw(&Circle::new(v.px(*center), r, edge.stroke_width(1)))?;
                }
                Geometry::Polyline { points } => {
                    let pts: Vec<_> = points.iter().map(|&p| v.px(p)).collect();
                    area.draw(&PathElement::new(pts, fill.stroke_width(3)))?;
                }
                g => {
                    let mut pts: Vec<_> = g.outline().iter().map(|&p| v.px(p)).collect();
                    area.draw(&Polygon::new(pts.clone(), fill.filled()))?;
                    pts.push(pts[0]);
                    area.draw(&PathElement::new(pts, edge.stroke_width(1)))?;
                }
            }
        }
    }
    for room in &scene.rooms {
        let n = room.polygon.len() as f64;
        let c = room.polygon.iter().fold(Point2::new(0.0, 0.0), |a, &p| a + p * (1.0 / n));
        let (x, y) = v.px(c);
        area.draw(&Text::new(
            room.name.clone(),
            (x - 3 * room.name.len() as i32, y),
            small.clone(),
        ))?;
    }
    let cross = RGBColor(0, 120, 120);
    for w in &scene.waypoints {
        let (x, y) = v.px(w.position);
        area.draw(&PathElement::new(vec![(x - 4, y - 4), (x + 4, y + 4)], cross.stroke_width(2)))?;
        area.draw(&PathElement::new(vec![(x - 4, y + 4), (x + 4, y - 4)], cross.stroke_width(2)))?;
        area.draw(&Text::new(w.name.clone(), (x + 5, y - 14), small.clone().color(&cross)))?;
    }
    for m in &scene.robot_mounts {
        draw_robot(area, v, &m.pose_in_world, 0.12, RGBColor(120, 120, 200), false)?;
    }
    Ok(())
}

fn draw_robot(
    area: &Area<'_>,
    v: &View,
    pose: &Pose2,
    radius_m: f64,
    colour: RGBColor,
    filled: bool,
) -> anyhow::Result<()> {
    let c = v.px(pose.translation());
    let r = ((radius_m * v.s).round() as i32).max(3);
    if filled {
        area.draw(&Circle::new(c, r, colour.mix(0.35).filled()))?;
    }
    area.draw(&Circle::new(c, r, colour.stroke_width(2)))?;
    let tip = v.px(pose.transform_point(Point2::new(radius_m * 1.6, 0.0)));
    area.draw(&PathElement::new(vec![c, tip], colour.stroke_width(2)))?;
    Ok(())
}

fn legend(area: &Area<'_>, x0: i32, y: i32) -> anyhow::Result<()> {
    let font = (FONT, 15.0).into_font().color(&BLACK);
    let items: [(&str, RGBColor, bool); 9] = [
        ("cut by scan plane", RGBColor(70, 70, 70), false),
        ("above / below plane", RGBColor(215, 215, 215), false),
        ("wall", label_colour(&HitKind::Wall), true),
        ("furniture", label_colour(&HitKind::Furniture), true),
        ("object", label_colour(&HitKind::Object { object: 0 }), true),
        ("left leg", label_colour(&HitKind::LeftLeg { person: 0 }), true),
        ("right leg", label_colour(&HitKind::RightLeg { person: 0 }), true),
        ("pallet", label_colour(&HitKind::Pallet { pallet: 0 }), true),
        ("lost return", label_colour(&HitKind::Nothing), true),
    ];
    let mut x = x0;
    for (name, colour, dot) in items {
        if dot {
            area.draw(&Circle::new((x + 6, y + 8), 5, colour.filled()))?;
        } else {
            area.draw(&Rectangle::new([(x, y + 2), (x + 12, y + 14)], colour.filled()))?;
        }
        area.draw(&Text::new(name, (x + 16, y), font.clone()))?;
        x += 22 + 8 * name.len() as i32 + 10;
    }
    Ok(())
}

/// Runs `scanbench render`.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    ensure_font();
    let mut setup = Setup::new(&args.setup)?;
    let scene = setup.scene.clone();
    let (w_m, h_m) = scene.bounds.size();
    let s = args.px_per_m.unwrap_or_else(|| (1600.0 / w_m).min(1100.0 / h_m).clamp(40.0, 200.0));
    let (margin, top, bottom) = (20, 56, 64);
    let width = (w_m * s).round() as u32 + 2 * margin as u32;
    let height = (h_m * s).round() as u32 + (top + bottom) as u32;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("{}.png", scene.name)));
    let v = View { x_min: scene.bounds.min.x, y_max: scene.bounds.max.y, s, left: margin, top };
    let height_m = setup.lidar.config().height_m;
    {
        let area = BitMapBackend::new(&out, (width.max(1100), height)).into_drawing_area();
        area.fill(&WHITE)?;
        draw_scene(&area, &v, &scene, height_m)?;
        let cfg = setup.lidar.config().clone();
        let mut title =
            format!("{}: {:.1} m × {:.1} m, scan plane at {:.2} m", scene.name, w_m, h_m, height_m);
        if !args.no_scan {
            let (scan, truth) = setup.scan(args.setup.caster, args.setup.seed, 0.0);
            let origin = setup.sensor_in_world;
            let o = v.px(origin.translation());
            for (i, (r, b)) in scan.ranges.iter().zip(&truth.beams).enumerate() {
                let a = scan.beam_angle(i);
                let dir = Point2::new(a.cos(), a.sin());
                let end_m = if b.range_m.is_finite() { b.range_m as f64 } else { cfg.range_max_m };
                let end = v.px(origin.transform_point(dir * end_m));
                let ray = if b.range_m.is_finite() {
                    RGBColor(250, 200, 60).mix(0.35)
                } else {
                    RGBColor(250, 200, 60).mix(0.12)
                };
                area.draw(&PathElement::new(vec![o, end], ray.stroke_width(1)))?;
                if r.is_finite() {
                    let p = v.px(origin.transform_point(dir * *r as f64));
                    area.draw(&Circle::new(p, 2, label_colour(&b.hit).filled()))?;
                } else if b.range_m.is_finite() {
                    area.draw(&Circle::new(
                        end,
                        3,
                        label_colour(&HitKind::Nothing).stroke_width(1),
                    ))?;
                }
            }
            draw_robot(&area, &v, &setup.robot_in_world, 0.25, RGBColor(40, 40, 200), true)?;
            let noise = if args.setup.no_noise {
                "no noise".to_string()
            } else {
                format!("seed {}", args.setup.seed)
            };
            title = format!("{title}; {} from {} ({noise})", cfg.name, setup.placement);
        }
        area.draw(&Text::new(title, (margin, 16), (FONT, 22.0).into_font().color(&BLACK)))?;
        // A 1 m scale bar under the map, then the legend.
        let y = top + (h_m * s).round() as i32 + 14;
        area.draw(&PathElement::new(
            vec![(margin, y), (margin + s.round() as i32, y)],
            BLACK.stroke_width(3),
        ))?;
        area.draw(&Text::new(
            "1 m",
            (margin + s.round() as i32 + 6, y - 9),
            (FONT, 15.0).into_font().color(&BLACK),
        ))?;
        legend(&area, margin + s.round() as i32 + 50, y + 16)?;
        area.present().with_context(|| format!("writing {}", out.display()))?;
    }
    println!("wrote {} ({} × {} px, {:.0} px/m)", out.display(), width.max(1100), height, s);
    Ok(())
}
