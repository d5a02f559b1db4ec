//! Plane polygons (image pixels, y down; pixel (i, j)'s centre at (i, j),
//! the one pixel origin of `landmarks`): point inside, the pixels inside,
//! scaling about the centre, a smooth outline through corners, the nearest
//! point on the boundary.

use glam::DVec2;

/// Whether `q` lies inside `polygon` (even-odd rule).
pub fn inside_polygon(polygon: &[DVec2], q: DVec2) -> bool {
    let mut inside = false;
    for i in 0..polygon.len() {
        let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
        if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

/// `polygon` scaled by `factor` about the mean of its corners.
pub fn scaled_about_centre(polygon: &[DVec2], factor: f64) -> Vec<DVec2> {
    let centre = polygon.iter().copied().sum::<DVec2>() / polygon.len().max(1) as f64;
    polygon
        .iter()
        .map(|p| centre + (*p - centre) * factor)
        .collect()
}

/// The closed uniform Catmull-Rom curve through `corners` (in order),
/// `per_edge` points from each corner to the next: a drawn outline that
/// its landmarks only sample (an eye's lids curve beyond the hexagon of
/// its six). Fewer than three corners come back as they are.
pub fn smooth_outline(corners: &[DVec2], per_edge: usize) -> Vec<DVec2> {
    let n = corners.len();
    if n < 3 || per_edge == 0 {
        return corners.to_vec();
    }
    let mut out = Vec::with_capacity(n * per_edge);
    for i in 0..n {
        let [p0, p1, p2, p3] = [n - 1, 0, 1, 2].map(|k| corners[(i + k) % n]);
        for step in 0..per_edge {
            let t = step as f64 / per_edge as f64;
            let (t2, t3) = (t * t, t * t * t);
            out.push(
                0.5 * (2.0 * p1
                    + (p2 - p0) * t
                    + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2
                    + (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3),
            );
        }
    }
    out
}

/// The point of `polygon`'s boundary nearest `q` (`q` itself for an empty
/// polygon).
pub fn nearest_on_boundary(polygon: &[DVec2], q: DVec2) -> DVec2 {
    let mut best = (f64::INFINITY, q);
    for i in 0..polygon.len() {
        let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
        let ab = b - a;
        let t = ((q - a).dot(ab) / ab.length_squared().max(1e-18)).clamp(0.0, 1.0);
        let p = a + ab * t;
        let d = p.distance_squared(q);
        if d < best.0 {
            best = (d, p);
        }
    }
    best.1
}

/// The pixels `[i, j]` of a `width x height` image whose centres `(i, j)`
/// lie inside `polygon`, row by row; none for a polygon of fewer than three
/// corners or with a corner not finite.
pub fn pixels_inside_polygon(polygon: &[DVec2], [width, height]: [u32; 2]) -> Vec<[u32; 2]> {
    let mut pixels = Vec::new();
    if polygon.len() < 3 || width == 0 || height == 0 {
        return pixels;
    }
    let (lo, hi) = polygon.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    if !(lo.is_finite() && hi.is_finite()) {
        return pixels;
    }
    let x0 = lo.x.floor().max(0.0) as u32;
    let y0 = lo.y.floor().max(0.0) as u32;
    let x1 = (hi.x.ceil().max(0.0) as u32).min(width - 1);
    let y1 = (hi.y.ceil().max(0.0) as u32).min(height - 1);
    for y in y0..=y1 {
        for x in x0..=x1 {
            if inside_polygon(polygon, DVec2::new(f64::from(x), f64::from(y))) {
                pixels.push([x, y]);
            }
        }
    }
    pixels
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_smooth_outline_passes_through_its_corners_and_bulges_past_them() {
        let eye = [
            DVec2::new(0.0, 0.0),
            DVec2::new(3.0, -2.0),
            DVec2::new(7.0, -2.0),
            DVec2::new(10.0, 0.0),
            DVec2::new(7.0, 1.5),
            DVec2::new(3.0, 1.5),
        ];
        let outline = smooth_outline(&eye, 8);
        assert_eq!(outline.len(), 48);
        for (k, corner) in eye.iter().enumerate() {
            assert!(outline[k * 8].distance(*corner) < 1e-12);
        }
        // Between the two upper corners the lid rises above their chord.
        let top = outline[8..16].iter().map(|p| p.y).fold(f64::MAX, f64::min);
        assert!(top < -2.05, "the upper lid's top {top}");
    }

    #[test]
    fn the_nearest_boundary_point_is_on_the_nearest_edge() {
        let square = [
            DVec2::new(0.0, 0.0),
            DVec2::new(4.0, 0.0),
            DVec2::new(4.0, 4.0),
            DVec2::new(0.0, 4.0),
        ];
        let p = nearest_on_boundary(&square, DVec2::new(6.0, 1.0));
        assert!(p.distance(DVec2::new(4.0, 1.0)) < 1e-12);
        let p = nearest_on_boundary(&square, DVec2::new(-1.0, -2.0));
        assert!(p.distance(DVec2::ZERO) < 1e-12);
    }
}
