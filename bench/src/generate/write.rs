//! Writing one recording: the CSV files with running sha256 digests, then `recording.json`.

use super::{FILES, FORMAT};
use scanbench_sim::record::{Frame, Simulator};
use scanbench_sim::scenario::Scenario;
use scanbench_types::{HitKind, LaserScan};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// `recording.json`: what a recording is and the digests of its files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingMeta {
    /// [`FORMAT`].
    pub format: String,
    /// Recording name (its directory).
    pub name: String,
    /// Index in the dataset.
    pub index: u32,
    /// Number of frames.
    pub frames: u32,
    /// Beams per scan.
    pub beams: usize,
    /// The scenario it ran.
    pub scenario: Scenario,
    /// Scan header (every field but the ranges).
    pub scan_header: LaserScan,
    /// sha256 (hex) of each data file.
    pub files: BTreeMap<String, String>,
}

/// A CSV file being written, hashed as it goes.
struct CsvOut {
    out: std::io::BufWriter<std::fs::File>,
    hash: Sha256,
    line: String,
}

impl CsvOut {
    fn create(dir: &Path, name: &str, header: &str) -> std::io::Result<Self> {
        let file = std::fs::File::create(dir.join(name))?;
        let mut w = Self {
            out: std::io::BufWriter::with_capacity(1 << 16, file),
            hash: Sha256::new(),
            line: String::with_capacity(8192),
        };
        w.line.push_str(header);
        w.end()?;
        Ok(w)
    }

    /// Ends the current line.
    fn end(&mut self) -> std::io::Result<()> {
        self.line.push('\n');
        self.hash.update(self.line.as_bytes());
        self.out.write_all(self.line.as_bytes())?;
        self.line.clear();
        Ok(())
    }

    fn field(&mut self, v: impl std::fmt::Display) {
        if !self.line.is_empty() {
            self.line.push(',');
        }
        let _ = write!(self.line, "{v}");
    }

    fn finish(mut self) -> std::io::Result<String> {
        self.out.flush()?;
        self.out.get_ref().sync_all()?;
        Ok(hex(&self.hash.finalize()))
    }
}

pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().fold(String::with_capacity(64), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// The label code of a hit (see the [module docs](super)).
pub fn label_code(hit: HitKind) -> String {
    match hit {
        HitKind::Nothing => "0".into(),
        HitKind::Wall => "W".into(),
        HitKind::Furniture => "F".into(),
        HitKind::LeftLeg { person } => format!("L{person}"),
        HitKind::RightLeg { person } => format!("R{person}"),
        HitKind::Pallet { pallet } => format!("P{pallet}"),
        HitKind::Object { object } => format!("O{object}"),
    }
}

fn beam_header(prefix: &str, n: usize, lead: &str) -> String {
    let mut h = lead.to_string();
    for i in 0..n {
        let _ = write!(h, ",{prefix}{i}");
    }
    h
}

struct Files {
    scans: CsvOut,
    odometry: CsvOut,
    labels: CsvOut,
    truth_ranges: CsvOut,
    robot_truth: CsvOut,
    people: CsvOut,
    pallets: CsvOut,
    rtls: CsvOut,
}

impl Files {
    fn create(dir: &Path, beams: usize) -> std::io::Result<Self> {
        Ok(Self {
            scans: CsvOut::create(dir, "scans.csv", &beam_header("r", beams, "frame,stamp_s"))?,
            odometry: CsvOut::create(
                dir,
                "odometry.csv",
                "frame,stamp_s,x_m,y_m,yaw_rad,vx_mps,vy_mps,wz_radps",
            )?,
            labels: CsvOut::create(dir, "labels.csv", &beam_header("l", beams, "frame"))?,
            truth_ranges: CsvOut::create(
                dir,
                "truth_ranges.csv",
                &beam_header("t", beams, "frame"),
            )?,
            robot_truth: CsvOut::create(
                dir,
                "robot_truth.csv",
                "frame,x_m,y_m,yaw_rad,sensor_x_m,sensor_y_m,sensor_yaw_rad",
            )?,
            people: CsvOut::create(
                dir,
                "people.csv",
                "frame,id,x_m,y_m,vx_mps,vy_mps,left_x_m,left_y_m,right_x_m,right_y_m,leg_radius_m",
            )?,
            pallets: CsvOut::create(
                dir,
                "pallets.csv",
                "frame,id,x_m,y_m,yaw_rad,c0x_m,c0y_m,c1x_m,c1y_m,c2x_m,c2y_m,c3x_m,c3y_m,height_m",
            )?,
            rtls: CsvOut::create(dir, "rtls.csv", "frame,stamp_s,tag_id,person,x_m,y_m")?,
        })
    }

    fn push(&mut self, f: &Frame) -> std::io::Result<()> {
        let k = f.index;
        let s = &mut self.scans;
        s.field(k);
        s.field(f.stamp_s);
        for r in &f.robot.scan.ranges {
            s.field(r);
        }
        s.end()?;
        let o = &f.robot.odometry;
        let w = &mut self.odometry;
        w.field(k);
        for v in [o.stamp_s, o.pose.x_m, o.pose.y_m, o.pose.yaw_rad] {
            w.field(v);
        }
        for v in [o.twist.vx_mps, o.twist.vy_mps, o.twist.wz_radps] {
            w.field(v);
        }
        w.end()?;
        let l = &mut self.labels;
        l.field(k);
        for b in &f.truth.scan.beams {
            l.field(label_code(b.hit));
        }
        l.end()?;
        let t = &mut self.truth_ranges;
        t.field(k);
        for b in &f.truth.scan.beams {
            t.field(b.range_m);
        }
        t.end()?;
        let (r, sp) = (f.truth.robot_pose_in_world, f.truth.sensor_pose_in_world);
        let w = &mut self.robot_truth;
        w.field(k);
        for v in [r.x_m, r.y_m, r.yaw_rad, sp.x_m, sp.y_m, sp.yaw_rad] {
            w.field(v);
        }
        w.end()?;
        for p in &f.truth.people {
            let w = &mut self.people;
            w.field(k);
            w.field(p.id);
            for v in [p.center.x, p.center.y, p.velocity.x, p.velocity.y] {
                w.field(v);
            }
            for v in [p.left_leg.x, p.left_leg.y, p.right_leg.x, p.right_leg.y, p.leg_radius_m] {
                w.field(v);
            }
            w.end()?;
        }
        for p in &f.truth.pallets {
            let w = &mut self.pallets;
            w.field(k);
            w.field(p.id);
            for v in [p.pose_in_world.x_m, p.pose_in_world.y_m, p.pose_in_world.yaw_rad] {
                w.field(v);
            }
            for c in &p.footprint {
                w.field(c.x);
                w.field(c.y);
            }
            w.field(p.height_m);
            w.end()?;
        }
        for r in &f.rtls {
            let w = &mut self.rtls;
            w.field(k);
            w.field(r.stamp_s);
            w.field(r.tag_id);
            w.field(r.person);
            w.field(r.position.x);
            w.field(r.position.y);
            w.end()?;
        }
        Ok(())
    }

    fn finish(self) -> std::io::Result<BTreeMap<String, String>> {
        let digests = [
            self.scans.finish()?,
            self.odometry.finish()?,
            self.labels.finish()?,
            self.truth_ranges.finish()?,
            self.robot_truth.finish()?,
            self.people.finish()?,
            self.pallets.finish()?,
            self.rtls.finish()?,
        ];
        Ok(FILES.iter().map(|f| f.to_string()).zip(digests).collect())
    }
}

/// Runs `scenario` and writes recording `index` called `name` into the directory `dir` (which
/// must exist and be empty), `recording.json` last. `on_frame` is called after every frame.
pub fn write_recording(
    scenario: &Scenario,
    name: &str,
    index: u32,
    dir: &Path,
    mut on_frame: impl FnMut(),
) -> anyhow::Result<RecordingMeta> {
    let mut sim = Simulator::new(scenario)?;
    let scan_header = sim.lidar().empty_scan(0.0);
    let mut files = Files::create(dir, sim.resolved().lidar.beams)?;
    while let Some(frame) = sim.next_frame()? {
        files.push(&frame)?;
        on_frame();
    }
    let meta = RecordingMeta {
        format: FORMAT.to_string(),
        name: name.to_string(),
        index,
        frames: sim.frame_count(),
        beams: sim.resolved().lidar.beams,
        scenario: scenario.clone(),
        scan_header,
        files: files.finish()?,
    };
    let json = serde_json::to_string_pretty(&meta)? + "\n";
    let mut f = std::fs::File::create(dir.join("recording.json"))?;
    f.write_all(json.as_bytes())?;
    f.sync_all()?;
    Ok(meta)
}
