//! The readings every benchmark (criterion, instruction counts, OctoMap)
//! applies, in one place so that all of them measure the same work.

use core::f32::consts::PI;
use cpm::{FieldOfView, Pose, RC_TANK_MOUNTS};

/// The paper's sonar: r = 2 m, alpha = 20°.
pub const SONAR: FieldOfView = FieldOfView::POLAROID_6500;
/// A laser-like narrow beam: 10 m, 1°, reliable from 5 cm.
pub const LASER: FieldOfView = cpm::field_of_view!(10.0, PI / 180.0, 0.05);
/// Cell sizes, metres.
pub const CELL_SIZES: [f32; 3] = [0.1, 0.05, 0.02];
/// Robot headings of the single-reading benchmarks, degrees.
pub const HEADINGS: [f32; 4] = [0.0, 30.0, 45.0, 90.0];
/// Map side of the reading and rig benchmarks, cells (51 m at 10 cm, 10 m at
/// 2 cm).
pub const SIDE: usize = 512;

/// A sensor of the single-reading benchmarks: name, field of view, echo range.
pub const SENSORS: [(&str, FieldOfView, f32); 2] = [("sonar", SONAR, 1.5), ("laser", LASER, 7.5)];

/// The sensor pose of a single-reading benchmark: the sonar in the middle of
/// the map, the laser near a corner so that the region its 10 m beam covers
/// (the cone dilated by about a cell, behind the sensor too) stays on the map
/// at every heading and cell size. Slightly off the cell lattice.
pub fn sensor_pose(name: &str, cs: f32, deg: f32) -> Pose {
    let at = if name == "sonar" {
        0.5 * SIDE as f32 * cs
    } else {
        0.12 + 2.0 * cs
    };
    Pose::new(at + 0.013, at + 0.007, deg.to_radians())
}

/// The readings of one reading benchmark: echo and no echo.
pub fn readings(fov: &FieldOfView, echo: f32) -> [(&'static str, f32); 2] {
    [("echo", echo), ("no_echo", fov.max_range())]
}

/// The robot pose of the rig benchmark.
pub fn robot_pose(cs: f32) -> Pose {
    let mid = 0.5 * SIDE as f32 * cs;
    Pose::new(mid + 0.013, mid + 0.007, 0.4)
}

/// The 8 sonar readings of the rig benchmark (two without echo).
pub const RIG_READINGS: [f32; 8] = [1.2, 1.6, 2.0, 0.9, 1.4, 0.7, 2.0, 1.1];

/// World poses of the rig's 8 sonars for a robot at `robot`.
pub fn rig_sensors(robot: Pose) -> [Pose; 8] {
    RC_TANK_MOUNTS.map(|m| robot.compose(m))
}

/// Cycle `k` of the instruction-count workload (as `examples/rig_cycles.rs`):
/// the robot pose and the 8 readings, on a 128 × 128 map of 10 cm cells.
pub fn icount_cycle(k: usize) -> (Pose, [f32; 8]) {
    let t = k as f32 * 0.01;
    let robot = Pose::new(
        6.4 + 3.0 * t.cos(),
        6.4 + 3.0 * (0.7 * t).sin(),
        0.37 * k as f32,
    );
    let readings: [f32; 8] = core::array::from_fn(|s| 0.6 + ((k * 7 + s * 3) % 15) as f32 * 0.1);
    (robot, readings)
}

/// A small xorshift generator (Marsaglia's xorshift32), so that every
/// benchmark draws the same pseudo-random workload without a dependency.
#[derive(Debug, Clone)]
pub struct XorShift(u32);

impl XorShift {
    pub fn new(seed: u32) -> Self {
        XorShift(seed.max(1))
    }

    pub fn next_u32(&mut self) -> u32 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        self.0 = x;
        x
    }

    /// Uniform in `[0, 1)` (24 random bits).
    pub fn unit(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Uniform in `[a, b)`.
    pub fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.unit()
    }
}

/// Side of the moving-robot map, metres (100 × 100 cells at 10 cm, 200 ×
/// 200 at 5 cm).
pub const MOVING_MAP: f32 = 10.0;
/// Cycles in the moving-robot table; the benchmarks go round it.
pub const MOVING_CYCLES: usize = 1024;
/// Cycles of the moving robot's repeating variant: the first this many of
/// the table, over and over, so that the branch predictor can learn them
/// (the map fits in a level-1 data cache either way).
pub const MOVING_REPEAT: usize = 16;
/// Headings of the moving robot's 8 sonars, degrees from its x axis.
pub const MOVING_HEADINGS: [f32; 8] = [0.0, 22.5, -22.5, 45.0, -45.0, 90.0, -90.0, 180.0];
/// The sonars sit on the rim of a round robot of this radius, metres.
pub const MOVING_RADIUS: f32 = 0.15;
/// Share of the moving robot's readings without an echo.
pub const MOVING_NO_ECHO: f32 = 0.2;
/// Robot positions keep this far from the map's edges, metres, so that no
/// part of the region a cone covers leaves the map (the sonar's range from
/// the rim, plus the region's reach beyond the cone: its dilation by about
/// a cell and the corners of the tangent that closes it, 0.2 m at 10 cm):
/// the off-map case is measured on its own.
pub const MOVING_MARGIN: f32 = MOVING_RADIUS + 2.0 + 0.25;

/// The moving robot's sonar mounts (robot frame: x forward, y left).
pub fn moving_mounts() -> [Pose; 8] {
    MOVING_HEADINGS.map(|deg| {
        let a = deg.to_radians();
        Pose::new(MOVING_RADIUS * a.cos(), MOVING_RADIUS * a.sin(), a)
    })
}

/// World poses of sensors mounted at `mounts` on a robot at `robot`: one
/// `sin_cos` per cycle, as `cpm::Rig` does.
pub fn sensors_at(robot: Pose, mounts: &[Pose; 8]) -> [Pose; 8] {
    let (s, c) = robot.theta.sin_cos();
    mounts.map(|m| {
        Pose::new(
            robot.x + c * m.x - s * m.y,
            robot.y + s * m.x + c * m.y,
            robot.theta + m.theta,
        )
    })
}

/// The moving-robot table: [`MOVING_CYCLES`] robot poses, uniform over the
/// map (within [`MOVING_MARGIN`] of its edges) and in heading, each with 8
/// sonar readings: no echo (the sonar's range) with probability
/// [`MOVING_NO_ECHO`], else uniform in `[min_range, max_range)`. The same
/// table at every cell size.
pub fn moving_cycles() -> Vec<(Pose, [f32; 8])> {
    let mut rng = XorShift::new(0x5eed_2024);
    let (lo, hi) = (MOVING_MARGIN, MOVING_MAP - MOVING_MARGIN);
    (0..MOVING_CYCLES)
        .map(|_| {
            let robot = Pose::new(rng.range(lo, hi), rng.range(lo, hi), rng.range(-PI, PI));
            let readings = core::array::from_fn(|_| {
                if rng.unit() < MOVING_NO_ECHO {
                    SONAR.max_range()
                } else {
                    rng.range(SONAR.min_range(), SONAR.max_range())
                }
            });
            (robot, readings)
        })
        .collect()
}

/// Headings of the thin-beam cases, degrees.
pub const THIN_HEADINGS: [f32; 7] = [0.0, 15.0, 30.0, 37.5, 45.0, 60.0, 90.0];
/// Cell sizes of the moving-robot and thin-beam cases, metres.
pub const MOVING_CELL_SIZES: [f32; 2] = [0.1, 0.05];

/// The off-map case: a laser of 81.8 m (CSAIL's no-return reading), 1°.
pub const FAR_LASER: FieldOfView = cpm::field_of_view!(81.8, PI / 180.0, 0.05);
/// Side of the off-map case's map, metres (400 × 400 cells at 10 cm).
pub const FAR_MAP: f32 = 40.0;
/// Cell size of the off-map case, metres.
pub const FAR_CS: f32 = 0.1;
/// The off-map case's sensor: 5 m from the right edge, pointing out of it,
/// slightly off the cell lattice. A no-echo reading puts 5 m of the 81.8 m
/// cone on the map.
pub const FAR_SENSOR: Pose = Pose::new(FAR_MAP - 5.0 + 0.013, 0.5 * FAR_MAP + 0.007, 0.0);
/// The reference reading of the off-map case: an echo 0.5 m before the
/// edge, so the same cone from the same pose changes about the same cells
/// on the map and none off it.
pub const FAR_ECHO: f32 = 4.5;
