//! Applying one reading to the global map (paper §3.3): place the pattern at
//! the sensor's pose, classify each covered global cell (Eq. 2), take its
//! occupancy (Eq. 3) and fuse it (Eq. 5).
//!
//! **Which cells are visited.** A lattice entry is non-zero only if its
//! `Cs`-cell meets the cone, and a global cell takes the entry within `h/2`
//! of its centre along each sensor axis, so the centres that can change lie
//! in the cone dilated by a sensor-aligned square of half-side
//! `t = (Cs + h)/2`, and no farther than `S + Cs/2` from the sensor (beyond
//! that, Eq. 2 says unknown). The grid is scanned in runs of cells along the
//! grid axis closest to the cone's axis (rows for a cone pointing within 45°
//! of ±x, columns otherwise), so runs are as long as the cone; on hosted
//! targets a thin cone between an axis and a diagonal is scanned along a
//! lattice direction of the grid nearer its own, `(±1, 1)` or `(±2, 1)` and
//! `(±1, 2)`, when it crosses fewer lines that way (see `Scan::new_lattice`:
//! at 10 cm a 1°, 10 m beam at 45° is 5 lines instead of 74, at 30° 20
//! instead of 53, as the test `lattice_scans_cross_fewer_lines` prints,
//! and the same cells get the same bits); each run's
//! interval is cut by four half-planes, linear in the line number: the
//! cone's two edges, each moved out by the dilation, and the tangents that
//! close it within that circle (the line behind the sensor and the tangent
//! across the axis for a cone up to 30° either side, two tangents for a
//! wider one: see `bounds`): O(1) per run, no division and no square root.
//! The work per reading is therefore proportional to the cells the pattern
//! covers, never to the map size: over poses all over a map, 1.41 cells
//! visited per cell changed for the paper's sonar, 1.26–1.30 for cones of
//! 40° to 180°, 2.27 for a 1° beam (`cargo test --release --lib
//! visited_cells -- --nocapture`).
//!
//! **Per visited cell**: the centre's sensor-frame coordinates `(u, v)` in
//! fixed point (two integer adds from the previous cell), the nearest lattice
//! entry by two shifts, `Dc² = u² + v²` in `i64` against the reading's bands,
//! then Eq. 5 on the stored probability (two multiplications and one
//! division, see [`crate::bayes`]) and a clamp, except for a cell stored on
//! the bound the reading pushes against, which stays as it is. No square
//! root, logarithm or float-to-int conversion.
//!
//! **Classification uses the global cell's own centre.** Eq. 2 is evaluated
//! with `Dc` the distance from the sensor to the centre of the global cell
//! being updated; only `Occup0` comes from the pattern. This choice keeps the
//! obstacle arc where the echo put it whatever the sensor's heading, and the
//! interpolation error confined to the cone's edges.
//!
//! Cells of the region that lie outside the map are skipped, and counted
//! in [`Update::off_map`] by the length of each run's off-map part: the
//! off-map part of a cone costs nothing per cell (a count of the cells it
//! would have changed would have to walk them).
//!
//! ## The rooms, along the data path of one reading
//!
//! ```text
//! reading, pose ──► mod.rs      check (Eq. 2's inputs valid, pose on the map)
//!                      │        apply: outcome, bands (Eq. 2), the kind of scan
//!                      ▼
//!                   lattice.rs  a lattice direction for a thin cone (hosts only)
//!                      ▼
//!                   scan.rs     Scan: the axes, region, clips and table of this reading
//!                      │  uses bounds.rs: the four half-planes and their cuts per line
//!                      ▼
//!                   kernel.rs   the line loop → each line's run → per cell:
//!                               entry Occup0 and Dc², Eq. 2–3 (evidence), Eq. 5 (fuse)
//!                      │  ring.rs: a rolling window's line loop (its ring's rectangles)
//!                      ▼
//!                   cells of the map
//! ```
//!
//! - `mod.rs`: the entry point [`GridViewMut::update`], the input checks
//!   shared with rigs and scans, and the dispatch to a kind of scan.
//! - `scan`: the per-reading geometry (axes, region, line clips, `Scan`).
//! - `bounds`: the run bounds: half-planes, their cuts, sorted or in order.
//! - `lattice`: the lattice directions for thin cones on hosts.
//! - `kernel`: the line and run loops and the cell fuse, the hot loop.
//! - `ring`: a rolling window's line loop on hosts, ARMv7-M and RISC-V,
//!   by the ring's rectangles, on the kernel's run loop.
//! - `target`: the target-specific choices, in one place.
//! - `float`: float-to-index conversions and comparisons without panics.
//! - `onepass`: a scan whose cells are each fused once
//!   ([`crate::ScanFusion::OncePerCell`]): the beams' cells collected in
//!   the caller's hash set, their evidence combined, then one fuse each.

use crate::bayes::{SKIP_BOUND_CELLS, carries_evidence, max_nonnegative, mul};
use crate::cell::{Cell, fuse_evidence_unskipped};
use crate::classify::{Bands, FixedBands, Reading};
use crate::grid::Layout;
use crate::grid::{Geometry, GridViewMut};
use crate::pattern::AsPattern;
use crate::pattern::PatternRef;
use crate::pattern::Table;
use crate::pose::sincos;
use crate::{Clamp, Error, Measurement, Pose};

mod bounds;
mod float;
mod kernel;
mod lattice;
mod onepass;
mod ring;
mod scan;
mod target;
#[cfg(test)]
mod tests;

use bounds::*;
use float::{ceil_index, fixed_point, floor_index, fmax, fmin, gt, le, wide_mul};
use kernel::*;
use lattice::*;
pub(crate) use onepass::{CellSet, collect_beam, fuse_collected};
use ring::*;
use scan::*;
use target::*;

/// What one reading did to the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Update {
    /// Map cells given evidence: the cells of the cone classified free or
    /// occupied (Eq. 2). A cell already on the clamp bound that the
    /// evidence pushes against counts though its value does not change, so
    /// this is not the number of cells whose value changed.
    pub updated: usize,
    /// Cells of the region the reading covers that lie off the map, counted
    /// by interval, at no cost per cell. An upper bound on the off-map cells
    /// the reading would have changed: the region is the cone dilated by
    /// about one cell (see the module docs), so the count also takes in
    /// unknown cells along the cone's edges, and it is 0 exactly when the
    /// whole region lies on the map. Counted within about one sensor range
    /// of the map's edges: a sensor mounted farther than that from the map
    /// cannot reach it, and its cells are not counted.
    pub off_map: usize,
    /// How the reading was read.
    pub outcome: Outcome,
}

/// How a reading was interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Outcome {
    /// An echo inside the sensor's range.
    #[default]
    Echo,
    /// No echo: the whole cone was marked free.
    NoEcho,
    /// No return, trusted up to a shorter range ([`crate::NoEcho::FreeUpTo`]).
    FreeUpTo,
    /// Below the minimum range and ignored: nothing changed.
    BelowMinRange,
    /// Skipped ([`crate::Measurement::Skip`], or a no return under
    /// [`crate::NoEcho::Ignore`]): nothing changed.
    Skipped,
}

impl<C: Cell> GridViewMut<'_, C> {
    /// Apply one reading `reading` (metres) of a sensor at world pose
    /// `sensor` whose pattern is `pattern`: Eq. 2, 3 and 5 on every global
    /// cell the cone covers.
    ///
    /// Work: proportional to the cells covered (see the module docs). No
    /// heap and no recursion; the per-reading state is one `Scan` value of
    /// under 232 bytes on a 64-bit host (232 with the tests' own fields,
    /// under 256, asserted in the tests) plus a few scalars.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for a NaN/∞ pose or reading,
    /// [`Error::NegativeRange`], [`Error::NotPlaced`] for a grid not placed
    /// yet, [`Error::CellSizeMismatch`] if the pattern is empty or was built
    /// for another cell size, [`Error::CoordinateOutOfRange`] if the
    /// map reaches farther than `MAX_COORDINATE_CELLS` from zero,
    /// [`Error::UnrepresentableClamp`] if the cell type cannot hold the
    /// map's clamp, [`Error::PoseOffMap`] if the sensor is outside the map. The map is
    /// unchanged on error.
    pub fn update<P: AsPattern + ?Sized, M: Into<Measurement>>(
        &mut self,
        pattern: &P,
        sensor: Pose,
        reading: M,
    ) -> Result<Update, Error> {
        let pattern = pattern.pattern_ref();
        let reading = check(&pattern, self, &sensor, reading)?;
        Ok(apply(&pattern, self, &sensor, reading))
    }
}

/// Check a single-sensor update: finite pose on the map, matching cell size,
/// valid reading.
pub(crate) fn check<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &GridViewMut<'_, C>,
    sensor: &Pose,
    reading: impl Into<Measurement>,
) -> Result<Reading, Error> {
    sensor.check()?;
    check_cell_size(pattern, grid)?;
    check_extent(grid)?;
    let reading = Reading::new(reading, &pattern.meta.fov)?;
    grid.layout()
        .cell_of(sensor.x, sensor.y)
        .ok_or(Error::PoseOffMap)?;
    Ok(reading)
}

/// `Ok` if the whole map lies within `MAX_COORDINATE_CELLS` of zero.
pub(crate) fn check_extent<C: Cell>(grid: &GridViewMut<'_, C>) -> Result<(), Error> {
    if !grid.layout().in_range() {
        Err(Error::CoordinateOutOfRange)
    } else {
        Ok(())
    }
}

/// `Ok` if the pattern was built for the map's cell size (and neither is
/// unplaced) and the map's cell type can hold its clamp
/// ([`Cell::represents`]).
pub(crate) fn check_cell_size<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &GridViewMut<'_, C>,
) -> Result<(), Error> {
    // An unplaced grid and an empty pattern both have cell size 0: the
    // grid is refused first (it is the grid that must be placed), then any
    // pattern of another cell size, the empty one included. With the clamp
    // test of `Cell::represents` here rather than beside the extent test,
    // the Cortex-M0 footprint firmware's rig cycle stack stays at 492
    // bytes (524 there).
    let grid_cs = grid.layout().geometry.cell_size();
    let cs = pattern.meta.cell_size;
    if !(cs == grid_cs && cs > 0.0) {
        if grid_cs.to_bits() == Geometry::UNPLACED.cell_size().to_bits() {
            // The only geometry with a cell size of 0 (a placed one has at
            // least MIN_CELL_SIZE): compared as bits, no soft-float call.
            Err(Error::NotPlaced)
        } else {
            Err(Error::CellSizeMismatch)
        }
    } else if !C::represents(&grid.layout().clamp) {
        Err(Error::UnrepresentableClamp)
    } else {
        Ok(())
    }
}

/// Apply a validated reading. Infallible; visits only cells near the cone.
pub(crate) fn apply<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    reading: Reading,
) -> Update {
    apply_rotated(pattern, grid, sensor, sincos(sensor.theta), reading)
}

/// [`apply`] with the sensor's heading given as `(sin θ, cos θ)` (a rig or
/// a scan composes it without a `sincos` per sensor). On hosts a thin cone
/// between an axis and a diagonal of the grid is scanned along a lattice
/// direction ([`Scan::new_lattice`]); each kind of scan is a function of
/// its own, so that neither's code and registers depend on the other's.
#[inline(always)]
pub(crate) fn apply_rotated<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
) -> Update {
    if let Some(lattice) = use_lattice(pattern, grid.layout(), rotation, reading) {
        return apply_on_lattice(pattern, grid, sensor, rotation, reading, lattice);
    }
    apply_axis(pattern, grid, sensor, rotation, reading)
}

/// The lattice direction [`apply_rotated`] scans this reading along, if
/// any: on a host ([`LATTICE_RUNS`]) and a fixed map (not a rolling
/// window's ring, which is scanned along the axes: same bits, see
/// [`crate::rolling`]) at least 3 cells wide and
/// high, for a heading more than 18.4° from both axes
/// ([`LATTICE_SIN_COS`]), a cone thin enough ([`thin_enough_for_lattice`])
/// and a reading whose scan it shortens by enough lines ([`lattice_scan`]).
#[inline(always)]
fn use_lattice(
    pattern: &PatternRef<'_>,
    layout: &Layout,
    rotation: (f32, f32),
    reading: Reading,
) -> Option<Lattice> {
    if LATTICE_RUNS
        && layout.is_fixed()
        && libm::fabsf(rotation.0 * rotation.1) >= LATTICE_SIN_COS
        && layout.width >= 3
        && layout.height >= 3
        && thin_enough_for_lattice(pattern)
    {
        lattice_scan(pattern, rotation, reading)
    } else {
        None
    }
}

/// What a reading says before any cell is visited: its [`Outcome`] in an
/// otherwise empty [`Update`], and its bands (`None`: nothing to do).
#[inline(always)]
fn start(pattern: &PatternRef<'_>, reading: Reading) -> (Update, Option<Bands>) {
    let outcome = match reading {
        Reading::Echo(_) => Outcome::Echo,
        Reading::NoEcho => Outcome::NoEcho,
        Reading::FreeTo(_) => Outcome::FreeUpTo,
        Reading::Ignored => Outcome::BelowMinRange,
        Reading::Skipped => Outcome::Skipped,
    };
    let update = Update {
        outcome,
        ..Update::default()
    };
    (update, Bands::new(reading, pattern.meta.cell_size))
}
