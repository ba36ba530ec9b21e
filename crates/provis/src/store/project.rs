//! Projects: import, the journal of accepted changes, snapshots, history, past revisions
//! and lighting solutions.

use std::io::{Read, Write};
use std::path::PathBuf;

use rusqlite::{params, OptionalExtension, Transaction};
use scene::{Modification, Scene};
use serde::Serialize;

use super::{unix_ms, Fail, Store, StoreError, KEPT_SOLUTIONS, SNAPSHOT_EVERY};
use std::collections::BTreeMap;

use crate::session::{Event, EventBody, Protection, UserId};

/// A project's row id.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct ProjectId(pub i64);

/// A project, as listed.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct ProjectInfo {
    /// Its row id.
    pub id: ProjectId,
    /// Its name (in URLs and on the command line).
    pub name: String,
    /// The scene file it was imported from.
    pub source: Option<PathBuf>,
    /// When it was imported (Unix ms).
    pub created_ms: i64,
    /// The last stored session revision (0: nothing changed since the import).
    pub revision: u64,
    /// Stored scene changes.
    pub changes: u64,
}

/// One stored scene change (the version history).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RevisionInfo {
    /// The session revision of its `applied` event.
    pub revision: u64,
    /// The scene's revision after it.
    pub scene_revision: u64,
    /// When (Unix ms).
    pub at_ms: i64,
    /// Who (their name then).
    pub author: String,
    /// The order's verb.
    pub verb: String,
    /// The objects and materials it names.
    pub targets: Vec<String>,
}

/// A stored chat line.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct StoredChat {
    /// Its session revision.
    pub revision: u64,
    /// When (Unix ms).
    pub at_ms: i64,
    /// Who wrote it (their name then).
    pub author: String,
    /// What they wrote.
    pub text: String,
}

/// A project as [`Store::load`] rebuilds it.
#[derive(Debug)]
pub struct Loaded {
    /// Its row id.
    pub id: ProjectId,
    /// The scene after the last stored change.
    pub scene: Scene,
    /// The last stored session revision: the session continues after it.
    pub revision: u64,
    /// The newest chat lines, oldest first.
    pub chat: Vec<StoredChat>,
    /// The protection profiles, by object name.
    pub profiles: BTreeMap<String, Protection>,
}

/// The names a modification addresses.
fn target(m: &Modification) -> String {
    match m {
        Modification::SetTransform { object, .. }
        | Modification::Remove { object }
        | Modification::SetLight { object, .. }
        | Modification::Reparent { object, .. }
        | Modification::SetJoint { object, .. }
        | Modification::SetComponent { object, .. } => object.clone(),
        Modification::SetMaterial { target, .. } => target.clone(),
        Modification::AddSubtree { subtree, .. } => subtree
            .get(subtree.root)
            .map(|r| {
                r.children
                    .iter()
                    .filter_map(|&c| subtree.get(c).map(|o| o.name.clone()))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .unwrap_or_default(),
    }
}

fn encode_scene(scene: &Scene) -> Result<Vec<u8>, String> {
    let json = serde_json::to_vec(scene).map_err(|e| e.to_string())?;
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    gz.write_all(&json).map_err(|e| e.to_string())?;
    gz.finish().map_err(|e| e.to_string())
}

fn decode_scene(bytes: &[u8]) -> Result<Scene, String> {
    let mut json = Vec::new();
    flate2::read::GzDecoder::new(bytes)
        .read_to_end(&mut json)
        .map_err(|e| e.to_string())?;
    serde_json::from_slice(&json).map_err(|e| e.to_string())
}

impl Store {
    /// Imports a scene as a new project (its revision 0).
    pub fn create_project(&mut self, name: &str, scene: &Scene) -> Result<ProjectId, StoreError> {
        if self.project(name)?.is_some() {
            return Err(StoreError::ProjectExists(name.to_string()));
        }
        let blob = encode_scene(scene).map_err(|e| self.corrupt(e))?;
        let source = scene.source.as_ref().map(|p| p.display().to_string());
        self.write(|tx| {
            tx.execute(
                "INSERT INTO projects (name, source, created_ms) VALUES (?1, ?2, ?3)",
                params![name, source, unix_ms()],
            )?;
            let id = ProjectId(tx.last_insert_rowid());
            tx.execute(
                "INSERT INTO snapshots (project, revision, scene_revision, scene) VALUES (?1, 0, ?2, ?3)",
                params![id.0, scene.revision as i64, blob],
            )?;
            Ok(id)
        })
    }

    /// A project by name.
    pub fn project(&self, name: &str) -> Result<Option<ProjectInfo>, StoreError> {
        Ok(self.projects()?.into_iter().find(|p| p.name == name))
    }

    /// Every project, by name.
    pub fn projects(&self) -> Result<Vec<ProjectInfo>, StoreError> {
        let run = || -> rusqlite::Result<Vec<ProjectInfo>> {
            let mut q = self.conn.prepare(
                "SELECT p.id, p.name, p.source, p.created_ms,
                        MAX(COALESCE((SELECT MAX(revision) FROM changes c WHERE c.project = p.id), 0),
                            COALESCE((SELECT MAX(revision) FROM chat h WHERE h.project = p.id), 0)),
                        (SELECT COUNT(*) FROM changes c WHERE c.project = p.id)
                 FROM projects p ORDER BY p.name",
            )?;
            let rows = q.query_map([], |r| {
                Ok(ProjectInfo {
                    id: ProjectId(r.get(0)?),
                    name: r.get(1)?,
                    source: r.get::<_, Option<String>>(2)?.map(PathBuf::from),
                    created_ms: r.get(3)?,
                    revision: r.get::<_, i64>(4)? as u64,
                    changes: r.get::<_, i64>(5)? as u64,
                })
            })?;
            rows.collect()
        };
        run().map_err(|e| self.sqlite(e))
    }

    fn require(&self, name: &str) -> Result<ProjectInfo, StoreError> {
        self.project(name)?
            .ok_or_else(|| StoreError::UnknownProject(name.to_string()))
    }

    /// Rebuilds a project: its latest snapshot, then the journal after it; with its newest
    /// `chat_lines` chat lines.
    pub fn load(&self, name: &str, chat_lines: usize) -> Result<Loaded, StoreError> {
        let info = self.require(name)?;
        let scene = self.rebuild(&info, u64::MAX)?;
        let chat = self.chat(info.id, chat_lines)?;
        let profiles = self.profiles(info.id)?;
        Ok(Loaded {
            id: info.id,
            scene,
            revision: info.revision,
            chat,
            profiles,
        })
    }

    /// The scene as it was at a session revision of a project (after the last change at or
    /// before it; 0 is the imported scene).
    pub fn scene_at(&self, name: &str, revision: u64) -> Result<Scene, StoreError> {
        let info = self.require(name)?;
        if revision > info.revision {
            return Err(StoreError::UnknownRevision {
                project: name.to_string(),
                revision,
            });
        }
        self.rebuild(&info, revision)
    }

    /// The latest snapshot at or before `revision`, plus the changes after it up to
    /// `revision`, each checked to give the scene revision it gave when it was accepted.
    fn rebuild(&self, info: &ProjectInfo, revision: u64) -> Result<Scene, StoreError> {
        let limit = revision.min(i64::MAX as u64) as i64;
        let snapshot: Option<(i64, Vec<u8>)> = self
            .conn
            .query_row(
                "SELECT revision, scene FROM snapshots WHERE project = ?1 AND revision <= ?2
                 ORDER BY revision DESC LIMIT 1",
                params![info.id.0, limit],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()
            .map_err(|e| self.sqlite(e))?;
        let Some((from, blob)) = snapshot else {
            return Err(self.corrupt(format!("project '{}' has no snapshot", info.name)));
        };
        let mut scene = decode_scene(&blob).map_err(|e| {
            self.corrupt(format!(
                "the snapshot of '{}' at revision {from} does not decode: {e}",
                info.name
            ))
        })?;
        let run = || -> rusqlite::Result<Vec<(i64, i64, String)>> {
            let mut q = self.conn.prepare(
                "SELECT revision, scene_revision, batch FROM changes
                 WHERE project = ?1 AND revision > ?2 AND revision <= ?3 ORDER BY revision",
            )?;
            let rows = q.query_map(params![info.id.0, from, limit], |r| {
                Ok((r.get(0)?, r.get(1)?, r.get(2)?))
            })?;
            rows.collect()
        };
        for (rev, scene_revision, batch) in run().map_err(|e| self.sqlite(e))? {
            let batch: Vec<Modification> = serde_json::from_str(&batch).map_err(|e| {
                self.corrupt(format!(
                    "change {rev} of '{}' does not decode: {e}",
                    info.name
                ))
            })?;
            scene.apply(&batch).map_err(|e| {
                self.corrupt(format!(
                    "change {rev} of '{}' no longer applies: {e}",
                    info.name
                ))
            })?;
            if scene.revision != scene_revision as u64 {
                return Err(self.corrupt(format!(
                    "change {rev} of '{}' gave scene revision {}, {} when it was accepted",
                    info.name, scene.revision, scene_revision
                )));
            }
        }
        Ok(scene)
    }

    /// The protection profiles of a project.
    fn profiles(&self, id: ProjectId) -> Result<BTreeMap<String, Protection>, StoreError> {
        let run = || -> rusqlite::Result<Vec<(String, String)>> {
            let mut q = self
                .conn
                .prepare("SELECT object, profile FROM protections WHERE project = ?1")?;
            let rows = q.query_map(params![id.0], |r| Ok((r.get(0)?, r.get(1)?)))?;
            rows.collect()
        };
        let mut out = BTreeMap::new();
        for (object, json) in run().map_err(|e| self.sqlite(e))? {
            let p = serde_json::from_str(&json).map_err(|e| {
                self.corrupt(format!(
                    "the protection profile of '{object}' does not decode: {e}"
                ))
            })?;
            out.insert(object, p);
        }
        Ok(out)
    }

    /// The newest `n` chat lines of a project, oldest first.
    fn chat(&self, id: ProjectId, n: usize) -> Result<Vec<StoredChat>, StoreError> {
        let run = || -> rusqlite::Result<Vec<StoredChat>> {
            let mut q = self.conn.prepare(
                "SELECT revision, at_ms, author, text FROM chat WHERE project = ?1
                 ORDER BY revision DESC LIMIT ?2",
            )?;
            let rows = q.query_map(params![id.0, n as i64], |r| {
                Ok(StoredChat {
                    revision: r.get::<_, i64>(0)? as u64,
                    at_ms: r.get(1)?,
                    author: r.get(2)?,
                    text: r.get(3)?,
                })
            })?;
            let mut lines: Vec<StoredChat> = rows.collect::<rusqlite::Result<_>>()?;
            lines.reverse();
            Ok(lines)
        };
        run().map_err(|e| self.sqlite(e))
    }

    /// Records, in one transaction, what an accepted order made durable: its scene changes
    /// (`applied` events) and chat lines; the other events (presence, leases, cameras)
    /// are not kept. `author` names a user; `scene` is the scene after the events, written
    /// as a snapshot when [`SNAPSHOT_EVERY`] changes have passed since the last one. When
    /// this returns `Ok`, the events are on disk.
    pub fn record(
        &mut self,
        project: ProjectId,
        events: &[Event],
        author: impl Fn(UserId) -> String,
        scene: &Scene,
    ) -> Result<(), StoreError> {
        if !events.iter().any(durable) {
            return Ok(());
        }
        self.write(|tx| {
            let now = unix_ms();
            let mut changed = false;
            for e in events {
                match &e.body {
                    EventBody::Applied {
                        by,
                        verb,
                        scene_revision,
                        batch,
                        ..
                    } => {
                        let json = serde_json::to_string(batch)
                            .map_err(|x| Fail::Corrupt(format!("cannot encode a batch: {x}")))?;
                        tx.execute(
                            "INSERT INTO changes (project, revision, scene_revision, at_ms, author, verb, batch)
                             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                            params![project.0, e.revision as i64, *scene_revision as i64, now, author(*by), verb, json],
                        )?;
                        changed = true;
                    }
                    EventBody::Protected {
                        object,
                        profile: Some(p),
                    } => {
                        let json = serde_json::to_string(p)
                            .map_err(|x| Fail::Corrupt(format!("cannot encode a profile: {x}")))?;
                        tx.execute(
                            "INSERT OR REPLACE INTO protections (project, object, profile) VALUES (?1, ?2, ?3)",
                            params![project.0, object, json],
                        )?;
                    }
                    EventBody::Protected {
                        object,
                        profile: None,
                    } => {
                        tx.execute(
                            "DELETE FROM protections WHERE project = ?1 AND object = ?2",
                            params![project.0, object],
                        )?;
                    }
                    EventBody::Chat { line } => {
                        tx.execute(
                            "INSERT INTO chat (project, revision, at_ms, author, text) VALUES (?1, ?2, ?3, ?4, ?5)",
                            params![project.0, e.revision as i64, now, line.name, line.text],
                        )?;
                    }
                    _ => {}
                }
            }
            if changed {
                let revision = events.iter().map(|e| e.revision).max().unwrap_or(0);
                snapshot_if_due(tx, project, revision, scene)?;
            }
            Ok(())
        })
    }

    /// The version history of a project: its stored changes, newest first, at most
    /// `limit`, before revision `before` (all when `None`).
    pub fn history(
        &self,
        name: &str,
        limit: usize,
        before: Option<u64>,
    ) -> Result<Vec<RevisionInfo>, StoreError> {
        let info = self.require(name)?;
        let before = before.map_or(i64::MAX, |b| b.min(i64::MAX as u64) as i64);
        let run = || -> rusqlite::Result<Vec<(RevisionInfo, String)>> {
            let mut q = self.conn.prepare(
                "SELECT revision, scene_revision, at_ms, author, verb, batch FROM changes
                 WHERE project = ?1 AND revision < ?2 ORDER BY revision DESC LIMIT ?3",
            )?;
            let rows = q.query_map(params![info.id.0, before, limit as i64], |r| {
                Ok((
                    RevisionInfo {
                        revision: r.get::<_, i64>(0)? as u64,
                        scene_revision: r.get::<_, i64>(1)? as u64,
                        at_ms: r.get(2)?,
                        author: r.get(3)?,
                        verb: r.get(4)?,
                        targets: Vec::new(),
                    },
                    r.get(5)?,
                ))
            })?;
            rows.collect()
        };
        let rows = run().map_err(|e| self.sqlite(e))?;
        Ok(rows
            .into_iter()
            .map(|(mut info, batch)| {
                if let Ok(batch) = serde_json::from_str::<Vec<Modification>>(&batch) {
                    info.targets = batch.iter().map(target).collect();
                }
                info
            })
            .collect())
    }

    /// Keeps the lighting solution of a scene revision (radiosity's solution file, solved
    /// at `settings`, a JSON text), dropping the oldest beyond [`KEPT_SOLUTIONS`].
    pub fn save_solution(
        &mut self,
        project: ProjectId,
        scene_revision: u64,
        settings: &str,
        data: &[u8],
    ) -> Result<(), StoreError> {
        self.write(|tx| {
            tx.execute(
                "INSERT OR REPLACE INTO solutions (project, scene_revision, settings, data)
                 VALUES (?1, ?2, ?3, ?4)",
                params![project.0, scene_revision as i64, settings, data],
            )?;
            tx.execute(
                "DELETE FROM solutions WHERE project = ?1 AND scene_revision NOT IN
                   (SELECT scene_revision FROM solutions WHERE project = ?1
                    ORDER BY scene_revision DESC LIMIT ?2)",
                params![project.0, KEPT_SOLUTIONS as i64],
            )?;
            Ok(())
        })
    }

    /// The stored lighting solution of a scene revision: (settings JSON, solution file).
    pub fn solution(
        &self,
        project: ProjectId,
        scene_revision: u64,
    ) -> Result<Option<(String, Vec<u8>)>, StoreError> {
        self.conn
            .query_row(
                "SELECT settings, data FROM solutions WHERE project = ?1 AND scene_revision = ?2",
                params![project.0, scene_revision as i64],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()
            .map_err(|e| self.sqlite(e))
    }
    /// Keeps the Expert's report (the JSON of an [`expert::Report`]) on a scene revision,
    /// replacing one kept for it before.
    pub fn save_expert_report(
        &mut self,
        project: ProjectId,
        scene_revision: u64,
        report: &str,
    ) -> Result<(), StoreError> {
        self.write(|tx| {
            tx.execute(
                "INSERT OR REPLACE INTO expert_reports (project, scene_revision, report)
                 VALUES (?1, ?2, ?3)",
                params![project.0, scene_revision as i64, report],
            )?;
            Ok(())
        })
    }

    /// The Expert's report kept on a scene revision (`None`: the newest kept), with the
    /// revision: (scene revision, report JSON).
    pub fn expert_report(
        &self,
        project: ProjectId,
        scene_revision: Option<u64>,
    ) -> Result<Option<(u64, String)>, StoreError> {
        let row = |r: &rusqlite::Row<'_>| Ok((r.get::<_, i64>(0)? as u64, r.get(1)?));
        match scene_revision {
            Some(rev) => self.conn.query_row(
                "SELECT scene_revision, report FROM expert_reports
                 WHERE project = ?1 AND scene_revision = ?2",
                params![project.0, rev as i64],
                row,
            ),
            None => self.conn.query_row(
                "SELECT scene_revision, report FROM expert_reports WHERE project = ?1
                 ORDER BY scene_revision DESC LIMIT 1",
                params![project.0],
                row,
            ),
        }
        .optional()
        .map_err(|e| self.sqlite(e))
    }

    /// Keeps a new version of the project's Expert rules (TOML text, as the rules file of
    /// docs/expert.md), or `None` to go back to the server's rules; the version number.
    pub fn set_rules(
        &mut self,
        project: ProjectId,
        at_ms: u64,
        author: &str,
        toml: Option<&str>,
    ) -> Result<u64, StoreError> {
        let mut version = 0;
        self.write(|tx| {
            let last: i64 = tx.query_row(
                "SELECT COALESCE(MAX(version), 0) FROM rules WHERE project = ?1",
                params![project.0],
                |r| r.get(0),
            )?;
            version = last as u64 + 1;
            tx.execute(
                "INSERT INTO rules (project, version, at_ms, author, toml)
                 VALUES (?1, ?2, ?3, ?4, ?5)",
                params![project.0, version as i64, at_ms as i64, author, toml],
            )?;
            Ok(())
        })?;
        Ok(version)
    }

    /// The project's rules in force: the newest version, when it is not a return to the
    /// server's rules.
    pub fn rules(&self, project: ProjectId) -> Result<Option<StoredRules>, StoreError> {
        let newest = self
            .conn
            .query_row(
                "SELECT version, at_ms, author, toml FROM rules WHERE project = ?1
                 ORDER BY version DESC LIMIT 1",
                params![project.0],
                |r| {
                    Ok((
                        r.get::<_, i64>(0)? as u64,
                        r.get::<_, i64>(1)? as u64,
                        r.get::<_, String>(2)?,
                        r.get::<_, Option<String>>(3)?,
                    ))
                },
            )
            .optional()
            .map_err(|e| self.sqlite(e))?;
        Ok(newest.and_then(|(version, at_ms, author, toml)| {
            toml.map(|toml| StoredRules {
                version,
                at_ms,
                author,
                toml,
            })
        }))
    }
}

/// A project's Expert rules as the store keeps them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StoredRules {
    /// Its version (1, 2, … per project).
    pub version: u64,
    /// When it was set, Unix ms.
    pub at_ms: u64,
    /// Who set it.
    pub author: String,
    /// The rules file's text (docs/expert.md).
    pub toml: String,
}

/// Whether the store keeps an event.
fn durable(e: &Event) -> bool {
    matches!(
        e.body,
        EventBody::Applied { .. } | EventBody::Chat { .. } | EventBody::Protected { .. }
    )
}

/// Writes a snapshot of `scene` at `revision` when [`SNAPSHOT_EVERY`] changes have been
/// journaled since the last one.
fn snapshot_if_due(
    tx: &Transaction<'_>,
    project: ProjectId,
    revision: u64,
    scene: &Scene,
) -> Result<(), Fail> {
    let last: i64 = tx.query_row(
        "SELECT MAX(revision) FROM snapshots WHERE project = ?1",
        params![project.0],
        |r| r.get(0),
    )?;
    let since: i64 = tx.query_row(
        "SELECT COUNT(*) FROM changes WHERE project = ?1 AND revision > ?2",
        params![project.0, last],
        |r| r.get(0),
    )?;
    if (since as u64) < SNAPSHOT_EVERY {
        return Ok(());
    }
    let blob = encode_scene(scene).map_err(Fail::Corrupt)?;
    tx.execute(
        "INSERT INTO snapshots (project, revision, scene_revision, scene) VALUES (?1, ?2, ?3, ?4)",
        params![project.0, revision as i64, scene.revision as i64, blob],
    )?;
    Ok(())
}
