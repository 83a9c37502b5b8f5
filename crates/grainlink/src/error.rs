//! Errors. Every bad-input error names the field (or the grain/bond id), the
//! value found and what was expected.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A value given by the user is outside what the model accepts.
    #[error("invalid {field}: got {value}, expected {expected}")]
    InvalidInput { field: String, value: String, expected: String },
    /// The time step is above the accepted fraction of the stable step:
    /// at the start (`step` None), or during a run (`step` Some) when the
    /// contacts made raised the stiffness bound (the run stops after that step).
    #[error("{when}time step dt = {dt:.6e} s is above the accepted limit {limit:.6e} s = {fraction} × the stable step {critical:.6e} s = 2/sqrt(λ_bound), λ_bound the Gershgorin bound on the largest eigenvalue of the bonds' and contacts' stiffness over the grains' masses and inertias (docs/theory.md, time step); use a smaller dt or dt_fraction, or leave dt unset to derive it", when = step_prefix(step))]
    TimeStepTooLarge { dt: f64, limit: f64, critical: f64, fraction: f64, step: Option<u64> },
    /// The state stopped being finite during a run: `grain_id` is the
    /// smallest id among the grains that went non-finite in the first step
    /// where any did, `others` how many more did in that step.
    #[error("non-finite state at step {step} (t = {time:.6e} s): grain id {grain_id} has {field} = {value}{}; the run is unstable (dt too large, or an overlap that makes no sense)", others_text(*others))]
    NonFinite { step: u64, time: f64, grain_id: u64, field: &'static str, value: String, others: usize },
    /// The run went non-physical while staying finite: a grain or a platen
    /// moved more than a radius in one step, or the energy balance error
    /// passed `max_energy_error` of the energy in play. `subject` is
    /// "grain id N", "platen N" or "energy balance".
    #[error("run diverged at step {step} (t = {time:.6e} s): {subject} has {quantity} = {value}, expected {expected}; the run is unstable (dt too large, a load too fast or too strong)")]
    Diverged { step: u64, time: f64, subject: String, quantity: &'static str, value: String, expected: String },
}

fn others_text(others: usize) -> String {
    match others {
        0 => String::new(),
        n => format!(" (and {n} other grain{} in that step)", if n == 1 { "" } else { "s" }),
    }
}

impl Error {
    pub fn invalid(field: impl Into<String>, value: impl std::fmt::Display, expected: impl Into<String>) -> Self {
        Error::InvalidInput { field: field.into(), value: value.to_string(), expected: expected.into() }
    }
}

/// "at step N (contacts made during the run), " for an error in a run, "" at the start.
fn step_prefix(step: &Option<u64>) -> String {
    step.map_or(String::new(), |s| format!("at step {s} (contacts made during the run lowered the stable step), "))
}

pub type Result<T> = std::result::Result<T, Error>;
