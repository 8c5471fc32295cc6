//! The data-transfer types of the contract (v1), one module per part of the API, with their
//! conversions to and from solver types. Each type's doc comment is its OpenAPI description.

pub mod cable;
pub mod live;
pub mod plan;
pub mod pose;
pub mod preset;
pub mod sample;
pub mod sky;
pub mod solution;
pub mod system;
pub mod trajectory;

pub use cable::{CableAnswer, CableRequest, Location, LowestPointJson};
pub use live::{ClockJson, ControlJson, FrameCableJson, FrameJson, ScenarioJson, ServerMessage};
pub use plan::{
    ItemKindJson, ObservationJson, PlanAnswer, PlanCable, PlanItem, PlanRequest, PlanWarning,
    SlewJson, WarningKindJson,
};
pub use pose::{MotionJson, OrientationJson, PoseJson};
pub use preset::PresetJson;
pub use sample::{CompactSolutionJson, SampleBody, SampleCableJson, SampleJson, TrajectorySummary};
pub use sky::{CatalogueEntry, SkyJson, WorkspaceJson, WorkspacePoint};
pub use solution::{
    CableJson, ForwardRequest, InverseRequest, Limit, SolutionJson, SolveAnswer, Status,
    ViolationJson,
};
pub use system::{BodyJson, CableSpecJson, InertiaJson, ReflectorJson, SiteJson, SystemJson};
pub use trajectory::{Detail, SourceJson, TimedPoseJson, TrajectoryJson, TrajectoryRequest};
