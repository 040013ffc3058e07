//! Errors of scenario and recipe validation.

use thiserror::Error;

/// Why a scenario or recipe cannot run. Every variant names the place (`people[2]`,
/// `robot.mount`, `recordings[4]`) so the user can find it in the file.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The TOML is malformed or has unknown fields.
    #[error("{origin}: {message}")]
    Toml {
        /// File name or label.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// The scenario file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A field has an impossible value.
    #[error("{place}: {reason}")]
    Invalid {
        /// Where (`duration_s`, `people[1].motion.points[0]`).
        place: String,
        /// What is wrong.
        reason: String,
    },
    /// A name (room, waypoint, mount, scene) the scene does not have.
    #[error("{place}: unknown {what} `{name}` (available: {available})")]
    Unknown {
        /// Where it was used.
        place: String,
        /// `room`, `waypoint`, `robot mount`, ...
        what: &'static str,
        /// The name asked for.
        name: String,
        /// What the scene offers, comma-separated.
        available: String,
    },
    /// The scene failed to load.
    #[error("scene: {0}")]
    Scene(#[from] crate::scene::SceneError),
    /// The world failed to build.
    #[error("world: {0}")]
    World(#[from] crate::world::WorldError),
    /// The sensor configuration is unusable.
    #[error("sensor: {0}")]
    Lidar(#[from] crate::lidar::LidarError),
    /// An agent model rejected its input.
    #[error("{place}: {source}")]
    Agent {
        /// Which agent (`people`, `robot`, `pallets[0]`, `rtls`).
        place: String,
        /// The model's error.
        source: crate::agents::AgentError,
    },
}

impl ScenarioError {
    /// An [`ScenarioError::Invalid`].
    pub fn invalid(place: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid { place: place.into(), reason: reason.into() }
    }

    /// Wraps an agent error with its place.
    pub fn agent(place: impl Into<String>) -> impl FnOnce(crate::agents::AgentError) -> Self {
        let place = place.into();
        move |source| Self::Agent { place, source }
    }
}

/// Result of scenario handling.
pub type Result<T> = std::result::Result<T, ScenarioError>;
