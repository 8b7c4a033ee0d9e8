//! The global cell frame all robots and the leader share, and its tiles.
//!
//! Cell `(x, y)` (signed: the frame has no edge) covers
//! `[ox + x·s, ox + (x+1)·s) × [oy + y·s, oy + (y+1)·s)` for the frame's cell
//! size `s` and origin `(ox, oy)`. Tiles are [`TILE`] × [`TILE`] cells;
//! tile `(tx, ty)` holds cells `x ∈ [64·tx, 64·tx + 63]`.

use cpm::{Error, Geometry};

/// Cells on a tile's side.
pub const TILE: usize = 64;
/// Cells in a tile.
pub const TILE_CELLS: usize = TILE * TILE;

/// A global cell index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CellIx {
    /// Column (x grows to the east).
    pub x: i32,
    /// Row (y grows to the north).
    pub y: i32,
}

impl CellIx {
    /// The cell `(x, y)`.
    pub const fn new(x: i32, y: i32) -> Self {
        CellIx { x, y }
    }

    /// The tile holding the cell and the cell's index in it (row-major).
    pub fn tile(self) -> (TileKey, usize) {
        let t = TILE as i32;
        let key = TileKey {
            x: self.x.div_euclid(t),
            y: self.y.div_euclid(t),
        };
        // rem_euclid is in [0, 64): the casts cannot wrap.
        let i = self.y.rem_euclid(t) as usize * TILE + self.x.rem_euclid(t) as usize;
        (key, i)
    }
}

/// A tile's index: tile `(tx, ty)` holds cells `64·tx ..= 64·tx + 63` in x.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TileKey {
    /// Tile column.
    pub x: i32,
    /// Tile row.
    pub y: i32,
}

impl TileKey {
    /// The global index of the tile's cell `i` (row-major, `i < 4096`).
    pub fn cell(self, i: usize) -> CellIx {
        let t = TILE as i32;
        // i % 64 and i / 64 for i < 4096 fit an i32.
        let (dx, dy) = ((i % TILE) as i32, (i / TILE % TILE) as i32);
        CellIx::new(self.x * t + dx, self.y * t + dy)
    }
}

/// The global frame: cell size and the corner of cell `(0, 0)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    geometry: Geometry,
}

impl Frame {
    /// A frame of `cell_size` metres with cell `(0, 0)`'s lower-left corner
    /// at `(origin_x, origin_y)`.
    ///
    /// # Errors
    /// As [`Geometry::new`].
    pub const fn new(cell_size: f32, origin_x: f32, origin_y: f32) -> Result<Self, Error> {
        match Geometry::new(cell_size, origin_x, origin_y) {
            Ok(geometry) => Ok(Frame { geometry }),
            Err(e) => Err(e),
        }
    }

    /// The lattice geometry: cell size and the corner of cell `(0, 0)`
    /// (what a [`cpm::RollingGrid`] takes).
    pub const fn lattice(&self) -> Geometry {
        self.geometry
    }

    /// The cell size in metres.
    pub const fn cell_size(&self) -> f32 {
        self.geometry.cell_size()
    }

    /// The geometry of a grid whose lower-left cell is `corner`.
    ///
    /// # Errors
    /// As [`Geometry::new`] (a corner too far from the origin).
    pub fn geometry_at(&self, corner: CellIx) -> Result<Geometry, Error> {
        let s = self.geometry.cell_size();
        Geometry::new(
            s,
            self.geometry.origin_x() + corner.x as f32 * s,
            self.geometry.origin_y() + corner.y as f32 * s,
        )
    }

    /// The cell holding the point `(x, y)` (metres).
    pub fn cell_of(&self, x: f32, y: f32) -> CellIx {
        let s = self.geometry.cell_size();
        // Saturating float-to-int casts: a point beyond ±2³¹ cells lands on
        // the frame's last cell.
        CellIx::new(
            ((x - self.geometry.origin_x()) / s).floor() as i32,
            ((y - self.geometry.origin_y()) / s).floor() as i32,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_negative_cells() {
        for (x, y) in [(0, 0), (63, 0), (64, 1), (-1, -1), (-64, -65), (1000, -3)] {
            let c = CellIx::new(x, y);
            let (k, i) = c.tile();
            assert!(i < TILE_CELLS);
            assert_eq!(k.cell(i), c);
        }
        assert_eq!(CellIx::new(-1, 0).tile().0, TileKey { x: -1, y: 0 });
    }
}
