//! Poses that jump farther than the robot could have travelled: found in one
//! streaming pass, skipped with their scans.
//!
//! # The rule ([`JumpRule`])
//!
//! A scan's pose is *consistent* with an earlier scan's if it lies within
//! `max_speed · Δt` of it, where `Δt` is the time between the two scans'
//! timestamps clamped to `[min_dt, max_dt]` (1 s and 10 s by default: log
//! timestamps are often coarse — the shared CSAIL log writes them to six
//! significant digits, 10⁴ s — and a long pause must not excuse any jump).
//! With the default 5 m/s a scan may lie 5 m from the one before it, 50 m
//! after a pause of 10 s or more; the shared logs move at most 1.8 m
//! between scans.
//!
//! [`PoseScreen`] follows the log:
//!
//! - a scan consistent with the last kept scan is kept;
//! - a scan that is not starts a *run* of scans each consistent with the
//!   one before it; a later scan consistent with the last kept scan again
//!   ends the run, whose scans are skipped (a corrupt pose, or a few);
//! - a run that reaches `confirm` scans (5) is a real move (the robot was
//!   carried, the log was resumed elsewhere): it is kept, and so is what came
//!   before it unless that was itself shorter than `confirm` scans (a
//!   corrupt start of the log);
//! - at the end of the log, an unfinished run is kept only if it is longer
//!   than what came before it.
//!
//! So one corrupt pose costs its own scan and never decides the map's
//! size. State: two runs' last poses and at most `confirm` line numbers
//! each, plus the list of skipped scans.

/// When a pose is a jump (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JumpRule {
    /// Fastest the sensor can move, metres per second (`+∞`: no check).
    pub max_speed: f64,
    /// The time between two scans counts at least this, seconds.
    pub min_dt: f64,
    /// ...and at most this, seconds.
    pub max_dt: f64,
    /// Scans a run after a jump needs to be kept as a real move.
    pub confirm: usize,
}

impl JumpRule {
    /// 5 m/s, Δt clamped to [1 s, 10 s], runs of 5 scans confirm a move.
    pub const DEFAULT: JumpRule = JumpRule {
        max_speed: 5.0,
        min_dt: 1.0,
        max_dt: 10.0,
        confirm: 5,
    };

    /// The rule with another maximum speed.
    pub const fn with_max_speed(self, max_speed: f64) -> Self {
        JumpRule { max_speed, ..self }
    }

    /// How far the sensor may move in `dt` seconds, metres.
    ///
    /// # Examples
    /// ```
    /// use cpm_tools::jumps::JumpRule;
    /// let r = JumpRule::DEFAULT;
    /// assert_eq!(r.allowed(0.0), 5.0); // coarse timestamps: at least 1 s
    /// assert_eq!(r.allowed(4.0), 20.0);
    /// assert_eq!(r.allowed(1e4), 50.0); // a pause counts at most 10 s
    /// assert_eq!(r.allowed(f64::NAN), 5.0);
    /// ```
    pub fn allowed(&self, dt: f64) -> f64 {
        let dt = if dt.is_nan() { self.min_dt } else { dt };
        self.max_speed * dt.max(self.min_dt).min(self.max_dt)
    }
}

impl Default for JumpRule {
    fn default() -> Self {
        JumpRule::DEFAULT
    }
}

/// A scan skipped because of a pose jump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jump {
    /// The scan's line.
    pub line: usize,
    /// The line of the first scan of its run (its own line if it jumped
    /// alone).
    pub run_start: usize,
    /// Scans in the run.
    pub run_len: usize,
    /// The line of the kept scan the run jumped from (or, for a short run
    /// at the start of the log, the first scan of the run that was kept
    /// instead).
    pub from_line: usize,
    /// The jump, metres.
    pub distance: f64,
    /// How far the rule allowed, metres.
    pub allowed: f64,
}

impl std::fmt::Display for Jump {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line == self.run_start {
            write!(
                f,
                "pose jump: {:.2} m from the scan of line {}, at most {:.2} m allowed",
                self.distance, self.from_line, self.allowed
            )
        } else {
            write!(
                f,
                "pose jump: in the run of {} scans from line {} ({:.2} m from the scan of line {})",
                self.run_len, self.run_start, self.distance, self.from_line
            )
        }
    }
}

#[derive(Debug, Clone)]
struct Run {
    /// Line numbers, at most `confirm` of them.
    lines: Vec<usize>,
    len: usize,
    last_line: usize,
    last: (f64, f64, f64),
    /// The jump that started it: from which line, how far, how far allowed.
    from: Option<(usize, f64, f64)>,
}

impl Run {
    fn new(line: usize, at: (f64, f64, f64), from: Option<(usize, f64, f64)>) -> Self {
        Run {
            lines: vec![line],
            len: 1,
            last_line: line,
            last: at,
            from,
        }
    }

    fn push(&mut self, line: usize, at: (f64, f64, f64), confirm: usize) {
        if self.lines.len() < confirm {
            self.lines.push(line);
        }
        self.len += 1;
        self.last_line = line;
        self.last = at;
    }
}

/// Finds pose jumps scan by scan (see the module docs).
///
/// # Examples
/// ```
/// use cpm_tools::jumps::{JumpRule, PoseScreen};
/// let mut s = PoseScreen::new(JumpRule::DEFAULT);
/// for k in 0..20 {
///     let x = if k == 7 { 2000.0 } else { 0.3 * k as f64 };
///     s.push(10 + k, x, 0.0, 0.2 * k as f64);
/// }
/// let skipped = s.finish();
/// assert_eq!(skipped.len(), 1);
/// assert_eq!((skipped[0].line, skipped[0].from_line), (17, 16));
/// ```
#[derive(Debug, Clone)]
pub struct PoseScreen {
    rule: JumpRule,
    main: Option<Run>,
    pending: Option<Run>,
    skipped: Vec<Jump>,
}

impl PoseScreen {
    /// A screen with `rule`.
    pub fn new(rule: JumpRule) -> Self {
        PoseScreen {
            rule,
            main: None,
            pending: None,
            skipped: Vec::new(),
        }
    }

    fn consistent(&self, from: (f64, f64, f64), to: (f64, f64, f64)) -> (bool, f64, f64) {
        let d = (to.0 - from.0).hypot(to.1 - from.1);
        let allowed = self.rule.allowed(to.2 - from.2);
        // A NaN distance (a non-finite pose) is never consistent.
        (d <= allowed, d, allowed)
    }

    fn drop_run(&mut self, run: &Run, fallback_from: Option<(usize, f64, f64)>) {
        let Some(&start) = run.lines.first() else {
            return;
        };
        let (from_line, distance, allowed) = run.from.or(fallback_from).unwrap_or((0, 0.0, 0.0));
        for &line in &run.lines {
            self.skipped.push(Jump {
                line,
                run_start: start,
                run_len: run.len,
                from_line,
                distance,
                allowed,
            });
        }
    }

    /// The next scan: its line, position (metres) and timestamp (seconds).
    pub fn push(&mut self, line: usize, x: f64, y: f64, t: f64) {
        let at = (x, y, t);
        let confirm = self.rule.confirm.max(1);
        let Some(main) = &self.main else {
            self.main = Some(Run::new(line, at, None));
            return;
        };
        let (ok, d, allowed) = self.consistent(main.last, at);
        if ok {
            if let Some(p) = self.pending.take() {
                self.drop_run(&p, None);
            }
            if let Some(m) = self.main.as_mut() {
                m.push(line, at, confirm);
            }
            return;
        }
        let main_last_line = main.last_line;
        let main_len = main.len;
        if let Some(p) = &self.pending
            && self.consistent(p.last, at).0
        {
            let mut p = self
                .pending
                .take()
                .unwrap_or_else(|| Run::new(line, at, None));
            p.push(line, at, confirm);
            if p.len >= confirm {
                // A real move. What came before it stays unless it was a
                // short run itself.
                if main_len < confirm
                    && let Some(old) = self.main.take()
                {
                    let first = p.lines.first().copied().unwrap_or(line);
                    let jump = p.from.map(|(_, d, a)| (first, d, a));
                    self.drop_run(&old, jump);
                }
                p.from = None;
                self.main = Some(p);
            } else {
                self.pending = Some(p);
            }
            return;
        }
        if let Some(p) = self.pending.take() {
            self.drop_run(&p, None);
        }
        self.pending = Some(Run::new(line, at, Some((main_last_line, d, allowed))));
    }

    /// The skipped scans, in line order, once the log has ended.
    pub fn finish(mut self) -> Vec<Jump> {
        if let Some(p) = self.pending.take() {
            let main_len = self.main.as_ref().map_or(0, |m| m.len);
            if p.len > main_len
                && let Some(old) = self.main.take()
            {
                let first = p.lines.first().copied().unwrap_or(0);
                let jump = p.from.map(|(_, d, a)| (first, d, a));
                self.drop_run(&old, jump);
            } else {
                self.drop_run(&p, None);
            }
        }
        self.skipped.sort_by_key(|j| j.line);
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn screen(xs: &[f64]) -> Vec<usize> {
        let mut s = PoseScreen::new(JumpRule::DEFAULT);
        for (k, &x) in xs.iter().enumerate() {
            s.push(k + 1, x, 0.0, 0.2 * k as f64);
        }
        s.finish().iter().map(|j| j.line).collect()
    }

    #[test]
    fn lone_and_paired_outliers_are_skipped() {
        let mut xs: Vec<f64> = (0..30).map(|k| 0.3 * f64::from(k)).collect();
        xs[10] = 2000.0;
        xs[20] = -500.0;
        xs[21] = -500.5;
        assert_eq!(screen(&xs), [11, 21, 22]);
        // Alternating bad poses: the good ones are kept.
        let mut xs: Vec<f64> = (0..30).map(|k| 0.3 * f64::from(k)).collect();
        for k in [5, 7, 9] {
            xs[k] = 900.0 + f64::from(k as u32);
        }
        assert_eq!(screen(&xs), [6, 8, 10]);
    }

    #[test]
    fn a_bad_start_is_skipped_and_a_real_move_kept() {
        let mut xs: Vec<f64> = (0..30).map(|k| 0.3 * f64::from(k)).collect();
        xs[0] = 3000.0;
        assert_eq!(screen(&xs), [1]);
        // The robot carried 100 m away for good: nothing is skipped.
        let xs: Vec<f64> = (0..30)
            .map(|k| 0.3 * f64::from(k) + if k >= 15 { 100.0 } else { 0.0 })
            .collect();
        assert!(screen(&xs).is_empty());
        // A log that ends in a short run.
        let mut xs: Vec<f64> = (0..30).map(|k| 0.3 * f64::from(k)).collect();
        xs[28] = 700.0;
        xs[29] = 700.1;
        assert_eq!(screen(&xs), [29, 30]);
    }

    #[test]
    fn speed_and_time_set_the_limit() {
        let mut s = PoseScreen::new(JumpRule::DEFAULT.with_max_speed(1.0));
        s.push(1, 0.0, 0.0, 0.0);
        s.push(2, 3.0, 0.0, 0.5); // 3 m in (at least) 1 s: a jump
        s.push(3, 3.5, 0.0, 4.0); // 3.5 m in 4 s from line 1: fine
        let j = s.finish();
        assert_eq!(j.len(), 1);
        assert_eq!((j[0].line, j[0].from_line, j[0].allowed), (2, 1, 1.0));
        assert!((j[0].distance - 3.0).abs() < 1e-12);
        assert!(j[0].to_string().contains("line 1"), "{}", j[0]);
        // No check at all.
        let mut s = PoseScreen::new(JumpRule::DEFAULT.with_max_speed(f64::INFINITY));
        for k in 0..10 {
            s.push(k, 1e6 * k as f64, 0.0, 0.0);
        }
        assert!(s.finish().is_empty());
        // A non-finite pose never passes.
        let mut s = PoseScreen::new(JumpRule::DEFAULT);
        for k in 0..10 {
            let x = if k == 4 { f64::NAN } else { 0.1 * k as f64 };
            s.push(k, x, 0.0, 0.0);
        }
        assert_eq!(s.finish().len(), 1);
    }
}
