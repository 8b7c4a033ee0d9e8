//! A map's growth written as an MCAP file that ROS 2 tools and Foxglove
//! open.
//!
//! [`Recorder`] is given the map after each scan (or each team exchange)
//! with its time, and writes three channels, all in frame `map` (the
//! [`Recorder::frame_id`]):
//!
//! - `/map`: `nav_msgs/msg/OccupancyGrid` (ROS 2 CDR, `ros2msg` schema), the
//!   whole map at most once per [`Rates::map_period`] and once at the end;
//!   its `data` is exactly [`cpm::ros::occupancy_grid`] of the map then
//!   (`−1` unknown, else `round(100 · p)`);
//! - `/map_updates`: `map_msgs/msg/OccupancyGridUpdate`, between two whole
//!   maps, at most once per [`Rates::update_period`]: the smallest
//!   rectangle holding every cell that changed since the last message (the
//!   changes are found with [`cpm::exchange::collect_changes`] against a
//!   copy of the map as last sent), with those cells' values as in `/map`.
//!   Applying the updates in order to the last `/map` gives the map at the
//!   update's time, cell for cell; before each whole map (but the first)
//!   an update with the same stamp carries the changes since the last one,
//!   so a client that follows the updates from the first `/map` on holds
//!   each later `/map` exactly;
//! - `/map_grid`: `foxglove.Grid` (JSON, with a JSON schema following
//!   Foxglove's published `foxglove.Grid`), beside each `/map`: one
//!   `float32` field `probability` per cell, the map's probability as
//!   stored (to the bit), row-major from cell (0, 0) at the map's origin.
//!
//! A time earlier than the last one written is taken as the last one, so
//! the file's log times never go back (a log without time, such as a
//! CARMEN log whose stamps are all equal, gives one `/map` at the start,
//! updates, and one at the end).
//!
//! Cost per call: O(W·H) to find the changes; a whole map writes `W·H`
//! bytes of `OccupancyGrid` and `4·W·H` bytes of `Grid` (base64: a third
//! more) before compression; an update `w·h` bytes of its rectangle.
//! Memory: a copy of the map (`W·H` cells of the map's type), a `W·H`-byte
//! buffer and the writer's chunk.

use std::fmt;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use base64::Engine;
use cpm::Cell;
use cpm::exchange::{Change, collect_changes};

use crate::HeapGrid;
use crate::rosbag::msgs::{self, Header, MapMetaData, OccupancyGrid, OccupancyGridUpdate, Time};

/// The topic of the whole maps.
pub const MAP_TOPIC: &str = "/map";
/// The topic of the updates.
pub const UPDATE_TOPIC: &str = "/map_updates";
/// The topic of the Foxglove grids.
pub const GRID_TOPIC: &str = "/map_grid";

/// The JSON schema of `foxglove.Grid` as this module writes it: the fields
/// of Foxglove's published schema.
pub const FOXGLOVE_GRID_SCHEMA: &str = r#"{
  "title": "foxglove.Grid",
  "description": "A 2D grid of data",
  "type": "object",
  "properties": {
    "timestamp": {
      "type": "object",
      "title": "time",
      "properties": {
        "sec": { "type": "integer", "minimum": 0 },
        "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
      }
    },
    "frame_id": { "type": "string" },
    "pose": {
      "title": "foxglove.Pose",
      "type": "object",
      "properties": {
        "position": {
          "title": "foxglove.Vector3",
          "type": "object",
          "properties": {
            "x": { "type": "number" },
            "y": { "type": "number" },
            "z": { "type": "number" }
          }
        },
        "orientation": {
          "title": "foxglove.Quaternion",
          "type": "object",
          "properties": {
            "x": { "type": "number" },
            "y": { "type": "number" },
            "z": { "type": "number" },
            "w": { "type": "number" }
          }
        }
      }
    },
    "column_count": { "type": "integer", "minimum": 0 },
    "cell_size": {
      "title": "foxglove.Vector2",
      "type": "object",
      "properties": {
        "x": { "type": "number" },
        "y": { "type": "number" }
      }
    },
    "row_stride": { "type": "integer", "minimum": 0 },
    "cell_stride": { "type": "integer", "minimum": 0 },
    "fields": {
      "type": "array",
      "items": {
        "title": "foxglove.PackedElementField",
        "type": "object",
        "properties": {
          "name": { "type": "string" },
          "offset": { "type": "integer", "minimum": 0 },
          "type": {
            "title": "foxglove.NumericType",
            "oneOf": [
              { "title": "UNKNOWN", "const": 0 },
              { "title": "UINT8", "const": 1 },
              { "title": "INT8", "const": 2 },
              { "title": "UINT16", "const": 3 },
              { "title": "INT16", "const": 4 },
              { "title": "UINT32", "const": 5 },
              { "title": "INT32", "const": 6 },
              { "title": "FLOAT32", "const": 7 },
              { "title": "FLOAT64", "const": 8 }
            ]
          }
        }
      }
    },
    "data": { "type": "string", "contentEncoding": "base64" }
  }
}
"#;

/// `foxglove.NumericType` `FLOAT32`.
const FLOAT32: u8 = 7;

/// How often each kind of message is written, in nanoseconds of the
/// map's time (0: at every call).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rates {
    /// Least time between two whole maps (`/map` and `/map_grid`).
    pub map_period: u64,
    /// Least time between two updates.
    pub update_period: u64,
}

impl Rates {
    /// Whole maps at `map_hz`, updates at `update_hz` (a rate of 0 or
    /// less, or not finite: at every call).
    pub fn from_hz(map_hz: f64, update_hz: f64) -> Rates {
        let period = |hz: f64| {
            if hz.is_finite() && hz > 0.0 {
                (1e9 / hz).min(u64::MAX as f64) as u64
            } else {
                0
            }
        };
        Rates {
            map_period: period(map_hz),
            update_period: period(update_hz),
        }
    }
}

impl Default for Rates {
    /// Whole maps at 1 Hz, updates at 10 Hz.
    fn default() -> Self {
        Rates::from_hz(1.0, 10.0)
    }
}

/// Why a map could not be recorded.
#[derive(Debug)]
#[non_exhaustive]
pub enum RecordError {
    /// The file could not be created.
    Io(std::io::Error),
    /// The MCAP writer failed.
    Mcap(mcap::McapError),
    /// A message could not be encoded.
    Encode(msgs::DecodeError),
    /// The map changed shape between calls, or `cpm` refused it.
    Map(cpm::Error),
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RecordError::Io(e) => write!(f, "cannot write the MCAP file: {e}"),
            RecordError::Mcap(e) => write!(f, "MCAP writer: {e}"),
            RecordError::Encode(e) => e.fmt(f),
            RecordError::Map(e) => write!(f, "map: {e}"),
        }
    }
}

impl std::error::Error for RecordError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RecordError::Io(e) => Some(e),
            RecordError::Mcap(e) => Some(e),
            RecordError::Encode(e) => Some(e),
            RecordError::Map(e) => Some(e),
        }
    }
}

impl From<mcap::McapError> for RecordError {
    fn from(e: mcap::McapError) -> Self {
        RecordError::Mcap(e)
    }
}

impl From<cpm::Error> for RecordError {
    fn from(e: cpm::Error) -> Self {
        RecordError::Map(e)
    }
}

/// Messages written so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Written {
    /// `/map` messages.
    pub maps: usize,
    /// `/map_updates` messages.
    pub updates: usize,
    /// `/map_grid` messages.
    pub grids: usize,
}

/// Writes a map's growth (see the module docs).
pub struct Recorder<W: Write + Seek, C: Cell = f32> {
    writer: mcap::Writer<W>,
    channels: [u16; 3],
    frame_id: String,
    rates: Rates,
    sent: Option<HeapGrid<C>>,
    data: Vec<i8>,
    changes: Vec<Change>,
    last: u64,
    last_map: Option<u64>,
    last_update: Option<u64>,
    dirty: bool,
    written: Written,
}

impl<W: Write + Seek, C: Cell> fmt::Debug for Recorder<W, C> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Recorder")
            .field("rates", &self.rates)
            .field("written", &self.written)
            .finish_non_exhaustive()
    }
}

impl<C: Cell> Recorder<BufWriter<File>, C> {
    /// Create the file at `path`.
    ///
    /// # Errors
    /// [`RecordError`] if it cannot be created.
    pub fn create(path: &Path, rates: Rates) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(RecordError::Io)?;
        Recorder::new(BufWriter::new(file), rates)
    }
}

impl<W: Write + Seek, C: Cell> Recorder<W, C> {
    /// A recorder writing to `out`.
    ///
    /// # Errors
    /// [`RecordError::Mcap`] if the header cannot be written.
    pub fn new(out: W, rates: Rates) -> Result<Self, RecordError> {
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("cpm-tools ", env!("CARGO_PKG_VERSION")))
            .create(out)?;
        let grid = writer.add_schema(
            msgs::names::OCCUPANCY_GRID,
            "ros2msg",
            msgs::schemas::occupancy_grid().as_bytes(),
        )?;
        let update = writer.add_schema(
            msgs::names::OCCUPANCY_GRID_UPDATE,
            "ros2msg",
            msgs::schemas::occupancy_grid_update().as_bytes(),
        )?;
        let fox = writer.add_schema(
            "foxglove.Grid",
            "jsonschema",
            FOXGLOVE_GRID_SCHEMA.as_bytes(),
        )?;
        let none = Default::default();
        let channels = [
            writer.add_channel(grid, MAP_TOPIC, "cdr", &none)?,
            writer.add_channel(update, UPDATE_TOPIC, "cdr", &none)?,
            writer.add_channel(fox, GRID_TOPIC, "json", &none)?,
        ];
        Ok(Recorder {
            writer,
            channels,
            frame_id: "map".to_string(),
            rates,
            sent: None,
            data: Vec::new(),
            changes: vec![
                Change {
                    index: 0,
                    value: 0.5
                };
                4096
            ],
            last: 0,
            last_map: None,
            last_update: None,
            dirty: false,
            written: Written::default(),
        })
    }

    /// The frame of every message (`map`).
    pub fn frame_id(&self) -> &str {
        &self.frame_id
    }

    /// Messages written so far.
    pub fn written(&self) -> Written {
        self.written
    }

    /// The map at `seconds`: a whole map if one is due (or this is the
    /// first call), else an update if one is due and a cell changed.
    ///
    /// # Errors
    /// [`RecordError`]: the map changed shape, or writing failed.
    pub fn observe(&mut self, seconds: f64, map: &cpm::GridView<'_, C>) -> Result<(), RecordError> {
        let t = nanos(seconds).max(self.last);
        self.last = t;
        let due =
            |last: Option<u64>, period: u64| last.is_none_or(|l| t >= l.saturating_add(period));
        if self.sent.is_none() || due(self.last_map, self.rates.map_period) {
            return self.whole(t, map);
        }
        self.dirty = true;
        if due(self.last_update, self.rates.update_period) {
            self.update(t, map)?;
        }
        Ok(())
    }

    /// Write the last whole map (if anything changed since the last one)
    /// and the file's summary.
    ///
    /// # Errors
    /// [`RecordError`] if writing fails.
    pub fn finish(
        mut self,
        seconds: f64,
        map: &cpm::GridView<'_, C>,
    ) -> Result<Written, RecordError> {
        let t = nanos(seconds).max(self.last);
        if self.dirty || self.sent.is_none() {
            self.whole(t, map)?;
        }
        self.writer.finish()?;
        Ok(self.written)
    }

    fn header(&self, t: u64) -> Header {
        Header {
            stamp: Time::from_nanos(i64::try_from(t).unwrap_or(i64::MAX)).unwrap_or_default(),
            frame_id: self.frame_id.clone(),
        }
    }

    fn write(&mut self, channel: usize, t: u64, data: &[u8]) -> Result<(), RecordError> {
        let id = self.channels.get(channel).copied().unwrap_or_default();
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: 0,
                log_time: t,
                publish_time: t,
            },
            data,
        )?;
        Ok(())
    }

    /// The map's OccupancyGrid data into `self.data`.
    fn percent(
        &mut self,
        map: &cpm::GridView<'_, C>,
    ) -> Result<cpm::ros::MapMetaData, RecordError> {
        self.data.resize(map.cells().len(), 0);
        let (info, _) = cpm::ros::occupancy_grid(map, &mut self.data)?;
        Ok(info)
    }

    /// Drain every change of `map` against `sent` (creating `sent` at the
    /// first call): the bounding rectangle `(x0, y0, x1, y1)`, inclusive.
    fn drain(&mut self, map: &cpm::GridView<'_, C>) -> Result<Option<[usize; 4]>, RecordError> {
        let w = map.width().max(1);
        let sent = match &mut self.sent {
            Some(s) => s,
            None => {
                let fresh =
                    HeapGrid::with_clamp(map.width(), map.height(), map.geometry(), map.clamp())?;
                self.sent.insert(fresh)
            }
        };
        let mut sent = sent.view_mut()?;
        let mut rect: Option<[usize; 4]> = None;
        loop {
            let n = collect_changes(map, &mut sent, &mut self.changes)?;
            for c in self.changes.get(..n).unwrap_or(&[]) {
                let i = c.index as usize;
                let (x, y) = (i % w, i / w);
                rect = Some(match rect {
                    None => [x, y, x, y],
                    Some([x0, y0, x1, y1]) => [x0.min(x), y0.min(y), x1.max(x), y1.max(y)],
                });
            }
            if n < self.changes.len() {
                return Ok(rect);
            }
        }
    }

    fn whole(&mut self, t: u64, map: &cpm::GridView<'_, C>) -> Result<(), RecordError> {
        if self.sent.is_some() {
            // The changes since the last update first, so that the updates
            // alone carry a client from one whole map to the next.
            self.update(t, map)?;
        }
        self.drain(map)?;
        let info = self.percent(map)?;
        let header = self.header(t);
        let grid = OccupancyGrid {
            header: header.clone(),
            info: MapMetaData {
                map_load_time: header.stamp,
                resolution: info.resolution,
                width: info.width,
                height: info.height,
                origin: msgs::Pose {
                    position: msgs::Point {
                        x: f64::from(info.origin_x),
                        y: f64::from(info.origin_y),
                        z: 0.0,
                    },
                    orientation: msgs::Quaternion::default(),
                },
            },
            data: std::mem::take(&mut self.data),
        };
        let bytes = msgs::encode(msgs::names::OCCUPANCY_GRID, &grid);
        self.data = grid.data;
        let bytes = bytes.map_err(RecordError::Encode)?;
        self.write(0, t, &bytes)?;
        let json = foxglove_grid(&header, &info, map);
        self.write(2, t, json.as_bytes())?;
        self.written.maps += 1;
        self.written.grids += 1;
        self.last_map = Some(t);
        self.last_update = Some(t);
        self.dirty = false;
        Ok(())
    }

    fn update(&mut self, t: u64, map: &cpm::GridView<'_, C>) -> Result<(), RecordError> {
        let Some([x0, y0, x1, y1]) = self.drain(map)? else {
            return Ok(());
        };
        self.percent(map)?;
        let w = map.width();
        let mut data = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
        for y in y0..=y1 {
            data.extend_from_slice(self.data.get(y * w + x0..=y * w + x1).unwrap_or(&[]));
        }
        let int = |v: usize| {
            i32::try_from(v).map_err(|_| RecordError::Map(cpm::Error::InvalidDimensions))
        };
        let uint = |v: usize| {
            u32::try_from(v).map_err(|_| RecordError::Map(cpm::Error::InvalidDimensions))
        };
        let msg = OccupancyGridUpdate {
            header: self.header(t),
            x: int(x0)?,
            y: int(y0)?,
            width: uint(x1 - x0 + 1)?,
            height: uint(y1 - y0 + 1)?,
            data,
        };
        let bytes =
            msgs::encode(msgs::names::OCCUPANCY_GRID_UPDATE, &msg).map_err(RecordError::Encode)?;
        self.write(1, t, &bytes)?;
        self.written.updates += 1;
        self.last_update = Some(t);
        Ok(())
    }
}

/// Nanoseconds of a time in seconds (0 for a negative or NaN time).
fn nanos(seconds: f64) -> u64 {
    if seconds.is_finite() && seconds > 0.0 {
        (seconds * 1e9).round().min(u64::MAX as f64) as u64
    } else {
        0
    }
}

/// The `foxglove.Grid` JSON of `map`.
fn foxglove_grid<C: Cell>(
    header: &Header,
    info: &cpm::ros::MapMetaData,
    map: &cpm::GridView<'_, C>,
) -> String {
    let mut bytes = Vec::with_capacity(4 * map.cells().len());
    for (_, _, p) in map.iter() {
        bytes.extend_from_slice(&p.to_le_bytes());
    }
    let row = 4 * u64::from(info.width);
    serde_json::json!({
        "timestamp": { "sec": header.stamp.sec.max(0), "nsec": header.stamp.nanosec },
        "frame_id": header.frame_id,
        "pose": {
            "position": { "x": f64::from(info.origin_x), "y": f64::from(info.origin_y), "z": 0.0 },
            "orientation": { "x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0 }
        },
        "column_count": info.width,
        "cell_size": { "x": f64::from(info.resolution), "y": f64::from(info.resolution) },
        "row_stride": row,
        "cell_stride": 4,
        "fields": [ { "name": "probability", "offset": 0, "type": FLOAT32 } ],
        "data": base64::engine::general_purpose::STANDARD.encode(&bytes),
    })
    .to_string()
}
