//! Poses and the frame transform between robot, sensor and world (paper §3.3:
//! "the cells in the grid around each sensor are mapped to cells in the global
//! map using the position and orientation information from the robot").

use crate::Error;

/// A position `(x, y)` in metres and a heading `theta` in radians
/// (counter-clockwise from the world's x axis). 12 bytes.
///
/// The same type is a robot's pose in the world and a sensor's mounting pose
/// on the robot (in the robot's frame: x forward, y to the left).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// Heading, radians.
    pub theta: f32,
}

impl Pose {
    /// A pose. Not validated: every call that uses a pose checks it first.
    pub const fn new(x: f32, y: f32, theta: f32) -> Self {
        Pose { x, y, theta }
    }

    /// Whether all three numbers are finite.
    pub const fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }

    /// [`Error::NonFinite`] unless [`Pose::is_finite`].
    pub(crate) fn check(&self) -> Result<(), Error> {
        if self.is_finite() {
            Ok(())
        } else {
            Err(Error::NonFinite)
        }
    }

    /// The pose `local`, given in this pose's frame, expressed in the frame
    /// this pose is given in: the world pose of a sensor mounted at `local`
    /// on a robot at `self`. Two `sincosf`-worth of work (one here).
    ///
    /// # Examples
    /// ```
    /// use cpm::Pose;
    /// use core::f32::consts::FRAC_PI_2;
    /// let robot = Pose::new(1.0, 2.0, FRAC_PI_2);
    /// let sensor = robot.compose(Pose::new(0.25, 0.0, 0.0)); // 25 cm ahead
    /// assert!((sensor.x - 1.0).abs() < 1e-6 && (sensor.y - 2.25).abs() < 1e-6);
    /// assert_eq!(sensor.theta, FRAC_PI_2);
    /// ```
    pub fn compose(&self, local: Pose) -> Pose {
        self.compose_with(libm::sincosf(self.theta), local)
    }

    /// [`Pose::compose`] with `(sin θ, cos θ)` of this pose already known,
    /// so a rig computes them once per cycle, not once per sensor.
    pub(crate) fn compose_with(&self, (s, c): (f32, f32), local: Pose) -> Pose {
        Pose {
            x: self.x + c * local.x - s * local.y,
            y: self.y + s * local.x + c * local.y,
            theta: self.theta + local.theta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    #[test]
    fn compose_table() {
        // (robot, mount, expected sensor pose)
        let table = [
            (
                Pose::new(0.0, 0.0, 0.0),
                Pose::new(1.0, 0.0, 0.5),
                Pose::new(1.0, 0.0, 0.5),
            ),
            (
                Pose::new(1.0, 1.0, PI),
                Pose::new(0.5, 0.2, 0.0),
                Pose::new(0.5, 0.8, PI),
            ),
            (
                Pose::new(0.0, 0.0, PI / 2.0),
                Pose::new(0.0, 1.0, PI / 2.0),
                Pose::new(-1.0, 0.0, PI),
            ),
        ];
        for (robot, mount, want) in table {
            let got = robot.compose(mount);
            assert!((got.x - want.x).abs() < 1e-6, "{got:?}");
            assert!((got.y - want.y).abs() < 1e-6, "{got:?}");
            assert!((got.theta - want.theta).abs() < 1e-6, "{got:?}");
        }
    }

    #[test]
    fn finiteness() {
        assert!(Pose::new(1.0, 2.0, 3.0).check().is_ok());
        assert_eq!(Pose::new(f32::NAN, 0.0, 0.0).check(), Err(Error::NonFinite));
        assert_eq!(
            Pose::new(0.0, 0.0, f32::INFINITY).check(),
            Err(Error::NonFinite)
        );
    }
}
