//! Map quality against ground truth.
//!
//! How good is a map? [`assess`] compares every cell with what is really
//! there ([`Truth`]) and returns the confusion counts and two proper scores
//! ([`Quality`]). From them:
//!
//! - **coverage**: the share of the free space that the map knows (as free
//!   or as occupied);
//! - **accuracy**: the share of the map's known cells whose class is right;
//! - **obstacle precision** and **recall**: of the cells the map calls
//!   occupied, the share that are; of the occupied cells, the share the map
//!   calls occupied;
//! - the **Brier score**, mean `(p − truth)²` over all cells (0 perfect,
//!   0.25 for a map that knows nothing, 1 for certain and wrong), and the
//!   **log-loss**, the mean of `−log₂ p(truth)` in bits (1 bit for unknown).
//!   Both are proper scores: a map scores best by reporting its true
//!   belief, so a map cannot improve them by being over-confident.
//!
//! A cell is *known occupied* when `p >= occupied_at` and *known free* when
//! `p <= free_at` ([`Thresholds`]). Cells whose truth is [`Truth::Ignored`]
//! (inside solid obstacles, outside the arena) are left out of every figure.
//!
//! no_std, no allocation: the truth is a caller's slice in the map's
//! row-major order. Cost: O(W·H), one compare or two per cell plus one
//! `expf` and one `log2f` per cell for the scores, accumulated in f64
//! (software floating point on a Cortex-M; this is an evaluation tool, not
//! an update-path one).

use core::fmt;

use crate::bayes;
use crate::grid::AsGrid;
use crate::{Clamp, Error};

/// What a cell really is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Truth {
    /// Nothing in it.
    Free,
    /// An obstacle overlaps it.
    Occupied,
    /// Left out of the assessment: no sensor can tell (the inside of a solid
    /// obstacle, the far side of the arena's walls).
    Ignored,
}

/// When a cell counts as known: occupied at `p >= occupied_at`, free at
/// `p <= free_at`, unknown in between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// Lowest probability read as occupied.
    pub occupied_at: f32,
    /// Highest probability read as free.
    pub free_at: f32,
}

impl Thresholds {
    /// `p >= 0.7` occupied, `p <= 0.3` free: the thresholds the crate's
    /// scenario tests and the demonstration state their figures at.
    pub const DEFAULT: Thresholds = Thresholds {
        occupied_at: 0.7,
        free_at: 0.3,
    };
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds::DEFAULT
    }
}

/// The confusion counts and scores of one map against its truth.
///
/// `free_as_*` count the cells that are really free by what the map says of
/// them, `occupied_as_*` the cells that are really occupied. 80 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Quality {
    /// Free cells the map calls free.
    pub free_as_free: usize,
    /// Free cells the map does not know.
    pub free_as_unknown: usize,
    /// Free cells the map calls occupied.
    pub free_as_occupied: usize,
    /// Occupied cells the map calls free.
    pub occupied_as_free: usize,
    /// Occupied cells the map does not know.
    pub occupied_as_unknown: usize,
    /// Occupied cells the map calls occupied.
    pub occupied_as_occupied: usize,
    /// Sum over assessed cells of `(p − truth)²`.
    brier_sum: f64,
    /// Sum over assessed cells of `−log₂ p(truth)`, with `p` held in the
    /// paper's bounds so that one certain mistake costs at most 19.9 bits.
    log_loss_sum: f64,
}

impl Quality {
    /// Cells assessed (free or occupied in truth).
    pub fn cells(&self) -> usize {
        self.free_cells() + self.occupied_cells()
    }

    /// Cells that are really free.
    pub fn free_cells(&self) -> usize {
        self.free_as_free + self.free_as_unknown + self.free_as_occupied
    }

    /// Cells that are really occupied.
    pub fn occupied_cells(&self) -> usize {
        self.occupied_as_free + self.occupied_as_unknown + self.occupied_as_occupied
    }

    /// Share of the free cells that the map knows (calls free or occupied).
    /// `None` if there are no free cells.
    pub fn coverage(&self) -> Option<f32> {
        ratio(self.free_as_free + self.free_as_occupied, self.free_cells())
    }

    /// Share of the known cells whose class is right. `None` if the map
    /// knows nothing.
    pub fn accuracy(&self) -> Option<f32> {
        let right = self.free_as_free + self.occupied_as_occupied;
        let known = right + self.free_as_occupied + self.occupied_as_free;
        ratio(right, known)
    }

    /// Share of the cells the map calls occupied that are occupied. `None`
    /// if it calls none occupied.
    pub fn precision(&self) -> Option<f32> {
        ratio(
            self.occupied_as_occupied,
            self.occupied_as_occupied + self.free_as_occupied,
        )
    }

    /// Share of the occupied cells that the map calls occupied. `None` if
    /// nothing is occupied.
    pub fn recall(&self) -> Option<f32> {
        ratio(self.occupied_as_occupied, self.occupied_cells())
    }

    /// Mean Brier score over the assessed cells: 0 is perfect, 0.25 knows
    /// nothing. `None` if no cell was assessed.
    pub fn brier(&self) -> Option<f32> {
        mean(self.brier_sum, self.cells())
    }

    /// Mean log-loss in bits per assessed cell: 0 is perfect, 1 knows
    /// nothing. `None` if no cell was assessed.
    pub fn log_loss(&self) -> Option<f32> {
        mean(self.log_loss_sum, self.cells())
    }
}

fn ratio(num: usize, den: usize) -> Option<f32> {
    if den == 0 {
        None
    } else {
        Some((num as f64 / den as f64) as f32)
    }
}

fn mean(sum: f64, n: usize) -> Option<f32> {
    if n == 0 {
        None
    } else {
        Some((sum / n as f64) as f32)
    }
}

impl fmt::Display for Quality {
    /// One line: coverage, accuracy, precision, recall (percent), Brier,
    /// log-loss. A figure without a denominator prints as `-`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pct = |x: Option<f32>, f: &mut fmt::Formatter<'_>| match x {
            Some(v) => write!(f, "{:5.1}%", 100.0 * v),
            None => write!(f, "{:>6}", "-"),
        };
        f.write_str("coverage ")?;
        pct(self.coverage(), f)?;
        f.write_str("  accuracy ")?;
        pct(self.accuracy(), f)?;
        f.write_str("  precision ")?;
        pct(self.precision(), f)?;
        f.write_str("  recall ")?;
        pct(self.recall(), f)?;
        match (self.brier(), self.log_loss()) {
            (Some(b), Some(l)) => write!(f, "  brier {b:.4}  log-loss {l:.3} bit"),
            _ => f.write_str("  brier -  log-loss -"),
        }
    }
}

/// Assess `map` against `truth`, one [`Truth`] per cell in the map's
/// row-major order (`iy · width + ix`).
///
/// The map is read as everywhere else in the crate: stored probabilities held
/// in the map's own bounds, NaN as unknown.
///
/// # Errors
/// - [`Error::InvalidDimensions`] if `truth.len()` is not the map's number
///   of cells;
/// - [`Error::NonFinite`] / [`Error::InvalidProbability`] for thresholds
///   that are NaN or not `0 <= free_at < 0.5 < occupied_at <= 1`.
///
/// # Examples
/// ```
/// use cpm::quality::{assess, Thresholds, Truth};
/// use cpm::{Clamp, Geometry, GridView};
/// // Five cells: free, unknown, occupied, occupied, and one never seen.
/// let cells = [0.01, 0.5, 0.99, 0.9, 0.5];
/// let map = GridView::from_slice(&cells, 5, 1, Geometry::new(0.1, 0.0, 0.0)?, Clamp::PAPER)?;
/// use Truth::*;
/// let truth = [Free, Free, Occupied, Free, Ignored];
/// let q = assess(&map, &truth, Thresholds::DEFAULT)?;
/// assert_eq!((q.free_cells(), q.occupied_cells()), (3, 1));
/// let near = |x: Option<f32>, y: f32| (x.unwrap() - y).abs() < 1e-6;
/// assert!(near(q.coverage(), 2.0 / 3.0)); // two of three free cells known…
/// assert!(near(q.accuracy(), 2.0 / 3.0)); // …one of them wrongly occupied
/// assert!(near(q.precision(), 0.5));
/// assert!(near(q.recall(), 1.0));
/// // The unknown cell scores 0.25 (Brier) and 1 bit (log-loss).
/// let brier = (0.01f32.powi(2) + 0.25 + 0.01f32.powi(2) + 0.9f32.powi(2)) / 4.0;
/// assert!(near(q.brier(), brier));
/// assert!(assess(&map, &truth[..4], Thresholds::DEFAULT).is_err());
/// # Ok::<(), cpm::Error>(())
/// ```
pub fn assess<C: crate::Cell, G: AsGrid<C> + ?Sized>(
    map: &G,
    truth: &[Truth],
    thresholds: Thresholds,
) -> Result<Quality, Error> {
    let Thresholds {
        occupied_at,
        free_at,
    } = thresholds;
    bayes::check_probability(occupied_at)?;
    bayes::check_probability(free_at)?;
    if !(free_at < 0.5 && occupied_at > 0.5) {
        return Err(Error::InvalidProbability);
    }
    let map = map.as_grid();
    let cells = map.cells();
    if truth.len() != cells.len() {
        return Err(Error::InvalidDimensions);
    }
    let (lo, hi) = (
        f64::from(Clamp::PAPER.lower()),
        f64::from(Clamp::PAPER.upper()),
    );
    let mut q = Quality::default();
    // In the view's order (row by row), which is the buffer's for a fixed
    // grid and the window's for a rolling map.
    for ((_, _, p), &t) in map.iter().zip(truth) {
        if t == Truth::Ignored {
            continue;
        }
        let occupied = t == Truth::Occupied;
        match (occupied, p >= occupied_at, p <= free_at) {
            (false, true, _) => q.free_as_occupied += 1,
            (false, false, true) => q.free_as_free += 1,
            (false, false, false) => q.free_as_unknown += 1,
            (true, true, _) => q.occupied_as_occupied += 1,
            (true, false, true) => q.occupied_as_free += 1,
            (true, false, false) => q.occupied_as_unknown += 1,
        }
        let p = f64::from(p);
        let target = if occupied { 1.0 } else { 0.0 };
        q.brier_sum += (p - target) * (p - target);
        // p(truth), held in the paper's bounds; `1 − p` is exact in f64 for
        // an f32 `p`, so there is no cancellation near 1.
        let p = p.max(lo).min(hi);
        let p_truth = if occupied { p } else { 1.0 - p };
        q.log_loss_sum -= libm::log2(p_truth);
    }
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Geometry, GridView};

    fn view(cells: &[f32]) -> GridView<'_> {
        let g = Geometry::new(0.1, 0.0, 0.0).unwrap();
        GridView::from_slice(cells, cells.len(), 1, g, Clamp::PAPER).unwrap()
    }

    const TRUTH: [Truth; 4] = [Truth::Free, Truth::Free, Truth::Occupied, Truth::Occupied];

    #[test]
    fn a_map_that_knows_nothing_scores_a_quarter_and_one_bit() {
        let cells = [0.5; 4];
        let q = assess(&view(&cells), &TRUTH, Thresholds::DEFAULT).unwrap();
        assert_eq!(q.coverage(), Some(0.0));
        assert_eq!(q.accuracy(), None);
        assert_eq!(q.precision(), None);
        assert_eq!(q.recall(), Some(0.0));
        assert_eq!(q.brier(), Some(0.25));
        assert!((q.log_loss().unwrap() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn certain_and_right_beats_unsure_and_right_beats_certain_and_wrong() {
        let (lo, hi) = (Clamp::PAPER.lower(), Clamp::PAPER.upper());
        let right = [lo, lo, hi, hi];
        let unsure = [0.3, 0.3, 0.7, 0.7];
        let wrong = [hi, hi, lo, lo];
        let score = |c: &[f32]| assess(&view(c), &TRUTH, Thresholds::DEFAULT).unwrap();
        let (r, u, w) = (score(&right), score(&unsure), score(&wrong));
        assert_eq!(r.accuracy(), Some(1.0));
        assert_eq!(w.accuracy(), Some(0.0));
        assert!(r.brier().unwrap() < 1e-11 && r.log_loss().unwrap() < 2e-6);
        assert!(r.brier() < u.brier() && u.brier() < w.brier());
        assert!(r.log_loss() < u.log_loss() && u.log_loss() < w.log_loss());
        // One certain mistake costs about log2(1e6) bits, not infinity: the
        // bounds as f32 store them.
        let cost = -(libm::log2(f64::from(lo)) + libm::log2(1.0 - f64::from(hi))) / 2.0;
        assert!((cost - 19.92).abs() < 0.01, "{cost}");
        assert!((f64::from(w.log_loss().unwrap()) - cost).abs() < 1e-5);
        assert!((w.brier().unwrap() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn corrupt_cells_are_unknown_and_ignored_cells_are_left_out() {
        let cells = [f32::NAN, -20.0, 20.0, f32::INFINITY];
        // NaN reads as unknown, ±∞ and other foreign values as the bounds.
        let truth = [Truth::Free, Truth::Ignored, Truth::Ignored, Truth::Occupied];
        let q = assess(&view(&cells), &truth, Thresholds::DEFAULT).unwrap();
        assert_eq!(q.cells(), 2);
        assert_eq!(q.free_as_unknown, 1);
        assert_eq!(q.occupied_as_occupied, 1);
        assert!(q.brier().unwrap().is_finite() && q.log_loss().unwrap().is_finite());
    }

    #[test]
    fn bad_thresholds_and_sizes_are_errors() {
        let cells = [0.5; 4];
        let m = view(&cells);
        let t = |occupied_at, free_at| Thresholds {
            occupied_at,
            free_at,
        };
        assert_eq!(assess(&m, &TRUTH, t(f32::NAN, 0.3)), Err(Error::NonFinite));
        assert_eq!(
            assess(&m, &TRUTH, t(0.7, 0.5)),
            Err(Error::InvalidProbability)
        );
        assert_eq!(
            assess(&m, &TRUTH, t(0.5, 0.3)),
            Err(Error::InvalidProbability)
        );
        assert_eq!(
            assess(&m, &TRUTH, t(1.5, 0.3)),
            Err(Error::InvalidProbability)
        );
        assert_eq!(
            assess(&m, &TRUTH[..3], Thresholds::DEFAULT),
            Err(Error::InvalidDimensions)
        );
    }
}
