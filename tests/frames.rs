//! Eq. 6 across frames against one frame: robot B's readings mapped in its
//! own frame (any heading, any cell size) and merged into robot A's map
//! through the transform, against the same readings mapped on A's grid
//! with poses in A's frame and merged with Eq. 6 there (the paper's team
//! map). The difference is the cost of resampling B's map (nearest source
//! cell at each target centre).
//!
//! `cargo test --release --test frames -- --nocapture` prints the table of
//! `docs/FRAMES.md`.

use cpm::quality::{Thresholds, Truth, assess};
use cpm::{
    Clamp, FieldOfView, Geometry, GridView, GridViewMut, Measurement, PatternSlice, PatternSpec,
    Pose,
};

/// A room 8 m × 6 m with two boxes, as wall segments.
fn walls() -> Vec<((f32, f32), (f32, f32))> {
    let mut w = vec![
        ((0.0, 0.0), (8.0, 0.0)),
        ((8.0, 0.0), (8.0, 6.0)),
        ((8.0, 6.0), (0.0, 6.0)),
        ((0.0, 6.0), (0.0, 0.0)),
    ];
    for &(x, y, a, b) in &[(2.0f32, 1.5f32, 1.0f32, 0.6f32), (5.2, 3.4, 0.7, 1.3)] {
        w.push(((x, y), (x + a, y)));
        w.push(((x + a, y), (x + a, y + b)));
        w.push(((x + a, y + b), (x, y + b)));
        w.push(((x, y + b), (x, y)));
    }
    w
}

/// Range along a ray to the nearest wall, or `None` beyond `max`.
fn cast(from: (f32, f32), heading: f32, max: f32) -> Option<f32> {
    let (dx, dy) = (heading.cos(), heading.sin());
    let mut best: Option<f32> = None;
    for ((ax, ay), (bx, by)) in walls() {
        let (ex, ey) = (bx - ax, by - ay);
        let den = dx * ey - dy * ex;
        if den.abs() < 1e-9 {
            continue;
        }
        let t = ((ax - from.0) * ey - (ay - from.1) * ex) / den;
        let u = ((ax - from.0) * dy - (ay - from.1) * dx) / den;
        if t > 0.0 && (0.0..=1.0).contains(&u) && t <= max {
            best = Some(best.map_or(t, |b: f32| b.min(t)));
        }
    }
    best
}

const RANGE: f32 = 6.0;

/// The readings of one robot: 36 beams of 2° every 10° at each pose of a
/// loop, in the world frame.
fn readings(path: &[(f32, f32)]) -> Vec<(Pose, Measurement)> {
    let mut out = Vec::new();
    for (k, &p) in path.iter().enumerate() {
        for i in 0..36 {
            let h = (i as f32 * 10.0 + k as f32 * 3.7).to_radians();
            let m = cast(p, h, RANGE).map_or(Measurement::NoReturn, Measurement::Range);
            out.push((Pose::new(p.0, p.1, h), m));
        }
    }
    out
}

fn pattern_values(cell: f32) -> (PatternSpec, Vec<f32>) {
    let fov = FieldOfView::new(RANGE, 2.0f32.to_radians(), 0.05).unwrap();
    let spec = PatternSpec::new(fov, cell, 1);
    let mut v = vec![0.0f32; spec.capacity()];
    PatternSlice::build(&spec, &mut v).unwrap();
    (spec, v)
}

fn apply(t: Pose, p: Pose) -> Pose {
    let (s, c) = t.theta.sin_cos();
    Pose::new(
        c * p.x - s * p.y + t.x,
        s * p.x + c * p.y + t.y,
        p.theta + t.theta,
    )
}

fn inverse(t: Pose) -> Pose {
    let (s, c) = t.theta.sin_cos();
    Pose::new(-(c * t.x + s * t.y), s * t.x - c * t.y, -t.theta)
}

/// Map readings (poses in the grid's frame) into a fresh grid.
fn mapped(
    cells: &mut [f32],
    w: usize,
    h: usize,
    g: Geometry,
    reads: &[(Pose, Measurement)],
) -> usize {
    let (spec, values) = pattern_values(g.cell_size());
    let pattern = PatternSlice::restore(&spec, &values).unwrap();
    let mut map = GridViewMut::from_slice(cells, w, h, g, Clamp::PAPER).unwrap();
    let mut n = 0;
    for &(pose, m) in reads {
        n += usize::from(map.update(&pattern, pose, m).is_ok());
    }
    n
}

/// The truth of A's grid: occupied where a wall crosses the cell, free
/// inside the room and outside the boxes, ignored elsewhere.
fn truth(w: usize, h: usize, g: Geometry) -> Vec<Truth> {
    let cs = g.cell_size();
    let mut t = vec![Truth::Ignored; w * h];
    for iy in 0..h {
        for ix in 0..w {
            let x = g.origin_x() + (ix as f32 + 0.5) * cs;
            let y = g.origin_y() + (iy as f32 + 0.5) * cs;
            let in_box =
                |bx: f32, by: f32, a: f32, b: f32| x > bx && x < bx + a && y > by && y < by + b;
            if x > 0.0
                && x < 8.0
                && y > 0.0
                && y < 6.0
                && !in_box(2.0, 1.5, 1.0, 0.6)
                && !in_box(5.2, 3.4, 0.7, 1.3)
            {
                t[iy * w + ix] = Truth::Free;
            }
        }
    }
    for ((ax, ay), (bx, by)) in walls() {
        let n = ((bx - ax).hypot(by - ay) / 0.01) as usize;
        for k in 0..=n {
            let f = k as f32 / n as f32;
            let (x, y) = (ax + f * (bx - ax), ay + f * (by - ay));
            let ix = ((x - g.origin_x()) / cs) as usize;
            let iy = ((y - g.origin_y()) / cs) as usize;
            if ix < w && iy < h {
                t[iy * w + ix] = Truth::Occupied;
            }
        }
    }
    t
}

#[derive(Debug)]
struct Diff {
    /// Cells known (p >= 0.7 or <= 0.3) in either map.
    known: usize,
    /// Of those, cells whose class (occupied, free, unknown) differs.
    class_differs: usize,
    /// Of those, occupied in one and free in the other.
    opposite: usize,
    mean_abs: f32,
    /// Accuracy and coverage against the truth: one frame, transformed.
    accuracy: (f32, f32),
    coverage: (f32, f32),
}

fn class(p: f32) -> u8 {
    if p >= 0.7 {
        2
    } else if p <= 0.3 {
        0
    } else {
        1
    }
}

/// Robot B's readings through frame `frame` at cell `cell_b` against one
/// frame, on A's 10 cm map.
fn compare(frame: Pose, cell_b: f32) -> Diff {
    let ga = Geometry::new(0.1, -1.0, -1.0).unwrap();
    let (wa, ha) = (100, 80);
    // Poses off the cell boundaries of either grid (a sensor exactly on a
    // boundary makes the nearest cell a tie that f32 rounding decides).
    let a_reads = readings(&[(1.03, 1.07), (1.53, 4.46), (3.04, 3.02), (4.01, 1.06)]);
    let b_world = readings(&[(4.53, 2.47), (7.02, 1.04), (6.97, 5.03), (4.04, 5.01)]);
    // One frame, the paper's team map: A and B each map on A's grid with
    // their poses in A's frame, and B's map is fused into A's with Eq. 6.
    let mut one = vec![0.5f32; wa * ha];
    let mut b_here = vec![0.5f32; wa * ha];
    let n_one = mapped(&mut one, wa, ha, ga, &a_reads) + mapped(&mut b_here, wa, ha, ga, &b_world);
    {
        let bv = GridView::from_slice(&b_here, wa, ha, ga, Clamp::PAPER).unwrap();
        let mut m = GridViewMut::from_slice(&mut one, wa, ha, ga, Clamp::PAPER).unwrap();
        m.merge(&bv).unwrap();
    }
    // B in its own frame: the same readings with poses in B's frame, on a
    // grid covering the room there.
    let inv = inverse(frame);
    let b_own: Vec<_> = b_world.iter().map(|&(p, m)| (apply(inv, p), m)).collect();
    let corners = [(-1.0f32, -1.0f32), (9.0, -1.0), (-1.0, 7.0), (9.0, 7.0)];
    let pts: Vec<Pose> = corners
        .iter()
        .map(|&(x, y)| apply(inv, Pose::new(x, y, 0.0)))
        .collect();
    let x0 = (pts.iter().map(|p| p.x).fold(f32::INFINITY, f32::min) / cell_b).floor() * cell_b;
    let y0 = (pts.iter().map(|p| p.y).fold(f32::INFINITY, f32::min) / cell_b).floor() * cell_b;
    let x1 = pts.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max);
    let y1 = pts.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
    let (wb, hb) = (
        ((x1 - x0) / cell_b).ceil() as usize + 1,
        ((y1 - y0) / cell_b).ceil() as usize + 1,
    );
    let gb = Geometry::new(cell_b, x0, y0).unwrap();
    let mut b = vec![0.5f32; wb * hb];
    let n_b = mapped(&mut b, wb, hb, gb, &b_own);
    let mut two = vec![0.5f32; wa * ha];
    let n_a = mapped(&mut two, wa, ha, ga, &a_reads);
    assert_eq!(n_a + n_b, n_one, "every reading mapped in both");
    {
        let bv = GridView::from_slice(&b, wb, hb, gb, Clamp::PAPER).unwrap();
        let mut m = GridViewMut::from_slice(&mut two, wa, ha, ga, Clamp::PAPER).unwrap();
        m.merge_transformed(&bv, frame).unwrap();
    }
    let t = truth(wa, ha, ga);
    let th = Thresholds::DEFAULT;
    let q1 = assess(
        &GridView::from_slice(&one, wa, ha, ga, Clamp::PAPER).unwrap(),
        &t,
        th,
    )
    .unwrap();
    let q2 = assess(
        &GridView::from_slice(&two, wa, ha, ga, Clamp::PAPER).unwrap(),
        &t,
        th,
    )
    .unwrap();
    let mut d = Diff {
        known: 0,
        class_differs: 0,
        opposite: 0,
        mean_abs: 0.0,
        accuracy: (q1.accuracy().unwrap_or(0.0), q2.accuracy().unwrap_or(0.0)),
        coverage: (q1.coverage().unwrap_or(0.0), q2.coverage().unwrap_or(0.0)),
    };
    let mut sum = 0.0f64;
    for (&p, &q) in one.iter().zip(&two) {
        let (cp, cq) = (class(p), class(q));
        if cp == 1 && cq == 1 {
            continue;
        }
        d.known += 1;
        d.class_differs += usize::from(cp != cq);
        d.opposite += usize::from(cp.abs_diff(cq) == 2);
        sum += f64::from((p - q).abs());
    }
    d.mean_abs = (sum / d.known.max(1) as f64) as f32;
    d
}

/// The cases of the table: B's frame (x, y, heading in degrees) and cell.
const CASES: [(f32, f32, f32, f32); 10] = [
    (0.0, 0.0, 0.0, 0.1),
    (3.0, -2.0, 0.0, 0.1),
    (0.37, 0.21, 0.0, 0.1),
    (2.0, 1.0, 30.0, 0.1),
    (-1.5, 4.0, 45.0, 0.1),
    (5.0, 5.0, 90.0, 0.1),
    (1.1, -3.3, 137.0, 0.1),
    (1.1, -3.3, 137.0, 0.05),
    (1.1, -3.3, 137.0, 0.2),
    (0.0, 0.0, 0.0, 0.2),
];

#[test]
fn transformed_merge_is_close_to_one_frame() {
    println!(
        "| B's frame in A's (x m, y m, heading) | B's cell | cells known | class differs | occupied vs free | mean abs. difference in p | accuracy, one frame / transformed | coverage, one frame / transformed |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for &(x, y, deg, cell) in &CASES {
        let d = compare(Pose::new(x, y, deg.to_radians()), cell);
        let share = |n: usize| 100.0 * n as f32 / d.known as f32;
        println!(
            "| ({x}, {y}, {deg}°) | {cell} m | {} | {:.2}% | {:.2}% | {:.4} | {:.1}% / {:.1}% | {:.1}% / {:.1}% |",
            d.known,
            share(d.class_differs),
            share(d.opposite),
            d.mean_abs,
            100.0 * d.accuracy.0,
            100.0 * d.accuracy.1,
            100.0 * d.coverage.0,
            100.0 * d.coverage.1,
        );
        // Same cell size, whole-cell offset, heading 0: the same map, up to
        // the f32 rounding of poses moved by whole cells (B's grid has its
        // own origin, so the pattern lands on the same cells).
        if deg == 0.0 && cell == 0.1 && (x * 10.0).fract() == 0.0 && (y * 10.0).fract() == 0.0 {
            assert_eq!(d.class_differs, 0, "{x} {y}: {d:?}");
            assert!(d.mean_abs < 1e-4, "{d:?}");
        }
        // Resampling moves evidence by up to half a cell of the coarser map:
        // the edges of walls and cones shift by a cell here and there (the
        // class differs at some cells), but the map is as right against the
        // truth and covers as much (more from a coarser source, whose
        // cones cover whole coarse cells), and almost no cell flips between
        // occupied and free.
        assert!(d.accuracy.1 >= d.accuracy.0 - 0.02, "{d:?}");
        assert!(d.coverage.1 >= d.coverage.0 - 0.03, "{d:?}");
        if cell == 0.1 {
            assert!((d.coverage.1 - d.coverage.0).abs() <= 0.03, "{d:?}");
        }
        assert!(share(d.opposite) < 2.0, "{d:?}");
    }
}
