//! Classification of a cell by one reading (Eq. 2) and its occupancy value
//! (Eq. 3).
//!
//! With `d = Dc − S` (`Dc` the distance from the sensor to the cell's centre,
//! `S` the reading, `Cs` the cell size):
//!
//! | class    | Eq. 2 condition                      | Eq. 3 value      |
//! |----------|--------------------------------------|------------------|
//! | occupied | `|d| < Cs/2`                         | `1 − Occup0`     |
//! | free     | `S = r`, or `d <= −Cs/2`             | `Occup0`         |
//! | unknown  | `d >= Cs/2`                          | `0.5`            |
//!
//! **Choice where Eq. 2 overlaps.** When `S = r` and `|d| < Cs/2` both the
//! occupied and the free rows match. `S = r` is how the sensor says "no
//! echo": nothing was detected anywhere in the cone, so the cell is **free**.
//! Every reading `S >= r` is treated as no echo, and then every cell of the
//! pattern is free (the whole cone, including the band at distance `r`).
//!
//! **Readings below the minimum range** follow the sensor's
//! [`BelowMinRange`] policy: ignored by default, or used as an echo.
//!
//! **What a sensor reports** is a [`Measurement`]: a range (what a plain
//! `f32` means), an explicit "no return", "too close", or "skip this
//! reading" (one bad beam of a scan costs that beam only). A "no return"
//! (also any range at or above [`FieldOfView::no_return_at`]) follows the
//! sensor's [`NoEcho`] policy.
//!
//! In the update loop the tests are done on squared distances, `Dc²` against
//! `(S ∓ Cs/2)²`, so no square root is taken per cell; `Bands` is that form
//! and is tested against [`classify`] here.

use crate::fov::NoEcho;
use crate::{BelowMinRange, Error, FieldOfView};

/// The three categories of Eq. 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    /// The reading's obstacle may be in this cell.
    Occupied,
    /// The beam passed through this cell.
    Free,
    /// The cell is beyond the obstacle; the reading says nothing about it.
    Unknown,
}

/// What a sensor reported, before its field of view interprets it.
///
/// Every update takes `impl Into<Measurement>`: a plain `f32` is a
/// [`Measurement::Range`], so `map.update(&p, pose, 1.2)` reads as before.
/// 8 bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Measurement {
    /// A range in metres: finite and not negative, else the update is an
    /// error. At or above the sensor's range it saw nothing there (see
    /// [`FieldOfView::no_return_at`]).
    Range(f32),
    /// Nothing returned (a laser's "max range" code, REP 117's `+∞`): the
    /// sensor's [`NoEcho`] policy decides.
    NoReturn,
    /// Something too close to measure (REP 117's `−∞`): treated as a reading
    /// below the minimum range, under the sensor's [`BelowMinRange`] policy.
    TooClose,
    /// No usable reading (REP 117's NaN, a beam the driver flagged): this
    /// sensor changes nothing this time, the others of a rig or scan go on.
    Skip,
}

impl From<f32> for Measurement {
    fn from(s: f32) -> Self {
        Measurement::Range(s)
    }
}

impl Measurement {
    /// A `sensor_msgs/Range` value under ROS REP 117: `+∞` no detection
    /// within range ([`Measurement::NoReturn`]), `−∞` too close
    /// ([`Measurement::TooClose`]), NaN invalid ([`Measurement::Skip`]),
    /// anything else a range. Only this explicit conversion gives NaN a
    /// meaning: a NaN passed as a plain `f32` stays an error.
    ///
    /// # Examples
    /// ```
    /// use cpm::Measurement;
    /// assert_eq!(Measurement::from_rep117(f32::INFINITY), Measurement::NoReturn);
    /// assert_eq!(Measurement::from_rep117(f32::NAN), Measurement::Skip);
    /// assert_eq!(Measurement::from_rep117(1.5), Measurement::Range(1.5));
    /// ```
    pub fn from_rep117(r: f32) -> Self {
        if r.is_nan() {
            Measurement::Skip
        } else if r == f32::INFINITY {
            Measurement::NoReturn
        } else if r == f32::NEG_INFINITY {
            Measurement::TooClose
        } else {
            Measurement::Range(r)
        }
    }

    /// A range, or [`Measurement::Skip`] for `None`.
    pub fn or_skip(r: Option<f32>) -> Self {
        r.map_or(Measurement::Skip, Measurement::Range)
    }
}

/// What a measurement means for a given field of view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    /// An echo at this distance, metres (`min_range <= S < r`, or shorter
    /// under [`BelowMinRange::Echo`]).
    Echo(f32),
    /// No echo within the range `r`: the whole cone is free.
    NoEcho,
    /// Free up to this distance (metres, below `r`), unknown beyond: a "no
    /// return" under [`NoEcho::FreeUpTo`].
    FreeTo(f32),
    /// Below the minimum range and ignored ([`BelowMinRange::Ignore`]).
    Ignored,
    /// Skipped: [`Measurement::Skip`], or a "no return" under
    /// [`NoEcho::Ignore`].
    Skipped,
}

impl Reading {
    /// Interpret a measurement (a plain `f32` is a range in metres) for the
    /// field of view `fov`.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN or ±∞ range (say "no return" with
    /// [`Measurement::NoReturn`], or any finite value `>= r`),
    /// [`Error::NegativeRange`] for a range below 0.
    ///
    /// # Examples
    /// ```
    /// use cpm::{FieldOfView, Measurement, NoEcho, Reading};
    /// let f = FieldOfView::POLAROID_6500;
    /// assert_eq!(Reading::new(1.2, &f), Ok(Reading::Echo(1.2)));
    /// assert_eq!(Reading::new(2.0, &f), Ok(Reading::NoEcho));
    /// assert_eq!(Reading::new(0.3, &f), Ok(Reading::Ignored));
    /// assert_eq!(Reading::new(Measurement::Skip, &f), Ok(Reading::Skipped));
    /// assert!(Reading::new(-0.1, &f).is_err());
    /// assert!(Reading::new(f32::NAN, &f).is_err());
    /// // A real sonar: "no return" trusted to 1 m only.
    /// let g = f.with_no_echo(NoEcho::FreeUpTo(1.0))?;
    /// assert_eq!(Reading::new(2.0, &g), Ok(Reading::FreeTo(1.0)));
    /// // A laser whose pattern covers 2 m but whose "no return" code is 8.0:
    /// let h = f.with_no_echo(NoEcho::Ignore)?.with_no_return_at(8.0)?;
    /// assert_eq!(Reading::new(5.0, &h), Ok(Reading::NoEcho)); // nothing within 2 m
    /// assert_eq!(Reading::new(8.0, &h), Ok(Reading::Skipped)); // no return
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn new<M: Into<Measurement>>(m: M, fov: &FieldOfView) -> Result<Self, Error> {
        let no_return = || match fov.no_echo() {
            NoEcho::FreeToRange => Reading::NoEcho,
            NoEcho::FreeUpTo(d) if d < fov.max_range() => Reading::FreeTo(d),
            NoEcho::FreeUpTo(_) => Reading::NoEcho,
            NoEcho::Ignore => Reading::Skipped,
        };
        let below_min = |s: f32| match fov.below_min_range() {
            BelowMinRange::Ignore => Reading::Ignored,
            BelowMinRange::Echo => Reading::Echo(s),
        };
        let s = match m.into() {
            Measurement::Range(s) => s,
            Measurement::NoReturn => return Ok(no_return()),
            Measurement::TooClose => return Ok(below_min(fov.min_range())),
            Measurement::Skip => return Ok(Reading::Skipped),
        };
        if !s.is_finite() {
            return Err(Error::NonFinite);
        }
        if s < 0.0 {
            return Err(Error::NegativeRange);
        }
        Ok(if s >= fov.no_return_at() {
            no_return()
        } else if s >= fov.max_range() {
            Reading::NoEcho
        } else if s < fov.min_range() {
            below_min(s)
        } else {
            Reading::Echo(s)
        })
    }
}

/// Eq. 2: the class of a cell whose centre is `dc` metres from the sensor.
///
/// # Examples
/// ```
/// use cpm::{classify, Class, Reading};
/// let cs = 0.1;
/// assert_eq!(classify(1.0, Reading::Echo(1.02), cs), Class::Occupied);
/// assert_eq!(classify(0.5, Reading::Echo(1.0), cs), Class::Free);
/// assert_eq!(classify(1.5, Reading::Echo(1.0), cs), Class::Unknown);
/// assert_eq!(classify(1.98, Reading::NoEcho, cs), Class::Free);
/// ```
pub fn classify(dc: f32, reading: Reading, cell_size: f32) -> Class {
    let s = match reading {
        Reading::Echo(s) => s,
        Reading::NoEcho => return Class::Free,
        Reading::FreeTo(d) => {
            return if dc <= d { Class::Free } else { Class::Unknown };
        }
        Reading::Ignored | Reading::Skipped => return Class::Unknown,
    };
    let d = dc - s;
    let half = 0.5 * cell_size;
    if d.abs() < half {
        Class::Occupied
    } else if d < 0.0 {
        Class::Free
    } else {
        Class::Unknown
    }
}

/// Eq. 3: the occupancy value of a cell of class `class` whose a-priori
/// value (Eq. 1) is `occup0`.
///
/// # Examples
/// ```
/// use cpm::{occupancy, Class};
/// assert_eq!(occupancy(Class::Free, 0.1), 0.1);
/// assert_eq!(occupancy(Class::Occupied, 0.1), 0.9);
/// assert_eq!(occupancy(Class::Unknown, 0.1), 0.5);
/// ```
pub fn occupancy(class: Class, occup0: f32) -> f32 {
    match class {
        Class::Free => occup0,
        Class::Unknown => 0.5,
        Class::Occupied => 1.0 - occup0,
    }
}

/// Eq. 2 on squared distances, for the update loop.
///
/// A cell with `Dc² <= free` is free, else with `Dc² < occupied` it is
/// occupied, else unknown. Eq. 3 is then `Occup0`, `1 − Occup0` or `0.5`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bands {
    pub(crate) free: f32,
    pub(crate) occupied: f32,
    /// The band's far edge, whose square is `occupied`, as it was before
    /// squaring (its magnitude; see [`Bands::reach`]).
    far: f32,
}

impl Bands {
    /// The bands of a reading. `None` for [`Reading::Ignored`] and
    /// [`Reading::Skipped`].
    pub(crate) fn new(reading: Reading, cell_size: f32) -> Option<Self> {
        let half = 0.5 * cell_size;
        match reading {
            Reading::NoEcho => Some(Bands {
                free: f32::INFINITY,
                occupied: f32::INFINITY,
                far: f32::INFINITY,
            }),
            // Free to d, and no occupied band: `d2 < occupied` never holds
            // past the free band.
            Reading::FreeTo(d) => Some(Bands {
                free: d * d,
                occupied: d * d,
                far: libm::fabsf(d),
            }),
            Reading::Ignored | Reading::Skipped => None,
            Reading::Echo(s) => {
                let near = s - half;
                let far = s + half;
                Some(Bands {
                    // d <= -Cs/2 ⇔ Dc <= S - Cs/2: impossible when S < Cs/2.
                    free: if near >= 0.0 { near * near } else { -1.0 },
                    occupied: far * far,
                    far: libm::fabsf(far),
                })
            }
        }
    }

    /// Eq. 2 and 3 for a cell at squared distance `d2` whose pattern value
    /// is `o0 = Occup0`: the float reference of [`FixedBands`].
    #[cfg(test)]
    pub(crate) fn occupancy(&self, d2: f32, o0: f32) -> f32 {
        if d2 <= self.free {
            o0
        } else if d2 < self.occupied {
            1.0 - o0
        } else {
            0.5
        }
    }

    /// The same bands for squared distances in fixed-point units (metres
    /// times `scale`), saturating: no echo becomes `i64::MAX`, "never free"
    /// stays negative.
    pub(crate) fn fixed(&self, scale: f32) -> FixedBands {
        let s2 = scale * scale;
        FixedBands {
            free: (self.free * s2) as i64,
            occupied: (self.occupied * s2) as i64,
        }
    }

    /// The largest distance at which a cell can be free or occupied: the
    /// far edge of the occupied band (of the free one for a free-to
    /// reading), kept from before it was squared, so that no square root
    /// is taken per reading (a `libm::sqrtf` call of about 80 instructions
    /// on a Cortex-M4F, which has no hardware path to `vsqrt` through
    /// `libm`). It differs from `√occupied` by the rounding of the square,
    /// at most an ulp or so; the scan's tangent bounds are placed a
    /// hundred-thousandth outward of it, far more (tested:
    /// `reach_is_the_root_of_the_band`).
    pub(crate) fn reach(&self) -> f32 {
        self.far
    }
}

/// [`Bands`] in fixed point, for the update loop (see `pattern::Table`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct FixedBands {
    pub(crate) free: i64,
    pub(crate) occupied: i64,
}

impl FixedBands {
    /// Eq. 2 and 3 for the cell at fixed-point sensor-frame coordinates
    /// `(u, v)`: `Dc² = u² + v²` exactly in `i64` (coordinates are below
    /// 2^29), its `Occup0` from `table`. Returns the reading's occupancy `q`.
    /// The per-cell reference the update loop (which tracks `Dc²` by
    /// differences) is tested against.
    #[cfg(test)]
    pub(crate) fn occupancy(&self, u: i32, v: i32, table: &crate::pattern::Table<'_>) -> f32 {
        let d2 = i64::from(u) * i64::from(u) + i64::from(v) * i64::from(v);
        let o0 = table.lookup(u, v);
        if d2 <= self.free {
            if o0 > table.free_floor {
                o0
            } else {
                table.free_floor
            }
        } else if d2 < self.occupied {
            1.0 - if o0 > table.occupied_floor {
                o0
            } else {
                table.occupied_floor
            }
        } else {
            0.5
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CS: f32 = 0.1;

    /// The reach kept from before squaring is the band's square root to
    /// within 3·10⁻⁷ relative, far inside the scan's 10⁻⁵ tangent slack,
    /// for echoes and free-to readings from 0 to 100 m and every cell size
    /// from 1 mm to 1 m; a no-echo reading reaches everywhere.
    #[test]
    fn reach_is_the_root_of_the_band() {
        let mut worst = 0.0f64;
        for k in 0..20_000u32 {
            let s = k as f32 * 0.005;
            for cs in [0.001f32, 0.02, 0.05, 0.1, 0.25, 1.0] {
                for r in [Reading::Echo(s), Reading::FreeTo(s)] {
                    let Some(b) = Bands::new(r, cs) else {
                        continue;
                    };
                    let root = f64::from(b.occupied).sqrt();
                    if root > 0.0 {
                        worst = worst.max((f64::from(b.reach()) / root - 1.0).abs());
                    } else {
                        assert_eq!(b.reach(), 0.0);
                    }
                }
            }
        }
        assert!(worst < 3e-7, "{worst:e}");
        let none = Bands::new(Reading::NoEcho, CS);
        assert_eq!(none.map(|b| b.reach()), Some(f32::INFINITY));
    }

    /// Eq. 2: (Dc, reading, expected class), with `Cs = 1/8` so that the band
    /// edges are exact in f32.
    #[test]
    fn eq2_table() {
        let cs = 0.125;
        let e = Reading::Echo(1.0);
        let table = [
            (1.0, e, Class::Occupied),
            (1.0624, e, Class::Occupied),
            (0.9376, e, Class::Occupied),
            (1.0625, e, Class::Unknown), // d = Cs/2: unknown (d >= Cs/2)
            (0.9375, e, Class::Free),    // d = -Cs/2: free (d <= -Cs/2)
            (0.2, e, Class::Free),
            (1.7, e, Class::Unknown),
            (0.0, Reading::Echo(0.02), Class::Occupied),
            (1.99, Reading::NoEcho, Class::Free), // overlap of Eq. 2: free
            (2.0, Reading::NoEcho, Class::Free),
            (0.7, Reading::Ignored, Class::Unknown),
        ];
        for (dc, r, want) in table {
            assert_eq!(classify(dc, r, cs), want, "Dc={dc} {r:?}");
            // The squared form agrees, ties included.
            let o0 = 0.2;
            let b = Bands::new(r, cs).map_or(0.5, |b| b.occupancy(dc * dc, o0));
            assert_eq!(b, occupancy(want, o0), "bands Dc={dc} {r:?}");
        }
    }

    /// Eq. 3: (class, Occup0, expected).
    #[test]
    fn eq3_table() {
        let table = [
            (Class::Free, 0.0, 0.0),
            (Class::Free, 0.3, 0.3),
            (Class::Occupied, 0.0, 1.0),
            (Class::Occupied, 0.3, 0.7),
            (Class::Unknown, 0.0, 0.5),
            (Class::Unknown, 0.3, 0.5),
            (Class::Free, 0.5, 0.5),
            (Class::Occupied, 0.5, 0.5),
        ];
        for (c, o, want) in table {
            assert_eq!(occupancy(c, o), want);
        }
    }

    #[test]
    fn reading_interpretation() {
        let f = FieldOfView::POLAROID_6500;
        assert_eq!(Reading::new(2.5, &f), Ok(Reading::NoEcho));
        assert_eq!(Reading::new(0.5, &f), Ok(Reading::Echo(0.5)));
        assert_eq!(Reading::new(0.0, &f), Ok(Reading::Ignored));
        assert_eq!(Reading::new(f32::INFINITY, &f), Err(Error::NonFinite));
        assert_eq!(Reading::new(f32::NAN, &f), Err(Error::NonFinite));
        assert_eq!(Reading::new(-0.0, &f), Ok(Reading::Ignored));
        assert_eq!(Reading::new(-1e-9, &f), Err(Error::NegativeRange));
        let g = f.with_below_min_range(BelowMinRange::Echo);
        assert_eq!(Reading::new(0.3, &g), Ok(Reading::Echo(0.3)));
    }

    /// The squared-distance form agrees with Eq. 2 away from f32 ties.
    #[test]
    fn bands_agree_with_classify() {
        let o0 = 0.1;
        for s in [0.0f32, 0.03, 0.05, 0.5, 1.0, 1.37] {
            for reading in [Reading::Echo(s), Reading::NoEcho] {
                let b = Bands::new(reading, CS).unwrap();
                for k in 0..400 {
                    let dc = k as f32 * 0.00517;
                    let want = occupancy(classify(dc, reading, CS), o0);
                    // Skip the measure-zero f32 ties on band edges.
                    if let Reading::Echo(s) = reading
                        && ((dc - s).abs() - 0.5 * CS).abs() < 1e-5
                    {
                        continue;
                    }
                    assert_eq!(b.occupancy(dc * dc, o0), want, "S={s} Dc={dc}");
                }
            }
        }
        assert_eq!(Bands::new(Reading::Ignored, CS), None);
    }

    /// The fixed-point bands the update uses classify like the float ones,
    /// away from the band edges (within 1e-6 m of which rounding may differ).
    #[test]
    fn fixed_bands_agree_with_float_bands() {
        let fov = FieldOfView::POLAROID_6500;
        let p: crate::Pattern<512> = crate::Pattern::new(&fov, CS, 1).unwrap();
        let t = p.as_ref().table();
        for reading in [Reading::Echo(1.0), Reading::Echo(0.03), Reading::NoEcho] {
            let b = Bands::new(reading, CS).unwrap();
            let f = b.fixed(t.scale);
            for k in 0..2000 {
                let (u, v) = (k as f32 * 0.00107, (k % 37) as f32 * 0.0093 - 0.17);
                let d = crate::pose::sqrt(u * u + v * v);
                let near_edge = |e: f32| (d * d - e).abs() < 4e-6 * (1.0 + d);
                if near_edge(b.free) || near_edge(b.occupied) {
                    continue;
                }
                let (ui, vi) = (t.fixed_point(u), t.fixed_point(v));
                let want = b.occupancy(u * u + v * v, t.lookup(ui, vi));
                assert_eq!(f.occupancy(ui, vi, &t), want, "{reading:?} ({u}, {v})");
            }
        }
    }
}
