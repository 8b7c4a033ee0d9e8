//! The robot's end of the roaming protocol: a window of the global frame
//! that follows the robot, what left it (the outbox), and which of its cells
//! were paged back in.
//!
//! This is the protocol's reference implementation on the std side, used by
//! the simulations and the tests; its state is what a firmware keeps (see
//! "Costs"). The map is the core's [`RollingGrid`] (ring-addressed, on the
//! frame's lattice, so a cell gets the same bits as in a fixed grid on the
//! same lattice); the protocol's per-cell state is kept in the same ring
//! slots.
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
//! each window cell (`sent`, 4 bytes a cell here; a firmware can keep it in
//! the map's cell type, or keep one dirty bit if its update marks changed
//! cells) and the state (2 bits a cell), the outbox (13 bytes a leaving
//! cell until acknowledged) and the update in flight. Per poll: one pass
//! over the window; per recenter: the cells that leave.

use std::collections::VecDeque;

use cpm::link::is_newer;
use cpm::{Cell, Clamp, Error, GridView, GridViewMut, RollingGrid};

use crate::frame::{CellIx, Frame};
use crate::protocol::{Packet, Record};
use crate::tiles::Kind;

const BLOCKED: u8 = 0;
const PAGEABLE: u8 = 1;
const WHOLE: u8 = 2;

/// How the robot paces its packets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotConfig {
    /// Resend the update in flight (byte for byte) after this long.
    pub timeout_ms: u32,
    /// At most this many records per update.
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

#[derive(Debug, Clone)]
struct Flight {
    seq: u16,
    bytes: Vec<u8>,
    lives: Vec<Record>,
    leaves: bool,
    recenters: u64,
    sent_at: u32,
}

/// The robot's end: its window map (a [`RollingGrid`] of `W × H` cells on
/// the frame's lattice, ring-addressed) and the protocol state.
#[derive(Debug, Clone)]
pub struct RobotEnd<C: Cell, const W: usize, const H: usize> {
    robot: u8,
    boot: u32,
    clamp: Clamp,
    frame: Frame,
    grid: Box<RollingGrid<W, H, C>>,
    /// Per ring slot (as the grid's cells): the value the leader holds.
    sent: Vec<f32>,
    /// Per ring slot: blocked, pageable or whole.
    state: Vec<u8>,
    outbox: VecDeque<Record>,
    next: u16,
    flight: Option<Flight>,
    floor: Option<u16>,
    want: Option<(u32, CellIx)>,
    recenters: u64,
    config: RobotConfig,
    stats: RobotStats,
}

impl<C: Cell, const W: usize, const H: usize> RobotEnd<C, W, H> {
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
        let mut grid = Box::new(RollingGrid::with_clamp(frame.lattice(), clamp));
        grid.move_window(corner.x, corner.y, |_, _, _| {})?;
        Ok(RobotEnd {
            robot,
            boot,
            clamp,
            frame,
            grid,
            sent: vec![0.5; W * H],
            state: vec![PAGEABLE; W * H],
            outbox: VecDeque::new(),
            next: 0,
            flight: None,
            floor: None,
            want: None,
            recenters: 0,
            config,
            stats: RobotStats::default(),
        })
    }

    /// The window's lower-left global cell.
    pub fn corner(&self) -> CellIx {
        let (x, y) = self.grid.window_origin();
        CellIx::new(x, y)
    }

    /// What the robot has sent so far.
    pub fn stats(&self) -> RobotStats {
        self.stats
    }

    /// The rolling map itself.
    pub fn grid(&self) -> &RollingGrid<W, H, C> {
        &self.grid
    }

    /// The window as a `cpm` map (for queries).
    pub fn view(&self) -> GridView<'_, C> {
        self.grid.view()
    }

    /// The window as a mutable `cpm` map, for `update`, `update_rig`.
    pub fn view_mut(&mut self) -> GridViewMut<'_, C> {
        self.grid.view_mut()
    }

    /// The ring slot of a global cell (where the grid keeps it).
    fn slot(c: CellIx) -> usize {
        // rem_euclid by W, H (>= 1) is in range: exact casts.
        c.y.rem_euclid(H as i32) as usize * W + c.x.rem_euclid(W as i32) as usize
    }

    /// The window's cells, row-major from the lower-left one.
    fn cells(&self) -> impl Iterator<Item = CellIx> + use<C, W, H> {
        let c = self.corner();
        (0..H as i32)
            .flat_map(move |dy| (0..W as i32).map(move |dx| CellIx::new(c.x + dx, c.y + dy)))
    }

    /// The robot's value of a global cell, if it is in the window.
    pub fn value(&self, c: CellIx) -> Option<f32> {
        self.grid.probability_global(c.x, c.y)
    }

    /// Fuse one reading's occupancy `q` into a window cell (Eq. 5, clamped,
    /// as the update does). Returns false if the cell is off the window.
    pub fn fuse(&mut self, c: CellIx, q: f32) -> bool {
        let v = C::write(self.clamp.held(q), C::UNKNOWN, 0.5, &self.clamp);
        self.grid.page_in(c.x, c.y, v).is_ok()
    }

    /// Keep the robot's cell at least `margin` cells from the window's
    /// edges: if `(x, y)` (metres) is closer, recenter the window on it.
    /// Returns whether it moved.
    pub fn follow(&mut self, x: f32, y: f32, margin: usize) -> bool {
        let c = self.frame.cell_of(x, y);
        let corner = self.corner();
        let m = i64::try_from(margin).unwrap_or(i64::MAX);
        let dx = i64::from(c.x) - i64::from(corner.x);
        let dy = i64::from(c.y) - i64::from(corner.y);
        let (w, h) = (W as i64, H as i64);
        if dx >= m && dx < w - m && dy >= m && dy < h - m {
            return false;
        }
        self.recenter(CellIx::new(
            c.x.saturating_sub((W / 2) as i32),
            c.y.saturating_sub((H / 2) as i32),
        ))
    }

    /// Move the window so that its lower-left cell is `corner`. Every cell
    /// that leaves is handed to the outbox with its value (cells still at
    /// 0.5 and fresh carry nothing and are dropped); every cell that enters
    /// reads 0.5 and is pageable if no leave record is unacknowledged.
    /// Returns false (and changes nothing) for a corner too far out.
    pub fn recenter(&mut self, corner: CellIx) -> bool {
        let old = self.corner();
        if corner == old {
            return true;
        }
        let inside = |c: CellIx, o: CellIx| {
            (0..W as i64).contains(&(i64::from(c.x) - i64::from(o.x)))
                && (0..H as i64).contains(&(i64::from(c.y) - i64::from(o.y)))
        };
        let clean = self.outbox.is_empty() && self.flight.as_ref().is_none_or(|f| !f.leaves);
        let mut leaving = Vec::new();
        for c in self.cells() {
            if inside(c, corner) {
                continue;
            }
            let i = Self::slot(c);
            let (Some(value), Some(&s), Some(&st)) =
                (self.value(c), self.sent.get(i), self.state.get(i))
            else {
                continue;
            };
            // A fresh cell at 0.5 carries nothing, unless the leader may
            // hold another value for this visit (acknowledged or in flight).
            let in_flight = self
                .flight
                .as_ref()
                .is_some_and(|f| f.lives.iter().any(|r| r.cell == c));
            let kind = if st == WHOLE {
                Kind::LeaveWhole
            } else if value == 0.5 && s == 0.5 && !in_flight {
                continue;
            } else {
                Kind::LeaveFresh
            };
            leaving.push(Record {
                kind,
                cell: c,
                value,
            });
        }
        if self
            .grid
            .move_window(corner.x, corner.y, |_, _, _| {})
            .is_err()
        {
            return false;
        }
        self.stats.leaves += leaving.len() as u64;
        self.outbox.extend(leaving);
        let entering = if clean { PAGEABLE } else { BLOCKED };
        for c in self.cells() {
            if inside(c, old) {
                continue;
            }
            let i = Self::slot(c);
            if let (Some(s), Some(st)) = (self.sent.get_mut(i), self.state.get_mut(i)) {
                *s = 0.5;
                *st = entering;
            }
            if !clean {
                self.stats.blocked += 1;
            }
        }
        self.recenters += 1;
        // A pending page-in request names cells that may have left.
        self.want = None;
        true
    }

    /// Whether nothing is left to tell the leader or to page in.
    pub fn is_quiet(&self) -> bool {
        self.outbox.is_empty()
            && self.flight.is_none()
            && !self.state.contains(&PAGEABLE)
            && self.live_pending() == 0
    }

    fn live_pending(&self) -> usize {
        self.cells()
            .filter(|&c| self.value(c) != self.sent.get(Self::slot(c)).copied())
            .count()
    }

    /// Whether an update is in flight (sent, not yet acknowledged).
    pub fn in_flight(&self) -> bool {
        self.flight.is_some()
    }

    /// Leave records not yet acknowledged (outbox and flight).
    pub fn unacknowledged(&self) -> usize {
        self.outbox.len()
            + self
                .flight
                .as_ref()
                .map_or(0, |f| if f.leaves { 1 } else { 0 })
    }

    /// The packets to send now (at most an update and a page-in request):
    /// the update in flight again after its timeout, else a new update of
    /// the outbox's oldest records (and, once the outbox is empty, the window
    /// cells whose value the leader does not hold); a request for the first
    /// rectangle of pageable cells.
    pub fn poll(&mut self, now_ms: u32) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        let timeout = self.config.timeout_ms;
        match &mut self.flight {
            Some(f) => {
                if now_ms.wrapping_sub(f.sent_at) >= timeout {
                    f.sent_at = now_ms;
                    out.push(f.bytes.clone());
                }
            }
            None => {
                if let Some(p) = self.next_update(now_ms) {
                    out.push(p);
                }
            }
        }
        let want_due = self
            .want
            .is_none_or(|(t, _)| now_ms.wrapping_sub(t) >= timeout);
        if want_due && let Some((corner, w, h)) = self.pageable_rect() {
            self.want = Some((now_ms, corner));
            out.push(
                Packet::Want {
                    robot: self.robot,
                    boot: self.boot,
                    corner,
                    width: w,
                    height: h,
                }
                .encode(),
            );
        }
        for p in &out {
            self.stats.bytes += p.len() as u64;
            self.stats.packets += 1;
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
        let (corner, width, height) = self.pageable_rect()?;
        self.want = Some((now_ms, corner));
        let p = Packet::Want {
            robot: self.robot,
            boot: self.boot,
            corner,
            width,
            height,
        }
        .encode();
        self.stats.bytes += p.len() as u64;
        self.stats.packets += 1;
        Some(p)
    }

    fn next_update(&mut self, now_ms: u32) -> Option<Vec<u8>> {
        let max = self.config.max_records.max(1);
        let mut records = Vec::new();
        while records.len() < max {
            match self.outbox.pop_front() {
                Some(r) => records.push(r),
                None => break,
            }
        }
        let leaves = !records.is_empty();
        let mut lives = Vec::new();
        if self.outbox.is_empty() {
            for cell in self.cells() {
                if records.len() >= max {
                    break;
                }
                let i = Self::slot(cell);
                let (Some(value), Some(&s), Some(&st)) =
                    (self.value(cell), self.sent.get(i), self.state.get(i))
                else {
                    continue;
                };
                if value == s {
                    continue;
                }
                let kind = if st == WHOLE {
                    Kind::LiveWhole
                } else {
                    Kind::LiveFresh
                };
                let r = Record { kind, cell, value };
                records.push(r);
                lives.push(r);
            }
        }
        if records.is_empty() {
            return None;
        }
        let seq = self.next;
        self.next = seq.wrapping_add(1);
        let bytes = Packet::Update {
            robot: self.robot,
            boot: self.boot,
            seq,
            records,
        }
        .encode();
        self.flight = Some(Flight {
            seq,
            bytes: bytes.clone(),
            lives,
            leaves,
            recenters: self.recenters,
            sent_at: now_ms,
        });
        Some(bytes)
    }

    /// The first run of pageable cells in row-major order, grown over the
    /// rows above while they are pageable over the same columns, within
    /// `max_want_cells` and 255 × 255.
    fn pageable_rect(&self) -> Option<(CellIx, u8, u8)> {
        let pageable = |c: CellIx| self.state.get(Self::slot(c)) == Some(&PAGEABLE);
        let first = self.cells().find(|&c| pageable(c))?;
        let corner = self.corner();
        // In the window: the offsets are below W and H.
        let (x0, y0) = ((first.x - corner.x) as usize, (first.y - corner.y) as usize);
        let cap = self.config.max_want_cells.max(1);
        let at = |dx: usize, dy: usize| CellIx::new(first.x + dx as i32, first.y + dy as i32);
        let mut w = 0;
        while x0 + w < W && w < 255 && w < cap && pageable(at(w, 0)) {
            w += 1;
        }
        let mut h = 1;
        while y0 + h < H && h < 255 && (h + 1) * w <= cap && (0..w).all(|dx| pageable(at(dx, h))) {
            h += 1;
        }
        // w, h in 1..=255.
        Some((first, w as u8, h as u8))
    }

    /// Take a packet from the leader. Returns whether it was for this robot
    /// and boot and used.
    pub fn receive(&mut self, bytes: &[u8]) -> bool {
        let Ok(p) = Packet::decode(bytes) else {
            return false;
        };
        match p {
            Packet::Ack { robot, boot, seq } if robot == self.robot && boot == self.boot => {
                self.on_ack(seq)
            }
            Packet::PageIn {
                robot,
                boot,
                stamp,
                corner,
                width,
                height,
                cells,
            } if robot == self.robot && boot == self.boot => {
                self.on_page_in(stamp, corner, width, height, &cells)
            }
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
        // After a recenter a carried live value may name a cell of another
        // visit: leave `sent` alone, the cell is sent again (harmless).
        if f.recenters == self.recenters {
            for r in &f.lives {
                if self.grid.contains(r.cell.x, r.cell.y)
                    && let Some(s) = self.sent.get_mut(Self::slot(r.cell))
                {
                    *s = r.value;
                }
            }
        }
        true
    }

    fn on_page_in(
        &mut self,
        stamp: Option<u16>,
        corner: CellIx,
        width: u8,
        height: u8,
        cells: &[(u16, f32)],
    ) -> bool {
        // The page-in must be made after every acknowledged leave record
        // was applied: its stamp at or after the last one's update.
        if let Some(f) = self.floor {
            match stamp {
                Some(s) if s == f || is_newer(s, f) => {}
                _ => return false,
            }
        }
        let clamp = self.clamp;
        let mut listed = cells.iter().peekable();
        let (w, h) = (usize::from(width), usize::from(height));
        for off in 0..w * h {
            let a = match listed.peek() {
                Some(&&(o, v)) if usize::from(o) == off => {
                    listed.next();
                    v
                }
                _ => 0.5,
            };
            // off < 255², the casts cannot wrap.
            let c = CellIx::new(corner.x + (off % w) as i32, corner.y + (off / w) as i32);
            if !self.grid.contains(c.x, c.y) {
                continue;
            }
            let i = Self::slot(c);
            if self.state.get(i) != Some(&PAGEABLE) {
                continue;
            }
            // Eq. 6 of the archive and this visit's evidence (0.5 is its
            // identity, bit for bit).
            if a != 0.5 {
                let v = C::write(clamp.held(a), C::UNKNOWN, 0.5, &clamp);
                if self.grid.page_in(c.x, c.y, v).is_err() {
                    continue;
                }
            }
            if let (Some(st), Some(s)) = (self.state.get_mut(i), self.sent.get_mut(i)) {
                *st = WHOLE;
                // The leader must learn the value is whole now.
                *s = f32::NAN;
            }
            self.stats.paged_in += 1;
        }
        if self.want.is_some_and(|(_, c)| c == corner) {
            self.want = None;
        }
        true
    }
}
