//! `/api/motions`: the motion library and human previews.

use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, Path, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use ictrl_motions::import::ImportOptions;
use ictrl_motions::user::{self, MAX_BVH_BYTES, NewMotion, UserMotionError};
use ictrl_motions::{MotionFilter, MotionLibrary, SignedAxis};
use serde::Deserialize;

use super::error::{AppError, ApiResult, check_id};
use super::json::ApiQuery;
use super::state::AppState;
use crate::views::{
    AddedMotion, ErrorBody, HumanPreview, MotionAdded, MotionDetail, MotionRemoved, MotionSummary, ReferenceReport,
    ReferenceView,
};

pub fn router() -> Router<AppState> {
    Router::new()
        .route(
            "/motions",
            get(motions_list).post(motions_add).layer(DefaultBodyLimit::max(MAX_BVH_BYTES)),
        )
        .route("/motions/{id}", get(motions_get).delete(motions_delete))
        .route("/motions/{id}/human", get(motions_human))
        .route("/references/{robot}/{motion}", get(references_get))
        .route("/references/{robot}/{motion}/report", get(references_report))
}

#[derive(Debug, Deserialize)]
pub struct MotionQuery {
    pub search: Option<String>,
    pub category: Option<String>,
    pub tag: Option<String>,
    /// Only the user's own clips (`true`) or only shipped ones (`false`).
    pub user: Option<bool>,
}

/// Clips, optionally searched by text and filtered by category and tag.
#[utoipa::path(get, path = "/api/motions", params(("search" = Option<String>, Query), ("category" = Option<String>, Query),
    ("tag" = Option<String>, Query), ("user" = Option<bool>, Query)),
    responses((status = 200, body = Vec<MotionSummary>), (status = 400, body = ErrorBody)))]
pub async fn motions_list(
    State(state): State<AppState>,
    ApiQuery(q): ApiQuery<MotionQuery>,
) -> ApiResult<Json<Vec<MotionSummary>>> {
    let lib = state.library();
    let filter = MotionFilter {
        search: q.search.as_deref(),
        category: q.category.as_deref(),
        tag: q.tag.as_deref(),
        user: q.user,
    };
    let entries = lib.find(&filter).map_err(|e| AppError::bad(e.to_string()))?;
    Ok(Json(entries.into_iter().map(MotionSummary::from).collect()))
}

/// One clip's manifest entry.
#[utoipa::path(get, path = "/api/motions/{id}", params(("id" = String, Path)),
    responses((status = 200, body = MotionDetail), (status = 404, body = ErrorBody)))]
pub async fn motions_get(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<MotionDetail>> {
    check_id("motion", &id)?;
    let library = state.library();
    let e = library.get(&id).ok_or_else(|| AppError::not_found(format!("unknown motion '{id}'")))?;
    Ok(Json(MotionDetail::from(e)))
}

#[derive(Debug, Deserialize)]
pub struct HumanQuery {
    pub fps: Option<f64>,
}

/// The human skeleton of a clip for previews (robot world frame, metres).
#[utoipa::path(get, path = "/api/motions/{id}/human", params(("id" = String, Path), ("fps" = Option<f64>, Query)),
    responses((status = 200, body = HumanPreview), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn motions_human(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<HumanQuery>,
) -> ApiResult<Json<HumanPreview>> {
    check_id("motion", &id)?;
    let fps = q.fps.unwrap_or(30.0);
    if !(fps.is_finite() && (1.0..=120.0).contains(&fps)) {
        return Err(AppError::bad(format!("fps must be between 1 and 120, got {fps}")));
    }
    if state.library().get(&id).is_none() {
        return Err(AppError::not_found(format!("unknown motion '{id}'")));
    }
    let lib_state = state.clone();
    let human = tokio::task::spawn_blocking(move || {
        let library = lib_state.library();
        library.load_clip_with(&id, &library.clip_config(&id, Some(fps))?)
    })
    .await
    .map_err(|e| AppError::Internal(e.into()))?
    .map_err(|e| AppError::Internal(e.into()))?;
    let round = |x: f64| (x * 1e4).round() / 1e4;
    let frames: Vec<Vec<[f64; 3]>> = human
        .frames()
        .iter()
        .map(|f| f.positions.iter().map(|p| [round(p.x), round(p.y), round(p.z)]).collect())
        .collect();
    Ok(Json(HumanPreview {
        fps: human.fps(),
        joints: human.joint_names().to_vec(),
        parents: human.parents().to_vec(),
        frames,
    }))
}

/// The reference of `motion` on `robot`, retargeted on first use (off the runtime). A clip the robot cannot
/// follow is 422: with user clips that is the clip's problem, not the server's.
async fn loaded_reference(state: &AppState, robot_name: &str, motion: &str) -> ApiResult<Arc<crate::references::Loaded>> {
    let robot = state.robot(robot_name)?.robot.clone();
    check_id("motion", motion)?;
    if state.library().get(motion).is_none() {
        return Err(AppError::not_found(format!("unknown motion '{motion}'")));
    }
    let (st, m) = (state.clone(), motion.to_string());
    tokio::task::spawn_blocking(move || st.inner.references.get(&robot, &m))
        .await
        .map_err(|e| AppError::Internal(e.into()))?
        .map_err(|e| AppError::Unprocessable(format!("cannot retarget '{motion}' onto {robot_name}: {e:#}")))
}

/// The retargeted reference of a clip on a robot, with its quality report (retargets on first use).
#[utoipa::path(get, path = "/api/references/{robot}/{motion}", params(("robot" = String, Path), ("motion" = String, Path)),
    responses((status = 200, body = ReferenceView), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn references_get(
    State(state): State<AppState>,
    Path((robot, motion)): Path<(String, String)>,
) -> ApiResult<Response> {
    let loaded = loaded_reference(&state, &robot, &motion).await?;
    Ok(Json(ReferenceView { reference: &loaded.reference, report: &loaded.report }).into_response())
}

/// The quality report of a clip's reference on a robot, without the reference (retargets on first use).
#[utoipa::path(get, path = "/api/references/{robot}/{motion}/report", params(("robot" = String, Path), ("motion" = String, Path)),
    responses((status = 200, body = ReferenceReport), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn references_report(
    State(state): State<AppState>,
    Path((robot, motion)): Path<(String, String)>,
) -> ApiResult<Response> {
    let loaded = loaded_reference(&state, &robot, &motion).await?;
    Ok(Json(ReferenceReport { robot, motion, report: &loaded.report }).into_response())
}

#[derive(Debug, Deserialize)]
pub struct AddQuery {
    /// The file's name (for the id and messages), e.g. `my_walk.bvh`.
    pub file_name: Option<String>,
    pub text: Option<String>,
    pub category: Option<String>,
    /// Metres per file unit, instead of the detected unit.
    pub unit_m: Option<f64>,
    /// The file's up axis (`x`, `y`, `z`, `-x`, ...), instead of the detected one.
    pub up: Option<String>,
    /// Whether frame 0 is a T-pose to drop, instead of detecting it.
    pub skip_first_frame: Option<bool>,
}

fn user_error(e: UserMotionError) -> AppError {
    match e {
        UserMotionError::TooLarge { .. } => AppError::TooLarge(e.to_string()),
        UserMotionError::Unknown(_) => AppError::not_found(e.to_string()),
        UserMotionError::Shipped(_) => AppError::Forbidden(e.to_string()),
        UserMotionError::Empty
        | UserMotionError::NotText(_)
        | UserMotionError::Bvh { .. }
        | UserMotionError::Import { .. }
        | UserMotionError::Invalid(_) => AppError::Unprocessable(e.to_string()),
        UserMotionError::NoFolder | UserMotionError::Io { .. } | UserMotionError::Manifest { .. } => {
            AppError::Internal(e.into())
        }
    }
}

/// Adds a BVH file (the request body) to the user's motions: 201 with the new clip and what was detected.
#[utoipa::path(post, path = "/api/motions", request_body(content = String, content_type = "application/octet-stream",
    description = "the BVH file"), params(("file_name" = Option<String>, Query), ("text" = Option<String>, Query),
    ("category" = Option<String>, Query), ("unit_m" = Option<f64>, Query), ("up" = Option<String>, Query),
    ("skip_first_frame" = Option<bool>, Query)),
    responses((status = 201, body = MotionAdded), (status = 400, body = ErrorBody), (status = 413, body = ErrorBody),
        (status = 422, body = ErrorBody)))]
pub async fn motions_add(
    State(state): State<AppState>,
    ApiQuery(q): ApiQuery<AddQuery>,
    body: Result<Bytes, BytesRejection>,
) -> ApiResult<(StatusCode, Json<MotionAdded>)> {
    let body = body.map_err(|e| match e.status() {
        StatusCode::PAYLOAD_TOO_LARGE => {
            AppError::TooLarge(format!("a BVH file may have at most {MAX_BVH_BYTES} bytes"))
        }
        _ => AppError::bad(e.body_text()),
    })?;
    let up = match q.up.as_deref() {
        Some(text) => Some(
            SignedAxis::parse(text).ok_or_else(|| AppError::bad(format!("up must be one of x, y, z, -x, -y, -z, got '{text}'")))?,
        ),
        None => None,
    };
    if q.unit_m.is_some_and(|u| !(u.is_finite() && u > 0.0)) {
        return Err(AppError::bad("unit_m must be a positive number of metres"));
    }
    let new = NewMotion {
        file_name: q.file_name.unwrap_or_else(|| "motion.bvh".into()),
        text: q.text,
        category: q.category,
        options: ImportOptions { unit_m: q.unit_m, up, skip_first_frame: q.skip_first_frame },
    };
    let st = state.clone();
    let added = tokio::task::spawn_blocking(move || -> ApiResult<_> {
        let _guard = st.inner.user_motions.lock().map_err(|_| AppError::Internal(anyhow::anyhow!("poisoned")))?;
        let library = st.library();
        let added = user::add(&library, &body, &new).map_err(user_error)?;
        let reloaded = MotionLibrary::from_data(&st.inner.config.data).map_err(|e| AppError::Internal(e.into()))?;
        st.inner.references.replace_library(Arc::new(reloaded), &added.entry.id);
        Ok(added)
    })
    .await
    .map_err(|e| AppError::Internal(e.into()))??;
    tracing::info!("added user motion {}", added.entry.id);
    let motion = AddedMotion { summary: MotionSummary::from(&added.entry), stats: added.entry.stats.clone() };
    Ok((StatusCode::CREATED, Json(MotionAdded { motion, import: added.import })))
}

/// Removes one of the user's clips; shipped clips are 403.
#[utoipa::path(delete, path = "/api/motions/{id}", params(("id" = String, Path)),
    responses((status = 200, body = MotionRemoved), (status = 403, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn motions_delete(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<MotionRemoved>> {
    check_id("motion", &id)?;
    let st = state.clone();
    let removed = tokio::task::spawn_blocking(move || -> ApiResult<_> {
        let _guard = st.inner.user_motions.lock().map_err(|_| AppError::Internal(anyhow::anyhow!("poisoned")))?;
        let library = st.library();
        let removed = user::remove(&library, &id).map_err(user_error)?;
        let reloaded = MotionLibrary::from_data(&st.inner.config.data).map_err(|e| AppError::Internal(e.into()))?;
        st.inner.references.replace_library(Arc::new(reloaded), &removed.id);
        Ok(removed)
    })
    .await
    .map_err(|e| AppError::Internal(e.into()))??;
    tracing::info!("removed user motion {}", removed.id);
    Ok(Json(MotionRemoved { removed: removed.id }))
}
