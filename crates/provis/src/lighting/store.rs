//! The texture store: every kept version of every atlas the lighting entity produced and
//! the texture coordinates of the latest layout. The entity writes it — it is also the
//! entity's memory of the latest version and image of each texture — and the HTTP server
//! reads it (the paper's textures are fetched by name and version).

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, RwLock};

use radiosity::Image;

/// How many versions of each texture the store keeps (older ones are 404).
pub const KEPT_VERSIONS: usize = 4;

/// One side of a shape's polygon, by keys that stay valid across moves: the polygon's
/// index in the shape's mesh and the face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SideKey {
    /// Index of the polygon in its shape's mesh (`scene::WorldPolygon::index`).
    pub polygon: u32,
    /// The back of a two-sided polygon.
    pub back: bool,
}

/// Texture coordinates of every side in an atlas layout ([`radiosity::Tile::uv`]), by
/// the shape object's name, then the side.
pub type Layout = HashMap<String, HashMap<SideKey, [[f32; 2]; 4]>>;

/// One kept version of a texture.
#[derive(Clone, Debug)]
pub struct Version {
    /// The version number (from 1, strictly increasing per name).
    pub version: u64,
    /// The atlas.
    pub image: Arc<Image>,
}

/// The textures the lighting entity produced: every kept version of every atlas and the
/// texture coordinates of the latest layout. Shared between the entity (writer) and the
/// HTTP server (readers).
#[derive(Debug, Default)]
pub struct TextureStore {
    inner: RwLock<StoreInner>,
}

#[derive(Debug, Default)]
struct StoreInner {
    /// Per texture name, its kept versions, oldest first.
    textures: HashMap<String, VecDeque<Version>>,
    layout: Arc<Layout>,
}

impl TextureStore {
    /// An empty store.
    pub fn new() -> TextureStore {
        TextureStore::default()
    }

    fn read(&self) -> std::sync::RwLockReadGuard<'_, StoreInner> {
        self.inner.read().unwrap_or_else(|e| e.into_inner())
    }

    fn write(&self) -> std::sync::RwLockWriteGuard<'_, StoreInner> {
        self.inner.write().unwrap_or_else(|e| e.into_inner())
    }

    /// The image of texture `name` at `version`, if kept.
    pub fn get(&self, name: &str, version: u64) -> Option<Arc<Image>> {
        let inner = self.read();
        let versions = inner.textures.get(name)?;
        versions
            .iter()
            .find(|v| v.version == version)
            .map(|v| v.image.clone())
    }

    /// The latest version of texture `name`.
    pub fn latest(&self, name: &str) -> Option<Version> {
        self.read().textures.get(name)?.back().cloned()
    }

    /// Texture coordinates of every side in the latest layout.
    pub fn layout(&self) -> Arc<Layout> {
        self.read().layout.clone()
    }

    /// Keeps a new version of texture `name` (the oldest beyond [`KEPT_VERSIONS`] go).
    pub(super) fn insert(&self, name: &str, version: Version) {
        let mut inner = self.write();
        let versions = inner.textures.entry(name.to_string()).or_default();
        versions.push_back(version);
        while versions.len() > KEPT_VERSIONS {
            versions.pop_front();
        }
    }

    pub(super) fn set_layout(&self, layout: Layout) {
        let mut inner = self.write();
        if *inner.layout != layout {
            inner.layout = Arc::new(layout);
        }
    }
}
