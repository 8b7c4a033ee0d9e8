//! Prints the memory tables of the README: bytes per map size and per
//! sensor pattern.
//!
//! ```text
//! cargo run --example memory
//! ```

use cpm::{FieldOfView, Grid, Pattern, Rig, pattern_capacity};

fn main() -> Result<(), cpm::Error> {
    println!("| map (cells) | area at 10 cm | area at 5 cm | bytes |");
    println!("|---|---|---|---|");
    let grids = [
        (64, 64, core::mem::size_of::<Grid<64, 64>>()),
        (128, 128, core::mem::size_of::<Grid<128, 128>>()),
        (256, 256, core::mem::size_of::<Grid<256, 256>>()),
        (512, 512, core::mem::size_of::<Grid<512, 512>>()),
    ];
    for (w, h, bytes) in grids {
        println!(
            "| {w} × {h} | {:.1} m × {:.1} m | {:.1} m × {:.1} m | {bytes} ({:.1} KiB) |",
            w as f32 * 0.1,
            h as f32 * 0.1,
            w as f32 * 0.05,
            h as f32 * 0.05,
            bytes as f32 / 1024.0
        );
    }
    let header = core::mem::size_of::<Pattern<0>>();
    let laser = FieldOfView::new(10.0, 1.0f32.to_radians(), 0.05)?;
    println!();
    println!("| sensor | cell size | K | entries (`pattern_capacity`) | cells in view | bytes |");
    println!("|---|---|---|---|---|---|");
    for (name, fov) in [
        ("sonar 2 m, 20°", FieldOfView::POLAROID_6500),
        ("laser beam 10 m, 1°", laser),
    ] {
        for cs in [0.1f32, 0.05, 0.02] {
            for k in [1u32, 2] {
                let n = pattern_capacity(&fov, cs, k);
                let mut p: Box<Pattern<40_000>> = Box::new(Pattern::empty());
                p.build(&fov, cs, k)?;
                println!(
                    "| {name} | {:.0} cm | {k} | {n} | {} | {} |",
                    cs * 100.0,
                    p.cells_in_view(),
                    header + 4 * n
                );
            }
        }
    }
    println!();
    println!(
        "Pattern header: {header} bytes; RC-tank rig (8 sensors): {} bytes on this target ({}-bit).",
        core::mem::size_of::<Rig<'static, 8>>(),
        usize::BITS
    );
    Ok(())
}
