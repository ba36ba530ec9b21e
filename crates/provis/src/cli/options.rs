//! The options several commands share, declared once and validated by clap as they are
//! parsed (so no command can skip a check): the engine's accuracy and iteration limit
//! (`solve`, `illuminance`, `replay`, `serve`), the basis and threads of a solve (`solve`,
//! `illuminance`, `replay`), and the [`Budget`] type of every `--budget`.

use std::fmt;
use std::str::FromStr;
use std::time::Duration;

use anyhow::{bail, Context};

/// The engine's options on every command that solves (`serve` included).
#[derive(clap::Args, Clone, Debug)]
pub struct EngineOptions {
    /// Accuracy, the oracle's ε relative to the emitted power: a link is accepted when the
    /// error it may cause at its receiver is at most ε × the emitted power
    /// (radiosity::Settings::accuracy). Smaller is finer and slower. Default: 1e-4;
    /// `serve`: 3e-3, coarser, so that changes are lit interactively.
    #[arg(long, value_name = "E", value_parser = positive_accuracy)]
    pub accuracy: Option<f32>,
    /// Iteration limit of a solve, counted from its start or from the last change (`serve`,
    /// `replay`): the solve stops there, converged or not (radiosity::Settings::max_iterations).
    #[arg(long, value_name = "N", value_parser = at_least_one,
          default_value_t = radiosity::Settings::default().max_iterations)]
    pub max_iterations: usize,
}

impl EngineOptions {
    /// `base` with these options applied (`base` gives the command's defaults).
    pub fn apply(&self, base: radiosity::Settings) -> radiosity::Settings {
        radiosity::Settings {
            accuracy: self.accuracy.unwrap_or(base.accuracy),
            max_iterations: self.max_iterations,
            ..base
        }
    }
}

/// Galerkin basis, as given on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BasisArg {
    /// Constant basis (classic radiosity).
    #[default]
    Constant,
    /// Linear basis (Bekaert–Willems 1996).
    Linear,
}

impl From<BasisArg> for radiosity::Basis {
    fn from(b: BasisArg) -> radiosity::Basis {
        match b {
            BasisArg::Constant => radiosity::Basis::Constant,
            BasisArg::Linear => radiosity::Basis::Linear,
        }
    }
}

/// The options of a solve in this process: `solve`, `illuminance` and `replay`.
#[derive(clap::Args, Clone, Debug)]
pub struct SolveOptions {
    #[command(flatten)]
    pub engine: EngineOptions,
    /// Galerkin basis.
    #[arg(long, value_enum, default_value_t = BasisArg::Constant)]
    pub basis: BasisArg,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = at_least_one)]
    pub threads: Option<usize>,
}

impl SolveOptions {
    /// The engine settings: its defaults with these options applied.
    pub fn settings(&self) -> radiosity::Settings {
        radiosity::Settings {
            basis: self.basis.into(),
            ..self.engine.apply(radiosity::Settings::default())
        }
    }

    /// Builds rayon's global pool with `--threads` (once per process).
    pub fn init_threads(&self) -> anyhow::Result<()> {
        if let Some(n) = self.threads {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build_global()
                .context("--threads: could not build the thread pool")?;
        }
        Ok(())
    }
}

/// The wall-time budget of `solve` and `illuminance`.
#[derive(clap::Args, Clone, Debug)]
pub struct BudgetOption {
    /// Wall-time budget of the solve, with its unit (`250ms`, `5s`, `1.5s`): no iteration
    /// starts that would end past it (the first always runs), and the solution so far is
    /// kept.
    #[arg(long, value_name = "TIME")]
    pub budget: Option<Budget>,
}

/// A duration given with its unit: `50ms`, `250ms`, `5s`, `1.5s` (a bare number is
/// refused: seconds and milliseconds are both in use).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget(pub Duration);

/// What a budget looks like, for the error messages.
const BUDGET_FORMS: &str = "50ms, 250ms, 5s, 1.5s";

impl FromStr for Budget {
    type Err = String;

    fn from_str(text: &str) -> Result<Budget, String> {
        let t = text.trim();
        let (number, nanos_per_unit) = if let Some(n) = t.strip_suffix("ms") {
            (n, 1e6)
        } else if let Some(n) = t.strip_suffix('s') {
            (n, 1e9)
        } else {
            return Err(format!(
                "a time needs its unit, ms or s, as in {BUDGET_FORMS}"
            ));
        };
        let value: f64 = number.trim().parse().map_err(|_| {
            format!("expected a number and its unit, ms or s, as in {BUDGET_FORMS}")
        })?;
        if !(value.is_finite() && value > 0.0) {
            return Err(format!("must be more than zero, as in {BUDGET_FORMS}"));
        }
        // Rounded to the nanosecond, so that `50ms` is 50 ms exactly.
        let nanos = (value * nanos_per_unit).round();
        if nanos < 1.0 || nanos >= u64::MAX as f64 {
            return Err(format!("out of range; times look like {BUDGET_FORMS}"));
        }
        Ok(Budget(Duration::from_nanos(nanos as u64)))
    }
}

impl fmt::Display for Budget {
    /// Whole milliseconds as `NNms`, anything else in seconds (`1.5s`); parses back.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = self.0;
        if d.subsec_nanos() % 1_000_000 == 0 {
            write!(f, "{}ms", d.as_millis())
        } else {
            write!(f, "{}s", d.as_secs_f64())
        }
    }
}

/// `--accuracy`: a positive finite number.
fn positive_accuracy(text: &str) -> anyhow::Result<f32> {
    let e: f32 = text.parse().context("expected a number such as 1e-4")?;
    if !(e.is_finite() && e > 0.0) {
        bail!("must be a positive number (the oracle's ε, such as 1e-4)");
    }
    Ok(e)
}

/// `--threads`, `--max-iterations`: an integer from 1.
fn at_least_one(text: &str) -> anyhow::Result<usize> {
    let n: usize = text.parse().context("expected a whole number")?;
    if n == 0 {
        bail!("give at least 1");
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budgets_need_their_unit() {
        let ok = |t: &str| t.parse::<Budget>().unwrap().0;
        assert_eq!(ok("50ms"), Duration::from_millis(50));
        assert_eq!(ok("250ms"), Duration::from_millis(250));
        assert_eq!(ok("5s"), Duration::from_secs(5));
        assert_eq!(ok("1.5s"), Duration::from_millis(1500));
        assert_eq!(ok("0.5ms"), Duration::from_micros(500));
        for bad in [
            "5", "100", "", "ms", "-1s", "0s", "0ms", "NaNs", "infs", "5 min", "1e300s",
        ] {
            let e = bad.parse::<Budget>().unwrap_err();
            assert!(e.contains("50ms") && e.contains("1.5s"), "{bad}: {e}");
        }
        for d in ["100ms", "1.5s", "0.0005s", "3000ms"] {
            let b: Budget = d.parse().unwrap();
            assert_eq!(b.to_string().parse::<Budget>().unwrap(), b, "{d}");
        }
        assert_eq!(Budget(Duration::from_millis(100)).to_string(), "100ms");
    }

    #[test]
    fn accuracy_and_counts_are_checked() {
        assert_eq!(positive_accuracy("3e-3").unwrap(), 3e-3);
        for bad in ["0", "-1", "NaN", "inf", "x"] {
            assert!(positive_accuracy(bad).is_err(), "{bad}");
        }
        assert_eq!(at_least_one("7").unwrap(), 7);
        assert!(at_least_one("0").is_err() && at_least_one("-1").is_err());
    }

    #[test]
    fn the_accuracy_help_names_the_defaults() {
        // The doc of `EngineOptions::accuracy` states both defaults; keep it true.
        assert_eq!(radiosity::Settings::default().accuracy, 1e-4);
        assert_eq!(
            provis::lighting::LightingConfig::default()
                .settings
                .accuracy,
            3e-3
        );
    }
}
