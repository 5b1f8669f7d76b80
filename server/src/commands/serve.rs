//! `ictrl serve`: the local server (the default command).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use ictrl_robots::DataDir;

use crate::api::{AppState, ServerConfig, app};
use crate::cli::ServeArgs;

/// The checkout this binary was built from (for the default `web/` and `checkpoints/`).
pub fn checkout_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub fn run(data: DataDir, args: &ServeArgs) -> Result<()> {
    let root = checkout_dir();
    let config = ServerConfig {
        data,
        checkpoints_dir: args.checkpoints.clone().unwrap_or_else(|| root.join("checkpoints")),
        web_dir: args.web.clone().unwrap_or_else(|| root.join("web")),
        recordings_dir: args.recordings.clone().unwrap_or_else(|| std::env::temp_dir().join("ictrl-recordings")),
    };
    let state = AppState::new(config)?;
    if let Some(url) = &args.rerun_grpc {
        crate::recording::enable_live_grpc(url)?;
    }
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(args.addr)
            .await
            .with_context(|| format!("binding {}", args.addr))?;
        let addr: SocketAddr = listener.local_addr()?;
        // The line tests and scripts wait for.
        println!("ictrl listening on http://{addr}");
        tracing::info!("serving on http://{addr}");
        let (stopped_tx, stopped_rx) = tokio::sync::oneshot::channel::<()>();
        let st = state.clone();
        let server = axum::serve(listener, app(state)).with_graceful_shutdown(async move {
            shutdown_signal().await;
            tracing::info!("shutting down: cancelling jobs (each writes its checkpoint first)");
            let s = st.clone();
            let _ = tokio::task::spawn_blocking(move || s.inner.jobs.shutdown(Duration::from_secs(120))).await;
            st.stop_sessions();
            let _ = stopped_tx.send(());
        });
        let server = server.into_future();
        tokio::pin!(server);
        tokio::select! {
            r = &mut server => r?,
            _ = async { stopped_rx.await.ok(); tokio::time::sleep(Duration::from_secs(5)).await } => {
                tracing::warn!("connections still open 5 s after shutdown; exiting anyway");
            }
        }
        tracing::info!("stopped");
        Ok(())
    })
}

/// Ctrl-C, or SIGTERM on Unix.
async fn shutdown_signal() {
    #[cfg(unix)]
    {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = async { match term.as_mut() { Some(t) => { t.recv().await; } None => std::future::pending().await } } => {}
        }
    }
    #[cfg(not(unix))]
    tokio::signal::ctrl_c().await.ok();
}
