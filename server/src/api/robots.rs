//! `/api/robots`: the robots, their joints and their URDF files.

use std::path::{Component, Path};

use axum::Json;
use axum::extract::{Path as UrlPath, State};
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::get;
use axum::Router;

use super::error::{AppError, ApiResult};
use super::state::AppState;
use crate::views::{ErrorBody, RobotDetail, RobotSummary};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/robots", get(robots_list))
        .route("/robots/{name}", get(robots_get))
        .route("/robots/{name}/files/{*path}", get(robots_file))
}

/// All robots.
#[utoipa::path(get, path = "/api/robots", responses((status = 200, body = Vec<RobotSummary>)))]
pub async fn robots_list(State(state): State<AppState>) -> Json<Vec<RobotSummary>> {
    // Display order (BRUCE first), not alphabetical.
    let names = ictrl_robots::robot_names();
    Json(names.iter().filter_map(|n| state.inner.robots.get(*n)).map(|r| RobotSummary::from(r.robot.as_ref())).collect())
}

/// One robot with its joints, gains and URDF URL.
#[utoipa::path(get, path = "/api/robots/{name}", params(("name" = String, Path, description = "robot name")),
    responses((status = 200, body = RobotDetail), (status = 404, description = "unknown robot", body = ErrorBody)))]
pub async fn robots_get(State(state): State<AppState>, UrlPath(name): UrlPath<String>) -> ApiResult<Json<RobotDetail>> {
    Ok(Json(RobotDetail::from(state.robot(&name)?.robot.as_ref())))
}

/// A file of the robot's folder (URDF or mesh), read-only; no path may leave the folder.
#[utoipa::path(get, path = "/api/robots/{name}/files/{path}", params(("name" = String, Path), ("path" = String, Path)),
    responses((status = 200, description = "file bytes", content_type = "application/octet-stream"),
        (status = 400, description = "bad path", body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn robots_file(
    State(state): State<AppState>,
    UrlPath((name, path)): UrlPath<(String, String)>,
) -> ApiResult<impl IntoResponse> {
    let entry = state.robot(&name)?;
    let rel = Path::new(&path);
    if !rel.components().all(|c| matches!(c, Component::Normal(_))) {
        return Err(AppError::bad(format!("invalid file path '{path}'")));
    }
    let dir = entry.robot.urdf_dir();
    let full = dir.join(rel);
    let (Ok(full), Ok(dir)) = (full.canonicalize(), dir.canonicalize()) else {
        return Err(AppError::not_found(format!("no file '{path}' for robot {name}")));
    };
    if !full.starts_with(&dir) || !full.is_file() {
        return Err(AppError::not_found(format!("no file '{path}' for robot {name}")));
    }
    let bytes = tokio::fs::read(&full).await.map_err(|e| AppError::Internal(e.into()))?;
    let mime = match full.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("urdf") | Some("xml") | Some("dae") => "application/xml",
        Some("jpg") | Some("jpeg") => "image/jpeg",
        Some("png") => "image/png",
        _ => "application/octet-stream",
    };
    Ok(([(header::CONTENT_TYPE, mime), (header::CACHE_CONTROL, "max-age=3600")], bytes))
}
