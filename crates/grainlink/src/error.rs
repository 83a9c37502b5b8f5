//! Errors. Every bad-input error names the field (or the grain/bond id), the
//! value found and what was expected.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A value given by the user is outside what the model accepts.
    #[error("invalid {field}: got {value}, expected {expected}")]
    InvalidInput { field: String, value: String, expected: String },
    /// The time step is above the safe fraction of the stability limit.
    #[error("time step dt = {dt:.6e} s is above the safe limit {limit:.6e} s ({fraction} × the critical step {critical:.6e} s = 2·sqrt(m_min/k_max) of the stiffest spring); use a smaller dt or leave dt unset to derive it")]
    TimeStepTooLarge { dt: f64, limit: f64, critical: f64, fraction: f64 },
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

pub type Result<T> = std::result::Result<T, Error>;
