//! The thread of a training job: waits for the training slot, then runs the trainer into the job's run
//! directory, publishing each iteration's metrics.

use std::sync::Mutex;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{Result, anyhow};
use ictrl_learn::{IterationLog, MetricsLine, StopReason};

use super::spec::{TrainSpec, train_config};
use super::events::JobEvent;
use super::{Job, JobHost, JobState, lock, tracks};

pub(super) fn run_train(job: &Job, host: &impl JobHost, t: &TrainSpec, motions: &[String], slot: &Mutex<()>) -> Result<JobState> {
    // Wait for the training slot (one trainer at a time), staying cancellable.
    let _slot = loop {
        if job.cancel.load(Ordering::SeqCst) {
            return Ok(JobState::Cancelled);
        }
        match slot.try_lock() {
            Ok(guard) => break guard,
            Err(std::sync::TryLockError::Poisoned(p)) => break p.into_inner(),
            Err(std::sync::TryLockError::WouldBlock) => std::thread::sleep(Duration::from_millis(100)),
        }
    };
    job.set_state(JobState::Running);
    let run_dir = job.run_dir.clone().ok_or_else(|| anyhow!("training job without a run directory"))?;
    let run_id = run_dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let config = train_config(host, t, motions).map_err(anyhow::Error::from)?;
    let tracks = tracks(host, &t.options.robot, motions)?;
    let started = Instant::now();
    let (minutes, steps) = (t.options.minutes, t.options.steps);
    let summary = ictrl_learn::train(config, tracks, &run_dir, t.resume, job.cancel.clone(), |log: &IterationLog| {
        let mut progress = 0.0f64;
        if let Some(n) = steps {
            progress = progress.max(log.global_step as f64 / n.max(1) as f64);
        }
        if let Some(m) = minutes {
            progress = progress.max(started.elapsed().as_secs_f64() / (m * 60.0));
        }
        let progress = progress.clamp(0.0, 1.0);
        // The same line the trainer appends to metrics.jsonl.
        let line = MetricsLine::from(log);
        let checkpoint = log.checkpoint.as_ref().map(|_| run_id.clone());
        {
            let mut s = lock(&job.status);
            s.progress = progress;
            s.iteration = log.iteration;
            s.global_step = log.global_step;
            s.metrics = Some(log.metrics.clone());
            s.aps = log.aps.clone();
            if checkpoint.is_some() {
                s.checkpoint = checkpoint.clone();
            }
        }
        lock(&job.lines).push(line.clone());
        job.emit(&JobEvent::Metrics {
            state: JobState::Running,
            progress,
            iteration: log.iteration,
            global_step: log.global_step,
            metrics: line,
            aps: log.aps.clone(),
            checkpoint,
        });
    })?;
    if summary.checkpoint.is_some() {
        lock(&job.status).checkpoint = Some(run_id);
    }
    Ok(match summary.stop {
        StopReason::Budget => JobState::Done,
        StopReason::Cancelled => JobState::Cancelled,
    })
}

