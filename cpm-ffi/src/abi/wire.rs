//! The `wire` packets: encoding updates, acks and resyncs, decoding.

use super::*;

/// Write an update packet (robot to leader) into `buf` (`buf_len` bytes)
/// carrying as many of `changes` (strictly increasing indices, values in
/// (0, 1); at most `CPM_LINK_MAX_CELLS` per call) as fit, and what it wrote
/// into `encoded`. No changes: a keep-alive.
///
/// Cost: 5 to 9 bytes per change and a CRC-32 of the packet.
///
/// Errors: `CPM_E_SIZE` (the buffer cannot hold the 13-byte overhead and
/// the first change), `CPM_E_ENCODE_NOT_INCREASING`, `CPM_E_ENCODE_VALUE`,
/// the pointers'. `buf` holds nothing to send on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_wire_encode_update(
    header: *const cpm_update_header,
    changes: *const cpm_change,
    count: usize,
    buf: *mut u8,
    buf_len: usize,
    encoded: *mut cpm_encoded,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let encoded = out(encoded)?;
            let header = arg(header)?;
            let changes = slice(changes, count)?;
            let buf = slice_mut(buf, buf_len)?;
            let e = ops::encode_update(header, changes, buf)?;
            put(encoded, e);
            Ok(())
        })()
    })
}

/// Write an ack (leader to robot) into `buf`; its length, always
/// `CPM_LEADER_PACKET_LEN` (17), into `written`. Errors: `CPM_E_SIZE`, the
/// pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_wire_encode_ack(
    ack: *const cpm_leader_packet,
    buf: *mut u8,
    buf_len: usize,
    written: *mut usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let written = out(written)?;
            let n = ops::encode_ack(arg(ack)?, slice_mut(buf, buf_len)?)?;
            put(written, n);
            Ok(())
        })()
    })
}

/// Write a resync (leader to robot) into `buf`; its length (17) into
/// `written`. Errors: `CPM_E_SIZE`, the pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_wire_encode_resync(
    resync: *const cpm_leader_packet,
    buf: *mut u8,
    buf_len: usize,
    written: *mut usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let written = out(written)?;
            let n = ops::encode_resync(arg(resync)?, slice_mut(buf, buf_len)?)?;
            put(written, n);
            Ok(())
        })()
    })
}

/// Validate `bytes` (`len` of them) as one whole packet for the map
/// `expect` describes and describe it in `packet`; an update's cells are
/// copied into `cells` (room for `cells_cap`; may be NULL with 0 for acks
/// and resyncs). Everything is checked before anything is written.
///
/// Cost: a CRC-32 of the packet and one pass over its cells.
///
/// Errors: `CPM_E_DECODE_*` (the first problem found, in the order of
/// `cpm::wire::decode`), `CPM_E_SIZE` if `cells_cap` is below the update's
/// cells, the pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_wire_decode(
    bytes: *const u8,
    len: usize,
    expect: *const cpm_expect,
    packet: *mut cpm_packet,
    cells: *mut cpm_change,
    cells_cap: usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let packet = out(packet)?;
            let bytes = slice(bytes, len)?;
            let expect = arg(expect)?;
            let cells = slice_mut(cells, cells_cap)?;
            let p = ops::decode(bytes, expect, cells)?;
            put(packet, p);
            Ok(())
        })()
    })
}
