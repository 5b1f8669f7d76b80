//! Prints what `import::detect` finds for every clip of a motions directory (a check that it reads the shipped
//! CMU clips as the manifest describes them).
//!
//! `cargo run --release -p ictrl-motions --example detect_all -- ../shared/motions`

use ictrl_motions::import::{ImportOptions, detect};
use ictrl_motions::MotionLibrary;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args().nth(1).unwrap_or_else(|| "../shared/motions".into());
    let library = MotionLibrary::load(std::path::Path::new(&dir))?;
    for entry in library.list() {
        let bvh = library.load_bvh(&entry.id)?;
        let report = detect(&bvh, &ImportOptions::default())?;
        let s = &report.settings;
        println!(
            "{:<12} {:<6} up {} left {} unit {} ({:.3} m head) skip {} (manifest {}) {}",
            entry.id, s.naming, s.axes.up, s.axes.left, report.unit, report.head_height_m, s.skip_first_frame,
            entry.tpose_frame0, report.first_frame
        );
    }
    Ok(())
}
