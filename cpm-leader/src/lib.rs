//! The std side of robots that roam: a team leader for robots whose maps are
//! windows that scroll with them.
//!
//! A roaming robot holds a small window of the building (64 × 64 cells of
//! one byte on a Millibot-class robot). Cells that scroll out are sent to the
//! leader before they are forgotten; cells that scroll back in are paged back
//! from it. The leader keeps, per robot, that robot's own evidence for every
//! cell it ever saw, in tiles allocated as the robots reach new ground, and
//! the fused team map (the paper's Eq. 6 over the robots). Its state lives in
//! a `redb` database, written in one transaction per robot update, so a
//! leader killed at any moment restarts where it was.
//!
//! - [`frame`]: the global cell frame and its tiles;
//! - [`tiles`]: the sparse tile map (per-robot slots, team map, exports);
//! - [`protocol`]: the packets and their bytes;
//! - [`robot`]: the robot's end (window, outbox, page-in bookkeeping);
//! - [`leader`]: the leader's end;
//! - [`store`]: durable state (in memory for tests, `redb` on disk).
//!
//! The semantics and the proof that no evidence is lost or counted twice are
//! in `docs/ROAMING.md`.

#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![warn(rust_2018_idioms, unused_qualifications)]

pub mod frame;
pub mod leader;
pub mod protocol;
pub mod robot;
pub mod store;
pub mod tiles;
