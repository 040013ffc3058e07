//! Tests of the agent models, one file per model.

mod crowd;
mod gait;
mod pallet;
mod robot;
mod rtls;
mod social_force;
