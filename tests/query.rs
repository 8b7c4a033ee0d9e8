//! The collision-avoidance queries against brute force, on fixed grids and
//! on rolling windows whose ring seam runs through the map.

use cpm::quality::Thresholds;
use cpm::query::{CastEnd, CastHit};
use cpm::{Clamp, Geometry, GridView, Pose, RollingGrid};
use proptest::prelude::*;

const CS: f32 = 0.1;
const W: usize = 24;
const H: usize = 20;
const T: Thresholds = Thresholds {
    occupied_at: 0.7,
    free_at: 0.3,
};

/// A map's cells: free, unknown or occupied (sparse).
fn cells() -> impl Strategy<Value = Vec<f32>> {
    prop::collection::vec(
        prop_oneof![6 => Just(0.1f32), 4 => Just(0.5f32), 1 => Just(0.9f32), 1 => Just(0.4f32)],
        W * H,
    )
}

/// Where the ray enters and leaves cell `(i, j)` (cell units), if it
/// crosses it over a positive length at `t >= 0`.
fn slab(p: (f64, f64), d: (f64, f64), i: f64, j: f64) -> Option<(f64, f64)> {
    let axis = |p: f64, d: f64, c: f64| -> Option<(f64, f64)> {
        if d == 0.0 {
            (p >= c && p < c + 1.0).then_some((f64::NEG_INFINITY, f64::INFINITY))
        } else {
            let (a, b) = ((c - p) / d, (c + 1.0 - p) / d);
            Some((a.min(b), a.max(b)))
        }
    };
    let (x0, x1) = axis(p.0, d.0, i)?;
    let (y0, y1) = axis(p.1, d.1, j)?;
    let (t0, t1) = (x0.max(y0).max(0.0), x1.min(y1));
    (t1 > t0).then_some((t0, t1))
}

/// A crossed cell: where the ray enters it (cells), the cell, its probability.
type Crossed = (f64, (usize, usize), f32);

/// Brute force: every cell the ray crosses, in cell units, from the
/// view's own probabilities.
fn brute_cast(map: &GridView<'_>, from: Pose) -> (Vec<Crossed>, f64) {
    let g = map.geometry();
    let p = (
        f64::from((from.x - g.origin_x()) / CS),
        f64::from((from.y - g.origin_y()) / CS),
    );
    let (s, c) = f64::from(from.theta).sin_cos();
    let d = (c, s);
    let mut crossed = Vec::new();
    for j in 0..map.height() {
        for i in 0..map.width() {
            if let Some((t0, _)) = slab(p, d, i as f64, j as f64) {
                crossed.push((t0, (i, j), map.probability(i, j).unwrap()));
            }
        }
    }
    crossed.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Where the ray leaves the map.
    let exit = [
        (0.0, map.width() as f64, p.0, d.0),
        (0.0, map.height() as f64, p.1, d.1),
    ]
    .iter()
    .map(|&(lo, hi, p, d)| {
        if d > 0.0 {
            (hi - p) / d
        } else if d < 0.0 {
            (lo - p) / d
        } else {
            f64::INFINITY
        }
    })
    .fold(f64::INFINITY, f64::min);
    (crossed, exit)
}

/// Check a cast against brute force, allowing `EPS` cells of rounding
/// where two boundaries are crossed at nearly the same point.
fn check_cast(map: &GridView<'_>, from: Pose, range: f32) -> Result<(), TestCaseError> {
    const EPS: f64 = 1e-3;
    let got: CastHit = map.cast(from, range, T).unwrap();
    let (crossed, exit) = brute_cast(map, from);
    let r = f64::from(range / CS);
    let first_occ = crossed
        .iter()
        .find(|c| c.2 >= T.occupied_at && c.0 <= r)
        .copied();
    let end = match first_occ {
        Some((t, _, _)) => t,
        None => exit.min(r),
    };
    let dist = f64::from(got.distance / CS);
    prop_assert!(
        (dist - end).abs() < EPS,
        "distance {} cells, brute force {} ({:?})",
        dist,
        end,
        got
    );
    match first_occ {
        Some((t, _, _)) => {
            prop_assert_eq!(got.end, CastEnd::Occupied);
            let cell = got.cell.unwrap();
            // The brute-force cell, or one entered within EPS of it.
            prop_assert!(
                crossed
                    .iter()
                    .any(|c| c.1 == cell && c.2 >= T.occupied_at && (c.0 - t).abs() < EPS),
                "cell {:?} at {}",
                cell,
                t
            );
        }
        None => {
            let want = if exit < r {
                CastEnd::OffMap
            } else {
                CastEnd::MaxRange
            };
            // Exactly at the range the two ends are the same place.
            if (exit - r).abs() > EPS {
                prop_assert_eq!(got.end, want);
            }
            prop_assert_eq!(got.cell, None);
        }
    }
    // The cells crossed before the end: those entered before it, up to
    // the ones entered within EPS of it.
    let before = |strict: f64, class: &dyn Fn(f32) -> bool| {
        crossed
            .iter()
            .filter(|c| c.0 < strict && class(c.2))
            .count()
    };
    let free = |p: f32| p <= T.free_at;
    let unknown = |p: f32| p > T.free_at && p < T.occupied_at;
    let (lo, hi) = (end - EPS, end + EPS);
    // With no hit, a cell entered exactly at the range counts.
    prop_assert!(
        (before(lo, &free)..=before(hi, &free)).contains(&got.crossed_free),
        "free {} not in {}..={}",
        got.crossed_free,
        before(lo, &free),
        before(hi, &free)
    );
    prop_assert!(
        (before(lo, &unknown)..=before(hi, &unknown)).contains(&got.crossed_unknown),
        "unknown {} not in {}..={}",
        got.crossed_unknown,
        before(lo, &unknown),
        before(hi, &unknown)
    );
    Ok(())
}

fn check_clearance(map: &GridView<'_>, x: f32, y: f32, radius: f32) -> Result<(), TestCaseError> {
    let got = map.clearance(x, y, radius, T.occupied_at).unwrap();
    let g = map.geometry();
    let (px, py) = ((x - g.origin_x()) / CS, (y - g.origin_y()) / CS);
    let gap = |p: f32, c: f32| (c - p).max(p - (c + 1.0)).max(0.0);
    let mut best: Option<f32> = None;
    for j in 0..map.height() {
        for i in 0..map.width() {
            if map.probability(i, j).unwrap() >= T.occupied_at {
                let (ex, ey) = (gap(px, i as f32), gap(py, j as f32));
                let d = (ex * ex + ey * ey).sqrt() * CS;
                if d <= radius && best.is_none_or(|b| d < b) {
                    best = Some(d);
                }
            }
        }
    }
    match (got, best) {
        (None, None) => {}
        (Some(c), Some(b)) => {
            prop_assert!((c.distance - b).abs() < 1e-5, "{:?} against {}", c, b);
            prop_assert!(map.probability(c.cell.0, c.cell.1).unwrap() >= T.occupied_at);
        }
        // At the radius itself rounding may go either way.
        (Some(c), None) => prop_assert!((c.distance - radius).abs() < 1e-5, "{:?}", c),
        (None, Some(b)) => prop_assert!((b - radius).abs() < 1e-5, "{}", b),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn cast_and_clearance_on_a_fixed_grid(
        cells in cells(),
        (fx, fy) in (0.0f32..1.0, 0.0f32..1.0),
        theta in -3.2f32..3.2,
        range in 0.0f32..4.0,
        radius in 0.0f32..1.5,
    ) {
        let g = Geometry::new(CS, -1.0, 0.5).unwrap();
        let map = GridView::from_slice(&cells, W, H, g, Clamp::PAPER).unwrap();
        let (x, y) = (-1.0 + fx * W as f32 * CS, 0.5 + fy * H as f32 * CS);
        if map.cell_of(x, y).is_some() {
            check_cast(&map, Pose::new(x, y, theta), range)?;
            check_clearance(&map, x, y, radius)?;
        }
    }

    #[test]
    fn cast_and_clearance_on_a_rolling_window(
        cells in cells(),
        (ox, oy) in (-300i32..300, -300i32..300),
        (fx, fy) in (0.0f32..1.0, 0.0f32..1.0),
        theta in -3.2f32..3.2,
        range in 0.0f32..4.0,
        radius in 0.0f32..1.5,
    ) {
        let mut rolling: Box<RollingGrid<W, H>> =
            Box::new(RollingGrid::new(Geometry::new(CS, 0.0, 0.0).unwrap()));
        rolling.move_window(ox, oy, |_, _, _| {}).unwrap();
        for (k, &p) in cells.iter().enumerate() {
            let (i, j) = ((k % W) as i32, (k / W) as i32);
            rolling.page_in(ox + i, oy + j, p).unwrap();
        }
        let map = rolling.view();
        // The window reads as the cells were laid out.
        for (k, &p) in cells.iter().enumerate() {
            prop_assert_eq!(map.probability(k % W, k / W), Some(p));
        }
        let g = map.geometry();
        let (x, y) = (g.origin_x() + fx * W as f32 * CS, g.origin_y() + fy * H as f32 * CS);
        if map.cell_of(x, y).is_some() {
            check_cast(&map, Pose::new(x, y, theta), range)?;
            check_clearance(&map, x, y, radius)?;
        }
    }
}

#[test]
fn queries_refuse_bad_input() {
    let cells = [0.5f32; 16];
    let map = GridView::from_slice(
        &cells,
        4,
        4,
        Geometry::new(CS, 0.0, 0.0).unwrap(),
        Clamp::PAPER,
    )
    .unwrap();
    let at = Pose::new(0.2, 0.2, 0.0);
    assert!(map.cast(Pose::new(f32::NAN, 0.2, 0.0), 1.0, T).is_err());
    assert!(map.cast(at, -1.0, T).is_err());
    assert!(map.cast(Pose::new(1.0, 0.2, 0.0), 1.0, T).is_err());
    let bad = Thresholds {
        occupied_at: 0.3,
        free_at: 0.7,
    };
    assert!(map.cast(at, 1.0, bad).is_err());
    assert!(map.clearance(0.2, 0.2, -0.1, 0.7).is_err());
    assert!(map.clearance(0.2, 0.2, 0.1, 1.5).is_err());
    assert!(map.clearance(5.0, 0.2, 0.1, 0.7).is_err());
    // Nothing occupied: no hit, and the whole way is unknown.
    let hit = map.cast(at, 10.0, T).unwrap();
    assert_eq!(hit.end, CastEnd::OffMap);
    assert!((hit.distance - 0.2).abs() < 1e-6);
    assert_eq!(hit.crossed_unknown, 2);
    assert_eq!(map.clearance(0.2, 0.2, 1.0, 0.7).unwrap(), None);
}
