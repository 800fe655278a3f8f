//! Campaigns: a spec file (TOML, or JSON by extension) is parsed and validated
//! ([`spec`], with the value grammar in `check` and the errors and limits in
//! `spec_error`), expanded into fully resolved jobs
//! ([`expand`]), each identified by a stable key ([`key`]); [`partition`] splits the
//! jobs into shards by key; [`order`] sets the order of dispatch; [`refined`] holds
//! the velocities that `shatter refine` adds to a campaign.

mod check;
pub mod expand;
pub mod key;
pub mod order;
pub mod partition;
pub mod refined;
pub mod spec;
mod spec_error;

pub use expand::{load, Campaign, Job};
pub use key::{job_key, job_key_of_version};
pub use order::{dispatch_indices, dispatch_order};
pub use partition::{balanced_shards, campaign_shards, job_cost, Shard, ShardParseError};
pub use refined::{Axis, Refinement};
pub use spec::{ModelAxis, Spec, SpecError, Sweep, Velocity};
