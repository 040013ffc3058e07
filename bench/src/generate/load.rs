//! Reading a recording back, verifying every file against its digest.

use super::write::{RecordingMeta, hex};
use super::{FILES, FORMAT};
use scanbench_sim::agents::{PalletTruth, PersonTruth, RtlsReading};
use scanbench_sim::record::{Frame, RobotSide, TruthSide};
use scanbench_types::{BeamTruth, HitKind, Odometry, Point2, Pose2, ScanTruth, Twist2};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Why a recording cannot be loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// A file is missing or unreadable.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// `recording.json` is malformed.
    #[error("{path}: {message}")]
    Meta {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A file's content does not match its recorded digest (truncated, edited, corrupt).
    #[error(
        "{path}: sha256 {actual} does not match the recorded {expected} (truncated or corrupt)"
    )]
    Digest {
        /// The file.
        path: PathBuf,
        /// Digest in `recording.json`.
        expected: String,
        /// Digest of the content.
        actual: String,
    },
    /// A row cannot be parsed.
    #[error("{path}:{line}: {reason}")]
    Row {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

/// A recording read back from disk.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// Its `recording.json`.
    pub meta: RecordingMeta,
    /// Every frame, in order.
    pub frames: Vec<Frame>,
}

fn read(path: &Path) -> Result<String, LoadError> {
    std::fs::read_to_string(path).map_err(|source| LoadError::Io { path: path.into(), source })
}

/// Reads and checks `dir/recording.json`.
pub(crate) fn read_meta(dir: &Path) -> Result<RecordingMeta, LoadError> {
    let path = dir.join("recording.json");
    let meta: RecordingMeta = serde_json::from_str(&read(&path)?)
        .map_err(|e| LoadError::Meta { path: path.clone(), message: e.to_string() })?;
    if meta.format != FORMAT {
        return Err(LoadError::Meta {
            path,
            message: format!("format `{}`, expected `{FORMAT}`", meta.format),
        });
    }
    if let Some(f) = FILES.iter().find(|f| !meta.files.contains_key(**f)) {
        return Err(LoadError::Meta { path, message: format!("no digest for `{f}`") });
    }
    Ok(meta)
}

/// Reads `file` of `dir` and checks it against `meta`'s digest.
fn verified(dir: &Path, meta: &RecordingMeta, file: &str) -> Result<String, LoadError> {
    let path = dir.join(file);
    let bytes =
        std::fs::read(&path).map_err(|source| LoadError::Io { path: path.clone(), source })?;
    let actual = hex(&Sha256::digest(&bytes));
    let expected = meta.files[file].clone();
    if actual != expected {
        return Err(LoadError::Digest { path, expected, actual });
    }
    String::from_utf8(bytes).map_err(|_| LoadError::Row {
        path,
        line: 0,
        reason: "not UTF-8".into(),
    })
}

/// Checks every file of the recording in `dir` against its digest without parsing.
pub(crate) fn verify(dir: &Path) -> Result<RecordingMeta, LoadError> {
    let meta = read_meta(dir)?;
    for f in FILES {
        verified(dir, &meta, f)?;
    }
    Ok(meta)
}

/// The data rows of a CSV file: `(line number, fields)`, header checked for its column count.
struct Rows {
    path: PathBuf,
    rows: Vec<(usize, Vec<String>)>,
}

impl Rows {
    fn parse(path: PathBuf, text: &str, columns: usize) -> Result<Self, LoadError> {
        let mut lines = text.lines().enumerate();
        let header = lines.next().map(|(_, h)| h.split(',').count());
        if header != Some(columns) {
            return Err(LoadError::Row {
                path,
                line: 1,
                reason: format!("header has {header:?} columns, expected {columns}"),
            });
        }
        let mut rows = Vec::new();
        for (i, l) in lines {
            let fields: Vec<String> = l.split(',').map(str::to_string).collect();
            if fields.len() != columns {
                return Err(LoadError::Row {
                    path,
                    line: i + 1,
                    reason: format!("{} fields, expected {columns}", fields.len()),
                });
            }
            rows.push((i + 1, fields));
        }
        Ok(Self { path, rows })
    }

    fn err(&self, line: usize, reason: String) -> LoadError {
        LoadError::Row { path: self.path.clone(), line, reason }
    }

    fn num<T: std::str::FromStr>(&self, line: usize, s: &str, what: &str) -> Result<T, LoadError> {
        s.parse().map_err(|_| self.err(line, format!("{what}: cannot parse `{s}`")))
    }

    /// The frame index of a row, checked to be within `frames`.
    fn frame(&self, line: usize, s: &str, frames: u32) -> Result<usize, LoadError> {
        let k: u32 = self.num(line, s, "frame")?;
        if k >= frames {
            return Err(self.err(line, format!("frame {k} beyond the {frames} frames")));
        }
        Ok(k as usize)
    }

    fn floats(&self, line: usize, fields: &[String]) -> Result<Vec<f64>, LoadError> {
        fields.iter().map(|s| self.num::<f64>(line, s, "value")).collect()
    }
}

fn parse_label(s: &str) -> Option<HitKind> {
    let id = || s.get(1..)?.parse::<u32>().ok();
    Some(match s.as_bytes().first()? {
        b'0' if s.len() == 1 => HitKind::Nothing,
        b'W' if s.len() == 1 => HitKind::Wall,
        b'F' if s.len() == 1 => HitKind::Furniture,
        b'L' => HitKind::LeftLeg { person: id()? },
        b'R' => HitKind::RightLeg { person: id()? },
        b'P' => HitKind::Pallet { pallet: id()? },
        b'O' => HitKind::Object { object: id()? },
        _ => return None,
    })
}

impl Recording {
    /// Loads the recording in `dir`, verifying every file's digest and every row.
    pub fn load(dir: &Path) -> Result<Recording, LoadError> {
        let meta = read_meta(dir)?;
        let n = meta.frames as usize;
        let beams = meta.beams;
        let file = |f: &str| -> Result<Rows, LoadError> {
            let cols = match f {
                "scans.csv" => beams + 2,
                "labels.csv" | "truth_ranges.csv" => beams + 1,
                "odometry.csv" => 8,
                "robot_truth.csv" => 7,
                "people.csv" => 11,
                "pallets.csv" => 14,
                _ => 6,
            };
            Rows::parse(dir.join(f), &verified(dir, &meta, f)?, cols)
        };
        let per_frame = |rows: &Rows| -> Result<(), LoadError> {
            if rows.rows.len() != n {
                return Err(rows.err(
                    rows.rows.len() + 1,
                    format!("{} rows, expected {n} frames", rows.rows.len()),
                ));
            }
            for (k, (line, f)) in rows.rows.iter().enumerate() {
                if rows.frame(*line, &f[0], meta.frames)? != k {
                    return Err(rows.err(*line, format!("frame {} out of order", f[0])));
                }
            }
            Ok(())
        };
        let (scans, odo, labels, truth, robot) = (
            file("scans.csv")?,
            file("odometry.csv")?,
            file("labels.csv")?,
            file("truth_ranges.csv")?,
            file("robot_truth.csv")?,
        );
        for r in [&scans, &odo, &labels, &truth, &robot] {
            per_frame(r)?;
        }
        let mut frames = Vec::with_capacity(n);
        for k in 0..n {
            let (sl, s) = &scans.rows[k];
            let stamp_s: f64 = scans.num(*sl, &s[1], "stamp_s")?;
            let mut scan = meta.scan_header.clone();
            scan.stamp_s = stamp_s;
            scan.ranges =
                s[2..].iter().map(|v| scans.num(*sl, v, "range")).collect::<Result<_, _>>()?;
            let (ol, o) = &odo.rows[k];
            let o = odo.floats(*ol, &o[1..])?;
            let odometry = Odometry {
                stamp_s: o[0],
                pose: Pose2::new(o[1], o[2], o[3]),
                twist: Twist2 { vx_mps: o[4], vy_mps: o[5], wz_radps: o[6] },
            };
            let (ll, l) = &labels.rows[k];
            let (tl, t) = &truth.rows[k];
            let mut beams_truth = Vec::with_capacity(beams);
            for (code, range) in l[1..].iter().zip(&t[1..]) {
                let hit = parse_label(code)
                    .ok_or_else(|| labels.err(*ll, format!("bad label `{code}`")))?;
                beams_truth.push(BeamTruth { range_m: truth.num(*tl, range, "range")?, hit });
            }
            let (rl, r) = &robot.rows[k];
            let r = robot.floats(*rl, &r[1..])?;
            frames.push(Frame {
                index: k as u32,
                stamp_s,
                robot: RobotSide { scan, odometry },
                truth: TruthSide {
                    robot_pose_in_world: Pose2::new(r[0], r[1], r[2]),
                    sensor_pose_in_world: Pose2::new(r[3], r[4], r[5]),
                    scan: ScanTruth { beams: beams_truth },
                    people: Vec::new(),
                    pallets: Vec::new(),
                },
                rtls: Vec::new(),
            });
        }
        let people = file("people.csv")?;
        for (line, f) in &people.rows {
            let k = people.frame(*line, &f[0], meta.frames)?;
            let id = people.num(*line, &f[1], "id")?;
            let v = people.floats(*line, &f[2..])?;
            frames[k].truth.people.push(PersonTruth {
                id,
                center: Point2::new(v[0], v[1]),
                velocity: Point2::new(v[2], v[3]),
                left_leg: Point2::new(v[4], v[5]),
                right_leg: Point2::new(v[6], v[7]),
                leg_radius_m: v[8],
            });
        }
        let pallets = file("pallets.csv")?;
        for (line, f) in &pallets.rows {
            let k = pallets.frame(*line, &f[0], meta.frames)?;
            let id = pallets.num(*line, &f[1], "id")?;
            let v = pallets.floats(*line, &f[2..])?;
            let c = |i: usize| Point2::new(v[3 + 2 * i], v[4 + 2 * i]);
            frames[k].truth.pallets.push(PalletTruth {
                id,
                pose_in_world: Pose2::new(v[0], v[1], v[2]),
                footprint: [c(0), c(1), c(2), c(3)],
                height_m: v[11],
            });
        }
        let rtls = file("rtls.csv")?;
        for (line, f) in &rtls.rows {
            let k = rtls.frame(*line, &f[0], meta.frames)?;
            frames[k].rtls.push(RtlsReading {
                stamp_s: rtls.num(*line, &f[1], "stamp_s")?,
                tag_id: rtls.num(*line, &f[2], "tag_id")?,
                person: rtls.num(*line, &f[3], "person")?,
                position: Point2::new(
                    rtls.num(*line, &f[4], "x_m")?,
                    rtls.num(*line, &f[5], "y_m")?,
                ),
            });
        }
        Ok(Recording { meta, frames })
    }
}
