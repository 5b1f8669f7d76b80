//! Times parsing (and converting) every clip of the motion library.
//!
//! ```text
//! cargo run --release -p ictrl-motions --example parse_all [-- <motions dir>]
//! ```
//!
//! The motions directory defaults to `$ICTRL_DATA/motions`, or else `../shared/motions` next to the workspace.

use ictrl_motions::{Bvh, HumanMotion, HumanMotionConfig, MotionLibrary};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = match std::env::args_os().nth(1) {
        Some(dir) => PathBuf::from(dir),
        None => match std::env::var_os("ICTRL_DATA") {
            Some(data) => PathBuf::from(data).join("motions"),
            None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/motions"),
        },
    };
    let library = MotionLibrary::load(&dir)?;
    let mut texts = Vec::new();
    for entry in library.list() {
        let path = library.bvh_path(&entry.id)?;
        texts.push(std::fs::read_to_string(&path)?);
    }
    let bytes: usize = texts.iter().map(String::len).sum();

    let start = Instant::now();
    let mut parsed = Vec::with_capacity(texts.len());
    for text in &texts {
        parsed.push(Bvh::parse(text)?);
    }
    let parse_s = start.elapsed().as_secs_f64();
    let frames: usize = parsed.iter().map(Bvh::num_frames).sum();

    let start = Instant::now();
    let config = HumanMotionConfig::default();
    let mut output_frames = 0;
    for bvh in &parsed {
        output_frames += HumanMotion::from_bvh(bvh, &config)?.num_frames();
    }
    let convert_s = start.elapsed().as_secs_f64();

    println!(
        "parsed {} clips, {:.1} MB, {frames} frames in {:.1} ms ({:.0} MB/s)",
        parsed.len(),
        bytes as f64 / 1e6,
        parse_s * 1e3,
        bytes as f64 / 1e6 / parse_s
    );
    println!(
        "converted to {output_frames} frames at 60 fps with forward kinematics in {:.1} ms",
        convert_s * 1e3
    );
    Ok(())
}
