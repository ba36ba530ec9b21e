//! The store's tables. `PRAGMA user_version` holds the schema's version; [`migrate`] brings
//! an older file forward one step at a time, each step in one transaction, and refuses a
//! file written by a newer Provis.

use super::{Store, StoreError};

/// Step `k` (0-based) brings a file from version `k` to `k + 1`.
const MIGRATIONS: &[&str] = &[
    // 1: projects, their journal, snapshots, chat and lighting solutions.
    "
    CREATE TABLE projects (
        id          INTEGER PRIMARY KEY,
        name        TEXT NOT NULL UNIQUE,
        -- the scene file it was imported from (textures are read beside it)
        source      TEXT,
        created_ms  INTEGER NOT NULL
    );
    -- The journal: one row per accepted scene change, in order.
    CREATE TABLE changes (
        project         INTEGER NOT NULL REFERENCES projects(id) ON DELETE CASCADE,
        revision        INTEGER NOT NULL,   -- the session revision of its `applied` event
        scene_revision  INTEGER NOT NULL,   -- the scene's revision after it
        at_ms           INTEGER NOT NULL,   -- wall clock, Unix ms
        author          TEXT NOT NULL,      -- the author's name then
        verb            TEXT NOT NULL,      -- the order's verb (move, edit, …)
        batch           TEXT NOT NULL,      -- JSON: the modifications applied
        PRIMARY KEY (project, revision)
    );
    -- Scene snapshots (gzip'd JSON of scene::Scene); revision 0 is the imported file.
    CREATE TABLE snapshots (
        project         INTEGER NOT NULL REFERENCES projects(id) ON DELETE CASCADE,
        revision        INTEGER NOT NULL,
        scene_revision  INTEGER NOT NULL,
        scene           BLOB NOT NULL,
        PRIMARY KEY (project, revision)
    );
    CREATE TABLE chat (
        project   INTEGER NOT NULL REFERENCES projects(id) ON DELETE CASCADE,
        revision  INTEGER NOT NULL,
        at_ms     INTEGER NOT NULL,
        author    TEXT NOT NULL,
        text      TEXT NOT NULL,
        PRIMARY KEY (project, revision)
    );
    -- Lighting solutions (radiosity's solution file) per scene revision.
    CREATE TABLE solutions (
        project         INTEGER NOT NULL REFERENCES projects(id) ON DELETE CASCADE,
        scene_revision  INTEGER NOT NULL,
        settings        TEXT NOT NULL,      -- JSON of radiosity::Settings it was solved at
        data            BLOB NOT NULL,
        PRIMARY KEY (project, scene_revision)
    );
    ",
    // 2: identity: users, their grants per project, tokens (hashes only), invitations.
    "
    CREATE TABLE users (
        id          INTEGER PRIMARY KEY,
        name        TEXT NOT NULL UNIQUE,
        role        TEXT NOT NULL,          -- the role on projects without a grant
        created_ms  INTEGER NOT NULL
    );
    CREATE TABLE grants (
        user     INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
        project  TEXT NOT NULL,             -- a project's name
        role     TEXT NOT NULL,
        PRIMARY KEY (user, project)
    );
    -- Credentials: the SHA-256 of a 256-bit random token, never the token.
    CREATE TABLE tokens (
        hash        TEXT PRIMARY KEY,
        user        INTEGER NOT NULL REFERENCES users(id) ON DELETE CASCADE,
        kind        TEXT NOT NULL,          -- 'api' (provis user add) or 'session' (a browser)
        created_ms  INTEGER NOT NULL,
        expires_ms  INTEGER                 -- NULL: until the user is removed
    );
    CREATE TABLE invitations (
        hash        TEXT PRIMARY KEY,
        role        TEXT NOT NULL,
        project     TEXT,                   -- NULL: every project
        created_ms  INTEGER NOT NULL,
        expires_ms  INTEGER NOT NULL,
        used_ms     INTEGER,
        user        INTEGER REFERENCES users(id) ON DELETE SET NULL
    );
    ",
    // 3: protection profiles per object (R12).
    "
    CREATE TABLE protections (
        project   INTEGER NOT NULL REFERENCES projects(id) ON DELETE CASCADE,
        object    TEXT NOT NULL,
        profile   TEXT NOT NULL,            -- JSON of session::Protection
        PRIMARY KEY (project, object)
    );
    ",
    // 4: the Expert's reports per scene revision.
    "
    CREATE TABLE expert_reports (
        project         INTEGER NOT NULL REFERENCES projects(id) ON DELETE CASCADE,
        scene_revision  INTEGER NOT NULL,
        report          TEXT NOT NULL,      -- JSON of expert_entity::ExpertReport's report
        PRIMARY KEY (project, scene_revision)
    );
    ",
    // 5: the Expert's rules per project, every version kept (the newest is in force).
    "
    CREATE TABLE rules (
        project  INTEGER NOT NULL REFERENCES projects(id) ON DELETE CASCADE,
        version  INTEGER NOT NULL,          -- 1, 2, … per project
        at_ms    INTEGER NOT NULL,
        author   TEXT NOT NULL,
        toml     TEXT,                      -- NULL: back to the server's rules
        PRIMARY KEY (project, version)
    );
    ",
];

/// The schema version this build writes.
pub const VERSION: i64 = MIGRATIONS.len() as i64;

/// Brings the store's file to [`VERSION`].
pub(super) fn migrate(store: &mut Store) -> Result<(), StoreError> {
    let found: i64 = store
        .conn
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .map_err(|e| store.sqlite(e))?;
    if found > VERSION {
        return Err(store.corrupt(format!(
            "the store has schema version {found}, newer than this Provis's {VERSION}: use a newer Provis"
        )));
    }
    for (k, step) in MIGRATIONS.iter().enumerate().skip(found as usize) {
        store.write(|tx| {
            tx.execute_batch(step)?;
            tx.pragma_update(None, "user_version", (k + 1) as i64)?;
            Ok(())
        })?;
    }
    Ok(())
}
