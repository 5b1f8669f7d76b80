//! `/api/motions`: the motion library and human previews.

use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, Path, State};
use axum::http::StatusCode;
use axum::routing::get;
use axum::Router;
use ictrl_motions::import::ImportOptions;
use ictrl_motions::user::{self, MAX_BVH_BYTES, NewMotion, UserMotionError};
use ictrl_motions::{MotionLibrary, SignedAxis};
use serde::Deserialize;
use serde_json::{Value, json};

use super::error::{AppError, ApiResult, check_id};
use super::json::ApiQuery;
use super::state::AppState;
use crate::commands::motions::{motion_summary, select};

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
    ("tag" = Option<String>, Query)), responses((status = 200, description = "clip summaries"), (status = 400)))]
pub async fn motions_list(State(state): State<AppState>, ApiQuery(q): ApiQuery<MotionQuery>) -> ApiResult<Json<Vec<Value>>> {
    let lib = state.library();
    let entries = select(&lib, q.search.as_deref(), q.category.as_deref()).map_err(|e| AppError::bad(e.to_string()))?;
    Ok(Json(
        entries
            .into_iter()
            .filter(|e| q.tag.as_deref().is_none_or(|t| e.tags.iter().any(|x| x.eq_ignore_ascii_case(t))))
            .filter(|e| q.user.is_none_or(|u| e.user == u))
            .map(motion_summary)
            .collect(),
    ))
}

/// One clip's manifest entry.
#[utoipa::path(get, path = "/api/motions/{id}", params(("id" = String, Path)), responses((status = 200), (status = 404)))]
pub async fn motions_get(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<Value>> {
    check_id("motion", &id)?;
    let library = state.library();
    let e = library.get(&id).ok_or_else(|| AppError::not_found(format!("unknown motion '{id}'")))?;
    let mut v = motion_summary(e);
    v["cmu_description"] = json!(e.cmu_description);
    v["stats"] = json!(e.stats);
    v["import"] = json!(e.import);
    Ok(Json(v))
}

#[derive(Debug, Deserialize)]
pub struct HumanQuery {
    pub fps: Option<f64>,
}

/// The human skeleton of a clip for previews (robot world frame, metres).
#[utoipa::path(get, path = "/api/motions/{id}/human", params(("id" = String, Path), ("fps" = Option<f64>, Query)),
    responses((status = 200), (status = 400), (status = 404)))]
pub async fn motions_human(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(q): ApiQuery<HumanQuery>,
) -> ApiResult<Json<Value>> {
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
    Ok(Json(json!({
        "fps": human.fps(),
        "joints": human.joint_names(),
        "parents": human.parents(),
        "frames": frames,
    })))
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
    responses((status = 200, description = "{reference, report}"), (status = 404), (status = 422)))]
pub async fn references_get(
    State(state): State<AppState>,
    Path((robot, motion)): Path<(String, String)>,
) -> ApiResult<Json<Value>> {
    let loaded = loaded_reference(&state, &robot, &motion).await?;
    Ok(Json(json!({ "reference": loaded.reference, "report": loaded.report })))
}

/// The quality report of a clip's reference on a robot, without the reference (retargets on first use).
#[utoipa::path(get, path = "/api/references/{robot}/{motion}/report", params(("robot" = String, Path), ("motion" = String, Path)),
    responses((status = 200, description = "{robot, motion, report}"), (status = 404), (status = 422)))]
pub async fn references_report(
    State(state): State<AppState>,
    Path((robot, motion)): Path<(String, String)>,
) -> ApiResult<Json<Value>> {
    let loaded = loaded_reference(&state, &robot, &motion).await?;
    Ok(Json(json!({ "robot": robot, "motion": motion, "report": loaded.report })))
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
    responses((status = 201, description = "{motion, import}"), (status = 400), (status = 413), (status = 422)))]
pub async fn motions_add(
    State(state): State<AppState>,
    ApiQuery(q): ApiQuery<AddQuery>,
    body: Result<Bytes, BytesRejection>,
) -> ApiResult<(StatusCode, Json<Value>)> {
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
    let mut motion = motion_summary(&added.entry);
    motion["stats"] = json!(added.entry.stats);
    Ok((StatusCode::CREATED, Json(json!({ "motion": motion, "import": added.import }))))
}

/// Removes one of the user's clips; shipped clips are 403.
#[utoipa::path(delete, path = "/api/motions/{id}", params(("id" = String, Path)),
    responses((status = 200), (status = 403), (status = 404)))]
pub async fn motions_delete(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<Value>> {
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
    Ok(Json(json!({ "removed": removed.id })))
}
