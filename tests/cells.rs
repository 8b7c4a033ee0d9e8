//! Compact cells (`P16`, `P8`): the same API as `f32` cells, what they cost
//! in accuracy on the paper's experiment, and the invariants of updates,
//! merges and the exchange on them.

use cpm::exchange::{Change, apply_changes, collect_changes};
use cpm::quality::{Quality, Thresholds, assess};
use cpm::{Cell, Clamp, FieldOfView, Geometry, Grid, P8, P16, Pattern, Pose, Rig};
use cpm_tools::sim::scenario::{Config, Simulation};
use cpm_tools::sim::world::World;
use proptest::prelude::*;

fn team<C: Cell>(floor: Option<f32>) -> Quality {
    let config = Config {
        certainty_floor: floor,
        ..Config::default()
    };
    let mut sim: Simulation<C> = Simulation::with_cells(config, World::paper_arena()).unwrap();
    sim.run_until(90.0).unwrap();
    sim.exchange().unwrap();
    assess(&sim.team_map().unwrap(), &sim.truth(), Thresholds::DEFAULT).unwrap()
}

/// The stated goal: 1-byte and 2-byte cells within 1 point of `f32` on
/// accuracy and coverage and within 0.005 on Brier, on the paper's
/// experiment, with and without a certainty floor.
#[test]
fn compact_cells_cost_little_accuracy() {
    for floor in [None, Some(0.3)] {
        let f = team::<f32>(floor);
        for (name, q) in [("P16", team::<P16>(floor)), ("P8", team::<P8>(floor))] {
            let d = |a: Option<f32>, b: Option<f32>| (a.unwrap() - b.unwrap()).abs();
            println!(
                "{name} floor {floor:?}: accuracy {:+.4}, coverage {:+.4}, Brier {:+.5}",
                q.accuracy().unwrap() - f.accuracy().unwrap(),
                q.coverage().unwrap() - f.coverage().unwrap(),
                q.brier().unwrap() - f.brier().unwrap()
            );
            assert!(d(q.accuracy(), f.accuracy()) <= 0.01, "{name} accuracy");
            assert!(d(q.coverage(), f.coverage()) <= 0.01, "{name} coverage");
            assert!(d(q.brier(), f.brier()) <= 0.005, "{name} Brier");
        }
    }
}

const SONAR: FieldOfView = FieldOfView::POLAROID_6500;
const G: Geometry = cpm::geometry!(0.1, 0.0, 0.0);

fn pattern() -> Pattern<84> {
    Pattern::new(&SONAR, 0.1, 1).unwrap()
}

fn in_clamp<C: Cell, const W: usize, const H: usize>(map: &Grid<W, H, C>) -> bool {
    let c = map.clamp();
    map.iter().all(|(_, _, p)| p >= c.lower() && p <= c.upper())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random readings on P8 and P16 maps: every read inside the clamp, a
    /// bad reading changes no byte, and the compact map stays close to the
    /// f32 map of the same readings.
    #[test]
    fn compact_maps_follow_the_f32_map(
        readings in proptest::collection::vec((0.2f32..2.3, 0.2f32..2.3, -4.0f32..4.0, 0.0f32..2.2), 1..40),
    ) {
        let p = pattern();
        let mut f: Grid<24, 24> = Grid::new(G);
        let mut a: Grid<24, 24, P16> = Grid::new(G);
        let mut b: Grid<24, 24, P8> = Grid::new(G);
        let mut touched = vec![false; 24 * 24];
        for &(x, y, t, s) in &readings {
            let pose = Pose::new(x, y, t);
            let was = f.cells().to_vec();
            f.update(&p, pose, s).unwrap();
            for (k, (a, b)) in was.iter().zip(f.cells()).enumerate() {
                touched[k] |= a != b;
            }
            a.update(&p, pose, s).unwrap();
            b.update(&p, pose, s).unwrap();
            let before = b.cells().to_vec();
            prop_assert!(b.update(&p, pose, f32::NAN).is_err());
            prop_assert_eq!(b.cells(), &before[..]);
        }
        prop_assert!(in_clamp(&a) && in_clamp(&b));
        let class = |p: f32| (p >= 0.65) as u8 * 2 + (p <= 0.35) as u8;
        let (mut n, mut da, mut db, mut agree) = (0usize, 0.0f64, 0.0f64, 0usize);
        for (k, ((_, _, pf), ((_, _, pa), (_, _, pb)))) in f.iter().zip(a.iter().zip(b.iter())).enumerate() {
            if !touched[k] {
                // Cells no reading touched are exactly unknown in all three.
                prop_assert!(pf == 0.5 && pa == 0.5 && pb == 0.5);
                continue;
            }
            n += 1;
            da += f64::from((pf - pa).abs());
            db += f64::from((pf - pb).abs());
            agree += usize::from(class(pf) == class(pb));
        }
        // Near the bounds a compact cell cannot hold f32's degrees of
        // certainty (P8's code below the upper bound is 0.996), so single
        // cells can differ after contradicting readings; on average they
        // follow the f32 map.
        if n > 0 {
            let n = n as f64;
            prop_assert!(da / n <= 0.01, "P16 mean |dp| {}", da / n);
            prop_assert!(db / n <= 0.05, "P8 mean |dp| {}", db / n);
            prop_assert!(agree as f64 / n >= 0.9, "P8 class agreement {}", agree as f64 / n);
        }
    }
}

/// `p*(q)` of the compact-cell bound (see `cpm::cell`): where a reading of
/// `q` moves a cell by half a code step `s`; 0.5 if it moves every cell by
/// less.
fn p_star(q: f64, s: f64) -> f64 {
    let lambda = (q / (1.0 - q)).ln().abs();
    let x = s / (2.0 * lambda);
    if x >= 0.25 {
        0.5
    } else {
        (1.0 - (1.0 - 4.0 * x).sqrt()) / 2.0
    }
}

/// Largest `|compact − f32|` over `n` readings of `q` from unknown, and
/// the stated bound `p*(q) + s`.
fn follow<C: Cell>(q: f32, n: usize, m: u32) -> (f64, f64) {
    let c = Clamp::PAPER;
    let s = 0.5 / f64::from(m);
    let (mut cell, mut f, mut worst) = (C::UNKNOWN, 0.5f32, 0.0f64);
    for _ in 0..n {
        let was = cell.read(&c);
        cell = C::write(c.fuse(was, q), cell, was, &c);
        f = c.fuse(f, q);
        worst = worst.max((f64::from(cell.read(&c)) - f64::from(f)).abs());
    }
    (worst, p_star(f64::from(q), s) + s)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    /// The stated bound of a compact cell against an `f32` cell: from
    /// unknown, after any number of readings of one `q` (up to 2,000, either
    /// side of 0.5, weak evidence included), within `p*(q) + s`.
    #[test]
    fn compact_cells_follow_f32_within_the_stated_bound(
        d in prop_oneof![1e-4f32..0.02, 0.02f32..0.5],
        n in 1usize..2_000,
    ) {
        for q in [0.5 - d, 0.5 + d] {
            let (w8, b8) = follow::<P8>(q, n, 127);
            prop_assert!(w8 <= b8 + 1e-6, "P8 q {q} n {n}: {w8} > {b8}");
            let (w16, b16) = follow::<P16>(q, n, 32_767);
            prop_assert!(w16 <= b16 + 1e-6, "P16 q {q} n {n}: {w16} > {b16}");
        }
    }
}

/// The bound's figures as the cell docs state them, and the one far case
/// they name (127 readings of 0.499: `P8` at the bound, `f32` at 0.376).
#[test]
fn the_stated_bound_and_its_far_case() {
    let s8 = 0.5 / 127.0;
    for (q, want) in [(0.48, 0.025), (0.45, 0.0099), (0.3, 0.0023), (0.1, 0.0009)] {
        let p = p_star(q, s8);
        assert!((p - want).abs() < 0.05 * want, "{q}: {p}");
    }
    assert_eq!(p_star(0.499, s8), 0.5);
    let (w, _) = follow::<P8>(0.499, 127, 127);
    assert!((w - 0.3757).abs() < 1e-3, "{w}");
    // The second far case: from the lower bound, readings of q = 0.9 take
    // an f32 cell over 0.5 in 7 readings and a P8 cell in 4.
    let c = Clamp::PAPER;
    let (mut f, mut cell, mut nf, mut n8) = (c.lower(), P8(0), 0, 0);
    for k in 1..=10 {
        f = c.fuse(f, 0.9);
        let was = cell.read(&c);
        cell = P8::write(c.fuse(was, 0.9), cell, was, &c);
        if nf == 0 && f > 0.5 {
            nf = k;
        }
        if n8 == 0 && cell.read(&c) > 0.5 {
            n8 = k;
        }
    }
    assert_eq!((nf, n8), (7, 4));
    // Long runs of the recommended laser's free evidence, both ways.
    for q in [0.48f32, 0.52] {
        let (w, b) = follow::<P8>(q, 5_000, 127);
        assert!(w <= b && w > 0.01, "{q}: {w} {b}");
    }
}

/// A clamp too narrow for the cell type: refused by the view
/// constructors, and by every update and merge of a map made with it
/// (which changes nothing); an `f32` map takes it.
#[test]
fn unrepresentable_clamps_are_refused() {
    use cpm::{Error, GridView, GridViewMut};
    let narrow = Clamp::new(0.499, 0.501).unwrap();
    assert!(!P16::represents(&narrow) && P8::represents(&narrow));
    let p = pattern();
    let pose = Pose::new(1.2, 1.2, 0.3);
    let mut map: Grid<24, 24, P16> = Grid::with_clamp(G, narrow);
    let before = map.cells().to_vec();
    assert_eq!(map.update(&p, pose, 1.0), Err(Error::UnrepresentableClamp));
    assert_eq!(
        map.update_scan(&p, pose, 0.0, 0.1, &[1.0f32; 4]),
        Err(Error::UnrepresentableClamp)
    );
    let rig = Rig::rc_tank(&p);
    assert_eq!(
        map.update_rig(&rig, pose, &[1.0; 8]),
        Err(Error::UnrepresentableClamp)
    );
    let other: Grid<24, 24, P16> = Grid::with_clamp(G, narrow);
    assert_eq!(map.merge(&other), Err(Error::UnrepresentableClamp));
    let small: Grid<4, 4, P16> = Grid::with_clamp(G, narrow);
    assert_eq!(
        map.merge_window(&small, 0, 0),
        Err(Error::UnrepresentableClamp)
    );
    assert_eq!(map.cells(), &before[..]);
    let mut cells = vec![P16::UNKNOWN; 16];
    assert_eq!(
        GridView::from_slice(&cells, 4, 4, G, narrow).err(),
        Some(Error::UnrepresentableClamp)
    );
    assert_eq!(
        GridViewMut::from_slice(&mut cells, 4, 4, G, narrow).err(),
        Some(Error::UnrepresentableClamp)
    );
    // The same clamp on f32 and P8 cells works.
    let mut f: Grid<24, 24> = Grid::with_clamp(G, narrow);
    assert!(f.update(&p, pose, 1.0).unwrap().updated > 0);
    let mut b: Grid<24, 24, P8> = Grid::with_clamp(G, narrow);
    assert!(b.update(&p, pose, 1.0).unwrap().updated > 0);
    assert!(GridView::from_slice(&cells, 4, 4, G, Clamp::PAPER).is_ok());
}

/// The exchange on 1-byte maps: the leader's slot equals the robot's map
/// code for code, and a merge of unknown is the identity.
#[test]
fn exchange_and_merge_on_one_byte_maps() {
    let p = pattern();
    let rig = Rig::rc_tank(&p);
    let mut map: Grid<32, 32, P8> = Grid::new(G);
    let mut sent: Grid<32, 32, P8> = Grid::new(G);
    let mut slot: Grid<32, 32, P8> = Grid::new(G);
    let mut packet = [Change {
        index: 0,
        value: 0.5,
    }; 16];
    for k in 0..10 {
        let robot = Pose::new(1.0 + 0.1 * k as f32, 1.6, 0.3 * k as f32);
        map.update_rig(&rig, robot, &[1.0, 1.5, 2.0, 0.9, 2.0, 1.2, 0.7, 2.0])
            .unwrap();
        loop {
            let n = collect_changes(&map, &mut sent, &mut packet).unwrap();
            if n == 0 {
                break;
            }
            apply_changes(&mut slot, &packet[..n]).unwrap();
        }
    }
    assert_eq!(slot.cells(), map.cells());
    let unknown: Grid<32, 32, P8> = Grid::new(G);
    let mut merged = map.clone();
    merged.merge(&unknown).unwrap();
    assert_eq!(merged.cells(), map.cells());
    // A 1-byte robot map merges into an f32 team map.
    let mut team: Grid<32, 32> = Grid::new(G);
    team.merge(&map).unwrap();
    assert!(team.iter().zip(map.iter()).all(|(a, b)| a == b));
    assert_eq!(map.clamp(), Clamp::PAPER);
    assert_eq!(core::mem::size_of::<Grid<64, 64, P8>>(), 64 * 64 + 20);
}
