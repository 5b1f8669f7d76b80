//! `ictrl serve`: the local server (the default command).

use std::net::SocketAddr;
use std::path::PathBuf;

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
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(args.addr)
            .await
            .with_context(|| format!("binding {}", args.addr))?;
        let addr: SocketAddr = listener.local_addr()?;
        // The line tests and scripts wait for.
        println!("ictrl listening on http://{addr}");
        tracing::info!("serving on http://{addr}");
        axum::serve(listener, app(state))
            .with_graceful_shutdown(async {
                tokio::signal::ctrl_c().await.ok();
                tracing::info!("shutting down");
            })
            .await?;
        Ok(())
    })
}
