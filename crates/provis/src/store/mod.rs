//! The durable store of `provis serve --data DIR` (issue #23): one SQLite file,
//! `DIR/provis.sqlite`, through `rusqlite` (SQLite bundled), in WAL mode with
//! `synchronous=FULL`, so a transaction that returned is on disk and survives `kill -9` or a
//! power cut.
//!
//! A **project** is a scene file imported once (its scene kept as the snapshot of revision
//! 0), then the **journal** of the orders the session accepted: each scene change is a row
//! holding the modification batch the session applied (the resolved batch: a component's
//! copies, a parsed edit tree), its author, verb and wall-clock time; chat lines are rows
//! too. **Snapshots** of the scene are taken every [`SNAPSHOT_EVERY`] changes, so loading a
//! project is its latest snapshot plus the journal after it ([`Store::load`]); any past
//! revision is rebuilt the same way ([`Store::scene_at`]). The lighting solution of a
//! scene revision is kept beside ([`Store::save_solution`]), so a restart loads it
//! instead of solving again (the paper's R7).
//!
//! The session stays pure: the server records what [`crate::session::Session::submit`]
//! accepted ([`Store::record`], one transaction) before it sends `accepted` or broadcasts.
//!
//! **Identity** lives in the same file ([`identity`]): users with a role, grants per
//! project, credentials kept as SHA-256 hashes of 256-bit random tokens (the token itself is
//! shown once), and one-time invitations.
//!
//! Rooms: [`schema`] (the tables and their migrations), [`project`] (import, journal,
//! snapshots, history, solutions), [`identity`] (users, tokens, invitations).

mod identity;
mod project;
mod schema;

#[cfg(test)]
pub(crate) mod tests;

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use rusqlite::Connection;

pub use identity::{new_epoch, token_key, Credential, Invitation, UserInfo, SESSION_DAYS};
pub use project::{Loaded, ProjectId, ProjectInfo, RevisionInfo, StoredChat, StoredRules};

/// A scene snapshot is written after this many journal entries since the last one.
pub const SNAPSHOT_EVERY: u64 = 100;

/// Lighting solutions kept per project (the newest scene revisions).
pub const KEPT_SOLUTIONS: usize = 4;

/// The store's file inside the data folder.
pub const FILE_NAME: &str = "provis.sqlite";

/// Why the store failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// SQLite refused (I/O error, disk full, a corrupt file, …).
    #[error("{path}: {source}")]
    Sqlite {
        /// The store's file.
        path: PathBuf,
        /// SQLite's error.
        #[source]
        source: rusqlite::Error,
    },
    /// The data folder could not be made.
    #[error("cannot create the data folder {path}: {source}")]
    Folder {
        /// The folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A stored value does not decode (written by a newer Provis, or damaged).
    #[error("{path}: {what}")]
    Corrupt {
        /// The store's file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// No project of that name.
    #[error("no project named '{0}' in the store")]
    UnknownProject(String),
    /// No such revision in a project.
    #[error("project '{project}' has no revision {revision}")]
    UnknownRevision {
        /// The project.
        project: String,
        /// The revision asked for.
        revision: u64,
    },
    /// No user of that name.
    #[error("no user named '{0}'")]
    UnknownUser(String),
    /// A user of that name exists.
    #[error("a user named '{0}' exists already")]
    UserExists(String),
    /// An invitation that is unknown, used or expired.
    #[error("this invitation is unknown, used or expired")]
    BadInvitation,
    /// A name that cannot be a user's.
    #[error(
        "'{0}' is not a user name: 1 to 40 characters, no control characters, not only spaces"
    )]
    BadName(String),
    /// A project of that name exists.
    #[error("a project named '{0}' exists already")]
    ProjectExists(String),
}

/// Why a write inside [`Store::write`] failed (the path is added on the way out).
enum Fail {
    /// SQLite refused.
    Sqlite(rusqlite::Error),
    /// A value would not encode or decode.
    Corrupt(String),
    /// The store's own refusal.
    Store(StoreError),
}

impl From<rusqlite::Error> for Fail {
    fn from(e: rusqlite::Error) -> Self {
        Fail::Sqlite(e)
    }
}

impl From<StoreError> for Fail {
    fn from(e: StoreError) -> Self {
        Fail::Store(e)
    }
}

/// The store (see the module documentation). One connection; the server keeps it under
/// its hub's lock, so writes are serialised.
pub struct Store {
    conn: Connection,
    path: PathBuf,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store").field("path", &self.path).finish()
    }
}

/// Wall-clock milliseconds since the Unix epoch (journal times).
pub fn unix_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

impl Store {
    /// Opens (or creates) `DIR/provis.sqlite`, creating `DIR` if needed, and brings its
    /// tables to this version's schema.
    pub fn open(dir: &Path) -> Result<Store, StoreError> {
        std::fs::create_dir_all(dir).map_err(|source| StoreError::Folder {
            path: dir.to_path_buf(),
            source,
        })?;
        Store::open_file(&dir.join(FILE_NAME))
    }

    /// Opens (or creates) a store file.
    pub fn open_file(path: &Path) -> Result<Store, StoreError> {
        let path = path.to_path_buf();
        let conn = Connection::open(&path).map_err(|source| StoreError::Sqlite {
            path: path.clone(),
            source,
        })?;
        let mut store = Store { conn, path };
        store.configure()?;
        schema::migrate(&mut store)?;
        Ok(store)
    }

    /// The store's file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// WAL journal, full fsync at every commit, foreign keys, and a wait (not an error)
    /// when another process holds the lock for a moment (`provis export` beside a server).
    fn configure(&mut self) -> Result<(), StoreError> {
        let conn = &self.conn;
        let r = (|| {
            conn.pragma_update(None, "journal_mode", "WAL")?;
            conn.pragma_update(None, "synchronous", "FULL")?;
            conn.pragma_update(None, "foreign_keys", "ON")?;
            conn.busy_timeout(std::time::Duration::from_secs(5))?;
            Ok(())
        })();
        r.map_err(|e| self.sqlite(e))
    }

    /// Wraps a SQLite error with the file's path.
    fn sqlite(&self, source: rusqlite::Error) -> StoreError {
        StoreError::Sqlite {
            path: self.path.clone(),
            source,
        }
    }

    /// Tests: the file may grow to at most `pages` pages (SQLite's `max_page_count`), so
    /// writes beyond fail as on a full disk.
    #[cfg(test)]
    pub(crate) fn limit_pages(&self, pages: u64) {
        let _: i64 = self
            .conn
            .query_row(&format!("PRAGMA max_page_count = {pages}"), [], |r| {
                r.get(0)
            })
            .expect("max_page_count");
    }

    /// Tests: the file's size in pages.
    #[cfg(test)]
    pub(crate) fn pages(&self) -> u64 {
        self.conn
            .query_row("PRAGMA page_count", [], |r| r.get::<_, i64>(0))
            .expect("page_count") as u64
    }

    /// Runs `f` in one transaction, committed when it returns `Ok` and rolled back
    /// otherwise; SQLite's errors come out with the file's path.
    fn write<T>(
        &mut self,
        f: impl FnOnce(&rusqlite::Transaction<'_>) -> Result<T, Fail>,
    ) -> Result<T, StoreError> {
        let result = (|| {
            // IMMEDIATE: the write lock is taken at BEGIN (waiting out the busy timeout), so
            // a transaction that reads before it writes cannot fail on upgrading its read
            // snapshot after another connection wrote (SQLITE_BUSY_SNAPSHOT in WAL mode).
            let tx = self
                .conn
                .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)?;
            let value = f(&tx)?;
            tx.commit()?;
            Ok(value)
        })();
        result.map_err(|e| match e {
            Fail::Sqlite(source) => self.sqlite(source),
            Fail::Corrupt(what) => self.corrupt(what),
            Fail::Store(e) => e,
        })
    }

    fn corrupt(&self, what: impl Into<String>) -> StoreError {
        StoreError::Corrupt {
            path: self.path.clone(),
            what: what.into(),
        }
    }
}
