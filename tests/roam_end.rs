//! The no_std robot end of the roaming protocol (`cpm::roam`): fixed
//! buffers, a `static`-able constructor, a bounded outbox that refuses a
//! recentre it cannot hold (changing nothing) and takes it once
//! acknowledgements free room, and the packets it reads checked whole.
//! (The end-to-end properties over a lossy channel, against the std leader,
//! are `cpm-leader`'s tests, whose robots are this type.)

#![cfg(feature = "rolling")]

use cpm::roam::{RoamError, RobotConfig, RobotEnd, WANT_BYTES, update_bytes};
use cpm::wire::crc32;
use cpm::{Clamp, P8};

const LATTICE: cpm::Geometry = cpm::geometry!(0.1, 0.0, 0.0);

// A Millibot's end: 64 × 64 1-byte cells, 1024 leave records, 64 in flight,
// placed at compile time.
static FIRMWARE: RobotEnd<P8, 64, 64, 1024, 64> =
    RobotEnd::new(1, 1, LATTICE, Clamp::PAPER, RobotConfig::DEFAULT);

fn packet(kind: u8, robot: u8, boot: u32, body: &[u8]) -> Vec<u8> {
    let mut p = vec![1, kind, robot];
    p.extend_from_slice(&boot.to_le_bytes());
    p.extend_from_slice(body);
    let crc = crc32(&p);
    p.extend_from_slice(&crc.to_le_bytes());
    p
}

fn ack(seq: u16) -> Vec<u8> {
    packet(3, 0, 1, &seq.to_le_bytes())
}

type Small = RobotEnd<f32, 8, 8, 16, 8>;

fn small() -> Small {
    let config = RobotConfig {
        timeout_ms: 100,
        max_records: 8,
        max_want_cells: 64,
    };
    RobotEnd::new(0, 1, LATTICE, Clamp::PAPER, config)
}

#[test]
fn a_static_end_is_placed_at_compile_time() {
    assert_eq!(FIRMWARE.corner(), (0, 0));
    assert!(!FIRMWARE.in_flight());
    assert_eq!(FIRMWARE.outbox(), (0, 1024));
    assert_eq!(FIRMWARE.grid().probability_global(3, 3), Some(0.5));
}

#[test]
fn a_full_outbox_refuses_the_recentre_and_changes_nothing() {
    let mut end = small();
    for y in 0..8 {
        for x in 0..8 {
            assert!(end.fuse(x, y, 0.7));
        }
    }
    // A jump: all 64 cells would leave, the outbox holds 16.
    let before = (end.corner(), end.outbox(), end.stats(), end.value(3, 3));
    assert_eq!(
        end.recenter((100, 0)),
        Err(RoamError::OutboxFull {
            needed: 64,
            room: 16
        })
    );
    assert_eq!(
        (end.corner(), end.outbox(), end.stats(), end.value(3, 3)),
        before
    );
    // Two columns: 16 leave records fit.
    assert_eq!(end.recenter((2, 0)), Ok(16));
    assert_eq!(end.outbox(), (16, 16));
    assert_eq!(end.value(0, 0), None);
    // One more column does not fit until an update takes records out.
    assert!(matches!(
        end.recenter((3, 0)),
        Err(RoamError::OutboxFull { needed: 8, room: 0 })
    ));
    let mut buf = [0u8; update_bytes(8)];
    let n = end.poll_update(0, &mut buf).unwrap().unwrap();
    assert!(n <= buf.len());
    assert_eq!(end.outbox(), (8, 16));
    assert_eq!(end.recenter((3, 0)), Ok(8));
    assert!(matches!(
        end.recenter((4, 0)),
        Err(RoamError::OutboxFull { needed: 8, room: 0 })
    ));
    // Nothing new while the update is in flight; the same bytes after the
    // timeout.
    assert_eq!(end.poll_update(50, &mut [0u8; 200]), Ok(None));
    let mut again = [0u8; update_bytes(8)];
    assert_eq!(end.poll_update(100, &mut again), Ok(Some(n)));
    assert_eq!(buf[..n], again[..n]);
    assert!(!end.receive(&ack(7)), "an ack of another update");
    assert!(end.receive(&ack(0)));
    assert!(end.poll_update(100, &mut buf).unwrap().is_some());
    assert_eq!(end.recenter((4, 0)), Ok(8));
    assert_eq!(end.unacknowledged(), 16 + 1);
}

#[test]
fn a_buffer_too_small_changes_nothing() {
    let mut end = small();
    assert!(end.fuse(1, 1, 0.8));
    let mut tiny = [0u8; 12];
    assert!(matches!(
        end.poll_update(0, &mut tiny),
        Err(RoamError::BufferTooSmall { .. })
    ));
    assert!(!end.in_flight());
    assert!(matches!(
        end.want_now(0, &mut tiny),
        Err(RoamError::BufferTooSmall { needed: WANT_BYTES })
    ));
    let mut buf = [0u8; update_bytes(8)];
    let n = end.poll_update(0, &mut buf).unwrap().unwrap();
    // Header, seq, one record (tag, 1, 1, f32: 7 bytes), CRC.
    assert_eq!(n, 7 + 2 + 7 + 4);
    assert_eq!(&buf[..4], &[1, 1, 0, 1]);
    assert_eq!(buf[9], 0, "a live fresh record");
    assert_eq!(f32::from_le_bytes(buf[12..16].try_into().unwrap()), 0.8);
}

#[test]
fn a_page_in_restores_a_cell_exactly_and_bad_packets_change_nothing() {
    let mut end = small();
    let mut buf = [0u8; WANT_BYTES];
    let n = end.want_now(0, &mut buf).unwrap().unwrap();
    assert_eq!(n, WANT_BYTES);
    // The whole window: corner (0, 0), 8 × 8.
    assert_eq!(&buf[7..17], &[0, 0, 0, 0, 0, 0, 0, 0, 8, 8]);
    // Archive 0.3 at offset 9 (cell (1, 1)), 0.9 at offset 10 (2, 1).
    let mut body = vec![0u8, 0, 0];
    body.extend_from_slice(&0i32.to_le_bytes());
    body.extend_from_slice(&0i32.to_le_bytes());
    body.extend_from_slice(&[8, 8, 9]);
    body.extend_from_slice(&0.3f32.to_le_bytes());
    body.push(1);
    body.extend_from_slice(&0.9f32.to_le_bytes());
    let good = packet(4, 0, 1, &body);
    for i in 0..good.len() {
        let mut bad = good.clone();
        bad[i] ^= 0x10;
        assert!(!end.receive(&bad), "byte {i}");
        assert_eq!(end.value(1, 1), Some(0.5));
    }
    assert!(!end.receive(&packet(4, 0, 2, &body)), "another boot");
    assert!(!end.receive(&packet(4, 5, 1, &body)), "another robot");
    // An offset outside the rectangle spoils the whole packet.
    let mut outside = body.clone();
    outside[13] = 64;
    assert!(!end.receive(&packet(4, 0, 1, &outside)));
    assert_eq!(end.value(1, 1), Some(0.5));
    assert!(end.receive(&good));
    assert_eq!(end.value(1, 1), Some(0.3));
    assert_eq!(end.value(2, 1), Some(0.9));
    assert_eq!(end.stats().paged_in, 64);
    // Whole now: the leader must hear both cells (and the 62 others at 0.5)
    // as whole.
    assert!(!end.is_quiet());
    let mut up = [0u8; update_bytes(8)];
    end.poll_update(0, &mut up).unwrap().unwrap();
    assert_eq!(up[9], 1, "a live whole record");
    // A second page-in does not count the archive twice: no cell is
    // pageable any more.
    assert!(end.receive(&good));
    assert_eq!(end.value(1, 1), Some(0.3));
}

#[test]
fn sizes_are_as_documented() {
    // 64 × 64 1-byte cells, 1024 leave records, 64 in flight.
    let n = core::mem::size_of::<RobotEnd<P8, 64, 64, 1024, 64>>();
    println!("RobotEnd<P8, 64, 64, 1024, 64>: {n} bytes");
    assert!(n < 26 * 1024, "{n}");
}
