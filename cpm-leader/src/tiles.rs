//! The leader's building-scale map: sparse tiles, per-robot slots, the
//! fused team map, and exports of any region.
//!
//! Memory is proportional to the ground the robots have reached: a tile of
//! [`TILE`] × [`TILE`] cells is allocated the first time a robot reports one
//! of its cells. Per tile it holds the team map (4 bytes a cell) and, per
//! robot that reported there, the robot's **slot** in two parts (9 bytes a
//! cell):
//!
//! - the **archive** `A`: evidence of the robot for the cell that the robot
//!   no longer holds (from visits that ended, or from before a reboot);
//! - the **live** value `V`: the robot's current value for the cell while the
//!   cell is in its window, and whether that value is **whole** (it already
//!   includes `A`, because `A` was paged in) or **fresh** (evidence from this
//!   visit only).
//!
//! The robot's own evidence for the cell is `A ⊕ V` (Eq. 6 of the two; `A`
//! is 0.5 whenever `V` is whole). The team cell is Eq. 6 over every robot's
//! `A` and `V`, clamped once into the map's bounds, computed in f64 by
//! [`cpm::exchange::team_probability`]. How the four kinds of record change
//! `A` and `V` is [`TileMap::apply`]; `docs/ROAMING.md` proves that this
//! counts every reading once.
//!
//! Costs: a tile is `4·4096 = 16 KiB` plus `9·4096 = 36 KiB` per robot that
//! reported in it; applying a record is a B-tree look-up (O(log tiles)), two
//! stores and one team cell recomputed over the tile's robots.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use cpm::exchange::team_probability;
use cpm::ros::MapMetaData;
use cpm::{Clamp, Error, GridView};
use cpm_tools::mapio::{self, MapIoError, ProbabilityMap};

use crate::frame::{CellIx, Frame, TILE, TILE_CELLS, TileKey};

/// What a record says about a cell of the robot's window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The cell is in the window; its value is this visit's evidence only
    /// (the robot started it from 0.5 and nothing was paged in). `V := m`.
    LiveFresh,
    /// The cell is in the window; its value includes everything the robot
    /// ever learnt about it (it was paged in). `A := 0.5, V := m`.
    LiveWhole,
    /// The cell left the window with this visit's evidence only:
    /// `A := A ⊕ m, V := 0.5`. Must be applied exactly once.
    LeaveFresh,
    /// The cell left the window with all the robot's evidence:
    /// `A := m, V := 0.5`.
    LeaveWhole,
}

/// One robot's slot over one tile. 9 bytes a cell (36 KiB).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotTile {
    /// `A`: evidence the robot no longer holds, per cell (row-major).
    pub archive: Vec<f32>,
    /// `V`: the robot's value while the cell is in its window, else 0.5.
    pub live: Vec<f32>,
    /// Whether `V` includes `A` (the cell was paged in).
    pub whole: Vec<bool>,
}

impl Default for RobotTile {
    fn default() -> Self {
        RobotTile {
            archive: vec![0.5; TILE_CELLS],
            live: vec![0.5; TILE_CELLS],
            whole: vec![false; TILE_CELLS],
        }
    }
}

impl RobotTile {
    /// Whether the tile holds no evidence at all.
    pub fn is_unknown(&self) -> bool {
        self.archive.iter().chain(&self.live).all(|&p| p == 0.5)
    }
}

/// One tile: the team map and the slots of the robots that reported there.
#[derive(Debug, Clone, Default)]
pub struct Tile {
    team: Vec<f32>,
    robots: BTreeMap<u8, RobotTile>,
}

/// The sparse tile map of the whole building.
#[derive(Debug, Clone)]
pub struct TileMap {
    frame: Frame,
    clamp: Clamp,
    tiles: BTreeMap<TileKey, Tile>,
}

/// Eq. 6 of two values of the same robot's evidence, clamped.
pub fn fuse2(a: f32, b: f32, clamp: &Clamp) -> f32 {
    clamp.held(team_probability([a, b]))
}

impl TileMap {
    /// An empty map in `frame`, its cells held in `clamp`.
    pub fn new(frame: Frame, clamp: Clamp) -> Self {
        TileMap {
            frame,
            clamp,
            tiles: BTreeMap::new(),
        }
    }

    /// The frame.
    pub fn frame(&self) -> Frame {
        self.frame
    }

    /// The clamp of the slots and of the team map.
    pub fn clamp(&self) -> Clamp {
        self.clamp
    }

    /// Tiles allocated.
    pub fn tiles(&self) -> usize {
        self.tiles.len()
    }

    /// Bytes the tiles hold (team map and slots), not counting the B-tree.
    pub fn bytes(&self) -> usize {
        self.tiles
            .values()
            .map(|t| 4 * TILE_CELLS + 9 * TILE_CELLS * t.robots.len())
            .sum()
    }

    /// Apply one record of `robot` about `cell` (see [`Kind`]); `value` is
    /// held in the clamp. Returns the tile it changed.
    pub fn apply(&mut self, robot: u8, kind: Kind, cell: CellIx, value: f32) -> TileKey {
        let clamp = self.clamp;
        let m = clamp.held(value);
        let (key, i) = cell.tile();
        let tile = self.tile_mut(key);
        let slot = tile.robots.entry(robot).or_default();
        if let (Some(a), Some(v), Some(w)) = (
            slot.archive.get_mut(i),
            slot.live.get_mut(i),
            slot.whole.get_mut(i),
        ) {
            match kind {
                Kind::LiveFresh => {
                    *v = m;
                    *w = false;
                }
                Kind::LiveWhole => {
                    *a = 0.5;
                    *v = m;
                    *w = true;
                }
                Kind::LeaveFresh => {
                    *a = fuse2(*a, m, &clamp);
                    *v = 0.5;
                    *w = false;
                }
                Kind::LeaveWhole => {
                    *a = m;
                    *v = 0.5;
                    *w = false;
                }
            }
        }
        refuse(tile, i, &clamp);
        key
    }

    /// A robot rebooted: what it held in its window is gone from it, so
    /// every live value of the robot moves into its archive (`A := V` if
    /// whole, else `A := A ⊕ V`; `V := 0.5`). Returns the tiles changed.
    /// The team map does not change (up to one f32 rounding per cell).
    pub fn fold_live(&mut self, robot: u8) -> Vec<TileKey> {
        let clamp = self.clamp;
        let mut changed = Vec::new();
        for (key, tile) in &mut self.tiles {
            let Some(slot) = tile.robots.get_mut(&robot) else {
                continue;
            };
            let mut any = false;
            for ((a, v), w) in slot
                .archive
                .iter_mut()
                .zip(slot.live.iter_mut())
                .zip(slot.whole.iter_mut())
            {
                if *v == 0.5 && !*w {
                    continue;
                }
                *a = if *w { *v } else { fuse2(*a, *v, &clamp) };
                *v = 0.5;
                *w = false;
                any = true;
            }
            if any {
                changed.push(*key);
                for i in 0..TILE_CELLS {
                    refuse(tile, i, &clamp);
                }
            }
        }
        changed
    }

    /// `A` of `robot` at `cell`: what a page-in hands back (0.5 where the
    /// robot never reported).
    pub fn archive(&self, robot: u8, cell: CellIx) -> f32 {
        let (key, i) = cell.tile();
        self.tiles
            .get(&key)
            .and_then(|t| t.robots.get(&robot))
            .and_then(|s| s.archive.get(i).copied())
            .unwrap_or(0.5)
    }

    /// The robot's own evidence at `cell`, `A ⊕ V`, clamped.
    pub fn slot(&self, robot: u8, cell: CellIx) -> f32 {
        let (key, i) = cell.tile();
        let Some(s) = self.tiles.get(&key).and_then(|t| t.robots.get(&robot)) else {
            return 0.5;
        };
        match (s.archive.get(i), s.live.get(i)) {
            (Some(&a), Some(&v)) => fuse2(a, v, &self.clamp),
            _ => 0.5,
        }
    }

    /// The team map at `cell` (0.5 where no robot reported).
    pub fn team(&self, cell: CellIx) -> f32 {
        let (key, i) = cell.tile();
        self.tiles
            .get(&key)
            .and_then(|t| t.team.get(i).copied())
            .unwrap_or(0.5)
    }

    /// The slot of `robot` over tile `key`, if it reported there.
    pub fn robot_tile(&self, robot: u8, key: TileKey) -> Option<&RobotTile> {
        self.tiles.get(&key).and_then(|t| t.robots.get(&robot))
    }

    /// Every (robot, tile) slot, in key order.
    pub fn robot_tiles(&self) -> impl Iterator<Item = (u8, TileKey, &RobotTile)> + '_ {
        self.tiles
            .iter()
            .flat_map(|(k, t)| t.robots.iter().map(move |(r, s)| (*r, *k, s)))
    }

    /// Put a stored slot back (loading from disk) and recompute the tile's
    /// team cells.
    ///
    /// # Errors
    /// [`Error::InvalidDimensions`] if a vector is not 4096 cells long.
    pub fn insert_robot_tile(
        &mut self,
        robot: u8,
        key: TileKey,
        slot: RobotTile,
    ) -> Result<(), Error> {
        if slot.archive.len() != TILE_CELLS
            || slot.live.len() != TILE_CELLS
            || slot.whole.len() != TILE_CELLS
        {
            return Err(Error::InvalidDimensions);
        }
        let clamp = self.clamp;
        let tile = self.tile_mut(key);
        tile.robots.insert(robot, slot);
        for i in 0..TILE_CELLS {
            refuse(tile, i, &clamp);
        }
        Ok(())
    }

    fn tile_mut(&mut self, key: TileKey) -> &mut Tile {
        self.tiles.entry(key).or_insert_with(|| Tile {
            team: vec![0.5; TILE_CELLS],
            robots: BTreeMap::new(),
        })
    }

    /// The smallest rectangle of cells holding every allocated tile:
    /// `(lower-left, width, height)`, or `None` for an empty map.
    pub fn extent(&self) -> Option<(CellIx, usize, usize)> {
        let x0 = self.tiles.keys().map(|k| k.x).min()?;
        let x1 = self.tiles.keys().map(|k| k.x).max()?;
        let y0 = self.tiles.keys().map(|k| k.y).min()?;
        let y1 = self.tiles.keys().map(|k| k.y).max()?;
        let t = TILE as i32;
        let w = usize::try_from((x1 - x0 + 1) * t).ok()?;
        let h = usize::try_from((y1 - y0 + 1) * t).ok()?;
        Some((CellIx::new(x0 * t, y0 * t), w, h))
    }

    /// The team map over `width × height` cells from `corner`, as a plain
    /// probability map (0.5 off the tiles). O(width · height).
    ///
    /// # Errors
    /// [`MapIoError::Format`] for an empty or too large region or a corner
    /// too far from the frame's origin.
    pub fn region(
        &self,
        corner: CellIx,
        width: usize,
        height: usize,
    ) -> Result<ProbabilityMap, MapIoError> {
        let geometry = self
            .frame
            .geometry_at(corner)
            .map_err(|_| MapIoError::Format("the region's corner is off the frame"))?;
        let mut map = ProbabilityMap::filled(width, height, geometry, 0.5)?;
        let (w, h) = (
            i32::try_from(width).map_err(|_| MapIoError::Format("region too wide"))?,
            i32::try_from(height).map_err(|_| MapIoError::Format("region too tall"))?,
        );
        for dy in 0..h {
            for dx in 0..w {
                let p = self.team(CellIx::new(corner.x + dx, corner.y + dy));
                if p != 0.5 {
                    // dx, dy are in range by construction.
                    map.set(dx as usize, dy as usize, p);
                }
            }
        }
        Ok(map)
    }

    /// The whole team map (every allocated tile) as a probability map.
    ///
    /// # Errors
    /// [`MapIoError::Format`] for an empty map.
    pub fn whole(&self) -> Result<ProbabilityMap, MapIoError> {
        let (c, w, h) = self
            .extent()
            .ok_or(MapIoError::Format("the team map is empty"))?;
        self.region(c, w, h)
    }

    /// Write a region as `dir/NAME.pgm` and `dir/NAME.yaml` (ROS
    /// `map_server`); returns their paths.
    ///
    /// # Errors
    /// As [`TileMap::region`] and [`mapio::write_ros_map`].
    pub fn write_map_server(
        &self,
        corner: CellIx,
        width: usize,
        height: usize,
        dir: &Path,
        name: &str,
    ) -> Result<(PathBuf, PathBuf), MapIoError> {
        mapio::write_ros_map(&self.region(corner, width, height)?, dir, name)
    }

    /// A region as a `nav_msgs/OccupancyGrid`: its metadata and its cells
    /// (row-major, 0..100 or -1 for unknown), through [`cpm::ros`].
    ///
    /// # Errors
    /// As [`TileMap::region`]; [`MapIoError::Format`] if the region does not
    /// fit a `cpm` grid.
    pub fn occupancy_grid(
        &self,
        corner: CellIx,
        width: usize,
        height: usize,
    ) -> Result<(MapMetaData, Vec<i8>), MapIoError> {
        let region = self.region(corner, width, height)?;
        let mut cells = Vec::with_capacity(width * height);
        for iy in 0..height {
            for ix in 0..width {
                cells.push(mapio::Occupancy::probability(&region, ix, iy).unwrap_or(0.5));
            }
        }
        let geometry = mapio::Occupancy::geometry(&region);
        let view = GridView::from_slice(&cells, width, height, geometry, self.clamp)
            .map_err(|_| MapIoError::Format("the region does not fit a cpm grid"))?;
        let mut out = vec![0i8; width * height];
        let (meta, _) = cpm::ros::occupancy_grid(&view, &mut out)
            .map_err(|_| MapIoError::Format("the region does not fit a cpm grid"))?;
        Ok((meta, out))
    }
}

/// Recompute team cell `i` of a tile: Eq. 6 over every robot's `A` and `V`,
/// clamped once.
fn refuse(tile: &mut Tile, i: usize, clamp: &Clamp) {
    let p = team_probability(tile.robots.values().flat_map(|s| {
        [
            s.archive.get(i).copied().unwrap_or(0.5),
            s.live.get(i).copied().unwrap_or(0.5),
        ]
    }));
    if let Some(t) = tile.team.get_mut(i) {
        *t = clamp.held(p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> TileMap {
        TileMap::new(Frame::new(0.1, 0.0, 0.0).unwrap(), Clamp::PAPER)
    }

    #[test]
    fn records_change_archive_and_live_as_documented() {
        let mut m = map();
        let c = CellIx::new(-3, 70);
        m.apply(1, Kind::LiveFresh, c, 0.8);
        assert_eq!(m.archive(1, c), 0.5);
        assert_eq!(m.team(c), 0.8);
        m.apply(1, Kind::LeaveFresh, c, 0.8);
        assert_eq!(m.archive(1, c), 0.8);
        // A second visit, fresh: both visits count.
        m.apply(1, Kind::LiveFresh, c, 0.8);
        assert!((m.team(c) - 16.0 / 17.0).abs() < 1e-6);
        m.apply(1, Kind::LeaveFresh, c, 0.8);
        assert!((m.archive(1, c) - 16.0 / 17.0).abs() < 1e-6);
        // A third visit paged in: the whole value replaces.
        m.apply(1, Kind::LiveWhole, c, 0.9);
        assert_eq!(m.archive(1, c), 0.5);
        assert_eq!(m.team(c), 0.9);
        m.apply(1, Kind::LeaveWhole, c, 0.9);
        assert_eq!(m.archive(1, c), 0.9);
        // Another robot: Eq. 6 over robots.
        m.apply(2, Kind::LiveFresh, c, 0.1);
        assert!((m.team(c) - 0.5).abs() < 1e-6);
        assert_eq!(m.tiles(), 1);
        // A reboot folds live values into the archive.
        m.apply(2, Kind::LiveFresh, CellIx::new(200, 0), 0.3);
        let before = m.team(CellIx::new(200, 0));
        assert_eq!(m.fold_live(2).len(), 2);
        assert_eq!(m.archive(2, CellIx::new(200, 0)), 0.3);
        assert_eq!(m.team(CellIx::new(200, 0)), before);
        assert_eq!(m.tiles(), 2);
    }

    #[test]
    fn exports_cover_the_tiles() {
        let mut m = map();
        m.apply(0, Kind::LiveFresh, CellIx::new(5, 6), 0.9);
        m.apply(0, Kind::LiveFresh, CellIx::new(-1, -1), 0.1);
        let (c, w, h) = m.extent().unwrap();
        assert_eq!((c, w, h), (CellIx::new(-64, -64), 128, 128));
        let r = m.whole().unwrap();
        assert_eq!(Occupancy::probability(&r, 69, 70), Some(0.9));
        let (meta, cells) = m.occupancy_grid(CellIx::new(0, 0), 10, 10).unwrap();
        assert_eq!((meta.width, meta.height), (10, 10));
        assert_eq!(cells[6 * 10 + 5], 90);
        assert_eq!(cells[0], -1);
        let dir = tempfile::tempdir().unwrap();
        let (pgm, yaml) = m.write_map_server(c, w, h, dir.path(), "team").unwrap();
        let back = mapio::read_ros_map(&yaml).unwrap();
        use mapio::Occupancy;
        assert!(pgm.exists());
        assert_eq!(back.map.width(), 128);
    }
}
