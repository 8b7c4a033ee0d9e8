//! A checked, versioned byte format for map updates between team members.
//!
//! [`crate::exchange`] produces [`Change`]s (a cell index and the cell's
//! current probability); this module turns them into radio packets and back,
//! without allocation and without a path that can panic. A robot sends
//! [`Packet::Update`]s to its leader; the leader answers with
//! [`Packet::Ack`]s and, when it needs a robot's whole map, a
//! [`Packet::Resync`]. [`crate::link`] runs the protocol that survives a
//! lossy link and a leader restart over these packets.
//!
//! **Checked.** Every packet ends with a CRC-32 of all the bytes before it
//! and names the map it belongs to by a [`fingerprint`] of its geometry.
//! [`decode`] validates the whole packet — checksum, then header, then every
//! cell — before it returns, so a corrupt, truncated or foreign packet is a
//! [`DecodeError`] and the caller changes nothing.
//!
//! **Exact.** A value travels as the four bytes of its `f32`: the leader's
//! copy of a robot's map equals the robot's map bit for bit.
//!
//! # Layout (format version 1)
//!
//! All multi-byte integers and floats are little-endian; `n` is the length
//! of the packet, which the link delivers (a datagram: UDP, LoRa with an
//! explicit header, nRF24 with dynamic payloads). Over a byte stream or a
//! fixed-size payload, frame packets first (a length byte, COBS).
//!
//! | Offset | Size | Field | Meaning | Endianness |
//! |---|---|---|---|---|
//! | 0 | 1 | `version` | Format version, `1` | — |
//! | 1 | 1 | `kind` | `1` update, `2` ack, `3` resync | — |
//! | 2 | 1 | `robot` | The robot that sends the update, or that the ack or resync is for | — |
//! | 3 | 2 | `sequence` | Update: the robot's packet number. Ack: the number of the update it acknowledges. Resync: the robot's update it answers, whose number plus 1024 the robot's hello must carry (see the protocol) | little |
//! | 5 | 4 | `fingerprint` | [`fingerprint`] of the map's width, height and geometry | little |
//! | 9 | 4 | `epoch` | Ack and resync only: the number the leader picked when it started | little |
//! | 9 | n - 13 | `cells` | Update only: the changed cells, in increasing index order, see below | — |
//! | n - 4 | 4 | `crc` | CRC-32 (IEEE) of bytes `0 .. n - 4` | little |
//!
//! An ack or a resync is exactly 17 bytes; an update is 13 bytes plus its
//! cells (none is valid: a keep-alive). Each cell is
//!
//! | Size | Field | Meaning |
//! |---|---|---|
//! | 1-5 | `step` | LEB128 varint: the first cell's index, then each index minus the previous one (≥ 1) |
//! | 4 | `value` | The cell's probability, an `f32` in `(0, 1)`, little-endian |
//!
//! The varint holds 7 bits per byte, least significant group first, with the
//! top bit set on every byte but the last; it is the shortest encoding of a
//! `u32` (no trailing `0x00` group, at most 5 bytes, the fifth `≤ 0x0F`).
//! The checksum is the CRC-32 of zlib and Ethernet ([`crc32`]). The frame
//! "last 4 bytes are the CRC-32 of the rest" holds for every format version,
//! so [`decode`] checks it first and the version next.
//!
//! The same layout, with C code for the CRC and the checks a receiver makes,
//! is in `docs/WIRE.md` in the repository.
//!
//! **Worked example.** Robot 2's update number 7 on a 64 × 64 map of 0.1 m
//! cells at the origin (fingerprint `0xCC166382`), carrying index 130 = 0.7,
//! 131 = 0.3 and 195 = 0.9, is these 29 bytes:
//!
//! ```
//! # use cpm::{exchange::Change, wire::{self, Expect, UpdateHeader}, Geometry};
//! # let expect = Expect::new(64, 64, &Geometry::new(0.1, 0.0, 0.0)?);
//! # let header = UpdateHeader { robot: 2, sequence: 7, fingerprint: expect.fingerprint };
//! # let cells = [
//! #     Change { index: 130, value: 0.7 },
//! #     Change { index: 131, value: 0.3 },
//! #     Change { index: 195, value: 0.9 },
//! # ];
//! # let mut buf = [0u8; 32];
//! # let n = wire::encode_update(&header, &cells, &mut buf).unwrap().bytes;
//! let packet = [
//!     0x01, 0x01, 0x02, 0x07, 0x00, 0x82, 0x63, 0x16, 0xcc, // version, kind, robot, sequence, fingerprint
//!     0x82, 0x01, 0x33, 0x33, 0x33, 0x3f, // step 130, 0.7
//!     0x01, 0x9a, 0x99, 0x99, 0x3e, // step 1, 0.3
//!     0x40, 0x66, 0x66, 0x66, 0x3f, // step 64, 0.9
//!     0x5b, 0x4d, 0xf2, 0xe2, // CRC-32 of the 25 bytes before
//! ];
//! assert_eq!(buf[..n], packet);
//! # Ok::<(), cpm::Error>(())
//! ```
//!
//! **Cost on the radio.** A cell costs 5 bytes when its index is fewer than
//! 128 cells after the previous one (cells along a row of a sonar cone, and
//! the jump to the next row on maps up to 128 cells wide), 6 bytes up to
//! 16 383 cells ahead, and at most 9 bytes. The first cell of a packet
//! carries its absolute index: 6 bytes on maps up to 16 384 cells (128 ×
//! 128), 7 bytes up to 2 097 152 cells. An update packet has 13 bytes of
//! overhead, so a 32-byte radio packet carries 3 cells of a typical update
//! (at least 2 in the worst case), and a `k`-byte one at least
//! `⌊(k − 13) / 9⌋`. A raw [`Change`] is 8 bytes.
//!
//! **Cost in work.** Encoding and decoding are O(packet bytes): one pass to
//! write or validate, plus the CRC (two 16-entry table look-ups per byte,
//! 64 bytes of flash). The [`ChangeIter`] of a decoded update walks the
//! validated bytes a second time. Nothing is allocated; the stack use is a
//! few words.
//!
//! # Example
//!
//! ```
//! use cpm::exchange::Change;
//! use cpm::wire::{self, Expect, Packet, UpdateHeader};
//! use cpm::Geometry;
//!
//! let g = Geometry::new(0.1, 0.0, 0.0)?;
//! let expect = Expect::new(64, 64, &g);
//! let changes = [
//!     Change { index: 130, value: 0.7 },
//!     Change { index: 131, value: 0.3 },
//!     Change { index: 195, value: 0.9 },
//!     Change { index: 4000, value: 0.2 },
//! ];
//! let header = UpdateHeader { robot: 2, sequence: 7, fingerprint: expect.fingerprint };
//!
//! // Robot: fill 32-byte radio packets until every change is out.
//! let mut received = heapless::Vec::<Change, 4>::new();
//! let mut rest = &changes[..];
//! while !rest.is_empty() {
//!     let mut buf = [0u8; 32];
//!     let sent = wire::encode_update(&header, rest, &mut buf).unwrap();
//!     rest = &rest[sent.changes..];
//!
//!     // Leader: nothing is used until the whole packet is checked.
//!     match wire::decode(&buf[..sent.bytes], &expect) {
//!         Ok(Packet::Update { header, changes }) => {
//!             assert_eq!(header.robot, 2);
//!             received.extend(changes);
//!         }
//!         _ => unreachable!(),
//!     }
//! }
//! assert_eq!(received, changes);
//! # Ok::<(), cpm::Error>(())
//! ```

use core::fmt;

use crate::Geometry;
use crate::grid::AsGrid;

pub use crate::exchange::Change;

/// The format version this module writes and reads.
pub const VERSION: u8 = 1;

/// Bytes before the body of every packet: version, kind, robot, sequence
/// and fingerprint.
pub const HEADER_LEN: usize = 9;

/// Bytes of the CRC-32 that ends every packet.
pub const CRC_LEN: usize = 4;

/// Bytes of every packet that are not cells: [`HEADER_LEN`] +
/// [`CRC_LEN`] = 13. Also the length of an update without cells, and the
/// shortest packet [`decode`] accepts.
pub const OVERHEAD: usize = HEADER_LEN + CRC_LEN;

/// Length of an ack or a resync packet, 17 bytes (the overhead and a 4-byte
/// epoch).
pub const LEADER_PACKET_LEN: usize = OVERHEAD + 4;

/// Most bytes one cell takes in an update, 9 (a 5-byte varint and the
/// 4-byte value).
pub const MAX_CELL_LEN: usize = 9;

/// Fewest bytes one cell takes in an update, 5.
pub const MIN_CELL_LEN: usize = 5;

/// Kind byte of an update.
const KIND_UPDATE: u8 = 1;
/// Kind byte of an ack.
const KIND_ACK: u8 = 2;
/// Kind byte of a resync request.
const KIND_RESYNC: u8 = 3;

/// Offsets of the header fields.
const AT_SEQUENCE: usize = 3;
const AT_FINGERPRINT: usize = 5;

/// The CRC-32 (IEEE 802.3, as in zlib, PNG and Ethernet) of `bytes`:
/// reflected polynomial `0xEDB88320`, initial value and final xor
/// `0xFFFFFFFF`.
///
/// Cost: two look-ups in a 16-entry table (64 bytes of flash) per byte.
///
/// # Examples
/// ```
/// assert_eq!(cpm::wire::crc32(b"123456789"), 0xCBF4_3926);
/// assert_eq!(cpm::wire::crc32(b""), 0);
/// ```
pub fn crc32(bytes: &[u8]) -> u32 {
    !bytes.iter().fold(!0, |crc, &b| crc32_byte(crc, b))
}

/// The CRC remainder of each nibble, `0..16`, for the reflected polynomial.
const CRC_NIBBLES: [u32; 16] = {
    let mut table = [0u32; 16];
    let mut n = 0;
    while n < 16 {
        let mut crc = n;
        let mut bit = 0;
        while bit < 4 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
            bit += 1;
        }
        table[n as usize] = crc;
        n += 1;
    }
    table
};

/// One byte into a running (not yet inverted) CRC, low nibble first.
fn crc32_byte(crc: u32, byte: u8) -> u32 {
    let crc = crc32_nibble(crc, byte & 0x0F);
    crc32_nibble(crc, byte >> 4)
}

fn crc32_nibble(crc: u32, nibble: u8) -> u32 {
    let low = crc.to_le_bytes()[0] & 0x0F;
    let entry = CRC_NIBBLES
        .get(usize::from(low ^ nibble))
        .copied()
        .unwrap_or(0);
    (crc >> 4) ^ entry
}

/// The fingerprint of a map's shape: the [`crc32`] of 20 bytes, `width`,
/// `height` (each a `u32`, saturated at `u32::MAX`; every grid fits, see
/// [`crate::MAX_DIMENSION`]), then the `f32` bits of the cell size,
/// `origin_x` and `origin_y`, all little-endian. Two maps with the same
/// fingerprint are, but for a one-in-4-billion collision, the same cells
/// in the same place, so their cell indices mean the same thing.
///
/// Cost: a CRC over 20 bytes.
///
/// # Examples
/// ```
/// use cpm::{wire, Geometry};
/// let g = Geometry::new(0.1, 0.0, 0.0)?;
/// let moved = Geometry::new(0.1, 0.1, 0.0)?;
/// assert_ne!(wire::fingerprint(64, 64, &g), wire::fingerprint(64, 64, &moved));
/// assert_ne!(wire::fingerprint(64, 64, &g), wire::fingerprint(32, 128, &g));
/// # Ok::<(), cpm::Error>(())
/// ```
pub fn fingerprint(width: usize, height: usize, geometry: &Geometry) -> u32 {
    let w = u32::try_from(width).unwrap_or(u32::MAX);
    let h = u32::try_from(height).unwrap_or(u32::MAX);
    let words = [
        w,
        h,
        geometry.cell_size().to_bits(),
        geometry.origin_x().to_bits(),
        geometry.origin_y().to_bits(),
    ];
    let crc = words
        .iter()
        .flat_map(|word| word.to_le_bytes())
        .fold(!0, crc32_byte);
    !crc
}

/// What [`decode`] checks a packet against: the map it must belong to. 8 bytes
/// on 32-bit targets, 16 on 64-bit ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Expect {
    /// The [`fingerprint`] of the receiver's map.
    pub fingerprint: u32,
    /// Its number of cells, width × height: every index must be below it.
    pub cells: usize,
}

impl Expect {
    /// The expectation for a `width × height` map with `geometry`. The
    /// number of cells saturates at `usize::MAX`.
    ///
    /// Cost: a CRC over 20 bytes.
    pub fn new(width: usize, height: usize, geometry: &Geometry) -> Self {
        Expect {
            fingerprint: fingerprint(width, height, geometry),
            cells: width.saturating_mul(height),
        }
    }

    /// The expectation for `map` (a grid or a view).
    ///
    /// Cost: a CRC over 20 bytes.
    ///
    /// # Examples
    /// ```
    /// use cpm::{wire::Expect, Geometry, Grid};
    /// let g = Geometry::new(0.1, 0.0, 0.0)?;
    /// let map: Grid<16, 8> = Grid::new(g);
    /// assert_eq!(Expect::of(&map), Expect::new(16, 8, &g));
    /// assert_eq!(Expect::of(&map).cells, 128);
    /// # Ok::<(), cpm::Error>(())
    /// ```
    pub fn of<M: AsGrid + ?Sized>(map: &M) -> Self {
        let view = map.as_grid();
        Self::new(view.width(), view.height(), &view.geometry())
    }
}

/// The header of an update (robot → leader). 8 bytes in memory, 9 on the
/// wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UpdateHeader {
    /// The sending robot.
    pub robot: u8,
    /// The robot's packet number, so the leader can acknowledge it and spot
    /// a packet it has already seen; it wraps around after 65 535.
    pub sequence: u16,
    /// The [`fingerprint`] of the robot's map.
    pub fingerprint: u32,
}

/// An acknowledgement (leader → robot). 12 bytes in memory, 17 on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ack {
    /// The robot whose update is acknowledged.
    pub robot: u8,
    /// The sequence number of that update.
    pub sequence: u16,
    /// The [`fingerprint`] of the map (the leader's slot for this robot).
    pub fingerprint: u32,
    /// A number the leader picked when it started. A restarted leader
    /// (empty slots, a new epoch) answers a robot with a [`Resync`] before
    /// it acks anything; [`crate::link`] shows why a robot should not take
    /// an unknown epoch in an ack as a restart.
    pub epoch: u32,
}

/// A request for a robot's whole map (leader → robot). 12 bytes in memory,
/// 17 on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resync {
    /// The robot asked to resend.
    pub robot: u8,
    /// The number of the robot's update that this resync answers; the
    /// robot's hello must be numbered `sequence + 1024`
    /// ([`crate::link::JUMP`]), which tells the leader that the robot has
    /// cleared what it knew was acknowledged.
    pub sequence: u16,
    /// The [`fingerprint`] of the map the leader wants.
    pub fingerprint: u32,
    /// The leader's epoch, as in [`Ack::epoch`].
    pub epoch: u32,
}

/// What [`encode_update`] wrote. 8 bytes on 32-bit targets, 16 on 64-bit
/// ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Encoded {
    /// Length of the packet: send `&buf[..bytes]`.
    pub bytes: usize,
    /// How many of the changes it carries: pass `&changes[changes..]` to the
    /// next packet.
    pub changes: usize,
}

/// Why a packet could not be written. `buf` holds nothing to send. 8 bytes
/// on 32-bit targets, 16 on 64-bit ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum EncodeError {
    /// The buffer is shorter than the header and checksum, or than the
    /// header, checksum and the first change (a packet that carries nothing
    /// while changes are pending would never make progress).
    BufferTooSmall {
        /// Bytes the packet needs at least.
        need: usize,
    },
    /// Change number `at` does not have a larger index than the one before
    /// it (the changes must be in strictly increasing index order, as
    /// [`crate::exchange`] emits them).
    NotIncreasing {
        /// Position of the offending change in the slice.
        at: usize,
    },
    /// Change number `at` has a value outside `(0, 1)`, or NaN: not a
    /// probability a map holds.
    ValueOutOfRange {
        /// Position of the offending change in the slice.
        at: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::BufferTooSmall { need } => {
                write!(f, "the packet buffer is too small: {need} bytes needed")
            }
            EncodeError::NotIncreasing { at } => {
                write!(
                    f,
                    "change {at} does not have a larger index than the one before"
                )
            }
            EncodeError::ValueOutOfRange { at } => {
                write!(f, "change {at} has a value outside (0, 1)")
            }
        }
    }
}

impl core::error::Error for EncodeError {}

/// Why bytes are not a valid packet for this map. One variant per way the
/// bytes can be wrong, listed in the order [`decode`] checks them (the
/// checks of one cell come in no set order). 2 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum DecodeError {
    /// Fewer than [`OVERHEAD`] (13) bytes: not even a header and a checksum.
    TooShort,
    /// The last four bytes are not the CRC-32 of the others: the packet was
    /// damaged (or cut, or padded) on the way.
    ChecksumMismatch,
    /// A format version this code does not read (the byte is given).
    UnknownVersion(u8),
    /// A packet kind this version does not define (the byte is given).
    UnknownKind(u8),
    /// The fingerprint names another map (other size, cell size or origin):
    /// its indices would mean other cells.
    FingerprintMismatch,
    /// The body ends inside a field: an ack or resync shorter than 17
    /// bytes, or a cell whose varint or value runs into the checksum.
    Truncated,
    /// An ack or resync longer than 17 bytes.
    TrailingBytes,
    /// A cell's varint is not the shortest encoding of a `u32`: more than 5
    /// bytes, bits above 32, or a trailing zero group.
    MalformedVarint,
    /// A cell index is not below [`Expect::cells`] (or does not fit a
    /// `u32`).
    IndexOffMap,
    /// A cell's step is 0: its index is not larger than the previous one.
    NotIncreasing,
    /// A cell's value is not in `(0, 1)`, or is NaN.
    ValueOutOfRange,
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::TooShort => f.write_str("the packet is shorter than a header"),
            DecodeError::ChecksumMismatch => f.write_str("the packet's checksum does not match"),
            DecodeError::UnknownVersion(v) => write!(f, "unknown packet format version {v}"),
            DecodeError::UnknownKind(k) => write!(f, "unknown packet kind {k}"),
            DecodeError::FingerprintMismatch => {
                f.write_str("the packet is for a map of another shape or place")
            }
            DecodeError::Truncated => f.write_str("the packet ends inside a field"),
            DecodeError::TrailingBytes => f.write_str("the packet has bytes after its last field"),
            DecodeError::MalformedVarint => f.write_str("a cell index is not a canonical varint"),
            DecodeError::IndexOffMap => f.write_str("a cell index is outside the map"),
            DecodeError::NotIncreasing => {
                f.write_str("a cell index is not larger than the one before")
            }
            DecodeError::ValueOutOfRange => f.write_str("a cell value is outside (0, 1)"),
        }
    }
}

impl core::error::Error for DecodeError {}

/// A validated packet, borrowing the bytes it was decoded from. 28 bytes on
/// 32-bit targets, 40 on 64-bit ones.
#[derive(Debug, Clone, PartialEq)]
pub enum Packet<'a> {
    /// Robot → leader: changed cells of the robot's map.
    Update {
        /// Who sent it, its number, its map.
        header: UpdateHeader,
        /// The cells, in increasing index order; already validated.
        changes: ChangeIter<'a>,
    },
    /// Leader → robot: an update arrived.
    Ack(Ack),
    /// Leader → robot: send your whole map.
    Resync(Resync),
}

/// The cells of a validated update, as [`Change`]s in increasing index
/// order. Walks the packet's bytes without allocating; it cannot fail, and
/// its length is known ([`ExactSizeIterator`]). 20 bytes on 32-bit
/// targets, 32 on 64-bit ones.
///
/// Cost: one varint and one 4-byte read per change.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChangeIter<'a> {
    /// Cell bytes not yet read.
    bytes: &'a [u8],
    /// Index of the last change returned, if any.
    previous: Option<u32>,
    /// Changes not yet returned.
    remaining: usize,
}

impl Iterator for ChangeIter<'_> {
    type Item = Change;

    fn next(&mut self) -> Option<Change> {
        if self.remaining == 0 {
            return None;
        }
        // The bytes were validated by `decode`, so this cannot fail; if it
        // did, the iterator would end early rather than panic.
        match read_cell(self.bytes, self.previous) {
            Ok((change, used)) => {
                self.bytes = self.bytes.get(used..).unwrap_or(&[]);
                self.previous = Some(change.index);
                self.remaining -= 1;
                Some(change)
            }
            Err(_) => {
                self.remaining = 0;
                None
            }
        }
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.remaining, Some(self.remaining))
    }
}

impl ExactSizeIterator for ChangeIter<'_> {}

impl core::iter::FusedIterator for ChangeIter<'_> {}

/// Writes an update from `header` and as many of `changes` as fit into
/// `buf` (any length). Send `&buf[..bytes]` and pass `&changes[changes..]`
/// to the next call; every call carries at least one change while any
/// are left, so the loop ends. With no changes the packet is a 13-byte
/// keep-alive.
///
/// `changes` must be in strictly increasing index order with values in
/// `(0, 1)`; each change is checked as it is written, and the first change
/// left for the next packet is checked against the last one written, so a
/// sequence split over packets is checked whole.
///
/// Cost: O(bytes written), 5 to 9 bytes per change (see the module docs),
/// plus the CRC.
///
/// # Errors
/// [`EncodeError::BufferTooSmall`] if `buf` cannot hold the 13-byte overhead
/// and, if there are changes, the first one;
/// [`EncodeError::NotIncreasing`], [`EncodeError::ValueOutOfRange`] for a
/// change that breaks the contract above. On error `buf` holds nothing to
/// send.
pub fn encode_update(
    header: &UpdateHeader,
    changes: &[Change],
    buf: &mut [u8],
) -> Result<Encoded, EncodeError> {
    let room = buf
        .len()
        .checked_sub(CRC_LEN)
        .filter(|&room| room >= HEADER_LEN)
        .ok_or(EncodeError::BufferTooSmall { need: OVERHEAD })?;
    let mut w = Writer { buf, at: 0 };
    w.header(
        KIND_UPDATE,
        header.robot,
        header.sequence,
        header.fingerprint,
    );

    let mut previous: Option<u32> = None;
    let mut written = 0;
    for (at, change) in changes.iter().enumerate() {
        let step = match previous {
            None => change.index,
            Some(p) => change
                .index
                .checked_sub(p)
                .filter(|&s| s > 0)
                .ok_or(EncodeError::NotIncreasing { at })?,
        };
        let len = varint_len(step) + 4;
        if w.at.saturating_add(len) > room {
            if written == 0 {
                return Err(EncodeError::BufferTooSmall {
                    need: OVERHEAD + len,
                });
            }
            break;
        }
        if !is_probability(change.value) {
            return Err(EncodeError::ValueOutOfRange { at });
        }
        w.varint(step);
        w.put(&change.value.to_le_bytes());
        previous = Some(change.index);
        written += 1;
    }
    let bytes = w.finish();
    Ok(Encoded {
        bytes,
        changes: written,
    })
}

/// Writes `ack` into `buf` and returns the packet's length, always
/// [`LEADER_PACKET_LEN`] (17 bytes).
///
/// Cost: 17 bytes written and their CRC.
///
/// # Errors
/// [`EncodeError::BufferTooSmall`] if `buf` is shorter than 17 bytes.
pub fn encode_ack(ack: &Ack, buf: &mut [u8]) -> Result<usize, EncodeError> {
    encode_leader(
        KIND_ACK,
        ack.robot,
        ack.sequence,
        ack.fingerprint,
        ack.epoch,
        buf,
    )
}

/// Writes `resync` into `buf` and returns the packet's length, always
/// [`LEADER_PACKET_LEN`] (17 bytes).
///
/// Cost: 17 bytes written and their CRC.
///
/// # Errors
/// [`EncodeError::BufferTooSmall`] if `buf` is shorter than 17 bytes.
pub fn encode_resync(resync: &Resync, buf: &mut [u8]) -> Result<usize, EncodeError> {
    encode_leader(
        KIND_RESYNC,
        resync.robot,
        resync.sequence,
        resync.fingerprint,
        resync.epoch,
        buf,
    )
}

fn encode_leader(
    kind: u8,
    robot: u8,
    sequence: u16,
    fingerprint: u32,
    epoch: u32,
    buf: &mut [u8],
) -> Result<usize, EncodeError> {
    let buf = buf
        .get_mut(..LEADER_PACKET_LEN)
        .ok_or(EncodeError::BufferTooSmall {
            need: LEADER_PACKET_LEN,
        })?;
    let mut w = Writer { buf, at: 0 };
    w.header(kind, robot, sequence, fingerprint);
    w.put(&epoch.to_le_bytes());
    Ok(w.finish())
}

/// Validates `bytes` as one whole packet for the map `expect` describes and
/// returns it. Checks, in order: the length (at least 13 bytes), the CRC,
/// the version, the kind, the fingerprint, then the body — for an update,
/// every cell (canonical varint, index increasing and on the map, value in
/// `(0, 1)`). Nothing is returned until everything is checked, so on error
/// the caller has nothing to undo. The robot id is not checked: a leader
/// takes updates from every robot, a robot drops acks for another.
///
/// Cost: the CRC of the packet and one pass over its cells; nothing is
/// copied.
///
/// # Errors
/// The first [`DecodeError`] found, in the order above.
///
/// # Examples
/// ```
/// use cpm::wire::{self, Ack, DecodeError, Expect, Packet};
/// let expect = Expect { fingerprint: 0x1234_5678, cells: 4096 };
/// let ack = Ack { robot: 3, sequence: 41, fingerprint: expect.fingerprint, epoch: 9 };
/// let mut buf = [0u8; 17];
/// let n = wire::encode_ack(&ack, &mut buf).unwrap();
/// assert_eq!(wire::decode(&buf[..n], &expect), Ok(Packet::Ack(ack)));
///
/// buf[12] ^= 0x01; // one bit flipped on the way
/// assert_eq!(wire::decode(&buf[..n], &expect), Err(DecodeError::ChecksumMismatch));
/// ```
pub fn decode<'a>(bytes: &'a [u8], expect: &Expect) -> Result<Packet<'a>, DecodeError> {
    let split = bytes
        .len()
        .checked_sub(CRC_LEN)
        .filter(|&split| split >= HEADER_LEN)
        .ok_or(DecodeError::TooShort)?;
    let (body, crc) = bytes.split_at_checked(split).ok_or(DecodeError::TooShort)?;
    if read_u32(crc, 0) != Some(crc32(body)) {
        return Err(DecodeError::ChecksumMismatch);
    }
    let byte = |at: usize| body.get(at).copied().ok_or(DecodeError::TooShort);
    let version = byte(0)?;
    if version != VERSION {
        return Err(DecodeError::UnknownVersion(version));
    }
    let kind = byte(1)?;
    if !matches!(kind, KIND_UPDATE | KIND_ACK | KIND_RESYNC) {
        return Err(DecodeError::UnknownKind(kind));
    }
    let robot = byte(2)?;
    let sequence = read_u16(body, AT_SEQUENCE).ok_or(DecodeError::TooShort)?;
    let fingerprint = read_u32(body, AT_FINGERPRINT).ok_or(DecodeError::TooShort)?;
    if fingerprint != expect.fingerprint {
        return Err(DecodeError::FingerprintMismatch);
    }
    let rest = body.get(HEADER_LEN..).ok_or(DecodeError::TooShort)?;

    if kind == KIND_UPDATE {
        let remaining = validate_cells(rest, expect.cells)?;
        return Ok(Packet::Update {
            header: UpdateHeader {
                robot,
                sequence,
                fingerprint,
            },
            changes: ChangeIter {
                bytes: rest,
                previous: None,
                remaining,
            },
        });
    }
    let epoch = match rest.len() {
        0..4 => return Err(DecodeError::Truncated),
        4 => read_u32(rest, 0).ok_or(DecodeError::Truncated)?,
        _ => return Err(DecodeError::TrailingBytes),
    };
    Ok(if kind == KIND_ACK {
        Packet::Ack(Ack {
            robot,
            sequence,
            fingerprint,
            epoch,
        })
    } else {
        Packet::Resync(Resync {
            robot,
            sequence,
            fingerprint,
            epoch,
        })
    })
}

/// Checks every cell of an update body; returns how many there are.
fn validate_cells(mut bytes: &[u8], cells: usize) -> Result<usize, DecodeError> {
    let mut previous = None;
    let mut count = 0usize;
    while !bytes.is_empty() {
        let (change, used) = read_cell(bytes, previous)?;
        if usize::try_from(change.index).map_or(true, |i| i >= cells) {
            return Err(DecodeError::IndexOffMap);
        }
        bytes = bytes.get(used..).ok_or(DecodeError::Truncated)?;
        previous = Some(change.index);
        count = count.saturating_add(1);
    }
    Ok(count)
}

/// Reads one cell (step and value) from the front of `bytes`; returns it and
/// the bytes it took. Checks everything but the map's size.
fn read_cell(bytes: &[u8], previous: Option<u32>) -> Result<(Change, usize), DecodeError> {
    let (step, len) = read_varint(bytes)?;
    let index = match previous {
        None => step,
        Some(_) if step == 0 => return Err(DecodeError::NotIncreasing),
        Some(p) => p.checked_add(step).ok_or(DecodeError::IndexOffMap)?,
    };
    let value = read_u32(bytes, len)
        .map(f32::from_bits)
        .ok_or(DecodeError::Truncated)?;
    if !is_probability(value) {
        return Err(DecodeError::ValueOutOfRange);
    }
    Ok((Change { index, value }, len + 4))
}

/// A LEB128 varint of a `u32` in its shortest form; returns it and its
/// length.
fn read_varint(bytes: &[u8]) -> Result<(u32, usize), DecodeError> {
    let mut value = 0u32;
    for (i, shift) in [0u32, 7, 14, 21, 28].into_iter().enumerate() {
        let b = *bytes.get(i).ok_or(DecodeError::Truncated)?;
        if shift == 28 && b > 0x0F {
            // A continuation bit or bits above 32.
            return Err(DecodeError::MalformedVarint);
        }
        value |= u32::from(b & 0x7F) << shift;
        if b & 0x80 == 0 {
            if i > 0 && b == 0 {
                return Err(DecodeError::MalformedVarint);
            }
            return Ok((value, i + 1));
        }
    }
    Err(DecodeError::MalformedVarint)
}

/// Bytes of the LEB128 varint of `v`, 1 to 5.
fn varint_len(v: u32) -> usize {
    match v {
        0..0x80 => 1,
        0x80..0x4000 => 2,
        0x4000..0x20_0000 => 3,
        0x20_0000..0x1000_0000 => 4,
        _ => 5,
    }
}

/// `0 < v < 1`; false for NaN.
fn is_probability(v: f32) -> bool {
    v > 0.0 && v < 1.0
}

fn read_u16(bytes: &[u8], at: usize) -> Option<u16> {
    let b = bytes.get(at..at.checked_add(2)?)?;
    Some(u16::from_le_bytes(b.try_into().ok()?))
}

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes(b.try_into().ok()?))
}

/// Writes into a buffer whose room the caller checked first; a write past
/// the end is dropped rather than panicking.
struct Writer<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) {
        let end = self.at.saturating_add(bytes.len());
        if let Some(dst) = self.buf.get_mut(self.at..end) {
            // A zip, not `copy_from_slice`: the lengths are equal, but the
            // compiler cannot see it and would keep a panic path.
            for (d, &s) in dst.iter_mut().zip(bytes) {
                *d = s;
            }
            self.at = end;
        }
    }

    fn header(&mut self, kind: u8, robot: u8, sequence: u16, fingerprint: u32) {
        self.put(&[VERSION, kind, robot]);
        self.put(&sequence.to_le_bytes());
        self.put(&fingerprint.to_le_bytes());
    }

    fn varint(&mut self, mut v: u32) {
        loop {
            let low = v.to_le_bytes()[0] & 0x7F;
            v >>= 7;
            if v == 0 {
                self.put(&[low]);
                return;
            }
            self.put(&[low | 0x80]);
        }
    }

    /// Appends the CRC of everything written and returns the length.
    fn finish(mut self) -> usize {
        let crc = crc32(self.buf.get(..self.at).unwrap_or(&[]));
        self.put(&crc.to_le_bytes());
        self.at
    }
}

// The sizes the documentation quotes for 32-bit targets (Cortex-M), checked
// by the thumb builds; the 64-bit ones by the unit tests.
#[cfg(target_pointer_width = "32")]
const _: () = {
    use core::mem::size_of;
    assert!(size_of::<Expect>() == 8);
    assert!(size_of::<UpdateHeader>() == 8);
    assert!(size_of::<Ack>() == 12 && size_of::<Resync>() == 12);
    assert!(size_of::<Encoded>() == 8 && size_of::<EncodeError>() == 8);
    assert!(size_of::<DecodeError>() == 2);
    assert!(size_of::<ChangeIter<'static>>() == 20);
    assert!(size_of::<Packet<'static>>() == 28);
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_crc32_check_values() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        assert_eq!(crc32(b"a"), 0xE8B7_BE43);
        assert_eq!(
            crc32(b"The quick brown fox jumps over the lazy dog"),
            0x414F_A339
        );
    }

    #[test]
    fn wire_varints_round_trip_and_have_the_stated_length() {
        for v in [
            0,
            1,
            0x7F,
            0x80,
            0x3FFF,
            0x4000,
            0x1F_FFFF,
            0x20_0000,
            0xFFF_FFFF,
            0x1000_0000,
            u32::MAX,
        ] {
            let mut buf = [0u8; 5];
            let mut w = Writer {
                buf: &mut buf,
                at: 0,
            };
            w.varint(v);
            let n = w.at;
            assert_eq!(n, varint_len(v), "{v:#x}");
            assert_eq!(read_varint(&buf[..n]), Ok((v, n)));
            assert_eq!(read_varint(&buf[..n - 1]), Err(DecodeError::Truncated));
        }
        // Overlong forms and values above u32::MAX.
        for bad in [
            &[0x80, 0x00][..],
            &[0xFF, 0x80, 0x00],
            &[0xFF, 0xFF, 0xFF, 0xFF, 0x10],
            &[0xFF, 0xFF, 0xFF, 0xFF, 0x8F, 0x00],
        ] {
            assert_eq!(read_varint(bad), Err(DecodeError::MalformedVarint));
        }
    }

    #[test]
    fn wire_header_constants_match_the_writer() {
        let mut buf = [0u8; 32];
        let mut w = Writer {
            buf: &mut buf,
            at: 0,
        };
        w.header(KIND_ACK, 1, 2, 3);
        assert_eq!(w.at, HEADER_LEN);
        assert_eq!(MAX_CELL_LEN, varint_len(u32::MAX) + 4);
        assert_eq!(MIN_CELL_LEN, varint_len(1) + 4);
    }

    #[cfg(target_pointer_width = "64")]
    #[test]
    fn wire_sizes_on_64_bit_targets() {
        use core::mem::size_of;
        assert_eq!(size_of::<Expect>(), 16);
        assert_eq!(size_of::<UpdateHeader>(), 8);
        assert_eq!(size_of::<Ack>(), 12);
        assert_eq!(size_of::<Resync>(), 12);
        assert_eq!(size_of::<Encoded>(), 16);
        assert_eq!(size_of::<EncodeError>(), 16);
        assert_eq!(size_of::<DecodeError>(), 2);
        assert_eq!(size_of::<ChangeIter<'_>>(), 32);
        assert_eq!(size_of::<Packet<'_>>(), 40);
    }
}
