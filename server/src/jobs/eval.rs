//! The thread of an evaluation job: the checkpoint or the baseline over the job's motions and noise levels,
//! with progress events; a checkpoint's report is also saved beside it.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result};
use ictrl_learn::{CheckpointPolicy, EvalReport};
use ictrl_sim::env::ZeroPolicy;

use super::spec::{EvalSpec, checkpoint_dir, eval_options};
use super::events::JobEvent;
use super::{Job, JobHost, JobState, lock, tracks};

pub(super) fn run_eval(job: &Job, host: &impl JobHost, e: &EvalSpec, motions: &[String]) -> Result<JobState> {
    job.set_state(JobState::Running);
    let control = job.eval_control.clone();
    let done = AtomicBool::new(false);
    std::thread::scope(|scope| {
        // Progress events twice a second while the episodes run.
        scope.spawn(|| {
            while !done.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(500));
                job.emit(&JobEvent::Progress { state: JobState::Running, progress: control.progress() });
            }
        });
        let result = (|| -> Result<JobState> {
            let report = match &e.checkpoint {
                Some(id) => {
                    let dir = checkpoint_dir(host, id).map_err(anyhow::Error::from)?;
                    let policy = CheckpointPolicy::load(&dir)?;
                    let tracks = tracks(host, policy.robot(), motions)?;
                    let (_, template) = host.robot(policy.robot())?;
                    let options = eval_options(e, Some(policy.config().delta));
                    let report = ictrl_learn::evaluate_with(&policy, &template, &tracks, &options, &control)?;
                    save_report(&dir, &job.id, &report)?;
                    report
                }
                None => {
                    let robot = e.robot.clone().unwrap_or_default();
                    let (entry, template) = host.robot(&robot)?;
                    let tracks = tracks(host, &robot, motions)?;
                    let zero = ZeroPolicy { dof: entry.dof() };
                    ictrl_learn::evaluate_with(&zero, &template, &tracks, &eval_options(e, None), &control)?
                }
            };
            lock(&job.status).report = Some(report);
            Ok(JobState::Done)
        })();
        done.store(true, Ordering::SeqCst);
        result
    })
}


/// Directory of a checkpoint's evaluation reports.
pub const EVALS_DIR: &str = "evals";

/// Writes an evaluation report into `CHECKPOINT/evals/` (temp file + rename).
fn save_report(checkpoint: &Path, job: &str, report: &EvalReport) -> Result<()> {
    let dir = checkpoint.join(EVALS_DIR);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let stamp = jiff::Zoned::now().strftime("%Y%m%d-%H%M%S").to_string();
    let path = dir.join(format!("{stamp}-{job}.json"));
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_vec_pretty(report)?).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
