//! The rolling map against a large fixed grid on the same lattice, over
//! random walks with big jumps: the same bits on the window's cells, the
//! cells handed to `leave` exactly those that left, entering cells unknown,
//! a recentre's work equal to the cells that enter, and page-in restoring a
//! robot's own earlier cells so that the map continues bit for bit.

use std::collections::{BTreeMap, BTreeSet};

use cpm::{Cell, Clamp, FieldOfView, Geometry, GridViewMut, P8, Pattern, Pose, Rig, RollingGrid};
use proptest::prelude::*;

const CS: f32 = 0.1;
/// The fixed grid: 512 × 512 cells at 10 cm from the world origin, the
/// lattice of the rolling maps.
const BIG: usize = 512;
const SONAR: FieldOfView = FieldOfView::POLAROID_6500;
/// A thin laser beam short enough to stay in a 64-cell window.
const BEAM: FieldOfView = cpm::field_of_view!(2.5, 0.0175, 0.05);

fn lattice() -> Geometry {
    Geometry::new(CS, 0.0, 0.0).unwrap()
}

/// One step of a walk: the robot's motion, heading, readings, and whether
/// the leader pages cells back in.
#[derive(Debug, Clone)]
struct Step {
    dx: f32,
    dy: f32,
    theta: f32,
    readings: [f32; 8],
    beam: f32,
}

fn step() -> impl Strategy<Value = Step> {
    let small = (-0.6f32..0.6, -0.6f32..0.6);
    // One step in eight is a jump of up to 12 m (two window widths).
    let jump = (-12.0f32..12.0, -12.0f32..12.0);
    (
        prop_oneof![7 => small, 1 => jump],
        -3.2f32..3.2,
        prop::array::uniform8(prop_oneof![3 => 0.5f32..2.0, 1 => Just(2.0f32)]),
        0.05f32..2.5,
    )
        .prop_map(|((dx, dy), theta, readings, beam)| Step {
            dx,
            dy,
            theta,
            readings,
            beam,
        })
}

/// The window's global cells.
fn window(origin: (i32, i32), w: i32, h: i32) -> BTreeSet<(i32, i32)> {
    let mut s = BTreeSet::new();
    for y in 0..h {
        for x in 0..w {
            s.insert((origin.0 + x, origin.1 + y));
        }
    }
    s
}

/// Walk a robot with a rolling map and a fixed grid side by side; check
/// every property after every step. With `page`, a leader stores what
/// leaves and pages it back in as soon as it re-enters, so that every
/// window cell must equal the fixed grid's; without, only the cells that
/// never left (the others restart from 0.5).
fn walk<C: Cell + Into<f32Bits>>(steps: &[Step], page: bool) -> Result<(), TestCaseError> {
    let sonar: Pattern<512> = Pattern::new(&SONAR, CS, 1).unwrap();
    let beam: Pattern<4096> = Pattern::new(&BEAM, CS, 1).unwrap();
    let rig: Rig<'_, 8> = Rig::rc_tank(&sonar);
    let mut big = vec![C::UNKNOWN; BIG * BIG];
    let mut fixed = GridViewMut::from_slice(&mut big, BIG, BIG, lattice(), Clamp::PAPER).unwrap();
    let mut map: Box<RollingGrid<64, 64, C>> = Box::new(RollingGrid::new(lattice()));
    let (w, h) = (64, 64);
    // The leader's store of what left, and the cells that ever left.
    let mut store: BTreeMap<(i32, i32), C> = BTreeMap::new();
    let mut left_once: BTreeSet<(i32, i32)> = BTreeSet::new();
    let (mut x, mut y) = (25.6f32, 25.6f32);
    map.recenter(x, y, |_, _, _| {}).unwrap();
    for s in steps {
        x = (x + s.dx).clamp(4.0, 47.0);
        y = (y + s.dy).clamp(4.0, 47.0);
        let before = map.window_origin();
        let old = window(before, w, h);
        let held: BTreeMap<(i32, i32), C> = map.known().map(|(gx, gy, c)| ((gx, gy), c)).collect();
        let mut handed = BTreeMap::new();
        let moved = map
            .recenter(x, y, |gx, gy, c| {
                assert!(
                    handed.insert((gx, gy), c).is_none(),
                    "({gx}, {gy}) left twice"
                );
            })
            .unwrap();
        let after = map.window_origin();
        let new = window(after, w, h);
        // The robot is in the window's centre cell.
        let (gx, gy) = (
            (x / CS).floor() as i32 - after.0,
            (y / CS).floor() as i32 - after.1,
        );
        prop_assert_eq!((gx, gy), (32, 32));
        // Exactly the cells that left and held evidence were handed over,
        // with their values; the work is the cells that entered.
        let gone: BTreeSet<_> = old.difference(&new).copied().collect();
        let entered: BTreeSet<_> = new.difference(&old).copied().collect();
        prop_assert_eq!(moved, entered.len());
        prop_assert_eq!(moved, gone.len());
        let want: BTreeMap<_, _> = held
            .iter()
            .filter(|(k, _)| gone.contains(k))
            .map(|(k, v)| (*k, *v))
            .collect();
        prop_assert_eq!(&handed, &want);
        for &(cx, cy) in &entered {
            prop_assert_eq!(map.probability_global(cx, cy), Some(0.5));
        }
        left_once.extend(gone.iter().copied());
        store.extend(handed);
        if page {
            // The leader sends back the robot's own earlier cells.
            let back: Vec<_> = entered
                .iter()
                .filter_map(|k| store.remove(k).map(|c| (*k, c)))
                .collect();
            for ((cx, cy), c) in back {
                map.page_in(cx, cy, c).unwrap();
            }
        }
        // The same readings on both maps.
        let robot = Pose::new(x, y, s.theta);
        let a = fixed.update_rig(&rig, robot, &s.readings).unwrap();
        let b = map.update_rig(&rig, robot, &s.readings).unwrap();
        prop_assert_eq!(a.updated, b.updated);
        let laser = Pose::new(x, y, -s.theta);
        let a = fixed.update(&beam, laser, s.beam).unwrap();
        let b = map.update(&beam, laser, s.beam).unwrap();
        prop_assert_eq!(a.updated, b.updated);
        prop_assert_eq!(a.off_map, 0);
        prop_assert_eq!(b.off_map, 0);
        // Bit for bit on the window's cells (all of them when paging).
        let view = map.view();
        let o = map.window_origin();
        for (ix, iy, p) in view.iter() {
            let (cx, cy) = (o.0 + ix as i32, o.1 + iy as i32);
            if !page && left_once.contains(&(cx, cy)) {
                continue;
            }
            let f = fixed.view().probability(cx as usize, cy as usize).unwrap();
            prop_assert_eq!(
                f32Bits::from(p),
                f32Bits::from(f),
                "cell ({}, {}) after {:?}",
                cx,
                cy,
                s
            );
        }
    }
    Ok(())
}

/// An f32 compared by its bits.
#[derive(Debug, PartialEq)]
#[allow(non_camel_case_types)]
struct f32Bits(u32);

impl From<f32> for f32Bits {
    fn from(p: f32) -> Self {
        f32Bits(p.to_bits())
    }
}

impl From<P8> for f32Bits {
    fn from(p: P8) -> Self {
        f32Bits(p.read(&Clamp::PAPER).to_bits())
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn rolling_f32_equals_fixed_grid(steps in prop::collection::vec(step(), 1..30)) {
        walk::<f32>(&steps, false)?;
    }

    #[test]
    fn rolling_p8_equals_fixed_grid(steps in prop::collection::vec(step(), 1..30)) {
        walk::<P8>(&steps, false)?;
    }

    #[test]
    fn paging_in_continues_bit_for_bit(steps in prop::collection::vec(step(), 1..30)) {
        walk::<f32>(&steps, true)?;
        walk::<P8>(&steps, true)?;
    }
}

/// A jump of a window or more hands over every cell with evidence and
/// touches every cell once; a move back by one column touches one column.
#[test]
fn jumps_and_single_columns() {
    let sonar: Pattern<512> = Pattern::new(&SONAR, CS, 1).unwrap();
    let mut map: RollingGrid<16, 8> = RollingGrid::new(lattice());
    map.move_window(100, 50, |_, _, _| {}).unwrap();
    let u = map.update(&sonar, Pose::new(10.8, 5.4, 0.0), 0.5).unwrap();
    assert!(u.updated > 0);
    let known = map.known().count();
    assert!(known > 0);
    assert_eq!(map.move_window(101, 50, |_, _, _| {}), Ok(8));
    assert_eq!(map.move_window(101, 49, |_, _, _| {}), Ok(16));
    assert_eq!(
        map.move_window(99, 51, |_, _, _| {}),
        Ok(2 * 8 + 2 * 16 - 4)
    );
    let mut n = 0;
    assert_eq!(map.move_window(99 + 16, 51, |_, _, _| n += 1), Ok(16 * 8));
    assert!(n > 0 && n <= known);
    assert_eq!(map.known().count(), 0);
    // Refused moves change nothing.
    assert!(map.move_window(70_000, 0, |_, _, _| {}).is_err());
    assert!(map.recenter(f32::NAN, 0.0, |_, _, _| {}).is_err());
    assert_eq!(map.window_origin(), (115, 51));
    // A sensor outside the window is off the map.
    assert_eq!(
        map.update(&sonar, Pose::new(1.0, 1.0, 0.0), 1.0),
        Err(cpm::Error::PoseOffMap)
    );
    assert_eq!(map.page_in(0, 0, 0.9), Err(cpm::Error::CellOffWindow));
}

/// A rolling window whose ring seam runs through the cone: merges, views
/// and the team exchange read the window's order.
#[test]
fn merge_window_and_iter_follow_the_window() {
    let sonar: Pattern<512> = Pattern::new(&SONAR, CS, 1).unwrap();
    let mut map: RollingGrid<32, 32> = RollingGrid::new(lattice());
    map.recenter(5.03, 7.01, |_, _, _| {}).unwrap();
    let (ox, oy) = map.window_origin();
    assert_ne!((ox % 32, oy % 32), (0, 0));
    map.update(&sonar, Pose::new(5.03, 7.01, 0.3), 1.2).unwrap();
    // The same window merged into a fixed grid at its global offset.
    let mut big = vec![0.5f32; BIG * BIG];
    let mut team = GridViewMut::from_slice(&mut big, BIG, BIG, lattice(), Clamp::PAPER).unwrap();
    team.merge_window(&map, ox as usize, oy as usize).unwrap();
    for (ix, iy, p) in map.view().iter() {
        let t = team
            .view()
            .probability(ox as usize + ix, oy as usize + iy)
            .unwrap();
        assert_eq!(t.to_bits(), p.to_bits(), "({ix}, {iy})");
    }
    // The view's geometry is the window's place.
    let g = map.view().geometry();
    assert!((g.origin_x() - ox as f32 * CS).abs() < 1e-4);
    assert_eq!(map.view().cell_of(5.03, 7.01), Some((16, 16)));
    let c = map.view().cell_center(16, 16).unwrap();
    assert!((c.0 - 5.05).abs() < 1e-5 && (c.1 - 7.05).abs() < 1e-5);
}
