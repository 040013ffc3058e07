//! PeTra's greedy leg pairing: the closest pair of legs first; a pair makes a person at its
//! midpoint when `min < d < max` (0.10 m < d < 0.50 m).

use scanbench_types::{Point2, Pose2};
use serde::{Deserialize, Serialize};

/// One leg estimate, metres, in the frame the caller states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegEstimate {
    /// Position.
    pub position: Point2,
    /// Confidence in [0, 1] (the largest leg probability in its blob).
    pub score: f32,
    /// Pixels in its blob (or contour).
    pub area_px: usize,
}

/// One person estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PersonEstimate {
    /// Position (the midpoint of its legs when they are known).
    pub position: Point2,
    /// The two legs it was made from; `None` when the legs are unknown.
    pub legs: Option<[Point2; 2]>,
    /// Confidence in [0, 1] (mean of its legs' scores), for precision-recall curves.
    pub score: f32,
}

/// Legs and people of one scan in one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PeopleFrame {
    /// Every leg found (after merging fragments, see [`PairingConfig::merge_within_m`]).
    pub legs: Vec<LegEstimate>,
    /// The people the pairing made, in pairing order.
    pub people: Vec<PersonEstimate>,
    /// The legs left over after pairing (PeTra feeds them to the tracker too).
    pub unpaired_legs: Vec<LegEstimate>,
}

impl PeopleFrame {
    /// The same frame with every position mapped by `pose` (e.g. laser → odom with the laser's
    /// pose in odom).
    pub fn transformed(&self, pose: &Pose2) -> PeopleFrame {
        let leg =
            |l: &LegEstimate| LegEstimate { position: pose.transform_point(l.position), ..*l };
        PeopleFrame {
            legs: self.legs.iter().map(leg).collect(),
            people: self
                .people
                .iter()
                .map(|p| PersonEstimate {
                    position: pose.transform_point(p.position),
                    legs: p.legs.map(|[a, b]| [pose.transform_point(a), pose.transform_point(b)]),
                    score: p.score,
                })
                .collect(),
            unpaired_legs: self.unpaired_legs.iter().map(leg).collect(),
        }
    }

    /// The people as shared [`scanbench_types::Detection`]s.
    pub fn person_detections(&self) -> Vec<scanbench_types::Detection> {
        self.people.iter().map(|p| detection(p.position, p.score)).collect()
    }

    /// The unpaired legs as shared [`scanbench_types::Detection`]s.
    pub fn unpaired_leg_detections(&self) -> Vec<scanbench_types::Detection> {
        self.unpaired_legs.iter().map(|l| detection(l.position, l.score)).collect()
    }
}

fn detection(p: Point2, score: f32) -> scanbench_types::Detection {
    scanbench_types::Detection { x_m: p.x, y_m: p.y, score }
}

/// Pairing distances and behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PairingConfig {
    /// A pair closer than this is not a person, metres (PeTra: 0.10).
    pub min_leg_distance_m: f64,
    /// A pair farther than this is not a person, metres (PeTra: 0.50).
    pub max_leg_distance_m: f64,
    /// The original stops at the first closest pair that fails the distance test, leaving every
    /// other leg unpaired; the corrected default skips that pair and continues.
    pub stop_at_first_failure: bool,
    /// Before pairing, legs closer than this are merged into one (area-weighted), metres; 0
    /// disables it (the original). Grazing edge beams make 1-pixel blobs a few centimetres off
    /// a leg's main blob; merging them stops the corrected pairing from pairing two such
    /// fragments into a second, duplicate person.
    pub merge_within_m: f64,
}

impl PairingConfig {
    /// The original's behaviour.
    pub const fn original() -> Self {
        Self {
            min_leg_distance_m: 0.10,
            max_leg_distance_m: 0.50,
            stop_at_first_failure: true,
            merge_within_m: 0.0,
        }
    }
    /// The corrected default: same distances, fragments within 0.10 m merged, continues past
    /// failing pairs.
    pub const fn corrected() -> Self {
        Self { stop_at_first_failure: false, merge_within_m: 0.10, ..Self::original() }
    }
}

impl Default for PairingConfig {
    fn default() -> Self {
        Self::corrected()
    }
}

/// Pairs `legs` greedily, closest pair first (ties by leg order, as the original's strict `<`).
pub fn pair_legs(legs: Vec<LegEstimate>, cfg: &PairingConfig) -> PeopleFrame {
    let legs = merge_close_legs(legs, cfg.merge_within_m);
    let n = legs.len();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(n * n.saturating_sub(1) / 2);
    for i in 0..n {
        for j in i + 1..n {
            pairs.push((legs[i].position.dist(legs[j].position), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut used = vec![false; n];
    let mut people = Vec::new();
    for (d, i, j) in pairs {
        if used[i] || used[j] {
            continue;
        }
        if cfg.min_leg_distance_m < d && d < cfg.max_leg_distance_m {
            used[i] = true;
            used[j] = true;
            let (a, b) = (legs[i], legs[j]);
            people.push(PersonEstimate {
                position: (a.position + b.position) * 0.5,
                legs: Some([a.position, b.position]),
                score: 0.5 * (a.score + b.score),
            });
        } else if cfg.stop_at_first_failure {
            break;
        }
    }
    let unpaired_legs = legs.iter().zip(&used).filter(|(_, u)| !**u).map(|(l, _)| *l).collect();
    PeopleFrame { legs, people, unpaired_legs }
}

/// Repeatedly merges the closest two legs while they are closer than `within_m`: the merged
/// leg sits at the area-weighted mean, keeps the larger score and the summed area, and takes
/// the place of the earlier of the two.
pub fn merge_close_legs(mut legs: Vec<LegEstimate>, within_m: f64) -> Vec<LegEstimate> {
    if within_m.is_nan() || within_m <= 0.0 {
        return legs;
    }
    loop {
        let mut best: Option<(f64, usize, usize)> = None;
        for i in 0..legs.len() {
            for j in i + 1..legs.len() {
                let d = legs[i].position.dist(legs[j].position);
                if d < within_m && best.is_none_or(|b| d < b.0) {
                    best = Some((d, i, j));
                }
            }
        }
        let Some((_, i, j)) = best else { return legs };
        let (a, b) = (legs[i], legs.remove(j));
        let (wa, wb) = (a.area_px.max(1) as f64, b.area_px.max(1) as f64);
        legs[i] = LegEstimate {
            position: (a.position * wa + b.position * wb) * (1.0 / (wa + wb)),
            score: a.score.max(b.score),
            area_px: a.area_px + b.area_px,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(x: f64, y: f64) -> LegEstimate {
        LegEstimate { position: Point2::new(x, y), score: 1.0, area_px: 4 }
    }

    #[test]
    fn a_pair_within_limits_is_a_person_at_the_midpoint() {
        let f = pair_legs(vec![leg(2.0, 0.15), leg(2.0, -0.15)], &PairingConfig::corrected());
        assert_eq!(f.people.len(), 1);
        assert!(
            (f.people[0].position.x - 2.0).abs() < 1e-12 && f.people[0].position.y.abs() < 1e-12
        );
        assert!(f.unpaired_legs.is_empty());
    }

    #[test]
    fn original_stops_at_first_failing_pair_corrected_continues() {
        // The closest pair (5 cm apart: one leg split in two blobs) fails d > 0.10 m.
        let legs = vec![leg(1.0, 0.0), leg(1.0, 0.05), leg(3.0, 0.1), leg(3.0, -0.2)];
        let orig = pair_legs(legs.clone(), &PairingConfig::original());
        assert!(orig.people.is_empty());
        assert_eq!(orig.unpaired_legs.len(), 4);
        // The 5 cm pair is skipped, the 0.30 m pair at x = 3 m makes a person at (3, -0.05);
        // the two legs at x = 1 m have no partner within 0.5 m.
        let no_merge = PairingConfig { merge_within_m: 0.0, ..PairingConfig::corrected() };
        let fixed = pair_legs(legs.clone(), &no_merge);
        assert_eq!(fixed.people.len(), 1);
        let p = fixed.people[0].position;
        assert!((p.x - 3.0).abs() < 1e-12 && (p.y + 0.05).abs() < 1e-12);
        assert_eq!(fixed.unpaired_legs.len(), 2);
        // Merging first turns the two fragments at x = 1 m into one leg at their midpoint.
        let merged = pair_legs(legs, &PairingConfig::corrected());
        assert_eq!(merged.legs.len(), 3);
        assert!((merged.legs[0].position.y - 0.025).abs() < 1e-12);
        assert_eq!(merged.unpaired_legs.len(), 1);
    }

    #[test]
    fn too_far_legs_stay_unpaired() {
        let f = pair_legs(vec![leg(1.0, 0.0), leg(1.0, 0.5)], &PairingConfig::corrected());
        assert!(f.people.is_empty());
        assert_eq!(f.unpaired_legs.len(), 2);
    }
}
