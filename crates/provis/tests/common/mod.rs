//! Helpers shared by the end-to-end tests of the `provis` binary.
#![allow(dead_code, reason = "each test binary uses a subset")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (the binary runs from there, like a user following the README).
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs the real `provis` binary with `args` from the repository root.
pub fn provis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_provis"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("run provis")
}

/// Asserts a usage error: clap's exit status 2 (nothing ran), a message naming `option`
/// and containing `what`.
pub fn usage_error(out: &Output, option: &str, what: &str) {
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains(option) && e.contains(what),
        "expected {option} and {what:?} in {e:?}"
    );
}

/// A folder under the system's temporary folder, made empty, removed at the end.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// `provis-{tag}-{pid}` (the pid keeps test binaries running at once apart).
    pub fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("provis-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A project folder with a store holding two accounts: Ana, a designer, and Bob, a viewer.
pub struct AnaAndBob {
    /// The folder (removed at the end).
    pub dir: TempDir,
    /// The server's data folder in it.
    pub data: PathBuf,
    /// Ana's token.
    pub ana: String,
    /// Bob's token.
    pub bob: String,
}

impl AnaAndBob {
    /// A new folder `provis-{tag}-{pid}` with its store.
    pub fn new(tag: &str) -> AnaAndBob {
        let dir = TempDir::new(tag);
        let data = dir.0.join("data");
        let mut store = provis::store::Store::open(&data).expect("store");
        let mut token = |name: &str, role| store.add_user(name, role).expect("an account").1;
        let ana = token("Ana", provis::session::Role::Designer);
        let bob = token("Bob", provis::session::Role::Viewer);
        AnaAndBob {
            dir,
            data,
            ana,
            bob,
        }
    }
}
