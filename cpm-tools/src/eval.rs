//! The occupied-cell F1 score of a map against a published picture of it.
//!
//! The published maps of the shared CARMEN logs are plain pictures: no
//! resolution, no origin. To compare a map with one, this module finds the
//! picture's scale and offset by search, then scores.
//!
//! # The picture
//!
//! [`Reference::open`] decodes a PNG of any color type and depth (16-bit
//! is reduced to 8, palettes expanded), takes each pixel's gray level as
//! the mean of its color channels and calls it occupied below
//! [`OCCUPIED_BELOW`], free above [`FREE_ABOVE`], unknown between (and
//! where the alpha channel is below half).
//!
//! # The score
//!
//! A world point `(x, y)` falls in pixel `(u, v) = ((x − ox) / s, (oy − y)
//! / s)` for a [`Fit`] of scale `s` (metres per pixel) and offset `(ox,
//! oy)`, the world position of the picture's top-left corner (x right, y
//! up, no rotation). The map's occupied cells (`p` above `map_server`'s
//! 0.65, as written by [`crate::mapio`]) are projected to pixels, merged
//! per pixel, and
//!
//! - precision = share of those pixels with an occupied picture pixel
//!   within one pixel (the 3 × 3 block around it);
//! - recall = share of the picture's occupied pixels with a map pixel
//!   within one pixel;
//! - F1 = 2 · precision · recall / (precision + recall).
//!
//! "Within one cell" is one *picture* pixel because the picture is the
//! coarser of the two (about 0.3 m per pixel for the shared logs).
//!
//! # The search ([`fit`])
//!
//! 1. A first guess matches boxes: the box from the 2nd to the 98th
//!    percentile of the picture's occupied pixels against the same box of
//!    the map's occupied cells gives a scale and an offset (percentiles,
//!    because a map from 30 m beams reaches farther than the picture).
//! 2. For each scale from 0.80 to 1.20 times the guess in steps of 1 %, the
//!    integer pixel shift within ±12 pixels of the guessed offset with the
//!    highest F1 is found by exhaustive search.
//! 3. Around the best (scale, shift), scale in steps of 0.25 % (±1 %) and
//!    offset in quarter-pixel steps (±1 pixel) are searched for the highest
//!    F1 itself.
//!
//! [`fit`] assumes no rotation and no mirror. It costs about
//! `41 · 625 · (n + m)` lookups for `n` occupied map pixels and `m`
//! occupied picture pixels (step 2), then `9 · 81` more scores.
//!
//! # With rotation ([`fit_rotated`])
//!
//! A map drawn in another frame than the picture's scores near zero at
//! every scale and offset, so [`fit_rotated`] searches the rotation too:
//!
//! 1. the orientation of the walls around each occupied cell (the principal
//!    axis of the occupied cells within 4 cells, or pixels, weighted by how
//!    line-like they are) is histogrammed modulo 90° in 1° bins, for the map
//!    and for the picture; the circular cross-correlation's peak is the
//!    rotation modulo 90°;
//! 2. the four rotations it leaves (`+ k · 90°`) each get [`fit`]'s scale
//!    and offset search on every fourth scale (11 of 41); the best gets
//!    the full search;
//! 3. the rotation is refined by ±1° in 0.25° steps about the map's centre,
//!    each with a small scale and offset search (±0.25 %, ±½ pixel), the
//!    best with step 3's full one.
//!
//! It costs about twice [`fit`]. Buildings whose walls share no
//! dominant direction give a flat histogram; the four candidates still
//! cover their quarter-turns, and a rotation between them is missed: a low
//! F1 after [`fit_rotated`] says the placement was not found, not that the
//! map is bad.
//!
//! # Free space ([`free_agreement`], [`free_space`])
//!
//! Both free-space scores start from one tally: at a placement, each map
//! cell belongs to the picture pixel its centre falls in (turned by the
//! fit's rotation, as for the occupied score), and each pixel counts its
//! cells, its free cells (`p` below `map_server`'s 0.196) and whether any
//! is occupied (exact pixels, no tolerance: free space is an area, not a
//! line). They differ in what makes a pixel the map's free pixel and in
//! what they report:
//!
//! - [`free_agreement`] (the `cpm-replay --reference` score) takes every
//!   pixel that holds *any* free cell, also one outside the picture or one
//!   that holds occupied cells too: precision is the share of those pixels
//!   that the picture calls free, recall the share of the picture's free
//!   pixels among them, and F1. A pixel that straddles a wall holds free
//!   map cells and a dark picture pixel, so precision stays below 1 on a
//!   perfect map.
//! - [`free_space`] (the score of `docs/REALDATA.md`) asks what a planner
//!   reading the map would be told: a pixel is *called free* when none of
//!   its cells is occupied and at least half of them are free. It reports
//!   the share of the picture's free pixels called free (a recall under
//!   the stricter rule) and the share of its occupied pixels called free
//!   (walls a planner would drive into), not a precision.
//!
//! So a pixel with one free and one occupied cell counts for
//! [`free_agreement`] and not for [`free_space`]; [`free_space`]'s share
//! of free pixels called free is at most [`free_agreement`]'s recall.

use std::fmt;
use std::path::Path;

use crate::mapio::{Class, Occupancy};

/// Picture gray levels below this are occupied. The shared pictures draw
/// unknown as gray 230, free as white and walls in shades from 96 to 229
/// (ACES: none darker than 96; the walls were drawn at a finer resolution
/// and averaged down), so "occupied" is "clearly darker than unknown".
pub const OCCUPIED_BELOW: u8 = 215;
/// Picture gray levels above this are free.
pub const FREE_ABOVE: u8 = 240;

/// Why a picture could not be used.
#[derive(Debug)]
#[non_exhaustive]
pub enum EvalError {
    /// The file could not be read.
    Io(std::io::Error),
    /// The PNG could not be decoded.
    Png(String),
    /// The picture or the map has no occupied or no known cell to align.
    NothingToAlign,
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EvalError::Io(e) => write!(f, "cannot read the picture: {e}"),
            EvalError::Png(e) => write!(f, "cannot decode the picture: {e}"),
            EvalError::NothingToAlign => {
                f.write_str("the picture or the map has nothing known to align")
            }
        }
    }
}

impl std::error::Error for EvalError {}

/// A published map picture, classified per pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    width: usize,
    height: usize,
    /// Top row first.
    class: Vec<Class>,
}

impl Reference {
    /// Decode a PNG file.
    ///
    /// # Errors
    /// [`EvalError::Io`], [`EvalError::Png`].
    pub fn open(path: &Path) -> Result<Self, EvalError> {
        let file = std::io::BufReader::new(std::fs::File::open(path).map_err(EvalError::Io)?);
        let mut decoder = png::Decoder::new(file);
        decoder.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = decoder
            .read_info()
            .map_err(|e| EvalError::Png(e.to_string()))?;
        let size = reader
            .output_buffer_size()
            .ok_or(EvalError::Png("image too large".into()))?;
        let mut buf = vec![0u8; size];
        let info = reader
            .next_frame(&mut buf)
            .map_err(|e| EvalError::Png(e.to_string()))?;
        let (color, alpha) = match info.color_type {
            png::ColorType::Grayscale => (1, false),
            png::ColorType::GrayscaleAlpha => (1, true),
            png::ColorType::Rgb => (3, false),
            png::ColorType::Rgba => (3, true),
            png::ColorType::Indexed => return Err(EvalError::Png("palette not expanded".into())),
        };
        let per_pixel = color + usize::from(alpha);
        let (width, height) = (info.width as usize, info.height as usize);
        let mut class = Vec::with_capacity(width * height);
        for row in buf.chunks(info.line_size).take(height) {
            for px in row.chunks_exact(per_pixel).take(width) {
                let sum: u32 = px.iter().take(color).map(|&c| u32::from(c)).sum();
                let gray = u8::try_from(sum / color as u32).unwrap_or(u8::MAX);
                let transparent = alpha && px.get(color).is_some_and(|&a| a < 128);
                class.push(if transparent {
                    Class::Unknown
                } else {
                    Reference::classify(gray)
                });
            }
        }
        class.resize(width * height, Class::Unknown);
        Ok(Reference {
            width,
            height,
            class,
        })
    }

    /// A picture from classes, top row first (`class.len()` should be
    /// `width · height`: missing pixels read as unknown, extra ones are
    /// dropped).
    pub fn from_classes(width: usize, height: usize, mut class: Vec<Class>) -> Self {
        class.resize(width.saturating_mul(height), Class::Unknown);
        Reference {
            width,
            height,
            class,
        }
    }

    /// The class of a gray level.
    pub fn classify(gray: u8) -> Class {
        if gray < OCCUPIED_BELOW {
            Class::Occupied
        } else if gray > FREE_ABOVE {
            Class::Free
        } else {
            Class::Unknown
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The class of pixel `(u, v)` (`v = 0` is the top row).
    pub fn class(&self, u: i64, v: i64) -> Class {
        match (usize::try_from(u), usize::try_from(v)) {
            (Ok(u), Ok(v)) if u < self.width && v < self.height => self
                .class
                .get(v * self.width + u)
                .copied()
                .unwrap_or(Class::Unknown),
            _ => Class::Unknown,
        }
    }

    fn pixels(&self, want: fn(Class) -> bool) -> impl Iterator<Item = (i64, i64)> + '_ {
        self.class
            .iter()
            .enumerate()
            .filter(move |&(_, &c)| want(c))
            .map(|(k, _)| ((k % self.width) as i64, (k / self.width) as i64))
    }
}

/// Where a picture lies in the world: a world point is turned by
/// `rotation` about the world's origin, then scaled and offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Metres per pixel.
    pub scale: f64,
    /// World x of the picture's left edge (in the turned frame).
    pub offset_x: f64,
    /// World y of the picture's top edge (in the turned frame).
    pub offset_y: f64,
    /// Radians, counter-clockwise, by which the map is turned onto the
    /// picture (0: [`fit`]'s assumption).
    pub rotation: f64,
}

/// Agreement of free space at a placement ([`free_agreement`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FreeScore {
    /// Share of the map's free pixels that the picture calls free.
    pub precision: f64,
    /// Share of the picture's free pixels that the map calls free.
    pub recall: f64,
    /// Their harmonic mean.
    pub f1: f64,
    /// Pixels holding a free map cell (also outside the picture).
    pub map_pixels: usize,
    /// Free picture pixels.
    pub reference_pixels: usize,
}

/// Precision, recall and F1 of occupied cells.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Score {
    /// Share of the map's occupied pixels that the picture confirms.
    pub precision: f64,
    /// Share of the picture's occupied pixels that the map has.
    pub recall: f64,
    /// Their harmonic mean.
    pub f1: f64,
    /// Occupied map pixels.
    pub map_pixels: usize,
    /// Occupied picture pixels.
    pub reference_pixels: usize,
    /// Occupied map pixels exactly on an occupied picture pixel (a tie
    /// breaker of the search).
    pub exact_hits: usize,
}

/// World centres of a map's cells of one kind.
fn cells<M: Occupancy + ?Sized>(map: &M, want: fn(Class) -> bool) -> Vec<(f64, f64)> {
    let g = map.geometry();
    let cs = f64::from(g.cell_size());
    let mut out = Vec::new();
    for iy in 0..map.height() {
        for ix in 0..map.width() {
            if map
                .probability(ix, iy)
                .is_some_and(|p| want(Class::of_probability(p)))
            {
                out.push((
                    f64::from(g.origin_x()) + (ix as f64 + 0.5) * cs,
                    f64::from(g.origin_y()) + (iy as f64 + 0.5) * cs,
                ));
            }
        }
    }
    out
}

/// `points` turned by `angle` radians about the origin.
fn rotate(points: &[(f64, f64)], angle: f64) -> Vec<(f64, f64)> {
    let (s, c) = angle.sin_cos();
    points
        .iter()
        .map(|&(x, y)| (c * x - s * y, s * x + c * y))
        .collect()
}

fn project(points: &[(f64, f64)], fit: &Fit) -> Vec<(i64, i64)> {
    let turned;
    let points = if fit.rotation == 0.0 {
        points
    } else {
        turned = rotate(points, fit.rotation);
        &turned
    };
    let mut px: Vec<(i64, i64)> = points
        .iter()
        .map(|&(x, y)| {
            (
                ((x - fit.offset_x) / fit.scale).floor() as i64,
                ((fit.offset_y - y) / fit.scale).floor() as i64,
            )
        })
        .collect();
    px.sort_unstable();
    px.dedup();
    px
}

/// A dense boolean raster over a window of pixel coordinates.
struct Raster {
    u0: i64,
    v0: i64,
    w: i64,
    h: i64,
    bits: Vec<bool>,
}

impl Raster {
    /// The pixels within one pixel (3 × 3) of any of `px`.
    fn dilated(px: &[(i64, i64)]) -> Raster {
        let (mut u0, mut v0, mut u1, mut v1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for &(u, v) in px {
            (u0, v0, u1, v1) = (u0.min(u), v0.min(v), u1.max(u), v1.max(v));
        }
        if px.is_empty() {
            return Raster {
                u0: 0,
                v0: 0,
                w: 0,
                h: 0,
                bits: Vec::new(),
            };
        }
        let (u0, v0) = (u0 - 1, v0 - 1);
        let (w, h) = (u1 - u0 + 2, v1 - v0 + 2);
        let mut r = Raster {
            u0,
            v0,
            w,
            h,
            bits: vec![false; (w * h).max(0) as usize],
        };
        for &(u, v) in px {
            for dv in -1..=1 {
                for du in -1..=1 {
                    r.set(u + du, v + dv);
                }
            }
        }
        r
    }

    fn index(&self, u: i64, v: i64) -> Option<usize> {
        let (a, b) = (u - self.u0, v - self.v0);
        (a >= 0 && b >= 0 && a < self.w && b < self.h).then(|| (b * self.w + a) as usize)
    }

    fn set(&mut self, u: i64, v: i64) {
        if let Some(b) = self.index(u, v).and_then(|i| self.bits.get_mut(i)) {
            *b = true;
        }
    }

    fn get(&self, u: i64, v: i64) -> bool {
        self.index(u, v)
            .and_then(|i| self.bits.get(i).copied())
            .unwrap_or(false)
    }
}

/// The picture's occupied pixels and their dilation, computed once.
struct Target {
    pixels: Vec<(i64, i64)>,
    near: Raster,
    exact: Raster,
}

impl Target {
    fn new(reference: &Reference) -> Self {
        let pixels: Vec<(i64, i64)> = reference.pixels(|c| c == Class::Occupied).collect();
        let near = Raster::dilated(&pixels);
        let mut exact = Raster::dilated(&pixels);
        exact.bits.fill(false);
        for &(u, v) in &pixels {
            exact.set(u, v);
        }
        Target {
            pixels,
            near,
            exact,
        }
    }

    /// The score of map pixels `ours` shifted by `(du, dv)`.
    fn score(&self, ours: &[(i64, i64)], ours_near: &Raster, (du, dv): (i64, i64)) -> Score {
        let mut tp_map = 0;
        let mut exact = 0;
        for &(u, v) in ours {
            if self.near.get(u + du, v + dv) {
                tp_map += 1;
                exact += usize::from(self.exact.get(u + du, v + dv));
            }
        }
        let tp_ref = self
            .pixels
            .iter()
            .filter(|&&(u, v)| ours_near.get(u - du, v - dv))
            .count();
        let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        let precision = ratio(tp_map, ours.len());
        let recall = ratio(tp_ref, self.pixels.len());
        let f1 = if precision + recall > 0.0 {
            2.0 * precision * recall / (precision + recall)
        } else {
            0.0
        };
        Score {
            precision,
            recall,
            f1,
            map_pixels: ours.len(),
            reference_pixels: self.pixels.len(),
            exact_hits: exact,
        }
    }
}

/// Whether `a` beats `b`: a higher F1, or the same F1 with more map pixels
/// exactly on a picture pixel (the tolerance of one pixel makes F1 flat
/// over a small range of scales and offsets).
fn better(a: &Score, b: &Score) -> bool {
    a.f1 > b.f1 + 1e-12 || ((a.f1 - b.f1).abs() <= 1e-12 && a.exact_hits > b.exact_hits)
}

fn score_pixels(target: &Target, ours: &[(i64, i64)]) -> Score {
    target.score(ours, &Raster::dilated(ours), (0, 0))
}

/// The score of `map` against `reference` placed by `fit`.
pub fn score<M: Occupancy + ?Sized>(reference: &Reference, map: &M, fit: &Fit) -> Score {
    let occupied = cells(map, |c| c == Class::Occupied);
    score_pixels(&Target::new(reference), &project(&occupied, fit))
}

/// What a map holds in each pixel of the picture at a placement: the part
/// [`free_agreement`] and [`free_space`] share.
#[derive(Debug, Clone, Copy, Default)]
struct PixelCells {
    /// Map cells whose centres fall in the pixel.
    cells: u32,
    /// Of those, the free ones (`p` below `map_server`'s 0.196).
    free: u32,
    /// Whether any of them is occupied (`p` above 0.65).
    occupied: bool,
}

/// The map's cells tallied per picture pixel at `fit` (a cell belongs to
/// the pixel its centre falls in, turned by the fit's rotation as
/// [`score`] turns it), and the number of pixels outside the picture that
/// hold a free cell. One pass over the map's cells; one [`PixelCells`]
/// (12 bytes) per picture pixel.
fn tally<M: Occupancy + ?Sized>(
    reference: &Reference,
    map: &M,
    fit: &Fit,
) -> (Vec<PixelCells>, usize) {
    let (w, h) = (reference.width, reference.height);
    let mut pixels = vec![PixelCells::default(); w * h];
    let mut free_outside: Vec<(i64, i64)> = Vec::new();
    let g = map.geometry();
    let cs = f64::from(g.cell_size());
    let (sin, cos) = fit.rotation.sin_cos();
    for iy in 0..map.height() {
        let y = f64::from(g.origin_y()) + (iy as f64 + 0.5) * cs;
        for ix in 0..map.width() {
            let x = f64::from(g.origin_x()) + (ix as f64 + 0.5) * cs;
            // As `project`: no rotation is no arithmetic.
            let (x, y) = if fit.rotation == 0.0 {
                (x, y)
            } else {
                (cos * x - sin * y, sin * x + cos * y)
            };
            let u = ((x - fit.offset_x) / fit.scale).floor() as i64;
            let v = ((fit.offset_y - y) / fit.scale).floor() as i64;
            let class = map
                .probability(ix, iy)
                .map_or(Class::Unknown, Class::of_probability);
            let inside = match (usize::try_from(u), usize::try_from(v)) {
                (Ok(u), Ok(v)) if u < w && v < h => pixels.get_mut(v * w + u),
                _ => None,
            };
            match inside {
                Some(px) => {
                    px.cells += 1;
                    px.free += u32::from(class == Class::Free);
                    px.occupied |= class == Class::Occupied;
                }
                None if class == Class::Free => free_outside.push((u, v)),
                None => {}
            }
        }
    }
    free_outside.sort_unstable();
    free_outside.dedup();
    (pixels, free_outside.len())
}

/// The agreement of `map`'s free space with `reference`'s at `fit`:
/// precision and recall of the pixels that hold *any* free map cell (see
/// the module docs; [`free_space`] asks more of a pixel). Cost: one pass
/// over the map's cells and one over the picture's pixels.
pub fn free_agreement<M: Occupancy + ?Sized>(
    reference: &Reference,
    map: &M,
    fit: &Fit,
) -> FreeScore {
    let (pixels, free_outside) = tally(reference, map, fit);
    let (mut ours, mut theirs, mut both) = (free_outside, 0usize, 0usize);
    for (px, &class) in pixels.iter().zip(&reference.class) {
        let map_free = px.free > 0;
        let picture_free = class == Class::Free;
        ours += usize::from(map_free);
        theirs += usize::from(picture_free);
        both += usize::from(map_free && picture_free);
    }
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    let (precision, recall) = (ratio(both, ours), ratio(both, theirs));
    FreeScore {
        precision,
        recall,
        f1: if precision + recall > 0.0 {
            2.0 * precision * recall / (precision + recall)
        } else {
            0.0
        },
        map_pixels: ours,
        reference_pixels: theirs,
    }
}

/// How a map treats the picture's free and occupied pixels: what a planner
/// reading the map at `map_server`'s thresholds would be told.
///
/// A picture pixel is *called occupied* if any map cell whose centre lies in
/// it (at the fit's rotation too) is occupied (`p` above 0.65), else *called
/// free* if at least half of those cells are free (`p` below 0.196), else
/// unknown ([`free_agreement`] counts a pixel with any free cell: see the
/// module docs). Cost: one pass over the map's cells and one over the
/// picture's pixels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FreeSpace {
    /// Share of the picture's free pixels the map calls free.
    pub free_called_free: f64,
    /// Share of the picture's occupied pixels the map calls free (a wall a
    /// planner would drive into).
    pub occupied_called_free: f64,
    /// The picture's free pixels.
    pub reference_free: usize,
    /// The picture's occupied pixels.
    pub reference_occupied: usize,
}

/// The [`FreeSpace`] score of `map` against `reference` placed by `fit`.
pub fn free_space<M: Occupancy + ?Sized>(reference: &Reference, map: &M, fit: &Fit) -> FreeSpace {
    let (pixels, _) = tally(reference, map, fit);
    let mut out = FreeSpace::default();
    let (mut ff, mut of) = (0usize, 0usize);
    for (px, &class) in pixels.iter().zip(&reference.class) {
        let called_free = !px.occupied && px.cells > 0 && 2 * px.free >= px.cells;
        match class {
            Class::Free => {
                out.reference_free += 1;
                ff += usize::from(called_free);
            }
            Class::Occupied => {
                out.reference_occupied += 1;
                of += usize::from(called_free);
            }
            Class::Unknown => {}
        }
    }
    let ratio = |a: usize, b: usize| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    out.free_called_free = ratio(ff, out.reference_free);
    out.occupied_called_free = ratio(of, out.reference_occupied);
    out
}

/// The box from the 2nd to the 98th percentile of each coordinate: the
/// extent of the walls, blind to a few stray cells at the end of long beams.
fn robust_box(points: &[(f64, f64)]) -> Option<[f64; 4]> {
    if points.is_empty() {
        return None;
    }
    let quantiles = |mut v: Vec<f64>| {
        v.sort_unstable_by(f64::total_cmp);
        let at = |q: f64| {
            let i = ((v.len() - 1) as f64 * q).round() as usize;
            v.get(i).copied().unwrap_or(0.0)
        };
        (at(0.02), at(0.98))
    };
    let (x0, x1) = quantiles(points.iter().map(|p| p.0).collect());
    let (y0, y1) = quantiles(points.iter().map(|p| p.1).collect());
    Some([x0, y0, x1, y1])
}

/// Find the picture's scale and offset that best match `map` (see the
/// module docs) and score it there.
///
/// # Errors
/// [`EvalError::NothingToAlign`] if the picture or the map has no known or
/// no occupied cell.
pub fn fit<M: Occupancy + ?Sized>(
    reference: &Reference,
    map: &M,
) -> Result<(Fit, Score), EvalError> {
    let occupied = cells(map, |c| c == Class::Occupied);
    fit_points(reference, &Target::new(reference), &occupied, 0.0, 1)
}

/// [`fit`] at a given rotation (radians).
///
/// # Errors
/// As [`fit`].
pub fn fit_at<M: Occupancy + ?Sized>(
    reference: &Reference,
    map: &M,
    rotation: f64,
) -> Result<(Fit, Score), EvalError> {
    let occupied = cells(map, |c| c == Class::Occupied);
    fit_points(reference, &Target::new(reference), &occupied, rotation, 1)
}

/// [`fit`] over rotations too (see the module docs).
///
/// # Errors
/// As [`fit`].
pub fn fit_rotated<M: Occupancy + ?Sized>(
    reference: &Reference,
    map: &M,
) -> Result<(Fit, Score), EvalError> {
    let occupied = cells(map, |c| c == Class::Occupied);
    let target = Target::new(reference);
    let cs = f64::from(map.geometry().cell_size());
    let ours = orientations(&occupied, cs);
    let ref_pts: Vec<(f64, f64)> = target
        .pixels
        .iter()
        .map(|&(u, v)| (u as f64, -(v as f64)))
        .collect();
    let theirs = orientations(&ref_pts, 1.0);
    let base = best_shift(&ours, &theirs).to_radians();
    // The quarter-turns compared on every fourth scale, the best one
    // searched in full.
    let mut best: Option<(Fit, Score)> = None;
    for k in 0..4 {
        let angle = base + f64::from(k) * std::f64::consts::FRAC_PI_2;
        let found = fit_points(reference, &target, &occupied, angle, 4)?;
        if best.as_ref().is_none_or(|b| better(&found.1, &b.1)) {
            best = Some(found);
        }
    }
    let turn = best.ok_or(EvalError::NothingToAlign)?.0.rotation;
    let (coarse, mut top) = fit_points(reference, &target, &occupied, turn, 1)?;
    let mut top_fit = coarse;
    // A turn by δ about the map's centre `c` moves it by R(a + δ)c − R(a)c:
    // the offset follows, so that a small search around it suffices.
    let [x0, y0, x1, y1] = robust_box(&occupied).ok_or(EvalError::NothingToAlign)?;
    let c = [(0.5 * (x0 + x1), 0.5 * (y0 + y1))];
    let at = |a: f64| rotate(&c, a).first().copied().unwrap_or((0.0, 0.0));
    let c0 = at(coarse.rotation);
    for k in -4..=4 {
        if k == 0 {
            continue;
        }
        let angle = coarse.rotation + (0.25 * f64::from(k)).to_radians();
        let turned = rotate(&occupied, angle);
        let ck = at(angle);
        let start = Fit {
            offset_x: coarse.offset_x + (ck.0 - c0.0),
            offset_y: coarse.offset_y + (ck.1 - c0.1),
            rotation: 0.0,
            ..coarse
        };
        let here = score_pixels(&target, &project(&turned, &start));
        let (f, sc) = refine(&target, &turned, (start, here), 1, 2);
        if better(&sc, &top) {
            top = sc;
            top_fit = Fit {
                rotation: angle,
                ..f
            };
        }
    }
    if top_fit.rotation != coarse.rotation {
        let turned = rotate(&occupied, top_fit.rotation);
        let start = Fit {
            rotation: 0.0,
            ..top_fit
        };
        let (f, sc) = refine(&target, &turned, (start, top), 4, 4);
        top_fit = Fit {
            rotation: top_fit.rotation,
            ..f
        };
        top = sc;
    }
    Ok((top_fit, top))
}

/// Histogram (90 bins of 1°) of the wall directions modulo 90° around each
/// point, the points on a lattice of spacing `step`.
fn orientations(points: &[(f64, f64)], step: f64) -> [f64; 90] {
    use std::collections::HashSet;
    const R: i64 = 4;
    let cells: HashSet<(i64, i64)> = points
        .iter()
        .map(|&(x, y)| ((x / step).floor() as i64, (y / step).floor() as i64))
        .collect();
    let mut hist = [0.0f64; 90];
    for &(cx, cy) in &cells {
        let (mut n, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for dy in -R..=R {
            for dx in -R..=R {
                if dx * dx + dy * dy <= R * R && cells.contains(&(cx + dx, cy + dy)) {
                    let (x, y) = (dx as f64, dy as f64);
                    n += 1.0;
                    sx += x;
                    sy += y;
                    sxx += x * x;
                    sxy += x * y;
                    syy += y * y;
                }
            }
        }
        if n < 3.0 {
            continue;
        }
        let (mx, my) = (sx / n, sy / n);
        let (a, b, c) = (sxx / n - mx * mx, sxy / n - mx * my, syy / n - my * my);
        let spread = a + c;
        if spread <= 0.0 {
            continue;
        }
        let line = ((a - c).powi(2) + 4.0 * b * b).sqrt() / spread;
        let angle = 0.5 * (2.0 * b).atan2(a - c);
        let deg = angle.to_degrees().rem_euclid(90.0);
        let bin = (deg.floor() as usize).min(89);
        if let Some(h) = hist.get_mut(bin) {
            *h += line;
        }
    }
    hist
}

/// The rotation (degrees, in [0, 90)) that best turns histogram `ours`
/// onto `theirs`, by circular cross-correlation (smoothed over ±2 bins).
fn best_shift(ours: &[f64; 90], theirs: &[f64; 90]) -> f64 {
    let smooth = |h: &[f64; 90]| {
        let mut out = [0.0; 90];
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..5)
                .map(|k| h.get((i + 88 + k) % 90).copied().unwrap_or(0.0))
                .sum();
        }
        out
    };
    let (a, b) = (smooth(ours), smooth(theirs));
    let mut best = (0usize, f64::MIN);
    for shift in 0..90 {
        let c: f64 = (0..90)
            .map(|i| {
                a.get(i).copied().unwrap_or(0.0) * b.get((i + shift) % 90).copied().unwrap_or(0.0)
            })
            .sum();
        if c > best.1 {
            best = (shift, c);
        }
    }
    best.0 as f64
}

/// [`fit`]'s search on world points turned by `rotation` (the returned
/// [`Fit`] carries it), on every `stride`-th coarse scale.
fn fit_points(
    reference: &Reference,
    target: &Target,
    occupied: &[(f64, f64)],
    rotation: f64,
    stride: usize,
) -> Result<(Fit, Score), EvalError> {
    let turned;
    let occupied = if rotation == 0.0 {
        occupied
    } else {
        turned = rotate(occupied, rotation);
        &turned
    };
    let ref_occupied: Vec<(f64, f64)> = reference
        .pixels(|c| c == Class::Occupied)
        .map(|(u, v)| (u as f64 + 0.5, v as f64 + 0.5))
        .collect();
    let [u0, v0, u1, v1] = robust_box(&ref_occupied).ok_or(EvalError::NothingToAlign)?;
    let [x0, y0, x1, y1] = robust_box(occupied).ok_or(EvalError::NothingToAlign)?;
    if u1 <= u0 || v1 <= v0 || x1 <= x0 || y1 <= y0 {
        return Err(EvalError::NothingToAlign);
    }
    let guess = 0.5 * ((x1 - x0) / (u1 - u0) + (y1 - y0) / (v1 - v0));
    // Centre the boxes on each other.
    let centre = |s: f64| Fit {
        scale: s,
        offset_x: 0.5 * (x0 + x1) - 0.5 * (u0 + u1) * s,
        offset_y: 0.5 * (y0 + y1) + 0.5 * (v0 + v1) * s,
        rotation: 0.0,
    };

    // Step 2: coarse scales, integer shifts.
    const SHIFT: i64 = 12;
    let mut best = (centre(guess), Score::default());
    for k in (-20..=20).step_by(stride.max(1)) {
        let s = guess * (1.0 + 0.01 * f64::from(k));
        let base = centre(s);
        let px = project(occupied, &base);
        let near = Raster::dilated(&px);
        for du in -SHIFT..=SHIFT {
            for dv in -SHIFT..=SHIFT {
                let sc = target.score(&px, &near, (du, dv));
                if better(&sc, &best.1) {
                    let f = Fit {
                        scale: s,
                        // Shifting the map's pixels by +du is moving the
                        // picture's origin by −du pixels.
                        offset_x: base.offset_x - du as f64 * s,
                        offset_y: base.offset_y + dv as f64 * s,
                        rotation: 0.0,
                    };
                    best = (f, sc);
                }
            }
        }
    }

    // Step 3: fine scale and sub-pixel offset, maximising F1.
    let (f, sc) = refine(target, occupied, best, 4, 4);
    Ok((Fit { rotation, ..f }, sc))
}

/// Step 3 of the search around `start` (points already turned, rotation
/// 0): scales within ±`scales` steps of 0.25 %, offsets within ±`shifts`
/// quarter-pixels; `start` is kept unless a fit scores better.
fn refine(
    target: &Target,
    occupied: &[(f64, f64)],
    start: (Fit, Score),
    scales: i32,
    shifts: i32,
) -> (Fit, Score) {
    let coarse = start.0;
    let Some([x0, y0, x1, y1]) = robust_box(occupied) else {
        return start;
    };
    let mut top = start;
    for k in -scales..=scales {
        let s = coarse.scale * (1.0 + 0.0025 * f64::from(k));
        // Keep the map's centre where the coarse fit put it.
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let cu = (cx - coarse.offset_x) / coarse.scale;
        let cv = (coarse.offset_y - cy) / coarse.scale;
        for i in -shifts..=shifts {
            for j in -shifts..=shifts {
                let f = Fit {
                    scale: s,
                    offset_x: cx - (cu + 0.25 * f64::from(i)) * s,
                    offset_y: cy + (cv + 0.25 * f64::from(j)) * s,
                    rotation: 0.0,
                };
                let sc = score_pixels(target, &project(occupied, &f));
                if better(&sc, &top.1) {
                    top = (f, sc);
                }
            }
        }
    }
    top
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapio::ProbabilityMap;
    use cpm::Geometry;

    /// A 40 × 30 pixel picture of a square room (walls on pixels 5 and
    /// 34, 5 and 24, a half wall at u = 20), free inside, unknown outside.
    fn room() -> Reference {
        let (w, h) = (40usize, 30usize);
        let mut class = vec![Class::Unknown; w * h];
        for v in 5..25 {
            for u in 5..35 {
                let wall = u == 5 || u == 34 || v == 5 || v == 24 || (u == 20 && v < 15);
                class[v * w + u] = if wall { Class::Occupied } else { Class::Free };
            }
        }
        Reference::from_classes(w, h, class)
    }

    /// A square room drawn at 0.3 m/pixel, the map at 0.1 m: the search
    /// must find the scale and offset and score near 1.
    #[test]
    fn finds_a_known_alignment() {
        let reference = room();
        // Picture pixel (u, v) is world x = -2 + 0.3 u, y = 4 - 0.3 v.
        let g = Geometry::new(0.1, -2.0, -5.0).unwrap();
        let mut map = ProbabilityMap::filled(120, 90, g, 0.5).unwrap();
        for iy in 0..90 {
            for ix in 0..120 {
                let x = -2.0 + (ix as f64 + 0.5) * 0.1;
                let y = -5.0 + (iy as f64 + 0.5) * 0.1;
                let (u, v) = (
                    ((x + 2.0) / 0.3).floor() as i64,
                    ((4.0 - y) / 0.3).floor() as i64,
                );
                let c = reference.class(u, v);
                let p = match c {
                    Class::Occupied => 0.95,
                    Class::Free => 0.05,
                    Class::Unknown => 0.5,
                };
                // Thin walls: only the cell at the pixel's centre.
                let centre = ((x + 2.0) / 0.3).fract() > 0.33
                    && ((x + 2.0) / 0.3).fract() < 0.67
                    && ((4.0 - y) / 0.3).fract() > 0.33
                    && ((4.0 - y) / 0.3).fract() < 0.67;
                map.set(
                    ix,
                    iy,
                    if c == Class::Occupied && !centre {
                        0.05
                    } else {
                        p
                    },
                );
            }
        }
        let (fit, score) = fit(&reference, &map).unwrap();
        assert!(score.f1 > 0.95, "{score:?} {fit:?}");
        assert!((fit.scale - 0.3).abs() < 0.01, "{fit:?}");
        assert!(
            (fit.offset_x + 2.0).abs() < 0.3 && (fit.offset_y - 4.0).abs() < 0.3,
            "{fit:?}"
        );
        // Free space: the synthetic map calls every free pixel free and no
        // wall pixel free; an unknown map calls nothing free.
        let fs = free_space(&reference, &map, &fit);
        assert!(fs.free_called_free > 0.95, "{fs:?}");
        assert!(fs.occupied_called_free < 0.05, "{fs:?}");
        let unknown = ProbabilityMap::filled(120, 90, g, 0.5).unwrap();
        let fs = free_space(&reference, &unknown, &fit);
        assert_eq!((fs.free_called_free, fs.occupied_called_free), (0.0, 0.0));
        let all_free = ProbabilityMap::filled(120, 90, g, 0.01).unwrap();
        let fs = free_space(&reference, &all_free, &fit);
        assert!(
            fs.free_called_free > 0.95 && fs.occupied_called_free > 0.95,
            "{fs:?}"
        );
        // An empty map cannot be aligned.
        let empty = ProbabilityMap::filled(10, 10, g, 0.5).unwrap();
        assert!(matches!(
            super::fit(&reference, &empty),
            Err(EvalError::NothingToAlign)
        ));
    }

    /// The same room, the map turned by 30°: `fit` cannot align it,
    /// `fit_rotated` finds the turn; free space agrees too.
    #[test]
    fn finds_a_rotated_alignment() {
        let reference = room();
        let turn = 30f64.to_radians();
        let g = Geometry::new(0.1, -12.0, -12.0).unwrap();
        let mut map = ProbabilityMap::filled(240, 240, g, 0.5).unwrap();
        for iy in 0..240 {
            for ix in 0..240 {
                let x = -12.0 + (ix as f64 + 0.5) * 0.1;
                let y = -12.0 + (iy as f64 + 0.5) * 0.1;
                let (xr, yr) = (
                    turn.cos() * x - turn.sin() * y,
                    turn.sin() * x + turn.cos() * y,
                );
                let (u, v) = (
                    ((xr + 2.0) / 0.3).floor() as i64,
                    ((4.0 - yr) / 0.3).floor() as i64,
                );
                let p = match reference.class(u, v) {
                    Class::Occupied => 0.95,
                    Class::Free => 0.05,
                    Class::Unknown => 0.5,
                };
                map.set(ix, iy, p);
            }
        }
        let (_, plain) = fit(&reference, &map).unwrap();
        let (found, score) = fit_rotated(&reference, &map).unwrap();
        assert!(score.f1 > 0.9, "{score:?} {found:?}");
        assert!(plain.f1 < score.f1 - 0.2, "{plain:?} vs {score:?}");
        assert!(
            (found.rotation - turn).abs() < 1.5f64.to_radians(),
            "{found:?}"
        );
        // Whole-pixel walls (three cells thick) leave the scale loose.
        assert!((found.scale - 0.3).abs() < 0.02, "{found:?}");
        let free = free_agreement(&reference, &map, &found);
        assert!(free.precision > 0.8 && free.recall > 0.9, "{free:?}");
        let unturned = Fit {
            rotation: 0.0,
            ..found
        };
        assert!(free_agreement(&reference, &map, &unturned).f1 < free.f1);
        // free_space turns the map by the fit's rotation too.
        let fs = free_space(&reference, &map, &found);
        assert!(fs.free_called_free > 0.9, "{fs:?}");
        assert!(fs.free_called_free <= free.recall, "{fs:?} {free:?}");
        let off = free_space(&reference, &map, &unturned);
        assert!(
            off.free_called_free < fs.free_called_free - 0.1,
            "{off:?} vs {fs:?}"
        );
    }

    /// The two free-space scores on a picture of three pixels (free, free,
    /// occupied) of 1 m, the map at 0.5 m (2 × 2 cells a pixel) and one
    /// column of cells beyond the picture: they differ exactly where the
    /// module docs say.
    #[test]
    fn free_scores_by_hand() {
        let reference =
            Reference::from_classes(3, 1, vec![Class::Free, Class::Free, Class::Occupied]);
        let g = Geometry::new(0.5, 0.0, 0.0).unwrap();
        // Columns 0-1: pixel 0, 2-3: pixel 1, 4-5: pixel 2, 6: outside.
        let mut map = ProbabilityMap::filled(7, 2, g, 0.5).unwrap();
        for iy in 0..2 {
            map.set(0, iy, 0.05); // pixel 0: 2 free, 2 unknown: called free
            map.set(2, iy, 0.05); // pixel 1: 2 free, 2 occupied: not called free
            map.set(3, iy, 0.95);
            map.set(4, iy, 0.05); // pixel 2 (a wall): 4 free: called free
            map.set(5, iy, 0.05);
            map.set(6, iy, 0.05); // outside: one more pixel with free cells
        }
        let fit = Fit {
            scale: 1.0,
            offset_x: 0.0,
            offset_y: 1.0,
            rotation: 0.0,
        };
        let a = free_agreement(&reference, &map, &fit);
        // Pixels with a free cell: 0, 1, 2 and the one outside; 0 and 1 are
        // free in the picture.
        assert_eq!((a.map_pixels, a.reference_pixels), (4, 2));
        assert_eq!((a.precision, a.recall), (0.5, 1.0));
        let s = free_space(&reference, &map, &fit);
        assert_eq!((s.reference_free, s.reference_occupied), (2, 1));
        assert_eq!((s.free_called_free, s.occupied_called_free), (0.5, 1.0));
    }
}
