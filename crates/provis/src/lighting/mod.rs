//! The lighting entity, the paper's *éclairagiste* (§3.1.1–§3.1.2, fig. 10): an autonomous
//! entity on the viper bus that owns a [`radiosity::Solver`]. Its **shape sensor** takes
//! the whole scene once and then the modification batches the session accepted; its
//! **shape effector** emits texture stimuli — only a logical name and a version travel
//! (§3.1.2) — and a lighting status. The pixels go to a [`TextureStore`] that the HTTP
//! server reads (the paper's textures are fetched by name).
//!
//! Scheduling (R5, fig. 10): the entity runs on its own thread; pending stimuli are always
//! handled before its next idle slice, and one idle slice is one iteration of the engine's
//! solve loop ([`radiosity::Solver::run`], whose stopping rules end each stage), so a
//! change arriving mid-solve is taken at once (changes have priority over refinement, and
//! a burst of moves is coalesced into one update). A change that keeps the scene's
//! polygons — moves, materials, lights — goes to [`radiosity::Solver::update`]: links
//! still valid are kept, the changed sides gather again at once and that first updated
//! solution is published (state `budget`), then iterations carry the indirect light to
//! convergence (`converged`). Adding or removing objects starts a new solve, coarse to
//! fine: a solve at a larger accuracy
//! ([`LightingConfig::preview_accuracy`]) is published first (state `budget`), then the
//! solve at the configured accuracy (`converged`), warm-started from the last solution.
//! When the time budget runs out before a stage ends, the best textures so far are
//! published; refinement then goes on and the converged textures follow.
//!
//! A texture's version bumps only when its atlas changed by more than
//! [`LightingConfig::change_threshold`] (relative to the atlas's brightest texel), so a
//! move that does not change an object's lighting costs its viewers no download.

//!
//! Rooms: [`entity`](LightingEntity) (the solves and publications), [`TextureStore`] (the
//! pixels and the layout), [`LightingStatus`] (the report), and the
//! stimuli of Provis's bus ([`Payloads`]), the point queries of the live solution
//! ([`query`]: lux and cd/m² where a user clicks) and its calculation grids ([`grids`]: the
//! task areas' surfaces as `provis report` measures them). Which patches the users' cameras see is the
//! engine's [`radiosity::view_importance`].

mod entity;
pub mod grids;
pub mod query;
mod status;
mod stimulus;
mod store;

#[cfg(test)]
mod tests;

pub use entity::{
    camera, settle_blocks, LightingConfig, LightingEntity, SolutionArchive, PUBLISH_BLOCK,
    VIEW_HALF_ANGLE_DEG,
};
pub use grids::{GridSurface, Surfaces, SurfacesAnswer, SurfacesError, SurfacesQuery};
pub use query::{IlluminanceAnswer, IlluminanceQuery, PointLighting};
pub use status::{LightingState, LightingStatus};
pub use stimulus::{
    Bus, BusOrder, Effector, Envelope, Payloads, Port, Report, ShapeStimulus, Stimulus,
};
pub use store::{Layout, SideKey, TextureStore, Version, KEPT_VERSIONS};
