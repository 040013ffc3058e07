use super::super::{blobs, contour_moments, find_contours, opencv_centroid};

fn mask(size: usize, on: &[(usize, usize)]) -> Vec<bool> {
    let mut m = vec![false; size * size];
    for &(r, c) in on {
        m[r * size + c] = true;
    }
    m
}

#[test]
fn single_pixel_is_a_zero_area_contour_with_centroid_at_the_origin() {
    let cs = find_contours(&mask(5, &[(2, 3)]), 5);
    assert_eq!(cs.len(), 1);
    assert_eq!(cs[0].points, vec![(3, 2)]);
    assert_eq!(opencv_centroid(&cs[0].points), (0.0, 0.0));
}

#[test]
fn thin_line_has_zero_area_too() {
    let cs = find_contours(&mask(6, &[(1, 1), (1, 2), (1, 3)]), 6);
    assert_eq!(cs.len(), 1);
    // Traced out and back: (1,1) (2,1) (3,1) (2,1).
    assert_eq!(cs[0].points.len(), 4);
    assert_eq!(contour_moments(&cs[0].points), (0.0, 0.0, 0.0));
    assert_eq!(opencv_centroid(&cs[0].points), (0.0, 0.0));
}

#[test]
fn square_centroid_is_its_centre() {
    let cs = find_contours(&mask(6, &[(2, 2), (2, 3), (3, 2), (3, 3)]), 6);
    assert_eq!(cs.len(), 1);
    let (m00, m10, m01) = contour_moments(&cs[0].points);
    assert_eq!(m00, 1.0);
    assert_eq!((m10, m01), (2.5, 2.5));
    let (cx, cy) = opencv_centroid(&cs[0].points);
    // m10 / (m00 + 1e-5), as the original.
    assert!((cx as f64 - 2.5 / (1.0 + 1e-5)).abs() < 1e-6 && (cy - cx).abs() < 1e-9);
}

#[test]
fn l_shape_is_a_triangle_of_area_one_half() {
    let cs = find_contours(&mask(5, &[(1, 1), (2, 1), (2, 2)]), 5);
    assert_eq!(cs.len(), 1);
    let (m00, m10, m01) = contour_moments(&cs[0].points);
    assert_eq!(m00, 0.5);
    // Triangle (1,1) (1,2) (2,2) in (x, y): centroid (4/3, 5/3).
    assert!((m10 / m00 - 4.0 / 3.0).abs() < 1e-12 && (m01 / m00 - 5.0 / 3.0).abs() < 1e-12);
}

#[test]
fn ring_has_an_outer_and_a_hole_border_with_the_same_centroid() {
    let ring: Vec<(usize, usize)> =
        (1..4).flat_map(|r| (1..4).map(move |c| (r, c))).filter(|&p| p != (2, 2)).collect();
    let cs = find_contours(&mask(5, &ring), 5);
    assert_eq!(cs.len(), 2);
    assert!(!cs[0].is_hole && cs[1].is_hole);
    // The outer border runs through the ring's corner pixels (a 2 × 2 square); the hole border
    // is 8-connected and cuts the corners: the diamond through the hole's 4-neighbours.
    for (c, area) in cs.iter().zip([4.0, 2.0]) {
        let (m00, m10, m01) = contour_moments(&c.points);
        assert_eq!(m00, area);
        assert_eq!((m10 / m00, m01 / m00), (2.0, 2.0));
    }
}

#[test]
fn diagonal_neighbours_are_one_blob_and_one_contour_border_pixels_count() {
    let on = [(0, 0), (1, 1), (2, 2), (4, 0)];
    let m = mask(5, &on);
    let bs = blobs(&m, 5);
    assert_eq!(bs.len(), 2);
    assert_eq!(bs[0], vec![(0, 0), (1, 1), (2, 2)]);
    let cs = find_contours(&m, 5);
    assert_eq!(cs.len(), 2, "pixels on the image border are traced (zero-padded frame)");
}
