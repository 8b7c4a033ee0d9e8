//! The robot's end of the roaming protocol: a window of the global frame
//! that follows the robot, what left it (the outbox), and which of its cells
//! were paged back in.
//!
//! A thin std wrapper over the core's no_std robot end,
//! [`cpm::roam::RobotEnd`] (fixed buffers, no allocation: what a firmware
//! runs), which holds the map and all the protocol's state: this type adds
//! the [`Frame`] (metres to cells), boxes the state (it is large for a
//! stack), and hands out packets as `Vec`s. The map is the core's
//! [`RollingGrid`] (ring-addressed, on the frame's lattice, so a cell gets
//! the same bits as in a fixed grid on the same lattice); the protocol's
//! per-cell state is kept in the same ring slots.
//!
//! Per window cell the robot keeps a state:
//!
//! - **fresh, pageable**: started from 0.5 on entering, and every leave
//!   record the robot ever made had been acknowledged when it entered, so a
//!   page-in made after the last of them may be fused in;
//! - **fresh, blocked**: entered while leave records were still unacknowledged
//!   (the link was down); it keeps this visit's evidence only, and its leave
//!   record is fused into the leader's archive instead of replacing it;
//! - **whole**: the leader's archive was fused in (a page-in), so the cell's
//!   value is all the robot knows of it.
//!
//! Costs: beside the map (`C::BYTES` a cell), the value the leader holds for
//! each window cell (`sent`, in the map's cell type) and a byte of state a
//! cell, the outbox (`OUT` records of 12 to 16 bytes; [`DEFAULT_OUTBOX`]
//! here) and up to [`MAX_RECORDS`] records in flight. Per poll: one pass
//! over the window; per recenter: the cells that leave (twice) and enter.
//!
//! **A full outbox.** [`RobotEnd::recenter`] returns false and changes
//! nothing when the leave records would not fit the outbox (the link has
//! been down long enough for `OUT` leave records to pile up); the caller
//! keeps polling and tries again ([`RobotEnd::try_recenter`] says why).
//! Nothing is lost: the cells stay in the window.

use cpm::roam::{self, RoamError};
use cpm::{Cell, Clamp, Error, GridView, GridViewMut, RollingGrid};

use crate::frame::{CellIx, Frame};

pub use cpm::roam::RobotStats;

/// Records per update the wrapper's buffers hold: a larger
/// [`RobotConfig::max_records`] is capped to it.
pub const MAX_RECORDS: usize = 256;

/// The outbox's capacity unless the type says otherwise: 16,384 leave
/// records (256 KiB with `f32` cells). The building experiment's outage
/// run (link down 20 s of every minute, 20 % loss) never fills it: its
/// figures are those of the earlier unbounded outbox, bit for bit.
pub const DEFAULT_OUTBOX: usize = 16_384;

/// How the robot paces its packets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotConfig {
    /// Resend the update in flight (byte for byte) after this long.
    pub timeout_ms: u32,
    /// At most this many records per update (at most [`MAX_RECORDS`]).
    pub max_records: usize,
    /// At most this many cells in a page-in request's rectangle (its reply
    /// carries up to 5 bytes a cell).
    pub max_want_cells: usize,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            timeout_ms: 100,
            max_records: 64,
            max_want_cells: 256,
        }
    }
}

/// The robot's end: its window map (a [`RollingGrid`] of `W × H` cells on
/// the frame's lattice, ring-addressed) and the protocol state, in the
/// core's [`cpm::roam::RobotEnd`] with an outbox of `OUT` records.
#[derive(Debug, Clone)]
pub struct RobotEnd<C: Cell, const W: usize, const H: usize, const OUT: usize = DEFAULT_OUTBOX> {
    frame: Frame,
    inner: Box<roam::RobotEnd<C, W, H, OUT, MAX_RECORDS>>,
}

impl<C: Cell, const W: usize, const H: usize, const OUT: usize> RobotEnd<C, W, H, OUT> {
    /// A robot just booted (boot number `boot`, larger than at any earlier
    /// boot) with its window's lower-left cell at `corner`. Every cell is
    /// unknown and pageable.
    ///
    /// # Errors
    /// As [`RollingGrid::move_window`] for a corner too far out.
    pub fn new(
        robot: u8,
        boot: u32,
        frame: Frame,
        clamp: Clamp,
        corner: CellIx,
        config: RobotConfig,
    ) -> Result<Self, Error> {
        let config = roam::RobotConfig {
            timeout_ms: config.timeout_ms,
            max_records: config.max_records,
            max_want_cells: config.max_want_cells,
        };
        let mut inner = Box::new(roam::RobotEnd::new(
            robot,
            boot,
            frame.lattice(),
            clamp,
            config,
        ));
        inner.start_at((corner.x, corner.y)).map_err(|e| match e {
            RoamError::Map(e) => e,
            _ => Error::CoordinateOutOfRange,
        })?;
        Ok(RobotEnd { frame, inner })
    }

    /// The window's lower-left global cell.
    pub fn corner(&self) -> CellIx {
        let (x, y) = self.inner.corner();
        CellIx::new(x, y)
    }

    /// What the robot has sent so far.
    pub fn stats(&self) -> RobotStats {
        self.inner.stats()
    }

    /// The rolling map itself.
    pub fn grid(&self) -> &RollingGrid<W, H, C> {
        self.inner.grid()
    }

    /// The core's robot end (the no_std state this wraps).
    pub fn core(&self) -> &roam::RobotEnd<C, W, H, OUT, MAX_RECORDS> {
        &self.inner
    }

    /// The window as a `cpm` map (for queries).
    pub fn view(&self) -> GridView<'_, C> {
        self.inner.view()
    }

    /// The window as a mutable `cpm` map, for `update`, `update_rig`.
    pub fn view_mut(&mut self) -> GridViewMut<'_, C> {
        self.inner.view_mut()
    }

    /// The robot's value of a global cell, if it is in the window.
    pub fn value(&self, c: CellIx) -> Option<f32> {
        self.inner.value(c.x, c.y)
    }

    /// Fuse one reading's occupancy `q` into a window cell (Eq. 5, clamped,
    /// as the update does). Returns false if the cell is off the window.
    pub fn fuse(&mut self, c: CellIx, q: f32) -> bool {
        self.inner.fuse(c.x, c.y, q)
    }

    /// Keep the robot's cell at least `margin` cells from the window's
    /// edges: if `(x, y)` (metres) is closer, recenter the window on it.
    /// Returns whether it moved (false also when the recentre was refused,
    /// [`RobotEnd::try_recenter`]).
    pub fn follow(&mut self, x: f32, y: f32, margin: usize) -> bool {
        let c = self.frame.cell_of(x, y);
        self.inner.follow(c.x, c.y, margin).unwrap_or(false)
    }

    /// Move the window so that its lower-left cell is `corner`. Every cell
    /// that leaves is handed to the outbox with its value (cells still at
    /// 0.5 and fresh carry nothing and are dropped); every cell that enters
    /// reads 0.5 and is pageable if no leave record is unacknowledged.
    /// Returns false (and changes nothing) for a corner too far out or an
    /// outbox without room for the leave records.
    pub fn recenter(&mut self, corner: CellIx) -> bool {
        self.try_recenter(corner).is_ok()
    }

    /// [`RobotEnd::recenter`], saying why it was refused; the leave records
    /// made.
    ///
    /// # Errors
    /// [`RoamError::OutboxFull`] (poll, wait for acknowledgements, retry)
    /// or [`RoamError::Map`]; nothing changes.
    pub fn try_recenter(&mut self, corner: CellIx) -> Result<usize, RoamError> {
        self.inner.recenter((corner.x, corner.y))
    }

    /// Whether nothing is left to tell the leader or to page in.
    pub fn is_quiet(&self) -> bool {
        self.inner.is_quiet()
    }

    /// Whether an update is in flight (sent, not yet acknowledged).
    pub fn in_flight(&self) -> bool {
        self.inner.in_flight()
    }

    /// Leave records not yet acknowledged (outbox and flight).
    pub fn unacknowledged(&self) -> usize {
        self.inner.unacknowledged()
    }

    /// The packets to send now (at most an update and a page-in request):
    /// the update in flight again after its timeout, else a new update of
    /// the outbox's oldest records (and, once the outbox is empty, the window
    /// cells whose value the leader does not hold); a request for the first
    /// rectangle of pageable cells.
    pub fn poll(&mut self, now_ms: u32) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        let mut buf = vec![0u8; roam::update_bytes(MAX_RECORDS)];
        // The buffer holds the largest update and a request: no error.
        if let Ok(Some(n)) = self.inner.poll_update(now_ms, &mut buf) {
            out.push(buf.get(..n).unwrap_or_default().to_vec());
        }
        if let Ok(Some(n)) = self.inner.poll_want(now_ms, &mut buf) {
            out.push(buf.get(..n).unwrap_or_default().to_vec());
        }
        out
    }

    /// A page-in request for the first rectangle of pageable cells, now,
    /// whatever the request timer says: for a robot that asks for the cells
    /// entering its window right after a recenter, before its next reading
    /// (a page-in that arrives after readings is still right, but the
    /// clamp bounds make the order matter where a cell saturates; see
    /// `docs/ROAMING.md`).
    pub fn want_now(&mut self, now_ms: u32) -> Option<Vec<u8>> {
        let mut buf = [0u8; roam::WANT_BYTES];
        match self.inner.want_now(now_ms, &mut buf) {
            Ok(Some(n)) => buf.get(..n).map(<[u8]>::to_vec),
            _ => None,
        }
    }

    /// Take a packet from the leader. Returns whether it was for this robot
    /// and boot and used.
    pub fn receive(&mut self, bytes: &[u8]) -> bool {
        self.inner.receive(bytes)
    }
}
