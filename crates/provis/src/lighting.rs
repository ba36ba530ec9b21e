//! The lighting entity, the paper's *éclairagiste* (§3.1.1–§3.1.2, fig. 10): an autonomous
//! entity on the viper bus that owns a [`radiosity::Solver`]. Its **shape sensor** takes
//! the whole scene once and then the modification batches the session accepted; its
//! **shape effector** emits texture stimuli — only a logical name and a version travel
//! (§3.1.2) — and a lighting status. The pixels go to a [`TextureStore`] that the HTTP
//! server reads (the paper's textures are fetched by name).
//!
//! Scheduling (R5, fig. 10): the entity runs on its own thread; pending stimuli are always
//! handled before its next idle slice, and one idle slice is one solver iteration, so a
//! change arriving mid-solve is taken at once (changes have priority over refinement, and
//! a burst of moves is coalesced into one update). A change that keeps the scene's
//! polygons — moves, materials, lights — goes to [`Solver::update`] (issue #4): links
//! still valid are kept, the changed sides gather again at once and that first updated
//! solution is published (state `budget`), then iterations carry the indirect light to
//! convergence (`converged`). Adding or removing objects starts a new solve, coarse to
//! fine: a solve at a larger refinement threshold
//! ([`LightingConfig::preview_epsilon`]) is published first (state `budget`), then the
//! solve at the configured threshold (`converged`), warm-started from the last solution.
//! When the time budget runs out before a stage ends, the best textures so far are
//! published; refinement then goes on and the converged textures follow.
//!
//! A texture's version bumps only when its atlas changed by more than
//! [`LightingConfig::change_threshold`] (relative to the atlas's brightest texel), so a
//! move that does not change an object's lighting costs its viewers no download.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::{Arc, RwLock};
use std::time::{Duration, Instant};

use radiosity::{Atlas, Image, Settings, Solver, TextureSettings};
use scene::Scene;
use serde::{Deserialize, Serialize};
use viper::{Activity, Entity, EntityKind, Payload, Sensors, StimulusKind};

/// The bodies of the stimuli on Provis's bus: the scene as [`ShapeStimulus`], the lighting
/// entity's [`LightingStatus`] as its report. Nothing sends orders on the bus (users' orders
/// reach the session over the WebSocket): [`NoOrder`].
#[derive(Clone, Debug, PartialEq)]
pub enum Payloads {}

impl Payload for Payloads {
    type Shape = ShapeStimulus;
    type Order = NoOrder;
    type Report = LightingStatus;
}

/// A stimulus on Provis's bus.
pub type Stimulus = viper::Stimulus<Payloads>;
/// An envelope on Provis's bus.
pub type Envelope = viper::Envelope<Payloads>;
/// An effector on Provis's bus.
pub type Effector = viper::Effector<Payloads>;
/// Provis's bus.
pub type Bus = viper::Bus<Payloads>;
/// A port onto Provis's bus.
pub type Port = viper::Port<Payloads>;

/// No order travels on Provis's bus (an empty type: no value exists).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum NoOrder {}

/// A shape stimulus (§3.1.2): the whole VRML97 tree once, then reduced modification trees.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "kebab-case")]
pub enum ShapeStimulus {
    /// The whole scene, as VRML97 text in which every object is uniquely named.
    WholeTree {
        /// Scene revision this tree describes.
        revision: u64,
        /// The VRML97 text.
        vrml: String,
    },
    /// A modification tree, as the batch it describes (already validated and applied by
    /// the session: receivers apply it to their copy and reach `revision`).
    Modifications {
        /// Scene revision after the batch.
        revision: u64,
        /// The modifications, in order.
        batch: Vec<scene::Modification>,
    },
}

/// How many versions of each texture the store keeps (older ones are 404).
pub const KEPT_VERSIONS: usize = 4;

/// Where a solve stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LightingState {
    /// A solve of `scene_revision` is under way; the figures are the previous solution's.
    Converging,
    /// The solution of `scene_revision` met the solver's stopping rule.
    Converged,
    /// The time budget ran out first: the textures are the best so far and refinement
    /// goes on.
    Budget,
    /// The iteration limit was reached without meeting the stopping rule.
    NotConverged,
    /// The scene could not be lit (`message` says why); textures unchanged.
    Failed,
}

/// The lighting entity's report, sent to clients as the `lighting` message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightingStatus {
    /// The scene revision the figures (and the latest textures) are of.
    pub scene_revision: u64,
    /// Where the solve stands.
    pub state: LightingState,
    /// Relative L1 change of leaf radiosity in the last iteration, `Σ A|ΔB| / Σ A·B`:
    /// the engine's error estimate for now (`None` before any iteration).
    pub residual: Option<f32>,
    /// Links above the oracle's threshold still waiting to be refined.
    pub pending: usize,
    /// Iterations of this solve.
    pub iterations: usize,
    /// Elements in the hierarchy.
    pub elements: usize,
    /// Links.
    pub links: usize,
    /// Wall time of this solve so far, seconds.
    pub seconds: f64,
    /// Why it failed, or a warning.
    #[serde(default)]
    pub message: Option<String>,
}

/// How the lighting entity solves.
#[derive(Clone, Debug)]
pub struct LightingConfig {
    /// Time after a change by which the best textures so far are published even if the
    /// solve has not converged (issue #4's default, 100 ms).
    pub budget: Duration,
    /// Engine settings.
    pub settings: Settings,
    /// Texture resolution.
    pub textures: TextureSettings,
    /// A new version is published when `max |ΔB| > change_threshold × max B` over the
    /// atlas's texels (or its size changed).
    pub change_threshold: f32,
    /// Coarse-to-fine (anytime): first solve with this larger refinement threshold ε and
    /// publish it (state `budget`), then solve at `settings.accuracy`. A converged coarse
    /// solution is a better first answer than a few iterations of the fine one. `None`
    /// (or a value not above `settings.accuracy`): one solve.
    pub preview_epsilon: Option<f32>,
}

impl Default for LightingConfig {
    fn default() -> Self {
        LightingConfig {
            budget: Duration::from_millis(100),
            // Coarser than the engine's default (ε = 1e-4): the office example then
            // converges in about 0.3 s from scratch on a loaded 2-core machine instead of
            // 30 s (BENCHMARKS.md, session latency).
            settings: Settings {
                accuracy: 3e-3,
                ..Settings::default()
            },
            textures: TextureSettings::default(),
            change_threshold: 5e-3,
            preview_epsilon: Some(1e-2),
        }
    }
}

/// Texture coordinates of every side in an atlas layout ([`radiosity::Tile::uv`]), by
/// keys that stay valid across moves: the shape object's name, then the polygon's index in
/// that shape's mesh and the face (`true`: the back of a two-sided polygon).
pub type Layout = HashMap<String, HashMap<(u32, bool), [[f32; 2]; 4]>>;

/// The textures the lighting entity produced: every kept version of every atlas, the
/// texture coordinates of the latest layout, and the latest status. Shared between the
/// entity (writer) and the HTTP server (readers).
#[derive(Debug, Default)]
pub struct TextureStore {
    inner: RwLock<StoreInner>,
}

#[derive(Debug, Default)]
struct StoreInner {
    textures: HashMap<String, VecDeque<(u64, Arc<Image>)>>,
    layout: Arc<Layout>,
    layout_version: u64,
    status: Option<LightingStatus>,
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
            .find(|(v, _)| *v == version)
            .map(|(_, i)| i.clone())
    }

    /// The latest version of every texture.
    pub fn versions(&self) -> BTreeMap<String, u64> {
        self.read()
            .textures
            .iter()
            .filter_map(|(n, v)| v.back().map(|(v, _)| (n.clone(), *v)))
            .collect()
    }

    /// Texture coordinates of every side in the latest layout, and the layout's version
    /// (bumped whenever a publication changed any coordinate).
    pub fn layout(&self) -> (Arc<Layout>, u64) {
        let inner = self.read();
        (inner.layout.clone(), inner.layout_version)
    }

    /// The latest status.
    pub fn status(&self) -> Option<LightingStatus> {
        self.read().status.clone()
    }

    fn insert(&self, name: &str, version: u64, image: Arc<Image>) {
        let mut inner = self.write();
        let versions = inner.textures.entry(name.to_string()).or_default();
        versions.push_back((version, image));
        while versions.len() > KEPT_VERSIONS {
            versions.pop_front();
        }
    }

    fn set_layout(&self, layout: Layout) {
        let mut inner = self.write();
        if *inner.layout != layout {
            inner.layout = Arc::new(layout);
            inner.layout_version += 1;
        }
    }

    fn set_status(&self, status: LightingStatus) {
        self.write().status = Some(status);
    }
}

/// A solve in progress.
struct Job {
    solver: Solver,
    revision: u64,
    started: Instant,
    iterations: usize,
    published: bool,
    /// The coarse stage of a coarse-to-fine solve.
    preview: bool,
}

/// The lighting entity (module docs).
pub struct LightingEntity {
    scene: Scene,
    config: LightingConfig,
    store: Arc<TextureStore>,
    dirty: bool,
    job: Option<Job>,
    /// The last solver (finished or interrupted): the warm start of the next solve.
    previous: Option<Solver>,
    last: BTreeMap<String, (u64, Arc<Image>)>,
    status: Option<LightingStatus>,
    /// The users' camera poses (presence stimuli), for the view importance.
    views: BTreeMap<String, viper::Pose>,
    /// Per input patch, 1 when some camera sees it, else 0 (recomputed on a camera move
    /// or a scene change).
    importance: Vec<f32>,
}

/// Half-angle of the view cone of a user's camera for the view importance (a generous
/// horizontal field of view).
pub const VIEW_HALF_ANGLE_DEG: f32 = 60.0;

/// The view importance of every world polygon of `scene` (input patch order): 1 when
/// its centroid lies within [`VIEW_HALF_ANGLE_DEG`] of some camera's view direction
/// (cameras look along their local −Z, as in VRML97 and three.js) and it faces that
/// camera (either face of a two-sided polygon), else 0. Occlusion is not considered: a
/// conservative over-estimate of what is seen.
pub fn view_importance(scene: &Scene, views: &BTreeMap<String, viper::Pose>) -> Vec<f32> {
    let cos = VIEW_HALF_ANGLE_DEG.to_radians().cos();
    let cams: Vec<(glam::Vec3, glam::Vec3)> = views
        .values()
        .map(|p| {
            let q = glam::Quat::from_array(p.orientation).normalize();
            (glam::Vec3::from(p.position), q * glam::Vec3::NEG_Z)
        })
        .filter(|(pos, dir)| pos.is_finite() && dir.is_finite())
        .collect();
    scene
        .world_polygons()
        .iter()
        .map(|p| {
            let n = p.len as usize;
            let c = p.vertices[..n].iter().copied().sum::<glam::Vec3>() / n.max(1) as f32;
            let seen = cams.iter().any(|(pos, dir)| {
                let v = c - *pos;
                let d = v.length();
                let facing = p.normal.dot(-v);
                d > 0.0 && v.dot(*dir) >= cos * d && (facing > 0.0 || p.two_sided)
            });
            if seen {
                1.0
            } else {
                0.0
            }
        })
        .collect()
}

impl LightingEntity {
    /// The entity, starting from `scene` (its initial solution is computed on start,
    /// R7), publishing into `store`.
    pub fn new(scene: Scene, config: LightingConfig, store: Arc<TextureStore>) -> Self {
        LightingEntity {
            scene,
            config,
            store,
            dirty: true,
            job: None,
            previous: None,
            last: BTreeMap::new(),
            status: None,
            views: BTreeMap::new(),
            importance: Vec::new(),
        }
    }

    /// Recomputes the view importance and gives it to the current solver.
    fn refresh_importance(&mut self) {
        self.importance = if self.views.is_empty() {
            Vec::new()
        } else {
            view_importance(&self.scene, &self.views)
        };
        if let Some(job) = self.job.as_mut() {
            job.solver.set_view_importance(&self.importance);
        }
    }

    fn emit_status(&mut self, status: LightingStatus, effector: &mut Effector) {
        self.store.set_status(status.clone());
        self.status = Some(status.clone());
        effector.emit(Stimulus::Report(status));
    }

    fn fail(&mut self, message: String, effector: &mut Effector) {
        let status = self.status_now(LightingState::Failed, Some(message));
        self.emit_status(status, effector);
    }

    /// The last status (its figures kept; zero before the first one) moved to the current
    /// scene revision with a new state and message.
    fn status_now(&self, state: LightingState, message: Option<String>) -> LightingStatus {
        let mut status = self.status.clone().unwrap_or(LightingStatus {
            scene_revision: self.scene.revision,
            state,
            residual: None,
            pending: 0,
            iterations: 0,
            elements: 0,
            links: 0,
            seconds: 0.0,
            message: None,
        });
        status.scene_revision = self.scene.revision;
        status.state = state;
        status.message = message;
        status
    }

    /// Starts solving the current scene: incrementally when a solver at the configured
    /// settings exists and the change kept the polygons (moves, materials, lights:
    /// [`Solver::update`], whose local gather is published at once as the first updated
    /// solution), else from scratch, warm-started from the last solution.
    fn start(&mut self, effector: &mut Effector) {
        self.dirty = false;
        let input = radiosity::from_scene(&self.scene);
        let (fine, warm) = match self.job.take() {
            Some(job) if !job.preview => (Some(job.solver), None),
            Some(job) => (self.previous.take(), Some(job.solver)),
            None => (self.previous.take(), None),
        };
        let mut warm = warm;
        let fine = match fine {
            Some(s) if *s.settings() == self.config.settings => Some(s),
            other => {
                warm = warm.or(other);
                None
            }
        };
        if let Some(mut solver) = fine {
            let started = Instant::now();
            match solver.update(&input) {
                Ok(_) => {
                    if !self.views.is_empty() {
                        solver.set_view_importance(&view_importance(&self.scene, &self.views));
                    }
                    let report = solver.reports().last().copied().unwrap_or_default();
                    let stats = solver.stats();
                    self.job = Some(Job {
                        solver,
                        revision: self.scene.revision,
                        started,
                        iterations: 0,
                        published: true,
                        preview: false,
                    });
                    self.publish(effector);
                    let status = LightingStatus {
                        scene_revision: self.scene.revision,
                        state: LightingState::Budget,
                        residual: Some(report.residual),
                        pending: 0,
                        iterations: 0,
                        elements: stats.elements,
                        links: stats.links,
                        seconds: started.elapsed().as_secs_f64(),
                        message: None,
                    };
                    self.emit_status(status, effector);
                    return;
                }
                // Refused as an update (objects added or removed without clustering):
                // solve anew, from this solution.
                Err(radiosity::Error::Structural { .. }) => warm = Some(solver),
                Err(e) => {
                    self.fail(format!("the scene cannot be lit: {e}"), effector);
                    return;
                }
            }
        }
        if warm.is_some() {
            self.previous = warm;
        }
        let preview = self
            .config
            .preview_epsilon
            .filter(|e| *e > self.config.settings.accuracy);
        let mut settings = self.config.settings;
        if let Some(e) = preview {
            settings.accuracy = e;
        }
        let started = Instant::now();
        match Solver::new(&input, settings) {
            Ok(mut solver) => {
                // The previous solution is the initial guess (issue #4's warm start): the
                // first delivery after a move keeps the indirect light.
                if let Some(prev) = &self.previous {
                    solver.warm_start(prev);
                }
                if !self.views.is_empty() {
                    solver.set_view_importance(&view_importance(&self.scene, &self.views));
                }
                let status = self.status_now(LightingState::Converging, None);
                self.emit_status(status, effector);
                self.job = Some(Job {
                    solver,
                    revision: self.scene.revision,
                    started,
                    iterations: 0,
                    published: false,
                    preview: preview.is_some(),
                });
            }
            Err(e) => self.fail(format!("the scene cannot be lit: {e}"), effector),
        }
    }

    /// After the coarse stage: the fine solve of the same scene, timed from the change.
    fn refine(&mut self, started: Instant, iterations: usize) -> Result<(), radiosity::Error> {
        let input = radiosity::from_scene(&self.scene);
        let mut solver = Solver::new(&input, self.config.settings)?;
        if let Some(coarse) = &self.job {
            solver.warm_start(&coarse.solver);
        }
        if !self.views.is_empty() {
            solver.set_view_importance(&view_importance(&self.scene, &self.views));
        }
        self.job = Some(Job {
            solver,
            revision: self.scene.revision,
            started,
            iterations,
            published: true,
            preview: false,
        });
        Ok(())
    }

    /// One solver iteration; publishes at the budget and at the end.
    fn step(&mut self, effector: &mut Effector) -> Activity {
        let Some(job) = self.job.as_mut() else {
            return Activity::Wait;
        };
        let t = Instant::now();
        let report = job.solver.iterate();
        let took = t.elapsed();
        job.iterations += 1;
        let settings = job.solver.settings();
        // The solver's own stopping rule (`Solver::solve`).
        // A scene that emits nothing is solved by its first iteration (no energy moves).
        let dark = report.energy.emitted == [0.0; 3];
        let converged = dark || report.meets_stopping_rule(settings.tolerance);
        let at_limit = job.iterations >= settings.max_iterations;
        // Publish now if the next iteration (assumed as long as this one) would end past
        // the budget: the textures then land within it, not one iteration after it.
        let over_budget = job.started.elapsed() + took >= self.config.budget;
        let (preview, started, iterations) = (job.preview, job.started, job.iterations);
        let state = if preview {
            LightingState::Budget
        } else if converged {
            LightingState::Converged
        } else if at_limit {
            LightingState::NotConverged
        } else {
            LightingState::Budget
        };
        let finished = converged || at_limit;
        if finished || (over_budget && !job.published) {
            job.published = true;
            let status = LightingStatus {
                scene_revision: job.revision,
                state,
                residual: Some(report.residual),
                pending: report.pending,
                iterations: job.iterations,
                elements: report.elements,
                links: report.links,
                seconds: job.started.elapsed().as_secs_f64(),
                message: None,
            };
            self.publish(effector);
            self.emit_status(status, effector);
        }
        if finished && preview {
            if let Err(e) = self.refine(started, iterations) {
                self.job = None;
                self.fail(format!("the scene cannot be lit: {e}"), effector);
                return Activity::Wait;
            }
            Activity::Busy
        } else if finished {
            self.previous = self.job.take().map(|j| j.solver);
            Activity::Wait
        } else {
            Activity::Busy
        }
    }

    /// Computes the atlases, stores the changed ones under new versions and emits their
    /// names and versions.
    fn publish(&mut self, effector: &mut Effector) {
        let Some(job) = self.job.as_ref() else {
            return;
        };
        let atlases = job.solver.atlases(&self.config.textures);
        let polygons = self.scene.world_polygons();
        let mut layout = Layout::new();
        for atlas in atlases {
            let Some(object) = self.scene.get(scene::ObjectId(atlas.object)) else {
                continue;
            };
            let name = object.name.clone();
            let sides: &mut HashMap<(u32, bool), [[f32; 2]; 4]> =
                layout.entry(name.clone()).or_default();
            for tile in &atlas.tiles {
                if let Some(p) = polygons.get(tile.patch as usize) {
                    sides.insert((p.index, tile.back), tile.uv);
                }
            }
            let Atlas { image, .. } = atlas;
            let changed = match self.last.get(&name) {
                None => true,
                Some((_, old)) => changed(old, &image, self.config.change_threshold),
            };
            if changed {
                let version = self.last.get(&name).map_or(1, |(v, _)| v + 1);
                let image = Arc::new(image);
                self.store.insert(&name, version, image.clone());
                self.last.insert(name.clone(), (version, image));
                effector.emit(Stimulus::Texture { name, version });
            }
        }
        self.store.set_layout(layout);
    }
}

/// `max |a − b| > threshold × max(a, b)` over texels and channels, or different sizes.
fn changed(a: &Image, b: &Image, threshold: f32) -> bool {
    if a.width != b.width || a.height != b.height {
        return true;
    }
    let mut delta = 0.0f32;
    let mut peak = 0.0f32;
    for (x, y) in a.texels.iter().zip(&b.texels) {
        for c in 0..3 {
            delta = delta.max((x[c] - y[c]).abs());
            peak = peak.max(x[c].abs()).max(y[c].abs());
        }
    }
    delta > threshold * peak
}

impl Entity<Payloads> for LightingEntity {
    fn name(&self) -> &str {
        "eclairagiste"
    }

    fn kind(&self) -> EntityKind {
        EntityKind::AutonomousObject
    }

    fn sensors(&self) -> Sensors {
        Sensors::of(&[StimulusKind::Shape, StimulusKind::Presence])
    }

    fn on_stimulus(&mut self, envelope: &Envelope, effector: &mut Effector) {
        if let Stimulus::Presence(p) = &envelope.stimulus {
            if p.present {
                self.views.insert(p.user.clone(), p.pose);
            } else {
                self.views.remove(&p.user);
            }
            self.refresh_importance();
            return;
        }
        let Stimulus::Shape(shape) = &envelope.stimulus else {
            return;
        };
        match shape {
            ShapeStimulus::WholeTree { revision, vrml } => {
                let mut options = scene::vrml::VrmlOptions::default();
                options.load.sandboxed = true;
                let loaded = vrml97::load_str("session.wrl", vrml, &options.load)
                    .map_err(|e| e.to_string())
                    .and_then(|world| {
                        scene::vrml::from_world(&world, None, &options).map_err(|e| e.to_string())
                    });
                match loaded {
                    Ok(mut scene) => {
                        scene.revision = *revision;
                        self.scene = scene;
                        self.dirty = true;
                    }
                    Err(e) => self.fail(format!("cannot read the scene: {e}"), effector),
                }
            }
            ShapeStimulus::Modifications { revision, batch } => {
                if *revision <= self.scene.revision {
                    return; // Already seen (a whole tree sent after it).
                }
                match self.scene.apply(batch) {
                    Ok(_) => {
                        self.scene.revision = *revision;
                        self.dirty = true;
                    }
                    Err(e) => self.fail(format!("cannot apply a change: {e}"), effector),
                }
            }
        }
    }

    fn on_idle(&mut self, effector: &mut Effector) -> Activity {
        if self.dirty {
            self.start(effector);
            return Activity::Busy;
        }
        self.step(effector)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn office() -> Scene {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/office.wrl");
        scene::load(&path).expect("the office example loads")
    }

    fn coarse() -> LightingConfig {
        let mut c = LightingConfig::default();
        c.settings.accuracy = 1e-2;
        c
    }

    /// An in-process bus with a probe that senses textures and reports.
    fn probed_bus() -> (Bus, Port) {
        let bus = Bus::in_process();
        let port = bus
            .port(
                "probe",
                EntityKind::InvisibleService,
                Sensors::of(&[StimulusKind::Texture, StimulusKind::Report]),
            )
            .unwrap();
        (bus, port)
    }

    /// Steps the bus until the entity reports a final state for `revision`; returns the
    /// texture stimuli and statuses seen on the way.
    fn run(bus: &mut Bus, port: &Port, revision: u64) -> (Vec<(String, u64)>, Vec<LightingStatus>) {
        let (mut textures, mut statuses) = (Vec::new(), Vec::new());
        for _ in 0..10_000 {
            bus.step();
            while let Some(e) = port.try_recv() {
                match &e.stimulus {
                    Stimulus::Texture { name, version } => textures.push((name.clone(), *version)),
                    Stimulus::Report(s) => {
                        let s = s.clone();
                        let done = s.scene_revision == revision
                            && !matches!(
                                s.state,
                                LightingState::Converging | LightingState::Budget
                            );
                        statuses.push(s);
                        if done {
                            return (textures, statuses);
                        }
                    }
                    _ => {}
                }
            }
        }
        panic!("no final status for revision {revision}: {statuses:?}");
    }

    #[test]
    fn solves_on_start_then_re_solves_a_move_and_bumps_only_changed_atlases() {
        let scene = office();
        let store = Arc::new(TextureStore::new());
        let (mut bus, port) = probed_bus();
        let lamp = scene.find("DeskLamp").unwrap();
        let mut transform = scene.get(lamp).unwrap().transform;
        let mut moved = scene.clone();
        bus.add(LightingEntity::new(scene, coarse(), store.clone()))
            .unwrap();

        let (first, statuses) = run(&mut bus, &port, 0);
        let last = statuses.last().unwrap();
        assert_eq!(last.state, LightingState::Converged, "{statuses:?}");
        assert_eq!(statuses[0].state, LightingState::Converging);
        let objects = moved
            .world_polygons()
            .iter()
            .map(|p| p.object)
            .collect::<std::collections::BTreeSet<_>>();
        let named: std::collections::BTreeSet<_> = first.iter().map(|(n, _)| n.clone()).collect();
        assert_eq!(
            named.len(),
            objects.len(),
            "one texture per object with polygons"
        );
        assert_eq!(store.versions().len(), objects.len());
        let (layout, _) = store.layout();
        let sides: usize = moved
            .world_polygons()
            .iter()
            .map(|p| 1 + p.two_sided as usize)
            .sum();
        let laid: usize = layout.values().map(HashMap::len).sum();
        assert_eq!(laid, sides, "every side has texture coordinates");

        // Move the lamp as the session would: the batch and the revision it leads to.
        transform.translation.x -= 0.6;
        let batch = vec![scene::Modification::SetTransform {
            object: "DeskLamp".into(),
            transform,
        }];
        moved.apply(&batch).unwrap();
        port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
            revision: moved.revision,
            batch,
        }))
        .unwrap();
        let before = store.versions();
        let (bumped, statuses) = run(&mut bus, &port, moved.revision);
        assert_eq!(statuses.last().unwrap().state, LightingState::Converged);
        // Incremental (issue #4): the first status of the move is the update's own first
        // solution, published before any iteration.
        let first_of_move = statuses
            .iter()
            .find(|s| s.scene_revision == moved.revision)
            .unwrap();
        assert_eq!(
            (first_of_move.state, first_of_move.iterations),
            (LightingState::Budget, 0),
            "{statuses:?}"
        );
        let after = store.versions();
        let desk = "Desk1/Top/Shape1";
        assert!(
            after[desk] > before[desk],
            "the desk under the lamp changed"
        );
        assert!(bumped.iter().all(|(n, v)| after[n] >= *v && *v > before[n]));
        let unchanged = after.iter().filter(|(n, v)| before[*n] == **v).count();
        eprintln!(
            "{} of {} textures unchanged after the lamp move",
            unchanged,
            after.len()
        );
        assert!(unchanged > 0, "far objects keep their version");
        // Versions name what the store holds.
        for (name, version) in &after {
            let image = store
                .get(name, *version)
                .expect("the announced version is kept");
            assert!(image
                .texels
                .iter()
                .all(|t| t.iter().all(|x| x.is_finite() && *x >= 0.0)));
        }
        assert!(store.get(desk, 999).is_none());

        // A batch that does not apply: a failed status, nothing else changes.
        let bad = vec![scene::Modification::Remove {
            object: "NoSuchObject".into(),
        }];
        port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
            revision: moved.revision + 1,
            batch: bad,
        }))
        .unwrap();
        let (none, statuses) = run(&mut bus, &port, moved.revision);
        assert!(none.is_empty());
        let s = statuses.last().unwrap();
        assert_eq!(s.state, LightingState::Failed);
        assert!(
            s.message.as_deref().unwrap_or("").contains("cannot apply"),
            "{s:?}"
        );
        assert_eq!(store.versions(), after);
    }

    /// Objects removed and added are updates of the entity's solver (issue #4): the
    /// first status of each change is the update's own first solution, before any
    /// iteration, as for a move; the removed object's shapes leave the texture layout
    /// and the added one's join it.
    #[test]
    fn removals_and_additions_are_updates() {
        let scene = office();
        let store = Arc::new(TextureStore::new());
        let (mut bus, port) = probed_bus();
        let mut next = scene.clone();
        bus.add(LightingEntity::new(scene, coarse(), store.clone()))
            .unwrap();
        run(&mut bus, &port, 0);
        let laid = |store: &TextureStore, prefix: &str| {
            store
                .layout()
                .0
                .keys()
                .filter(|k| k.starts_with(prefix))
                .count()
        };
        assert!(laid(&store, "Cabinet") > 0);
        let crate_tree = "#VRML V2.0 utf8\nDEF Crate Transform { translation 2.0 0.25 2.0 \
            children [ Shape { appearance Appearance { material Material { diffuseColor \
            0.5 0.5 0.5 } } geometry Box { size 0.5 0.5 0.5 } } ] }\n";
        for (what, batch) in [
            (
                "removed",
                vec![scene::Modification::Remove {
                    object: "Cabinet".into(),
                }],
            ),
            (
                "added",
                scene::modification_tree::parse(
                    &next,
                    std::path::Path::new("crate.wrl"),
                    crate_tree,
                )
                .unwrap(),
            ),
        ] {
            next.apply(&batch).unwrap();
            port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
                revision: next.revision,
                batch,
            }))
            .unwrap();
            let (_, statuses) = run(&mut bus, &port, next.revision);
            assert_eq!(
                statuses.last().unwrap().state,
                LightingState::Converged,
                "{what}"
            );
            let first = statuses
                .iter()
                .find(|s| s.scene_revision == next.revision)
                .unwrap();
            assert_eq!(
                (first.state, first.iterations),
                (LightingState::Budget, 0),
                "{what}: {statuses:?}"
            );
        }
        assert_eq!(laid(&store, "Cabinet"), 0);
        assert!(laid(&store, "Crate") > 0);
    }

    #[test]
    fn view_importance_marks_what_a_camera_sees() {
        let scene = office();
        let polygons = scene.world_polygons();
        let none = view_importance(&scene, &BTreeMap::new());
        assert!(none.iter().all(|&w| w == 0.0));
        // Standing in the room at eye height, looking down −Z, then turned around.
        let mut views = BTreeMap::new();
        let pose = |yaw: f32| viper::Pose {
            position: [3.0, 1.6, 2.5],
            orientation: glam::Quat::from_rotation_y(yaw).to_array(),
        };
        views.insert("user#1".to_string(), pose(0.0));
        let ahead = view_importance(&scene, &views);
        views.insert("user#1".to_string(), pose(std::f32::consts::PI));
        let behind = view_importance(&scene, &views);
        assert_eq!(ahead.len(), polygons.len());
        let count = |w: &[f32]| w.iter().filter(|&&x| x == 1.0).count();
        assert!(
            count(&ahead) > 0 && count(&ahead) < polygons.len(),
            "{}",
            count(&ahead)
        );
        assert!(count(&behind) > 0 && count(&behind) < polygons.len());
        // What is seen ahead faces the camera and lies in front of it.
        for (p, w) in polygons.iter().zip(&ahead) {
            let c = p.vertices[..p.len as usize]
                .iter()
                .copied()
                .sum::<glam::Vec3>()
                / p.len as f32;
            if *w == 1.0 {
                assert!(c.z < 2.5, "in front (−Z): {c}");
            }
        }
        // Two opposite views (cones of ±60°) share no surface: the orientation counts.
        let both = ahead
            .iter()
            .zip(&behind)
            .filter(|(a, b)| **a == 1.0 && **b == 1.0)
            .count();
        assert_eq!(both, 0);
    }

    #[test]
    fn coarse_to_fine_publishes_a_coarse_solution_first() {
        let mut config = coarse();
        config.preview_epsilon = Some(5e-2);
        config.budget = Duration::from_secs(3600); // only the stages publish
        let store = Arc::new(TextureStore::new());
        let (mut bus, port) = probed_bus();
        bus.add(LightingEntity::new(office(), config, store.clone()))
            .unwrap();
        let (textures, statuses) = run(&mut bus, &port, 0);
        let states: Vec<LightingState> = statuses.iter().map(|s| s.state).collect();
        assert_eq!(
            states,
            [
                LightingState::Converging,
                LightingState::Budget,
                LightingState::Converged
            ]
        );
        let (coarse, fine) = (&statuses[1], &statuses[2]);
        assert!(fine.elements > coarse.elements, "{coarse:?} {fine:?}");
        assert!(fine.iterations > coarse.iterations, "iterations add up");
        assert!(fine.seconds >= coarse.seconds, "timed from the change");
        // Every object got a version from the coarse stage; most change again.
        assert!(textures.iter().any(|(_, v)| *v == 2));
        assert!(textures.iter().all(|(_, v)| *v <= 2));
    }

    #[test]
    fn change_threshold_is_relative_to_the_brightest_texel() {
        let a = Image {
            width: 2,
            height: 1,
            texels: vec![[100.0; 3], [1.0; 3]],
        };
        let mut b = a.clone();
        b.texels[1][0] = 1.1; // 0.1 lm/m² on a 100 lm/m² atlas: 0.1 %
        assert!(!changed(&a, &b, 2e-3));
        b.texels[1][0] = 1.5; // 0.5 %
        assert!(changed(&a, &b, 2e-3));
        let c = Image {
            width: 1,
            height: 2,
            texels: a.texels.clone(),
        };
        assert!(changed(&a, &c, 2e-3), "a new size is a change");
        assert!(!changed(&a, &a, 0.0));
    }
}
