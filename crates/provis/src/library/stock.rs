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

    /// [`Stock::load`] of `dir`, then the components of each folder of `more` that exists
    /// (a user's own, beside the bundled ones); a component whose id an earlier folder has
    /// joins the errors.
    pub fn load_all(dir: &Path, more: &[PathBuf]) -> Result<Stock, Error> {
        let mut stock = Stock::load(dir)?;
        for extra in more.iter().filter(|d| d.is_dir()) {
            let other = Stock::load(extra)?;
            stock.library.errors.extend(other.library.errors);
            for c in other.library.components {
                let model = other.models.get(&c.id).cloned();
                if let Err(e) = stock.insert(c, model) {
                    stock.library.errors.push(e);
                }
            }
        }
        Ok(stock)
    }

    /// Adds a validated component with its model; refused when the id is taken.
    fn insert(&mut self, c: Component, model: Option<Scene>) -> Result<(), Error> {
        if self.get(&c.id).is_some() {
            return Err(Error::new(
                c.model.parent().unwrap_or(&c.model),
                None,
                format!("a component '{}' is in the library already", c.id),
            ));
        }
        let Some(model) = model else {
            return Err(Error::new(&c.model, None, "the model is not loaded"));
        };
        self.models.insert(c.id.clone(), model);
        let at = self
            .library
            .components
            .partition_point(|other| other.id < c.id);
        self.library.components.insert(at, c);
        Ok(())
    }

    /// Reads the component in `folder` (validated as every library's are) and adds it;
    /// the component on success. Nothing changes on an error.
    pub fn add_folder(&mut self, folder: &Path) -> Result<&Component, Error> {
        let c = super::read_component(folder)?;
        let model = scene::load(&c.model).map_err(|e| Error::new(&c.model, None, e.to_string()))?;
        let id = c.id.clone();
        self.insert(c, Some(model))?;
        Ok(self.get(&id).expect("just added"))
    }

    /// Puts component `id` (its model, its anchors for `attach`, its profile) in
    /// `session`'s library.
    pub fn stock_one(&self, id: &str, session: &mut Session) {
        if let (Some(c), Some(model)) = (self.get(id), self.models.get(id)) {
            session.add_component(&c.id, model.clone());
            session.add_anchors(&c.id, c.anchors.clone());
            if let Some(p) = &c.protection {
                session.set_component_profile(&c.id, p.clone());
            }
        }
    }

    /// The model of component `id` (its instance under the fragment's root).
    pub fn model(&self, id: &str) -> Option<&Scene> {
        self.models.get(id)
    }

    /// The component of id `id`.
    pub fn get(&self, id: &str) -> Option<&Component> {
        self.library.get(id)
    }

    /// Puts every component in `session`'s library under its id, with the protection
    /// profile an instance gets when it is added.
    pub fn stock(&self, session: &mut Session) {
        for c in &self.library.components {
            self.stock_one(&c.id, session);
        }
    }

    /// The folder of component `id` (its documentation, images and PDFs are there).
    pub fn folder(&self, id: &str) -> Option<&Path> {
        self.get(id).and_then(|c| c.model.parent())
    }
}
