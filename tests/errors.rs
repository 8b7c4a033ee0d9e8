//! Every error leaves its target bit-for-bit unchanged, and is the documented
//! variant.
//!
//! Each property builds a random map filled by random valid readings, makes
//! one input bad in one way, and checks the exact `cpm::Error` variant and
//! that every cell's bits are as before. Where a bad call could have applied
//! part of its work before failing (a rig's readings before the bad one),
//! the test also shows that the same call with the fault removed does change
//! the map, so "unchanged" is not vacuous.

use std::sync::LazyLock;

use cpm::{
    Error, Fault, FieldOfView, Geometry, Grid, GridViewMut, MAX_OVERSAMPLE, Pattern, Pose,
    RC_TANK_MOUNTS, Rig, pattern_capacity,
};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::Config;

fn config(cases: u32) -> Config {
    Config {
        cases,
        // Only the three test files may be created: no regression files.
        failure_persistence: None,
        ..Config::default()
    }
}

const SONAR: FieldOfView = FieldOfView::POLAROID_6500;
const CS: f32 = 0.1;
const W: usize = 32;
const H: usize = 24;
const N: usize = pattern_capacity(&SONAR, CS, 1);
/// The f32 neighbours of `CS` (`f32::next_up`/`next_down` need Rust 1.86).
const CS_UP: f32 = f32::from_bits(CS.to_bits() + 1);
const CS_DOWN: f32 = f32::from_bits(CS.to_bits() - 1);

static PATTERN: LazyLock<Pattern<N>> = LazyLock::new(|| Pattern::new(&SONAR, CS, 1).unwrap());

/// Patterns for other cell sizes, including the neighbouring f32 values of
/// the grid's: a mismatch of one ulp is a mismatch.
static OTHER: LazyLock<Vec<Pattern<2048>>> = LazyLock::new(|| {
    [0.05, 0.2, CS_UP, CS_DOWN, 0.15]
        .iter()
        .map(|&cs| Pattern::new(&SONAR, cs, 1).unwrap())
        .collect()
});

fn bits(cells: &[f32]) -> Vec<u32> {
    cells.iter().map(|l| l.to_bits()).collect()
}

/// A valid single reading: echoes, no echo, below the minimum range, zero.
fn reading() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => 0.5f32..1.95,
        1 => 2.0f32..10.0,
        1 => 0.0f32..0.5,
        1 => Just(0.0f32),
    ]
}

/// A valid echo, which always changes the map around a sensor on it.
fn echo() -> impl Strategy<Value = f32> {
    0.5f32..1.95
}

/// A pose on a `W × H` map of cell size `CS` at `origin`, from fractions.
fn on_map(origin: (f32, f32), (fx, fy, th): (f32, f32, f32)) -> Pose {
    Pose::new(
        origin.0 + fx * W as f32 * CS,
        origin.1 + fy * H as f32 * CS,
        th,
    )
}

fn frac() -> impl Strategy<Value = (f32, f32, f32)> {
    (0.0f32..0.999, 0.0f32..0.999, -7.0f32..7.0)
}

/// A robot pose at least 0.72 m from every edge, so that every sensor of
/// the RC-tank rig (mounted within 0.32 m of the robot's centre) sees map
/// cells in front of it.
fn central() -> impl Strategy<Value = (f32, f32, f32)> {
    (0.3f32..0.7, 0.3f32..0.7, -7.0f32..7.0)
}

/// A random map: random origin, random valid readings applied.
#[derive(Debug, Clone)]
struct Filled {
    origin: (f32, f32),
    readings: Vec<((f32, f32, f32), f32)>,
}

fn filled() -> impl Strategy<Value = Filled> {
    (
        (-20.0f32..20.0, -20.0f32..20.0),
        vec((frac(), reading()), 1..12),
    )
        .prop_map(|(origin, readings)| Filled { origin, readings })
}

impl Filled {
    fn geometry(&self) -> Geometry {
        Geometry::new(CS, self.origin.0, self.origin.1).unwrap()
    }

    fn build(&self) -> Result<Grid<W, H>, TestCaseError> {
        let mut grid: Grid<W, H> = Grid::new(self.geometry());
        for &(f, s) in &self.readings {
            let r = grid.update(&*PATTERN, on_map(self.origin, f), s);
            prop_assert!(r.is_ok(), "pre-fill {f:?} {s}: {r:?}");
        }
        Ok(grid)
    }
}

/// Non-finite values.
fn non_finite() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(-f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY)
    ]
}

/// Negative finite readings, down to the smallest subnormal.
fn negative() -> impl Strategy<Value = f32> {
    prop_oneof![
        -100.0f32..-1e-30,
        Just(-f32::MIN_POSITIVE),
        Just(-1e-45f32),
        Just(f32::MIN),
    ]
}

/// A finite point off the `W × H` map at `origin`: beyond one of the four
/// edges by `gap` (at least 1e-3 m, so that no f32 tie at an edge decides),
/// anywhere along the other axis.
fn off_map(origin: (f32, f32)) -> impl Strategy<Value = Pose> {
    (
        0u8..4,
        prop_oneof![1e-3f32..0.5, 0.5f32..1e3, Just(1e30f32)],
        -1.0f32..2.0,
        -7.0f32..7.0,
    )
        .prop_map(move |(edge, gap, along, th)| {
            let (mw, mh) = (W as f32 * CS, H as f32 * CS);
            let x_along = origin.0 + along * mw;
            let y_along = origin.1 + along * mh;
            match edge {
                0 => Pose::new(origin.0 - gap, y_along, th),
                1 => Pose::new(origin.0 + mw + gap, y_along, th),
                2 => Pose::new(x_along, origin.1 - gap, th),
                _ => Pose::new(x_along, origin.1 + mh + gap, th),
            }
        })
}

/// A single bad argument to `Grid::update`.
#[derive(Debug, Clone)]
enum BadUpdate {
    Reading(f32),
    PoseComponent(usize, f32),
    OffMap(Pose),
    OtherCellSize(usize),
    EmptyPattern,
}

fn bad_update(origin: (f32, f32)) -> impl Strategy<Value = BadUpdate> {
    prop_oneof![
        non_finite().prop_map(BadUpdate::Reading),
        negative().prop_map(BadUpdate::Reading),
        (0usize..3, non_finite()).prop_map(|(i, v)| BadUpdate::PoseComponent(i, v)),
        off_map(origin).prop_map(BadUpdate::OffMap),
        (0usize..5).prop_map(BadUpdate::OtherCellSize),
        Just(BadUpdate::EmptyPattern),
    ]
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn grid_update_errors_leave_the_map_unchanged(
        (map, bad, f, s) in filled().prop_flat_map(|m| {
            let origin = m.origin;
            (Just(m), bad_update(origin), frac(), reading())
        })
    ) {
        let mut grid = map.build()?;
        let before = bits(grid.cells());
        let pose = on_map(map.origin, f);
        let (result, want) = match bad {
            BadUpdate::Reading(r) => {
                let want = if r.is_finite() { Error::NegativeRange } else { Error::NonFinite };
                (grid.update(&*PATTERN, pose, r), want)
            }
            BadUpdate::PoseComponent(i, v) => {
                let mut p = pose;
                match i {
                    0 => p.x = v,
                    1 => p.y = v,
                    _ => p.theta = v,
                }
                (grid.update(&*PATTERN, p, s), Error::NonFinite)
            }
            BadUpdate::OffMap(p) => (grid.update(&*PATTERN, p, s), Error::PoseOffMap),
            BadUpdate::OtherCellSize(i) => {
                (grid.update(&OTHER[i], pose, s), Error::CellSizeMismatch)
            }
            BadUpdate::EmptyPattern => {
                let empty = Pattern::<N>::empty();
                (grid.update(&empty, pose, s), Error::CellSizeMismatch)
            }
        };
        prop_assert_eq!(result.map(|_| ()), Err(want));
        prop_assert_eq!(bits(grid.cells()), before);
    }
}

/// A single bad argument to `Rig::update` on the RC-tank rig.
#[derive(Debug, Clone)]
enum BadRig {
    /// This many readings instead of 8.
    Count(usize),
    /// Reading `k` replaced by a non-finite or a negative value.
    Reading(usize, f32),
    OffMap(Pose),
    PoseComponent(usize, f32),
}

fn bad_rig(origin: (f32, f32)) -> impl Strategy<Value = BadRig> {
    prop_oneof![
        (0usize..=16)
            .prop_filter("8 is right", |&n| n != 8)
            .prop_map(BadRig::Count),
        (0usize..8, non_finite()).prop_map(|(k, v)| BadRig::Reading(k, v)),
        (0usize..8, negative()).prop_map(|(k, v)| BadRig::Reading(k, v)),
        off_map(origin).prop_map(BadRig::OffMap),
        (0usize..3, non_finite()).prop_map(|(i, v)| BadRig::PoseComponent(i, v)),
    ]
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn rig_update_errors_leave_the_map_unchanged(
        (map, bad, f, good) in filled().prop_flat_map(|m| {
            let origin = m.origin;
            (Just(m), bad_rig(origin), central(), proptest::array::uniform8(echo()))
        })
    ) {
        let rig = Rig::rc_tank(&*PATTERN);
        let mut grid = map.build()?;
        let before = bits(grid.cells());
        let robot = on_map(map.origin, f);
        let mut readings: Vec<f32> = good.to_vec();
        let (result, want) = match bad {
            BadRig::Count(n) => {
                readings.resize(n, 1.0);
                (
                    grid.update_rig(&rig, robot, &readings),
                    Error::ReadingCountMismatch { expected: 8, got: n },
                )
            }
            BadRig::Reading(k, v) => {
                readings[k] = v;
                // The error names the sensor.
                let fault = if v.is_finite() { Fault::NegativeRange } else { Fault::NonFinite };
                (grid.update_rig(&rig, robot, &readings), Error::Sensor { index: k, fault })
            }
            BadRig::OffMap(p) => (grid.update_rig(&rig, p, &readings), Error::PoseOffMap),
            BadRig::PoseComponent(i, v) => {
                let mut p = robot;
                match i {
                    0 => p.x = v,
                    1 => p.y = v,
                    _ => p.theta = v,
                }
                (grid.update_rig(&rig, p, &readings), Error::NonFinite)
            }
        };
        prop_assert_eq!(result, Err(want));
        prop_assert_eq!(bits(grid.cells()), before.clone());

        if let BadRig::Reading(k, _) = bad {
            // Not vacuous: the sensors before the bad one, applied alone to
            // an unknown map, change it (with k = 0 there are none; on the
            // pre-filled map their cells may all sit on the bounds already),
            // and the whole cycle with the bad reading fixed does change it.
            let mut prefix: Grid<W, H> = Grid::new(map.geometry());
            let unknown = bits(prefix.cells());
            for (i, &s) in good.iter().enumerate().take(k) {
                prefix.update(&*PATTERN, robot.compose(RC_TANK_MOUNTS[i]), s).unwrap();
            }
            if k > 0 {
                prop_assert_ne!(bits(prefix.cells()), unknown, "sensors 0..{} change nothing", k);
            }
            let fixed = grid.update_rig(&rig, robot, &good).unwrap();
            prop_assert!(fixed.updated > 0);
            prop_assert_ne!(bits(grid.cells()), before);
        }
    }

    /// A rig whose second sensor's pattern has another cell size is refused
    /// whole: the first sensor's reading is not applied.
    #[test]
    fn rig_with_a_mismatched_pattern_changes_nothing(
        map in filled(),
        f in frac(),
        other in 0usize..5,
        mounts in proptest::array::uniform2((-0.3f32..0.3, -0.3f32..0.3, -3.2f32..3.2)),
        s in proptest::array::uniform2(echo()),
    ) {
        let mut rig: Rig<'_, 2> = Rig::new();
        let m = |(x, y, th): (f32, f32, f32)| Pose::new(x, y, th);
        prop_assert_eq!(rig.add(m(mounts[0]), &*PATTERN), Ok(0));
        prop_assert_eq!(rig.add(m(mounts[1]), &OTHER[other]), Ok(1));
        let mut grid = map.build()?;
        let before = bits(grid.cells());
        let robot = on_map(map.origin, f);
        prop_assert_eq!(
            grid.update_rig(&rig, robot, &s),
            Err(Error::Sensor { index: 1, fault: Fault::CellSizeMismatch })
        );
        prop_assert_eq!(bits(grid.cells()), before);
    }

    /// A scan with one bad beam is refused whole, and the error names the
    /// beam; the same scan with that beam fixed changes the map.
    #[test]
    fn scan_with_a_bad_beam_changes_nothing(
        map in filled(),
        f in central(),
        readings in vec(echo(), 1..40),
        k in 0usize..40,
        v in prop_oneof![non_finite(), negative()],
    ) {
        let k = k % readings.len();
        let mut grid = map.build()?;
        let before = bits(grid.cells());
        let sensor = on_map(map.origin, f);
        let mut bad = readings.clone();
        bad[k] = v;
        let fault = if v.is_finite() { Fault::NegativeRange } else { Fault::NonFinite };
        let step = 4f32.to_radians();
        prop_assert_eq!(
            grid.update_scan(&*PATTERN, sensor, -1.0, step, &bad),
            Err(Error::Beam { index: k, fault })
        );
        prop_assert_eq!(bits(grid.cells()), before.clone());
        let fixed = grid.update_scan(&*PATTERN, sensor, -1.0, step, &readings).unwrap();
        prop_assert!(fixed.updated > 0);
        prop_assert_ne!(bits(grid.cells()), before);
    }
}

/// What differs between the map and the one merged into it.
#[derive(Debug, Clone)]
enum Mismatch {
    Size(usize, usize),
    CellSize(f32),
    Origin(f32, f32),
}

fn mismatch() -> impl Strategy<Value = Mismatch> {
    let other_size = |v: f32| v != CS;
    prop_oneof![
        (1usize..=40, 1usize..=40)
            .prop_filter("same size", |&(w, h)| (w, h) != (W, H))
            .prop_map(|(w, h)| Mismatch::Size(w, h)),
        prop_oneof![Just(CS_UP), Just(CS_DOWN), 0.01f32..1.0, Just(0.2f32)]
            .prop_filter("same cell size", move |&v| other_size(v))
            .prop_map(Mismatch::CellSize),
        prop_oneof![
            (-1.0f32..1.0, -1.0f32..1.0),
            (Just(1e-6f32), Just(0.0f32)),
            (Just(0.0f32), Just(-1e-6f32)),
            (Just(CS), Just(0.0f32)),
        ]
        .prop_filter("same origin", |&(dx, dy)| dx != 0.0 || dy != 0.0)
        .prop_map(|(dx, dy)| Mismatch::Origin(dx, dy)),
    ]
}

/// Cells for another map: never 0.5, so a wrongful merge changes the map.
fn evidence() -> impl Strategy<Value = f32> {
    prop_oneof![0.55f32..0.95, 0.05f32..0.45]
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn merge_errors_leave_the_map_unchanged(
        map in filled(),
        bad in mismatch(),
        cells in vec(evidence(), 40 * 40),
    ) {
        let mut grid = map.build()?;
        let before = bits(grid.cells());
        let g = map.geometry();
        let (w, h, geometry) = match bad {
            Mismatch::Size(w, h) => (w, h, g),
            Mismatch::CellSize(cs) => (W, H, Geometry::new(cs, g.origin_x(), g.origin_y()).unwrap()),
            Mismatch::Origin(dx, dy) => {
                let (x, y) = (g.origin_x() + dx, g.origin_y() + dy);
                prop_assume!(x != g.origin_x() || y != g.origin_y());
                (W, H, Geometry::new(CS, x, y).unwrap())
            }
        };
        let mut other_cells = cells[..w * h].to_vec();
        let other = GridViewMut::from_slice(&mut other_cells, w, h, geometry, grid.clamp()).unwrap();
        prop_assert_eq!(grid.merge(&other), Err(Error::GeometryMismatch));
        prop_assert_eq!(bits(grid.cells()), before.clone());
        // Not vacuous: the same cells with the map's geometry do merge.
        if w == W && h == H {
            let same = GridViewMut::from_slice(&mut other_cells, W, H, g, grid.clamp()).unwrap();
            prop_assert_eq!(grid.merge(&same), Ok(()));
            prop_assert_ne!(bits(grid.cells()), before);
        }
    }

    #[test]
    fn merge_window_errors_leave_the_map_unchanged(
        map in filled(),
        (w, h) in (1usize..=W, 1usize..=H),
        offset in prop_oneof![
            // Past the right or top edge by at least one cell.
            (0usize..=W, 0usize..=H, 0u8..3),
            (Just(usize::MAX), 0usize..=H, Just(0u8)),
            (0usize..=W, Just(usize::MAX), Just(0u8)),
            (Just(usize::MAX - 1), Just(usize::MAX), Just(0u8)),
        ],
        cell_size in prop_oneof![
            Just(None),
            Just(Some(CS_UP)),
            Just(Some(CS_DOWN)),
            (0.01f32..1.0).prop_map(Some)
        ],
        cells in vec(evidence(), W * H),
        window_origin in (-50.0f32..50.0, -50.0f32..50.0),
    ) {
        let mut grid = map.build()?;
        let before = bits(grid.cells());
        let (ox, oy, which) = offset;
        // Make the window overhang: on x (0), y (1) or both (2), unless an
        // offset is already usize::MAX-ish.
        let (ox, oy) = if ox >= usize::MAX - 1 || oy >= usize::MAX - 1 {
            (ox, oy)
        } else {
            match which {
                0 => (ox.max(W - w + 1), oy.min(H - h)),
                1 => (ox.min(W - w), oy.max(H - h + 1)),
                _ => (ox.max(W - w + 1), oy.max(H - h + 1)),
            }
        };
        let mut wc = cells[..w * h].to_vec();
        let window_at = |cs: f32| Geometry::new(cs, window_origin.0, window_origin.1).unwrap();
        let clamp = grid.clamp();
        let (fx, fy) = (offset.0 % (W - w + 1), offset.1 % (H - h + 1));

        // Off the map, matching cell size.
        let window = GridViewMut::from_slice(&mut wc, w, h, window_at(CS), clamp).unwrap();
        prop_assert_eq!(grid.merge_window(&window, ox, oy), Err(Error::WindowOffMap));
        prop_assert_eq!(bits(grid.cells()), before.clone());

        if let Some(cs) = cell_size {
            prop_assume!(cs != CS);
            let window = GridViewMut::from_slice(&mut wc, w, h, window_at(cs), clamp).unwrap();
            // Another cell size where the window would fit.
            prop_assert_eq!(grid.merge_window(&window, fx, fy), Err(Error::CellSizeMismatch));
            prop_assert_eq!(bits(grid.cells()), before.clone());
            // Both faults: either error (their precedence is not documented).
            let r = grid.merge_window(&window, ox, oy);
            prop_assert!(
                r == Err(Error::CellSizeMismatch) || r == Err(Error::WindowOffMap),
                "{r:?}"
            );
            prop_assert_eq!(bits(grid.cells()), before.clone());
        }

        // Not vacuous: the same window where it fits does change the map
        // (unless each of its cells pushes a cell already on that bound).
        let (lo, hi) = (clamp.lower(), clamp.upper());
        let movable = (0..w * h).any(|k| {
            let t = grid.cells()[(fy + k / w) * W + fx + k % w];
            (wc[k] > 0.5 && t < hi) || (wc[k] < 0.5 && t > lo)
        });
        let window = GridViewMut::from_slice(&mut wc, w, h, window_at(CS), clamp).unwrap();
        prop_assert_eq!(grid.merge_window(&window, fx, fy), Ok(()));
        if movable {
            prop_assert_ne!(bits(grid.cells()), before);
        }
    }
}

/// A single bad argument to `Pattern::build`.
#[derive(Debug, Clone)]
enum BadBuild {
    CellSize(f32),
    Oversample(u32),
    /// A valid cell size and factor whose pattern needs more than `N`.
    TooBig(f32, u32),
}

fn bad_build() -> impl Strategy<Value = BadBuild> {
    prop_oneof![
        non_finite().prop_map(BadBuild::CellSize),
        prop_oneof![
            Just(0.0f32),
            Just(-0.0f32),
            -10.0f32..0.0,
            Just(-f32::MIN_POSITIVE),
            Just(f32::MIN),
        ]
        .prop_map(BadBuild::CellSize),
        prop_oneof![Just(0u32), (MAX_OVERSAMPLE + 1)..1000, Just(u32::MAX)]
            .prop_map(BadBuild::Oversample),
        // Log-uniform in [1e-9, 0.03]: from tables too large to index (the
        // needed size is then reported as `usize::MAX`) to a few hundred.
        (-9.0f32..-1.5, 1u32..=MAX_OVERSAMPLE)
            .prop_map(|(e, k)| BadBuild::TooBig(10f32.powf(e), k)),
        (Just(1e-30f32), 1u32..=MAX_OVERSAMPLE).prop_map(|(cs, k)| BadBuild::TooBig(cs, k)),
    ]
}

/// The observable state of a pattern.
fn snapshot<const M: usize>(p: &Pattern<M>) -> (FieldOfView, u32, u32, usize, Vec<u32>) {
    (
        *p.fov(),
        p.cell_size().to_bits(),
        p.oversample(),
        p.len(),
        bits(p.values()),
    )
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn pattern_build_errors_leave_the_pattern_unchanged(
        built in prop_oneof![Just(None), (0.1f32..0.5, 1u32..=2).prop_map(Some)],
        fov in prop_oneof![
            Just(SONAR),
            (0.3f32..3.0, 0.01f32..core::f32::consts::PI, 0.0f32..0.25)
                .prop_map(|(r, a, m)| FieldOfView::new(r, a, m).unwrap()),
        ],
        bad in bad_build(),
    ) {
        const M: usize = 512;
        let mut p: Box<Pattern<M>> = Box::new(Pattern::empty());
        if let Some((cs, k)) = built {
            prop_assert!(pattern_capacity(&SONAR, cs, k) <= M);
            prop_assert_eq!(p.build(&SONAR, cs, k), Ok(()));
        }
        let before = snapshot(&*p);
        let (result, want) = match bad {
            BadBuild::CellSize(cs) => {
                let want = if cs.is_finite() { Error::NonPositiveLength } else { Error::NonFinite };
                (p.build(&fov, cs, 1), want)
            }
            BadBuild::TooBig(cs, k) if cs < cpm::MIN_CELL_SIZE => {
                (p.build(&fov, cs, k), Error::LengthOutOfRange)
            }
            BadBuild::Oversample(k) => (p.build(&fov, 0.1, k), Error::InvalidOversample),
            BadBuild::TooBig(cs, k) => {
                let needed = pattern_capacity(&fov, cs, k);
                prop_assume!(needed > M);
                (p.build(&fov, cs, k), Error::CapacityTooSmall { needed, capacity: M })
            }
        };
        prop_assert_eq!(result, Err(want));
        prop_assert_eq!(snapshot(&*p), before);
    }

    /// `Rig::add` on a full rig (and with a non-finite mount) is refused and
    /// leaves the rig as it was: same sensors, same effect on a map.
    #[test]
    fn rig_add_errors_leave_the_rig_unchanged(
        mounts in proptest::array::uniform3((-0.3f32..0.3, -0.3f32..0.3, -3.2f32..3.2)),
        extra in (-0.3f32..0.3, -0.3f32..0.3, -3.2f32..3.2),
        nan_at in 0usize..3,
        bad_value in non_finite(),
        map in filled(),
        f in frac(),
        s in proptest::array::uniform3(echo()),
    ) {
        let m = |(x, y, th): (f32, f32, f32)| Pose::new(x, y, th);
        let mut rig: Rig<'_, 3> = Rig::new();
        for (i, &mount) in mounts.iter().enumerate() {
            // A non-finite mount before the rig is full.
            if i == nan_at {
                let mut bad = m(mount);
                match i {
                    0 => bad.x = bad_value,
                    1 => bad.y = bad_value,
                    _ => bad.theta = bad_value,
                }
                prop_assert_eq!(rig.add(bad, &*PATTERN), Err(Error::NonFinite));
                prop_assert_eq!(rig.len(), i);
            }
            prop_assert_eq!(rig.add(m(mount), &*PATTERN), Ok(i));
        }
        let copy = rig.clone();
        prop_assert_eq!(rig.add(m(extra), &*PATTERN), Err(Error::RigFull));
        prop_assert_eq!(rig.add(m(extra), &OTHER[0]), Err(Error::RigFull));
        prop_assert_eq!(rig.len(), 3);
        for (i, &mount) in mounts.iter().enumerate() {
            prop_assert_eq!(rig.mount(i), Some(m(mount)));
        }
        prop_assert_eq!(rig.mount(3), None);
        let robot = on_map(map.origin, f);
        let mut a = map.build()?;
        let mut b = a.clone();
        prop_assert_eq!(a.update_rig(&rig, robot, &s), b.update_rig(&copy, robot, &s));
        prop_assert_eq!(bits(a.cells()), bits(b.cells()));
        // A fourth reading is a count mismatch: the refused sensor is not there.
        prop_assert_eq!(
            a.update_rig(&rig, robot, &[1.0; 4]),
            Err(Error::ReadingCountMismatch { expected: 3, got: 4 })
        );
    }
}
