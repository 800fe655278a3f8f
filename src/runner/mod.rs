//! The worker pool: runs jobs with the simulator and hands results to the single writer.
