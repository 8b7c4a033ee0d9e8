//! A team leader process for roaming robots, over stdin and stdout.
//!
//! ```text
//! cpm-leader --db leader.redb [--cell-size 0.1] [--export DIR]
//! ```
//!
//! Reads packets framed as a 4-byte little-endian length and the bytes,
//! answers each with a 4-byte length (0: no reply) and the reply's bytes.
//! State lives in the `redb` file; kill the process at any time and start it
//! again on the same file. With `--export DIR` it writes the stored team
//! map as `DIR/team.pgm` and `DIR/team.yaml` (ROS `map_server`) and exits.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use cpm::Clamp;
use cpm_leader::frame::Frame;
use cpm_leader::leader::Leader;
use cpm_leader::store::RedbStore;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cpm-leader: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut db = None;
    let mut cell = 0.1f32;
    let mut export = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--db" => db = args.next().map(PathBuf::from),
            "--cell-size" => cell = args.next().ok_or("--cell-size needs a value")?.parse()?,
            "--export" => export = args.next().map(PathBuf::from),
            "--help" | "-h" => {
                println!("cpm-leader --db FILE [--cell-size M] [--export DIR]");
                return Ok(());
            }
            other => return Err(format!("unknown argument {other:?}").into()),
        }
    }
    let db = db.ok_or("--db FILE is required")?;
    let frame = Frame::new(cell, 0.0, 0.0).map_err(|e| format!("--cell-size: {e}"))?;
    let mut leader = Leader::open(RedbStore::open(&db)?, frame, Clamp::PAPER)?;
    if let Some(dir) = export {
        std::fs::create_dir_all(&dir)?;
        let (c, w, h) = leader
            .map()
            .extent()
            .ok_or("the stored team map is empty")?;
        leader.map().write_map_server(c, w, h, &dir, "team")?;
        return Ok(());
    }
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let (mut input, mut output) = (stdin.lock(), stdout.lock());
    loop {
        let mut len = [0u8; 4];
        match input.read_exact(&mut len) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e.into()),
        }
        let n = usize::try_from(u32::from_le_bytes(len))?;
        if n > 1 << 20 {
            return Err(format!("a frame of {n} bytes is too long").into());
        }
        let mut packet = vec![0u8; n];
        input.read_exact(&mut packet)?;
        // A bad packet gets no reply (the robot retransmits); a store
        // failure ends the process (restart it on the same file).
        let reply = match leader.receive(&packet) {
            Ok(r) => r,
            Err(cpm_leader::leader::LeaderError::Store(e)) => return Err(e.into()),
            Err(_) => None,
        };
        let reply = reply.unwrap_or_default();
        output.write_all(&u32::try_from(reply.len())?.to_le_bytes())?;
        output.write_all(&reply)?;
        output.flush()?;
    }
}
