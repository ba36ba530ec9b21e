//! A real `nats-server` for tests: [`NatsServer`] starts one on 127.0.0.1 at a free port,
//! with JetStream on and its store in a fresh temporary directory, waits until it accepts
//! connections, and kills it when dropped. For viper's tests and, later, Provis's.
//!
//! ```no_run
//! use viper::nats::testing::NatsServer;
//! let Some(server) = NatsServer::start_or_skip() else { return };
//! let nats = viper::nats::Nats::connect(&server.url(), "demo").unwrap();
//! ```

use std::io::{BufRead, BufReader};
use std::net::{Ipv4Addr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// A `nats-server` child process (`-js -sd <tempdir> -a 127.0.0.1 -p <port>`).
pub struct NatsServer {
    binary: PathBuf,
    port: u16,
    dir: PathBuf,
    child: Option<Child>,
}

/// How long a server may take to accept connections.
const READY_TIMEOUT: Duration = Duration::from_secs(15);

impl NatsServer {
    /// The `nats-server` to run: `$NATS_SERVER` if set, else the first on `PATH`, else
    /// Debian's `/usr/sbin/nats-server`; `None` when there is none.
    pub fn binary() -> Option<PathBuf> {
        if let Some(path) = std::env::var_os("NATS_SERVER") {
            let path = PathBuf::from(path);
            return path.is_file().then_some(path);
        }
        let path = std::env::var_os("PATH").unwrap_or_default();
        std::env::split_paths(&path)
            .chain([PathBuf::from("/usr/sbin"), PathBuf::from("/usr/local/bin")])
            .map(|dir| dir.join("nats-server"))
            .find(|candidate| candidate.is_file())
    }

    /// Starts a server, or says why it could not (`NotFound` when there is no
    /// `nats-server`).
    pub fn start() -> std::io::Result<NatsServer> {
        let binary = NatsServer::binary().ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::NotFound, "nats-server not found")
        })?;
        let dir = temporary_dir()?;
        let mut last = None;
        // A free port may be taken by someone else before the server binds it: try again.
        for _ in 0..5 {
            let port = free_port()?;
            let mut server = NatsServer {
                binary: binary.clone(),
                port,
                dir: dir.clone(),
                child: None,
            };
            match server.launch() {
                Ok(()) => return Ok(server),
                Err(e) => {
                    // Keep the directory for the next attempt.
                    server.dir = PathBuf::new();
                    last = Some(e);
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
        Err(last.unwrap_or_else(|| std::io::Error::other("nats-server did not start")))
    }

    /// For a test: the server, or `None` after printing `skipped: nats-server not found`
    /// when there is none — except under CI (`CI=true`), where a missing server is a
    /// failure. Panics when a server is there but does not start.
    pub fn start_or_skip() -> Option<NatsServer> {
        match NatsServer::start() {
            Ok(server) => Some(server),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if std::env::var("CI").is_ok_and(|v| v == "true") {
                    panic!("nats-server not found, and CI=true: install it (apt-get install nats-server)");
                }
                println!("skipped: nats-server not found");
                None
            }
            Err(e) => panic!("cannot start nats-server: {e}"),
        }
    }

    /// `nats://127.0.0.1:<port>`.
    pub fn url(&self) -> String {
        format!("nats://127.0.0.1:{}", self.port)
    }

    /// The port it listens on (the same across [`NatsServer::restart`]).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The JetStream store directory (the same across [`NatsServer::restart`]).
    pub fn store_dir(&self) -> &Path {
        &self.dir
    }

    /// Kills the server (`SIGKILL`, as a crash) and waits for it to exit.
    pub fn kill(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// Kills the server and starts it again on the same port with the same store.
    pub fn restart(&mut self) -> std::io::Result<()> {
        self.kill();
        let deadline = Instant::now() + READY_TIMEOUT;
        loop {
            match self.launch() {
                Ok(()) => return Ok(()),
                // The port may take a moment to be free again.
                Err(e) if Instant::now() < deadline => {
                    let _ = e;
                    std::thread::sleep(Duration::from_millis(100));
                }
                Err(e) => return Err(e),
            }
        }
    }

    /// Starts the process and waits until it greets a client with JetStream on.
    fn launch(&mut self) -> std::io::Result<()> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join("server.log"))?;
        let mut child = Command::new(&self.binary)
            .args(["-js", "-a", "127.0.0.1", "-p"])
            .arg(self.port.to_string())
            .arg("-sd")
            .arg(self.dir.join("store"))
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log)
            .spawn()?;
        let deadline = Instant::now() + READY_TIMEOUT;
        loop {
            if let Some(status) = child.try_wait()? {
                return Err(std::io::Error::other(format!(
                    "nats-server exited ({status}); see {}",
                    self.dir.join("server.log").display()
                )));
            }
            if greets_with_jetstream(self.port) {
                self.child = Some(child);
                return Ok(());
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                return Err(std::io::Error::new(
                    std::io::ErrorKind::TimedOut,
                    "nats-server did not accept connections in time",
                ));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for NatsServer {
    fn drop(&mut self) {
        self.kill();
        if !self.dir.as_os_str().is_empty() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// True when a server on `port` sends its `INFO` line, with JetStream on.
fn greets_with_jetstream(port: u16) -> bool {
    let Ok(stream) = TcpStream::connect((Ipv4Addr::LOCALHOST, port)) else {
        return false;
    };
    let _ = stream.set_read_timeout(Some(Duration::from_secs(1)));
    let mut line = String::new();
    BufReader::new(stream).read_line(&mut line).is_ok()
        && line.starts_with("INFO ")
        && line.contains("\"jetstream\":true")
}

fn free_port() -> std::io::Result<u16> {
    Ok(TcpListener::bind((Ipv4Addr::LOCALHOST, 0))?
        .local_addr()?
        .port())
}

fn temporary_dir() -> std::io::Result<PathBuf> {
    static COUNT: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let dir = std::env::temp_dir().join(format!(
        "viper-nats-{}-{}-{nanos}",
        std::process::id(),
        COUNT.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}
