//! The single-pass scan (`ScanFusion::OncePerCell`): each cell fused at
//! most once per scan, by the documented rule (hits first, footprints
//! add); cells that one beam alone covers get the per-beam path's bits;
//! errors change nothing.

use cpm::{
    CellSlot, Error, FieldOfView, Geometry, Grid, Measurement, OnePassScratch, Pattern, Pose,
    ScanFusion, pattern_capacity,
};
use proptest::prelude::*;
use std::collections::HashMap;

const CS: f32 = 0.1;
const BEAM: FieldOfView = cpm::field_of_view!(6.0, 0.017_453_292, 0.0);
const N: usize = pattern_capacity(&BEAM, CS, 1);
type Map = Grid<140, 140>;

fn pattern(floors: Option<(f32, f32)>) -> Box<Pattern<N>> {
    let mut p = Box::new(Pattern::new(&BEAM, CS, 1).unwrap());
    if let Some((f, o)) = floors {
        p.limit_trust(f, o).unwrap();
    }
    p
}

fn map() -> Box<Map> {
    Box::new(Grid::new(Geometry::new(CS, 0.0, 0.0).unwrap()))
}

/// A one-pass scratch: an index over the map (filled with junk: it must
/// not matter) and a list of `n` cells.
struct Scratch(Vec<u32>, Vec<CellSlot>);

fn slots(n: usize) -> Scratch {
    Scratch(
        (0..140 * 140).map(|k| (k * 7919) % 40_000).collect(),
        vec![CellSlot::EMPTY; n],
    )
}

impl Scratch {
    fn once(&mut self) -> ScanFusion<'_> {
        ScanFusion::OncePerCell(OnePassScratch::new(&mut self.0, &mut self.1))
    }
}

/// The cells beam `k` alone gives evidence on a fresh map, with the value
/// it leaves there (a single Eq. 5 from 0.5: the beam's `q`, clamped).
/// The beam is run inside a scan of the same length whose other beams are
/// skipped, so that its heading is stepped exactly as in the whole scan.
fn beam_cells(
    p: &Pattern<N>,
    pose: Pose,
    angles: (f32, f32),
    ranges: &[Measurement],
    k: usize,
) -> HashMap<usize, f32> {
    let mut only = vec![Measurement::Skip; ranges.len()];
    only[k] = ranges[k];
    let mut m = map();
    m.update_scan(p, pose, angles.0, angles.1, &only).unwrap();
    m.cells()
        .iter()
        .enumerate()
        .filter(|&(_, &c)| c != 0.5)
        .map(|(i, &c)| (i, c))
        .collect()
}

fn scan_strategy() -> impl Strategy<Value = (Pose, (f32, f32), Vec<Measurement>)> {
    (
        (4.0f32..10.0, 4.0f32..10.0, -3.2f32..3.2),
        (-1.6f32..0.0, 0.004f32..0.06),
        prop::collection::vec(
            prop_oneof![
                8 => (0.3f32..7.0).prop_map(Measurement::Range),
                1 => Just(Measurement::Skip),
            ],
            1..60,
        ),
    )
        .prop_map(|((x, y, t), a, r)| (Pose::new(x, y, t), a, r))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// On a fresh map (no trust floors, so each beam's value is its
    /// `Occup0` or `1 − Occup0`), the one-pass scan changes exactly the
    /// cells some beam covers, counts each once, and leaves each at one
    /// Eq. 5 of the rule's combined evidence: a cell that two beams
    /// covered and that was fused twice would hold the product of their
    /// odds instead (two half-covered cells: 0.1 rather than the rule's
    /// fully covered 1e-6).
    #[test]
    fn each_cell_is_fused_once_by_the_rule((pose, angles, ranges) in scan_strategy()) {
        let p = pattern(None);
        let per_beam: Vec<_> = (0..ranges.len())
            .map(|k| beam_cells(&p, pose, angles, &ranges, k))
            .collect();
        let mut union: HashMap<usize, Vec<f32>> = HashMap::new();
        for cells in &per_beam {
            for (&i, &q) in cells {
                union.entry(i).or_default().push(q);
            }
        }
        let mut once = map();
        let mut s = slots(1 << 14);
        let r = once
            .update_scan_with(&*p, pose, angles, &ranges, s.once())
            .unwrap();
        prop_assert_eq!(r.updated, union.len());
        let changed = once.cells().iter().filter(|&&c| c != 0.5).count();
        prop_assert_eq!(changed, union.len());
        for (&i, qs) in &union {
            // Hits first; within the class, covered fractions 1 − 2·Occup0 add.
            let hits: Vec<f32> = qs.iter().filter(|&&q| q > 0.5).map(|&q| 1.0 - q).collect();
            let passes: Vec<f32> = qs.iter().filter(|&&q| q < 0.5).copied().collect();
            let (o0s, occupied) = if hits.is_empty() { (passes, false) } else { (hits, true) };
            let o0 = o0s.iter().skip(1).fold(o0s[0], |a, &b| (a + b - 0.5).max(0.0));
            let q = if occupied { 1.0 - o0 } else { o0 };
            let want = q.clamp(1e-6, 1.0 - 1e-6);
            let got = once.cells()[i];
            prop_assert!((got - want).abs() <= 2e-6, "cell {}: {} vs {} from {:?}", i, got, want, qs);
        }
    }

    /// Every cell that one beam alone covers holds the per-beam path's
    /// bits, on a map that already holds evidence and under trust floors;
    /// with beams that never share a cell the whole map is bit for bit
    /// the per-beam map.
    #[test]
    fn singly_covered_cells_keep_the_per_beam_bits((pose, angles, ranges) in scan_strategy()) {
        let p = pattern(Some((0.4, 0.3)));
        let mut prior = map();
        let round: Vec<f32> = (0..90).map(|k| 1.0 + (k % 7) as f32 * 0.6).collect();
        prior.update_scan(&*p, Pose::new(7.0, 7.0, 0.3), -1.5, 0.035, &round).unwrap();
        let mut count = vec![0u32; prior.cells().len()];
        for k in 0..ranges.len() {
            for i in beam_cells(&p, pose, angles, &ranges, k).into_keys() {
                count[i] += 1;
            }
        }
        let mut a = prior.clone();
        let mut b = prior.clone();
        a.update_scan(&*p, pose, angles.0, angles.1, &ranges).unwrap();
        let mut s = slots(1 << 14);
        b.update_scan_with(&*p, pose, angles, &ranges, s.once()).unwrap();
        for (i, &n) in count.iter().enumerate() {
            if n <= 1 {
                prop_assert_eq!(a.cells()[i].to_bits(), b.cells()[i].to_bits(), "cell {} ({} beams)", i, n);
            }
        }
        if count.iter().all(|&n| n <= 1) {
            prop_assert_eq!(a.cells(), b.cells());
        }
    }

    /// Errors change nothing: too small a scratch, a bad beam, a pose off
    /// the map; the scratch is empty after each, and the same call with
    /// enough slots then goes through.
    #[test]
    fn errors_change_nothing((pose, angles, ranges) in scan_strategy(), few in 0usize..200) {
        let p = pattern(Some((0.45, 0.3)));
        let mut m = map();
        m.update_scan(&*p, Pose::new(7.0, 7.0, 0.0), -1.5, 0.05, &[3.0f32; 60]).unwrap();
        let before = m.clone();
        let mut s = slots(few);
        let r = m.update_scan_with(&*p, pose, angles, &ranges, s.once());
        if let Err(e) = r {
            prop_assert_eq!(e, Error::ScanScratchFull { capacity: few });
            prop_assert_eq!(m.cells(), before.cells());
        }
        let mut bad = ranges.clone();
        let at = bad.len() / 2;
        bad[at] = Measurement::Range(-1.0);
        let mut big = slots(1 << 14);
        let mut m = before.clone();
        let e = m.update_scan_with(&*p, pose, angles, &bad, big.once());
        prop_assert_eq!(e, Err(Error::Beam { index: at, fault: cpm::Fault::NegativeRange }));
        let e = m.update_scan_with(&*p, Pose::new(-1.0, 3.0, 0.0), angles, &ranges, big.once());
        prop_assert_eq!(e, Err(Error::PoseOffMap));
        prop_assert_eq!(m.cells(), before.cells());
        prop_assert!(m.update_scan_with(&*p, pose, angles, &ranges, big.once()).is_ok());
    }
}

/// Four beams 90° apart share only cells next to the sensor, where every
/// cone of a scan starts (the test checks it): everywhere else the two
/// paths give the same bits, and the shared cells get one fuse each, so
/// the count is the per-beam count less the repeats.
#[test]
fn beams_apart_give_the_per_beam_map_but_at_the_sensor() {
    let p = pattern(None);
    let pose = Pose::new(7.03, 6.96, 0.2);
    let ranges = [
        Measurement::Range(4.0),
        Measurement::Range(5.5),
        Measurement::NoReturn,
        Measurement::Range(2.5),
    ];
    let angles = (0.0, core::f32::consts::FRAC_PI_2);
    let mut count = vec![0usize; 140 * 140];
    for k in 0..ranges.len() {
        for i in beam_cells(&p, pose, angles, &ranges, k).into_keys() {
            count[i] += 1;
        }
    }
    let mut a = map();
    let mut b = map();
    let ra = a
        .update_scan(&*p, pose, angles.0, angles.1, &ranges)
        .unwrap();
    let mut s = slots(4096);
    let rb = b
        .update_scan_with(&*p, pose, angles, &ranges, s.once())
        .unwrap();
    let (sx, sy) = (70i64, 69i64);
    let mut shared = 0;
    for (i, &n) in count.iter().enumerate() {
        let (x, y) = ((i % 140) as i64, (i / 140) as i64);
        if n > 1 {
            shared += 1;
            assert!(
                (x - sx).abs() <= 2 && (y - sy).abs() <= 2,
                "cell ({x}, {y}) shared"
            );
        } else {
            assert_eq!(
                a.cells()[i].to_bits(),
                b.cells()[i].to_bits(),
                "cell ({x}, {y})"
            );
        }
    }
    assert!(shared > 0 && shared < 10, "{shared}");
    let repeats: usize = count.iter().map(|&n| n.saturating_sub(1)).sum();
    assert_eq!(rb.updated, ra.updated - repeats);
    assert_eq!(rb.updated, count.iter().filter(|&&n| n > 0).count());
    assert!(rb.updated > 150, "{}", rb.updated);
}

/// An index shorter than the map is refused before any cell changes.
#[test]
fn a_short_index_is_refused() {
    let p = pattern(None);
    let mut m = map();
    let mut index = vec![0u32; 140 * 140 - 1];
    let mut cells = vec![CellSlot::EMPTY; 4096];
    let once = ScanFusion::OncePerCell(OnePassScratch::new(&mut index, &mut cells));
    let r = m.update_scan_with(
        &*p,
        Pose::new(7.0, 7.0, 0.0),
        (-1.0, 0.02),
        &[3.0f32; 100],
        once,
    );
    assert_eq!(r, Err(Error::InvalidDimensions));
    assert!(m.cells().iter().all(|&c| c == 0.5));
}

/// On a rolling window whose ring has wrapped, the one-pass scan stores
/// the bits it stores on a fixed grid of the same lattice.
#[test]
fn a_rolling_window_gets_the_fixed_grid_bits() {
    let fov = FieldOfView::new(2.8, 1f32.to_radians(), 0.0).unwrap();
    let p: Box<Pattern<N>> = Box::new(Pattern::new(&fov, CS, 1).unwrap());
    let lattice = Geometry::new(CS, 0.0, 0.0).unwrap();
    let mut rolling: Box<cpm::RollingGrid<64, 64>> = Box::new(cpm::RollingGrid::new(lattice));
    rolling.recenter(5.0, 5.0, |_, _, _| {}).unwrap();
    rolling.recenter(6.37, 5.81, |_, _, _| {}).unwrap();
    let mut fixed = map();
    let pose = Pose::new(6.37, 5.81, 0.4);
    let ranges: Vec<f32> = (0..200).map(|k| 0.5 + (k % 23) as f32 * 0.11).collect();
    let angles = (-1.7, 0.017);
    let mut s = slots(1 << 13);
    let mut index = vec![7u32; 64 * 64];
    let mut list = vec![CellSlot::EMPTY; 1 << 13];
    let a = rolling
        .view_mut()
        .update_scan_with(
            &*p,
            pose,
            angles,
            &ranges,
            ScanFusion::OncePerCell(OnePassScratch::new(&mut index, &mut list)),
        )
        .unwrap();
    let b = fixed
        .update_scan_with(&*p, pose, angles, &ranges, s.once())
        .unwrap();
    assert_eq!(a, b);
    assert!(a.updated > 500, "{}", a.updated);
    let (ox, oy) = rolling.window_origin();
    for iy in 0..64 {
        for ix in 0..64 {
            let (gx, gy) = (ox + ix, oy + iy);
            let want = fixed.probability(gx as usize, gy as usize).unwrap();
            assert_eq!(
                rolling.probability_global(gx, gy).map(f32::to_bits),
                Some(want.to_bits()),
                "({gx}, {gy})"
            );
        }
    }
}
