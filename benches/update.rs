//! Criterion benchmarks of the core against the alternatives a user would
//! pick, in the same groups and over the same grids and readings:
//!
//! - `pattern_build`: building a sensor pattern (CPM only: the baselines have
//!   nothing to precompute);
//! - `reading`: one reading at headings 0°, 30°, 45°, 90°, echo and no echo;
//! - `rig_cycle`: one cycle of the paper's 8-sonar RC-tank rig at a fixed
//!   pose (`rc_tank_8_sonars_*`), and of a moving robot (`moving_8_sonars_*`:
//!   a new pose and new readings every iteration, from a table of 1024
//!   cycles in a 10 m square map, sonars at 0, ±22.5, ±45, ±90, 180°, 20 %
//!   without echo, `baselines/workload.rs`; `moving_8_sonars_*_repeat16`
//!   goes round the table's first 16 cycles only, which the branch
//!   predictor learns, so the difference is what unpredictable poses cost),
//!   each with two floors on as many cells of a dense array as cpm touches
//!   per cycle: `*_floor` (multiply and clamp) and `*_floor_eq5` (Eq. 5 in
//!   probability form, with its division, and the clamp);
//! - `thin_beam`: one 1°, 10 m laser reading at headings 0, 15, 30, 37.5,
//!   45, 60, 90°, 10 and 5 cm, echo (7.5 m) and no echo;
//! - `laser_log`: 50 scans of the shared ACES log (180 one-degree beams,
//!   30 m) at 5 cm, `update_scan` against one ray per beam; skipped, with a
//!   `SKIPPED:` line, when `../shared/data/carmen` is not beside the
//!   repository;
//! - `off_map`: an 81.8 m, 1° laser on a 40 m map, 5 m from the edge and
//!   pointing out of it (no echo: 5 m on the map, 76.8 m off), against the
//!   same cone with an echo 0.5 m before the edge;
//! - `merge`: Eq. 6 on 128 × 128 and 512 × 512 maps and a 128 × 128 window
//!   into a 512 × 512 map.
//!
//! The cases are measured as `cpm` (this crate), `raycast` (Bresenham fans
//! with OctoMap's log-odds model, `baselines/raycast.rs`; one ray per beam
//! in `laser_log`) and, in `reading` and the fixed-pose rig cycle,
//! `nopattern` (Eq. 1 computed exactly per cell per reading,
//! `baselines/nopattern.rs`). Function names end in the implementation, e.g.
//! `reading/sonar_echo_raycast/10cm_30deg`. Throughput is each
//! implementation's own count of touched cells (per iteration; the mean over
//! the table for the moving robot), so criterion's "elements/s" is touched
//! cells per second; a floor's throughput is cpm's count.
//!
//! ```text
//! cargo bench --bench update -- --warm-up-time 1 --measurement-time 3
//! cargo bench --bench update -- --warm-up-time 1 --measurement-time 2 'rig_cycle/moving'
//! python3 scripts/bench_table.py        # tables with ratios, from target/criterion
//! ```

#[allow(dead_code, reason = "shared with the icount bench")]
mod baselines;

use baselines::laserlog::{self, LOG_CS, LOG_FOV};
use baselines::nopattern::ExactGrid;
use baselines::raycast::RayGrid;
use baselines::workload::{
    CELL_SIZES, FAR_CS, FAR_ECHO, FAR_LASER, FAR_MAP, FAR_SENSOR, HEADINGS, LASER,
    MOVING_CELL_SIZES, MOVING_CYCLES, MOVING_MAP, MOVING_REPEAT, RIG_READINGS, SENSORS, SIDE,
    SONAR, THIN_HEADINGS, moving_cycles, moving_mounts, readings, rig_sensors, robot_pose,
    sensor_pose, sensors_at,
};
use core::hint::black_box;
use cpm::{Clamp, Geometry, Grid, GridViewMut, Pattern, Pose, Rig, pattern_capacity};
use criterion::measurement::WallTime;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

const CAP: usize = 12_000;

fn pattern(fov: &cpm::FieldOfView, cs: f32) -> Box<Pattern<CAP>> {
    let mut p = Box::new(Pattern::empty());
    p.build(fov, cs, 1).expect("pattern fits");
    p
}

fn cm(cs: f32) -> String {
    format!("{}cm", (cs * 100.0).round())
}

/// An unknown map of `side × side` cells (probability 0.5), for a view.
fn unknown(side: usize) -> Vec<f32> {
    vec![0.5; side * side]
}

/// The floor: multiply and clamp every cell of a dense array (a Bayes
/// update in odds form, without any geometry). `q` alternates so that the
/// values stay inside the clamp. The loop vectorises.
fn floor_cells(cells: &mut [f32], q: f32, clamp: Clamp) {
    let (lo, hi) = (clamp.lower(), clamp.upper());
    for x in cells {
        *x = (*x * q).max(lo).min(hi);
    }
}

/// A second floor: Eq. 5 in probability form (`p·q / (p·q + (1 − p)(1 −
/// q))`, the division cpm's cells pay) and the clamp on every cell of a
/// dense array, without any geometry. Also vectorises.
fn floor_eq5_cells(cells: &mut [f32], q: f32, clamp: Clamp) {
    let (lo, hi) = (clamp.lower(), clamp.upper());
    for x in cells {
        let pq = *x * q;
        *x = (pq / (pq + (1.0 - *x) * (1.0 - q))).max(lo).min(hi);
    }
}

/// The floor cases on `n` cells, named `{name}_floor` and
/// `{name}_floor_eq5`.
fn bench_floor(g: &mut criterion::BenchmarkGroup<'_, WallTime>, name: &str, cs: f32, n: usize) {
    bench_one_floor(g, &format!("{name}_floor"), cs, n, [1.25, 0.8], floor_cells);
    bench_one_floor(
        g,
        &format!("{name}_floor_eq5"),
        cs,
        n,
        [0.6, 0.4],
        floor_eq5_cells,
    );
}

fn bench_one_floor(
    g: &mut criterion::BenchmarkGroup<'_, WallTime>,
    name: &str,
    cs: f32,
    n: usize,
    qs: [f32; 2],
    f: impl Fn(&mut [f32], f32, Clamp),
) {
    let mut cells = vec![0.5f32; n];
    let mut flip = 0;
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function(BenchmarkId::new(name, cm(cs)), |b| {
        b.iter(|| {
            flip ^= 1;
            f(black_box(&mut cells), black_box(qs[flip]), Clamp::PAPER)
        })
    });
}

fn build(c: &mut Criterion) {
    let mut g = c.benchmark_group("pattern_build");
    for (name, fov, _) in SENSORS {
        for cs in CELL_SIZES {
            let mut p: Box<Pattern<CAP>> = Box::new(Pattern::empty());
            g.throughput(Throughput::Elements(pattern_capacity(&fov, cs, 1) as u64));
            g.bench_function(BenchmarkId::new(format!("{name}_cpm"), cm(cs)), |b| {
                b.iter(|| p.build(black_box(&fov), black_box(cs), 1))
            });
        }
    }
    g.finish();
}

fn reading(c: &mut Criterion) {
    let mut g = c.benchmark_group("reading");
    // The exact-area baseline takes milliseconds per laser reading at 2 cm.
    g.sample_size(20);
    for (name, fov, echo) in SENSORS {
        for cs in CELL_SIZES {
            let p = pattern(&fov, cs);
            let mut map: Box<Grid<SIDE, SIDE>> =
                Box::new(Grid::new(Geometry::new(cs, 0.0, 0.0).unwrap()));
            let mut rays = RayGrid::new(SIDE, SIDE, cs, (0.0, 0.0));
            let mut exact = ExactGrid::new(SIDE, SIDE, cs, (0.0, 0.0));
            for deg in HEADINGS {
                let pose = sensor_pose(name, cs, deg);
                for (kind, r) in readings(&fov, echo) {
                    let param = format!("{}_{deg}deg", cm(cs));
                    let u = map.update(&*p, pose, r).unwrap();
                    assert_eq!(u.off_map, 0, "{name} {cs} {deg}: the cone leaves the map");
                    g.throughput(Throughput::Elements(u.updated as u64));
                    g.bench_function(
                        BenchmarkId::new(format!("{name}_{kind}_cpm"), &param),
                        |b| b.iter(|| map.update(&*p, black_box(pose), black_box(r))),
                    );
                    let touched = rays.insert(&fov, pose, r);
                    g.throughput(Throughput::Elements(touched as u64));
                    g.bench_function(
                        BenchmarkId::new(format!("{name}_{kind}_raycast"), &param),
                        |b| b.iter(|| rays.insert(&fov, black_box(pose), black_box(r))),
                    );
                    let touched = exact.insert(&fov, pose, r);
                    g.throughput(Throughput::Elements(touched as u64));
                    g.bench_function(
                        BenchmarkId::new(format!("{name}_{kind}_nopattern"), &param),
                        |b| b.iter(|| exact.insert(&fov, black_box(pose), black_box(r))),
                    );
                }
            }
        }
    }
    g.finish();
}

fn rig_cycle(c: &mut Criterion) {
    let mut g = c.benchmark_group("rig_cycle");
    g.sample_size(40);
    for cs in CELL_SIZES {
        let p = pattern(&SONAR, cs);
        let rig = Rig::rc_tank(&*p);
        let mut map: Box<Grid<SIDE, SIDE>> =
            Box::new(Grid::new(Geometry::new(cs, 0.0, 0.0).unwrap()));
        let robot = robot_pose(cs);
        let readings = RIG_READINGS;
        let touched = map.update_rig(&rig, robot, &readings).unwrap().updated;
        g.throughput(Throughput::Elements(touched as u64));
        g.bench_function(BenchmarkId::new("rc_tank_8_sonars_cpm", cm(cs)), |b| {
            b.iter(|| map.update_rig(&rig, black_box(robot), black_box(&readings)))
        });
        bench_floor(&mut g, "rc_tank_8_sonars", cs, touched);
        // The baselines take the same sensor poses (one compose per sensor,
        // as the rig does).
        let cycle = |robot: Pose, f: &mut dyn FnMut(Pose, f32) -> usize| {
            rig_sensors(robot)
                .iter()
                .zip(&readings)
                .map(|(&s, &r)| f(s, r))
                .sum::<usize>()
        };
        let mut rays = RayGrid::new(SIDE, SIDE, cs, (0.0, 0.0));
        let touched = cycle(robot, &mut |s, r| rays.insert(&SONAR, s, r));
        g.throughput(Throughput::Elements(touched as u64));
        g.bench_function(BenchmarkId::new("rc_tank_8_sonars_raycast", cm(cs)), |b| {
            b.iter(|| cycle(black_box(robot), &mut |s, r| rays.insert(&SONAR, s, r)))
        });
        let mut exact = ExactGrid::new(SIDE, SIDE, cs, (0.0, 0.0));
        let touched = cycle(robot, &mut |s, r| exact.insert(&SONAR, s, r));
        g.throughput(Throughput::Elements(touched as u64));
        g.bench_function(
            BenchmarkId::new("rc_tank_8_sonars_nopattern", cm(cs)),
            |b| b.iter(|| cycle(black_box(robot), &mut |s, r| exact.insert(&SONAR, s, r))),
        );
    }
    moving(&mut g);
    g.finish();
}

/// The moving robot of `rig_cycle`: every iteration the next cycle of the
/// table (a new pose, new readings), for cpm, the ray-casting baseline (the
/// same sensor poses) and the floor.
fn moving(g: &mut criterion::BenchmarkGroup<'_, WallTime>) {
    let cycles = moving_cycles();
    let mounts = moving_mounts();
    for cs in MOVING_CELL_SIZES {
        let side = (MOVING_MAP / cs).round() as usize;
        let geometry = Geometry::new(cs, 0.0, 0.0).unwrap();
        let p = pattern(&SONAR, cs);
        let mut rig: Rig<'_, 8> = Rig::new();
        for m in mounts {
            rig.add(m, &*p).unwrap();
        }
        let mut cells = unknown(side);
        let mut map =
            GridViewMut::from_slice(&mut cells, side, side, geometry, Clamp::PAPER).unwrap();
        // One pass over the table: the mean touched per cycle (the count
        // does not depend on the map's contents), and no cone off the map.
        let (mut touched, mut off_map) = (0, 0);
        for (robot, r) in &cycles {
            let u = map.update_rig(&rig, *robot, r).unwrap();
            touched += u.updated;
            off_map += u.off_map;
        }
        assert_eq!(off_map, 0, "moving robot {cs}: a cone leaves the map");
        let per_cycle = (touched as f64 / MOVING_CYCLES as f64).round() as usize;
        eprintln!(
            "rig_cycle/moving_8_sonars {}: cpm touches {per_cycle} cells per cycle ({touched} in {MOVING_CYCLES})",
            cm(cs)
        );
        g.throughput(Throughput::Elements(per_cycle as u64));
        let mut k = 0usize;
        g.bench_function(BenchmarkId::new("moving_8_sonars_cpm", cm(cs)), |b| {
            b.iter(|| {
                let (robot, r) = &cycles[k % MOVING_CYCLES];
                k = k.wrapping_add(1);
                map.update_rig(&rig, black_box(*robot), black_box(&r[..]))
            })
        });
        // The same cycles, but only the first MOVING_REPEAT of them, over
        // and over: the cost of the branches a new pose makes unpredictable.
        let touched: usize = cycles[..MOVING_REPEAT]
            .iter()
            .map(|(robot, r)| map.update_rig(&rig, *robot, r).unwrap().updated)
            .sum();
        g.throughput(Throughput::Elements(
            (touched as f64 / MOVING_REPEAT as f64).round() as u64,
        ));
        let mut k = 0usize;
        g.bench_function(
            BenchmarkId::new(format!("moving_8_sonars_repeat{MOVING_REPEAT}_cpm"), cm(cs)),
            |b| {
                b.iter(|| {
                    let (robot, r) = &cycles[k % MOVING_REPEAT];
                    k = k.wrapping_add(1);
                    map.update_rig(&rig, black_box(*robot), black_box(&r[..]))
                })
            },
        );
        bench_floor(g, "moving_8_sonars", cs, per_cycle);
        let mut rays = RayGrid::new(side, side, cs, (0.0, 0.0));
        let cycle = |rays: &mut RayGrid, (robot, r): &(Pose, [f32; 8])| {
            sensors_at(*robot, &mounts)
                .iter()
                .zip(r)
                .map(|(&s, &r)| rays.insert(&SONAR, s, r))
                .sum::<usize>()
        };
        let touched: usize = cycles.iter().map(|c| cycle(&mut rays, c)).sum();
        let per_cycle = (touched as f64 / MOVING_CYCLES as f64).round() as usize;
        g.throughput(Throughput::Elements(per_cycle as u64));
        let mut k = 0usize;
        g.bench_function(BenchmarkId::new("moving_8_sonars_raycast", cm(cs)), |b| {
            b.iter(|| {
                let c = &cycles[k % MOVING_CYCLES];
                k = k.wrapping_add(1);
                cycle(&mut rays, black_box(c))
            })
        });
        let touched: usize = cycles[..MOVING_REPEAT]
            .iter()
            .map(|c| cycle(&mut rays, c))
            .sum();
        g.throughput(Throughput::Elements(
            (touched as f64 / MOVING_REPEAT as f64).round() as u64,
        ));
        let mut k = 0usize;
        g.bench_function(
            BenchmarkId::new(
                format!("moving_8_sonars_repeat{MOVING_REPEAT}_raycast"),
                cm(cs),
            ),
            |b| {
                b.iter(|| {
                    let c = &cycles[k % MOVING_REPEAT];
                    k = k.wrapping_add(1);
                    cycle(&mut rays, black_box(c))
                })
            },
        );
    }
}

/// A laser-like beam (1°, 10 m) at the headings where a run-based scan and
/// a Bresenham ray differ most, echo and no echo: time per touched cell.
fn thin_beam(c: &mut Criterion) {
    let mut g = c.benchmark_group("thin_beam");
    for cs in MOVING_CELL_SIZES {
        let p = pattern(&LASER, cs);
        let mut map: Box<Grid<SIDE, SIDE>> =
            Box::new(Grid::new(Geometry::new(cs, 0.0, 0.0).unwrap()));
        let mut rays = RayGrid::new(SIDE, SIDE, cs, (0.0, 0.0));
        for deg in THIN_HEADINGS {
            let pose = sensor_pose("laser", cs, deg);
            for (kind, r) in readings(&LASER, 7.5) {
                let param = format!("{}_{deg}deg", cm(cs));
                let u = map.update(&*p, pose, r).unwrap();
                assert_eq!(
                    u.off_map, 0,
                    "thin beam {cs} {deg}: the cone leaves the map"
                );
                g.throughput(Throughput::Elements(u.updated as u64));
                g.bench_function(
                    BenchmarkId::new(format!("laser_1deg_{kind}_cpm"), &param),
                    |b| b.iter(|| map.update(&*p, black_box(pose), black_box(r))),
                );
                let touched = rays.insert(&LASER, pose, r);
                g.throughput(Throughput::Elements(touched as u64));
                g.bench_function(
                    BenchmarkId::new(format!("laser_1deg_{kind}_raycast"), &param),
                    |b| b.iter(|| rays.insert(&LASER, black_box(pose), black_box(r))),
                );
            }
        }
    }
    g.finish();
}

/// 50 scans of the ACES log per iteration: cpm's `update_scan` (1° cones)
/// against one ray per beam.
fn laser_log(c: &mut Criterion) {
    let Some(log) = laserlog::load(LOG_CS) else {
        println!("SKIPPED: real-laser bench (no ../shared/data/carmen)");
        return;
    };
    let mut g = c.benchmark_group("laser_log");
    g.sample_size(10);
    const N: usize = pattern_capacity(&LOG_FOV, LOG_CS, 1);
    let p: Box<Pattern<N>> = Box::new(Pattern::new(&log.fov, LOG_CS, 1).unwrap());
    let mut cells = log.cells();
    let mut map = log.view(&mut cells);
    let replay = |map: &mut GridViewMut<'_>| {
        let (mut touched, mut off_map) = (0, 0);
        for s in &log.scans {
            let u = map
                .update_scan(&*p, s.pose, s.start, s.increment, &s.measurements)
                .unwrap();
            touched += u.updated;
            off_map += u.off_map;
        }
        (touched, off_map)
    };
    let (touched, off_map) = replay(&mut map);
    assert_eq!(off_map, 0, "real laser: a cone leaves the map");
    let beams: usize = log
        .scans
        .iter()
        .map(|s| s.ranges.iter().flatten().count())
        .sum();
    eprintln!(
        "laser_log: {} scans, {beams} beams used, {} x {} map at {}; cpm touches {touched} cells",
        log.scans.len(),
        log.width,
        log.height,
        cm(LOG_CS)
    );
    let param = format!("{}_{}scans", cm(LOG_CS), log.scans.len());
    g.throughput(Throughput::Elements(touched as u64));
    g.bench_function(BenchmarkId::new("aces_cpm", &param), |b| {
        b.iter(|| replay(black_box(&mut map)))
    });
    let mut rays = RayGrid::new(log.width, log.height, LOG_CS, log.origin);
    let cast = |rays: &mut RayGrid| {
        log.scans
            .iter()
            .map(|s| rays.insert_scan(&log.fov, s.pose, s.start, s.increment, &s.ranges))
            .sum::<usize>()
    };
    let touched = cast(&mut rays);
    eprintln!("laser_log: one ray per beam touches {touched} cells");
    g.throughput(Throughput::Elements(touched as u64));
    g.bench_function(BenchmarkId::new("aces_raycast", &param), |b| {
        b.iter(|| cast(black_box(&mut rays)))
    });
    g.finish();
}

/// An 81.8 m cone that runs off a 40 m map, against the same cone stopped
/// by an echo before the edge. Throughput is the touched cells on the map.
fn off_map(c: &mut Criterion) {
    let mut g = c.benchmark_group("off_map");
    let side = (FAR_MAP / FAR_CS).round() as usize;
    let geometry = Geometry::new(FAR_CS, 0.0, 0.0).unwrap();
    const N: usize = pattern_capacity(&FAR_LASER, FAR_CS, 1);
    let p: Box<Pattern<N>> = Box::new(Pattern::new(&FAR_LASER, FAR_CS, 1).unwrap());
    let mut cells = unknown(side);
    let mut map = GridViewMut::from_slice(&mut cells, side, side, geometry, Clamp::PAPER).unwrap();
    let mut rays = RayGrid::new(side, side, FAR_CS, (0.0, 0.0));
    let pose = FAR_SENSOR;
    for (kind, r) in [
        ("no_echo_off_map", FAR_LASER.max_range()),
        ("echo_on_map", FAR_ECHO),
    ] {
        let u = map.update(&*p, pose, r).unwrap();
        eprintln!(
            "off_map/laser_81.8m_{kind}: cpm touches {} cells, {} off the map",
            u.updated, u.off_map
        );
        g.throughput(Throughput::Elements(u.updated as u64));
        g.bench_function(
            BenchmarkId::new(format!("laser_81.8m_{kind}_cpm"), cm(FAR_CS)),
            |b| b.iter(|| map.update(&*p, black_box(pose), black_box(r))),
        );
        let touched = rays.insert(&FAR_LASER, pose, r);
        g.throughput(Throughput::Elements(touched as u64));
        g.bench_function(
            BenchmarkId::new(format!("laser_81.8m_{kind}_raycast"), cm(FAR_CS)),
            |b| b.iter(|| rays.insert(&FAR_LASER, black_box(pose), black_box(r))),
        );
    }
    g.finish();
}

fn filled<const W: usize, const H: usize>() -> Box<Grid<W, H>> {
    let mut map: Box<Grid<W, H>> = Box::new(Grid::new(Geometry::new(0.1, 0.0, 0.0).unwrap()));
    let p = pattern(&SONAR, 0.1);
    for k in 0..200 {
        let t = k as f32 * 0.37;
        let pose = Pose::new(
            (0.5 + 0.45 * t.sin()) * W as f32 * 0.1,
            (0.5 + 0.45 * (1.3 * t).cos()) * H as f32 * 0.1,
            t,
        );
        let _ = map.update(&*p, pose, 1.0 + (k % 7) as f32 * 0.15);
    }
    map
}

/// Baseline merges on plain slices of the same maps: log-odds add and clamp
/// without NaN handling (what a ray-casting log-odds grid does, on the
/// maps' log-odds computed once), and Eq. 6 in the paper's odds form
/// without the crate's NaN and identity handling.
fn add_clamped(a: &mut [f32], b: &[f32], clamp: Clamp) {
    let logit = |p: f32| (p / (1.0 - p)).ln();
    let (lo, hi) = (logit(clamp.lower()), logit(clamp.upper()));
    for (x, &y) in a.iter_mut().zip(b) {
        let s = *x + y;
        let s = if s > lo { s } else { lo };
        *x = if s < hi { s } else { hi };
    }
}

fn eq6_probability(a: &mut [f32], b: &[f32], clamp: Clamp) {
    let (lo, hi) = (clamp.lower(), clamp.upper());
    for (x, &y) in a.iter_mut().zip(b) {
        let odds = *x / (1.0 - *x) * (y / (1.0 - y));
        let p = 1.0 - 1.0 / (1.0 + odds);
        *x = p.max(lo).min(hi);
    }
}

fn merge(c: &mut Criterion) {
    let mut g = c.benchmark_group("merge");
    let clamp = Clamp::PAPER;
    let a = filled::<128, 128>();
    let b128 = filled::<128, 128>();
    let big = filled::<512, 512>();
    let b512 = filled::<512, 512>();
    let logit = |m: &[f32]| {
        m.iter()
            .map(|&p| (p / (1.0 - p)).ln())
            .collect::<Vec<f32>>()
    };
    for (name, x, y) in [
        ("full_128x128", a.cells(), b128.cells()),
        ("full_512x512", big.cells(), b512.cells()),
    ] {
        g.throughput(Throughput::Elements(x.len() as u64));
        let side = if x.len() == 128 * 128 { 128 } else { 512 };
        if side == 128 {
            let mut m = a.clone();
            g.bench_function(BenchmarkId::new(name, "cpm"), |b| {
                b.iter(|| m.merge(black_box(&*b128)))
            });
        } else {
            let mut m = big.clone();
            g.bench_function(BenchmarkId::new(name, "cpm"), |b| {
                b.iter(|| m.merge(black_box(&*b512)))
            });
        }
        let (mut xs, ys) = (logit(x), logit(y));
        g.bench_function(BenchmarkId::new(name, "logodds_add"), |b| {
            b.iter(|| add_clamped(&mut xs, black_box(&ys), clamp))
        });
        let (mut px, py) = (x.to_vec(), y.to_vec());
        g.bench_function(BenchmarkId::new(name, "prob_eq6"), |b| {
            b.iter(|| eq6_probability(&mut px, black_box(&py), clamp))
        });
    }
    g.throughput(Throughput::Elements(128 * 128));
    let mut m = big.clone();
    g.bench_function(BenchmarkId::new("window_128_into_512", "cpm"), |b| {
        b.iter(|| m.merge_window(black_box(&*b128), 200, 100))
    });
    let mut xs = logit(big.cells());
    let ws = logit(b128.cells());
    g.bench_function(
        BenchmarkId::new("window_128_into_512", "logodds_add"),
        |b| {
            b.iter(|| {
                for (wy, src) in ws.chunks_exact(128).enumerate() {
                    let start = (100 + wy) * 512 + 200;
                    add_clamped(&mut xs[start..start + 128], black_box(src), clamp);
                }
            })
        },
    );
    g.finish();
}

criterion_group!(
    benches, build, reading, rig_cycle, thin_beam, laser_log, off_map, merge
);
criterion_main!(benches);
