//! `metrics.jsonl`: one JSON line per training iteration in the run directory, appended by the trainer, cut
//! back to the checkpoint on resume, read by the server and the scripts.

use std::collections::BTreeMap;
use std::fs::{self, OpenOptions};
use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Result};

/// The metrics file in the run directory.
pub const METRICS_FILE: &str = "metrics.jsonl";

/// One line of `metrics.jsonl`: an iteration's log without the APS table, metrics flattened into the object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsLine {
    pub iteration: u64,
    pub global_step: u64,
    pub time_s: f64,
    #[serde(flatten)]
    pub metrics: BTreeMap<String, f64>,
}

/// Appends `line` to the run's `metrics.jsonl`, in one write call, so a process killed mid-append leaves
/// whole lines and at most a torn last one without its newline (which readers skip and a resume drops).
pub fn append(run_dir: &Path, line: &MetricsLine) -> Result<()> {
    let text = serde_json::to_string(line).map_err(|e| LearnError::Invalid(format!("metrics line: {e}")))?;
    let path = run_dir.join(METRICS_FILE);
    let mut f = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(LearnError::io(format!("opening {}", path.display())))?;
    f.write_all(format!("{text}\n").as_bytes()).map_err(LearnError::io(format!("writing {}", path.display())))
}

/// Drops the lines of iterations after `iteration` (logged by a call that died before its next checkpoint)
/// and any torn line, so a resumed run's log has each iteration once.
pub fn truncate(run_dir: &Path, iteration: u64) -> Result<()> {
    let path = run_dir.join(METRICS_FILE);
    let Ok(text) = fs::read_to_string(&path) else { return Ok(()) };
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| serde_json::from_str::<MetricsLine>(l).is_ok_and(|m| m.iteration <= iteration))
        .collect();
    if kept.len() == text.lines().count() && (text.is_empty() || text.ends_with('\n')) {
        return Ok(());
    }
    let tmp = run_dir.join(format!(".{METRICS_FILE}.tmp-{}", std::process::id()));
    let mut body = kept.join("\n");
    if !body.is_empty() {
        body.push('\n');
    }
    fs::write(&tmp, body).map_err(LearnError::io(format!("writing {}", tmp.display())))?;
    fs::rename(&tmp, &path).map_err(LearnError::io(format!("replacing {}", path.display())))
}

/// Reads a run's `metrics.jsonl`. A torn last line (no newline: the writer was killed mid-append) is
/// skipped; any other line that does not parse is an error naming the file.
pub fn read_metrics(run_dir: &Path) -> Result<Vec<MetricsLine>> {
    let path = run_dir.join(METRICS_FILE);
    let text = fs::read_to_string(&path).map_err(LearnError::io(format!("reading {}", path.display())))?;
    let complete = if text.ends_with('\n') { text.as_str() } else { text.rsplit_once('\n').map_or("", |(head, _)| head) };
    complete
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            serde_json::from_str::<MetricsLine>(l)
                .map_err(|e| LearnError::CorruptCheckpoint { path: path.clone(), detail: e.to_string() })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(iteration: u64) -> MetricsLine {
        MetricsLine { iteration, global_step: iteration * 10, time_s: 1.0, metrics: BTreeMap::from([("x".into(), 0.5)]) }
    }

    #[test]
    fn a_torn_last_line_is_skipped_by_readers_and_dropped_on_resume() {
        let dir = std::env::temp_dir().join(format!("ictrl-metrics-{}", std::process::id()));
        fs::create_dir_all(&dir).expect("dir");
        for i in 1..=3 {
            append(&dir, &line(i)).expect("append");
        }
        // A writer killed mid-append: half of line 4, no newline.
        let torn = serde_json::to_string(&line(4)).expect("json");
        let mut f = OpenOptions::new().append(true).open(dir.join(METRICS_FILE)).expect("open");
        f.write_all(&torn.as_bytes()[..torn.len() / 2]).expect("write");
        drop(f);
        assert_eq!(read_metrics(&dir).expect("readable").len(), 3);
        truncate(&dir, 2).expect("truncate");
        assert_eq!(read_metrics(&dir).expect("readable").iter().map(|l| l.iteration).collect::<Vec<_>>(), vec![1, 2]);
        append(&dir, &line(3)).expect("append after the cut");
        assert_eq!(read_metrics(&dir).expect("readable").len(), 3);
        // A broken line in the middle is an error, not silently dropped.
        fs::write(dir.join(METRICS_FILE), "{\"iteration\": 1}\nnot json\n").expect("write");
        assert!(read_metrics(&dir).is_err());
        let _ = fs::remove_dir_all(&dir);
    }
}
