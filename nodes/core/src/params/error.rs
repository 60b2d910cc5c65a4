//! The errors of reading and using parameters.

/// An error reading or using parameters; it names the file (or origin) and key.
/// Boxed so that `Result<_, ParamError>` stays one pointer wide.
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct ParamError(Box<ParamErrorKind>);

impl ParamError {
    pub fn kind(&self) -> &ParamErrorKind {
        &self.0
    }
}

impl From<ParamErrorKind> for ParamError {
    fn from(kind: ParamErrorKind) -> Self {
        Self(Box::new(kind))
    }
}

/// What went wrong with a parameter.
#[derive(Debug, thiserror::Error)]
pub enum ParamErrorKind {
    #[error("{file}: cannot read parameter file: {message}")]
    Io { file: String, message: String },
    #[error("{file}: not a ROS 2 parameter file: {message}")]
    Format { file: String, message: String },
    #[error("{file}: parameter '{key}' in section '{section}': {message}")]
    BadValue {
        file: String,
        section: String,
        key: String,
        message: String,
    },
    #[error("{origins}: parameter '{key}' (node {node}) is missing; expected {expected}")]
    Missing {
        origins: String,
        node: String,
        key: String,
        expected: String,
    },
    #[error("{origin}: parameter '{key}' (node {node}) is {found}; expected {expected}")]
    WrongType {
        origin: String,
        node: String,
        key: String,
        found: String,
        expected: String,
    },
    #[error("{origin}: parameter '{key}' (node {node}) = {value}: expected {expected}")]
    Invalid {
        origin: String,
        node: String,
        key: String,
        value: String,
        expected: String,
    },
    #[error("{file}: parameter '{key}' in section '{section}' is not a parameter of any node it matches ({nodes})")]
    Unknown {
        file: String,
        section: String,
        key: String,
        nodes: String,
    },
}
