//! Running plants: the data a run produces ([`trajectory`]), the lock-step loop that steps
//! each plant with its own controller ([`harness`]), one scenario on a set of plants
//! ([`job`]), the runs behind the studies ([`studies`]) and parameter sweeps ([`sweep`]: the
//! grid, checked before anything runs, and its variants run in parallel; [`shard`]: the K-th of
//! N interleaved parts of a grid, for sweeps that span machines). Plants are chosen
//! by their registry entry; nothing here names a concrete plant.

pub mod harness;
pub mod job;
pub mod matched;
pub mod shard;
pub mod studies;
pub mod sweep;
pub mod trajectory;

pub use harness::{run, run_reference, Drive, LimitStop, RunError, Stop};
pub use job::{probe_samples, run_job, run_job_with, EngineRun, Job, Mode};
pub use matched::{matched_runs, MatchedRuns};
pub use trajectory::{Sample, Trajectory};
