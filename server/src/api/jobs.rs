//! `/api/jobs`: background training and evaluation (see [`crate::jobs`]).

use std::sync::Arc;

use axum::Json;
use axum::Router;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::IntoResponse;
use axum::routing::{get, post};
use futures_util::{SinkExt, StreamExt};
use ictrl_learn::MetricsLine;
use tokio::sync::broadcast::error::RecvError;

use super::error::ApiResult;
use super::json::ApiJson;
use super::state::AppState;
use crate::jobs::events::JobEvent;
use crate::jobs::{Job, JobSpec, JobStatus, JobSummary};
use crate::views::{ErrorBody, JobCancelled, JobCreated};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/jobs", post(jobs_create).get(jobs_list))
        .route("/jobs/{id}", get(jobs_get))
        .route("/jobs/{id}/metrics", get(jobs_metrics))
        .route("/jobs/{id}/cancel", post(jobs_cancel))
        .route("/jobs/{id}/events", get(jobs_events))
}

/// Starts a training or evaluation job (see docs/API.md for the fields).
#[utoipa::path(post, path = "/api/jobs",
    request_body(content = Object, description = "`{kind: \"train\", ...}` or `{kind: \"eval\", ...}` (docs/API.md)"),
    responses((status = 201, body = JobCreated), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
        (status = 409, body = ErrorBody), (status = 429, body = ErrorBody)))]
pub async fn jobs_create(State(state): State<AppState>, ApiJson(spec): ApiJson<JobSpec>) -> ApiResult<impl IntoResponse> {
    let st = state.clone();
    // Validation reads checkpoints and the library: off the runtime.
    let job = tokio::task::spawn_blocking(move || st.inner.jobs.start(&st, spec))
        .await
        .map_err(|e| super::error::AppError::Internal(e.into()))??;
    Ok((StatusCode::CREATED, Json(JobCreated { id: job.id.clone(), checkpoint: job.status().checkpoint })))
}

/// Every job of this server run, oldest first.
#[utoipa::path(get, path = "/api/jobs", responses((status = 200, body = Vec<JobSummary>)))]
pub async fn jobs_list(State(state): State<AppState>) -> Json<Vec<JobSummary>> {
    let mut jobs = state.inner.jobs.list();
    jobs.sort_by_key(|j| j.id.trim_start_matches('j').parse::<u64>().unwrap_or(u64::MAX));
    Json(jobs.iter().map(|j| j.summary()).collect())
}

/// A job's state, progress, latest metrics, APS state, checkpoint, report and error.
#[utoipa::path(get, path = "/api/jobs/{id}", params(("id" = String, Path)),
    responses((status = 200, body = JobStatus), (status = 404, body = ErrorBody)))]
pub async fn jobs_get(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<JobStatus>> {
    Ok(Json(state.inner.jobs.get(&id)?.status()))
}

/// Every metrics line of a training job so far.
#[utoipa::path(get, path = "/api/jobs/{id}/metrics", params(("id" = String, Path)),
    responses((status = 200, description = "`[{iteration, global_step, time_s, <metric>: value, ...}]` (`ictrl_learn::MetricsLine`)",
        body = Vec<Object>), (status = 404, body = ErrorBody)))]
pub async fn jobs_metrics(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<Vec<MetricsLine>>> {
    Ok(Json(state.inner.jobs.get(&id)?.metrics_lines()))
}

/// Asks a job to stop; it keeps its last checkpoint.
#[utoipa::path(post, path = "/api/jobs/{id}/cancel", params(("id" = String, Path)),
    responses((status = 202, body = JobCancelled), (status = 404, body = ErrorBody)))]
pub async fn jobs_cancel(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<impl IntoResponse> {
    let job = state.inner.jobs.get(&id)?;
    job.cancel();
    Ok((StatusCode::ACCEPTED, Json(JobCancelled { id: job.id.clone(), state: job.status().state })))
}

/// Live events of a job: a `state` snapshot first, then `metrics` / `progress` / `state` messages and a
/// final `end`.
#[utoipa::path(get, path = "/api/jobs/{id}/events", params(("id" = String, Path)),
    responses((status = 101, description = "the stream of `JobEvent`s"), (status = 404, body = ErrorBody)))]
pub async fn jobs_events(State(state): State<AppState>, Path(id): Path<String>, ws: WebSocketUpgrade) -> ApiResult<impl IntoResponse> {
    let job = state.inner.jobs.get(&id)?;
    Ok(ws.on_upgrade(move |socket| follow(socket, job)))
}

async fn follow(socket: WebSocket, job: Arc<Job>) {
    let (mut sink, mut stream) = socket.split();
    // Subscribe before the snapshot so nothing falls between them.
    let mut events = job.events.subscribe();
    let s = job.status();
    if sink.send(Message::Text(JobEvent::state(&s).to_text().into())).await.is_err() {
        return;
    }
    if !s.state.is_active() {
        let _ = sink.send(Message::Text(JobEvent::end(&s).to_text().into())).await;
        let _ = sink.close().await;
        return;
    }
    loop {
        tokio::select! {
            ev = events.recv() => match ev {
                Ok(text) => {
                    let end = text.contains("\"type\":\"end\"");
                    if sink.send(Message::Text(text.as_ref().into())).await.is_err() || end {
                        break;
                    }
                }
                Err(RecvError::Lagged(_)) => continue,
                Err(RecvError::Closed) => break,
            },
            msg = stream.next() => match msg {
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => return,
                Some(Ok(_)) => {}
            },
        }
    }
    let _ = sink.close().await;
}
