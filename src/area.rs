//! Exact area of a circular sector clipped by an axis-aligned rectangle: the
//! `Area(FOV ∩ cell)` of the paper's Eq. 1.
//!
//! The field of view of a range sensor is a circular sector (apex at the sensor,
//! radius `r`, opening angle `alpha <= π`). A sector with `alpha <= π` is the
//! intersection of a disk with two half-planes, so the computation is:
//!
//! 1. clip the rectangle by the two half-planes bounding the wedge
//!    (Sutherland–Hodgman; a convex polygon of at most 6 vertices);
//! 2. walk the boundary of that polygon ∩ disk: the parts of its edges
//!    inside the disk, joined by arcs; the area is the shoelace sum of those
//!    points (taken relative to the cell's centre, so that every product is
//!    of cell-sized numbers) plus one circular segment per arc, computed from
//!    its chord.
//!
//! No sampling is involved. In f32 the result is within `1e-5` of a cell's
//! area for the paper's sonar (`r = 2 m`) at 10, 5 and 2 cm cells, wherever
//! the sensor is in the world: measured worst 2.5e-6, 4.4e-6 and 1.0e-5 of a
//! cell against column integration in f64
//! (`cargo test --release --test area -- --ignored --nocapture`), and checked
//! against dense sampling by the property tests in `tests/area.rs`.
//! Rectangles entirely inside the sector return their exact area and
//! rectangles that do not reach the disk return exactly `0`, so cells that are
//! wholly seen or wholly unseen get exact `Occup0` values of `0` and `0.5`.
//!
//! Cost: about 100 floating-point operations, a few `sqrtf` and at most two
//! `asinf` per call. It runs only while a pattern is built (once per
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
        let centre = (0.5 * (rect.x0 + rect.x1), 0.5 * (rect.y0 + rect.y1));
        disk_area(&poly, self.radius, centre)
            .max(0.0)
            .min(rect.area())
    }
}

fn cross(a: (f32, f32), b: (f32, f32)) -> f32 {
    a.0 * b.1 - a.1 * b.0
}

fn dot(a: (f32, f32), b: (f32, f32)) -> f32 {
    a.0 * b.0 + a.1 * b.1
}

/// Area of `poly ∩ disk(origin, r)` for a convex, counter-clockwise `poly`
/// lying in a wedge of at most π at the origin.
///
/// The boundary of the intersection is walked edge by edge: the parts of
/// edges inside the disk, joined by arcs of the circle. Its area is the
/// shoelace sum over those points — taken relative to `local` (the cell's
/// centre), so that every product is of cell-sized numbers — plus, for each
/// arc, the circular segment between the arc and its chord. Summing cross
/// products about the disk's centre instead (Green's theorem about the
/// apex) cancels terms of size `ρ²` down to a cell's area and loses about
/// `ε·ρ²`: 5e-4 of a 2 cm cell 2 m out.
fn disk_area(poly: &Poly, r: f32, local: (f32, f32)) -> f32 {
    let r2 = r * r;
    // Boundary points relative to `local`; the flag marks a point where the
    // boundary leaves an edge for the circle. At most two points per edge.
    let mut pts = [((0.0f32, 0.0f32), false); 16];
    let mut len = 0usize;
    let mut push = |p: (f32, f32), exit: bool| {
        if let Some(slot) = pts.get_mut(len) {
            *slot = ((p.0 - local.0, p.1 - local.1), exit);
            len += 1;
        }
    };
    let n = poly.len;
    for k in 0..n {
        let a = poly.get(k);
        let b = poly.get(if k + 1 == n { 0 } else { k + 1 });
        let inside_a = dot(a, a) <= r2;
        let d = (b.0 - a.0, b.1 - a.1);
        let qa = dot(d, d);
        // |a + t d|² = r²  ⇔  qa t² + 2 qb t + qc = 0, roots t1 <= t2; the
        // edge is inside the disk for t in [t1, t2].
        let qb = dot(a, d);
        let qc = dot(a, a) - r2;
        let disc = qb * qb - qa * qc;
        let (t1, t2) = if qa > 0.0 && disc > 0.0 {
            let s = crate::pose::sqrt(disc);
            ((-qb - s) / qa, (-qb + s) / qa)
        } else {
            // A degenerate edge, or a line that misses or grazes the circle:
            // the edge is inside at most at a single point.
            (0.0, 0.0)
        };
        let at = |t: f32| (a.0 + d.0 * t, a.1 + d.1 * t);
        if inside_a {
            if qa <= 0.0 {
                push(a, false);
            } else if t2 <= 0.0 {
                // `a` is on the circle and the edge leaves the disk there.
                push(a, true);
            } else {
                push(a, false);
                if t2 < 1.0 {
                    push(at(t2), true);
                }
            }
        } else if t2 > 0.0 && t1 < 1.0 {
            // Enters at t1 (clamped to a for a point a hair outside).
            push(at(t1.max(0.0)), false);
            if t2 < 1.0 {
                push(at(t2), true);
            }
        }
    }
    let pts = pts.get(..len).unwrap_or(&[]);
    let mut area = 0.0f32;
    let mut prev = pts.last().copied().unwrap_or(((0.0, 0.0), false));
    for &p in pts {
        area += 0.5 * cross(prev.0, p.0);
        if prev.1 {
            area += segment_area(prev.0, p.0, r);
        }
        prev = p;
    }
    area
}

/// Area between the chord `p → q` of a circle of radius `r` and the arc it
/// cuts off, for an arc of at most a half circle: `r²/2 · (θ − sin θ)` with
/// `θ = 2·asin(|q − p| / 2r)` from the chord, accurate for short chords; a
/// series replaces `θ − sin θ` where the difference would cancel.
fn segment_area(p: (f32, f32), q: (f32, f32), r: f32) -> f32 {
    let chord = crate::pose::sqrt((q.0 - p.0) * (q.0 - p.0) + (q.1 - p.1) * (q.1 - p.1));
    let theta = 2.0 * libm::asinf((0.5 * chord / r).min(1.0));
    let t2 = theta * theta;
    let excess = if theta < 0.5 {
        // θ³/6 − θ⁵/120 + θ⁷/5040; the next term is below 2e-9 of θ³/6.
        theta * t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0))
    } else {
        theta - libm::sinf(theta)
    };
    0.5 * r * r * excess
}

/// A convex polygon of at most 8 vertices in a fixed buffer.
struct Poly {
    pts: [(f32, f32); 8],
    len: usize,
}

impl Poly {
    fn from(corners: [(f32, f32); 4]) -> Self {
        let mut pts = [(0.0, 0.0); 8];
        for (slot, &c) in pts.iter_mut().zip(&corners) {
            *slot = c;
        }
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
