//! Walls kept: the cells ever occupied, in a bitmap of one bit per cell,
//! and how many of them are still occupied at the end.

use crate::mapio::{Class, Occupancy};

/// Cells that were ever occupied, and how many still are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WallsKept {
    /// Cells occupied after some scan.
    pub ever: usize,
    /// Of those, cells occupied at the end.
    pub kept: usize,
    /// Cells occupied at the end (all of them should be in `ever`).
    pub occupied: usize,
}

impl WallsKept {
    /// `kept / ever` (1 for a map that never had a wall).
    pub fn share(&self) -> f64 {
        if self.ever == 0 {
            1.0
        } else {
            self.kept as f64 / self.ever as f64
        }
    }
}

/// A bitmap of the cells that were ever occupied: one bit per cell.
#[derive(Debug, Clone)]
pub(super) struct EverOccupied {
    width: usize,
    height: usize,
    bits: Vec<u64>,
}

impl EverOccupied {
    pub(super) fn new(width: usize, height: usize) -> Self {
        EverOccupied {
            width,
            height,
            bits: vec![0; (width * height).div_ceil(64)],
        }
    }

    fn index(&self, ix: usize, iy: usize) -> Option<(usize, u64)> {
        (ix < self.width && iy < self.height).then(|| {
            let k = iy * self.width + ix;
            (k / 64, 1u64 << (k % 64))
        })
    }

    fn get(&self, ix: usize, iy: usize) -> bool {
        self.index(ix, iy)
            .and_then(|(w, b)| self.bits.get(w).map(|x| x & b != 0))
            .unwrap_or(false)
    }

    fn set(&mut self, ix: usize, iy: usize) {
        if let Some((w, b)) = self.index(ix, iy)
            && let Some(x) = self.bits.get_mut(w)
        {
            *x |= b;
        }
    }

    /// Mark every occupied cell within `half` cells of `(ix, iy)`.
    pub(super) fn mark_around(
        &mut self,
        (ix, iy): (usize, usize),
        half: usize,
        p: impl Fn(usize, usize) -> Option<f32>,
    ) {
        for y in iy.saturating_sub(half)..=iy.saturating_add(half).min(self.height - 1) {
            for x in ix.saturating_sub(half)..=ix.saturating_add(half).min(self.width - 1) {
                if !self.get(x, y)
                    && p(x, y).is_some_and(|p| Class::of_probability(p) == Class::Occupied)
                {
                    self.set(x, y);
                }
            }
        }
    }

    /// Count against the final map.
    pub(super) fn tally<M: Occupancy + ?Sized>(&self, map: &M) -> WallsKept {
        let mut w = WallsKept {
            ever: self.bits.iter().map(|b| b.count_ones() as usize).sum(),
            ..WallsKept::default()
        };
        for iy in 0..self.height {
            for ix in 0..self.width {
                if map
                    .probability(ix, iy)
                    .is_some_and(|p| Class::of_probability(p) == Class::Occupied)
                {
                    w.occupied += 1;
                    w.kept += usize::from(self.get(ix, iy));
                }
            }
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ever_occupied_bitmap() {
        let mut e = EverOccupied::new(70, 3);
        e.mark_around((1, 1), 1, |x, y| {
            Some(if x == 0 && y == 2 { 0.9 } else { 0.5 })
        });
        e.mark_around((69, 2), 2, |x, _| Some(if x == 68 { 0.7 } else { 0.1 }));
        assert!(e.get(0, 2) && !e.get(1, 1));
        assert!((0..3).all(|y| e.get(68, y)) && !e.get(69, 2));
        assert_eq!(e.bits.iter().map(|b| b.count_ones()).sum::<u32>(), 4);
        assert!(!e.get(70, 0) && !e.get(0, 3));
    }
}
