#![doc = include_str!("../README.md")]

mod batch;
mod coupled;
mod disturbance;
mod dynamics;
mod error;
mod integrator;
mod law;
mod live;
mod plant;
mod reference;
mod robot;
mod run;
mod sample;
mod sensor;
mod signal;
mod simulate;
mod stepped;

pub use batch::{
    LaneObserver, LaneRecord, share_lanes, simulate_batch, simulate_checked_batch,
    simulate_checked_lanes, simulate_lanes,
};
pub use coupled::{Coupled, rk4};
pub use disturbance::{Disturbance, DisturbanceSignal, Tone};
pub use dynamics::{Dynamics, EachStage, JointOutputs, Stages, StateSpace};
pub use error::{Number, SimError};
pub use integrator::{Integrator, IntegratorKind, MAX_SUBSTEPS};
pub use law::{Law, LawState};
pub use live::{Live, LiveCoupled, LiveCoupledPlant, LivePlant, Stop};
pub use plant::{FlexibleJointParams, Plant, PlantVariant, SecondOrderParams, Variation};
pub use reference::{Reference, ReferenceSample};
pub use robot::{TwoLink, TwoLinkParams};
pub use run::{Checked, DIVERGENCE_LIMIT, Observer, Outcome, Record, Setup};
pub use sample::Actuator;
pub use sample::{LANES, LaneValues};
pub use sensor::{Sensor, SensorState, VelocityModel};
pub use signal::Signal;
pub use simulate::simulate;
pub use stepped::{Refused, Stepped};
pub use supertwist_core as core;
