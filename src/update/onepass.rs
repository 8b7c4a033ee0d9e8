//! The single-pass scan ([`crate::ScanFusion::OncePerCell`]): every map
//! cell that the beams of one scan cover is fused (Eq. 5) at most once,
//! with the evidence of all the beams that cover it combined first.
//!
//! ```text
//! beam k ──► Scan (scan.rs), same lines, runs and cells as kernel.rs
//!              │  per visited cell: entry Occup0 and Dc², Eq. 2 (band)
//!              ▼
//!            CellSet::add: (cell index, band, Occup0), combined with the
//!              │           cell's earlier beams of this scan (the rule below)
//!              ▼  after the last beam
//!            fuse_collected: per distinct cell, Eq. 3 (trust floors), then
//!                            Eq. 5 once, through kernel.rs's `fuse_cell`
//! ```
//!
//! **The rule ("hits first, footprints add").** A cell that some beam of
//! the scan classifies occupied (Eq. 2's band around the echo) takes only
//! the evidence of the beams that hit it; one that only pass-throughs cover
//! takes theirs. Within the winning class, the beams' footprints add: Eq. 1
//! says `Occup0 = ½(1 − A/Acell)` for the area `A` of the cell inside the
//! field of view, so the union of beams whose footprints in the cell do not
//! overlap has `1 − 2·Occup0 = Σ (1 − 2·Occup0ᵢ)`, capped at the whole
//! cell: `Occup0 = max(0, Σ Occup0ᵢ − (k − 1)/2)`, taken pairwise as
//! `max(0, a + b − ½)`. That is Eq. 1 for the scan's field of view (the
//! union of its beams), then Eq. 3 (the trust floors) and Eq. 5 once: the
//! scan is one observation of the cell. The per-beam path instead applies
//! Eq. 5 once per beam; the beams' regions are dilated by about a cell
//! (`(Cs + h)/2`, see the update module's docs), so neighbouring beams
//! overlap on the cells along their shared edge, and with a trust floor
//! (`q = max(Occup0, floor)`) a beam that grazes a cell counts as much as
//! one that covers it: the same part of the same scan is counted two or
//! more times, more near the sensor, where all beams meet. Why not the
//! strongest beam alone: for beams that tile the cell (a laser whose beam
//! width equals its increment), the strongest under-states the covered
//! area, the sum is Eq. 1 exactly; with a trust floor both give the floor
//! on any cell covered more than the floor's share, so on the recommended
//! laser setting they differ only on cells barely grazed. Why hits first:
//! the echo is the one thing the scan says about the cell's obstacle, and
//! fusing a pass-through as well would cancel part of it within one scan
//! (OctoMap's `insertPointCloud` makes the same choice: a cell in the
//! occupied key set is dropped from the free one). The cost of the rule:
//! a cell whose beams overlap in angle (beams wider than their increment)
//! is counted more covered than it is, capped at fully covered.
//!
//! **Work.** Per visited cell, the kernel's lattice entry and `Dc²` plus
//! one look-up in a sparse set (two loads, two comparisons); per distinct
//! cell, one fuse. The scratch is the caller's ([`OnePassScratch`]): a
//! `u32` per map cell (never cleared, never read before it is checked)
//! and an 8-byte [`CellSlot`] per distinct cell the scan may cover.
//! Nothing allocated. An open-addressing hash table of 12-byte slots over
//! the covered cells alone (no per-map-cell index) was tried first: on the
//! 30 m room scan of `docs/LASER.md` its random probes into 6 MB made the
//! single pass 5.2× slower than the per-beam path (58.5 ms against
//! 11.2 ms a scan), so the index follows the map's own layout instead.

use super::*;
use crate::scan::{CellSlot, OnePassScratch};

/// The one-pass state of a scan, a sparse set over the caller's scratch:
/// `cells[..len]` lists the cells added, in order, each with its combined
/// evidence; `index[i]` is where map cell `i` sits in that list, valid
/// only if `cells[index[i]]` names `i` back. No slot ever needs clearing
/// (a stale or arbitrary `index` entry fails that test), so a scan starts
/// with `len = 0` and costs nothing per map cell.
pub(crate) struct CellSet<'s> {
    index: &'s mut [u32],
    cells: &'s mut [CellSlot],
    len: usize,
}

/// The scratch holds no more distinct cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Full;

impl<'s> CellSet<'s> {
    /// An empty set over `scratch`.
    pub(crate) fn new(scratch: OnePassScratch<'s>) -> Self {
        // Positions are `u32`: a longer list is used to `u32::MAX` slots.
        let n = scratch.cells.len().min(u32::MAX as usize);
        CellSet {
            index: scratch.index,
            cells: scratch.cells.get_mut(..n).unwrap_or_default(),
            len: 0,
        }
    }

    /// Map cells the index covers.
    pub(crate) fn map_cells(&self) -> usize {
        self.index.len()
    }

    /// Distinct cells the set can hold.
    pub(crate) fn capacity(&self) -> usize {
        self.cells.len()
    }

    /// Cells in the set.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Add the evidence `value` of one beam for map cell `key` (see
    /// [`encode`]), combined with what earlier beams of the scan gave it
    /// ([`combine`]). `Err(Full)` if it is a new cell and the set holds
    /// [`CellSet::capacity`] cells already, or `key` is past the index;
    /// nothing changes then. Two loads and two comparisons to find the
    /// cell: `index` is read where the map is (the same locality), and a
    /// cell seen again was, in all but the first beam, added by a
    /// neighbouring beam a moment ago.
    #[inline(always)]
    pub(crate) fn add(&mut self, key: u32, value: f32) -> Result<(), Full> {
        let Some(at) = self.index.get_mut(key as usize) else {
            return Err(Full);
        };
        let p = *at as usize;
        if p < self.len
            && let Some(slot) = self.cells.get_mut(p)
            && slot.key == key
        {
            slot.value = combine(slot.value, value);
            return Ok(());
        }
        let Some(slot) = self.cells.get_mut(self.len) else {
            return Err(Full);
        };
        *slot = CellSlot { key, value };
        // `len < cells.len()`, a slice of 8-byte slots, and the index
        // takes `u32` positions: the caller's `cells` is at most `u32::MAX`
        // long (checked per scan), so the cast is exact.
        *at = self.len as u32;
        self.len += 1;
        Ok(())
    }

    /// Empty the set: O(1).
    pub(crate) fn clear(&mut self) {
        self.len = 0;
    }
}

/// A beam's evidence for a cell, before the trust floors: its lattice
/// entry `Occup0` (in `[0, ½)`), negated (the sign bit set, exactly) in
/// the occupied band, as Eq. 2 classifies the cell for that beam.
#[inline(always)]
fn encode(o0: f32, occupied: bool) -> f32 {
    if occupied { -o0 } else { o0 }
}

/// Eq. 1 for the union of two footprints in one cell that do not overlap:
/// covered fractions `1 − 2a` and `1 − 2b` add, capped at the whole cell.
#[inline(always)]
fn union(a: f32, b: f32) -> f32 {
    let c = a + b - 0.5;
    if c > 0.0 { c } else { 0.0 }
}

/// The module's rule on two encoded evidences of one cell: an echo beats
/// a pass-through; within a class the footprints add ([`union`]).
#[inline(always)]
fn combine(old: f32, new: f32) -> f32 {
    match (old.is_sign_negative(), new.is_sign_negative()) {
        (false, true) => new,
        (true, false) => old,
        (false, false) => union(old, new),
        (true, true) => -union(-old, -new),
    }
}

/// Walk one validated beam as [`apply_rotated`] would (the same scan
/// kind, lines, runs and cells) on the map of `layout` and `cells` cells,
/// adding each cell's evidence to `set`
/// instead of fusing it. Returns the beam's [`Update`] with `updated` 0
/// (the cells are fused later, by [`fuse_collected`]) and its `off_map`;
/// `Err(Full)` when the set overflows (the map is not touched either way).
pub(crate) fn collect_beam(
    pattern: &PatternRef<'_>,
    (layout, cells): (&Layout, usize),
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
    set: &mut CellSet<'_>,
) -> Result<Update, Full> {
    let layout = *layout;
    if let Some(lattice) = use_lattice(pattern, &layout, rotation, reading) {
        if lattice.halves() {
            collect_lattice::<true>(
                pattern, &layout, cells, sensor, rotation, reading, lattice, set,
            )
        } else {
            collect_lattice::<false>(
                pattern, &layout, cells, sensor, rotation, reading, lattice, set,
            )
        }
    } else if layout.is_fixed() {
        collect_axis::<false>(pattern, &layout, cells, sensor, rotation, reading, set)
    } else {
        collect_axis::<true>(pattern, &layout, cells, sensor, rotation, reading, set)
    }
}

impl Scan<'_> {
    /// [`Scan::fuse_run`] without the fuse: the run of cells at buffer
    /// indices `begin, begin + stride, …` (`count` of them), the first at
    /// coordinates `start`, each with evidence added to `set`.
    #[inline(always)]
    fn collect_run(
        &self,
        (begin, stride, count): (usize, usize, usize),
        start: (i32, i32),
        set: &mut CellSet<'_>,
    ) -> Result<(), Full> {
        let mut w = self.walk(start);
        let mut at = begin;
        for _ in 0..count {
            let (o0, d2) = self.step(&mut w);
            if carries_evidence(o0) {
                let occupied = if d2 <= self.bands.free {
                    Some(false)
                } else if d2 < self.bands.occupied {
                    Some(true)
                } else {
                    None
                };
                if let Some(occupied) = occupied {
                    // Below the buffer's length, which fits `u32` minus
                    // the empty key (checked per scan).
                    set.add(at as u32, encode(o0, occupied))?;
                }
            }
            at = at.wrapping_add(stride);
        }
        Ok(())
    }
}

/// [`apply_axis_on`]'s line loop ([`axis_lines`], the hosts' form on
/// every target), collecting.
#[allow(clippy::too_many_arguments)]
fn collect_axis<const RING: bool>(
    pattern: &PatternRef<'_>,
    layout: &Layout,
    n_cells: usize,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
    set: &mut CellSet<'_>,
) -> Result<Update, Full> {
    let (mut update, bands) = start(pattern, reading);
    let Some(bands) = bands else {
        return Ok(update);
    };
    let (scan, first, last) = Scan::new::<RING>(pattern, layout, sensor, rotation, &bands);
    let stride = (scan.run.stride as usize).max(1);
    axis_lines::<RING, Full>(
        &scan,
        layout,
        (first, last),
        &mut update,
        |(begin, end, count), start| {
            // A span past the buffer (never, for cells on the map) adds
            // nothing.
            if end >= n_cells {
                return Ok(0);
            }
            scan.collect_run((begin, stride, count), start, set)?;
            Ok(0)
        },
    )?;
    Ok(update)
}

/// [`apply_lattice`]'s line loop, collecting.
#[allow(clippy::too_many_arguments)]
fn collect_lattice<const KNIGHT: bool>(
    pattern: &PatternRef<'_>,
    layout: &Layout,
    n_cells: usize,
    sensor: &Pose,
    rotation: (f32, f32),
    reading: Reading,
    lattice: Lattice,
    set: &mut CellSet<'_>,
) -> Result<Update, Full> {
    let (mut update, bands) = start(pattern, reading);
    let Some(bands) = bands else {
        return Ok(update);
    };
    let (scan, first, last) = Scan::new_lattice(pattern, layout, sensor, rotation, &bands, lattice);
    let (run_stride, line_stride) = (scan.run.stride, scan.line.stride);
    let stride = (run_stride as usize).max(1);
    for line in first..=last {
        let Some((lo, hi)) = scan.run_range::<false>(line, 0) else {
            continue;
        };
        let (ca, cb) = scan.clip_at::<KNIGHT>(line);
        let (a, b) = (lo.max(ca), hi.min(cb));
        if !count_off_map((lo, hi), (a, b), &mut update.off_map) {
            continue;
        }
        let row =
            (scan.row0 as usize).wrapping_add((line as usize).wrapping_mul(line_stride as usize));
        let begin = row.wrapping_add((a as usize).wrapping_mul(run_stride as usize));
        let end = row.wrapping_add((b as usize).wrapping_mul(run_stride as usize));
        if begin > end || end >= n_cells {
            continue;
        }
        let count = (b - a + 1) as usize;
        scan.collect_run((begin, stride, count), scan.at(line, a), set)?;
    }
    Ok(update)
}

/// Fuse every cell of `set` once, in the order added, with its combined
/// evidence: Eq. 3 with the pattern's trust floors and Eq. 5 through the
/// kernel's [`fuse_cell`] (the same bits as a beam that alone covered the
/// cell with that entry), then empty the set. Returns the cells fused.
pub(crate) fn fuse_collected<C: Cell>(
    pattern: &PatternRef<'_>,
    grid: &mut GridViewMut<'_, C>,
    set: &mut CellSet<'_>,
) -> usize {
    let clamp = grid.layout().clamp;
    let t = pattern.table();
    let floors = (t.free_floor, t.occupied_floor);
    // Band of `Dc² = 0` free, of 1 occupied: the cell's class, as stored.
    let bands = FixedBands {
        free: 0,
        occupied: 2,
    };
    let cells = grid.cells_mut();
    let mut fused = 0;
    for slot in set.cells.iter().take(set.len) {
        let Some(cell) = cells.get_mut(slot.key as usize) else {
            continue;
        };
        let d2 = i64::from(slot.value.is_sign_negative());
        fuse_cell::<C, SKIP_BOUND_CELLS>(cell, libm::fabsf(slot.value), d2, &bands, floors, &clamp);
        fused += 1;
    }
    set.clear();
    fused
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rule_is_hits_first_then_footprints_add() {
        // A pass-through never displaces an echo, whatever the order.
        assert_eq!(combine(encode(0.2, true), encode(0.0, false)), -0.2);
        assert_eq!(combine(encode(0.0, false), encode(0.2, true)), -0.2);
        // Two half-cell footprints make a whole one; two slivers add up.
        assert_eq!(combine(0.25, 0.25), 0.0);
        assert_eq!(combine(0.375, 0.375), 0.25);
        assert_eq!(combine(encode(0.375, true), encode(0.375, true)), -0.25);
        // Never past a fully covered cell.
        assert_eq!(combine(0.0, 0.1), 0.0);
        // -0.0 (an occupied cell fully covered) stays occupied.
        assert!(combine(encode(0.0, true), 0.3).is_sign_negative());
    }

    #[test]
    fn a_full_set_refuses_new_cells_and_clears() {
        // An index of arbitrary values: the set needs no clearing.
        let mut index: [u32; 64] = core::array::from_fn(|k| (k as u32 * 7) % 5);
        let mut cells = [CellSlot::EMPTY; 5];
        let mut set = CellSet::new(OnePassScratch::new(&mut index, &mut cells));
        assert_eq!(set.capacity(), 5);
        for k in 0..5 {
            assert_eq!(set.add(k * 10 + 3, 0.25), Ok(()));
        }
        // A known cell combines, a new one is refused, as is one past the index.
        assert_eq!(set.add(3, 0.25), Ok(()));
        assert_eq!(set.add(4, 0.1), Err(Full));
        assert_eq!(set.add(64, 0.1), Err(Full));
        assert_eq!(set.len(), 5);
        set.clear();
        assert_eq!(set.len(), 0);
        assert_eq!(set.add(43, 0.1), Ok(()));
        assert_eq!(set.len(), 1);
        assert_eq!(
            cells[0],
            CellSlot {
                key: 43,
                value: 0.1
            }
        );
    }
}
