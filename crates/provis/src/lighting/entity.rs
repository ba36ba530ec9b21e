//! The lighting entity itself: its solves, its publications, its sensors (module docs of
//! [`crate::lighting`]).

use std::collections::{BTreeMap, HashMap};
use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::{Duration, Instant};

use radiosity::{Atlas, Camera, Image, Settings, Solver, Stop, TextureSettings, Until};
use scene::Scene;
use viper::{Activity, Entity, EntityKind, Sensors, StimulusKind};

use super::grids::{self, SurfacesAnswer, SurfacesError, SurfacesQuery};
use super::query::{self, IlluminanceAnswer, IlluminanceQuery, PointLighting};
use super::status::{LightingState, LightingStatus};
use super::stimulus::{BusOrder, Effector, Envelope, Payloads, Report, ShapeStimulus, Stimulus};
use super::store::{Layout, SideKey, TextureStore, Version};

/// Half-angle of the view cone of a user's camera for the view importance (a generous
/// horizontal field of view).
pub const VIEW_HALF_ANGLE_DEG: f32 = 60.0;

/// How the lighting entity solves.
#[derive(Clone, Debug)]
pub struct LightingConfig {
    /// Time after a change by which the best textures so far are published even if the
    /// solve has not converged (100 ms by default).
    pub budget: Duration,
    /// Engine settings.
    pub settings: Settings,
    /// Texture resolution.
    pub textures: TextureSettings,
    /// A new version is published when `max |ΔB| > change_threshold × max B` over the
    /// atlas's texels (or its size changed).
    pub change_threshold: f32,
    /// Coarse-to-fine (anytime): first solve at this larger accuracy (the oracle's ε
    /// relative to emitted power, as [`Settings::accuracy`]) and publish it (state
    /// `budget`), then solve at `settings.accuracy`. A converged coarse solution is a
    /// better first answer than a few iterations of the fine one. `None` (or a value not
    /// above `settings.accuracy`): one solve.
    pub preview_accuracy: Option<f32>,
    /// A solve that goes on between its publications reports its progress (its
    /// iterations, elements and residual so far; no new textures) this often (0.5 s), so
    /// that a user watching a big scene solve sees it move.
    pub progress: Duration,
}

impl Default for LightingConfig {
    fn default() -> Self {
        LightingConfig {
            budget: Duration::from_millis(100),
            // Coarser than the engine's default (1e-4): an interactive session wants its
            // converged answer in a fraction of a second on the example office.
            settings: Settings {
                accuracy: 3e-3,
                ..Settings::default()
            },
            textures: TextureSettings::default(),
            change_threshold: 5e-3,
            preview_accuracy: Some(1e-2),
            progress: Duration::from_millis(500),
        }
    }
}

/// A solve in progress.
struct Job {
    solver: Solver,
    revision: u64,
    started: Instant,
    /// Iterations of this solve (both stages of a coarse-to-fine one).
    iterations: usize,
    published: bool,
    /// The coarse stage of a coarse-to-fine solve.
    preview: bool,
}

impl Job {
    /// A fine solve whose solution is already published (a kept one, or an update's first).
    fn published(solver: Solver, revision: u64, started: Instant) -> Job {
        Job {
            solver,
            revision,
            started,
            iterations: 0,
            published: true,
            preview: false,
        }
    }
}

/// The lighting entity ([`crate::lighting`]).
pub struct LightingEntity {
    scene: Scene,
    config: LightingConfig,
    store: Arc<TextureStore>,
    dirty: bool,
    job: Option<Job>,
    /// The last solver (finished or interrupted): the warm start of the next solve.
    previous: Option<Solver>,
    status: Option<LightingStatus>,
    /// When the last status was emitted (a long solve reports its progress every
    /// [`LightingConfig::progress`]).
    status_at: Instant,
    /// The users' cameras (from presence stimuli), for the view importance.
    views: BTreeMap<String, Camera>,
    /// Where converged solutions are kept and the first one is looked for (a durable
    /// session's store).
    archive: Option<Box<dyn SolutionArchive>>,
    /// Tests: panic while solving this revision (the supervision's test).
    #[cfg(test)]
    pub(crate) panic_on_revision: Option<u64>,
}

/// Where the lighting entity keeps its converged solutions, by scene revision (the store
/// of a durable session): a restart loads the solution of the scene as it is instead of
/// solving again (the paper's R7, "computes the initial solution or loads it from a
/// file").
pub trait SolutionArchive: Send {
    /// The solution file kept for a scene revision, if any.
    fn load(&mut self, scene_revision: u64) -> Option<Vec<u8>>;
    /// Keeps the solution file of a scene revision, solved at `settings`. A failure only
    /// costs a solve at the next start: it is reported, not fatal.
    fn save(&mut self, scene_revision: u64, settings: &radiosity::Settings, data: &[u8]);
}

/// The camera of a user's pose for [`radiosity::view_importance`]: looking along its local
/// −Z (as in VRML97 and three.js), [`VIEW_HALF_ANGLE_DEG`] wide.
pub fn camera(pose: &viper::Pose) -> Camera {
    let q = glam::Quat::from_array(pose.orientation).normalize();
    Camera {
        position: glam::Vec3::from(pose.position),
        direction: q * glam::Vec3::NEG_Z,
        half_angle: VIEW_HALF_ANGLE_DEG.to_radians(),
    }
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
            status: None,
            status_at: Instant::now(),
            views: BTreeMap::new(),
            archive: None,
            #[cfg(test)]
            panic_on_revision: None,
        }
    }

    /// The entity keeping its converged solutions in `archive` and starting from the one
    /// kept for its scene's revision, when there is one solved at its settings.
    pub fn with_archive(mut self, archive: Box<dyn SolutionArchive>) -> Self {
        self.archive = Some(archive);
        self
    }

    /// The kept solution of the current scene, if the archive has one that reads back for
    /// this input at the configured settings.
    fn archived(&mut self, input: &radiosity::Input) -> Option<Solver> {
        let data = self.archive.as_mut()?.load(self.scene.revision)?;
        match Solver::read_solution(input, &mut data.as_slice()) {
            Ok(solver) if *solver.settings() == self.config.settings => Some(solver),
            Ok(_) => None,
            Err(e) => {
                eprintln!(
                    "provis: the kept lighting of scene revision {} is not usable ({e}): solving",
                    self.scene.revision
                );
                None
            }
        }
    }

    /// Keeps a converged solution in the archive.
    fn archive_solution(&mut self) {
        let (Some(archive), Some(job)) = (self.archive.as_mut(), self.job.as_ref()) else {
            return;
        };
        let mut data = Vec::new();
        match job.solver.write_solution(&mut data) {
            Ok(()) => archive.save(job.revision, job.solver.settings(), &data),
            Err(e) => eprintln!("provis: cannot encode the lighting solution: {e}"),
        }
    }

    /// Supervision: runs one slice of the entity's work; a panic in it (a bug of the
    /// engine or of the entity) becomes a `failed` status for the revision being lit, the
    /// solvers it may have left half-changed are dropped, and the entity goes on: the next
    /// change is lit from scratch (the other users' session never stops).
    fn supervised<T>(
        &mut self,
        effector: &mut Effector,
        fallback: T,
        work: impl FnOnce(&mut Self, &mut Effector) -> T,
    ) -> T {
        let revision = self.scene.revision;
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            work(&mut *self, &mut *effector)
        }));
        match result {
            Ok(t) => t,
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "a panic".into());
                self.job = None;
                self.previous = None;
                self.dirty = false;
                let mut status = self.status_now(
                    LightingState::Failed,
                    Some(format!(
                        "the lighting of revision {revision} failed ({what}); the next change is lit anew"
                    )),
                );
                status.scene_revision = revision;
                self.emit_status(status, effector);
                fallback
            }
        }
    }

    /// The view importance of the current scene's patches (empty: nobody looks).
    fn importance(&self, input: &radiosity::Input) -> Vec<f32> {
        if self.views.is_empty() {
            return Vec::new();
        }
        let cameras: Vec<Camera> = self.views.values().copied().collect();
        radiosity::view_importance(input, &cameras)
    }

    /// Gives the current solver the view importance of the users' cameras.
    fn refresh_importance(&mut self) {
        if self.job.is_none() {
            return; // The next solve takes the cameras as they are then.
        }
        let importance = self.importance(&radiosity::from_scene(&self.scene));
        if let Some(job) = self.job.as_mut() {
            job.solver.set_view_importance(&importance);
        }
    }

    fn emit_status(&mut self, status: LightingStatus, effector: &mut Effector) {
        self.status_at = Instant::now();
        self.status = Some(status.clone());
        effector.emit(Stimulus::Report(Report::Lighting(status)));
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
    /// settings exists and the change allows it ([`Solver::update`], whose local gather is
    /// published at once as the first updated solution), else from scratch, warm-started
    /// from the last solution.
    fn start(&mut self, effector: &mut Effector) {
        self.dirty = false;
        let input = radiosity::from_scene(&self.scene);
        if self.job.is_none() && self.previous.is_none() {
            if let Some(solver) = self.archived(&input) {
                self.resume(solver, effector);
                return;
            }
        }
        let (fine, mut warm) = match self.job.take() {
            Some(job) if !job.preview => (Some(job.solver), None),
            Some(job) => (self.previous.take(), Some(job.solver)),
            None => (self.previous.take(), None),
        };
        let fine = match fine {
            Some(s) if *s.settings() == self.config.settings => Some(s),
            other => {
                warm = warm.or(other);
                None
            }
        };
        if let Some(solver) = fine {
            match self.update(solver, &input, effector) {
                // Refused as an update (objects added or removed without clustering):
                // solve anew, from this solution.
                Some(solver) => warm = Some(solver),
                None => return,
            }
        }
        if warm.is_some() {
            self.previous = warm;
        }
        self.solve_anew(&input, effector);
    }

    /// Publishes a kept solution of the current scene as converged.
    fn resume(&mut self, solver: Solver, effector: &mut Effector) {
        let started = Instant::now();
        let report = solver.reports().last().copied().unwrap_or_default();
        self.job = Some(Job::published(solver, self.scene.revision, started));
        self.publish(effector);
        let mut status = LightingStatus::of_report(
            self.scene.revision,
            LightingState::Converged,
            &report,
            0,
            started.elapsed().as_secs_f64(),
        );
        status.message = Some("loaded from the store".into());
        self.emit_status(status, effector);
        self.previous = self.job.take().map(|j| j.solver);
    }

    /// Updates `solver` to `input` and publishes its first updated solution (or a failed
    /// status); gives the solver back when the change is not an update's to make.
    fn update(
        &mut self,
        mut solver: Solver,
        input: &radiosity::Input,
        effector: &mut Effector,
    ) -> Option<Solver> {
        let started = Instant::now();
        match solver.update(input) {
            Ok(_) => {
                let importance = self.importance(input);
                if !importance.is_empty() {
                    solver.set_view_importance(&importance);
                }
                let report = solver.reports().last().copied().unwrap_or_default();
                let stats = solver.stats();
                self.job = Some(Job::published(solver, self.scene.revision, started));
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
                None
            }
            Err(radiosity::Error::Structural { .. }) => Some(solver),
            Err(e) => {
                self.fail(format!("the scene cannot be lit: {e}"), effector);
                None
            }
        }
    }

    /// A new solve of `input`, coarse first when configured so, warm-started from the
    /// previous solution.
    fn solve_anew(&mut self, input: &radiosity::Input, effector: &mut Effector) {
        let preview = self
            .config
            .preview_accuracy
            .filter(|a| *a > self.config.settings.accuracy);
        let mut settings = self.config.settings;
        if let Some(a) = preview {
            settings.accuracy = a;
        }
        let started = Instant::now();
        match Solver::new(input, settings) {
            Ok(mut solver) => {
                // The previous solution is the initial guess (warm start): the first
                // delivery after a change keeps the indirect light.
                if let Some(prev) = &self.previous {
                    solver.warm_start(prev);
                }
                let importance = self.importance(input);
                if !importance.is_empty() {
                    solver.set_view_importance(&importance);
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
        let importance = self.importance(&input);
        if !importance.is_empty() {
            solver.set_view_importance(&importance);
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

    /// One idle slice: one iteration of [`Solver::run`] (the stimuli that arrived meanwhile
    /// come first, so the run stops after each iteration); publishes at the budget and when
    /// the run's stopping rules end the stage.
    fn step(&mut self, effector: &mut Effector) -> Activity {
        let Some(job) = self.job.as_mut() else {
            return Activity::Wait;
        };
        let t = Instant::now();
        let progress = job
            .solver
            .run(&Until::converged(), |_, _| ControlFlow::Break(()));
        let took = t.elapsed();
        job.iterations += progress.iterations;
        let report = job.solver.reports().last().copied().unwrap_or_default();
        let at_limit = progress.stop == Stop::IterationLimit;
        let finished = progress.converged || at_limit;
        // Publish now if the next iteration (assumed as long as this one) would end past
        // the budget: the textures then land within it, not one iteration after it.
        let over_budget = job.started.elapsed() + took >= self.config.budget;
        let state = if job.preview || !finished {
            LightingState::Budget
        } else if progress.converged {
            LightingState::Converged
        } else {
            LightingState::NotConverged
        };
        if finished || (over_budget && !job.published) {
            job.published = true;
            let seconds = job.started.elapsed().as_secs_f64();
            let status =
                LightingStatus::of_report(job.revision, state, &report, job.iterations, seconds);
            self.publish(effector);
            self.emit_status(status, effector);
            if state == LightingState::Converged {
                self.archive_solution();
            }
        } else if self.status_at.elapsed() >= self.config.progress {
            // Progress: this solve's figures so far, textures unchanged.
            let state = if job.published {
                LightingState::Budget
            } else {
                LightingState::Converging
            };
            let seconds = job.started.elapsed().as_secs_f64();
            let status =
                LightingStatus::of_report(job.revision, state, &report, job.iterations, seconds);
            self.emit_status(status, effector);
        }
        let Some(job) = self.job.as_ref() else {
            return Activity::Wait;
        };
        if !finished {
            Activity::Busy
        } else if job.preview {
            let (started, iterations) = (job.started, job.iterations);
            if let Err(e) = self.refine(started, iterations) {
                self.job = None;
                self.fail(format!("the scene cannot be lit: {e}"), effector);
                return Activity::Wait;
            }
            Activity::Busy
        } else {
            self.previous = self.job.take().map(|j| j.solver);
            Activity::Wait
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
            let sides: &mut HashMap<SideKey, [[f32; 2]; 4]> =
                layout.entry(name.clone()).or_default();
            for tile in &atlas.tiles {
                if let Some(p) = polygons.get(tile.patch as usize) {
                    let key = SideKey {
                        polygon: p.index,
                        back: tile.back,
                    };
                    sides.insert(key, tile.uv);
                }
            }
            let Atlas { image, .. } = atlas;
            let latest = self.store.latest(&name);
            let changed = match &latest {
                None => true,
                Some(old) => changed(&old.image, &image, self.config.change_threshold),
            };
            if changed {
                let version = latest.as_ref().map_or(1, |old| old.version + 1);
                // The blocks that did not change keep the texels published before: a delta
                // (`?since=`) then holds only the blocks that did.
                let image = match &latest {
                    Some(old) => settle_blocks(&old.image, image, self.config.change_threshold),
                    None => image,
                };
                let image = Arc::new(image);
                self.store.insert(&name, Version { version, image });
                effector.emit(Stimulus::Texture { name, version });
            }
        }
        self.store.set_layout(layout);
    }
}

/// The side of the square blocks of a published atlas that [`settle_blocks`] keeps or
/// replaces, texels (the blocks of the texture deltas, `server::DELTA_BLOCK`).
pub const PUBLISH_BLOCK: u32 = 16;

/// `new`, but each [`PUBLISH_BLOCK`]-square block in which no texel changed by more than
/// `threshold × max(old, new)` (the atlas-wide measure of [`changed`]) keeps `old`'s
/// texels. A published texel is thus never further than that from the solution's, and the
/// blocks a client must fetch again are those that did change. `new` as it is when the
/// sizes differ.
pub fn settle_blocks(old: &Image, mut new: Image, threshold: f32) -> Image {
    if old.width != new.width || old.height != new.height {
        return new;
    }
    let peak = old
        .texels
        .iter()
        .chain(&new.texels)
        .flat_map(|t| t.iter().map(|x| x.abs()))
        .fold(0.0f32, f32::max);
    let limit = threshold * peak;
    let (w, h) = (new.width as usize, new.height as usize);
    let block = PUBLISH_BLOCK as usize;
    for by in (0..h).step_by(block) {
        for bx in (0..w).step_by(block) {
            let rows = by..(by + block).min(h);
            let cols = bx..(bx + block).min(w);
            let moved = rows.clone().any(|y| {
                cols.clone().any(|x| {
                    let (a, b) = (old.texels[y * w + x], new.texels[y * w + x]);
                    (0..3).any(|c| (a[c] - b[c]).abs() > limit)
                })
            });
            if !moved {
                for y in rows {
                    new.texels[y * w + cols.start..y * w + cols.end]
                        .copy_from_slice(&old.texels[y * w + cols.start..y * w + cols.end]);
                }
            }
        }
    }
    new
}

/// `max |a − b| > threshold × max(a, b)` over texels and channels, or different sizes.
pub(super) fn changed(a: &Image, b: &Image, threshold: f32) -> bool {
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
        Sensors::of(&[
            StimulusKind::Shape,
            StimulusKind::Presence,
            StimulusKind::Order,
        ])
    }

    fn on_stimulus(&mut self, envelope: &Envelope, effector: &mut Effector) {
        self.supervised(effector, (), |me, effector| me.perceive(envelope, effector));
    }

    fn on_idle(&mut self, effector: &mut Effector) -> Activity {
        self.supervised(effector, Activity::Wait, |me, effector| {
            me.idle_slice(effector)
        })
    }
}

impl LightingEntity {
    /// The sensors' stimuli: cameras and shapes.
    fn perceive(&mut self, envelope: &Envelope, effector: &mut Effector) {
        match &envelope.stimulus {
            Stimulus::Presence(p) => {
                if p.present {
                    self.views.insert(p.user.clone(), camera(&p.pose));
                } else {
                    self.views.remove(&p.user);
                }
                self.refresh_importance();
            }
            Stimulus::Shape(shape) => self.perceive_shape(shape, effector),
            Stimulus::Order(BusOrder::Illuminance(q)) => {
                let result = self.point_lighting(q, effector);
                let answer = IlluminanceAnswer {
                    query: q.query,
                    result,
                };
                effector.emit(Stimulus::Report(Report::Illuminance(answer)));
            }
            Stimulus::Order(BusOrder::Surfaces(q)) => {
                let result = self.surfaces(q, effector);
                let answer = SurfacesAnswer {
                    query: q.query,
                    result,
                };
                effector.emit(Stimulus::Report(Report::Surfaces(answer)));
            }
            _ => {}
        }
    }

    /// Before a query: a change still waiting starts its solve first (as the next idle
    /// slice would), so that the query is answered with the geometry the asker sees.
    fn catch_up(&mut self, effector: &mut Effector) {
        if self.dirty {
            self.start(effector);
        }
    }

    /// The solver of the scene as it is (a solve in progress or the last one), or why
    /// there is none.
    fn solver(&self) -> Result<&Solver, String> {
        // A scene that cannot be lit keeps no solver of its own (a previous one lit
        // another geometry).
        let failed = self.status.as_ref().filter(|s| {
            s.state == LightingState::Failed && s.scene_revision == self.scene.revision
        });
        match (&self.job, &self.previous, failed) {
            (Some(job), _, _) => Ok(&job.solver),
            (None, _, Some(status)) => Err(status
                .message
                .clone()
                .unwrap_or_else(|| "the scene cannot be lit".into())),
            (None, Some(solver), None) => Ok(solver),
            (None, None, None) => Err("no lighting solution yet".into()),
        }
    }

    /// The lighting at a queried point ([`super::query`]), from the solver of the scene as
    /// it is ([`Self::catch_up`]).
    fn point_lighting(
        &mut self,
        q: &IlluminanceQuery,
        effector: &mut Effector,
    ) -> Result<PointLighting, String> {
        self.catch_up(effector);
        let solver = self.solver()?;
        let (x, n) = (glam::Vec3::from(q.point), glam::Vec3::from(q.normal));
        let surface = query::surface_at(&self.scene, x, n);
        Ok(query::point_lighting(
            solver,
            self.scene.revision,
            x,
            n,
            surface,
        ))
    }

    /// The calculation surfaces of the query's rules measured on the solver of the scene
    /// as it is ([`super::grids`], [`Self::catch_up`]).
    fn surfaces(
        &mut self,
        q: &SurfacesQuery,
        effector: &mut Effector,
    ) -> Result<grids::Surfaces, SurfacesError> {
        self.catch_up(effector);
        let solver = self.solver().map_err(SurfacesError::Unavailable)?;
        grids::measure(&self.scene, &q.rules, solver)
    }

    /// One slice of work: start the solve of a changed scene, or one iteration.
    fn idle_slice(&mut self, effector: &mut Effector) -> Activity {
        if self.dirty {
            self.start(effector);
            return Activity::Busy;
        }
        #[cfg(test)]
        if self.job.is_some() && self.panic_on_revision == Some(self.scene.revision) {
            panic!("a fault injected by the test");
        }
        self.step(effector)
    }

    /// The shape sensor: the whole tree replaces the scene, a batch changes it.
    fn perceive_shape(&mut self, shape: &ShapeStimulus, effector: &mut Effector) {
        match shape.apply_to(&mut self.scene) {
            Ok(changed) => self.dirty |= changed,
            Err(e) => self.fail(e, effector),
        }
    }
}
