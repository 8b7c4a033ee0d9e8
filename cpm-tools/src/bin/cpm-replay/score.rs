//! The maps against a published picture: placement searched over
//! rotation, scale and offset; occupied-cell F1 and free-space agreement.

use std::path::Path;

use cpm_tools::eval;
use cpm_tools::replay::Report;

/// Below this F1 the best placement found is not trusted.
const MEANINGFUL_F1: f64 = 0.5;

/// Score `report`'s maps against the picture at `reference`.
pub fn print(reference: &Path, report: &Report) -> Result<(), String> {
    let named = |e: &dyn std::fmt::Display| format!("{}: {e}", reference.display());
    let published = eval::Reference::open(reference).map_err(|e| named(&e))?;
    let view = report.map.view().map_err(|e| named(&e))?;
    let (mut fit, own) = eval::fit_rotated(&published, &view).map_err(|e| named(&e))?;
    let mut best = own.f1;
    // Both maps come from the same poses, so the picture has one true
    // placement: take whichever map's search found the better one and
    // score both there.
    if let Some(base) = &report.baseline {
        let (bfit, bscore) = eval::fit_at(&published, base, fit.rotation).map_err(|e| named(&e))?;
        if bscore.f1 > own.f1 {
            fit = bfit;
            best = bscore.f1;
        }
    }
    println!(
        "fit of {}: rotation {:.2} deg, {:.4} m/pixel, top-left corner at ({:.2}, {:.2}) (rotation, scale and offset searched)",
        reference.display(),
        fit.rotation.to_degrees(),
        fit.scale,
        fit.offset_x,
        fit.offset_y
    );
    if best < MEANINGFUL_F1 {
        println!(
            "warning: the best placement found scores F1 {best:.3}: the picture and the map may not show the same place, or the placement was missed; the scores below are not meaningful"
        );
    }
    let show = |name: &str, map: &dyn cpm_tools::Occupancy| {
        let s = eval::score(&published, map, &fit);
        println!(
            "F1 {name}: {:.3} (precision {:.3}, recall {:.3}; {} map pixels, {} picture pixels)",
            s.f1, s.precision, s.recall, s.map_pixels, s.reference_pixels
        );
        let f = eval::free_agreement(&published, map, &fit);
        println!(
            "free space {name}: {:.3} (precision {:.3}, recall {:.3}; {} map pixels, {} picture pixels)",
            f.f1, f.precision, f.recall, f.map_pixels, f.reference_pixels
        );
    };
    show("cpm", &view);
    if let Some(base) = &report.baseline {
        show("baseline", base);
    }
    Ok(())
}
