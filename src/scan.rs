//! A whole scan in one call: `N` beams of one pattern fanned out from one
//! sensor pose (a 2-D laser: 180 beams 1° apart, say).
//!
//! The per-scan work is shared: the pose, the map and the pattern are
//! checked once, and the beams' headings are stepped by one rotation
//! (`(sin, cos)` of the increment, complex multiplication) instead of one
//! [`sincos`] per beam, recomputed exactly every [`RESYNC_BEAMS`] beams so
//! that the rotation's rounding (about `k · 6e-8` after `k` steps) stays
//! below `4e-6` of a radian. A beam marked [`Measurement::Skip`] costs that
//! beam only.
//!
//! With [`ScanFusion::OncePerCell`] ([`GridViewMut::update_scan_with`])
//! each map cell the scan covers is fused at most once, with the evidence
//! of the beams that cover it combined first (an echo beats a
//! pass-through; within a class the beams' footprints add, Eq. 1 of the
//! scan's whole field of view: see `docs/LASER.md`).
//!
//! Beam `k` points along `sensor.theta + start + k · increment`. CARMEN's
//! `FLASER` convention, for example, is `start = −π/2` and `increment =
//! π / n` (180 beams) or `π / (n − 1)` (361 beams) from the laser's heading.

use crate::cell::Cell;
use crate::classify::Reading;
use crate::grid::GridViewMut;
use crate::pattern::AsPattern;
use crate::pose::{add_angles, sincos};
use crate::update::{
    CellSet, Outcome, Update, apply_rotated, check_cell_size, check_extent, collect_beam,
    fuse_collected,
};
use crate::{Error, Measurement, Pose};

/// Beams between two exact [`sincos`] of the stepped heading.
pub const RESYNC_BEAMS: usize = 64;

/// What one scan did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ScanUpdate {
    /// Map cells given evidence (cells of the cone classified free or occupied),
    /// summed over the beams: a cell seen by two beams counts twice (once
    /// under [`ScanFusion::OncePerCell`], which fuses each cell once), and a
    /// cell already on the clamp bound the evidence pushes against counts
    /// though its value does not change. Not the number of cells changed.
    pub updated: usize,
    /// Cells skipped because they were off the map, summed over the beams.
    pub off_map: usize,
    /// Beams that saw nothing within range (the whole cone free).
    pub no_echo: usize,
    /// Beams whose "no return" was trusted up to a shorter range.
    pub free_up_to: usize,
    /// Beams below the minimum range, ignored.
    pub ignored: usize,
    /// Beams skipped ([`Measurement::Skip`], or a no return under
    /// [`crate::NoEcho::Ignore`]).
    pub skipped: usize,
}

/// One entry of a single-pass scan's list of covered cells
/// ([`OnePassScratch`]): a map cell's index and its combined evidence.
/// 8 bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellSlot {
    pub(crate) key: u32,
    pub(crate) value: f32,
}

impl CellSlot {
    /// An unused entry (any value will do: the list is never read past
    /// what the scan wrote).
    pub const EMPTY: CellSlot = CellSlot {
        key: u32::MAX,
        value: 0.0,
    };
}

/// The caller's memory for a single-pass scan ([`ScanFusion::OncePerCell`]):
/// `index`, one `u32` per map cell (4 bytes a cell, at least the map's
/// width × height; any contents: it is never read before it is checked,
/// and never needs clearing), and `cells`, one [`CellSlot`] (8 bytes) per
/// distinct cell a scan may cover (a scan that covers more is
/// [`Error::ScanScratchFull`], with the map unchanged). Both can be
/// `static`s, fields or, on a host, `Vec`s. For the 30 m, 360-beam room
/// scan of `docs/LASER.md` on its 800 × 480 map at 5 cm: 1,536,000 bytes
/// of index and 341,529 covered cells, 2,732,232 bytes of list.
#[derive(Debug)]
pub struct OnePassScratch<'s> {
    pub(crate) index: &'s mut [u32],
    pub(crate) cells: &'s mut [CellSlot],
}

impl<'s> OnePassScratch<'s> {
    /// The scratch of `index` (one entry per map cell) and `cells` (one
    /// per distinct covered cell).
    pub const fn new(index: &'s mut [u32], cells: &'s mut [CellSlot]) -> Self {
        OnePassScratch { index, cells }
    }
}

/// How [`GridViewMut::update_scan_with`] fuses the beams of a scan.
#[derive(Debug)]
#[non_exhaustive]
pub enum ScanFusion<'s> {
    /// Every beam on its own, in order, as [`GridViewMut::update_scan`]:
    /// a cell that `k` beams cover gets Eq. 5 `k` times. No scratch.
    PerBeam,
    /// Each map cell the scan covers is fused (Eq. 5) at most once, with
    /// the beams' evidence combined by the rule "hits first, footprints
    /// add": a cell some beam classifies occupied takes only the evidence
    /// of the beams that hit it, otherwise that of the pass-throughs; within
    /// that class the beams' covered fractions of the cell (Eq. 1: `1 −
    /// 2·Occup0`) add, capped at the whole cell, before the trust floors
    /// (Eq. 3). A cell that one beam alone covers gets exactly the bits
    /// of the per-beam path.
    ///
    /// Work: the per-beam walk of every visited cell, plus one sparse-set
    /// look-up per visited cell (two loads, two comparisons) and one fuse
    /// per distinct cell (instead of one per visited cell that carries
    /// evidence); nothing per map cell. The memory is the caller's
    /// ([`OnePassScratch`]).
    OncePerCell(OnePassScratch<'s>),
}

impl<C: Cell> GridViewMut<'_, C> {
    /// Apply one scan: `readings[k]` from a beam of `pattern` at the
    /// sensor's position, heading `sensor.theta + start + k · increment`
    /// (radians).
    ///
    /// Every input is checked before any cell changes. Work: the beams'
    /// single updates, plus one [`sincos`] per [`RESYNC_BEAMS`] beams.
    ///
    /// # Errors
    /// [`Error::Beam`] for the first beam whose reading is NaN, infinite
    /// or negative, with its index and [`Fault`](crate::Fault)
    /// ([`Error::cause`] gives the plain [`Error::NonFinite`] or
    /// [`Error::NegativeRange`]); [`Error::NonFinite`] for a NaN/∞ pose or
    /// angle, or for beam headings that leave `f32` (`sensor.theta + start`,
    /// or the last beam's, infinite although each term is finite); [`Error::NotPlaced`], [`Error::CellSizeMismatch`],
    /// [`Error::CoordinateOutOfRange`], [`Error::UnrepresentableClamp`],
    /// [`Error::PoseOffMap`] if the sensor
    /// is outside the map. The map is unchanged on error.
    ///
    /// # Examples
    /// ```
    /// use cpm::{FieldOfView, Geometry, Grid, Measurement, Pattern, Pose};
    /// let beam = FieldOfView::new(5.0, 1f32.to_radians(), 0.0)?;
    /// let p: Pattern<512> = Pattern::new(&beam, 0.1, 1)?;
    /// let mut map: Grid<100, 100> = Grid::new(Geometry::new(0.1, 0.0, 0.0)?);
    /// // 181 beams over 180°, one of them flagged bad by the driver.
    /// let mut ranges = [Measurement::Range(3.0); 181];
    /// ranges[40] = Measurement::Skip;
    /// let step = 1f32.to_radians();
    /// let r = map.update_scan(&p, Pose::new(5.0, 5.0, 0.0), -90f32.to_radians(), step, &ranges)?;
    /// assert_eq!(r.skipped, 1);
    /// // Straight ahead, 3 m out: the wall.
    /// assert!(map.probability_at(7.95, 5.0).unwrap() > 0.7); // the cell 3 m ahead
    /// assert!(map.probability_at(6.5, 5.0).unwrap() < 0.5); // before it: free
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn update_scan<P: AsPattern + ?Sized, M: Into<Measurement> + Copy>(
        &mut self,
        pattern: &P,
        sensor: Pose,
        start: f32,
        increment: f32,
        readings: &[M],
    ) -> Result<ScanUpdate, Error> {
        let pattern = pattern.pattern_ref();
        self.scan::<false, M>(&pattern, sensor, (start, increment), readings, None)
    }

    /// [`GridViewMut::update_scan`], the beams fused as `fusion` says:
    /// [`ScanFusion::PerBeam`] is `update_scan` itself;
    /// [`ScanFusion::OncePerCell`] fuses each map cell the scan covers at
    /// most once (its docs give the rule), and its [`ScanUpdate::updated`]
    /// counts distinct cells. `angles` is `(start, increment)`.
    ///
    /// Work with `OncePerCell`: the beams' walks as in `update_scan`, one
    /// sparse-set look-up per visited cell, one Eq. 5 per distinct cell;
    /// state: the caller's [`OnePassScratch`], nothing else.
    ///
    /// # Errors
    /// As [`GridViewMut::update_scan`], and with `OncePerCell`:
    /// [`Error::ScanScratchFull`] if the scan covers more distinct cells
    /// than the scratch's list holds, [`Error::InvalidDimensions`] if its
    /// index is shorter than the map or the map has `2^32` cells or more
    /// (the scratch keeps `u32` cell indices). The map is unchanged on
    /// error.
    ///
    /// # Examples
    /// ```
    /// use cpm::{CellSlot, FieldOfView, Geometry, Grid, OnePassScratch, Pattern, Pose, ScanFusion};
    /// let beam = FieldOfView::new(5.0, 1f32.to_radians(), 0.0)?;
    /// let p: Pattern<512> = Pattern::new(&beam, 0.1, 1)?;
    /// let mut map: Grid<100, 100> = Grid::new(Geometry::new(0.1, 0.0, 0.0)?);
    /// let ranges = [3.0f32; 181];
    /// // 4 bytes a map cell, 8 a covered cell (room for 4096 of them).
    /// let mut index = [0u32; 100 * 100];
    /// let mut cells = [CellSlot::EMPTY; 4096];
    /// let step = 1f32.to_radians();
    /// let pose = Pose::new(5.0, 5.0, 0.0);
    /// let once = ScanFusion::OncePerCell(OnePassScratch::new(&mut index, &mut cells));
    /// let r = map.update_scan_with(&p, pose, (-90f32.to_radians(), step), &ranges, once)?;
    /// assert!(map.probability_at(7.95, 5.0).unwrap() > 0.7); // the wall, 3 m ahead
    /// // Each cell once: no more fuses than cells changed from 0.5.
    /// let changed = map.cells().iter().filter(|&&c| c != 0.5).count();
    /// assert!(r.updated >= changed && r.updated <= changed + 200);
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn update_scan_with<P: AsPattern + ?Sized, M: Into<Measurement> + Copy>(
        &mut self,
        pattern: &P,
        sensor: Pose,
        (start, increment): (f32, f32),
        readings: &[M],
        fusion: ScanFusion<'_>,
    ) -> Result<ScanUpdate, Error> {
        let pattern = pattern.pattern_ref();
        match fusion {
            ScanFusion::PerBeam => {
                self.scan::<false, M>(&pattern, sensor, (start, increment), readings, None)
            }
            ScanFusion::OncePerCell(scratch) => self.scan::<true, M>(
                &pattern,
                sensor,
                (start, increment),
                readings,
                Some(CellSet::new(scratch)),
            ),
        }
    }

    /// The scan: with `ONCE` the beams' cells collected into `set` and
    /// fused once each after the last beam, without it each beam fused as
    /// it comes (`set` unused: a separate copy, so that `update_scan`'s
    /// code is the per-beam loop alone).
    #[inline(always)]
    fn scan<const ONCE: bool, M: Into<Measurement> + Copy>(
        &mut self,
        pattern: &crate::pattern::PatternRef<'_>,
        sensor: Pose,
        (start, increment): (f32, f32),
        readings: &[M],
        mut set: Option<CellSet<'_>>,
    ) -> Result<ScanUpdate, Error> {
        sensor.check()?;
        if !start.is_finite() || !increment.is_finite() {
            return Err(Error::NonFinite);
        }
        check_cell_size(pattern, self)?;
        check_extent(self)?;
        for (k, &m) in readings.iter().enumerate() {
            Reading::new(m, &pattern.meta.fov).map_err(|e| Error::at_beam(k, e))?;
        }
        self.layout()
            .cell_of(sensor.x, sensor.y)
            .ok_or(Error::PoseOffMap)?;
        let first = sensor.theta + start;
        check_headings(first, increment, readings.len())?;
        let n_cells = if ONCE { self.cells_mut().len() } else { 0 };
        if ONCE {
            let short = set.as_ref().is_none_or(|s| s.map_cells() < n_cells);
            if u32::try_from(n_cells).is_err() || short {
                return Err(Error::InvalidDimensions);
            }
        }

        let step = sincos(increment);
        let mut rotation = (0.0, 1.0);
        let mut total = ScanUpdate::default();
        for (k, &m) in readings.iter().enumerate() {
            // Checked above; cannot fail.
            let Ok(reading) = Reading::new(m, &pattern.meta.fov) else {
                continue;
            };
            let theta = first + k as f32 * increment;
            rotation = if k % RESYNC_BEAMS == 0 {
                sincos(theta)
            } else {
                add_angles(rotation, step)
            };
            let beam = Pose::new(sensor.x, sensor.y, theta);
            let u = match set.as_mut() {
                Some(set) if ONCE => {
                    let layout = *self.layout();
                    let cells = (&layout, n_cells);
                    match collect_beam(pattern, cells, &beam, rotation, reading, set) {
                        Ok(u) => u,
                        // Nothing fused yet: the map is as it was.
                        Err(_) => {
                            return Err(Error::ScanScratchFull {
                                capacity: set.capacity(),
                            });
                        }
                    }
                }
                _ => apply_rotated(pattern, self, &beam, rotation, reading),
            };
            total.add(&u);
        }
        if ONCE && let Some(set) = set.as_mut() {
            total.updated = fuse_collected(pattern, self, set);
        }
        Ok(total)
    }
}

impl ScanUpdate {
    /// Count one beam's update.
    fn add(&mut self, u: &Update) {
        self.updated += u.updated;
        self.off_map += u.off_map;
        match u.outcome {
            Outcome::NoEcho => self.no_echo += 1,
            Outcome::FreeUpTo => self.free_up_to += 1,
            Outcome::BelowMinRange => self.ignored += 1,
            Outcome::Skipped => self.skipped += 1,
            _ => {}
        }
    }
}

/// `Ok` if every beam's heading `first + k · increment`, `k < n`, is
/// finite: it is if the first and the last are, since `k · increment` and
/// the rounded sum are monotone in `k`, so every heading lies between the
/// two ends. Without this check an overflowing heading (a finite
/// `sensor.theta + start` beyond `f32::MAX`, say) would reach each beam as
/// an infinite angle and drop it without a count.
fn check_headings(first: f32, increment: f32, n: usize) -> Result<(), Error> {
    let last = first + n.saturating_sub(1) as f32 * increment;
    if n > 0 && !(first.is_finite() && last.is_finite()) {
        return Err(Error::NonFinite);
    }
    Ok(())
}

impl<const W: usize, const H: usize, C: Cell> crate::Grid<W, H, C> {
    /// Apply one scan; see [`GridViewMut::update_scan`].
    ///
    /// # Errors
    /// As [`GridViewMut::update_scan`]; the map is unchanged on error.
    pub fn update_scan<P: AsPattern + ?Sized, M: Into<Measurement> + Copy>(
        &mut self,
        pattern: &P,
        sensor: Pose,
        start: f32,
        increment: f32,
        readings: &[M],
    ) -> Result<ScanUpdate, Error> {
        self.view_mut()
            .update_scan(pattern, sensor, start, increment, readings)
    }

    /// Apply one scan, the beams fused as `fusion` says; see
    /// [`GridViewMut::update_scan_with`].
    ///
    /// # Errors
    /// As [`GridViewMut::update_scan_with`]; the map is unchanged on error.
    pub fn update_scan_with<P: AsPattern + ?Sized, M: Into<Measurement> + Copy>(
        &mut self,
        pattern: &P,
        sensor: Pose,
        angles: (f32, f32),
        readings: &[M],
        fusion: ScanFusion<'_>,
    ) -> Result<ScanUpdate, Error> {
        self.view_mut()
            .update_scan_with(pattern, sensor, angles, readings, fusion)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::{FieldOfView, Geometry, Grid, Pattern};
    use std::boxed::Box;

    fn beam() -> Pattern<2048> {
        let fov = FieldOfView::new(6.0, 1f32.to_radians(), 0.0).unwrap();
        Pattern::new(&fov, 0.1, 1).unwrap()
    }

    /// The scan equals the beams applied one by one with their own
    /// `sincos`, but for cells within rounding of the lattice ties.
    #[test]
    fn scan_equals_its_beams() {
        let p = beam();
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut a: Box<Grid<160, 160>> = Box::new(Grid::new(g));
        let mut b: Box<Grid<160, 160>> = Box::new(Grid::new(g));
        let sensor = Pose::new(8.03, 7.91, 0.37);
        let ranges: [f32; 361] =
            core::array::from_fn(|k| 2.0 + 3.5 * libm::fabsf(libm::sinf(k as f32 * 0.05)));
        let (start, inc) = (-core::f32::consts::FRAC_PI_2, core::f32::consts::PI / 360.0);
        let r = a.update_scan(&p, sensor, start, inc, &ranges).unwrap();
        let mut updated = 0;
        for (k, &s) in ranges.iter().enumerate() {
            let pose = Pose::new(sensor.x, sensor.y, sensor.theta + start + k as f32 * inc);
            updated += b.update(&p, pose, s).unwrap().updated;
        }
        let differ = a
            .cells()
            .iter()
            .zip(b.cells())
            .filter(|(x, y)| x != y)
            .count();
        let touched = a.cells().iter().filter(|&&x| x != 0.5).count();
        assert!(touched > 1000, "{touched}");
        assert!(
            differ * 200 <= touched,
            "{differ} of {touched} cells differ"
        );
        let diff = r.updated.abs_diff(updated);
        assert!(diff * 200 <= updated, "{} vs {updated}", r.updated);
    }

    /// One bad range rejects the scan and changes nothing; the same beam
    /// marked `Skip` costs that beam only.
    #[test]
    fn a_bad_beam_costs_one_beam_when_skipped() {
        let p = beam();
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut map: Box<Grid<120, 120>> = Box::new(Grid::new(g));
        let sensor = Pose::new(6.0, 6.0, 0.0);
        let mut ranges = [Measurement::Range(4.0); 180];
        ranges[90] = Measurement::Range(f32::NAN);
        let step = 1f32.to_radians();
        let before = map.cells().to_vec();
        assert_eq!(
            map.update_scan(&p, sensor, -1.5, step, &ranges),
            Err(Error::Beam {
                index: 90,
                fault: crate::Fault::NonFinite
            })
        );
        assert_eq!(map.cells(), &before[..]);
        ranges[90] = Measurement::Skip;
        let r = map.update_scan(&p, sensor, -1.5, step, &ranges).unwrap();
        assert_eq!(r.skipped, 1);
        assert!(r.updated > 0);
        assert_eq!(
            map.update_scan(&p, sensor, f32::NAN, step, &ranges),
            Err(Error::NonFinite)
        );
        assert_eq!(
            map.update_scan(&p, Pose::new(-1.0, 6.0, 0.0), 0.0, step, &ranges),
            Err(Error::PoseOffMap)
        );
    }

    /// Headings that leave `f32` although every input is finite are
    /// refused before any cell changes; never a scan of dropped beams.
    #[test]
    fn overflowing_headings_are_refused() {
        let p = beam();
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        let mut map: Box<Grid<120, 120>> = Box::new(Grid::new(g));
        let ranges = [Measurement::Range(4.0); 180];
        let before = map.cells().to_vec();
        let big = Pose::new(6.0, 6.0, f32::MAX);
        // theta + start overflows.
        assert_eq!(
            map.update_scan(&p, big, f32::MAX, 0.01, &ranges),
            Err(Error::NonFinite)
        );
        // The first heading is finite, a later one overflows.
        assert_eq!(
            map.update_scan(&p, Pose::new(6.0, 6.0, 0.0), 0.0, f32::MAX / 100.0, &ranges),
            Err(Error::NonFinite)
        );
        assert_eq!(
            map.update_scan(&p, big, 0.0, f32::MAX / 100.0, &ranges),
            Err(Error::NonFinite)
        );
        assert_eq!(map.cells(), &before[..]);
        // Negative side too.
        let low = Pose::new(6.0, 6.0, -f32::MAX);
        assert_eq!(
            map.update_scan(&p, low, -f32::MAX, 0.01, &ranges),
            Err(Error::NonFinite)
        );
        assert_eq!(map.cells(), &before[..]);
        // An empty scan has no heading to overflow; finite ends go through,
        // and every beam is accounted for.
        let none: [Measurement; 0] = [];
        assert!(map.update_scan(&p, big, f32::MAX, 0.01, &none).is_ok());
        let r = map
            .update_scan(
                &p,
                Pose::new(6.0, 6.0, 0.0),
                -1.5,
                1f32.to_radians(),
                &ranges,
            )
            .unwrap();
        assert!(r.updated > 0 && r.skipped == 0);
    }
}
