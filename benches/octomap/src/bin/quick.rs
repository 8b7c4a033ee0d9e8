//! The OctoMap comparison's quick mode: cpm, the ray-casting baseline and
//! OctoMap's `insertPointCloud` on the same rig cycles, at 10 and 5 cm, timed
//! in one process, with the ratios. Two workloads: the moving robot of cpm's
//! `rig_cycle` group (1024 cycles, a new pose and new readings each, 8
//! sonars in a 10 m square map) and the RC-tank rig at its fixed pose (the
//! same cycle 1024 times). OctoMap inserts exactly the fans of rays that the
//! `raycast` baseline casts (end points at z = 0, `maxrange` = the sonar's
//! range, eager inner-node update).
//!
//! Each implementation keeps one map for the whole run. After one untimed
//! pass (OctoMap allocates its nodes there), `ROUNDS` timed passes of the
//! 1024 cycles alternate between the three; the figure is the median pass
//! divided by 1024, with the fastest and slowest pass beside it.
//!
//! ```text
//! apt-get install -y liboctomap-dev
//! cargo run --release --manifest-path benches/octomap/Cargo.toml --bin quick
//! cargo run --release --manifest-path benches/octomap/Cargo.toml --bin quick -- 51   # rounds (default 31)
//! ```

use core::hint::black_box;
use std::time::Instant;

use cpm::{Clamp, Geometry, GridViewMut, Pattern, Pose, RC_TANK_MOUNTS, Rig};
use cpm_octomap_bench::OcTree;
use cpm_octomap_bench::raycast::{RayGrid, fan_points};
use cpm_octomap_bench::workload::{
    MOVING_CYCLES, MOVING_MAP, RIG_READINGS, SIDE, SONAR, moving_cycles, moving_mounts, robot_pose,
    sensors_at,
};

const CAP: usize = 12_000;
const DEFAULT_ROUNDS: usize = 31;

/// One sensor's reading as OctoMap takes it: the fan's end points and the origin.
type Scan = (Vec<(f32, f32)>, (f32, f32));

/// Median, fastest and slowest of the passes, in µs per cycle.
fn summary(mut passes: Vec<f64>) -> (f64, f64, f64) {
    passes.sort_by(f64::total_cmp);
    let per = |s: f64| s * 1e6 / MOVING_CYCLES as f64;
    (
        per(passes[passes.len() / 2]),
        per(passes[0]),
        per(passes[passes.len() - 1]),
    )
}

fn time(f: &mut dyn FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

/// Time `rounds` passes of cpm, raycast and OctoMap, interleaved, over
/// `cycles` (robot pose, readings), on a `side × side` map of `cs` cells.
fn compare(
    label: &str,
    cs: f32,
    side: usize,
    mounts: [Pose; 8],
    cycles: &[(Pose, [f32; 8])],
    rounds: usize,
) {
    let mut p: Box<Pattern<CAP>> = Box::new(Pattern::empty());
    p.build(&SONAR, cs, 1).expect("pattern");
    let mut rig: Rig<'_, 8> = Rig::new();
    for m in mounts {
        rig.add(m, &*p).expect("mount");
    }
    let mut cells = vec![0.5f32; side * side];
    let geometry = Geometry::new(cs, 0.0, 0.0).expect("geometry");
    let mut map =
        GridViewMut::from_slice(&mut cells, side, side, geometry, Clamp::PAPER).expect("map");
    let mut rays = RayGrid::new(side, side, cs, (0.0, 0.0));
    let mut tree = OcTree::new(f64::from(cs));
    let maxrange = f64::from(SONAR.max_range());
    let scans: Vec<[Scan; 8]> = cycles
        .iter()
        .map(|(robot, r)| {
            let s = sensors_at(*robot, &mounts);
            core::array::from_fn(|k| (fan_points(&SONAR, s[k], r[k], cs), (s[k].x, s[k].y)))
        })
        .collect();

    // Touched cells per cycle, each by its own count (untimed).
    let (mut t_cpm, mut off_map, mut t_rays, mut t_tree) = (0usize, 0usize, 0usize, 0usize);
    for ((robot, r), fans) in cycles.iter().zip(&scans) {
        let u = map.update_rig(&rig, *robot, r).expect("rig cycle");
        t_cpm += u.updated;
        off_map += u.off_map;
        for (s, &r) in sensors_at(*robot, &mounts).iter().zip(r) {
            t_rays += rays.insert(&SONAR, *s, r);
        }
        for (points, origin) in fans {
            t_tree += tree.touched(points, *origin, maxrange);
            tree.insert(points, *origin, maxrange, false);
        }
    }
    assert_eq!(off_map, 0, "{label}: a cone leaves the map");

    let mut run_cpm = || {
        for (robot, r) in cycles {
            black_box(
                map.update_rig(&rig, black_box(*robot), black_box(&r[..]))
                    .ok(),
            );
        }
    };
    let mut run_rays = || {
        for (robot, r) in cycles {
            for (s, &r) in sensors_at(black_box(*robot), &mounts).iter().zip(r) {
                black_box(rays.insert(&SONAR, *s, r));
            }
        }
    };
    let mut run_tree = || {
        for fans in &scans {
            for (points, origin) in fans {
                tree.insert(black_box(points), *origin, maxrange, false);
            }
        }
    };
    let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds {
        a.push(time(&mut run_cpm));
        b.push(time(&mut run_rays));
        c.push(time(&mut run_tree));
    }
    let n = cycles.len() as f64;
    let row = |name: &str, (med, lo, hi): (f64, f64, f64), touched: usize, cpm: f64| {
        println!(
            "{label:<16} {:>5} {name:<8} {med:>10.2} µs  ({lo:.2}–{hi:.2})  {:>8.1}  {:>7.2}  {:>6.2}×",
            format!("{}cm", (cs * 100.0).round()),
            touched as f64 / n,
            med * 1e3 / (touched as f64 / n),
            med / cpm,
        );
    };
    let cpm = summary(a);
    row("cpm", cpm, t_cpm, cpm.0);
    row("raycast", summary(b), t_rays, cpm.0);
    row("octomap", summary(c), t_tree, cpm.0);
    eprintln!(
        "  ({label}, {}cm: OctoMap tree {} leaves, {} bytes; cpm map {} bytes)",
        (cs * 100.0).round(),
        tree.leafs(),
        tree.memory(),
        4 * side * side
    );
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(DEFAULT_ROUNDS)
        .max(1);
    println!(
        "{rounds} timed passes of {MOVING_CYCLES} rig cycles per implementation, interleaved; median (fastest–slowest) per cycle"
    );
    println!(
        "{:<16} {:>5} {:<8} {:>13}  {:>13}  {:>8}  {:>7}  {:>7}",
        "workload", "cell", "impl", "per cycle", "(range)", "touched", "ns/cell", "vs cpm"
    );
    let moving = moving_cycles();
    for cs in [0.1, 0.05] {
        let side = (MOVING_MAP / cs).round() as usize;
        compare("moving robot", cs, side, moving_mounts(), &moving, rounds);
    }
    for cs in [0.1, 0.05] {
        let fixed = vec![(robot_pose(cs), RIG_READINGS); MOVING_CYCLES];
        compare("rc_tank fixed", cs, SIDE, RC_TANK_MOUNTS, &fixed, rounds);
    }
}
