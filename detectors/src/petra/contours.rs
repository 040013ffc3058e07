//! OpenCV's `findContours` (Suzuki–Abe border following, all borders as with `RETR_TREE`) and
//! its contour `moments`, reproduced so that the original's centroids, including the
//! zero-area-contour phantom at pixel (0, 0), can be run faithfully.
//!
//! Suzuki, S. and Abe, K., "Topological structural analysis of digitized binary images by border
//! following", CVGIP 30(1), 1985. Foreground is 8-connected, background 4-connected; an outer
//! border starts at a foreground pixel whose left neighbour is background, a hole border at one
//! whose right neighbour is background. The image is padded with a background frame, as OpenCV
//! does.

/// One border: the visited pixel centres `(col, row)` in tracing order (closed implicitly).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Contour {
    /// Pixel positions `(x = col, y = row)`, as OpenCV's `cv::Point`.
    pub points: Vec<(i32, i32)>,
    /// A hole border (inside a blob) rather than an outer one.
    pub is_hole: bool,
}

/// Neighbour offsets `(dcol, drow)` in counter-clockwise order on screen (row axis down):
/// east, north-east, north, north-west, west, south-west, south, south-east.
const DIRS: [(i32, i32); 8] =
    [(1, 0), (1, -1), (0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1)];

fn dir_of(dc: i32, dr: i32) -> usize {
    DIRS.iter().position(|&d| d == (dc, dr)).unwrap_or(0)
}

/// Every border of the foreground (`mask[row * size + col]`) of a square `size × size` image,
/// in the order the raster scan meets them.
pub fn find_contours(mask: &[bool], size: usize) -> Vec<Contour> {
    let w = size + 2;
    let mut f = vec![0i32; w * w];
    for r in 0..size {
        for c in 0..size {
            if mask[r * size + c] {
                f[(r + 1) * w + c + 1] = 1;
            }
        }
    }
    let at = |r: i32, c: i32| r as usize * w + c as usize;
    let mut contours = Vec::new();
    let mut nbd = 1i32;
    for r in 1..=size as i32 {
        for c in 1..=size as i32 {
            let v = f[at(r, c)];
            if v == 0 {
                continue;
            }
            let start = if v == 1 && f[at(r, c - 1)] == 0 {
                Some(((c - 1, r), false))
            } else if v >= 1 && f[at(r, c + 1)] == 0 {
                Some(((c + 1, r), true))
            } else {
                None
            };
            if let Some((from, is_hole)) = start {
                nbd += 1;
                let points = follow(&mut f, w, (c, r), from, nbd);
                let points = points.into_iter().map(|(x, y)| (x - 1, y - 1)).collect();
                contours.push(Contour { points, is_hole });
            }
        }
    }
    contours
}

/// Follows one border from `start` (whose background neighbour is `from`), marking it with
/// `nbd` (Suzuki–Abe steps 3.1–3.5). Returns the visited pixels in padded coordinates.
fn follow(
    f: &mut [i32],
    w: usize,
    start: (i32, i32),
    from: (i32, i32),
    nbd: i32,
) -> Vec<(i32, i32)> {
    let at = |(c, r): (i32, i32)| r as usize * w + c as usize;
    let step = |p: (i32, i32), d: usize| (p.0 + DIRS[d].0, p.1 + DIRS[d].1);
    // 3.1: clockwise from `from` around `start` for the first foreground pixel.
    let d0 = dir_of(from.0 - start.0, from.1 - start.1);
    let first = (0..8).map(|k| (d0 + 8 - k) % 8).find(|&d| f[at(step(start, d))] != 0);
    let Some(d1) = first else {
        f[at(start)] = -nbd;
        return vec![start];
    };
    let p1 = step(start, d1);
    let mut points = vec![start];
    let (mut p2, mut p3) = (p1, start);
    loop {
        // 3.3: counter-clockwise from the element after p2 around p3.
        let d2 = dir_of(p2.0 - p3.0, p2.1 - p3.1);
        let mut east_examined_zero = false;
        let mut p4 = p3;
        for k in 1..=8 {
            let d = (d2 + k) % 8;
            let q = step(p3, d);
            if f[at(q)] != 0 {
                p4 = q;
                break;
            }
            if d == 0 {
                east_examined_zero = true;
            }
        }
        // 3.4: mark p3.
        let i3 = at(p3);
        if east_examined_zero {
            f[i3] = -nbd;
        } else if f[i3] == 1 {
            f[i3] = nbd;
        }
        // 3.5: back at the start, about to repeat the first move.
        if p4 == start && p3 == p1 {
            break;
        }
        p2 = p3;
        p3 = p4;
        points.push(p3);
        if points.len() > 8 * w * w {
            break; // cannot happen on a finite image; guards against a logic error looping
        }
    }
    points
}

/// OpenCV's contour moments `(m00, m10, m01)` by Green's theorem over the closed polygon; all
/// zero when the polygon's doubled area is within `f32::EPSILON` of zero, as OpenCV does.
pub fn contour_moments(points: &[(i32, i32)]) -> (f64, f64, f64) {
    if points.len() < 2 {
        return (0.0, 0.0, 0.0);
    }
    let (mut a00, mut a10, mut a01) = (0.0f64, 0.0f64, 0.0f64);
    let mut prev = points[points.len() - 1];
    for &cur in points {
        let (x0, y0) = (prev.0 as f64, prev.1 as f64);
        let (x1, y1) = (cur.0 as f64, cur.1 as f64);
        let dxy = x0 * y1 - x1 * y0;
        a00 += dxy;
        a10 += dxy * (x0 + x1);
        a01 += dxy * (y0 + y1);
        prev = cur;
    }
    if a00.abs() <= f32::EPSILON as f64 {
        return (0.0, 0.0, 0.0);
    }
    let sign = a00.signum();
    (a00 * 0.5 * sign, a10 * sign / 6.0, a01 * sign / 6.0)
}

/// The original's centroid `(x = col, y = row)`: `m10 / (m00 + 1e-5)`, `m01 / (m00 + 1e-5)`
/// stored as `f32` — `(0, 0)` for a zero-area contour.
pub fn opencv_centroid(points: &[(i32, i32)]) -> (f32, f32) {
    let (m00, m10, m01) = contour_moments(points);
    ((m10 / (m00 + 1e-5)) as f32, (m01 / (m00 + 1e-5)) as f32)
}
