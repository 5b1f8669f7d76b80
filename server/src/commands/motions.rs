//! `ictrl motions`: the motion library, filtered and searched.

use anyhow::{Result, bail};
use ictrl_motions::{MotionEntry, MotionLibrary};
use ictrl_robots::DataDir;
use serde_json::{Value, json};

/// The JSON summary of one clip (also served by the API).
pub fn motion_summary(e: &MotionEntry) -> Value {
    json!({
        "id": e.id,
        "category": e.category,
        "tags": e.tags,
        "duration_s": e.duration_s,
        "frames": e.frames,
        "fps": e.fps,
        "texts": e.texts,
    })
}

/// Clips matching an optional text query and category, ranked by matched words when searching.
pub fn select<'a>(lib: &'a MotionLibrary, search: Option<&str>, category: Option<&str>) -> Result<Vec<&'a MotionEntry>> {
    if let Some(c) = category {
        if !lib.categories().iter().any(|k| k.eq_ignore_ascii_case(c)) {
            bail!("unknown category '{c}'; known: {}", lib.categories().join(", "));
        }
    }
    let entries: Vec<&MotionEntry> = match search {
        Some(q) => lib.search(q).into_iter().map(|h| h.entry).collect(),
        None => lib.list().iter().collect(),
    };
    Ok(entries.into_iter().filter(|e| category.is_none_or(|c| e.category.eq_ignore_ascii_case(c))).collect())
}

pub fn run(data: &DataDir, search: Option<&str>, category: Option<&str>, json: bool) -> Result<()> {
    let lib = MotionLibrary::load(&data.motions_dir())?;
    let entries = select(&lib, search, category)?;
    if json {
        return super::print_json(&entries.iter().map(|e| motion_summary(e)).collect::<Vec<_>>());
    }
    for e in entries {
        let text = e.texts.first().map(String::as_str).unwrap_or("");
        println!("{:<12} {:<9} {:>6.1} s  {text}", e.id, e.category, e.duration_s);
    }
    Ok(())
}
