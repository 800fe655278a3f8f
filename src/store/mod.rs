//! The SQLite result store: opening with the pragmas and migrations ([`db`]),
//! registering campaigns and claiming jobs ([`jobs`]), writing results ([`results`]),
//! reading single jobs back ([`read`]), what the dashboard shows ([`dashboard`]),
//! merging shards ([`merge`]), exporting a campaign into a compact file
//! ([`export`]) and the velocities refinement added to campaigns ([`refinements`]). The schema is the SQL interface users query (`migrations/`,
//! docs/ARCHITECTURE.md "Store").

pub mod campaign_results;
pub mod dashboard;
pub mod db;
pub mod export;
pub mod jobs;
pub mod merge;
pub mod read;
pub mod refinements;
pub mod results;

pub use db::{schema_version, Store, StoreError, SCHEMA_VERSION};
pub use jobs::{
    host_name, unix_now, CampaignCounts, ClaimedJob, JobState, WallTimes, Worker, REGISTER_CHUNK,
};
pub use refinements::StoredSpec;
