//! `scanbench render`: draws a scene at the sensor's scan height, the robot, its beams and hits
//! coloured by their ground-truth label, to a PNG; or the frames of a recording to PNG frames
//! and an animated GIF.
//!
//! ```text
//! scanbench render --scene leon_home_apartment [--sensor urg-04lx] [--mount NAME] [--out apt.png]
//! scanbench render --recording DIR [--frames 0..30] [--out-dir DIR] [--gif FILE] [--width 600]
//! ```
//!
//! Shapes the scan plane cuts are dark, shapes above or below it light; rooms are tinted and
//! named, waypoints are crosses, robot mounts small circles with a heading tick.

use super::scan::{Setup, SetupArgs};
use crate::font::{FONT, ensure_font};
use crate::generate::Recording;
use anyhow::Context as _;
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, ImageFormat, RgbImage, RgbaImage};
use plotters::prelude::*;
use scanbench_sim::scene::{Geometry, Scene};
use scanbench_types::{HitKind, LaserScan, Point2, Pose2, ScanTruth};
use std::path::PathBuf;

/// Arguments of `scanbench render`.
#[derive(Debug, clap::Args)]
#[command(after_help = "With --recording, draws each frame of a recording folder (as `scanbench \
generate` writes it): the scene at the scan height, the beams, the hits coloured by their \
per-beam label, the true people (legs and body), the robot, and the detections of a \
`detections.csv` in the folder if there is one (as `scanbench detect --out` writes it, laser \
frame). Example:\n  scanbench render --recording data/corridor_eval_0000 --frames 0..25 \
--out-dir frames/ --gif corridor.gif")]
pub struct RenderArgs {
    /// Scene, robot, sensor and noise.
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Frames of a recording instead of one scan of `--scene`.
    #[command(flatten)]
    pub recording: RecordingArgs,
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

/// The `--recording` options of `scanbench render`.
#[derive(Debug, Clone, clap::Args)]
pub struct RecordingArgs {
    /// Render the frames of this recording folder instead of one scan of `--scene`.
    #[arg(long)]
    pub recording: Option<PathBuf>,
    /// Frames of the recording to draw, `a..b` (b excluded) or `a..=b` (default: all).
    #[arg(long, value_parser = parse_frames, requires = "recording")]
    pub frames: Option<std::ops::Range<usize>>,
    /// Folder for one PNG per frame (`frame_0000.png`, ...).
    #[arg(long, requires = "recording")]
    pub out_dir: Option<PathBuf>,
    /// Animated GIF of the frames (10 frames a second).
    #[arg(long, requires = "recording")]
    pub gif: Option<PathBuf>,
    /// Width of a recording frame, pixels.
    #[arg(long, default_value_t = 600, requires = "recording")]
    pub width: u32,
}

impl Default for RecordingArgs {
    fn default() -> Self {
        Self { recording: None, frames: None, out_dir: None, gif: None, width: 600 }
    }
}

/// `a..b` or `a..=b` → a half-open frame range.
pub fn parse_frames(s: &str) -> Result<std::ops::Range<usize>, String> {
    let (a, b, inclusive) = if let Some((a, b)) = s.split_once("..=") {
        (a, b, true)
    } else if let Some((a, b)) = s.split_once("..") {
        (a, b, false)
    } else {
        return Err(format!("expected a..b or a..=b, got `{s}`"));
    };
    let num = |t: &str| t.trim().parse::<usize>().map_err(|e| format!("`{t}`: {e}"));
    let (a, b) = (num(a)?, num(b)? + usize::from(inclusive));
    if b <= a {
        return Err(format!("empty frame range `{s}`"));
    }
    Ok(a..b)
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

fn draw_scene(
    area: &Area<'_>,
    v: &View,
    scene: &Scene,
    height_m: f64,
    labels: bool,
) -> anyhow::Result<()> {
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
    if !labels {
        return Ok(());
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

/// The beams of `scan` from `origin` (to the exact hit, or to `range_max_m`) and its returns
/// coloured by their true label; a lost return is a ring at the exact hit.
fn draw_beams(
    area: &Area<'_>,
    v: &View,
    scan: &LaserScan,
    truth: &ScanTruth,
    origin: &Pose2,
    range_max_m: f64,
    dot_px: i32,
) -> anyhow::Result<()> {
    let o = v.px(origin.translation());
    for (i, (r, b)) in scan.ranges.iter().zip(&truth.beams).enumerate() {
        let a = scan.beam_angle(i);
        let dir = Point2::new(a.cos(), a.sin());
        let end_m = if b.range_m.is_finite() { b.range_m as f64 } else { range_max_m };
        let end = v.px(origin.transform_point(dir * end_m));
        let ray = if b.range_m.is_finite() {
            RGBColor(250, 200, 60).mix(0.35)
        } else {
            RGBColor(250, 200, 60).mix(0.12)
        };
        area.draw(&PathElement::new(vec![o, end], ray.stroke_width(1)))?;
        if r.is_finite() {
            let p = v.px(origin.transform_point(dir * *r as f64));
            area.draw(&Circle::new(p, dot_px, label_colour(&b.hit).filled()))?;
        } else if b.range_m.is_finite() {
            area.draw(&Circle::new(
                end,
                dot_px + 1,
                label_colour(&HitKind::Nothing).stroke_width(1),
            ))?;
        }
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
    if let Some(dir) = &args.recording.recording {
        let r = &args.recording;
        let frames = RecordingFrames {
            frames: r.frames.clone(),
            out_dir: r.out_dir.clone(),
            gif: r.gif.clone(),
            width_px: r.width,
        };
        return render_recording(dir, &frames);
    }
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
    crate::font::render_png(&out, (width.max(1100), height), |area| {
        area.fill(&WHITE)?;
        draw_scene(area, &v, &scene, height_m, true)?;
        let cfg = setup.lidar.config().clone();
        let mut title =
            format!("{}: {:.1} m × {:.1} m, scan plane at {:.2} m", scene.name, w_m, h_m, height_m);
        if !args.no_scan {
            let (scan, truth) = setup.scan(args.setup.caster, args.setup.seed, 0.0);
            draw_beams(area, &v, &scan, &truth, &setup.sensor_in_world, cfg.range_max_m, 2)?;
            draw_robot(area, &v, &setup.robot_in_world, 0.25, RGBColor(40, 40, 200), true)?;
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
        legend(area, margin + s.round() as i32 + 50, y + 16)?;
        Ok(())
    })?;
    println!("wrote {} ({} × {} px, {:.0} px/m)", out.display(), width.max(1100), height, s);
    Ok(())
}

/// What `render --recording` writes.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingFrames {
    /// Frames to draw (default: all).
    pub frames: Option<std::ops::Range<usize>>,
    /// Folder for one PNG per frame.
    pub out_dir: Option<PathBuf>,
    /// Animated GIF.
    pub gif: Option<PathBuf>,
    /// Frame width, pixels.
    pub width_px: u32,
}

/// A track to draw in one frame: its id and its positions (world frame) over the last frames,
/// the current one last.
type TrackTrail = (u64, Vec<Point2>);

/// Frames of trail drawn behind a track.
const TRAIL_FRAMES: usize = 15;

/// A colour per track id.
fn track_colour(id: u64) -> RGBColor {
    const PALETTE: [RGBColor; 6] = [
        RGBColor(148, 0, 211),
        RGBColor(0, 139, 139),
        RGBColor(205, 92, 0),
        RGBColor(0, 90, 200),
        RGBColor(200, 0, 120),
        RGBColor(90, 120, 0),
    ];
    PALETTE[(id % PALETTE.len() as u64) as usize]
}

/// Draws frame `k` of `rec` into an RGB image `width_px` wide: scene (no room names), beams,
/// hits by label, true legs (filled) and bodies (green rings), `detections` (world frame,
/// orange crosses), `tracks` (a ring with its id and its trail), the robot, and a one-line
/// title.
fn draw_recording_frame(
    rec: &Recording,
    scene: &Scene,
    height_m: f64,
    k: usize,
    detections: &[Point2],
    tracks: &[TrackTrail],
    width_px: u32,
) -> anyhow::Result<RgbImage> {
    let f = &rec.frames[k];
    let (w_m, h_m) = scene.bounds.size();
    let (margin, top, bottom) = (8, 24, 8);
    let s = (f64::from(width_px) - 2.0 * f64::from(margin)) / w_m;
    let height = (h_m * s).round() as u32 + (top + bottom) as u32;
    let v = View { x_min: scene.bounds.min.x, y_max: scene.bounds.max.y, s, left: margin, top };
    let mut buf = vec![255u8; (width_px * height * 3) as usize];
    {
        let area = BitMapBackend::with_buffer(&mut buf, (width_px, height)).into_drawing_area();
        draw_scene(&area, &v, scene, height_m, false)?;
        let range_max = f64::from(rec.meta.scan_header.range_max);
        let sensor = f.truth.sensor_pose_in_world;
        draw_beams(&area, &v, &f.robot.scan, &f.truth.scan, &sensor, range_max, 2)?;
        for p in &f.truth.people {
            let r = ((p.leg_radius_m * s).round() as i32).max(2);
            for (leg, hit) in [
                (p.left_leg, HitKind::LeftLeg { person: p.id }),
                (p.right_leg, HitKind::RightLeg { person: p.id }),
            ] {
                area.draw(&Circle::new(v.px(leg), r, label_colour(&hit).mix(0.5).filled()))?;
            }
            let body = ((0.25 * s).round() as i32).max(4);
            area.draw(&Circle::new(v.px(p.center), body, RGBColor(20, 160, 40).stroke_width(2)))?;
        }
        let orange = RGBColor(255, 120, 0);
        for d in detections {
            let (x, y) = v.px(*d);
            area.draw(&PathElement::new(
                vec![(x - 5, y - 5), (x + 5, y + 5)],
                orange.stroke_width(3),
            ))?;
            area.draw(&PathElement::new(
                vec![(x - 5, y + 5), (x + 5, y - 5)],
                orange.stroke_width(3),
            ))?;
        }
        for (id, trail) in tracks {
            let colour = track_colour(*id);
            let Some(&now) = trail.last() else { continue };
            area.draw(&PathElement::new(
                trail.iter().map(|&p| v.px(p)).collect::<Vec<_>>(),
                colour.mix(0.7).stroke_width(2),
            ))?;
            let (x, y) = v.px(now);
            let r = ((0.3 * s).round() as i32).max(6);
            area.draw(&Circle::new((x, y), r, colour.stroke_width(2)))?;
            area.draw(&Text::new(
                format!("#{id}"),
                (x + r, y - r),
                (FONT, 13.0).into_font().color(&colour),
            ))?;
        }
        draw_robot(&area, &v, &f.truth.robot_pose_in_world, 0.25, RGBColor(40, 40, 200), true)?;
        let mut title = format!(
            "{}  frame {k}  t = {:.1} s  {} people",
            rec.meta.name,
            f.stamp_s,
            f.truth.people.len()
        );
        if !detections.is_empty() {
            title.push_str(&format!(", {} detected", detections.len()));
        }
        if !tracks.is_empty() {
            title.push_str(&format!(", {} tracks", tracks.len()));
        }
        area.draw(&Text::new(title, (margin, 4), (FONT, 15.0).into_font().color(&BLACK)))?;
        area.present()?;
    }
    RgbImage::from_raw(width_px, height, buf).context("frame buffer has the wrong size")
}

/// `scanbench render --recording`: PNG frames and/or an animated GIF of a recording.
pub fn render_recording(dir: &std::path::Path, opts: &RecordingFrames) -> anyhow::Result<()> {
    ensure_font();
    anyhow::ensure!(
        opts.out_dir.is_some() || opts.gif.is_some(),
        "give --out-dir (PNG frames) and/or --gif (animation)"
    );
    anyhow::ensure!((200..=4000).contains(&opts.width_px), "--width must be 200..=4000 pixels");
    let rec = Recording::load(dir).with_context(|| format!("loading {}", dir.display()))?;
    let n = rec.frames.len();
    let range = opts.frames.clone().unwrap_or(0..n);
    anyhow::ensure!(
        range.start < n,
        "frames {}..{} are beyond the recording's {n} frames",
        range.start,
        range.end
    );
    let range = range.start..range.end.min(n);
    let scene = Scene::from_name_or_path(&rec.meta.scenario.scene)?;
    let height_m = scene.sensor_mount(&rec.meta.scenario.sensor.mount).map_or(0.2, |m| m.height_m);
    // Detections of `scanbench detect --out DIR` (laser frame), if the folder has them.
    let det_path = dir.join("detections.csv");
    let mut detections: Vec<Vec<Point2>> = vec![Vec::new(); n];
    if det_path.is_file() {
        for (k, x, y) in crate::ros::detect::read_detections_csv(&det_path)? {
            if let Some(list) = detections.get_mut(k) {
                list.push(
                    rec.frames[k].truth.sensor_pose_in_world.transform_point(Point2::new(x, y)),
                );
            }
        }
    }
    // Tracks of `scanbench detect` (laser frame), if the folder has them: world positions per
    // track id and frame.
    let tracks_path = dir.join("tracks.csv");
    let mut track_pos: std::collections::BTreeMap<u64, Vec<(usize, Point2)>> = Default::default();
    if tracks_path.is_file() {
        for (k, id, x, y) in crate::ros::detect::read_tracks_csv(&tracks_path)? {
            if let Some(frame) = rec.frames.get(k) {
                let p = frame.truth.sensor_pose_in_world.transform_point(Point2::new(x, y));
                track_pos.entry(id).or_default().push((k, p));
            }
        }
    }
    let tracks_at = |k: usize| -> Vec<TrackTrail> {
        track_pos
            .iter()
            .filter(|(_, pos)| pos.iter().any(|&(f, _)| f == k))
            .map(|(&id, pos)| {
                let trail = pos
                    .iter()
                    .filter(|&&(f, _)| f <= k && f + TRAIL_FRAMES > k)
                    .map(|&(_, p)| p)
                    .collect();
                (id, trail)
            })
            .collect()
    };
    let mut images = Vec::with_capacity(range.len());
    for k in range.clone() {
        let tracks = tracks_at(k);
        let img = draw_recording_frame(
            &rec,
            &scene,
            height_m,
            k,
            &detections[k],
            &tracks,
            opts.width_px,
        )?;
        if let Some(out_dir) = &opts.out_dir {
            let path = out_dir.join(format!("frame_{k:04}.png"));
            crate::ros::write_atomically(&path, |w| Ok(img.write_to(w, ImageFormat::Png)?))?;
        }
        images.push(img);
    }
    if let Some(gif) = &opts.gif {
        crate::ros::write_atomically(gif, |w| {
            let mut enc = GifEncoder::new_with_speed(w, 10);
            enc.set_repeat(Repeat::Infinite)?;
            for img in &images {
                let rgba: RgbaImage = image::DynamicImage::ImageRgb8(img.clone()).into_rgba8();
                enc.encode_frame(Frame::from_parts(
                    rgba,
                    0,
                    0,
                    Delay::from_numer_denom_ms(100, 1),
                ))?;
            }
            Ok(())
        })?;
    }
    let what: Vec<String> = opts
        .out_dir
        .iter()
        .map(|d| format!("{} PNG frames in {}", images.len(), d.display()))
        .chain(opts.gif.iter().map(|g| format!("{} ({} frames)", g.display(), images.len())))
        .collect();
    println!("wrote {}", what.join(" and "));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::write_recording;
    use scanbench_sim::scenario::recipe::{Overrides, Recipe};

    #[test]
    fn frame_ranges_parse() {
        assert_eq!(parse_frames("0..25"), Ok(0..25));
        assert_eq!(parse_frames("3..=4"), Ok(3..5));
        assert!(parse_frames("5..5").is_err());
        assert!(parse_frames("7").is_err());
        assert!(parse_frames("a..3").is_err());
    }

    #[test]
    fn recording_renders_to_png_frames_and_a_gif() {
        let recipe = Recipe::builtin("corridor_eval").unwrap();
        let overrides = Overrides { recordings: None, frames_per_recording: Some(3) };
        let scenario = recipe.scenario(0, 1, overrides).unwrap();
        let dir = std::env::temp_dir().join(format!("scanbench-render-{}", std::process::id()));
        std::fs::remove_dir_all(&dir).ok();
        let rec_dir = dir.join("rec");
        std::fs::create_dir_all(&rec_dir).unwrap();
        write_recording(&scenario, "render", 1, &rec_dir, || {}).unwrap();
        // A detections.csv (laser frame) is drawn when present.
        std::fs::write(
            rec_dir.join("detections.csv"),
            "frame,time_s,id,x_m,y_m,score\n1,0.1,0,1.0,0.0,0.9\n",
        )
        .unwrap();
        let opts = RecordingFrames {
            frames: Some(1..3),
            out_dir: Some(dir.join("frames")),
            gif: Some(dir.join("anim.gif")),
            width_px: 400,
        };
        render_recording(&rec_dir, &opts).unwrap();
        let png = image::open(dir.join("frames/frame_0001.png")).unwrap();
        assert_eq!(png.width(), 400);
        assert!(dir.join("frames/frame_0002.png").is_file());
        assert!(!dir.join("frames/frame_0000.png").exists());
        let gif = std::fs::read(dir.join("anim.gif")).unwrap();
        assert!(gif.starts_with(b"GIF89a"));
        // A tracks.csv is drawn too: frame 1 (the track's) changes, frame 2 (none) does not.
        std::fs::write(
            rec_dir.join("tracks.csv"),
            "frame,time_s,id,x_m,y_m,vx_mps,vy_mps\n1,0.1,7,1.5,0.3,0.0,0.0\n",
        )
        .unwrap();
        let before = [1, 2].map(|k| image::open(dir.join(format!("frames/frame_{k:04}.png"))));
        render_recording(&rec_dir, &opts).unwrap();
        let after = [1, 2].map(|k| image::open(dir.join(format!("frames/frame_{k:04}.png"))));
        let [b1, b2] = before.map(|i| i.unwrap().into_rgb8());
        let [a1, a2] = after.map(|i| i.unwrap().into_rgb8());
        assert_ne!(a1, b1, "the track is drawn in its frame");
        assert_eq!(a2, b2, "and only there");
        std::fs::write(rec_dir.join("tracks.csv"), "frame,time_s,id,x_m,y_m\n1,0.1,x,1,2\n")
            .unwrap();
        let err = render_recording(&rec_dir, &opts).unwrap_err();
        assert!(format!("{err:#}").contains("tracks.csv:2: bad row"), "{err:#}");
        std::fs::remove_file(rec_dir.join("tracks.csv")).unwrap();
        let too_far = RecordingFrames { frames: Some(10..12), ..opts };
        let err = render_recording(&rec_dir, &too_far).unwrap_err();
        assert!(err.to_string().contains("beyond the recording's 3 frames"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
