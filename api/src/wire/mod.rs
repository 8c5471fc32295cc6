//! The data-transfer types of the contract (v1), one module per part of the API, with their
//! conversions to and from solver types. Each type's doc comment is its OpenAPI description.

pub mod cable;
pub mod live;
pub mod modes;
pub mod plan;
pub mod pose;
pub mod preset;
pub mod sample;
pub mod schedule;
pub mod simulate;
pub mod sky;
pub mod solution;
pub mod system;
pub mod trajectory;
pub(crate) mod vec;

pub use cable::{CableAnswer, CableRequest, Location, LowestPointJson};
pub use live::{
    CapMapJson, ClockJson, ControlJson, FrameCableJson, FrameJson, ScenarioJson,
    ScenarioSourceJson, SceneJson, ServerMessage,
};
pub use modes::{DeflectionJson, LoadJson, ModeJson, ModesAnswer, ModesMethod, ModesRequest};
pub use plan::{
    ItemKindJson, ObservationJson, PlanAnswer, PlanCable, PlanItem, PlanRequest, PlanWarning,
    SlewJson, WarningKindJson,
};
pub use pose::{MotionJson, OrientationJson, PoseJson};
pub use preset::PresetJson;
pub use sample::{CompactSolutionJson, SampleBody, SampleCableJson, SampleJson, TrajectorySummary};
pub use schedule::{
    FrameScheduleJson, ItemActivityJson, LiveModeJson, MeasuredJson, ScheduleJson,
    ScheduleListJson, ScheduleRequest, ScheduleSummaryJson, TelemetryRecordJson, TelemetryRequest,
    TimelineItemJson, TimelineJson,
};
pub use simulate::{
    CableModel, ConvergedSegmentsJson, DampingJson, DynamicModelJson, LoadsJson, SegmentsJson,
    SimCableJson, SimSampleJson, SimulateAnswer, SimulateRequest, SimulationHeaderJson,
    SimulationModelJson, SimulationSummaryJson, StepJson, ToleranceJson, WinchesJson,
};
pub use sky::{CatalogueEntry, SkyJson, WorkspaceJson, WorkspacePoint};
pub use solution::{
    CableJson, Equilibria, ForwardRequest, InverseRequest, Limit, SearchJson, SolutionJson,
    Solutions, SolveAnswer, StabilityJson, Status, ViolationJson, ViolationKindJson,
};
pub use system::{BodyJson, CableSpecJson, InertiaJson, ReflectorJson, SiteJson, SystemJson};
pub use trajectory::{Detail, SourceJson, TimedPoseJson, TrajectoryJson, TrajectoryRequest};

/// A count: a JSON integer, or a number with an integral value (`476.0` is an integer in JSON
/// Schema's sense), at least 0 and at most 2³².
pub(crate) fn count<'de, D: serde::Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    use serde::Deserialize;
    use serde::de::Error;
    let x = f64::deserialize(d)?;
    if x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x <= 4_294_967_296.0 {
        Ok(x as usize)
    } else {
        Err(D::Error::custom(format!(
            "expected a whole number ≥ 0, got {x}"
        )))
    }
}

/// [`count`] of an optional field (`null` is absent).
pub(crate) fn optional_count<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<usize>, D::Error> {
    use serde::Deserialize;
    #[derive(Deserialize)]
    struct Count(#[serde(deserialize_with = "count")] usize);
    Ok(Option::<Count>::deserialize(d)?.map(|c| c.0))
}
