//! The goal a map of a real laser log is held to (the repository's
//! `docs/REALDATA.md`): its scores against the log's published picture and
//! its *slack* against the ray-casting baseline on the same log and cell
//! size, at one placement of the picture per log.
//!
//! The goal: occupied F1 at least the baseline's, the share of the
//! picture's free pixels called free within 2 points of the baseline's,
//! and the share of its occupied pixels called free no higher than the
//! baseline's. [`Scores::slack`] is the least of the three margins in
//! points; the goal holds exactly when it is at least 0.
//!
//! ```
//! use cpm_tools::goal::Scores;
//! let base = Scores { f1: 0.83, free: 0.76, occupied_free: 0.20, ..Scores::default() };
//! let ours = Scores { f1: 0.84, free: 0.75, occupied_free: 0.19, ..Scores::default() };
//! // F1 +1 point, free -1 + 2 = +1 point, occupied called free 1 point fewer.
//! assert!((ours.slack(&base) - 1.0).abs() < 1e-9);
//! ```

use std::path::Path;

use crate::eval::{self, Fit, Reference};
use crate::mapio::Occupancy;
use crate::replay::{self, Options, ReplayError, Settings};

/// What one map is scored on against a picture at a [`Fit`]: occupied F1
/// with its precision and recall ([`eval::score`]), and the shares of the
/// picture's free and occupied pixels the map calls free
/// ([`eval::free_space`]). 40 bytes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Scores {
    /// Occupied F1.
    pub f1: f64,
    /// Occupied precision.
    pub precision: f64,
    /// Occupied recall.
    pub recall: f64,
    /// Share of the picture's free pixels the map calls free.
    pub free: f64,
    /// Share of the picture's occupied pixels the map calls free.
    pub occupied_free: f64,
}

impl Scores {
    /// `map` scored against `reference` at `fit`: one [`eval::score`] and
    /// one [`eval::free_space`] (each a pass over the map's cells).
    pub fn of<M: Occupancy + ?Sized>(reference: &Reference, map: &M, fit: &Fit) -> Self {
        let s = eval::score(reference, map, fit);
        let fs = eval::free_space(reference, map, fit);
        Scores {
            f1: s.f1,
            precision: s.precision,
            recall: s.recall,
            free: fs.free_called_free,
            occupied_free: fs.occupied_called_free,
        }
    }

    /// The least margin over the goal against `base` (the baseline's
    /// scores), in points: the least of `100 · (F1 − F1_b)`,
    /// `100 · (free − free_b) + 2` and `100 · (occ_b − occ)`. At least 0
    /// exactly when the goal holds.
    pub fn slack(&self, base: &Scores) -> f64 {
        let f1 = 100.0 * (self.f1 - base.f1);
        let free = 100.0 * (self.free - base.free) + 2.0;
        let occupied = 100.0 * (base.occupied_free - self.occupied_free);
        f1.min(free).min(occupied)
    }
}

/// The one placement of `reference` (a log's published picture) that
/// every map of the log is scored at: the log replayed with the paper's
/// model ([`Settings::paper`] at `cell_size` and `max_range`) and the
/// ray-casting baseline, each map fitted to the picture ([`eval::fit`]),
/// and the fit with the larger occupied F1 kept (the baseline's on a tie).
/// `None` if neither map can be placed. Costs one whole replay with the
/// baseline and two fits.
///
/// # Errors
/// The [`ReplayError`] of the replay.
pub fn placement(
    log: &Path,
    reference: &Reference,
    cell_size: f32,
    max_range: f32,
) -> Result<Option<Fit>, ReplayError> {
    let options = Options {
        settings: Settings {
            cell_size,
            max_range,
            ..Settings::paper()
        },
        baseline: true,
        ..Options::default()
    };
    let r = replay::run(log, &options, &mut |_, _| {})?;
    let fits = [
        r.map
            .view()
            .ok()
            .and_then(|v| eval::fit(reference, &v).ok()),
        r.baseline
            .as_ref()
            .and_then(|b| eval::fit(reference, b).ok()),
    ];
    Ok(fits
        .into_iter()
        .flatten()
        .max_by(|a, b| a.1.f1.total_cmp(&b.1.f1))
        .map(|(fit, _)| fit))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scores(f1: f64, free: f64, occupied_free: f64) -> Scores {
        Scores {
            f1,
            free,
            occupied_free,
            ..Scores::default()
        }
    }

    #[test]
    fn slack_is_the_least_margin_in_points() {
        let base = scores(0.80, 0.70, 0.20);
        // (ours, expected slack): each margin in turn the least.
        for (ours, want) in [
            (scores(0.79, 0.80, 0.10), -1.0),
            (scores(0.90, 0.65, 0.10), -3.0),
            (scores(0.90, 0.80, 0.25), -5.0),
            (scores(0.80, 0.68, 0.20), 0.0),
        ] {
            let got = ours.slack(&base);
            assert!((got - want).abs() < 1e-9, "{ours:?}: {got} not {want}");
        }
        assert_eq!(base.slack(&base), 0.0);
    }
}
