//! Fixed workloads for instruction counting (not a criterion benchmark):
//! `CYCLES` cycles of one case, applied by one implementation: `cpm` (this
//! crate), `raycast` or `nopattern` (the baselines of `benches/update.rs`),
//! on the poses and readings of `baselines/workload.rs`.
//!
//! ```text
//! scripts/icount                              # every case, cpm and raycast (and nopattern where it runs)
//! cargo bench --bench icount -- list          # the cases: name, default cycles, implementations
//! cargo bench --bench icount -- moving10 raycast 1024
//! cargo bench --bench icount -- raycast 1000  # the old form: case rig_cycles
//! ```
//!
//! Cases (a cycle is one `update_rig`, one reading or one scan):
//!
//! | case | a cycle |
//! |---|---|
//! | `rig_cycles` | the RC-tank rig on the curve of `examples/rig_cycles.rs`, 10 cm, 128 × 128 |
//! | `rolling10` | `rig_cycles` on a 128 × 128 `RollingGrid` that recentres on the robot before every cycle (recentre included) |
//! | `rig10`, `rig5` | the RC-tank rig at the fixed pose of the criterion `rig_cycle` group, 512 × 512 |
//! | `moving10`, `moving5` | the moving robot of `rig_cycle` (cycle `k` of the 1024-cycle table) |
//! | `beam10_0` … `beam5_90` | one no-echo reading of the 1°, 10 m beam at 10 or 5 cm, heading 0, 15, 30, 37.5, 45, 60 or 90° |
//! | `offmap` | the 81.8 m beam 5 m from the edge of a 40 m map, pointing out, no echo (`off_map` group) |
//! | `onmap` | the same beam with an echo 0.5 m before the edge |
//! | `laser5` | scan `k mod 50` of the real-laser case (`laser_log` group), 5 cm; needs `../shared/data/carmen` |
//!
//! Prints the cycles and the cells touched, so that the script can derive
//! instructions per cycle and per touched cell from two runs.

#[allow(dead_code, reason = "shared with the criterion bench")]
mod baselines;

use baselines::laserlog::{self, LOG_CS, LOG_FOV};
use baselines::nopattern::ExactGrid;
use baselines::raycast::RayGrid;
use baselines::workload::{
    FAR_CS, FAR_ECHO, FAR_LASER, FAR_MAP, FAR_SENSOR, LASER, MOVING_CYCLES, MOVING_MAP,
    RIG_READINGS, SIDE, SONAR, THIN_HEADINGS, icount_cycle, moving_cycles, moving_mounts,
    rig_sensors, robot_pose, sensor_pose, sensors_at,
};
use cpm::{
    Clamp, FieldOfView, Geometry, GridViewMut, Pattern, Pose, Rig, RollingGrid, pattern_capacity,
};

/// Largest pattern of the cases (the 81.8 m beam at 10 cm, the 30 m beam at
/// 5 cm, the sonar at 5 cm, the 10 m beam at 5 cm).
const CAP: usize = max(
    max(
        pattern_capacity(&FAR_LASER, FAR_CS, 1),
        pattern_capacity(&LOG_FOV, LOG_CS, 1),
    ),
    max(
        pattern_capacity(&SONAR, 0.05, 1),
        pattern_capacity(&LASER, 0.05, 1),
    ),
);

const fn max(a: usize, b: usize) -> usize {
    if a > b { a } else { b }
}

/// A case: its name, default cycles, the implementations that run it.
struct Case {
    name: String,
    cycles: usize,
    impls: &'static [&'static str],
}

const ALL: &[&str] = &["cpm", "raycast", "nopattern"];
const TWO: &[&str] = &["cpm", "raycast"];

fn cases() -> Vec<Case> {
    let case = |name: &str, cycles, impls| Case {
        name: name.to_string(),
        cycles,
        impls,
    };
    let mut v = vec![
        case("rig_cycles", 1000, ALL),
        case("rolling10", 1000, &["cpm"]),
        case("rig10", 1000, TWO),
        case("rig5", 1000, TWO),
        case("moving10", MOVING_CYCLES, TWO),
        case("moving5", MOVING_CYCLES, TWO),
    ];
    for cm in [10, 5] {
        for deg in THIN_HEADINGS {
            v.push(case(&format!("beam{cm}_{deg}"), 1000, TWO));
        }
    }
    v.push(case("offmap", 200, TWO));
    v.push(case("onmap", 1000, TWO));
    v.push(case("laser5", laserlog::LOG_SCANS, TWO));
    v
}

/// An unknown `side × side` map (probability 0.5).
struct Map {
    cells: Vec<f32>,
    side: usize,
    geometry: Geometry,
}

impl Map {
    fn new(side: usize, cs: f32) -> Self {
        Map {
            cells: vec![0.5; side * side],
            side,
            geometry: Geometry::new(cs, 0.0, 0.0).unwrap(),
        }
    }

    fn view(&mut self) -> GridViewMut<'_> {
        GridViewMut::from_slice(
            &mut self.cells,
            self.side,
            self.side,
            self.geometry,
            Clamp::PAPER,
        )
        .unwrap()
    }
}

fn pattern(fov: &FieldOfView, cs: f32) -> Box<Pattern<CAP>> {
    let mut p = Box::new(Pattern::empty());
    p.build(fov, cs, 1).unwrap();
    p
}

/// A rig case: `cycle(k)` gives the robot pose and readings; `mounts` the
/// sensors' mounting poses, `sensors(robot)` their world poses for the
/// baselines.
fn rig(
    which: &str,
    cs: f32,
    side: usize,
    mounts: [Pose; 8],
    sensors: impl Fn(Pose) -> [Pose; 8],
    cycles: usize,
    cycle: impl Fn(usize) -> (Pose, [f32; 8]),
) -> usize {
    let mut touched = 0;
    match which {
        "cpm" => {
            let p = pattern(&SONAR, cs);
            let mut rig: Rig<'_, 8> = Rig::new();
            for m in mounts {
                rig.add(m, &*p).unwrap();
            }
            let mut map = Map::new(side, cs);
            let mut view = map.view();
            for k in 0..cycles {
                let (robot, readings) = cycle(k);
                touched += view.update_rig(&rig, robot, &readings).unwrap().updated;
            }
        }
        "raycast" => {
            let mut map = RayGrid::new(side, side, cs, (0.0, 0.0));
            for k in 0..cycles {
                let (robot, readings) = cycle(k);
                for (s, r) in sensors(robot).into_iter().zip(readings) {
                    touched += map.insert(&SONAR, s, r);
                }
            }
        }
        "nopattern" => {
            let mut map = ExactGrid::new(side, side, cs, (0.0, 0.0));
            for k in 0..cycles {
                let (robot, readings) = cycle(k);
                for (s, r) in sensors(robot).into_iter().zip(readings) {
                    touched += map.insert(&SONAR, s, r);
                }
            }
        }
        _ => unreachable!(),
    }
    touched
}

/// The `rig_cycles` workload on a rolling map that follows the robot:
/// recentre (handing what leaves to a counter), then the rig cycle.
fn rolling(cycles: usize) -> usize {
    let p = pattern(&SONAR, 0.1);
    let rig: Rig<'_, 8> = Rig::rc_tank(&*p);
    let mut map: Box<RollingGrid<128, 128>> =
        Box::new(RollingGrid::new(Geometry::new(0.1, 0.0, 0.0).unwrap()));
    let mut touched = 0;
    let mut left = 0usize;
    for k in 0..cycles {
        let (robot, readings) = icount_cycle(k);
        map.recenter(robot.x, robot.y, |_, _, _| left += 1).unwrap();
        touched += map.update_rig(&rig, robot, &readings).unwrap().updated;
    }
    std::hint::black_box(left);
    touched
}

/// A single-reading case: the same reading `cycles` times.
fn reading(
    which: &str,
    fov: &FieldOfView,
    cs: f32,
    side: usize,
    pose: Pose,
    r: f32,
    cycles: usize,
) -> usize {
    let mut touched = 0;
    match which {
        "cpm" => {
            let p = pattern(fov, cs);
            let mut map = Map::new(side, cs);
            let mut view = map.view();
            for _ in 0..cycles {
                touched += view.update(&*p, pose, r).unwrap().updated;
            }
        }
        "raycast" => {
            let mut map = RayGrid::new(side, side, cs, (0.0, 0.0));
            for _ in 0..cycles {
                touched += map.insert(fov, pose, r);
            }
        }
        _ => unreachable!(),
    }
    touched
}

/// The real-laser case: scan `k mod 50` per cycle; `None` without the data.
fn laser(which: &str, cycles: usize) -> Option<usize> {
    let log = laserlog::load(LOG_CS)?;
    let mut touched = 0;
    let scans = log.scans.iter().cycle().take(cycles);
    match which {
        "cpm" => {
            let p = pattern(&log.fov, LOG_CS);
            let mut cells = log.cells();
            let mut view = log.view(&mut cells);
            for s in scans {
                touched += view
                    .update_scan(&*p, s.pose, s.start, s.increment, &s.measurements)
                    .unwrap()
                    .updated;
            }
        }
        "raycast" => {
            let mut map = RayGrid::new(log.width, log.height, LOG_CS, log.origin);
            for s in scans {
                touched += map.insert_scan(&log.fov, s.pose, s.start, s.increment, &s.ranges);
            }
        }
        _ => unreachable!(),
    }
    Some(touched)
}

fn usage() -> ! {
    eprintln!("usage: icount list | icount CASE IMPL [CYCLES] | icount IMPL [CYCLES]");
    std::process::exit(2);
}

fn main() {
    // `cargo bench` passes `--bench`; skip flags.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let cases = cases();
    if args.first().map(String::as_str) == Some("list") {
        for c in &cases {
            println!("{} {} {}", c.name, c.cycles, c.impls.join(","));
        }
        return;
    }
    // The old form, `icount IMPL [CYCLES]`, is the case rig_cycles.
    let (name, which, rest) = match args.first().map(String::as_str) {
        Some(i) if ALL.contains(&i) => ("rig_cycles", i, &args[1..]),
        Some(c) => match args.get(1) {
            Some(i) => (c, i.as_str(), &args[2..]),
            None => usage(),
        },
        None => ("rig_cycles", "cpm", &args[..]),
    };
    let Some(case) = cases.iter().find(|c| c.name == name) else {
        eprintln!("icount: unknown case {name}; `icount list` shows the cases");
        std::process::exit(2);
    };
    if !case.impls.contains(&which) {
        eprintln!(
            "icount: case {name} runs {}, not {which}",
            case.impls.join(", ")
        );
        std::process::exit(2);
    }
    let cycles: usize = rest
        .first()
        .and_then(|a| a.parse().ok())
        .unwrap_or(case.cycles);
    let touched = match name {
        // As before the other cases were added: the baselines compose each
        // sensor's pose with `Pose::compose` (one sincos per sensor).
        "rig_cycles" => rig(
            which,
            0.1,
            128,
            cpm::RC_TANK_MOUNTS,
            rig_sensors,
            cycles,
            icount_cycle,
        ),
        "rolling10" => rolling(cycles),
        "rig10" | "rig5" => {
            let cs = if name == "rig10" { 0.1 } else { 0.05 };
            let robot = robot_pose(cs);
            // As the criterion rc_tank case: `Pose::compose` per sensor.
            rig(
                which,
                cs,
                SIDE,
                cpm::RC_TANK_MOUNTS,
                rig_sensors,
                cycles,
                |_| (robot, RIG_READINGS),
            )
        }
        "moving10" | "moving5" => {
            let cs = if name == "moving10" { 0.1 } else { 0.05 };
            let table = moving_cycles();
            let side = (MOVING_MAP / cs).round() as usize;
            let mounts = moving_mounts();
            let sensors = |r| sensors_at(r, &mounts);
            rig(which, cs, side, mounts, sensors, cycles, |k| {
                table[k % MOVING_CYCLES]
            })
        }
        "offmap" | "onmap" => {
            let r = if name == "offmap" {
                FAR_LASER.max_range()
            } else {
                FAR_ECHO
            };
            let side = (FAR_MAP / FAR_CS).round() as usize;
            reading(which, &FAR_LASER, FAR_CS, side, FAR_SENSOR, r, cycles)
        }
        "laser5" => match laser(which, cycles) {
            Some(t) => t,
            None => {
                println!("SKIPPED: real-laser icount (no ../shared/data/carmen)");
                return;
            }
        },
        beam => {
            // beam{cm}_{deg}
            let (cm, deg) = beam
                .strip_prefix("beam")
                .and_then(|b| b.split_once('_'))
                .unwrap();
            let cs = if cm == "10" { 0.1 } else { 0.05 };
            let deg: f32 = deg.parse().unwrap();
            let pose = sensor_pose("laser", cs, deg);
            reading(which, &LASER, cs, SIDE, pose, LASER.max_range(), cycles)
        }
    };
    println!("{which} {name}: {cycles} cycles, {touched} cells touched");
}
