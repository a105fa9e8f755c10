//! The OpenAPI schema of the pipeline stage a job's progress names, kept at the wire
//! so the control module stays free of the API's derives.
//!
//! [`Stage`] mirrors [`control::Stage`](crate::control::Stage) (variants, serde
//! attributes and doc comments, which give the schema its description); the test
//! below checks that both have the same JSON values.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A stage of the pipeline, as reported in progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Checking the request and building the map.
    Validate,
    /// Differential Evolution over the band angle.
    De,
    /// The corridor W0 and the velocity map W.
    Velocity,
    /// Arrival times from the goal over W.
    Arrival,
    /// Gradient descent and the path's metrics.
    Path,
    /// A finished job's plan kept for its replans (the footprints of its path).
    Hold,
    /// Finished.
    Done,
}

#[cfg(test)]
mod tests {
    use serde_json::Value;
    use utoipa::PartialSchema;

    use super::*;
    use crate::control;

    #[test]
    fn stage_schema_has_the_control_json() {
        let core: Vec<Value> = control::Stage::ALL
            .iter()
            .map(|stage| serde_json::to_value(stage).unwrap())
            .collect();
        for json in &core {
            let mirror: Stage = serde_json::from_value(json.clone()).unwrap();
            assert_eq!(&serde_json::to_value(mirror).unwrap(), json);
        }
        let schema = serde_json::to_value(Stage::schema()).unwrap();
        assert_eq!(schema["enum"], Value::Array(core));
    }
}
