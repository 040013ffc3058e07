//! Detections, tracks and ground truth as MOTChallenge-style text files, adapted to points, so
//! external tools can recompute every number, and any tracker's output can be scored.
//!
//! One object per line, comma-separated, no header, five columns:
//!
//! | column | name | meaning |
//! | --- | --- | --- |
//! | 1 | `frame` | frame number (MOTChallenge counts from 1), integer >= 0 |
//! | 2 | `id` | track / person id, integer >= 0; `-1` for detections without identity |
//! | 3 | `x` | x, metres (MOTChallenge's `bb_left` column becomes the point's x) |
//! | 4 | `y` | y, metres |
//! | 5 | `score` | detection / track confidence; in ground truth the "consider" flag: 1 scored, 0 ignored (the row is dropped, as TrackEval drops zero-marked ground truth) |
//!
//! Spaces around fields are allowed, blank lines and lines starting with `#` are skipped.
//! Numbers are written with Rust's shortest round-trip formatting, so export then import is
//! lossless. Malformed input is an error naming the line and column.
//!
//! ```
//! use scanbench::score::motchallenge::{IdRule, read_rows, write_rows, MotRow};
//! let rows = vec![MotRow { frame: 1, id: Some(3), x_m: 1.5, y_m: -0.25, score: 0.9 }];
//! let mut text = Vec::new();
//! write_rows(&mut text, &rows).unwrap();
//! assert_eq!(String::from_utf8(text.clone()).unwrap(), "1,3,1.5,-0.25,0.9\n");
//! assert_eq!(read_rows(&text[..], "t.txt", IdRule::Required).unwrap(), rows);
//! let err = read_rows(&b"1,3,abc,0,1\n"[..], "t.txt", IdRule::Required).unwrap_err();
//! assert_eq!(err.to_string(), "t.txt:1: column 3: x: 'abc' is not a number");
//! ```

use super::error::{Result, ScoreError};
use super::tracking::{TrackedPoint, TrackingFrame, TrackingSequence};
use scanbench_types::{Detection, Point2, Track};
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::Path;

/// One line of a MOTChallenge-style point file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotRow {
    /// Frame number.
    pub frame: u64,
    /// Id, `None` written as `-1`.
    pub id: Option<u64>,
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Confidence, or the ground-truth "consider" flag.
    pub score: f32,
}

/// Whether rows must carry an id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdRule {
    /// Tracks and ground truth: `-1` is an error.
    Required,
    /// Detections: `-1` allowed.
    Optional,
}

/// Writes rows, one per line.
pub fn write_rows<W: Write>(writer: W, rows: &[MotRow]) -> Result<()> {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(writer);
    for r in rows {
        let id = r.id.map_or("-1".to_string(), |id| id.to_string());
        w.write_record([
            r.frame.to_string(),
            id,
            r.x_m.to_string(),
            r.y_m.to_string(),
            r.score.to_string(),
        ])?;
    }
    w.flush().map_err(csv::Error::from)?;
    Ok(())
}

/// Writes rows to a file.
pub fn write_file(path: &Path, rows: &[MotRow]) -> Result<()> {
    let file = std::fs::File::create(path)
        .map_err(|source| ScoreError::Io { path: path.to_path_buf(), source })?;
    write_rows(std::io::BufWriter::new(file), rows)
}

/// Parses rows; `source_name` names the input in errors.
pub fn read_rows<R: Read>(reader: R, source_name: &str, ids: IdRule) -> Result<Vec<MotRow>> {
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(reader);
    let mut rows = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        let more = rd.read_record(&mut record).map_err(|e| ScoreError::Parse {
            source_name: source_name.to_string(),
            line: e.position().map_or(0, |p| p.line()),
            column: 0,
            message: e.to_string(),
        })?;
        if !more {
            break;
        }
        let line = record.position().map_or(0, |p| p.line());
        let err = |column: usize, message: String| ScoreError::Parse {
            source_name: source_name.to_string(),
            line,
            column,
            message,
        };
        if record.len() != 5 {
            return Err(err(
                0,
                format!("expected 5 columns (frame,id,x,y,score), found {}", record.len()),
            ));
        }
        let frame: u64 = record[0]
            .parse()
            .map_err(|_| err(1, format!("frame: '{}' is not an integer >= 0", &record[0])))?;
        let id: i64 = record[1]
            .parse()
            .map_err(|_| err(2, format!("id: '{}' is not an integer", &record[1])))?;
        let id = match (id, ids) {
            (-1, IdRule::Optional) => None,
            (id, _) if id >= 0 => Some(id as u64),
            (id, IdRule::Required) => {
                return Err(err(2, format!("id: {id} is not an id >= 0 (required here)")));
            }
            (id, IdRule::Optional) => {
                return Err(err(2, format!("id: {id} is neither >= 0 nor -1")));
            }
        };
        let number = |column: usize, name: &str| -> Result<f64> {
            let text = &record[column - 1];
            let v: f64 = text
                .parse()
                .map_err(|_| err(column, format!("{name}: '{text}' is not a number")))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(err(column, format!("{name}: {text} is not finite")))
            }
        };
        let x_m = number(3, "x")?;
        let y_m = number(4, "y")?;
        let score = number(5, "score")? as f32;
        rows.push(MotRow { frame, id, x_m, y_m, score });
    }
    Ok(rows)
}

/// Reads rows from a file.
pub fn read_file(path: &Path, ids: IdRule) -> Result<Vec<MotRow>> {
    let file = std::fs::File::open(path)
        .map_err(|source| ScoreError::Io { path: path.to_path_buf(), source })?;
    read_rows(std::io::BufReader::new(file), &path.display().to_string(), ids)
}

/// Rows for one frame of detections (id `-1`).
pub fn detection_rows(frame: u64, detections: &[Detection]) -> Vec<MotRow> {
    detections
        .iter()
        .map(|d| MotRow { frame, id: None, x_m: d.x_m, y_m: d.y_m, score: d.score })
        .collect()
}

/// Rows for one frame of tracks.
pub fn track_rows(frame: u64, tracks: &[Track]) -> Vec<MotRow> {
    tracks
        .iter()
        .map(|t| MotRow { frame, id: Some(t.id), x_m: t.x_m, y_m: t.y_m, score: t.score })
        .collect()
}

/// Rows for one frame of ground truth (flag 1).
pub fn ground_truth_rows(frame: u64, people: &[TrackedPoint]) -> Vec<MotRow> {
    people
        .iter()
        .map(|p| MotRow { frame, id: Some(p.id), x_m: p.position.x, y_m: p.position.y, score: 1.0 })
        .collect()
}

/// Rows of a whole sequence: `(ground truth, hypotheses)`, frame `k` of the sequence written as
/// frame `k + 1`.
pub fn sequence_rows(seq: &TrackingSequence) -> (Vec<MotRow>, Vec<MotRow>) {
    let mut gt = Vec::new();
    let mut hyp = Vec::new();
    for (k, f) in seq.frames.iter().enumerate() {
        gt.extend(ground_truth_rows(k as u64 + 1, &f.gt));
        hyp.extend(f.hyp.iter().map(|p| MotRow {
            frame: k as u64 + 1,
            id: Some(p.id),
            x_m: p.position.x,
            y_m: p.position.y,
            score: 1.0,
        }));
    }
    (gt, hyp)
}

/// Builds a tracking sequence from ground-truth and hypothesis rows: one frame per distinct
/// frame number present in either (in increasing order; frames absent from both files change no
/// metric). Ground-truth rows with flag 0 are dropped. Rows without an id are an error.
pub fn rows_to_sequence(name: &str, gt: &[MotRow], hyp: &[MotRow]) -> Result<TrackingSequence> {
    let mut frames: BTreeMap<u64, TrackingFrame> = BTreeMap::new();
    for (side, rows) in [("ground truth", gt), ("hypothesis", hyp)] {
        for r in rows {
            if side == "ground truth" && r.score == 0.0 {
                continue;
            }
            let id = r.id.ok_or_else(|| ScoreError::InvalidInput {
                what: "id",
                context: format!("{side} row of frame {} in '{name}'", r.frame),
                reason: "tracking rows need an id >= 0",
            })?;
            let p = TrackedPoint { id, position: Point2::new(r.x_m, r.y_m) };
            let frame = frames.entry(r.frame).or_default();
            let list = if side == "ground truth" { &mut frame.gt } else { &mut frame.hyp };
            if list.iter().any(|q| q.id == id) {
                return Err(ScoreError::DuplicateId {
                    side,
                    id,
                    frame: r.frame,
                    sequence: name.to_string(),
                });
            }
            list.push(p);
        }
    }
    Ok(TrackingSequence { name: name.to_string(), frames: frames.into_values().collect() })
}

#[cfg(test)]
#[path = "motchallenge_tests.rs"]
mod tests;
