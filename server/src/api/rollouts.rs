//! `/api/rollouts`: create a rollout, watch it over a WebSocket, steer it live, download its recording.

use std::sync::Arc;

use axum::Json;
use axum::Router;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::IntoResponse;
use axum::routing::{get, post};
use futures_util::{SinkExt, StreamExt};
use tokio::sync::broadcast::error::RecvError;

use super::error::{AppError, ApiResult, check_id};
use super::json::ApiJson;
use super::state::AppState;
use crate::rollouts::{Command, Control, RolloutSpec, Session, SessionInputs, StreamMessage};
use crate::views::{Created, ErrorBody, RolloutView};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/rollouts", post(rollouts_create).get(rollouts_list))
        .route("/rollouts/{id}", get(rollouts_get).delete(rollouts_delete))
        .route("/rollouts/{id}/ws", get(rollouts_ws))
        .route("/rollouts/{id}/recording.rrd", get(rollouts_recording))
}

/// Starts a rollout session (it begins playing when the first viewer connects).
#[utoipa::path(post, path = "/api/rollouts", request_body = RolloutSpec, responses((status = 201, body = Created),
    (status = 400, body = ErrorBody), (status = 404, body = ErrorBody), (status = 409, body = ErrorBody),
    (status = 429, body = ErrorBody)))]
pub async fn rollouts_create(State(state): State<AppState>, ApiJson(mut spec): ApiJson<RolloutSpec>) -> ApiResult<impl IntoResponse> {
    let entry = state.robot(&spec.robot)?;
    if spec.policy == crate::api::checkpoints::DEFAULT_POLICY {
        spec.policy = crate::api::checkpoints::library_policy(&state, &spec.robot).unwrap_or_else(|| "zero".into());
    }
    check_id("motion", &spec.motion)?;
    if state.library().get(&spec.motion).is_none() {
        return Err(AppError::not_found(format!("unknown motion '{}'", spec.motion)));
    }
    if let Some(d) = &spec.delta {
        d.validate()?;
    }
    if !(spec.noise_deg.is_finite() && (0.0..=90.0).contains(&spec.noise_deg)) {
        return Err(AppError::bad(format!("noise_deg must be between 0 and 90, got {}", spec.noise_deg)));
    }
    if !(spec.speed.is_finite() && (0.0..=100.0).contains(&spec.speed)) {
        return Err(AppError::bad(format!("speed must be between 0 and 100, got {}", spec.speed)));
    }
    let robot = entry.robot.clone();
    let template = entry.template.clone();
    let policy = crate::api::checkpoints::policy_for(&state, &spec.policy, &robot)?;
    check_rollout_room(&state)?;
    let id = state.new_id("r");
    let st = state.clone();
    let spec2 = spec.clone();
    let session = tokio::task::spawn_blocking(move || -> ApiResult<Arc<Session>> {
        let loaded = st.inner.references.get(&robot, &spec2.motion).map_err(AppError::Internal)?;
        let human = if spec2.record || crate::recording::live_grpc_url().is_some() { st.library().load_clip(&spec2.motion).ok() } else { None };
        let inputs = SessionInputs {
            robot,
            template,
            track: loaded.track.clone(),
            human,
            policy,
            recording_dir: st.inner.config.recordings_dir.clone(),
        };
        Session::spawn(id, spec2, inputs).map_err(|e| match e.downcast::<ictrl_sim::SimError>() {
            Ok(sim) => AppError::from(sim),
            Err(other) => AppError::Internal(other),
        })
    })
    .await
    .map_err(|e| AppError::Internal(e.into()))??;
    let id = session.id.clone();
    let mut sessions = state.inner.sessions.lock().map_err(|_| AppError::Internal(anyhow::anyhow!("poisoned")))?;
    if sessions.len() >= crate::api::MAX_ROLLOUTS {
        // Another request filled the last place meanwhile.
        session.send(Command::Stop);
        return Err(too_many_rollouts());
    }
    sessions.insert(id.clone(), session);
    Ok((StatusCode::CREATED, Json(Created { id })))
}

fn too_many_rollouts() -> AppError {
    AppError::TooMany(format!(
        "{} rollouts exist, the most the server keeps at once: delete some (DELETE /api/rollouts/{{id}})",
        crate::api::MAX_ROLLOUTS
    ))
}

/// Refuses a new rollout when the server holds its maximum.
fn check_rollout_room(state: &AppState) -> ApiResult<()> {
    let n = state.inner.sessions.lock().map_err(|_| AppError::Internal(anyhow::anyhow!("poisoned")))?.len();
    if n >= crate::api::MAX_ROLLOUTS { Err(too_many_rollouts()) } else { Ok(()) }
}

/// All rollout sessions.
#[utoipa::path(get, path = "/api/rollouts", responses((status = 200, body = Vec<RolloutView>)))]
pub async fn rollouts_list(State(state): State<AppState>) -> ApiResult<Json<Vec<RolloutView>>> {
    let sessions = state.inner.sessions.lock().map_err(|_| AppError::Internal(anyhow::anyhow!("poisoned")))?;
    let mut out: Vec<RolloutView> = sessions.values().map(|s| describe(s)).collect::<ApiResult<_>>()?;
    out.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Json(out))
}

fn describe(s: &Session) -> ApiResult<RolloutView> {
    let poisoned = || AppError::Internal(anyhow::anyhow!("rollout {} poisoned", s.id));
    let spec = s.spec.lock().map_err(|_| poisoned())?.clone();
    let status = s.status.lock().map_err(|_| poisoned())?.clone();
    Ok(RolloutView { id: s.id.clone(), spec, status })
}

/// A rollout's spec, state and (when finished) its metrics.
#[utoipa::path(get, path = "/api/rollouts/{id}", params(("id" = String, Path)),
    responses((status = 200, body = RolloutView), (status = 404, body = ErrorBody)))]
pub async fn rollouts_get(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<RolloutView>> {
    let session = state.session(&id)?;
    Ok(Json(describe(&session)?))
}

/// Stops and forgets a rollout.
#[utoipa::path(delete, path = "/api/rollouts/{id}", params(("id" = String, Path)),
    responses((status = 204), (status = 404, body = ErrorBody)))]
pub async fn rollouts_delete(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<StatusCode> {
    let session = state.session(&id)?;
    session.send(Command::Stop);
    state.inner.sessions.lock().map_err(|_| AppError::Internal(anyhow::anyhow!("poisoned")))?.remove(&id);
    Ok(StatusCode::NO_CONTENT)
}

/// The live stream of a rollout (see docs/API.md for the messages).
#[utoipa::path(get, path = "/api/rollouts/{id}/ws", params(("id" = String, Path)),
    responses((status = 101, description = "the stream: `StreamMessage`s to the client, `Control`s from it"),
        (status = 404, body = ErrorBody), (status = 429, body = ErrorBody)))]
pub async fn rollouts_ws(State(state): State<AppState>, Path(id): Path<String>, ws: WebSocketUpgrade) -> ApiResult<impl IntoResponse> {
    let session = state.session(&id)?;
    let viewers = session.frames_tx.receiver_count();
    if viewers >= crate::api::MAX_VIEWERS_PER_ROLLOUT {
        return Err(AppError::TooMany(format!(
            "rollout '{id}' has {viewers} viewers, the most it serves at once"
        )));
    }
    let ws = ws
        .max_message_size(crate::api::MAX_WS_MESSAGE_BYTES)
        .max_frame_size(crate::api::MAX_WS_MESSAGE_BYTES);
    Ok(ws.on_upgrade(move |socket| watch(socket, session)))
}

async fn watch(socket: WebSocket, session: Arc<Session>) {
    let mut frames = session.frames_tx.subscribe();
    session.start();
    let (mut sink, mut stream) = socket.split();
    let (reply_tx, mut reply_rx) = tokio::sync::mpsc::channel::<String>(16);
    // Send task: frames (latest wins: a lagging viewer skips) and replies to this viewer.
    let mut send = tokio::spawn(async move {
        loop {
            tokio::select! {
                frame = frames.recv() => match frame {
                    Ok(text) => if sink.send(Message::Text(text.as_ref().into())).await.is_err() { break },
                    Err(RecvError::Lagged(_)) => continue,
                    Err(RecvError::Closed) => break,
                },
                reply = reply_rx.recv() => match reply {
                    Some(text) => if sink.send(Message::Text(text.into())).await.is_err() { break },
                    None => break,
                },
            }
        }
    });
    // Receive task: control messages.
    let control_session = session.clone();
    let mut recv = tokio::spawn(async move {
        while let Some(Ok(msg)) = stream.next().await {
            let text = match msg {
                Message::Text(t) => t.to_string(),
                Message::Close(_) => break,
                _ => continue,
            };
            match serde_json::from_str::<Control>(&text) {
                Ok(c) => control_session.send(Command::Control(c)),
                Err(e) => {
                    let reply = StreamMessage::Error { detail: format!("bad control message: {e}") }.to_text();
                    if reply_tx.send(reply).await.is_err() {
                        break;
                    }
                }
            }
        }
    });
    tokio::select! {
        _ = &mut send => recv.abort(),
        _ = &mut recv => send.abort(),
    }
}

/// The rerun recording of a rollout created with `record: true`, once it has finished.
#[utoipa::path(get, path = "/api/rollouts/{id}/recording.rrd", params(("id" = String, Path)),
    responses((status = 200, description = "the .rrd file", content_type = "application/octet-stream"),
        (status = 404, body = ErrorBody), (status = 409, description = "still recording, or failed", body = ErrorBody)))]
pub async fn rollouts_recording(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<impl IntoResponse> {
    let session = state.session(&id)?;
    let path = session.recording_path.lock().map_err(|_| AppError::Internal(anyhow::anyhow!("poisoned")))?.clone();
    let Some(path) = path else {
        return Err(AppError::not_found(format!("rollout '{id}' is not recorded (create it with \"record\": true)")));
    };
    let (recording, failed) = session.status.lock().map(|s| (s.recording, s.error.clone())).unwrap_or((true, None));
    if let Some(error) = failed {
        return Err(AppError::Conflict(format!("rollout '{id}' failed, so its recording is incomplete: {error}")));
    }
    if recording {
        return Err(AppError::Conflict(format!("rollout '{id}' is still recording; it is ready when it ends")));
    }
    let bytes = tokio::fs::read(&path).await.map_err(|e| AppError::Internal(e.into()))?;
    Ok((
        [
            (header::CONTENT_TYPE, "application/octet-stream".to_string()),
            (header::CONTENT_DISPOSITION, format!("attachment; filename=\"{id}.rrd\"")),
        ],
        bytes,
    ))
}
