//! The library as a server holds it: every valid component of a folder with its model
//! read into a scene fragment, ready to stock each project's session (`add-component`)
//! and to serve its documentation (`/docs/component/ID/…`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use scene::Scene;

use super::{read_dir, Component, Error, Library};
use crate::session::Session;

/// A library folder read for serving: the valid components, each with its model, and the
/// errors of the others (a bad component is left out; it does not stop the server).
#[derive(Clone, Debug, Default)]
pub struct Stock {
    /// The folder it was read from.
    pub dir: PathBuf,
    /// The components and the errors, as `provis library list` shows them.
    pub library: Library,
    /// Each valid component's model (its top-level instance under the fragment's root),
    /// by id.
    models: BTreeMap<String, Scene>,
}

impl Stock {
    /// Reads and validates `dir` and loads the models of its valid components. Fails only
    /// when `dir` cannot be listed; a component whose model no longer loads joins the
    /// errors.
    pub fn load(dir: &Path) -> Result<Stock, Error> {
        let mut library = read_dir(dir)?;
        let mut models = BTreeMap::new();
        let mut valid = Vec::with_capacity(library.components.len());
        for c in std::mem::take(&mut library.components) {
            match scene::load(&c.model) {
                Ok(model) => {
                    models.insert(c.id.clone(), model);
                    valid.push(c);
                }
                Err(e) => library
                    .errors
                    .push(Error::new(&c.model, None, e.to_string())),
            }
        }
        library.components = valid;
        Ok(Stock {
            dir: dir.to_path_buf(),
            library,
            models,
        })
    }

    /// The component of id `id`.
    pub fn get(&self, id: &str) -> Option<&Component> {
        self.library.get(id)
    }

    /// Puts every component in `session`'s library under its id, with the protection
    /// profile an instance gets when it is added.
    pub fn stock(&self, session: &mut Session) {
        for c in &self.library.components {
            if let Some(model) = self.models.get(&c.id) {
                session.add_component(&c.id, model.clone());
                if let Some(p) = &c.protection {
                    session.set_component_profile(&c.id, p.clone());
                }
            }
        }
    }

    /// The folder of component `id` (its documentation, images and PDFs are there).
    pub fn folder(&self, id: &str) -> Option<&Path> {
        self.get(id).and_then(|c| c.model.parent())
    }
}
