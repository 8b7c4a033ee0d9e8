//! Criterion benchmarks of the core: building a pattern, one reading, one
//! 8-sonar rig cycle, merging maps.
//!
//! ```text
//! cargo bench --bench update
//! ```
//!
//! Each reading benchmark reports `updated` cells through criterion's
//! throughput, so "elements/s" is touched cells per second.

use core::f32::consts::PI;
use core::hint::black_box;
use cpm::{FieldOfView, Geometry, Grid, Pattern, Pose, Rig, pattern_capacity};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};

const SONAR: FieldOfView = FieldOfView::POLAROID_6500;
const LASER: FieldOfView = match FieldOfView::new(10.0, PI / 180.0, 0.05) {
    Ok(f) => f,
    Err(_) => panic!("laser"),
};
const CAP: usize = 12_000;

fn pattern(fov: &FieldOfView, cs: f32) -> Box<Pattern<CAP>> {
    let mut p = Box::new(Pattern::empty());
    p.build(fov, cs, 1).expect("pattern fits");
    p
}

fn build(c: &mut Criterion) {
    let mut g = c.benchmark_group("pattern_build");
    for (name, fov) in [("sonar", SONAR), ("laser", LASER)] {
        for cs in [0.1f32, 0.05, 0.02] {
            let mut p: Box<Pattern<CAP>> = Box::new(Pattern::empty());
            g.throughput(Throughput::Elements(pattern_capacity(&fov, cs, 1) as u64));
            g.bench_function(BenchmarkId::new(name, format!("{}cm", cs * 100.0)), |b| {
                b.iter(|| p.build(black_box(&fov), black_box(cs), 1))
            });
        }
    }
    g.finish();
}

fn reading(c: &mut Criterion) {
    let mut g = c.benchmark_group("reading");
    for (name, fov, s) in [("sonar", SONAR, 1.5f32), ("laser", LASER, 7.5)] {
        for cs in [0.1f32, 0.05, 0.02] {
            let p = pattern(&fov, cs);
            // A 512 × 512 map: 51 m at 10 cm, 10 m at 2 cm. The sonar sits in
            // the middle; the laser near a corner, so that its 10 m beam stays
            // on the map at every heading and cell size.
            let mut map: Box<Grid<512, 512>> =
                Box::new(Grid::new(Geometry::new(cs, 0.0, 0.0).unwrap()));
            let at = if name == "sonar" { 256.0 * cs } else { 0.12 };
            for deg in [0.0f32, 30.0, 45.0, 90.0] {
                let pose = Pose::new(at + 0.013, at + 0.007, deg.to_radians());
                for (kind, r) in [("echo", s), ("no_echo", fov.max_range())] {
                    let u = map.update(&p, pose, r).unwrap();
                    assert_eq!(u.off_map, 0, "{name} {cs} {deg}: the cone leaves the map");
                    let touched = u.updated;
                    g.throughput(Throughput::Elements(touched as u64));
                    let id = BenchmarkId::new(
                        format!("{name}_{kind}"),
                        format!("{}cm_{deg}deg", cs * 100.0),
                    );
                    g.bench_function(id, |b| {
                        b.iter(|| map.update(&p, black_box(pose), black_box(r)))
                    });
                }
            }
        }
    }
    g.finish();
}

fn rig_cycle(c: &mut Criterion) {
    let mut g = c.benchmark_group("rig_cycle");
    for cs in [0.1f32, 0.05, 0.02] {
        let p = pattern(&SONAR, cs);
        let rig = Rig::rc_tank(&*p);
        let mut map: Box<Grid<512, 512>> =
            Box::new(Grid::new(Geometry::new(cs, 0.0, 0.0).unwrap()));
        let mid = 256.0 * cs;
        let robot = Pose::new(mid + 0.013, mid + 0.007, 0.4);
        let readings = [1.2, 1.6, 2.0, 0.9, 1.4, 0.7, 2.0, 1.1];
        let touched = rig.update(&mut *map, robot, &readings).unwrap().updated;
        g.throughput(Throughput::Elements(touched as u64));
        g.bench_function(
            BenchmarkId::new("rc_tank_8_sonars", format!("{}cm", cs * 100.0)),
            |b| b.iter(|| rig.update(&mut *map, black_box(robot), black_box(&readings))),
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
        let _ = map.update(&p, pose, 1.0 + (k % 7) as f32 * 0.15);
    }
    map
}

fn merge(c: &mut Criterion) {
    let mut g = c.benchmark_group("merge");
    let mut a = filled::<128, 128>();
    let b128 = filled::<128, 128>();
    g.throughput(Throughput::Elements(128 * 128));
    g.bench_function("full_128x128", |b| b.iter(|| a.merge(black_box(&*b128))));
    let mut big = filled::<512, 512>();
    let b512 = filled::<512, 512>();
    g.throughput(Throughput::Elements(512 * 512));
    g.bench_function("full_512x512", |b| b.iter(|| big.merge(black_box(&*b512))));
    g.throughput(Throughput::Elements(128 * 128));
    g.bench_function("window_128_into_512", |b| {
        b.iter(|| big.merge_window(black_box(&*b128), 200, 100))
    });
    g.finish();
}

criterion_group!(benches, build, reading, rig_cycle, merge);
criterion_main!(benches);
