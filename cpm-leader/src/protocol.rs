//! The roaming protocol's packets and their bytes.
//!
//! Four packets, each one datagram ending in the CRC-32 of the bytes before
//! it (the CRC of `cpm::wire`):
//!
//! | Packet | Direction | After the common header |
//! |---|---|---|
//! | `Update` | robot → leader | `seq: u16`, then records |
//! | `Want` | robot → leader | `x: i32, y: i32, w: u8, h: u8` (a rectangle of cells) |
//! | `Ack` | leader → robot | `seq: u16` |
//! | `PageIn` | leader → robot | `stamp: u8 + u16`, `x, y, w, h`, then cells |
//!
//! The common header is `version = 1: u8, kind: u8 (1..=4), robot: u8,
//! boot: u32`; every integer is little-endian. An update's record is `tag:
//! u8` (0 live fresh, 1 live whole, 2 leave fresh, 3 leave whole), the
//! cell's x and y as zig-zag LEB128 varints relative to the previous record's
//! cell (the first relative to `(0, 0)`), and the value as an `f32`: 7 bytes
//! for a neighbour of the previous cell. A page-in cell is the cell's
//! row-major offset in the rectangle as a varint relative to the previous one
//! (the first absolute) and the robot's archive value as an `f32`; cells not
//! listed hold no archived evidence (0.5). `stamp` is the number of the last
//! update the leader had applied from this boot of the robot when it made
//! the page-in (flag byte 0: none yet).
//!
//! Costs: encoding and decoding are O(bytes), no allocation beyond the
//! output.

use cpm::wire::crc32;

use crate::frame::CellIx;
use crate::tiles::Kind;

/// The format version.
pub const VERSION: u8 = 1;
/// Header bytes (version, kind, robot, boot).
pub const HEADER: usize = 7;
/// The CRC's bytes.
pub const CRC: usize = 4;

/// One record of an update: what the robot says about one global cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record {
    /// What the value means (see [`Kind`]).
    pub kind: Kind,
    /// The global cell.
    pub cell: CellIx,
    /// The robot's value for the cell, in `(0, 1)`.
    pub value: f32,
}

/// A packet of the roaming protocol.
#[derive(Debug, Clone, PartialEq)]
pub enum Packet {
    /// Robot → leader: records, applied in order, exactly once.
    Update {
        /// The robot.
        robot: u8,
        /// The robot's boot number (increases at every boot).
        boot: u32,
        /// The update's number in this boot (wrapping).
        seq: u16,
        /// The records.
        records: Vec<Record>,
    },
    /// Robot → leader: "page in my archive over this rectangle".
    Want {
        /// The robot.
        robot: u8,
        /// Its boot.
        boot: u32,
        /// The rectangle's lower-left cell.
        corner: CellIx,
        /// Width in cells (1 to 255).
        width: u8,
        /// Height in cells (1 to 255).
        height: u8,
    },
    /// Leader → robot: update `seq` of `boot` is applied and on disk.
    Ack {
        /// The robot.
        robot: u8,
        /// Its boot.
        boot: u32,
        /// The update applied.
        seq: u16,
    },
    /// Leader → robot: the robot's archive over a rectangle.
    PageIn {
        /// The robot.
        robot: u8,
        /// Its boot.
        boot: u32,
        /// The last update of this boot applied when the page-in was made.
        stamp: Option<u16>,
        /// The rectangle's lower-left cell.
        corner: CellIx,
        /// Width in cells.
        width: u8,
        /// Height in cells.
        height: u8,
        /// `(row-major offset in the rectangle, archive value)`, increasing
        /// offsets; cells not listed hold 0.5.
        cells: Vec<(u16, f32)>,
    },
}

/// Why bytes are not a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// Shorter than a header and a CRC.
    TooShort,
    /// The CRC does not match (a corrupt packet).
    Checksum,
    /// Another format version.
    Version(u8),
    /// An unknown packet kind.
    Kind(u8),
    /// The bytes end inside a field, at this offset.
    Truncated(usize),
    /// A value is not a probability in `(0, 1)`, or a record tag is
    /// unknown, at this offset.
    BadValue(usize),
    /// A varint is too long, a cell index overflows, a rectangle is empty or
    /// a page-in offset is outside it, at this offset.
    BadIndex(usize),
}

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DecodeError::TooShort => f.write_str("packet too short"),
            DecodeError::Checksum => f.write_str("checksum mismatch"),
            DecodeError::Version(v) => write!(f, "unknown version {v}"),
            DecodeError::Kind(k) => write!(f, "unknown packet kind {k}"),
            DecodeError::Truncated(at) => write!(f, "packet ends inside a field at byte {at}"),
            DecodeError::BadValue(at) => write!(f, "bad value or tag at byte {at}"),
            DecodeError::BadIndex(at) => write!(f, "bad index at byte {at}"),
        }
    }
}

impl std::error::Error for DecodeError {}

fn put_uv(out: &mut Vec<u8>, mut v: u32) {
    loop {
        let b = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(b);
            return;
        }
        out.push(b | 0x80);
    }
}

fn zigzag(v: i32) -> u32 {
    ((v << 1) ^ (v >> 31)) as u32
}

fn unzigzag(v: u32) -> i32 {
    ((v >> 1) as i32) ^ -((v & 1) as i32)
}

fn tag(kind: Kind) -> u8 {
    match kind {
        Kind::LiveFresh => 0,
        Kind::LiveWhole => 1,
        Kind::LeaveFresh => 2,
        Kind::LeaveWhole => 3,
    }
}

impl Packet {
    /// The robot the packet is from or for.
    pub fn robot(&self) -> u8 {
        match self {
            Packet::Update { robot, .. }
            | Packet::Want { robot, .. }
            | Packet::Ack { robot, .. }
            | Packet::PageIn { robot, .. } => *robot,
        }
    }

    /// The packet's bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(32);
        out.push(VERSION);
        let (kind, robot, boot) = match self {
            Packet::Update { robot, boot, .. } => (1, robot, boot),
            Packet::Want { robot, boot, .. } => (2, robot, boot),
            Packet::Ack { robot, boot, .. } => (3, robot, boot),
            Packet::PageIn { robot, boot, .. } => (4, robot, boot),
        };
        out.push(kind);
        out.push(*robot);
        out.extend_from_slice(&boot.to_le_bytes());
        match self {
            Packet::Update { seq, records, .. } => {
                out.extend_from_slice(&seq.to_le_bytes());
                let mut prev = CellIx::new(0, 0);
                for r in records {
                    out.push(tag(r.kind));
                    put_uv(&mut out, zigzag(r.cell.x.wrapping_sub(prev.x)));
                    put_uv(&mut out, zigzag(r.cell.y.wrapping_sub(prev.y)));
                    out.extend_from_slice(&r.value.to_le_bytes());
                    prev = r.cell;
                }
            }
            Packet::Want {
                corner,
                width,
                height,
                ..
            } => {
                out.extend_from_slice(&corner.x.to_le_bytes());
                out.extend_from_slice(&corner.y.to_le_bytes());
                out.push(*width);
                out.push(*height);
            }
            Packet::Ack { seq, .. } => out.extend_from_slice(&seq.to_le_bytes()),
            Packet::PageIn {
                stamp,
                corner,
                width,
                height,
                cells,
                ..
            } => {
                out.push(u8::from(stamp.is_some()));
                out.extend_from_slice(&stamp.unwrap_or(0).to_le_bytes());
                out.extend_from_slice(&corner.x.to_le_bytes());
                out.extend_from_slice(&corner.y.to_le_bytes());
                out.push(*width);
                out.push(*height);
                let mut prev = 0u16;
                for (k, (off, v)) in cells.iter().enumerate() {
                    let step = if k == 0 { *off } else { off.wrapping_sub(prev) };
                    put_uv(&mut out, u32::from(step));
                    out.extend_from_slice(&v.to_le_bytes());
                    prev = *off;
                }
            }
        }
        let crc = crc32(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Read a packet, checking its CRC, version, kind, every field and
    /// value.
    ///
    /// # Errors
    /// [`DecodeError`], saying what is wrong and where.
    pub fn decode(bytes: &[u8]) -> Result<Packet, DecodeError> {
        if bytes.len() < HEADER + CRC {
            return Err(DecodeError::TooShort);
        }
        let (body, crc) = bytes.split_at(bytes.len() - CRC);
        let want = crc
            .try_into()
            .map(u32::from_le_bytes)
            .map_err(|_| DecodeError::TooShort)?;
        if crc32(body) != want {
            return Err(DecodeError::Checksum);
        }
        let mut r = Reader { bytes: body, at: 0 };
        let version = r.u8()?;
        if version != VERSION {
            return Err(DecodeError::Version(version));
        }
        let kind = r.u8()?;
        let robot = r.u8()?;
        let boot = r.u32()?;
        let packet = match kind {
            1 => {
                let seq = r.u16()?;
                let mut records = Vec::new();
                let mut prev = CellIx::new(0, 0);
                while !r.done() {
                    let at = r.at;
                    let kind = match r.u8()? {
                        0 => Kind::LiveFresh,
                        1 => Kind::LiveWhole,
                        2 => Kind::LeaveFresh,
                        3 => Kind::LeaveWhole,
                        _ => return Err(DecodeError::BadValue(at)),
                    };
                    let dx = unzigzag(r.uv()?);
                    let dy = unzigzag(r.uv()?);
                    let cell = CellIx::new(prev.x.wrapping_add(dx), prev.y.wrapping_add(dy));
                    let value = r.prob()?;
                    records.push(Record { kind, cell, value });
                    prev = cell;
                }
                Packet::Update {
                    robot,
                    boot,
                    seq,
                    records,
                }
            }
            2 => {
                let (corner, width, height) = r.rect()?;
                r.end()?;
                Packet::Want {
                    robot,
                    boot,
                    corner,
                    width,
                    height,
                }
            }
            3 => {
                let seq = r.u16()?;
                r.end()?;
                Packet::Ack { robot, boot, seq }
            }
            4 => {
                let at = r.at;
                let has = r.u8()?;
                let s = r.u16()?;
                let stamp = match has {
                    0 => None,
                    1 => Some(s),
                    _ => return Err(DecodeError::BadValue(at)),
                };
                let (corner, width, height) = r.rect()?;
                let area = u32::from(width) * u32::from(height);
                let mut cells = Vec::new();
                let mut prev: Option<u32> = None;
                while !r.done() {
                    let at = r.at;
                    let step = r.uv()?;
                    let off = match prev {
                        None => step,
                        Some(p) if step > 0 => p.saturating_add(step),
                        Some(_) => return Err(DecodeError::BadIndex(at)),
                    };
                    if off >= area {
                        return Err(DecodeError::BadIndex(at));
                    }
                    let value = r.prob()?;
                    // off < area <= 255², fits a u16.
                    cells.push((off as u16, value));
                    prev = Some(off);
                }
                Packet::PageIn {
                    robot,
                    boot,
                    stamp,
                    corner,
                    width,
                    height,
                    cells,
                }
            }
            k => return Err(DecodeError::Kind(k)),
        };
        Ok(packet)
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn done(&self) -> bool {
        self.at >= self.bytes.len()
    }

    fn end(&self) -> Result<(), DecodeError> {
        if self.done() {
            Ok(())
        } else {
            Err(DecodeError::BadIndex(self.at))
        }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let s = self
            .bytes
            .get(self.at..self.at + N)
            .ok_or(DecodeError::Truncated(self.at))?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        self.at += N;
        Ok(a)
    }

    fn u8(&mut self) -> Result<u8, DecodeError> {
        let [b] = self.take::<1>()?;
        Ok(b)
    }

    fn u16(&mut self) -> Result<u16, DecodeError> {
        Ok(u16::from_le_bytes(self.take()?))
    }

    fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.take()?))
    }

    fn i32(&mut self) -> Result<i32, DecodeError> {
        Ok(i32::from_le_bytes(self.take()?))
    }

    fn prob(&mut self) -> Result<f32, DecodeError> {
        let at = self.at;
        let v = f32::from_le_bytes(self.take()?);
        if v > 0.0 && v < 1.0 {
            Ok(v)
        } else {
            Err(DecodeError::BadValue(at))
        }
    }

    fn uv(&mut self) -> Result<u32, DecodeError> {
        let start = self.at;
        let mut v: u32 = 0;
        for k in 0..5 {
            let b = self.u8()?;
            if k == 4 && b > 0x0f {
                return Err(DecodeError::BadIndex(start));
            }
            v |= u32::from(b & 0x7f) << (7 * k);
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(DecodeError::BadIndex(start))
    }

    fn rect(&mut self) -> Result<(CellIx, u8, u8), DecodeError> {
        let x = self.i32()?;
        let y = self.i32()?;
        let at = self.at;
        let w = self.u8()?;
        let h = self.u8()?;
        if w == 0
            || h == 0
            || x.checked_add(i32::from(w)).is_none()
            || y.checked_add(i32::from(h)).is_none()
        {
            return Err(DecodeError::BadIndex(at));
        }
        Ok((CellIx::new(x, y), w, h))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packets_round_trip_and_corruption_is_caught() {
        let packets = [
            Packet::Update {
                robot: 3,
                boot: 7,
                seq: 65535,
                records: vec![
                    Record {
                        kind: Kind::LiveFresh,
                        cell: CellIx::new(-5, 9),
                        value: 0.25,
                    },
                    Record {
                        kind: Kind::LeaveWhole,
                        cell: CellIx::new(i32::MAX, i32::MIN),
                        value: 1e-6,
                    },
                    Record {
                        kind: Kind::LeaveFresh,
                        cell: CellIx::new(0, 0),
                        value: 0.75,
                    },
                ],
            },
            Packet::Update {
                robot: 0,
                boot: 0,
                seq: 0,
                records: vec![],
            },
            Packet::Want {
                robot: 1,
                boot: 2,
                corner: CellIx::new(-64, 3),
                width: 64,
                height: 4,
            },
            Packet::Ack {
                robot: 9,
                boot: u32::MAX,
                seq: 12,
            },
            Packet::PageIn {
                robot: 1,
                boot: 2,
                stamp: Some(40),
                corner: CellIx::new(1, 2),
                width: 255,
                height: 255,
                cells: vec![(0, 0.3), (1, 0.9), (65024, 0.5)],
            },
            Packet::PageIn {
                robot: 1,
                boot: 2,
                stamp: None,
                corner: CellIx::new(1, 2),
                width: 1,
                height: 1,
                cells: vec![],
            },
        ];
        for p in packets {
            let bytes = p.encode();
            assert_eq!(Packet::decode(&bytes), Ok(p.clone()));
            for i in 0..bytes.len() {
                let mut bad = bytes.clone();
                bad[i] ^= 0x10;
                assert!(Packet::decode(&bad).is_err(), "{p:?}, byte {i}");
            }
            assert!(Packet::decode(&bytes[..bytes.len() - 1]).is_err());
        }
    }
}
