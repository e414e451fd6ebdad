//! What leaves the harness: the report (JSON and the terminal table, [`report`]), the SVG
//! plots ([`plots`]), the regression baselines ([`baseline`]), the MCAP log ([`mcap`]) and a
//! sweep's CSV and plots ([`sweep`]; a sharded sweep's parts and their merge, [`shard`]),
//! written as one transaction ([`files`]); the colours of the plots and of the log's scene
//! come from one [`palette`].
//! Every number here is a figure or a series of the analysis layer, carried as it is.

pub mod baseline;
pub mod csv;
pub mod files;
pub mod mcap;
pub mod palette;
pub mod plots;
pub mod report;
pub mod shard;
pub mod sweep;
pub mod table;
