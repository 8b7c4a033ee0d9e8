//! The iterative Bayes rule (Eq. 4–6) and its clamp, in log-odds.
//!
//! Eq. 5 multiplies odds: `o' = o(reading) · o(prior)` with `o(p) = p / (1 - p)`.
//! Taking logarithms turns that product into a sum, so a cell stores its
//! *log-odds* `L = ln(p / (1 - p))` and one update is one addition and a clamp:
//!
//! ```text
//! L' = clamp(L + l, lo, hi)        l = ln(Occup(c|S) / (1 - Occup(c|S)))
//! ```
//!
//! This is exactly Eq. 5 followed by the paper's clamp of `p'` into
//! `[lower, upper]` (the logarithm is monotonic, so clamping `L'` into
//! `[ln o(lower), ln o(upper)]` is the same clamp), and a merge of two maps
//! (Eq. 6) is the same sum cell by cell. `L = 0` is `p = 0.5`, so all-zero
//! memory is an unknown map.
//!
//! Readings of exactly 0 or 1 have infinite log-odds; they are stored as
//! `∓`[`LOG_ODDS_LIMIT`], which is larger than any clamp interval is wide, so
//! such a reading drives the cell to the bound, as Eq. 5 with a clamp does
//! (`p' = 0` or `1`, clamped), and never produces NaN or infinity.
//!
//! Accuracy: the API's probabilities agree with Eq. 5 evaluated in exact
//! arithmetic to within f32 rounding of the log-odds sum (about `1e-7 · |L|`
//! in `L`, i.e. a relative error below `2e-6` in `p` and `1 - p` inside the
//! paper's clamp), checked against an f64 evaluation of Eq. 4 in
//! `tests/bayes.rs`.

use crate::Error;

/// The log-odds used for a probability of exactly 0 (negated) or 1.
///
/// Any clamp interval admitted by [`Clamp::new`] is narrower than this, so a
/// certain reading always reaches the bound in one step.
pub const LOG_ODDS_LIMIT: f32 = 256.0;

/// The paper's clamp bound: cells stay inside `[1e-6, 1 - 1e-6]`.
pub const PAPER_LOWER: f32 = 1e-6;

/// `ln(1e-6 / (1 - 1e-6))`, the log-odds of [`PAPER_LOWER`] rounded to f32.
const PAPER_LOWER_LOG_ODDS: f32 = -13.815_51;

/// The log-odds `ln(p / (1 - p))` of a probability.
///
/// `0` and `1` map to `∓`[`LOG_ODDS_LIMIT`]; values in between are computed
/// as `ln p − ln(1 − p)` (`log1pf` keeps small `p` accurate to an ulp or two).
///
/// # Errors
/// [`Error::NonFinite`] for NaN, [`Error::InvalidProbability`] outside `[0, 1]`.
///
/// # Examples
/// ```
/// assert_eq!(cpm::log_odds(0.5), Ok(0.0));
/// assert!((cpm::log_odds(0.75)? - 3.0f32.ln()).abs() < 1e-6);
/// assert_eq!(cpm::log_odds(0.0), Ok(-cpm::LOG_ODDS_LIMIT));
/// assert!(cpm::log_odds(f32::NAN).is_err());
/// # Ok::<(), cpm::Error>(())
/// ```
pub fn log_odds(p: f32) -> Result<f32, Error> {
    if p.is_nan() {
        return Err(Error::NonFinite);
    }
    if !(0.0..=1.0).contains(&p) {
        return Err(Error::InvalidProbability);
    }
    Ok(log_odds_unchecked(p))
}

/// [`log_odds`] for a `p` already known to be in `[0, 1]`.
pub(crate) fn log_odds_unchecked(p: f32) -> f32 {
    if p <= 0.0 {
        -LOG_ODDS_LIMIT
    } else if p >= 1.0 {
        LOG_ODDS_LIMIT
    } else {
        (libm::logf(p) - libm::log1pf(-p))
            .max(-LOG_ODDS_LIMIT)
            .min(LOG_ODDS_LIMIT)
    }
}

/// The probability `1 / (1 + e^-L)` of a log-odds value.
///
/// Total for finite input (large `|L|` saturates to exactly 0 or 1); NaN in
/// gives NaN out. Cost: one `expf`.
///
/// # Examples
/// ```
/// assert_eq!(cpm::probability(0.0), 0.5);
/// assert!((cpm::probability(3.0f32.ln()) - 0.75).abs() < 1e-6);
/// ```
pub fn probability(l: f32) -> f32 {
    1.0 / (1.0 + libm::expf(-l))
}

/// Eq. 5 evaluated literally on probabilities, then clamped: the reference
/// the log-odds grid is tested against.
///
/// `Occup(c | S¹..Sᵀ) = 1 − (1 + o(reading) · o(prior))⁻¹`, clamped to
/// `clamp`'s bounds. A prior on a bound and a reading of exactly 0 or 1 are
/// fine (`0 · ∞` cannot occur because the prior is clamped first).
///
/// # Errors
/// As [`log_odds`], for either argument.
///
/// # Examples
/// ```
/// use cpm::{bayes_update, Clamp};
/// let c = Clamp::PAPER;
/// // Two independent 0.75 readings: odds 3 · 3 = 9, p = 0.9.
/// assert!((bayes_update(0.75, 0.75, c)? - 0.9).abs() < 1e-6);
/// // 0.5 is the identity.
/// assert_eq!(bayes_update(0.3, 0.5, c)?, 0.3);
/// // A certain reading reaches the bound, never 0 or 1.
/// assert_eq!(bayes_update(0.3, 0.0, c)?, c.lower());
/// # Ok::<(), cpm::Error>(())
/// ```
pub fn bayes_update(prior: f32, reading: f32, clamp: Clamp) -> Result<f32, Error> {
    log_odds(prior)?;
    log_odds(reading)?;
    let prior = prior.max(clamp.lower()).min(clamp.upper());
    let o = (reading / (1.0 - reading)) * (prior / (1.0 - prior));
    let p = if o.is_infinite() {
        1.0
    } else {
        1.0 - 1.0 / (1.0 + o)
    };
    Ok(p.max(clamp.lower()).min(clamp.upper()))
}

/// The interval every cell is kept in, so that a changing world can still
/// change the map (paper §3.3, "implementational considerations").
///
/// Stored as log-odds; 8 bytes. Narrower bounds make the map forget faster:
/// a cell at the upper bound returns to `p < 0.5` after `hi / |l|` free
/// readings of log-odds `l`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clamp {
    lo: f32,
    hi: f32,
}

impl Clamp {
    /// The all-zero clamp of an unplaced grid: every cell is held at 0.5.
    pub(crate) const NONE: Clamp = Clamp { lo: 0.0, hi: 0.0 };

    /// The paper's bounds, `[1e-6, 1 - 1e-6]`.
    pub const PAPER: Clamp = Clamp {
        lo: PAPER_LOWER_LOG_ODDS,
        hi: -PAPER_LOWER_LOG_ODDS,
    };

    /// The widest bounds, `±LOG_ODDS_LIMIT` in log-odds (`p` within about
    /// `1e-111` of 0 and 1, which f32 reads as exactly 0 and 1).
    ///
    /// Not for a robot's map — a cell there could never change again — but
    /// for a team leader's accumulator (see [`crate::exchange`]): it holds the
    /// unclamped sum of up to 18 maps kept in the paper's bounds
    /// (`18 · 13.8 < 256`), and is read through
    /// [`GridView::with_clamp`](crate::GridView::with_clamp).
    pub const WIDEST: Clamp = Clamp {
        lo: -LOG_ODDS_LIMIT,
        hi: LOG_ODDS_LIMIT,
    };

    /// Bounds `[lower, upper]` in log-odds.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN or ±∞, [`Error::InvalidProbability`]
    /// unless `-LOG_ODDS_LIMIT <= lower < 0 < upper <= LOG_ODDS_LIMIT`.
    ///
    /// # Examples
    /// ```
    /// let c = cpm::Clamp::from_log_odds(-4.0, 4.0)?;
    /// assert_eq!(c.fuse(3.0, 3.0), 4.0);
    /// assert!(cpm::Clamp::from_log_odds(-300.0, 4.0).is_err());
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn from_log_odds(lower: f32, upper: f32) -> Result<Self, Error> {
        if !lower.is_finite() || !upper.is_finite() {
            return Err(Error::NonFinite);
        }
        if !((-LOG_ODDS_LIMIT..0.0).contains(&lower) && upper > 0.0 && upper <= LOG_ODDS_LIMIT) {
            return Err(Error::InvalidProbability);
        }
        Ok(Clamp {
            lo: lower,
            hi: upper,
        })
    }

    /// Bounds `[lower, upper]` as probabilities.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN, [`Error::InvalidProbability`] unless
    /// `0 < lower < 0.5 < upper < 1`.
    ///
    /// # Examples
    /// ```
    /// let fast = cpm::Clamp::new(0.01, 0.99)?;
    /// assert!((fast.upper() - 0.99).abs() < 1e-6);
    /// assert!(cpm::Clamp::new(0.6, 0.9).is_err());
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn new(lower: f32, upper: f32) -> Result<Self, Error> {
        if lower.is_nan() || upper.is_nan() {
            return Err(Error::NonFinite);
        }
        if !(lower > 0.0 && lower < 0.5 && upper > 0.5 && upper < 1.0) {
            return Err(Error::InvalidProbability);
        }
        Ok(Clamp {
            lo: log_odds_unchecked(lower),
            hi: log_odds_unchecked(upper),
        })
    }

    /// The symmetric bounds `[lower, 1 - lower]`.
    ///
    /// # Errors
    /// As [`Clamp::new`].
    pub fn symmetric(lower: f32) -> Result<Self, Error> {
        Self::new(lower, 1.0 - lower)
    }

    /// The lower bound as a probability.
    pub fn lower(&self) -> f32 {
        probability(self.lo)
    }

    /// The upper bound as a probability.
    pub fn upper(&self) -> f32 {
        probability(self.hi)
    }

    /// The lower bound as log-odds.
    pub const fn lower_log_odds(&self) -> f32 {
        self.lo
    }

    /// The upper bound as log-odds.
    pub const fn upper_log_odds(&self) -> f32 {
        self.hi
    }

    /// Eq. 5 in log-odds: `clamp(prior + reading)`. One add, one max, one min
    /// (and two tests for NaN).
    ///
    /// Never NaN: a NaN operand counts as no evidence (log-odds 0), so a
    /// corrupt cell reads as unknown rather than as certainly free or
    /// occupied, and a corrupt cell of another map leaves this one's as it
    /// was.
    ///
    /// # Examples
    /// ```
    /// let c = cpm::Clamp::PAPER;
    /// assert_eq!(c.fuse(1.0, 2.0), 3.0);
    /// assert_eq!(c.fuse(c.upper_log_odds(), 1.0), c.upper_log_odds());
    /// assert_eq!(c.fuse(0.0, -cpm::LOG_ODDS_LIMIT), c.lower_log_odds());
    /// assert_eq!(c.fuse(f32::NAN, 1.5), 1.5);
    /// assert_eq!(c.fuse(f32::INFINITY, f32::NEG_INFINITY), 0.0);
    /// ```
    #[inline(always)]
    pub fn fuse(&self, prior: f32, reading: f32) -> f32 {
        let x = evidence(prior) + evidence(reading);
        // ∞ − ∞ is the only NaN left: opposite certainties cancel.
        self.clamp_log_odds(evidence(x))
    }

    /// [`Clamp::fuse`] for a `reading` known to be finite (a pattern value):
    /// the update loop's form, one NaN test fewer.
    #[inline(always)]
    pub(crate) fn fuse_reading(&self, prior: f32, reading: f32) -> f32 {
        // A finite reading added to a non-NaN prior is never NaN.
        self.clamp_log_odds(evidence(prior) + reading)
    }

    /// A stored cell as reads see it: NaN as no evidence, the rest clamped
    /// into the bounds. `fuse(l, 0.0)` without the two NaN tests that a
    /// zero reading does not need.
    #[inline(always)]
    pub(crate) fn held(&self, l: f32) -> f32 {
        self.clamp_log_odds(evidence(l))
    }

    /// Clamp a non-NaN log-odds into the bounds. Written as comparisons
    /// rather than `f32::max/min` so that it compiles to one `maxss` and one
    /// `minss` (a NaN would become `lo`; callers have removed NaN).
    #[inline(always)]
    fn clamp_log_odds(&self, x: f32) -> f32 {
        let x = if x > self.lo { x } else { self.lo };
        if x < self.hi { x } else { self.hi }
    }
}

/// A NaN log-odds as no evidence (0), anything else unchanged.
#[inline(always)]
fn evidence(l: f32) -> f32 {
    if l.is_nan() { 0.0 } else { l }
}

impl Default for Clamp {
    fn default() -> Self {
        Clamp::PAPER
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_constant_matches_runtime_log_odds() {
        let l = log_odds_unchecked(PAPER_LOWER);
        assert!(
            (l - PAPER_LOWER_LOG_ODDS).abs() <= 2.0 * f32::EPSILON * 14.0,
            "{l}"
        );
        assert!((Clamp::PAPER.lower() - 1e-6).abs() < 1e-11);
        assert!((Clamp::PAPER.upper() - (1.0 - 1e-6)).abs() < 1e-7);
    }

    /// Eq. 5: (prior, reading, expected posterior) worked by hand.
    #[test]
    fn eq5_table() {
        let c = Clamp::PAPER;
        let table: [(f32, f32, f32); 8] = [
            (0.5, 0.5, 0.5),
            (0.5, 0.8, 0.8),
            (0.8, 0.5, 0.8),
            (0.75, 0.75, 0.9),      // odds 3·3 = 9
            (0.25, 0.75, 0.5),      // odds 1/3·3 = 1
            (0.2, 0.1, 1.0 / 37.0), // odds 1/4·1/9 = 1/36
            (0.9, 0.0, 1e-6),       // certain free → lower bound
            (0.1, 1.0, 1.0 - 1e-6), // certain occupied → upper bound
        ];
        for (prior, reading, want) in table {
            let lit = bayes_update(prior, reading, c).unwrap();
            assert!(
                (lit - want).abs() < 1e-6,
                "Eq.5 literal {prior} {reading}: {lit}"
            );
            let l = c.fuse(
                log_odds(prior).unwrap().max(c.lo).min(c.hi),
                log_odds(reading).unwrap(),
            );
            let p = probability(l);
            assert!(
                (p - want).abs() < 1e-6,
                "Eq.5 log-odds {prior} {reading}: {p}"
            );
        }
    }

    #[test]
    fn bounds_never_nan() {
        let c = Clamp::PAPER;
        for prior in [c.lo, c.hi, 0.0] {
            for r in [
                -LOG_ODDS_LIMIT,
                LOG_ODDS_LIMIT,
                0.0,
                f32::NAN,
                f32::INFINITY,
            ] {
                let l = c.fuse(prior, r);
                assert!(l >= c.lo && l <= c.hi, "{prior} {r} -> {l}");
            }
        }
        // NaN is no evidence, on either side.
        for prior in [c.lo, 0.0, 3.0, c.hi] {
            assert_eq!(c.fuse(prior, f32::NAN), prior);
            assert_eq!(c.fuse(f32::NAN, prior), prior);
            assert_eq!(c.fuse_reading(f32::NAN, prior), prior);
        }
        assert_eq!(bayes_update(1.0, 0.0, c).unwrap(), c.lower());
        assert_eq!(bayes_update(0.0, 1.0, c).unwrap(), c.upper());
    }

    #[test]
    fn clamp_validation() {
        assert_eq!(Clamp::new(0.0, 0.9), Err(Error::InvalidProbability));
        assert_eq!(Clamp::new(0.1, 1.0), Err(Error::InvalidProbability));
        assert_eq!(Clamp::new(f32::NAN, 0.9), Err(Error::NonFinite));
        let widest = Clamp::new(f32::from_bits(1), 1.0 - f32::EPSILON / 2.0).unwrap();
        assert!(widest.hi - widest.lo < LOG_ODDS_LIMIT);
        assert_eq!(log_odds(1.5), Err(Error::InvalidProbability));
    }
}
