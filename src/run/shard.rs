//! Shards of a sweep: `--shard K/N` runs the K-th of N interleaved parts of a sweep's grid, so
//! that N machines (a Slurm job array, GNU parallel over hosts) share one sweep. **Variant `i`
//! (0-based, in grid order) belongs to shard `i mod N + 1`**: K counts from 1, as `sbatch
//! --array=1-N` numbers its tasks. Interleaving rather than cutting the grid into N blocks
//! spreads every axis over every shard, so the shards cost about the same even when one field
//! (`engine.substeps`) makes its variants far dearer than others, and a shard's rows are
//! found by arithmetic alone. A shard past the end of a grid smaller than N holds no
//! variant: it writes an empty part, so a job array of a fixed N serves any grid.

use super::sweep::{Plan, MAX_VARIANTS};

/// The most shards a sweep is cut into: one variant each for the largest grid.
pub const MAX_SHARDS: usize = MAX_VARIANTS;

/// Why a `--shard` cannot run.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    /// `--shard` is not `K/N` with whole numbers 1 <= K <= N.
    #[error("--shard {}: {rule}", arg.escape_debug())]
    Syntax {
        /// The argument as given.
        arg: String,
        /// The rule broken.
        rule: String,
    },
}

/// The K-th of N interleaved parts of a grid (K from 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K, 1 ..= N.
    pub index: usize,
    /// N, at least 1.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N`.
    pub fn parse(arg: &str) -> Result<Shard, ShardError> {
        let err = |rule: &str| ShardError::Syntax {
            arg: arg.to_string(),
            rule: rule.to_string(),
        };
        let (k, n) = arg
            .split_once('/')
            .ok_or_else(|| err("expected K/N, e.g. 2/8 (the 2nd of 8 shards)"))?;
        let whole = |s: &str| s.trim().parse::<usize>().ok();
        let (Some(index), Some(count)) = (whole(k), whole(n)) else {
            return Err(err("K and N must be whole numbers, e.g. 2/8"));
        };
        Shard::new(index, count).map_err(|rule| err(&rule))
    }

    /// The K-th of N, checked: 1 <= N <= [`MAX_SHARDS`], 1 <= K <= N; else the rule broken.
    pub fn new(index: usize, count: usize) -> Result<Shard, String> {
        if count == 0 || count > MAX_SHARDS {
            return Err(format!(
                "N must be within 1..={MAX_SHARDS} (a sweep has at most {MAX_VARIANTS} variants, \
                 so more shards would all be empty)"
            ));
        }
        if index == 0 || index > count {
            return Err(format!(
                "K must be within 1..=N, here 1..={count} (K counts from 1, as `sbatch \
                 --array=1-N` numbers its tasks)"
            ));
        }
        Ok(Shard { index, count })
    }

    /// Whether variant `i` (0-based grid index) is this shard's: `i mod N = K - 1`.
    pub fn holds(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }

    /// The grid indices of this shard's variants in a grid of `variants`, ascending.
    pub fn indices(&self, variants: usize) -> impl Iterator<Item = usize> {
        (self.index - 1..variants).step_by(self.count)
    }

    /// `plan` with only this shard's variants (each keeping its grid index); the axes and the
    /// random initial configurations are the whole grid's. A shard past the grid (K > the
    /// variants, when N is larger than the grid) holds none: its plan is empty.
    pub fn of(&self, plan: &Plan) -> Plan {
        Plan {
            axes: plan.axes.clone(),
            initials: plan.initials.clone(),
            variants: plan
                .variants
                .iter()
                .filter(|v| self.holds(v.index))
                .cloned()
                .collect(),
        }
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}
