//! The `link` endpoints of a robot and of the leader.

use super::*;

/// A robot's link endpoint for robot `robot` and its `float` map `map`
/// (only its layout is read), numbering packets from `first_sequence`,
/// resending after `timeout_ms` without an answer and sending a keep-alive
/// every `keepalive_ms` when synced and idle. Starts unsynced. O(1).
/// Errors: `CPM_E_CELL_TYPE` (not a `float` map), the handles' and
/// pointers'.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_robot_link_init(
    link: *mut cpm_robot_link,
    robot: u8,
    map: *const cpm_map,
    first_sequence: u16,
    timeout_ms: u32,
    keepalive_ms: u32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let link = target(link)?;
            let map = view(get::<cpm_map>(map)?)?;
            let st = ops::robot_link(robot, map, first_sequence, timeout_ms, keepalive_ms)?;
            init(link, st);
            Ok(())
        })()
    })
}

/// Call often: writes the next packet to send into `buf` (at least
/// `CPM_MIN_PACKET` bytes) and its length into `written` (0: nothing to
/// send now). `now_ms` is the caller's clock (may wrap). `map` is the
/// robot's map, `sent` a `float` map of the same layout, all unknown at the
/// start, written only by the link.
///
/// Cost: when synced and sending, one pass over the map and the encoding of
/// at most `CPM_LINK_MAX_CELLS` cells; otherwise O(1).
///
/// Errors: `CPM_E_SIZE`, `CPM_E_GEOMETRY_MISMATCH`, `CPM_E_CELL_TYPE`,
/// `CPM_E_ALIASED`, the handles' and pointers'. Nothing changes on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_robot_link_poll(
    link: *mut cpm_robot_link,
    now_ms: u32,
    map: *const cpm_map,
    sent: *mut cpm_map,
    buf: *mut u8,
    buf_len: usize,
    written: *mut usize,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let written = out(written)?;
            if core::ptr::eq(map, sent.cast_const()) {
                return Err(CPM_E_ALIASED);
            }
            let (m, s) = (get::<cpm_map>(map)?, get::<cpm_map>(sent)?);
            distinct(m, s)?;
            let buf = slice_mut(buf, buf_len)?;
            let link = get_mut::<cpm_robot_link>(link)?;
            let n = ops::robot_poll(link, now_ms, view(m)?, view_mut(s)?, buf)?;
            put(written, n);
            Ok(())
        })()
    })
}

/// Hand the robot a packet from its leader (`len` raw bytes: decoded and
/// checked here against the robot's map) and say what it did in `event`.
/// An honoured resync clears `sent`.
///
/// Errors: `CPM_E_DECODE_*`, `CPM_E_LINK_OTHER_ROBOT`,
/// `CPM_E_LINK_OTHER_MAP`, `CPM_E_LINK_WRONG_KIND`,
/// `CPM_E_GEOMETRY_MISMATCH`, the handles' and pointers'. Nothing changes
/// on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_robot_link_receive(
    link: *mut cpm_robot_link,
    bytes: *const u8,
    len: usize,
    sent: *mut cpm_map,
    event: *mut cpm_robot_event,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let event = out(event)?;
            let bytes = slice(bytes, len)?;
            let s = get::<cpm_map>(sent)?;
            let link = get_mut::<cpm_robot_link>(link)?;
            let e = ops::robot_receive(link, bytes, view_mut(s)?)?;
            put(event, e);
            Ok(())
        })()
    })
}

/// Where the robot link is in the protocol, into `phase`. O(1).
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_robot_link_phase(
    link: *const cpm_robot_link,
    phase: *mut cpm_robot_phase,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let phase = out(phase)?;
            let p = ops::robot_phase(get::<cpm_robot_link>(link)?);
            put(phase, p);
            Ok(())
        })()
    })
}

/// The leader's endpoint for robot `robot`, whose map (and so `slot`, a
/// `float` map all unknown when the leader starts) has the layout of
/// `slot`; `epoch` is picked at start (a boot counter). O(1).
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_leader_link_init(
    link: *mut cpm_leader_link,
    robot: u8,
    slot: *const cpm_map,
    epoch: u32,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let link = target(link)?;
            let st = ops::leader_link(robot, view(get::<cpm_map>(slot)?)?, epoch)?;
            init(link, st);
            Ok(())
        })()
    })
}

/// Hand the leader a packet from its robot (`len` raw bytes, decoded and
/// checked here): applies it to `slot` when the protocol says so, copies
/// the applied cells into `changed` (room for `changed_cap`, at most
/// `CPM_LINK_MAX_CELLS` used) and writes the reply into `reply`
/// (`reply_len` >= `CPM_LEADER_PACKET_LEN`); `received` says how many cells
/// were applied and whether `reply` is to be sent.
///
/// Errors: `CPM_E_DECODE_*`, `CPM_E_LINK_WRONG_KIND`,
/// `CPM_E_LINK_OTHER_ROBOT`, `CPM_E_LINK_OTHER_MAP`,
/// `CPM_E_LINK_TOO_MANY_CHANGES`, `CPM_E_SIZE` (reply), the handles' and
/// pointers'. Nothing changes and no reply is written on error.
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments, reason = "a C signature")]
pub unsafe extern "C" fn cpm_leader_link_receive(
    link: *mut cpm_leader_link,
    bytes: *const u8,
    len: usize,
    slot: *mut cpm_map,
    changed: *mut cpm_change,
    changed_cap: usize,
    reply: *mut u8,
    reply_len: usize,
    received: *mut cpm_received,
) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            let received = out(received)?;
            let bytes = slice(bytes, len)?;
            let s = get::<cpm_map>(slot)?;
            let changed = slice_mut(changed, changed_cap)?;
            if reply_len < CPM_LEADER_PACKET_LEN {
                return Err(CPM_E_SIZE);
            }
            let reply = slice_mut(reply, CPM_LEADER_PACKET_LEN)?;
            let reply: &mut [u8; CPM_LEADER_PACKET_LEN] =
                reply.try_into().map_err(|_| CPM_E_SIZE)?;
            let link = get_mut::<cpm_leader_link>(link)?;
            let r = ops::leader_receive(link, bytes, view_mut(s)?, changed, reply)?;
            put(received, r);
            Ok(())
        })()
    })
}

/// Forget the robot (it restarted with an empty map): its next packet is
/// answered with a resync. The caller clears the slot too. O(1).
///
/// # Safety
/// See `docs/FFI.md`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn cpm_leader_link_forget(link: *mut cpm_leader_link) -> i32 {
    // SAFETY: pointers under the contract; checked by the helpers.
    code(unsafe {
        (|| {
            get_mut::<cpm_leader_link>(link)?.link.forget();
            Ok(())
        })()
    })
}
