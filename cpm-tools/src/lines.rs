//! What the log readers share: line-by-line input, the bad-line error and the
//! policy that decides what to do with one.

use std::fmt;
use std::io::{self, BufRead};

/// What a reader does with a bad line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Policy {
    /// Count the line as skipped and go on with the next one.
    Skip,
    /// Yield the error, then end the stream.
    #[default]
    Stop,
}

/// Why one line of a log could not be read.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum LineErrorKind {
    /// The line ends before the fields its record needs.
    Truncated {
        /// Fields the record needs (the keyword included).
        needed: usize,
        /// Fields on the line.
        got: usize,
    },
    /// A field that must be a number is not one.
    NotANumber {
        /// 1-based position of the field on the line (the keyword is 1).
        field: usize,
    },
    /// The number of readings does not fit the record: the declared count
    /// leaves too many fields on the line, is absurd, or differs from the
    /// sensor's count (the first scan's, or the rig's).
    BeamCount {
        /// Readings the line declares or holds.
        got: usize,
        /// Readings expected.
        expected: usize,
    },
    /// The pose holds a NaN or an infinity.
    NonFinitePose,
    /// A range reading is NaN, infinite or negative.
    BadRange {
        /// 0-based index of the beam.
        beam: usize,
    },
    /// A header line of a sonar log is malformed, missing or out of place.
    BadHeader(&'static str),
    /// The input ends inside this line (no end of line after it) and what
    /// it holds is not a whole record: a line cut off while it was written.
    HalfWritten {
        /// Fields on the line.
        fields: usize,
    },
}

impl fmt::Display for LineErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LineErrorKind::Truncated { needed, got } => {
                write!(f, "truncated: {got} fields, the record needs {needed}")
            }
            LineErrorKind::NotANumber { field } => write!(f, "field {field} is not a number"),
            LineErrorKind::BeamCount { got, expected } => {
                write!(f, "wrong beam count: {got} readings, expected {expected}")
            }
            LineErrorKind::NonFinitePose => f.write_str("the pose is NaN or infinite"),
            LineErrorKind::BadRange { beam } => {
                write!(f, "reading {beam} is NaN, infinite or negative")
            }
            LineErrorKind::BadHeader(what) => write!(f, "bad header: {what}"),
            LineErrorKind::HalfWritten { fields } => write!(
                f,
                "half-written: the input ends inside this line ({fields} fields, no end of line)"
            ),
        }
    }
}

/// A bad line: its 1-based number in the file and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LineError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub kind: LineErrorKind,
}

impl fmt::Display for LineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.kind)
    }
}

impl std::error::Error for LineError {}

/// Where and why the input broke off after some of it was read: a `.gz`
/// file cut short or corrupt, a disk error. Every line before `line` was
/// read whole.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputBreak {
    /// 1-based number of the line the input broke in (the line after the
    /// last whole one when it broke between two lines).
    pub line: usize,
    /// Bytes of the log's text (after decompression) read before the
    /// break: the offset at which the text stops.
    pub byte: u64,
    /// Whether the break cut a line in two (its first part was read as an
    /// unterminated last line).
    pub mid_line: bool,
    /// The I/O error's kind (a truncated `.gz` is
    /// [`io::ErrorKind::UnexpectedEof`]).
    pub kind: io::ErrorKind,
    /// The I/O error's message.
    pub message: String,
}

impl fmt::Display for InputBreak {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = if self.mid_line {
            "inside"
        } else {
            "at the start of"
        };
        write!(
            f,
            "the input breaks off {at} line {}, byte {} of the log's text: {}",
            self.line, self.byte, self.message
        )
    }
}

/// Why a reader stopped: the input failed, or a line was bad under
/// [`Policy::Stop`].
#[derive(Debug)]
#[non_exhaustive]
pub enum ReadError {
    /// The input could not be opened or read at all.
    Io(io::Error),
    /// A bad line, under [`Policy::Stop`].
    Line(LineError),
    /// The input broke off after some of it was read (a truncated or
    /// corrupt `.gz`): what came before it was yielded, nothing after.
    Broken(InputBreak),
    /// A ROS 2 bag could not be read ([`crate::rosbag`]).
    Bag(crate::rosbag::BagError),
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ReadError::Io(e) => write!(f, "read error: {e}"),
            ReadError::Line(e) => e.fmt(f),
            ReadError::Broken(b) => b.fmt(f),
            ReadError::Bag(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ReadError::Io(e) => Some(e),
            ReadError::Line(e) => Some(e),
            ReadError::Broken(_) => None,
            ReadError::Bag(e) => Some(e),
        }
    }
}

impl From<io::Error> for ReadError {
    fn from(e: io::Error) -> Self {
        ReadError::Io(e)
    }
}

/// A line-by-line reader that numbers the lines and never fails on bytes
/// that are not UTF-8 (they become U+FFFD, which no number parses).
///
/// When the input breaks off (an I/O error after some bytes, a truncated
/// `.gz`), the part of the line read before the break is returned first as
/// an unterminated line, then the break as [`ReadError::Broken`], then
/// the end: the same lines as a file cut cleanly at the break.
#[derive(Debug)]
pub(crate) struct Lines<R> {
    input: R,
    bytes: Vec<u8>,
    text: String,
    number: usize,
    offset: u64,
    unterminated: bool,
    pending: Option<io::Error>,
    ended: bool,
}

impl<R: BufRead> Lines<R> {
    pub(crate) fn new(input: R) -> Self {
        Lines {
            input,
            bytes: Vec::new(),
            text: String::new(),
            number: 0,
            offset: 0,
            unterminated: false,
            pending: None,
            ended: false,
        }
    }

    /// Lines read so far.
    pub(crate) fn number(&self) -> usize {
        self.number
    }

    /// Whether the last line returned had no end of line (the input ended
    /// or broke off inside it).
    pub(crate) fn unterminated(&self) -> bool {
        self.unterminated
    }

    fn broken(&mut self, e: &io::Error) -> ReadError {
        self.ended = true;
        ReadError::Broken(InputBreak {
            line: if self.unterminated {
                self.number
            } else {
                self.number + 1
            },
            byte: self.offset,
            mid_line: self.unterminated,
            kind: e.kind(),
            message: e.to_string(),
        })
    }

    /// The next line without its end-of-line, or `None` at the end.
    ///
    /// # Errors
    /// [`ReadError::Broken`] once, after the last bytes read before an I/O
    /// error; then `None`.
    pub(crate) fn next_line(&mut self) -> Result<Option<(usize, &str)>, ReadError> {
        if let Some(e) = self.pending.take() {
            return Err(self.broken(&e));
        }
        if self.ended {
            return Ok(None);
        }
        self.bytes.clear();
        match self.input.read_until(b'\n', &mut self.bytes) {
            Ok(0) => {
                self.ended = true;
                return Ok(None);
            }
            Ok(_) => {}
            Err(e) if self.bytes.is_empty() => {
                self.unterminated = false;
                return Err(self.broken(&e));
            }
            // The bytes before the error are the first part of a line:
            // return them, the error next time.
            Err(e) => self.pending = Some(e),
        }
        self.number += 1;
        self.offset += self.bytes.len() as u64;
        self.unterminated = self.bytes.last() != Some(&b'\n');
        self.text.clear();
        self.text.push_str(&String::from_utf8_lossy(&self.bytes));
        Ok(Some((
            self.number,
            self.text.trim_end_matches(['\n', '\r']),
        )))
    }
}

/// The fields of one line, with the parsing helpers every record uses.
pub(crate) struct Fields<'a> {
    fields: Vec<&'a str>,
}

impl<'a> Fields<'a> {
    pub(crate) fn new(line: &'a str) -> Self {
        Fields {
            fields: line.split_ascii_whitespace().collect(),
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.fields.len()
    }

    pub(crate) fn first(&self) -> Option<&'a str> {
        self.fields.first().copied()
    }

    pub(crate) fn get(&self, i: usize) -> Option<&'a str> {
        self.fields.get(i).copied()
    }

    /// Field `i` (0-based) as a number; a missing field is a truncation.
    pub(crate) fn number(&self, i: usize) -> Result<f64, LineErrorKind> {
        let s = self.fields.get(i).ok_or(LineErrorKind::Truncated {
            needed: i + 1,
            got: self.fields.len(),
        })?;
        s.parse::<f64>()
            .map_err(|_| LineErrorKind::NotANumber { field: i + 1 })
    }

    /// Field `i` as a count (a non-negative integer, written plainly or as
    /// an integral float such as `180.0`).
    pub(crate) fn count(&self, i: usize) -> Result<usize, LineErrorKind> {
        let x = self.number(i)?;
        if x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x <= 1.0e9 {
            Ok(x as usize)
        } else {
            Err(LineErrorKind::NotANumber { field: i + 1 })
        }
    }

    /// Fields `i..i + n` as numbers, any value (NaN, infinite, negative)
    /// kept as written: a bad beam the caller maps to
    /// [`cpm::Measurement::Skip`]. A field that is not a number at all is
    /// still a bad line.
    pub(crate) fn raw_ranges(&self, i: usize, n: usize) -> Result<Vec<f32>, LineErrorKind> {
        (0..n)
            .map(|beam| Ok(self.number(i + beam)? as f32))
            .collect()
    }

    /// Fields `i..i + n` as range readings, checked finite and non-negative.
    pub(crate) fn ranges(&self, i: usize, n: usize) -> Result<Vec<f32>, LineErrorKind> {
        let mut out = Vec::with_capacity(n);
        for beam in 0..n {
            let r = self.number(i + beam)? as f32;
            if !r.is_finite() || r < 0.0 {
                return Err(LineErrorKind::BadRange { beam });
            }
            out.push(r);
        }
        Ok(out)
    }

    /// Fields `i..i + 3` as a finite pose.
    pub(crate) fn pose(&self, i: usize) -> Result<cpm::Pose, LineErrorKind> {
        let (x, y, t) = (self.number(i)?, self.number(i + 1)?, self.number(i + 2)?);
        let pose = cpm::Pose::new(x as f32, y as f32, t as f32);
        if pose.is_finite() {
            Ok(pose)
        } else {
            Err(LineErrorKind::NonFinitePose)
        }
    }
}

/// Open a file for streaming, through a gzip decoder if it starts with the
/// gzip magic bytes (whatever its name). The error names the path.
pub(crate) fn open_maybe_gz(path: &std::path::Path) -> io::Result<Box<dyn BufRead + Send>> {
    let named = |e: io::Error| io::Error::new(e.kind(), format!("{}: {e}", path.display()));
    let file = io::BufReader::new(std::fs::File::open(path).map_err(named)?);
    maybe_gz(file).map_err(named)
}

/// `input` as text: through a gzip decoder if it starts with the gzip magic
/// bytes, as it is otherwise. A `.gz` cut short or corrupt reads as the text
/// before the damage, then an I/O error (which the log readers report as
/// [`ReadError::Broken`]).
///
/// # Errors
/// The error of the first read.
///
/// # Examples
/// ```
/// use std::io::BufRead;
/// let mut r = cpm_tools::maybe_gz(&b"FLASER 1 2\n"[..])?;
/// let mut line = String::new();
/// r.read_line(&mut line)?;
/// assert_eq!(line, "FLASER 1 2\n");
/// # Ok::<(), std::io::Error>(())
/// ```
pub fn maybe_gz<R: BufRead + Send + 'static>(mut input: R) -> io::Result<Box<dyn BufRead + Send>> {
    let gz = input.fill_buf()?.starts_with(&[0x1f, 0x8b]);
    Ok(if gz {
        Box::new(io::BufReader::new(flate2::bufread::MultiGzDecoder::new(
            input,
        )))
    } else {
        Box::new(input)
    })
}
