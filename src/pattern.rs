//! The Sensor Occupancy Pattern (SOP, paper §3.1, Fig. 2): the a-priori
//! occupancy `Occup0` of the cells around a sensor, computed once per sensor
//! type and cell size.
//!
//! Eq. 1: `Occup0(s, c) = ½ · (1 − Area(FOV ∩ c) / Area(c))`, with the area of
//! the cone ∩ square computed exactly ([`crate::area`]).
//!
//! **Layout.** The pattern is a table over a lattice in the sensor's frame
//! (x along the sensor's axis, sensor at the origin) with spacing
//! `h = Cs / K`, `K` the *oversampling* factor. Entry `(i, j)` holds Eq. 1 for
//! the `Cs × Cs` cell centred at lattice point `(i·h, j·h)`. With `K = 1` the
//! lattice points are the centres of the paper's sensor-frame cells, the
//! sensor sitting at the centre of cell `(0, 0)`: the table *is* the paper's
//! SOP. The cone is symmetric about its axis, so only rows `j >= 0` are
//! stored, which halves the memory.
//!
//! Each entry stores `Occup0` itself, a probability in `[0, 0.5]`, so Eq. 3
//! per reading is a choice: free is `Occup0`, occupied `1 − Occup0`, unknown
//! `0.5`.
//!
//! **Placing the pattern in the world** (the paper's "simple interpolation
//! scheme"): each global cell centre is transformed into the sensor's frame
//! and takes the value of the *nearest* lattice entry (nearest-neighbour
//! interpolation). Nearest-neighbour keeps a reading's per-cell work to one
//! table load with no logarithm or division. Its error, measured in
//! `tests/placement.rs` against Eq. 1 evaluated exactly for the rotated global
//! cell, is documented in the README; a larger `K` reduces it at `K²` times
//! the memory.
//!
//! Cost: building takes one exact area per entry (about 100 flops, a few
//! `sqrtf` and `asinf` for entries on the arc) — done once. Memory:
//! `4 · capacity` bytes of values plus an 80-byte header (88 on a 64-bit
//! host); [`pattern_capacity`] gives the entries needed.

use crate::area::{Rect, Sector};
use crate::{Error, FieldOfView};

/// Largest oversampling factor `K` accepted by [`Pattern::build`].
pub const MAX_OVERSAMPLE: u32 = 8;

/// An upper bound of `sin x` for `0 <= x <= π/2`, usable in `const fn`:
/// the Taylor polynomial to x⁵ (which bounds `sin` from above there), times
/// `1 + 1e-6` to cover f32 rounding.
const fn sin_upper(x: f32) -> f32 {
    let x2 = x * x;
    x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)) * (1.0 + 1e-6)
}

/// The largest integer strictly below `x`, for `0 < x < 1e7` (`ceil(x) − 1`
/// in a `const fn`).
const fn last_below(x: f32) -> usize {
    let t = x as usize;
    if t as f32 == x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `(i_min, cols, rows)` of the table, or `None` for invalid input.
const fn table_shape(
    fov: &FieldOfView,
    cell_size: f32,
    oversample: u32,
) -> Option<(i32, usize, usize)> {
    if !cell_size.is_finite()
        || cell_size < crate::grid::MIN_CELL_SIZE
        || cell_size > crate::grid::MAX_CELL_SIZE
        || oversample == 0
        || oversample > MAX_OVERSAMPLE
    {
        return None;
    }
    let k = oversample as f32;
    let per_metre = k / cell_size;
    // Lattice columns i with i·h in (−Cs/2, r + Cs/2): the cone has u >= 0.
    let i_min = -(((oversample - 1) / 2) as i32);
    let i_end = fov.max_range() * per_metre + 0.5 * k;
    let v_max = fov.max_range() * sin_upper(0.5 * fov.angle());
    let j_end = v_max * per_metre + 0.5 * k;
    // Table sides below 2^22 keep lattice coordinates exact in f32 and the
    // lookup's i32 arithmetic far from overflow.
    if !(i_end < 4.0e6 && j_end < 4.0e6) {
        return None;
    }
    let cols = (last_below(i_end) as i32 - i_min + 1) as usize;
    let rows = last_below(j_end) + 1;
    Some((i_min, cols, rows))
}

/// Entries a pattern needs for `fov` at `cell_size` metres and oversampling
/// `oversample` (`K`); `usize::MAX` for invalid arguments (which
/// [`Pattern::build`] reports as a typed error).
///
/// A `const fn`, so a buffer can be sized at compile time. The value is exact
/// for the layout [`Pattern::build`] uses (the two compute the same shape).
///
/// # Examples
/// ```
/// use cpm::{pattern_capacity, FieldOfView, Pattern};
/// const N: usize = pattern_capacity(&FieldOfView::POLAROID_6500, 0.1, 1);
/// static SONAR: Pattern<N> = Pattern::empty();
/// let p = Pattern::<N>::new(&FieldOfView::POLAROID_6500, 0.1, 1)?;
/// assert_eq!(p.len(), N);
/// # Ok::<(), cpm::Error>(())
/// ```
pub const fn pattern_capacity(fov: &FieldOfView, cell_size: f32, oversample: u32) -> usize {
    match table_shape(fov, cell_size, oversample) {
        Some((_, cols, rows)) => cols.saturating_mul(rows),
        None => usize::MAX,
    }
}

/// A pattern's parameters, named once, so that its capacity (at compile
/// time) and its build (at run time) cannot disagree.
///
/// # Examples
/// ```
/// use cpm::{FieldOfView, Pattern, PatternSpec};
/// const SONAR_10CM: PatternSpec = PatternSpec::new(FieldOfView::POLAROID_6500, 0.1, 1);
/// static SOP: Pattern<{ SONAR_10CM.capacity() }> = Pattern::empty();
/// let p: Pattern<{ SONAR_10CM.capacity() }> = Pattern::from_spec(&SONAR_10CM)?;
/// assert_eq!(p.len(), SONAR_10CM.capacity());
/// # Ok::<(), cpm::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternSpec {
    /// The sensor's field of view.
    pub fov: FieldOfView,
    /// The grid's cell size, metres.
    pub cell_size: f32,
    /// The oversampling factor `K` (1 = the paper's SOP).
    pub oversample: u32,
    /// The free and occupied floors of [`Pattern::limit_trust`] that a
    /// pattern built from this spec starts with (`(0.0, 0.0)`: full trust,
    /// the paper's Eq. 3). Checked when the pattern is built.
    pub trust: (f32, f32),
}

impl PatternSpec {
    /// The parameters of a pattern, with full trust (the paper's model).
    pub const fn new(fov: FieldOfView, cell_size: f32, oversample: u32) -> Self {
        PatternSpec {
            fov,
            cell_size,
            oversample,
            trust: (0.0, 0.0),
        }
    }

    /// The same spec whose patterns start with [`Pattern::limit_trust`]`(free,
    /// occupied)`: a whole sensor setting in one `const`. The floors are
    /// checked when a pattern is built from the spec (as
    /// [`Pattern::limit_trust`] checks them).
    ///
    /// # Examples
    /// ```
    /// use cpm::{FieldOfView, NoEcho, Pattern, PatternSpec};
    /// // A 2-D laser's 1° beam, 30 m, 81.9 m meaning "no return".
    /// const BEAM: FieldOfView = cpm::field_of_view!(30.0, 0.0174533, 0.05;
    ///     no_echo = NoEcho::Ignore, no_return_at = 81.9);
    /// const LASER: PatternSpec = PatternSpec::new(BEAM, 0.1, 2).with_trust(0.45, 0.36);
    /// let p = Pattern::<{ LASER.capacity() }>::from_spec(&LASER)?;
    /// assert_eq!(p.trust(), (0.45, 0.36));
    /// let bad = PatternSpec::new(BEAM, 0.1, 2).with_trust(0.6, 0.0);
    /// assert!(Pattern::<{ LASER.capacity() }>::from_spec(&bad).is_err());
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub const fn with_trust(self, free: f32, occupied: f32) -> Self {
        PatternSpec {
            trust: (free, occupied),
            ..self
        }
    }

    /// Entries the pattern needs: [`pattern_capacity`] of these parameters
    /// (`usize::MAX` if they are invalid, which a `Pattern<{ .. }>` type
    /// then fails to compile with).
    pub const fn capacity(&self) -> usize {
        pattern_capacity(&self.fov, self.cell_size, self.oversample)
    }
}

/// The header of a pattern: everything but the values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Meta {
    pub(crate) fov: FieldOfView,
    pub(crate) cell_size: f32,
    pub(crate) oversample: u32,
    /// Lattice spacing `h`.
    pub(crate) spacing: f32,
    /// First lattice column of the table, and its number of rows.
    i_min: i32,
    rows: i32,
    /// Fixed-point fraction bits and metres-to-fixed scale: see [`Table`].
    frac: u32,
    scale: f32,
    cols: usize,
    len: usize,
    /// `(sin, cos)` of half the perception angle, for the update's scan.
    pub(crate) half_angle: (f32, f32),
    /// The least `Occup0` a free and an occupied reading use (see
    /// [`Pattern::limit_trust`]); 0 is full trust.
    free_floor: f32,
    occupied_floor: f32,
}

impl Meta {
    const EMPTY: Meta = Meta {
        fov: FieldOfView::EMPTY,
        cell_size: 0.0,
        oversample: 0,
        spacing: 0.0,
        i_min: 0,
        rows: 0,
        frac: 0,
        scale: 0.0,
        cols: 0,
        len: 0,
        half_angle: (0.0, 0.0),
        free_floor: 0.0,
        occupied_floor: 0.0,
    };
}

/// A size-erased, borrowed pattern: what rigs and updates hold. An
/// implementation detail of [`AsPattern`].
#[doc(hidden)]
#[derive(Debug, Clone, Copy)]
pub struct PatternRef<'p> {
    pub(crate) meta: &'p Meta,
    values: &'p [f32],
}

mod sealed {
    pub trait Sealed {}
}

/// What updates, scans and rigs read a pattern from: a [`Pattern`] (its own
/// fixed buffer, for a `static`) or a [`PatternSlice`] (a caller's buffer of
/// run-time size, or a table in flash). Sealed.
pub trait AsPattern: sealed::Sealed {
    /// The pattern, borrowed.
    #[doc(hidden)]
    fn pattern_ref(&self) -> PatternRef<'_>;
}

impl<const N: usize> sealed::Sealed for Pattern<N> {}
impl<const N: usize> AsPattern for Pattern<N> {
    #[inline]
    fn pattern_ref(&self) -> PatternRef<'_> {
        self.as_ref()
    }
}

impl sealed::Sealed for PatternSlice<'_> {}
impl AsPattern for PatternSlice<'_> {
    #[inline]
    fn pattern_ref(&self) -> PatternRef<'_> {
        PatternRef {
            meta: &self.meta,
            values: self.values.get(..self.meta.len).unwrap_or(&[]),
        }
    }
}

/// A pattern in a buffer the caller owns, of a size known only at run time
/// (a `vec![0.0; spec.capacity()]` on a host, so no capacity is guessed), or
/// borrowed from a table of values built elsewhere (a `static` in flash: no
/// RAM copy). Header 80 bytes on a 32-bit target plus the borrow.
///
/// # Examples
/// ```
/// use cpm::{FieldOfView, Geometry, Grid, PatternSlice, PatternSpec, Pose};
/// // A laser beam whose range comes from the data, at run time.
/// let range = 25.0;
/// let spec = PatternSpec::new(FieldOfView::new(range, 0.5f32.to_radians(), 0.0)?, 0.05, 1);
/// let mut buf = vec![0.0f32; spec.capacity()];
/// let beam = PatternSlice::build(&spec, &mut buf)?;
/// let mut map: Grid<64, 64> = Grid::new(Geometry::new(0.05, 0.0, 0.0)?);
/// assert!(map.update(&beam, Pose::new(0.1, 1.6, 0.0), 2.0)?.updated > 0);
/// // The same values, borrowed again without building.
/// let again = PatternSlice::restore(&spec, beam.values())?;
/// assert_eq!(again.values(), beam.values());
/// # Ok::<(), cpm::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct PatternSlice<'a> {
    meta: Meta,
    values: &'a [f32],
}

impl<'a> PatternSlice<'a> {
    /// Build the pattern of `spec` into `buf`, which must hold at least
    /// `spec.capacity()` entries.
    ///
    /// # Errors
    /// As [`Pattern::build`], with `buf.len()` as the capacity.
    pub fn build(spec: &PatternSpec, buf: &'a mut [f32]) -> Result<Self, Error> {
        let mut meta = checked_shape(&spec.fov, spec.cell_size, spec.oversample, buf.len())?;
        check_floors(spec.trust.0, spec.trust.1)?;
        (meta.free_floor, meta.occupied_floor) = spec.trust;
        fill(buf, &meta);
        let values: &'a [f32] = buf;
        Ok(PatternSlice { meta, values })
    }

    /// Borrow values built elsewhere (by [`Pattern::values`] or
    /// [`PatternSlice::values`] for the same spec, typically a `static`
    /// table that a build script wrote).
    ///
    /// # Errors
    /// As [`Pattern::restore`].
    pub fn restore(spec: &PatternSpec, values: &'a [f32]) -> Result<Self, Error> {
        let mut meta = checked_shape(&spec.fov, spec.cell_size, spec.oversample, values.len())?;
        check_floors(spec.trust.0, spec.trust.1)?;
        (meta.free_floor, meta.occupied_floor) = spec.trust;
        check_values(values, meta.len)?;
        Ok(PatternSlice { meta, values })
    }

    /// See [`Pattern::limit_trust`].
    ///
    /// # Errors
    /// As [`Pattern::limit_trust`]; unchanged on error.
    pub fn limit_trust(&mut self, free: f32, occupied: f32) -> Result<(), Error> {
        check_floors(free, occupied)?;
        self.meta.free_floor = free;
        self.meta.occupied_floor = occupied;
        Ok(())
    }

    /// The stored `Occup0` of each entry (see [`Pattern::values`]).
    pub fn values(&self) -> &'a [f32] {
        self.values.get(..self.meta.len).unwrap_or(&[])
    }

    /// Entries in use.
    pub fn len(&self) -> usize {
        self.meta.len
    }

    /// Whether the pattern has no entries (never, once built).
    pub fn is_empty(&self) -> bool {
        self.meta.len == 0
    }

    /// `Occup0` at sensor-frame point `(u, v)` metres, as the update uses it.
    pub fn occup0(&self, u: f32, v: f32) -> f32 {
        let t = self.pattern_ref().table();
        t.lookup(t.fixed_point(u), t.fixed_point(v))
    }
}

/// Fill `values[..meta.len]` with Eq. 1 for the lattice `meta` describes,
/// the rest with 0.
fn fill(values: &mut [f32], meta: &Meta) {
    let (i_min, cols, needed) = (meta.i_min, meta.cols, meta.len);
    let (spacing, cell_size) = (meta.spacing, meta.cell_size);
    let sector = Sector::new(meta.fov.max_range(), 0.0, meta.fov.angle());
    for (k, slot) in values.iter_mut().enumerate() {
        *slot = if k < needed {
            let i = i_min + (k % cols.max(1)) as i32;
            let j = k / cols.max(1);
            let rect = Rect::square(i as f32 * spacing, j as f32 * spacing, cell_size);
            // Divide by the rectangle's own (rounded) area so that a cell
            // wholly inside the cone gets a fraction of exactly 1.
            let fraction = sector.intersect_area(&rect) / rect.area();
            occup0(snap(fraction))
        } else {
            0.0
        };
    }
}

/// `Ok` if `values` has exactly `len` entries, each in `[0, 0.5]`.
fn check_values(values: &[f32], len: usize) -> Result<(), Error> {
    if values.len() != len {
        return Err(Error::InvalidDimensions);
    }
    for &v in values {
        if !v.is_finite() {
            return Err(Error::NonFinite);
        }
        if !(0.0..=0.5).contains(&v) {
            return Err(Error::InvalidProbability);
        }
    }
    Ok(())
}

/// `Ok` for trust floors in `[0, 0.5)`.
fn check_floors(free: f32, occupied: f32) -> Result<(), Error> {
    if free.is_nan() || occupied.is_nan() {
        return Err(Error::NonFinite);
    }
    if !((0.0..0.5).contains(&free) && (0.0..0.5).contains(&occupied)) {
        return Err(Error::InvalidProbability);
    }
    Ok(())
}

impl<'p> PatternRef<'p> {
    /// The lookup table, copied out of the header into a small value so that
    /// the update loop keeps it in registers (loads through `&Meta` cannot be
    /// hoisted past the loop's stores to the map).
    #[inline(always)]
    pub(crate) fn table(&self) -> Table<'p> {
        let m = self.meta;
        let one = 1i32 << m.frac;
        Table {
            frac: m.frac,
            free_floor: m.free_floor,
            occupied_floor: m.occupied_floor,
            scale: m.scale,
            col_bias: (one >> 1).wrapping_add((-m.i_min).wrapping_mul(one)),
            row_bias: one >> 1,
            cols: m.cols as u32,
            rows: m.rows,
            values: self.values,
        }
    }
}

/// The largest fixed-point coordinate the table handles, `2^29`: sums of two
/// stay inside `i32` and squares of two inside `i64`.
const FIXED_LIMIT: f32 = 536_870_912.0;

/// The pattern's values and the constants to index them, in fixed point.
///
/// Sensor-frame coordinates are carried as integers in units of `h / 2^frac`
/// (`h` the lattice spacing), so that the update loop steps along a row with
/// integer adds and finds the nearest lattice entry with a shift: no
/// float-to-integer conversion per cell (a dozen instructions on x86, and a
/// soft-float call on a Cortex-M0). `frac` is chosen per pattern so that
/// every coordinate the update visits stays below [`FIXED_LIMIT`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Table<'p> {
    /// See [`Pattern::limit_trust`].
    pub(crate) free_floor: f32,
    pub(crate) occupied_floor: f32,
    pub(crate) frac: u32,
    /// `2^frac / h`: metres to fixed-point units.
    pub(crate) scale: f32,
    /// `(½ − i_min)·2^frac` and `½·2^frac`: see [`Table::index`].
    col_bias: i32,
    row_bias: i32,
    cols: u32,
    rows: i32,
    values: &'p [f32],
}

impl Table<'_> {
    /// Metres to fixed-point units, rounded and saturated at
    /// `±FIXED_LIMIT` (NaN becomes 0; callers pass finite values). Out of
    /// line on cores without an FPU (`bayes::SOFT_FLOAT`): a scan calls it
    /// six times per reading, and each inlined copy is a dozen soft-float
    /// calls (about 490 bytes of a Cortex-M0's flash in all).
    #[inline]
    pub(crate) fn fixed_point(&self, x: f32) -> i32 {
        if crate::bayes::SOFT_FLOAT {
            fixed_point_outlined(self.scale, x)
        } else {
            to_fixed_point(self.scale, x)
        }
    }

    /// The index of the lattice entry nearest sensor-frame point `(u, v)`
    /// (fixed point), `None` outside the table (see [`Table::slot`]).
    #[cfg(test)]
    pub(crate) fn index(&self, u: i32, v: i32) -> Option<usize> {
        let (bu, bv) = self.biased((u, v));
        // Past the slice is outside (the 64-bit slot leaves the row test to
        // the slice, see `Table::slot_wide`).
        let k = self.slot(bu, bv);
        (k < self.values.len()).then_some(k)
    }

    /// `(u, v)` with the table's biases added: the form
    /// [`Table::lookup_biased`] takes, so that a run adds them once.
    #[inline(always)]
    pub(crate) fn biased(&self, (u, v): (i32, i32)) -> (i32, i32) {
        (u.wrapping_add(self.col_bias), v.wrapping_add(self.row_bias))
    }

    /// The index of the lattice entry nearest the biased point `(bu, bv)`,
    /// past the table's entries outside it: `⌊u/h + ½⌋ − i_min` and
    /// `⌊v/h + ½⌋` by arithmetic shifts, `j` folded onto the stored half,
    /// and one range test on the column (a negative `i` wraps to a huge
    /// `u32`).
    ///
    /// Rounding is half-up in the *signed* sensor frame, `j = ⌊v/h + ½⌋`,
    /// before folding `j` onto the stored half (`|j|`): cell centres exactly
    /// half-way between lattice rows (round-number poses) then step through
    /// the rows one by one on both sides of the axis, instead of skipping or
    /// doubling rows as rounding `|v|` would.
    ///
    /// On a 64-bit target the row test is left to the slice's own bounds
    /// check ([`Table::slot_wide`]); elsewhere the row is clamped and the
    /// column tested ([`Table::slot_narrow`]). Outside the table the index
    /// is one past the slice either way. The same entry either way
    /// (tested).
    #[inline(always)]
    fn slot(&self, bu: i32, bv: i32) -> usize {
        if usize::BITS >= 64 {
            self.slot_wide(bu, bv)
        } else {
            self.slot_narrow(bu, bv)
        }
    }

    /// [`Table::slot`] for a 32-bit `usize`: the row clamped to `rows`, so
    /// that `j·cols + i` (with `i < cols`) lies past the table's
    /// `rows·cols` entries exactly when `j >= rows`, and cannot wrap (a
    /// table of 4-byte entries fits the address space, so `rows·cols +
    /// cols` stays below 2^31). A clamp and the column test instead of two
    /// tests: Cortex-M4F 39,055 → 38,282 instructions per rig cycle.
    #[inline(always)]
    fn slot_narrow(&self, bu: i32, bv: i32) -> usize {
        let i = (bu >> self.frac) as u32;
        let j = (bv >> self.frac).unsigned_abs();
        let j = if j < self.rows as u32 {
            j
        } else {
            self.rows as u32
        };
        if i < self.cols {
            j as usize * self.cols as usize + i as usize
        } else {
            usize::MAX
        }
    }

    /// [`Table::slot`] with the column test only, for a 64-bit `usize`:
    /// `j·cols + i` is then below `2^31·2^32 + 2^32` and cannot wrap, and
    /// with `i < cols` it is below the table's `rows·cols` entries (the
    /// slice's length, see [`PatternRef::table`]) exactly when `j < rows`,
    /// so the slice's bounds check is the row test: one comparison fewer
    /// per visited cell (x86 `rig_cycles` 45,738 → 44,029 instructions).
    /// A column outside the table takes row `rows` (`rows·cols + i` is
    /// past the slice), a conditional move from the table's own field,
    /// rather than the index `usize::MAX`, a constant the rolling window's
    /// run loop rebuilt in a register at every visited cell: x86
    /// `rolling10` 41,229 → 40,195, `rig_cycles` 38,371 → 38,370
    /// (`scripts/icount cpm --cases rig_cycles,rolling10`).
    #[inline(always)]
    fn slot_wide(&self, bu: i32, bv: i32) -> usize {
        let i = (bu >> self.frac) as u32;
        let j = (bv >> self.frac).unsigned_abs();
        let j = if i < self.cols { j } else { self.rows as u32 };
        (j as usize)
            .wrapping_mul(self.cols as usize)
            .wrapping_add(i as usize)
    }

    /// [`Table::lookup`] at biased coordinates ([`Table::biased`]); outside
    /// the table the slice's own bounds check turns `usize::MAX` into 0.5.
    #[inline(always)]
    pub(crate) fn lookup_biased(&self, bu: i32, bv: i32) -> f32 {
        self.values.get(self.slot(bu, bv)).copied().unwrap_or(0.5)
    }

    /// The pattern's `Occup0` at sensor-frame point `(u, v)` (fixed
    /// point): the nearest lattice entry, `0.5` (unknown) outside.
    #[inline(always)]
    pub(crate) fn lookup(&self, u: i32, v: i32) -> f32 {
        let (bu, bv) = self.biased((u, v));
        self.lookup_biased(bu, bv)
    }
}

/// `x · scale`, rounded half away from zero and saturated at
/// `±FIXED_LIMIT`: [`Table::fixed_point`].
#[inline(always)]
fn to_fixed_point(scale: f32, x: f32) -> i32 {
    // The product through `bayes::mul` (the same bits as `*`): on a
    // soft-float Arm core an integer routine 40 B deep, so that this
    // out-of-line copy's frame does not add to the library multiply's three
    // calls.
    let y = crate::bayes::mul(x, scale);
    let y = if y > -FIXED_LIMIT { y } else { -FIXED_LIMIT };
    let y = if y < FIXED_LIMIT { y } else { FIXED_LIMIT };
    // Round half away from zero; the bounds keep the cast exact.
    (y + if y < 0.0 { -0.5 } else { 0.5 }) as i32
}

/// [`to_fixed_point`], one out-of-line copy (see [`Table::fixed_point`]).
#[inline(never)]
fn fixed_point_outlined(scale: f32, x: f32) -> i32 {
    to_fixed_point(scale, x)
}

/// A sensor occupancy pattern in a fixed buffer of `N` entries
/// (`4·N + 80` bytes on a 32-bit target, `4·N + 88` on a 64-bit host).
///
/// # Examples
/// ```
/// use cpm::{pattern_capacity, FieldOfView, Pattern};
/// let sonar = FieldOfView::POLAROID_6500;
/// const N: usize = pattern_capacity(&FieldOfView::POLAROID_6500, 0.1, 1);
/// let p: Pattern<N> = Pattern::new(&sonar, 0.1, 1)?;
/// // A cell on the axis 1 m out is wholly inside the cone: Occup0 = 0.
/// assert_eq!(p.occup0(1.0, 0.0), 0.0);
/// // Far off the axis it is outside: unknown.
/// assert_eq!(p.occup0(1.0, 0.8), 0.5);
/// // Too small a buffer is an error, not a truncation.
/// assert!(Pattern::<16>::new(&sonar, 0.1, 1).is_err());
/// # Ok::<(), cpm::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Pattern<const N: usize> {
    meta: Meta,
    values: [f32; N],
}

impl<const N: usize> Pattern<N> {
    /// An empty pattern: it matches no grid (its cell size is 0) and changes
    /// nothing. All-zero, so a `static` of it costs no flash; fill it with
    /// [`Pattern::build`].
    pub const fn empty() -> Self {
        Pattern {
            meta: Meta::EMPTY,
            values: [0.0; N],
        }
    }

    /// Build the pattern of `fov` for cells of `cell_size` metres with
    /// oversampling `K = oversample` (1 = the paper's SOP).
    ///
    /// Returns the pattern by value (`4·N + 80` bytes on the stack); for a
    /// large pattern use [`Pattern::build`] on a `static` or boxed one.
    ///
    /// # Errors
    /// As [`Pattern::build`].
    pub fn new(fov: &FieldOfView, cell_size: f32, oversample: u32) -> Result<Self, Error> {
        let mut p = Self::empty();
        p.build(fov, cell_size, oversample)?;
        Ok(p)
    }

    /// [`Pattern::new`] from a [`PatternSpec`], with its trust floors.
    ///
    /// # Errors
    /// As [`Pattern::build`]; as [`Pattern::limit_trust`] for the spec's
    /// trust floors.
    pub fn from_spec(spec: &PatternSpec) -> Result<Self, Error> {
        let mut p = Self::empty();
        p.build_spec(spec)?;
        Ok(p)
    }

    /// [`Pattern::build`] from a [`PatternSpec`], with its trust floors.
    ///
    /// # Errors
    /// As [`Pattern::build`]; as [`Pattern::limit_trust`] for the spec's
    /// trust floors. The pattern is unchanged on error.
    pub fn build_spec(&mut self, spec: &PatternSpec) -> Result<(), Error> {
        check_floors(spec.trust.0, spec.trust.1)?;
        self.build(&spec.fov, spec.cell_size, spec.oversample)?;
        (self.meta.free_floor, self.meta.occupied_floor) = spec.trust;
        Ok(())
    }

    /// Compute the pattern in place. On error the pattern is unchanged.
    ///
    /// # Errors
    /// - [`Error::NonFinite`] / [`Error::NonPositiveLength`] /
    ///   [`Error::LengthOutOfRange`] for a bad `cell_size` (outside
    ///   [`MIN_CELL_SIZE`](crate::MIN_CELL_SIZE)`..=`[`MAX_CELL_SIZE`](crate::MAX_CELL_SIZE));
    /// - [`Error::InvalidOversample`] unless `1 <= oversample <=`
    ///   [`MAX_OVERSAMPLE`];
    /// - [`Error::CapacityTooSmall`] if [`pattern_capacity`] exceeds `N`.
    pub fn build(
        &mut self,
        fov: &FieldOfView,
        cell_size: f32,
        oversample: u32,
    ) -> Result<(), Error> {
        let shape = checked_shape(fov, cell_size, oversample, N)?;
        fill(&mut self.values, &shape);
        self.meta = shape;
        Ok(())
    }

    /// Fill the pattern in place from values computed elsewhere — on the
    /// host, at build time — so that a firmware that only maps links none
    /// of the area geometry ([`crate::area`]) behind [`Pattern::build`]. The
    /// values are the `Occup0` of each entry, as [`Pattern::values`] returns
    /// them for the same [`PatternSpec`] (a `build.rs` can build the pattern
    /// with `cpm` and write `values()` into a `static`; `examples/firmware`
    /// does). On error the pattern is unchanged.
    ///
    /// Cost: one pass over the values (checked), no area computation.
    ///
    /// # Errors
    /// As [`Pattern::build`] for the spec; [`Error::InvalidDimensions`]
    /// unless `values.len()` is the spec's capacity; [`Error::NonFinite`] /
    /// [`Error::InvalidProbability`] for a value that is not in `[0, 0.5]`.
    ///
    /// # Examples
    /// ```
    /// use cpm::{FieldOfView, Pattern, PatternSpec};
    /// const S: PatternSpec = PatternSpec::new(FieldOfView::POLAROID_6500, 0.1, 1);
    /// let built: Pattern<{ S.capacity() }> = Pattern::from_spec(&S)?;
    /// let mut restored: Pattern<{ S.capacity() }> = Pattern::empty();
    /// restored.restore(&S, built.values())?;
    /// assert_eq!(restored.values(), built.values());
    /// assert_eq!(restored.occup0(1.0, 0.1), built.occup0(1.0, 0.1));
    /// assert!(restored.restore(&S, &built.values()[1..]).is_err());
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn restore(&mut self, spec: &PatternSpec, values: &[f32]) -> Result<(), Error> {
        let mut shape = checked_shape(&spec.fov, spec.cell_size, spec.oversample, N)?;
        check_floors(spec.trust.0, spec.trust.1)?;
        (shape.free_floor, shape.occupied_floor) = spec.trust;
        check_values(values, shape.len)?;
        for (slot, &v) in self.values.iter_mut().zip(values) {
            *slot = v;
        }
        self.meta = shape;
        Ok(())
    }

    /// Cap what one reading can say (opt-in; **not** in the paper): every
    /// entry's `Occup0` is raised to at least `floor`, so a free reading puts
    /// a cell at no less than `floor` and an occupied one at no more than
    /// `1 − floor` (Eq. 3). Entries outside the cone stay `0.5`.
    ///
    /// Eq. 1 gives `Occup0 = 0` to every cell wholly inside the cone, so
    /// with the paper's model one reading drives such a cell to a clamp
    /// bound and the map follows the latest reading. With a floor, evidence
    /// accumulates: a cell at the paper's upper bound needs
    /// `⌈ln(o(1 − 1e-6) / o(t)) / ln(o(1 − floor))⌉` free readings to fall
    /// below a threshold `t` (`o(x) = x / (1 − x)`): 12 readings for
    /// `floor = 0.3`, `t = 0.5`. O(len) once; the update's cost is unchanged.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN, [`Error::InvalidProbability`] unless
    /// `0 < floor < 0.5`. The pattern is unchanged on error.
    ///
    /// # Examples
    /// ```
    /// use cpm::{FieldOfView, Pattern, pattern_capacity};
    /// const S: FieldOfView = FieldOfView::POLAROID_6500;
    /// let mut p: Pattern<{ pattern_capacity(&S, 0.1, 1) }> = Pattern::new(&S, 0.1, 1)?;
    /// assert_eq!(p.occup0(1.0, 0.0), 0.0); // wholly inside: certain
    /// p.limit_certainty(0.3)?;
    /// assert!((p.occup0(1.0, 0.0) - 0.3).abs() < 1e-6);
    /// assert_eq!(p.occup0(1.0, 0.8), 0.5); // outside the cone: unchanged
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn limit_certainty(&mut self, floor: f32) -> Result<(), Error> {
        if floor.is_nan() {
            return Err(Error::NonFinite);
        }
        if !(floor > 0.0 && floor < 0.5) {
            return Err(Error::InvalidProbability);
        }
        let len = self.meta.len;
        for o in self.values.iter_mut().take(len) {
            if *o < floor {
                *o = floor;
            }
        }
        Ok(())
    }

    /// Trust free and occupied evidence separately (opt-in; **not** in the
    /// paper): a free reading uses `max(Occup0, free)` and an occupied one
    /// `1 − max(Occup0, occupied)`, so one free reading puts a cell at no less
    /// than `free` and one occupied reading at no more than `1 − occupied`.
    /// `0.0` is full trust (the paper's Eq. 3). Entries outside the cone stay
    /// unknown. A laser's free evidence is weak where its beam grazes a wall,
    /// so on real logs a high free floor keeps walls that later free readings
    /// would erase, and an occupied floor that leaves one echo just below
    /// the map reader's occupied threshold keeps lone returns from clutter
    /// out of the map until a second echo confirms them: `(0.47, 0.36)` with
    /// map_server's 0.65 is the setting recommended for a 2-D laser, chosen
    /// by cross-validation on two real logs for walls and free space (see
    /// the repository's `docs/REALDATA.md`).
    ///
    /// Cost: two `max` per visited cell; the pattern's table is unchanged
    /// (a later [`Pattern::build`] resets the floors). Composes with
    /// [`Pattern::limit_certainty`], which changes the table itself.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN, [`Error::InvalidProbability`] unless
    /// both are in `[0, 0.5)`. The pattern is unchanged on error.
    ///
    /// # Examples
    /// ```
    /// use cpm::{FieldOfView, Geometry, Grid, Pattern, Pose};
    /// const S: FieldOfView = FieldOfView::POLAROID_6500;
    /// let mut p: Pattern<84> = Pattern::new(&S, 0.1, 1)?;
    /// p.limit_trust(0.4, 0.0)?;
    /// let mut map: Grid<40, 40> = Grid::new(Geometry::new(0.1, 0.0, 0.0)?);
    /// map.update(&p, Pose::new(0.5, 2.0, 0.0), 1.5)?;
    /// assert_eq!(map.probability_at(1.5, 2.0), Some(0.4)); // free, weakly
    /// assert_eq!(map.probability_at(1.95, 2.0), Some(1.0 - 1e-6)); // the echo
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn limit_trust(&mut self, free: f32, occupied: f32) -> Result<(), Error> {
        check_floors(free, occupied)?;
        self.meta.free_floor = free;
        self.meta.occupied_floor = occupied;
        Ok(())
    }

    pub(crate) fn as_ref(&self) -> PatternRef<'_> {
        PatternRef {
            meta: &self.meta,
            values: self.values.get(..self.meta.len).unwrap_or(&[]),
        }
    }

    /// The floors of [`Pattern::limit_trust`] in force, `(free, occupied)`
    /// (`(0.0, 0.0)`: full trust).
    pub fn trust(&self) -> (f32, f32) {
        (self.meta.free_floor, self.meta.occupied_floor)
    }

    /// The field of view the pattern was built for.
    pub fn fov(&self) -> &FieldOfView {
        &self.meta.fov
    }

    /// The cell size it was built for, metres (0 for an empty pattern).
    pub fn cell_size(&self) -> f32 {
        self.meta.cell_size
    }

    /// Its oversampling factor `K` (0 for an empty pattern).
    pub fn oversample(&self) -> u32 {
        self.meta.oversample
    }

    /// Entries in use.
    pub fn len(&self) -> usize {
        self.meta.len
    }

    /// Whether the pattern is empty (not built).
    pub fn is_empty(&self) -> bool {
        self.meta.len == 0
    }

    /// Entries the buffer holds, `N`.
    pub const fn capacity(&self) -> usize {
        N
    }

    /// Entries that overlap the field of view (`Occup0 < 0.5`): the paper's
    /// SOP cells when `K = 1`.
    pub fn cells_in_view(&self) -> usize {
        self.as_ref().values.iter().filter(|&&o| o < 0.5).count()
    }

    /// `Occup0` (Eq. 1) at sensor-frame point `(u, v)` metres, as the update
    /// uses it: the value of the nearest lattice entry, `0.5` outside.
    pub fn occup0(&self, u: f32, v: f32) -> f32 {
        let t = self.as_ref().table();
        t.lookup(t.fixed_point(u), t.fixed_point(v))
    }

    /// The stored `Occup0` (Eq. 1) of entry `(i, j)` (`j >= 0` rows, `i`
    /// from the first column), row-major; see the module docs.
    pub fn values(&self) -> &[f32] {
        self.as_ref().values
    }
}

/// The header of a pattern of `fov` at `cell_size` and `oversample`, checked
/// against a buffer of `capacity` entries (what the builds and restores
/// share).
fn checked_shape(
    fov: &FieldOfView,
    cell_size: f32,
    oversample: u32,
    capacity: usize,
) -> Result<Meta, Error> {
    if !cell_size.is_finite() {
        return Err(Error::NonFinite);
    }
    if cell_size <= 0.0 {
        return Err(Error::NonPositiveLength);
    }
    if !(crate::grid::MIN_CELL_SIZE..=crate::grid::MAX_CELL_SIZE).contains(&cell_size) {
        return Err(Error::LengthOutOfRange);
    }
    if oversample == 0 || oversample > MAX_OVERSAMPLE {
        return Err(Error::InvalidOversample);
    }
    let Some((i_min, cols, rows)) = table_shape(fov, cell_size, oversample) else {
        return Err(Error::CapacityTooSmall {
            needed: usize::MAX,
            capacity,
        });
    };
    let needed = cols.saturating_mul(rows);
    if needed > capacity {
        return Err(Error::CapacityTooSmall { needed, capacity });
    }
    let spacing = cell_size / oversample as f32;
    let frac = fixed_fraction_bits(fov.max_range(), cell_size, oversample);
    Ok(Meta {
        fov: *fov,
        cell_size,
        oversample,
        spacing,
        i_min,
        rows: rows as i32,
        frac,
        scale: (1u32 << frac) as f32 / spacing,
        cols,
        len: needed,
        half_angle: crate::pose::sincos(0.5 * fov.angle()),
        free_floor: 0.0,
        occupied_floor: 0.0,
    })
}

/// Fraction bits of the fixed-point sensor-frame coordinates (see
/// [`Table`]): as many as keep every coordinate the update visits — up to
/// `r + 2·Cs` from the sensor, and the table's biases — below 2^29, at most
/// 20 (a millionth of a lattice step).
fn fixed_fraction_bits(max_range: f32, cell_size: f32, oversample: u32) -> u32 {
    // In lattice steps; table sides are below 4e6 < 2^22, so this is >= 7.
    let steps = (max_range + 2.0 * cell_size) / cell_size * oversample as f32 + 4.0;
    let mut frac = 20;
    while frac > 0 && steps * (1u32 << frac) as f32 >= FIXED_LIMIT {
        frac -= 1;
    }
    frac
}

/// Covered fractions closer than this to 0 or 1 are snapped to 0 or 1: the
/// exact area's f32 rounding error is up to `1e-5` of a cell (see
/// [`crate::area`]), so such fractions are indistinguishable from rounding
/// noise, and snapping them leaves no phantom evidence (`Occup0 = 0.5 − 5e-6`)
/// in cells that do not overlap the cone.
pub const FRACTION_EPSILON: f32 = 1e-5;

fn snap(fraction: f32) -> f32 {
    if fraction < FRACTION_EPSILON {
        0.0
    } else if fraction > 1.0 - FRACTION_EPSILON {
        1.0
    } else {
        fraction
    }
}

/// Eq. 1 from the covered fraction `f = Area(FOV ∩ c) / Area(c)`.
///
/// # Examples
/// ```
/// assert_eq!(cpm::occup0(0.0), 0.5);
/// assert_eq!(cpm::occup0(1.0), 0.0);
/// assert_eq!(cpm::occup0(0.5), 0.25);
/// ```
pub fn occup0(fraction: f32) -> f32 {
    (0.5 * (1.0 - fraction)).max(0.0).min(0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    const SONAR: FieldOfView = FieldOfView::POLAROID_6500;

    /// Both lookup index forms (the 64-bit one, which leaves the row test
    /// to the slice, and the 32-bit one, which clamps the row) give the
    /// entry's index inside the table and one past the slice outside it,
    /// so that the lookup reads the entry or 0.5, for the
    /// sonar at three cell sizes and oversamplings, a thin beam and an
    /// empty pattern: every lattice row and column around the table (up to
    /// three beyond each side, both signs of `j`), and coordinates at the
    /// ends of `i32`.
    #[test]
    fn lookup_index_forms_agree() {
        let beam = FieldOfView::new(10.0, 1f32.to_radians(), 0.0).unwrap();
        let patterns: [Pattern<4096>; 5] = [
            Pattern::new(&SONAR, 0.1, 1).unwrap(),
            Pattern::new(&SONAR, 0.05, 3).unwrap(),
            Pattern::new(&SONAR, 0.2, 2).unwrap(),
            Pattern::new(&beam, 0.1, 1).unwrap(),
            Pattern::empty(),
        ];
        let mut outside = 0;
        for p in &patterns {
            let t = p.as_ref().table();
            let one = 1i32 << t.frac;
            let (cols, rows) = (t.cols as i32, t.rows);
            let mut check = |bu: i32, bv: i32| {
                // The reference, in i64: the entry at (i, |j|) if it is in
                // the table.
                let (i, j) = (i64::from(bu >> t.frac), i64::from(bv >> t.frac).abs());
                let want = ((0..i64::from(cols)).contains(&i) && j < i64::from(rows))
                    .then(|| (j * i64::from(cols) + i) as usize);
                // Both forms give that index inside the table and one past
                // the slice outside it.
                let len = t.values.len();
                for k in [t.slot_wide(bu, bv), t.slot_narrow(bu, bv)] {
                    assert_eq!(
                        (k < len).then_some(k),
                        want,
                        "({bu}, {bv}) in {cols} x {rows}"
                    );
                }
                outside += usize::from(want.is_none());
                let v = want.and_then(|k| t.values.get(k)).copied().unwrap_or(0.5);
                assert_eq!(t.lookup_biased(bu, bv).to_bits(), v.to_bits());
            };
            for i in -3..cols + 3 {
                for j in -rows - 3..rows + 3 {
                    for f in [0, one / 3, one - 1] {
                        check(
                            i.wrapping_mul(one).wrapping_add(f),
                            j.wrapping_mul(one).wrapping_add(f),
                        );
                    }
                }
            }
            for e in [i32::MIN, i32::MIN + 1, -1, 0, i32::MAX - 1, i32::MAX] {
                for o in [i32::MIN, -one, 0, one, i32::MAX] {
                    check(e, o);
                    check(o, e);
                }
            }
        }
        assert!(outside > 0);
    }

    /// Eq. 1: (covered fraction, Occup0).
    #[test]
    fn eq1_table() {
        for (f, want) in [
            (0.0, 0.5),
            (0.25, 0.375),
            (0.5, 0.25),
            (1.0, 0.0),
            (1.0 + 1e-6, 0.0),
            (-1e-6, 0.5),
        ] {
            assert_eq!(occup0(f), want, "{f}");
        }
    }

    /// Eq. 1 on pattern entries whose overlap is known in closed form.
    #[test]
    fn eq1_on_known_cells() {
        let p: Pattern<512> = Pattern::new(&SONAR, 0.1, 1).unwrap();
        // Wholly inside: 0. Wholly outside (behind, beside, beyond): 0.5.
        for (u, v, want) in [
            (1.0, 0.0, 0.0),
            (1.5, 0.1, 0.0),
            (-0.5, 0.0, 0.5),
            (0.5, 0.5, 0.5),
            (2.2, 0.0, 0.5),
        ] {
            assert_eq!(p.occup0(u, v), want, "({u}, {v})");
        }
        // The cell at the apex, [-.05,.05]²: the part of the cone inside it is a
        // sector of radius .05/cos(10°)... bounded by x <= .05: area is the
        // triangle with apex angle 20° and depth 0.05: 0.05² tan(10°).
        let covered = 0.05f32 * 0.05 * libm::tanf(10f32.to_radians());
        let want = 0.5 * (1.0 - covered / 0.01);
        assert!(
            (p.occup0(0.0, 0.0) - want).abs() < 1e-5,
            "{}",
            p.occup0(0.0, 0.0)
        );
        // The cell astride the arc on the axis, centred at r: about half covered.
        let o = p.occup0(2.0, 0.0);
        assert!((o - 0.25).abs() < 0.01, "{o}");
    }

    #[test]
    fn capacity_matches_build_and_symmetry() {
        for (cs, k) in [(0.1, 1), (0.05, 1), (0.02, 1), (0.1, 2), (0.1, 3)] {
            let n = pattern_capacity(&SONAR, cs, k);
            let p: Pattern<20_000> = Pattern::new(&SONAR, cs, k).unwrap();
            assert_eq!(p.len(), n, "cs={cs} K={k}");
            // Symmetry: the value at -v is the value at v (away from ties,
            // which round half-up in the signed frame).
            for (u, v) in [(1.0, 0.203), (1.7, 0.313), (0.6, 0.1003)] {
                assert_eq!(p.occup0(u, v), p.occup0(u, -v), "cs={cs} K={k} ({u}, {v})");
            }
            // No cell of the cone was cut off: the lattice row and column just
            // past the table do not overlap the field of view.
            let (i_min, cols, rows) = table_shape(&SONAR, cs, k).unwrap();
            let h = cs / k as f32;
            let sector = Sector::new(SONAR.max_range(), 0.0, SONAR.angle());
            let area = |i: i32, j: usize| {
                let a = sector.intersect_area(&Rect::square(i as f32 * h, j as f32 * h, cs));
                snap(a / (cs * cs))
            };
            let i_end = i_min + cols as i32;
            assert!(
                (0..=rows).all(|j| area(i_end, j) == 0.0 && area(i_min - 1, j) == 0.0),
                "column cut off"
            );
            assert!((i_min..=i_end).all(|i| area(i, rows) == 0.0), "row cut off");
            // ... while the table's last column does (it is not oversized).
            assert!((0..rows).any(|j| area(i_end - 1, j) > 0.0));
        }
    }

    #[test]
    fn build_errors_leave_the_pattern_unchanged() {
        let mut p: Pattern<40> = Pattern::new(&SONAR, 0.2, 1).unwrap();
        let before = p.clone();
        assert_eq!(
            p.build(&SONAR, 0.1, 1),
            Err(Error::CapacityTooSmall {
                needed: pattern_capacity(&SONAR, 0.1, 1),
                capacity: 40
            })
        );
        assert_eq!(p.build(&SONAR, f32::NAN, 1), Err(Error::NonFinite));
        assert_eq!(p.build(&SONAR, -0.1, 1), Err(Error::NonPositiveLength));
        assert_eq!(p.build(&SONAR, 0.1, 0), Err(Error::InvalidOversample));
        assert_eq!(p.build(&SONAR, 0.1, 9), Err(Error::InvalidOversample));
        assert_eq!(p.build(&SONAR, 1e-30, 1), Err(Error::LengthOutOfRange));
        assert_eq!(p.build(&SONAR, 2e38, 1), Err(Error::LengthOutOfRange));
        assert_eq!(p.meta, before.meta);
        assert_eq!(p.values, before.values);
        assert_eq!(pattern_capacity(&SONAR, 0.0, 1), usize::MAX);
    }

    #[test]
    fn half_disk_sensor_fits() {
        let wide = FieldOfView::new(1.0, PI, 0.0).unwrap();
        let n = pattern_capacity(&wide, 0.1, 1);
        let p: Pattern<1024> = Pattern::new(&wide, 0.1, 1).unwrap();
        assert_eq!(p.len(), n);
        assert!((p.occup0(0.0, 0.5) - 0.25).abs() < 1e-6); // half of the cell is in view
        assert_eq!(p.occup0(0.2, 0.9), 0.0);
    }

    #[test]
    fn nearest_entry_and_ties() {
        let p: Pattern<512> = Pattern::new(&SONAR, 0.1, 1).unwrap();
        let t = p.as_ref().table();
        let cols = p.meta.cols;
        // (u, v) -> (column, |row|): nearest lattice point, ties half-up in
        // the signed frame.
        let table = [
            ((0.0, 0.0), Some((0, 0))),
            ((0.149, 0.049), Some((1, 0))),
            ((0.151, -0.051), Some((2, 1))),
            ((1.0, 0.25), Some((10, 3))),  // +2.5 h -> 3
            ((1.0, -0.25), Some((10, 2))), // -2.5 h -> -2
            ((1.0, 0.15), Some((10, 2))),  // +1.5 h -> 2
            ((1.0, -0.15), Some((10, 1))), // -1.5 h -> -1
            ((1.0, 0.05), Some((10, 1))),
            ((1.0, -0.05), Some((10, 0))),
            ((-0.051, 0.0), None),
            ((5.0, 0.0), None),
            ((1.0, 5.0), None),
            ((f32::NAN, 0.0), None),
        ];
        for ((u, v), want) in table {
            let got = t.index(t.fixed_point(u), t.fixed_point(v));
            assert_eq!(got, want.map(|(i, j)| j * cols + i), "({u}, {v})");
        }
        // Half-way centres step through the rows one by one.
        let rows: heapless::Vec<usize, 8> = (-3..3)
            .map(|k| {
                t.index(t.fixed_point(1.0), t.fixed_point((k as f32 + 0.5) * 0.1))
                    .unwrap()
                    / cols
            })
            .collect();
        assert_eq!(&rows[..], &[2, 1, 0, 1, 2, 3]);
    }

    #[test]
    fn empty_pattern_is_inert() {
        let p: Pattern<8> = Pattern::empty();
        assert!(p.is_empty());
        assert_eq!(p.occup0(0.5, 0.0), 0.5);
        assert_eq!(p.cells_in_view(), 0);
    }
}
