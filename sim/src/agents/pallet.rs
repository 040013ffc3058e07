//! The Euro pallet (EPAL 1) as horizontal slices, with an optional load and stacking.
//!
//! Pallet frame: origin at the centre of the 1200 × 800 mm footprint, x along the 1200 mm side,
//! y along the 800 mm side, z up from the floor. The slice table (millimetres, from a corner, as
//! in `shared/REFERENCE.md`):
//!
//! | height | what a scan plane cuts |
//! | --- | --- |
//! | 0-22 | 3 bottom boards: x 0-1200 × y {0-100, 327.5-472.5, 700-800} |
//! | 22-100 | 9 blocks: x {0-145, 527.5-672.5, 1055-1200} × y {0-100, 327.5-472.5, 700-800} |
//! | 100-122 | 3 stringer boards: x {0-145, 527.5-672.5, 1055-1200} × y 0-800 |
//! | 122-144 | 5 deck boards: x 0-1200 × y {0-145, 186.25-286.25, 327.5-472.5, 513.75-613.75, 655-800} |
//!
//! Slices are half-open in height (`[lo, hi)`). A stack of `n` pallets repeats the table every
//! 144 mm; a load is a box on the top deck from `n · 144 mm` up to its height.
//!
//! ```
//! use scanbench_sim::agents::Pallet;
//! use scanbench_types::Pose2;
//! let pallet = Pallet::new(0, Pose2::new(2.0, 0.0, 0.0))?;
//! assert_eq!(pallet.segments_at(0.05)?.len(), 9 * 4); // nine blocks
//! assert!(pallet.segments_at(0.20)?.is_empty()); // an empty pallet is 144 mm tall
//! # Ok::<(), scanbench_sim::agents::AgentError>(())
//! ```

use super::error::{AgentError, Result, check_range};
use crate::plane::{MaterialId, Segment};
use scanbench_types::{HitKind, Point2, Pose2};

/// Length of an EPAL 1 pallet (x), metres.
pub const EPAL_LENGTH_M: f64 = 1.2;
/// Width of an EPAL 1 pallet (y), metres.
pub const EPAL_WIDTH_M: f64 = 0.8;
/// Height of an EPAL 1 pallet, metres.
pub const EPAL_HEIGHT_M: f64 = 0.144;

/// A rectangle `(x0, x1, y0, y1)` in millimetres from the pallet corner.
type RectMm = (f64, f64, f64, f64);

const ROWS_Y: [(f64, f64); 3] = [(0.0, 100.0), (327.5, 472.5), (700.0, 800.0)];
const COLS_X: [(f64, f64); 3] = [(0.0, 145.0), (527.5, 672.5), (1055.0, 1200.0)];
const DECK_Y: [(f64, f64); 5] =
    [(0.0, 145.0), (186.25, 286.25), (327.5, 472.5), (513.75, 613.75), (655.0, 800.0)];

/// The rectangles one pallet shows at `h_mm` above its own base (`0 <= h_mm < 144`).
fn slice_rects_mm(h_mm: f64) -> Vec<RectMm> {
    if h_mm < 22.0 {
        ROWS_Y.iter().map(|&(y0, y1)| (0.0, 1200.0, y0, y1)).collect()
    } else if h_mm < 100.0 {
        COLS_X
            .iter()
            .flat_map(|&(x0, x1)| ROWS_Y.iter().map(move |&(y0, y1)| (x0, x1, y0, y1)))
            .collect()
    } else if h_mm < 122.0 {
        COLS_X.iter().map(|&(x0, x1)| (x0, x1, 0.0, 800.0)).collect()
    } else {
        DECK_Y.iter().map(|&(y0, y1)| (0.0, 1200.0, y0, y1)).collect()
    }
}

/// A box load on the top deck.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PalletLoad {
    /// Size along the pallet's x (1200 mm side), metres.
    pub length_m: f64,
    /// Size along the pallet's y (800 mm side), metres.
    pub width_m: f64,
    /// Height of the load above the deck, metres.
    pub height_m: f64,
    /// Centre of the load in the pallet frame, metres.
    #[serde(default)]
    pub offset_m: Point2,
}

/// How to place a pallet (a scene-file entry).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PalletSpec {
    /// Pallet id.
    pub id: u32,
    /// Pose of the footprint centre, world (x along the 1200 mm side).
    pub pose_in_world: Pose2,
    /// Optional box load on the top deck.
    #[serde(default)]
    pub load: Option<PalletLoad>,
    /// Number of stacked pallets (1 when absent).
    #[serde(default = "one")]
    pub stack_count: u32,
}

fn one() -> u32 {
    1
}

impl PalletSpec {
    /// Builds the pallet, checking every field.
    pub fn build(&self) -> Result<Pallet> {
        let pallet = Pallet::new(self.id, self.pose_in_world)?.stacked(self.stack_count)?;
        match self.load {
            Some(load) => pallet.with_load(load),
            None => Ok(pallet),
        }
    }
}

/// Exact ground truth of one pallet.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PalletTruth {
    /// Pallet id.
    pub id: u32,
    /// Pose of the footprint centre, world.
    pub pose_in_world: Pose2,
    /// The 1200 × 800 mm footprint, world, counter-clockwise.
    pub footprint: [Point2; 4],
    /// Height of the top of the stack and load, metres.
    pub height_m: f64,
}

/// A Euro pallet (or a stack of them) placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Pallet {
    id: u32,
    pose_in_world: Pose2,
    load: Option<PalletLoad>,
    stack_count: u32,
    material: MaterialId,
}

impl Pallet {
    /// One empty pallet with its footprint centre at `pose_in_world`.
    pub fn new(id: u32, pose_in_world: Pose2) -> Result<Self> {
        if !pose_in_world.is_finite() {
            return Err(AgentError::InvalidParameter {
                model: format!("pallet {id}"),
                name: "pose_in_world",
                value: f64::NAN,
                reason: "pose must be finite",
            });
        }
        Ok(Self { id, pose_in_world, load: None, stack_count: 1, material: 0 })
    }

    /// Puts a box load on the top deck.
    pub fn with_load(mut self, load: PalletLoad) -> Result<Self> {
        let m = format!("pallet {}", self.id);
        check_range(&m, "load length_m", load.length_m, 0.01, 3.0, "0.01..=3 m")?;
        check_range(&m, "load width_m", load.width_m, 0.01, 3.0, "0.01..=3 m")?;
        check_range(&m, "load height_m", load.height_m, 0.001, 3.0, "0.001..=3 m")?;
        check_range(&m, "load offset x", load.offset_m.x, -1.0, 1.0, "-1..=1 m")?;
        check_range(&m, "load offset y", load.offset_m.y, -1.0, 1.0, "-1..=1 m")?;
        self.load = Some(load);
        Ok(self)
    }

    /// Makes this a stack of `count` pallets (1..=20).
    pub fn stacked(mut self, count: u32) -> Result<Self> {
        let m = format!("pallet {}", self.id);
        check_range(&m, "stack_count", f64::from(count), 1.0, 20.0, "1..=20")?;
        self.stack_count = count;
        Ok(self)
    }

    /// Sets the surface material.
    pub fn with_material(mut self, material: MaterialId) -> Self {
        self.material = material;
        self
    }

    /// Pallet id (the `pallet` of the labels).
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Pose of the footprint centre, world.
    pub fn pose_in_world(&self) -> Pose2 {
        self.pose_in_world
    }

    /// The load, if any.
    pub fn load(&self) -> Option<&PalletLoad> {
        self.load.as_ref()
    }

    /// Number of stacked pallets.
    pub fn stack_count(&self) -> u32 {
        self.stack_count
    }

    /// Height of the top of the stack and load, metres.
    pub fn height_m(&self) -> f64 {
        f64::from(self.stack_count) * EPAL_HEIGHT_M + self.load.map_or(0.0, |l| l.height_m)
    }

    /// Exact ground truth.
    pub fn truth(&self) -> PalletTruth {
        PalletTruth {
            id: self.id,
            pose_in_world: self.pose_in_world,
            footprint: self.footprint(),
            height_m: self.height_m(),
        }
    }

    /// The exact 1200 × 800 mm footprint, world, counter-clockwise from the (-x, -y) corner.
    pub fn footprint(&self) -> [Point2; 4] {
        self.corners(
            -EPAL_LENGTH_M / 2.0,
            EPAL_LENGTH_M / 2.0,
            -EPAL_WIDTH_M / 2.0,
            EPAL_WIDTH_M / 2.0,
        )
    }

    fn corners(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> [Point2; 4] {
        [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            .map(|(x, y)| self.pose_in_world.transform_point(Point2::new(x, y)))
    }

    /// The rectangles cut by a horizontal plane at `height_m`, each as its four world corners
    /// counter-clockwise.
    pub fn rectangles_at(&self, height_m: f64) -> Result<Vec<[Point2; 4]>> {
        if !height_m.is_finite() {
            return Err(AgentError::InvalidParameter {
                model: format!("pallet {}", self.id),
                name: "height_m",
                value: height_m,
                reason: "scan height must be finite",
            });
        }
        let stack_top_m = f64::from(self.stack_count) * EPAL_HEIGHT_M;
        if height_m < 0.0 {
            return Ok(Vec::new());
        }
        if height_m < stack_top_m {
            let level = (height_m / EPAL_HEIGHT_M).floor();
            let h_mm = ((height_m - level * EPAL_HEIGHT_M) * 1000.0).clamp(0.0, 143.999);
            let (ox, oy) = (EPAL_LENGTH_M / 2.0, EPAL_WIDTH_M / 2.0);
            return Ok(slice_rects_mm(h_mm)
                .into_iter()
                .map(|(x0, x1, y0, y1)| {
                    self.corners(
                        x0 / 1000.0 - ox,
                        x1 / 1000.0 - ox,
                        y0 / 1000.0 - oy,
                        y1 / 1000.0 - oy,
                    )
                })
                .collect());
        }
        Ok(match self.load {
            Some(l) if height_m < stack_top_m + l.height_m => {
                let (hx, hy) = (l.length_m / 2.0, l.width_m / 2.0);
                let c = l.offset_m;
                vec![self.corners(c.x - hx, c.x + hx, c.y - hy, c.y + hy)]
            }
            _ => Vec::new(),
        })
    }

    /// The outline at `height_m` as closed counter-clockwise rectangles (four one-sided
    /// segments each), labelled [`HitKind::Pallet`].
    pub fn segments_at(&self, height_m: f64) -> Result<Vec<Segment>> {
        let label = HitKind::Pallet { pallet: self.id };
        Ok(self
            .rectangles_at(height_m)?
            .iter()
            .flat_map(|r| {
                (0..4).map(move |k| Segment {
                    a: r[k],
                    b: r[(k + 1) % 4],
                    two_sided: false,
                    label,
                    material: self.material,
                })
            })
            .collect())
    }

    /// The faces at `height_m` that face `viewpoint` (its outward side towards the viewpoint).
    /// Occlusion between the pieces is left to the ray caster.
    pub fn visible_faces_at(&self, height_m: f64, viewpoint: Point2) -> Result<Vec<Segment>> {
        let mut faces = self.segments_at(height_m)?;
        faces.retain(|s| (s.b - s.a).cross(viewpoint - s.a) < 0.0);
        Ok(faces)
    }
}
