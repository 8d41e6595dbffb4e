//! The crate's error type.

/// Everything that can go wrong when a search is set up or run.
///
/// Every variant is caused by a caller's input (the settings or the objective); the search itself
/// never panics on such input. Numerical trouble inside the search (an ill-conditioned covariance,
/// non-finite internal state) is not an error: the run is restarted, or the search ends with a
/// [`Termination`](crate::Termination) that says so.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OptimError {
    /// The initial mean is empty, so there is nothing to optimise.
    #[error("the problem has no coordinates: the initial mean is empty")]
    ZeroDimension,

    /// A per-coordinate vector does not have one entry per coordinate of the mean.
    #[error("`{field}` has {found} entries, but the mean has {expected} coordinates")]
    DimensionMismatch {
        /// The settings field with the wrong length (`"scale"`, `"lower"` or `"upper"`).
        field: &'static str,
        /// The number of coordinates (the length of the mean).
        expected: usize,
        /// The length that was given.
        found: usize,
    },

    /// A coordinate of the mean or of the scale vector is NaN or infinite.
    #[error("`{field}[{index}]` is {value}, but it must be finite")]
    NonFinite {
        /// The settings field (`"mean"` or `"scale"`).
        field: &'static str,
        /// The coordinate.
        index: usize,
        /// The offending value.
        value: f64,
    },

    /// A coordinate of the scale vector is zero or negative.
    #[error("`{field}[{index}]` is {value}, but it must be > 0")]
    NotPositive {
        /// The settings field (`"scale"`).
        field: &'static str,
        /// The coordinate.
        index: usize,
        /// The offending value.
        value: f64,
    },

    /// A bound is NaN, or infinite in the wrong direction (a lower bound of +∞ or an upper bound
    /// of −∞). A lower bound of −∞ or an upper bound of +∞ means "unbounded" and is fine.
    #[error("`{field}[{index}]` is {value}, which is not a valid {field} bound")]
    InvalidBound {
        /// `"lower"` or `"upper"`.
        field: &'static str,
        /// The coordinate.
        index: usize,
        /// The offending value.
        value: f64,
    },

    /// A lower bound lies above its upper bound.
    #[error("coordinate {index}: lower bound {lower} is above upper bound {upper}")]
    InvertedBounds {
        /// The coordinate.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },

    /// A scalar setting is out of its range (e.g. a step size that is not a finite positive
    /// number, a negative tolerance, a NaN target).
    #[error("`{field}` is {value}, but it must be {expected}")]
    InvalidSetting {
        /// The settings field.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What the field accepts, in words.
        expected: &'static str,
    },

    /// The population size is below the minimum of 2.
    #[error("population size {population} is too small: CMA-ES needs at least {minimum}")]
    PopulationTooSmall {
        /// The population size that was asked for.
        population: usize,
        /// The smallest allowed population.
        minimum: usize,
    },

    /// The evaluation budget does not cover even one generation.
    #[error("the evaluation budget of {budget} is smaller than one population of {population}")]
    BudgetTooSmall {
        /// `max_evaluations`.
        budget: usize,
        /// The population size of the first run.
        population: usize,
    },

    /// The objective returned a different number of values than it was given points.
    #[error("the objective returned {found} values for {expected} points")]
    ObjectiveLength {
        /// The number of points passed to the objective.
        expected: usize,
        /// The number of values it returned.
        found: usize,
    },
}
