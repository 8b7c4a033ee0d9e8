//! The leader's end of the roaming protocol.
//!
//! Per robot the leader keeps a [`LinkState`]: the robot's boot number and
//! the last update of that boot it applied. For a packet of robot `r`:
//!
//! | Packet | Condition | Action | Reply |
//! |---|---|---|---|
//! | any | boot older than the stored one | drop (a late packet of an earlier boot) | none |
//! | any | boot newer (or robot unknown) | the robot rebooted: [`TileMap::fold_live`], follow the new boot with no update applied, commit | then as below |
//! | `Update{s}` | none applied, or `s` newer than the last | apply the records in order, last := `s`, commit (one transaction) | `Ack{s}` |
//! | `Update{s}` | `s` = the last | nothing (a duplicate) | `Ack{s}` |
//! | `Update{s}` | `s` older | drop | none |
//! | `Want{R}` | | read the archive over `R` | `PageIn{R, stamp = last}` |
//!
//! The ack goes out only after the commit returned, so what the robot
//! takes as applied is on disk. Costs: per update, its records (see
//! [`TileMap::apply`]) and one transaction writing each changed slot tile
//! (33,280 bytes); per page-in, one archive look-up per cell of the
//! rectangle.

use std::collections::BTreeMap;

use cpm::Clamp;
use cpm::link::is_newer;

use crate::frame::{CellIx, Frame, TileKey};
use crate::protocol::{DecodeError, Packet};
use crate::store::{LinkState, Store, StoreError};
use crate::tiles::TileMap;

/// Why the leader could not take a packet.
#[derive(Debug)]
pub enum LeaderError {
    /// The bytes are not a packet.
    Decode(DecodeError),
    /// A leader-to-robot packet sent to the leader.
    WrongKind,
    /// The store failed: the leader's memory may be ahead of its disk, so
    /// drop it and reopen from the store.
    Store(StoreError),
}

impl std::fmt::Display for LeaderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LeaderError::Decode(e) => write!(f, "bad packet: {e}"),
            LeaderError::WrongKind => f.write_str("the leader takes updates and page-in requests"),
            LeaderError::Store(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for LeaderError {}

impl From<StoreError> for LeaderError {
    fn from(e: StoreError) -> Self {
        LeaderError::Store(e)
    }
}

/// What the leader did, for the figures.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LeaderStats {
    /// Updates applied (one commit each).
    pub applied: u64,
    /// Records applied.
    pub records: u64,
    /// Duplicates acknowledged again.
    pub duplicates: u64,
    /// Page-ins made.
    pub page_ins: u64,
    /// Robot reboots seen.
    pub reboots: u64,
    /// Bytes of every reply.
    pub bytes: u64,
}

/// The team leader: the tile map, the robots' link states and the store.
#[derive(Debug)]
pub struct Leader<S: Store> {
    map: TileMap,
    robots: BTreeMap<u8, LinkState>,
    store: S,
    stats: LeaderStats,
}

impl<S: Store> Leader<S> {
    /// Start from what `store` holds (empty the first time).
    ///
    /// # Errors
    /// [`StoreError`] if the store cannot be read or holds a bad slot.
    pub fn open(mut store: S, frame: Frame, clamp: Clamp) -> Result<Self, StoreError> {
        let loaded = store.load()?;
        let mut map = TileMap::new(frame, clamp);
        for (r, k, t) in loaded.tiles {
            let n = t.archive.len();
            map.insert_robot_tile(r, k, t)
                .map_err(|_| StoreError::BadTile(r, k, n))?;
        }
        Ok(Leader {
            map,
            robots: loaded.robots.into_iter().collect(),
            store,
            stats: LeaderStats::default(),
        })
    }

    /// The team map and the slots.
    pub fn map(&self) -> &TileMap {
        &self.map
    }

    /// What the leader did since it was opened.
    pub fn stats(&self) -> LeaderStats {
        self.stats
    }

    /// The store (to reopen a leader on it: a restart).
    pub fn into_store(self) -> S {
        self.store
    }

    /// The store.
    pub fn store(&self) -> &S {
        &self.store
    }

    /// A robot's link state.
    pub fn link(&self, robot: u8) -> Option<LinkState> {
        self.robots.get(&robot).copied()
    }

    /// Take a packet's bytes; returns the reply's bytes, if any.
    ///
    /// # Errors
    /// [`LeaderError`]; nothing changed on a decode error.
    pub fn receive(&mut self, bytes: &[u8]) -> Result<Option<Vec<u8>>, LeaderError> {
        let packet = Packet::decode(bytes).map_err(LeaderError::Decode)?;
        let (robot, boot) = match &packet {
            Packet::Update { robot, boot, .. } | Packet::Want { robot, boot, .. } => {
                (*robot, *boot)
            }
            _ => return Err(LeaderError::WrongKind),
        };
        let mut dirty: Vec<TileKey> = Vec::new();
        let mut state = match self.robots.get(&robot) {
            Some(s) if boot < s.boot => return Ok(None),
            Some(s) if boot == s.boot => *s,
            known => {
                if known.is_some() {
                    dirty = self.map.fold_live(robot);
                }
                self.stats.reboots += 1;
                LinkState { boot, last: None }
            }
        };
        let reborn = self.robots.get(&robot) != Some(&state);
        let reply = match packet {
            Packet::Update { seq, records, .. } => {
                let fresh = state.last.is_none_or(|l| is_newer(seq, l));
                if fresh {
                    for r in &records {
                        dirty.push(self.map.apply(robot, r.kind, r.cell, r.value));
                    }
                    state.last = Some(seq);
                    self.commit(robot, state, &mut dirty)?;
                    self.stats.applied += 1;
                    self.stats.records += records.len() as u64;
                    Some(Packet::Ack { robot, boot, seq })
                } else {
                    if reborn {
                        self.commit(robot, state, &mut dirty)?;
                    }
                    if state.last == Some(seq) {
                        self.stats.duplicates += 1;
                        Some(Packet::Ack { robot, boot, seq })
                    } else {
                        None
                    }
                }
            }
            Packet::Want {
                corner,
                width,
                height,
                ..
            } => {
                if reborn {
                    self.commit(robot, state, &mut dirty)?;
                }
                let w = usize::from(width);
                let mut cells = Vec::new();
                for off in 0..w * usize::from(height) {
                    // off < 255²: the casts cannot wrap.
                    let c = CellIx::new(corner.x + (off % w) as i32, corner.y + (off / w) as i32);
                    let a = self.map.archive(robot, c);
                    if a != 0.5 {
                        cells.push((off as u16, a));
                    }
                }
                self.stats.page_ins += 1;
                Some(Packet::PageIn {
                    robot,
                    boot,
                    stamp: state.last,
                    corner,
                    width,
                    height,
                    cells,
                })
            }
            _ => None,
        };
        let bytes = reply.map(|p| p.encode());
        if let Some(b) = &bytes {
            self.stats.bytes += b.len() as u64;
        }
        Ok(bytes)
    }

    fn commit(
        &mut self,
        robot: u8,
        state: LinkState,
        dirty: &mut Vec<TileKey>,
    ) -> Result<(), StoreError> {
        dirty.sort_unstable();
        dirty.dedup();
        let tiles: Vec<_> = dirty
            .iter()
            .filter_map(|k| self.map.robot_tile(robot, *k).map(|t| (robot, *k, t)))
            .collect();
        self.store.commit(&[(robot, state)], &tiles)?;
        self.robots.insert(robot, state);
        Ok(())
    }
}
