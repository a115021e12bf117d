//! 2D soft-disk DEM engine for washboard-road scenes.
//!
//! (Model documentation is completed below.)

#![warn(missing_docs)]

pub mod bed;
mod contact;
pub mod error;
mod integrate;
mod neighbour;
pub mod observe;
pub mod params;
pub mod rng;
mod sim;
pub mod state;
pub mod table;

pub use bed::{Base, BedParams, BedReport, Placement, make_bed, place_grains, tile_grains};
pub use error::{BlowUpKind, DemError};
pub use observe::{
    CheckpointOnBlowup, GrainRecord, GrainView, NoObserver, Observer, OutputSchedule, Profile,
    Recorder,
};
pub use params::{
    BlowUpParams, ContactParams, Floor, GrainParams, MAX_STABLE_DT_OVER_TC, SimParams,
};
pub use sim::{ContactRecord, DemParams, GrainInit, RunSummary, Simulation};
pub use state::State;
