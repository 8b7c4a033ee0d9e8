//! Exact area of a circular sector clipped by an axis-aligned rectangle: the
//! `Area(FOV ∩ cell)` of the paper's Eq. 1.
//!
//! The field of view of a range sensor is a circular sector (apex at the sensor,
//! radius `r`, opening angle `alpha <= π`). A sector with `alpha <= π` is the
//! intersection of a disk with two half-planes, so the computation is:
//!
//! 1. clip the rectangle by the two half-planes bounding the wedge
//!    (Sutherland–Hodgman; a convex polygon of at most 6 vertices);
//! 2. integrate that convex polygon against the disk with Green's theorem: the
//!    signed area of `triangle(apex, a, b) ∩ disk` summed over the polygon's
//!    edges `(a, b)`, each term a triangle and at most two circular sectors.
//!
//! No sampling is involved. In f32 the result is accurate to about
//! `1e-6 · r · (|x| + |y|)` square metres for a rectangle near `(x, y)`; for the
//! paper's sonar (`r = 2 m`) at 2 cm cells that is below `1e-4` of a cell's
//! area, as the property test `tests/area.rs` checks against dense sampling.
//! Rectangles entirely inside the sector return their exact area and
//! rectangles that do not reach the disk return exactly `0`, so cells that are
//! wholly seen or wholly unseen get exact `Occup0` values of `0` and `0.5`.
//!
//! Cost: about 60 floating-point operations and at most four `atan2f` and
//! four `sqrtf` per call. It runs only while a pattern is built (once per
//! sensor type), never per reading.

use crate::{FieldOfView, Pose};

/// Exact `Area(FOV ∩ cell)` in square metres for the cone of `fov` at world
/// pose `sensor` and the axis-aligned square cell of side `side` centred at
/// `(cx, cy)`: Eq. 1's numerator for any global cell, without a pattern.
///
/// This is what [`crate::Pattern`] tabulates once; calling it per cell per
/// reading is the "CPM without a precomputed pattern" the benchmarks compare
/// against. Never panics; NaN input gives an unspecified finite or NaN result.
///
/// # Examples
/// ```
/// use cpm::{area::cone_square_area, FieldOfView, Pose};
/// let fov = FieldOfView::POLAROID_6500;
/// // A 10 cm cell 1 m straight ahead is wholly inside the cone.
/// let a = cone_square_area(&fov, Pose::new(0.0, 0.0, 0.0), 1.0, 0.0, 0.1);
/// assert!((a - 0.01).abs() < 1e-7);
/// ```
pub fn cone_square_area(fov: &FieldOfView, sensor: Pose, cx: f32, cy: f32, side: f32) -> f32 {
    Sector::new(fov.max_range(), sensor.theta, fov.angle()).intersect_area(&Rect::square(
        cx - sensor.x,
        cy - sensor.y,
        side,
    ))
}

/// A circular sector with its apex at the origin.
///
/// `start` and `end` are unit vectors; the sector sweeps counter-clockwise from
/// `start` to `end` by at most π.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sector {
    radius: f32,
    start: (f32, f32),
    end: (f32, f32),
}

/// An axis-aligned rectangle `[x0, x1] × [y0, y1]`, `x0 <= x1`, `y0 <= y1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rect {
    pub(crate) x0: f32,
    pub(crate) y0: f32,
    pub(crate) x1: f32,
    pub(crate) y1: f32,
}

impl Rect {
    /// The square of side `side` centred at `(cx, cy)`.
    pub(crate) fn square(cx: f32, cy: f32, side: f32) -> Self {
        let h = 0.5 * side;
        Rect {
            x0: cx - h,
            y0: cy - h,
            x1: cx + h,
            y1: cy + h,
        }
    }

    pub(crate) fn area(&self) -> f32 {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }
}

impl Sector {
    /// The sector of radius `radius` centred on direction `heading` with full
    /// opening angle `angle` (radians, `0 < angle <= π`). Inputs are not
    /// validated here: callers pass a checked [`crate::FieldOfView`].
    pub(crate) fn new(radius: f32, heading: f32, angle: f32) -> Self {
        let half = 0.5 * angle;
        let (s0, c0) = libm::sincosf(heading - half);
        let (s1, c1) = libm::sincosf(heading + half);
        Sector {
            radius,
            start: (c0, s0),
            end: (c1, s1),
        }
    }

    /// Whether `p` lies in the closed wedge (ignoring the radius).
    fn in_wedge(&self, p: (f32, f32)) -> bool {
        cross(self.start, p) >= 0.0 && cross(p, self.end) >= 0.0
    }

    /// Area of `self ∩ rect`, in square units of the inputs.
    pub(crate) fn intersect_area(&self, rect: &Rect) -> f32 {
        let r2 = self.radius * self.radius;
        // Nearest point of the rectangle to the apex: if it is outside the
        // disk, nothing overlaps (exact zero, no rounding noise).
        let nx = 0.0f32.max(rect.x0).min(rect.x1);
        let ny = 0.0f32.max(rect.y0).min(rect.y1);
        if nx * nx + ny * ny >= r2 {
            return 0.0;
        }
        let corners = [
            (rect.x0, rect.y0),
            (rect.x1, rect.y0),
            (rect.x1, rect.y1),
            (rect.x0, rect.y1),
        ];
        // Wholly inside: the sector is convex, so all corners inside means the
        // whole rectangle is inside.
        if corners
            .iter()
            .all(|&p| p.0 * p.0 + p.1 * p.1 <= r2 && self.in_wedge(p))
        {
            return rect.area();
        }
        let mut poly = Poly::from(corners);
        poly = poly.clip(self.start);
        // Right of `end`: the half-plane cross(end, p) <= 0, i.e. left of -end.
        poly = poly.clip((-self.end.0, -self.end.1));
        let mut area = 0.0f32;
        let n = poly.len;
        for k in 0..n {
            let a = poly.get(k);
            let b = poly.get(if k + 1 == n { 0 } else { k + 1 });
            area += triangle_disk_area(a, b, self.radius);
        }
        area.max(0.0).min(rect.area())
    }
}

fn cross(a: (f32, f32), b: (f32, f32)) -> f32 {
    a.0 * b.1 - a.1 * b.0
}

fn dot(a: (f32, f32), b: (f32, f32)) -> f32 {
    a.0 * b.0 + a.1 * b.1
}

/// Signed area of `triangle(origin, a, b) ∩ disk(origin, r)`: positive when
/// `a → b` turns counter-clockwise around the origin.
fn triangle_disk_area(a: (f32, f32), b: (f32, f32), r: f32) -> f32 {
    let r2 = r * r;
    let sector = |u: (f32, f32), v: (f32, f32)| 0.5 * r2 * libm::atan2f(cross(u, v), dot(u, v));
    let inside_a = dot(a, a) <= r2;
    let inside_b = dot(b, b) <= r2;
    if inside_a && inside_b {
        return 0.5 * cross(a, b);
    }
    let d = (b.0 - a.0, b.1 - a.1);
    let qa = dot(d, d);
    if qa <= 0.0 {
        return 0.0;
    }
    // |a + t d|² = r²  ⇔  qa t² + 2 qb t + qc = 0
    let qb = dot(a, d);
    let qc = dot(a, a) - r2;
    let disc = qb * qb - qa * qc;
    if disc <= 0.0 {
        return sector(a, b);
    }
    let s = libm::sqrtf(disc);
    let t1 = ((-qb - s) / qa).max(0.0);
    let t2 = ((-qb + s) / qa).min(1.0);
    if t1 >= t2 {
        // The chord lies outside the segment: the segment is outside the disk.
        return sector(a, b);
    }
    let p1 = (a.0 + d.0 * t1, a.1 + d.1 * t1);
    let p2 = (a.0 + d.0 * t2, a.1 + d.1 * t2);
    let head = if inside_a { 0.0 } else { sector(a, p1) };
    let tail = if inside_b { 0.0 } else { sector(p2, b) };
    head + 0.5 * cross(p1, p2) + tail
}

/// A convex polygon of at most 8 vertices in a fixed buffer.
struct Poly {
    pts: [(f32, f32); 8],
    len: usize,
}

impl Poly {
    fn from(corners: [(f32, f32); 4]) -> Self {
        let mut pts = [(0.0, 0.0); 8];
        pts[..4].copy_from_slice(&corners);
        Poly { pts, len: 4 }
    }

    fn get(&self, k: usize) -> (f32, f32) {
        self.pts.get(k).copied().unwrap_or((0.0, 0.0))
    }

    fn push(&mut self, p: (f32, f32)) {
        if let Some(slot) = self.pts.get_mut(self.len) {
            *slot = p;
            self.len += 1;
        }
    }

    /// Keep the part of the polygon in the half-plane `cross(dir, p) >= 0`
    /// (left of the line through the origin along `dir`). Clipping a convex
    /// polygon by one half-plane adds at most one vertex, so a rectangle
    /// clipped twice has at most 6 and the 8-slot buffer never overflows.
    fn clip(&self, dir: (f32, f32)) -> Poly {
        let mut out = Poly {
            pts: [(0.0, 0.0); 8],
            len: 0,
        };
        let n = self.len;
        for k in 0..n {
            let a = self.get(k);
            let b = self.get(if k + 1 == n { 0 } else { k + 1 });
            let da = cross(dir, a);
            let db = cross(dir, b);
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                out.push((a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    const TOL: f32 = 1e-5;

    /// (radius, heading, angle, rect, expected area): closed-form cases.
    #[test]
    fn closed_form_table() {
        let big = Rect {
            x0: -10.0,
            y0: -10.0,
            x1: 10.0,
            y1: 10.0,
        };
        let cases: [(f32, f32, f32, Rect, f32); 6] = [
            // Whole sector inside a big rectangle: r² α / 2.
            (2.0, 0.0, PI / 9.0, big, 2.0 * PI / 9.0),
            (1.0, 1.0, PI, big, PI / 2.0),
            // Half-disk clipped to the first quadrant: a quarter disk.
            (
                1.0,
                PI / 2.0,
                PI,
                Rect {
                    x0: 0.0,
                    y0: 0.0,
                    x1: 5.0,
                    y1: 5.0,
                },
                PI / 4.0,
            ),
            // Rectangle wholly inside the sector.
            (
                2.0,
                0.0,
                PI / 2.0,
                Rect {
                    x0: 0.5,
                    y0: -0.1,
                    x1: 0.7,
                    y1: 0.1,
                },
                0.04,
            ),
            // Rectangle beyond the radius.
            (
                1.0,
                0.0,
                PI / 2.0,
                Rect {
                    x0: 1.0,
                    y0: -0.1,
                    x1: 1.2,
                    y1: 0.1,
                },
                0.0,
            ),
            // Rectangle behind the sensor.
            (
                1.0,
                0.0,
                PI / 2.0,
                Rect {
                    x0: -0.5,
                    y0: -0.1,
                    x1: -0.3,
                    y1: 0.1,
                },
                0.0,
            ),
        ];
        for (r, h, a, rect, want) in cases {
            let got = Sector::new(r, h, a).intersect_area(&rect);
            assert!(
                (got - want).abs() <= TOL,
                "{r} {h} {a} {rect:?}: {got} != {want}"
            );
        }
    }

    #[test]
    fn unit_square_straddling_the_arc() {
        // Quarter disk of radius 1 (heading 45°, 90°) ∩ [0,1]² = π/4.
        let s = Sector::new(1.0, PI / 4.0, PI / 2.0);
        let got = s.intersect_area(&Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 1.0,
            y1: 1.0,
        });
        assert!((got - PI / 4.0).abs() < TOL, "{got}");
        // Same with the square split in two halves: areas add up.
        let left = s.intersect_area(&Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 0.5,
            y1: 1.0,
        });
        let right = s.intersect_area(&Rect {
            x0: 0.5,
            y0: 0.0,
            x1: 1.0,
            y1: 1.0,
        });
        assert!((left + right - got).abs() < TOL);
        // Left half: ∫0^.5 sqrt(1-x²) dx = (x sqrt(1-x²) + asin x)/2 at .5
        let want_left = 0.5 * (0.5 * libm::sqrtf(0.75) + libm::asinf(0.5));
        assert!((left - want_left).abs() < TOL, "{left} {want_left}");
    }
}
