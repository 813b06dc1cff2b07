//! Errors of the model crate: every one carries the offending value.

/// A parameter, wheel or operating point that the model refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A number outside its physical range (or not finite).
    #[error("{name} = {value} is out of range: expected {expected}")]
    OutOfRange {
        /// Name of the parameter, with its unit where it has one.
        name: &'static str,
        /// The value that was given.
        value: f64,
        /// The admissible range, in words.
        expected: &'static str,
    },
    /// The same effect id appears twice in one model.
    #[error("effect `{0}` is given more than once")]
    DuplicateEffect(&'static str),
    /// An effect id that the model does not know.
    #[error("unknown effect `{0}`: expected one of {ids}", ids = crate::EffectId::all_ids())]
    UnknownEffect(String),
    /// A parameter name that the model does not have (see [`crate::Model::parameters`]).
    #[error("unknown parameter `{0}`: not a parameter of this model")]
    UnknownParameter(String),
    /// A number in a named place of a file that must be finite.
    #[error("{field} = {value} is out of range: expected a finite number")]
    NotFinite {
        /// Where in the file, e.g. `corrections.torque.slip[1]`.
        field: String,
        /// The value given.
        value: f64,
    },
    /// A soil-state key in a named place of a file that is neither `natural` nor `loose`.
    #[error("{field}: unknown soil state `{key}`: expected `natural` or `loose`")]
    UnknownStateKey {
        /// Where in the file, e.g. `corrections.sinkage.level.wet`.
        field: String,
        /// The key given.
        key: String,
    },
    /// A per-state section (`states.<state>`) for a state that has no soil parameters.
    #[error("soil state `{0}` has no soils.{0}: give its soil parameters or drop the section")]
    MissingSoil(String),
    /// A soil state that is neither `natural` nor `loose`.
    #[error("unknown soil state `{0}`: expected `natural` or `loose`")]
    UnknownSoilState(String),
    /// A prediction at another gravity for a Bekker soil whose file does not say at which
    /// gravity its moduli were measured.
    #[error(
        "a Bekker soil's kphi carries the gravity it was measured at, and the file does not give it: add \"gravity_m_s2\" (9.81 for an Earth soil bin) to the model file, or give the soil in Reece's form"
    )]
    UnknownMeasuredGravity,
    /// A wheel shape that is neither `cylinder` nor `drum`.
    #[error("unknown wheel shape `{0}`: expected `cylinder` or `drum`")]
    UnknownShape(String),
}

/// Check `value` against `ok`; NaN and infinities always fail.
pub(crate) fn check(
    name: &'static str,
    value: f64,
    ok: impl FnOnce(f64) -> bool,
    expected: &'static str,
) -> Result<f64, ModelError> {
    if value.is_finite() && ok(value) {
        Ok(value)
    } else {
        Err(ModelError::OutOfRange {
            name,
            value,
            expected,
        })
    }
}
