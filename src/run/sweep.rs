//! Parameter sweeps: a grid of variants of one scenario, each a list of typed overrides of the
//! scenario as loaded ([`Override`]), all checked before anything runs, then run in parallel.
//!
//! * A [`Vary`] (`FIELD=START:STOP:COUNT`) is a linear range of COUNT values from START to STOP
//!   (both included; COUNT = 1 is START alone). Values are rounded to 15 significant digits, so
//!   `0.1:0.3:3` gives 0.2, not 0.19999999999999998: the numbers a person would write. A field
//!   holding a whole number (`engine.substeps`) takes whole values only: a range that would give
//!   a fraction is refused (never rounded), with the counts that would fit.
//! * Several ranges make the Cartesian product. **The first varied field changes fastest**, the
//!   random initial configurations slowest: the first field is the x axis of the sweep's plots,
//!   so every run of COUNT consecutive rows is one curve.
//! * [`RandomInitial`]: COUNT initial joint configurations, each joint's initial coordinate
//!   drawn uniformly within [`SPREAD_DEG`] (revolute) or [`SPREAD_M`] (prismatic) of the
//!   scenario's own, from a seeded SplitMix64: the same seed gives the same configurations on
//!   every machine. Configuration `j` is the same at every grid point (common random numbers),
//!   so its curve against the first field shows the field's effect alone.
//! * [`Plan::scenarios`] builds every variant's scenario with [`Scenario::with_overrides`]:
//!   exactly the scenario `freefloat run --set` would load, from the texts the base scenario
//!   was read from (no file is read again per variant), before anything runs; the first that
//!   fails is reported with its overrides. [`Pool::run`] then runs them on a rayon pool, each thread taking the next
//!   variant, most expensive first, and returns the results in grid order whatever the
//!   threads' timing.

use crate::model::JointKind;
use crate::scenario::{self, CoordinateField, NumberKind, Override, Scenario, ScenarioError};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Most variants a sweep may have. Every variant is a whole run (0.05 s for the shortest course
/// of R-O, seconds for the shipped ones, so 10 000 of them are hours on two cores) and its
/// scenario is built and kept before anything runs (tens of kB each); a grid beyond it is far
/// more often a COUNT with a zero too many than a plan. Split a larger study into sweeps.
pub const MAX_VARIANTS: usize = 10_000;

/// Half-width of the random initial angle of a revolute joint \[deg\].
pub const SPREAD_DEG: f64 = 30.0;

/// Half-width of the random initial offset of a prismatic joint \[m\].
pub const SPREAD_M: f64 = 0.1;

/// Why a sweep cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A `--vary` argument that is not `FIELD=START:STOP:COUNT` with finite numbers.
    #[error("--vary {}: {rule}", arg.escape_debug())]
    Range {
        /// The argument as given.
        arg: String,
        /// The rule broken.
        rule: String,
    },
    /// A varied field that cannot be varied (unknown, not a number, fractions for a whole
    /// number, varied twice).
    #[error("--vary {field}: {rule}")]
    Field {
        /// The field.
        field: String,
        /// The rule broken.
        rule: String,
    },
    /// The grid as a whole (too many variants, no initial configuration).
    #[error("{0}")]
    Grid(String),
    /// A variant whose scenario does not load.
    #[error("variant {index} ({overrides}): {source}{}", more_note(*more))]
    Variant {
        /// The variant's index in grid order.
        index: usize,
        /// Its own overrides (after the base `--set`s).
        overrides: String,
        /// Why its scenario does not load (boxed: a scenario error is large).
        source: Box<ScenarioError>,
        /// How many more variants fail.
        more: usize,
    },
    /// The thread pool could not be built.
    #[error("cannot start the sweep's threads: {0}")]
    Pool(String),
}

fn more_note(more: usize) -> String {
    match more {
        0 => String::new(),
        1 => " (and 1 more variant fails)".into(),
        n => format!(" (and {n} more variants fail)"),
    }
}

/// One `--vary FIELD=START:STOP:COUNT`.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// The field, as written.
    pub field: String,
    /// First value.
    pub start: f64,
    /// Last value.
    pub stop: f64,
    /// Number of values, at least 1.
    pub count: usize,
}

impl Vary {
    /// Parses `FIELD=START:STOP:COUNT`.
    pub fn parse(arg: &str) -> Result<Vary, SweepError> {
        let err = |rule: String| SweepError::Range {
            arg: arg.to_string(),
            rule,
        };
        let (field, range) = arg
            .split_once('=')
            .ok_or_else(|| err("expected FIELD=START:STOP:COUNT".into()))?;
        let field = field.trim();
        if field.is_empty() {
            return Err(err("no FIELD before '='".into()));
        }
        let parts: Vec<&str> = range.split(':').map(str::trim).collect();
        let [start, stop, count] = parts[..] else {
            return Err(err(format!(
                "the range '{range}' must be START:STOP:COUNT (three parts), got {}",
                parts.len()
            )));
        };
        let number = |what: &str, s: &str| -> Result<f64, SweepError> {
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(err(format!("{what} '{s}' must be a finite number"))),
            }
        };
        let start = number("START", start)?;
        let stop = number("STOP", stop)?;
        let count: usize = count
            .parse()
            .map_err(|_| err(format!("COUNT '{count}' must be a whole number >= 1")))?;
        if count == 0 {
            return Err(err("COUNT must be at least 1 (1 is START alone)".into()));
        }
        if count > 1 && start == stop {
            return Err(err(format!(
                "START = STOP with COUNT = {count} runs one value {count} times: use COUNT = 1"
            )));
        }
        Ok(Vary {
            field: field.to_string(),
            start,
            stop,
            count,
        })
    }

    /// The COUNT values, START and STOP exactly, rounded to 15 significant digits.
    pub fn values(&self) -> Vec<f64> {
        let n = self.count;
        (0..n)
            .map(|i| match i {
                0 => self.start,
                _ if i == n - 1 => self.stop,
                _ => {
                    let x = self.start + (self.stop - self.start) * i as f64 / (n - 1) as f64;
                    format!("{x:.14e}").parse().unwrap_or(x)
                }
            })
            .collect()
    }
}

/// `--random-initial COUNT --seed N`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RandomInitial {
    /// Configurations per grid point, at least 1.
    pub count: usize,
    /// Seed of the generator.
    pub seed: u64,
}

/// One varied field and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The field, canonical (`robot[0].link[1].mass`).
    pub field: String,
    /// Whole or real.
    pub kind: NumberKind,
    /// Its unit, when the format documents one.
    pub unit: Option<&'static str>,
    /// The values, in order.
    pub values: Vec<f64>,
}

impl Axis {
    /// A value as the override writes it: whole numbers without a fraction, reals with full
    /// precision (`{:?}` reads back to the same bits).
    pub fn format(&self, v: f64) -> String {
        match self.kind {
            NumberKind::Integer => format!("{}", v as i64),
            NumberKind::Real => format!("{v:?}"),
        }
    }
}

/// The random initial configurations of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Initials {
    /// The seed they were drawn from.
    pub seed: u64,
    /// The joints' coordinate fields.
    pub fields: Vec<CoordinateField>,
    /// `configurations[j][i]`: joint `i`'s coordinate in configuration `j` (\[deg\] or \[m\]).
    pub configurations: Vec<Vec<f64>>,
}

/// One variant of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// Its index, in grid order.
    pub index: usize,
    /// The index of its value on each axis.
    pub point: Vec<usize>,
    /// Which random initial configuration (none without `--random-initial`).
    pub initial: Option<usize>,
    /// Its overrides, applied after the base `--set`s.
    pub overrides: Vec<Override>,
}

impl Variant {
    /// Its overrides as `--set` writes them, separated by spaces.
    pub fn assignments(&self) -> String {
        let all: Vec<&str> = self.overrides.iter().map(Override::assignment).collect();
        all.join(" ")
    }
}

/// A sweep's grid, checked: every field is a number field of the scenario, every range fits
/// it, the grid is within [`MAX_VARIANTS`].
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The varied fields, in the order given (the first changes fastest).
    pub axes: Vec<Axis>,
    /// The random initial configurations, if any.
    pub initials: Option<Initials>,
    /// Every variant, in grid order.
    pub variants: Vec<Variant>,
}

/// SplitMix64: small, seeded, the same numbers on every platform.
struct SplitMix(u64);

impl SplitMix {
    /// Uniform in \[0, 1).
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Whole values that a range of a whole-number field may take.
fn check_whole(v: &Vary, values: &[f64], field: &str) -> Result<(), SweepError> {
    let err = |rule: String| SweepError::Field {
        field: field.to_string(),
        rule,
    };
    const EXACT: f64 = 9_007_199_254_740_992.0; // 2^53: beyond it f64 skips whole numbers.
    for (what, x) in [("START", v.start), ("STOP", v.stop)] {
        if x.fract() != 0.0 || x.abs() > EXACT {
            return Err(err(format!(
                "holds a whole number: {what} = {x} must be a whole number within 2^53"
            )));
        }
    }
    if let Some((i, x)) = values.iter().enumerate().find(|(_, x)| x.fract() != 0.0) {
        let span = (v.stop - v.start).abs() as u64;
        let fits: Vec<usize> = (2..=span.saturating_add(1).min(1 << 20))
            .filter(|c| span % (c - 1) == 0)
            .map(|c| c as usize)
            .collect();
        let below = fits.iter().rev().find(|c| **c < v.count);
        let above = fits.iter().find(|c| **c > v.count);
        let hint = match (below, above) {
            (Some(b), Some(a)) => format!(", e.g. COUNT = {b} or {a}"),
            (Some(c), None) | (None, Some(c)) => format!(", e.g. COUNT = {c}"),
            (None, None) => String::new(),
        };
        return Err(err(format!(
            "holds a whole number, but {}:{}:{} gives {x} as value {} (values are not \
             rounded): choose COUNT so that (STOP - START) / (COUNT - 1) is whole{hint}",
            v.start, v.stop, v.count, i
        )));
    }
    Ok(())
}

/// Refuses a grid of more than [`MAX_VARIANTS`] from the COUNTs alone (their product with
/// checked multiplication), before any value, field or variant is made: a COUNT of 2^64-1 or two
/// of 2^32 are refused at once, without an allocation.
fn check_size(varies: &[Vary], random: Option<RandomInitial>) -> Result<(), SweepError> {
    let counts: Vec<usize> = varies
        .iter()
        .map(|v| v.count)
        .chain(random.map(|r| r.count))
        .collect();
    let total = counts.iter().try_fold(1usize, |n, &c| n.checked_mul(c));
    match total {
        Some(n) if n <= MAX_VARIANTS => Ok(()),
        _ => {
            let sizes: Vec<String> = counts.iter().map(|c| c.to_string()).collect();
            Err(SweepError::Grid(format!(
                "a grid of {} = {} variants is more than the {MAX_VARIANTS} a sweep may run: \
                 each variant is a whole run, and every variant's scenario is built before \
                 anything runs; split the sweep",
                sizes.join(" x "),
                total.map_or("more than 2^64".to_string(), |n| n.to_string())
            )))
        }
    }
}

impl Plan {
    /// The grid of `varies` (and `random`) on `base`, the scenario as loaded with the base
    /// overrides `base_set`. Checks every field and range; nothing is built or run.
    pub fn new(
        base: &Scenario,
        base_set: &[String],
        varies: &[Vary],
        random: Option<RandomInitial>,
    ) -> Result<Plan, SweepError> {
        let set_fields: Vec<String> = base_set
            .iter()
            .filter_map(|s| s.split_once('=').map(|(f, _)| f))
            .filter_map(|f| scenario::canonical_path(f).ok())
            .collect();
        check_size(varies, random)?;
        let coordinate_fields = match random {
            Some(_) => base.coordinate_fields().map_err(SweepError::Grid)?,
            None => Vec::new(),
        };
        let mut axes: Vec<Axis> = Vec::new();
        for v in varies {
            let err = |rule: String| SweepError::Field {
                field: v.field.clone(),
                rule,
            };
            let f = base.number_field(&v.field).map_err(err)?;
            if axes.iter().any(|a| a.field == f.path) {
                return Err(err("is varied twice: give each field one --vary".into()));
            }
            if set_fields.contains(&f.path) {
                return Err(err(
                    "is both set with --set and varied: drop one of the two".into(),
                ));
            }
            if coordinate_fields.iter().any(|c| c.path == f.path) {
                return Err(err(
                    "is an initial joint coordinate, which --random-initial draws: drop one of \
                     the two"
                        .into(),
                ));
            }
            let values = v.values();
            if f.kind == NumberKind::Integer {
                check_whole(v, &values, &f.path)?;
            }
            axes.push(Axis {
                field: f.path,
                kind: f.kind,
                unit: f.unit,
                values,
            });
        }
        if axes.is_empty() && random.is_none() {
            return Err(SweepError::Grid(
                "nothing to sweep: give a --vary FIELD=START:STOP:COUNT or --random-initial".into(),
            ));
        }
        if let Some(r) = random {
            if r.count == 0 {
                return Err(SweepError::Grid(
                    "--random-initial: COUNT must be at least 1".into(),
                ));
            }
            if let Some(c) = coordinate_fields
                .iter()
                .find(|c| set_fields.contains(&c.path))
            {
                return Err(SweepError::Grid(format!(
                    "--random-initial draws {}, which --set also sets: drop one of the two",
                    c.path
                )));
            }
        }
        // Within MAX_VARIANTS: check_size said so before any value was made.
        let n: usize = axes
            .iter()
            .map(|a| a.values.len())
            .chain(random.map(|r| r.count))
            .product();
        let initials = random.map(|r| {
            let mut rng = SplitMix(r.seed);
            let configurations = (0..r.count)
                .map(|_| {
                    coordinate_fields
                        .iter()
                        .map(|c| {
                            let spread = match c.kind {
                                JointKind::Revolute => SPREAD_DEG,
                                JointKind::Prismatic => SPREAD_M,
                            };
                            c.written + spread * (2.0 * rng.uniform() - 1.0)
                        })
                        .collect()
                })
                .collect();
            Initials {
                seed: r.seed,
                fields: coordinate_fields.clone(),
                configurations,
            }
        });
        let number = |path: &str, x: f64, whole: bool, text: String| {
            Override::number(path, x, whole, &text).map_err(|e| SweepError::Field {
                field: path.to_string(),
                rule: e.to_string(),
            })
        };
        let variants = (0..n)
            .map(|index| {
                let mut rest = index;
                let mut point = Vec::with_capacity(axes.len());
                let mut overrides = Vec::new();
                for a in &axes {
                    let i = rest % a.values.len();
                    rest /= a.values.len();
                    point.push(i);
                    let x = a.values[i];
                    let whole = a.kind == NumberKind::Integer;
                    overrides.push(number(&a.field, x, whole, a.format(x))?);
                }
                let mut initial = None;
                if let Some(init) = &initials {
                    for (c, &x) in init.fields.iter().zip(&init.configurations[rest]) {
                        overrides.push(number(&c.path, x, false, format!("{x:?}"))?);
                    }
                    initial = Some(rest);
                }
                Ok(Variant {
                    index,
                    point,
                    initial,
                    overrides,
                })
            })
            .collect::<Result<_, SweepError>>()?;
        Ok(Plan {
            axes,
            initials,
            variants,
        })
    }

    /// Number of variants.
    pub fn len(&self) -> usize {
        self.variants.len()
    }

    /// Whether the plan has no variant: never a grid as [`Plan::new`] checks it, but a shard
    /// of a grid smaller than its N ([`super::shard::Shard::of`]).
    pub fn is_empty(&self) -> bool {
        self.variants.is_empty()
    }

    /// The names of what makes a variant: the varied fields, then (with random initial
    /// configurations) `initial` and each joint's coordinate field.
    pub fn columns(&self) -> Vec<String> {
        let mut out: Vec<String> = self.axes.iter().map(|a| a.field.clone()).collect();
        if let Some(init) = &self.initials {
            out.push("initial".into());
            out.extend(init.fields.iter().map(|c| c.path.clone()));
        }
        out
    }

    /// The values of [`Plan::columns`] for `v`, as its overrides write them.
    pub fn cells(&self, v: &Variant) -> Vec<String> {
        let mut out: Vec<String> = self
            .axes
            .iter()
            .zip(&v.point)
            .map(|(a, &i)| a.format(a.values[i]))
            .collect();
        if let (Some(init), Some(j)) = (&self.initials, v.initial) {
            out.push(j.to_string());
            out.extend(init.configurations[j].iter().map(|x| format!("{x:?}")));
        }
        out
    }

    /// The value of variant `v` on axis `a`.
    pub fn value(&self, v: &Variant, a: usize) -> f64 {
        self.axes[a].values[v.point[a]]
    }

    /// Every variant's scenario: `base` (the scenario as loaded with the base `--set`s) with
    /// the variant's own overrides ([`Scenario::with_overrides`]), exactly as
    /// `freefloat run SPEC --set ...` loads it; in grid order. The first variant that does not
    /// load is the error.
    pub fn scenarios(&self, base: &Scenario, pool: &Pool) -> Result<Vec<Scenario>, SweepError> {
        let loaded: Vec<Result<Scenario, ScenarioError>> = pool.0.install(|| {
            self.variants
                .par_iter()
                .map(|v| base.with_overrides(&v.overrides))
                .collect()
        });
        let failed = loaded.iter().filter(|r| r.is_err()).count();
        let mut out = Vec::with_capacity(loaded.len());
        for (v, r) in self.variants.iter().zip(loaded) {
            match r {
                Ok(sc) => out.push(sc),
                Err(source) => {
                    return Err(SweepError::Variant {
                        index: v.index,
                        overrides: v.assignments(),
                        source: Box::new(source),
                        more: failed - 1,
                    })
                }
            }
        }
        Ok(out)
    }
}

/// A variant's index and its result (`None`: not run).
type Slot<T, E> = (usize, Option<Result<T, E>>);

/// The threads a sweep runs on.
pub struct Pool(rayon::ThreadPool);

impl Pool {
    /// A pool of `threads` threads; `None`: rayon's default (`RAYON_NUM_THREADS`, else one per
    /// core).
    pub fn new(threads: Option<usize>) -> Result<Pool, SweepError> {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .thread_name(|i| format!("sweep-{i}"))
            .build()
            .map(Pool)
            .map_err(|e| SweepError::Pool(e.to_string()))
    }

    /// Number of threads.
    pub fn threads(&self) -> usize {
        self.0.current_num_threads()
    }

    /// Runs `eval` on every scenario, in parallel, and returns the results in the order of
    /// `scenarios`, whatever the threads' timing. Each thread takes the next variant not yet
    /// started, most expensive first (by samples times substeps per sample, the engines'
    /// substeps dominating a sample's cost): the last to start are the shortest, so no thread
    /// idles long at the end (longest-processing-time-first list scheduling). `done` is called
    /// after each variant; once `stop` says so, the variants not yet started are skipped
    /// (`None`).
    pub fn run<T: Send, E: Send>(
        &self,
        scenarios: &[Scenario],
        eval: impl Fn(&Scenario) -> Result<T, E> + Sync,
        done: impl Fn() + Sync,
        stop: impl Fn() -> bool + Sync,
    ) -> Vec<Option<Result<T, E>>> {
        let cost = |sc: &Scenario| {
            sc.samples() as f64 * (sc.plants.analytic.substeps + sc.plants.engine.substeps) as f64
        };
        let mut order: Vec<usize> = (0..scenarios.len()).collect();
        // Stable: equal costs keep grid order.
        order.sort_by(|&a, &b| cost(&scenarios[b]).total_cmp(&cost(&scenarios[a])));
        let next = AtomicUsize::new(0);
        let per_thread: Vec<Vec<Slot<T, E>>> = self.0.broadcast(|_| {
            let mut mine = Vec::new();
            while let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                if stop() {
                    mine.push((i, None));
                    continue;
                }
                let r = eval(&scenarios[i]);
                done();
                mine.push((i, Some(r)));
            }
            mine
        });
        let mut out: Vec<Slot<T, E>> = per_thread.into_iter().flatten().collect();
        out.sort_by_key(|(i, _)| *i);
        out.into_iter().map(|(_, r)| r).collect()
    }
}
