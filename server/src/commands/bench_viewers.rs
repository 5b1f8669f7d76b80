//! `ictrl bench viewers`: a load check of the server. It starts the real server in this process on a free
//! loopback port, optionally a training job, then N rollouts at real time (60 Hz) each watched by its own
//! WebSocket client, and reports per-frame latency (server send → client receive, from the frame's
//! `wall_ms`), frames the viewers missed (gaps in the frame sequence), how close the sessions kept to 60 Hz,
//! and the training job's throughput meanwhile. With `--churn` it is a soak: rollouts are created, watched briefly
//! and deleted all along, malformed HTTP requests and WebSocket messages are mixed in, and the process's
//! resident memory is sampled (after the first minute, or a sixth of a shorter run, and at the end). A
//! benchmark: it prints figures and asserts nothing.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use futures_util::{SinkExt, StreamExt};
use ictrl_robots::DataDir;
use serde::Serialize;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

use crate::api::{AppState, ServerConfig, app};
use crate::cli::ViewersArgs;
use crate::jobs::{JobSpec, MotionsSpec, TrainSpec};
use ictrl_learn::{Budget, TrainOptions};

/// The longest soak `--seconds` asks for (a year).
const MAX_SECONDS: f64 = 365.0 * 86_400.0;

#[derive(Debug, Serialize)]
pub struct ViewersReport {
    pub robot: String,
    pub motion: String,
    pub policy: String,
    pub viewers: usize,
    pub seconds: f64,
    pub training: bool,
    pub frames_received: u64,
    /// Frames the sessions produced that a viewer never got (gaps in its frame sequence).
    pub frames_dropped: u64,
    pub dropped_fraction: f64,
    /// Frames per second each viewer received, mean over viewers (real time is 60).
    pub fps_per_viewer: f64,
    pub latency_ms_p50: f64,
    pub latency_ms_p90: f64,
    pub latency_ms_p99: f64,
    pub latency_ms_max: f64,
    /// Environment steps per second of the training job during the check (mean of its iterations).
    pub training_sps: Option<f64>,
    /// Soak (`--churn`): what the churn did and how memory went.
    pub churn: Option<ChurnReport>,
}

#[derive(Debug, Default, Serialize)]
pub struct ChurnReport {
    /// Rollouts created, watched for a few frames and deleted.
    pub rollouts_cycled: u64,
    /// Malformed requests sent, and those answered with a 4xx `{error, detail}`.
    pub malformed_requests: u64,
    pub malformed_answered: u64,
    /// Malformed WebSocket messages sent (each answered with an error message on the stream).
    pub malformed_ws_messages: u64,
    pub malformed_ws_answered: u64,
    /// Requests that got no answer at all (transport errors) or a 5xx.
    pub unanswered: u64,
    /// Resident memory of this process (server and clients), MiB.
    pub rss_mib_early: f64,
    pub rss_mib_end: f64,
    /// `rss_mib_end / rss_mib_early - 1`.
    pub rss_growth: f64,
    /// Resident memory every 30 s: [seconds since the start, MiB].
    pub rss_mib_series: Vec<[f64; 2]>,
}

/// Resident memory of this process, MiB (Linux; NaN elsewhere).
fn rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmRSS:")).and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok()))
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// Until `deadline`: cycle rollouts (create, watch a few frames, delete) and mix in malformed traffic.
async fn churn(base: String, ws_base: String, robot: String, motion: String, deadline: Instant, early: Instant) -> Result<ChurnReport> {
    let mut r = ChurnReport::default();
    let mut sampled_early = false;
    let bad_bodies = [
        "{\"robot\": \"bruce\",",
        "{\"robot\": 7, \"motion\": []}",
        "{\"robot\": \"bruce\", \"motion\": \"cmu_07_01\", \"speed\": -1}",
        "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]",
        "{\"robot\": \"../etc\", \"motion\": \"cmu_07_01\"}",
    ];
    let mut k = 0usize;
    let started = Instant::now();
    let mut next_sample = started;
    while Instant::now() < deadline {
        if Instant::now() >= next_sample {
            r.rss_mib_series.push([started.elapsed().as_secs_f64().round(), rss_mib()]);
            next_sample += Duration::from_secs(30);
        }
        if !sampled_early && Instant::now() >= early {
            r.rss_mib_early = rss_mib();
            sampled_early = true;
        }
        k += 1;
        // Malformed HTTP.
        let (url, body) = (format!("{base}/api/rollouts"), bad_bodies[k % bad_bodies.len()].to_string());
        let answer = tokio::task::spawn_blocking(move || {
            match ureq::post(&url).set("Content-Type", "application/json").send_string(&body) {
                Ok(resp) => Some(resp.status()),
                Err(ureq::Error::Status(code, resp)) => {
                    let v: Value = resp.into_json().unwrap_or(Value::Null);
                    (v["error"].is_string() && v["detail"].is_string()).then_some(code)
                }
                Err(_) => None,
            }
        })
        .await?;
        r.malformed_requests += 1;
        match answer {
            Some(code) if (400..500).contains(&code) => r.malformed_answered += 1,
            _ => r.unanswered += 1,
        }
        // A rollout created, watched for a few frames with a malformed message in between, deleted.
        let (url, body) = (format!("{base}/api/rollouts"), json!({"robot": robot, "motion": motion, "policy": "zero"}));
        let created = tokio::task::spawn_blocking(move || ureq::post(&url).send_json(body).ok().and_then(|r| r.into_json::<Value>().ok())).await?;
        let Some(id) = created.as_ref().and_then(|c| c["id"].as_str()).map(str::to_string) else {
            r.unanswered += 1;
            continue;
        };
        if let Ok((ws, _)) = tokio_tungstenite::connect_async(format!("{ws_base}/api/rollouts/{id}/ws")).await {
            let (mut tx, mut rx) = ws.split();
            tx.send(Message::Text("{\"type\": \"warp\"}".into())).await.ok();
            r.malformed_ws_messages += 1;
            let mut frames = 0;
            let until = Instant::now() + Duration::from_secs(5);
            while frames < 10 && Instant::now() < until {
                match tokio::time::timeout(Duration::from_secs(5), rx.next()).await {
                    Ok(Some(Ok(Message::Text(t)))) => {
                        let v: Value = serde_json::from_str(&t).unwrap_or(Value::Null);
                        match v["type"].as_str() {
                            Some("error") => r.malformed_ws_answered += 1,
                            Some("frame") => frames += 1,
                            _ => {}
                        }
                    }
                    Ok(Some(Ok(_))) => {}
                    _ => break,
                }
            }
            let _ = tx.close().await;
        } else {
            r.unanswered += 1;
        }
        let url = format!("{base}/api/rollouts/{id}");
        let deleted = tokio::task::spawn_blocking(move || ureq::delete(&url).call().map(|r| r.status()).ok()).await?;
        if deleted == Some(204) {
            r.rollouts_cycled += 1;
        } else {
            r.unanswered += 1;
        }
        tokio::time::sleep(Duration::from_millis(250)).await;
    }
    if !sampled_early {
        r.rss_mib_early = rss_mib();
    }
    r.rss_mib_end = rss_mib();
    r.rss_growth = r.rss_mib_end / r.rss_mib_early - 1.0;
    Ok(r)
}

use crate::rollouts::unix_ms;

pub fn run(data: DataDir, args: &ViewersArgs) -> Result<()> {
    if args.viewers == 0 {
        bail!("--viewers must be at least 1");
    }
    let seconds = super::positive("seconds", args.seconds)?;
    if seconds > MAX_SECONDS {
        bail!("--seconds must be at most {MAX_SECONDS} (a year), got {seconds}");
    }
    super::bench::warn_if_debug();
    let scratch = std::env::temp_dir().join(format!("ictrl-bench-viewers-{}", std::process::id()));
    let checkpoints = scratch.join("checkpoints");
    std::fs::create_dir_all(&checkpoints).with_context(|| format!("creating {}", checkpoints.display()))?;
    // A checkpoint under test is linked into the scratch checkpoints folder, never copied or written.
    let policy_id = if args.policy == "zero" {
        "zero".to_string()
    } else {
        let dir = PathBuf::from(&args.policy).canonicalize().with_context(|| format!("--policy {}", args.policy))?;
        #[cfg(unix)]
        std::os::unix::fs::symlink(&dir, checkpoints.join("under-test")).context("linking the checkpoint")?;
        #[cfg(not(unix))]
        bail!("--policy DIR needs a Unix system (the checkpoint is linked, not copied)");
        "under-test".to_string()
    };
    let root = super::serve::checkout_dir();
    let state = AppState::new(ServerConfig {
        data,
        checkpoints_dir: checkpoints.clone(),
        web_dir: root.join("web"),
        recordings_dir: scratch.join("recordings"),
    })?;
    let runtime = tokio::runtime::Runtime::new()?;
    let result = runtime.block_on(measure(state.clone(), args, &policy_id, seconds));
    state.inner.jobs.shutdown(Duration::from_secs(60));
    state.stop_sessions();
    drop(runtime);
    std::fs::remove_dir_all(&scratch).ok();
    let report = result?;
    if args.json {
        return super::print_json(&report);
    }
    println!(
        "{} viewers of {} {} ({}) for {:.0} s{}: {:.1} frames/s each, {} of {} frames dropped ({:.2} %), latency ms p50 {:.2} p90 {:.2} p99 {:.2} max {:.1}{}",
        report.viewers, report.robot, report.motion, report.policy, report.seconds,
        if report.training { " while training" } else { "" },
        report.fps_per_viewer, report.frames_dropped, report.frames_received + report.frames_dropped,
        100.0 * report.dropped_fraction, report.latency_ms_p50, report.latency_ms_p90, report.latency_ms_p99,
        report.latency_ms_max,
        report.training_sps.map(|s| format!("; training {s:.0} env-steps/s")).unwrap_or_default()
    );
    if let Some(c) = &report.churn {
        println!(
            "churn: {} rollouts created, watched and deleted; {} of {} malformed requests and {} of {} malformed WebSocket \
             messages answered with an error; {} requests unanswered or 5xx; memory {:.0} MiB early, {:.0} MiB at the end ({:+.1} %)",
            c.rollouts_cycled, c.malformed_answered, c.malformed_requests, c.malformed_ws_answered, c.malformed_ws_messages,
            c.unanswered, c.rss_mib_early, c.rss_mib_end, 100.0 * c.rss_growth
        );
    }
    Ok(())
}

async fn measure(state: AppState, args: &ViewersArgs, policy: &str, seconds: f64) -> Result<ViewersReport> {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await?;
    let addr = listener.local_addr()?;
    let server = tokio::spawn(axum::serve(listener, app(state.clone())).into_future());
    let base = format!("http://{addr}");

    // Warm the reference cache before timing anything.
    let st = state.clone();
    let (robot, motion) = (args.robot.clone(), args.motion.clone());
    tokio::task::spawn_blocking(move || -> Result<()> {
        let entry = st.robot(&robot)?;
        st.inner.references.get(&entry.robot, &motion)?;
        Ok(())
    })
    .await??;

    let train_job = if args.no_train {
        None
    } else {
        let options = TrainOptions {
            checkpoint_every: Some(1_000_000),
            ..TrainOptions::new(&args.robot, Budget { minutes: Some(seconds / 60.0 + 5.0), steps: None })
        };
        let spec = JobSpec::Train(TrainSpec {
            name: Some("bench-train".into()),
            resume: false,
            motions: MotionsSpec::Ids(vec![args.motion.clone()]),
            options,
        });
        let job = state.inner.jobs.start(&state, spec)?;
        // Let it reach its first iteration so the viewers compete with a running trainer.
        let deadline = Instant::now() + Duration::from_secs(300);
        while job.status().iteration == 0 && Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
        Some(job)
    };
    let iteration_before = train_job.as_ref().map(|j| j.status().iteration).unwrap_or(0);

    // One rollout per viewer, created over HTTP like the browser does.
    let mut ids = Vec::with_capacity(args.viewers);
    for _ in 0..args.viewers {
        let body = json!({"robot": args.robot, "motion": args.motion, "policy": policy, "speed": 1.0});
        let url = format!("{base}/api/rollouts");
        let created: Value = tokio::task::spawn_blocking(move || -> Result<Value> {
            Ok(ureq::post(&url).send_json(body).context("creating a rollout")?.into_json()?)
        })
        .await??;
        ids.push(created["id"].as_str().context("rollout id")?.to_string());
    }

    let started = Instant::now();
    let deadline = started + Duration::from_secs_f64(seconds);
    let mut viewers = Vec::new();
    for id in ids {
        let url = format!("ws://{addr}/api/rollouts/{id}/ws");
        viewers.push(tokio::spawn(async move { watch(url, deadline).await }));
    }
    let churn_task = args.churn.then(|| {
        // Memory "early": after the first minute, or a sixth of a shorter soak.
        let early = started + Duration::from_secs_f64((seconds / 6.0).min(60.0));
        tokio::spawn(churn(base.clone(), format!("ws://{addr}"), args.robot.clone(), args.motion.clone(), deadline, early))
    });
    let mut latencies = Latencies::new();
    let (mut received, mut dropped) = (0u64, 0u64);
    for v in viewers {
        let (lat, rec, drop) = v.await??;
        latencies.merge(&lat);
        received += rec;
        dropped += drop;
    }
    let churn = match churn_task {
        Some(t) => Some(t.await??),
        None => None,
    };
    let elapsed = started.elapsed().as_secs_f64();
    let training_sps = train_job.as_ref().and_then(|j| {
        let lines = j.metrics_lines();
        let during: Vec<f64> = lines
            .iter()
            .filter(|l| l.iteration > iteration_before)
            .filter_map(|l| l.metrics.get("perf/iteration_SPS").copied())
            .collect();
        (!during.is_empty()).then(|| during.iter().sum::<f64>() / during.len() as f64)
    });
    if let Some(j) = &train_job {
        j.cancel();
    }
    server.abort();
    let pct = |q: f64| latencies.quantile(q);
    Ok(ViewersReport {
        robot: args.robot.clone(),
        motion: args.motion.clone(),
        policy: args.policy.clone(),
        viewers: args.viewers,
        seconds: elapsed,
        training: train_job.is_some(),
        frames_received: received,
        frames_dropped: dropped,
        dropped_fraction: dropped as f64 / (received + dropped).max(1) as f64,
        fps_per_viewer: received as f64 / args.viewers as f64 / elapsed,
        latency_ms_p50: pct(0.5),
        latency_ms_p90: pct(0.9),
        latency_ms_p99: pct(0.99),
        latency_ms_max: latencies.max(),
        training_sps,
        churn,
    })
}

/// Frame latencies (ms) as a histogram allocated once, so that the clients' memory does not grow with the
/// frames they count (the soak's memory figure is the server's): bins 1 % wide from 1 µs to 100 s, so
/// quantiles read to within 1 %; the maximum is kept exactly.
struct Latencies {
    counts: Vec<u64>,
    n: u64,
    max: f64,
}

impl Latencies {
    const LOWEST_MS: f64 = 1e-3;
    const RATIO: f64 = 1.01;
    const BINS: usize = 1855; // ln(1e8) / ln(1.01) ≈ 1851, plus the bin below the lowest and the overflow

    fn new() -> Self {
        Self { counts: vec![0; Self::BINS], n: 0, max: f64::NAN }
    }

    fn record(&mut self, ms: f64) {
        let bin = if ms.is_nan() || ms <= Self::LOWEST_MS {
            0
        } else {
            ((ms / Self::LOWEST_MS).ln() / Self::RATIO.ln()) as usize + 1
        };
        self.counts[bin.min(Self::BINS - 1)] += 1;
        self.n += 1;
        self.max = self.max.max(ms);
    }

    fn merge(&mut self, other: &Self) {
        self.counts.iter_mut().zip(&other.counts).for_each(|(a, b)| *a += b);
        self.n += other.n;
        self.max = self.max.max(other.max);
    }

    /// The upper edge of the bin holding the `q` quantile (NaN without samples).
    fn quantile(&self, q: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let rank = ((self.n - 1) as f64 * q).round() as u64;
        let mut seen = 0;
        for (bin, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen > rank {
                return (Self::LOWEST_MS * Self::RATIO.powi(bin as i32)).min(self.max);
            }
        }
        self.max
    }

    fn max(&self) -> f64 {
        self.max
    }
}

/// One viewer: reads frames until `deadline`, restarting the rollout whenever it ends. Returns the
/// latencies (ms), frames received and frames missed.
async fn watch(url: String, deadline: Instant) -> Result<(Latencies, u64, u64)> {
    let (ws, _) = tokio_tungstenite::connect_async(&url).await.with_context(|| format!("connecting {url}"))?;
    let (mut tx, mut rx) = ws.split();
    let (mut latencies, mut received, mut dropped) = (Latencies::new(), 0u64, 0u64);
    let mut last_frame: Option<u64> = None;
    loop {
        let Some(left) = deadline.checked_duration_since(Instant::now()) else { break };
        let msg = match tokio::time::timeout(left, rx.next()).await {
            Err(_) | Ok(None) => break,
            Ok(Some(m)) => m?,
        };
        let Message::Text(text) = msg else { continue };
        let now = unix_ms();
        let v: Value = serde_json::from_str(&text)?;
        match v["type"].as_str() {
            Some("frame") => {
                received += 1;
                if let Some(sent) = v["wall_ms"].as_f64() {
                    latencies.record(now - sent);
                }
                let frame = v["frame"].as_u64().unwrap_or(0);
                if let Some(last) = last_frame
                    && frame > last + 1
                {
                    dropped += frame - last - 1;
                }
                last_frame = Some(frame);
            }
            Some("end") => {
                last_frame = None;
                tx.send(Message::Text(json!({"type": "restart"}).to_string().into())).await?;
            }
            _ => {}
        }
    }
    let _ = tx.close().await;
    Ok((latencies, received, dropped))
}

#[cfg(test)]
mod tests {
    use super::Latencies;

    /// Quantiles of the histogram are within its 1 % bins of the exact ones, merged or not.
    #[test]
    fn latency_quantiles_match_the_sorted_samples_within_a_bin() {
        let mut x = 0.123_f64;
        let samples: Vec<f64> = (0..20_000)
            .map(|_| {
                x = (x * 3.7 + 0.31).fract();
                0.05 + 200.0 * x * x * x
            })
            .collect();
        let (mut a, mut b) = (Latencies::new(), Latencies::new());
        for (i, &s) in samples.iter().enumerate() {
            if i % 2 == 0 { a.record(s) } else { b.record(s) }
        }
        a.merge(&b);
        let mut sorted = samples.clone();
        sorted.sort_by(f64::total_cmp);
        for q in [0.0, 0.5, 0.9, 0.99, 1.0] {
            let exact = sorted[((sorted.len() - 1) as f64 * q).round() as usize];
            let got = a.quantile(q);
            assert!(got >= exact * 0.999 && got <= exact * 1.011, "q {q}: {got} vs {exact}");
        }
        assert_eq!(a.max(), sorted[sorted.len() - 1]);
        assert!(Latencies::new().quantile(0.5).is_nan());
    }
}
