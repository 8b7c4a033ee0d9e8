//! The sensor model a log is mapped with: [`Settings`].

use cpm::{Clamp, NoEcho};

/// How a log is mapped: the sensor model and the map's bounds.
///
/// [`Settings::recommended_laser`] is the default (measured best on the two
/// shared laser logs); [`Settings::paper`] is the paper's model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Cell size, metres.
    pub cell_size: f32,
    /// Longest range mapped, metres (the pattern's range).
    pub max_range: f32,
    /// What a "no return" reading does.
    pub no_return: NoEcho,
    /// [`Pattern::limit_trust`](cpm::Pattern::limit_trust)'s free floor (0: the paper's full trust).
    pub free_floor: f32,
    /// [`Pattern::limit_trust`](cpm::Pattern::limit_trust)'s occupied floor (0: full trust).
    pub occupied_floor: f32,
    /// [`Pattern::limit_certainty`](cpm::Pattern::limit_certainty) floor, if any.
    pub certainty_floor: Option<f32>,
    /// The map's bounds.
    pub clamp: Clamp,
    /// The pattern's oversampling factor `K` ([`cpm::PatternSpec::oversample`]:
    /// 1 is the paper's SOP, a larger `K` places the cone more exactly at
    /// `K²` times the table's memory).
    pub oversample: u32,
}

impl Settings {
    /// The paper's model: a "no return" frees the whole cone, no floors,
    /// the paper's clamp `[1e-6, 1 − 1e-6]`; 0.1 m cells, 30 m.
    pub const fn paper() -> Self {
        Settings {
            cell_size: 0.1,
            max_range: 30.0,
            no_return: NoEcho::FreeToRange,
            free_floor: 0.0,
            occupied_floor: 0.0,
            certainty_floor: None,
            clamp: Clamp::PAPER,
            oversample: 1,
        }
    }

    /// The setting recommended for a 2-D laser, chosen by cross-validation
    /// on the two shared CARMEN logs for walls and free space
    /// (`docs/REALDATA.md`): a "no return" is ignored (glass, black or
    /// distant surfaces); an occupied reading puts a cell at no more than
    /// 0.64 and a free one at no less than 0.47 (occupied floor 0.36, free
    /// floor 0.47); the paper's clamp; a pattern oversampled twice (`K =
    /// 2`); 0.1 m cells, 30 m.
    ///
    /// What the floors mean at `map_server`'s occupied threshold of 0.65:
    /// **one echo alone does not make a wall** (0.64), two do (0.76), and
    /// about five free readings undo one echo (log-odds −0.120 per free
    /// reading against +0.575 per echo). A lone return (furniture glimpsed
    /// through a door, a far stray echo) is no longer drawn, let alone a
    /// cone wide, while a wall is seen many times. Most of the gain over
    /// the ray-casting baseline comes from this rule, which a ray-caster
    /// could adopt too (`docs/REALDATA.md`, caveats). `K = 2` places the
    /// narrow cone of a laser beam more exactly on the cells (with `K = 1`
    /// CSAIL at 5 cm loses recall).
    ///
    /// # Examples
    /// ```
    /// use cpm::NoEcho;
    /// use cpm_tools::replay::Settings;
    /// let s = Settings::recommended_laser();
    /// assert_eq!(s.no_return, NoEcho::Ignore);
    /// assert_eq!((s.free_floor, s.occupied_floor), (0.47, 0.36));
    /// assert_eq!(s.oversample, 2);
    /// assert_eq!(Settings::default(), s);
    /// assert_eq!(Settings::paper().no_return, NoEcho::FreeToRange);
    /// ```
    pub const fn recommended_laser() -> Self {
        Settings {
            cell_size: 0.1,
            max_range: 30.0,
            no_return: NoEcho::Ignore,
            free_floor: 0.47,
            occupied_floor: 0.36,
            certainty_floor: None,
            clamp: Clamp::PAPER,
            oversample: 2,
        }
    }

    /// A short description: `no-return=ignore free=0.4 occupied=0 clamp=paper`
    /// (and ` k=2` for an oversampled pattern).
    pub fn label(&self) -> String {
        let nr = match self.no_return {
            NoEcho::FreeToRange => "free".to_string(),
            NoEcho::FreeUpTo(d) => format!("free-up-to={d}"),
            NoEcho::Ignore => "ignore".to_string(),
        };
        let clamp = if self.clamp == Clamp::PAPER {
            "paper".to_string()
        } else {
            format!("{},{}", self.clamp.lower(), self.clamp.upper())
        };
        let mut s = format!(
            "no-return={nr} free={} occupied={} clamp={clamp}",
            self.free_floor, self.occupied_floor
        );
        if let Some(c) = self.certainty_floor {
            s += &format!(" certainty={c}");
        }
        if self.oversample != 1 {
            s += &format!(" k={}", self.oversample);
        }
        s
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings::recommended_laser()
    }
}

/// The grid of laser settings the real-log search (`examples/realdata.rs`)
/// cross-validates over: no-return rule × free floor × occupied floor ×
/// clamp × oversampling, 2 × 5 × 3 × 2 × 2 = 120 settings at `cell` metres
/// and `range` metres of range.
pub fn search_grid(cell: f32, range: f32) -> Vec<Settings> {
    let mut out = Vec::new();
    for no_return in [NoEcho::Ignore, NoEcho::FreeUpTo(5.0)] {
        for free_floor in [0.40, 0.43, 0.45, 0.47, 0.48] {
            for occupied_floor in [0.2, 0.3, 0.36] {
                for clamp in [Clamp::PAPER, Clamp::new(0.01, 0.99).unwrap_or(Clamp::PAPER)] {
                    for oversample in [1, 2] {
                        out.push(Settings {
                            cell_size: cell,
                            max_range: range,
                            no_return,
                            free_floor,
                            occupied_floor,
                            certainty_floor: None,
                            clamp,
                            oversample,
                        });
                    }
                }
            }
        }
    }
    out
}
