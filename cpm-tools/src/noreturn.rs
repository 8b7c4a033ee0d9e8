//! Which readings of a range sensor mean "no return", decided from the data.
//!
//! A laser that sees nothing reports a *code*: SICK scanners 81.91 m or
//! their configured maximum (50 m in the shared ACES log), others 32.767 m
//! (the largest 16-bit millimetre count), 65.535 m, 0. A log's header may
//! also state a maximum range (CARMEN's `PARAM robot_front_laser_max`, the
//! `maximum_range` of a `ROBOTLASER1` line). The two are different things:
//! a range limit says how far the laser is trusted, a code says "nothing
//! seen". Taking a limit for a code throws away every real echo beyond it;
//! missing a code maps each "nothing seen" as an echo at the code's range.
//!
//! # The rule ([`decide`])
//!
//! A [`Census`] counts every reading of the log by exact value (as parsed:
//! the same text gives the same `f32`). Then, unless the user gave the
//! maximum reading ([`Basis::User`]: readings at or above it are no return,
//! nothing is detected):
//!
//! 1. A value is a **spike** if it repeats exactly at least
//!    [`CODE_MIN_READINGS`] times and at least one reading in
//!    [`CODE_MIN_PER_MILLE`] thousand, and holds at least
//!    [`CODE_DOMINANCE`] times as many readings as all other values within
//!    ±[`CODE_WINDOW`] m of it together. Real echoes spread over nearby
//!    values (noise, centimetre steps); a code does not.
//! 2. The **code** is the highest spike that holds at most
//!    [`CODE_MAX_SHARE`] of all readings (more than that is a log that
//!    measured one distance all the time, not a laser that saw nothing
//!    most of the time: such a spike is reported, not taken). Every
//!    reading equal to it is no return; if no reading lies above it, every
//!    reading at or above it is ([`Basis::Code`]). Readings above the code
//!    are kept as echoes, with a warning.
//! 3. With no code, the declared limit (or [`DEFAULT_LIMIT`] when the log
//!    declares none) is used as CARMEN uses it — readings at or above it
//!    are no return — only if those readings take at most two distinct
//!    values (a code too rare to be a spike). If they take more, they are
//!    real echoes: the limit is a range, no reading is no return, and a
//!    warning says so ([`Basis::Declared`] / [`Basis::Default`] /
//!    [`Basis::None`]).
//!
//! A declared limit below the code with readings between the two is a
//! header that contradicts the data: the readings are kept as echoes and a
//! warning says how many (`--max-reading` in `cpm-replay` overrides).
//!
//! # Measured on the shared logs
//!
//! ACES (no header limit): code 50 m, 620 of 79,200 readings, the values
//! within 0.5 m of it hold 11 readings; longest echo 49.91 m. CSAIL
//! (`robot_front_laser_max 50`): code 81.91 m, 3,907 of 146,566 readings,
//! nothing within 0.5 m; longest echo 35.12 m; the header's 50 m is below
//! the code with no reading between: consistent. Both decide the same
//! readings as the reader's previous rule (at or above the header's limit,
//! else 50 m), so their maps are unchanged.
//!
//! # Cost
//!
//! One hash-map entry (16 bytes or so) per distinct value, at most
//! [`MAX_DISTINCT`]; [`decide`] sorts the distinct values once
//! (`O(d log d)`).

use std::collections::HashMap;
use std::fmt;

/// Readings a value must hold to be a code, at least.
pub const CODE_MIN_READINGS: u64 = 3;
/// ...and at least this many readings per thousand of the log's.
pub const CODE_MIN_PER_MILLE: u64 = 1;
/// Half-width of the neighbourhood a code must dominate, metres.
pub const CODE_WINDOW: f32 = 0.5;
/// A code holds at least this many times the readings of its neighbourhood.
pub const CODE_DOMINANCE: u64 = 2;
/// A spike holding more than this share of all readings is not taken as a
/// code.
pub const CODE_MAX_SHARE: f64 = 0.5;
/// A code holding more than this share of all readings is taken, with a
/// warning.
pub const CODE_DOUBTFUL_SHARE: f64 = 0.2;
/// The limit assumed when the log declares none (CARMEN's default
/// `robot_front_laser_max`), metres.
pub const DEFAULT_LIMIT: f32 = 50.0;
/// Distinct values a [`Census`] tracks; readings of further new values are
/// only counted.
pub const MAX_DISTINCT: usize = 1 << 20;

/// Readings counted by exact value. Readings that are NaN, infinite or
/// negative are not ranges and are not counted.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Census {
    counts: HashMap<u32, u64>,
    total: u64,
    untracked: u64,
}

impl Census {
    /// An empty census.
    pub fn new() -> Self {
        Census::default()
    }

    /// Count one reading.
    pub fn add(&mut self, r: f32) {
        if !(r.is_finite() && r >= 0.0) {
            return;
        }
        // -0.0 and 0.0 are one value.
        let key = (r + 0.0).to_bits();
        self.total += 1;
        if let Some(c) = self.counts.get_mut(&key) {
            *c += 1;
        } else if self.counts.len() < MAX_DISTINCT {
            self.counts.insert(key, 1);
        } else {
            self.untracked += 1;
        }
    }

    /// Readings counted.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Distinct values tracked.
    pub fn distinct(&self) -> usize {
        self.counts.len()
    }

    /// Readings of `r` exactly.
    pub fn count(&self, r: f32) -> u64 {
        self.counts.get(&(r + 0.0).to_bits()).copied().unwrap_or(0)
    }

    /// The tracked values with their counts, ascending.
    fn sorted(&self) -> Vec<(f32, u64)> {
        let mut v: Vec<(f32, u64)> = self
            .counts
            .iter()
            .map(|(&k, &c)| (f32::from_bits(k), c))
            .collect();
        v.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        v
    }
}

/// Which readings are "no return": every reading at or above `at_or_above`
/// (`+∞`: none), and every reading equal to `code`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoReturnRule {
    /// Readings at or above this are no return, metres (`+∞`: none).
    pub at_or_above: f32,
    /// A reading equal to this is no return (a code below `at_or_above`).
    pub code: Option<f32>,
}

impl NoReturnRule {
    /// Every reading at or above `m` metres.
    pub const fn at_or_above(m: f32) -> Self {
        NoReturnRule {
            at_or_above: m,
            code: None,
        }
    }

    /// Whether reading `r` means no return (never for NaN, infinite or
    /// negative readings: those are bad beams).
    ///
    /// # Examples
    /// ```
    /// use cpm_tools::noreturn::NoReturnRule;
    /// let rule = NoReturnRule { at_or_above: f32::INFINITY, code: Some(32.767) };
    /// assert!(rule.is_no_return(32.767));
    /// assert!(!rule.is_no_return(40.0) && !rule.is_no_return(f32::NAN));
    /// assert!(NoReturnRule::at_or_above(50.0).is_no_return(81.9));
    /// ```
    pub fn is_no_return(&self, r: f32) -> bool {
        r.is_finite() && r >= 0.0 && (r >= self.at_or_above || self.code == Some(r))
    }
}

/// A maximum range stated by the log itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Declared {
    /// The value, metres.
    pub value: f32,
    /// Where it comes from (`PARAM robot_front_laser_max`, ...).
    pub source: &'static str,
}

/// What the decision rests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Basis {
    /// The user's maximum reading.
    User,
    /// A code found in the data.
    Code,
    /// The log's declared limit, its readings at or above it being at most
    /// two values.
    Declared,
    /// [`DEFAULT_LIMIT`], the log declaring none.
    Default,
    /// No reading is no return: no code in the data, and the readings above
    /// the limit are echoes.
    None,
}

/// What [`decide`] found, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// The rule.
    pub rule: NoReturnRule,
    /// What it rests on.
    pub basis: Basis,
    /// The code found in the data, if any.
    pub code: Option<f32>,
    /// Readings the rule calls no return.
    pub no_return_readings: u64,
    /// Readings counted.
    pub readings: u64,
    /// The longest reading the rule keeps as an echo, metres.
    pub longest_echo: Option<f32>,
    /// The log's declared limit, if any.
    pub declared: Option<Declared>,
    /// Why the choice may be wrong, one sentence each.
    pub warnings: Vec<String>,
}

impl Decision {
    /// Share of the readings that are no return.
    pub fn share(&self) -> f64 {
        if self.readings == 0 {
            0.0
        } else {
            self.no_return_readings as f64 / self.readings as f64
        }
    }
}

impl fmt::Display for Decision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match (self.basis, self.rule.code) {
            (Basis::User, _) => format!(
                "readings at or above {} m (--max-reading)",
                self.rule.at_or_above
            ),
            (Basis::Code, Some(c)) => {
                format!("readings of exactly {c} m (a code found in the data)")
            }
            (Basis::Code, None) => format!(
                "readings at or above {} m (a code found in the data, nothing above it)",
                self.rule.at_or_above
            ),
            (Basis::Declared, _) => format!(
                "readings at or above {} m (the log's limit; no code in the data)",
                self.rule.at_or_above
            ),
            (Basis::Default, _) => format!(
                "readings at or above {} m (the default limit; no code in the data)",
                self.rule.at_or_above
            ),
            (Basis::None, _) => "none (no code in the data)".to_string(),
        };
        write!(
            f,
            "{what}: {} of {} readings ({:.2} %); longest echo ",
            self.no_return_readings,
            self.readings,
            100.0 * self.share()
        )?;
        match self.longest_echo {
            Some(e) => write!(f, "{e} m")?,
            None => f.write_str("none")?,
        }
        if let Some(d) = self.declared {
            write!(f, "; the log declares {} {} m", d.source, d.value)?;
        }
        Ok(())
    }
}

/// Decide which readings are no return (see the module docs): `user` is the
/// user's maximum reading, `declared` the log's own limit.
///
/// # Examples
/// ```
/// use cpm_tools::noreturn::{Basis, Census, Declared, decide};
/// let mut c = Census::new();
/// for k in 0..2000 {
///     c.add(0.5 + 0.01 * (k % 1500) as f32); // echoes from 0.5 to 15.5 m
/// }
/// for _ in 0..40 {
///     c.add(32.767); // the laser's "nothing seen"
/// }
/// let header = Declared { value: 10.0, source: "PARAM robot_front_laser_max" };
/// let d = decide(&c, Some(header), None);
/// assert_eq!((d.basis, d.code), (Basis::Code, Some(32.767)));
/// assert_eq!(d.no_return_readings, 40);
/// assert!(d.longest_echo.unwrap() > 15.0); // readings above 10 m kept
/// assert!(!d.warnings.is_empty()); // the header contradicts the data
/// ```
pub fn decide(census: &Census, declared: Option<Declared>, user: Option<f32>) -> Decision {
    let values = census.sorted();
    let total = census.total();
    let mut warnings = Vec::new();
    if census.untracked > 0 {
        warnings.push(format!(
            "{} readings had more distinct values than the census tracks ({MAX_DISTINCT}): they were counted, not looked at",
            census.untracked
        ));
    }
    let finish = |rule: NoReturnRule, basis: Basis, code: Option<f32>, warnings: Vec<String>| {
        let mut no_return = 0;
        let mut longest = None;
        for &(v, c) in &values {
            if rule.is_no_return(v) {
                no_return += c;
            } else {
                longest = Some(v);
            }
        }
        Decision {
            rule,
            basis,
            code,
            no_return_readings: no_return,
            readings: total,
            longest_echo: longest,
            declared,
            warnings,
        }
    };
    if let Some(m) = user {
        return finish(NoReturnRule::at_or_above(m), Basis::User, None, warnings);
    }

    // Prefix sums, for the readings within the window of each value.
    let mut cum = Vec::with_capacity(values.len() + 1);
    cum.push(0u64);
    for &(_, c) in &values {
        cum.push(cum.last().copied().unwrap_or(0) + c);
    }
    let below = |x: f32| values.partition_point(|&(v, _)| v < x);
    let above = |x: f32| values.partition_point(|&(v, _)| v <= x);
    let sum =
        |a: usize, b: usize| cum.get(b).copied().unwrap_or(0) - cum.get(a).copied().unwrap_or(0);
    let min_count = CODE_MIN_READINGS.max(total * CODE_MIN_PER_MILLE / 1000);
    let mut code = None;
    for &(v, c) in values.iter().rev() {
        if c < min_count {
            continue;
        }
        let around = sum(below(v - CODE_WINDOW), above(v + CODE_WINDOW)) - c;
        if c < CODE_DOMINANCE * around {
            continue;
        }
        let share = c as f64 / total.max(1) as f64;
        if share > CODE_MAX_SHARE {
            warnings.push(format!(
                "{v} m repeats exactly in {:.0} % of the readings: too many for a no-return code, kept as echoes",
                100.0 * share
            ));
            continue;
        }
        if share > CODE_DOUBTFUL_SHARE {
            warnings.push(format!(
                "the no-return code {v} m holds {:.0} % of the readings: a large share at one value",
                100.0 * share
            ));
        }
        code = Some(v);
        break;
    }

    if let Some(c) = code {
        let above_code = sum(above(c), values.len());
        let rule = if above_code == 0 {
            NoReturnRule::at_or_above(c)
        } else {
            let longest = values.last().map_or(c, |v| v.0);
            warnings.push(format!(
                "{above_code} readings lie above the no-return code {c} m (up to {longest} m): kept as echoes"
            ));
            NoReturnRule {
                at_or_above: f32::INFINITY,
                code: Some(c),
            }
        };
        if let Some(d) = declared
            && d.value < c
        {
            let (a, b) = (below(d.value), below(c));
            let between = sum(a, b);
            if between > 0 {
                let top = values.get(b.saturating_sub(1)).map_or(d.value, |v| v.0);
                warnings.push(format!(
                    "the log declares {} {} m, but {between} readings ({:.1} %, {} distinct values up to {top} m) lie between it and the code {c} m: they look like echoes and are kept (the declared value is taken as a range, not a no-return code; --max-reading {} calls them no return)",
                    d.source,
                    d.value,
                    100.0 * between as f64 / total.max(1) as f64,
                    b - a,
                    d.value
                ));
            }
        }
        let code = if rule.code.is_some() {
            rule.code
        } else {
            Some(c)
        };
        return finish(rule, Basis::Code, code, warnings);
    }

    let (limit, basis) = match declared {
        Some(d) => (d.value, Basis::Declared),
        None => (DEFAULT_LIMIT, Basis::Default),
    };
    let at = below(limit);
    let distinct = values.len() - at;
    if distinct <= 2 {
        return finish(NoReturnRule::at_or_above(limit), basis, None, warnings);
    }
    let longest = values.last().map_or(limit, |v| v.0);
    warnings.push(format!(
        "{} readings at or above the {} limit of {limit} m take {distinct} distinct values (up to {longest} m): they look like echoes, so the limit is a range, not a no-return code; no reading is taken as no return",
        sum(at, values.len()),
        if basis == Basis::Declared {
            "log's"
        } else {
            "default"
        }
    ));
    finish(
        NoReturnRule::at_or_above(f32::INFINITY),
        Basis::None,
        None,
        warnings,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn census(values: &[(f32, usize)]) -> Census {
        let mut c = Census::new();
        for &(v, n) in values {
            for _ in 0..n {
                c.add(v);
            }
        }
        c
    }

    /// Echoes spread over 0.5 .. 0.5 + 0.01 * n metres, one each.
    fn spread(c: &mut Census, n: usize) {
        for k in 0..n {
            c.add(0.5 + 0.01 * k as f32);
        }
    }

    #[test]
    fn a_code_at_the_top_takes_everything_at_or_above_it() {
        let mut c = census(&[(81.91, 50)]);
        spread(&mut c, 3000);
        let d = decide(&c, None, None);
        assert_eq!(d.rule, NoReturnRule::at_or_above(81.91));
        assert_eq!(
            (d.basis, d.code, d.no_return_readings),
            (Basis::Code, Some(81.91), 50)
        );
        assert!((d.longest_echo.unwrap() - 30.49).abs() < 1e-3);
        assert!(d.warnings.is_empty(), "{:?}", d.warnings);
        // The user's value wins.
        let d = decide(&c, None, Some(20.0));
        assert_eq!(
            (d.basis, d.rule),
            (Basis::User, NoReturnRule::at_or_above(20.0))
        );
        let at_or_above = (0..3000).filter(|&k| 0.5 + 0.01 * k as f32 >= 20.0).count() as u64;
        assert_eq!(d.no_return_readings, at_or_above + 50);
    }

    #[test]
    fn readings_above_a_code_are_kept_with_a_warning() {
        let mut c = census(&[(20.004, 300)]);
        spread(&mut c, 3000); // up to 30.49 m, one reading per value
        let d = decide(&c, None, None);
        assert_eq!(d.code, Some(20.004));
        assert_eq!(d.rule.at_or_above, f32::INFINITY);
        assert_eq!(d.no_return_readings, 300);
        assert!(d.rule.is_no_return(20.004) && !d.rule.is_no_return(25.0));
        assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
    }

    #[test]
    fn a_spread_value_is_not_a_code() {
        // 20 readings at 5 m among dense neighbours: a wall, not a code.
        let mut c = census(&[(5.0, 20)]);
        for k in 0..4000 {
            c.add(4.6 + 0.0002 * k as f32);
        }
        let d = decide(&c, None, None);
        assert_eq!((d.basis, d.code), (Basis::Default, None));
        assert_eq!(d.no_return_readings, 0);
    }

    #[test]
    fn a_declared_limit_with_echoes_above_it_is_a_range() {
        let mut c = census(&[(50.0, 30)]);
        spread(&mut c, 3000);
        let header = Declared {
            value: 10.0,
            source: "PARAM robot_front_laser_max",
        };
        let d = decide(&c, Some(header), None);
        assert_eq!(d.code, Some(50.0));
        assert_eq!(d.no_return_readings, 30);
        assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
        assert!(d.warnings[0].contains("10 m"), "{}", d.warnings[0]);
        // Without a code, the readings above the limit are still echoes.
        let mut c = Census::new();
        spread(&mut c, 3000);
        let d = decide(&c, Some(header), None);
        assert_eq!((d.basis, d.no_return_readings), (Basis::None, 0));
        assert_eq!(d.warnings.len(), 1);
        // A rare code at the declared limit is still no return.
        let mut c = census(&[(10.0, 2)]);
        spread(&mut c, 900);
        let d = decide(&c, Some(header), None);
        assert_eq!((d.basis, d.no_return_readings), (Basis::Declared, 2));
        assert!(d.warnings.is_empty());
    }

    #[test]
    fn one_value_everywhere_is_not_a_code() {
        let c = census(&[(3.0, 2000), (50.0, 180)]);
        let d = decide(&c, None, None);
        assert_eq!((d.code, d.no_return_readings), (Some(50.0), 180));
        let c = census(&[(3.0, 2000)]);
        let d = decide(&c, None, None);
        assert_eq!((d.code, d.no_return_readings), (None, 0));
        assert_eq!(d.warnings.len(), 1, "{:?}", d.warnings);
        // Nothing at all.
        let d = decide(&Census::new(), None, None);
        assert_eq!((d.readings, d.longest_echo), (0, None));
    }

    #[test]
    fn bad_readings_are_not_counted() {
        let c = census(&[
            (f32::NAN, 3),
            (-1.0, 3),
            (f32::INFINITY, 3),
            (-0.0, 1),
            (0.0, 1),
        ]);
        assert_eq!((c.total(), c.distinct(), c.count(0.0)), (2, 1, 2));
    }
}
