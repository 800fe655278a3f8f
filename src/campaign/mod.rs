//! Campaigns: a spec file (TOML, or JSON by extension) is parsed and validated
//! ([`spec`]: serde reads the file into the typed view of `spec_file`, `check` holds
//! the value grammar of the axes, `spec_error` the errors and limits), expanded into fully resolved jobs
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
mod spec_file;

pub use expand::{load, Campaign, Job};
pub use key::{job_key, job_key_of_version};
pub use order::{dispatch_indices, dispatch_order};
pub use partition::{balanced_shards, campaign_shards, job_cost, Shard, ShardParseError};
pub use refined::{Axis, Refinement};
pub use spec::{ModelAxis, Spec, SpecError, Sweep, Velocity};
