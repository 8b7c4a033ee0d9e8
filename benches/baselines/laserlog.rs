//! The real-laser workload: [`LOG_SCANS`] scans of the shared ACES log
//! (`../shared/data/carmen/aces-corrected.log.gz`, beside the repository:
//! 180 one-degree beams per scan, SICK LMS), every [`LOG_STRIDE`]-th scan
//! from the first, read with `cpm_tools::carmen` (symmetric beam layout, the
//! reader's default). The beams are cones of 1° (the beam spacing) and
//! [`LOG_RANGE`] m; a reading at the log's maximum (50 m, "no return") is
//! skipped, one in `[30 m, 50 m)` saw nothing within range and is free to
//! 30 m (both mappers), anything else is an echo.

use std::path::PathBuf;

use cpm::{Clamp, FieldOfView, Geometry, GridViewMut, Measurement, Pose};
use cpm_tools::carmen::{Options, Reader};

/// Scans replayed.
pub const LOG_SCANS: usize = 50;
/// One scan in this many of the log is taken (spread over the building).
pub const LOG_STRIDE: usize = 8;
/// The beams' range, metres.
pub const LOG_RANGE: f32 = 30.0;
/// Cell size of the real-laser case, metres.
pub const LOG_CS: f32 = 0.05;
/// The beams: 1° (the log's beam spacing, checked on reading), 30 m,
/// reliable from 5 cm.
pub const LOG_FOV: FieldOfView =
    cpm::field_of_view!(LOG_RANGE, core::f32::consts::PI / 180.0, 0.05);
/// Clear margin around the scans' bounding box, metres.
const MARGIN: f32 = 1.0;

/// One scan: the laser's pose, its beam layout and the readings in both
/// mappers' forms.
#[derive(Debug, Clone)]
pub struct LogScan {
    pub pose: Pose,
    pub start: f32,
    pub increment: f32,
    /// For `cpm`'s `update_scan`.
    pub measurements: Vec<Measurement>,
    /// For `RayGrid::insert_scan` (`None`: skipped).
    pub ranges: Vec<Option<f32>>,
}

/// The scans and a map that holds all of their cones.
#[derive(Debug, Clone)]
pub struct LaserLog {
    pub scans: Vec<LogScan>,
    pub fov: FieldOfView,
    pub width: usize,
    pub height: usize,
    pub origin: (f32, f32),
    pub geometry: Geometry,
}

impl LaserLog {
    /// An unknown map of the log's size, as a view over `cells` (which
    /// [`LaserLog::cells`] makes).
    pub fn view<'a>(&self, cells: &'a mut [f32]) -> GridViewMut<'a> {
        GridViewMut::from_slice(cells, self.width, self.height, self.geometry, Clamp::PAPER)
            .unwrap()
    }

    /// The cells of an unknown map of the log's size.
    pub fn cells(&self) -> Vec<f32> {
        vec![0.5; self.width * self.height]
    }
}

/// The shared log's directory: `../shared/data/carmen` beside the
/// repository, or `$CPM_CARMEN_DIR` when set (an empty or missing directory
/// shows the benches' `SKIPPED` path).
pub fn data_dir() -> PathBuf {
    std::env::var_os("CPM_CARMEN_DIR").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/carmen"),
        PathBuf::from,
    )
}

/// Read the workload at `cs` metres per cell; `None` when the shared data is
/// not there. Panics on a log that is there but unreadable (a bench, not a
/// library).
pub fn load(cs: f32) -> Option<LaserLog> {
    let path = data_dir().join("aces-corrected.log.gz");
    if !path.is_file() {
        return None;
    }
    let reader = Reader::open(&path, Options::default()).expect("open the ACES log");
    let mut scans = Vec::new();
    for scan in reader.step_by(LOG_STRIDE).take(LOG_SCANS) {
        let scan = scan.expect("a readable ACES scan");
        let measurements: Vec<Measurement> = (0..scan.ranges.len())
            .map(|i| match scan.measurement(i) {
                Measurement::NoReturn => Measurement::Skip,
                m => m,
            })
            .collect();
        let ranges = measurements
            .iter()
            .map(|m| match *m {
                Measurement::Range(r) => Some(r),
                _ => None,
            })
            .collect();
        scans.push(LogScan {
            pose: scan.pose,
            start: scan.start_angle,
            increment: scan.angle_increment,
            measurements,
            ranges,
        });
    }
    assert_eq!(scans.len(), LOG_SCANS, "the ACES log has too few scans");
    for s in &scans {
        assert!(
            (s.increment - LOG_FOV.angle()).abs() < 1e-6,
            "the ACES beams are 1° apart"
        );
    }
    let fov = LOG_FOV;
    // Bounding box of the sensor positions and the beams' ends (clipped to
    // the range), plus a margin wider than a cone's half-width at 30 m.
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for s in &scans {
        let mut grow = |x: f32, y: f32| {
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        };
        grow(s.pose.x, s.pose.y);
        for (k, r) in s.ranges.iter().enumerate() {
            if let Some(r) = r {
                let a = s.pose.theta + s.start + k as f32 * s.increment;
                let r = r.min(LOG_RANGE);
                grow(s.pose.x + r * a.cos(), s.pose.y + r * a.sin());
            }
        }
    }
    let origin = (
        ((x0 - MARGIN) / cs).floor() * cs,
        ((y0 - MARGIN) / cs).floor() * cs,
    );
    let width = ((x1 + MARGIN - origin.0) / cs).ceil() as usize;
    let height = ((y1 + MARGIN - origin.1) / cs).ceil() as usize;
    let geometry = Geometry::new(cs, origin.0, origin.1).expect("the map's geometry");
    Some(LaserLog {
        scans,
        fov,
        width,
        height,
        origin,
        geometry,
    })
}
