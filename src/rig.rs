//! A robot's sensor rig: several range sensors at fixed mounting poses,
//! updated from one robot pose and one reading each per cycle (paper §4: "8
//! sonars: 5 in the front, 1 left, 1 right, and 1 in the back").

use crate::cell::Cell;
use crate::grid::GridViewMut;
use crate::pattern::AsPattern;
use crate::pattern::PatternRef;
use crate::pose::{add_angles, sincos};
use crate::update::{apply_rotated, check_cell_size, check_extent};
use crate::{Error, Measurement, Pose, Reading};

/// One sensor on a rig: its mounting pose on the robot, `(sin, cos)` of its
/// mounting angle, and its pattern.
#[derive(Debug, Clone, Copy)]
struct Mount<'p> {
    pose: Pose,
    rotation: (f32, f32),
    pattern: PatternRef<'p>,
}

/// Up to `N` sensors sharing patterns by reference (sensors of one type share
/// one pattern). `32·N + 4` bytes on a 32-bit target (`48·N + 8` on a 64-bit
/// host); the patterns are borrowed, not copied.
///
/// # Examples
/// ```
/// use cpm::{pattern_capacity, FieldOfView, Geometry, Grid, Pattern, Pose, Rig};
/// const SONAR: FieldOfView = FieldOfView::POLAROID_6500;
/// const N: usize = pattern_capacity(&SONAR, 0.1, 1);
/// let pattern: Pattern<N> = Pattern::new(&SONAR, 0.1, 1)?;
/// let rig = Rig::rc_tank(&pattern);
/// let mut map: Grid<64, 64> = Grid::new(Geometry::new(0.1, 0.0, 0.0)?);
/// let robot = Pose::new(3.2, 3.2, 0.3);
/// let report = map.update_rig(&rig, robot, &[1.0, 2.0, 2.0, 2.0, 1.5, 0.8, 2.0, 2.0])?;
/// assert!(report.updated > 0);
/// # Ok::<(), cpm::Error>(())
/// ```
///
/// A struct that owns a rig and the map it updates holds a `Rig<'static, N>`
/// over a pattern that lives for the program: a `static` (a firmware, built
/// in place at boot or restored from a table) or, on a host, one leaked
/// once:
/// ```
/// use cpm::{FieldOfView, Geometry, Grid, Pattern, PatternSpec, Pose, Rig};
/// const SONAR: PatternSpec = PatternSpec::new(FieldOfView::POLAROID_6500, 0.1, 1);
/// struct Robot {
///     map: Grid<64, 64>,
///     rig: Rig<'static, 8>,
/// }
/// let pattern: &'static Pattern<{ SONAR.capacity() }> =
///     Box::leak(Box::new(Pattern::from_spec(&SONAR)?));
/// let mut robot = Robot { map: Grid::new(Geometry::new(0.1, 0.0, 0.0)?), rig: Rig::rc_tank(pattern) };
/// robot.map.update_rig(&robot.rig, Pose::new(3.2, 3.2, 0.0), &[1.0; 8])?;
/// # Ok::<(), cpm::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Rig<'p, const N: usize> {
    mounts: heapless::Vec<Mount<'p>, N>,
}

/// What one rig cycle did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RigUpdate {
    /// Map cells changed, summed over the sensors (a cell seen by two sensors
    /// counts twice).
    pub updated: usize,
    /// Cells skipped because they were off the map, summed over the sensors.
    pub off_map: usize,
    /// Readings without an echo.
    pub no_echo: usize,
    /// Readings below the minimum range that were ignored.
    pub ignored: usize,
    /// Readings skipped ([`crate::Measurement::Skip`], or a no return under
    /// [`crate::NoEcho::Ignore`]).
    pub skipped: usize,
}

impl<'p, const N: usize> Rig<'p, N> {
    /// A rig without sensors.
    pub const fn new() -> Self {
        Rig {
            mounts: heapless::Vec::new(),
        }
    }

    /// Add a sensor mounted at `mount` (in the robot's frame: x forward, y
    /// left, heading from the robot's x axis) with `pattern`. Returns its
    /// index, which is the index of its reading in [`GridViewMut::update_rig`].
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN/∞ mount, [`Error::LengthOutOfRange`]
    /// for a mount farther than [`MAX_RANGE`](crate::MAX_RANGE) from the
    /// robot along x or y, [`Error::RigFull`] when the rig has `N` sensors.
    /// The rig is unchanged on error.
    pub fn add<P: AsPattern + ?Sized>(
        &mut self,
        mount: Pose,
        pattern: &'p P,
    ) -> Result<usize, Error> {
        mount.check()?;
        if mount.x.abs() > crate::fov::MAX_RANGE || mount.y.abs() > crate::fov::MAX_RANGE {
            return Err(Error::LengthOutOfRange);
        }
        let index = self.mounts.len();
        self.mounts
            .push(Mount {
                pose: mount,
                rotation: sincos(mount.theta),
                pattern: pattern.pattern_ref(),
            })
            .map_err(|_| Error::RigFull)?;
        Ok(index)
    }

    /// Number of sensors.
    pub fn len(&self) -> usize {
        self.mounts.len()
    }

    /// Whether the rig has no sensors.
    pub fn is_empty(&self) -> bool {
        self.mounts.is_empty()
    }

    /// The mounting pose of sensor `index`.
    pub fn mount(&self, index: usize) -> Option<Pose> {
        self.mounts.get(index).map(|m| m.pose)
    }

    /// One cycle: the robot at world pose `robot`, `readings[k]` from sensor
    /// `k`. Every input is checked before any cell changes. Called as
    /// [`GridViewMut::update_rig`] or [`Grid::update_rig`](crate::Grid::update_rig),
    /// whose argument order matches [`GridViewMut::update`].
    ///
    /// Work: the sum of the sensors' single updates, plus one [`sincos`] per
    /// cycle (each sensor's heading is the robot's composed with its mount's,
    /// whose sine and cosine the rig stored).
    ///
    /// # Errors
    /// [`Error::ReadingCountMismatch`] unless there is one reading per
    /// sensor; [`Error::NonFinite`] / [`Error::NegativeRange`] for a bad
    /// reading or pose; [`Error::CellSizeMismatch`] if a pattern does not fit
    /// the map; [`Error::PoseOffMap`] if the robot is outside the map
    /// (sensors mounted beyond the edge of a robot on the edge are fine).
    /// The map is unchanged on error.
    fn apply_to<C: Cell, M: Into<Measurement> + Copy>(
        &self,
        grid: &mut GridViewMut<'_, C>,
        robot: Pose,
        readings: &[M],
    ) -> Result<RigUpdate, Error> {
        if readings.len() != self.mounts.len() {
            return Err(Error::ReadingCountMismatch {
                expected: self.mounts.len(),
                got: readings.len(),
            });
        }
        robot.check()?;
        check_extent(grid)?;
        // Check every reading first (the map is unchanged on error) and
        // count how each was read, then interpret each again while applying
        // it: no copy of the readings, and only two sums live in the loop.
        let mut total = RigUpdate::default();
        for (mount, &m) in self.mounts.iter().zip(readings) {
            check_cell_size(&mount.pattern, grid)?;
            match Reading::new(m, &mount.pattern.meta.fov)? {
                Reading::NoEcho => total.no_echo += 1,
                Reading::Ignored => total.ignored += 1,
                Reading::Skipped => total.skipped += 1,
                Reading::Echo(_) | Reading::FreeTo(_) => {}
            }
        }
        grid.layout()
            .cell_of(robot.x, robot.y)
            .ok_or(Error::PoseOffMap)?;
        // One sincos per cycle: each sensor's heading is the robot's
        // composed with the mount's, stored when the mount was added.
        let (s, c) = sincos(robot.theta);
        for (mount, &m) in self.mounts.iter().zip(readings) {
            let Ok(reading) = Reading::new(m, &mount.pattern.meta.fov) else {
                continue;
            };
            let sensor = robot.compose_with((s, c), mount.pose);
            let rotation = add_angles((s, c), mount.rotation);
            let u = apply_rotated(&mount.pattern, grid, &sensor, rotation, reading);
            total.updated += u.updated;
            total.off_map += u.off_map;
        }
        Ok(total)
    }
}

impl<C: Cell> GridViewMut<'_, C> {
    /// One rig cycle: the robot at world pose `robot`, `readings[k]` from
    /// sensor `k` of `rig` (metres as `f32`, or [`Measurement`]s, so one bad
    /// sensor can be [`Measurement::Skip`]ped without losing the others).
    ///
    /// Work: the sum of the sensors' single updates, plus one [`sincos`] per
    /// cycle (each sensor's heading is the robot's composed with its mount's,
    /// whose sine and cosine the rig stored).
    ///
    /// # Errors
    /// [`Error::ReadingCountMismatch`] unless there is one reading per
    /// sensor; [`Error::NonFinite`] / [`Error::NegativeRange`] for a bad
    /// reading or pose; [`Error::CellSizeMismatch`] if a pattern does not fit
    /// the map; [`Error::CoordinateOutOfRange`] for a map too far from zero;
    /// [`Error::UnrepresentableClamp`] if the cell type cannot hold the
    /// map's clamp;
    /// [`Error::PoseOffMap`] if the robot is outside the map (sensors mounted
    /// beyond the edge of a robot on the edge are fine). The map is unchanged
    /// on error.
    pub fn update_rig<const N: usize, M: Into<Measurement> + Copy>(
        &mut self,
        rig: &Rig<'_, N>,
        robot: Pose,
        readings: &[M],
    ) -> Result<RigUpdate, Error> {
        rig.apply_to(self, robot, readings)
    }
}

impl<const N: usize> Default for Rig<'_, N> {
    fn default() -> Self {
        Self::new()
    }
}

/// Mounting poses of the paper's RC-tank rig (robot 50 cm long, 30 cm wide;
/// x forward, y left, robot centre at the origin):
///
/// | sensor | position (m)   | heading |
/// |--------|----------------|---------|
/// | 0      | (0.25, -0.10)  | -40°    |
/// | 1      | (0.25, -0.05)  | -20°    |
/// | 2      | (0.25,  0.00)  |   0°    |
/// | 3      | (0.25,  0.05)  |  20°    |
/// | 4      | (0.25,  0.10)  |  40°    |
/// | 5 left | (0.00,  0.15)  |  90°    |
/// | 6 right| (0.00, -0.15)  | -90°    |
/// | 7 back | (-0.25, 0.00)  | 180°    |
///
/// The five front sonars are 20° apart, so their 20° cones tile the front
/// 100° without gaps or overlap.
pub const RC_TANK_MOUNTS: [Pose; 8] = {
    const D: f32 = core::f32::consts::PI / 180.0;
    [
        Pose::new(0.25, -0.10, -40.0 * D),
        Pose::new(0.25, -0.05, -20.0 * D),
        Pose::new(0.25, 0.0, 0.0),
        Pose::new(0.25, 0.05, 20.0 * D),
        Pose::new(0.25, 0.10, 40.0 * D),
        Pose::new(0.0, 0.15, 90.0 * D),
        Pose::new(0.0, -0.15, -90.0 * D),
        Pose::new(-0.25, 0.0, 180.0 * D),
    ]
};

impl<'p> Rig<'p, 8> {
    /// The paper's RC-tank rig: 8 sonars sharing `pattern`, mounted as in
    /// [`RC_TANK_MOUNTS`].
    pub fn rc_tank<P: AsPattern + ?Sized>(pattern: &'p P) -> Self {
        let mut rig = Rig::new();
        // By reference: iterating the array by value copies it first.
        for &mount in &RC_TANK_MOUNTS {
            // Cannot fail: 8 finite mounts into a rig of 8.
            let _ = rig.add(mount, pattern);
        }
        rig
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FieldOfView, Geometry, Grid, Pattern};

    #[test]
    fn rc_tank_has_eight_sonars() {
        let p: Pattern<512> = Pattern::new(&FieldOfView::POLAROID_6500, 0.1, 1).unwrap();
        let rig = Rig::rc_tank(&p);
        assert_eq!(rig.len(), 8);
        assert_eq!(rig.mount(7), Some(RC_TANK_MOUNTS[7]));
        let mut full = rig.clone();
        assert_eq!(full.add(Pose::default(), &p), Err(Error::RigFull));
        let mut small: Rig<'_, 2> = Rig::new();
        assert_eq!(
            small.add(Pose::new(f32::NAN, 0.0, 0.0), &p),
            Err(Error::NonFinite)
        );
        assert!(small.is_empty());
    }

    #[test]
    fn sensor_mounted_far_off_the_map_is_harmless() {
        let p: Pattern<512> = Pattern::new(&FieldOfView::POLAROID_6500, 0.1, 1).unwrap();
        let mut rig: Rig<'_, 3> = Rig::new();
        rig.add(Pose::new(0.25, 0.0, 0.0), &p).unwrap();
        rig.add(Pose::new(1.0e3, -3.0e2, 0.3), &p).unwrap();
        assert_eq!(
            rig.clone().add(Pose::new(1.0e6, 0.0, 0.0), &p),
            Err(Error::LengthOutOfRange)
        );
        rig.add(Pose::new(-7.0, 0.0, 3.0), &p).unwrap();
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut map: Grid<64, 64> = Grid::new(g);
        let r = map
            .update_rig(&rig, Pose::new(0.5, 3.2, 0.0), &[2.0, 2.0, 2.0])
            .unwrap();
        let mut alone: Grid<64, 64> = Grid::new(g);
        let u = alone.update(&p, Pose::new(0.75, 3.2, 0.0), 2.0).unwrap();
        // Only the first sensor reaches the map; the far ones change nothing.
        assert_eq!(map.cells(), alone.cells());
        assert_eq!(r.updated, u.updated);
        // The sensor 6.5 m off the left edge is out of reach too: its cells
        // are beyond the counting band.
        assert_eq!(r.off_map, u.off_map);
    }

    #[test]
    fn rig_equals_its_sensors_one_by_one() {
        let p: Pattern<512> = Pattern::new(&FieldOfView::POLAROID_6500, 0.1, 1).unwrap();
        let rig = Rig::rc_tank(&p);
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut a: Grid<64, 64> = Grid::new(g);
        let mut b: Grid<64, 64> = Grid::new(g);
        let robot = Pose::new(3.1, 2.9, 0.7);
        let readings = [1.0, 1.2, 2.0, 0.9, 2.5, 0.3, 1.7, 0.6];
        let r = a.update_rig(&rig, robot, &readings).unwrap();
        assert_eq!(r.no_echo, 2);
        assert_eq!(r.ignored, 1);
        let mut sum = 0;
        for (k, &s) in readings.iter().enumerate() {
            let sensor = robot.compose(RC_TANK_MOUNTS[k]);
            sum += b.update(&p, sensor, s).unwrap().updated;
        }
        assert_eq!(a.cells(), b.cells());
        assert_eq!(r.updated, sum);
    }
}
