//! A durable session's project (`provis serve --data DIR`): the store it is kept in, and the
//! lighting entity's archive of solutions in the same file.

use std::path::Path;

use anyhow::Context;
use scene::Scene;

use crate::lighting::SolutionArchive;
use crate::store::{ProjectId, Store, StoredChat};

/// A project opened from the store, ready to serve.
#[derive(Debug)]
pub struct Project {
    /// The store (the hub's connection).
    pub store: Store,
    /// The project's row.
    pub id: ProjectId,
    /// Its name.
    pub name: String,
    /// The scene after its last stored change.
    pub scene: Scene,
    /// Its last stored revision.
    pub revision: u64,
    /// Its newest chat lines.
    pub chat: Vec<StoredChat>,
    /// Its protection profiles.
    pub profiles: std::collections::BTreeMap<String, crate::session::Protection>,
    /// Whether it was imported by this call (else loaded).
    pub imported: bool,
    /// Its own Expert rules, when it has them.
    pub rules: Option<crate::store::StoredRules>,
}

impl Project {
    /// Opens project `name` of the store in `dir`; when the store has no such project, it
    /// is imported from the scene `import` gives (called only then).
    pub fn open(
        dir: &Path,
        name: &str,
        chat_lines: usize,
        import: impl FnOnce() -> anyhow::Result<Scene>,
    ) -> anyhow::Result<Project> {
        let mut store = Store::open(dir)?;
        let imported = store.project(name)?.is_none();
        if imported {
            let scene = import()?;
            store
                .create_project(name, &scene)
                .with_context(|| format!("cannot import project '{name}'"))?;
        }
        let loaded = store
            .load(name, chat_lines)
            .with_context(|| format!("cannot load project '{name}'"))?;
        let rules = store
            .rules(loaded.id)
            .with_context(|| format!("cannot load the rules of project '{name}'"))?;
        Ok(Project {
            store,
            id: loaded.id,
            name: name.to_string(),
            scene: loaded.scene,
            revision: loaded.revision,
            chat: loaded.chat,
            profiles: loaded.profiles,
            imported,
            rules,
        })
    }
}

/// The lighting entity's [`SolutionArchive`]: a connection of its own to the store's file
/// (SQLite's WAL lets it write beside the hub's).
pub(crate) struct StoreArchive {
    pub store: Store,
    pub project: ProjectId,
}

impl SolutionArchive for StoreArchive {
    fn load(&mut self, scene_revision: u64) -> Option<Vec<u8>> {
        match self.store.solution(self.project, scene_revision) {
            Ok(found) => found.map(|(_, data)| data),
            Err(e) => {
                eprintln!("provis serve: cannot read a kept lighting solution: {e}");
                None
            }
        }
    }

    fn save(&mut self, scene_revision: u64, settings: &radiosity::Settings, data: &[u8]) {
        let settings = serde_json::to_string(settings).unwrap_or_default();
        if let Err(e) = self
            .store
            .save_solution(self.project, scene_revision, &settings, data)
        {
            eprintln!("provis serve: cannot keep the lighting solution: {e}");
        }
    }
}
