//! Maps as files: PNG pictures and ROS `map_server` maps (PGM + YAML).
//!
//! # Pixels
//!
//! Every writer maps a cell's occupancy probability `p` to the 8-bit gray
//! level `round(255 · (1 − p))` ([`pixel`]): free is white, unknown (0.5) is
//! mid-gray (128), occupied is black. The image's first row is the map's
//! *top* row (highest `y`), so the picture is the map seen from above with
//! x to the right and y up.
//!
//! # ROS `map_server` maps
//!
//! [`write_ros_map`] writes `NAME.pgm` (binary `P5`, 8-bit, maxval 255) and
//! `NAME.yaml`:
//!
//! ```yaml
//! image: NAME.pgm
//! resolution: 0.1
//! origin: [-12.3, -4.5, 0.0]
//! negate: 0
//! occupied_thresh: 0.65
//! free_thresh: 0.196
//! ```
//!
//! These follow `map_server`'s conventions (its wiki page and its
//! `image_loader.cpp`): `image` is relative to the YAML file; `resolution`
//! is metres per pixel; `origin` is the pose `(x, y, yaw)` of the map's
//! lower-left pixel, which is `cpm`'s [`Geometry`] origin (the lower-left
//! corner of cell `(0, 0)`), with yaw 0. `map_server` turns a pixel `x` into
//! `occ = (255 − x) / 255` when `negate` is 0 (`x / 255` when it is 1) and,
//! in its default trinary mode, calls a cell occupied if `occ >
//! occupied_thresh`, free if `occ < free_thresh`, unknown otherwise; it
//! flips the rows so that the image's first row is the map's highest `y`.
//! Writing `255 · (1 − p)` therefore gives back `occ ≈ p` (within 1/510):
//! `map_server` sees the map that `cpm` holds, thresholded at 0.65 and
//! 0.196. [`Class::of_pixel`] is that same rule, so what [`read_ros_map`]
//! reads back classifies every cell exactly as `map_server` would.
//!
//! [`read_ros_map`] reads such a pair back (`P5` with maxval up to 65535,
//! or ASCII `P2`; `negate` 0 or 1) into a [`ProbabilityMap`].

use std::fmt;
use std::io::{self, BufRead, Write};
use std::path::{Path, PathBuf};

use cpm::{Geometry, GridView};

use crate::HeapGrid;

/// `map_server`'s default `occupied_thresh`.
pub const OCCUPIED_THRESH: f32 = 0.65;
/// `map_server`'s default `free_thresh`.
pub const FREE_THRESH: f32 = 0.196;

/// Anything that holds an occupancy probability per cell of a placed grid.
pub trait Occupancy {
    /// Width in cells.
    fn width(&self) -> usize;
    /// Height in cells.
    fn height(&self) -> usize;
    /// Where the grid lies in the world.
    fn geometry(&self) -> Geometry;
    /// Occupancy probability of cell `(ix, iy)`, `None` off the grid.
    fn probability(&self, ix: usize, iy: usize) -> Option<f32>;
}

impl<C: cpm::Cell> Occupancy for GridView<'_, C> {
    fn width(&self) -> usize {
        GridView::width(self)
    }
    fn height(&self) -> usize {
        GridView::height(self)
    }
    fn geometry(&self) -> Geometry {
        GridView::geometry(self)
    }
    fn probability(&self, ix: usize, iy: usize) -> Option<f32> {
        GridView::probability(self, ix, iy)
    }
}

/// A fixed-size `cpm` map is a map wherever one is expected: `&map`, no
/// `&map.view()` needed.
impl<const W: usize, const H: usize, C: cpm::Cell> Occupancy for cpm::Grid<W, H, C> {
    fn width(&self) -> usize {
        W
    }
    fn height(&self) -> usize {
        H
    }
    fn geometry(&self) -> Geometry {
        cpm::Grid::geometry(self)
    }
    fn probability(&self, ix: usize, iy: usize) -> Option<f32> {
        cpm::Grid::probability(self, ix, iy)
    }
}

impl<C: cpm::Cell> Occupancy for HeapGrid<C> {
    fn width(&self) -> usize {
        HeapGrid::width(self)
    }
    fn height(&self) -> usize {
        HeapGrid::height(self)
    }
    fn geometry(&self) -> Geometry {
        HeapGrid::geometry(self)
    }
    fn probability(&self, ix: usize, iy: usize) -> Option<f32> {
        self.view().ok()?.probability(ix, iy)
    }
}

/// A plain row-major grid of probabilities (row `iy = 0` is the lowest `y`):
/// what a map file holds, independent of how `cpm` stores a cell.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbabilityMap {
    width: usize,
    height: usize,
    geometry: Geometry,
    cells: Vec<f32>,
}

impl ProbabilityMap {
    /// A map of `width × height` cells, all at `p`.
    ///
    /// # Errors
    /// [`MapIoError::Format`] for a zero side or an overflowing size.
    pub fn filled(
        width: usize,
        height: usize,
        geometry: Geometry,
        p: f32,
    ) -> Result<Self, MapIoError> {
        let len = width
            .checked_mul(height)
            .filter(|&n| n > 0)
            .ok_or(MapIoError::Format("a map side is zero or too large"))?;
        Ok(ProbabilityMap {
            width,
            height,
            geometry,
            cells: vec![p; len],
        })
    }

    /// A copy of any map's probabilities.
    pub fn from_map<M: Occupancy + ?Sized>(map: &M) -> Self {
        let (w, h) = (map.width(), map.height());
        let mut cells = Vec::with_capacity(w.saturating_mul(h));
        for iy in 0..h {
            for ix in 0..w {
                cells.push(map.probability(ix, iy).unwrap_or(0.5));
            }
        }
        ProbabilityMap {
            width: w,
            height: h,
            geometry: map.geometry(),
            cells,
        }
    }

    /// Set cell `(ix, iy)` to `p` (clamped into `[0, 1]`, NaN read as 0.5);
    /// `false` if the cell is off the map.
    pub fn set(&mut self, ix: usize, iy: usize, p: f32) -> bool {
        let p = if p.is_nan() { 0.5 } else { p.clamp(0.0, 1.0) };
        match self.index(ix, iy).and_then(|i| self.cells.get_mut(i)) {
            Some(c) => {
                *c = p;
                true
            }
            None => false,
        }
    }

    fn index(&self, ix: usize, iy: usize) -> Option<usize> {
        (ix < self.width && iy < self.height).then(|| iy * self.width + ix)
    }

    /// The cell holding world point `(x, y)`.
    pub fn cell_of(&self, x: f32, y: f32) -> Option<(usize, usize)> {
        let g = self.geometry;
        let fx = (x - g.origin_x()) / g.cell_size();
        let fy = (y - g.origin_y()) / g.cell_size();
        if fx >= 0.0 && fy >= 0.0 && fx < self.width as f32 && fy < self.height as f32 {
            let (ix, iy) = (fx as usize, fy as usize);
            self.index(ix, iy).map(|_| (ix, iy))
        } else {
            None
        }
    }
}

impl Occupancy for ProbabilityMap {
    fn width(&self) -> usize {
        self.width
    }
    fn height(&self) -> usize {
        self.height
    }
    fn geometry(&self) -> Geometry {
        self.geometry
    }
    fn probability(&self, ix: usize, iy: usize) -> Option<f32> {
        self.index(ix, iy).and_then(|i| self.cells.get(i).copied())
    }
}

/// A cell's class in a ROS map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    /// `occ > occupied_thresh`.
    Occupied,
    /// `occ < free_thresh`.
    Free,
    /// Neither.
    Unknown,
}

impl Class {
    /// The class `map_server` gives a pixel `x` (8-bit) with the default
    /// thresholds and `negate: 0`.
    pub fn of_pixel(x: u8) -> Class {
        Class::of_occ(occ_of_pixel(x, false), OCCUPIED_THRESH, FREE_THRESH)
    }

    /// The class of a probability as written to a file by this module: that
    /// of its pixel, [`Class::of_pixel`]`(`[`pixel`]`(p))`.
    pub fn of_probability(p: f32) -> Class {
        Class::of_pixel(pixel(p))
    }

    /// `map_server`'s trinary rule for `occ` and the two thresholds.
    pub fn of_occ(occ: f32, occupied_thresh: f32, free_thresh: f32) -> Class {
        if occ > occupied_thresh {
            Class::Occupied
        } else if occ < free_thresh {
            Class::Free
        } else {
            Class::Unknown
        }
    }
}

/// The 8-bit gray level written for probability `p`: `round(255 · (1 −
/// p))`, with `p` clamped into `[0, 1]` and NaN written as unknown.
///
/// # Examples
/// ```
/// use cpm_tools::mapio::pixel;
/// assert_eq!(pixel(0.0), 255); // free: white
/// assert_eq!(pixel(0.5), 128); // unknown: gray
/// assert_eq!(pixel(1.0), 0); // occupied: black
/// ```
pub fn pixel(p: f32) -> u8 {
    let p = if p.is_nan() { 0.5 } else { p.clamp(0.0, 1.0) };
    // In [0, 255] by the clamp: the cast cannot truncate.
    (255.0 * (1.0 - p)).round() as u8
}

/// `map_server`'s `occ` of an 8-bit pixel.
fn occ_of_pixel(x: u8, negate: bool) -> f32 {
    let x = f32::from(x);
    if negate {
        x / 255.0
    } else {
        (255.0 - x) / 255.0
    }
}

/// Why a map could not be written or read.
#[derive(Debug)]
#[non_exhaustive]
pub enum MapIoError {
    /// The file system failed.
    Io(io::Error),
    /// The PNG encoder or decoder failed.
    Png(String),
    /// A PGM or PNG file is malformed or of an unsupported kind.
    Format(&'static str),
    /// A YAML file lacks a field or holds a bad value.
    Yaml {
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// `cpm` refused the geometry read from a file.
    Map(cpm::Error),
}

impl fmt::Display for MapIoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapIoError::Io(e) => write!(f, "i/o error: {e}"),
            MapIoError::Png(e) => write!(f, "png error: {e}"),
            MapIoError::Format(what) => write!(f, "bad image file: {what}"),
            MapIoError::Yaml { field, problem } => write!(f, "map yaml: {field}: {problem}"),
            MapIoError::Map(e) => write!(f, "invalid map: {e}"),
        }
    }
}

impl std::error::Error for MapIoError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            MapIoError::Io(e) => Some(e),
            MapIoError::Map(e) => Some(e),
            _ => None,
        }
    }
}

impl From<io::Error> for MapIoError {
    fn from(e: io::Error) -> Self {
        MapIoError::Io(e)
    }
}

/// The pixels of a map, top row first.
fn gray_rows<M: Occupancy + ?Sized>(map: &M) -> Vec<u8> {
    let (w, h) = (map.width(), map.height());
    let mut out = Vec::with_capacity(w.saturating_mul(h));
    for iy in (0..h).rev() {
        for ix in 0..w {
            out.push(pixel(map.probability(ix, iy).unwrap_or(0.5)));
        }
    }
    out
}

/// Write `map` as an 8-bit gray PNG to `out` (see the module docs).
///
/// # Errors
/// [`MapIoError::Png`] if encoding fails (or a side exceeds `u32`),
/// [`MapIoError::Io`] if writing does.
pub fn write_png<M: Occupancy + ?Sized, W: Write>(map: &M, out: W) -> Result<(), MapIoError> {
    let w = u32::try_from(map.width()).map_err(|_| MapIoError::Format("map too wide for PNG"))?;
    let h = u32::try_from(map.height()).map_err(|_| MapIoError::Format("map too tall for PNG"))?;
    let mut encoder = png::Encoder::new(out, w, h);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder
        .write_header()
        .map_err(|e| MapIoError::Png(e.to_string()))?;
    writer
        .write_image_data(&gray_rows(map))
        .map_err(|e| MapIoError::Png(e.to_string()))?;
    writer.finish().map_err(|e| MapIoError::Png(e.to_string()))
}

/// Write `map` as a PNG file.
///
/// # Errors
/// As [`write_png`].
pub fn write_png_file<M: Occupancy + ?Sized>(map: &M, path: &Path) -> Result<(), MapIoError> {
    let file = io::BufWriter::new(std::fs::File::create(path)?);
    write_png(map, file)
}

/// Write `map` as a binary 8-bit PGM (`P5`) to `out`, top row first.
///
/// # Errors
/// [`MapIoError::Io`].
pub fn write_pgm<M: Occupancy + ?Sized, W: Write>(map: &M, mut out: W) -> Result<(), MapIoError> {
    let g = map.geometry();
    write!(
        out,
        "P5\n# CREATOR: cpm-tools {:.3} m/pix\n{} {}\n255\n",
        g.cell_size(),
        map.width(),
        map.height()
    )?;
    out.write_all(&gray_rows(map))?;
    out.flush()?;
    Ok(())
}

/// The YAML text of a `map_server` map whose image is `image`.
pub fn ros_yaml(geometry: Geometry, image: &str) -> String {
    format!(
        "image: {image}\nresolution: {}\norigin: [{}, {}, 0.0]\nnegate: 0\noccupied_thresh: {OCCUPIED_THRESH}\nfree_thresh: {FREE_THRESH}\n",
        geometry.cell_size(),
        geometry.origin_x(),
        geometry.origin_y()
    )
}

/// Write `dir/NAME.pgm` and `dir/NAME.yaml`; returns their paths.
///
/// # Errors
/// [`MapIoError::Io`].
pub fn write_ros_map<M: Occupancy + ?Sized>(
    map: &M,
    dir: &Path,
    name: &str,
) -> Result<(PathBuf, PathBuf), MapIoError> {
    let pgm = dir.join(format!("{name}.pgm"));
    let yaml = dir.join(format!("{name}.yaml"));
    write_pgm(map, io::BufWriter::new(std::fs::File::create(&pgm)?))?;
    std::fs::write(&yaml, ros_yaml(map.geometry(), &format!("{name}.pgm")))?;
    Ok((pgm, yaml))
}

/// A `map_server` map read back.
#[derive(Debug, Clone, PartialEq)]
pub struct RosMap {
    /// The cells: `occ` of each pixel, as `map_server` computes it.
    pub map: ProbabilityMap,
    /// The image file, as resolved from the YAML's `image`.
    pub image: PathBuf,
    /// `occupied_thresh`.
    pub occupied_thresh: f32,
    /// `free_thresh`.
    pub free_thresh: f32,
    /// `negate`.
    pub negate: bool,
}

impl RosMap {
    /// `map_server`'s class of cell `(ix, iy)` under this map's thresholds.
    pub fn class(&self, ix: usize, iy: usize) -> Option<Class> {
        self.map
            .probability(ix, iy)
            .map(|occ| Class::of_occ(occ, self.occupied_thresh, self.free_thresh))
    }
}

/// The fields of a `map_server` YAML file, parsed by hand: one `key: value`
/// per line, `#` comments, `origin` as a flow list.
#[derive(Debug, Default)]
struct Yaml {
    image: Option<String>,
    resolution: Option<f32>,
    origin: Option<(f32, f32)>,
    negate: Option<bool>,
    occupied: Option<f32>,
    free: Option<f32>,
}

fn yaml_number(field: &'static str, v: &str) -> Result<f32, MapIoError> {
    v.trim()
        .parse::<f32>()
        .ok()
        .filter(|x| x.is_finite())
        .ok_or(MapIoError::Yaml {
            field,
            problem: "not a finite number",
        })
}

fn parse_yaml(text: &str) -> Result<Yaml, MapIoError> {
    let mut y = Yaml::default();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some((key, value)) = line.split_once(':') else {
            continue;
        };
        let value = value.trim();
        match key.trim() {
            "image" => y.image = Some(value.trim_matches(['"', '\'']).to_owned()),
            "resolution" => y.resolution = Some(yaml_number("resolution", value)?),
            "origin" => {
                let inner = value
                    .strip_prefix('[')
                    .and_then(|v| v.strip_suffix(']'))
                    .ok_or(MapIoError::Yaml {
                        field: "origin",
                        problem: "not a [x, y, yaw] list",
                    })?;
                let parts: Vec<&str> = inner.split(',').collect();
                let (Some(x), Some(y0), 3) = (parts.first(), parts.get(1), parts.len()) else {
                    return Err(MapIoError::Yaml {
                        field: "origin",
                        problem: "not a [x, y, yaw] list",
                    });
                };
                y.origin = Some((yaml_number("origin", x)?, yaml_number("origin", y0)?));
            }
            "negate" => {
                y.negate = Some(match value {
                    "0" | "false" => false,
                    "1" | "true" => true,
                    _ => {
                        return Err(MapIoError::Yaml {
                            field: "negate",
                            problem: "not 0 or 1",
                        });
                    }
                })
            }
            "occupied_thresh" => y.occupied = Some(yaml_number("occupied_thresh", value)?),
            "free_thresh" => y.free = Some(yaml_number("free_thresh", value)?),
            _ => {}
        }
    }
    Ok(y)
}

fn missing(field: &'static str) -> MapIoError {
    MapIoError::Yaml {
        field,
        problem: "missing",
    }
}

/// Read a `map_server` map from its YAML file (and the PGM it names).
///
/// # Errors
/// [`MapIoError::Yaml`] for a missing or bad field, [`MapIoError::Format`]
/// for a bad PGM, [`MapIoError::Io`], [`MapIoError::Map`] for a bad
/// resolution.
pub fn read_ros_map(yaml_path: &Path) -> Result<RosMap, MapIoError> {
    let y = parse_yaml(&std::fs::read_to_string(yaml_path)?)?;
    let image_name = y.image.ok_or(missing("image"))?;
    let resolution = y.resolution.ok_or(missing("resolution"))?;
    let (ox, oy) = y.origin.ok_or(missing("origin"))?;
    let negate = y.negate.unwrap_or(false);
    let occupied_thresh = y.occupied.ok_or(missing("occupied_thresh"))?;
    let free_thresh = y.free.ok_or(missing("free_thresh"))?;
    let image = match yaml_path.parent() {
        Some(dir) => dir.join(&image_name),
        None => PathBuf::from(&image_name),
    };
    let geometry = Geometry::new(resolution, ox, oy).map_err(MapIoError::Map)?;
    let file = io::BufReader::new(std::fs::File::open(&image)?);
    let pgm = read_pgm(file)?;
    let mut map = ProbabilityMap::filled(pgm.width, pgm.height, geometry, 0.5)?;
    for (k, &x) in pgm.pixels.iter().enumerate() {
        let (row, ix) = (k / pgm.width, k % pgm.width);
        // The first row is the top of the map.
        let iy = pgm.height - 1 - row;
        map.set(ix, iy, occ_of_pixel(x, negate));
    }
    Ok(RosMap {
        map,
        image,
        occupied_thresh,
        free_thresh,
        negate,
    })
}

/// A decoded PGM: 8-bit pixels (scaled from the file's maxval), top row
/// first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pgm {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width · height` gray levels, 0 black … 255 white.
    pub pixels: Vec<u8>,
}

/// Largest side of a PGM this module reads.
const MAX_PGM_SIDE: usize = 1 << 16;

/// Read a header token of a PGM, skipping white space and `#` comments.
fn pgm_token<R: BufRead>(r: &mut R) -> Result<String, MapIoError> {
    let mut tok = String::new();
    let mut byte = [0u8; 1];
    loop {
        if r.read(&mut byte)? == 0 {
            return if tok.is_empty() {
                Err(MapIoError::Format("PGM header ends early"))
            } else {
                Ok(tok)
            };
        }
        match byte[0] {
            b'#' if tok.is_empty() => {
                let mut skip = Vec::new();
                r.read_until(b'\n', &mut skip)?;
            }
            b if b.is_ascii_whitespace() => {
                if !tok.is_empty() {
                    return Ok(tok);
                }
            }
            b => {
                if tok.len() > 16 {
                    return Err(MapIoError::Format("PGM header token too long"));
                }
                tok.push(char::from(b));
            }
        }
    }
}

fn pgm_number<R: BufRead>(r: &mut R, max: usize) -> Result<usize, MapIoError> {
    pgm_token(r)?
        .parse::<usize>()
        .ok()
        .filter(|&v| v >= 1 && v <= max)
        .ok_or(MapIoError::Format("bad number in PGM header"))
}

fn scale_to_8bit(v: usize, maxval: usize) -> u8 {
    // v <= maxval, so the quotient is at most 255.
    u8::try_from((v * 255 + maxval / 2) / maxval).unwrap_or(u8::MAX)
}

/// Read a PGM image: binary `P5` (maxval up to 65535) or ASCII `P2`.
///
/// # Errors
/// [`MapIoError::Format`] for another magic number, a bad header, a pixel
/// above maxval or too few pixels; [`MapIoError::Io`].
pub fn read_pgm<R: BufRead>(mut r: R) -> Result<Pgm, MapIoError> {
    let magic = pgm_token(&mut r)?;
    let width = pgm_number(&mut r, MAX_PGM_SIDE)?;
    let height = pgm_number(&mut r, MAX_PGM_SIDE)?;
    let maxval = pgm_number(&mut r, 65535)?;
    let n = width * height;
    let mut pixels = Vec::with_capacity(n);
    match magic.as_str() {
        "P5" => {
            // pgm_token consumed the single white-space byte after maxval.
            let bytes_per = if maxval < 256 { 1 } else { 2 };
            let mut raw = vec![0u8; n * bytes_per];
            r.read_exact(&mut raw)
                .map_err(|_| MapIoError::Format("PGM has too few pixels"))?;
            for chunk in raw.chunks_exact(bytes_per) {
                let v = match chunk {
                    [b] => usize::from(*b),
                    [hi, lo] => usize::from(*hi) << 8 | usize::from(*lo),
                    _ => 0,
                };
                if v > maxval {
                    return Err(MapIoError::Format("PGM pixel above maxval"));
                }
                pixels.push(scale_to_8bit(v, maxval));
            }
        }
        "P2" => {
            for _ in 0..n {
                let v = pgm_token(&mut r)
                    .map_err(|_| MapIoError::Format("PGM has too few pixels"))?
                    .parse::<usize>()
                    .map_err(|_| MapIoError::Format("PGM pixel is not a number"))?;
                if v > maxval {
                    return Err(MapIoError::Format("PGM pixel above maxval"));
                }
                pixels.push(scale_to_8bit(v, maxval));
            }
        }
        _ => return Err(MapIoError::Format("not a P5 or P2 PGM")),
    }
    Ok(Pgm {
        width,
        height,
        pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> Geometry {
        Geometry::new(0.05, -1.25, 3.5).unwrap()
    }

    #[test]
    fn pixel_table() {
        for (p, x) in [
            (0.0, 255),
            (1.0, 0),
            (0.5, 128),
            (0.25, 191),
            (f32::NAN, 128),
            (2.0, 0),
        ] {
            assert_eq!(pixel(p), x, "{p}");
        }
        assert_eq!(Class::of_probability(0.9), Class::Occupied);
        assert_eq!(Class::of_probability(0.1), Class::Free);
        assert_eq!(Class::of_probability(0.5), Class::Unknown);
        assert_eq!(Class::of_probability(0.64), Class::Unknown);
        // 0.65 is written as 89, which map_server reads as 0.651: occupied.
        assert_eq!(Class::of_probability(0.65), Class::Occupied);
    }

    #[test]
    fn pgm_p2_p5_and_16_bit() {
        let p2 = b"P2\n# comment\n3 2\n15\n0 15 7\n1 2 3\n";
        let img = read_pgm(&p2[..]).unwrap();
        assert_eq!((img.width, img.height), (3, 2));
        assert_eq!(img.pixels, [0, 255, 119, 17, 34, 51]);
        let mut p5 = b"P5 2 1 65535\n".to_vec();
        p5.extend_from_slice(&[0xff, 0xff, 0x00, 0x00]);
        assert_eq!(read_pgm(&p5[..]).unwrap().pixels, [255, 0]);
        for bad in [
            &b"P6 1 1 255\n\0\0\0"[..],
            b"P5 2 2 255\n\0",
            b"P2 1 1 9\n10\n",
            b"P5 0 1 255\n",
        ] {
            assert!(matches!(read_pgm(bad), Err(MapIoError::Format(_))));
        }
    }

    #[test]
    fn yaml_errors() {
        assert!(matches!(
            parse_yaml("origin: 1, 2"),
            Err(MapIoError::Yaml {
                field: "origin",
                ..
            })
        ));
        assert!(matches!(
            parse_yaml("resolution: x"),
            Err(MapIoError::Yaml {
                field: "resolution",
                ..
            })
        ));
        let y = parse_yaml(&ros_yaml(geometry(), "m.pgm")).unwrap();
        assert_eq!(y.resolution, Some(0.05));
        assert_eq!(y.origin, Some((-1.25, 3.5)));
        assert_eq!(y.image.as_deref(), Some("m.pgm"));
    }

    #[test]
    fn png_is_gray_and_top_row_first() {
        let mut m = ProbabilityMap::filled(3, 2, geometry(), 0.5).unwrap();
        m.set(0, 1, 1.0); // top-left
        m.set(2, 0, 0.0); // bottom-right
        let mut bytes = Vec::new();
        write_png(&m, &mut bytes).unwrap();
        let mut reader = png::Decoder::new(io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Grayscale);
        assert_eq!(&buf[..6], &[0, 128, 128, 128, 128, 255]);
    }
}
