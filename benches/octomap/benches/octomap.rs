//! OctoMap on the readings of cpm's `reading` and `rig_cycle` benchmark
//! groups: the same sensors, cell sizes, poses and readings, the same fans of
//! rays as the `raycast` baseline, inserted with `insertPointCloud` at z = 0
//! into an `OcTree` whose resolution is the cell size. Function names end in
//! `_octomap` (eager inner-node update, OctoMap's default) or
//! `_octomap_lazy` (`lazy_eval = true`). Throughput is the voxels OctoMap's
//! `computeUpdate` says the insertion updates. Each case is also measured
//! with cpm (`_cpm`, as in `benches/update.rs`), so that the ratio comes from
//! the same run.
//!
//! ```text
//! cargo bench --manifest-path benches/octomap/Cargo.toml --bench octomap -- --warm-up-time 1 --measurement-time 3
//! ```

use core::hint::black_box;
use cpm::{Geometry, Grid, Pattern, Rig};
use cpm_octomap_bench::OcTree;
use cpm_octomap_bench::raycast::fan_points;
use cpm_octomap_bench::workload::{
    CELL_SIZES, HEADINGS, RIG_READINGS, SENSORS, SIDE, SONAR, readings, rig_sensors, robot_pose,
    sensor_pose,
};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

/// One sensor's reading as OctoMap takes it: the fan's end points and the origin.
type Scan = (Vec<(f32, f32)>, (f32, f32));

fn cm(cs: f32) -> String {
    format!("{}cm", (cs * 100.0).round())
}

const CAP: usize = 12_000;

fn pattern(fov: &cpm::FieldOfView, cs: f32) -> Box<Pattern<CAP>> {
    let mut p = Box::new(Pattern::empty());
    p.build(fov, cs, 1).expect("pattern fits");
    p
}

fn map(cs: f32) -> Box<Grid<SIDE, SIDE>> {
    Box::new(Grid::new(Geometry::new(cs, 0.0, 0.0).expect("geometry")))
}

fn reading(c: &mut Criterion) {
    let mut g = c.benchmark_group("reading");
    g.sample_size(20);
    for (name, fov, echo) in SENSORS {
        for cs in CELL_SIZES {
            let p = pattern(&fov, cs);
            let mut grid = map(cs);
            for deg in HEADINGS {
                let pose = sensor_pose(name, cs, deg);
                for (kind, r) in readings(&fov, echo) {
                    let param = format!("{}_{deg}deg", cm(cs));
                    let u = grid.update(&*p, pose, r).expect("update");
                    g.throughput(Throughput::Elements(u.updated as u64));
                    g.bench_function(
                        BenchmarkId::new(format!("{name}_{kind}_cpm"), &param),
                        |b| b.iter(|| grid.update(&*p, black_box(pose), black_box(r))),
                    );
                    let points = fan_points(&fov, pose, r, cs);
                    let origin = (pose.x, pose.y);
                    let maxrange = f64::from(fov.max_range());
                    for (suffix, lazy) in [("octomap", false), ("octomap_lazy", true)] {
                        let mut tree = OcTree::new(f64::from(cs));
                        let touched = tree.touched(&points, origin, maxrange);
                        g.throughput(Throughput::Elements(touched as u64));
                        g.bench_function(
                            BenchmarkId::new(format!("{name}_{kind}_{suffix}"), &param),
                            |b| b.iter(|| tree.insert(black_box(&points), origin, maxrange, lazy)),
                        );
                    }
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
        let robot = robot_pose(cs);
        let p = pattern(&SONAR, cs);
        let rig = Rig::rc_tank(&*p);
        let mut grid = map(cs);
        let touched = grid
            .update_rig(&rig, robot, &RIG_READINGS)
            .expect("rig")
            .updated;
        g.throughput(Throughput::Elements(touched as u64));
        g.bench_function(BenchmarkId::new("rc_tank_8_sonars_cpm", cm(cs)), |b| {
            b.iter(|| grid.update_rig(&rig, black_box(robot), black_box(&RIG_READINGS)))
        });
        let scans: Vec<Scan> = rig_sensors(robot)
            .iter()
            .zip(RIG_READINGS)
            .map(|(s, r)| (fan_points(&SONAR, *s, r, cs), (s.x, s.y)))
            .collect();
        let maxrange = f64::from(SONAR.max_range());
        for (suffix, lazy) in [("octomap", false), ("octomap_lazy", true)] {
            let mut tree = OcTree::new(f64::from(cs));
            let touched: usize = scans
                .iter()
                .map(|(p, o)| tree.touched(p, *o, maxrange))
                .sum();
            g.throughput(Throughput::Elements(touched as u64));
            g.bench_function(
                BenchmarkId::new(format!("rc_tank_8_sonars_{suffix}"), cm(cs)),
                |b| {
                    b.iter(|| {
                        for (p, o) in &scans {
                            tree.insert(black_box(p), *o, maxrange, lazy);
                        }
                    })
                },
            );
            if !lazy {
                eprintln!(
                    "octomap {}: {} leaf voxels, {} bytes after the rig benchmark ({SIDE}x{SIDE} cpm map: {} bytes)",
                    cm(cs),
                    tree.leafs(),
                    tree.memory(),
                    4 * SIDE * SIDE
                );
            }
        }
    }
    g.finish();
}

criterion_group!(benches, reading, rig_cycle);
criterion_main!(benches);
