//! The robot's end of the roaming protocol, in fixed RAM: a
//! [`RollingGrid`] window that follows the robot, the outbox of cells that
//! left it, the update in flight and the page-in bookkeeping, with no
//! allocation (`heapless` buffers, a `const fn` constructor, so it can be a
//! `static`).
//!
//! The team leader and the protocol's semantics (what a record means, the
//! leader's per-robot archive and live value, why no evidence is counted
//! twice or lost over a lossy link and restarts) are documented in the
//! repository's `docs/ROAMING.md`; `cpm-leader` is the std leader, and its
//! `RobotEnd` is a thin wrapper over this type. This module speaks the same
//! bytes (below), so a firmware robot and a simulated one are
//! interchangeable.
//!
//! **State per window cell** (kept in the grid's ring slots): the cell as
//! the leader holds it (`sent`, one cell of type `C`), and a byte of state:
//! *pageable* (entered with every leave record acknowledged: a page-in may
//! be fused in), *blocked* (entered while leave records were
//! unacknowledged: this visit's evidence only), *whole* (a page-in was fused
//! in), plus a flag "the leader must hear this cell again".
//!
//! **A full outbox.** Leave records wait in the outbox (capacity `OUT`)
//! until an update carrying them is acknowledged. A recentre that would
//! need more room than the outbox has left is refused with
//! [`RoamError::OutboxFull`] and changes nothing: no cell leaves, nothing
//! is lost. The robot keeps mapping in its current window (readings off it
//! are refused by the update with `PoseOffMap`, also changing nothing) and
//! keeps polling; once acknowledgements free room the recentre succeeds.
//! A robot that must keep moving with the link down needs an outbox of
//! about `(W + H)` records per cell of travel.
//!
//! **Packets** (every integer little-endian, each ending in
//! [`crate::wire::crc32`] of the bytes before it): header `version = 1,
//! kind, robot: u8, boot: u32`; `Update` (kind 1) `seq: u16` then records
//! `tag: u8` (0 live fresh, 1 live whole, 2 leave fresh, 3 leave whole),
//! the cell's x and y as zig-zag LEB128 steps from the previous record's
//! cell (the first from `(0, 0)`), the value as `f32`; `Want` (2) `x, y:
//! i32, w, h: u8`; `Ack` (3) `seq: u16`; `PageIn` (4) `flag: u8, stamp:
//! u16, x, y: i32, w, h: u8`, then cells as (varint offset step in the
//! rectangle, `f32`). The robot encodes `Update` and `Want` and decodes
//! `Ack` and `PageIn`.
//!
//! **Costs.** RAM: the grid (`W·H·C::BYTES + 28`), `W·H·(C::BYTES + 1)`
//! bytes of per-cell state, `OUT` outbox records and `R` records in flight
//! (`8 + C::BYTES`, rounded up to 4, each: 12 bytes for 1-byte cells, 16
//! for `f32`), about 60 bytes more. 64 × 64 1-byte cells, an outbox of 1024
//! and 64 records in flight: 4,124 + 8,192 + 12,288 + 768 ≈ 25 KiB. Work: a
//! recentre visits the leaving cells twice (count, then hand over) and the
//! entering cells once; a new update scans the window once (after the
//! outbox is empty); a page-in visits its rectangle; a retransmission
//! re-encodes the records in flight (the same bytes). On the radio: 7 bytes
//! per record next to the previous one, 13 bytes of header and CRC per
//! update, 21 per page-in request.

use core::fmt;

use heapless::{Deque, Vec};

use crate::cell::Cell;
use crate::link::is_newer;
use crate::wire::crc32;
use crate::{Clamp, Error, Geometry, GridView, GridViewMut, RollingGrid};

/// The packets' format version.
pub const VERSION: u8 = 1;
/// Header bytes (version, kind, robot, boot).
pub const HEADER: usize = 7;
/// Most bytes one update record takes (tag, two 5-byte varints, `f32`).
pub const MAX_RECORD_BYTES: usize = 15;
/// Bytes of a page-in request.
pub const WANT_BYTES: usize = HEADER + 10 + 4;

/// Most bytes of an update of `records` records: a buffer this large
/// always holds what [`RobotEnd::poll_update`] writes.
pub const fn update_bytes(records: usize) -> usize {
    HEADER + 2 + records * MAX_RECORD_BYTES + 4
}

const BLOCKED: u8 = 0;
const PAGEABLE: u8 = 1;
const WHOLE: u8 = 2;
const STATE: u8 = 3;
/// The leader must hear this cell again (a page-in made it whole).
const FORCE: u8 = 4;

const LIVE_FRESH: u8 = 0;
const LIVE_WHOLE: u8 = 1;
const LEAVE_FRESH: u8 = 2;
const LEAVE_WHOLE: u8 = 3;

/// How the robot paces its packets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotConfig {
    /// Resend the update in flight (byte for byte) after this long, ms.
    pub timeout_ms: u32,
    /// At most this many records per update (and at most the type's `R`).
    pub max_records: usize,
    /// At most this many cells in a page-in request's rectangle (its reply
    /// carries up to 5 bytes a cell).
    pub max_want_cells: usize,
}

impl RobotConfig {
    /// 100 ms, 64 records, 256 cells.
    pub const DEFAULT: RobotConfig = RobotConfig {
        timeout_ms: 100,
        max_records: 64,
        max_want_cells: 256,
    };
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What a robot sent, for the figures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RobotStats {
    /// Bytes of every packet sent, retransmissions included.
    pub bytes: u64,
    /// Packets sent.
    pub packets: u64,
    /// Leave records made (cells that scrolled out with evidence).
    pub leaves: u64,
    /// Window cells that became whole by a page-in.
    pub paged_in: u64,
    /// Cells that entered while leave records were unacknowledged.
    pub blocked: u64,
}

/// Why the robot's end refused something; it changed nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum RoamError {
    /// A recentre would hand `needed` leave records to an outbox with room
    /// for `room`: wait for acknowledgements (keep polling) and try again.
    OutboxFull {
        /// Leave records the recentre would make.
        needed: usize,
        /// Free records in the outbox.
        room: usize,
    },
    /// The output buffer is too small for the packet: `needed` bytes.
    BufferTooSmall {
        /// Bytes the packet needs.
        needed: usize,
    },
    /// The map refused the window (a corner too far from the lattice's
    /// origin, an unplaced map).
    Map(Error),
}

impl fmt::Display for RoamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RoamError::OutboxFull { needed, room } => write!(
                f,
                "outbox full: the recentre makes {needed} leave records, room for {room}"
            ),
            RoamError::BufferTooSmall { needed } => {
                write!(f, "packet buffer too small: {needed} bytes needed")
            }
            RoamError::Map(e) => write!(f, "window refused: {e}"),
        }
    }
}

impl From<Error> for RoamError {
    fn from(e: Error) -> Self {
        RoamError::Map(e)
    }
}

/// One record as kept (outbox, flight): the value is the cell as stored,
/// sent as its probability.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rec<C> {
    tag: u8,
    x: i32,
    y: i32,
    code: C,
}

#[derive(Debug, Clone)]
struct Flight<C, const R: usize> {
    seq: u16,
    records: Vec<Rec<C>, R>,
    leaves: bool,
    recenters: u32,
    sent_at: u32,
}

/// The robot's end: a `W × H` [`RollingGrid`] of cells `C`, an outbox of
/// `OUT` leave records, updates of at most `R` records (see the
/// [module docs](self) for the state, the bytes and the costs).
#[derive(Debug, Clone)]
pub struct RobotEnd<C: Cell, const W: usize, const H: usize, const OUT: usize, const R: usize> {
    robot: u8,
    boot: u32,
    clamp: Clamp,
    grid: RollingGrid<W, H, C>,
    sent: [[C; W]; H],
    state: [[u8; W]; H],
    outbox: Deque<Rec<C>, OUT>,
    next: u16,
    flight: Option<Flight<C, R>>,
    floor: Option<u16>,
    want: Option<(u32, (i32, i32))>,
    recenters: u32,
    config: RobotConfig,
    stats: RobotStats,
}

/// Bytes written into a caller's buffer, with a cursor; `None` once full.
struct Out<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl Out<'_> {
    fn put(&mut self, bytes: &[u8]) -> Option<()> {
        let end = self.at.checked_add(bytes.len())?;
        self.buf.get_mut(self.at..end)?.copy_from_slice(bytes);
        self.at = end;
        Some(())
    }

    fn uv(&mut self, mut v: u32) -> Option<()> {
        loop {
            let b = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                return self.put(&[b]);
            }
            self.put(&[b | 0x80])?;
        }
    }

    fn crc(mut self) -> Option<usize> {
        let crc = crc32(self.buf.get(..self.at)?);
        self.put(&crc.to_le_bytes())?;
        Some(self.at)
    }
}

fn zigzag(v: i32) -> u32 {
    ((v << 1) ^ (v >> 31)) as u32
}

/// Bytes read with a cursor; `None` past the end.
struct In<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl In<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let s = self.bytes.get(self.at..self.at.checked_add(N)?)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        self.at += N;
        Some(a)
    }

    fn u8(&mut self) -> Option<u8> {
        self.take::<1>().map(|[b]| b)
    }

    fn prob(&mut self) -> Option<f32> {
        let v = f32::from_le_bytes(self.take()?);
        (v > 0.0 && v < 1.0).then_some(v)
    }

    fn uv(&mut self) -> Option<u32> {
        let mut v: u32 = 0;
        for k in 0..5 {
            let b = self.u8()?;
            if k == 4 && b > 0x0f {
                return None;
            }
            v |= u32::from(b & 0x7f) << (7 * k);
            if b & 0x80 == 0 {
                return Some(v);
            }
        }
        None
    }

    fn done(&self) -> bool {
        self.at >= self.bytes.len()
    }
}

impl<C: Cell, const W: usize, const H: usize, const OUT: usize, const R: usize>
    RobotEnd<C, W, H, OUT, R>
{
    /// A robot just booted (boot number `boot`, larger than at any earlier
    /// boot) on `lattice` with `clamp`, its window's lower-left cell at
    /// global `(0, 0)`, every cell unknown and pageable. Call
    /// [`RobotEnd::start_at`] to put the window where the robot is.
    pub const fn new(
        robot: u8,
        boot: u32,
        lattice: Geometry,
        clamp: Clamp,
        config: RobotConfig,
    ) -> Self {
        RobotEnd {
            robot,
            boot,
            clamp,
            grid: RollingGrid::with_clamp(lattice, clamp),
            sent: [[C::UNKNOWN; W]; H],
            state: [[PAGEABLE; W]; H],
            outbox: Deque::new(),
            next: 0,
            flight: None,
            floor: None,
            want: None,
            recenters: 0,
            config,
            stats: RobotStats {
                bytes: 0,
                packets: 0,
                leaves: 0,
                paged_in: 0,
                blocked: 0,
            },
        }
    }

    /// Put the just-booted window's lower-left cell at global `corner`
    /// (nothing is known yet, so nothing leaves; every cell pageable).
    ///
    /// # Errors
    /// [`RoamError::Map`] for a corner too far out; nothing changes.
    pub fn start_at(&mut self, corner: (i32, i32)) -> Result<(), RoamError> {
        self.grid.move_window(corner.0, corner.1, |_, _, _| {})?;
        Ok(())
    }

    /// The window's lower-left global cell.
    pub const fn corner(&self) -> (i32, i32) {
        self.grid.window_origin()
    }

    /// What the robot has sent so far.
    pub const fn stats(&self) -> RobotStats {
        self.stats
    }

    /// The rolling map itself.
    pub const fn grid(&self) -> &RollingGrid<W, H, C> {
        &self.grid
    }

    /// The window as a `cpm` map (for queries).
    pub fn view(&self) -> GridView<'_, C> {
        self.grid.view()
    }

    /// The window as a mutable `cpm` map, for `update`, `update_rig`,
    /// `update_scan`.
    pub fn view_mut(&mut self) -> GridViewMut<'_, C> {
        self.grid.view_mut()
    }

    /// The ring slot of a global cell: `(row, column)`.
    fn slot(x: i32, y: i32) -> (usize, usize) {
        // rem_euclid by W, H (2..=2^16) is in range: exact casts.
        (
            y.rem_euclid(H as i32) as usize,
            x.rem_euclid(W as i32) as usize,
        )
    }

    fn state_of(&self, x: i32, y: i32) -> u8 {
        let (r, c) = Self::slot(x, y);
        self.state_at(r, c)
    }

    /// The stored cell at a global cell of the window.
    fn code(&self, x: i32, y: i32) -> Option<C> {
        let (r, c) = Self::slot(x, y);
        self.code_at(r, c)
    }

    /// The window's global cells, row-major from the lower-left one.
    fn cells(&self) -> impl Iterator<Item = (i32, i32)> + use<C, W, H, OUT, R> {
        self.cells_slots().map(|(x, y, _, _)| (x, y))
    }

    /// The window's global cells as [`RobotEnd::cells`] with their ring
    /// slots `(row, column)`: one remainder per row and one compare per
    /// cell instead of two remainders per cell (a division each on cores
    /// without a divider, such as the Cortex-M0).
    fn cells_slots(&self) -> impl Iterator<Item = (i32, i32, usize, usize)> + use<C, W, H, OUT, R> {
        let (x0, y0) = self.corner();
        let (_, c0) = Self::slot(x0, y0);
        // W, H <= 2^16: the offsets fit i32.
        (0..H as i32).flat_map(move |dy| {
            let (r, _) = Self::slot(x0, y0 + dy);
            (0..W).map(move |dx| {
                // c0 < W and dx < W: the sum is below 2W, one wrap at most.
                let c = c0 + dx;
                let c = if c >= W { c - W } else { c };
                (x0 + dx as i32, y0 + dy, r, c)
            })
        })
    }

    /// [`RobotEnd::state_of`] at a ring slot.
    fn state_at(&self, r: usize, c: usize) -> u8 {
        self.state
            .get(r)
            .and_then(|s| s.get(c))
            .copied()
            .unwrap_or(BLOCKED)
    }

    /// [`RobotEnd::code`] at a ring slot.
    fn code_at(&self, r: usize, c: usize) -> Option<C> {
        let i = r.checked_mul(W)?.checked_add(c)?;
        self.grid.view().cells().get(i).copied()
    }

    /// [`RobotEnd::pending`] at a ring slot.
    fn pending_at(&self, r: usize, c: usize) -> bool {
        let sent = self.sent.get(r).and_then(|s| s.get(c)).copied();
        self.state_at(r, c) & FORCE != 0 || self.code_at(r, c) != sent
    }

    /// The robot's value of a global cell, if it is in the window.
    pub fn value(&self, x: i32, y: i32) -> Option<f32> {
        self.grid.probability_global(x, y)
    }

    /// Fuse one reading's occupancy `q` into a window cell (Eq. 5, clamped,
    /// as the update does). Returns false if the cell is off the window.
    pub fn fuse(&mut self, x: i32, y: i32, q: f32) -> bool {
        let v = C::write(self.clamp.held(q), C::UNKNOWN, 0.5, &self.clamp);
        self.grid.page_in(x, y, v).is_ok()
    }

    /// Keep global cell `(x, y)` (the robot's) at least `margin` cells from
    /// the window's edges: if it is closer, recentre the window on it.
    /// Returns whether the window moved.
    ///
    /// # Errors
    /// As [`RobotEnd::recenter`]; nothing changes.
    pub fn follow(&mut self, x: i32, y: i32, margin: usize) -> Result<bool, RoamError> {
        let (cx, cy) = self.corner();
        let m = i64::try_from(margin).unwrap_or(i64::MAX);
        let dx = i64::from(x) - i64::from(cx);
        let dy = i64::from(y) - i64::from(cy);
        let (w, h) = (W as i64, H as i64);
        if dx >= m && dx < w - m && dy >= m && dy < h - m {
            return Ok(false);
        }
        self.recenter((
            x.saturating_sub((W / 2) as i32),
            y.saturating_sub((H / 2) as i32),
        ))?;
        Ok(true)
    }

    /// The leave record a leaving cell makes, if any: whole cells always,
    /// fresh cells unless they carry nothing (0.5, and the leader holds 0.5
    /// for this visit with no live record of it in flight).
    fn leave_record(&self, x: i32, y: i32) -> Option<Rec<C>> {
        let code = self.code(x, y)?;
        let st = self.state_of(x, y);
        let tag = if st & STATE == WHOLE {
            LEAVE_WHOLE
        } else {
            let (r, c) = Self::slot(x, y);
            let sent = self.sent.get(r).and_then(|s| s.get(c)).copied();
            let in_flight = self.flight.as_ref().is_some_and(|f| {
                f.records
                    .iter()
                    .any(|r| r.tag <= LIVE_WHOLE && r.x == x && r.y == y)
            });
            if code.read(&self.clamp) == 0.5
                && sent == Some(C::UNKNOWN)
                && st & FORCE == 0
                && !in_flight
            {
                return None;
            }
            LEAVE_FRESH
        };
        Some(Rec { tag, x, y, code })
    }

    /// Move the window so that its lower-left cell is `corner`. Every cell
    /// that leaves with something to tell goes to the outbox; every cell
    /// that enters reads 0.5 and is pageable if no leave record is
    /// unacknowledged, blocked otherwise. Returns the leave records made.
    ///
    /// # Errors
    /// [`RoamError::OutboxFull`] if the outbox has no room for the leave
    /// records (wait for acknowledgements), [`RoamError::Map`] for a corner
    /// too far out. Either way nothing changes.
    pub fn recenter(&mut self, corner: (i32, i32)) -> Result<usize, RoamError> {
        let old = self.corner();
        if corner == old {
            return Ok(0);
        }
        let inside = |(x, y): (i32, i32), (ox, oy): (i32, i32)| {
            (0..W as i64).contains(&(i64::from(x) - i64::from(ox)))
                && (0..H as i64).contains(&(i64::from(y) - i64::from(oy)))
        };
        let clean = self.outbox.is_empty() && self.flight.as_ref().is_none_or(|f| !f.leaves);
        let needed = self
            .cells()
            .filter(|&c| !inside(c, corner))
            .filter(|&(x, y)| self.leave_record(x, y).is_some())
            .count();
        let room = OUT - self.outbox.len();
        if needed > room {
            return Err(RoamError::OutboxFull { needed, room });
        }
        // Check the corner before handing anything over.
        let lim = crate::MAX_COORDINATE_CELLS as i64;
        let within = |o: i32, n: usize| {
            let o = i64::from(o);
            o >= -lim && o + n as i64 <= lim
        };
        if !within(corner.0, W) || !within(corner.1, H) {
            return Err(RoamError::Map(Error::CoordinateOutOfRange));
        }
        for c in self.cells() {
            if inside(c, corner) {
                continue;
            }
            if let Some(r) = self.leave_record(c.0, c.1) {
                // Room was checked above.
                let _ = self.outbox.push_back(r);
            }
        }
        self.grid.move_window(corner.0, corner.1, |_, _, _| {})?;
        self.stats.leaves += needed as u64;
        let entering = if clean { PAGEABLE } else { BLOCKED };
        for (x, y, r, c) in self.cells_slots() {
            if inside((x, y), old) {
                continue;
            }
            if let Some(s) = self.sent.get_mut(r).and_then(|s| s.get_mut(c)) {
                *s = C::UNKNOWN;
            }
            if let Some(s) = self.state.get_mut(r).and_then(|s| s.get_mut(c)) {
                *s = entering;
            }
            if !clean {
                self.stats.blocked += 1;
            }
        }
        self.recenters = self.recenters.wrapping_add(1);
        // A pending page-in request names cells that may have left.
        self.want = None;
        Ok(needed)
    }

    /// Whether nothing is left to tell the leader or to page in.
    pub fn is_quiet(&self) -> bool {
        self.outbox.is_empty()
            && self.flight.is_none()
            && self
                .state
                .as_flattened()
                .iter()
                .all(|&s| s & STATE != PAGEABLE)
            && !self.cells_slots().any(|(_, _, r, c)| self.pending_at(r, c))
    }

    /// Whether an update is in flight (sent, not yet acknowledged).
    pub const fn in_flight(&self) -> bool {
        self.flight.is_some()
    }

    /// Leave records not yet acknowledged (outbox, and 1 for an update in
    /// flight that carries some).
    pub fn unacknowledged(&self) -> usize {
        self.outbox.len() + usize::from(self.flight.as_ref().is_some_and(|f| f.leaves))
    }

    /// Records the outbox holds now, and its capacity `OUT`.
    pub fn outbox(&self) -> (usize, usize) {
        (self.outbox.len(), OUT)
    }

    fn encode_update(&self, f: &Flight<C, R>, buf: &mut [u8]) -> Result<usize, RoamError> {
        let needed = update_bytes(f.records.len());
        let mut out = Out { buf, at: 0 };
        let mut write = || -> Option<()> {
            out.put(&[VERSION, 1, self.robot])?;
            out.put(&self.boot.to_le_bytes())?;
            out.put(&f.seq.to_le_bytes())?;
            let (mut px, mut py) = (0i32, 0i32);
            for r in &f.records {
                out.put(&[r.tag])?;
                out.uv(zigzag(r.x.wrapping_sub(px)))?;
                out.uv(zigzag(r.y.wrapping_sub(py)))?;
                out.put(&r.code.read(&self.clamp).to_le_bytes())?;
                (px, py) = (r.x, r.y);
            }
            Some(())
        };
        write().ok_or(RoamError::BufferTooSmall { needed })?;
        out.crc().ok_or(RoamError::BufferTooSmall { needed })
    }

    /// The update to send now, written into `buf` (at least
    /// [`update_bytes`]`(max_records)` bytes always suffices): the update in
    /// flight again after its timeout (the same bytes), else a new update of
    /// the outbox's oldest records (and, once the outbox is empty after
    /// them, the window cells whose value the leader does not hold).
    /// Returns its length, `None` if there is nothing to send now.
    ///
    /// # Errors
    /// [`RoamError::BufferTooSmall`]; nothing changes.
    pub fn poll_update(&mut self, now_ms: u32, buf: &mut [u8]) -> Result<Option<usize>, RoamError> {
        if let Some(f) = &self.flight {
            if now_ms.wrapping_sub(f.sent_at) < self.config.timeout_ms {
                return Ok(None);
            }
            let n = self.encode_update(f, buf)?;
            if let Some(f) = self.flight.as_mut() {
                f.sent_at = now_ms;
            }
            self.count(n);
            return Ok(Some(n));
        }
        let max = self.config.max_records.clamp(1, R.max(1));
        let mut f = Flight {
            seq: self.next,
            records: Vec::new(),
            leaves: false,
            recenters: self.recenters,
            sent_at: now_ms,
        };
        for r in self.outbox.iter().take(max) {
            if f.records.push(*r).is_err() {
                break;
            }
        }
        let taken = f.records.len();
        f.leaves = taken > 0;
        if taken == self.outbox.len() {
            for (x, y, r, c) in self.cells_slots() {
                if f.records.len() >= max {
                    break;
                }
                if !self.pending_at(r, c) {
                    continue;
                }
                let Some(code) = self.code_at(r, c) else {
                    continue;
                };
                let tag = if self.state_at(r, c) & STATE == WHOLE {
                    LIVE_WHOLE
                } else {
                    LIVE_FRESH
                };
                if f.records.push(Rec { tag, x, y, code }).is_err() {
                    break;
                }
            }
        }
        if f.records.is_empty() {
            return Ok(None);
        }
        let n = self.encode_update(&f, buf)?;
        for _ in 0..taken {
            self.outbox.pop_front();
        }
        self.next = self.next.wrapping_add(1);
        self.flight = Some(f);
        self.count(n);
        Ok(Some(n))
    }

    fn count(&mut self, n: usize) {
        self.stats.bytes += n as u64;
        self.stats.packets += 1;
    }

    /// A page-in request for the first rectangle of pageable cells, if one
    /// is due (none pending, or the last one timed out), written into
    /// `buf`; its length.
    ///
    /// # Errors
    /// [`RoamError::BufferTooSmall`] below [`WANT_BYTES`]; nothing changes.
    pub fn poll_want(&mut self, now_ms: u32, buf: &mut [u8]) -> Result<Option<usize>, RoamError> {
        let due = self
            .want
            .is_none_or(|(t, _)| now_ms.wrapping_sub(t) >= self.config.timeout_ms);
        if !due {
            return Ok(None);
        }
        self.want_now(now_ms, buf)
    }

    /// A page-in request for the first rectangle of pageable cells, now,
    /// whatever the request timer says: for a robot that asks for the cells
    /// entering its window right after a recentre, before its next reading.
    ///
    /// # Errors
    /// As [`RobotEnd::poll_want`].
    pub fn want_now(&mut self, now_ms: u32, buf: &mut [u8]) -> Result<Option<usize>, RoamError> {
        let Some(((x, y), w, h)) = self.pageable_rect() else {
            return Ok(None);
        };
        let mut out = Out { buf, at: 0 };
        let n = (|| {
            out.put(&[VERSION, 2, self.robot])?;
            out.put(&self.boot.to_le_bytes())?;
            out.put(&x.to_le_bytes())?;
            out.put(&y.to_le_bytes())?;
            out.put(&[w, h])?;
            out.crc()
        })()
        .ok_or(RoamError::BufferTooSmall { needed: WANT_BYTES })?;
        self.want = Some((now_ms, (x, y)));
        self.count(n);
        Ok(Some(n))
    }

    /// The first run of pageable cells in row-major order, grown over the
    /// rows above while they are pageable over the same columns, within
    /// `max_want_cells` and 255 × 255.
    fn pageable_rect(&self) -> Option<((i32, i32), u8, u8)> {
        let pageable = |x: i32, y: i32| self.state_of(x, y) & STATE == PAGEABLE;
        let (fx, fy, _, _) = self
            .cells_slots()
            .find(|&(_, _, r, c)| self.state_at(r, c) & STATE == PAGEABLE)?;
        let first = (fx, fy);
        let corner = self.corner();
        // In the window: the offsets are below W and H.
        let (x0, y0) = ((first.0 - corner.0) as usize, (first.1 - corner.1) as usize);
        let cap = self.config.max_want_cells.max(1);
        let at = |dx: usize, dy: usize| (first.0 + dx as i32, first.1 + dy as i32);
        let ok = |(x, y): (i32, i32)| pageable(x, y);
        let mut w = 0;
        while x0 + w < W && w < 255 && w < cap && ok(at(w, 0)) {
            w += 1;
        }
        let mut h = 1;
        while y0 + h < H && h < 255 && (h + 1) * w <= cap && (0..w).all(|dx| ok(at(dx, h))) {
            h += 1;
        }
        // w, h in 1..=255.
        Some((first, w as u8, h as u8))
    }

    /// Take a packet from the leader (an acknowledgement or a page-in).
    /// Returns whether it was well formed, for this robot and boot, and
    /// used; anything else changes nothing.
    pub fn receive(&mut self, bytes: &[u8]) -> bool {
        let Some(body) = bytes
            .len()
            .checked_sub(4)
            .filter(|&n| n >= HEADER)
            .and_then(|n| {
                let (body, crc) = bytes.split_at(n);
                let crc = u32::from_le_bytes(crc.try_into().ok()?);
                (crc32(body) == crc).then_some(body)
            })
        else {
            return false;
        };
        let mut r = In { bytes: body, at: 0 };
        let head = (|| Some((r.u8()?, r.u8()?, r.u8()?, u32::from_le_bytes(r.take()?))))();
        let Some((version, kind, robot, boot)) = head else {
            return false;
        };
        if version != VERSION || robot != self.robot || boot != self.boot {
            return false;
        }
        match kind {
            3 => match r.take::<2>() {
                Some(seq) if r.done() => self.on_ack(u16::from_le_bytes(seq)),
                _ => false,
            },
            4 => self.on_page_in(r).unwrap_or(false),
            _ => false,
        }
    }

    fn on_ack(&mut self, seq: u16) -> bool {
        let Some(f) = self.flight.take_if(|f| f.seq == seq) else {
            return false;
        };
        if f.leaves {
            self.floor = Some(seq);
        }
        // After a recentre a carried live value may name a cell of another
        // visit: leave `sent` alone, the cell is sent again (harmless).
        if f.recenters == self.recenters {
            for r in f.records.iter().filter(|r| r.tag <= LIVE_WHOLE) {
                if !self.grid.contains(r.x, r.y) {
                    continue;
                }
                let (row, col) = Self::slot(r.x, r.y);
                if let Some(s) = self.sent.get_mut(row).and_then(|s| s.get_mut(col)) {
                    *s = r.code;
                }
                if let Some(s) = self.state.get_mut(row).and_then(|s| s.get_mut(col)) {
                    *s &= STATE;
                }
            }
        }
        true
    }

    /// A page-in's body after the header: checked whole first (a packet
    /// with any bad field changes nothing), then applied.
    fn on_page_in(&mut self, mut r: In<'_>) -> Option<bool> {
        let has = r.u8()?;
        let s = u16::from_le_bytes(r.take()?);
        let stamp = match has {
            0 => None,
            1 => Some(s),
            _ => return None,
        };
        let x = i32::from_le_bytes(r.take()?);
        let y = i32::from_le_bytes(r.take()?);
        let (w, h) = (r.u8()?, r.u8()?);
        if w == 0 || h == 0 || x.checked_add(i32::from(w)).is_none() {
            return None;
        }
        y.checked_add(i32::from(h))?;
        let area = u32::from(w) * u32::from(h);
        let cells_at = r.at;
        // Check every cell first.
        let mut prev: Option<u32> = None;
        while !r.done() {
            let step = r.uv()?;
            let off = match prev {
                None => step,
                Some(p) if step > 0 => p.saturating_add(step),
                Some(_) => return None,
            };
            if off >= area {
                return None;
            }
            r.prob()?;
            prev = Some(off);
        }
        // The page-in must be made after every acknowledged leave record
        // was applied: its stamp at or after the last one's update.
        if let Some(f) = self.floor {
            match stamp {
                Some(s) if s == f || is_newer(s, f) => {}
                _ => return Some(false),
            }
        }
        r.at = cells_at;
        let clamp = self.clamp;
        let (w, h) = (usize::from(w), usize::from(h));
        let next = |r: &mut In<'_>, prev: Option<u32>| -> Option<(u32, f32)> {
            if r.done() {
                return None;
            }
            let step = r.uv()?;
            let off = prev.map_or(step, |p| p.saturating_add(step));
            Some((off, r.prob()?))
        };
        let mut listed = next(&mut r, None);
        for off in 0..w * h {
            // off < 255²: the casts cannot wrap.
            let a = match listed {
                Some((o, v)) if o as usize == off => {
                    listed = next(&mut r, Some(o));
                    v
                }
                _ => 0.5,
            };
            let (gx, gy) = (x + (off % w) as i32, y + (off / w) as i32);
            if !self.grid.contains(gx, gy) || self.state_of(gx, gy) & STATE != PAGEABLE {
                continue;
            }
            // Eq. 6 of the archive and this visit's evidence (0.5 is its
            // identity, bit for bit).
            if a != 0.5 {
                let v = C::write(clamp.held(a), C::UNKNOWN, 0.5, &clamp);
                if self.grid.page_in(gx, gy, v).is_err() {
                    continue;
                }
            }
            let (row, col) = Self::slot(gx, gy);
            if let Some(s) = self.state.get_mut(row).and_then(|s| s.get_mut(col)) {
                // The leader must learn the value is whole now.
                *s = WHOLE | FORCE;
            }
            self.stats.paged_in += 1;
        }
        if self.want.is_some_and(|(_, c)| c == (x, y)) {
            self.want = None;
        }
        Some(true)
    }
}
