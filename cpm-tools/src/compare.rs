//! One map against another of the same geometry, cell for cell: what a
//! compact map (`P16`, `P8` cells) keeps of an `f32` map fed the same
//! readings.
//!
//! [`agreement`] reads both maps as probabilities, one slice each in the
//! same cell order (`view.iter().map(|(_, _, p)| p)`), and reports:
//!
//! - *free kept*: the share of the reference's free cells (`p` at most
//!   [`Thresholds::free_at`]) that the other map reads free too;
//! - *occupied kept*: the same for occupied cells (`p` at least
//!   [`Thresholds::occupied_at`]);
//! - the *Brier distance*: the mean squared difference of the two
//!   probabilities over the cells either map observed (`p != 0.5`).
//!
//! Cost: one pass over the cells, no allocation; the sums are in `f64`.

use cpm::quality::Thresholds;

/// How far a map is from a reference map ([`agreement`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Agreement {
    /// Share of the reference's free cells the map reads free (1 when the
    /// reference has none).
    pub free_kept: f64,
    /// Share of the reference's occupied cells the map reads occupied (1
    /// when the reference has none).
    pub occupied_kept: f64,
    /// Mean squared difference of the probabilities over the cells either
    /// map observed (0 when neither observed any).
    pub brier: f64,
}

/// The [`Agreement`] of `map` with `reference`, cell `k` of one against
/// cell `k` of the other (see the module docs); cells beyond the shorter
/// slice are not compared.
pub fn agreement(reference: &[f32], map: &[f32], at: Thresholds) -> Agreement {
    let (mut free, mut free_kept, mut occ, mut occ_kept) = (0usize, 0usize, 0usize, 0usize);
    let (mut seen, mut sq) = (0usize, 0f64);
    for (&a, &b) in reference.iter().zip(map) {
        if a <= at.free_at {
            free += 1;
            free_kept += usize::from(b <= at.free_at);
        } else if a >= at.occupied_at {
            occ += 1;
            occ_kept += usize::from(b >= at.occupied_at);
        }
        if a != 0.5 || b != 0.5 {
            seen += 1;
            sq += (f64::from(a) - f64::from(b)).powi(2);
        }
    }
    let share = |k: usize, n: usize| if n == 0 { 1.0 } else { k as f64 / n as f64 };
    Agreement {
        free_kept: share(free_kept, free),
        occupied_kept: share(occ_kept, occ),
        brier: if seen == 0 { 0.0 } else { sq / seen as f64 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_by_hand() {
        // Reference: free, free, occupied, unknown, unknown.
        let reference = [0.1, 0.2, 0.9, 0.5, 0.5];
        let map = [0.1, 0.4, 0.9, 0.5, 0.7];
        let a = agreement(&reference, &map, Thresholds::DEFAULT);
        assert_eq!((a.free_kept, a.occupied_kept), (0.5, 1.0));
        // Observed: cells 0, 1, 2, 4; squared differences 0, 0.04, 0, 0.04.
        let want = ((0.4f32 - 0.2) as f64).powi(2) + ((0.7f32 - 0.5) as f64).powi(2);
        assert!((a.brier - want / 4.0).abs() < 1e-12, "{a:?}");
        assert_eq!(
            agreement(&reference, &reference, Thresholds::DEFAULT),
            Agreement {
                free_kept: 1.0,
                occupied_kept: 1.0,
                brier: 0.0
            }
        );
        let nothing = agreement(&[0.5; 3], &[0.5; 3], Thresholds::DEFAULT);
        assert_eq!((nothing.free_kept, nothing.brier), (1.0, 0.0));
    }
}
