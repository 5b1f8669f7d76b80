//! The messages of a job's event stream (`GET /api/jobs/{id}/events`), one typed enum, serialised with a
//! `type` tag.

use ictrl_learn::{MetricsLine, MotionPriority};
use serde::Serialize;

use super::{JobState, JobStatus};

#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum JobEvent {
    /// Where the job stands: sent first to every new follower, then on each change of state.
    State {
        state: JobState,
        progress: f64,
        iteration: u64,
        global_step: u64,
        #[schema(value_type = Vec<Object>)]
        aps: Vec<MotionPriority>,
        checkpoint: Option<String>,
        error: Option<String>,
    },
    /// A training iteration: its metrics line (`ictrl_learn::MetricsLine`, as in `metrics.jsonl`) and the
    /// scheduler's state.
    Metrics {
        state: JobState,
        progress: f64,
        iteration: u64,
        global_step: u64,
        #[schema(value_type = Object)]
        metrics: MetricsLine,
        #[schema(value_type = Vec<Object>)]
        aps: Vec<MotionPriority>,
        /// Set when this iteration wrote a checkpoint.
        checkpoint: Option<String>,
    },
    /// An evaluation's progress, twice a second.
    Progress { state: JobState, progress: f64 },
    /// The last message: how the job ended. The server closes the stream after it.
    End { state: JobState, error: Option<String>, checkpoint: Option<String>, progress: f64 },
}

impl JobEvent {
    pub fn state(s: &JobStatus) -> Self {
        JobEvent::State {
            state: s.state,
            progress: s.progress,
            iteration: s.iteration,
            global_step: s.global_step,
            aps: s.aps.clone(),
            checkpoint: s.checkpoint.clone(),
            error: s.error.clone(),
        }
    }

    pub fn end(s: &JobStatus) -> Self {
        JobEvent::End { state: s.state, error: s.error.clone(), checkpoint: s.checkpoint.clone(), progress: s.progress }
    }

    pub fn is_end(&self) -> bool {
        matches!(self, JobEvent::End { .. })
    }

    /// The message's JSON text.
    pub fn to_text(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"type\":\"error\",\"detail\":\"{e}\"}}"))
    }
}
