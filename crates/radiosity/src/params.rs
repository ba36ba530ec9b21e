//! Solver settings.

/// Iteration scheme of the gather.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Method {
    /// Gather every link from the previous iterate, then one global push–pull.
    Jacobi,
    /// Push–pull each patch right after gathering into it (newest values used).
    GaussSeidel,
}

/// The norm of the refinement oracle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Norm {
    /// Power error at the receiver, `A_r ρ B_s ΔK ≤ ε Φ` (BF refinement [HSA91]; RenderPark's
    /// power norm): cheap, coarse where little power lands.
    Power,
    /// Radiosity error at the receiver, `ρ B_s ΔK ≤ ε B_ref`, with `B_ref` the largest
    /// self-emitted exitance (RenderPark's radiance norm): uniform accuracy in lm/m², down
    /// to the minimum area.
    Radiosity,
}

/// The Galerkin basis of element radiosity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Basis {
    /// One constant function per element (piecewise-constant radiosity).
    #[default]
    Constant,
    /// Constant plus two linear functions, orthonormal on the element (piecewise-linear,
    /// discontinuous radiosity).
    Linear,
}

/// Settings of [`crate::Solver`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    /// The accuracy ε of the refinement oracle (`--accuracy` on every command): a link is
    /// accepted when the error it may cause at its receiver is at most ε relative to the
    /// emitted power — `ε · Φ` in the power norm (Φ the scene's emitted power; BF
    /// refinement [HSA91]), `ε · B_ref` in the radiosity norm ([`Norm`]). Smaller is finer
    /// and slower.
    pub accuracy: f32,
    /// δ: element links must also have a relative kernel error `ΔK ≤ δ·K` (unless their
    /// error is below `relative_floor · ε`). Per-link errors along a leaf's chain of
    /// ancestors then sum to at most δ of its irradiance instead of growing with the
    /// number of links; without it, closed scenes gain energy at contacts (furnace test).
    pub relative_error: f32,
    /// Below `relative_floor · ε` (in the oracle's norm) a link is accepted whatever its
    /// relative error.
    pub relative_floor: f32,
    /// What ε bounds.
    pub norm: Norm,
    /// Minimum element area as a fraction of the total surface area (Aε of [HSA91]).
    pub min_area_fraction: f32,
    /// Upper limit of the minimum element area, m² (large scenes keep elements of at most
    /// this size where needed).
    pub min_area_max: f32,
    /// Gauss–Legendre order per direction over the receiver (order² nodes).
    pub receiver_order: usize,
    /// Outer Gauss–Legendre order for element pairs closer than half their size (analytic
    /// inner integral, no extra rays).
    pub near_order: usize,
    /// Gauss–Legendre order per direction over the source for shadow rays.
    pub visibility_order: usize,
    /// Cast shadow rays (false: everything sees everything that faces it).
    pub shadows: bool,
    /// Cluster hierarchy and root self-link (false: one initial link per pair of patches).
    pub clustering: bool,
    /// Gather scheme.
    pub method: Method,
    /// Convergence: relative L1 change of radiosity between iterations.
    pub tolerance: f32,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Refinement stops (with a warning) beyond this many links.
    pub max_links: usize,
    /// Per-iteration refinement budget (progressive multigridding, [SD95 §6.2]): at most
    /// about this many links are split per iteration, the largest errors first, chosen
    /// with a histogram of link errors; the others stay pending for later iterations
    /// (reported in [`crate::IterationReport::pending`]; `solve` does not stop while
    /// any are pending). `0`: no budget, every link above the threshold is split.
    /// Forced splits (cluster self-links, overlapping cluster ends) are never deferred,
    /// and with budget left the largest errors are always split, so every iteration
    /// progresses. Point-light links are not budgeted.
    pub max_splits_per_iteration: usize,
    /// Galerkin basis.
    pub basis: Basis,
    /// Selective gathering ([`crate::Solver::iterate`]): a receiver gathers again only
    /// when one of its links changed or one of its sources changed by more than
    /// `regather × tolerance` (relative) since its last gather; otherwise it reuses that
    /// gather. The converged solution stays within about `2 regather × tolerance ×
    /// ρ/(1−ρ)` of a full Gauss–Seidel one. `0`: only receivers whose sources did not
    /// change at all reuse their gather (exact).
    pub regather: f32,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            accuracy: 1e-4,
            norm: Norm::Power,
            relative_error: 0.1,
            relative_floor: 1.0,
            min_area_fraction: 1e-3,
            min_area_max: 0.01,
            receiver_order: 3,
            visibility_order: 2,
            near_order: 4,
            shadows: true,
            clustering: true,
            method: Method::GaussSeidel,
            tolerance: 1e-4,
            max_iterations: 200,
            max_links: 20_000_000,
            max_splits_per_iteration: 0,
            basis: Basis::Constant,
            regather: 1.0,
        }
    }
}

impl Settings {
    pub(crate) fn check(&self) -> Result<(), crate::Error> {
        let bad = |name, what| Err(crate::Error::Settings { name, what });
        if !(self.accuracy.is_finite() && self.accuracy > 0.0) {
            return bad("accuracy", "must be finite and positive");
        }
        if !(self.min_area_fraction.is_finite() && self.min_area_fraction >= 0.0) {
            return bad("min_area_fraction", "must be finite and non-negative");
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("tolerance", "must be finite and positive");
        }
        if !(self.regather.is_finite() && self.regather >= 0.0) {
            return bad("regather", "must be finite and non-negative");
        }
        Ok(())
    }
}
