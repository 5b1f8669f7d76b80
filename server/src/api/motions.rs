//! `/api/motions`: the motion library and human previews.

use axum::Json;
use axum::extract::{Path, Query, State};
use axum::routing::get;
use axum::Router;
use ictrl_motions::HumanMotionConfig;
use serde::Deserialize;
use serde_json::{Value, json};

use super::error::{AppError, ApiResult, check_id};
use super::state::AppState;
use crate::commands::motions::{motion_summary, select};

pub fn router() -> Router<AppState> {
    Router::new()
        .route("/motions", get(motions_list))
        .route("/motions/{id}", get(motions_get))
        .route("/motions/{id}/human", get(motions_human))
        .route("/references/{robot}/{motion}", get(references_get))
}

#[derive(Debug, Deserialize)]
pub struct MotionQuery {
    pub search: Option<String>,
    pub category: Option<String>,
    pub tag: Option<String>,
}

/// Clips, optionally searched by text and filtered by category and tag.
#[utoipa::path(get, path = "/api/motions", params(("search" = Option<String>, Query), ("category" = Option<String>, Query),
    ("tag" = Option<String>, Query)), responses((status = 200, description = "clip summaries"), (status = 400)))]
pub async fn motions_list(State(state): State<AppState>, Query(q): Query<MotionQuery>) -> ApiResult<Json<Vec<Value>>> {
    let lib = state.library();
    let entries = select(lib, q.search.as_deref(), q.category.as_deref()).map_err(|e| AppError::bad(e.to_string()))?;
    Ok(Json(
        entries
            .into_iter()
            .filter(|e| q.tag.as_deref().is_none_or(|t| e.tags.iter().any(|x| x.eq_ignore_ascii_case(t))))
            .map(motion_summary)
            .collect(),
    ))
}

/// One clip's manifest entry.
#[utoipa::path(get, path = "/api/motions/{id}", params(("id" = String, Path)), responses((status = 200), (status = 404)))]
pub async fn motions_get(State(state): State<AppState>, Path(id): Path<String>) -> ApiResult<Json<Value>> {
    check_id("motion", &id)?;
    let e = state.library().get(&id).ok_or_else(|| AppError::not_found(format!("unknown motion '{id}'")))?;
    let mut v = motion_summary(e);
    v["cmu_description"] = json!(e.cmu_description);
    v["stats"] = json!(e.stats);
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
    Query(q): Query<HumanQuery>,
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
        let config = HumanMotionConfig { target_fps: Some(fps), ..HumanMotionConfig::default() };
        lib_state.library().load_clip_with(&id, &config)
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

/// The retargeted reference of a clip on a robot, with its quality report (retargets on first use).
#[utoipa::path(get, path = "/api/references/{robot}/{motion}", params(("robot" = String, Path), ("motion" = String, Path)),
    responses((status = 200, description = "{reference, report}"), (status = 404)))]
pub async fn references_get(
    State(state): State<AppState>,
    Path((robot, motion)): Path<(String, String)>,
) -> ApiResult<Json<Value>> {
    let robot = state.robot(&robot)?.robot.clone();
    check_id("motion", &motion)?;
    if state.library().get(&motion).is_none() {
        return Err(AppError::not_found(format!("unknown motion '{motion}'")));
    }
    let st = state.clone();
    let loaded = tokio::task::spawn_blocking(move || st.inner.references.get(&robot, &motion))
        .await
        .map_err(|e| AppError::Internal(e.into()))?
        .map_err(AppError::Internal)?;
    Ok(Json(json!({ "reference": loaded.reference, "report": loaded.report })))
}
