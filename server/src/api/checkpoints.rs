//! `/api/checkpoints`: trained policies on disk, one folder each in the checkpoints directory (a training
//! run written by `ictrl train` or a job, or a shipped policy: `policy/`, `config.json`, `eval.json`,
//! `README.md`).

use std::path::Path;
use std::sync::Arc;

use axum::Json;
use axum::Router;
use axum::extract::{Path as UrlPath, State};
use axum::http::StatusCode;
use axum::routing::get;
use ictrl_learn::checkpoint::{CONFIG_FILE, LATEST_FILE};
use ictrl_learn::policy::resolve_policy_dir;
use ictrl_learn::{EvalReport, PolicyConfig, TrainConfig};
use ictrl_robots::Robot;
use ictrl_sim::env::{Policy, ZeroPolicy};

use super::error::{AppError, ApiResult, check_id};
use super::state::AppState;
use crate::jobs::{EVALS_DIR, checkpoint_dir};
use crate::views::{CheckpointDetail, CheckpointSummary, ErrorBody, EvalEntry, EvalSummary, TrainingProgress};

/// The evaluation report shipped with a checkpoint (beside `policy/`).
pub const SHIPPED_EVAL_FILE: &str = "eval.json";
/// A shipped checkpoint documents itself; the API does not delete those.
pub const README_FILE: &str = "README.md";

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/checkpoints", get(checkpoints_list))
        .route("/checkpoints/{id}", get(checkpoints_get).delete(checkpoints_delete))
}

/// The policy name that stands for a robot's library policy, or `zero` when it has none.
pub const DEFAULT_POLICY: &str = "default";

/// The checkpoint id a robot's library policy has: `<robot>-library`.
pub fn library_id(robot: &str) -> String {
    format!("{robot}-library")
}

/// The id of a robot's library policy ([`library_id`]), one policy over the motion library, when it exists and
/// drives that robot.
pub fn library_policy(state: &AppState, robot: &str) -> Option<String> {
    let id = library_id(robot);
    let dir = state.inner.config.checkpoints_dir.join(&id);
    let policy: PolicyConfig = read(&resolve_policy_dir(&dir).ok()?.join(CONFIG_FILE))?;
    (policy.robot == robot).then_some(id)
}

/// The policy a rollout asks for: `zero` or a checkpoint id in the checkpoints folder.
pub fn policy_for(state: &AppState, policy: &str, robot: &Arc<Robot>) -> ApiResult<Box<dyn Policy>> {
    if policy == "zero" {
        return Ok(Box::new(ZeroPolicy { dof: robot.dof() }));
    }
    let dir = checkpoint_dir(state, policy)?;
    crate::policies::load_checkpoint_policy(&dir, robot).map_err(AppError::from_context)
}

fn read<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}

fn modified(path: &Path) -> Option<String> {
    let t = std::fs::metadata(path).ok()?.modified().ok()?;
    jiff::Timestamp::try_from(t).ok()?.round(jiff::Unit::Second).ok().map(|t| t.to_string())
}

/// Evaluation reports of a checkpoint, newest first: the shipped `eval.json`, then `evals/*.json`.
fn eval_reports(dir: &Path) -> Vec<(String, EvalReport)> {
    let mut files: Vec<(std::time::SystemTime, String, std::path::PathBuf)> = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir.join(EVALS_DIR)) {
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "json") {
                let t = e.metadata().and_then(|m| m.modified()).unwrap_or(std::time::UNIX_EPOCH);
                files.push((t, format!("{EVALS_DIR}/{}", e.file_name().to_string_lossy()), p));
            }
        }
    }
    files.sort_by(|a, b| b.0.cmp(&a.0));
    let shipped = dir.join(SHIPPED_EVAL_FILE);
    let mut out: Vec<(String, EvalReport)> =
        read(&shipped).map(|r| (SHIPPED_EVAL_FILE.to_string(), r)).into_iter().collect();
    out.extend(files.into_iter().filter_map(|(_, name, p)| read(&p).map(|r| (name, r))));
    out
}

/// The σ = 0 (or first) level's means of a report, flat, for listings.
fn eval_summary(file: &str, r: &EvalReport) -> Option<EvalSummary> {
    let level = r.levels.iter().find(|l| l.noise_deg == 0.0).or(r.levels.first())?;
    Some(EvalSummary {
        mean: level.mean.clone(),
        noise_deg: level.noise_deg,
        motions: level.motions.len(),
        file: file.to_string(),
    })
}

/// A listing entry for checkpoint folder `dir`, or `None` when it holds no policy yet.
fn entry(state: &AppState, id: &str, dir: &Path) -> Option<(CheckpointSummary, PolicyConfig)> {
    let policy_dir = resolve_policy_dir(dir).ok()?;
    let policy: PolicyConfig = read(&policy_dir.join(CONFIG_FILE))?;
    let evals = eval_reports(dir);
    let summary = CheckpointSummary {
        id: id.to_string(),
        robot: policy.robot.clone(),
        motions: policy.motions.clone(),
        iteration: policy.iteration,
        env_steps: policy.global_step,
        delta: policy.delta,
        created: modified(&policy_dir.join(CONFIG_FILE)),
        run: dir.join(LATEST_FILE).is_file(),
        shipped: dir.join(README_FILE).is_file(),
        library: id == library_id(&policy.robot),
        method: policy.method(),
        observation: policy.observation,
        training_job: state.inner.jobs.writer_of(dir).map(|j| j.id.clone()),
        eval: evals.first().and_then(|(f, r)| eval_summary(f, r)),
    };
    Some((summary, policy))
}

/// Every checkpoint with a policy, sorted by id.
#[utoipa::path(get, path = "/api/checkpoints", responses((status = 200, body = Vec<CheckpointSummary>)))]
pub async fn checkpoints_list(State(state): State<AppState>) -> ApiResult<Json<Vec<CheckpointSummary>>> {
    let st = state.clone();
    let out = tokio::task::spawn_blocking(move || {
        let root = &st.inner.config.checkpoints_dir;
        let mut out = Vec::new();
        if let Ok(entries) = std::fs::read_dir(root) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                if check_id("checkpoint", &name).is_err() || name.starts_with('.') || !e.path().is_dir() {
                    continue;
                }
                if let Some((v, _)) = entry(&st, &name, &e.path()) {
                    out.push(v);
                }
            }
        }
        out.sort_by(|a: &CheckpointSummary, b| a.id.cmp(&b.id));
        out
    })
    .await
    .map_err(|e| AppError::Internal(e.into()))?;
    Ok(Json(out))
}

/// One checkpoint: the listing entry plus its policy config, training config, evaluation reports, the
/// last training metrics line and its README.
#[utoipa::path(get, path = "/api/checkpoints/{id}", params(("id" = String, Path)),
    responses((status = 200, body = CheckpointDetail), (status = 404, body = ErrorBody)))]
pub async fn checkpoints_get(State(state): State<AppState>, UrlPath(id): UrlPath<String>) -> ApiResult<Json<CheckpointDetail>> {
    let dir = checkpoint_dir(&state, &id)?;
    let st = state.clone();
    let out = tokio::task::spawn_blocking(move || -> ApiResult<CheckpointDetail> {
        let (summary, policy) =
            entry(&st, &id, &dir).ok_or_else(|| AppError::not_found(format!("checkpoint '{id}' holds no policy yet")))?;
        let config_path = resolve_policy_dir(&dir)
            .ok()
            .and_then(|p| p.parent().map(|c| c.join(CONFIG_FILE)))
            .filter(|p| p.is_file())
            .unwrap_or_else(|| dir.join(CONFIG_FILE));
        let evals = eval_reports(&dir)
            .into_iter()
            .map(|(file, report)| EvalEntry { summary: eval_summary(&file, &report), file, report })
            .collect();
        let mut lines = ictrl_learn::read_metrics(&dir).unwrap_or_default();
        Ok(CheckpointDetail {
            summary,
            policy,
            config: read::<TrainConfig>(&config_path),
            evals,
            training: TrainingProgress { metrics_lines: lines.len(), last: lines.pop() },
            readme: std::fs::read_to_string(dir.join(README_FILE)).ok(),
        })
    })
    .await
    .map_err(|e| AppError::Internal(e.into()))??;
    Ok(Json(out))
}

/// Deletes a checkpoint folder: refused while a job trains into it, and for shipped checkpoints (those with
/// a README.md; delete those by hand).
#[utoipa::path(delete, path = "/api/checkpoints/{id}", params(("id" = String, Path)),
    responses((status = 204), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
        (status = 409, description = "a job is training into it, or it is shipped", body = ErrorBody)))]
pub async fn checkpoints_delete(State(state): State<AppState>, UrlPath(id): UrlPath<String>) -> ApiResult<StatusCode> {
    let dir = checkpoint_dir(&state, &id)?;
    if let Some(job) = state.inner.jobs.writer_of(&dir) {
        return Err(AppError::Conflict(format!("job {} is training into checkpoint '{id}'; cancel it first", job.id)));
    }
    if dir.join(README_FILE).is_file() {
        return Err(AppError::Conflict(format!(
            "checkpoint '{id}' is a shipped checkpoint (it has a README.md); the API does not delete those"
        )));
    }
    if resolve_policy_dir(&dir).is_err() && !dir.join(LATEST_FILE).is_file() {
        return Err(AppError::bad(format!("'{id}' is not a checkpoint folder")));
    }
    tokio::task::spawn_blocking(move || std::fs::remove_dir_all(&dir))
        .await
        .map_err(|e| AppError::Internal(e.into()))?
        .map_err(|e| AppError::Internal(e.into()))?;
    Ok(StatusCode::NO_CONTENT)
}
