//! Helpers for end-to-end tests: start the real `ictrl serve` on an ephemeral port and talk to it.

#![allow(dead_code)]

pub mod schema;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Servers started by this test process (for their own folder names).
static SERVERS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// A running server, stopped on drop.
pub struct Server {
    child: Child,
    pub url: String,
}

impl Server {
    /// Starts `ictrl serve --addr 127.0.0.1:0` and waits for its "listening" line. Unless `extra` names
    /// `--user-motions`, the server gets an empty user motions folder of its own (never the developer's).
    pub fn start(extra: &[&str]) -> Self {
        let own_user_motions = std::env::temp_dir().join(format!(
            "ictrl-test-user-motions-{}-{}",
            std::process::id(),
            SERVERS.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        let mut user_motions: Vec<&str> = Vec::new();
        if !extra.contains(&"--user-motions") {
            user_motions = vec!["--user-motions", own_user_motions.to_str().expect("utf-8 temp dir")];
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_ictrl"))
            .args(["serve", "--addr", "127.0.0.1:0"])
            .args(&user_motions)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start ictrl serve");
        let stdout = child.stdout.take().expect("stdout");
        let mut lines = BufReader::new(stdout).lines();
        let deadline = Instant::now() + Duration::from_secs(120);
        let url = loop {
            assert!(Instant::now() < deadline, "server did not start");
            let line = lines.next().expect("server exited before listening").expect("read");
            if let Some(rest) = line.strip_prefix("ictrl listening on ") {
                break rest.trim().to_string();
            }
        };
        // Keep draining stdout so the server never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        Self { child, url }
    }

    pub fn get(&self, path: &str) -> (u16, Value) {
        response(ureq::get(&format!("{}{path}", self.url)).call())
    }

    pub fn get_bytes(&self, path: &str) -> (u16, Vec<u8>) {
        match ureq::get(&format!("{}{path}", self.url)).call() {
            Ok(r) => {
                let status = r.status();
                let mut bytes = Vec::new();
                std::io::Read::read_to_end(&mut r.into_reader(), &mut bytes).expect("body");
                (status, bytes)
            }
            Err(ureq::Error::Status(code, r)) => (code, r.into_string().unwrap_or_default().into_bytes()),
            Err(e) => panic!("request failed: {e}"),
        }
    }

    pub fn post(&self, path: &str, body: &Value) -> (u16, Value) {
        response(ureq::post(&format!("{}{path}", self.url)).send_json(body.clone()))
    }

    /// POSTs raw bytes as `application/octet-stream`.
    pub fn post_bytes(&self, path: &str, body: &[u8]) -> (u16, Value) {
        response(ureq::post(&format!("{}{path}", self.url)).set("Content-Type", "application/octet-stream").send_bytes(body))
    }

    pub fn post_raw(&self, path: &str, body: &str) -> (u16, Value) {
        response(ureq::post(&format!("{}{path}", self.url)).set("Content-Type", "application/json").send_string(body))
    }

    pub fn delete(&self, path: &str) -> u16 {
        match ureq::delete(&format!("{}{path}", self.url)).call() {
            Ok(r) => r.status(),
            Err(ureq::Error::Status(code, _)) => code,
            Err(e) => panic!("request failed: {e}"),
        }
    }

    /// DELETE with the JSON reply.
    pub fn delete_json(&self, path: &str) -> (u16, Value) {
        response(ureq::delete(&format!("{}{path}", self.url)).call())
    }

    /// POSTs `len` bytes of body over a raw connection and returns the status of the reply. The server may
    /// answer (413) and close before the body is written, so write errors are ignored and the reply is read
    /// regardless; up to three attempts, since a reset can discard a reply already sent.
    pub fn post_oversize(&self, path: &str, len: usize) -> u16 {
        use std::io::{Read, Write};
        let addr = self.url.trim_start_matches("http://");
        let body = vec![b' '; len];
        let mut last = String::new();
        for _ in 0..3 {
            let mut tcp = std::net::TcpStream::connect(addr).expect("connect");
            tcp.set_read_timeout(Some(Duration::from_secs(20))).expect("timeout");
            let head = format!(
                "POST {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {len}\r\n\r\n"
            );
            let _ = tcp.write_all(head.as_bytes()).and_then(|()| tcp.write_all(&body));
            let mut buf = [0u8; 512];
            match tcp.read(&mut buf) {
                Ok(n) if n > 0 => {
                    let reply = String::from_utf8_lossy(&buf[..n]).to_string();
                    if let Some(code) = reply.split_whitespace().nth(1).and_then(|c| c.parse().ok()) {
                        return code;
                    }
                    last = reply;
                }
                Ok(_) => last = "connection closed without a reply".into(),
                Err(e) => last = e.to_string(),
            }
        }
        panic!("no reply to an oversize POST after 3 attempts: {last}")
    }

    /// Kills the server with SIGKILL (a crash: no shutdown code runs) and reaps it.
    pub fn kill(&mut self) {
        self.child.kill().expect("SIGKILL");
        self.child.wait().expect("reap the server");
    }

    /// Sends SIGTERM (what a service manager or Ctrl-C does) and waits for the server to exit.
    pub fn terminate(&mut self) -> std::process::ExitStatus {
        let pid = self.child.id().to_string();
        let ok = Command::new("kill").args(["-TERM", &pid]).status().expect("run kill").success();
        assert!(ok, "kill -TERM {pid}");
        self.child.wait().expect("wait for the server")
    }

    pub fn ws_url(&self, path: &str) -> String {
        format!("{}{path}", self.url.replacen("http://", "ws://", 1))
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn response(r: Result<ureq::Response, ureq::Error>) -> (u16, Value) {
    match r {
        Ok(r) => {
            let status = r.status();
            let text = r.into_string().unwrap_or_default();
            (status, serde_json::from_str(&text).unwrap_or(Value::String(text)))
        }
        Err(ureq::Error::Status(code, r)) => {
            let text = r.into_string().unwrap_or_default();
            (code, serde_json::from_str(&text).unwrap_or(Value::String(text)))
        }
        Err(e) => panic!("request failed: {e}"),
    }
}

/// Decodes a rerun `.rrd` file and returns the entity paths it logs data for (`/reference/links/…`, …).
/// Fails on anything that is not a complete, decodable recording.
pub fn rrd_entity_paths(bytes: &[u8]) -> Result<std::collections::BTreeSet<String>, String> {
    use re_log_encoding::DecoderApp;
    let mut paths = std::collections::BTreeSet::new();
    let mut messages = 0;
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(bytes)) {
        let msg = msg.map_err(|e| format!("decoding message {messages}: {e}"))?;
        messages += 1;
        if let re_log_types::LogMsg::ArrowMsg(_, arrow) = &msg {
            let chunk = re_chunk::Chunk::from_arrow_msg(arrow).map_err(|e| format!("chunk {messages}: {e}"))?;
            paths.insert(chunk.entity_path().to_string());
        }
    }
    if messages == 0 {
        return Err("no messages".into());
    }
    Ok(paths)
}

/// A fresh empty directory under the system temp dir (for a test's checkpoints).
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ictrl-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

/// Reads the next JSON text message of a WebSocket (panics when it closes).
pub fn next_json(ws: &mut tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>) -> Value {
    loop {
        match ws.read().expect("websocket read") {
            tungstenite::Message::Text(t) => return serde_json::from_str(&t).expect("json message"),
            tungstenite::Message::Close(_) => panic!("socket closed"),
            _ => {}
        }
    }
}

/// Polls `f` every 200 ms until it returns `Some`, failing after `secs` seconds with `what`.
pub fn wait_for<T>(secs: u64, what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(Instant::now() < deadline, "timed out after {secs} s waiting for {what}");
        std::thread::sleep(Duration::from_millis(200));
    }
}
