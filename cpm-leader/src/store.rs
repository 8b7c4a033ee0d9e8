//! The leader's durable state: each robot's boot and last applied update,
//! and its slot tiles.
//!
//! [`Leader`](crate::leader::Leader) commits, in **one transaction per
//! applied update**, the robot's link state and every slot tile the update
//! changed, and acknowledges the update only after the commit returned. A
//! leader killed at any moment therefore restarts from a state in which
//! every acknowledged update is applied, and an update is either applied
//! with its sequence number recorded or not at all: the robot's
//! retransmission of the same update is applied exactly once.
//!
//! [`MemStore`] keeps it in memory (tests of leader restarts);
//! [`RedbStore`] in a `redb` database file (copy-on-write B-trees, a commit
//! is durable when it returns: `Durability::Immediate`).

use std::collections::BTreeMap;
use std::path::Path;

use redb::{Database, ReadableTable, TableDefinition};

use crate::frame::{TILE_CELLS, TileKey};
use crate::tiles::RobotTile;

/// A robot's link state as the leader keeps it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkState {
    /// The robot's boot number the leader follows.
    pub boot: u32,
    /// The last update of that boot applied, if any.
    pub last: Option<u16>,
}

/// What a store holds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Loaded {
    /// Per robot, its link state.
    pub robots: Vec<(u8, LinkState)>,
    /// Per robot and tile, its slot.
    pub tiles: Vec<(u8, TileKey, RobotTile)>,
}

/// A store failed.
#[derive(Debug)]
pub enum StoreError {
    /// The database failed (I/O, corruption, another process holds it).
    Db(String),
    /// A stored slot has the wrong length: robot, tile, bytes.
    BadTile(u8, TileKey, usize),
}

impl std::fmt::Display for StoreError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StoreError::Db(e) => write!(f, "database: {e}"),
            StoreError::BadTile(r, k, n) => write!(
                f,
                "stored slot of robot {r} at tile ({}, {}) has {n} bytes, not {TILE_BYTES}",
                k.x, k.y
            ),
        }
    }
}

impl std::error::Error for StoreError {}

/// Durable state of a leader.
pub trait Store {
    /// Everything stored.
    ///
    /// # Errors
    /// [`StoreError`].
    fn load(&mut self) -> Result<Loaded, StoreError>;

    /// Store these robots' link states and these slot tiles, all or
    /// nothing.
    ///
    /// # Errors
    /// [`StoreError`]; nothing is stored then.
    fn commit(
        &mut self,
        robots: &[(u8, LinkState)],
        tiles: &[(u8, TileKey, &RobotTile)],
    ) -> Result<(), StoreError>;
}

/// A store in memory: survives a [`Leader`](crate::leader::Leader) dropped
/// and reopened, not the process.
#[derive(Debug, Clone, Default)]
pub struct MemStore {
    robots: BTreeMap<u8, LinkState>,
    tiles: BTreeMap<(u8, TileKey), RobotTile>,
    /// Commits made.
    pub commits: u64,
}

impl Store for MemStore {
    fn load(&mut self) -> Result<Loaded, StoreError> {
        Ok(Loaded {
            robots: self.robots.iter().map(|(r, s)| (*r, *s)).collect(),
            tiles: self
                .tiles
                .iter()
                .map(|((r, k), t)| (*r, *k, t.clone()))
                .collect(),
        })
    }

    fn commit(
        &mut self,
        robots: &[(u8, LinkState)],
        tiles: &[(u8, TileKey, &RobotTile)],
    ) -> Result<(), StoreError> {
        for (r, s) in robots {
            self.robots.insert(*r, *s);
        }
        for (r, k, t) in tiles {
            self.tiles.insert((*r, *k), (*t).clone());
        }
        self.commits += 1;
        Ok(())
    }
}

const ROBOTS: TableDefinition<'_, u8, (u32, u32)> = TableDefinition::new("robots");
const SLOTS: TableDefinition<'_, (u8, i32, i32), &[u8]> = TableDefinition::new("slots");

/// Bytes of a stored slot tile: archive and live values (f32, little
/// endian) and the whole flags as a bit set.
pub const TILE_BYTES: usize = 8 * TILE_CELLS + TILE_CELLS / 8;

/// The leader's state in a `redb` database file.
pub struct RedbStore {
    db: Database,
    /// Commits made since opened.
    pub commits: u64,
}

impl std::fmt::Debug for RedbStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RedbStore")
            .field("commits", &self.commits)
            .finish_non_exhaustive()
    }
}

fn dberr<E: std::fmt::Display>(e: E) -> StoreError {
    StoreError::Db(e.to_string())
}

impl RedbStore {
    /// Open (or create) the database at `path`. A file left by a killed
    /// process is recovered by `redb` to its last commit.
    ///
    /// # Errors
    /// [`StoreError::Db`].
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let db = Database::create(path).map_err(dberr)?;
        let tx = db.begin_write().map_err(dberr)?;
        tx.open_table(ROBOTS).map_err(dberr)?;
        tx.open_table(SLOTS).map_err(dberr)?;
        tx.commit().map_err(dberr)?;
        Ok(RedbStore { db, commits: 0 })
    }
}

fn encode_tile(t: &RobotTile) -> Vec<u8> {
    let mut out = Vec::with_capacity(TILE_BYTES);
    for v in t.archive.iter().chain(&t.live) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for chunk in t.whole.chunks(8) {
        let mut b = 0u8;
        for (k, w) in chunk.iter().enumerate() {
            b |= u8::from(*w) << k;
        }
        out.push(b);
    }
    out
}

fn decode_tile(bytes: &[u8]) -> Option<RobotTile> {
    if bytes.len() != TILE_BYTES {
        return None;
    }
    let (values, bits) = bytes.split_at(8 * TILE_CELLS);
    let f: Vec<f32> = values
        .chunks_exact(4)
        .filter_map(|c| c.try_into().ok().map(f32::from_le_bytes))
        .collect();
    let (archive, live) = f.split_at(TILE_CELLS);
    let whole = (0..TILE_CELLS)
        .map(|i| bits.get(i / 8).is_some_and(|b| b >> (i % 8) & 1 == 1))
        .collect();
    Some(RobotTile {
        archive: archive.to_vec(),
        live: live.to_vec(),
        whole,
    })
}

impl Store for RedbStore {
    fn load(&mut self) -> Result<Loaded, StoreError> {
        let tx = self.db.begin_read().map_err(dberr)?;
        let mut out = Loaded::default();
        let robots = tx.open_table(ROBOTS).map_err(dberr)?;
        for row in robots.iter().map_err(dberr)? {
            let (k, v) = row.map_err(dberr)?;
            let (boot, last) = v.value();
            let last = u16::try_from(last).ok();
            out.robots.push((k.value(), LinkState { boot, last }));
        }
        let slots = tx.open_table(SLOTS).map_err(dberr)?;
        for row in slots.iter().map_err(dberr)? {
            let (k, v) = row.map_err(dberr)?;
            let (r, x, y) = k.value();
            let key = TileKey { x, y };
            let bytes = v.value();
            let t = decode_tile(bytes).ok_or(StoreError::BadTile(r, key, bytes.len()))?;
            out.tiles.push((r, key, t));
        }
        Ok(out)
    }

    fn commit(
        &mut self,
        robots: &[(u8, LinkState)],
        tiles: &[(u8, TileKey, &RobotTile)],
    ) -> Result<(), StoreError> {
        let tx = self.db.begin_write().map_err(dberr)?;
        {
            let mut table = tx.open_table(ROBOTS).map_err(dberr)?;
            for (r, s) in robots {
                let last = s.last.map_or(u32::MAX, u32::from);
                table.insert(*r, (s.boot, last)).map_err(dberr)?;
            }
            let mut table = tx.open_table(SLOTS).map_err(dberr)?;
            for (r, k, t) in tiles {
                table
                    .insert((*r, k.x, k.y), encode_tile(t).as_slice())
                    .map_err(dberr)?;
            }
        }
        tx.commit().map_err(dberr)?;
        self.commits += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn redb_round_trips_state() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("leader.redb");
        let mut t = RobotTile::default();
        t.archive[5] = 0.25;
        t.live[4095] = 0.75;
        t.whole[4095] = true;
        t.whole[9] = true;
        let key = TileKey { x: -2, y: 7 };
        let s = LinkState {
            boot: 3,
            last: Some(65535),
        };
        {
            let mut db = RedbStore::open(&path).unwrap();
            db.commit(
                &[
                    (4, s),
                    (
                        5,
                        LinkState {
                            boot: 1,
                            last: None,
                        },
                    ),
                ],
                &[(4, key, &t)],
            )
            .unwrap();
        }
        let mut db = RedbStore::open(&path).unwrap();
        let l = db.load().unwrap();
        assert_eq!(
            l.robots,
            vec![
                (4, s),
                (
                    5,
                    LinkState {
                        boot: 1,
                        last: None
                    }
                )
            ]
        );
        assert_eq!(l.tiles, vec![(4, key, t)]);
    }
}
