//! Team mapping over a lossy link: robot and leader endpoints on top of
//! [`crate::exchange`] and [`crate::wire`] that lose no change, count none
//! twice and survive a leader restart.
//!
//! [`crate::exchange`] assumes every packet arrives. Here a robot's `sent`
//! grid holds what the leader has **acknowledged**, the robot keeps at most
//! one update in flight (stop-and-wait), and the leader applies an update
//! only if it is newer than the last one it applied from that robot. A
//! packet may be lost, duplicated, delayed or reordered in either direction,
//! and the leader may restart with empty slots at any time: once the link
//! delivers again, every slot becomes its robot's map bit for bit, and the
//! team map Eq. 6 over the robots' maps (`tests/link.rs` checks both).
//!
//! No clocks: the caller passes the time in milliseconds (any `u32` that
//! counts up and wraps, such as a SysTick counter) to [`RobotLink::poll`].
//!
//! # Protocol
//!
//! Sequence numbers are `u16` and wrap; "`a` is newer than `b`" is
//! [`is_newer`]: `0 < (a − b) mod 2¹⁶ < 2¹⁵` (RFC 1982 serial-number
//! arithmetic; a distance of exactly 2¹⁵ is neither newer nor older).
//! `J` is [`JUMP`] (1024).
//!
//! **Robot** ([`RobotLink`]; `next` is its next sequence number, `base` the
//! first number it used since its last reset).
//!
//! | State | Event | Action | Next state |
//! |---|---|---|---|
//! | `Unsynced` (at boot) | poll, timeout elapsed | send an empty update (a probe) numbered `next++` | `Unsynced` |
//! | any | `Resync{t}` with `base ≤ t < next` and `next − t ≤ J` | `sent` := 0.5 everywhere, drop the update in flight, `base` := `t + J`, `next` := `t + J + 1` | `Hello` |
//! | any | `Resync` otherwise | ignore (a duplicate, or from a leader that restarted since) | same |
//! | `Hello` | poll, timeout elapsed | send the empty update numbered `t + J` (the *hello*; the same number every time) | `Hello` |
//! | `Hello` | `Ack{t + J, epoch e}` | `next` := `t + J + 1` | `Synced(e)` |
//! | `Synced(e)` | poll, nothing in flight | collect up to `N` cells where the map differs from `sent` (without touching `sent`), send them numbered `next++`; if none, send an empty update after the keep-alive interval | `Synced(e)` |
//! | `Synced(e)` | poll, in flight for longer than the timeout | mark the cells of the update in flight as *uncertain* in `sent` (NaN: they differ from any value, so they are collected again), drop it, then as above | `Synced(e)` |
//! | `Synced(e)` | `Ack{s, e'}`, `s` the update in flight, any epoch `e'` | `sent` := the values it carried, for exactly its cells; nothing in flight | `Synced(e')` |
//! | any | any other ack | ignore | same |
//!
//! **Leader**, per robot ([`LeaderLink`], with the `epoch` the caller picked
//! at start).
//!
//! | State | Update `s` from the robot | Action | Next state |
//! |---|---|---|---|
//! | `Empty` (at start) | any | apply nothing, reply `Resync{t = s, epoch}` | `Resyncing(s)` |
//! | `Resyncing(t)` | `s = t + J` and empty (the hello) | reply `Ack{s, epoch}` | `Synced(s)` |
//! | `Resyncing(t)` | `s` newer than `t`, not the hello | apply nothing, reply `Resync{s, epoch}` | `Resyncing(s)` |
//! | `Resyncing(t)` | `s` not newer than `t` | apply nothing, reply `Resync{t, epoch}` | `Resyncing(t)` |
//! | `Synced(l)` | `s` newer than `l` | apply its cells to the slot, reply `Ack{s, epoch}` | `Synced(s)` |
//! | `Synced(l)` | `s = l` (a duplicate) | apply nothing, reply `Ack{s, epoch}` again | `Synced(l)` |
//! | `Synced(l)` | `s` older than `l` | drop, no reply | `Synced(l)` |
//!
//! **Why it is correct.** The leader applies only updates newer than the
//! last it applied, and the robot sends at most one at a time, so the
//! update the robot has in flight is always the newest it sent. When its ack
//! arrives, the leader holds exactly its values for its cells, and no older
//! update can overwrite them any more. An update that timed out may or may
//! not have been applied: its cells become uncertain and are sent again
//! with their current values (without this, a cell whose value returns to
//! the acknowledged one — common at the clamp bounds — would keep the lost
//! update's value at the leader for ever). So for every cell, the leader's
//! slot holds `sent`, or `sent` is uncertain or differs from the map and
//! the cell is sent again: once nothing is pending, the slot is the map.
//!
//! **Restarts.** A leader that restarts has empty slots, so the robot must
//! forget what was acknowledged before, and the leader must not apply
//! anything the robot sent before it forgot. The handshake ties both to
//! sequence numbers, not to epochs (which are just numbers, possibly
//! random, and cannot say which leader is the newer one):
//!
//! - The new leader applies nothing until it sees the hello `t + J`, an
//!   empty update with the number its own `Resync{t}` asked for. Every
//!   update it applies is newer than the hello, so it was sent after the
//!   robot cleared `sent`: stale packets from before the restart, however
//!   late they arrive, cannot put a cell into the slot that the robot does
//!   not know it has to send.
//! - The robot honours `Resync{t}` only if `t` is a number it used since
//!   its last reset. A duplicate of a resync it already honoured, or a late
//!   resync or ack from a leader that restarted since, names an older number
//!   and is ignored: resetting then would leave cells in the live leader's
//!   slot that the robot no longer sends. For the same reason an ack with
//!   an epoch the robot does not know is not taken as a restart (a live
//!   leader always sends `Resync` before its first ack). An ack of the
//!   update in flight comes from the leader that applied it, whatever its
//!   epoch, so the robot takes it and adopts the epoch: when a late
//!   duplicate of the robot's packets synced a new leader with the hello of
//!   a resync the old one asked for, the acks carry the new epoch while the
//!   robot learnt the old one from the old leader's ack of that hello.
//!
//! **Assumptions.** (1) No packet is delivered after its robot has used
//! 2¹⁵ newer sequence numbers (each reset uses `J` of them); beyond that an
//! old number looks new, as in every protocol with wrapping numbers.
//! (2) While the leader resyncs, it does not lose the `J − 1` robot packets
//! between a resync's number `t` and `t + J` while receiving a later one
//! numbered `t + J` first. (3) A robot does not restart while its leader
//! keeps its slot: a robot that reboots starts with an empty map, and the
//! leader must be told to [`LeaderLink::forget`] it (and clear its slot).
//!
//! **Costs.** Robot: the `sent` grid, `4·W·H` bytes, plus a [`RobotLink`]
//! of `8·N + 48` bytes on 32-bit targets (its in-flight buffer of `N`
//! [`Change`]s). Per poll that sends: one pass over the map (`W·H`
//! compares) and the encoding of the packet; per ack, one store per cell
//! it carried. Leader: the slot per robot (`4·W·H` bytes) plus a
//! [`LeaderLink`] of 16 bytes; per update, decoding and one store per cell,
//! then the caller's [`crate::exchange::fuse_team_at`], O(cells · robots).
//! On the radio: one 17-byte ack per update; a reset costs one resync, one
//! hello (13 bytes) and its ack, then every known cell again.
//!
//! # Example
//!
//! A robot and its leader over a perfect link (see `tests/link.rs` for a
//! lossy one):
//!
//! ```
//! use cpm::exchange::{fuse_team_at, Change};
//! use cpm::link::{robot_of, LeaderLink, RobotLink, Timing};
//! use cpm::wire::{self, Expect, LEADER_PACKET_LEN};
//! use cpm::{FieldOfView, Geometry, Grid, Pattern, Pose};
//!
//! let g = Geometry::new(0.1, 0.0, 0.0)?;
//! let (mut map, mut sent) = (Grid::<16, 16>::new(g), Grid::<16, 16>::new(g));
//! let (mut slot, mut team) = (Grid::<16, 16>::new(g), Grid::<16, 16>::new(g));
//! let expect = Expect::of(&map);
//! let timing = Timing { timeout_ms: 50, keepalive_ms: 1000 };
//! let mut robot: RobotLink<8> = RobotLink::new(3, expect, 0, timing);
//! let mut leader = LeaderLink::new(3, expect, 0xC0FF_EE01);
//!
//! let sop: Pattern<84> = Pattern::new(&FieldOfView::POLAROID_6500, 0.1, 1)?;
//! map.update(&sop, Pose::new(0.3, 0.8, 0.0), 1.0)?;
//!
//! let (mut up, mut down) = ([0u8; 48], [0u8; LEADER_PACKET_LEN]);
//! let mut changed = [Change { index: 0, value: 0.5 }; 8];
//! for now in (0..).step_by(10).take(200) {
//!     let Some(n) = robot.poll(now, &map, &mut sent, &mut up).unwrap() else { continue };
//!     // Over the air to the leader...
//!     let Ok(packet) = wire::decode(&up[..n], &expect) else { continue };
//!     assert_eq!(robot_of(&packet), 3);
//!     let got = leader.receive(&packet, &mut slot, &mut changed, &mut down).unwrap();
//!     fuse_team_at(&[slot.view()], &mut team, &changed[..got.applied])?;
//!     // ...and its reply back to the robot.
//!     if got.reply {
//!         if let Ok(reply) = wire::decode(&down, &expect) {
//!             robot.receive(&reply, &mut sent).unwrap();
//!         }
//!     }
//! }
//! assert!(robot.is_synced() && robot.in_flight().is_none());
//! assert_eq!(slot.cells(), map.cells());
//! assert_eq!(team.cells(), map.cells());
//! # Ok::<(), cpm::Error>(())
//! ```

use core::fmt;

use heapless::Vec;

use crate::Error;
use crate::exchange::{Change, apply_changes};
use crate::grid::{AsGrid, AsGridMut, GridView, GridViewMut};
use crate::wire::{
    self, Ack, EncodeError, Expect, LEADER_PACKET_LEN, MAX_CELL_LEN, OVERHEAD, Packet, Resync,
    UpdateHeader,
};

/// How far a robot's sequence number jumps when it honours a resync: the
/// hello of `Resync{t}` is numbered `t + JUMP`. Any number above the packets
/// a robot sends between a leader's resync and its arrival works; 1024 is
/// 51 s of packets at one per 50 ms, and leaves 32 resets within the half
/// of the number space that serial arithmetic can order.
pub const JUMP: u16 = 1024;

/// The shortest packet buffer [`RobotLink::poll`] accepts: [`OVERHEAD`] and
/// one cell of the largest size, 22 bytes. Any buffer at least this long
/// carries at least one cell, so every poll that sends makes progress.
pub const MIN_PACKET: usize = OVERHEAD + MAX_CELL_LEN;

/// Whether sequence number `a` is newer than `b` (RFC 1982 serial-number
/// arithmetic on `u16`): `0 < (a − b) mod 2¹⁶ < 2¹⁵`. A distance of exactly
/// 2¹⁵ is neither newer nor older (RFC 1982 leaves it undefined), so a
/// packet that far from the last one is not applied.
///
/// Cost: one subtraction and one compare.
///
/// # Examples
/// ```
/// use cpm::link::is_newer;
/// assert!(is_newer(8, 7));
/// assert!(is_newer(2, 65_530)); // across the wrap
/// assert!(!is_newer(7, 7));
/// assert!(!is_newer(65_530, 2));
/// assert!(!is_newer(0x8000, 0) && !is_newer(0, 0x8000));
/// ```
pub const fn is_newer(a: u16, b: u16) -> bool {
    let d = a.wrapping_sub(b);
    d != 0 && d < 0x8000
}

/// The robot a decoded packet comes from (an update) or is addressed to (an
/// ack or a resync), so that a leader can hand it to that robot's
/// [`LeaderLink`]. O(1).
pub fn robot_of(packet: &Packet<'_>) -> u8 {
    match packet {
        Packet::Update { header, .. } => header.robot,
        Packet::Ack(a) => a.robot,
        Packet::Resync(r) => r.robot,
    }
}

/// Why an endpoint refused a call. Its state, `sent` and slot are
/// unchanged. 12 bytes on 32-bit targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum LinkError {
    /// The map, `sent` or slot does not fit the endpoint: another layout
    /// than each other ([`Error::GeometryMismatch`]) or than the [`Expect`]
    /// the endpoint was made with, or more cells than a `u32` index names
    /// ([`Error::InvalidDimensions`]); or a cell could not be applied.
    Grid(Error),
    /// The packet buffer is shorter than [`MIN_PACKET`].
    BufferTooSmall {
        /// Bytes needed at least.
        need: usize,
    },
    /// The packet is from or for another robot (see [`robot_of`]).
    OtherRobot,
    /// The packet names another map (its fingerprint is not the
    /// endpoint's).
    OtherMap,
    /// An ack or resync given to a leader, or an update given to a robot.
    WrongKind,
    /// An update carries more cells than the leader's `changed` buffer
    /// holds. Nothing was applied and no reply written; the buffer must
    /// hold as many cells as the robots' packets carry.
    TooManyChanges {
        /// Cells in the update.
        got: usize,
        /// Cells the buffer holds.
        capacity: usize,
    },
}

impl fmt::Display for LinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinkError::Grid(e) => write!(f, "the map does not fit the link: {e}"),
            LinkError::BufferTooSmall { need } => {
                write!(f, "the packet buffer is too small: {need} bytes needed")
            }
            LinkError::OtherRobot => f.write_str("the packet is from or for another robot"),
            LinkError::OtherMap => f.write_str("the packet is for another map"),
            LinkError::WrongKind => {
                f.write_str("the packet is of a kind this endpoint does not take")
            }
            LinkError::TooManyChanges { got, capacity } => write!(
                f,
                "the update carries {got} cells but the buffer holds {capacity}"
            ),
        }
    }
}

impl core::error::Error for LinkError {}

impl From<Error> for LinkError {
    fn from(e: Error) -> Self {
        LinkError::Grid(e)
    }
}

/// The robot's timers, in the caller's milliseconds. 8 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timing {
    /// How long an update (or probe, or hello) waits for its answer before
    /// the robot sends again: a little more than the link's round trip.
    pub timeout_ms: u32,
    /// How long a synced robot with nothing to send waits between empty
    /// updates (keep-alives). They are how an idle robot learns that its
    /// leader restarted; a longer interval costs fewer packets and leaves
    /// the new leader's slot empty for longer.
    pub keepalive_ms: u32,
}

/// Where a [`RobotLink`] is in the protocol (see the module docs). 8 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Phase {
    /// No leader known: sending probes until one answers with a resync.
    Unsynced,
    /// `sent` is cleared; sending the hello numbered `sequence` until the
    /// leader acks it.
    Hello {
        /// The hello's sequence number.
        sequence: u16,
    },
    /// Exchanging map updates with the leader that started with `epoch`.
    Synced {
        /// The leader's epoch, from the ack of the hello.
        epoch: u32,
    },
}

/// What [`RobotLink::receive`] did with a packet. 8 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum RobotEvent {
    /// The ack of the update in flight: `cells` cells of `sent` now hold
    /// the values it carried.
    Acked {
        /// Cells moved on in `sent`.
        cells: usize,
    },
    /// The ack of the hello: the robot is synced with the leader of this
    /// epoch.
    Synced {
        /// The leader's epoch.
        epoch: u32,
    },
    /// A resync was honoured: `sent` is all unknown, and every known cell
    /// will be sent again after the hello.
    Reset,
    /// A duplicate or late packet: nothing changed.
    Ignored,
}

/// The robot's endpoint: stop-and-wait with one update of at most `N` cells
/// in flight. The caller owns the map and `sent` (a grid of the same
/// layout, all unknown at the start, written only by this endpoint).
///
/// Size on 32-bit targets: `8·N + 48` bytes.
#[derive(Debug, Clone)]
pub struct RobotLink<const N: usize> {
    expect: Expect,
    timing: Timing,
    phase: Phase,
    /// The next sequence number.
    next: u16,
    /// The first sequence number used since the last reset (or at boot).
    base: u16,
    /// The update in flight, if any: its number.
    flight: Option<u16>,
    /// When the last packet was sent.
    sent_at: Option<u32>,
    /// The cells of the update in flight, as sent.
    changes: Vec<Change, N>,
    robot: u8,
}

impl<const N: usize> RobotLink<N> {
    /// A robot endpoint for robot `robot`'s map described by `expect`
    /// ([`Expect::of`] the map), numbering its packets from
    /// `first_sequence`, in phase [`Phase::Unsynced`]. O(1), nothing sent.
    pub const fn new(robot: u8, expect: Expect, first_sequence: u16, timing: Timing) -> Self {
        RobotLink {
            expect,
            timing,
            phase: Phase::Unsynced,
            next: first_sequence,
            base: first_sequence,
            flight: None,
            sent_at: None,
            changes: Vec::new(),
            robot,
        }
    }

    /// Where the robot is in the protocol. O(1).
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Whether the robot is synced with a leader (it may still have cells
    /// to send). O(1).
    pub fn is_synced(&self) -> bool {
        matches!(self.phase, Phase::Synced { .. })
    }

    /// The sequence number and cells of the update waiting for its ack, if
    /// any (in `Synced` phase; probes and hellos are not listed). O(1).
    pub fn in_flight(&self) -> Option<(u16, &[Change])> {
        match self.phase {
            Phase::Synced { .. } => self.flight.map(|s| (s, self.changes.as_slice())),
            _ => None,
        }
    }

    /// The sequence number the next new packet will carry. O(1).
    pub fn next_sequence(&self) -> u16 {
        self.next
    }

    /// Call often (every few milliseconds, or when a timer fires): writes
    /// the next packet to send into `buf` and returns its length, or `None`
    /// if there is nothing to send yet. `now_ms` is the caller's clock; only
    /// differences are used, so it may wrap.
    ///
    /// Cost: in `Synced` phase, when it sends, one pass over the map
    /// (`W·H` compares) and the encoding of at most `N` cells (as many as
    /// fit `buf`); otherwise O(1).
    ///
    /// # Errors
    /// [`LinkError::BufferTooSmall`] if `buf` is shorter than
    /// [`MIN_PACKET`]; [`LinkError::Grid`] if `map` and `sent` differ in
    /// layout or do not match the [`Expect`] given to [`RobotLink::new`].
    /// Nothing changes on error.
    pub fn poll<M, S>(
        &mut self,
        now_ms: u32,
        map: &M,
        sent: &mut S,
        buf: &mut [u8],
    ) -> Result<Option<usize>, LinkError>
    where
        M: AsGrid + ?Sized,
        S: AsGridMut + ?Sized,
    {
        let map = map.as_grid();
        let mut sent = sent.as_grid_mut();
        self.check(&map, &sent)?;
        if buf.len() < MIN_PACKET {
            return Err(LinkError::BufferTooSmall { need: MIN_PACKET });
        }
        let since = |after: u32| self.sent_at.is_none_or(|t| now_ms.wrapping_sub(t) >= after);
        let timed_out = since(self.timing.timeout_ms);
        let sequence = match self.phase {
            Phase::Unsynced if timed_out => self.take_sequence(),
            Phase::Hello { sequence } if timed_out => sequence,
            Phase::Unsynced | Phase::Hello { .. } => return Ok(None),
            Phase::Synced { .. } => {
                if self.flight.is_some() {
                    if !timed_out {
                        return Ok(None);
                    }
                    // The leader may hold these values or the acknowledged
                    // ones: mark them uncertain, so they are sent again.
                    mark_uncertain(&mut sent, &self.changes);
                    self.flight = None;
                    self.changes.clear();
                }
                pending(&map, &sent.view(), &mut self.changes);
                if self.changes.is_empty() && !since(self.timing.keepalive_ms) {
                    return Ok(None);
                }
                self.take_sequence()
            }
        };
        let header = UpdateHeader {
            robot: self.robot,
            sequence,
            fingerprint: self.expect.fingerprint,
        };
        // Cannot fail: `buf` holds the overhead and one cell of any size,
        // and the cells are increasing probabilities read through a clamp.
        let encoded = match wire::encode_update(&header, &self.changes, buf) {
            Ok(e) => e,
            Err(EncodeError::BufferTooSmall { need }) => {
                return Err(LinkError::BufferTooSmall { need });
            }
            Err(_) => return Err(LinkError::Grid(Error::InvalidProbability)),
        };
        self.changes.truncate(encoded.changes);
        self.flight = Some(sequence);
        self.sent_at = Some(now_ms);
        Ok(Some(encoded.bytes))
    }

    /// Hands the robot a decoded packet from its leader (an ack or a
    /// resync) and says what it did; see the module docs for the rules.
    /// A resync that is honoured clears `sent` (every cell to 0.5).
    ///
    /// Cost: O(1) for an ignored packet; one store per cell for an ack of
    /// an update; `W·H` stores for an honoured resync.
    ///
    /// # Errors
    /// [`LinkError::OtherRobot`], [`LinkError::OtherMap`] for a packet for
    /// another robot or map, [`LinkError::WrongKind`] for an update,
    /// [`LinkError::Grid`] if `sent` does not match the endpoint's
    /// [`Expect`]. Nothing changes on error.
    pub fn receive<S: AsGridMut + ?Sized>(
        &mut self,
        packet: &Packet<'_>,
        sent: &mut S,
    ) -> Result<RobotEvent, LinkError> {
        let mut sent = sent.as_grid_mut();
        let (fingerprint, robot) = match packet {
            Packet::Update { .. } => return Err(LinkError::WrongKind),
            Packet::Ack(Ack {
                fingerprint, robot, ..
            })
            | Packet::Resync(Resync {
                fingerprint, robot, ..
            }) => (*fingerprint, *robot),
        };
        if robot != self.robot {
            return Err(LinkError::OtherRobot);
        }
        if fingerprint != self.expect.fingerprint {
            return Err(LinkError::OtherMap);
        }
        if Expect::of(&sent.view()) != self.expect {
            return Err(LinkError::Grid(Error::GeometryMismatch));
        }
        Ok(match *packet {
            Packet::Resync(r) => self.on_resync(r.sequence, &mut sent),
            Packet::Ack(a) => self.on_ack(a, &mut sent),
            Packet::Update { .. } => RobotEvent::Ignored,
        })
    }

    fn on_resync(&mut self, t: u16, sent: &mut GridViewMut<'_>) -> RobotEvent {
        // `t` must be a number used since the last reset, and close enough
        // that the hello `t + JUMP` has not been used yet.
        let used = self.next.wrapping_sub(self.base);
        let fresh = t.wrapping_sub(self.base) < used && self.next.wrapping_sub(t) <= JUMP;
        if !fresh {
            return RobotEvent::Ignored;
        }
        let hello = t.wrapping_add(JUMP);
        sent.clear();
        self.changes.clear();
        self.flight = None;
        self.sent_at = None;
        // The hello uses its number: `base ≤ hello < next`.
        self.base = hello;
        self.next = hello.wrapping_add(1);
        self.phase = Phase::Hello { sequence: hello };
        RobotEvent::Reset
    }

    fn on_ack(&mut self, ack: Ack, sent: &mut GridViewMut<'_>) -> RobotEvent {
        match self.phase {
            Phase::Hello { sequence } if ack.sequence == sequence => {
                self.next = sequence.wrapping_add(1);
                self.phase = Phase::Synced { epoch: ack.epoch };
                self.flight = None;
                // The next poll may send at once.
                self.sent_at = None;
                RobotEvent::Synced { epoch: ack.epoch }
            }
            // Any epoch: the leader that acks the update in flight is the
            // one that applied it (see the module docs).
            Phase::Synced { .. } if self.flight == Some(ack.sequence) => {
                let cells = sent.cells_mut();
                for c in &self.changes {
                    if let Some(cell) = usize::try_from(c.index).ok().and_then(|i| cells.get_mut(i))
                    {
                        *cell = c.value;
                    }
                }
                let n = self.changes.len();
                self.changes.clear();
                self.flight = None;
                self.phase = Phase::Synced { epoch: ack.epoch };
                RobotEvent::Acked { cells: n }
            }
            _ => RobotEvent::Ignored,
        }
    }

    fn take_sequence(&mut self) -> u16 {
        let s = self.next;
        self.next = s.wrapping_add(1);
        s
    }

    fn check(&self, map: &GridView<'_>, sent: &GridViewMut<'_>) -> Result<(), LinkError> {
        if !sent.same_layout(map) || Expect::of(map) != self.expect {
            return Err(LinkError::Grid(Error::GeometryMismatch));
        }
        if u32::try_from(map.cells().len()).is_err() {
            return Err(LinkError::Grid(Error::InvalidDimensions));
        }
        Ok(())
    }
}

/// The cells where `map` (read through its clamp) differs from the stored
/// value of `sent`, in increasing index order, up to `out`'s capacity.
/// Unlike [`crate::exchange::collect_changes`] it leaves `sent` as it is,
/// and compares `sent` as stored, so an uncertain (NaN) cell is always
/// pending. O(W·H) compares.
fn pending<const N: usize>(map: &GridView<'_>, sent: &GridView<'_>, out: &mut Vec<Change, N>) {
    out.clear();
    let mine = *map.layout();
    for (i, (&now, &was)) in map.cells().iter().zip(sent.cells()).enumerate() {
        let now = mine.read(now);
        // NaN never equals: an uncertain cell is pending.
        if now == was {
            continue;
        }
        // `i < len <= u32::MAX`, checked by the caller.
        let index = u32::try_from(i).unwrap_or(u32::MAX);
        if out.push(Change { index, value: now }).is_err() {
            return;
        }
    }
}

/// Marks the cells of an update that timed out as uncertain in `sent`.
fn mark_uncertain(sent: &mut GridViewMut<'_>, changes: &[Change]) {
    let cells = sent.cells_mut();
    for c in changes {
        if let Some(cell) = usize::try_from(c.index).ok().and_then(|i| cells.get_mut(i)) {
            *cell = f32::NAN;
        }
    }
}

/// Where a [`LeaderLink`] is with its robot (see the module docs). 4 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LeaderState {
    /// Nothing heard from the robot since the leader started.
    Empty,
    /// Asked the robot to resync from its packet `trigger`; waiting for the
    /// hello `trigger + JUMP`.
    Resyncing {
        /// The number the last resync named.
        trigger: u16,
    },
    /// Applying the robot's updates; `last` is the newest one applied.
    Synced {
        /// The newest update applied (or the hello).
        last: u16,
    },
}

/// What [`LeaderLink::receive`] did with an update. 8 bytes on 32-bit
/// targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Received {
    /// Cells written into the slot and into `changed[..applied]`: pass
    /// those to [`crate::exchange::fuse_team_at`]. 0 for a duplicate, an
    /// old update or a resync.
    pub applied: usize,
    /// Whether `reply` holds a 17-byte ack or resync to send to the robot.
    pub reply: bool,
}

/// The leader's endpoint for one robot. The caller owns the robot's slot
/// (a grid of the robot's layout, all unknown when the leader starts) and
/// picks the `epoch` at start (a boot counter or a random number).
///
/// Size: 16 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LeaderLink {
    fingerprint: u32,
    epoch: u32,
    state: LeaderState,
    robot: u8,
}

impl LeaderLink {
    /// The endpoint for robot `robot`, whose map (and so the slot) is
    /// described by `expect`, in state [`LeaderState::Empty`]. O(1).
    pub const fn new(robot: u8, expect: Expect, epoch: u32) -> Self {
        LeaderLink {
            fingerprint: expect.fingerprint,
            epoch,
            state: LeaderState::Empty,
            robot,
        }
    }

    /// Where the leader is with this robot. O(1).
    pub fn state(&self) -> LeaderState {
        self.state
    }

    /// The epoch this endpoint answers with. O(1).
    pub fn epoch(&self) -> u32 {
        self.epoch
    }

    /// Forget the robot (for a robot that restarted with an empty map):
    /// back to [`LeaderState::Empty`], so its next packet is answered with
    /// a resync. The caller must clear the slot too and refresh the team
    /// map (e.g. [`crate::exchange::fuse_team`]). O(1).
    pub fn forget(&mut self) {
        self.state = LeaderState::Empty;
    }

    /// Hands the leader a decoded update from its robot: applies it to
    /// `slot` if the rules of the module docs say so, writes the cells it
    /// applied into `changed`, and writes the reply (ack or resync) into
    /// `reply`.
    ///
    /// Cost: one pass over the update's cells to copy them into `changed`,
    /// [`apply_changes`] (one validating pass and one store per cell) and
    /// an encoded 17-byte reply.
    ///
    /// # Errors
    /// [`LinkError::WrongKind`] for an ack or resync,
    /// [`LinkError::OtherRobot`] / [`LinkError::OtherMap`] for an update of
    /// another robot or map, [`LinkError::TooManyChanges`] if `changed` is
    /// too short, [`LinkError::Grid`] if a cell is not on the slot. Nothing
    /// changes and no reply is written on error.
    pub fn receive<S: AsGridMut + ?Sized>(
        &mut self,
        packet: &Packet<'_>,
        slot: &mut S,
        changed: &mut [Change],
        reply: &mut [u8; LEADER_PACKET_LEN],
    ) -> Result<Received, LinkError> {
        let Packet::Update { header, changes } = packet else {
            return Err(LinkError::WrongKind);
        };
        if header.robot != self.robot {
            return Err(LinkError::OtherRobot);
        }
        if header.fingerprint != self.fingerprint {
            return Err(LinkError::OtherMap);
        }
        if changes.len() > changed.len() {
            return Err(LinkError::TooManyChanges {
                got: changes.len(),
                capacity: changed.len(),
            });
        }
        let s = header.sequence;
        let empty = changes.len() == 0;
        let (next, answer, apply) = match self.state {
            LeaderState::Empty => (
                LeaderState::Resyncing { trigger: s },
                Answer::Resync(s),
                false,
            ),
            LeaderState::Resyncing { trigger } => {
                if empty && s == trigger.wrapping_add(JUMP) {
                    (LeaderState::Synced { last: s }, Answer::Ack, false)
                } else if is_newer(s, trigger) {
                    (
                        LeaderState::Resyncing { trigger: s },
                        Answer::Resync(s),
                        false,
                    )
                } else {
                    (self.state, Answer::Resync(trigger), false)
                }
            }
            LeaderState::Synced { last } => {
                if is_newer(s, last) {
                    (LeaderState::Synced { last: s }, Answer::Ack, true)
                } else if s == last {
                    (self.state, Answer::Ack, false)
                } else {
                    (self.state, Answer::None, false)
                }
            }
        };
        let mut applied = 0;
        if apply {
            for (out, c) in changed.iter_mut().zip(changes.clone()) {
                *out = c;
                applied += 1;
            }
            let cells = changed.get(..applied).unwrap_or(&[]);
            apply_changes(slot, cells)?;
        }
        let written = match answer {
            Answer::None => None,
            Answer::Ack => Some(wire::encode_ack(
                &Ack {
                    robot: self.robot,
                    sequence: s,
                    fingerprint: self.fingerprint,
                    epoch: self.epoch,
                },
                reply,
            )),
            Answer::Resync(t) => Some(wire::encode_resync(
                &Resync {
                    robot: self.robot,
                    sequence: t,
                    fingerprint: self.fingerprint,
                    epoch: self.epoch,
                },
                reply,
            )),
        };
        // `reply` is exactly `LEADER_PACKET_LEN` bytes, so encoding cannot
        // fail; were it to, the slot was changed, so the state moves on and
        // no reply goes out (the robot times out and sends again).
        self.state = next;
        Ok(Received {
            applied,
            reply: matches!(written, Some(Ok(_))),
        })
    }
}

/// The reply a leader decided on.
enum Answer {
    None,
    Ack,
    Resync(u16),
}

// The sizes the documentation quotes for 32-bit targets (Cortex-M), checked
// by the thumb builds.
#[cfg(target_pointer_width = "32")]
const _: () = {
    use core::mem::size_of;
    assert!(size_of::<RobotLink<8>>() == 8 * 8 + 48);
    assert!(size_of::<RobotLink<32>>() == 8 * 32 + 48);
    assert!(size_of::<LeaderLink>() == 16);
    assert!(size_of::<LinkError>() == 12);
    assert!(size_of::<Timing>() == 8 && size_of::<Phase>() == 8);
    assert!(size_of::<Received>() == 8 && size_of::<RobotEvent>() == 8);
    assert!(size_of::<LeaderState>() == 4);
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Geometry, Grid};

    const G: Geometry = crate::geometry!(0.1, 0.0, 0.0);
    type Map = Grid<8, 4>;
    const T: Timing = Timing {
        timeout_ms: 10,
        keepalive_ms: 100,
    };
    const NONE: Change = Change {
        index: 0,
        value: 0.5,
    };

    fn expect() -> Expect {
        Expect::of(&Map::new(G))
    }

    fn decode(bytes: &[u8]) -> Packet<'_> {
        wire::decode(bytes, &expect()).unwrap()
    }

    #[test]
    fn link_serial_numbers_order_across_the_wrap() {
        for (a, b, newer) in [
            (1, 0, true),
            (0, 1, false),
            (0, 0xFFFF, true),
            (0x7FFF, 0, true),
            (0x8000, 0, false),
            (0, 0x8000, false),
            (0x8001, 0, false),
            (5, 5, false),
            (JUMP, 0, true),
        ] {
            assert_eq!(is_newer(a, b), newer, "{a} vs {b}");
        }
    }

    /// One exchange of a robot and a leader over a perfect link.
    fn round(
        robot: &mut RobotLink<4>,
        leader: &mut LeaderLink,
        now: u32,
        map: &Map,
        sent: &mut Map,
        slot: &mut Map,
    ) -> Option<Received> {
        let mut up = [0u8; 64];
        let mut down = [0u8; LEADER_PACKET_LEN];
        let mut changed = [NONE; 16];
        let n = robot.poll(now, map, sent, &mut up).unwrap()?;
        let got = leader
            .receive(&decode(&up[..n]), slot, &mut changed, &mut down)
            .unwrap();
        if got.reply {
            robot.receive(&decode(&down), sent).unwrap();
        }
        Some(got)
    }

    #[test]
    fn link_handshake_then_updates_in_packets_of_n_cells() {
        let mut map = Map::new(G);
        for (k, c) in map.view_mut().cells_mut().iter_mut().enumerate() {
            *c = [0.5, 0.8, 0.1][k % 3];
        }
        let (mut sent, mut slot) = (Map::new(G), Map::new(G));
        let mut robot: RobotLink<4> = RobotLink::new(1, expect(), 65_000, T);
        let mut leader = LeaderLink::new(1, expect(), 77);
        // Probe 65000 → Resync{65000} → hello 65000 + 1024 (wrapped).
        round(&mut robot, &mut leader, 0, &map, &mut sent, &mut slot);
        let hello = 65_000u16.wrapping_add(JUMP);
        assert_eq!(robot.phase(), Phase::Hello { sequence: hello });
        assert_eq!(leader.state(), LeaderState::Resyncing { trigger: 65_000 });
        round(&mut robot, &mut leader, 10, &map, &mut sent, &mut slot);
        assert_eq!(robot.phase(), Phase::Synced { epoch: 77 });
        assert_eq!(leader.state(), LeaderState::Synced { last: hello });
        let mut packets = 0;
        while let Some(got) = round(&mut robot, &mut leader, 10, &map, &mut sent, &mut slot) {
            assert!(got.applied <= 4);
            if got.applied == 0 {
                break;
            }
            packets += 1;
        }
        // 21 known cells, 4 per packet.
        assert_eq!(packets, 6);
        assert_eq!(slot.cells(), map.cells());
        assert_eq!(sent.cells(), map.cells());
        // Idle: nothing until the keep-alive is due.
        let mut buf = [0u8; 64];
        assert_eq!(robot.poll(50, &map, &mut sent, &mut buf), Ok(None));
        assert_eq!(
            robot.poll(110, &map, &mut sent, &mut buf),
            Ok(Some(OVERHEAD))
        );
    }

    #[test]
    fn link_timeout_marks_cells_uncertain_and_resends_them() {
        let mut map = Map::new(G);
        map.view_mut().cells_mut()[5] = 0.9;
        let (mut sent, mut slot) = (Map::new(G), Map::new(G));
        let mut robot: RobotLink<4> = RobotLink::new(1, expect(), 0, T);
        let mut leader = LeaderLink::new(1, expect(), 1);
        round(&mut robot, &mut leader, 0, &map, &mut sent, &mut slot);
        round(&mut robot, &mut leader, 10, &map, &mut sent, &mut slot);
        assert!(robot.is_synced());
        // The update reaches the leader, its ack is lost.
        let mut buf = [0u8; 64];
        let mut down = [0u8; LEADER_PACKET_LEN];
        let mut changed = [NONE; 4];
        let n = robot.poll(20, &map, &mut sent, &mut buf).unwrap().unwrap();
        leader
            .receive(&decode(&buf[..n]), &mut slot, &mut changed, &mut down)
            .unwrap();
        assert_eq!(slot.cells()[5], 0.9);
        // The map goes back to what `sent` holds; without the uncertain
        // mark the cell would never be sent again.
        map.view_mut().cells_mut()[5] = 0.5;
        assert_eq!(robot.poll(25, &map, &mut sent, &mut buf), Ok(None));
        let n = robot.poll(30, &map, &mut sent, &mut buf).unwrap().unwrap();
        assert!(sent.cells()[5].is_nan());
        assert_eq!(robot.in_flight().map(|f| f.1.len()), Some(1));
        let got = leader
            .receive(&decode(&buf[..n]), &mut slot, &mut changed, &mut down)
            .unwrap();
        assert_eq!(got.applied, 1);
        robot.receive(&decode(&down), &mut sent).unwrap();
        assert_eq!(slot.cells(), map.cells());
        assert_eq!(sent.cells(), map.cells());
    }

    #[test]
    fn link_errors_change_nothing() {
        let map = Map::new(G);
        let mut sent = Map::new(G);
        let mut other: Grid<4, 8> = Grid::new(G);
        let mut robot: RobotLink<4> = RobotLink::new(1, expect(), 0, T);
        let before = robot.clone();
        let mut small = [0u8; MIN_PACKET - 1];
        assert_eq!(
            robot.poll(0, &map, &mut sent, &mut small),
            Err(LinkError::BufferTooSmall { need: MIN_PACKET })
        );
        let mut buf = [0u8; 64];
        assert_eq!(
            robot.poll(0, &map, &mut other, &mut buf),
            Err(LinkError::Grid(Error::GeometryMismatch))
        );
        assert_eq!(robot.next_sequence(), before.next_sequence());
        assert_eq!(robot.phase(), Phase::Unsynced);

        // A leader given a packet of another robot, or an ack.
        let mut leader = LeaderLink::new(2, expect(), 1);
        let n = robot.poll(0, &map, &mut sent, &mut buf).unwrap().unwrap();
        let mut slot = Map::new(G);
        let mut down = [0u8; LEADER_PACKET_LEN];
        assert_eq!(
            leader.receive(&decode(&buf[..n]), &mut slot, &mut [], &mut down),
            Err(LinkError::OtherRobot)
        );
        let ack = Ack {
            robot: 2,
            sequence: 0,
            fingerprint: expect().fingerprint,
            epoch: 1,
        };
        assert_eq!(
            leader.receive(&Packet::Ack(ack), &mut slot, &mut [], &mut down),
            Err(LinkError::WrongKind)
        );
        assert_eq!(leader.state(), LeaderState::Empty);
        assert_eq!(down, [0; LEADER_PACKET_LEN]);
    }
}
