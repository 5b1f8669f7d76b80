//! The HTTP/WebSocket API (`docs/API.md`) and the static browser client.

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::response::IntoResponse;
use axum::routing::get;
use axum::Json;
use tower_http::services::ServeDir;
use utoipa::OpenApi;

pub mod checkpoints;
pub mod error;
pub mod jobs;
pub mod json;
mod motions;
mod robots;
mod rollouts;
pub mod state;

pub use state::{AppState, ServerConfig};

/// Largest accepted request body (bytes); larger is 413. `POST /api/motions` takes a BVH file of up to
/// `ictrl_motions::user::MAX_BVH_BYTES`.
pub const MAX_BODY_BYTES: usize = 64 * 1024;
/// Rollout sessions the server keeps at once (each has a thread and an environment); more is 429.
pub const MAX_ROLLOUTS: usize = 64;
/// WebSocket viewers of one rollout at once; more is 429.
pub const MAX_VIEWERS_PER_ROLLOUT: usize = 64;
/// Largest WebSocket message or frame a viewer may send (bytes); a larger one closes the connection.
pub const MAX_WS_MESSAGE_BYTES: usize = 64 * 1024;
/// Jobs queued or running at once; more is 429 (finished jobs do not count).
pub use crate::jobs::MAX_ACTIVE_JOBS;

#[derive(OpenApi)]
#[openapi(
    info(title = "ictrl", description = "I-CTRL trainer and visualiser: robots, motions, rollouts, jobs. See docs/API.md."),
    paths(
        robots::robots_list, robots::robots_get, robots::robots_file,
        motions::motions_list, motions::motions_get, motions::motions_human, motions::references_get,
        motions::references_report, motions::motions_add, motions::motions_delete,
        rollouts::rollouts_create, rollouts::rollouts_list, rollouts::rollouts_get, rollouts::rollouts_delete,
        rollouts::rollouts_ws, rollouts::rollouts_recording,
        checkpoints::checkpoints_list, checkpoints::checkpoints_get, checkpoints::checkpoints_delete,
        jobs::jobs_create, jobs::jobs_list, jobs::jobs_get, jobs::jobs_metrics, jobs::jobs_cancel, jobs::jobs_events,
    ),
    // The WebSocket messages, which no HTTP response names.
    components(schemas(crate::rollouts::StreamMessage, crate::rollouts::Control, crate::jobs::events::JobEvent))
)]
pub struct ApiDoc;

/// The whole application: `/api/...` plus the browser client at `/`.
pub fn app(state: AppState) -> Router {
    let web = ServeDir::new(&state.inner.config.web_dir);
    let api = Router::new()
        .merge(robots::router())
        .merge(motions::router())
        .merge(rollouts::router())
        .merge(checkpoints::router())
        .merge(jobs::router())
        .route("/openapi.json", get(openapi_json))
        .fallback(api_not_found);
    Router::new()
        .nest("/api", api)
        .fallback_service(web)
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .with_state(state)
}

async fn openapi_json() -> impl IntoResponse {
    Json(ApiDoc::openapi())
}

async fn api_not_found(uri: axum::http::Uri) -> error::AppError {
    error::AppError::not_found(format!("no API endpoint {}", uri.path()))
}
