//! The one API error type: JSON `{error, detail}` with the right status. A 4xx says what was wrong; a 500
//! says nothing internal (the cause goes to the log).

use axum::Json;
use axum::extract::rejection::JsonRejection;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use ictrl_learn::LearnError;

use crate::jobs::JobError;
use crate::views::ErrorBody;

#[derive(Debug)]
pub enum AppError {
    BadRequest(String),
    NotFound(String),
    Conflict(String),
    /// The request names something that may not be changed (a shipped clip): 403.
    Forbidden(String),
    /// Well-formed but unusable content (a BVH file that cannot be read as a human motion): 422.
    Unprocessable(String),
    TooLarge(String),
    /// A limit of the server (docs/API.md, "Limits") is reached: 429.
    TooMany(String),
    /// A saved file the server needs cannot be read back (a damaged checkpoint): 500, naming the file.
    Corrupt(String),
    Internal(anyhow::Error),
}

impl AppError {
    pub fn bad(detail: impl Into<String>) -> Self {
        AppError::BadRequest(detail.into())
    }

    pub fn not_found(detail: impl Into<String>) -> Self {
        AppError::NotFound(detail.into())
    }
}

impl std::fmt::Display for AppError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AppError::BadRequest(d)
            | AppError::NotFound(d)
            | AppError::Conflict(d)
            | AppError::Forbidden(d)
            | AppError::Unprocessable(d)
            | AppError::TooLarge(d)
            | AppError::TooMany(d)
            | AppError::Corrupt(d) => f.write_str(d),
            AppError::Internal(e) => write!(f, "{e:#}"),
        }
    }
}

impl std::error::Error for AppError {}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        let (status, kind, detail) = match self {
            AppError::BadRequest(d) => (StatusCode::BAD_REQUEST, "bad_request", d),
            AppError::NotFound(d) => (StatusCode::NOT_FOUND, "not_found", d),
            AppError::Conflict(d) => (StatusCode::CONFLICT, "conflict", d),
            AppError::Forbidden(d) => (StatusCode::FORBIDDEN, "forbidden", d),
            AppError::Unprocessable(d) => (StatusCode::UNPROCESSABLE_ENTITY, "unprocessable", d),
            AppError::TooLarge(d) => (StatusCode::PAYLOAD_TOO_LARGE, "payload_too_large", d),
            AppError::TooMany(d) => (StatusCode::TOO_MANY_REQUESTS, "too_many", d),
            AppError::Corrupt(d) => {
                tracing::error!("unreadable file: {d}");
                (StatusCode::INTERNAL_SERVER_ERROR, "corrupt", d)
            }
            AppError::Internal(e) => {
                tracing::error!("internal error: {e:#}");
                (StatusCode::INTERNAL_SERVER_ERROR, "internal", "internal server error".to_string())
            }
        };
        (status, Json(ErrorBody { error: kind.to_string(), detail })).into_response()
    }
}

/// What a learn error is to a client: its input was bad (400), it names a checkpoint that is not there (404)
/// or one for another robot or layout (409), or a saved file is damaged (500, naming it); `None` for an I/O
/// failure of the server (500, detail in the log only).
fn for_learn(e: &LearnError, detail: String) -> Option<AppError> {
    Some(match e {
        LearnError::Invalid(_) | LearnError::Sim(_) | LearnError::Robot(_) => AppError::BadRequest(detail),
        LearnError::MissingCheckpoint { .. } => AppError::NotFound(detail),
        LearnError::Mismatch { .. } | LearnError::Cancelled => AppError::Conflict(detail),
        LearnError::CorruptCheckpoint { .. } => AppError::Corrupt(detail),
        LearnError::Io { .. } => return None,
    })
}

impl From<LearnError> for AppError {
    fn from(e: LearnError) -> Self {
        for_learn(&e, e.to_string()).unwrap_or_else(|| AppError::Internal(e.into()))
    }
}

impl From<JobError> for AppError {
    fn from(e: JobError) -> Self {
        match e {
            JobError::Invalid(d) => AppError::BadRequest(d),
            JobError::NotFound(d) => AppError::NotFound(d),
            JobError::Conflict(d) => AppError::Conflict(d),
            JobError::TooMany(d) => AppError::TooMany(d),
            JobError::Learn(e) => e.into(),
            JobError::Internal(e) => AppError::Internal(e),
        }
    }
}

impl AppError {
    /// An error from code that wraps learn errors in context: the status of the learn error inside (400 when
    /// there is none), the whole message as detail.
    pub fn from_context(e: anyhow::Error) -> Self {
        let detail = format!("{e:#}");
        let learn = e.chain().find_map(|c| c.downcast_ref::<LearnError>()).map(|l| for_learn(l, detail.clone()));
        match learn {
            Some(Some(mapped)) => mapped,
            Some(None) => AppError::Internal(e),
            None => AppError::BadRequest(detail),
        }
    }
}

impl From<anyhow::Error> for AppError {
    fn from(e: anyhow::Error) -> Self {
        AppError::Internal(e)
    }
}

impl From<JsonRejection> for AppError {
    fn from(r: JsonRejection) -> Self {
        if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
            AppError::TooLarge(r.body_text())
        } else {
            AppError::BadRequest(r.body_text())
        }
    }
}

impl From<ictrl_sim::SimError> for AppError {
    fn from(e: ictrl_sim::SimError) -> Self {
        match e {
            ictrl_sim::SimError::Invalid(d) => AppError::BadRequest(d),
            other => AppError::Internal(other.into()),
        }
    }
}

pub type ApiResult<T> = Result<T, AppError>;

/// Checks an id from a URL or body: `[A-Za-z0-9_.-]{1,64}`, not `.` or `..`, so it can never be a path.
pub fn check_id(kind: &str, id: &str) -> ApiResult<()> {
    Ok(crate::jobs::check_id(kind, id)?)
}
