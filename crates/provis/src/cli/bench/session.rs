//! `provis bench session`: move-to-texture latency through a real server and real
//! WebSocket clients in this process (see `bench/mod.rs`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use provis::server::client::WsClient;
use provis::server::{Project, Server, ServerConfig};
use serde_json::{json, Value};

use crate::cli::options::Budget;
use crate::cli::read::load;
use crate::cli::serve;

const WAIT: Duration = Duration::from_secs(60);

/// `q`-quantile (nearest rank) of sorted `xs`.
fn quantile(xs: &[f64], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * xs.len() as f64).ceil() as usize).clamp(1, xs.len());
    xs[rank - 1]
}

fn is_lit(m: &Value, revision: u64, converged: bool) -> bool {
    let status = &m["status"];
    m["type"] == "lighting"
        && status["scene_revision"].as_u64() >= Some(revision)
        && if converged {
            status["state"] != "converging" && status["state"] != "budget"
        } else {
            status["state"] != "converging"
        }
}

/// Runs the benchmark.
pub fn run(
    scene: Option<PathBuf>,
    object: &str,
    moves: usize,
    clients: &[usize],
    budget: Budget,
    ephemeral: bool,
    json_out: bool,
) -> anyhow::Result<ExitCode> {
    let path = scene.unwrap_or_else(serve::default_scene);
    let scene = load(&path, &Default::default())
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot load {}", path.display()))?;
    let Some(id) = scene.find(object) else {
        bail!("{} has no object named {object}", path.display());
    };
    let start = scene.get(id).map(|o| o.transform).unwrap_or_default();
    let mut config = ServerConfig {
        addr: "127.0.0.1:0".parse()?,
        ..ServerConfig::default()
    };
    config.lighting.budget = budget.0;
    // Room for every client: they all come from 127.0.0.1, and they join without accounts
    // (the store is a fresh one; what is measured is the session and its commits).
    let most = clients.iter().sum::<usize>() + 8;
    config.session.max_users = config.session.max_users.max(most);
    config.connections.per_ip = config.connections.per_ip.max(most);
    config.open = true;
    let data = std::env::temp_dir().join(format!("provis-bench-{}", std::process::id()));
    serve::runtime()?.block_on(async move {
        let server = if ephemeral {
            Server::start(scene, config).await?
        } else {
            let _ = std::fs::remove_dir_all(&data);
            let project = Project::open(&data, "bench", 50, || Ok(scene))?;
            Server::start_project(project, config).await?
        };
        let addr = server.local_addr();
        // A waits for the initial solution.
        let (mut a, _) = WsClient::join(addr, "A", "participant").await?;
        a.recv_until(WAIT, |m| is_lit(m, 0, true)).await?;
        if !json_out {
            println!(
                "{:>8} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>7}",
                "clients",
                "moves",
                "ev p50",
                "ev p95",
                "tex p50",
                "tex p95",
                "conv p50",
                "conv p95",
                "rss MB",
                "cpu s"
            );
        }
        let mut step = 0u64;
        let mut order_id = 0u64;
        for &idle in clients {
            let mut idlers = Vec::new();
            for k in 0..idle {
                let (c, _) = WsClient::join(addr, &format!("idle{k}"), "viewer").await?;
                idlers.push(tokio::spawn(c.drain()));
            }
            let (mut b, _) = WsClient::join(addr, "B", "viewer").await?;
            let cpu0 = cpu_seconds();
            let (mut applied, mut textured, mut converged) = (Vec::new(), Vec::new(), Vec::new());
            let mut versions = 0usize;
            for _ in 0..moves {
                step += 1;
                order_id += 1;
                // Back and forth along the desk, never twice at the same place in a row.
                let mut t = start;
                t.translation.x -= 0.08 * (step % 9) as f32;
                let transform = serde_json::to_value(t)?;
                let t0 = Instant::now();
                a.order(
                    order_id,
                    json!({"type": "move", "object": object, "transform": transform}),
                )
                .await?;
                let ev = b
                    .recv_until(WAIT, |m| {
                        m["type"] == "event" && m["event"]["body"]["type"] == "applied"
                    })
                    .await?;
                applied.push(t0.elapsed().as_secs_f64());
                let Some(revision) = ev["event"]["body"]["scene_revision"].as_u64() else {
                    bail!("an applied event without scene_revision: {ev}");
                };
                // The texture events of this revision come before its lighting message.
                let first = loop {
                    let m = b.recv(WAIT).await?;
                    let body = &m["event"]["body"];
                    if m["type"] == "event"
                        && body["type"] == "texture"
                        && body["scene_revision"].as_u64() >= Some(revision)
                    {
                        versions += 1;
                    }
                    if is_lit(&m, revision, false) {
                        break m;
                    }
                };
                textured.push(t0.elapsed().as_secs_f64());
                let lit = |m: &Value| is_lit(m, revision, true);
                if !lit(&first) {
                    b.recv_until(WAIT, lit).await?;
                }
                converged.push(t0.elapsed().as_secs_f64());
                a.recv_until(WAIT, lit).await?;
                tokio::time::sleep(Duration::from_millis(50)).await;
            }
            let cpu = cpu_seconds() - cpu0;
            let rss = rss_mb();
            for v in [&mut applied, &mut textured, &mut converged] {
                v.sort_by(f64::total_cmp);
            }
            let ms = |v: &[f64], q| quantile(v, q) * 1e3;
            if json_out {
                println!(
                    "{}",
                    json!({
                        "scene": path, "object": object, "moves": moves, "idle_clients": idle,
                        "budget_ms": budget.0.as_millis() as u64, "texture_events": versions,
                        "event_ms": {"p50": ms(&applied, 0.5), "p95": ms(&applied, 0.95)},
                        "texture_ms": {"p50": ms(&textured, 0.5), "p95": ms(&textured, 0.95),
                                       "max": ms(&textured, 1.0)},
                        "converged_ms": {"p50": ms(&converged, 0.5), "p95": ms(&converged, 0.95)},
                        "store": !ephemeral, "rss_mb": rss, "cpu_s": cpu,
                    })
                );
            } else {
                println!(
                    "{:>8} {:>6} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>8.0} {:>7.2}",
                    idle,
                    moves,
                    ms(&applied, 0.5),
                    ms(&applied, 0.95),
                    ms(&textured, 0.5),
                    ms(&textured, 0.95),
                    ms(&converged, 0.5),
                    ms(&converged, 0.95),
                    rss,
                    cpu
                );
            }
            drop(b);
            for i in idlers {
                i.abort();
            }
        }
        drop(a);
        server.stop().await;
        Ok::<_, anyhow::Error>(())
    })?;
    let _ = std::fs::remove_dir_all(
        std::env::temp_dir().join(format!("provis-bench-{}", std::process::id())),
    );
    Ok(ExitCode::SUCCESS)
}

/// This process's resident memory, MB (Linux: /proc/self/status; NaN elsewhere). The
/// clients run in the process too.
fn rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// This process's CPU time so far (user + system), seconds (Linux: /proc/self/stat, in
/// clock ticks of 1/100 s; NaN elsewhere).
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            // Fields after the command name (which may hold spaces) in parentheses.
            let rest = s.rsplit_once(')')?.1;
            let f: Vec<&str> = rest.split_whitespace().collect();
            let utime: f64 = f.get(11)?.parse().ok()?;
            let stime: f64 = f.get(12)?.parse().ok()?;
            Some((utime + stime) / 100.0)
        })
        .unwrap_or(f64::NAN)
}
