//! The sensor's field of view (paper §3.1, Fig. 2): maximum range `r`,
//! perception angle `alpha`, and the range below which readings are not
//! trusted.

use crate::Error;

/// Largest maximum range a [`FieldOfView`] accepts, metres. Far beyond any
/// sonar or 2-D laser; it bounds every length the update computes.
pub const MAX_RANGE: f32 = 1000.0;

/// What to do with a reading below the sensor's minimum reliable range.
///
/// A Polaroid 6500 sonar rings for a while after it fires, so echoes closer
/// than about 0.5 m are unreliable; a short IR sensor or a laser has a dead zone
/// of its own. The default is [`BelowMinRange::Ignore`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum BelowMinRange {
    /// Drop the reading: the map is not changed and the update reports
    /// [`crate::Outcome::BelowMinRange`]. Safe for mapping: an unreliable
    /// reading adds no evidence either way.
    #[default]
    Ignore,
    /// Use the reading as an echo at the measured distance. Conservative for
    /// obstacle avoidance: something close is marked occupied even if its
    /// distance is uncertain.
    Echo,
}

/// What a reading that saw nothing means for the map.
///
/// A sonar or laser reports "no return" (nothing reflected within its
/// range) as its maximum reading, as `+∞` ([`Measurement::from_rep117`]) or
/// as [`Measurement::NoReturn`]. The paper reads `S = r` as "no echo" and
/// marks the whole cone free ([`NoEcho::FreeToRange`], the default, right
/// for the paper's simulated sonar). Real sensors also fail to return from
/// glass, black or oblique surfaces, so on real data a no-return reading
/// marked free erases walls: [`NoEcho::FreeUpTo`] trusts it only up to a
/// shorter range, [`NoEcho::Ignore`] drops it (ROS's sonar layer likewise
/// does not clear on a max reading unless asked, `clear_on_max_reading`).
///
/// [`Measurement::from_rep117`]: crate::Measurement::from_rep117
/// [`Measurement::NoReturn`]: crate::Measurement::NoReturn
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum NoEcho {
    /// The whole cone is free (the paper's Eq. 2, `S = r`).
    #[default]
    FreeToRange,
    /// The cone is free up to this many metres; beyond, nothing is known.
    FreeUpTo(f32),
    /// The reading changes nothing.
    Ignore,
}

/// A range sensor's field of view: the circular sector of radius
/// `max_range` and opening angle `angle`, centred on the sensor's axis.
///
/// Sonar, laser and IR sensors differ only in these numbers. 28 bytes.
///
/// # Examples
/// ```
/// use cpm::FieldOfView;
/// let sonar = FieldOfView::POLAROID_6500;
/// assert_eq!(sonar.max_range(), 2.0);
/// assert!((sonar.angle().to_degrees() - 20.0).abs() < 1e-5);
/// // A narrow laser beam: 10 m, 1 degree, reliable from 5 cm.
/// const LASER: FieldOfView = cpm::field_of_view!(10.0, 1.0f32.to_radians(), 0.05);
/// assert!(FieldOfView::new(-1.0, 0.3, 0.0).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "crate::serialize::FieldOfViewRaw")
)]
pub struct FieldOfView {
    max_range: f32,
    angle: f32,
    min_range: f32,
    below_min: BelowMinRange,
    no_echo: NoEcho,
    /// Readings at or above this many metres mean "no return"; `max_range`
    /// unless set.
    no_return_at: f32,
}

impl FieldOfView {
    /// The (invalid) field of view of an empty pattern.
    pub(crate) const EMPTY: FieldOfView = FieldOfView {
        max_range: 0.0,
        angle: 0.0,
        min_range: 0.0,
        below_min: BelowMinRange::Ignore,
        no_echo: NoEcho::FreeToRange,
        no_return_at: 0.0,
    };

    /// The paper's sonar (Polaroid 6500 series): 2 m, 20°, reliable from 0.5 m.
    pub const POLAROID_6500: FieldOfView = FieldOfView {
        max_range: 2.0,
        angle: 20.0f32.to_radians(),
        min_range: 0.5,
        below_min: BelowMinRange::Ignore,
        no_echo: NoEcho::FreeToRange,
        no_return_at: 2.0,
    };

    /// A field of view of `max_range` metres and perception angle `angle`
    /// radians, trusting readings from `min_range` metres.
    ///
    /// # Errors
    /// - [`Error::NonFinite`] if any argument is NaN or infinite;
    /// - [`Error::NonPositiveLength`] if `max_range <= 0`;
    /// - [`Error::LengthOutOfRange`] if `max_range >` [`MAX_RANGE`];
    /// - [`Error::InvalidAngle`] unless `0 < angle <= π`: a wider sector is not
    ///   convex, and no single range sensor sees behind itself;
    /// - [`Error::InvalidMinRange`] unless `0 <= min_range < max_range`.
    pub const fn new(max_range: f32, angle: f32, min_range: f32) -> Result<Self, Error> {
        if !max_range.is_finite() || !angle.is_finite() || !min_range.is_finite() {
            return Err(Error::NonFinite);
        }
        if max_range <= 0.0 {
            return Err(Error::NonPositiveLength);
        }
        if max_range > MAX_RANGE {
            return Err(Error::LengthOutOfRange);
        }
        if angle <= 0.0 || angle > core::f32::consts::PI {
            return Err(Error::InvalidAngle);
        }
        if min_range < 0.0 || min_range >= max_range {
            return Err(Error::InvalidMinRange);
        }
        Ok(FieldOfView {
            max_range,
            angle,
            min_range,
            below_min: BelowMinRange::Ignore,
            no_echo: NoEcho::FreeToRange,
            no_return_at: max_range,
        })
    }

    /// The same field of view with another meaning for "no return"
    /// readings (see [`NoEcho`]).
    ///
    /// # Errors
    /// [`Error::NonFinite`] / [`Error::NonPositiveLength`] for a
    /// [`NoEcho::FreeUpTo`] range that is NaN, infinite or not positive.
    ///
    /// # Examples
    /// ```
    /// use cpm::{FieldOfView, NoEcho};
    /// let sonar = FieldOfView::POLAROID_6500.with_no_echo(NoEcho::FreeUpTo(1.0))?;
    /// assert_eq!(sonar.no_echo(), NoEcho::FreeUpTo(1.0));
    /// assert!(FieldOfView::POLAROID_6500.with_no_echo(NoEcho::FreeUpTo(-1.0)).is_err());
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub const fn with_no_echo(self, policy: NoEcho) -> Result<Self, Error> {
        if let NoEcho::FreeUpTo(d) = policy {
            if !d.is_finite() {
                return Err(Error::NonFinite);
            }
            if d <= 0.0 {
                return Err(Error::NonPositiveLength);
            }
        }
        Ok(FieldOfView {
            no_echo: policy,
            ..self
        })
    }

    /// The same field of view, with readings at or above `at` metres read as
    /// "no return" (a laser that reports nothing as its maximum reading,
    /// 81.9 m say, while its pattern covers 30 m). Readings in
    /// `[max_range, at)` saw nothing within the pattern's range: the whole
    /// cone is free, whatever the [`NoEcho`] policy.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN, [`Error::InvalidMinRange`] unless
    /// `at >= max_range` (`+∞` is allowed: no reading is "no return").
    pub const fn with_no_return_at(self, at: f32) -> Result<Self, Error> {
        if at.is_nan() {
            return Err(Error::NonFinite);
        }
        if at < self.max_range {
            return Err(Error::InvalidMinRange);
        }
        Ok(FieldOfView {
            no_return_at: at,
            ..self
        })
    }

    /// The policy for "no return" readings.
    pub const fn no_echo(&self) -> NoEcho {
        self.no_echo
    }

    /// Readings at or above this many metres mean "no return"
    /// ([`FieldOfView::max_range`] unless set).
    pub const fn no_return_at(&self) -> f32 {
        self.no_return_at
    }

    /// The same field of view with another policy for short readings.
    pub const fn with_below_min_range(self, policy: BelowMinRange) -> Self {
        FieldOfView {
            below_min: policy,
            ..self
        }
    }

    /// Maximum range `r`, metres. A reading `>= r` means "no echo".
    pub const fn max_range(&self) -> f32 {
        self.max_range
    }

    /// Perception angle `alpha`, radians.
    pub const fn angle(&self) -> f32 {
        self.angle
    }

    /// Minimum reliable range, metres.
    pub const fn min_range(&self) -> f32 {
        self.min_range
    }

    /// The policy for readings below [`FieldOfView::min_range`].
    pub const fn below_min_range(&self) -> BelowMinRange {
        self.below_min
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    #[test]
    fn validation_table() {
        let nan = f32::NAN;
        let inf = f32::INFINITY;
        type Case = ((f32, f32, f32), Result<(), Error>);
        let cases: [Case; 11] = [
            ((2.0, 0.3, 0.5), Ok(())),
            ((2.0, PI, 0.0), Ok(())),
            ((nan, 0.3, 0.5), Err(Error::NonFinite)),
            ((2.0, inf, 0.5), Err(Error::NonFinite)),
            ((2.0, 0.3, nan), Err(Error::NonFinite)),
            ((0.0, 0.3, 0.0), Err(Error::NonPositiveLength)),
            ((-2.0, 0.3, 0.0), Err(Error::NonPositiveLength)),
            ((2.0, 0.0, 0.5), Err(Error::InvalidAngle)),
            ((2.0, 3.2, 0.5), Err(Error::InvalidAngle)),
            ((2.0, 0.3, -0.1), Err(Error::InvalidMinRange)),
            ((2.0, 0.3, 2.0), Err(Error::InvalidMinRange)),
        ];
        for ((r, a, m), want) in cases {
            assert_eq!(FieldOfView::new(r, a, m).map(|_| ()), want, "{r} {a} {m}");
        }
    }

    #[test]
    fn paper_sonar() {
        let s = FieldOfView::POLAROID_6500;
        assert_eq!(FieldOfView::new(2.0, 20f32.to_radians(), 0.5), Ok(s));
        assert_eq!(s.below_min_range(), BelowMinRange::Ignore);
        let e = s.with_below_min_range(BelowMinRange::Echo);
        assert_eq!(e.below_min_range(), BelowMinRange::Echo);
        assert_eq!(e.max_range(), 2.0);
    }
}
