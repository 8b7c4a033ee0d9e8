//! End-to-end scenarios with the paper's sonar (Polaroid 6500: 2 m, 20°,
//! 10 cm cells, pattern K = 1): a wall ahead, no echo, short readings,
//! repeated readings, the map's edge. Every expectation is derived from
//! Eq. 1–5 and the geometry of the scene, not from the implementation.

use core::f32::consts::PI;

use cpm::area::cone_square_area;
use cpm::{
    BelowMinRange, Clamp, Error, FRACTION_EPSILON, FieldOfView, Geometry, Grid, Outcome, Pattern,
    Pose, Rig, Update, occup0, pattern_capacity,
};

const SONAR: FieldOfView = FieldOfView::POLAROID_6500;
const CS: f32 = 0.1;
const N: usize = pattern_capacity(&FieldOfView::POLAROID_6500, 0.1, 1);
/// 4 m × 4 m at 10 cm, origin (0, 0).
type Map = Grid<40, 40>;

fn geometry(x0: f32, y0: f32) -> Geometry {
    Geometry::new(CS, x0, y0).unwrap()
}

fn pattern_for(fov: &FieldOfView) -> Pattern<N> {
    Pattern::new(fov, CS, 1).unwrap()
}

/// Covered fraction of the global cell centred at `(cx, cy)` by the cone at
/// `sensor` (Eq. 1's area ratio), with the f32 noise snapped as the pattern
/// does.
fn fraction(sensor: Pose, cx: f32, cy: f32) -> f64 {
    let f = cone_square_area(&SONAR, sensor, cx, cy, CS) / (CS * CS);
    if f < FRACTION_EPSILON {
        0.0
    } else if f > 1.0 - FRACTION_EPSILON {
        1.0
    } else {
        f64::from(f)
    }
}

/// Distance (f64) from the point `(x, y)` to the cone of `sensor` (0 inside).
fn distance_to_cone(sensor: Pose, x: f32, y: f32) -> f64 {
    let (dx, dy) = (f64::from(x - sensor.x), f64::from(y - sensor.y));
    let (s, c) = f64::from(sensor.theta).sin_cos();
    let (u, v) = (dx * c + dy * s, -dx * s + dy * c);
    let r = f64::from(SONAR.max_range());
    let half = 0.5 * f64::from(SONAR.angle());
    let d = u.hypot(v);
    if v.atan2(u).abs() <= half {
        return (d - r).max(0.0);
    }
    let seg = |a: f64| {
        let (ex, ey) = (a.cos(), a.sin());
        let t = (u * ex + v * ey).clamp(0.0, r);
        (u - t * ex).hypot(v - t * ey)
    };
    seg(half).min(seg(-half))
}

/// Distance (f64) from the sensor to a point: Eq. 2's `Dc`.
fn dc(sensor: Pose, x: f32, y: f32) -> f64 {
    f64::from(x - sensor.x).hypot(f64::from(y - sensor.y))
}

/// Eq. 2 for a reading `s` (`None`: no echo), with `None` for a cell centre
/// within `1e-4` m of a band edge (an f32 tie: either side is right).
fn expected_class(dc: f64, s: Option<f64>) -> Option<Class> {
    let half = 0.5 * f64::from(CS);
    let Some(s) = s else {
        return Some(Class::Free);
    };
    let d = dc - s;
    if (d.abs() - half).abs() < 1e-4 {
        None
    } else if d.abs() < half {
        Some(Class::Occupied)
    } else if d < 0.0 {
        Some(Class::Free)
    } else {
        Some(Class::Unknown)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    Occupied,
    Free,
    Unknown,
}

fn clamp_p(p: f64) -> f64 {
    let c = Clamp::PAPER;
    p.clamp(f64::from(c.lower()), f64::from(c.upper()))
}

/// Counts of what the checks saw, to make sure they were not vacuous.
#[derive(Debug, Default)]
struct Seen {
    occupied: usize,
    free: usize,
    /// Cells wholly inside the cone in the occupied band.
    inside_occupied: usize,
    /// Cells wholly inside the cone in the free region.
    inside_free: usize,
    changed: usize,
}

/// The checks that hold for any pose (placement by nearest neighbour):
///
/// - a cell with `Dc >= S + Cs/2` is unchanged (Eq. 2: unknown);
/// - a cell wholly inside the cone is occupied (`p > 0.5`) in the band
///   `|Dc − S| < Cs/2` and free (`p < 0.5`) below it: its nearest pattern
///   cell overlaps it, hence the cone, so `Occup0 < 0.5`;
/// - a cell whose centre is farther than `(Cs + h)/√2` from the cone is
///   unchanged (no pattern cell within reach overlaps the cone);
/// - any changed cell has the sign of its own class (Eq. 3);
/// - `Update::updated` is the number of changed cells (one reading on an
///   unknown map).
fn check_reading(map: &Map, sensor: Pose, s: Option<f64>, report: &Update) -> Seen {
    let reach = f64::from(CS) * core::f64::consts::SQRT_2; // (Cs + h)/√2, h = Cs
    let mut seen = Seen::default();
    for (ix, iy, p) in map.iter() {
        let (cx, cy) = map.cell_center(ix, iy).unwrap();
        let l = map.cells()[iy * 40 + ix];
        let here = format!("cell ({ix}, {iy}) at ({cx:.2}, {cy:.2}): p = {p}");
        seen.changed += usize::from(l != 0.5);
        let Some(class) = expected_class(dc(sensor, cx, cy), s) else {
            continue;
        };
        if distance_to_cone(sensor, cx, cy) > reach + 1e-6 {
            assert_eq!(l, 0.5, "outside the cone, changed: {here}");
        }
        let inside = fraction(sensor, cx, cy) == 1.0;
        match class {
            Class::Unknown => assert_eq!(l, 0.5, "beyond the echo, changed: {here}"),
            Class::Occupied => {
                assert!(p >= 0.5, "occupied band, p < 0.5: {here}");
                if inside {
                    assert!(p > 0.5, "inside the cone, occupied band: {here}");
                    seen.inside_occupied += 1;
                }
                seen.occupied += usize::from(p > 0.5);
            }
            Class::Free => {
                assert!(p <= 0.5, "free region, p > 0.5: {here}");
                if inside {
                    assert!(p < 0.5, "inside the cone, free: {here}");
                    seen.inside_free += 1;
                }
                seen.free += usize::from(p < 0.5);
            }
        }
    }
    assert_eq!(report.updated, seen.changed, "Update::updated");
    assert_eq!(report.off_map, 0);
    seen
}

/// With the sensor at a cell centre and heading 0 the pattern's lattice *is*
/// the grid, so each cell gets Eq. 3 of its own exact Eq. 1: `Occup0` if
/// free, `1 − Occup0` if occupied, 0.5 if unknown or outside the cone.
fn check_exact(map: &Map, sensor: Pose, s: Option<f64>) {
    for (ix, iy, p) in map.iter() {
        let (cx, cy) = map.cell_center(ix, iy).unwrap();
        let o = f64::from(occup0(fraction(sensor, cx, cy) as f32));
        let want = match expected_class(dc(sensor, cx, cy), s) {
            Some(Class::Free) => clamp_p(o),
            Some(Class::Occupied) => clamp_p(1.0 - o),
            Some(Class::Unknown) => 0.5,
            None => continue,
        };
        // The exact area is f32: ~5e-6 of a 10 cm cell (see placement.rs).
        assert!(
            (f64::from(p) - want).abs() < 1e-5,
            "cell ({ix}, {iy}) at ({cx:.2}, {cy:.2}): p = {p}, Eq. 1–3 give {want}"
        );
    }
}

/// Sensor at a cell centre, heading 0; wall at x = 2.25, 1.2 m ahead.
const ALIGNED: Pose = Pose::new(1.05, 2.05, 0.0);
const S: f32 = 1.2;

#[test]
fn wall_ahead_aligned() {
    let p = pattern_for(&SONAR);
    let mut map = Map::new(geometry(0.0, 0.0));
    let report = map.update(&p, ALIGNED, S).unwrap();
    assert_eq!(report.outcome, Outcome::Echo);
    let seen = check_reading(&map, ALIGNED, Some(f64::from(S)), &report);
    check_exact(&map, ALIGNED, Some(f64::from(S)));
    assert!(
        seen.inside_occupied >= 2 && seen.inside_free >= 5,
        "{seen:?}"
    );
    // The occupied arc hugs the wall: within the band ±Cs/2 of the arc,
    // whose ±10° span lies between x = 1.05 + 1.2·cos 10° = 2.23 and 2.25.
    for (ix, iy, prob) in map.iter() {
        if prob > 0.5 {
            let (cx, _) = map.cell_center(ix, iy).unwrap();
            assert!((cx - 2.25).abs() <= 0.1 + 1e-4, "occupied at x = {cx}");
        }
    }
}

/// The brief's pose: the sensor on a cell edge (x = 1.0), so the global
/// cell centres fall half-way between lattice points; wall at x = 2.2.
#[test]
fn wall_ahead_on_a_cell_edge() {
    let p = pattern_for(&SONAR);
    let sensor = Pose::new(1.0, 2.05, 0.0);
    let mut map = Map::new(geometry(0.0, 0.0));
    let report = map.update(&p, sensor, S).unwrap();
    assert_eq!(report.outcome, Outcome::Echo);
    let seen = check_reading(&map, sensor, Some(f64::from(S)), &report);
    assert!(
        seen.inside_occupied >= 2 && seen.inside_free >= 5,
        "{seen:?}"
    );
    for (ix, iy, prob) in map.iter() {
        if prob > 0.5 {
            let (cx, _) = map.cell_center(ix, iy).unwrap();
            assert!((cx - 2.2).abs() <= 0.15, "occupied at x = {cx}");
        }
    }
}

/// The same wall scene at heading 37°, the wall perpendicular to the axis
/// 1.2 m ahead.
#[test]
fn wall_ahead_at_37_degrees() {
    let p = pattern_for(&SONAR);
    let theta = 37f32.to_radians();
    let sensor = Pose::new(1.03, 0.97, theta);
    let mut map = Map::new(geometry(0.0, 0.0));
    let report = map.update(&p, sensor, S).unwrap();
    assert_eq!(report.outcome, Outcome::Echo);
    let seen = check_reading(&map, sensor, Some(f64::from(S)), &report);
    assert!(
        seen.inside_occupied >= 2 && seen.inside_free >= 5,
        "{seen:?}"
    );
    // Occupied cells lie along the wall: the arc within ±10° is 0–1.8 cm
    // in front of it, plus the band (Cs/2), plus up to a cell for partly
    // covered cells at the cone's edges.
    let (s, c) = theta.sin_cos();
    let mut occupied = 0;
    for (ix, iy, prob) in map.iter() {
        if prob > 0.5 {
            let (cx, cy) = map.cell_center(ix, iy).unwrap();
            let along = (cx - sensor.x) * c + (cy - sensor.y) * s;
            assert!((along - S).abs() <= 0.15, "occupied {along} m ahead");
            occupied += 1;
        }
    }
    assert_eq!(occupied, seen.occupied);
}

#[test]
fn no_echo_frees_the_whole_cone() {
    let p = pattern_for(&SONAR);
    for sensor in [ALIGNED, Pose::new(1.03, 0.97, 37f32.to_radians())] {
        let mut maps = Vec::new();
        for reading in [2.0f32, 3.0] {
            let mut map = Map::new(geometry(0.0, 0.0));
            let report = map.update(&p, sensor, reading).unwrap();
            assert_eq!(report.outcome, Outcome::NoEcho);
            let seen = check_reading(&map, sensor, None, &report);
            assert_eq!(seen.occupied, 0);
            assert!(seen.inside_free >= 20, "{seen:?}");
            // The band at 2 m is free too (with an echo at S = r these cells
            // would be occupied): the cells with |Dc − r| < Cs/2 that overlap
            // the cone. None of them is wholly inside (they reach past r).
            let band: Vec<(f64, f32)> = map
                .iter()
                .filter_map(|(ix, iy, prob)| {
                    let (cx, cy) = map.cell_center(ix, iy).unwrap();
                    let f = fraction(sensor, cx, cy);
                    ((dc(sensor, cx, cy) - 2.0).abs() < 0.05 && f > 0.0).then_some((f, prob))
                })
                .collect();
            assert!(band.len() >= 3, "{band:?}");
            assert!(band.iter().all(|&(_, prob)| prob <= 0.5), "{band:?}");
            let marked = band.iter().filter(|&&(_, prob)| prob < 0.5).count();
            if sensor == ALIGNED {
                assert_eq!(marked, band.len(), "{band:?}");
            } else {
                assert!(marked >= 3, "{band:?}");
            }
            assert!(map.iter().all(|(_, _, prob)| prob <= 0.5));
            if sensor == ALIGNED {
                check_exact(&map, sensor, None);
            }
            maps.push(map);
        }
        assert_eq!(
            maps[0].cells(),
            maps[1].cells(),
            "2.0 and 3.0 are both no echo"
        );
    }
}

#[test]
fn below_min_range_is_ignored_by_default() {
    let p = pattern_for(&SONAR);
    let mut map = Map::new(geometry(0.0, 0.0));
    let report = map.update(&p, ALIGNED, 0.3).unwrap();
    assert_eq!(
        report,
        Update {
            updated: 0,
            off_map: 0,
            outcome: Outcome::BelowMinRange
        }
    );
    assert!(map.cells().iter().all(|&l| l == 0.5));
}

#[test]
fn below_min_range_as_echo_marks_an_arc() {
    let fov = SONAR.with_below_min_range(BelowMinRange::Echo);
    let p = pattern_for(&fov);
    for sensor in [ALIGNED, Pose::new(1.03, 0.97, 37f32.to_radians())] {
        let mut map = Map::new(geometry(0.0, 0.0));
        let report = map.update(&p, sensor, 0.3).unwrap();
        assert_eq!(report.outcome, Outcome::Echo);
        let seen = check_reading(&map, sensor, Some(0.3), &report);
        assert!(seen.occupied >= 1, "{seen:?}");
        for (ix, iy, prob) in map.iter() {
            if prob > 0.5 {
                let (cx, cy) = map.cell_center(ix, iy).unwrap();
                let d = dc(sensor, cx, cy);
                assert!((d - 0.3).abs() < 0.05, "occupied at Dc = {d}");
            }
        }
        if sensor == ALIGNED {
            check_exact(&map, sensor, Some(0.3));
        }
    }
}

/// Ten identical readings: Eq. 4 (the product of ten identical odds),
/// clamped to the paper's bounds. Cells wholly inside the cone reach the
/// bounds exactly (Occup0 = 0); the others approach them; none reaches 0
/// or 1.
#[test]
fn repeated_readings_approach_the_clamp_bounds() {
    let p = pattern_for(&SONAR);
    let clamp = Clamp::PAPER;
    let s = Some(f64::from(S));
    let mut map = Map::new(geometry(0.0, 0.0));
    let mut previous = map.cells().to_vec();
    for k in 1..=10u32 {
        let report = map.update(&p, ALIGNED, S).unwrap();
        assert_eq!(report.outcome, Outcome::Echo);
        for (ix, iy, prob) in map.iter() {
            let (cx, cy) = map.cell_center(ix, iy).unwrap();
            let i = iy * 40 + ix;
            let l = map.cells()[i];
            let here = format!("reading {k}, cell ({ix}, {iy}): stored {l}, p = {prob}");
            assert!(prob > 0.0 && prob < 1.0, "{here}");
            assert!(prob >= clamp.lower() && prob <= clamp.upper(), "{here}");
            assert_eq!(l, prob, "{here}");
            // Monotone: same side of 0.5, never closer to it.
            let (d, d0) = (l - 0.5, previous[i] - 0.5);
            assert!(d * d0 >= 0.0 && d.abs() >= d0.abs(), "{here}");
            let f = fraction(ALIGNED, cx, cy);
            let class = expected_class(dc(ALIGNED, cx, cy), s);
            if f == 1.0 {
                match class {
                    Some(Class::Occupied) => assert_eq!(l, clamp.upper(), "{here}"),
                    Some(Class::Free) => assert_eq!(l, clamp.lower(), "{here}"),
                    _ => {}
                }
            }
            // Eq. 4 literally, in f64: odds of one reading to the power k.
            let o = f64::from(occup0(f as f32));
            let one = match class {
                Some(Class::Free) => o,
                Some(Class::Occupied) => 1.0 - o,
                Some(Class::Unknown) => 0.5,
                None => continue,
            };
            let want = if one <= 0.0 {
                0.0
            } else if one >= 1.0 {
                1.0
            } else {
                1.0 - 1.0 / (1.0 + (one / (1.0 - one)).powi(k as i32))
            };
            assert!(
                (f64::from(prob) - clamp_p(want)).abs() < 1e-4,
                "{here}: Eq. 4 gives {}",
                clamp_p(want)
            );
        }
        previous = map.cells().to_vec();
    }
    // The bounds are reached by some cells of each kind, and partly covered
    // occupied cells have moved towards 1.
    let cells = map.cells();
    assert!(cells.contains(&clamp.upper()));
    assert!(cells.contains(&clamp.lower()));
}

/// The sensor near the map's edge, looking off the map: the cells that
/// fall off are counted (an upper bound on those that would have changed),
/// the rest are exactly what a larger map gets.
#[test]
fn readings_off_the_map_edge() {
    let p = pattern_for(&SONAR);
    // (sensor, reading): looking out through the left, bottom and right
    // edges and into a corner, echo and no echo. No sensor sits where the
    // cell centres fall half-way between lattice points (e.g. x = 2.0 at
    // heading −90°): there the two maps' f32 coordinates may round a tie
    // differently, swapping mirror-image values.
    let cases = [
        (Pose::new(0.25, 2.05, PI), 1.2f32),
        (Pose::new(0.25, 2.05, PI), 2.0),
        (Pose::new(2.03, 0.12, -0.5 * PI), 0.9),
        (Pose::new(3.9, 1.7, 0.2), 1.5),
        (Pose::new(0.15, 0.2, -2.3), 2.0),
    ];
    for (sensor, reading) in cases {
        let mut small = Map::new(geometry(0.0, 0.0));
        let r = small.update(&p, sensor, reading).unwrap();
        assert!(r.off_map > 0, "{sensor:?}: {r:?}");
        let changed = small.cells().iter().filter(|&&l| l != 0.5).count();
        assert_eq!(r.updated, changed);
        // The same reading on a 12 m × 12 m map around it, whose cells are
        // the same world cells (origin shifted by whole cells).
        let mut large: Box<Grid<120, 120>> = Box::new(Grid::new(geometry(-4.0, -4.0)));
        let rl = large.update(&p, sensor, reading).unwrap();
        assert_eq!(rl.off_map, 0);
        // `off_map` counts the covered region's off-map cells: every cell
        // the large map changed there, and the cone's dilation (1.2–1.5×
        // the changed cells for this sonar, see `update`'s module docs).
        let lost = rl.updated - r.updated;
        assert!(
            lost <= r.off_map && 2 * r.off_map <= 3 * lost,
            "{sensor:?}: {} off the map, {lost} changed there",
            r.off_map
        );
        for (ix, iy, prob) in small.iter() {
            assert_eq!(
                large.probability(ix + 40, iy + 40),
                Some(prob),
                "({ix}, {iy})"
            );
        }
    }
    // A rig on a robot in the corner, facing out: its sensors mounted off
    // the map are fine, and the off-map cells are counted.
    let rig = Rig::rc_tank(&p);
    let mut map = Map::new(geometry(0.0, 0.0));
    let robot = Pose::new(0.1, 0.1, -0.75 * PI);
    let r = map.update_rig(&rig, robot, &[1.0; 8]).unwrap();
    assert!(r.off_map > 0 && r.updated > 0, "{r:?}");
    // A sensor off the map is an error, and the map is unchanged.
    let before = map.cells().to_vec();
    assert_eq!(
        map.update(&p, Pose::new(-0.05, 2.0, 0.0), 1.0),
        Err(Error::PoseOffMap)
    );
    assert_eq!(map.cells(), &before[..]);
}
