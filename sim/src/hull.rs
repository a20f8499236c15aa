//! Convex hulls with fewer vertices, within a stated distance of the full hull.
//!
//! MuJoCo's hulls of the Fetch robot's links have up to 979 vertices each, most of them on the hulls'
//! faces. rapier recomputes a moving convex collider's bounding box from every vertex at every step, and
//! every contact query's support points scan them all (docs/physics.md, "Cost"). A hull of
//! a subset of the vertices, grown
//! until every original vertex lies within `tolerance` of it, has far fewer. Because it is built from the
//! original vertices it lies inside the full hull, and because the distance to a convex set is largest at
//! the vertices of the full hull, every point of the full hull is within `tolerance` of it: the two differ
//! by at most `tolerance` anywhere (their Hausdorff distance).

use rapier3d::parry::query::PointQuery;
use rapier3d::parry::shape::{ConvexPolyhedron, Shape};
use rapier3d::prelude::Vector;

/// A hull of a subset of `points` such that every point lies within `tolerance` (m) of it, or `None` when
/// the points span no volume. Grown greedily from the extreme points along 26 directions by adding, each
/// round, the point farthest outside the current hull.
pub fn simplified_hull(points: &[Vector], tolerance: f32) -> Option<ConvexPolyhedron> {
    let mut subset: Vec<usize> = Vec::new();
    for x in -1..=1 {
        for y in -1..=1 {
            for z in -1..=1 {
                if (x, y, z) == (0, 0, 0) {
                    continue;
                }
                let direction = Vector::new(x as f32, y as f32, z as f32);
                let extreme =
                    (0..points.len()).max_by(|&a, &b| points[a].dot(direction).total_cmp(&points[b].dot(direction)))?;
                if !subset.contains(&extreme) {
                    subset.push(extreme);
                }
            }
        }
    }
    let hull_of = |subset: &[usize]| {
        let chosen: Vec<Vector> = subset.iter().map(|&i| points[i]).collect();
        ConvexPolyhedron::from_convex_hull(&chosen)
    };
    let mut hull = hull_of(&subset)?;
    // Points added to a hull with volume keep it so: the seed's volume is the only one to check.
    if hull.mass_properties(1.0).mass() <= 0.0 {
        return None;
    }
    loop {
        let (farthest, distance) = points
            .iter()
            .enumerate()
            .map(|(i, &p)| (i, hull.distance_to_local_point(p, true)))
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        if distance <= tolerance || subset.contains(&farthest) {
            return Some(hull);
        }
        subset.push(farthest);
        hull = hull_of(&subset)?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a sphere of radius 0.1 m: a dense hull, as MuJoCo's.
    fn sphere(n: usize) -> Vec<Vector> {
        let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
        (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
                let r = (1.0 - z * z).sqrt();
                let phi = golden * i as f32;
                0.1 * Vector::new(r * phi.cos(), r * phi.sin(), z)
            })
            .collect()
    }

    #[test]
    fn every_point_ends_within_the_tolerance_of_a_smaller_hull() {
        let points = sphere(600);
        let tolerance = 0.002;
        let simplified = simplified_hull(&points, tolerance).unwrap();
        let kept = simplified.points().len();
        assert!(kept < points.len() / 2, "{kept} of {} vertices kept", points.len());
        for p in &points {
            let distance = simplified.distance_to_local_point(*p, true);
            assert!(distance <= tolerance, "a point {distance} m away");
        }
    }

    #[test]
    fn a_box_keeps_its_eight_corners_and_flat_points_give_none() {
        // Points on a box's faces and edges, as the Fetch meshes' hulls have on theirs.
        let mut points = Vec::new();
        for x in [-1.0, -0.5, 0.0, 0.5, 1.0] {
            for y in [-1.0, 0.0, 1.0] {
                for z in [-1.0, 0.3, 1.0] {
                    points.push(Vector::new(x, y, z));
                }
            }
        }
        assert_eq!(simplified_hull(&points, 1e-4).unwrap().points().len(), 8);
        let flat: Vec<Vector> = points.iter().map(|p| Vector::new(p.x, p.y, 0.0)).collect();
        assert!(simplified_hull(&flat, 1e-4).is_none());
    }
}
