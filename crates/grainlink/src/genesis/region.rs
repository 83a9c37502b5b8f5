//! The region a sample is made in: a simple polygon (a rectangle is one) or
//! a disc. Its boundary is the set of rigid, frictionless walls the grains
//! are compacted against.

use crate::math::Vector;

/// A closed region of the plane (m).
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    /// A simple polygon, vertices in order (either orientation; stored
    /// counter-clockwise).
    Polygon(Vec<Vector>),
    /// A disc of centre `centre` and radius `radius` (m).
    Disc { centre: Vector, radius: f64 },
}

/// One contact of a disc with the boundary: the overlap (m, > 0) and the
/// unit normal pointing from the wall into the region (onto the disc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact {
    pub overlap: f64,
    pub normal: Vector,
}

/// Twice the signed area of a polygon (shoelace formula; > 0 counter-clockwise).
fn twice_signed_area(v: &[Vector]) -> f64 {
    (0..v.len()).map(|k| v[k].cross(v[(k + 1) % v.len()])).sum()
}

/// The point of segment [a, b] closest to p.
fn closest_on_segment(p: Vector, a: Vector, b: Vector) -> Vector {
    let e = b - a;
    let t = ((p - a).dot(e) / e.norm2()).clamp(0.0, 1.0);
    a + e * t
}

impl Region {
    /// A polygon region, stored counter-clockwise.
    pub fn polygon(mut vertices: Vec<Vector>) -> Self {
        if twice_signed_area(&vertices) < 0.0 {
            vertices.reverse();
        }
        Region::Polygon(vertices)
    }

    /// Area (m²).
    pub fn area(&self) -> f64 {
        match self {
            Region::Polygon(v) => 0.5 * twice_signed_area(v).abs(),
            Region::Disc { radius, .. } => std::f64::consts::PI * radius * radius,
        }
    }

    /// Length of the boundary (m).
    pub fn perimeter(&self) -> f64 {
        match self {
            Region::Polygon(v) => (0..v.len()).map(|k| (v[(k + 1) % v.len()] - v[k]).norm()).sum(),
            Region::Disc { radius, .. } => 2.0 * std::f64::consts::PI * radius,
        }
    }

    /// Lower-left and upper-right corners of the bounding box (m).
    pub fn bounding_box(&self) -> (Vector, Vector) {
        match self {
            Region::Polygon(v) => v.iter().fold((v[0], v[0]), |(lo, hi), p| {
                (Vector::new(lo.x.min(p.x), lo.y.min(p.y)), Vector::new(hi.x.max(p.x), hi.y.max(p.y)))
            }),
            Region::Disc { centre, radius } => {
                (*centre - Vector::new(*radius, *radius), *centre + Vector::new(*radius, *radius))
            }
        }
    }

    /// Number of walls: the polygon's edges, or 1 for the disc.
    pub fn walls(&self) -> usize {
        match self {
            Region::Polygon(v) => v.len(),
            Region::Disc { .. } => 1,
        }
    }

    /// Whether p lies inside the region (even–odd rule for the polygon).
    pub fn contains(&self, p: Vector) -> bool {
        match self {
            Region::Polygon(v) => {
                let mut inside = false;
                let n = v.len();
                for k in 0..n {
                    let (a, b) = (v[k], v[(k + 1) % n]);
                    if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
                        inside = !inside;
                    }
                }
                inside
            }
            Region::Disc { centre, radius } => (p - *centre).norm2() < radius * radius,
        }
    }

    /// Distance (m) from an inside point p to wall `w`.
    pub fn wall_distance(&self, p: Vector, w: usize) -> f64 {
        match self {
            Region::Polygon(v) => (p - closest_on_segment(p, v[w], v[(w + 1) % v.len()])).norm(),
            Region::Disc { centre, radius } => radius - (p - *centre).norm(),
        }
    }

    /// Distance (m) from an inside point p to the boundary.
    pub fn boundary_distance(&self, p: Vector) -> f64 {
        (0..self.walls()).map(|w| self.wall_distance(p, w)).fold(f64::INFINITY, f64::min)
    }

    /// The contact of a disc (centre p inside, radius r) with wall `w`, if
    /// they overlap: the overlap r − distance and the normal from the wall's
    /// closest point to the centre (for the disc wall, towards its centre).
    pub fn wall_contact(&self, p: Vector, r: f64, w: usize) -> Option<WallContact> {
        match self {
            Region::Polygon(v) => {
                let q = closest_on_segment(p, v[w], v[(w + 1) % v.len()]);
                let d = p - q;
                let dist = d.norm();
                if dist >= r || dist == 0.0 {
                    return None;
                }
                Some(WallContact { overlap: r - dist, normal: d * (1.0 / dist) })
            }
            Region::Disc { centre, radius } => {
                let d = p - *centre;
                let dist = d.norm();
                let overlap = dist + r - radius;
                if overlap <= 0.0 || dist == 0.0 {
                    return None;
                }
                Some(WallContact { overlap, normal: d * (-1.0 / dist) })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Region {
        // Clockwise on purpose: stored counter-clockwise.
        Region::polygon(vec![
            Vector::new(0.0, 0.0),
            Vector::new(0.0, 2.0),
            Vector::new(2.0, 2.0),
            Vector::new(2.0, 0.0),
        ])
    }

    #[test]
    fn area_and_perimeter_are_the_analytic_ones() {
        assert_eq!(square().area(), 4.0);
        assert_eq!(square().perimeter(), 8.0);
        let d = Region::Disc { centre: Vector::new(1.0, 1.0), radius: 0.5 };
        assert!((d.area() - std::f64::consts::PI * 0.25).abs() < 1e-15);
        assert!((d.perimeter() - std::f64::consts::PI).abs() < 1e-15);
    }

    #[test]
    fn wall_contacts_push_into_the_region() {
        let s = square();
        // A disc of radius 0.3 at (0.2, 1): overlaps the left wall (x = 0) by 0.1, pushed +x.
        let c: Vec<_> = (0..4).filter_map(|w| s.wall_contact(Vector::new(0.2, 1.0), 0.3, w)).collect();
        assert_eq!(c.len(), 1);
        assert!((c[0].overlap - 0.1).abs() < 1e-15 && (c[0].normal - Vector::new(1.0, 0.0)).norm() < 1e-15);
        let d = Region::Disc { centre: Vector::new(0.0, 0.0), radius: 1.0 };
        let c = d.wall_contact(Vector::new(0.0, 0.8), 0.3, 0).unwrap();
        assert!((c.overlap - 0.1).abs() < 1e-12 && (c.normal - Vector::new(0.0, -1.0)).norm() < 1e-15);
        assert!(d.wall_contact(Vector::new(0.0, 0.6), 0.3, 0).is_none());
    }

    #[test]
    fn contains_follows_a_concave_polygon() {
        // An L shape: the notch (1.5, 1.5) is outside.
        let l = Region::polygon(vec![
            Vector::new(0.0, 0.0),
            Vector::new(2.0, 0.0),
            Vector::new(2.0, 1.0),
            Vector::new(1.0, 1.0),
            Vector::new(1.0, 2.0),
            Vector::new(0.0, 2.0),
        ]);
        assert!(
            l.contains(Vector::new(0.5, 1.5))
                && l.contains(Vector::new(1.5, 0.5))
                && !l.contains(Vector::new(1.5, 1.5))
        );
        assert_eq!(l.area(), 3.0);
    }
}
