//! The crate's error type.

/// Everything that can go wrong when making or driving an env.
#[derive(Debug, Clone, thiserror::Error)]
pub enum EnvError {
    /// The env id is not registered (see [`crate::registry`]).
    #[error("unknown env `{id}`; valid envs: {}, or any Gymnasium env as gym:ID (gym:MODULE:ID to import MODULE first)", crate::env_ids().join(", "))]
    UnknownEnv {
        /// The id as given.
        id: String,
    },
    /// One or more changes are invalid; every problem is listed.
    #[error("invalid dynamics change for {env}:\n{}\nvalid parameters of {env}: {valid}\nor the generic form KIND:NAME.ATTR[I] (kinds: {kinds}) or option.ATTR[I]; see `transfer-bench envs`", problems.iter().map(|p| format!("  - {p}")).collect::<Vec<_>>().join("\n"), kinds = crate::changes::ElementKind::names())]
    InvalidChanges {
        /// The env.
        env: String,
        /// One line per problem, each naming the change.
        problems: Vec<String>,
        /// The env's parameters with their defaults.
        valid: String,
    },
    /// A change that a Gymnasium env's adapter refuses (the message lists its parameters).
    #[error("invalid dynamics change for {env}: {message}")]
    GymChanges {
        /// The env.
        env: String,
        /// What is wrong, with the valid parameters.
        message: String,
    },
    /// A Gymnasium env's worker could not start, refused a request or died.
    #[error("{env}: {message}")]
    Worker {
        /// The env.
        env: String,
        /// What happened, with the tail of the worker's stderr.
        message: String,
    },
    /// Constructor arguments that the env does not take, or of the wrong type.
    #[error("{env}: {message}")]
    Arguments {
        /// The env.
        env: String,
        /// What is wrong, with the valid arguments.
        message: String,
    },
    /// A state of the wrong shape was given to the env.
    #[error("{env}: state has the wrong shape: expected {expected}, got {got}")]
    StateShape {
        /// The env.
        env: String,
        /// The shapes expected.
        expected: String,
        /// The shapes given.
        got: String,
    },
    /// The model files are missing (set-up not run).
    #[error("model file {path} not found: run `make setup` (scripts/setup.sh), or point TRANSFER_BENCH_ASSETS at Gymnasium's assets folder")]
    MissingAsset {
        /// The file looked for.
        path: String,
    },
    /// MuJoCo refused to parse or compile a model.
    #[error("MuJoCo could not {action} {what}: {message}")]
    Mujoco {
        /// `parse` or `compile`.
        action: &'static str,
        /// Which model.
        what: String,
        /// MuJoCo's message.
        message: String,
    },
    /// The physics produced a NaN or infinite observation or reward.
    #[error("{env}: the physics is unstable: {what} at step {step} of an episode; check the dynamics changes (a huge gravity, a long timestep, a tiny mass)")]
    Unstable {
        /// The env with its changes.
        env: String,
        /// What was not finite.
        what: String,
        /// Env step of the episode.
        step: u64,
    },
}
