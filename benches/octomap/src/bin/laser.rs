//! One laser scan of a synthetic room, per scan: cpm's `update_scan` (each
//! beam its own reading), cpm's single pass (`ScanFusion::OncePerCell`,
//! each covered cell fused once), the one-ray-per-beam caster of the
//! benchmarks (`RayGrid::insert_scan`) and OctoMap's `insertPointCloud`
//! (one end point per beam, its own key sets: each voxel once per scan).
//!
//! The scan: 360 beams 1° apart (1° wide for cpm), 5 cm cells, maximum
//! range 10, 20 and 30 m, from (14.3, 9.1) in a 40 m × 24 m hall with four
//! pillars (walls 9 to 26 m away: at 10 m most beams see nothing, at 30 m
//! every beam an echo). Ranges are exact (no noise). Each implementation
//! keeps one map; after one untimed scan, `ROUNDS` timed passes of
//! `REPEAT` scans alternate between them; the figure is the median pass
//! per scan, with the fastest and slowest beside it.
//!
//! ```text
//! apt-get install -y liboctomap-dev
//! cargo run --release --manifest-path benches/octomap/Cargo.toml --bin laser
//! cargo run --release --manifest-path benches/octomap/Cargo.toml --bin laser -- 21   # rounds (default 11)
//! ```

use core::hint::black_box;
use std::time::Instant;

use cpm::{
    CellSlot, Clamp, FieldOfView, Geometry, GridViewMut, OnePassScratch, Pattern, Pose, ScanFusion,
};
use cpm_octomap_bench::OcTree;
use cpm_octomap_bench::raycast::RayGrid;

const CS: f32 = 0.05;
const HALL: (f32, f32) = (40.0, 24.0);
const SENSOR: (f32, f32) = (14.3, 9.1);
const BEAMS: usize = 360;
const REPEAT: usize = 10;
const DEFAULT_ROUNDS: usize = 11;

type Wall = [(f32, f32); 2];

fn walls() -> Vec<Wall> {
    let mut w = Vec::new();
    let mut rect = |x0: f32, y0: f32, x1: f32, y1: f32| {
        w.push([(x0, y0), (x1, y0)]);
        w.push([(x1, y0), (x1, y1)]);
        w.push([(x1, y1), (x0, y1)]);
        w.push([(x0, y1), (x0, y0)]);
    };
    rect(0.5, 0.5, HALL.0 - 0.5, HALL.1 - 0.5);
    for (x, y) in [(8.0, 5.0), (20.0, 14.0), (30.0, 6.0), (10.0, 18.0)] {
        rect(x, y, x + 0.6, y + 0.6);
    }
    w
}

/// Distance from `p` along heading `a` to the nearest wall.
fn ray(p: (f32, f32), a: f32, walls: &[Wall]) -> Option<f32> {
    let d = (a.cos(), a.sin());
    walls
        .iter()
        .filter_map(|[q0, q1]| {
            let e = (q1.0 - q0.0, q1.1 - q0.1);
            let den = d.0 * e.1 - d.1 * e.0;
            if den.abs() < 1e-9 {
                return None;
            }
            let w = (q0.0 - p.0, q0.1 - p.1);
            let t = (w.0 * e.1 - w.1 * e.0) / den;
            let s = (w.0 * d.1 - w.1 * d.0) / den;
            (t > 0.0 && (0.0..=1.0).contains(&s)).then_some(t)
        })
        .min_by(f32::total_cmp)
}

fn time(f: &mut dyn FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

/// Median, fastest and slowest pass, in µs per scan.
fn summary(mut passes: Vec<f64>) -> (f64, f64, f64) {
    passes.sort_by(f64::total_cmp);
    let per = |s: f64| s * 1e6 / REPEAT as f64;
    (
        per(passes[passes.len() / 2]),
        per(passes[0]),
        per(passes[passes.len() - 1]),
    )
}

fn compare(range: f32, rounds: usize) {
    let fov = FieldOfView::new(range, 1f32.to_radians(), 0.0).expect("fov");
    let mut p: Box<Pattern<200_000>> = Box::new(Pattern::empty());
    p.build(&fov, CS, 1).expect("pattern");
    let (w, h) = (
        (HALL.0 / CS).round() as usize,
        (HALL.1 / CS).round() as usize,
    );
    let geometry = Geometry::new(CS, 0.0, 0.0).expect("geometry");
    let mut a_cells = vec![0.5f32; w * h];
    let mut b_cells = vec![0.5f32; w * h];
    let mut a = GridViewMut::from_slice(&mut a_cells, w, h, geometry, Clamp::PAPER).expect("map");
    let mut b = GridViewMut::from_slice(&mut b_cells, w, h, geometry, Clamp::PAPER).expect("map");
    let mut rays = RayGrid::new(w, h, CS, (0.0, 0.0));
    let mut tree = OcTree::new(f64::from(CS));

    let walls = walls();
    let pose = Pose::new(SENSOR.0, SENSOR.1, 0.0);
    let (start, inc) = (-core::f32::consts::PI, 1f32.to_radians());
    let ranges: Vec<f32> = (0..BEAMS)
        .map(|k| {
            let t = ray(SENSOR, start + k as f32 * inc, &walls).unwrap_or(f32::INFINITY);
            if t < range { t } else { range }
        })
        .collect();
    let echoes = ranges.iter().filter(|&&r| r < range).count();
    let some: Vec<Option<f32>> = ranges.iter().map(|&r| Some(r)).collect();
    // OctoMap: one end point per beam; a beam without echo ends just past
    // the maximum range, which OctoMap then marks free up to it.
    let points: Vec<(f32, f32)> = ranges
        .iter()
        .enumerate()
        .map(|(k, &r)| {
            let t = start + k as f32 * inc;
            let r = if r < range { r } else { range * (1.0 + 1e-3) };
            (SENSOR.0 + r * t.cos(), SENSOR.1 + r * t.sin())
        })
        .collect();
    let maxrange = f64::from(range);
    // The single pass's scratch: an index over the map (4 bytes a cell)
    // and a list as long as the map (8 bytes a cell), more than any scan
    // covers.
    let mut index = vec![0u32; w * h];
    let mut slots = vec![CellSlot::EMPTY; w * h];

    // Touched per scan (untimed, first scan on fresh maps).
    let ua = a.update_scan(&*p, pose, start, inc, &ranges).expect("scan");
    let ub = b
        .update_scan_with(
            &*p,
            pose,
            (start, inc),
            &ranges,
            ScanFusion::OncePerCell(OnePassScratch::new(&mut index, &mut slots)),
        )
        .expect("one pass");
    let t_rays = rays.insert_scan(&fov, pose, start, inc, &some);
    let t_tree = tree.touched(&points, SENSOR, maxrange);
    tree.insert(&points, SENSOR, maxrange, false);
    assert_eq!(ua.off_map + ub.off_map, 0, "a cone leaves the map");

    let mut run_a = || {
        for _ in 0..REPEAT {
            black_box(
                a.update_scan(&*p, black_box(pose), start, inc, &ranges)
                    .ok(),
            );
        }
    };
    let mut run_b = || {
        for _ in 0..REPEAT {
            black_box(
                b.update_scan_with(
                    &*p,
                    black_box(pose),
                    (start, inc),
                    &ranges,
                    ScanFusion::OncePerCell(OnePassScratch::new(&mut index, &mut slots)),
                )
                .ok(),
            );
        }
    };
    let mut run_rays = || {
        for _ in 0..REPEAT {
            black_box(rays.insert_scan(&fov, black_box(pose), start, inc, &some));
        }
    };
    let mut run_tree = || {
        for _ in 0..REPEAT {
            tree.insert(black_box(&points), SENSOR, maxrange, false);
        }
    };
    let (mut ta, mut tb, mut tc, mut td) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds {
        ta.push(time(&mut run_a));
        tb.push(time(&mut run_b));
        tc.push(time(&mut run_rays));
        td.push(time(&mut run_tree));
    }
    let once = summary(tb);
    let row = |name: &str, (med, lo, hi): (f64, f64, f64), touched: usize| {
        println!(
            "{:>4} m {:>4} {name:<14} {med:>9.1} µs ({lo:.1}–{hi:.1}) {touched:>8} {:>7.2} {:>6.2}×",
            range,
            echoes,
            med * 1e3 / touched as f64,
            med / once.0,
        );
    };
    row("cpm per beam", summary(ta), ua.updated);
    row("cpm once", once, ub.updated);
    row("raycast", summary(tc), t_rays);
    row("octomap", summary(td), t_tree);
    eprintln!(
        "  ({range} m: cpm once fuses {} distinct cells, \
         per beam {} fuses: {:.2} per distinct cell; scratch used {} bytes: index {}, list {})",
        ub.updated,
        ua.updated,
        ua.updated as f64 / ub.updated as f64,
        4 * w * h + 8 * ub.updated,
        4 * w * h,
        8 * ub.updated
    );
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(DEFAULT_ROUNDS)
        .max(1);
    println!(
        "{rounds} timed passes of {REPEAT} scans per implementation, interleaved; median (fastest–slowest) per scan"
    );
    println!(
        "{:>6} {:>4} {:<14} {:>12} {:>13} {:>8} {:>7} {:>7}",
        "range", "echo", "impl", "per scan", "(range)", "touched", "ns/cell", "vs once"
    );
    for range in [10.0, 20.0, 30.0] {
        compare(range, rounds);
    }
}
